"""The HEXA bridge's pure core: joint conversion, safety limits and the hold/resume logic (no I/O).

:class:`JointMapper` turns canonical joint angles (6, 3) rad into HEXA servo degrees in HEXA
leg order and clamps them to HEXA's ranges. :class:`HexaBridge` decides, for every event (a
joint command, a timer tick, a stop, the link going up or down, robot feedback), which protocol
messages (:mod:`hexfft_bringup.hexa.protocol`) go to the robot. It owns every safety rule:

- **ranges**: every joint frame is clamped to HEXA's ranges (minus a margin), last of all;
- **every command delivered**: each joint command the CPG publishes becomes one joint frame
  (none is merged into another); only a sustained rate above the send rate is refused, counted;
- **slew**: no frame asks a joint to move faster than ``max_speed_deg_s``, measured as the step
  from the previous frame divided by the frame's ``duration_ms``;
- **move durations** match the measured command period, so the skill's interpolated moves join
  up instead of stopping at every frame;
- **watchdog**: no command for ``watchdog_timeout_s`` -> one ``hold`` frame, then heartbeats;
  when that happens while following, the robot stopped mid-stride because the graph did not
  keep its rate, so it waits for a resume like after a stop (re-engaging by itself let the
  robot's legs lag the CPG on a loaded machine and feet dragged into holes);
- **start**: on the first session it moves slowly (``ready_speed_deg_s``) to the ready posture;
- **engage**: leaving a hold, it moves towards the command slowly first (speed ramping up to
  ``max_speed_deg_s`` over ``engage_ramp_s``) and follows at full rate once it has caught up;
- **the robot's hold obeyed**: any ``held`` the robot reports (whatever its reason) stops the
  joint frames, except one that predates the frames of the current run (its ``seq`` says so);
- **resume only on command**: after a stop, a reconnect, or a hold (our watchdog, or one the
  robot reports), commands are ignored until :meth:`HexaBridge.resume` (a ``walk``,
  ``stand`` or ``photograph`` on ``gait_command``); :attr:`HexaBridge.awaiting_resume` says so.

Time is passed in explicitly (seconds of a monotonic clock), so the core is tested without
waiting. :class:`Secret` keeps the token out of logs (the reconnect policy is
:class:`hexfft_bringup.hexa.link.Backoff`).
"""

import dataclasses
import enum
import math
import os
import stat

import numpy as np

import hexfft_bringup.hexa.protocol as proto
from hexfft_interfaces.joints import HEXA_LEG_INDEX

NUM_LEGS = 6


