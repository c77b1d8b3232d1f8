"""Kinematic calibration (thesis 3.2) and gravity identification (3.4) on synthetic data."""

import math

import numpy as np
import pytest

from geograsp_core.arm_model import load_arm_model
from geograsp_core.dynamics import gravity_regressor, mass_parameter_vector
from geograsp_core.gravity_identification import (
    GravityIdentificationError,
    GravityModel,
    identify_gravity,
    read_torques,
    write_torques,
)
from geograsp_core.kinematic_calibration import (
    CalibrationError,
    KinematicParameters,
    calibrate,
    nominal_parameters,
    read_measurements,
    write_measurements,
)
from geograsp_core.kinematics import fk
from geograsp_core.calibration_design import observability, plan_poses
from geograsp_testing.calibration_arms import PlausibleRanges, measure, true_arm_from
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ARM = load_arm_model()
TOOL = (0.02, -0.015, 0.2)


def _true(rng):
    nominal = nominal_parameters(ARM, TOOL)
    true = KinematicParameters.from_vector(nominal.vector())
    true.base_xyz = np.array([1.6, 0.1, -1.2])
    true.base_rpy = np.array([0.01, -0.02, 3.1])
    true.offset = rng.normal(0, math.radians(1.5), 7)
    true.gain[5:] *= 1 + rng.normal(0, 0.03, 2)
    true.d = true.d + rng.normal(0, 0.004, 7)
    true.a = true.a + rng.normal(0, 0.004, 7)
    true.alpha = true.alpha + rng.normal(0, math.radians(0.4), 7)
    true.tool = true.tool + rng.normal(0, 0.005, 3)
    return nominal, true


def _data(true, rows, rng, noise=1e-4):
    theta = rng.uniform(ARM.lower, ARM.upper, size=(rows, 7))
    C = (theta - true.offset) / true.gain
    return C, true.marker_positions(C) + rng.normal(0, noise, (rows, 3))


def test_model_matches_forward_kinematics_and_its_screw_jacobian_matches_differences():
    rng = np.random.default_rng(0)
    nominal = nominal_parameters(ARM, TOOL)
    q = rng.uniform(ARM.lower, ARM.upper, size=(4, 7))
    P = nominal.marker_positions(q / nominal.gain)
    for qi, p in zip(q, P):
        assert np.allclose((fk(qi, model=ARM) @ np.array([*TOOL, 1.0]))[:3], p, atol=1e-12)
    _, true = _true(rng)
    C = q / true.gain
    x = true.vector()
    J = true.jacobian(C)
    for j in range(44):
        h = 1e-7 * max(abs(x[j]), 1e-3 if 6 <= j < 13 else 1.0)
        e = np.zeros(44)
        e[j] = h
        num = (
            KinematicParameters.from_vector(x + e).marker_positions(C)
            - KinematicParameters.from_vector(x - e).marker_positions(C)
        ).ravel() / (2 * h)
        assert np.allclose(
            J[:, j], num, atol=1e-6 * max(1.0, np.abs(num).max())
        ), KinematicParameters.names()[j]


def test_calibration_recovers_the_arm_to_the_noise_floor_and_names_what_it_cannot_identify():
    """Calibration recovers the arm to the noise floor and names what it cannot identify.

    Pass: from a base 2 m and 3 rad from nominal, 150 poses with 0.1 mm noise give a held-out
    marker RMS under 0.3 mm (nominal: metres); the identifiable offsets come back within 0.05 deg
    (joints 2-5) and 0.5 deg (joint 6); the report finds 33 identifiable combinations and names
    joint 1's offset, the base yaw and the tool among the confounded.
    """
    rng = np.random.default_rng(1)
    nominal, true = _true(rng)
    C, M = _data(true, 150, rng)
    report = calibrate(C, M, nominal, holdout=0.2)
    assert report.holdout_rms_nominal > 1.0
    assert report.holdout_rms_calibrated < 3e-4
    assert report.rms_calibrated < report.rms_registered < report.rms_nominal
    assert report.rank == 33 and report.free_parameters == 39
    offset_error = np.abs(np.degrees(report.parameters.offset - true.offset))
    assert np.all(offset_error[1:5] < 0.05)
    assert offset_error[5] < 0.5  # joint 6: the marker is only 0.2 m beyond the wrist
    for name in ("joint1.offset", "base.yaw", "joint1.d", "base.z", "tool.x"):
        assert name in report.unidentifiable
    assert "joint3.offset" in report.identifiable


NOISE = 1e-4  # m per axis
FLOOR = math.sqrt(3.0) * NOISE  # marker RMS of the noise alone
_unit = st.floats(-1.0, 1.0, allow_nan=False)


def _units(n):
    return st.lists(_unit, min_size=n, max_size=n).map(np.array)


def _in_unit_ball(v):
    norm = float(np.linalg.norm(v))
    return v / norm * min(norm, 1.0) if norm > 0 else v


