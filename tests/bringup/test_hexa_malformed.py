"""Malformed robot frames against the bridge node: each named in one log line, and survived.

A scripted robot side (:class:`hexfft_bringup.hexa.scripted_peer.ScriptedPeer`) sends the
bridge, while it streams joint frames, every kind of malformed input the protocol defines
(docs/hexa-protocol.md: "What the bridge does with bad robot frames", the schemas of the robot's
messages). For each the bridge must name it in one log line (rate-limited per kind), keep the
link (or, for what the WebSocket library itself refuses, reconnect and hold until a resume)
and never stream joint frames over a ``held``, malformed or not.
"""

import json
import math
import struct
import threading
import time

import pytest
from rclpy.parameter import Parameter

from hexfft_bringup.hexa import protocol as proto
from hexfft_bringup.hexa.bridge import JointMapper, Mode
from hexfft_bringup.hexa.bridge_node import problem_kind
from hexfft_bringup.hexa.scripted_peer import ScriptedPeer
from hexfft_bringup.tools.fake_hexa_peer import ready_posture
from hexfft_cpg.kinematics import load_hexa_model
from hexfft_interfaces.joints import joint_state_from_array

pytestmark = pytest.mark.ros

TOKEN_VAR = 'HEXFFT_TEST_HEXA_TOKEN'
TOKEN = 'malformed-test-token'
DEG = [[90.0, 80.0, 130.0]] * 6
JPEG = b'\xff\xd8' + b'\x00' * 64 + b'\xff\xd9'


