"""hexa_bridge core: conversions, limits, watchdog, start-up, stop/resume, backoff, token."""

import os

import numpy as np
import numpy.testing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexfft_bringup.hexa import protocol as proto
from hexfft_bringup.hexa.bridge import (
    BridgeConfig,
    HexaBridge,
    JointMapper,
    Mode,
    Secret,
    load_token,
)
from hexfft_bringup.hexa.link import Backoff
from hexfft_cpg.kinematics import load_hexa_model, standing_posture
from hexfft_interfaces.joints import HEXA_LEG_INDEX

MODEL = load_hexa_model()
READY = standing_posture(MODEL)
LOWER = np.array(proto.HEXA_MIN_DEG)
UPPER = np.array(proto.HEXA_MAX_DEG)


def _bridge(**config):
    mapper = JointMapper(MODEL, margin_deg=0.5)
    return HexaBridge(mapper, READY, BridgeConfig(**config))


def _joints(messages):
    return [m for m in messages if m['type'] == proto.JOINTS]


def _started(bridge, now=0.0):
    """Bring a bridge up, already at the ready posture, and let the start-up finish."""
    out = bridge.on_session_up(bridge.ready_deg, now)
    assert bridge.mode is Mode.STARTUP and _joints(out)
    out = bridge.tick(now + 0.02)
    assert bridge.mode is Mode.HELD and bridge.hold_reason == 'startup'
    return now + 0.02


def test_mapper_uses_hexa_leg_numbers_offsets_and_signs():
    mapper = JointMapper(MODEL, margin_deg=0.0)
    q = np.zeros((6, 3))
    q[2] = [0.1, 0.2, 0.3]  # canonical lm = HEXA leg 5
    deg = mapper.to_hexa(q)
    npt.assert_allclose(deg[HEXA_LEG_INDEX[2]], MODEL.to_hexa_degrees(q[2]))
    npt.assert_allclose(deg[5], [90 + 5.7295779, 90 - 11.4591559, 45 + 17.1887339], atol=1e-6)
    npt.assert_allclose(deg[0], [90.0, 90.0, 45.0])
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.5, 0.5, (6, 3))
    npt.assert_allclose(mapper.from_hexa(mapper.to_hexa(q)), q, atol=1e-12)
    with pytest.raises(ValueError):
        mapper.to_hexa(np.zeros(18))
    with pytest.raises(ValueError):
        JointMapper(MODEL, margin_deg=80.0)


def test_config_is_validated():
    with pytest.raises(ValueError, match='watchdog_timeout_s'):
        BridgeConfig(watchdog_timeout_s=0.0)
    with pytest.raises(ValueError, match='max_speed_deg_s'):
        BridgeConfig(max_speed_deg_s=(1.0, 2.0))
    with pytest.raises(ValueError, match='ready_speed'):
        BridgeConfig(ready_speed_deg_s=500.0)
    with pytest.raises(ValueError):
        BridgeConfig(min_move_ms=50, max_move_ms=10)


def test_start_up_moves_slowly_to_the_ready_posture():
    bridge = _bridge(ready_speed_deg_s=30.0)
    far = bridge.ready_deg.copy()
    far[:, 1] -= 20.0  # every femur 20 deg away
    out = bridge.on_session_up(far, 0.0)
    frames, now = _joints(out), 0.0
    tick = bridge.config.tick_period_s
    assert tick == 0.01  # the command rate: the robot gets 100 Hz from the first frame
    while bridge.mode is Mode.STARTUP:
        now += tick
        frames += _joints(bridge.tick(now))
        assert now < 2.0
    degs = np.array([f['deg'] for f in frames])
    steps = np.abs(np.diff(degs, axis=0))
    assert steps.max() <= 30.0 * tick + 1e-3
    npt.assert_allclose(degs[-1], bridge.ready_deg, atol=1e-3)
    assert 20.0 / 30.0 - 0.05 <= now <= 20.0 / 30.0 + 0.1
    assert all(f['duration_ms'] == 10 for f in frames)
    # Commands during the start-up are ignored.
    bridge2 = _bridge()
    bridge2.on_session_up(far, 0.0)
    assert bridge2.on_command(READY, 0.01) == []
    assert bridge2.counters['commands_ignored'] == 1


def test_follows_commands_with_durations_matched_to_their_rate():
    bridge = _bridge()
    now = _started(bridge)
    frames = []
    for _ in range(40):  # 50 Hz commands
        now += 0.02
        frames += _joints(bridge.on_command(READY, now))
    assert bridge.mode is Mode.FOLLOWING
    assert len(frames) == 40
    assert frames[-1]['duration_ms'] == 20
    npt.assert_allclose(frames[-1]['deg'], bridge.ready_deg, atol=1e-3)
    seqs = [f['seq'] for f in frames]
    assert seqs == sorted(set(seqs))


