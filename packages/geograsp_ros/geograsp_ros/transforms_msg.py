"""``geometry_msgs/TransformStamped`` and ``tf2_msgs/TFMessage`` from 4x4 rigid transforms."""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import TransformStamped
from tf2_msgs.msg import TFMessage

from geograsp_core.transforms import matrix_to_quaternion

from .stamps import from_ns


def transform_stamped(stamp_ns: int, parent: str, child: str, T: np.ndarray) -> TransformStamped:
    """Return the transform of frame ``child`` in frame ``parent`` (T: 4x4, m) at ``stamp_ns``."""
    msg = TransformStamped()
    msg.header.stamp = from_ns(stamp_ns)
    msg.header.frame_id = parent
    msg.child_frame_id = child
    t = msg.transform.translation
    t.x, t.y, t.z = (float(v) for v in T[:3, 3])
    r = msg.transform.rotation
    r.x, r.y, r.z, r.w = matrix_to_quaternion(T[:3, :3])
    return msg


def tf_message(transforms: list[TransformStamped]) -> TFMessage:
    return TFMessage(transforms=list(transforms))
