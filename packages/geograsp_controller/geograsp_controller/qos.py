"""QoS profiles of the geograsp graph (see the README topic table)."""
from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

# High-rate data (joint states, commands, sensor frames): reliable so the recorder and the controller
# see every message; a deep queue rides out scheduling hiccups on a loaded 2-core machine.
STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)

# The control path's sensor stream (/optotrak/object_pose): STREAM plus the middleware's own watchdogs.
# Liveliness AUTOMATIC with a lease of TRACKER_LEASE: the participant asserts it, so a killed or frozen
# bridge process is detected one lease after its last assertion whether or not it had data to send; a
# deadline of TRACKER_DEADLINE between messages is counted when missed. Publisher and subscriber must
# both use this profile (a subscriber asking for a shorter lease or deadline than offered is incompatible;
# one that asks for none, like the recorder's, is compatible).
TRACKER_LEASE = 0.2        # s (stalls of the whole 2-core machine reach ~110 ms; a shorter lease cries wolf)
TRACKER_DEADLINE = 0.05    # s (the bridge publishes every 2 ms)
TRACKED_STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.VOLATILE, liveliness=LivelinessPolicy.AUTOMATIC,
                            liveliness_lease_duration=Duration(seconds=TRACKER_LEASE),
                            deadline=Duration(seconds=TRACKER_DEADLINE))

# A subscriber that only needs the newest value (joint states for a sensor model, the object truth): the
# middleware keeps one message, so Python deserializes only the newest, not every 1 kHz sample.
LATEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)

# Low-rate state that a late joiner must see (task status, e-stop): latched.
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)

# /clock: as ROS 2 publishes it (best effort is the rosgraph default for subscribers).
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)