def _wait(predicate, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()


def _text(msg):
    return json.dumps(msg, allow_nan=True)


def _state(**fields):
    msg = {'type': 'joint_state', 'seq': 10 ** 6, 't': 1.0, 'source': 'commanded', 'deg': DEG}
    msg.update(fields)
    return _text(msg)


# (name, data, words the log line must contain); the link stays up after each.
MALFORMED = [
    ('camera frame with a wrong magic', b'XXXX' + struct.pack('>Id', 1, 1.0) + JPEG,
     ['camera', 'magic']),
    ('camera frame shorter than its header', b'HXC1\x00', ['camera', 'too short']),
    ('camera frame with a truncated JPEG', proto.CAMERA_HEADER.pack(b'HXC1', 1, 1.0) +
     JPEG[:-2], ['camera', 'JPEG']),
    ('camera frame with a non-finite time', proto.CAMERA_HEADER.pack(b'HXC1', 1, math.nan) +
     JPEG, ['camera', 'non-finite']),
    ('camera frame over 2 MiB', proto.CAMERA_HEADER.pack(b'HXC1', 1, 1.0) + b'\xff\xd8' +
     b'\x00' * (proto.DEFAULT_MAX_JPEG_BYTES + 1) + b'\xff\xd9', ['too_large', 'camera']),
    ('text of 513 KiB', _text({'type': 'heartbeat', 'seq': 1, 'pad': 'x' * 513 * 1024}),
     ['too_large', 'exceeds']),
    ('text that is not JSON', '{"type": "heartbeat", "seq": ', ['corrupt', 'not a JSON']),
    ('JSON that is not an object', '[1, 2, 3]', ['corrupt', 'JSON object']),
    ('JSON nested too deep', '[' * 30000 + ']' * 30000, ['corrupt']),
    ('a message without type', _text({'seq': 1}), ['schema', 'unknown message type None']),
    ('an unknown type', _text({'type': 'teleport', 'x': 1}), ['schema', 'teleport']),
    ('a bridge message from the robot', _text(proto.joints(1, DEG, 10)),
     ['schema', 'not expected here']),
    ('a second welcome', proto.encode(proto.welcome('again', DEG, 250, 200, 0, 0, 0.0)),
     ['schema', 'second welcome']),
    ('a string where an integer belongs', _state(seq='7'),
     ['schema', 'joint_state.seq must be an integer']),
    ('a fractional integer', _text({'type': 'heartbeat', 'seq': 7.5}),
     ['schema', 'heartbeat.seq must be an integer']),
    ('a negative seq', _text({'type': 'heartbeat', 'seq': -3}), ['schema', 'heartbeat.seq']),
    ('NaN', _state(t=math.nan), ['corrupt', 'NaN is not JSON']),
    ('Infinity in a joint', _state(deg=[[90.0, math.inf, 130.0]] + DEG[1:]),
     ['corrupt', 'Infinity is not JSON']),
    ('a number too large for a double', _state().replace('"t": 1.0', '"t": 1e400'),
     ['schema', 'joint_state.t must be a finite number']),
    ('five legs', _state(deg=DEG[:5]), ['schema', 'list of 6 legs']),
    ('a leg of two joints', _state(deg=DEG[:2] + [[90.0, 80.0]] + DEG[3:]),
     ['schema', 'deg[2] must be a list of 3']),
    ('an unknown source', _state(source='guessed'), ['schema', 'source']),
    ('an error with an unknown code', _text({'type': 'error', 'code': 'oops', 'message': 'm',
                                             'seq': None, 'fatal': False}),
     ['schema', 'error.code']),
    ('an error whose fatal is not a boolean', _text({
        'type': 'error', 'code': 'schema', 'message': 'm', 'seq': None, 'fatal': 'yes'}),
     ['schema', 'error.fatal']),
    ('a time_sync_reply sent before it was received', _text({
        'type': 'time_sync_reply', 'seq': 1, 't0': 1.0, 't1': 2.0, 't2': 1.5}),
     ['schema', 't2']),
    ('a joint_state repeating the last seq', lambda peer: _repeated_state(peer),
     ['stale', 'joint_state seq']),
]


def _repeated_state(peer):
    """Sends a valid joint_state, returns one with the same seq."""
    seq = peer.next_seq()
    assert peer.send_raw(_state(seq=seq))
    return _state(seq=seq)

# Malformed held messages: named, and obeyed (the robot said it holds).
MALFORMED_HELD = [
    ('a held with an empty reason', _text({'type': 'held', 'reason': '', 'deg': DEG})),
    ('a held with a reason over 64 characters', _text({'type': 'held', 'reason': 'r' * 65,
                                                       'deg': DEG})),
    ('a held with four legs', _text({'type': 'held', 'reason': 'driver', 'deg': DEG[:4]})),
]


@pytest.fixture
def peer():
    deg = JointMapper(load_hexa_model()).to_hexa(ready_posture())
    p = ScriptedPeer(TOKEN, deg).start()
    try:
        yield p
    finally:
        p.stop()


@pytest.fixture
def bridge(ros_context, peer, monkeypatch):
    from hexfft_bringup.hexa.bridge_node import HexaBridgeNode

    monkeypatch.setenv(TOKEN_VAR, TOKEN)
    node = HexaBridgeNode(context=ros_context, parameter_overrides=[
        Parameter('url', value=peer.url), Parameter('token_env', value=TOKEN_VAR),
        Parameter('camera_rate_hz', value=0.0), Parameter('warn_period_s', value=60.0),
        Parameter('reconnect_initial_s', value=0.05),
        Parameter('ready_joint_positions', value=[float(v) for v in ready_posture().ravel()])])
    try:
        yield node
    finally:
        node.destroy_node()


class _Cpg:
    """Joint commands at about 100 Hz from a thread, as the CPG would send them."""

    def __init__(self, bridge):
        self._bridge = bridge
        self._q = bridge.bridge.mapper.from_hexa(bridge.bridge.ready_deg)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        k = 0
        while not self._stop.is_set():
            q = self._q.copy()
            q[:, 0] += 0.01 * math.sin(0.05 * k)
            k += 1
            self._bridge._on_joint_commands(joint_state_from_array(q))
            time.sleep(0.01)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


def _lines(bridge):
    return [line for _, line in list(bridge.link_warnings)]


def _frames_after(peer, t_ns):
    return [t for t in peer.joint_frame_times_ns() if t > t_ns]


def _following(bridge, peer):
    """Resume (a walk) and wait until joint frames flow again."""
    bridge.resume()
    start = time.monotonic_ns()
    assert _wait(lambda: bridge.bridge.mode in (Mode.ENGAGING, Mode.FOLLOWING) and
                 len(_frames_after(peer, start)) >= 5, 10.0), bridge.status()


def test_malformed_robot_frames_are_named_and_survived(bridge, peer):
    assert bridge.wait_for_link(10.0), bridge.status()
    assert _wait(lambda: bridge.bridge.mode is Mode.HELD, 20.0), bridge.status()
    with _Cpg(bridge):
        _following(bridge, peer)
        named = []
        for name, data, words in MALFORMED:
            before = len(_lines(bridge))
            assert peer.send_raw(data(peer) if callable(data) else data), name
            assert _wait(lambda before=before: len(_lines(bridge)) > before, 5.0), \
                f'{name}: no log line'
            new = _lines(bridge)[before:]
            assert len(new) == 1, f'{name}: {new}'
            assert all(w in new[0] for w in words), f'{name}: {new[0]!r} lacks {words}'
            named.append(name)
            # Still up, still streaming: frames keep reaching the robot.
            mark = time.monotonic_ns()
            assert _wait(lambda mark=mark: len(_frames_after(peer, mark)) >= 3, 5.0), name
            assert bridge.link_state == 'up' and peer.sessions == 1, (name, bridge.status())
        for name, data in MALFORMED_HELD:
            before = len(_lines(bridge))
            assert peer.send_raw(data), name
            assert _wait(lambda: bridge.bridge.awaiting_resume, 5.0), f'{name}: not obeyed'
            assert _wait(lambda before=before: len(_lines(bridge)) >= before + 2, 5.0), \
                _lines(bridge)
            new = _lines(bridge)[before:]
            assert any('dropped a frame' in line and 'held' in line for line in new), new
            assert any(line.startswith('the robot holds') for line in new), new
            # No joint frame after the robot said it holds, while commands keep coming.
            time.sleep(0.1)
            mark = time.monotonic_ns()
            time.sleep(0.1)
            assert _frames_after(peer, mark) == [], f'{name}: streamed over a held'
            assert bridge.link_state == 'held', bridge.link_state
            named.append(name)
            _following(bridge, peer)
        # What the WebSocket library refuses ends the connection: the bridge names the close,
        # reconnects and holds until a resume.
        for name, data, code in (('invalid UTF-8 in a text frame', 'invalid', 1007),
                                 ('a message over 16 MiB', b'\x00' * (16 * 2 ** 20 + 1), 1009)):
            sessions, before = peer.sessions, len(_lines(bridge))
            if code == 1007:
                sent = _send_invalid_utf8(peer)
            else:
                sent = peer.send_raw(data)
            assert sent, name
            assert _wait(lambda sessions=sessions: peer.sessions > sessions and
                         bridge.link_state == 'held',
                         10.0), (name, bridge.status())
            new = _lines(bridge)[before:]
            assert any(f'closed by the bridge ({code}' in line for line in new), (name, new)
            assert bridge.bridge.awaiting_resume
            mark = time.monotonic_ns()
            time.sleep(0.1)
            assert _frames_after(peer, mark) == [], f'{name}: streamed after the reconnect'
            named.append(name)
            _following(bridge, peer)
    print(f'\n{len(named)} kinds of malformed robot input named and survived:')
    for name in named:
        print(f'  - {name}')
    assert len(named) >= 17


def _send_invalid_utf8(peer):
    """A text frame whose payload is not UTF-8 (websockets refuses to build one)."""
    import asyncio

    from websockets.frames import Frame, Opcode

    ws, loop = peer._ws, peer._loop

    async def send():
        ws.protocol.send_frame(Frame(Opcode.TEXT, b'{"type": "\xff\xfe"}'))
        ws.send_data()
        return True

    return asyncio.run_coroutine_threadsafe(send(), loop).result(5.0)


def test_one_line_per_kind_however_many_frames(bridge, peer):
    """Fifty bad frames of one kind and one of another: two lines, not one, not fifty."""
    assert bridge.wait_for_link(10.0)
    before = len(_lines(bridge))
    for k in range(50):
        peer.send_raw(_state(deg=DEG[:5], seq=10 ** 6 + k))
    peer.send_raw('not json')
    assert _wait(lambda: bridge.status().get('link_dropped', 0) >= 51, 5.0), bridge.status()
    new = _lines(bridge)[before:]
    assert len(new) == 2, new
    assert bridge.status()['warnings_held_back'] >= 49


def test_problem_kinds_ignore_values():
    """The bridge's warnings are throttled per kind of problem (hexfft_interfaces.logs.
    ReasonThrottle, tested in tests/interfaces/test_logs.py): the values do not make a kind."""
    a = problem_kind('schema', 'joint_state.deg[2][1] must be a finite number, got nan')
    b = problem_kind('schema', 'joint_state.deg[4][0] must be a finite number, got inf')
    c = problem_kind('schema', 'joint_state.seq must be an integer, got 7.5')
    assert a == b != c
    assert problem_kind('corrupt', 'x' * 10_000) != problem_kind('schema', 'x' * 10_000)