# ---------------------------------------------------------------------------- joint mapping
class JointMapper:
    """Canonical radians <-> HEXA degrees in HEXA leg order, and HEXA's ranges.

    Parameters
    ----------
    model : hexfft_cpg.kinematics.HexaModel
        Supplies ``to_hexa_degrees`` / ``from_hexa_degrees`` (offsets and signs of
        ``config/hexa.yaml``).
    lower_deg, upper_deg : array_like, shape (3,), optional
        HEXA ranges per joint (degrees); :data:`hexa_protocol.HEXA_MIN_DEG` / ``MAX`` by default.
    margin_deg : float
        Keep this far inside the ranges (degrees, >= 0).

    Raises
    ------
    ValueError
        For a negative margin or ranges that the margin empties.
    """

    def __init__(self, model, lower_deg=proto.HEXA_MIN_DEG, upper_deg=proto.HEXA_MAX_DEG,
                 margin_deg=0.5):
        if not (math.isfinite(margin_deg) and margin_deg >= 0):
            raise ValueError(f'margin_deg must be finite and >= 0, got {margin_deg!r}')
        lower = np.asarray(lower_deg, dtype=np.float64) + margin_deg
        upper = np.asarray(upper_deg, dtype=np.float64) - margin_deg
        if lower.shape != (3,) or upper.shape != (3,) or not np.all(lower < upper):
            raise ValueError(f'HEXA ranges [{lower_deg}, {upper_deg}] with a margin of '
                             f'{margin_deg} deg are empty or not 3 joints')
        self.model = model
        self.lower_deg, self.upper_deg = lower, upper
        self.hardware_lower_deg = np.asarray(lower_deg, dtype=np.float64)
        self.hardware_upper_deg = np.asarray(upper_deg, dtype=np.float64)
        self._to_hexa = np.asarray(HEXA_LEG_INDEX)          # canonical leg i -> HEXA leg
        self._to_canonical = np.argsort(self._to_hexa)      # HEXA leg k -> canonical leg

    def to_hexa(self, q):
        """HEXA degrees of canonical joint angles (not clamped).

        Parameters
        ----------
        q : array_like, shape (6, 3)
            Joint angles (rad), canonical leg order.

        Returns
        -------
        numpy.ndarray, shape (6, 3)
            Degrees, row ``k`` = HEXA leg ``k``.
        """
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (NUM_LEGS, 3):
            raise ValueError(f'q must have shape (6, 3), got {q.shape}')
        deg = np.empty_like(q)
        deg[self._to_hexa] = self.model.to_hexa_degrees(q)
        return deg

    def from_hexa(self, deg):
        """Canonical joint angles (6, 3) rad of HEXA degrees (6, 3) in HEXA leg order."""
        deg = np.asarray(deg, dtype=np.float64)
        if deg.shape != (NUM_LEGS, 3):
            raise ValueError(f'deg must have shape (6, 3), got {deg.shape}')
        return self.model.from_hexa_degrees(deg[self._to_hexa])

    def clamp(self, deg):
        """Clamp HEXA degrees (6, 3) to the ranges; returns (clamped, number of values moved)."""
        clamped = np.clip(deg, self.lower_deg, self.upper_deg)
        return clamped, int(np.count_nonzero(clamped != deg))

    def canonical_order(self, deg):
        """HEXA degrees (6, 3) in HEXA leg order, rearranged into canonical leg order (the
        order of ``JOINT_NAMES``); the values stay HEXA degrees."""
        return np.asarray(deg, dtype=np.float64)[self._to_hexa]


# ---------------------------------------------------------------------------- configuration
@dataclasses.dataclass(frozen=True)
class BridgeConfig:
    """Safety and timing parameters of :class:`HexaBridge` (seconds, degrees).

    Attributes
    ----------
    watchdog_timeout_s : float
        No joint command for this long -> hold.
    max_speed_deg_s : tuple of float, shape (3,)
        Slew limit per joint (coxa, femur, tibia), deg/s.
    ready_speed_deg_s : float
        Speed of the start-up move to the ready posture and of the start of an engage (deg/s).
    engage_ramp_s : float
        Time over which the engage speed limit rises from ``ready_speed_deg_s`` to
        ``max_speed_deg_s``.
    engage_tolerance_deg : float
        An engage ends, and following starts, when every joint is this close to the command.
    command_rate_hz : float
        Expected joint command rate; first estimate of the command period.
    max_send_rate_hz : float
        Most joint frames per second sent to the robot, sustained: a token bucket with a burst
        of :data:`SEND_BURST` frames, so commands arriving together all go out and only a
        sustained excess is refused (counted as ``commands_over_rate``).
    min_move_ms, max_move_ms : int
        Bounds of the move duration of a frame (``min_move_ms`` >= 1: a frame's step is at most
        the slew limit times its duration).
    tick_period_s : float
        Period at which :meth:`HexaBridge.tick` is called (start-up frames, heartbeats):
        the command period, so the robot gets frames at the command rate from the first one.
    heartbeat_period_s : float
        Longest silence towards the robot while holding; must be well under the skill's
        hold timeout.
    """

    watchdog_timeout_s: float = 0.1
    max_speed_deg_s: tuple = (360.0, 360.0, 360.0)
    ready_speed_deg_s: float = 30.0
    engage_ramp_s: float = 1.0
    engage_tolerance_deg: float = 1.0
    command_rate_hz: float = 100.0
    max_send_rate_hz: float = 150.0
    min_move_ms: int = 5
    max_move_ms: int = 100
    tick_period_s: float = 0.01
    heartbeat_period_s: float = 0.05

    def __post_init__(self):
        speeds = tuple(float(v) for v in self.max_speed_deg_s)
        if len(speeds) != 3 or not all(math.isfinite(v) and v > 0 for v in speeds):
            raise ValueError(f'max_speed_deg_s must be 3 positive speeds, got '
                             f'{self.max_speed_deg_s!r}')
        object.__setattr__(self, 'max_speed_deg_s', speeds)
        for name in ('watchdog_timeout_s', 'ready_speed_deg_s', 'engage_ramp_s',
                     'engage_tolerance_deg', 'command_rate_hz', 'max_send_rate_hz',
                     'tick_period_s', 'heartbeat_period_s'):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be finite and > 0, got {value!r}')
            object.__setattr__(self, name, value)
        if self.ready_speed_deg_s > min(speeds):
            raise ValueError('ready_speed_deg_s must not exceed max_speed_deg_s')
        if not 1 <= int(self.min_move_ms) <= int(self.max_move_ms) <= proto.MAX_DURATION_MS:
            raise ValueError(f'need 1 <= min_move_ms <= max_move_ms <= '
                             f'{proto.MAX_DURATION_MS}, got {self.min_move_ms}, '
                             f'{self.max_move_ms}')
        if self.heartbeat_period_s < self.tick_period_s:
            raise ValueError('heartbeat_period_s must be >= tick_period_s (ticks send them)')


