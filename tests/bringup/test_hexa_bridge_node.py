"""hexa_bridge_node with the fake HEXA peer on loopback: topics, faults, stop and resume."""

import math
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_helpers import Collector, spin_until, wait_for_subscribers

from hexfft_bringup.hexa.bridge import Mode, Secret
from hexfft_bringup.hexa.fake_peer import PeerConfig
from hexfft_bringup.sim.fake_robot import FakeRobotConfig
from hexfft_bringup.tools.fake_hexa_peer import simulated_peer
from hexfft_cpg.kinematics import standing_posture
from hexfft_interfaces import topics
from hexfft_interfaces.joints import array_from_joint_state, joint_state_from_array
from hexfft_interfaces.ros import create_publisher, create_subscription

pytestmark = pytest.mark.ros

TOKEN_VAR = 'HEXFFT_TEST_HEXA_TOKEN'
TOKEN = 'node-test-token'
CAMERA_YAML = """camera: {width: 160, height: 120, fx: 171.25, fy: 171.25, cx: 79.5, cy: 59.5,
         distortion: [-0.2, 0.05, 0.0, 0.0, 0.0]}
photograph_mount: {x: 0.05, y: 0.0, z: 0.14, pitch_deg: 33.0, yaw_deg: 0.0, roll_deg: 0.0}
"""


@pytest.fixture
def camera_file(tmp_path):
    path = tmp_path / 'camera.yaml'
    path.write_text(CAMERA_YAML)
    return str(path)


@pytest.fixture
def peer(camera_file):
    p = simulated_peer(Secret(TOKEN), PeerConfig(), noise=False, camera_file=camera_file,
                       robot_config=FakeRobotConfig(physics_dt_s=0.005))
    p.start()
    try:
        yield p
    finally:
        p.stop()


class Graph:
    """The bridge node and a test node that commands it and listens to it."""

    def __init__(self, executor, context, url, camera_file, token=TOKEN, monkeypatch=None):
        from rclpy.node import Node

        from hexfft_bringup.hexa.bridge_node import HexaBridgeNode

        monkeypatch.setenv(TOKEN_VAR, token)
        self.bridge = HexaBridgeNode(context=context, parameter_overrides=[
            Parameter('url', value=url), Parameter('token_env', value=TOKEN_VAR),
            Parameter('camera_file', value=camera_file),
            Parameter('camera_rate_hz', value=20.0),
            Parameter('reconnect_initial_s', value=0.05),
            Parameter('reconnect_max_s', value=0.2)])
        self.test = Node('hexa_bridge_test', context=context)
        self.links, self.states, self.images, self.infos = (Collector() for _ in range(4))
        create_subscription(self.test, topics.LINK_STATE, self.links)
        create_subscription(self.test, topics.JOINT_STATES, self.states)
        create_subscription(self.test, topics.CAMERA_IMAGE, self.images)
        create_subscription(self.test, topics.CAMERA_INFO, self.infos)
        self.commands = create_publisher(self.test, topics.JOINT_COMMANDS)
        self.gait = create_publisher(self.test, topics.GAIT_COMMAND)
        self.q = standing_posture(self.bridge.bridge.mapper.model)
        self.streaming = True
        self.t0 = time.monotonic()
        self.test.create_timer(0.01, self._publish)
        self.executor = executor
        executor.add_node(self.bridge)
        executor.add_node(self.test)

    def _publish(self):
        if self.streaming:
            q = self.q.copy()
            q[:, 0] += 0.05 * math.sin(2.0 * (time.monotonic() - self.t0))
            self.commands.publish(joint_state_from_array(q))

    def spin_until(self, predicate, timeout_s=5.0):
        return spin_until(self.executor, predicate, timeout_s)

    def link_is(self, state):
        return self.links.last is not None and self.links.last.data == state

    def close(self):
        self.bridge.destroy_node()
        self.test.destroy_node()


@pytest.fixture
def graph(executor, ros_context, peer, camera_file, monkeypatch):
    g = Graph(executor, ros_context, peer.url, camera_file, monkeypatch=monkeypatch)
    try:
        assert wait_for_subscribers(executor, g.commands)
        yield g
    finally:
        g.close()


def _following(graph):
    return graph.bridge.bridge.mode is Mode.FOLLOWING


