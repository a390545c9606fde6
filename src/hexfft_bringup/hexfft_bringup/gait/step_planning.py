"""The gait manager's configuration and its planning core: the footfall planner wired to a
twin of the CPG controller (pure: no rclpy).

``gait_manager_node`` declares its parameters from :mod:`.gait_manager_parameters` and builds
:func:`manager_config` and :class:`TwinPlanner` from them; :mod:`.offline_loop` builds the same
from the YAML file, without ROS.
"""

import contextlib
import dataclasses
import hashlib
import json
import math
import pathlib

import numpy as np
import yaml

from hexfft_bringup.gait.footfall_planner import FootfallPlanner
from hexfft_bringup.gait.gait_manager_parameters import SCHEMA
from hexfft_bringup.gait.manager_types import ManagerConfig
from hexfft_bringup.gait.offset_choice import offset_limits_by_bisection
from hexfft_bringup.gait.planner_config import PlannerConfig
from hexfft_bringup.gait.touchdown_predictor import ENTRY_GRID_M
from hexfft_cpg.controller import GaitController
from hexfft_cpg.controller_config import controller_config_from_file
from hexfft_cpg.kinematics import load_hexa_model
from hexfft_cpg.touchdown_prediction import PausedState
from hexfft_interfaces.config import ConfigError, config_path, load_yaml

GAIT_MANAGER_PARAMETERS = SCHEMA.defaults()
"""The gait manager's parameters, name -> default (:mod:`.gait_manager_parameters`, as
shipped in ``config/gait_manager.yaml``)."""


def _last_touchdowns(walk):
    """Each leg's last touchdown displacement (6,) in a predicted walk, and the touchdowns
    before a leg's last as rows (leg, displacement) (the entry from the ready posture steps
    each leg twice)."""
    final = np.full(6, np.nan)
    earlier = []
    for touchdown in walk.touchdowns:  # in time order
        if np.isfinite(final[touchdown.leg]):
            earlier.append((touchdown.leg, final[touchdown.leg]))
        final[touchdown.leg] = touchdown.displacement[0]
    if not np.all(np.isfinite(final)):
        final = np.where(np.isfinite(final), final, walk.next_touchdowns)
    return final, np.asarray(earlier, dtype=float).reshape(-1, 2)



def build_twin(p):
    """The CPG twin (GaitController) of the parameters' ``cpg_params_file`` and
    ``hexa_model_file`` (empty: the shipped config), predicting with the servo model of
    ``twin_servo_time_constant_s`` and ``twin_servo_slew_rate_rad_s``."""
    twin = GaitController(load_hexa_model(p['hexa_model_file'] or None),
                          controller_config_from_file(p['cpg_params_file'] or None))
    slew = float(p['twin_servo_slew_rate_rad_s'])
    twin.set_servo_model(float(p['twin_servo_time_constant_s']), slew if slew > 0 else math.inf)
    return twin


SERVO_SETTLE_TIME_CONSTANTS = 3.0
"""Time constants of the twin's servo model added to ``settle_time_s``: a first-order servo
has closed all but 5 % of its lag by then. Without joint read-back (the commands echoed) the
posture check passes at once, and frames taken while a 40 ms servo was still moving read the
holes up to 4 mm off."""