def test_slew_limit_caps_every_step():
    bridge = _bridge(max_speed_deg_s=(100.0, 100.0, 100.0))
    now = _started(bridge)
    for _ in range(100):  # engage fully on the ready posture
        now += 0.01
        bridge.on_command(READY, now)
    assert bridge.mode is Mode.FOLLOWING
    jump = READY.copy()
    jump[:, 0] += 0.5  # 28.6 deg at once
    now += 0.01
    frame = _joints(bridge.on_command(jump, now))[0]
    step = np.abs(np.array(frame['deg']) - bridge.ready_deg)
    assert step.max() == pytest.approx(100.0 * 0.01, abs=1e-3)
    assert bridge.counters['slew_limited_frames'] >= 1


def test_a_step_at_the_slew_limit_but_for_rounding_is_not_counted_as_limited():
    # The CPG keeps its steps to the same speed; measured through the bridge, its steps at that
    # speed came out 1e-13 deg over it, and 2-6 % of a walk's frames counted as slew-limited.
    bridge = _bridge(max_speed_deg_s=(100.0, 100.0, 100.0))
    now = _started(bridge)
    for _ in range(100):
        now += 0.01
        bridge.on_command(READY, now, stamp_s=now)
    assert bridge.mode is Mode.FOLLOWING
    before = bridge.counters['slew_limited_frames']
    # 1.0 deg (the limit over a 10 ms frame) and a hair, on every coxa.
    step_rad = np.radians(1.0) * (1 + 1e-12)
    q = READY.copy()
    for _ in range(5):
        q[:, 0] += step_rad
        now += 0.01
        _joints(bridge.on_command(q, now, stamp_s=now))
    assert bridge.counters['slew_limited_frames'] == before
    q[:, 0] += 2 * step_rad  # twice the limit: cut, counted
    now += 0.01
    _joints(bridge.on_command(q, now, stamp_s=now))
    assert bridge.counters['slew_limited_frames'] == before + 1


def test_watchdog_holds_then_heartbeats_and_re_engages_slowly_only_after_a_resume():
    bridge = _bridge(watchdog_timeout_s=0.1)
    now = _started(bridge)
    for _ in range(10):
        now += 0.01
        bridge.on_command(READY, now)
    last_command = now
    out = []
    while not any(m['type'] == proto.HOLD for m in out):
        now += 0.02
        out = bridge.tick(now)
    assert 0.1 <= now - last_command <= 0.1 + 0.02 + 1e-9
    assert out == [{'type': 'hold', 'seq': out[0]['seq'], 'reason': 'watchdog'}]
    assert bridge.mode is Mode.HELD and bridge.counters['watchdog_holds'] == 1
    beats = []
    for _ in range(10):
        now += 0.02
        beats += bridge.tick(now)
    assert len(beats) >= 3 and all(m['type'] == proto.HEARTBEAT for m in beats)
    # The robot stopped mid-stride: fresh commands wait for a person's resume ...
    assert bridge.awaiting_resume
    moved = READY.copy()
    moved[:, 2] += 0.3
    assert bridge.on_command(moved, now + 0.005) == []
    assert bridge.counters['commands_ignored'] == 1
    bridge.resume(now + 0.008)
    assert not bridge.awaiting_resume
    # ... and then engage again, slowly at first.
    frame = _joints(bridge.on_command(moved, now + 0.01))[0]
    assert bridge.mode is Mode.ENGAGING
    step = np.abs(np.array(frame['deg']) - bridge.ready_deg).max()
    assert step <= bridge.config.ready_speed_deg_s * 0.01 + 1e-3


def test_stop_holds_at_once_and_resume_needs_a_command():
    bridge = _bridge()
    now = _started(bridge)
    bridge.on_command(READY, now + 0.01)
    out = bridge.on_stop(now + 0.02)
    assert out[0]['type'] == proto.HOLD and out[0]['reason'] == 'stop'
    assert bridge.on_command(READY, now + 0.03) == []
    assert bridge.counters['commands_ignored'] == 1
    bridge.resume(now + 0.04)
    assert _joints(bridge.on_command(READY, now + 0.05))
    assert bridge.counters['resumes'] == 1


