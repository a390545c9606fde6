"""Conversions between builtin_interfaces/Time and float seconds."""

import math

from builtin_interfaces.msg import Time

_NS_PER_S = 1_000_000_000


def stamp_to_seconds(stamp):
    """Seconds (float) of a ``builtin_interfaces.msg.Time``."""
    return stamp.sec + stamp.nanosec * 1e-9


def seconds_to_stamp(seconds):
    """``builtin_interfaces.msg.Time`` for a non-negative number of seconds.

    Raises
    ------
    ValueError
        For a negative or non-finite time.
    """
    if not math.isfinite(seconds) or seconds < 0:
        raise ValueError(f'a stamp needs a finite, non-negative time, got {seconds!r}')
    total_ns = int(round(seconds * _NS_PER_S))
    return Time(sec=total_ns // _NS_PER_S, nanosec=total_ns % _NS_PER_S)