class Mode(enum.StrEnum):
    """What the bridge is doing with the robot."""

    DISCONNECTED = 'disconnected'
    STARTUP = 'startup'
    HELD = 'held'
    ENGAGING = 'engaging'
    FOLLOWING = 'following'


_COUNTERS = ('commands_received', 'commands_ignored', 'commands_over_rate', 'frames_sent',
             'holds_sent', 'heartbeats_sent', 'clamped_values', 'slew_limited_frames',
             'watchdog_holds', 'stops', 'resumes', 'sessions', 'robot_holds',
             'robot_holds_superseded', 'robot_holds_acknowledged', 'robot_errors',
             'time_syncs_sent')

SLEW_COUNT_TOLERANCE_DEG = 1e-6
"""A frame counts as slew-limited when it leaves some joint further than this short of the
command (degrees)."""

SEND_BURST = 25
"""Joint frames the bridge sends back to back at most (half the skill's burst of 50, so the
skill's token bucket never refuses what this one lets through)."""


class _TokenBucket:
    """``rate`` events per second, with bursts of ``burst`` (monotonic seconds passed in)."""

    def __init__(self, rate, burst):
        self.rate, self.burst = float(rate), float(burst)
        self.tokens, self.t = self.burst, None

    def allow(self, now):
        if self.t is not None:
            self.tokens = min(self.burst, self.tokens + max(now - self.t, 0.0) * self.rate)
        self.t = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        return False


