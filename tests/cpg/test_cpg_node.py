"""cpg_node in-process: 18 joints at the nominal rate, smooth step-length changes, bad input."""

import json
import math
import time

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import Collector, wait_until
from std_msgs.msg import Float64, Float64MultiArray, String

from hexfft_cpg.cpg_node import CpgConfigError, CpgNode
from hexfft_interfaces import topics
from hexfft_interfaces.config import config_path
from hexfft_interfaces.joints import JOINT_NAMES, array_from_joint_state
from hexfft_interfaces.ros import ExecutorSet, create_publisher, create_subscription
from hexfft_interfaces.stamps import stamp_to_seconds

pytestmark = pytest.mark.ros

# Largest joint change between consecutive 10 ms commands. Steady walking at 0.15 m peaks near
# 0.06 rad per tick (swing); switching a from the 0.07 m to the 0.15 m cycle without blending
# would add the difference of the coxa strokes (about 0.15 rad) in one tick.
MAX_JOINT_STEP_RAD = 0.09


class Harness:
    def __init__(self, context, **overrides):
        params = [Parameter(k, value=v) for k, v in overrides.items()]
        self.node = CpgNode(context=context, parameter_overrides=params)
        self.peer = Node('cpg_test_peer', context=context)
        self.joints, self.states, self.counts, self.status = (
            Collector(), Collector(), Collector(), Collector())
        self.subs = [create_subscription(self.peer, topics.JOINT_COMMANDS, self.joints),
                     create_subscription(self.peer, topics.GAIT_STATE, self.states),
                     create_subscription(self.peer, topics.STEP_COUNT, self.counts),
                     create_subscription(self.peer, topics.CPG_STATUS, self.status)]
        self.step_pub = create_publisher(self.peer, topics.STEP_LENGTH)
        self.command_pub = create_publisher(self.peer, topics.GAIT_COMMAND)
        self.offsets_pub = create_publisher(self.peer, topics.STROKE_OFFSETS)
        self.turn_pub = create_publisher(self.peer, topics.STEP_TURN)
        # Spun as hexfft_bringup.run spins the graph: one thread per callback group
        # (ExecutorSet); the test waits on deadlines for discovery and for messages.
        self.spinners = ExecutorSet(context=context)
        self.spinners.add_node(self.node)
        self.spinners.add_node(self.peer)
        self.spinners.start()
        for sub in self.subs:
            assert self.spin_until(lambda sub=sub: sub.get_publisher_count() >= 1)
        for pub in (self.step_pub, self.command_pub, self.offsets_pub, self.turn_pub):
            assert self.spin_until(lambda pub=pub: pub.get_subscription_count() >= 1)

    def spin_until(self, predicate, timeout_s=10.0):
        return wait_until(predicate, timeout_s)

    def close(self):
        assert self.spinners.shutdown(timeout_sec=5.0)
        assert not self.spinners.errors
        self.node.destroy_node()
        self.peer.destroy_node()


@pytest.fixture
def harness_factory(ros_context):
    made = []

    def make(**overrides):
        made.append(Harness(ros_context, **overrides))
        return made[-1]
    yield make
    for h in made:
        h.close()


