"""IR model (thesis 4.4), its calibration, albedo fusion and two-sensor localization (4.5, 4.6)."""

import math
import subprocess
import sys

import numpy as np
import pytest

from ir_proximity.calibration import calibrate_ir, localization_experiment, scan_sensor
from ir_proximity.localize import (
    AmbiguousSolutionError,
    LocalizationError,
    NoSolutionError,
    localize_circle,
    localize_flat,
    localize_rectangle,
)
from ir_proximity.model import (
    IrModelError,
    IrModelRangeError,
    PhysicalIrModel,
    PolynomialIrModel,
    estimate_albedo,
    fit_polynomial_model,
    requirement_mm,
    thesis_model,
)
from ir_proximity.sensor_physics import IrSensorModel

THESIS = thesis_model()
PHYSICAL = PhysicalIrModel()
D0_46 = 15.0 / math.tan(math.radians(15.0))  # the 4.6 pose: d2 - d1 = 15 mm at 15 deg


def _printed_formula(d, a):
    c1 = [4.9082, 2.7755e-3, -1.2517e-3, 6.4226e-6, 9.7776e-8]
    c2 = [-3.4099, 1.8599e-3, -4.5053e-3, 5.1839e-5, -2.22709e-7]
    c3 = [14.3440, -9.6711e-2, 1.1178e-3, -4.6416e-6]
    return sum(c * a**i for i, c in enumerate(c1)) * sum(
        c * d**i for i, c in enumerate(c2)
    ) + sum(c * d**i for i, c in enumerate(c3))


@pytest.mark.parametrize("d, a", [(5, 0), (20, 15), (80, 33), (42.5, 7.3)])
def test_thesis_model_is_the_printed_polynomial(d, a):
    assert THESIS.voltage(d, a) == pytest.approx(_printed_formula(d, a), rel=1e-12)
    assert THESIS.voltage(d, a, albedo=0.5) == pytest.approx(
        0.5 * _printed_formula(d, a), rel=1e-12
    )
    assert THESIS.voltage(d, -a) == THESIS.voltage(d, a)  # unsigned incidence


def test_distance_inverse_round_trips_and_refuses_impossible_voltages():
    for model in (THESIS, PHYSICAL):
        for d, a in [(5.0, 0.0), (17.0, 10.0), (79.0, 30.0)]:
            assert model.distance(model.voltage(d, a), a) == pytest.approx(d, abs=1e-6)
    with pytest.raises(IrModelRangeError, match="outside the model"):
        PHYSICAL.distance(4.9, 0.0)  # above what 4 mm gives
    with pytest.raises(IrModelRangeError, match="not finite"):
        PHYSICAL.distance(math.nan, 0.0)
    with pytest.raises(IrModelRangeError, match="incidence"):
        PHYSICAL.distance(1.0, 50.0)


def test_fit_recovers_the_thesis_coefficients_from_its_own_surface():
    """Fit recovers the thesis coefficients from its own surface.

    Pass: fitted to noise-free thesis voltages on the Fig 4.8 grid, the family reproduces them to
    1e-9 V and the coefficients equal the printed ones up to the c1/c2 scale (c1[0] = 1 gauge).
    """
    D, A = np.meshgrid(np.linspace(5, 80, 16), np.linspace(0, 33, 12))
    v = np.array([THESIS.voltage(d, a) for d, a in zip(D.ravel(), A.ravel())])
    fit = fit_polynomial_model(D, A, v)
    assert fit.residual_max < 1e-9
    k = THESIS.c1[0]
    np.testing.assert_allclose(fit.model.c1, np.array(THESIS.c1) / k, rtol=1e-6)
    np.testing.assert_allclose(fit.model.c2, np.array(THESIS.c2) * k, rtol=1e-6)
    np.testing.assert_allclose(fit.model.c3, THESIS.c3, rtol=1e-6)


def test_fit_rejects_bad_scans():
    with pytest.raises(IrModelError, match="13 free coefficients"):
        fit_polynomial_model([5, 10], [0, 5], [1, 2])
    D, A = np.meshgrid(np.linspace(5, 80, 6), np.linspace(0, 33, 6))
    v = np.ones(D.size)
    v[3] = math.nan
    with pytest.raises(IrModelError, match="NaN"):
        fit_polynomial_model(D, A, v)


def test_calibration_of_the_simulated_sensor_prefers_the_linearised_fit_and_round_trips(tmp_path):
    """Calibration of the simulated sensor prefers the linearised fit and round trips.

    Pass: on the simulated (inverse-square) sensor the linearised fit has a lower residual than the
    raw one, under 40 mV RMS, is monotonic in distance, and survives a YAML round trip.
    """
    scan = scan_sensor(IrSensorModel(), np.random.default_rng(1))
    cal = calibrate_ir(scan)
    assert cal.best.model.transform == "inverse-sqrt"
    assert cal.fits["inverse-sqrt"].residual_rms < cal.fits["none"].residual_rms
    assert cal.best.residual_rms < 0.04
    cal.best.model.check_monotonic_in_distance()
    path = tmp_path / "ir.yaml"
    cal.best.model.save(path)
    loaded = PolynomialIrModel.load(path)
    assert loaded.voltage(23.0, 11.0) == pytest.approx(
        cal.best.model.voltage(23.0, 11.0), rel=1e-12
    )
    path.write_text("family: something-else\n")
    with pytest.raises(IrModelError, match="thesis-polynomial"):
        PolynomialIrModel.load(path)