def test_streams_commands_camera_feedback_and_link_state(graph, peer):
    assert graph.spin_until(lambda: graph.link_is('up'))
    assert graph.spin_until(lambda: _following(graph) and peer.counters['joint_frames'] > 30)
    # The peer moved its (simulated) servos to what the ROS side commanded.
    snap = peer.snapshot()
    target = graph.bridge.bridge.mapper.to_hexa(graph.q)
    assert np.abs(np.array(snap['command_deg']) - target).max() < 4.0
    assert graph.spin_until(lambda: len(graph.states) > 5 and len(graph.images) > 1
                            and len(graph.infos) > 1)
    q = array_from_joint_state(graph.states.last)
    assert np.abs(q - graph.q).max() < 0.1
    image = graph.images.last
    assert (image.width, image.height, image.encoding) == (160, 120, 'bgr8')
    assert graph.infos.last.k[0] == pytest.approx(171.25)
    # The lens goes out with K: a user's image_proc undistorts what perception undistorts.
    assert list(graph.infos.last.d) == pytest.approx([-0.2, 0.05, 0.0, 0.0, 0.0])
    image_stamps = {(m.header.stamp.sec, m.header.stamp.nanosec) for m in graph.images.messages}
    assert any((m.header.stamp.sec, m.header.stamp.nanosec) in image_stamps
               for m in graph.infos.messages)
    assert peer.violations == 0, peer.counters
    status = graph.bridge.status()
    assert status['frames_sent'] > 30 and status['link_state'] == 'up'


def test_link_dropped_mid_walk_holds_reports_down_and_resumes_only_on_command(graph, peer):
    assert graph.spin_until(lambda: _following(graph) and peer.counters['joint_frames'] > 20)
    seen = len(graph.links)
    peer.drop_link()
    assert graph.spin_until(lambda: peer.held and peer.hold_reason == 'link_lost')
    assert graph.spin_until(lambda: any(m.data == 'down' for m in graph.links.messages[seen:]))
    # The link comes back 'up' and, a few ms later, 'held' (it waits for a resume): look for
    # the 'up' after the 'down', not at the last state, which may be 'held' already.
    down = next(i for i, m in enumerate(graph.links.messages[seen:], start=seen)
                if m.data == 'down')
    assert graph.spin_until(lambda: any(m.data == 'up' for m in graph.links.messages[down:]))
    assert graph.bridge.bridge.resume_required
    # Commands keep coming, but nothing moves the robot until a resume.
    frames = peer.counters['joint_frames']
    graph.spin_until(lambda: False, timeout_s=0.5)
    assert peer.counters['joint_frames'] == frames and peer.held
    assert graph.bridge.status()['commands_ignored'] > 10
    graph.gait.publish(topics.GAIT_COMMAND.msg_type(data='walk'))
    assert graph.spin_until(lambda: peer.counters['joint_frames'] > frames + 20
                            and _following(graph))
    assert not peer.held
    assert peer.violations == 0, peer.counters


def test_stop_on_gait_command_holds_at_once(graph, peer):
    assert graph.spin_until(lambda: _following(graph) and peer.counters['joint_frames'] > 10)
    graph.gait.publish(topics.GAIT_COMMAND.msg_type(data='stop'))
    assert graph.spin_until(lambda: peer.held and peer.hold_reason == 'stop')
    frames = peer.counters['joint_frames']
    graph.spin_until(lambda: False, timeout_s=0.3)
    assert peer.counters['joint_frames'] == frames
    graph.bridge.resume()
    assert graph.spin_until(lambda: peer.counters['joint_frames'] > frames + 5)


def test_bridge_watchdog_holds_when_commands_stop(graph, peer):
    assert graph.spin_until(lambda: _following(graph) and peer.counters['joint_frames'] > 10)
    graph.streaming = False
    assert graph.spin_until(lambda: peer.held and peer.hold_reason == 'watchdog')
    assert peer.counters['holds'] >= 1  # the bridge's hold, not only the peer's own watchdog
    assert graph.bridge.status()['watchdog_holds'] >= 1
    # The link is fine but the robot stopped mid-stride: 'held', so the gait manager stops.
    assert graph.spin_until(lambda: graph.link_is('held'))
    graph.spin_until(lambda: False, timeout_s=0.4)  # heartbeats keep the link alive meanwhile
    assert graph.link_is('held') and peer.counters['heartbeats'] > 2
    assert graph.bridge.link_state == 'held'
    frames = peer.counters['joint_frames']
    graph.streaming = True
    graph.spin_until(lambda: False, timeout_s=0.3)
    assert peer.counters['joint_frames'] == frames  # commands wait for the resume
    graph.bridge.resume()
    assert graph.spin_until(lambda: graph.link_is('up') and
                            peer.counters['joint_frames'] > frames + 5)


