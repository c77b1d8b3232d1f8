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
    report.model.save(path, report=report.to_dict())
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
