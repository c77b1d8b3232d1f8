"""QoS profiles of the geograsp graph (see the README topic table)."""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# High-rate data (joint states, commands, sensor frames): reliable so the recorder and the controller
# see every message; a deep queue rides out scheduling hiccups on a loaded 2-core machine.
STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)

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
