"""The README's set-up: .venv holds ROS 2 Jazzy and grasp_msgs.

A second set-up has nothing to do.
"""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def _load_setup_env():
    """tools/setup_env.py as a module (tools/ is not a package)."""
    spec = importlib.util.spec_from_file_location("setup_env", REPO / "tools" / "setup_env.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


setup_env = _load_setup_env()


def test_interfaces_import_with_an_empty_environment():
    """Interfaces import with an empty environment.

    Pass: `.venv/bin/python -c "import rclpy, grasp_msgs.msg"` works with nothing sourced (env -i).
    """
    result = subprocess.run(
        [
            "env",
            "-i",
            str(setup_env.VENV_PYTHON),
            "-c",
            "import rclpy, grasp_msgs.msg; print(grasp_msgs.msg.GraspStatus.STATE_DYNAMIC_GRASP)",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "4"


def test_second_setup_has_nothing_to_do():
    """Second setup has nothing to do.

    Pass: after the suite's own set-up, every step's inputs are unchanged, so a re-run does no
    work.
    """
    assert setup_env.pending_steps() == []
    result = subprocess.run(
        [sys.executable, str(REPO / "tools" / "setup_env.py"), "--check"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0 and "up to date" in result.stdout


def test_missing_build_tools_name_the_debian_packages(monkeypatch):
    """Missing build tools name the debian packages.

    Pass: without cmake (and not root), set-up fails with the apt-get line naming the packages.
    """
    monkeypatch.setattr(
        setup_env.shutil, "which", lambda tool: None if tool == "cmake" else "/usr/bin/" + tool
    )
    monkeypatch.setattr(setup_env.os, "geteuid", lambda: 1000)
    try:
        setup_env.ensure_system_tools(quiet=True)
    except setup_env.SetupError as exc:
        assert "apt-get install cmake" in str(exc)
    else:
        raise AssertionError("missing cmake was not reported")


def test_msg_fields_document_units_or_meaning():
    """Msg fields document units or meaning.

    Pass: every field of every grasp_msgs message has a comment on its line or in the comment block
    that heads its group of fields (no blank line in between).
    """
    for msg in sorted((REPO / "packages" / "grasp_msgs" / "msg").glob("*.msg")):
        lines = msg.read_text().splitlines()
        for i, line in enumerate(lines):
            body = line.split("#", 1)[0].strip()
            if not body or "=" in body:
                continue
            j = i - 1
            while j >= 0 and lines[j].strip() and not lines[j].strip().startswith("#"):
                j -= 1
            commented = "#" in line or (j >= 0 and lines[j].strip().startswith("#"))
            assert commented, f"{msg.name}: field '{body}' has no comment"


def test_the_geograsp_command_runs_from_the_clone_with_the_system_python(tmp_path):
    """The geograsp command runs from the clone with the system python.

    Pass: `./geograsp --help` started by the system python3 (outside .venv) re-executes itself in
    .venv and prints the command's usage and nothing else (no `pybullet build time` banner on
    either stream); a bad option exits 2 with the reason.
    """
    system = shutil.which("python3", path="/usr/local/bin:/usr/bin:/bin") or "python3"
    ok = subprocess.run(
        [system, str(REPO / "geograsp"), "--help"], capture_output=True, text=True, timeout=120
    )
    assert ok.returncode == 0 and "usage: geograsp" in ok.stdout, ok.stdout + ok.stderr
    assert "build time" not in ok.stdout + ok.stderr, ok.stdout + ok.stderr
    bad = subprocess.run(
        [system, str(REPO / "geograsp"), "evaluate", "--trials", "1", "--families", "nope"]
        + ["--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2 and "nope" in bad.stderr, bad.stdout + bad.stderr
