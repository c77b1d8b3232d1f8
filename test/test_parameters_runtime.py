"""Parameters at runtime over the ROS parameter services (#10 item 6, #5).

Bad values are refused with a reason and the old value kept; read-only ones cannot change; a
malformed scenario fails before anything moves.
"""

from __future__ import annotations

import math
import time

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters

pytestmark = pytest.mark.graph


def _call(probe, srv_type, name: str, request, timeout: float = 10.0, attempts: int = 3):
    """Call a service and return its response; a request whose answer was lost is sent again.

    Fast DDS drops a response when the client's response reader has not matched yet (the server
    waits 100 ms for it: "failed to send response (timeout)"), which a client created just before
    its first call can meet; parameter gets and sets are idempotent, so asking again is safe.
    """
    clients = probe.__dict__.setdefault("service_clients", {})
    if name not in clients:  # one client per service and probe: only its first call meets the race
        clients[name] = probe.node.create_client(srv_type, name)
    client = clients[name]
    assert client.wait_for_service(timeout_sec=30), f"no service {name}"
    for _ in range(attempts):
        future = client.call_async(request)
        deadline = time.monotonic() + timeout / attempts
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)  # the probe's own thread spins the node
        if future.done():
            return future.result()
        client.remove_pending_request(future)
    raise AssertionError(f"{name} did not answer {attempts} requests within {timeout} s")


def _set(probe, name: str, value) -> tuple[bool, str]:
    param = Parameter(name=name)
    if isinstance(value, str):
        param.value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    elif isinstance(value, bool):
        param.value = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    else:
        param.value = ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=float(value)
        )
    result = _call(
        probe,
        SetParameters,
        "/geograsp_controller/set_parameters",
        SetParameters.Request(parameters=[param]),
    ).results[0]
    return result.successful, result.reason


def _get(probe, name: str) -> float:
    values = _call(
        probe,
        GetParameters,
        "/geograsp_controller/get_parameters",
        GetParameters.Request(names=[name]),
    )
    return values.values[0].double_value


def test_runtime_parameter_changes_are_checked(probe, graph, scenario_file):
    """Runtime parameter changes are checked.

    Pass: lost_timeout (tunable, 0.005-10 s) refuses NaN, inf, out-of-range and a string, each with
    a reason, and keeps 0.25; accepts 0.3; the read-only control_rate refuses any change; the node
    exits 0.
    """
    graph.start("geograsp_controller", scenario_file=scenario_file)
    for bad in (math.nan, math.inf, -1.0, 100.0, "soon"):
        ok, reason = _set(probe, "lost_timeout", bad)
        assert not ok and reason, (bad, reason)
        assert _get(probe, "lost_timeout") == pytest.approx(0.25)
    ok, _ = _set(probe, "lost_timeout", 0.3)
    assert ok and _get(probe, "lost_timeout") == pytest.approx(0.3)
    ok, reason = _set(probe, "control_rate", 500.0)
    assert not ok and "read-only" in reason.lower()
    assert _get(probe, "control_rate") == pytest.approx(250.0)


def test_a_parameter_the_node_lacks_is_refused_naming_the_nearest():
    """A parameter the node lacks is refused naming the nearest.

    Pass: a node given `contrl_rate` (as `--param geograsp_controller:contrl_rate=1000` does)
    refuses to start with a ParameterError naming it and suggesting control_rate (it ran with the
    default and exited 0); ROS's own use_sim_time is taken.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter as RclpyParameter

    from geograsp_ros.parameters import ParameterError, ParamSpec, declare_parameters

    specs = [ParamSpec("control_rate", 250.0, "cycles per second", "Hz", 1.0, 5000.0)]
    context = Context()
    rclpy.init(context=context, domain_id=231)
    try:
        for overrides, refused in (
            ([RclpyParameter("contrl_rate", value=1000.0)], True),
            ([RclpyParameter("use_sim_time", value=True)], False),
        ):
            node = Node("probe", context=context, parameter_overrides=overrides)
            try:
                if refused:
                    with pytest.raises(ParameterError, match="did you mean 'control_rate'"):
                        declare_parameters(node, specs)
                else:
                    assert declare_parameters(node, specs) == {"control_rate": 250.0}
            finally:
                node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