def manager_config(p, twin):
    """:class:`ManagerConfig` from the parameters (a dict like
    :data:`GAIT_MANAGER_PARAMETERS`); feasible periods 0 take the twin's step range, and the
    settle time grows by :data:`SERVO_SETTLE_TIME_CONSTANTS` of the twin's servo model."""
    steps = twin.step_range
    feasible = (float(p['feasible_period_min_m']) or steps.minimum,
                float(p['feasible_period_max_m']) or steps.maximum)
    return ManagerConfig(
        steps_per_photograph=int(p['steps_per_photograph']),
        total_steps=int(p['total_steps']),
        settle_time_s=float(p['settle_time_s']) +
        SERVO_SETTLE_TIME_CONSTANTS * float(twin.servo_time_constant_s),
        posture_tolerance_rad=float(p['posture_tolerance_rad']),
        estimate_timeout_s=float(p['estimate_timeout_s']),
        min_estimates=int(p['min_estimates']),
        known_period_estimates=int(p['known_period_estimates']),
        known_period_tolerance_m=float(p['known_period_tolerance_m']),
        min_confidence=float(p['min_confidence']),
        max_estimate_spread_m=float(p['max_estimate_spread_m']),
        change_threshold_m=float(p['change_threshold_m']),
        feasible_period_m=feasible,
        camera_timeout_s=float(p['camera_timeout_s']),
        robot_timeout_s=float(p['robot_timeout_s']),
        transition_timeout_s=float(p['transition_timeout_s']),
        stroke_timeout_s=float(p['stroke_timeout_s']),
        open_loop_step_m=float(p['open_loop_step_m']) or None,
        # The twin has the CPG node's configuration: whether its walk leaves the posture.
        return_while_planning=not twin.config.walk_from_photograph,
    )


def planner_config(p, twin):
    """:class:`PlannerConfig` from the parameters and the twin's limits."""
    limit = twin.config.max_stroke_offset
    heading = bool(p['heading_hold'])
    return PlannerConfig(
        phase_correction=bool(p['phase_correction']),
        foot_radius_m=float(p['foot_radius_m']),
        min_margin_m=float(p['min_margin_m']),
        max_offset_m=limit,
        max_offset_change_m=float(p['max_offset_change_m']) or limit,
        max_step_correction_m=float(p['max_step_correction_m']),
        max_blind_steps=int(p['max_blind_steps']),
        preferred_margin_m=float(p['preferred_margin_m']),
        # A turn changes a leg's stride by turn * y: its stroke ends move by half that.
        turn_room_m=(0.5 * twin.config.max_turn_per_step *
                     float(np.max(np.abs(twin.kinematics.line_y))) if heading else 0.0),
        carry_uncertainty_m=float(p['carry_uncertainty_m']),
        step_resolution_m=float(p['step_resolution_m']),
        phase_margin_m=float(p['phase_margin_m']),
        drift_m=float(p['drift_m']),
        horizon_steps=int(p['horizon_steps']),
        step_change_cost=float(p['step_change_cost']),
        max_step_trials=int(p['max_step_trials']),
        ample_margin_m=float(p['ample_margin_m']),
        drift_window=int(p['drift_window']),
        error_margin_gain=float(p['error_margin_gain']),
        error_window=int(p['error_window']),
        blind_error_limit_m=float(p['blind_error_limit_m']),
        turn_reserve_rad=float(p['turn_reserve_rad']),
        search_offset_m=float(p['search_offset_m']),
        heading_gain=float(p['heading_gain']),
        turn_when_blind=bool(p['turn_when_blind']),
        turn_carry=float(p['turn_carry']),
        heading_integral_gain=float(p['heading_integral_gain']),
        max_turn_rad=twin.config.max_turn_per_step if heading else 0.0,
    )


