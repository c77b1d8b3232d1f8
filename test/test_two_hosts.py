"""Runs on two hosts, and nobody else's nodes: two network namespaces joined by a veth pair.

Each namespace stands for a host: its own network stack and addresses, its own ``TMPDIR`` (so its
own domain leases). Only the two namespaces' addresses are used. The stranger on "host A" is a
default-configured ROS 2 node (discovery on the whole subnet) that publishes a latched e-stop on
the run's domain, with shared memory off, as a node on another machine would.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.graph

REPO = Path(__file__).resolve().parent.parent
DOMAIN = 42  # the docs' domain: the namespaces are isolated from this machine's own runs
DURATION = ["--duration", "2.5", "--seed", "1", "--quiet"]
REMOTE_HOST_ENV = {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}  # no shared memory across "hosts"

STRANGER = textwrap.dedent(
    """
    import time, rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Bool
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    rclpy.init()
    node = rclpy.create_node("stranger")
    node.create_publisher(Bool, "/estop", latched).publish(Bool(data=True))
    print("publishing", flush=True)
    while True:
        rclpy.spin_once(node, timeout_sec=0.5)
    """
)
LISTENER = textwrap.dedent(
    """
    import sys, time, rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Bool
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    rclpy.init()
    node = rclpy.create_node("listener")
    heard = []
    node.create_subscription(Bool, "/estop", heard.append, latched)
    end = time.monotonic() + float(sys.argv[1])
    while not heard and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    print("heard" if heard else "silent", flush=True)
    """
)


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=30)


class Host:
    """One network namespace with one end of the veth pair."""

    def __init__(self, name: str, address: str, tmp: Path) -> None:
        self.name, self.address, self.tmp = name, address, tmp
        tmp.mkdir(parents=True, exist_ok=True)

    def env(self, **extra: str) -> dict[str, str]:
        env = dict(os.environ, TMPDIR=str(self.tmp), ROS_DOMAIN_ID=str(DOMAIN), **extra)
        for name in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS"):
            env.pop(name, None)  # the ROS 2 defaults, as on a host nobody configured
        return env

    def popen(self, cmd: list[str], **extra: str) -> subprocess.Popen:
        return subprocess.Popen(
            ["ip", "netns", "exec", self.name, *cmd],
            env=self.env(**extra),
            cwd=REPO,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            text=True,
        )

    def run(self, cmd: list[str], timeout: float, **extra: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            ["ip", "netns", "exec", self.name, *cmd],
            env=self.env(**extra),
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=timeout,
            stdin=subprocess.DEVNULL,
        )


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    """Hosts A and B: two network namespaces on one veth pair (10.231.N.1 and .2)."""
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("network namespaces need root and iproute2's ip")
    tag = os.getpid() % 10000
    subnet = f"10.231.{os.getpid() % 250}"
    root = tmp_path_factory.mktemp("hosts")
    a = Host(f"geograsp-a{tag}", f"{subnet}.1", root / "a")
    b = Host(f"geograsp-b{tag}", f"{subnet}.2", root / "b")
    veth = (f"gga{tag}", f"ggb{tag}")
    try:
        for host in (a, b):
            _ip("netns", "add", host.name)
        _ip("link", "add", veth[0], "type", "veth", "peer", "name", veth[1])
        for host, dev in zip((a, b), veth):
            _ip("link", "set", dev, "netns", host.name)
            _ip("-n", host.name, "addr", "add", f"{host.address}/24", "dev", dev)
            _ip("-n", host.name, "link", "set", "lo", "up")
            _ip("-n", host.name, "link", "set", dev, "up")
            # multicast (the subnet discovery of a default-configured node) leaves over the pair
            _ip("-n", host.name, "route", "add", "224.0.0.0/4", "dev", dev)
        yield a, b
    finally:
        for host in (a, b):
            pids = subprocess.run(
                ["ip", "netns", "pids", host.name], capture_output=True, text=True
            ).stdout.split()
            for pid in pids:
                try:
                    os.kill(int(pid), 9)
                except ProcessLookupError:
                    pass
            subprocess.run(["ip", "netns", "del", host.name], capture_output=True)


def _report(folder: Path, result: subprocess.CompletedProcess) -> dict:
    report = folder / "report.json"
    assert report.exists(), result.stdout[-3000:] + result.stderr[-2000:]
    return json.loads(report.read_text())


def _estop_messages(mcap: str) -> int:
    from mcap.reader import make_reader

    with open(mcap, "rb") as f:
        return sum(1 for _ in make_reader(f).iter_messages(topics=["/estop"]))


@pytest.fixture(scope="module")
def single_host_run(hosts, tmp_path_factory) -> dict:
    """On host B, a one-host run of the default scenario while a stranger on host A e-stops."""
    a, b = hosts
    stranger = a.popen([sys.executable, "-c", STRANGER], **REMOTE_HOST_ENV)
    try:
        assert stranger.stdout.readline().strip() == "publishing"
        control = b.run([sys.executable, "-c", LISTENER, "30"], timeout=60)
        folder = tmp_path_factory.mktemp("single")
        result = b.run(
            [sys.executable, "run.py", "--domain-id", str(DOMAIN), *DURATION]
            + ["--record", str(folder / "rec"), "--report", str(folder / "report.json")],
            timeout=300,
        )
    finally:
        stranger.kill()
        stranger.wait()
    data = _report(folder, result)
    data.update(control=control.stdout.strip(), returncode=result.returncode)
    data["output"] = result.stdout + result.stderr
    return data


def test_a_one_host_run_never_hears_a_stranger_on_its_domain(single_host_run):
    """A one-host run never hears a stranger on its domain.

    Pass: a default-configured node on host B hears host A's latched /estop (the network carries
    it), while a run on host B on the same domain grasps (exit 0, no e-stop among its transitions)
    and its recording holds no /estop message.
    """
    data = single_host_run
    assert data["control"] == "heard", "the stranger is not reachable: the test proves nothing"
    assert data["returncode"] == 0, data["output"][-3000:]
    assert data["result"] == "SUCCESS"
    assert all("ESTOP" not in str(t) for t in data["transitions"]), data["transitions"]
    assert _estop_messages(data["mcap"]) == 0


def _documented_commands() -> list[str]:
    """Return the two-host commands of docs/running.md, host B's first."""
    text = (REPO / "docs" / "running.md").read_text()
    section = text.split("**Two hosts.**", 1)[1]
    block = re.search(r"```bash\n(.*?)```", section, re.S).group(1)
    return [line for line in block.splitlines() if line.startswith("./run.py")]


