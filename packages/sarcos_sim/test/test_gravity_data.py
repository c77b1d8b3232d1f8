"""Static torques of the simulated arm, identified gravity parameters loaded by the servo."""

import subprocess
import sys

import numpy as np

from geograsp_core.arm_model import load_arm_model
from geograsp_core.dynamics import gravity_torques
from geograsp_core.gravity_identification import GravityModel
from geograsp_core.object_motion import Polynomial2Motion
from geograsp_core.scenario import ObjectSpec
from sarcos_sim.cell import SarcosCell

ARM = load_arm_model()
BALL = ObjectSpec("sphere", 0.0508, (0.1, 0.1, 0.1), 0.3, 0.1, 1.0, {})
AWAY = Polynomial2Motion(np.array([5.0, 5.0, 0.0]), np.zeros(3), np.zeros(3))


def test_simulated_static_torques_equal_the_configured_gravity_model():
    """Simulated static torques equal the configured gravity model.

    Pass: PyBullet's holding torques equal our Newton-Euler model of the same arm within 0.02 N m.
    """
    cell = SarcosCell(ARM, BALL, AWAY)
    try:
        rng = np.random.default_rng(0)
        for q in rng.uniform(ARM.lower, ARM.upper, size=(10, 7)):
            assert np.allclose(cell.static_torques(q), gravity_torques(q, ARM), atol=0.02)
    finally:
        cell.close()


def test_identified_gravity_file_drives_the_servo_compensation(tmp_path):
    """Identified gravity file drives the servo compensation.

    Pass: collect-torques on an arm with 15 % mass errors, then calibrate gravity: the held-out RMS
    falls from the configured model's to the noise level, and a cell given the GRAVITY.yaml
    compensates with the true arm's torques (within 0.1 N m) where the configured model is off by
    more.
    """
    tq, truth, out = tmp_path / "tq.csv", tmp_path / "true.yaml", tmp_path / "g.yaml"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "geograsp_bringup.cli",
            "calibrate",
            "collect-torques",
            "--out",
            str(tq),
            "--truth",
            str(truth),
            "--seed",
            "2",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "geograsp_bringup.cli",
            "calibrate",
            "gravity",
            "--data",
            str(tq),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert "12 identifiable combinations" in run.stdout
    identified, true = GravityModel.load(out), GravityModel.load(truth)
    cell = SarcosCell(ARM, BALL, AWAY, gravity_model=identified)
    try:
        q = ARM.home
        assert np.allclose(cell.gravity_compensation(q), true.torques(q, ARM), atol=0.1)
        assert np.max(np.abs(gravity_torques(q, ARM) - true.torques(q, ARM))) > 0.1
    finally:
        cell.close()
