"""QoS profiles of the hexfft topics, one per kind of traffic.

- Estimates that change slowly (hole period, spacing) and states are *latched*: reliable,
  transient-local, depth 1, so a late subscriber such as ``ros2 topic echo`` gets the last value.
  A subscriber must ask for transient-local too to receive the stored value.
- Images are sensor data: best effort, volatile, depth 1, so a slow consumer always gets the
  newest frame instead of a queue of stale ones.
- Commands and joint streams are reliable and volatile; the joint commands keep a quarter
  second of them.
- Footfalls are events nobody may lose: reliable with a deep queue.
"""

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
"""Slowly changing estimates and states."""

SENSOR = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
"""Camera images and other high-rate sensor data: newest sample wins."""

COMMAND = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Commands and 100 Hz joint streams."""

JOINT_COMMAND_STREAM = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=25,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""The CPG's 100 Hz joint commands: a quarter second of them, so a subscriber whose executor
stalls for up to two and a half watchdog periods (the HEXA bridge's 100 ms), or that gets the
commands a CPG caught up after a stall all at once, loses none (10 lost some)."""

EVENTS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
"""Discrete events (footfalls) that must not be dropped."""

CLOCK = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
"""Simulated time on ``/clock`` (what rclpy's TimeSource subscribes with)."""


def describe(profile):
    """Short human description of a profile, e.g. ``reliable, transient local, depth 1``."""
    reliability = profile.reliability.name.lower().replace('_', ' ')
    durability = profile.durability.name.lower().replace('_', ' ')
    return f'{reliability}, {durability}, depth {profile.depth}'
