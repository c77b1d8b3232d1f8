"""The packages build with colcon, and a node runs from its install space."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from geograsp_bringup.launch import node_environment, wait_for
from geograsp_ros.node_runtime import PARENT_PID_ENV

REPO = Path(__file__).resolve().parent.parent
COLCON = REPO / ".venv-colcon" / "bin" / "colcon"

pytestmark = pytest.mark.graph


def _install_env(install: Path) -> dict[str, str]:
    """Return the environment ``source install/setup.bash`` gives the ament_python packages.

    Their site-packages first on the path, their prefixes on AMENT_PREFIX_PATH (after the
    interfaces already in .venv).
    """
    prefixes = sorted(p for p in install.iterdir() if (p / "share").is_dir())
    site = [
        str(
            p
            / "lib"
            / f"python{sys.version_info.major}.{sys.version_info.minor}"
            / "site-packages"
        )
        for p in prefixes
    ]
    env = dict(os.environ)
    env.pop("GEOGRASP_CONFIG_DIR", None)
    env["PYTHONPATH"] = os.pathsep.join(site)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join([*(str(p) for p in prefixes), sys.prefix])
    return env


def test_colcon_builds_the_workspace_and_a_node_starts_from_its_install_space(tmp_path, domain):
    """Colcon builds the workspace and a node starts from its install space.

    Pass: `colcon build` of a workspace whose src links packages/ builds every ament_python package
    (the interfaces come from the environment, as an underlay would give them); from the install
    space, the packages import from it, the configuration is found in geograsp_core's share folder,
    and the recorder node starts from it, attaches the installed scenario and arm model, and stops
    cleanly.
    """
    assert COLCON.exists(), "colcon is missing: run python3 tools/setup_env.py"
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "geograsp").symlink_to(REPO / "packages")
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    build = subprocess.run(
        [str(COLCON), "build", "--packages-ignore", "grasp_msgs", "tf2_msgs"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=400,
    )
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    install = tmp_path / "install"
    for package in (
        "geograsp_core",
        "geograsp_ros",
        "sarcos_sim",
        "optotrak_bridge",
        "ir_proximity",
        "geograsp_controller",
        "geograsp_recorder",
        "geograsp_bringup",
        "geograsp_testing",
        "geograsp_evaluation",
    ):
        assert (install / package / "share" / package / "package.xml").is_file(), package
    env = _install_env(install)
    probe = subprocess.run(
        [
            sys.executable,
            "-c",
            (
                "import sarcos_sim, geograsp_core.config_paths as c; "
                "print(sarcos_sim.__file__); print(c.config_dir())"
            ),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
    )
    module, config = probe.stdout.split()
    assert (
        module.startswith(str(install))
        and Path(config) == install / "geograsp_core" / "share" / "geograsp_core" / "config"
    )
    scenario = Path(config) / "scenarios" / "parabola.yaml"
    env.update(
        {
            k: v
            for k, v in node_environment(domain).items()
            if k
            in (
                "ROS_DOMAIN_ID",
                "PYTHONUNBUFFERED",
                "RCUTILS_CONSOLE_OUTPUT_FORMAT",
                PARENT_PID_ENV,
            )
        }
    )
    node = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "geograsp_recorder.recorder_node",
            "--ros-args",
            "-p",
            f"scenario_file:={scenario}",
            "-p",
            f"output_dir:={tmp_path / 'bags'}",
            "-p",
            "bag_name:=installed",
        ],
        env=env,
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(node.stdout), daemon=True)
    reader.start()
    try:
        wait_for(lambda: any("recording to" in line for line in lines), timeout=90)
    finally:
        node.send_signal(signal.SIGINT)
        try:
            node.wait(10)
        except subprocess.TimeoutExpired:
            node.kill()
            node.wait()
        reader.join(5)
    text = "".join(lines)
    assert node.returncode == 0 and "recording to" in text, text[-2000:]
    from mcap.reader import make_reader

    with open(tmp_path / "bags" / "installed" / "installed.mcap", "rb") as f:
        attached = {a.name for a in make_reader(f).iter_attachments()}
    assert {"parabola.yaml", "sarcos_arm.yaml"} <= attached, attached
