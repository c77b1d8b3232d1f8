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


def _cli(capsys, *args) -> tuple[int, str, str]:
    from geograsp_bringup.cli import main

    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_a_planned_collection_is_better_observed_and_calibrates_beside_the_truth(
    tmp_path, capsys
):
    """A planned collection is better observed and calibrates beside the truth.

    Pass: `collect --plan` chooses 50 of 400 visible poses whose scaled Jacobian has a larger
    smallest singular value and a smaller condition number than a random 50, saying its
    progress on stderr as it searches (the drawing, each tenth of the choice, each exchange
    pass), writes them
    (q1..q7, within the joint limits), and records at them; `calibrate kinematics --truth`
    converges (exit 0, held out under 0.35 mm) and prints every estimated parameter beside
    the true one, joint 3's offset within 0.01 deg of it.
    """
    import re

    from geograsp_core.arm_model import load_arm_model
    from geograsp_core.numeric_csv import read_columns

    meas, truth, poses = tmp_path / "meas.csv", tmp_path / "true.yaml", tmp_path / "poses.csv"
    code, out, err = _cli(
        capsys, "calibrate", "collect", "--out", str(meas), "--rows", "50", "--plan",
        "--candidates", "400", "--poses-out", str(poses), "--truth", str(truth), "--seed", "3",
    )  # fmt: skip
    assert code == 0, err
    found = re.search(
        r"smallest singular value (\S+) \(random poses: (\S+)\), condition number (\d+) "
        r"\(random: (\d+)\)",
        out,
    )
    assert found, out
    progress = [line for line in err.splitlines() if line.startswith("calibrate collect: ")]
    assert "drawing 400 random poses" in progress[0], err
    assert sum("greedy choice" in line for line in progress) == 10, err
    assert "greedy choice: 50 of 50 poses" in err and "exchange pass 1 of at most 3" in err
    planned_s, random_s, planned_k, random_k = (float(v) for v in found.groups())
    assert planned_s > random_s and planned_k < random_k
    arm = load_arm_model()
    q = read_columns(poses, [f"q{i}" for i in range(1, 8)], ValueError)
    assert q.shape == (50, 7) and np.all(q >= arm.lower) and np.all(q <= arm.upper)
    calib = tmp_path / "calib.yaml"
    code, out, err = _cli(
        capsys, "calibrate", "kinematics", "--data", str(meas), "--out", str(calib),
        "--truth", str(truth),
    )  # fmt: skip
    assert code == 0, err
    report = yaml.safe_load(calib.read_text())["report"]
    assert report["converged"] is True and report["holdout_rms_m"]["calibrated"] < 3.5e-4
    row = next(line for line in out.splitlines() if line.strip().startswith("joint3.offset"))
    assert abs(float(row.split()[-2])) < 0.01, row  # error column, deg
    assert sum(line.strip().startswith("joint") for line in out.splitlines()) >= 30


def test_calibrate_kinematics_exits_1_and_marks_a_fit_that_did_not_converge(tmp_path, capsys):
    """Calibrate kinematics exits 1 and marks a fit that did not converge.

    Pass: on data measured with 1 mm noise but calibrated as 0.1 mm data, `calibrate kinematics`
    says on stderr that the fit did not converge (its inlier RMS is above three noise floors),
    exits 1, and writes CALIB.yaml anyway with ``converged: false`` and loadable parameters.
    """
    meas, calib = tmp_path / "meas.csv", tmp_path / "calib.yaml"
    code, _, err = _cli(
        capsys, "calibrate", "collect", "--out", str(meas), "--rows", "60", "--noise", "1e-3"
    )
    assert code == 0, err
    code, out, err = _cli(
        capsys, "calibrate", "kinematics", "--data", str(meas), "--out", str(calib),
        "--starts", "2",
    )  # fmt: skip
    assert code == 1, out + err
    assert "did not converge" in err and "marked converged: false" in err
    assert yaml.safe_load(calib.read_text())["report"]["converged"] is False
    KinematicParameters.load(calib)
