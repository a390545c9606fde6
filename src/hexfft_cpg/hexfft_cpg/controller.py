"""Gait controller: CPG state, commands and 18 joint angles per tick (pure, no rclpy).

One :meth:`GaitController.tick` advances the nominal period ``1 / rate_hz`` and returns the
(6, 3) joint command.

The network and the legs
------------------------
The six oscillators (:mod:`hexfft_cpg.cpg`) run with one common limit-cycle width
``network_a``; each leg's coxa output is its oscillator's point on the nominal cycle rescaled to
the leg's own half-width: ``x_i = c_x,i + a_i u_i`` with ``u_i = (x - c_x) / network_a``. With
per-leg widths inside Eq. 12 the radial term (``1 / a_i**2``) differs between end and middle
legs and the coupling pulls the middle legs 0.2 rad (0.10 m step) to 0.5 rad (0.06 m) out of
phase with their own tripod, so a "tripod" never has three feet down together. With one width
the tripods are exactly in phase and exactly in antiphase, the oscillators' duty factor is
exactly 1/2, and a step length maps to ``a`` in closed form (:meth:`GaitKinematics.amplitude_for`,
microseconds; with a turn, a few Newton steps on the tilted stance lines). The legs follow the
oscillator phase through :func:`hexfft_cpg.gait.support_phase`: in the tripod all six feet stand
still on the ground for a short dwell around each handover (double support), so lagging servos
land the new tripod before the old one lifts.

Each leg's stroke is ``(a_i, o_i, m_i)``: its half-width, its *stroke offset* ``o_i`` (m, +
forward), a shift of the foot along its stance line after the leg direction has placed it
(:meth:`GaitKinematics.stance_feet`), and the lateral slope ``m_i`` of that line, zero but in a
turn (:meth:`GaitKinematics.turn_slopes`: the stance feet then move as one rigid motion of the
body). The offset moves the touchdown and lift-off points by ``o_i`` and keeps the stance path
(straight, constant height), the stroke length and its speed profile, so the body advance does
not change. A new stroke (step length, offsets or turn) is taken up by each leg during its next
swing only: at lift-off the leg latches ``from`` = its stance stroke and ``to`` = the requested
one and blends ``a``, ``o`` and ``m`` with a minimum-jerk profile of its swing phase; at
touchdown the new stroke is in effect. Stance feet never move relative to the ground
because of a change, and no joint jumps.

Steps, handovers and pauses (tripod)
------------------------------------
One step is one gait cycle between two *handovers*: the instant lf's oscillator passes phase pi,
when tripod A (lf, rm, lr) has just touched down at the front of its stroke and tripod B
(rf, lm, rr) stands at the back of its stroke about to lift. All six feet are on the ground
there and the axial velocity of every leg is zero. In one step from a handover tripod B swings
and touches down (half a cycle in), then A strokes, swings and touches down at the end.

- ``walk N``: after N steps the CPG freezes exactly at the handover (the state is snapped to the
  precomputed *canonical* handover state, less than one tick of motion away), state
  ``standing``, all feet where they are. Every pause is the same CPG state, so a walk from a
  pause depends only on the strokes before and after (see :meth:`GaitController.predict_walk`).
  ``walk M`` resumes the oscillators from there (no blend, no foot motion on the ground).
- From the ready posture (every foot mid-stroke, ``x = c_x``, zero offsets) the first ``walk``
  begins with an *entry*: tripod A steps from mid-stroke to the front of its (offset) stroke,
  then tripod B steps to the back of its stroke, each step a lifted minimum-jerk swing of
  ``start_time`` while the other tripod stands. The body does not move and no stance foot moves;
  the entry ends in the handover pose, and the N counted steps follow. (In the first ``walk 1``
  tripod A touches down twice: in the entry and at the end of the step.)
- ``photograph``: from the ready posture or a pause, pitch the body with all six feet fixed
  (full 3-joint IK, :class:`PhotographPosture` built from the current joints) and hold; ``walk``
  or ``stand`` first returns to exactly the joints it left. While walking, the controller walks
  on to the next handover, pauses, then photographs. Feet at the ends of their strokes reach
  less far than mid-stroke feet: when the configured pitch is infeasible from the pause (the
  default 25 degrees is, for a rear leg at the back of its stroke) the controller first steps
  to the ready posture (as ``stand``; counted in ``photograph_fallbacks``) and photographs from
  there; the next ``walk`` then starts with the entry.
- ``stand``: from a pause, return to the ready posture by stepping: tripod B steps to mid-stroke
  with zero offset, then tripod A (the body does not move, no foot slides). While walking it
  walks on to the next handover first.
- ``hold``: leave the photograph posture back to exactly the joints it left and stand there
  (paused or ready); while walking, pause at the next handover. ``walk`` then walks on from
  where the feet are (the gait manager plans the next step during the return).
- ``stop``: freeze at once (``stopped``) whatever is happening; ``walk`` resumes it, ``stand`` and
  ``photograph`` continue it to the next handover and act from there.

The wave and ripple gaits use the same machinery with lf's touchdown as the pause point; some
feet are in the air there, and the photograph posture then holds them in the air.

Every output is clamped to the joint limits; clamps are counted.
"""

import copy
import dataclasses
import math

import numpy as np
from scipy.optimize import brentq

from hexfft_interfaces import GaitState

from .cpg import CpgNetwork, CpgParameters, coupling_matrix, nominal_phase_offsets
from .gait import LEG_NAMES, GaitKinematics, support_dwell_for, support_phase
from .posture import PhotographPosture, min_jerk, photograph_body_pose

# The state names are the contract's gait_state vocabulary (hexfft_interfaces.GaitState).
STANDING = GaitState.STANDING.value
WALKING = GaitState.WALKING.value
TO_PHOTOGRAPH = GaitState.TO_PHOTOGRAPH.value
PHOTOGRAPH = GaitState.PHOTOGRAPH.value
FROM_PHOTOGRAPH = GaitState.FROM_PHOTOGRAPH.value
STOPPED = GaitState.STOPPED.value

READY = 'ready'
"""Pose kind: the ready posture (all feet mid-stroke, zero offsets)."""
PAUSED = 'paused'
"""Pose kind: frozen at the canonical handover."""
MOVING = 'moving'
"""Pose kind: neither (walking, stepping in or out, stopped on the way)."""