class HexaBridge:
    """Decides what to send to the robot; every method returns a list of protocol messages.

    Parameters
    ----------
    mapper : JointMapper
    ready_q : array_like, shape (6, 3)
        Ready posture (rad, canonical order) reached slowly at the first connection.
    config : BridgeConfig, optional

    Attributes
    ----------
    mode : Mode
    hold_reason : str or None
        Why the bridge holds (a :data:`hexa_protocol.HOLD_REASONS` word), when it holds.
    resume_required : bool
        Commands are ignored until :meth:`resume`.
    position_deg : numpy.ndarray, shape (6, 3) or None
        Last joint frame sent, or the robot's reported posture (HEXA order, degrees).
    counters : dict of str to int
    """

    def __init__(self, mapper, ready_q, config=None):
        self.mapper = mapper
        self.config = config or BridgeConfig()
        ready = mapper.to_hexa(ready_q)
        clamped, moved = mapper.clamp(ready)
        if moved:
            raise ValueError('the ready posture lies outside HEXA\'s ranges')
        self.ready_deg = clamped
        self._max_speed = np.asarray(self.config.max_speed_deg_s)
        self.mode = Mode.DISCONNECTED
        self.hold_reason = None
        self.resume_required = False
        self.position_deg = None
        self.counters = dict.fromkeys(_COUNTERS, 0)
        self._seq = 0
        self._had_session = False
        self._target = None              # latest command (HEXA deg, clamped)
        self.last_clamp = None  # (asked, sent) HEXA deg (6, 3), canonical leg order, or None
        self._last_command_t = None
        self._last_command_stamp = None  # s, the stamp of the last command (when it had one)
        self._last_frame_t = None
        self._last_sent_t = None         # any message
        self._engage_start = None
        self._run_first_seq = None       # seq of the first joint frame since the last hold
        self._last_hold_seq = None       # seq of our latest hold
        self._bucket = None
        self.command_period_s = 1.0 / self.config.command_rate_hz
        self.robot_max_rate_hz = None

    # ------------------------------------------------------------------ helpers
    def _next_seq(self):
        self._seq += 1
        return self._seq

    @property
    def seq(self):
        """Sequence number of the last message built (0 before the first)."""
        return self._seq

    def _send_rate_hz(self):
        rate = self.config.max_send_rate_hz
        return rate if self.robot_max_rate_hz is None else min(rate, self.robot_max_rate_hz)

    def _hold(self, now, reason):
        self.mode = Mode.HELD
        self.hold_reason = reason
        self._run_first_seq = None
        self._target = None
        self._last_sent_t = now
        self.counters['holds_sent'] += 1
        self._last_hold_seq = self._next_seq()
        return [proto.hold(self._last_hold_seq, reason)]

    def _frame(self, now, speed_deg_s, duration_ms):
        """Step from ``position_deg`` towards ``_target``; one frame of ``duration_ms``.

        The step is at most ``speed_deg_s`` times the frame's own duration: what the robot is
        asked (step over ``duration_ms``) never exceeds the speed, whenever the frame is sent.
        """
        step = np.asarray(speed_deg_s) * (duration_ms * 1e-3)
        delta = self._target - self.position_deg
        limited = np.clip(delta, -step, step)
        # Counted only when it leaves a joint short of the command: the CPG keeps its steps to
        # the same speed, and its steps at that speed exceed it by rounding (1e-13 deg), which
        # counted 2-6 % of the frames of a walk as slew-limited with nothing cut.
        if np.any(np.abs(delta - limited) > SLEW_COUNT_TOLERANCE_DEG):
            self.counters['slew_limited_frames'] += 1
        deg, moved = self.mapper.clamp(self.position_deg + limited)
        self.counters['clamped_values'] += moved
        self.position_deg = deg
        self._last_frame_t = now
        self._last_sent_t = now
        self.counters['frames_sent'] += 1
        seq = self._next_seq()
        if self._run_first_seq is None:
            self._run_first_seq = seq
        return [proto.joints(seq, deg, duration_ms)]

    def _duration_ms(self, period_s):
        ms = int(round(period_s * 1000.0))
        return min(max(ms, int(self.config.min_move_ms)), int(self.config.max_move_ms))

    def _engage_speed(self, now):
        cfg = self.config
        fraction = min(max((now - self._engage_start) / cfg.engage_ramp_s, 0.0), 1.0)
        return cfg.ready_speed_deg_s + fraction * (self._max_speed - cfg.ready_speed_deg_s)

    def _advance(self, now, duration_ms):
        """One frame towards the target according to the mode (ENGAGING or FOLLOWING)."""
        if self.mode is Mode.ENGAGING:
            out = self._frame(now, self._engage_speed(now), duration_ms)
            if np.max(np.abs(self._target - self.position_deg)) <= \
                    self.config.engage_tolerance_deg:
                self.mode = Mode.FOLLOWING
            return out
        return self._frame(now, self._max_speed, duration_ms)

    # ------------------------------------------------------------------ link events
    def on_session_up(self, robot_deg, now, robot_max_rate_hz=None):
        """The link is up and the skill said ``welcome``.

        Parameters
        ----------
        robot_deg : array_like, shape (6, 3)
            Where the robot's joints are (HEXA order, degrees), from ``welcome``.
        now : float
            Monotonic time (s).
        robot_max_rate_hz : float, optional
            The skill's ``max_rate_hz``; the send rate never exceeds it.

        Returns
        -------
        list of dict
            The first frame of the start-up move (first session), or a hold (reconnect: the
            robot stays where it is until :meth:`resume`).
        """
        robot_deg = np.asarray(robot_deg, dtype=np.float64)
        if robot_deg.shape != (NUM_LEGS, 3) or not np.all(np.isfinite(robot_deg)):
            raise ValueError('robot_deg must be (6, 3) finite degrees')
        self.counters['sessions'] += 1
        self.robot_max_rate_hz = robot_max_rate_hz
        self._bucket = _TokenBucket(self._send_rate_hz(), SEND_BURST)
        self._run_first_seq = None
        self.position_deg, _ = self.mapper.clamp(robot_deg)
        self._last_frame_t = None
        self._last_command_t = self._last_command_stamp = None
        if self._had_session:
            self.resume_required = True
            return self._hold(now, 'reconnected')
        self._had_session = True
        self.mode = Mode.STARTUP
        self.hold_reason = None
        self._target = self.ready_deg.copy()
        return self._frame(now, self.config.ready_speed_deg_s,
                           self._duration_ms(self.config.tick_period_s))

    def on_session_down(self, now):
        """The link is lost: the skill holds by itself; commands wait for a resume."""
        del now
        self.mode = Mode.DISCONNECTED
        self.hold_reason = 'link_lost'
        self._target = None
        self._run_first_seq = None
        if self._had_session:
            self.resume_required = True
        return []

    # ------------------------------------------------------------------ ROS events
    def on_command(self, q, now, stamp_s=None):
        """A joint command (6, 3) rad arrived.

        ``stamp_s`` (s), the command's own stamp, measures the command period when given: a
        publisher that caught up missed deadlines sends several commands at once, each one
        period after the one before by its stamp, and each becomes a frame of one period.

        Returns
        -------
        list of dict
            One joint frame for every command while engaging or following; nothing while
            disconnected, starting up or waiting for a resume, or when the commands have come
            faster than the send rate for longer than a burst of :data:`SEND_BURST` frames.

        Raises
        ------
        ValueError
            For a command that is not (6, 3) finite radians (nothing changes).
        """
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (NUM_LEGS, 3) or not np.all(np.isfinite(q)):
            raise ValueError('a joint command must be (6, 3) finite radians')
        self.counters['commands_received'] += 1
        if self.mode in (Mode.DISCONNECTED, Mode.STARTUP) or (
                self.mode is Mode.HELD and self.resume_required):
            self.counters['commands_ignored'] += 1
            return []
        stamped = stamp_s is not None and stamp_s > 0
        last = self._last_command_stamp if stamped else self._last_command_t
        if last is not None:
            interval = (stamp_s if stamped else now) - last
            if 0.0 < interval < self.config.watchdog_timeout_s:
                self.command_period_s += 0.1 * (interval - self.command_period_s)
        self._last_command_t = now
        self._last_command_stamp = stamp_s if stamped else None
        asked = self.mapper.to_hexa(q)
        self._target, moved = self.mapper.clamp(asked)
        self.counters['clamped_values'] += moved
        if moved:
            self.last_clamp = (self.mapper.canonical_order(asked),
                               self.mapper.canonical_order(self._target))
        if self.mode is Mode.HELD:
            self.mode = Mode.ENGAGING
            self.hold_reason = None
            self._engage_start = now
            self._last_frame_t = None
            self._run_first_seq = None
        if self._bucket is not None and not self._bucket.allow(now):
            self.counters['commands_over_rate'] += 1
            return []
        return self._advance(now, self._duration_ms(self.command_period_s))

    def on_stop(self, now, reason='stop'):
        """Stop at once: a hold, and commands ignored until :meth:`resume`."""
        self.counters['stops'] += 1
        if self.mode is Mode.DISCONNECTED:
            self.resume_required = True
            return []
        self.resume_required = True
        return self._hold(now, reason)

    def resume(self, now):
        """Allow commands again (after a stop or a reconnect); the next command engages slowly.

        Returns
        -------
        list of dict
            Always empty: motion restarts with the next command.
        """
        del now
        if self.resume_required:
            self.counters['resumes'] += 1
        self.resume_required = False
        return []

    # ------------------------------------------------------------------ robot events
    def on_robot_joints(self, deg, now):
        """Joint feedback (6, 3) HEXA degrees; while holding it is where the next engage starts."""
        del now
        if self.mode in (Mode.HELD, Mode.DISCONNECTED):
            self.position_deg, _ = self.mapper.clamp(np.asarray(deg, dtype=np.float64))
        return []

    def on_robot_held(self, deg, reason, now, seq=proto.NO_SEQ):
        """The skill reports it holds (its own watchdog, an error, our hold, or any reason).

        Parameters
        ----------
        deg : array_like, shape (6, 3), or None
            Where the robot holds (HEXA order, degrees); None when the ``held`` did not say
            (malformed: it is obeyed all the same, from the last known posture).
        reason : str
            The skill's reason, known to this bridge or not: every reason is obeyed.
        now : float
        seq : int or None or :data:`hexfft_bringup.hexa.protocol.NO_SEQ`
            The ``held`` message's ``seq``: the last bridge message the skill had processed
            (None: none yet this session; ``NO_SEQ``: the skill does not send the field).

        Returns
        -------
        list of dict
            Always empty: the robot already holds; joint frames stop until :meth:`resume`.
            A ``held`` whose ``seq`` lies before the first frame of the current run (an echo of
            a hold that run already follows, or a repeat sent before the skill saw the run's
            first frame) is counted as ``robot_holds_superseded`` and changes nothing: the
            skill leaves that hold on the frames it has not processed yet.
        """
        self.counters['robot_holds'] += 1
        if self.mode is Mode.DISCONNECTED:
            return []
        if self.mode is Mode.HELD and seq is not proto.NO_SEQ and seq is not None and \
                seq == self._last_hold_seq and self.resume_required:
            # The skill confirms the hold we sent and still hold: nothing new.
            self.counters['robot_holds_acknowledged'] += 1
            self._robot_posture(deg)
            return []
        if seq is not proto.NO_SEQ and self._run_first_seq is not None and \
                self.mode in (Mode.FOLLOWING, Mode.ENGAGING, Mode.STARTUP) and \
                (seq is None or seq < self._run_first_seq):
            self.counters['robot_holds_superseded'] += 1
            return []
        self._robot_posture(deg)
        self._had_session = True
        self.resume_required = True  # the robot decided to hold: a person decides to go on
        self.mode = Mode.HELD
        self.hold_reason = reason
        self._target = None
        self._run_first_seq = None
        return []

    def _robot_posture(self, deg):
        if deg is not None:
            self.position_deg, _ = self.mapper.clamp(np.asarray(deg, dtype=np.float64))

    @property
    def awaiting_resume(self):
        """Whether the robot holds and joint commands wait for :meth:`resume`."""
        return self.mode is Mode.HELD and self.resume_required

    def on_robot_error(self, code):
        """Count an ``error`` reply of the skill (it holds after rejecting a frame)."""
        del code
        self.counters['robot_errors'] += 1
        return []

    # ------------------------------------------------------------------ time
    def time_sync_seq(self, now):
        """Sequence number for a ``time_sync`` ping sent now, or None while disconnected.

        The ping is stamped when it leaves (:mod:`hexfft_bringup.hexa.clock_sync`), so the caller
        builds it; it shares the sequence counter and, like any message, feeds the skill's
        watchdog (no heartbeat is due after it).
        """
        if self.mode is Mode.DISCONNECTED:
            return None
        self._last_sent_t = now
        self.counters['time_syncs_sent'] += 1
        return self._next_seq()

    def command_age_s(self, now):
        """Seconds since the last joint command while engaging or following (inf before the
        first), None in any other mode (the watchdog does not apply)."""
        if self.mode not in (Mode.FOLLOWING, Mode.ENGAGING):
            return None
        return math.inf if self._last_command_t is None else now - self._last_command_t

    def watchdog_due(self, now):
        """Whether :meth:`tick` at ``now`` holds for the watchdog: engaging or following, and
        no joint command for ``watchdog_timeout_s``."""
        age = self.command_age_s(now)
        return age is not None and age >= self.config.watchdog_timeout_s

    def tick(self, now):
        """Periodic work: start-up frames, watchdog, heartbeats."""
        cfg = self.config
        if self.mode is Mode.DISCONNECTED:
            return []
        if self.mode is Mode.STARTUP:
            out = self._frame(now, cfg.ready_speed_deg_s, self._duration_ms(cfg.tick_period_s))
            if np.max(np.abs(self._target - self.position_deg)) <= 1e-6:
                self.mode = Mode.HELD
                self.hold_reason = 'startup'
                self._target = None
            return out
        if self.watchdog_due(now):
            self.counters['watchdog_holds'] += 1
            self.resume_required = True  # stopped mid-stride: a person decides to go on
            return self._hold(now, 'watchdog')
        if self._last_sent_t is None or now - self._last_sent_t >= cfg.heartbeat_period_s:
            self._last_sent_t = now
            self.counters['heartbeats_sent'] += 1
            return [proto.heartbeat(self._next_seq())]
        return []

    def status(self):
        """Mode, hold reason and counters (plain Python types, JSON-ready)."""
        return {'mode': self.mode.value, 'hold_reason': self.hold_reason,
                'resume_required': self.resume_required,
                'command_period_s': self.command_period_s, **self.counters}


