"""HexaLink against the fake HEXA peer on loopback (no ROS): handshake, token, faults, backoff."""

import contextlib
import threading
import time

import numpy as np
import pytest
from ros_helpers import wait_until

from hexfft_bringup.hexa import protocol as proto
from hexfft_bringup.hexa.bridge import Secret
from hexfft_bringup.hexa.fake_peer import PeerConfig
from hexfft_bringup.hexa.link import Backoff, HexaLink, LinkHandlers, validate_url
from hexfft_bringup.sim.fake_robot import FakeRobotConfig
from hexfft_bringup.tools.fake_hexa_peer import simulated_peer

TOKEN = Secret('test-token-123')


class Recorder(LinkHandlers):
    def __init__(self):
        self.states, self.messages, self.frames, self.dropped = [], [], [], []
        self.welcomes = []
        self.lock = threading.Lock()

    def on_link_state(self, state, detail):
        with self.lock:
            self.states.append((state, detail))

    def on_welcome(self, msg, now):
        self.welcomes.append(msg)

    def on_robot_message(self, msg, now):
        self.messages.append(msg)

    def on_camera_frame(self, frame, received_ns):
        self.frames.append(frame)

    def on_dropped(self, code, detail):
        self.dropped.append(code)


@pytest.fixture
def peer():
    p = simulated_peer(TOKEN, PeerConfig(camera_enabled=False), noise=False,
                       robot_config=FakeRobotConfig(physics_dt_s=0.005))
    p.start()
    try:
        yield p
    finally:
        p.stop()


def _link(url, handlers, token=TOKEN, **kwargs):
    kwargs.setdefault('backoff', Backoff(0.05, 0.2, 2.0, jitter=0.0))
    return HexaLink(url, token, lambda t: proto.hello(t, 100, 250, 50, 0, 85), handlers,
                    **kwargs)


@pytest.fixture
def linked(peer):
    rec = Recorder()
    link = _link(peer.url, rec)
    link.start()
    try:
        assert wait_until(lambda: link.state == 'up'), rec.states
        yield peer, link, rec
    finally:
        link.stop()


def test_url_validation():
    assert validate_url('ws://127.0.0.1:7590/hexfft')
    for bad in ('', 'http://127.0.0.1/', 'ws://user:pw@127.0.0.1/', 'nonsense'):
        with pytest.raises(ValueError):
            validate_url(bad)


def test_handshake_welcome_and_feedback(linked):
    peer, link, rec = linked
    welcome = rec.welcomes[0]
    assert welcome['version'] == proto.PROTOCOL_VERSION
    assert welcome['hold_timeout_ms'] == 250
    assert wait_until(lambda: any(m['type'] == 'joint_state' for m in rec.messages))
    assert [s for s, _ in rec.states[:2]] == ['connecting', 'up']
    # The peer validates what the link sends: a good frame moves it, a bad one is an error.
    link.send(proto.encode(proto.joints(1, welcome['deg'], 10)))
    assert wait_until(lambda: peer.counters['joint_frames'] == 1)
    bad = proto.joints(2, welcome['deg'], 10)
    bad['deg'][3][1] = 171.0
    link.send(proto.encode(bad))
    assert wait_until(lambda: any(m['type'] == 'error' for m in rec.messages))
    error = next(m for m in rec.messages if m['type'] == 'error')
    assert error['code'] == proto.OUT_OF_RANGE and '[3][1]' in error['message']
    assert peer.counters['violation_out_of_range'] == 1
    assert wait_until(lambda: any(m['type'] == 'held' and m['reason'] == 'error'
                                for m in rec.messages))
    link.send(proto.encode(proto.heartbeat(2)))  # seq 2 again: stale
    assert wait_until(lambda: peer.counters['violation_stale'] == 1)


def test_frames_handed_over_while_the_loop_stalls_are_all_sent(linked):
    """A stall of the link's loop (here: a sleep in it) queues every frame handed over
    meanwhile before the sender runs again; none of those 45 is dropped."""
    peer, link, rec = linked
    deg = rec.welcomes[0]['deg']
    asleep = threading.Event()
    link._loop.call_soon_threadsafe(lambda: asleep.set() or time.sleep(0.2))
    assert asleep.wait(5.0)
    for seq in range(1, 46):
        assert link.send(proto.encode(proto.joints(seq, deg, 10)))
    assert wait_until(lambda: peer.counters['joint_frames'] == 45), peer.counters
    assert link.counters['frames_dropped_backpressure'] == 0
    assert [seq for seq, _ in list(peer.receive_log)[-45:]] == list(range(1, 46))
    assert peer.violations == 0, peer.counters


