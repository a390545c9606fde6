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

Parts
-----
This module holds the command state machine and the tick (:class:`GaitController`); the
controller's other concepts live in their own modules, as parts of the same class:
:mod:`hexfft_cpg.controller_config` (its settings), :mod:`hexfft_cpg.gait_states` (state names,
pose kinds, tripods), :mod:`hexfft_cpg.stroke` (stroke requests, checks and the per-leg swing
blend), :mod:`hexfft_cpg.photograph_control` (the photograph posture and walking out of it) and
:mod:`hexfft_cpg.touchdown_prediction` (walks predicted on copies of the controller).
"""

import math

import numpy as np
from scipy.optimize import brentq

from .controller_config import ControllerConfig
from .cpg import CpgNetwork, CpgParameters, nominal_phase_offsets
from .gait import GaitKinematics, support_dwell_for, support_phase
from .gait_states import (
    FROM_PHOTOGRAPH,
    HANDOVER_PHASE,
    MOVING,
    PAUSED,
    PHOTOGRAPH,
    READY,
    STANDING,
    STOPPED,
    TO_PHOTOGRAPH,
    TRIPOD_A,
    TRIPOD_B,
    WALKING,
)
from .photograph_control import PhotographControl
from .posture import BodyPose, PhotographPosture, min_jerk, photograph_body_pose
from .servo_speed import max_stance_phase_rate, servo_bounded_step_range
from .stroke import StrokeControl
from .touchdown_prediction import TouchdownPrediction

LOCK_CYCLES = 6  # cycles simulated once, at start, to find the locked handover state
_NETWORK_MEMO_SIZE = 4096  # oscillator states a prediction memo keeps (~100 per walk)


class GaitController(StrokeControl, PhotographControl, TouchdownPrediction):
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
        self.ready_photograph = self._photograph_posture(self.ready_q)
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
        # The servos must follow the stance, or the body advances less than the step length.
        phase_rate = max_stance_phase_rate(self.network, self._handover_state, self.dt,
                                           self._support_dwell,
                                           int(math.ceil(self.cycle_time / self.dt)) + 1)
        self.step_range = servo_bounded_step_range(
            self.step_range, self.kinematics, self.network.params.b, phase_rate,
            model.servo_max_speed)
        if self.step_range.clamp(cfg.step_length) != cfg.step_length:
            raise ValueError(f'step_length {cfg.step_length} m is outside the feasible range '
                             f'{self.step_range.describe()}')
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
        self.rate_limit_count = 0      # joints whose step was cut to the servo speed
        self.rate_limited_ticks = 0
        self._last_command = None      # the last command returned by tick (rad)
        self._max_step = np.asarray(model.servo_max_speed, dtype=np.float64) * self.dt
        self.last_clamp = None  # (asked, applied) joints (6, 3) rad of the latest clamp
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
        self._photo_via_approach = False  # a return that reverses an unfinished entry
        self._leave_when_reached = None   # (then,) of a leave asked for during the approach
        self._prediction_cache = {}
        self._stroke_checks = {}
        # Predictions tick copies of this controller; the network is autonomous, so every walk
        # from a pause (or from the ready posture) runs through the same oscillator states:
        # the copies share this memo of the network's step (None: the live controller ticks
        # without one).
        self._network_memo = None
        self._twin_network_memo = {}

    # ------------------------------------------------------------------ set-up helpers
    def _photograph_posture(self, q, explain=True):
        """The photograph posture from joints ``q`` (6, 3) rad, with the configured approach
        (ValueError: infeasible, or an approach that does not take up the play)."""
        cfg = self.config
        approach = None
        if cfg.photograph_approach_time > 0:
            approach = BodyPose(pitch=0.0, height=cfg.photograph_approach_dz,
                                yaw=cfg.photograph_approach_yaw)
        return PhotographPosture(self.model, q, self._photograph_target, explain=explain,
                                 approach=approach,
                                 min_travel=cfg.photograph_approach_min_travel)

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

    def _cpg_pose(self, state):
        """Per-leg ``(u, v, a, o, m)`` of a CPG state with the current latches."""
        phase, u, v = self._unit(state)
        a, o, m = self._leg_strokes(phase)
        return u, v, a, o, m

    def _finish(self, q):
        clamped, was = self.model.clamp(q)
        if was.any():
            self.clamp_count += int(was.sum())
            self.last_clamp = (q.copy(), clamped.copy())
        self.q = clamped
        return clamped.copy()

    def _rate_limit(self, q):
        """``q`` with every joint's step from the last command returned cut to what the servos
        follow in one period (``model.servo_max_speed * dt``); counts the joints cut. Between
        two commands inside the limits, the result stays inside them. The gait's own pose
        (``self.q``) is not cut: a cut command catches up with it in the next periods."""
        previous = self._last_command
        if previous is not None:
            delta = q - previous
            limited = np.clip(delta, -self._max_step, self._max_step)
            cut = np.count_nonzero(limited != delta)
            if cut:
                self.rate_limit_count += int(cut)
                self.rate_limited_ticks += 1
                q = previous + limited
        self._last_command = q
        return q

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

    # ------------------------------------------------------------------ tick
    def tick(self):
        """Advance one nominal period and return the joint command.

        Returns
        -------
        numpy.ndarray, shape (6, 3)
            Joint angles (rad), within the joint limits, no joint further from the last
            command than the servos move in a period (``model.servo_max_speed``).
        """
        return self._rate_limit(self._gait_tick()).copy()

    def _gait_tick(self):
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
            'rate_limit_count': self.rate_limit_count,
            'rate_limited_ticks': self.rate_limited_ticks,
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
