"""ExecutorSet: a 100 Hz timer keeps its rate while another callback burns CPU for 300 ms.

The MultiThreadedExecutor of rclpy 7.1 let the CPG's 100 Hz timer stall for up to 1.9 s
while a step-length solve ran in another callback group of the same node (see ExecutorSet's
docstring). These tests count timer ticks against the node's ROS time; the only wall-clock
figures are generous deadlines.
"""

import gc
import threading
import time

import numpy as np
import pytest
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from ros_helpers import wait_until
from std_msgs.msg import Float64

from hexfft_interfaces import topics
from hexfft_interfaces.joints import joint_state_from_array
from hexfft_interfaces.ros import (
    ExecutorSet,
    create_publisher,
    create_subscription,
    freeze_startup_heap,
    spin_nodes_in_threads,
    thaw_heap,
)

pytestmark = pytest.mark.ros

RATE_HZ = 100.0
BURN_S = 0.3


def burn_cpu_in_python(seconds):
    """Hold the GIL as a step-length solve does: many small numpy operations in Python."""
    end = time.perf_counter() + seconds
    state = np.ones(12)
    while time.perf_counter() < end:
        state = np.sin(state) + 0.5 * np.cos(state[::-1])
    return state


class TickAndBurnNode(Node):
    """A 100 Hz timer in one group; a subscription that burns 300 ms of CPU in another."""

    def __init__(self, context):
        super().__init__('tick_and_burn', context=context)
        self.ticks_ns = []
        self.burns_ns = []  # (start, end) in ROS time
        self._timer_group = MutuallyExclusiveCallbackGroup()
        self._input_group = MutuallyExclusiveCallbackGroup()
        self.timer = self.create_timer(1.0 / RATE_HZ, self._on_timer,
                                       callback_group=self._timer_group)
        self._q = np.zeros((6, 3))
        self._joint_pub = create_publisher(self, topics.JOINT_COMMANDS)
        # Any Float64 topic from the contract will do; the payload is ignored.
        self.sub = create_subscription(self, topics.STEP_LENGTH, self._on_request,
                                       callback_group=self._input_group)

    def _on_timer(self):
        now = self.get_clock().now()
        self.ticks_ns.append(now.nanoseconds)
        self._joint_pub.publish(joint_state_from_array(self._q, now.to_msg()))

    def _on_request(self, msg):
        start = self.get_clock().now().nanoseconds
        burn_cpu_in_python(BURN_S)
        self.burns_ns.append((start, self.get_clock().now().nanoseconds))


def ticks_within(ticks_ns, start_ns, end_ns):
    return [t for t in ticks_ns if start_ns <= t <= end_ns]


def test_timer_keeps_its_rate_while_another_group_burns_cpu(ros_context):
    node = TickAndBurnNode(ros_context)
    client = Node('burn_client', context=ros_context)
    pub = create_publisher(client, topics.STEP_LENGTH)
    joints = []
    create_subscription(client, topics.JOINT_COMMANDS, joints.append)
    spinners = spin_nodes_in_threads([node, client], context=ros_context)
    try:
        # One thread for the node's default group, one per extra group, one for the client.
        assert len(spinners.executors) == 4
        assert wait_until(lambda: pub.get_subscription_count() >= 1, timeout_s=10.0)
        assert wait_until(lambda: len(node.ticks_ns) >= 20, timeout_s=10.0)
        for _ in range(3):
            count = len(node.burns_ns)
            pub.publish(Float64(data=0.1))
            assert wait_until(lambda count=count: len(node.burns_ns) > count, timeout_s=10.0)
    finally:
        assert spinners.shutdown(timeout_sec=5.0)
        client.destroy_node()
        node.destroy_node()
    assert not spinners.errors
    for start_ns, end_ns in node.burns_ns:
        burn_s = (end_ns - start_ns) * 1e-9
        assert burn_s >= BURN_S * 0.99
        ticks = ticks_within(node.ticks_ns, start_ns, end_ns)
        expected = burn_s * RATE_HZ
        # A timer starved by the burn (what a MultiThreadedExecutor did) ticks a handful of
        # times; on a thread of its own it misses some periods to GIL hand-offs (24 of 30 in
        # 3 of 8 runs on an idle 2-core machine; 0.8 was too tight), never most of them.
        assert len(ticks) >= 0.6 * expected, (len(ticks), expected)
        gap_ms = max(b - a for a, b in zip(ticks[:-1], ticks[1:], strict=True)) * 1e-6
        assert gap_ms < 60.0, gap_ms