def test_walks_18_joints_at_nominal_rate_and_changes_step_length_smoothly(harness_factory):
    h = harness_factory(step_length_m=0.07)
    assert h.spin_until(lambda: len(h.joints) >= 5)
    first = h.joints.last
    assert list(first.name) == list(JOINT_NAMES) and len(first.name) == 18
    assert len(first.position) == 18

    h.command_pub.publish(String(data='walk'))
    assert h.spin_until(lambda: h.node.status()['state'] == 'walking')
    start = len(h.joints)
    ok = h.spin_until(lambda: len(h.joints) >= start + 150, timeout_s=10.0)
    assert ok, (len(h.joints), start, h.node.status()['ticks'], h.node.status()['overruns'])
    h.step_pub.publish(Float64(data=0.15))
    assert h.spin_until(lambda: h.node.status()['step_length_m'] == pytest.approx(0.15),
                        timeout_s=8.0)
    applied_at = len(h.joints)
    assert h.spin_until(lambda: len(h.joints) >= applied_at + 100, timeout_s=10.0)

    msgs = h.joints.messages[start:]
    q = np.array([array_from_joint_state(m) for m in msgs])
    steps = np.abs(np.diff(q, axis=0)).max(axis=(1, 2))
    assert steps.max() <= MAX_JOINT_STEP_RAD, f'joint jump {steps.max():.4f} rad'
    # The gait really moved the joints (not a constant stream).
    assert np.ptp(q[:, :, 0]) > 0.1

    # Every command is stamped, later than the one before. The rate is the deadline ticker's
    # period (its schedule is tested on a fake clock in test_cpg_ticker.py, and one command per
    # 10 ms of simulated time below); a wall-clock rate measured here would test the machine.
    all_stamps = np.array([stamp_to_seconds(m.header.stamp) for m in h.joints.messages])
    assert np.all(np.diff(all_stamps) > 0)
    assert h.node._ticker.period_s == pytest.approx(0.010)

    assert h.spin_until(lambda: h.counts.last is not None and h.counts.last.data >= 1,
                        timeout_s=5.0)
    assert 'walking' in [m.data for m in h.states.messages]
    assert h.spin_until(lambda: h.status.last is not None and
                        json.loads(h.status.last.data)['step_length_m'] == pytest.approx(0.15))
    status = json.loads(h.status.last.data)
    for key in ('overruns', 'clamp_count', 'feasible_step_length_m', 'a_rad', 'step_length_m'):
        assert key in status
    assert status['feasible_step_length_m'][0] == pytest.approx(0.06)


def test_refuses_bad_step_lengths_and_unknown_commands(harness_factory):
    h = harness_factory()
    assert h.spin_until(lambda: len(h.joints) >= 3)
    before = h.node.status()
    h.step_pub.publish(Float64(data=math.nan))
    h.step_pub.publish(Float64(data=-0.1))
    h.command_pub.publish(String(data='dance'))
    h.command_pub.publish(String(data='stand 3'))
    assert h.spin_until(lambda: h.node.status()['rejected'] ==
                        {'step_length': 2, 'gait_command': 2, 'stroke_offsets': 0,
                         'step_turn': 0})
    after = h.node.status()
    assert after['step_length_m'] == before['step_length_m'] == pytest.approx(0.10)
    assert after['state'] == 'standing'

    # Infeasible: clamped into the range, which is reported.
    h.step_pub.publish(Float64(data=0.5))
    upper = before['feasible_step_length_m'][1]
    assert h.spin_until(lambda: h.node.status()['step_length_m'] == pytest.approx(upper, abs=1e-4),
                        timeout_s=8.0)
    assert h.node.status()['step_length_clamped'] == 1
    # The node kept publishing throughout.
    count = len(h.joints)
    assert h.spin_until(lambda: len(h.joints) >= count + 10)


def test_stroke_offsets_are_applied_refused_and_reported(harness_factory):
    h = harness_factory()
    assert h.spin_until(lambda: len(h.joints) >= 3)
    good = [0.01, -0.01, 0.0, 0.005, 0.0, -0.02]
    h.offsets_pub.publish(Float64MultiArray(data=good))
    assert h.spin_until(lambda: h.node.status()['stroke_offsets_m'] == pytest.approx(good))
    # Bad messages: wrong length, NaN, beyond max_stroke_offset_m; the last valid is kept.
    for bad in ([0.01, 0.02], [0.0, 0.0, math.nan, 0.0, 0.0, 0.0], [0.2, 0, 0, 0, 0, 0]):
        h.offsets_pub.publish(Float64MultiArray(data=bad))
    assert h.spin_until(lambda: h.node.status()['rejected']['stroke_offsets'] == 3)
    assert h.node.status()['stroke_offsets_m'] == pytest.approx(good)
    assert h.spin_until(lambda: h.status.last is not None and
                        json.loads(h.status.last.data)['stroke_offsets_m'] ==
                        pytest.approx(good))
    # The legs take the offsets up in their swings: walk one step, it pauses at the handover
    # with the offsets in effect.
    h.command_pub.publish(String(data='walk 1'))
    assert h.spin_until(lambda: h.node.status()['state'] == 'walking'), h.node.status()
    assert h.spin_until(lambda: h.node.status()['step_count'] == 1 and
                        h.node.status()['state'] == 'standing', timeout_s=20.0), \
        h.node.status()
    status = h.node.status()
    assert status['pose'] == 'paused'
    assert status['stance_offsets_m'] == pytest.approx(good)


