"""Gait manager core: photograph, estimate, set the step, walk, repeat; stop safely otherwise.

A pure state machine (no rclpy). The node feeds it observations with their time (robot time,
seconds; simulated time under ``use_sim_time``) and calls :meth:`GaitManager.update`; the
manager answers with :class:`Action` items for the node to publish. Keeping time explicit makes
every branch testable without a ROS graph and independent of how fast the simulation runs.

The cycle (paper section 4.4, with the guards the paper lacked)::

    WAIT_READY -> PHOTOGRAPH -> ESTIMATE -> PLAN -> COMMIT -> WALK -> PHOTOGRAPH -> ... -> DONE
                        \\__________________\\________\\____________\\__> STOPPED (with a reason)

- PHOTOGRAPH: command the photograph posture and wait until the CPG reports it.
- ESTIMATE: collect estimates from frames stamped at least ``settle_time_s`` after the posture
  was reached; take the median once ``min_estimates`` agree within ``max_estimate_spread_m``.
  Low confidence, disagreement or silence until ``estimate_timeout_s`` stops the robot.
- A period outside the feasible range stops the robot before the holes. A sudden change of
  the period (beyond ``change_threshold_m`` from the last accepted one) is re-estimated from a
  fresh batch before it is believed.
- PLAN: with the estimate accepted, ``hold`` sends the body back from the photograph posture
  to the pause while the planner (:mod:`.footfall_planner`) chooses the step length, the
  per-leg stroke offsets and the turn; COMMIT sends them, then ``walk``.
- A plan whose ``photograph_next`` is False ends in a pause that cannot take the photograph
  posture: the next step is planned blind (``planner(..., blind=True)``, from the last accepted
  period and the planner's carried hole map) and walked without a photograph.
- Open loop (the paper's baseline): a fixed step, no photographs (RETURN is its start).
- At any time: a camera or robot that goes silent for longer than its timeout, or a robot link
  that goes down, stops the robot and says why.
"""

import dataclasses
import enum
import math
import statistics

from hexfft_interfaces import GaitCommand, GaitState


class Phase(enum.StrEnum):
    """States of the gait manager."""

    WAIT_READY = 'wait_ready'
    PHOTOGRAPH = 'photograph'
    ESTIMATE = 'estimate'
    RETURN = 'return'
    PLAN = 'plan'
    COMMIT = 'commit'
    WALK = 'walk'
    DONE = 'done'
    STOPPED = 'stopped'


@dataclasses.dataclass(frozen=True)
class Action:
    """Something the node must publish.

    Attributes
    ----------
    kind : str
        ``'gait_command'`` (value: str), ``'step_length'`` (value: float, m),
        ``'stroke_offsets'`` (value: list of 6 float, m), ``'turn'`` (value: float, rad of
        yaw per step) or ``'state'`` (value: str, the manager's state line).
    value : object
    """

    kind: str
    value: object


@dataclasses.dataclass(frozen=True)
class Estimate:
    """One perception estimate, from the frame stamped ``stamp_s`` (robot time, s)."""

    period_m: float
    spacing_m: float
    confidence: float
    stamp_s: float


