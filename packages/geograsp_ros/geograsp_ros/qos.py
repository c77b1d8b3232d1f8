"""QoS profiles of the geograsp graph (see the README topic table)."""

from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

RELIABLE, BEST_EFFORT = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
TRANSIENT_LOCAL, VOLATILE = DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE


def keep_last(depth: int, reliability, durability, **more) -> QoSProfile:
    """Return a keep-last profile of ``depth`` messages (``more``: liveliness, deadline, ...)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=reliability,
        durability=durability,
        **more,
    )


# Every data stream (joint states, ground truth, sensor frames, commands, diagnostics): reliable,
# so the recorder and the controller see every message, with a deep queue (the recorder may trail
# the graph by up to its lockstep lag), and transient local: a reader matched after the first
# messages still receives them from the writer's history. The lockstep then never waits for a
# message that went out before discovery matched its reader, the recording holds every topic from
# its first message, and a restarted node picks up where the graph is. Volatile subscribers (ros2
# topic echo, Foxglove) are compatible; a publisher into these topics must offer transient local
# (``ros2 topic pub --qos-durability transient_local``).
STREAM = keep_last(200, RELIABLE, TRANSIENT_LOCAL)

# The control path's sensor stream (/optotrak/object_pose): STREAM plus the middleware's own
# watchdogs. Liveliness AUTOMATIC with a lease of TRACKER_LEASE: the participant asserts it, so a
# killed or frozen bridge process is detected one lease after its last assertion whether or not it
# had data to send; a deadline of TRACKER_DEADLINE between messages is counted when missed.
# Publisher and subscriber must both use this profile (a subscriber asking for a shorter lease or
# deadline than offered is incompatible; one that asks for none, like the recorder's, is
# compatible).
TRACKER_LEASE = (
    0.2  # s (stalls of the whole 2-core machine reach ~110 ms; a shorter lease cries wolf)
)
TRACKER_DEADLINE = 0.05  # s (the bridge publishes every 2 ms)
TRACKED_STREAM = keep_last(
    200,
    RELIABLE,
    TRANSIENT_LOCAL,
    liveliness=LivelinessPolicy.AUTOMATIC,
    liveliness_lease_duration=Duration(seconds=TRACKER_LEASE),
    deadline=Duration(seconds=TRACKER_DEADLINE),
)

# The controller's reader of a motion-capture driver's PoseStamped: best effort and volatile, so
# that it matches any publisher (sensor-data drivers, reliable ones, ``ros2 topic pub``); a queue
# deep enough for a 1 kHz tracker read by a 250 Hz controller under load.
POSE_STREAM = keep_last(100, BEST_EFFORT, VOLATILE)

# A subscriber that only needs the newest value (joint states for a sensor model, the object
# truth): the middleware keeps one message, so Python deserializes only the newest, not every 1 kHz
# sample.
LATEST = keep_last(1, RELIABLE, VOLATILE)

# Low-rate state that a late joiner must see (task status, e-stop): latched.
LATCHED = keep_last(10, RELIABLE, TRANSIENT_LOCAL)

# /clock: reliable and transient local like the streams (a best-effort volatile subscriber, the
# rosgraph default, is compatible).
CLOCK = keep_last(10, RELIABLE, TRANSIENT_LOCAL)
# /tf_static and /robot_description as tf2 and robot_state_publisher publish them: latched, the
# newest one
STATIC = keep_last(1, RELIABLE, TRANSIENT_LOCAL)

# A reader of /rosout: reliable and volatile (compatible with every node's log writer, which is
# transient local), deep enough for a node's start-up burst.
ROSOUT = keep_last(1000, RELIABLE, VOLATILE)