def test_parameters_from_yaml_and_bad_configuration_fails_loudly(ros_context):
    path = str(config_path('cpg.yaml'))
    node = CpgNode(context=ros_context, cli_args=['--ros-args', '--params-file', path])
    try:
        assert node.get_parameter('rate_hz').value == 100.0
        assert node.status()['gait'] == 'tripod'
    finally:
        node.destroy_node()
    for bad, match in (({'step_length_m': 0.5}, 'feasible range'),
                       ({'gait': 'gallop'}, 'gait'),
                       ({'rate_hz': -1.0}, 'rate_hz'),
                       ({'tick_spin_s': -0.001}, 'tick_spin_s'),
                       ({'tick_spin_s': 0.006}, 'half the tick period')):
        with pytest.raises(CpgConfigError, match=match):
            CpgNode(context=ros_context,
                    parameter_overrides=[Parameter(k, value=v) for k, v in bad.items()])


def test_system_time_ticks_from_the_deadline_thread_and_stops_with_the_node(harness_factory):
    h = harness_factory()
    assert h.node.tick_source == 'thread'
    assert h.spin_until(lambda: len(h.joints) >= 30)
    status = h.node.status()
    assert status['tick_source'] == 'thread' and status['tick_error'] is None
    # Each command is stamped with the deadline it serves, on the 10 ms grid, a late (caught
    # up) one too: the stamps do not say when the thread got to run.
    stamps = np.array([stamp_to_seconds(m.header.stamp) for m in h.joints.messages])
    periods = np.diff(stamps) / 0.01
    assert np.all(periods > 0.5)
    assert np.abs(periods - np.round(periods)).max() < 0.05, periods
    assert status['late_ticks'] >= 0 and h.node._ticker.max_catch_up_s == 0.0  # the default
    assert status['tick_priority'] in (0, 10)  # 10 where SCHED_FIFO is allowed
    ticker = h.node._ticker
    h.close()
    assert not ticker.is_alive()


def test_sim_time_ticks_once_per_period_of_clock_and_stop_when_it_stops(harness_factory):
    """/clock in jumps of three periods: one command per 10 ms of simulated time all the same,
    each stamped with its deadline (an rclpy timer on the ROS clock ticked once per jump:
    20 of these 60)."""
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    h = harness_factory(use_sim_time=True)
    assert h.node.tick_source == 'clock' and h.node.status()['tick_source'] == 'clock'
    clock_pub = create_publisher(h.peer, topics.CLOCK)
    assert h.spin_until(lambda: clock_pub.get_subscription_count() >= 2)  # its own, rclpy's

    def publish(k):
        clock_pub.publish(Clock(clock=Time(sec=100, nanosec=k * 10_000_000)))

    deadlines = h.node._clock_deadlines
    # Best effort: repeat the start until it arrived (it starts the grid, no tick).
    assert h.spin_until(lambda: publish(0) or deadlines.last_ns is not None)
    start = len(h.joints)
    # 0.6 s of simulated time in 30 ms steps, each handled before the next is sent (a burst of
    # more than the joint command QoS depth, 25, may lose commands on their way to this test).
    for k in range(3, 61, 3):
        reading_ns = 100 * 10 ** 9 + k * 10_000_000
        assert h.spin_until(lambda k=k, t=reading_ns: publish(k) or deadlines.last_ns >= t)
    # A dropped message only makes the next jump longer; repeat the last reading until its
    # deadline's command is in.
    assert h.spin_until(lambda: publish(60) or (
        len(h.joints) > start and stamp_to_seconds(h.joints.last.header.stamp) >= 100.6 - 1e-9),
        timeout_s=10.0)
    stamps_ns = [m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec
                 for m in h.joints.messages[start:]]
    assert stamps_ns == [100 * 10 ** 9 + k * 10_000_000 for k in range(1, 61)]
    status = h.node.status()
    assert status['skipped_ticks'] == 0 and status['late_ticks'] >= 20
    # Simulated time stands still: however long the wall clock runs, no further command (a
    # timer on the wall clock would add about 30 in these 0.3 s).
    time.sleep(0.3)
    assert len(h.joints.messages) - start == 60