def test_groups_of_one_node_run_concurrently_and_one_group_runs_serially(ros_context):
    node = Node('groups', context=ros_context)
    client = Node('groups_client', context=ros_context)
    events = []
    lock = threading.Lock()
    release = threading.Event()

    def blocking(msg):
        with lock:
            events.append('block start')
        release.wait(5.0)
        with lock:
            events.append('block end')

    def tick():
        with lock:
            if not release.is_set() and 'block start' in events:
                events.append('tick while blocked')
                release.set()

    reentrant = ReentrantCallbackGroup()
    node.create_timer(0.01, tick, callback_group=MutuallyExclusiveCallbackGroup())
    create_subscription(node, topics.STEP_LENGTH, blocking, callback_group=reentrant)
    pub = create_publisher(client, topics.STEP_LENGTH)
    with ExecutorSet(context=ros_context) as spinners:
        spinners.add_node(node)
        spinners.add_node(client)
        spinners.start()
        assert wait_until(lambda: pub.get_subscription_count() >= 1, timeout_s=10.0)
        pub.publish(Float64(data=1.0))
        assert wait_until(lambda: 'block end' in events, timeout_s=10.0)
    assert events[:3] == ['block start', 'tick while blocked', 'block end']
    client.destroy_node()
    node.destroy_node()


def test_a_node_added_after_start_spins_and_a_raising_callback_is_reported(ros_context):
    node = Node('late', context=ros_context)
    calls = []

    def bad():
        calls.append(1)
        raise RuntimeError('callback failed')

    node.create_timer(0.01, bad)
    spinners = ExecutorSet(context=ros_context).start()
    try:
        spinners.add_node(node)
        with pytest.raises(RuntimeError, match='callback failed'):
            spinners.spin(poll_s=0.01)
    finally:
        assert spinners.shutdown(timeout_sec=5.0)
        node.destroy_node()
    assert calls and len(spinners.errors) == 1


def test_switch_interval_is_set_while_running_and_restored(ros_context):
    import sys

    before = sys.getswitchinterval()
    with pytest.raises(ValueError, match='switch_interval_s'):
        ExecutorSet(context=ros_context, switch_interval_s=0.0)
    spinners = ExecutorSet(context=ros_context, switch_interval_s=0.001).start()
    try:
        assert sys.getswitchinterval() == pytest.approx(0.001)
    finally:
        spinners.shutdown()
    assert sys.getswitchinterval() == pytest.approx(before)


def test_an_executor_whose_start_was_interrupted_is_collected_quietly():
    # A Ctrl-C can land inside rclpy's Executor.__init__, before it sets _sigint_gc, which
    # its __del__ reads: that printed "Exception ignored ... no attribute '_sigint_gc'".
    from hexfft_interfaces.ros import _group_executor_class

    half_built = _group_executor_class().__new__(_group_executor_class())
    half_built.__del__()  # raised AttributeError before


class _RacingExecutor:
    """Spins until shut down, then fails as rclpy's spin does when shutdown() destroyed its
    guard condition first (ros2/rclpy#968); ``fail_early`` fails at once instead, as a
    raising callback does."""

    def __init__(self, fail_early=False):
        self._stop = threading.Event()
        self._fail_early = fail_early

    def spin(self):
        if self._fail_early:
            raise RuntimeError('a callback raised')
        self._stop.wait(5.0)
        raise AttributeError("'NoneType' object has no attribute 'handle'")

    def shutdown(self, timeout_sec=None):
        self._stop.set()
        return True


def test_rclpys_shutdown_race_is_not_a_callback_error_but_a_real_one_is():
    spinners = ExecutorSet()
    spinners._executors.extend([(_RacingExecutor(), 'racing'),
                                (_RacingExecutor(fail_early=True), 'raising')])
    spinners.start()
    assert wait_until(lambda: len(spinners.errors) == 1, timeout_s=5.0)
    assert spinners.shutdown(timeout_sec=5.0)
    assert [type(e) for e in spinners.errors] == [RuntimeError]


class _Cycle:
    def __init__(self):
        self.me = self


def test_the_start_up_heap_is_kept_from_the_collector_and_given_back():
    assert gc.get_freeze_count() == 0
    freeze_startup_heap()
    try:
        frozen = gc.get_freeze_count()
        assert frozen > 1000  # the interpreter, numpy and rclpy modules of this process
        # What is made later is collected as before, cycles included.
        cycle = _Cycle()
        del cycle
        assert gc.collect() >= 1
        assert gc.get_freeze_count() == frozen
    finally:
        thaw_heap()
    assert gc.get_freeze_count() == 0