HANDOVER_PHASE = math.pi  # lf touchdown: tripod A at the front, tripod B at the back
LOCK_CYCLES = 6  # cycles simulated once, at start, to find the locked handover state
TRIPOD_A = (0, 3, 4)
TRIPOD_B = (1, 2, 5)
_CONTACT_TOL = 1e-6  # m: a commanded foot this close to the ground is on it (prediction)
_ARM_HEIGHT = 5e-4   # m: a foot must rise this high before its next touchdown counts
_NETWORK_MEMO_SIZE = 4096  # oscillator states a prediction memo keeps (~100 per walk)


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """Settings of :class:`GaitController` (SI units; ``cpg_node`` reads them from YAML).

    Attributes
    ----------
    rate_hz : float
        Tick rate (Hz).
    gait : str
        ``tripod``, ``wave`` or ``ripple``.
    omega : float
        Angular frequency of the gait (rad/s).
    b : float
        Limit-cycle half-height (rad, Eq. 15).
    d, gamma, coupling_strength : float
        Eq. 12 parameters.
    equalise_periods : bool
        See :mod:`hexfft_cpg.cpg`.
    network_a : float
        Common limit-cycle half-width of the six oscillators (rad); the legs' own ``a`` scale
        the outputs (module docstring).
    lift_gain : float
        Femur lift per radian of ``y - c_y`` in swing.
    step_length : float
        Initial step length (m).
    min_step_length : float
        Floor of the feasible range (m).
    min_leg_clearance : float
        Smallest allowed distance between neighbouring legs (m).
    max_stroke_offset : float
        Largest accepted ``|o_i|`` (m).
    start_time : float
        Duration of each tripod's step in the entry from, and the exit to, the ready
        posture (s).
    photograph_pitch : float
        Nose-down body pitch of the photograph posture (rad).
    photograph_dz, photograph_dx, photograph_dy : float
        Body height change, forward and leftward shift in the photograph posture (m).
    photograph_roll, photograph_yaw : float
        Body roll and yaw in the photograph posture (rad).
    photograph_time : float
        Duration of each photograph transition (s).
    walk_from_photograph : bool
        ``walk`` in the photograph posture taken from a pause starts the step at once and
        brings the body back to level over its first ``photograph_time`` (the feet follow the
        same paths in the world as from the pause, so touchdowns do not change); when that
        blend would leave the joint limits, or with False, the body returns first.
    max_turn_per_step : float
        Largest accepted ``|turn|`` of :meth:`GaitController.set_turn` (rad of body yaw per
        gait cycle).
    """

    rate_hz: float = 100.0
    gait: str = 'tripod'
    omega: float = 2.0 * math.pi
    b: float = 1.0 / math.sqrt(2.0)
    d: float = 2.0
    gamma: float = 1.0
    coupling_strength: float = 0.3
    equalise_periods: bool = True
    network_a: float = 0.25
    lift_gain: float = 1.0
    step_length: float = 0.10
    min_step_length: float = 0.06
    min_leg_clearance: float = 0.02
    max_stroke_offset: float = 0.055
    start_time: float = 0.3
    photograph_pitch: float = math.radians(8.0)
    photograph_dz: float = 0.005
    photograph_dx: float = -0.01
    photograph_time: float = 0.18
    photograph_dy: float = 0.0
    photograph_roll: float = 0.0
    photograph_yaw: float = 0.0
    walk_from_photograph: bool = True
    max_turn_per_step: float = math.radians(3.0)

    def __post_init__(self):
        positive = ('rate_hz', 'omega', 'b', 'network_a', 'lift_gain', 'step_length',
                    'min_step_length', 'min_leg_clearance', 'start_time', 'photograph_time')
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a positive number, got {value!r}')
        for name in ('photograph_pitch', 'photograph_dz', 'photograph_dx', 'photograph_dy',
                     'photograph_roll', 'photograph_yaw', 'gamma',
                     'coupling_strength', 'd', 'max_stroke_offset', 'max_turn_per_step'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f'{name} must be a finite number, got {value!r}')
        if self.max_stroke_offset < 0:
            raise ValueError(f'max_stroke_offset must be >= 0 m, got {self.max_stroke_offset}')
        if self.max_turn_per_step < 0:
            raise ValueError(f'max_turn_per_step must be >= 0 rad, got {self.max_turn_per_step}')
        coupling_matrix(self.gait)  # raises on an unknown gait


@dataclasses.dataclass(frozen=True)
class PausedState:
    """Description of a pause for :meth:`GaitController.predict_walk`.

    Attributes
    ----------
    step_length : float
        Step length (m) the legs stand in (the stroke of the last step).
    offsets : tuple of float, length 6
        Stroke offsets (m) the legs stand in.
    turn : float
        Turn per step (rad) of the last step: it set the legs' strokes too, and a stroke
        feasible with it may not be without it.
    """

    step_length: float
    offsets: tuple = (0.0,) * 6
    turn: float = 0.0


class StrokeRequest:
    """Step length, stroke offsets and turn that arrive one by one, applied as one stroke.

    The gait manager sends the three for one step on separate topics. Each may be infeasible
    with the others' old values yet feasible with their new ones, so a piece is not refused on
    its own: :meth:`combine` merges it with the pieces still pending and the controller's
    current values, and the caller applies the result if the controller accepts it (then
    :meth:`clear`), else keeps it pending until a later piece makes it feasible.
    """

    NAMES = ('step_length', 'stroke_offsets', 'step_turn')

    def __init__(self):
        self._pending = {}

    @property
    def pending(self):
        """list of str: names of the pieces not applied yet, sorted."""
        return sorted(self._pending)

    def combine(self, controller, name, value):
        """Add a piece and return the stroke it asks for with the others.

        Parameters
        ----------
        controller : GaitController
            Supplies the current value of a piece not pending.
        name : str
            One of :data:`NAMES`.
        value : float or array_like
            Step length (m), offsets (6,) (m) or turn per step (rad).

        Returns
        -------
        step_length : float
        offsets : numpy.ndarray, shape (6,)
        turn : float
        """
        if name not in self.NAMES:
            raise ValueError(f'stroke piece must be one of {self.NAMES}, got {name!r}')
        self._pending[name] = value
        return (self._pending.get('step_length', controller.step_length),
                np.asarray(self._pending.get('stroke_offsets', controller.stroke_offsets),
                           dtype=float),
                self._pending.get('step_turn', controller.turn_per_step))

    def clear(self):
        """Forget the pending pieces (they were applied)."""
        self._pending.clear()


@dataclasses.dataclass(frozen=True)
class Touchdown:
    """One predicted touchdown.

    Attributes
    ----------
    leg : int
        Canonical leg index.
    time_s : float
        Time after the ``walk`` command (s).
    displacement : numpy.ndarray, shape (2,)
        World x, y of the touchdown relative to where the foot stood before the walk (m).
    """

    leg: int
    time_s: float
    displacement: np.ndarray


@dataclasses.dataclass(frozen=True)
class WalkPrediction:
    """Result of :meth:`GaitController.predict_walk` (no slip, body on its stance feet).

    Attributes
    ----------
    next_touchdowns : numpy.ndarray, shape (6,)
        World x displacement (m, + forward) of each leg's first touchdown in the walk relative
        to where that foot stands before it.
    body_advance : float
        World x displacement of the body over the walk (m).
    touchdowns : tuple of Touchdown
        Every touchdown of the walk, in time order.
    duration_s : float
        Time until the controller stands again (s).
    """

    next_touchdowns: np.ndarray
    body_advance: float
    touchdowns: tuple
    duration_s: float