class TwinPlanner:
    """The footfall planner with a CPG twin for its predictions, limits and checks: the twin
    answers the planner's :class:`~.touchdown_predictor.TouchdownPredictor` questions.

    Parameters
    ----------
    twin : hexfft_cpg.controller.GaitController
        A controller configured as the CPG node's (never ticked: it predicts).
    config : PlannerConfig
    limits_key, limits_file : optional
        The precomputed offset limits (:meth:`load_limits`).
    ahead_shifts : sequence of float
        Shifts (m) of the predicted photograph's holes for which :meth:`plan_alternates`
        plans alternatives to the plan made ahead (0 entries are ignored).
    """

    def __init__(self, twin, config, limits_key=None, limits_file=None, ahead_shifts=()):
        self._twin = twin
        shifts = np.asarray(ahead_shifts, dtype=float).reshape(-1)
        if not np.all(np.isfinite(shifts)) or np.any(np.abs(shifts) > 0.02):
            raise ValueError(f'plan_ahead_shifts_m must be shifts of the hole map within '
                             f'+-0.02 m, got {list(ahead_shifts)!r}')
        self.ahead_shifts = tuple(float(shift) for shift in shifts if shift != 0.0)
        self._alternates = []      # plans made ahead for shifted maps, for the next plan
        self._alternates_due = []  # (period, spacing, shift) still to plan
        self.planner = FootfallPlanner(config, self)
        self._entry_cache = {}
        self._limits_cache = {}
        self.limits_key = limits_key
        self.limits_loaded = 'no table'
        """What :meth:`load_limits` did with ``limits_file`` (for the node's start-up log)."""
        if limits_file is not None:
            self.load_limits(limits_file)
        self._shares_cache = {}
        self._photograph_cache = {}
        self._pause_state = 'ready'  # where the next walk starts, for the prediction
        self._q = None
        self._feet_x = None
        self._feet_y = None

    def set_joints(self, q):
        """The robot's measured joint angles (6, 3) rad, as they arrive."""
        self._q = q

    @property
    def map_drift_m(self):
        """float: the planner's map drift after the last plan (m), as
        :class:`~.planning_process.PlanningProcess` reports it."""
        return self.planner.map_drift_m

    # ------------------------------------------------------------------ TouchdownPredictor
    def predict(self, step_length, offsets_from, offsets_to):
        """Each leg's last touchdown in the next step, the body advance, and the touchdowns
        before a leg's last (the entry from the ready posture steps each leg twice)."""
        walk = self._twin.predict_walk(step_length, offsets_to, self._pause_state, steps=1)
        final, earlier = _last_touchdowns(walk)
        return final, walk.body_advance, earlier

    @contextlib.contextmanager
    def _walking_straight(self):
        """The twin at zero turn for the block, then back at its turn: the tables it feeds
        (shares, entry forecasts, offset limits) are made for a straight walk."""
        turn = self._twin.turn_per_step
        self._twin.set_turn(0.0)
        try:
            yield
        finally:
            self._twin.set_turn(turn)

    def step_shares(self, period):
        """Per leg, how far the next touchdown moves per metre of step change, from a pause
        after a step of ``period`` (the planner's phase model; constant within 0.01 over the
        step range, so cached per millimetre of period)."""
        key = round(float(period), 3)
        if key not in self._shares_cache:
            delta = 0.005
            with self._walking_straight():
                pause = PausedState(key, (0.0,) * 6)
                lengths = (key, key + delta) if key + delta <= self._twin.step_range.maximum \
                    else (key - delta, key)
                base, moved = (_last_touchdowns(self._twin.predict_walk(
                    length, np.zeros(6), pause, steps=1))[0] for length in lengths)
            self._shares_cache[key] = (moved - base) / delta
        return self._shares_cache[key]

    def entry_forecast(self, step_length):
        """Each leg's last touchdown in the walk from the ready posture at ``step_length``,
        zero offsets and no turn (the first step's search scores on these; kept, as they
        depend on the CPG alone). ValueError for a step the CPG cannot walk."""
        key = round(float(step_length), 6)
        steps = self._twin.step_range
        if not steps.minimum <= key <= steps.maximum:
            # The CPG would walk the nearest step it can: not a forecast of this one.
            raise ValueError(f'step {key} m is outside {steps.minimum}-{steps.maximum} m')
        if key not in self._entry_cache:
            with self._walking_straight():
                walk = self._twin.predict_walk(key, np.zeros(6), 'ready', steps=1)
            self._entry_cache[key] = _last_touchdowns(walk)[0]
        return self._entry_cache[key].copy()

    def warm_up(self):
        """Make the first step's entry forecasts ahead, on every grid step the CPG can walk
        (7 simulated walks, about 1 s; none when the offset-limits table carried them): the
        planning process does it while the robot starts."""
        steps = self._twin.step_range
        for index in range(math.ceil(steps.minimum / ENTRY_GRID_M),
                           math.floor(steps.maximum / ENTRY_GRID_M) + 1):
            with contextlib.suppress(ValueError):
                self.entry_forecast(index * ENTRY_GRID_M)

    def set_turn(self, turn):
        """The CPG twin walks the planned turn, so its predictions and checks match the CPG's;
        a turn the stroke cannot walk is halved until it can."""
        for fraction in (1.0, 0.5, 0.25, 0.0):
            try:
                return self._twin.set_turn(turn * fraction)
            except ValueError as exc:
                error = exc
        raise error

    def check_stroke(self, step_length, offsets):
        """The CPG accepts the stroke (ValueError if not)."""
        self._twin.check_stroke_offsets(offsets, step_length)

    def _check_photograph(self, step_length, offsets):
        """The CPG accepts the stroke, and the pause it ends in can take the photograph posture
        (else the CPG would step to the ready posture first, with touchdowns nobody planned)."""
        self.check_stroke(step_length, offsets)
        # Only whether: the largest feasible pitch, for a message, costs 20 checks.
        self._twin.check_photograph_from_pause(step_length, offsets, explain=False)

    def can_photograph(self, step_length, offsets):
        """bool: the CPG accepts the stroke and its pause can photograph
        (:meth:`_check_photograph`)."""
        # Cached: a search asks for each trial on the model, then again for the one forecast.
        key = (round(float(step_length), 12), tuple(np.round(np.asarray(offsets, float), 12)),
               round(float(self._twin.turn_per_step), 12))
        known = self._photograph_cache.get(key)
        if known is None:
            try:
                self._check_photograph(step_length, offsets)
                known = True
            except ValueError:
                known = False
            if len(self._photograph_cache) >= 1024:
                self._photograph_cache.clear()
            self._photograph_cache[key] = known
        return known

    _LIMITS_GRID_M = 0.005

    def _limit_check(self, table):
        """The check behind an offset-limit table: ``'_check_stroke'`` (every stroke the CPG
        walks) or ``'_check_photograph'`` (and its pause can photograph); the names are the
        table file's."""
        return {'_check_stroke': self.check_stroke,
                '_check_photograph': self._check_photograph}[table]

    def _cached_limits(self, table, step_length):
        """Offset limits at a step length, interpolated between a 5 mm grid of step lengths
        (each found once, by bisection at zero turn: up to ~0.7 s). The step search varies the
        step by up to a period; the limits only guide the search (the plan's own stroke, with
        its turn, is checked exactly)."""
        grid = self._LIMITS_GRID_M
        steps = self._twin.step_range
        position = (float(step_length) - steps.minimum) / grid
        below = math.floor(position)
        weight = position - below
        ends = []
        for index in (below, below + 1):
            key = (table, index)
            if key not in self._limits_cache:
                length = min(max(steps.minimum + index * grid, steps.minimum), steps.maximum)
                with self._walking_straight():
                    self._limits_cache[key] = offset_limits_by_bisection(
                        self._limit_check(table), length, self._twin.config.max_stroke_offset)
            ends.append(self._limits_cache[key])
        return tuple((1 - weight) * a + weight * b
                     for a, b in zip(ends[0], ends[1], strict=True))

    def _limits_indices(self):
        steps = self._twin.step_range
        return range(math.floor((steps.maximum - steps.minimum) / self._LIMITS_GRID_M) + 2)

    def fill_limits(self):
        """Find the offset limits at every grid step length (~15 s) and the first step's entry
        forecasts (:meth:`warm_up`), and return them as a table for :meth:`load_limits`
        (plain Python, YAML-ready)."""
        steps = self._twin.step_range
        for table in ('_check_stroke', '_check_photograph'):
            for index in self._limits_indices():
                self._cached_limits(table, steps.minimum + index * self._LIMITS_GRID_M)
        self.warm_up()
        return {'key': self.limits_key, 'grid_m': self._LIMITS_GRID_M,
                'limits': {name: [[[round(float(v), 6) for v in side] for side in
                                   self._limits_cache[(name, index)]]
                                  for index in self._limits_indices()]
                           for name in ('_check_stroke', '_check_photograph')},
                'entry_grid_m': ENTRY_GRID_M, 'entry_servo_model': self._servo_model(),
                'entry_touchdowns': {float(length): [round(float(v), 9) for v in moved]
                                     for length, moved in sorted(self._entry_cache.items())}}

    def _servo_model(self):
        """The twin's servo model as the table records it: [time constant (s), slew limit
        (rad/s), 0 for none]."""
        tau = float(getattr(self._twin, 'servo_time_constant_s', 0.0) or 0.0)
        slew = float(getattr(self._twin, 'servo_slew_rate_rad_s', math.inf) or math.inf)
        return [round(tau, 6), 0.0 if math.isinf(slew) else round(slew, 6)]

    def load_limits(self, path):
        """Take the offset limits of a table written by :meth:`fill_limits` when it was made
        for this twin (same ``limits_key``); otherwise they are found when first needed.
        Returns (and keeps in :attr:`limits_loaded`) what happened, for a log line."""
        path = pathlib.Path(path)
        if not path.is_file():
            self.limits_loaded = f'no table at {path}'
        else:
            table = load_yaml(path)
            if self.limits_key is None or table.get('key') != self.limits_key or \
                    table.get('grid_m') != self._LIMITS_GRID_M:
                self.limits_loaded = (f'{path} is for another CPG configuration or model '
                                      f'(regenerate: python -m hexfft_bringup.gait.step_planning)')
            else:
                for name, rows in table['limits'].items():
                    for index, (lower, upper) in enumerate(rows):
                        self._limits_cache[(name, index)] = (np.asarray(lower, dtype=float),
                                                             np.asarray(upper, dtype=float))
                # The limits do not depend on the twin's servo model; the entry forecasts do.
                if table.get('entry_grid_m') == ENTRY_GRID_M and \
                        table.get('entry_servo_model') == self._servo_model():
                    for length, moved in (table.get('entry_touchdowns') or {}).items():
                        self._entry_cache[round(float(length), 6)] = np.asarray(moved,
                                                                                dtype=float)
                self.limits_loaded = f'offset limits from {path}'
        return self.limits_loaded

    def offset_limits(self, step_length):
        """Per-leg offsets (lower (6,), upper (6,)) the CPG walks at a step length."""
        return self._cached_limits('_check_stroke', step_length)

    def photograph_limits(self, step_length):
        """As :meth:`offset_limits`, for offsets whose pause can take the photograph
        posture."""
        return self._cached_limits('_check_photograph', step_length)

    def step_range(self):
        """(float, float): the shortest and longest step the CPG walks (m)."""
        return (self._twin.step_range.minimum, self._twin.step_range.maximum)

    # ------------------------------------------------------------------ offset-limit tables

    def record_feet(self):
        """Where the feet stand, before the photograph (FK of the measured joints)."""
        if self._q is not None:
            feet = self._twin.model.forward_kinematics(self._q)
            self._feet_x, self._feet_y = feet[:, 0].copy(), feet[:, 1].copy()

    def plan(self, period, spacing, holes, blind=False, hint=None):
        """The plan of the next step (:meth:`FootfallPlanner.plan` from where the feet stand,
        with its ``hint`` and the alternatives made since it); ValueError when it cannot plan
        one."""
        alternates, self._alternates, self._alternates_due = self._alternates, [], []
        if hint is not None and alternates:
            hint = [hint, *alternates]
        return self._plan(period, spacing, holes, blind, hint)

    def _plan(self, period, spacing, holes, blind, hint):
        if self._feet_x is None:
            self.record_feet()  # joint feedback may have come after the robot stood
        if self._feet_x is None:
            raise ValueError('no joint feedback from the robot: the feet are not known')
        plan = self.planner.plan(period, spacing, holes, self._feet_x, blind=blind,
                                 feet_y=self._feet_y, hint=hint)
        self._pause_state = PausedState(plan.step_length_m, tuple(plan.offsets_m),
                                        float(plan.turn_rad))
        return plan

    def plan_ahead(self, period, spacing):
        """The plan this pause's photograph is expected to give, made without changing
        anything: the ``hint`` for :meth:`plan` once the photograph is in (made while the
        robot takes the posture, so the plan after the photograph is usually only a check).

        It plans from the photograph the carried map predicts
        (:meth:`FootfallPlanner.expected_view`), as the photograph's own plan would; with no
        such prediction, blind. ValueError when it cannot plan. The predictions it made stay
        in the twin's cache, so checking the hint is quick. The next :meth:`plan` with the
        hint checks the alternatives :meth:`plan_alternates` made since, too.
        """
        self._alternates = []
        plan = self._plan_expected(period, spacing, 0.0)
        # Alternatives only for a plan from a photograph that a shift of the map could break
        # (at most spacings a plan keeps 16 mm: the child then stays idle for the graph).
        reach = 2.0 * max((abs(shift) for shift in self.ahead_shifts), default=0.0)
        at_risk = float(plan.margins_m.min()) < self.planner.config.preferred_margin_m + reach
        self._alternates_due = [(period, spacing, shift) for shift in self.ahead_shifts] \
            if not plan.blind and at_risk else []
        return plan

    def plan_alternates(self, more=None):
        """Plan ahead again for the photograph the carried map predicts shifted by each of
        :attr:`ahead_shifts` (m, + forward), after :meth:`plan_ahead`: alternatives
        :meth:`plan` checks when the plan made ahead no longer holds. The carried map is
        nearly unbiased at a photograph but scatters by one step's foot slip (SD 1.3-1.4
        mm at 11 cm), and a plan made ahead with 6-7 mm failed in a third of the pauses there.
        Only after a plan made ahead from a predicted photograph that keeps less than
        ``preferred_margin_m`` plus twice the largest shift.

        Parameters
        ----------
        more : callable, optional
            Asked before each alternative; False stops (the planning process: a request
            is waiting).

        Returns
        -------
        int
            Alternatives still to plan (0 when done).
        """
        while self._alternates_due and (more is None or more()):
            period, spacing, shift = self._alternates_due.pop(0)
            try:
                plan = self._plan_expected(period, spacing, shift)
            except ValueError:
                continue
            if not plan.blind:
                self._alternates.append(plan)
        return len(self._alternates_due)

    def _plan_expected(self, period, spacing, shift):
        planner = self.planner
        state, pause, turn = planner.snapshot(), self._pause_state, self._twin.turn_per_step
        try:
            expected = planner.expected_view(period)
            if expected is not None and shift:
                expected = dataclasses.replace(
                    expected, centres_x=np.asarray(expected.centres_x, dtype=float) + shift)
            return self._plan(period, spacing, expected, expected is None, None)
        finally:
            self.planner.restore(state)
            self._pause_state = pause
            self._twin.set_turn(turn)


