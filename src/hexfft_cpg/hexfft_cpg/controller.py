"""Gait controller: CPG state, commands and 18 joint angles per tick (pure, no rclpy).

One :meth:`GaitController.tick` advances the nominal period ``1 / rate_hz`` and returns the
(6, 3) joint command. Behaviour:

- ``standing``: the ready posture (every foot mid-stroke on its stance line).
- ``walk [N]``: a minimum-jerk blend (``start_time``) from the ready posture to the locked CPG
  state at the *reference boundary* (lf at mid-stance, so tripod A mid-stance and tripod B
  mid-swing), then the CPG runs. Every time lf passes mid-stance again one step (gait cycle) is
  complete. After N steps, on ``stand``, or before a photograph, the CPG is frozen at that
  boundary and the legs blend back to the ready posture (``start_time``), so the body has advanced
  exactly N step lengths.
- ``stop``: freeze at once and hold the joints (``stopped``); ``walk`` resumes, ``stand`` walks
  on to the next boundary and settles.
- ``photograph``: from the ready posture, a feet-fixed minimum-jerk pitch into the photograph
  posture and hold; ``walk`` or ``stand`` comes back to the identical ready posture first.
- A new step length changes ``a`` at once while standing; while walking it is applied at the next
  boundary with the state rescaled onto the new cycle and the axial output blended from the old
  scale to the new one over ``step_change_time`` (no joint jumps).
- Every output is clamped to the joint limits; clamps are counted.
"""

import dataclasses
import math

import numpy as np

from hexfft_interfaces import GaitState

from .cpg import CpgNetwork, CpgParameters, coupling_matrix, nominal_phase_offsets
from .gait import GaitKinematics
from .posture import PhotographPosture, min_jerk, photograph_body_pose

# The state names are the contract's gait_state vocabulary (hexfft_interfaces.GaitState).
STANDING = GaitState.STANDING.value
WALKING = GaitState.WALKING.value
TO_PHOTOGRAPH = GaitState.TO_PHOTOGRAPH.value
PHOTOGRAPH = GaitState.PHOTOGRAPH.value
FROM_PHOTOGRAPH = GaitState.FROM_PHOTOGRAPH.value
STOPPED = GaitState.STOPPED.value

