"""The whole kinematic calibration loop on simulated data.

Collect, calibrate, compare with the truth.
"""

import subprocess
import sys

import numpy as np
import yaml

from geograsp_core.kinematic_calibration import KinematicParameters, read_measurements


def _geograsp(*args, timeout=120):
    return subprocess.run(
        [sys.executable, "-m", "geograsp_bringup.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_collect_then_calibrate_recovers_the_miscalibrated_arm(tmp_path):
    """Collect then calibrate recovers the miscalibrated arm.

    Pass: `geograsp calibrate collect` writes MEAS.csv of visible poses only and the true
    parameters; `geograsp calibrate kinematics` on it reaches a held-out marker RMS under 0.35 mm
    (0.1 mm noise per axis) from a nominal that is metres off, and its calibrated model predicts
    fresh poses of the true arm within 0.5 mm.
    """
    meas, truth, calib = tmp_path / "meas.csv", tmp_path / "true.yaml", tmp_path / "calib.yaml"
    run = _geograsp(
        "calibrate",
        "collect",
        "--out",
        str(meas),
        "--rows",
        "120",
        "--seed",
        "5",
        "--truth",
        str(truth),
    )
    assert run.returncode == 0, run.stderr
    assert "skipped: marker hidden by the arm" in run.stdout
    C, M = read_measurements(meas)
    assert C.shape == (120, 7)
    assert np.all(C[:, :5] == np.round(C[:, :5]))  # encoder counts are integers
    run = _geograsp("calibrate", "kinematics", "--data", str(meas), "--out", str(calib))
    assert run.returncode == 0, run.stderr
    report = yaml.safe_load(calib.read_text())["report"]
    assert report["holdout_rms_m"]["nominal"] > 1.0
    assert report["holdout_rms_m"]["calibrated"] < 3.5e-4
    assert "joint1.offset" in report["not_individually_identifiable"]
    true, fitted = KinematicParameters.load(truth), KinematicParameters.load(calib)
    rng = np.random.default_rng(9)
    from geograsp_core.arm_model import load_arm_model

    arm = load_arm_model()
    theta = rng.uniform(arm.lower, arm.upper, size=(50, 7))
    C_new = (theta - true.offset) / true.gain
    err = np.linalg.norm(true.marker_positions(C_new) - fitted.marker_positions(C_new), axis=1)
    assert np.sqrt(np.mean(err**2)) < 5e-4


def test_calibrate_kinematics_reports_bad_files_in_one_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("c1,c2,c3,c4,c5,c6,c7,mx,my,mz\n1,2,3,4,5,6,7,nan,0,0\n")
    run = _geograsp(
        "calibrate", "kinematics", "--data", str(bad), "--out", str(tmp_path / "c.yaml")
    )
    assert run.returncode == 2
    assert "row 2: NaN or inf" in run.stderr and "Traceback" not in run.stderr
