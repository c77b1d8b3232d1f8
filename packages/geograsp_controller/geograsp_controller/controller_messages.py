"""The controller node's messages, built from the task and the estimator (ROS messages, no rclpy).

Each function fills one outgoing message, or reads one incoming, so that the node only takes,
schedules and publishes: ``/controller/desired_pose``, ``/controller/scene``,
``/controller/diagnostics``, ``/grasp/status``, and the pose inputs of a
``grasp_msgs/ObjectPoseFrame`` or a ``geometry_msgs/PoseStamped``. Frames: the robot's base;
stamps: ns of the robot's clock.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field

import numpy as np
from geometry_msgs.msg import PoseStamped
from grasp_msgs.msg import ControllerDiagnostics, GraspStatus
from visualization_msgs.msg import MarkerArray

from geograsp_core.surfaces import PlaneSurface
from geograsp_core.transforms import matrix_to_quaternion
from geograsp_ros import scene
from geograsp_ros.stamps import from_ns, to_ns

from .control_cycle import PoseInput
from .grasp_task import GraspTask, TaskState
from .pose_input import PoseStampedReader

BASE_FRAME = "base"
MAX_KEPT_CYCLE_TIMES = 2_000_000  # a run's cycle times kept for its percentiles (16 MB)


def frame_pose_inputs(frame) -> list[PoseInput]:
    """Return the pose inputs of an ObjectPoseFrame (OPTOTRAK, IR): one per sample."""
    return [
        PoseInput(
            to_ns(s.stamp),
            s.valid,
            (s.position.x, s.position.y, s.position.z),
            s.position_covariance,
            (
                (s.orientation.x, s.orientation.y, s.orientation.z, s.orientation.w)
                if s.orientation_valid
                else None
            ),
            s.pose_covariance if s.orientation_valid else None,
        )
        for s in frame.samples
    ]


def pose_stamped_inputs(reader: PoseStampedReader, stamp_ns: int, msg) -> list[PoseInput]:
    """Return the pose input of a motion-capture PoseStamped (none when ``reader`` refuses it)."""
    position, orientation = msg.pose.position, msg.pose.orientation
    pose = reader.read(
        stamp_ns,
        msg.header.frame_id,
        (position.x, position.y, position.z),
        (orientation.x, orientation.y, orientation.z, orientation.w),
    )
    return [] if pose is None else [pose]


def desired_pose_message(T: np.ndarray, stamp_ns: int) -> PoseStamped:
    """Return the desired grasp-point pose ``T`` (4x4, base frame) as a PoseStamped."""
    msg = PoseStamped()
    msg.header.stamp = from_ns(stamp_ns)
    msg.header.frame_id = BASE_FRAME
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = T[:3, 3].tolist()
    (
        msg.pose.orientation.x,
        msg.pose.orientation.y,
        msg.pose.orientation.z,
        msg.pose.orientation.w,
    ) = matrix_to_quaternion(T[:3, :3])
    return msg


def scene_message(
    scenario, estimate, desired: np.ndarray | None, state: int, stamp_ns: int
) -> MarkerArray:
    """Return /controller/scene: what the controller believes.

    The estimate (a sphere of the object's size) and its 3-sigma position ellipsoid (``estimate``:
    the estimator's (state, covariance) now, or None before it is initialised), the grasp surface
    near the estimate, the desired grasp-point pose ``desired`` (axes) and the task ``state``
    above the object.
    """
    markers = []
    centre = None
    if estimate is not None:
        state_now, covariance = estimate
        centre = state_now.position
        diameter = 2.0 * scenario.object.radius
        markers.append(
            scene.sphere("estimate", 0, BASE_FRAME, stamp_ns, centre, diameter, scene.ESTIMATE)
        )
        markers.append(
            scene.ellipsoid(
                "estimate", 1, BASE_FRAME, stamp_ns, centre, covariance, scene.COVARIANCE
            )
        )
    if centre is not None:
        near = centre
    else:
        near = desired[:3, 3] if desired is not None else np.zeros(3)
    surface = scenario.surface
    if isinstance(surface, PlaneSurface):
        markers.append(
            scene.plane(
                "surface",
                0,
                BASE_FRAME,
                stamp_ns,
                surface.normal,
                surface.closest_point(near),
                0.6,
                scene.SURFACE,
            )
        )
    else:
        markers.append(
            scene.sphere(
                "surface",
                0,
                BASE_FRAME,
                stamp_ns,
                surface.centre,
                2.0 * surface.radius,
                scene.SURFACE,
            )
        )
    if desired is not None:
        markers += scene.axes("desired", 0, BASE_FRAME, stamp_ns, desired)
    label_at = np.asarray(near) + (0.0, 0.0, 0.12)
    markers.append(
        scene.text("state", 0, BASE_FRAME, stamp_ns, label_at, TaskState(state).name)
    )
    return scene.scene(markers)


@dataclass
class CycleTimings:
    """The controller's cycle times and latencies, s (for diagnostics and the run's report)."""

    period: float  # s, the control period
    window: list[float] = field(default_factory=list)  # cycle times since the last diagnostics
    every: list[float] = field(default_factory=list)  # the run's cycle times
    last: float = 0.0  # s, the last cycle's compute time
    cycles: int = 0
    overruns: int = 0  # cycles that computed longer than the period
    latencies: list[float] = field(default_factory=list)  # sample stamp -> command (robot clock)
    transport: list[float] = field(default_factory=list)  # frame published -> command (wall)
    frame_ages: list[float] = field(default_factory=list)  # newest frame's age at cycle start

    def cycle_done(self, elapsed: float) -> bool:
        """Count a cycle that computed ``elapsed`` s; return whether it overran its period."""
        self.last = elapsed
        self.window.append(elapsed)
        if len(self.every) < MAX_KEPT_CYCLE_TIMES:
            self.every.append(elapsed)
        overran = elapsed > self.period
        self.overruns += overran
        return overran

    def take_window(self) -> tuple[float, float]:
        """Return (median, max) of the cycle times since the last call, s, and start anew."""
        window = self.window or [0.0]
        self.window = []
        return statistics.median(window), max(window)

    def summary(self) -> dict[str, dict[str, float]]:
        """Return the latencies' and cycle times' percentiles, ms, for the run's report."""
        return dict(
            latency_ms=percentiles(self.latencies),
            frame_to_command_ms=percentiles(self.transport),
            frame_age_at_cycle_ms=percentiles(self.frame_ages),
            cycle_ms=percentiles(self.every),
        )