def test_a_run_split_over_two_hosts_as_documented_records_what_one_host_records(
    hosts, single_host_run, tmp_path
):
    """A run split over two hosts as documented records what one host records.

    Pass: docs/running.md's two commands, run on host B (controller, recorder) and host A (the
    cell) with each other's address, both exit 0; host B's recording has the same payloads on
    /sarcos/joint_command, /optotrak/object_pose, /ir/proximity and /grasp/status, and its report
    the same transitions, as the one-host run of the same seed.
    """
    import importlib.util

    a, b = hosts
    command_b, command_a = _documented_commands()
    assert "HOST_A" in command_b and "HOST_B" in command_a
    on_b = command_b.replace("HOST_A", a.address).split()[1:]
    on_a = command_a.replace("HOST_B", b.address).split()[1:]
    report = tmp_path / "report.json"
    host_b = b.popen(
        [sys.executable, "run.py", *on_b, *DURATION]
        + ["--record", str(tmp_path / "rec"), "--report", str(report)],
        **REMOTE_HOST_ENV,
    )
    try:
        out = _read_until_waiting(host_b, time.monotonic() + 120)
        assert "waiting for the simulator" in out, out
        host_a = a.run([sys.executable, "run.py", *on_a, *DURATION], 300, **REMOTE_HOST_ENV)
        rest = host_b.communicate(timeout=120)[0]
    finally:
        if host_b.poll() is None:
            host_b.kill()
            host_b.wait()
    assert host_a.returncode == 0, host_a.stdout[-3000:] + host_a.stderr[-2000:]
    assert host_b.returncode == 0, out + rest
    split = json.loads(report.read_text())
    spec = importlib.util.spec_from_file_location("repeat_runs", REPO / "bench" / "repeat_runs.py")
    repeat = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(repeat)
    one_host = repeat.payload_hashes(Path(single_host_run["mcap"]))
    assert repeat.payload_hashes(Path(split["mcap"])) == one_host
    assert split["transitions"] == single_host_run["transitions"]


def _read_until_waiting(proc: subprocess.Popen, deadline: float) -> str:
    """Host B's output up to its line that it waits for the simulator (or its end)."""
    lines = []
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if "waiting for the simulator" in line:
            break
    return "".join(lines)


def test_fast_dds_reads_the_runs_profile_without_an_error():
    """Fast DDS reads the run's profile without an error.

    Pass: a node started as the launcher starts nodes loads fastdds_profile.xml, and Fast DDS's
    XML parser reports nothing (a profile it cannot parse would be reported and ignored).
    """
    from geograsp_bringup.launch import node_environment
    from geograsp_testing.testing import IsolatedDomain

    domain = IsolatedDomain()
    try:
        env = node_environment(domain.domain_id)
        code = "import rclpy; rclpy.init(); rclpy.create_node('probe').destroy_node(); print('up')"
        result = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60
        )
    finally:
        domain.release()
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"].endswith("fastdds_profile.xml")
    assert result.returncode == 0 and "up" in result.stdout, result.stdout + result.stderr
    assert "XMLPARSER" not in result.stdout + result.stderr, result.stdout + result.stderr


def test_peers_are_resolved_to_addresses_and_a_bad_one_is_refused_before_anything_starts():
    """Peers are resolved to addresses and a bad one is refused before anything starts.

    Pass: addresses are kept (duplicates dropped, order kept) and a host name becomes its address;
    without peers discovery stays on this machine and an inherited ROS_STATIC_PEERS is cleared;
    the run's Fast DDS profile is named unless the user names their own;
    `run.py --peers` with a name that does not resolve, or with nothing, exits 2 naming it and
    starts no node.
    """
    from geograsp_bringup.discovery import PeerError, discovery_environment, resolve_peers
    from geograsp_bringup.launch import run_runner

    assert resolve_peers("10.0.0.2, 10.0.0.3,10.0.0.2") == ("10.0.0.2", "10.0.0.3")
    assert resolve_peers("localhost")[0] in ("127.0.0.1", "::1")
    environment = discovery_environment()
    profile = Path(environment.pop("FASTRTPS_DEFAULT_PROFILES_FILE"))
    assert environment == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_STATIC_PEERS": ""}
    assert "<leaseAnnouncement>" in profile.read_text()  # the run's Fast DDS profile
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", "/lab/own_profile.xml")
        assert discovery_environment()["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/lab/own_profile.xml"
    assert discovery_environment(("10.0.0.2", "10.0.0.3"))["ROS_STATIC_PEERS"] == (
        "10.0.0.2;10.0.0.3"
    )
    for text, words in (("no-such-host.invalid", "does not resolve"), (" , ", "no peer named")):
        with pytest.raises(PeerError, match=words):
            resolve_peers(text)
        result = run_runner(["--peers", text, "--duration", "1"], timeout=60)
        assert result.returncode == 2, result.output
        assert words in result.output and "started" not in result.output
