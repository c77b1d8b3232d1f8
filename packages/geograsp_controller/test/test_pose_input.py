"""A motion-capture driver's geometry_msgs/PoseStamped read as the control cycle's pose input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from geograsp_controller.control_cycle import PoseInput
from geograsp_controller.pose_input import PoseStampedConfig, PoseStampedReader
from geograsp_core.input_validation import InputValidator

QUARTER_TURN_Z = (0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4))


def test_a_body_pose_carries_its_orientation_and_the_configured_covariances():
    """A body pose carries its orientation and the configured covariances.

    Pass: a PoseStamped in the base frame gives one valid pose input with its stamp, position and
    quaternion; its position covariance is sigma^2 I (3x3) and its pose covariance the diagonal
    (position, then orientation variances).
    """
    config = PoseStampedConfig(pose_position_sigma=3e-4, pose_orientation_sigma=0.01)
    reader = PoseStampedReader(config, InputValidator(), oriented=True)
    pose = reader.read(1_500_000_000, "base", (0.55, 0.1, 0.45), QUARTER_TURN_Z)
    assert isinstance(pose, PoseInput)
    assert pose.valid and pose.stamp_ns == 1_500_000_000
    assert pose.position == (0.55, 0.1, 0.45)
    assert pose.orientation == pytest.approx(QUARTER_TURN_Z)
    np.testing.assert_allclose(np.reshape(pose.covariance, (3, 3)), np.eye(3) * 9e-8)
    np.testing.assert_allclose(
        np.reshape(pose.pose_covariance, (6, 6)), np.diag([9e-8] * 3 + [1e-4] * 3)
    )


def test_a_ball_pose_drops_its_orientation():
    """A ball pose drops its orientation.

    Pass: for an object without a grasp frame the pose input has a position and no orientation,
    so the rotation filter is never fed a ball's meaningless quaternion (e.g. all zeros).
    """
    reader = PoseStampedReader(PoseStampedConfig(), InputValidator(), oriented=False)
    pose = reader.read(0, "base", (0.5, 0.0, 0.4), (0.0, 0.0, 0.0, 0.0))
    assert pose.orientation is None and pose.pose_covariance is None
    assert pose.position == (0.5, 0.0, 0.4)


def test_a_pose_in_another_frame_is_refused_and_counted():
    """A pose in another frame is refused and counted.

    Pass: frame_id "world" (or empty) when "base" is configured gives no pose input and one
    count under a reason that names both frames; a configured frame is accepted.
    """
    validator = InputValidator()
    reader = PoseStampedReader(PoseStampedConfig(), validator, oriented=False)
    assert reader.read(0, "world", (0.5, 0.0, 0.4), QUARTER_TURN_Z) is None
    assert reader.read(0, "", (0.5, 0.0, 0.4), QUARTER_TURN_Z) is None
    assert validator.rejected["pose: frame_id 'world' is not 'base'"] == 1
    assert validator.rejected["pose: frame_id '' is not 'base'"] == 1
    mocap = PoseStampedReader(PoseStampedConfig(pose_frame_id="mocap"), validator, False)
    assert mocap.read(0, "mocap", (0.5, 0.0, 0.4), QUARTER_TURN_Z) is not None


@pytest.mark.parametrize(
    "fields",
    [
        {"pose_frame_id": ""},
        {"pose_position_sigma": 0.0},
        {"pose_position_sigma": -1e-3},
        {"pose_position_sigma": math.nan},
        {"pose_orientation_sigma": math.inf},
    ],
)
def test_bad_pose_stamped_settings_are_refused(fields):
    """Bad pose stamped settings are refused.

    Pass: an empty frame or a sigma that is not positive and finite raises ValueError naming
    the field.
    """
    with pytest.raises(ValueError, match=next(iter(fields))):
        PoseStampedConfig(**fields)