class GaitController:
    """Tick-by-tick gait generator for HEXA (see the module docstring).

    Parameters
    ----------
    model : hexfft_cpg.kinematics.HexaModel
    config : ControllerConfig, optional

    Raises
    ------
    ValueError
        If the configuration is infeasible (step length range, ready or photograph posture).
    """

    def __init__(self, model, config=None):
        self.config = config or ControllerConfig()
        cfg = self.config
        self.model = model
        self.dt = 1.0 / cfg.rate_hz
        base = CpgParameters.for_gait(cfg.gait, omega=cfg.omega, d=cfg.d, gamma=cfg.gamma,
                                      coupling_strength=cfg.coupling_strength,
                                      a=np.full(6, cfg.network_a), b=np.full(6, cfg.b),
                                      equalise_periods=cfg.equalise_periods)
        self.network = CpgNetwork(base)
        self.kinematics = GaitKinematics(model, c_x=base.c_x, c_y=base.c_y,
                                         lift_gain=cfg.lift_gain)
        # Double support around each handover (hexfft_cpg.gait.support_phase).
        self._support_dwell = support_dwell_for(cfg.gait)
        self.phase_offsets = nominal_phase_offsets(cfg.gait)
        self.step_range = self.kinematics.feasible_step_range(
            base.b, self.phase_offsets, cfg.min_step_length, cfg.min_leg_clearance)
        self.ready_q = self.kinematics.ready_posture()
        self._photograph_target = photograph_body_pose(
            model, cfg.photograph_pitch, cfg.photograph_dz, cfg.photograph_dx, cfg.photograph_dy,
            cfg.photograph_roll, cfg.photograph_yaw)
        self.ready_photograph = PhotographPosture(model, self.ready_q, self._photograph_target)
        self.photograph = self.ready_photograph
        self.step_length = self.step_range.clamp(cfg.step_length)
        if self.step_length != cfg.step_length:
            raise ValueError(f'step_length {cfg.step_length} m is outside the feasible range '
                             f'{self.step_range.describe()}')
        self.turn_per_step = 0.0
        self._shapes = {}  # (length, turn, offsets) -> (a, slopes) of a turn (Newton steps)
        self.a, self.slopes = self._amplitudes(self.step_length)
        self.stroke_offsets = np.zeros(6)
        # Eq. 12's coupling slows the locked cycle (about 10 % with Eq. 13); rescale the
        # network's omega so that the gait really has the period 2 pi / omega.
        nominal_period = 2.0 * math.pi / cfg.omega
        params = self.network.params
        self._handover_state, self.cycle_time = self._locked_handover_state()
        tried = [(params.omega, self.cycle_time)]
        while abs(self.cycle_time - nominal_period) > 1e-6 * nominal_period and len(tried) < 5:
            if len(tried) == 1:
                omega = params.omega * self.cycle_time / nominal_period
            else:  # secant on the period as a function of omega
                (w0, t0), (w1, t1) = tried[-2:]
                omega = w1 + (nominal_period - t1) * (w1 - w0) / (t1 - t0)
            self.network = CpgNetwork(params.replace(omega=omega))
            self._handover_state, self.cycle_time = self._locked_handover_state(
                self._handover_state, cycles=3)
            tried.append((omega, self.cycle_time))
        self._groups = (TRIPOD_A, TRIPOD_B)
        # Per-leg stroke in effect (stance) and the swing blend (see the module docstring).
        self._a_cur = self.a.copy()
        self._o_cur = np.zeros(6)
        self._m_cur = np.zeros(6)  # per leg, the lateral slope of its stance line (a turn's)
        self._a_from, self._a_to = self.a.copy(), self.a.copy()
        self._o_from, self._o_to = np.zeros(6), np.zeros(6)
        self._m_from, self._m_to = np.zeros(6), np.zeros(6)
        self._latched = np.zeros(6, dtype=bool)
        self.state_name = STANDING
        self.pose = READY
        self.q = self.ready_q.copy()
        self.step_count = 0
        self.clamp_count = 0
        self.ticks = 0
        self.last_error = None
        self.photograph_fallbacks = 0
        self.blend_fallbacks = 0        # walks that returned to the pause first (blend infeasible)
        self._blend_elapsed = None      # s into the blend out of the photograph posture, or None
        self._photograph_serial = 0     # counts arrivals in the photograph posture
        self._blend_answer = None       # (key, feasible) of a check made ahead of ``walk``
        self._steps_left = None
        self._pause_requested = False
        self._after_pause = None        # None (stay), STANDING (exit to ready) or TO_PHOTOGRAPH
        self._after_photograph = None   # None or WALKING or STANDING
        self._stopped_from = None
        self._script = None             # entry/exit steps: dict, see _start_script
        self._cpg_state = None
        self._cycle_ticks = 0
        self._previous_phase = None
        self._photo_elapsed = 0.0
        self._photo_direction = 1.0
        self._prediction_cache = {}
        self._stroke_checks = {}
        # Predictions tick copies of this controller; the network is autonomous, so every walk
        # from a pause (or from the ready posture) runs through the same oscillator states:
        # the copies share this memo of the network's step (None: the live controller ticks
        # without one).
        self._network_memo = None
        self._twin_network_memo = {}

    # ------------------------------------------------------------------ set-up helpers
    def _locked_handover_state(self, start=None, cycles=LOCK_CYCLES):
        """The locked CPG state at the handover, and the cycle time (s).

        Simulates ``cycles`` cycles from ``start`` (default: the nominal phases) and solves for
        the instant lf passes :data:`HANDOVER_PHASE` (Brent's method on the last sub-tick).
        """
        net, dt = self.network, self.dt
        if start is None:
            start = net.state_at_phase(HANDOVER_PHASE + 0.5 + self.phase_offsets)
        state = start
        previous = net.phase(state)[0]
        crossings, steps, crossing_state = [], 0, None
        max_steps = 3 * cycles * int(math.ceil(2 * math.pi / self.config.omega / dt))
        while len(crossings) < max(cycles, 2) and steps < max_steps:
            new = net.step(state, dt)
            phase = net.phase(new)[0]
            steps += 1
            quarter = 0.5 * math.pi / self.config.omega
            if _crossed(previous, phase, HANDOVER_PHASE) and \
                    steps * dt - (crossings[-1] if crossings else 0.0) > quarter:
                def residual(tau, state=state):
                    moved = net.phase(net.step(state, tau))[0]
                    return (moved - HANDOVER_PHASE + math.pi) % (2 * math.pi) - math.pi

                tau = brentq(residual, 1e-12, dt, xtol=1e-13) if residual(dt) > 0 else dt
                crossing_state = net.step(state, tau)
                crossings.append((steps - 1) * dt + tau)
            state, previous = new, phase
        if len(crossings) < max(cycles, 2):
            raise ValueError('the CPG did not settle into a periodic gait; check omega, gamma, '
                             'coupling_strength and network_a')
        return crossing_state, float(crossings[-1] - crossings[-2])

    # ------------------------------------------------------------------ mapping
    def _unit(self, state):
        """Phase and the nominal-cycle point ``(u, v)`` of each oscillator (normalised)."""
        net = self.network
        phase = net.phase(state)
        nominal = net.state_at_phase(support_phase(phase, self._support_dwell))
        p = net.params
        v = (nominal[:, 1] - p.c_y) / p.b
        # The touchdown dwell sits at exactly pi, where sin gives +1e-16: not swing.
        v = np.where(np.abs(v) < 1e-12, 0.0, v)
        return phase, (nominal[:, 0] - p.c_x) / p.a, v

    def _pose_joints(self, u, v, a, o, m):
        """Joints for per-leg normalised points ``(u, v)``, half-widths ``a``, offsets ``o``
        and stance-line slopes ``m`` (a turn's, see ``GaitKinematics.turn_slopes``)."""
        kin = self.kinematics
        x = kin.c_x + a * u
        y = kin.c_y + self.network.params.b * v
        q = kin.joint_angles(x, y, o, m if np.any(m) else None).q
        if not np.isfinite(q).all():
            # Should not happen inside the checked strokes; keep the last command (safe hold).
            q = np.where(np.isfinite(q), q, self.q)
        return q

    def _update_latches(self, phase, v):
        """Latch a new stroke at lift-off and make it current at touchdown."""
        swing = v > 0
        start = swing & ~self._latched
        if start.any():
            self._a_from[start], self._o_from[start] = self._a_cur[start], self._o_cur[start]
            self._a_to[start], self._o_to[start] = self.a[start], self.stroke_offsets[start]
            self._m_from[start], self._m_to[start] = self._m_cur[start], self.slopes[start]
            self._latched |= start
        land = ~swing & self._latched
        if land.any():
            self._a_cur[land], self._o_cur[land] = self._a_to[land], self._o_to[land]
            self._m_cur[land] = self._m_to[land]
            self._latched &= ~land

    def _leg_strokes(self, phase):
        """Half-widths, offsets and line slopes in effect at the given phases (the swing
        blends)."""
        leg_phase = support_phase(phase, self._support_dwell)
        s = np.where(self._latched, min_jerk(leg_phase / math.pi), 0.0)  # clips to [0, 1]
        a = np.where(self._latched, self._a_from + (self._a_to - self._a_from) * s, self._a_cur)
        o = np.where(self._latched, self._o_from + (self._o_to - self._o_from) * s, self._o_cur)
        m = np.where(self._latched, self._m_from + (self._m_to - self._m_from) * s, self._m_cur)
        return a, o, m

    def _cpg_pose(self, state):
        """Per-leg ``(u, v, a, o, m)`` of a CPG state with the current latches."""
        phase, u, v = self._unit(state)
        a, o, m = self._leg_strokes(phase)
        return u, v, a, o, m

    def _finish(self, q):
        clamped, was = self.model.clamp(q)
        self.clamp_count += int(was.sum())
        self.q = clamped
        return clamped.copy()

    # ------------------------------------------------------------------ strokes
    def check_step_length(self, step_length):
        """Validate and clamp a step length request without applying it.

        Returns
        -------
        applied : float
            The request clamped into :attr:`step_range` (m).
        warning : str or None
            Why it was clamped, naming the feasible range.

        Raises
        ------
        ValueError
            For NaN, infinite, zero or negative requests.
        """
        value = float(step_length)
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f'step length must be a positive number of metres, got {value}; '
                             f'keeping {self.step_length:.4f} m')
        applied = self.step_range.clamp(value)
        warning = None
        if applied != value:
            warning = (f'step length {value:.4f} m is outside the feasible range '
                       f'{self.step_range.describe()}; using {applied:.4f} m')
        return applied, warning

    def check_stroke_offsets(self, offsets, step_length=None, turn=None):
        """Validate stroke offsets against the limits and the kinematics.

        Parameters
        ----------
        offsets : array_like, shape (6,)
            Stroke offsets (m, + forward), canonical leg order.
        step_length : float, optional
            Step length to check them with (default: the requested one, :attr:`step_length`).
        turn : float, optional
            Turn per step to check them with (default: the requested one).

        Returns
        -------
        numpy.ndarray, shape (6,)
            The offsets as floats.

        Raises
        ------
        ValueError
            Naming the leg and the limit: wrong shape, not finite, ``|o| >`` the configured
            ``max_stroke_offset``, or the shifted stroke leaves the reach, the joint limits or
            the neighbour-leg clearance.
        """
        o = self.validate_offsets(offsets)
        length = self.step_length if step_length is None else float(step_length)
        self._check_stroke(self._amplitudes(length, turn, o), o, length, turn)
        return o

    def validate_offsets(self, offsets):
        """Stroke offsets as floats, checked for shape, finiteness and ``max_stroke_offset``
        only (no kinematics: :meth:`check_stroke_offsets`).

        Raises
        ------
        ValueError
            Naming the leg and the limit.
        """
        o = np.asarray(offsets, dtype=np.float64)
        if o.shape != (6,):
            raise ValueError(f'stroke offsets need 6 values (lf, rf, lm, rm, lr, rr), got shape '
                             f'{o.shape}')
        for leg in range(6):
            if not math.isfinite(o[leg]):
                raise ValueError(f'stroke offset of {LEG_NAMES[leg]} is not finite ({o[leg]})')
            if abs(o[leg]) > self.config.max_stroke_offset:
                raise ValueError(f'stroke offset of {LEG_NAMES[leg]} {o[leg]:+.4f} m exceeds '
                                 f'max_stroke_offset {self.config.max_stroke_offset:.4f} m')
        return o

    def validate_turn(self, turn):
        """A turn per step as a float, checked for finiteness and ``max_turn_per_step`` only
        (no kinematics: :meth:`check_turn`)."""
        value = float(turn)
        limit = self.config.max_turn_per_step
        if not math.isfinite(value) or abs(value) > limit + 1e-12:
            raise ValueError(f'turn must be a finite yaw per step within +-{limit:.4f} rad, got '
                             f'{value}; keeping {self.turn_per_step:.4f} rad')
        return value

    def _amplitudes(self, length, turn=None, offsets=None):
        """Per-leg ``a`` and stance-line slopes for a step length, a turn (default: the
        requested turn) and offsets (default: the requested ones).

        A body yaw of ``turn`` per cycle about the body centre needs each stance foot to
        stride ``length - turn * y_i`` (``y_i``: its stance line's lateral position; the legs
        on the outside of the turn stride further) and to move sideways by ``-turn * x_i``
        (its line tilted, ``GaitKinematics.turn_slopes``): one rigid motion of the body.
        """
        turn = self.turn_per_step if turn is None else float(turn)
        kin = self.kinematics
        if turn == 0.0:
            return kin.amplitude_for(length), np.zeros(6)
        offsets = self.stroke_offsets if offsets is None else offsets
        # A stroke is checked, then set (the node checks it outside the lock and sets it in
        # it): the Newton steps run once per stroke.
        key = (round(float(length), 12), round(turn, 12),
               tuple(np.round(np.asarray(offsets, dtype=float), 12)))
        shape = self._shapes.get(key)
        if shape is None:
            slopes = kin.turn_slopes(turn, length, offsets)
            shape = (kin.amplitude_for(float(length) - turn * kin.line_y, slopes), slopes)
            if len(self._shapes) > 1024:
                self._shapes.clear()
            self._shapes[key] = shape
        return shape[0].copy(), shape[1].copy()

    def _check_stroke(self, shape, o, length, turn=None):
        """Raise ValueError unless the stroke of ``shape`` (a, slopes from
        :meth:`_amplitudes`) with offsets ``o`` is feasible (cached)."""
        a, slopes = shape
        turn = self.turn_per_step if turn is None else float(turn)
        if not np.any(o) and turn == 0.0:
            return  # the zero-offset strokes of the feasible range are checked at start
        key = (round(float(length), 12), round(turn, 12), tuple(np.round(o, 12)))
        problem = self._stroke_checks.get(key, False)
        if problem is False:  # not checked yet (a few ms; cached, so a node can pre-check)
            problem = self.kinematics.stroke_problem(
                a, self.network.params.b, self.phase_offsets, o, self.config.min_leg_clearance,
                samples=73, slopes=slopes if turn else None)
            if len(self._stroke_checks) > 1024:
                self._stroke_checks.clear()
            self._stroke_checks[key] = problem
        if problem is not None:
            raise ValueError(f'stroke offsets {np.round(o, 4).tolist()} m infeasible with step '
                             f'length {length:.4f} m: {problem}')

    def check_photograph_from_pause(self, step_length, offsets, explain=True):
        """Raise ValueError unless the photograph posture can be taken from the pause that
        ``walk`` with this step length and these offsets ends in (feet at the ends of their
        strokes reach less far than at mid-stroke; an infeasible pause makes the controller
        step to the ready posture first, with touchdowns nobody planned).

        Parameters
        ----------
        step_length : float
        offsets : array_like, shape (6,)
        explain : bool
            Give the largest feasible pitch in the message (costs about 20 more checks).
        """
        twin = self._clone()
        twin._reset_to_pause(float(step_length), tuple(np.asarray(offsets, dtype=float)))
        PhotographPosture(self.model, twin.q, self._photograph_target, explain=explain)

    def set_stroke_offsets(self, offsets):
        """Request per-leg stroke offsets; each leg takes them up during its next swing.

        Parameters
        ----------
        offsets : array_like, shape (6,)
            Shift of each leg's stroke along its stance line (m, + forward).

        Returns
        -------
        numpy.ndarray, shape (6,)
            The accepted offsets.

        Raises
        ------
        ValueError
            See :meth:`check_stroke_offsets`; the previous offsets are kept.
        """
        o = self.check_stroke_offsets(offsets)
        self.stroke_offsets = o.copy()
        self.a, self.slopes = self._amplitudes(self.step_length, None, o)
        return o.copy()

    def set_step_length(self, step_length):
        """Request a step length; each leg takes it up during its next swing.

        The half-widths come in closed form (:meth:`GaitKinematics.amplitude_for`); with
        non-zero stroke offsets the shifted strokes are checked too (a few ms).

        Parameters
        ----------
        step_length : float
            Body advance per gait cycle (m).

        Returns
        -------
        applied : float
            The step length that will be used (clamped into :attr:`step_range`).
        warning : str or None
            Why the request was clamped, naming the feasible range.

        Raises
        ------
        ValueError
            For NaN, infinite, zero or negative requests, or a length the current offsets make
            infeasible (the last valid value is kept).
        """
        applied, warning = self.check_step_length(step_length)
        shape = self._amplitudes(applied)
        self._check_stroke(shape, self.stroke_offsets, applied)
        self.step_length, (self.a, self.slopes) = applied, shape
        return applied, warning

    def set_stroke(self, step_length, offsets):
        """Set step length and offsets together, checked as one stroke (atomic).

        Returns
        -------
        applied : float
        warning : str or None
        offsets : numpy.ndarray, shape (6,)

        Raises
        ------
        ValueError
            As :meth:`set_step_length` and :meth:`check_stroke_offsets`; nothing changes.
        """
        applied, warning = self.check_step_length(step_length)
        o = self.check_stroke_offsets(offsets, applied)
        self.step_length, (self.a, self.slopes) = applied, self._amplitudes(applied, None, o)
        self.stroke_offsets = o.copy()
        return applied, warning, o.copy()

    def check_stroke_request(self, step_length, offsets, turn):
        """Validate step length, offsets and turn as one stroke, without applying it.

        The three arrive on separate topics; each may be infeasible with the others' old
        values and feasible with their new ones, so a node checks the combination.

        Returns
        -------
        applied : float
            The step length, clamped into :attr:`step_range` (m).
        warning : str or None
            Why it was clamped.
        offsets : numpy.ndarray, shape (6,)
        turn : float

        Raises
        ------
        ValueError
            As :meth:`check_step_length`, :meth:`check_stroke_offsets` and :meth:`check_turn`,
            for the combination.
        """
        applied, warning = self.check_step_length(step_length)
        value = self.validate_turn(turn)
        o = self.check_stroke_offsets(offsets, applied, turn=value)
        return applied, warning, o, value

    def set_stroke_request(self, step_length, offsets, turn):
        """Apply step length, offsets and turn together (see :meth:`check_stroke_request`);
        nothing changes when the combination is infeasible.

        Returns
        -------
        applied : float
        warning : str or None
        """
        applied, warning, o, value = self.check_stroke_request(step_length, offsets, turn)
        self.step_length, self.stroke_offsets, self.turn_per_step = applied, o.copy(), value
        self.a, self.slopes = self._amplitudes(applied, value, o)
        return applied, warning

    def set_turn(self, turn):
        """Request a body yaw per gait cycle (rad, + counter-clockwise, REP 103).

        The legs on the outside of the turn stride further and the stance lines tilt, so the
        stance feet move as one rigid motion of the body (:meth:`_amplitudes`); like the step
        length, each leg takes the new stroke up during its next swing. Used to hold the
        heading: a small correction per step, not for sharp turns.

        Parameters
        ----------
        turn : float
            Yaw per gait cycle (rad), ``|turn| <= max_turn_per_step``.

        Returns
        -------
        float
            The turn applied.

        Raises
        ------
        ValueError
            For a non-finite turn, one beyond ``max_turn_per_step``, or one the current step
            length and offsets cannot walk (nothing changes).
        """
        value, shape = self.check_turn(turn)
        self.turn_per_step, (self.a, self.slopes) = value, shape
        return value

    def check_turn(self, turn):
        """Validate a turn for :meth:`set_turn` without applying it (cached kinematic check).

        Returns
        -------
        turn : float
        shape : (numpy.ndarray, numpy.ndarray), shapes (6,) and (6,)
            The half-widths and stance-line slopes it gives at the requested step length.
        """
        value = self.validate_turn(turn)
        shape = self._amplitudes(self.step_length, value)
        self._check_stroke(shape, self.stroke_offsets, self.step_length, value)
        return value, shape

    # ------------------------------------------------------------------ commands
    def command(self, command, count=None):
        """Apply a gait command.

        Parameters
        ----------
        command : str
            ``walk``, ``stop``, ``photograph`` or ``stand`` (``hexfft_interfaces.GaitCommand``).
        count : int, optional
            Steps for ``walk`` (None: walk until told otherwise).

        Raises
        ------
        ValueError
            For an unknown command, a non-positive count, or a photograph posture the
            current pose cannot take (the message says why).
        """
        command = str(command)
        if count is not None and (command != 'walk' or int(count) <= 0):
            raise ValueError(f'a count is only valid as "walk N" with N > 0, got {command} '
                             f'{count}')
        if command not in ('walk', 'stop', 'photograph', 'stand', 'hold'):
            raise ValueError(f'unknown gait command {command!r}; expected walk [N], stop, '
                             f'photograph, stand or hold')
        if command == 'stop':
            if self.state_name != STOPPED:
                self._stopped_from = self.state_name
                self.state_name = STOPPED
            return
        if self.state_name == STOPPED:  # resume what was stopped, then apply the command
            self.state_name, self._stopped_from = self._stopped_from, None
        if command == 'walk':
            self._walk(None if count is None else int(count))
        elif command == 'stand':
            self._stand()
        elif command == 'hold':
            self._hold()
        else:
            self._photograph()

    def _walk(self, count):
        self._steps_left = count
        self._pause_requested = False
        self._after_pause = None
        state = self.state_name
        if state == STANDING:
            if self.pose == READY:
                self._start_entry()
            else:
                self._resume_cpg()
        elif state == PHOTOGRAPH and self._can_walk_from_photograph():
            self._blend_elapsed = 0.0
            self._resume_cpg()
        elif state in (PHOTOGRAPH, TO_PHOTOGRAPH):
            self._leave_photograph(then=WALKING)
        elif state == FROM_PHOTOGRAPH:
            self._after_photograph = WALKING
        elif state == WALKING and self._script is not None and self._script['kind'] == 'exit':
            self._script['then'] = WALKING  # finish stepping to ready, then walk

    def _stand(self):
        if self.state_name == STANDING:
            if self.pose == PAUSED:
                self._start_exit()
        else:
            self._come_to_rest(then=STANDING)

    def _hold(self):
        """Stand where the feet are: leave the photograph posture back to the pose it was
        taken from, or pause a walk at its next handover."""
        self._come_to_rest(then=None)

    def _come_to_rest(self, then):
        """Finish the walk at its next handover, or leave the photograph posture, then do
        ``then`` (STANDING: step to the ready posture; None: stay)."""
        state = self.state_name
        if state == WALKING:
            if self._script is not None and self._script['kind'] == 'exit':
                self._script['then'] = None
                return
            self._pause_requested = True
            self._after_pause = then
        elif state in (PHOTOGRAPH, TO_PHOTOGRAPH):
            self._leave_photograph(then=then)
        elif state == FROM_PHOTOGRAPH:
            self._after_photograph = then

    def _photograph(self):
        state = self.state_name
        if state == STANDING:
            self._enter_photograph()
        elif state == WALKING:
            if self._script is not None and self._script['kind'] == 'exit':
                self._script['then'] = TO_PHOTOGRAPH
                return
            self._pause_requested = True
            self._after_pause = TO_PHOTOGRAPH
        elif state == FROM_PHOTOGRAPH:
            self._after_photograph = TO_PHOTOGRAPH

    # ------------------------------------------------------------------ transitions
    def _start_script(self, kind, start, end, order, on_done, then=None):
        """Step the tripods of ``order`` in turn from pose ``start`` to ``end`` (u, v, a, o,
        m)."""
        self.state_name = WALKING
        self.pose = MOVING
        self._script = {'kind': kind, 'start': start, 'end': end, 'order': order,
                        'index': 0, 'elapsed': 0.0, 'on_done': on_done, 'then': then}

    def _start_entry(self):
        _, u, v = self._unit(self._handover_state)
        end = (u, v, self.a.copy(), self.stroke_offsets.copy(), self.slopes.copy())
        start = (np.zeros(6), np.zeros(6), self.a.copy(), np.zeros(6), np.zeros(6))
        self._start_script('entry', start, end, self._groups, self._entry_done)

    def _entry_done(self, script):
        end = script['end']
        self._a_cur, self._o_cur, self._m_cur = end[2].copy(), end[3].copy(), end[4].copy()
        self._latched[:] = False
        self._cpg_state = self._handover_state.copy()
        self._set_paused()
        if self._pause_requested:
            self._pause_requested = False
            self._on_paused(self._after_pause)
        else:
            self._resume_cpg()

    def _start_exit(self):
        u, v, a, o, m = self._cpg_pose(self._cpg_state)
        start = (u, v, a, o, m)
        end = (np.zeros(6), np.zeros(6), a.copy(), np.zeros(6), np.zeros(6))
        self._start_script('exit', start, end, self._groups[::-1], self._exit_done)

    def _exit_done(self, script):
        then = script['then']
        self._cpg_state = None
        self._latched[:] = False
        self._a_cur, self._o_cur, self._m_cur = self.a.copy(), np.zeros(6), np.zeros(6)
        self.state_name, self.pose = STANDING, READY
        self.q = self.ready_q.copy()
        self._steps_left = None
        if then == WALKING:
            self._start_entry()
        elif then == TO_PHOTOGRAPH:
            self._enter_photograph()

    def _resume_cpg(self):
        self.state_name = WALKING
        self.pose = MOVING
        self._cycle_ticks = 0
        self._previous_phase = self.network.phase(self._cpg_state)[0]

    def _set_paused(self):
        self.state_name, self.pose = STANDING, PAUSED

    def _pause_at_handover(self):
        """Snap the CPG to the canonical handover, freeze, and settle the swing latches."""
        state = self._handover_state.copy()
        phase, u, v = self._unit(state)
        near_touchdown = self._latched & (phase > 0.5 * math.pi)
        self._a_cur[near_touchdown] = self._a_to[near_touchdown]
        self._o_cur[near_touchdown] = self._o_to[near_touchdown]
        self._m_cur[near_touchdown] = self._m_to[near_touchdown]
        # Legs at lift-off have not started their swing: they latch the stroke on resume.
        self._latched[:] = False
        self._cpg_state = state
        q = self._pose_joints(u, v, self._a_cur, self._o_cur, self._m_cur)
        self._set_paused()
        self._steps_left = None
        then, self._after_pause = self._after_pause, None
        self._pause_requested = False
        return q, then

    def _on_paused(self, then):
        if then == STANDING:
            self._start_exit()
        elif then == TO_PHOTOGRAPH:
            self._enter_photograph()

    def _enter_photograph(self):
        if self.pose == READY:
            posture = self.ready_photograph
        else:
            try:
                posture = PhotographPosture(self.model, self.q, self._photograph_target)
            except ValueError as exc:
                # Feet at the ends of their strokes reach less far than mid-stroke feet: step
                # to the ready posture (body still, no foot slides) and photograph from there.
                self.photograph_fallbacks += 1
                self.last_error = (f'photograph from the paused pose infeasible, stepped to the '
                                   f'ready posture first: {exc}')
                self._start_exit()
                self._script['then'] = TO_PHOTOGRAPH
                return
        self.photograph = posture
        self.state_name = TO_PHOTOGRAPH
        self._photo_elapsed = 0.0
        self._photo_direction = 1.0
        self._after_photograph = None

    def _can_walk_from_photograph(self):
        """Whether the step can start from the photograph posture (see ``walk_from_photograph``):
        the blend is ticked once on a copy, and every tick must keep the joints within their
        limits. The answer of :meth:`walk_from_photograph_check`, when it was made for this
        posture and stroke, is used instead of ticking again."""
        key = self._photograph_walk_key()
        if key is None:
            return False
        if self._blend_answer is not None and self._blend_answer[0] == key:
            feasible = self._blend_answer[1]
        else:
            feasible = self.blend_feasible(self._clone())
        if feasible:
            return True
        self.blend_fallbacks += 1
        self.last_error = ('walk from the photograph posture infeasible (joint limits), '
                           'returned to the pause first')
        return False

    def walk_from_photograph_check(self):
        """What :meth:`blend_feasible` needs to say, ahead of ``walk``, whether the step can
        start from this photograph posture with the stroke requested now: the ticks of the
        blend (about 12 ms) then need not run inside the command, which holds up the tick
        that follows it.

        Returns
        -------
        (key, GaitController) or None
            A key for :meth:`record_walk_from_photograph` and a copy of this controller to
            pass to :meth:`blend_feasible` (it may run in another thread); None when the
            controller is not in a photograph posture taken from a pause, or
            ``walk_from_photograph`` is off.
        """
        key = self._photograph_walk_key()
        return None if key is None else (key, self._clone())

    def _photograph_walk_key(self):
        """The posture and stroke a blend check answers for (None: no blend from here)."""
        if not self.config.walk_from_photograph or self.pose != PAUSED or \
                self._cpg_state is None or self.state_name != PHOTOGRAPH:
            return None
        return (self._photograph_serial, id(self.config), self.step_length, self.turn_per_step,
                self.a.tobytes(), self.stroke_offsets.tobytes())

    @staticmethod
    def blend_feasible(twin):
        """Tick the blend out of the photograph posture on ``twin`` (a copy from
        :meth:`walk_from_photograph_check`, which this changes): True when every tick keeps
        the joints within their limits."""
        twin._steps_left = None  # the blend ends long before the first pause (a step is a cycle)
        twin._blend_elapsed = 0.0
        twin._resume_cpg()
        before = twin.blend_fallbacks  # the copy carries this controller's count
        for _ in range(math.ceil(twin.config.photograph_time / twin.dt) + 2):
            twin.tick()
            if twin.blend_fallbacks > before:
                return False
            if twin._blend_elapsed is None or twin.state_name != WALKING:
                return True
        return False

    @property
    def walk_from_photograph_known(self):
        """bool: the answer of a check made ahead is held for this posture and stroke."""
        key = self._photograph_walk_key()
        return key is not None and self._blend_answer is not None and \
            self._blend_answer[0] == key

    def record_walk_from_photograph(self, key, feasible):
        """Keep the answer of :meth:`blend_feasible` for the next ``walk``, if the posture and
        the stroke are still those of ``key``."""
        if key is not None and key == self._photograph_walk_key():
            self._blend_answer = (key, bool(feasible))

    def _blend_from_photograph(self, q):
        """Joints ``q`` of the level walk, with the body still a fraction of the way to the
        photograph posture: the same feet in the world, the body pitched by a min-jerk blend
        from the posture to level over ``photograph_time``."""
        duration = self.config.photograph_time
        self._blend_elapsed = min(self._blend_elapsed + self.dt, duration)
        if self._blend_elapsed >= duration - 1e-12:
            self._blend_elapsed = None
            return q
        fraction = 1.0 - float(min_jerk(self._blend_elapsed / duration))
        posture = self.photograph
        feet = posture.ready_pose.to_footprint(self.model.forward_kinematics(q))
        solution = self.model.inverse_kinematics(posture.pose_at(fraction).to_body(feet))
        if not solution.ok:  # only on a copy: _can_walk_from_photograph checks it first
            self.blend_fallbacks += 1
            self._blend_elapsed = None
            return q
        return solution.q

    def _leave_photograph(self, then):
        if self.state_name == PHOTOGRAPH:
            self._photo_elapsed = 0.0
        else:  # reverse mid-way: continue from the same fraction
            self._photo_elapsed = self.config.photograph_time - self._photo_elapsed
        self.state_name = FROM_PHOTOGRAPH
        self._photo_direction = -1.0
        self._after_photograph = then

    # ------------------------------------------------------------------ tick
    def tick(self):
        """Advance one nominal period and return the joint command.

        Returns
        -------
        numpy.ndarray, shape (6, 3)
            Joint angles (rad), within the joint limits.
        """
        self.ticks += 1
        if self.state_name in (TO_PHOTOGRAPH, FROM_PHOTOGRAPH):
            return self._tick_photograph()
        if self.state_name == WALKING:
            if self._script is not None:
                return self._tick_script()
            if self._cpg_state is not None:
                return self._tick_walk()
        return self._finish(self.q)

    def _tick_script(self):
        script = self._script
        duration = self.config.start_time
        script['elapsed'] = min(script['elapsed'] + self.dt, duration)
        tau = script['elapsed'] / duration
        s = float(min_jerk(tau))
        start, end = script['start'], script['end']
        pose = [np.array(x, dtype=np.float64) for x in start]
        for done in script['order'][:script['index']]:
            for k in range(5):
                pose[k][list(done)] = end[k][list(done)]
        legs = list(script['order'][script['index']])
        for k in (0, 2, 3, 4):
            pose[k][legs] = start[k][legs] + s * (end[k][legs] - start[k][legs])
        lift = math.sin(math.pi * tau) ** 2
        linear = np.maximum(start[1][legs], 0) + s * (np.maximum(end[1][legs], 0) -
                                                      np.maximum(start[1][legs], 0))
        pose[1][legs] = np.maximum(linear, lift)
        q = self._finish(self._pose_joints(*pose))
        if script['elapsed'] >= duration - 1e-12:
            script['index'] += 1
            script['elapsed'] = 0.0
            if script['index'] >= len(script['order']):
                self._script = None
                script['on_done'](script)
                if self.pose == READY:
                    return self._finish(self.ready_q)
        return q

    def _tick_photograph(self):
        duration = self.config.photograph_time
        self._photo_elapsed = min(self._photo_elapsed + self.dt, duration)
        s = float(min_jerk(self._photo_elapsed / duration))
        fraction = s if self._photo_direction > 0 else 1.0 - s
        q = self.photograph.joints_at(fraction)
        if self._photo_elapsed >= duration:
            if self._photo_direction > 0:
                self.state_name = PHOTOGRAPH
                self._photograph_serial += 1
            else:
                then, self._after_photograph = self._after_photograph, None
                self.state_name = STANDING
                q = self.photograph.ready_q
                out = self._finish(q)
                if then == WALKING:
                    self._walk(self._steps_left)
                elif then == STANDING:
                    self._stand()
                elif then == TO_PHOTOGRAPH:
                    self._enter_photograph()
                return out
        return self._finish(q)

    def _network_step(self):
        """The network's next state and its :meth:`_unit` (phase, u, v), memoised in
        predictions (exactly the same arithmetic, done once per state)."""
        memo = self._network_memo
        if memo is None:
            state = self.network.step(self._cpg_state, self.dt)
            return (state, *self._unit(state))
        key = self._cpg_state.tobytes()
        entry = memo.get(key)
        if entry is None:
            if len(memo) >= _NETWORK_MEMO_SIZE:
                memo.clear()
            state = self.network.step(self._cpg_state, self.dt)
            entry = (state, *self._unit(state))
            for array in entry:
                array.setflags(write=False)  # shared by every prediction
            memo[key] = entry
        return entry

    def _tick_walk(self):
        state, phase, u, v = self._network_step()
        self._cycle_ticks += 1
        # A handover needs most of a cycle since the last one (guards the resume instant).
        crossed = (_crossed(self._previous_phase, phase[0], HANDOVER_PHASE) and
                   self._cycle_ticks * self.dt > 0.25 * self.cycle_time)
        self._previous_phase = phase[0]
        if crossed:
            self._cycle_ticks = 0
            self.step_count += 1
            if self._steps_left is not None:
                self._steps_left -= 1
                if self._steps_left <= 0:
                    self._pause_requested = True
            if self._pause_requested:
                # A blend as long as the step ends here: the pause is level by construction.
                self._blend_elapsed = None
                q, then = self._pause_at_handover()
                out = self._finish(q)
                self._on_paused(then)
                return out
        self._cpg_state = state
        self._update_latches(phase, v)
        a, o, m = self._leg_strokes(phase)
        q = self._pose_joints(u, v, a, o, m)
        if self._blend_elapsed is not None:
            q = self._blend_from_photograph(q)
        return self._finish(q)

    # ------------------------------------------------------------------ prediction
    def _clone(self):
        twin = copy.copy(self)
        for name, value in vars(self).items():
            if isinstance(value, np.ndarray):
                setattr(twin, name, value.copy())
        if self._script is not None:
            twin._script = dict(self._script)
        twin._prediction_cache = {}
        # One cache of stroke checks for the controller and its copies (a pure function of
        # the stroke): each prediction checks the pause's stroke and its own.
        twin._stroke_checks = self._stroke_checks
        twin._network_memo = self._twin_network_memo
        return twin

    def predict_walk(self, step_length=None, offsets=None, state=None, steps=1):
        """Simulate ``walk steps`` on a copy of the controller: touchdowns and body advance.

        Pure and deterministic. The copy is ticked exactly as the node ticks it; the feet come
        from forward kinematics of the commanded joints, and the body moves with its stance
        feet (no slip): each tick it moves by minus the mean displacement of the feet that are
        on the ground at both ends of the tick (the least-squares translation). Results are
        cached per (state, stroke).

        Parameters
        ----------
        step_length : float, optional
            Step length (m) set before the walk (default: the one requested now).
        offsets : array_like, shape (6,), optional
            Stroke offsets (m) set before the walk (default: the ones requested now).
        state : None, 'ready' or PausedState
            Where the walk starts: the controller's own state (it must be standing), the ready
            posture, or a pause after steps of ``PausedState.step_length`` with
            ``PausedState.offsets``.
        steps : int
            Steps to walk (>= 1).

        Returns
        -------
        WalkPrediction

        Raises
        ------
        ValueError
            For an infeasible stroke, or when the controller is not standing (``state=None``).
        """
        step_length = self.step_length if step_length is None else float(step_length)
        offsets = self.stroke_offsets if offsets is None else offsets
        twin = self._clone()
        if state is None:
            if self.state_name != STANDING or self.pose not in (READY, PAUSED):
                raise ValueError(f'predict_walk needs a standing controller (ready or paused), '
                                 f'it is {self.state_name}; pass state=')
            key_state = (self.pose, tuple(np.round(self._a_cur, 12)),
                         tuple(np.round(self._o_cur, 12)), tuple(np.round(self._m_cur, 12)))
        elif isinstance(state, str) and state == READY:
            twin._reset_to_ready()
            key_state = (READY,)
        elif isinstance(state, PausedState):
            twin._reset_to_pause(state.step_length, state.offsets, state.turn)
            key_state = (PAUSED, tuple(np.round(twin._a_cur, 12)),
                         tuple(np.round(twin._o_cur, 12)), tuple(np.round(twin._m_cur, 12)))
        else:
            raise ValueError(f"state must be None, 'ready' or a PausedState, got {state!r}")
        applied, _, o = twin.set_stroke(step_length, offsets)
        key = key_state + (round(applied, 12), round(self.turn_per_step, 12),
                           tuple(np.round(o, 12)), int(steps))
        cached = self._prediction_cache.get(key)
        if cached is not None:
            return cached
        result = twin._simulate_walk(int(steps))
        if len(self._prediction_cache) > 256:
            self._prediction_cache.clear()
        self._prediction_cache[key] = result
        return result

    def predict_next_touchdowns(self, step_length, offsets, state=None):
        """Where each leg's next touchdown lands in the next ``walk 1``, and the body advance.

        Parameters
        ----------
        step_length : float
            Step length (m) for the walk.
        offsets : array_like, shape (6,)
            Stroke offsets (m) for the walk.
        state : None, 'ready' or PausedState
            See :meth:`predict_walk`.

        Returns
        -------
        displacements : numpy.ndarray, shape (6,)
            World x (m, + forward) of each leg's next touchdown relative to where that foot
            stands now.
        body_advance : float
            World x advance of the body over the walk (m).
        """
        result = self.predict_walk(step_length, offsets, state, steps=1)
        return result.next_touchdowns.copy(), result.body_advance

    def _reset_to_ready(self):
        self.state_name, self.pose = STANDING, READY
        self.q = self.ready_q.copy()
        self._cpg_state, self._script = None, None
        self._latched[:] = False
        self._o_cur, self._m_cur = np.zeros(6), np.zeros(6)

    def _reset_to_pause(self, step_length, offsets, turn=None):
        walk_turn = self.turn_per_step
        if turn is not None:
            self.turn_per_step = float(turn)
        try:
            applied, _, o = self.set_stroke(step_length, offsets)
        finally:
            self.turn_per_step = walk_turn
        if applied != float(step_length):
            raise ValueError(f'paused step length {step_length} m is outside the feasible range '
                             f'{self.step_range.describe()}')
        self._a_cur, self._o_cur = self.a.copy(), o.copy()
        self._m_cur = self.slopes.copy()
        self._latched[:] = False
        self._script = None
        self._cpg_state = self._handover_state.copy()
        phase, u, v = self._unit(self._cpg_state)
        self.q = self._pose_joints(u, v, self._a_cur, self._o_cur, self._m_cur)
        self._set_paused()

    def _simulate_walk(self, steps):
        model = self.model
        feet = model.forward_kinematics(self.q)
        ground = model.ground_z
        body = np.zeros(2)
        start_world = feet[:, :2].copy()
        contact = feet[:, 2] < ground + _CONTACT_TOL
        armed = ~contact
        touchdowns, first = [], np.full(6, np.nan)
        self.command('walk', steps)
        limit = int(math.ceil((steps + 3) * self.cycle_time / self.dt +
                              4 * self.config.start_time / self.dt))
        ticks = 0
        while self.state_name != STANDING or self.pose == MOVING:
            if ticks > limit:
                raise ValueError('prediction did not come back to standing')
            new_feet = model.forward_kinematics(self.tick())
            ticks += 1
            new_contact = new_feet[:, 2] < ground + _CONTACT_TOL
            both = contact & new_contact
            if np.any(both):
                body -= (new_feet[both, :2] - feet[both, :2]).mean(axis=0)
            armed |= new_feet[:, 2] > ground + _ARM_HEIGHT
            for leg in np.flatnonzero(new_contact & ~contact & armed):
                displacement = body + new_feet[leg, :2] - start_world[leg]
                touchdowns.append(Touchdown(int(leg), ticks * self.dt, displacement))
                if np.isnan(first[leg]):
                    first[leg] = displacement[0]
                armed[leg] = False
            feet, contact = new_feet, new_contact
        if np.any(np.isnan(first)):
            missing = [LEG_NAMES[i] for i in np.flatnonzero(np.isnan(first))]
            raise ValueError(f'legs {missing} did not touch down in the predicted walk')
        return WalkPrediction(next_touchdowns=first, body_advance=float(body[0]),
                              touchdowns=tuple(touchdowns), duration_s=ticks * self.dt)

    # ------------------------------------------------------------------ status
    def status(self):
        """Diagnostics as a JSON-ready dict (step length m, a rad, offsets m, range, counts)."""
        return {
            'state': self.state_name,
            'pose': self.pose,
            'step_length_m': round(self.step_length, 6),
            'a_rad': [round(float(v), 6) for v in self.a],
            'stroke_offsets_m': [round(float(v), 6) for v in self.stroke_offsets],
            'turn_rad': float(self.turn_per_step),
            'stance_offsets_m': [round(float(v), 6) for v in self._o_cur],
            'max_stroke_offset_m': self.config.max_stroke_offset,
            'feasible_step_length_m': [round(self.step_range.minimum, 4),
                                       round(self.step_range.maximum, 4)],
            'feasible_upper_bound_reason': self.step_range.upper_reason,
            'step_count': self.step_count,
            'steps_left': self._steps_left,
            'clamp_count': self.clamp_count,
            'gait': self.config.gait,
            'period_s': round(self.cycle_time, 6),
            'photograph_fallbacks': self.photograph_fallbacks,
            'blend_fallbacks': self.blend_fallbacks,
            'last_error': self.last_error,
        }


def _crossed(previous, current, target):
    """Whether a phase moving forward crossed ``target`` between two samples (mod 2 pi)."""
    step = (current - previous) % (2.0 * math.pi)
    if step > math.pi:  # moved backwards (should not happen); not a crossing
        return False
    to_target = (target - previous) % (2.0 * math.pi)
    return 0.0 < to_target <= step