@pytest.mark.parametrize("model", [THESIS, PHYSICAL], ids=["thesis", "physical"])
def test_flat_localization_recovers_the_thesis_pose_exactly(model):
    pose = localize_flat(model.voltage(5.0, 15.0), model.voltage(20.0, 15.0), D0_46, model)
    assert pose == pytest.approx((5.0, 20.0, 15.0), abs=1e-5)
    # receding towards sensor 1: negative angle
    pose = localize_flat(model.voltage(20.0, 15.0), model.voltage(5.0, 15.0), D0_46, model)
    assert pose == pytest.approx((20.0, 5.0, -15.0), abs=1e-5)


def test_thesis_experiment_with_noise_meets_the_requirement():
    """Thesis experiment with noise meets the requirement.

    Pass: 4.6 with 2 mV noise, localized with a model calibrated from a noisy scan of the simulated
    sensor: the 95th percentile error of d1 (5 mm) and d2 (20 mm) is within the thesis's
    requirement (1 mm at 5 mm to 10 mm at 100 mm) and no reading is refused.
    """
    rng = np.random.default_rng(2)
    sensor = IrSensorModel()
    model = calibrate_ir(scan_sensor(sensor, rng)).best.model
    stats = localization_experiment(sensor, model, rng, trials=40)
    assert stats.failures == 0
    assert np.percentile(np.abs(stats.d1_error_mm), 95) <= requirement_mm(5.0)
    assert np.percentile(np.abs(stats.d2_error_mm), 95) <= requirement_mm(20.0)


def test_circle_localization_and_its_typed_failures():
    """Circle localization and its typed failures.

    Pass: a 50.8 mm ball at a known pose is recovered exactly with the physical model; with the
    thesis fit (weak in alpha) the same readings have two solutions and say so; a sensor baseline
    longer than the ball can span within the model's angles has no solution.
    """
    R, cx, cy, d0 = 50.8, 10.0, 60.0, 30.0
    a1, a2 = math.asin(abs(cx) / R), math.asin(abs(cx - d0) / R)
    d1, d2 = cy - R * math.cos(a1), cy - R * math.cos(a2)
    a1, a2 = math.degrees(a1), math.degrees(a2)
    pose = localize_circle(PHYSICAL.voltage(d1, a1), PHYSICAL.voltage(d2, a2), d0, R, PHYSICAL)
    assert pose == pytest.approx((d1, d2, a1, a2), abs=1e-5)
    with pytest.raises(AmbiguousSolutionError) as info:
        localize_circle(THESIS.voltage(d1, a1), THESIS.voltage(d2, a2), d0, R, THESIS)
    assert len(info.value.candidates) == 2
    with pytest.raises(NoSolutionError, match="cannot meet both sensors"):
        localize_circle(1.0, 1.0, 80.0, R, PHYSICAL)


def test_rectangle_and_garbage_readings_raise_typed_errors():
    v1, v2 = PHYSICAL.voltage(10.0, 5.0), PHYSICAL.voltage(12.0, 5.0)
    d0 = 2.0 / math.tan(math.radians(5.0))
    assert localize_rectangle(v1, v2, d0, 40.0, PHYSICAL) == pytest.approx(
        (10.0, 12.0, 5.0), abs=1e-5
    )
    with pytest.raises(LocalizationError, match="cannot both see one face"):
        localize_rectangle(v1, v2, d0, 10.0, PHYSICAL)
    for bad in (math.nan, math.inf, 7.5):
        with pytest.raises(IrModelRangeError):
            localize_flat(bad, v2, d0, PHYSICAL)
    with pytest.raises(LocalizationError, match="separation"):
        localize_flat(v1, v2, 0.0, PHYSICAL)


def test_albedo_fusion_finds_the_surface_albedo():
    """Albedo fusion finds the surface albedo.

    Pass: readings of surfaces with albedo 0.3 and 0.8 at distances known to 0.2 mm give lambda
    within 5 %.
    """
    rng = np.random.default_rng(3)
    sensor = IrSensorModel()
    d = np.array([10.0, 15.0, 20.0, 30.0, 40.0, 60.0])
    for lam in (0.3, 0.8):
        volts = [sensor.measure(x * 1e-3, 0.0, lam, rng)[0] for x in d]
        est, _ = estimate_albedo(
            volts, d + rng.normal(0, 0.2, d.shape), np.zeros(d.shape), PHYSICAL
        )
        assert est == pytest.approx(lam, rel=0.05)
    with pytest.raises(IrModelError):
        estimate_albedo([math.nan], [10.0], [0.0], PHYSICAL)