def test_reconnect_holds_where_the_robot_is_until_resumed():
    bridge = _bridge()
    now = _started(bridge)
    for _ in range(5):
        now += 0.01
        bridge.on_command(READY, now)
    bridge.on_session_down(now)
    assert bridge.mode is Mode.DISCONNECTED and bridge.on_command(READY, now + 0.01) == []
    assert bridge.tick(now + 0.02) == []
    robot = bridge.ready_deg + 3.0
    out = bridge.on_session_up(robot, now + 0.5)
    assert [m['type'] for m in out] == [proto.HOLD] and out[0]['reason'] == 'reconnected'
    assert bridge.resume_required
    for _ in range(20):
        now += 0.01
        assert bridge.on_command(READY, now + 0.5) == []
    bridge.resume(now + 0.6)
    frame = _joints(bridge.on_command(READY, now + 0.61))[0]
    # It starts from where the robot is, not from where it was before the drop.
    assert np.abs(np.array(frame['deg']) - robot).max() <= 30.0 * 0.01 + 1e-3


@pytest.mark.parametrize('reason', ['watchdog', 'servo_overheat', 'x' * 64])
@pytest.mark.parametrize('mode', ['following', 'startup', 'standing'])
def test_any_robot_hold_stops_the_frames_until_a_resume(reason, mode):
    """Whatever the reason (known or not) and whatever the bridge was doing, a held stops the
    joint frames; only a resume (a walk, stand or photograph) lets them go again."""
    bridge = _bridge()
    if mode == 'startup':
        far = bridge.ready_deg.copy()
        far[:, 1] -= 20.0
        bridge.on_session_up(far, 0.0)
        now = 0.0
    else:
        now = _started(bridge)
        if mode == 'following':
            bridge.on_command(READY, now + 0.01)
    held_seq = bridge.seq
    bridge.on_robot_held(bridge.ready_deg, reason, now + 0.02, held_seq)
    assert bridge.mode is Mode.HELD and bridge.hold_reason == reason
    assert bridge.counters['robot_holds'] == 1 and bridge.awaiting_resume
    for k in range(5):
        assert _joints(bridge.on_command(READY, now + 0.03 + 0.01 * k)) == []
        assert _joints(bridge.tick(now + 0.035 + 0.01 * k)) == []
    bridge.resume(now + 0.1)
    assert _joints(bridge.on_command(READY, now + 0.11))
    # A skill that sends no seq (revision 1.1) is obeyed the same way.
    bridge.on_robot_held(bridge.ready_deg, reason, now + 0.12)
    assert bridge.awaiting_resume


def test_a_held_from_before_the_current_run_changes_nothing():
    """The echo of our own stop, arriving after the walk resumed, or a held the skill sent
    before it processed the run's first frame, is superseded: the skill leaves that hold on
    the frames still on their way."""
    bridge = _bridge()
    now = _started(bridge)
    bridge.on_command(READY, now + 0.01)
    hold = bridge.on_stop(now + 0.02)[0]
    bridge.resume(now + 0.03)
    first = _joints(bridge.on_command(READY, now + 0.04))[0]
    assert first['seq'] > hold['seq']
    bridge.on_robot_held(bridge.ready_deg, 'stop', now + 0.045, hold['seq'])
    bridge.on_robot_held(bridge.ready_deg, 'stop', now + 0.046, None)
    assert bridge.mode in (Mode.ENGAGING, Mode.FOLLOWING) and not bridge.awaiting_resume
    assert bridge.counters['robot_holds_superseded'] == 2
    # One that saw the run's first frame is obeyed.
    bridge.on_robot_held(bridge.ready_deg, 'watchdog', now + 0.05, first['seq'])
    assert bridge.awaiting_resume and bridge.hold_reason == 'watchdog'
    # The skill confirming our next hold changes nothing more (and is not logged as news).
    hold = bridge.on_stop(now + 0.06)[0]
    bridge.on_robot_held(bridge.ready_deg, 'stop', now + 0.07, hold['seq'])
    assert bridge.counters['robot_holds_acknowledged'] == 1 and bridge.awaiting_resume


def test_every_command_becomes_one_frame_even_in_bursts():
    """Commands arriving together (a loaded machine delivers them late, two at once) are all
    sent: no command is merged into another."""
    bridge = _bridge()
    now = _started(bridge)
    frames, rng, n = [], np.random.default_rng(3), 0
    for _ in range(60):  # 100 Hz on average, delivered in bursts of 1..4
        size = int(rng.integers(1, 5))
        now += 0.01 * size
        for k in range(size):
            q = READY.copy()
            q[:, 0] += 0.01 * np.sin(0.1 * n)
            n += 1
            frames += _joints(bridge.on_command(q, now + 1e-4 * k))
        frames += _joints(bridge.tick(now))
    assert len(frames) == n == bridge.counters['commands_received']
    assert bridge.counters['commands_over_rate'] == 0
    seqs = [f['seq'] for f in frames]
    assert seqs == sorted(set(seqs))
    # Only a sustained excess over the send rate is refused (and counted).
    for k in range(200):  # 1 kHz for 0.2 s
        bridge.on_command(READY, now + 0.01 + 1e-3 * k)
    assert bridge.counters['commands_over_rate'] > 0
    with pytest.raises(ValueError):
        bridge.on_command(np.full((6, 3), np.nan), now)


