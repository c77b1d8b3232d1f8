"""Follow ``/grasp/status`` from outside the controller (runner, tests).

States, result, contact errors.
"""

from __future__ import annotations

import math
import threading

from grasp_msgs.msg import GraspStatus
from rclpy.node import Node

from geograsp_ros import topics
from geograsp_ros.qos import LATCHED
from geograsp_ros.stamps import to_seconds

PREVIOUS = {
    value: name[len("STATE_"):]
    for name, value in vars(GraspStatus).items()
    if name.startswith("STATE_") and isinstance(value, int)
}
RESULT_NAMES = {
    GraspStatus.RESULT_PENDING: "PENDING",
    GraspStatus.RESULT_SUCCESS: "SUCCESS",
    GraspStatus.RESULT_FAILED: "FAILED",
    GraspStatus.RESULT_ABORTED: "ABORTED",
}


# every status of the run kept by the middleware for a late or slow reader (a transition is one
# message)
LATCHED_DEEP = LATCHED.__class__(
    history=LATCHED.history,
    depth=1000,
    reliability=LATCHED.reliability,
    durability=LATCHED.durability,
)


class StatusMonitor:
    def __init__(self, node: Node) -> None:
        self._lock = threading.Lock()
        self._states: list[str] = []
        self._transitions: list[tuple[float, str, str, str]] = []
        self._seen = 0
        self._last: GraspStatus | None = None
        self.messages = 0
        node.create_subscription(GraspStatus, topics.GRASP_STATUS, self._on_status, LATCHED_DEEP)

    def _on_status(self, msg: GraspStatus) -> None:
        with self._lock:
            self.messages += 1
            if not self._states or self._states[-1] != msg.state_name:
                self._states.append(msg.state_name)
            if msg.transitions > self._seen:
                # published once per transition (the controller's status right after it)
                self._seen = msg.transitions
                self._transitions.append(
                    (
                        to_seconds(msg.header.stamp),
                        PREVIOUS.get(msg.previous_state, "?"),
                        msg.state_name,
                        msg.reason,
                    )
                )
            self._last = msg

    def states(self) -> list[str]:
        with self._lock:
            return list(self._states)

    def transitions(self) -> list[tuple[float, str, str, str]]:
        """(time s, from, to, reason) of every transition seen, as the task recorded them."""
        with self._lock:
            return list(self._transitions)

    def last(self) -> GraspStatus | None:
        with self._lock:
            return self._last

    def result_name(self) -> str:
        last = self.last()
        return "NONE" if last is None else RESULT_NAMES.get(last.result, f"UNKNOWN_{last.result}")

    def contact(self) -> dict[str, float | None]:
        last = self.last()
        keys = (
            "contact_time",
            "position_error",
            "velocity_error",
            "acceleration_error",
            "orientation_error",
            "angular_velocity_error",
        )
        if last is None:
            return {k: None for k in keys}
        return {k: getattr(last, k) if math.isfinite(getattr(last, k)) else None for k in keys}