def _rotation(q):
    """Rotation matrix of the (normalised) quaternion q (x, y, z, w)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(q).as_matrix()


_true_arms = st.builds(
    lambda rotation, position, tool, offset, gain, length, twist: true_arm_from(
        nominal_parameters(ARM, TOOL),
        rotation,
        position,
        tool,
        offset,
        gain,
        length,
        twist,
    ),
    _units(4).filter(lambda q: np.linalg.norm(q) > 0.1).map(_rotation),
    _units(3).map(lambda v: v * PlausibleRanges().base_cube / 2),
    _units(3).map(_in_unit_ball),
    _units(7),
    _units(2),
    _units(14),
    _units(7),
)


@settings(
    max_examples=50, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck)
)
@given(true=_true_arms, seed=st.integers(0, 2**31))
def test_calibration_reaches_the_noise_floor_on_arms_it_has_never_seen(true, seed):
    """Calibration reaches the noise floor on arms it has never seen.

    Pass: for 50 true arms drawn from the plausible ranges (base anywhere in a 3 m cube with any
    orientation, marker up to 0.15 m from the nominal tool point, joint offsets up to 5 deg, RVDT
    gains within 10 %, lengths within 1 cm, twists within 1 deg), 80 random in-limit poses read
    as the thesis's sensors read them and measured with 0.1 mm noise per axis by a forward model
    of the test's own, the held-out marker RMS is within twice the noise floor (sqrt(3) 0.1 mm),
    and the fit reports itself converged.
    """
    rng = np.random.default_rng(seed)
    nominal = nominal_parameters(ARM, TOOL)
    C, M, _ = measure(true, ARM, 80, rng, marker_noise=NOISE)
    report = calibrate(C, M, nominal, marker_noise=NOISE)
    assert report.holdout_rms_calibrated <= 2.0 * FLOOR, report.to_dict()
    assert report.converged


def _far_arm(seed):
    """Return a true arm far from nominal: base 1.7 m out, turned 160 deg, marker 12 cm off."""
    rng = np.random.default_rng(seed)
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    from scipy.spatial.transform import Rotation

    return rng, true_arm_from(
        nominal_parameters(ARM, TOOL),
        Rotation.from_rotvec(axis * math.radians(160)).as_matrix(),
        np.array([1.2, -0.9, 0.8]),
        np.array([0.5, -0.5, 0.3]),
        rng.uniform(-1, 1, 7),
        rng.uniform(-1, 1, 2),
        rng.uniform(-1, 1, 14),
        rng.uniform(-1, 1, 7),
    )


def test_glitched_rows_are_down_weighted_and_reported():
    """Glitched rows are down-weighted and reported.

    Pass: with 5 % of 80 rows glitched (a reflection 5-50 mm off, or another row's marker), the
    clean rows' RMS and the held-out inliers' RMS stay within twice the noise floor, every
    glitched row that is more than 3 mm off is reported as an outlier, and no clean row is.
    """
    rng, true = _far_arm(11)
    C, M, glitched = measure(true, ARM, 80, rng, marker_noise=NOISE, glitch_fraction=0.05)
    report = calibrate(C, M, nominal_parameters(ARM, TOOL), marker_noise=NOISE)
    actual = C * true.gain + true.offset
    off = np.linalg.norm(M - np.array([true.marker(q) for q in actual]), axis=1)
    clean = np.setdiff1d(np.arange(80), glitched)
    fitted = np.linalg.norm(M - report.parameters.marker_positions(C), axis=1)
    assert len(glitched) == 4
    assert np.sqrt(np.mean(fitted[clean] ** 2)) <= 2.0 * FLOOR
    assert report.holdout_rms_inliers <= 2.0 * FLOOR
    assert set(glitched[off[glitched] > 3e-3]) <= set(report.outlier_rows) <= set(glitched)
    assert report.converged


def test_a_fit_above_three_noise_floors_says_it_did_not_converge():
    """A fit above three noise floors says it did not converge.

    Pass: data measured with 1 mm noise but calibrated as 0.1 mm data give an inlier RMS above
    three noise floors: the report says not converged after trying every start (3 here).
    """
    rng, true = _far_arm(12)
    C, M, _ = measure(true, ARM, 80, rng, marker_noise=1e-3)
    report = calibrate(C, M, nominal_parameters(ARM, TOOL), marker_noise=NOISE, max_starts=3)
    assert report.rms_inliers > 3.0 * FLOOR
    assert not report.converged and report.starts == 3
    assert report.to_dict()["converged"] is False


def test_planned_poses_observe_the_parameters_better_than_random_ones():
    """Planned poses observe the parameters better than random ones.

    Pass: 40 poses chosen from 600 in-limit candidates have a larger smallest singular value and
    a smaller condition number of the scaled Jacobian than each of 5 random 40-pose sets drawn
    from the same candidates.
    """
    rng = np.random.default_rng(4)
    nominal = nominal_parameters(ARM, TOOL)
    theta = rng.uniform(ARM.lower + 0.1, ARM.upper - 0.1, size=(600, 7))
    C = (theta - nominal.offset) / nominal.gain
    chosen, planned = plan_poses(nominal, C, 40, exchange_passes=1)
    assert len(set(chosen.tolist())) == 40
    assert planned == observability(nominal, C[chosen])
    for _ in range(5):
        random = observability(nominal, C[rng.choice(600, 40, replace=False)])
        assert planned.smallest > random.smallest
        assert planned.condition_number < random.condition_number


def test_calibration_refuses_bad_data(tmp_path):
    rng = np.random.default_rng(2)
    nominal, true = _true(rng)
    C, M = _data(true, 40, rng)
    with pytest.raises(CalibrationError, match="training rows"):
        calibrate(C[:8], M[:8], nominal)
    bad = M.copy()
    bad[3, 1] = math.nan
    with pytest.raises(CalibrationError, match="NaN"):
        calibrate(C, bad, nominal)
    still = C.copy()
    still[:, 3] = still[0, 3]
    with pytest.raises(CalibrationError, match=r"joint\(s\) \[4\]"):
        calibrate(still, true.marker_positions(still), nominal)
    path = tmp_path / "meas.csv"
    write_measurements(path, C, M)
    C2, M2 = read_measurements(path)
    assert np.allclose(C2, C) and np.allclose(M2, M, atol=1e-7)
    path.write_text("c1,c2,c3,c4,c5,c6,c7,mx,my\n1,2,3,4,5,6,7,8,9\n")
    with pytest.raises(CalibrationError, match="mz"):
        read_measurements(path)
    calib = tmp_path / "calib.yaml"
    true.save(calib)
    assert np.allclose(KinematicParameters.load(calib).vector(), true.vector())
    calib.write_text("base: {xyz: [0, 0], rpy: [0, 0, 0]}\njoints: []\ntool: {xyz: [0, 0, 0]}\n")
    with pytest.raises(CalibrationError):
        KinematicParameters.load(calib)


def _gravity_data(rng, poses, phi, noise=0.05):
    Q = rng.uniform(ARM.lower, ARM.upper, size=(poses, 7))
    TAU = np.array([gravity_regressor(q, ARM) @ phi for q in Q]) + rng.normal(0, noise, (poses, 7))
    return Q, TAU


def test_gravity_identification_finds_the_true_torques_and_the_base_parameters(tmp_path):
    """Gravity identification finds the true torques and the base parameters.

    Pass: with link masses 15 % off the configured ones, 80 static poses with 0.05 N m noise give a
    held-out torque RMS within 20 % of the noise (the configured model: over 0.3 N m); 12
    identifiable combinations; the written GRAVITY.yaml loads and predicts the same torques.
    """
    rng = np.random.default_rng(3)
    prior = mass_parameter_vector(ARM)
    true = prior.copy()
    true[0::4] *= 1 + rng.normal(0, 0.15, 7)
    true += rng.normal(0, 0.01, 28) * (np.arange(28) % 4 != 0)
    Q, TAU = _gravity_data(rng, 80, true)
    report = identify_gravity(Q, TAU, ARM)
    assert report.rank == 12 and len(report.combinations) == 12
    assert report.holdout_rms_prior > 0.3
    assert report.holdout_rms < 0.06
    q = rng.uniform(ARM.lower, ARM.upper)
    assert np.allclose(report.model.torques(q, ARM), gravity_regressor(q, ARM) @ true, atol=0.05)
    path = tmp_path / "gravity.yaml"
    report.model.save(path, extra={"report": report.to_dict()})
    assert np.allclose(GravityModel.load(path).torques(q, ARM), report.model.torques(q, ARM))
    csv_path = tmp_path / "torques.csv"
    write_torques(csv_path, Q, TAU)
    Q2, T2 = read_torques(csv_path)
    assert np.allclose(Q2, Q) and np.allclose(T2, TAU, atol=1e-6)


def test_gravity_identification_refuses_too_few_or_degenerate_poses():
    rng = np.random.default_rng(4)
    phi = mass_parameter_vector(ARM)
    Q, TAU = _gravity_data(rng, 1, phi)
    with pytest.raises(GravityIdentificationError, match="need at least"):
        identify_gravity(Q, TAU, ARM)
    Q, TAU = _gravity_data(rng, 40, phi)
    Q[:, 1:] = ARM.home[1:]  # only joint 1 moves: gravity sees nothing new
    TAU = np.array([gravity_regressor(q, ARM) @ phi for q in Q])
    with pytest.raises(GravityIdentificationError, match="degenerate"):
        identify_gravity(Q, TAU, ARM)
    with pytest.raises(GravityIdentificationError, match="NaN"):
        identify_gravity(np.full((20, 7), math.nan), np.zeros((20, 7)), ARM)