def test_caught_up_commands_are_frames_of_one_period_by_their_stamps():
    """A CPG that caught up missed deadlines sends their commands at once, each stamped one
    period after the one before: each is its own frame, its duration the stamps' period (the
    arrival times alone would say the commands come every 0.1 ms)."""
    bridge = _bridge()
    now = _started(bridge)
    frames, stamp = [], 100.0
    for burst in (1, 1, 6, 1, 1, 8, 1):  # stalls of 60 and 80 ms, then caught up
        now += 0.01 * burst
        for k in range(burst):
            stamp += 0.01
            frames += _joints(bridge.on_command(READY, now + 1e-4 * k, stamp_s=stamp))
    assert len(frames) == 19 == bridge.counters['commands_received']
    assert [f['duration_ms'] for f in frames[1:]] == [10] * 18
    assert bridge.command_period_s == pytest.approx(0.01)
    # without stamps the arrival times say 0.1 ms: moves cut to the shortest allowed
    unstamped = _bridge()
    now = _started(unstamped)
    for k in range(40):
        unstamped.on_command(READY, now + 1e-4 * k)
    assert unstamped.command_period_s < 0.005


def test_no_frame_asks_for_more_than_the_slew_limit_over_its_duration():
    """The step over ``duration_ms`` stays within the slew limit, also for a command that comes
    late (a 40 ms gap) after a fast stretch: the robot is never asked to move faster."""
    bridge = _bridge()
    now = _started(bridge)
    speed = np.array(bridge.config.max_speed_deg_s)
    previous, rng = np.array(bridge.ready_deg), np.random.default_rng(5)
    for k in range(400):
        gap = 0.04 if k % 17 == 0 else (0.0005 if k % 5 == 0 else 0.01)
        now += gap
        q = READY + 0.6 * np.sin(0.3 * k + rng.uniform(0, 0.2, (6, 3)))
        for frame in _joints(bridge.on_command(q, now)):
            deg = np.array(frame['deg'])
            assert np.all(np.abs(deg - previous) <= speed * frame['duration_ms'] * 1e-3 + 2e-3)
            previous = deg
    assert bridge.counters['slew_limited_frames'] > 50


_event = st.one_of(
    st.tuples(st.just('command'), st.floats(-20.0, 20.0), st.integers(0, 17),
              st.floats(0.0, 0.05)),
    st.tuples(st.just('tick'), st.floats(0.0, 0.2)),
    st.tuples(st.just('stop'), st.floats(0.0, 0.05)),
    st.tuples(st.just('resume'), st.floats(0.0, 0.05)),
    st.tuples(st.just('down'), st.floats(0.0, 0.5)),
    st.tuples(st.just('up'), st.floats(-200.0, 200.0), st.floats(0.0, 0.5)),
    st.tuples(st.just('held'), st.floats(-200.0, 200.0), st.floats(0.0, 0.05)),
)


_FAST = {'max_speed_deg_s': (1e4, 1e4, 1e4), 'ready_speed_deg_s': 1e4, 'engage_ramp_s': 0.01}


