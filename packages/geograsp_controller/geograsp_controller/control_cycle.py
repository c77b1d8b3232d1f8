"""One control cycle of the cell without ROS: sensor inputs in, joint setpoint out.

:class:`ControlCycle` is the unit both the controller node and the in-process trial of ``geograsp
evaluate`` call once per control period, so the two cannot drift apart. Each cycle, at the cycle's
time:

1. **Input checks** (:class:`~geograsp_core.input_validation.InputValidator`): the joint state,
   every OPTOTRAK sample and every IR fix; a refused input is counted by reason and never reaches
   the estimator or the setpoint.
2. **Estimator updates**, in stamp order: the OPTOTRAK samples, and the IR fixes merged among them;
   the orientations of the samples whose markers fixed it update the rotation filter
   (:class:`~geograsp_controller.rotation_filter.RotationFilter`).
   An IR fix newer than the newest OPTOTRAK sample (valid or not: the tracker's time coverage)
   waits for the OPTOTRAK stream to pass its stamp, so every measurement is fused in time order
   whatever the two sensors' latencies (one that waits longer than ``IR_MAX_HOLD`` is fused anyway,
   carried forward).
3. **The task step** (:class:`~geograsp_controller.grasp_task.GraspTask`): the state machine, the
   catch controller and IK.

Inputs are plain values (:class:`PoseInput`, :class:`JointStateInput`): the node converts messages,
the trial passes the sensor models' outputs. Times are integer ns of the robot's clock.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from geograsp_core.arm_model import ArmModel
from geograsp_core.input_validation import InputValidator
from geograsp_core.sim_clock import seconds
from geograsp_core.surfaces import Approach, GraspSurface
from geograsp_core.transforms import quaternion_to_matrix

from .grasp_task import GraspTask, TaskConfig, TaskOutput
from .object_estimator import EstimatorConfig, ObjectEstimator
from .rotation_filter import RotationFilter, RotationFilterConfig

CONTROL_RATE = 250.0  # Hz: the default rate of the control cycle (the thesis ran 100 Hz)

IR_MAX_LAG = 0.02  # s: an IR fix up to this much older than the filter is carried forward to it
IR_MAX_HOLD_NS = 20_000_000  # ns an IR fix may wait for the OPTOTRAK stream to pass its stamp


@dataclass(frozen=True)
class PoseInput:
    """One object-centre measurement (an OPTOTRAK sample or an IR fix)."""

    stamp_ns: int
    valid: bool
    position: tuple[float, float, float]  # m, base frame
    covariance: Sequence[float]  # 9 values, row-major, m^2
    # the body's orientation from the markers' rigid fit: unit quaternion (x, y, z, w) of the
    # object frame in the base frame, None when the markers did not fix it
    orientation: tuple[float, float, float, float] | None = None
    pose_covariance: Sequence[float] | None = None  # 36 values over (x, y, z, rx, ry, rz)


@dataclass(frozen=True)
class JointStateInput:
    names: Sequence[str]
    position: Sequence[float]  # rad
    velocity: Sequence[float]  # rad/s (may be empty: zero)


@dataclass(frozen=True)
class JointCommandOutput:
    """A cycle's command as the simulator takes it (trajectory_msgs/JointTrajectory, one point).

    The arm's joints, then the fingers (targets open or closed; their velocities and accelerations
    0).
    """

    names: tuple[str, ...]
    positions: tuple[float, ...]
    velocities: tuple[float, ...]
    accelerations: tuple[float, ...]


def joint_command(out: TaskOutput, arm: ArmModel) -> JointCommandOutput:
    """Return the command of a cycle's output: the arm setpoint and the fingers, in one message.

    So the simulator applies both at the same step.
    """
    n = len(arm.hand.finger_joint_names)
    return JointCommandOutput(
        tuple(arm.joint_names) + tuple(arm.hand.finger_joint_names),
        tuple(out.q.tolist()) + (out.finger_angle,) * n,
        tuple(out.qd.tolist()) + (out.finger_speed,) * n,
        tuple(out.qdd.tolist()) + (0.0,) * n,
    )


class ControlCycle:
    def __init__(
        self,
        arm: ArmModel,
        surface: GraspSurface,
        task_config: TaskConfig | None = None,
        estimator_config: EstimatorConfig | None = None,
        period: float = 0.004,
        fuse_ir: bool = True,
        grasp_frame: np.ndarray | None = None,
        grasp_symmetry: int = 1,
        approach: Approach | None = None,
        home: np.ndarray | None = None,
    ) -> None:
        """Build the cycle of one scenario's task.

        ``grasp_frame`` and ``grasp_symmetry`` of its body, ``approach`` of its grasp surface
        (None: the surface rests), ``home`` the arm's pose to wait in (rad; None: the arm's).
        """
        self.arm = arm
        self.validator = InputValidator()
        estimator_config = estimator_config or EstimatorConfig()
        self.estimator = ObjectEstimator(estimator_config)
        self.rotation = RotationFilter(
            RotationFilterConfig(jerk_sigma=estimator_config.rotation_jerk_sigma)
        )
        self.task = GraspTask(
            arm,
            surface,
            task_config or TaskConfig(),
            period=period,
            grasp_frame=grasp_frame,
            grasp_symmetry=grasp_symmetry,
            approach=approach,
            home=home,
        )
        # the IR model localizes a ball: a body held at a grasp frame is tracked by its markers
        self.fuse_ir = fuse_ir and grasp_frame is None
        self.q: np.ndarray | None = None
        self.qd: np.ndarray | None = None
        self.now: float = 0.0
        self.ir_fused = 0
        self.newest_sample_ns = -1  # newest valid OPTOTRAK sample accepted
        self._coverage_ns = -1  # newest OPTOTRAK sample seen, valid or not
        self._held_ir: list[tuple[int, tuple, Sequence[float]]] = []

    def step(
        self,
        now_ns: int,
        joint_state: JointStateInput | None,
        poses: Iterable[PoseInput] = (),
        ir_fixes: Iterable[PoseInput] = (),
        overrun: bool = False,
        tracker_lost: str | None = None,
    ) -> TaskOutput | None:
        """Run one cycle at ``now_ns``.

        Returns the setpoint, or None before the first valid joint state.

        ``overrun``: the previous cycle's compute exceeded its period (real-time runs only);
        ``tracker_lost``: why the tracker is known gone (its node's liveliness lost), or None.
        """
        self.now = now = seconds(now_ns)
        if joint_state is not None:
            checked = self.validator.joint_state(
                joint_state.names, joint_state.position, joint_state.velocity, self.arm.joint_names
            )
            if checked.accepted:
                self.q, self.qd = checked.position, checked.velocity
        self._fuse(now_ns, now, poses, ir_fixes)
        return self.task.step(
            now,
            self.q,
            self.qd,
            self.estimator,
            overrun=overrun,
            tracker_lost=tracker_lost,
            rotation=self.rotation,
        )

    def engage_estop(self, now_ns: int) -> None:
        self.task.engage_estop(seconds(now_ns))

    def _fuse(
        self, now_ns: int, now: float, poses: Iterable[PoseInput], ir_fixes: Iterable[PoseInput]
    ) -> None:
        check_now = now if self.q is not None else None
        validator = self.validator
        measurements = []  # (stamp ns, rank, position, covariance): rank 0 OPTOTRAK, 1 IR
        oriented: list[PoseInput] = []  # valid samples whose markers fixed the orientation
        for pose in poses:
            if pose.stamp_ns > self._coverage_ns:
                self._coverage_ns = pose.stamp_ns
            if not pose.valid:
                continue
            if (
                validator.pose_sample(
                    seconds(pose.stamp_ns), pose.position, pose.covariance, check_now
                )
                is None
            ):
                measurements.append((pose.stamp_ns, 0, pose.position, pose.covariance))
                if pose.orientation is not None and (
                    validator.pose_orientation(pose.orientation, pose.pose_covariance) is None
                ):
                    oriented.append(pose)
        for fix in ir_fixes:
            if not fix.valid:
                continue
            if (
                validator.pose_sample(
                    seconds(fix.stamp_ns),
                    fix.position,
                    fix.covariance,
                    check_now,
                    source="ir pose",
                )
                is None
                and self.fuse_ir
            ):
                self._held_ir.append((fix.stamp_ns, fix.position, fix.covariance))
        if self._held_ir:
            due = [
                f
                for f in self._held_ir
                if f[0] <= self._coverage_ns or now_ns - f[0] > IR_MAX_HOLD_NS
            ]
            if due:
                self._held_ir = [
                    f
                    for f in self._held_ir
                    if not (f[0] <= self._coverage_ns or now_ns - f[0] > IR_MAX_HOLD_NS)
                ]
                measurements.extend((stamp, 1, position, cov) for stamp, position, cov in due)
                measurements.sort(key=lambda m: (m[0], m[1]))
        estimator = self.estimator
        for stamp_ns, rank, position, covariance in measurements:
            if rank == 0:
                estimator.update(seconds(stamp_ns), position, covariance)
                self.newest_sample_ns = max(self.newest_sample_ns, stamp_ns)
            elif estimator.initialized and estimator.update(
                seconds(stamp_ns), position, covariance, max_lag=IR_MAX_LAG
            ):
                self.ir_fused += 1
        for pose in oriented:
            covariance = np.asarray(pose.pose_covariance, dtype=float).reshape(6, 6)[3:, 3:]
            self.rotation.update(
                seconds(pose.stamp_ns), quaternion_to_matrix(*pose.orientation), covariance
            )