# ---------------------------------------------------------------------------- the token
TOKEN_ENV = 'HEXFFT_HEXA_TOKEN'
"""Default environment variable holding the shared token."""


class Secret:
    """A string that never shows in ``repr``, ``str`` or f-strings; :meth:`reveal` gives it."""

    __slots__ = ('_value',)

    def __init__(self, value):
        if not isinstance(value, str) or not value:
            raise ValueError('a secret must be a non-empty string')
        self._value = value

    def reveal(self):
        """The secret itself: only for the wire."""
        return self._value

    def __repr__(self):
        return "Secret('***')"

    __str__ = __repr__

    def __format__(self, spec):
        return repr(self)

    def __eq__(self, other):
        return isinstance(other, Secret) and other._value == self._value

    def __hash__(self):
        return hash(('Secret', self._value))


def load_token(token_file='', env_var=TOKEN_ENV, environ=None):
    """Read the shared token from a file (if given) or from an environment variable.

    Parameters
    ----------
    token_file : str or os.PathLike
        File whose first line is the token; '' to use ``env_var``.
    env_var : str
        Environment variable holding the token.
    environ : Mapping, optional
        The environment (``os.environ`` by default).

    Returns
    -------
    token : Secret
    warning : str or None
        Set when the file is readable by group or others (the token is still used).

    Raises
    ------
    ValueError
        When neither source holds a token; the message says how to provide one and never
        contains the token.
    FileNotFoundError
        For a token file that does not exist.
    """
    environ = os.environ if environ is None else environ
    warning = None
    if token_file:
        path = os.fspath(token_file)
        with open(path, encoding='utf-8') as stream:
            value = stream.readline().strip()
        mode = os.stat(path).st_mode
        if mode & (stat.S_IRWXG | stat.S_IRWXO):
            warning = (f'token file {path} is readable by group or others; '
                       f'chmod 600 {path}')
        if not value:
            raise ValueError(f'token file {path} is empty')
        return Secret(value), warning
    value = environ.get(env_var, '').strip()
    if not value:
        raise ValueError(f'no HEXA token: set the environment variable {env_var} or the '
                         f'parameter token_file to the shared secret the robot-side skill '
                         f'expects')
    return Secret(value), warning