@dataclasses.dataclass(frozen=True)
class ManagerConfig:
    """Parameters of :class:`GaitManager` (robot-time seconds, metres).

    Attributes
    ----------
    steps_per_photograph : int
        Gait cycles walked between photographs (the paper: 1).
    total_steps : int
        Steps to walk before DONE; 0 walks until stopped.
    settle_time_s : float
        Frames stamped less than this after the posture was reached are ignored.
    estimate_timeout_s : float
        Longest wait for enough good estimates.
    min_estimates : int
        Estimates whose median is taken.
    min_confidence : float
        Estimates below this confidence are ignored (and counted).
    max_estimate_spread_m : float
        The collected estimates must agree within this range (max - min).
    change_threshold_m : float
        A period further than this from the last accepted one is a sudden change and is
        confirmed by a second batch.
    feasible_period_m : tuple of float
        (min, max) periods the robot can walk; outside, it stops before the holes.
    camera_timeout_s, robot_timeout_s : float
        Silence after which the camera or the robot is considered lost.
    transition_timeout_s : float
        Longest wait for the CPG to reach a commanded posture or finish a walk, per step.
    open_loop_step_m : float or None
        When set, the paper's open-loop baseline: this fixed step, no photographs, no estimates.
    command_settle_s : float
        Delay between sending the step length and offsets and sending ``walk``.
    """

    steps_per_photograph: int = 1
    total_steps: int = 0
    settle_time_s: float = 0.1
    estimate_timeout_s: float = 1.5
    min_estimates: int = 3
    min_confidence: float = 0.5
    max_estimate_spread_m: float = 0.003
    change_threshold_m: float = 0.004
    feasible_period_m: tuple = (0.09, 0.13)
    camera_timeout_s: float = 0.5
    robot_timeout_s: float = 0.5
    transition_timeout_s: float = 5.0
    open_loop_step_m: float | None = None
    command_settle_s: float = 0.05

    def __post_init__(self):
        positive = ('settle_time_s', 'estimate_timeout_s', 'max_estimate_spread_m',
                    'change_threshold_m', 'camera_timeout_s', 'robot_timeout_s',
                    'transition_timeout_s', 'command_settle_s')
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a positive number, got {value!r}')
        if int(self.steps_per_photograph) != self.steps_per_photograph or \
                self.steps_per_photograph < 1:
            raise ValueError('steps_per_photograph must be a positive integer, got '
                             f'{self.steps_per_photograph!r}')
        if int(self.total_steps) != self.total_steps or self.total_steps < 0:
            raise ValueError(f'total_steps must be an integer >= 0, got {self.total_steps!r}')
        if int(self.min_estimates) != self.min_estimates or self.min_estimates < 1:
            raise ValueError(f'min_estimates must be an integer >= 1, got {self.min_estimates!r}')
        if not (0.0 <= self.min_confidence <= 1.0):
            raise ValueError(f'min_confidence must be in [0, 1], got {self.min_confidence!r}')
        if self.open_loop_step_m is not None and not (
                math.isfinite(self.open_loop_step_m) and self.open_loop_step_m > 0):
            raise ValueError(f'open_loop_step_m must be positive, got {self.open_loop_step_m!r}')
        low, high = self.feasible_period_m
        if not (math.isfinite(low) and math.isfinite(high) and 0 < low < high):
            raise ValueError(f'feasible_period_m must be (min, max) with 0 < min < max, got '
                             f'{self.feasible_period_m!r}')