@pytest.mark.parametrize('config', [{}, _FAST], ids=['default', 'unlimited-speed'])
@settings(max_examples=120, deadline=None)
@given(events=st.lists(_event, min_size=1, max_size=80), seed=st.integers(0, 2 ** 31))
def test_no_joint_frame_ever_leaves_hexa_ranges(config, events, seed):
    """Property: whatever the commands (wild, out of range), timing and link events, every
    joint frame is inside HEXA's ranges and its steps respect the slew limit. With unlimited
    speeds the commands reach the range edges at once, so the clamp alone keeps them in."""
    rng = np.random.default_rng(seed)
    bridge = _bridge(**config)
    speed = np.array(bridge.config.max_speed_deg_s)
    now, previous = 0.0, None
    bridge.on_session_up(bridge.ready_deg + rng.uniform(-0.5, 0.5, (6, 3)), now)
    bridge.tick(now + 0.02)
    assert bridge.mode is Mode.HELD
    for event in events:
        kind = event[0]
        now += event[-1]
        if kind == 'command':
            q = READY + rng.normal(0.0, 0.4, (6, 3)) if event[2] % 2 else \
                rng.uniform(-3.0, 3.0, (6, 3))
            q.flat[event[2]] = event[1]
            out = bridge.on_command(q, now)
        elif kind == 'tick':
            out = bridge.tick(now)
        elif kind == 'stop':
            out = bridge.on_stop(now)
        elif kind == 'resume':
            out = bridge.resume(now)
        elif kind == 'down':
            out = bridge.on_session_down(now)
        elif kind == 'up':
            if bridge.mode is not Mode.DISCONNECTED:
                continue
            previous = None
            out = bridge.on_session_up(np.full((6, 3), 90.0) + event[1] * 0.1, now)
        else:
            out = bridge.on_robot_held(np.full((6, 3), 90.0) + event[1] * 0.1, 'watchdog', now)
            previous = None
        for msg in out:
            decoded = proto.decode_bridge_message(proto.encode(msg))
            if decoded['type'] != proto.JOINTS:
                previous = None if decoded['type'] == proto.HOLD else previous
                continue
            deg = np.array(decoded['deg'])
            assert np.all(deg >= LOWER) and np.all(deg <= UPPER), deg
            proto.check_ranges(decoded['deg'])
            assert 0 <= decoded['duration_ms'] <= proto.MAX_DURATION_MS
            if previous is not None:
                allowed = speed * decoded['duration_ms'] * 1e-3
                assert np.all(np.abs(deg - previous) <= allowed + 2e-3)
            previous = deg


def test_backoff_grows_caps_jitters_and_resets():
    backoff = Backoff(0.1, 1.0, 2.0, jitter=0.0)
    assert [round(backoff.next_delay(), 6) for _ in range(6)] == [0.1, 0.2, 0.4, 0.8, 1.0, 1.0]
    backoff.reset()
    assert backoff.next_delay() == pytest.approx(0.1)
    jittery = Backoff(0.1, 10.0, 2.0, jitter=0.25, rng=np.random.default_rng(1))
    delays = [jittery.next_delay() for _ in range(5)]
    for i, d in enumerate(delays):
        assert 0.75 * 0.1 * 2 ** i <= d <= 1.25 * 0.1 * 2 ** i
    assert len(set(delays)) == 5
    for bad in ({'initial_s': 0.0}, {'initial_s': 2.0, 'max_s': 1.0}, {'jitter': 1.0},
                {'factor': 0.5}):
        with pytest.raises(ValueError):
            Backoff(**bad)


def test_token_from_env_or_file_never_shown(tmp_path):
    token, warning = load_token('', environ={'HEXFFT_HEXA_TOKEN': ' abc123 '})
    assert token.reveal() == 'abc123' and warning is None
    assert 'abc123' not in repr(token) and 'abc123' not in f'{token}' and \
        'abc123' not in str(token)
    path = tmp_path / 'token'
    path.write_text('filetoken\nignored\n')
    os.chmod(path, 0o600)
    token, warning = load_token(str(path), environ={'HEXFFT_HEXA_TOKEN': 'env'})
    assert token.reveal() == 'filetoken' and warning is None
    os.chmod(path, 0o644)
    assert 'chmod 600' in load_token(str(path))[1]
    with pytest.raises(ValueError, match='HEXFFT_HEXA_TOKEN') as info:
        load_token('', environ={})
    assert 'token_file' in str(info.value)
    (tmp_path / 'empty').write_text('\n')
    with pytest.raises(ValueError, match='empty'):
        load_token(str(tmp_path / 'empty'))
    with pytest.raises(FileNotFoundError):
        load_token(str(tmp_path / 'missing'))
    with pytest.raises(ValueError):
        Secret('')
    assert Secret('a') == Secret('a') and Secret('a') != Secret('b')


def test_a_clamped_command_is_kept_for_the_log_in_canonical_joint_order():
    from hexfft_interfaces.joints import JOINT_NAMES
    from hexfft_interfaces.logs import describe_clamps

    bridge = _bridge()
    now = _started(bridge)
    bridge.on_command(READY, now + 0.01)
    assert bridge.last_clamp is None
    wild = READY.copy()
    wild[2, 0] += 10.0  # canonical lm_coxa, HEXA leg 5: far beyond its range
    bridge.on_command(wild, now + 0.02)
    asked, sent = bridge.last_clamp
    text = describe_clamps(JOINT_NAMES, asked, sent, unit='deg')
    assert text.startswith('lm_coxa ') and ',' not in text, text
    npt.assert_allclose(sent[2, 0], bridge.mapper.upper_deg[0] if asked[2, 0] > 90 else
                        bridge.mapper.lower_deg[0])