def test_corrupt_oversized_and_out_of_schema_frames_are_dropped_and_counted(linked):
    peer, link, rec = linked
    peer.send_corrupt()
    peer.send_oversized()
    peer.send_out_of_schema()
    assert wait_until(lambda: link.counters['dropped'] == 10), link.counters
    assert link.counters['dropped_corrupt'] == 4
    assert link.counters['dropped_too_large'] == 2
    assert link.counters['dropped_schema'] == 4
    assert sorted(set(rec.dropped)) == ['corrupt', 'schema', 'too_large']
    # The link stayed up and still delivers good messages.
    assert link.state == 'up' and link.counters['sessions'] == 1
    count = len(rec.messages)
    assert wait_until(lambda: len(rec.messages) > count + 2)


def test_wrong_token_is_refused_with_a_clear_error_and_not_retried(peer):
    rec = Recorder()
    link = _link(peer.url, rec, token=Secret('not-the-token'))
    link.start()
    try:
        assert wait_until(lambda: link.refused is not None)
        assert 'refused the token' in link.refused and 'unauthorized' in link.refused
        assert 'not-the-token' not in link.refused
        assert wait_until(lambda: link._thread is not None and not link._thread.is_alive())
        assert link.state == 'down' and link.counters['connect_attempts'] == 1
        assert peer.counters['refused_token'] == 1
    finally:
        link.stop()
    peer.refuse_token = True
    rec2 = Recorder()
    link2 = _link(peer.url, rec2)
    link2.start()
    try:
        assert wait_until(lambda: link2.refused is not None)
    finally:
        link2.stop()


def test_dropped_link_reconnects_with_backoff(linked):
    peer, link, rec = linked
    peer.drop_link()
    assert wait_until(lambda: link.counters['sessions'] == 2 and link.state == 'up')
    states = [s for s, _ in rec.states]
    assert states.count('up') == 2 and 'down' in states[states.index('up'):]
    assert peer.counters['held_link_lost'] >= 1


def test_unreachable_robot_retries_with_growing_delays():
    rec = Recorder()
    import socket
    with socket.socket() as s:  # a free port nobody listens on
        s.bind(('127.0.0.1', 0))
        port = s.getsockname()[1]
    link = _link(f'ws://127.0.0.1:{port}/hexfft', rec,
                 backoff=Backoff(0.02, 0.08, 2.0, jitter=0.0))
    link.start()
    try:
        assert wait_until(lambda: link.counters['connect_attempts'] >= 4)
        assert link.backoff.attempts >= 3 and link.state in ('down', 'connecting')
        assert 'cannot open the link' in link.last_error
    finally:
        link.stop()


def test_peer_holds_by_itself_when_the_bridge_goes_silent(linked):
    peer, link, rec = linked
    deg = rec.welcomes[0]['deg']
    link.send(proto.encode(proto.joints(1, deg, 10)))
    assert wait_until(lambda: peer.counters['joint_frames'] == 1)
    assert wait_until(lambda: peer.held and peer.hold_reason == 'watchdog', timeout_s=3.0)
    assert wait_until(lambda: any(m['type'] == 'held' and m['reason'] == 'watchdog'
                                for m in rec.messages))


def test_peer_rejects_frames_above_its_rate(linked):
    peer, link, rec = linked
    deg = rec.welcomes[0]['deg']
    # 120 frames as fast as the link takes them (in batches below its outbox of 32): far above
    # 200 Hz and the burst of 50 frames.
    for batch in range(4):
        for seq in range(30 * batch + 1, 30 * batch + 31):
            link.send(proto.encode(proto.joints(seq, deg, 10)))
        assert wait_until(lambda n=30 * (batch + 1): link.counters['frames_sent'] >= n)
    assert wait_until(lambda: peer.counters['violation_rate_exceeded'] > 0)
    assert wait_until(lambda: any(m['type'] == 'error' and m['code'] == 'rate_exceeded'
                                for m in rec.messages))
    assert link.state == 'up'


def test_peer_camera_frames_decode(peer):
    cam = simulated_peer(TOKEN, PeerConfig(), noise=False,
                         robot_config=FakeRobotConfig(physics_dt_s=0.005))
    cam.start()
    rec = Recorder()
    link = HexaLink(cam.url, TOKEN, lambda t: proto.hello(t, 100, 250, 0, 20, 80), rec)
    link.start()
    try:
        assert wait_until(lambda: len(rec.frames) >= 2)
        import cv2
        image = cv2.imdecode(np.frombuffer(rec.frames[0].jpeg, np.uint8), cv2.IMREAD_COLOR)
        intr = cam.simulation.camera.intrinsics
        assert image.shape == (intr.height, intr.width, 3)
        assert rec.frames[1].seq == rec.frames[0].seq + 1
    finally:
        link.stop()
        cam.stop()