def percentiles(values: list[float]) -> dict[str, float]:
    """p50, p99 and max of durations in s, as ms (empty dict when there are none)."""
    if not values:
        return {}
    arr = np.array(values) * 1e3
    return {
        "n": int(arr.size),
        "p50": round(float(np.percentile(arr, 50)), 4),
        "p99": round(float(np.percentile(arr, 99)), 4),
        "max": round(float(arr.max()), 4),
    }


def diagnostics_message(
    stamp_ns: int,
    sequence: int,
    timings: CycleTimings,
    cycle,
    controller_name: str,
    tracker_alive: bool,
    tracker_deadline_misses: int,
) -> ControllerDiagnostics:
    """Return the controller's diagnostics at ``stamp_ns``.

    ``cycle``: the :class:`~geograsp_controller.control_cycle.ControlCycle` (its estimator, input
    validator and task); the cycle-time window of ``timings`` starts anew.
    """
    estimator, validator = cycle.estimator, cycle.validator
    now = cycle.now
    msg = ControllerDiagnostics()
    msg.header.stamp = from_ns(stamp_ns)
    msg.header.frame_id = BASE_FRAME
    msg.sequence = sequence
    msg.period = timings.period
    msg.cycle_time = timings.last
    msg.cycle_time_median, msg.cycle_time_max = timings.take_window()
    msg.cycles = timings.cycles
    msg.overruns = timings.overruns
    msg.estimator_valid = estimator.initialized
    msg.inputs_rejected = validator.total_rejected
    reasons = sorted(validator.rejected.items())
    msg.rejection_reasons = [r for r, _ in reasons]
    msg.rejection_counts = [c for _, c in reasons]
    if estimator.initialized:
        state, cov = estimator.state_at(now)
        p, v, a = msg.object_position, msg.object_velocity, msg.object_acceleration
        p.x, p.y, p.z = state.position.tolist()
        v.x, v.y, v.z = state.velocity.tolist()
        a.x, a.y, a.z = state.acceleration.tolist()
        msg.object_position_covariance = cov.ravel().tolist()
    else:
        msg.object_position.x = msg.object_position.y = msg.object_position.z = float("nan")
        msg.object_position_covariance = [float("nan")] * 9
    msg.time_since_measurement = estimator.time_since_measurement(now)
    msg.tracker_alive = tracker_alive
    msg.tracker_deadline_misses = tracker_deadline_misses
    msg.controller_name = controller_name
    gains = cycle.task.grasp.gains
    if gains is not None and hasattr(gains, "named"):
        named = gains.named()
        msg.gain_names = list(named)
        msg.gain_values = list(named.values())
    return msg


def status_message(task: GraspTask, stamp_ns: int, transition: int | None = None) -> GraspStatus:
    """Return the task's status at ``stamp_ns``.

    With ``transition`` (an index into the task's transitions), the status right after that
    transition, so that a follower sees every transition even when one cycle makes several.
    """
    msg = GraspStatus()
    msg.header.stamp = from_ns(stamp_ns)
    if transition is None:
        state, reason, count = task.state, task.reason, len(task.transitions)
        previous = (
            task.transitions[-1].from_state if task.transitions else TaskState(task.state).name
        )
    else:
        change = task.transitions[transition]
        previous, reason = change.from_state, change.reason
        state, count = TaskState[change.to_state], transition + 1
    msg.state = int(state)
    msg.state_name = TaskState(state).name
    msg.previous_state = int(TaskState[previous])
    msg.reason = reason
    msg.transitions = count
    msg.result = int(task.result)
    contact = task.contact
    known = contact is not None
    nan = float("nan")
    msg.contact_time = contact.time if known else nan
    msg.position_error = contact.position_error if known else nan
    msg.velocity_error = contact.velocity_error if known else nan
    msg.acceleration_error = contact.acceleration_error if known else nan
    msg.orientation_error = contact.orientation_error if known else nan
    msg.angular_velocity_error = contact.angular_velocity_error if known else nan
    return msg