def test_wrong_token_is_refused_with_a_clear_error(executor, ros_context, peer, camera_file,
                                                   monkeypatch):
    g = Graph(executor, ros_context, peer.url, camera_file, token='wrong', monkeypatch=monkeypatch)
    try:
        assert g.spin_until(lambda: g.bridge.link.refused is not None)
        assert 'refused the token' in g.bridge.status()['link_refused']
        assert g.spin_until(lambda: g.link_is('down'))
        assert peer.counters['joint_frames'] == 0
    finally:
        g.close()


def test_bad_parameters_fail_loudly(ros_context, monkeypatch):
    from hexfft_bringup.hexa.bridge_node import HexaBridgeNode

    monkeypatch.delenv(TOKEN_VAR, raising=False)
    with pytest.raises(ValueError, match=TOKEN_VAR):
        HexaBridgeNode(context=ros_context, start_link=False, parameter_overrides=[
            Parameter('token_env', value=TOKEN_VAR)])
    monkeypatch.setenv(TOKEN_VAR, TOKEN)
    for name, value, match in (('url', 'http://x', 'url'),
                               ('watchdog_timeout_s', -1.0, 'watchdog_timeout_s'),
                               ('heartbeat_period_s', 0.2, 'heartbeat_period_s')):
        with pytest.raises(ValueError, match=match):
            HexaBridgeNode(context=ros_context, start_link=False, parameter_overrides=[
                Parameter('token_env', value=TOKEN_VAR), Parameter(name, value=value)])


ROBOT_CLOCK_OFFSET_S = 86400.125
"""The fake robot's clock runs this far ahead of this machine's monotonic clock."""


def _peer_with(camera_file, **config):
    return simulated_peer(Secret(TOKEN), PeerConfig(**config), noise=False,
                          camera_file=camera_file,
                          robot_config=FakeRobotConfig(physics_dt_s=0.005)).start()


