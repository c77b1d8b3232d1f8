"""The object's pose as a motion-capture driver publishes it: ``geometry_msgs/PoseStamped``.

The controller's standard input is the OPTOTRAK bridge's ``grasp_msgs/ObjectPoseFrame``: samples
with their own covariances and a flag for each orientation the markers fixed. A lab's own tracker
(VRPN, Vicon, OptiTrack, Qualisys drivers) publishes a ``PoseStamped`` per rigid body instead,
with no covariance. :class:`PoseStampedReader` turns each one into the control cycle's
:class:`~geograsp_controller.control_cycle.PoseInput`:

- ``header.stamp`` is the time of the measurement (robot clock), ``header.frame_id`` must be the
  frame the controller works in (``pose_frame_id``, the robot's base frame by default): a pose in
  another frame is refused and counted, never transformed silently;
- the covariance is the configured one: ``pose_position_sigma`` (m per axis) and, for a body,
  ``pose_orientation_sigma`` (rad per axis, small rotations in the base frame);
- a ball's orientation is ignored (a single marker fixes none); a body's is used when its
  quaternion is a unit one (the input checks refuse it otherwise, and the position still counts).

The values then pass the same checks as every sensor input
(:class:`~geograsp_core.input_validation.InputValidator`). No ROS here: the node hands over the
message's fields.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from geograsp_core.config_fields import parameter
from geograsp_core.input_validation import InputValidator

from .control_cycle import PoseInput


@dataclass(frozen=True)
class PoseStampedConfig:
    """How a ``PoseStamped`` object pose is read (with ``object_pose_input: pose_stamped``)."""

    pose_frame_id: str = parameter(
        "base",
        "The frame a geometry_msgs/PoseStamped object pose must be given in (its "
        "header.frame_id); poses in any other frame are refused and counted",
    )
    pose_position_sigma: float = parameter(
        2e-4,
        "Standard deviation per axis of a PoseStamped object position (the message has no "
        "covariance)",
        "m",
        1e-6,
        0.1,
    )
    pose_orientation_sigma: float = parameter(
        5e-3,
        "Standard deviation per axis of a PoseStamped body orientation (small rotations in the "
        "base frame)",
        "rad",
        1e-5,
        1.0,
    )

    def __post_init__(self) -> None:
        if not self.pose_frame_id:
            raise ValueError("pose_frame_id must name a frame (e.g. base)")
        for name in ("pose_position_sigma", "pose_orientation_sigma"):
            value = getattr(self, name)
            if not (value > 0.0 and value < float("inf")):
                raise ValueError(f"{name} must be positive and finite, not {value}")


class PoseStampedReader:
    """Turns ``PoseStamped`` fields into control-cycle pose inputs.

    ``oriented``: the scenario's object is a body with a grasp frame, whose orientation the task
    matches; for a ball the orientation is dropped. Refusals are counted on ``validator`` under
    their reason (``pose: frame_id ...``).
    """

    def __init__(
        self, config: PoseStampedConfig, validator: InputValidator, oriented: bool
    ) -> None:
        self.config = config
        self.validator = validator
        self.oriented = oriented
        position_variance = config.pose_position_sigma**2
        orientation_variance = config.pose_orientation_sigma**2
        self._covariance = (
            position_variance, 0.0, 0.0,
            0.0, position_variance, 0.0,
            0.0, 0.0, position_variance,
        )  # fmt: skip
        diagonal = (position_variance,) * 3 + (orientation_variance,) * 3
        self._pose_covariance = tuple(
            diagonal[i] if i == j else 0.0 for i in range(6) for j in range(6)
        )

    def read(
        self,
        stamp_ns: int,
        frame_id: str,
        position: Sequence[float],
        orientation_xyzw: Sequence[float],
    ) -> PoseInput | None:
        """Return the pose input of one message, or None when it is refused (counted).

        ``position``: m, ``orientation_xyzw``: the object frame in ``frame_id``.
        """
        if frame_id != self.config.pose_frame_id:
            self.validator.count(
                f"pose: frame_id {frame_id!r} is not {self.config.pose_frame_id!r}"
            )
            return None
        orientation = tuple(float(v) for v in orientation_xyzw) if self.oriented else None
        return PoseInput(
            stamp_ns,
            True,
            tuple(float(v) for v in position),
            self._covariance,
            orientation,
            self._pose_covariance if orientation is not None else None,
        )