LIMITS_TABLE_VERSION = 3
"""Part of the offset-limits key: raise it when the CPG's stroke or photograph checks or its
walk from the ready posture change (``test_the_shipped_offset_limits_are_those_of_the_shipped_cpg``
recomputes some entries). 2: the table carries the first step's entry forecasts too. 3: the
commands are rate-limited to the servo speed."""


def limits_key(p, twin):
    """The key of the twin's offset limits: the CPG configuration, the HEXA model file and
    :data:`LIMITS_TABLE_VERSION` (hex digest, 16 characters)."""
    model_file = pathlib.Path(p['hexa_model_file'] or config_path('hexa.yaml'))
    text = json.dumps({'version': LIMITS_TABLE_VERSION, 'controller': repr(twin.config),
                       'model': hashlib.sha256(model_file.read_bytes()).hexdigest()},
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def limits_file(p):
    """The offset-limits table of the parameters (``offset_limits_file``; empty: the
    configuration directory's ``offset_limits.yaml``, None when there is none)."""
    if p.get('offset_limits_file'):
        return pathlib.Path(p['offset_limits_file'])
    try:
        return config_path('offset_limits.yaml')
    except ConfigError:
        return None


def build_planner(p, twin):
    """The :class:`TwinPlanner` of the parameters, with the precomputed offset limits that
    match its twin (a first plan then skips ~1 s of bisections per 5 mm of step)."""
    return TwinPlanner(twin, planner_config(p, twin), limits_key=limits_key(p, twin),
                       limits_file=limits_file(p), ahead_shifts=p['plan_ahead_shifts_m'])


def describe_plan(plan, map_drift_m):
    """One log line for a plan."""
    margins = ', '.join(f'{m * 1e3:.0f}' if np.isfinite(m) else '-' for m in plan.margins_m)
    heading = '' if plan.heading_rad is None else \
        f' (heading {math.degrees(plan.heading_rad):+.2f} deg)'
    return (f'plan{" (blind)" if plan.blind else ""}: step {plan.step_length_m:.4f} m, offsets '
            f'{np.round(plan.offsets_m * 1e3, 1).tolist()} mm, margins [{margins}] mm, turn '
            f'{math.degrees(plan.turn_rad):+.2f} deg{heading}, map drift '
            f'{map_drift_m * 1e3:+.1f} mm' + (
                f', holes grown {plan.uncertainty_m * 1e3:.1f} mm by the measured odometry error'
                if getattr(plan, 'uncertainty_m', 0.0) > 0 else '') +
            f'{"" if plan.photograph_next else "; next step blind"}')


def main(argv=None):
    """``python -m hexfft_bringup.gait.step_planning [--cpg FILE] [--model FILE] [--output FILE]``:
    write the offset-limits table of a CPG configuration (default: the shipped one, to
    ``config/offset_limits.yaml``)."""
    import argparse
    import time

    parser = argparse.ArgumentParser(
        prog='python -m hexfft_bringup.gait.step_planning',
        description='Precompute the footfall planner\'s offset limits for a CPG configuration.')
    parser.add_argument('--cpg', default='', help='CPG parameters (default config/cpg.yaml)')
    parser.add_argument('--model', default='', help='HEXA model (default config/hexa.yaml)')
    parser.add_argument('--output', default='', help='table file (default: '
                        'config/offset_limits.yaml beside config/cpg.yaml)')
    args = parser.parse_args(argv)
    p = dict(GAIT_MANAGER_PARAMETERS, cpg_params_file=args.cpg, hexa_model_file=args.model)
    twin = build_twin(p)
    planner = TwinPlanner(twin, planner_config(p, twin), limits_key=limits_key(p, twin))
    started = time.perf_counter()
    table = planner.fill_limits()
    output = pathlib.Path(args.output or config_path('cpg.yaml').with_name('offset_limits.yaml'))
    header = ('# Offset limits of the footfall planner (hexfft_bringup.gait.step_planning), per\n'
              '# 5 mm of step length from the CPG\'s minimum: [lower (6), upper (6)] m per leg;\n'
              '# and per 2 cm of step, each leg\'s last touchdown (m) from the ready pose.\n'
              '# Generated by `python -m hexfft_bringup.gait.step_planning`; used only while\n'
              '# `key` matches the CPG configuration and HEXA model.\n')
    output.write_text(header + yaml.safe_dump(table, default_flow_style=None, sort_keys=False))
    print(f'{output}: {len(table["limits"]["_check_stroke"])} step lengths, key '
          f'{table["key"]}, {time.perf_counter() - started:.1f} s')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
