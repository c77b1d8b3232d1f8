"""Conversions between builtin_interfaces/Time stamps, integer nanoseconds and float seconds.

Stamps are simulated (or robot) time. Seconds come from integer nanoseconds through
:func:`~geograsp_core.sim_clock.seconds` only, so every process computes the same float.
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time

from geograsp_core.sim_clock import seconds, split_ns, stamp_ns


def to_ns(stamp: Time) -> int:
    """Integer nanoseconds of a stamp."""
    return stamp_ns(stamp.sec, stamp.nanosec)


def to_seconds(stamp: Time) -> float:
    return seconds(stamp_ns(stamp.sec, stamp.nanosec))


def from_ns(ns: int) -> Time:
    """Return the stamp of an integer nanosecond time (>= 0)."""
    sec, nanosec = split_ns(ns)
    return Time(sec=sec, nanosec=nanosec)


def to_stamp(seconds_: float) -> Time:
    """Stamp of ``seconds_`` (rounded to the nanosecond)."""
    sec = math.floor(seconds_)
    nanosec = int(round((seconds_ - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return Time(sec=int(sec), nanosec=nanosec)
