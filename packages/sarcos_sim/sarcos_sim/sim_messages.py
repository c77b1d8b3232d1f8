"""The simulator node's messages, built from the cell's state (ROS messages, no rclpy).

Each function reads one incoming command (``/sarcos/joint_command``, ``/sarcos/hand_command``) or
fills one outgoing message from :class:`~sarcos_sim.cell.SarcosCell` and
:class:`~sarcos_sim.sim_core.SimCore`, so that the node only schedules and publishes:
``/joint_states``, ``/sim/object_truth``, ``/sim/ground_truth``, ``/sim/status``, ``/tf``,
``/tf_static`` and ``/sim/scene``. Frames: ``base`` is the URDF's base link; stamps: ns of the
simulated clock.
"""

from __future__ import annotations

import numpy as np
from grasp_msgs.msg import GroundTruthFrame
from grasp_msgs.msg import HandCommand as HandCommandMsg
from grasp_msgs.msg import ObjectState, SimStatus
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from geograsp_core.transforms import quaternion_to_matrix
from geograsp_ros import scene
from geograsp_ros.ground_truth import frame_message
from geograsp_ros.stamps import from_ns
from geograsp_ros.transforms_msg import tf_message, transform_stamped

from .cell import SarcosCell
from .sim_core import HandCommand, JointCommand, SimCore, StepState
from .transform_tree import joint_transform

BASE_FRAME = "base"


def joint_command_of(msg) -> JointCommand | str:
    """Return the command of a one-point trajectory_msgs/JointTrajectory, or why it is refused."""
    if len(msg.points) != 1:
        return f"trajectory must have exactly one point, got {len(msg.points)}"
    point = msg.points[0]
    return JointCommand(
        tuple(msg.joint_names),
        tuple(point.positions),
        tuple(point.velocities),
        tuple(point.accelerations),
        tuple(point.effort),
    )


def hand_command_of(msg: HandCommandMsg) -> HandCommand | str:
    """Return the hand command of a grasp_msgs/HandCommand, or why it is refused."""
    if msg.command not in (HandCommandMsg.OPEN, HandCommandMsg.CLOSE):
        return f"hand command {msg.command} is neither OPEN (0) nor CLOSE (1)"
    return HandCommand(msg.command == HandCommandMsg.CLOSE, float(msg.max_force))


def fill_joint_state(msg: JointState, cell: SarcosCell, stamp_ns: int) -> JointState:
    """Fill ``msg`` (names set once: the arm's joints, then the fingers') with the state now."""
    s = cell.arm_state()
    msg.header.stamp = from_ns(stamp_ns)
    msg.position = s.position.tolist() + s.finger_position.tolist()
    msg.velocity = s.velocity.tolist() + s.finger_velocity.tolist()
    msg.effort = s.effort.tolist() + s.finger_effort.tolist()
    return msg


def object_truth_message(cell: SarcosCell, stamp_ns: int, sequence: int) -> ObjectState:
    """Return the object's true position, velocity, acceleration and orientation (base frame)."""
    truth = cell.object_truth()
    msg = ObjectState()
    msg.header.stamp = from_ns(stamp_ns)
    msg.header.frame_id = BASE_FRAME
    msg.sequence = sequence
    msg.position.x, msg.position.y, msg.position.z = truth.position.tolist()
    msg.velocity.x, msg.velocity.y, msg.velocity.z = truth.velocity.tolist()
    msg.acceleration.x, msg.acceleration.y, msg.acceleration.z = truth.acceleration.tolist()
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = (
        truth.orientation.tolist()
    )
    msg.scripted = truth.scripted
    return msg


def ground_truth_frame(
    states: list[StepState], end_ns: int, n_joints: int, barrier: int
) -> GroundTruthFrame:
    """Return the exact state at each of ``states``' steps, for the sensor models at ``barrier``.

    ``end_ns``: the stamp of the newest step a frame held (an empty frame repeats it).
    """
    return frame_message(
        end_ns,
        [st.step for st in states],
        np.array([st.q for st in states]).reshape(len(states), n_joints),
        np.array(
            [np.concatenate((st.object_position, st.object_orientation)) for st in states]
        ).reshape(len(states), 7),
        barrier_step=barrier,
    )


def static_transforms(cell: SarcosCell, stamp_ns: int) -> TFMessage:
    """Return /tf_static: ``base`` (the frame of every pose message) -> the URDF's base link.

    And the fixed joints of the arm and the hand.
    """
    out = [transform_stamped(stamp_ns, BASE_FRAME, cell.base_link, np.eye(4))]
    out += [
        transform_stamped(stamp_ns, joint.parent, joint.child, joint.origin)
        for joint in cell.tree
        if joint.fixed
    ]
    return tf_message(out)


def moving_transforms(cell: SarcosCell, stamp_ns: int) -> TFMessage:
    """Return /tf: the moving joints (parent link -> child link) and ``base`` -> ``object``."""
    positions = cell.joint_positions()
    out = [
        transform_stamped(
            stamp_ns, joint.parent, joint.child, joint_transform(joint, positions[joint.name])
        )
        for joint in cell.tree
        if not joint.fixed
    ]
    truth = cell.object_truth()
    T = np.eye(4)
    T[:3, :3] = quaternion_to_matrix(*truth.orientation)
    T[:3, 3] = truth.position
    out.append(transform_stamped(stamp_ns, BASE_FRAME, "object", T))
    return tf_message(out)


def object_scene(obj, stamp_ns: int) -> MarkerArray:
    """Return /sim/scene: the true object ``obj`` in its own frame (``object``, moved by /tf)."""
    marker = scene.sphere(
        "object", 0, "object", stamp_ns, (0.0, 0.0, 0.0), 2.0 * obj.radius, scene.BALL
    )
    if obj.shape == "box":
        marker.type = marker.CUBE
        marker.scale.x, marker.scale.y, marker.scale.z = (float(v) for v in obj.size)
    elif obj.shape == "cylinder":  # along the object's z axis
        marker.type = marker.CYLINDER
        marker.scale.x = marker.scale.y = 2.0 * obj.radius
        marker.scale.z = float(obj.length)
    return scene.scene([marker])


def status_message(
    core: SimCore,
    cell: SarcosCell,
    *,
    lockstep: bool,
    real_time_factor: float,
    target_real_time_factor: float,
    overruns: int,
    commands_ignored_estop: int,
    watchdog_timeout: float,
    waiting_for: list[str],
    waiting_time: float,
) -> SimStatus:
    """Return /sim/status: time, speed, the command guard's and the e-stop's state, who is awaited.

    ``real_time_factor``: the achieved one; ``waiting_time``: s spent at this step so far.
    """
    c = core.counters
    msg = SimStatus()
    msg.header.stamp = from_ns(core.ns)
    msg.sim_time = core.time
    msg.real_time_factor = real_time_factor
    msg.target_real_time_factor = float(target_real_time_factor)
    msg.overruns = overruns
    msg.watchdog_holding = core.watchdog_holding
    msg.estop_engaged = cell.estop_engaged
    msg.commands_ignored_estop = commands_ignored_estop
    msg.watchdog_timeout = watchdog_timeout
    msg.commands_accepted = c.accepted
    msg.commands_rejected = c.rejected
    msg.last_rejection = c.last_rejection
    msg.hand_closed = cell.hand_closed
    msg.lockstep = lockstep
    msg.step = core.step
    msg.waiting_for = list(waiting_for)
    msg.waiting_time = waiting_time
    return msg