def test_tick_source_and_priority_are_validated(ros_context):
    node = CpgNode(context=ros_context, parameter_overrides=[
        Parameter('use_sim_time', value=True)])
    try:
        result = node.set_parameters([Parameter('use_sim_time', value=False)])[0]
        assert not result.successful and 'restart' in result.reason
        assert node.get_parameter('use_sim_time').value is True
    finally:
        node.destroy_node()
    with pytest.raises(CpgConfigError, match='/clock'):
        CpgNode(context=ros_context, tick_thread=True,
                parameter_overrides=[Parameter('use_sim_time', value=True)])
    for bad in (-1, 100):  # a wrong type is refused by rclpy when declared
        with pytest.raises(CpgConfigError, match='tick_thread_priority'):
            CpgNode(context=ros_context,
                    parameter_overrides=[Parameter('tick_thread_priority', value=bad)])
    node = CpgNode(context=ros_context, tick_thread=False)
    try:
        assert node.tick_source == 'timer'
    finally:
        node.destroy_node()


def test_step_turn_is_applied_and_bad_turns_refused(harness_factory):
    h = harness_factory()
    assert h.spin_until(lambda: len(h.joints) >= 3)
    h.turn_pub.publish(Float64(data=math.radians(1.0)))
    assert h.spin_until(lambda: h.node._controller.turn_per_step == pytest.approx(
        math.radians(1.0)))
    h.turn_pub.publish(Float64(data=math.nan))
    h.turn_pub.publish(Float64(data=math.radians(10.0)))
    assert h.spin_until(lambda: h.node.status()['rejected']['step_turn'] == 2)
    assert h.node._controller.turn_per_step == pytest.approx(math.radians(1.0))


def test_a_stroke_sent_in_pieces_is_applied_once_it_is_feasible(harness_factory):
    # The gait manager sends step length, offsets and turn on separate topics: a step length
    # infeasible with the old offsets but feasible with the new ones must not be lost.
    h = harness_factory()
    assert h.spin_until(lambda: len(h.joints) >= 3)
    old = [0.03, 0.03, 0.0, 0.0, 0.0, 0.0]
    h.offsets_pub.publish(Float64MultiArray(data=old))
    assert h.spin_until(lambda: h.node.status()['stroke_offsets_m'] == pytest.approx(old))
    h.step_pub.publish(Float64(data=0.15))  # infeasible with `old` (lf's reach)
    assert h.spin_until(lambda: h.node.status()['deferred_stroke_requests'] == 1)
    status = h.node.status()
    assert status['step_length_m'] == pytest.approx(0.10)
    assert status['pending_stroke_request'] == ['step_length']
    new = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    h.offsets_pub.publish(Float64MultiArray(data=new))
    assert h.spin_until(lambda: h.node.status()['step_length_m'] == pytest.approx(0.15))
    status = h.node.status()
    assert status['stroke_offsets_m'] == pytest.approx(new)
    assert status['pending_stroke_request'] == []
    assert status['rejected']['step_length'] == status['rejected']['stroke_offsets'] == 0


def test_the_walk_out_of_the_photograph_posture_is_checked_before_the_command(harness_factory):
    # The check ticks a copy for ~12 ms: made once the posture is reached and again for a
    # stroke that arrives there, so 'walk' does not hold the lock (and the next tick) for it.
    h = harness_factory(photograph_pitch_rad=math.radians(8.0))  # feasible from the pause
    controller = h.node._controller

    def state_is(name):
        return h.states.last is not None and h.states.last.data == name
    h.command_pub.publish(String(data='walk 1'))
    assert h.spin_until(lambda: 'walking' in [m.data for m in h.states.messages])
    assert h.spin_until(lambda: state_is('standing'))
    h.command_pub.publish(String(data='photograph'))
    assert h.spin_until(lambda: state_is('photograph'))
    assert h.spin_until(lambda: controller.walk_from_photograph_known)
    h.offsets_pub.publish(Float64MultiArray(data=[0.002] * 6))
    assert h.spin_until(lambda: h.node.status()['stroke_offsets_m'] == pytest.approx(
        [0.002] * 6))
    assert h.spin_until(lambda: controller.walk_from_photograph_known)
    h.command_pub.publish(String(data='walk 1'))
    assert h.spin_until(lambda: state_is('walking'))
    assert h.node.status()['blend_fallbacks'] == 0


