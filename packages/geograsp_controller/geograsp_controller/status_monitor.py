"""Follow ``/grasp/status`` from outside the controller (runner, tests): states, result, contact errors."""
from __future__ import annotations

import math
import threading

from grasp_msgs.msg import GraspStatus
from rclpy.node import Node

from .qos import LATCHED

RESULT_NAMES = {GraspStatus.RESULT_PENDING: "PENDING", GraspStatus.RESULT_SUCCESS: "SUCCESS",
                GraspStatus.RESULT_FAILED: "FAILED", GraspStatus.RESULT_ABORTED: "ABORTED"}


class StatusMonitor:
    def __init__(self, node: Node) -> None:
        self._lock = threading.Lock()
        self._states: list[str] = []
        self._last: GraspStatus | None = None
        self.messages = 0
        node.create_subscription(GraspStatus, "/grasp/status", self._on_status, LATCHED)

    def _on_status(self, msg: GraspStatus) -> None:
        with self._lock:
            self.messages += 1
            if not self._states or self._states[-1] != msg.state_name:
                self._states.append(msg.state_name)
            self._last = msg

    def states(self) -> list[str]:
        with self._lock:
            return list(self._states)

    def last(self) -> GraspStatus | None:
        with self._lock:
            return self._last

    def result_name(self) -> str:
        last = self.last()
        return "NONE" if last is None else RESULT_NAMES.get(last.result, f"UNKNOWN_{last.result}")

    def contact(self) -> dict[str, float | None]:
        last = self.last()
        keys = ("contact_time", "position_error", "velocity_error", "acceleration_error")
        if last is None:
            return {k: None for k in keys}
        return {k: (getattr(last, k) if math.isfinite(getattr(last, k)) else None) for k in keys}