def test_calibrate_ir_command_writes_the_model_and_the_figure(tmp_path):
    out, png = tmp_path / "ir.yaml", tmp_path / "fig.png"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "geograsp_bringup.cli",
            "calibrate",
            "ir",
            "--out",
            str(out),
            "--plot",
            str(png),
            "--trials",
            "10",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert "linearised voltage" in run.stdout and "requirement" in run.stdout
    assert PolynomialIrModel.load(out).transform == "inverse-sqrt"
    assert png.stat().st_size > 10_000
    bad = subprocess.run(
        [sys.executable, "-m", "geograsp_bringup.cli", "calibrate", "albedo", "--albedos", "x"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode == 2 and "--albedos" in bad.stderr and "Traceback" not in bad.stderr


def test_ball_in_hand_localization_across_the_palm_axis():
    """Ball in hand localization across the palm axis.

    Pass: with the hand's three finger-pad sensors, a ball level with them is located across the
    palm axis to 0.05 mm from noisy readings (2 mV); 5 mm above them to within its reported 3
    sigma; the height along the axis is reported as unknown (1 m sigma); a ball pressing a finger
    (reading outside the model's range) is refused.
    """
    from geograsp_core.arm_model import load_arm_model
    from ir_proximity.hand_localization import BallInHandLocalizer
    from ir_proximity.ray_geometry import ray_sphere

    arm = load_arm_model()
    transforms = [s.transform for s in arm.hand.ir_sensors]
    loc = BallInHandLocalizer(transforms, 0.0508, PHYSICAL)
    sensor = IrSensorModel()
    rng = np.random.default_rng(5)

    def readings(centre):
        return [
            sensor.measure(*ray_sphere(T[:3, 3], T[:3, 2], centre, 0.0508), 1.0, rng)[0]
            for T in transforms
        ]

    grasp = arm.hand.grasp_point[:3, 3]
    for offset in ([0.0, 0.0, 0.0], [0.004, -0.003, 0.0], [-0.006, 0.002, 0.0]):
        true = grasp + np.array(offset)
        centre, cov = loc.locate(readings(true), grasp)
        assert np.all(np.abs(centre[:2] - true[:2]) < 5e-5)
        assert cov[2, 2] == pytest.approx(1.0)
    true = grasp + np.array([0.003, 0.002, 0.005])
    centre, cov = loc.locate(readings(true), grasp, height_sigma=0.01)
    assert np.all(np.abs(centre[:2] - true[:2]) <= 3 * np.sqrt(np.diag(cov)[:2]) + 1e-5)
    with pytest.raises(LocalizationError, match="outside the model"):
        loc.locate(readings(grasp + np.array([-0.02, 0.01, 0.0])), grasp)


def test_the_compiled_ball_localization_gives_the_python_solve():
    """The compiled ball localization gives the Python solve.

    Pass: for 50 noisy readings of balls around the grasp point, the compiled Gauss-Newton of the
    physical model (BallInHandLocalizer with the PhysicalIrModel) and the Python solve of the same
    law (the model behind a plain wrapper, which takes the generic path) find the same centre to
    1e-9 m and the same covariance to 1e-6 relative, and refuse the same readings with the same
    reason.
    """
    from geograsp_core.arm_model import load_arm_model
    from ir_proximity.hand_localization import BallInHandLocalizer
    from ir_proximity.ray_geometry import ray_sphere

    class SameLaw:
        """The physical model's law, not recognised as the physical model (the Python path)."""

        def __init__(self, model):
            self._model = model
            self.angle_range_deg = model.angle_range_deg
            self.distance_range_mm = model.distance_range_mm

        def voltage(self, distance_mm, alpha_deg, albedo=1.0):
            return self._model.voltage(distance_mm, alpha_deg, albedo)

    arm = load_arm_model()
    transforms = [s.transform for s in arm.hand.ir_sensors]
    compiled = BallInHandLocalizer(transforms, 0.0508, PHYSICAL)
    python = BallInHandLocalizer(transforms, 0.0508, SameLaw(PHYSICAL))
    sensor = IrSensorModel()
    rng = np.random.default_rng(11)
    grasp = arm.hand.grasp_point[:3, 3]
    located = 0
    for _ in range(50):
        true = grasp + rng.uniform([-0.012, -0.012, -0.01], [0.012, 0.012, 0.01])
        volts = [
            sensor.measure(*ray_sphere(T[:3, 3], T[:3, 2], true, 0.0508), 1.0, rng)[0]
            for T in transforms
        ]
        outcomes = []
        for localizer in (compiled, python):
            try:
                outcomes.append(localizer.locate(volts, grasp, height_sigma=0.01))
            except LocalizationError as exc:
                outcomes.append(str(exc))
        if isinstance(outcomes[0], str):
            assert outcomes[0] == outcomes[1]
            continue
        (c1, cov1), (c2, cov2) = outcomes
        assert np.allclose(c1, c2, atol=1e-9)
        assert np.allclose(cov1, cov2, rtol=1e-6, atol=1e-15)
        located += 1
    assert located >= 20