def _ros_minus_monotonic_ns():
    """System (ROS) clock minus monotonic clock, from the closest of a few paired readings."""
    pairs = []
    for _ in range(20):
        a = time.monotonic_ns()
        wall = time.time_ns()
        b = time.monotonic_ns()
        pairs.append((b - a, wall - (a + b) // 2))
    return min(pairs)[1]


def test_images_are_stamped_with_their_capture_time(executor, ros_context, camera_file,
                                                    monkeypatch):
    peer = _peer_with(camera_file, clock_offset_s=ROBOT_CLOCK_OFFSET_S)
    g = Graph(executor, ros_context, peer.url, camera_file, monkeypatch=monkeypatch)
    try:
        assert wait_for_subscribers(executor, g.commands)
        # The offset is measured (fast pings until the window of 16 is full), then images come.
        assert g.spin_until(lambda: g.bridge.status().get('clock_sync_replies', 0) >= 16, 10.0), \
            g.bridge.status()
        seen = len(g.images)
        assert g.spin_until(lambda: len(g.images) >= seen + 10)
        status = g.bridge.status()
        assert status['time_sync'] and status['camera_stamped_capture'] >= 10
        np.testing.assert_allclose(status['clock_offset_s'], ROBOT_CLOCK_OFFSET_S,
                                   atol=status['clock_error_bound_s'])
        captures = dict(peer.capture_log)              # camera seq -> robot capture time
        by_stamp = {stamp_ns: (t, bound) for t, stamp_ns, bound, _ in g.bridge.camera_stamps}
        ros_minus_mono_ns = _ros_minus_monotonic_ns()
        checked, errors, lags = 0, [], []
        for image in g.images.messages[seen:]:
            stamp_ns = image.header.stamp.sec * 10 ** 9 + image.header.stamp.nanosec
            robot_t, bound = by_stamp[stamp_ns]
            assert robot_t in captures.values()         # the time the peer took it at
            if bound is None:
                continue  # stamped on arrival before the first estimate
            # Where the capture lies on this machine's clock, from the peer's configuration.
            expected_ns = (robot_t - ROBOT_CLOCK_OFFSET_S) * 1e9 + ros_minus_mono_ns
            # Stated bound: the clock-sync error bound (half the least round trip) plus 1 ms
            # for reading two clocks one after the other, in the bridge and here.
            assert abs(stamp_ns - expected_ns) <= (bound + 1e-3) * 1e9, (
                stamp_ns - expected_ns, bound)
            errors.append(abs(stamp_ns - expected_ns) * 1e-6)
            lags.append(next(r for t, s, _, r in g.bridge.camera_stamps if s == stamp_ns)
                        * 1e-6 - (robot_t - ROBOT_CLOCK_OFFSET_S) * 1e3)
            checked += 1
        assert checked >= 10
        print(f'\ncapture stamps: {checked} frames, |stamp - capture| max {max(errors):.3f} ms '
              f'(bound {status["clock_error_bound_s"] * 1e3:.3f} ms + 1 ms); arrival came '
              f'{np.median(lags):.1f} ms (median) after the capture')
        # The estimate exists and is finite; how small it is depends on this machine's load
        # (half the least round trip), what it promises is checked per frame above.
        assert 0.0 < status['clock_error_bound_s'] < math.inf
        # Joint feedback too is stamped with the robot's time of reading it, mapped onto this
        # machine's clock (an hour off if the offset were not applied), before it arrived.
        states = len(g.states)
        assert g.spin_until(lambda: len(g.states) >= states + 5)
        now_ns = g.bridge.get_clock().now().nanoseconds
        for state in g.states.messages[states:]:
            stamp_ns = state.header.stamp.sec * 10 ** 9 + state.header.stamp.nanosec
            assert 0 <= now_ns - stamp_ns < 5e9, (now_ns - stamp_ns) * 1e-9
        assert g.bridge.status()['joint_state_stamped_capture'] >= 5
        assert g.bridge.status().get('joint_state_stamp_implausible', 0) == 0
        assert peer.violations == 0, peer.counters
    finally:
        g.close()
        peer.stop()


def test_a_skill_without_time_sync_gets_arrival_stamps_and_one_warning(
        executor, ros_context, camera_file, monkeypatch):
    peer = _peer_with(camera_file, clock_offset_s=ROBOT_CLOCK_OFFSET_S, time_sync=False)
    g = Graph(executor, ros_context, peer.url, camera_file, monkeypatch=monkeypatch)
    try:
        assert wait_for_subscribers(executor, g.commands)
        assert g.spin_until(lambda: len(g.images) >= 5)
        status = g.bridge.status()
        assert not status['time_sync'] and status['clock_offset_s'] is None
        assert status.get('camera_stamped_capture', 0) == 0
        assert status['camera_stamped_arrival'] >= 5
        assert g.bridge._warned_no_time_sync
        # Arrival stamps: after the capture, on this machine's clock (not a day off).
        ros_minus_mono_ns = _ros_minus_monotonic_ns()
        for t, stamp_ns, bound, received_ns in list(g.bridge.camera_stamps):
            assert bound is None
            capture_ns = (t - ROBOT_CLOCK_OFFSET_S) * 1e9 + ros_minus_mono_ns
            assert capture_ns - 1e6 <= stamp_ns <= received_ns + ros_minus_mono_ns + 1e6
        # The bridge never sent a 1.0 skill a message it does not know.
        assert peer.counters.get('time_syncs', 0) == 0
        assert peer.violations == 0, peer.counters
    finally:
        g.close()
        peer.stop()


def test_parameters_are_described_checked_on_set_and_live_where_declared(
        executor, ros_context, monkeypatch):
    from param_helpers import RemoteParameters, assert_refused
    from rclpy.node import Node

    from hexfft_bringup.hexa.bridge_node import HexaBridgeNode

    monkeypatch.setenv(TOKEN_VAR, TOKEN)
    node = HexaBridgeNode(context=ros_context, start_link=False, parameter_overrides=[
        Parameter('token_env', value=TOKEN_VAR), Parameter('camera_quality', value=90)])
    client = Node('hexa_bridge_param_client', context=ros_context)
    try:
        executor.add_node(node)
        executor.add_node(client)
        remote = RemoteParameters(executor, client, 'hexa_bridge')
        quality = remote.describe('camera_quality')
        assert quality.read_only and quality.description
        assert (quality.integer_range[0].from_value, quality.integer_range[0].to_value) == \
            (1, 100)
        assert_refused(remote.set('url', 'ws://127.0.0.1:1/x'), 'read-only')
        assert_refused(remote.set('engage_tolerance_deg', 0.0), 'engage_tolerance_deg', '> 0')
        assert node.bridge.config.engage_tolerance_deg == 1.0
        assert remote.set('engage_tolerance_deg', 2.5).successful
        assert node.bridge.config.engage_tolerance_deg == 2.5
    finally:
        executor.remove_node(node)
        executor.remove_node(client)
        node.destroy_node()
        client.destroy_node()


@pytest.mark.parametrize('reason', ['servo_overheat', 'watchdog'])
def test_a_held_from_the_robot_stops_the_frames_whatever_its_reason(graph, peer, reason):
    """The robot says it holds, for a reason the bridge knows or not: joint frames stop (the
    commands keep coming), the link state says held, and only a walk resumes."""
    import json

    from hexfft_bringup.hexa import protocol as proto

    assert graph.spin_until(lambda: _following(graph) and peer.counters['joint_frames'] > 10)
    deg = peer.snapshot()['joint_deg']
    peer.send_raw(json.dumps({'type': 'held', 'reason': reason, 'deg': deg}))
    assert graph.spin_until(lambda: graph.bridge.bridge.awaiting_resume)
    assert graph.bridge.bridge.hold_reason == reason
    assert graph.spin_until(lambda: graph.link_is('held'))
    # One WebSocket keeps its order: once a heartbeat sent in the hold has arrived, so has every
    # frame sent before the bridge took the hold.
    heartbeats = peer.counters['heartbeats']
    assert graph.spin_until(lambda: peer.counters['heartbeats'] > heartbeats)
    frames = peer.counters['joint_frames']
    ignored = graph.bridge.status()['commands_ignored']
    graph.spin_until(lambda: False, timeout_s=0.5)
    assert peer.counters['joint_frames'] == frames
    assert graph.bridge.status()['commands_ignored'] > ignored + 10
    assert peer.message_log[-1][0] in (proto.HEARTBEAT, proto.TIME_SYNC)
    graph.gait.publish(topics.GAIT_COMMAND.msg_type(data='walk'))
    assert graph.spin_until(lambda: peer.counters['joint_frames'] > frames + 10)
    assert peer.violations == 0, peer.counters


def test_a_second_joint_commands_publisher_holds_the_robot_until_it_leaves(graph, peer):
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    assert graph.spin_until(lambda: _following(graph) and peer.counters['joint_frames'] > 10)
    other = Context()
    rclpy.init(context=other)
    intruder = Node('hexa_bridge_intruder', context=other)
    try:
        publisher = create_publisher(intruder, topics.JOINT_COMMANDS)
        source = graph.bridge.command_source
        assert graph.spin_until(lambda: publisher.get_subscription_count() >= 1, 10.0)
        far = graph.q.copy()
        far[:, 1] += 10.0

        def flood():
            publisher.publish(joint_state_from_array(far))
            return source.refused > 50

        assert graph.spin_until(flood, 10.0)
        # Neither the intruder's commands nor the owner's reach the robot: the watchdog holds.
        assert graph.spin_until(lambda: peer.held and peer.hold_reason == 'watchdog')
        assert '2 publishers on joint_commands' in source.foreign
        assert 'hexa_bridge_intruder' in source.foreign or 'not named' in source.foreign
        target = graph.bridge.bridge.mapper.to_hexa(far)
        assert np.abs(np.array(peer.snapshot()['command_deg']) - target).max() > 100.0
    finally:
        intruder.destroy_node()
        rclpy.try_shutdown(context=other)
    assert graph.spin_until(lambda: graph.bridge.command_source.foreign is None, 10.0)
    assert peer.violations == 0, peer.counters


def test_camera_info_file_gives_the_published_intrinsics_and_lens(tmp_path, camera_file):
    from hexfft_bringup.hexa.bridge_node import _camera_intrinsics
    from hexfft_perception.camera import CameraIntrinsics
    from hexfft_perception.camera_info import CameraInfoError, CameraInfoFile, write_camera_info

    assert _camera_intrinsics(camera_file, '').distortion == (-0.2, 0.05, 0.0, 0.0, 0.0)
    calibrated = CameraIntrinsics(160, 120, 170.1, 170.4, 80.2, 58.9,
                                  (-0.23, 0.07, 0.001, -0.002, 0.0))
    path = tmp_path / 'camera_info.yaml'
    write_camera_info(path, CameraInfoFile.from_intrinsics(calibrated, camera_name='hexa'))
    read = _camera_intrinsics(camera_file, str(path))
    assert (read.width, read.height) == (160, 120)
    assert [read.fx, read.fy, read.cx, read.cy] == pytest.approx([170.1, 170.4, 80.2, 58.9])
    assert list(read.distortion) == pytest.approx(list(calibrated.distortion))
    with pytest.raises(CameraInfoError, match='does not exist'):
        _camera_intrinsics(camera_file, str(tmp_path / 'missing.yaml'))