class _RecordingRobot:
    """A robot that is not the simulation: it moves its joints to each command at once."""

    def __init__(self, q):
        self.joint_positions = q.copy()
        self.time_s = 0.0
        self.body_transform = np.eye(4)
        self.footfalls, self.body_path = [], []
        self.commands = []

    def set_command(self, q):
        self.commands.append(np.array(q))
        self.joint_positions = np.array(q)

    def advance(self, dt_s):
        self.time_s += dt_s

    def measured_joint_positions(self):
        return self.joint_positions.copy()

    def summary(self):
        return {'commands': len(self.commands)}


def test_the_peer_drives_any_robot_behind_its_plant_interface():
    import types

    from hexfft_bringup.hexa.fake_peer import FakeHexaPeer
    from hexfft_cpg.kinematics import load_hexa_model, standing_posture

    model = load_hexa_model()
    robot = _RecordingRobot(standing_posture(model))
    camera = types.SimpleNamespace(intrinsics=types.SimpleNamespace(width=64, height=48),
                                   render=lambda pose: np.zeros((48, 64, 3), np.uint8))
    plant = types.SimpleNamespace(model=model, robot=robot, camera=camera)
    peer = FakeHexaPeer(TOKEN, plant, PeerConfig(camera_enabled=False)).start()
    rec = Recorder()
    link = _link(peer.url, rec)
    link.start()
    try:
        assert wait_until(lambda: link.state == 'up'), rec.states
        target = np.array(rec.welcomes[0]['deg'])
        target[0, 0] += 5.0
        link.send(proto.encode(proto.joints(1, target.tolist(), 10)))
        expected = peer.mapper.from_hexa(target)
        assert wait_until(lambda: np.allclose(robot.joint_positions, expected, atol=1e-9))
        assert wait_until(lambda: any(m['type'] == 'joint_state' for m in rec.messages))
        assert peer.snapshot()['summary']['commands'] == len(robot.commands) > 0
    finally:
        link.stop()
        peer.stop()


def test_busy_is_retried_with_backoff_until_the_robot_is_free(peer):
    """Another bridge holds the session: ``busy`` is not final, the link retries and comes up
    once the other one has left."""
    from websockets.sync.client import connect

    stack = contextlib.ExitStack()
    other = stack.enter_context(connect(peer.url))
    other.send(proto.encode(proto.hello(TOKEN.reveal(), 100, 250, 0, 0, 85)))
    assert proto.decode_robot_message(other.recv(timeout=5.0))['type'] == proto.WELCOME
    stop = threading.Event()

    def keep_alive():  # a live session: heartbeats within its hold timeout
        seq = 0
        while not stop.wait(0.05):
            seq += 1
            other.send(proto.encode(proto.heartbeat(seq)))

    feeder = threading.Thread(target=keep_alive)
    feeder.start()
    rec = Recorder()
    link = _link(peer.url, rec)
    link.start()
    try:
        assert wait_until(lambda: link.counters['refused_busy'] >= 2), link.counters
        assert link.refused is None and 'busy' in link.last_error
        stop.set()
        feeder.join()
        stack.close()
        assert wait_until(lambda: link.state == 'up', timeout_s=10.0), rec.states
    finally:
        stop.set()
        link.stop()
        stack.close()


def test_a_half_open_session_is_freed_after_its_hold_timeout(peer):
    """A session whose bridge went silent (a half-open connection) does not lock the robot:
    after its hold timeout a new bridge takes over."""
    from websockets.sync.client import connect

    with connect(peer.url) as stale:
        stale.send(proto.encode(proto.hello(TOKEN.reveal(), 100, 250, 0, 0, 85)))
        assert proto.decode_robot_message(stale.recv(timeout=5.0))['type'] == proto.WELCOME
        rec = Recorder()
        link = _link(peer.url, rec)
        link.start()
        try:
            assert wait_until(lambda: link.state == 'up', timeout_s=10.0), rec.states
            assert peer.counters['sessions_replaced'] == 1
        finally:
            link.stop()


def test_a_connection_the_bridge_closed_says_why():
    """Invalid UTF-8 or an oversized message: the library closes (1007, 1009), and the reason
    is named instead of 'connection lost'."""
    from websockets.exceptions import ConnectionClosedError
    from websockets.frames import Close

    from hexfft_bringup.hexa.link import _describe

    exc = ConnectionClosedError(None, Close(1007, 'invalid start byte'))
    assert _describe(exc) == 'closed by the bridge (1007 invalid start byte)'
    assert _describe(ConnectionClosedError(Close(4001, 'unauthorized'), None)) == \
        'closed by the robot (4001 unauthorized)'
    assert _describe(ConnectionClosedError(None, None)) == 'connection lost'