def test_parameters_are_described_checked_on_set_and_live_where_declared(ros_context,
                                                                         executor):
    from param_helpers import RemoteParameters, assert_refused

    # An int for a double is converted, as ros2 param users expect.
    node = CpgNode(context=ros_context, parameter_overrides=[Parameter('rate_hz', value=100)])
    client = Node('cpg_param_client', context=ros_context)
    try:
        assert node.get_parameter('rate_hz').value == 100.0
        executor.add_node(node)
        executor.add_node(client)
        remote = RemoteParameters(executor, client, 'cpg_node')
        rate = remote.describe('rate_hz')
        assert '[Hz]' in rate.description and rate.read_only
        assert (rate.floating_point_range[0].from_value,
                rate.floating_point_range[0].to_value) == (0.0, 1000.0)
        assert 'tripod, wave, ripple' in remote.describe('gait').additional_constraints
        assert '/clock' in remote.describe('use_sim_time').description  # rclpy's own
        assert_refused(remote.set('rate_hz', -5.0), 'read-only')
        assert_refused(remote.set('gait', 'wave'), 'read-only')
        assert node.get_parameter('rate_hz').value == 100.0
        assert_refused(remote.set('status_period_s', 0.0), 'status_period_s', '> 0')
        assert_refused(remote.set('status_period_s', 'often'))
        result = remote.set('status_period_s', 0.25)
        assert result.successful, result.reason
        assert node._status_period == 0.25
        assert_refused(remote.set('use_sim_time', True), 'restart')
    finally:
        executor.remove_node(node)
        executor.remove_node(client)
        node.destroy_node()
        client.destroy_node()


@pytest.mark.parametrize('override, needle', [
    (Parameter('rate_hz', value=-5.0), 'rate_hz: must be > 0 Hz'),
    (Parameter('gait', value='gallop'), 'gait: must be one of tripod, wave, ripple'),
    (Parameter('omega', value='fast'), 'omega: must be a number'),
    (Parameter('tick_thread_priority', value=200), 'tick_thread_priority: must be <= 99'),
])
def test_bad_overrides_fail_in_one_line(ros_context, override, needle):
    with pytest.raises(CpgConfigError, match=needle) as info:
        CpgNode(context=ros_context, parameter_overrides=[override])
    assert '\n' not in str(info.value)


def test_main_exits_2_in_one_line_for_a_bad_parameter():
    from param_helpers import run_module_expecting_exit_2

    line = run_module_expecting_exit_2('hexfft_cpg.cpg_node', '-p', 'rate_hz:=-5.0')
    assert 'rate_hz' in line and 'must be > 0' in line


def test_an_unknown_override_is_reported_not_ignored_silently(ros_context):
    from hexfft_cpg.cpg_parameters import SCHEMA

    node = CpgNode(context=ros_context, tick_thread=False,
                   parameter_overrides=[Parameter('rate_hzz', value=50.0)])
    try:
        assert node.get_parameter('rate_hz').value == 100.0
        assert not node.has_parameter('rate_hzz')
        assert SCHEMA.unknown_overrides(node) == ['rate_hzz']
    finally:
        node.destroy_node()


def test_an_int_for_a_double_in_a_params_file_is_converted(ros_context, tmp_path):
    path = tmp_path / 'cpg.yaml'
    path.write_text('cpg_node:\n  ros__parameters:\n    rate_hz: 100\n    omega: 6\n')
    node = CpgNode(context=ros_context, tick_thread=False,
                   cli_args=['--ros-args', '--params-file', str(path)])
    try:
        assert node.get_parameter('omega').value == 6.0
        assert node._controller.config.omega == 6.0
    finally:
        node.destroy_node()