class GaitManager:
    """The photograph-estimate-walk state machine.

    Parameters
    ----------
    config : ManagerConfig
    planner : callable
        ``planner(period_m, spacing_m, holes)`` returning the step length (m) or a plan with
        ``step_length_m`` and ``offsets_m`` (:class:`~.footfall_planner.Plan`); ``holes`` is
        the latest ``HolesObservation`` (or None). Raise ValueError to refuse (the robot
        stops).
    on_standing : callable, optional
        Called when the robot stands still before a photograph (the node records the feet).
    """

    def __init__(self, config, planner, on_standing=None):
        self.config = config
        self._planner = planner
        self.on_standing = on_standing
        self.phase = Phase.WAIT_READY
        self.reason = 'waiting for the CPG to stand'
        self.gait_state = None
        self.step_count = None
        self.steps_done = 0
        self.accepted_periods = []
        self.accepted_spacings = []
        self.blind_steps = 0
        self.blind_pauses = []
        self.step_lengths = []
        self.plans = []
        self.photograph_pauses = []
        self.pause_breakdowns = []
        self.rejected_low_confidence = 0
        self._phase_since = None
        self._estimates = []
        self._pending_change = None
        self._last_camera = None
        self._last_robot = None
        self._link_up = True
        self._link_reported = False
        self._link_seen_up = False
        self._link_lost = False
        self._walk_target = None
        self._walk_count = 0
        self._seen_walking = False
        self._pause_started = None
        self._pause_marks = {}
        self._blind_started = None
        self._posture_reached = None
        self._holes = None
        self._accepted = None
        self._actions = []
        self._started = None

    # ------------------------------------------------------------------ observations
    def on_gait_state(self, state, now):
        """The CPG node's ``gait_state``."""
        self.gait_state = str(state)
        if self.phase is Phase.WALK and self.gait_state == GaitState.WALKING.value and \
                not self._seen_walking:
            self._seen_walking = True
            if self._pause_started is not None:
                # The pause: from standing still after a walk to walking again.
                self.photograph_pauses.append(now - self._pause_started)
                self._close_breakdown(now)
                self._pause_started = None

    def on_step_count(self, count, now):
        """The CPG node's completed-step counter."""
        self.step_count = int(count)

    def on_camera_frame(self, now):
        """A camera frame arrived (any content)."""
        self._last_camera = now

    def on_robot_alive(self, now):
        """Joint feedback from the robot arrived."""
        self._last_robot = now

    def on_link_state(self, up, now):
        """Link to the robot up or down (HEXA bridge).

        Latched: once the link was up, any report of it down stops the robot for good, even if
        it is up again by the next update (the bridge resumes only on a command, and a walk
        after a reconnect must be a person's decision). Before the first ``up`` the manager
        waits rather than walks.
        """
        self._link_reported = True
        if up:
            self._link_seen_up = True
        elif self._link_seen_up:
            self._link_lost = True
        self._link_up = bool(up)

    def on_estimate(self, estimate):
        """A perception estimate (see :class:`Estimate`)."""
        if self.phase is not Phase.ESTIMATE:
            return
        if self._posture_reached is None or \
                estimate.stamp_s < self._posture_reached + self.config.settle_time_s:
            return
        values = (estimate.period_m, estimate.spacing_m, estimate.confidence)
        if not all(math.isfinite(v) for v in values) or estimate.period_m <= 0:
            return
        if estimate.confidence < self.config.min_confidence:
            self.rejected_low_confidence += 1
            return
        self._estimates.append(estimate)

    def on_holes(self, holes):
        """The latest ``holes`` observation (kept for the planner)."""
        self._holes = holes

    # ------------------------------------------------------------------ driving
    def start(self, now):
        """Begin (call once, with the current robot time)."""
        self._started = now
        self._enter(Phase.WAIT_READY, now, 'waiting for the CPG to stand')
        return self._flush()

    def update(self, now):
        """Advance the state machine to robot time ``now``; returns the actions to publish."""
        if self._started is None:
            self.start(now)
        if self.phase in (Phase.DONE, Phase.STOPPED):
            return self._flush()
        if self._check_safety(now):
            return self._flush()
        handler = {
            Phase.WAIT_READY: self._do_wait_ready,
            Phase.PHOTOGRAPH: self._do_photograph,
            Phase.ESTIMATE: self._do_estimate,
            Phase.RETURN: self._do_return,
            Phase.PLAN: self._do_plan,
            Phase.COMMIT: self._do_commit,
            Phase.WALK: self._do_walk,
        }[self.phase]
        handler(now)
        return self._flush()

    def stop(self, now, reason):
        """Stop the robot now and stay stopped; returns the actions to publish."""
        self._stop(now, reason)
        return self._flush()

    # ------------------------------------------------------------------ internals
    def _stop(self, now, reason):
        if self.phase is not Phase.STOPPED:
            self._emit('gait_command', GaitCommand.STOP.value)
            self._enter(Phase.STOPPED, now, reason)

    def _flush(self):
        actions, self._actions = self._actions, []
        return actions

    def _emit(self, kind, value):
        self._actions.append(Action(kind, value))

    def _enter(self, phase, now, reason):
        self.phase = phase
        self.reason = reason
        self._phase_since = now
        self._emit('state', f'{phase.value}: {reason}')

    def _timed_out(self, now, limit):
        return now - self._phase_since > limit

    def _check_safety(self, now):
        cfg = self.config
        if self._link_lost:
            self._stop(now, 'the link to the robot went down')
            return True
        since_start = now - self._started
        camera_ref = self._last_camera if self._last_camera is not None else self._started
        if since_start > cfg.camera_timeout_s and now - camera_ref > cfg.camera_timeout_s:
            self._stop(now, f'the camera has been silent for {now - camera_ref:.2f} s '
                           f'(limit {cfg.camera_timeout_s:.2f} s)')
            return True
        robot_ref = self._last_robot if self._last_robot is not None else self._started
        if since_start > cfg.robot_timeout_s and now - robot_ref > cfg.robot_timeout_s:
            self._stop(now, f'the robot has been silent for {now - robot_ref:.2f} s '
                           f'(limit {cfg.robot_timeout_s:.2f} s)')
            return True
        return False

    def _do_wait_ready(self, now):
        if self._link_reported and not self._link_seen_up:
            if self._timed_out(now, self.config.transition_timeout_s):
                self._stop(now, 'the link to the robot never came up')
            return
        if self.gait_state == GaitState.STANDING.value and self.config.open_loop_step_m:
            self.step_lengths.append(self.config.open_loop_step_m)
            self._emit('step_length', self.config.open_loop_step_m)
            self._enter(Phase.RETURN, now, f'open loop, fixed step '
                                           f'{self.config.open_loop_step_m:.4f} m')
        elif self.gait_state == GaitState.STANDING.value:
            self._begin_photograph(now)
        elif self._timed_out(now, self.config.transition_timeout_s):
            self._stop(now, 'the CPG did not report standing in time')

    def _mark(self, name, now):
        if self._pause_started is not None:
            self._pause_marks.setdefault(name, now)

    def _close_breakdown(self, now):
        """Split the pause just ended into its parts (robot time, s)."""
        marks = [('posture_s', 'posture'), ('estimate_s', 'accepted'), ('commit_s', 'walk')]
        parts, last = {}, self._pause_started
        for key, mark in marks:
            at = self._pause_marks.get(mark, last)
            parts[key] = at - last
            last = at
        parts['leave_s'] = now - last
        self.pause_breakdowns.append(parts)
        self._pause_marks = {}

    def _begin_photograph(self, now):
        self._pause_started = now
        self._pause_marks = {}
        if self.on_standing is not None:
            self.on_standing()
        self._posture_reached = None
        self._emit('gait_command', GaitCommand.PHOTOGRAPH.value)
        self._enter(Phase.PHOTOGRAPH, now, 'taking the photograph posture')

    def _do_photograph(self, now):
        if self.gait_state == GaitState.PHOTOGRAPH.value:
            self._posture_reached = now
            self._mark('posture', now)
            self._estimates = []
            self._enter(Phase.ESTIMATE, now, 'collecting estimates')
        elif self._timed_out(now, self.config.transition_timeout_s):
            self._stop(now, 'the CPG did not reach the photograph posture in time')

    def _do_estimate(self, now):
        cfg = self.config
        if len(self._estimates) >= cfg.min_estimates:
            batch = self._estimates[-cfg.min_estimates:]
            periods = [e.period_m for e in batch]
            if max(periods) - min(periods) <= cfg.max_estimate_spread_m:
                self._accept(statistics.median(periods),
                             statistics.median(e.spacing_m for e in batch), now)
                return
            # Disagreeing estimates: drop the oldest and keep collecting.
            self._estimates = self._estimates[1:]
        if self._timed_out(now, cfg.estimate_timeout_s):
            if self.rejected_low_confidence and not self._estimates:
                why = f'only low-confidence estimates (< {cfg.min_confidence:.2f})'
            elif self._estimates:
                why = 'estimates disagree by more than ' \
                      f'{cfg.max_estimate_spread_m * 1e3:.1f} mm'
            else:
                why = 'no hole estimate arrived'
            self._stop(now, f'{why} within {cfg.estimate_timeout_s:.2f} s; not walking blind')

    def _accept(self, period, spacing, now):
        cfg = self.config
        low, high = cfg.feasible_period_m
        if not (low <= period <= high):
            self._stop(now, f'hole period {period * 100:.1f} cm is outside the feasible range '
                           f'{low * 100:.1f}-{high * 100:.1f} cm; stopping before the holes')
            return
        if self.accepted_periods and self._pending_change is None and \
                abs(period - self.accepted_periods[-1]) > cfg.change_threshold_m:
            # A sudden change: believe it only when a fresh batch confirms it.
            self._pending_change = period
            self._estimates = []
            self._posture_reached = now
            self._enter(Phase.ESTIMATE, now, f'period changed {self.accepted_periods[-1]:.4f}'
                                             f' -> {period:.4f} m; re-estimating')
            return
        self._pending_change = None
        self._mark('accepted', now)
        # Leave the photograph posture now and plan while the body returns (the plan needs
        # only the estimate and where the feet stand, which the posture does not change).
        self._emit('gait_command', GaitCommand.HOLD.value)
        self._accepted = (period, spacing)
        self._enter(Phase.PLAN, now, f'period {period:.4f} m; planning the step')

    def _do_plan(self, now):
        period, spacing = self._accepted
        try:
            plan = self._planner(period, spacing, self._holes)
        except ValueError as exc:
            self._stop(now, f'no safe step: {exc}')
            return
        self.accepted_periods.append(period)
        self.accepted_spacings.append(spacing)
        self._commit(plan, now, f'period {period:.4f} m')

    def _commit(self, plan, now, why):
        step = float(getattr(plan, 'step_length_m', plan))
        self.step_lengths.append(step)
        self.plans.append(plan)
        self._emit('step_length', step)
        offsets = getattr(plan, 'offsets_m', None)
        if offsets is not None:
            self._emit('stroke_offsets', [float(o) for o in offsets])
        turn = getattr(plan, 'turn_rad', None)
        if turn is not None:
            self._emit('turn', float(turn))
        # The CPG leaves the photograph posture by itself on ``walk``. Topics are not ordered
        # against each other, so the walk follows the step and offsets after a short delay.
        self._enter(Phase.COMMIT, now, f'{why}, step {step:.4f} m')

    def _plan_blind(self, now):
        """Plan the next step without a photograph (the pause cannot take the posture)."""
        self._blind_started = now
        if self.on_standing is not None:
            self.on_standing()
        try:
            plan = self._planner(self.accepted_periods[-1], self.accepted_spacings[-1], None,
                                 blind=True)
        except ValueError as exc:
            self._stop(now, f'no safe step: {exc}')
            return
        self.blind_steps += 1
        self._commit(plan, now, 'blind (this pause cannot photograph)')

    def _do_commit(self, now):
        if self._timed_out(now, self.config.command_settle_s):
            self._start_walk(now)

    def _start_walk(self, now, why=''):
        remaining = (self.config.total_steps - self.steps_done
                     if self.config.total_steps else self.config.steps_per_photograph)
        count = min(self.config.steps_per_photograph, remaining)
        self._walk_count = count
        self._seen_walking = False
        self._mark('walk', now)
        if self._blind_started is not None:
            self.blind_pauses.append(now - self._blind_started)
            self._blind_started = None
        self._emit('gait_command', f'{GaitCommand.WALK.value} {count}')
        self._enter(Phase.WALK, now, f'{why}walking {count} step(s)')

    def _do_return(self, now):
        if self.gait_state == GaitState.STANDING.value:
            self._start_walk(now)
        elif self._timed_out(now, self.config.transition_timeout_s):
            self._stop(now, 'the CPG did not stand in time')

    def _do_walk(self, now):
        # Done when the CPG has been seen walking and stands again: the step counter may be
        # published a moment before or after the state, so it is not the criterion.
        if self._seen_walking and self.gait_state == GaitState.STANDING.value:
            self.steps_done += self._walk_count
            if self.config.total_steps and self.steps_done >= self.config.total_steps:
                self._enter(Phase.DONE, now, f'walked {self.steps_done} steps')
                return
            if self.config.open_loop_step_m:
                self._start_walk(now, 'open loop: ')
                return
            if self.plans and getattr(self.plans[-1], 'photograph_next', True) is False:
                self._plan_blind(now)
                return
            self._begin_photograph(now)
        elif self._timed_out(now, self.config.transition_timeout_s * self._walk_count):
            self._stop(now, 'the walk did not finish in time')