REFERENCE_PHASE = 1.5 * math.pi  # lf at mid-stance
LOCK_CYCLES = 5  # cycles simulated from the nominal phases to find the locked start state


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
    lift_gain : float
        Femur lift per radian of ``y - c_y`` in swing.
    step_length : float
        Initial step length (m).
    min_step_length : float
        Floor of the feasible range (m). Below about 0.045 m (end-leg ``a`` < 0.065 rad) Eq. 12
        with gamma = 1 and lambda = 0.3 stops oscillating (its radial stiffness grows as
        ``1 / a**2`` while the coupling does not shrink), so the default keeps a margin.
    min_leg_clearance : float
        Smallest allowed distance between neighbouring legs (m).
    start_time : float
        Blend between the ready posture and the gait at start and stop (s).
    step_change_time : float
        Blend of a new step length while walking (s).
    photograph_pitch : float
        Nose-down body pitch of the photograph posture (rad).
    photograph_dz, photograph_dx : float
        Body height change and forward shift in the photograph posture (m).
    photograph_time : float
        Duration of each photograph transition (s).
    """

    rate_hz: float = 100.0
    gait: str = 'tripod'
    omega: float = 2.0 * math.pi
    b: float = 1.0 / math.sqrt(2.0)
    d: float = 2.0
    gamma: float = 1.0
    coupling_strength: float = 0.3
    equalise_periods: bool = True
    lift_gain: float = 1.0
    step_length: float = 0.10
    min_step_length: float = 0.06
    min_leg_clearance: float = 0.02
    start_time: float = 0.3
    step_change_time: float = 0.25
    photograph_pitch: float = math.radians(25.0)
    photograph_dz: float = 0.0
    photograph_dx: float = -0.015
    photograph_time: float = 1.0

    def __post_init__(self):
        positive = ('rate_hz', 'omega', 'b', 'lift_gain', 'step_length', 'min_step_length',
                    'min_leg_clearance', 'start_time', 'step_change_time', 'photograph_time')
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a positive number, got {value!r}')
        for name in ('photograph_pitch', 'photograph_dz', 'photograph_dx', 'gamma',
                     'coupling_strength', 'd'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f'{name} must be a finite number, got {value!r}')
        coupling_matrix(self.gait)  # raises on an unknown gait


@dataclasses.dataclass(frozen=True)
class AmplitudeSolution:
    """Result of :meth:`GaitController.solve_amplitude` for one step length.

    Attributes
    ----------
    step_length : float
        Step length (m) it was solved for.
    a : numpy.ndarray, shape (6,)
        Limit-cycle half-width per leg (rad).
    network : CpgNetwork
        Network with that ``a``.
    start_state : numpy.ndarray, shape (6, 2)
        Locked state at the reference boundary.
    advance : numpy.ndarray, shape (6,)
        Body advance per cycle measured per leg (m).
    """

    step_length: float
    a: np.ndarray
    network: object
    start_state: np.ndarray
    advance: np.ndarray


class GaitController:
    """Tick-by-tick gait generator for HEXA.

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
                                      b=np.full(6, cfg.b), equalise_periods=cfg.equalise_periods)
        self.kinematics = GaitKinematics(model, c_x=base.c_x, c_y=base.c_y,
                                         lift_gain=cfg.lift_gain)
        self.phase_offsets = nominal_phase_offsets(cfg.gait)
        self.step_range = self.kinematics.feasible_step_range(
            base.b, self.phase_offsets, cfg.min_step_length, cfg.min_leg_clearance)
        self._base_params = base
        self.ready_q = self.kinematics.ready_posture()
        self.photograph = PhotographPosture(
            model, self.ready_q,
            photograph_body_pose(model, cfg.photograph_pitch, cfg.photograph_dz,
                                 cfg.photograph_dx))
        self.step_length = self.step_range.clamp(cfg.step_length)
        if self.step_length != cfg.step_length:
            raise ValueError(f'step_length {cfg.step_length} m is outside the feasible range '
                             f'{self.step_range.describe()}')
        self._set_amplitude(self.step_length)
        self.state_name = STANDING
        self.q = self.ready_q.copy()
        self.step_count = 0
        self.clamp_count = 0
        self.ticks = 0
        self._pending_step_length = None
        self._pending_solution = None
        self._steps_left = None
        self._after_settle = None       # STANDING or TO_PHOTOGRAPH or WALKING
        self._blend = None              # (q_from, q_to, elapsed, duration, on_done)
        self._scale_blend = None        # (ratio, elapsed)
        self._cpg_state = None
        self._settle_requested = False

    # ------------------------------------------------------------------ set-up helpers
    def _set_amplitude(self, step_length, solution=None):
        """Set ``a`` for a step length and the locked start state (see :meth:`solve_amplitude`)."""
        if solution is None or solution.step_length != step_length:
            solution = self.solve_amplitude(step_length)
        self.network = solution.network
        self.a = solution.a
        self._start_state, self.measured_advance = solution.start_state, solution.advance

    def solve_amplitude(self, step_length):
        """``a`` per leg for a step length, and the locked start state (does not modify self).

        ``a`` starts from the kinematic solution (:meth:`GaitKinematics.amplitude_for`); the
        coupled network's phase does not advance uniformly (Eq. 12's coupling reshapes the
        cycle), which changes the duty factor a little, so the body advance per cycle is
        measured on the simulated locked gait and ``a`` rescaled (twice at most). This
        simulates a few cycles (0.1-0.6 s of compute): a node calls it outside its timer and
        passes the result to :meth:`set_step_length`.

        Parameters
        ----------
        step_length : float
            Feasible step length (m).

        Returns
        -------
        AmplitudeSolution
        """
        a = self.kinematics.amplitude_for(step_length)
        for _ in range(3):
            network = CpgNetwork(self._base_params.replace(a=a))
            start, advance = self._locked_start_state(network)
            ratio = step_length / float(np.mean(advance))
            if abs(ratio - 1.0) < 2e-3:
                break
            a = a * ratio
        return AmplitudeSolution(float(step_length), a, network, start, advance)

    def _locked_start_state(self, net):
        """Locked CPG state at the reference boundary, and each leg's body advance per cycle (m).

        Simulates :data:`LOCK_CYCLES` cycles from the nominal phases.
        """
        state = net.state_at_phase(REFERENCE_PHASE - 0.5 + self.phase_offsets)
        previous = net.phase(state)[0]
        cycles, steps = 0, 0
        substeps = net.substeps_for(self.dt, state)
        c_y = net.params.c_y
        max_steps = 3 * LOCK_CYCLES * int(math.ceil(2 * math.pi / self.config.omega / self.dt))
        last_cycle = []
        while cycles < LOCK_CYCLES and steps < max_steps:
            new = net.step(state, self.dt, substeps)
            phase = net.phase(new)[0]
            steps += 1
            if cycles == LOCK_CYCLES - 1:
                last_cycle.append(new)
            if _crossed(previous, phase, REFERENCE_PHASE):
                cycles += 1
                if cycles == LOCK_CYCLES:
                    frac = _crossing_fraction(previous, phase, REFERENCE_PHASE)
                    samples = net.state_at_phase(net.phase(np.array(last_cycle)))
                    foot_x = self.kinematics.stance_feet(samples[..., 0])[..., 0]
                    stance = samples[..., 1] <= c_y
                    stroke = np.array([np.ptp(foot_x[stance[:, i], i]) for i in range(6)])
                    # Body advance per cycle = stroke / duty factor (1/2 on the nominal cycle).
                    duty = stance.mean(axis=0)
                    return state + frac * (new - state), stroke / duty
            state, previous = new, phase
        raise ValueError('the CPG did not settle into a periodic gait; check omega, gamma, '
                         'coupling_strength and the step length')

    # ------------------------------------------------------------------ outputs
    def _joints_from_state(self, state, scale=1.0):
        # Outputs follow each oscillator's phase on its nominal cycle H_c = 1: Eq. 12's coupling
        # makes the coupled cycle taller and, for small a, skews its duty factor per tripod, which
        # would make stance strokes and step lengths drift from the kinematic mapping.
        nominal = self.network.state_at_phase(self.network.phase(state))
        c_x = self.kinematics.c_x
        x_eff = c_x + (nominal[:, 0] - c_x) * scale
        targets = self.kinematics.joint_angles(x_eff, nominal[:, 1])
        q = targets.q
        if not np.all(np.isfinite(q)):
            # Should not happen inside the feasible range; keep the last command (safe hold).
            q = np.where(np.isfinite(q), q, self.q)
        return q

    def _finish(self, q):
        clamped, was = self.model.clamp(q)
        self.clamp_count += int(was.sum())
        self.q = clamped
        return clamped.copy()

    # ------------------------------------------------------------------ commands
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

    def set_step_length(self, step_length, solution=None):
        """Request a step length.

        Parameters
        ----------
        step_length : float
            Body advance per gait cycle (m).
        solution : AmplitudeSolution, optional
            Precomputed :meth:`solve_amplitude` of the clamped value (keeps the expensive solve
            out of :meth:`tick`); solved here when missing or for another value.

        Returns
        -------
        applied : float
            The step length that will be used (clamped into :attr:`step_range`).
        warning : str or None
            Why the request was clamped, naming the feasible range.

        Raises
        ------
        ValueError
            For NaN, infinite, zero or negative requests (the last valid value is kept).
        """
        applied, warning = self.check_step_length(step_length)
        if solution is None or solution.step_length != applied:
            solution = self.solve_amplitude(applied)
        if self.state_name == WALKING and self._cpg_state is not None:
            self._pending_step_length = applied
            self._pending_solution = solution
        else:
            self._pending_step_length = None
            self._pending_solution = None
            self._apply_step_length(applied, solution)
        return applied, warning

    def _apply_step_length(self, step_length, solution=None):
        old_a = self.a
        self.step_length = step_length
        self._set_amplitude(step_length, solution)
        return old_a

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
            For an unknown command or a non-positive count.
        """
        command = str(command)
        if count is not None and (command != 'walk' or int(count) <= 0):
            raise ValueError(f'a count is only valid as "walk N" with N > 0, got {command} '
                             f'{count}')
        if command == 'walk':
            self._steps_left = None if count is None else int(count)
            self._settle_requested = False
            if self.state_name == STANDING:
                self._begin_walk()
            elif self.state_name == STOPPED:
                self.state_name = WALKING
            elif self.state_name in (PHOTOGRAPH, TO_PHOTOGRAPH):
                self._leave_photograph(then=WALKING)
            elif self.state_name == FROM_PHOTOGRAPH:
                self._after_settle = WALKING
            elif self.state_name == WALKING:
                self._after_settle = None
        elif command == 'stop':
            self._blend = None
            self._settle_requested = False
            self._after_settle = None
            self.state_name = STOPPED
        elif command == 'stand':
            self._request_settle(STANDING)
        elif command == 'photograph':
            self._request_settle(TO_PHOTOGRAPH)
        else:
            raise ValueError(f'unknown gait command {command!r}; expected walk [N], stop, '
                             f'photograph or stand')

    def _request_settle(self, then):
        if self.state_name == STANDING:
            if then == TO_PHOTOGRAPH:
                self._enter_photograph()
        elif self.state_name in (WALKING, STOPPED):
            if self._cpg_state is None:  # still blending in: reverse to the ready posture
                self._blend_to(self.ready_q, self.config.start_time, self._settled)
                self._after_settle = then
                self.state_name = WALKING
                return
            self._settle_requested = True
            self._after_settle = then
            self.state_name = WALKING
        elif self.state_name in (PHOTOGRAPH, TO_PHOTOGRAPH):
            if then == STANDING:
                self._leave_photograph(then=STANDING)
        elif self.state_name == FROM_PHOTOGRAPH:
            self._after_settle = then

    # ------------------------------------------------------------------ transitions
    def _blend_to(self, q_to, duration, on_done):
        self._blend = [self.q.copy(), np.array(q_to), 0.0, float(duration), on_done]

    def _begin_walk(self):
        self.state_name = WALKING
        self._cpg_state = None
        target = self._joints_from_state(self._start_state)
        self._blend_to(target, self.config.start_time, self._start_cpg)

    def _start_cpg(self):
        self._cpg_state = self._start_state.copy()
        self._previous_phase = self.network.phase(self._cpg_state)[0]

    def _settled(self):
        self._cpg_state = None
        self.q = self.ready_q.copy()
        then, self._after_settle = self._after_settle, None
        self._steps_left = None
        self.state_name = STANDING
        if self._pending_step_length is not None:
            self._apply_step_length(self._pending_step_length, self._pending_solution)
            self._pending_step_length = None
            self._pending_solution = None
        if then == TO_PHOTOGRAPH:
            self._enter_photograph()

    def _enter_photograph(self):
        self.state_name = TO_PHOTOGRAPH
        self._photo_elapsed = 0.0
        self._photo_direction = 1.0
        self._photo_then = None

    def _leave_photograph(self, then):
        if self.state_name == PHOTOGRAPH:
            self._photo_elapsed = 0.0
        else:  # reverse mid-way: continue from the same fraction
            self._photo_elapsed = self.config.photograph_time - self._photo_elapsed
        self.state_name = FROM_PHOTOGRAPH
        self._photo_direction = -1.0
        self._after_settle = then

    # ------------------------------------------------------------------ tick
    def tick(self):
        """Advance one nominal period and return the joint command.

        Returns
        -------
        numpy.ndarray, shape (6, 3)
            Joint angles (rad), within the joint limits.
        """
        self.ticks += 1
        if self._blend is not None:
            return self._tick_blend()
        if self.state_name in (TO_PHOTOGRAPH, FROM_PHOTOGRAPH):
            return self._tick_photograph()
        if self.state_name == WALKING and self._cpg_state is not None:
            return self._tick_walk()
        return self._finish(self.q)

    def _tick_blend(self):
        q_from, q_to, elapsed, duration, on_done = self._blend
        elapsed = min(elapsed + self.dt, duration)
        self._blend[2] = elapsed
        s = float(min_jerk(elapsed / duration))
        q = q_from + s * (q_to - q_from)
        if elapsed >= duration - 1e-12:
            self._blend = None
            out = self._finish(q_to)
            on_done()
            return out if self.state_name != STANDING else self._finish(self.ready_q)
        return self._finish(q)

    def _tick_photograph(self):
        duration = self.config.photograph_time
        self._photo_elapsed = min(self._photo_elapsed + self.dt, duration)
        s = float(min_jerk(self._photo_elapsed / duration))
        fraction = s if self._photo_direction > 0 else 1.0 - s
        q = self.photograph.joints_at(fraction)
        if self._photo_elapsed >= duration:
            if self._photo_direction > 0:
                self.state_name = PHOTOGRAPH
            else:
                then = self._after_settle
                self._after_settle = None
                self.state_name = STANDING
                q = self.ready_q
                if then == WALKING:
                    out = self._finish(q)
                    self._begin_walk()
                    return out
        return self._finish(q)

    def _tick_walk(self):
        state = self.network.step(self._cpg_state, self.dt)
        phase = self.network.phase(state)[0]
        crossed = _crossed(self._previous_phase, phase, REFERENCE_PHASE)
        self._previous_phase = phase
        self._cpg_state = state
        scale = 1.0
        if self._scale_blend is not None:
            ratio, elapsed = self._scale_blend
            elapsed += self.dt
            s = float(min_jerk(elapsed / self.config.step_change_time))
            scale = ratio + (1.0 - ratio) * s
            self._scale_blend = None if s >= 1.0 else (ratio, elapsed)
        q = self._joints_from_state(state, scale)
        if crossed:
            self.step_count += 1
            if self._steps_left is not None:
                self._steps_left -= 1
                if self._steps_left <= 0:
                    self._settle_requested = True
                    self._after_settle = self._after_settle or STANDING
            if self._settle_requested:
                self._settle_requested = False
                out = self._finish(q)
                self._blend_to(self.ready_q, self.config.start_time, self._settled)
                return out
            if self._pending_step_length is not None:
                old_a = self._apply_step_length(self._pending_step_length,
                                                self._pending_solution)
                self._pending_step_length = None
                self._pending_solution = None
                ratio = old_a / self.a
                c_x = self.kinematics.c_x
                state = state.copy()
                state[:, 0] = c_x + (state[:, 0] - c_x) / ratio
                self._cpg_state = state
                self._scale_blend = (ratio * scale, 0.0)
        return self._finish(q)

    # ------------------------------------------------------------------ status
    def status(self):
        """Diagnostics as a JSON-ready dict (step length m, a rad, feasible range m, counts)."""
        return {
            'state': self.state_name,
            'step_length_m': round(self.step_length, 6),
            'pending_step_length_m': self._pending_step_length,
            'a_rad': [round(float(v), 6) for v in self.a],
            'feasible_step_length_m': [round(self.step_range.minimum, 4),
                                       round(self.step_range.maximum, 4)],
            'feasible_upper_bound_reason': self.step_range.upper_reason,
            'step_count': self.step_count,
            'steps_left': self._steps_left,
            'clamp_count': self.clamp_count,
            'gait': self.config.gait,
            'period_s': 2.0 * math.pi / self.config.omega,
        }


def _crossed(previous, current, target):
    """Whether a phase moving forward crossed ``target`` between two samples (mod 2 pi)."""
    step = (current - previous) % (2.0 * math.pi)
    if step > math.pi:  # moved backwards (should not happen); not a crossing
        return False
    to_target = (target - previous) % (2.0 * math.pi)
    return 0.0 < to_target <= step


def _crossing_fraction(previous, current, target):
    step = (current - previous) % (2.0 * math.pi)
    return ((target - previous) % (2.0 * math.pi)) / step if step > 0 else 0.0
