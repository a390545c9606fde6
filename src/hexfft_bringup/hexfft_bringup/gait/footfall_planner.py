"""Footfall planning: step length and per-leg stroke offsets for the next step (no rclpy).

Why the paper's rule is not enough
----------------------------------
The paper sets the step length (body advance per gait cycle) to the measured hole period P.
That keeps every foot at the same place relative to the holes from one step to the next, but
with a tripod gait the two tripods touch down half a cycle apart, so their footfalls sit half a
period apart relative to the holes: the mirrored front feet (``lf``, ``rf``, same body x) cannot
both land in gaps, however accurate the estimate (measured: about half the footfalls in holes).
And any error (slip, estimate) accumulates.

What this planner does
----------------------
Before each step all six feet stand on the ground (the CPG pauses at a tripod handover), at
positions known from forward kinematics of the measured joints. The holes are known in the same
frame (``base_footprint``) from the photograph, and from earlier photographs carried along by
the predicted body advance (the camera does not see the ground under the robot). The CPG's own
model predicts, for a step length L and stroke offsets o (each leg's stroke shifted along its
stance line), where each foot's next touchdown lands. The planner keeps L near the period
(so the pattern repeats) and chooses, per leg, the offset change that puts the next touchdown
as far from every hole edge as it can within the offset limits. With ``phase_correction`` off,
offsets are chosen once, from the first photograph, and then held (the paper's open-ended
``step = period``, plus the initial tripod pattern): slip then accumulates.

Step length: a search over the phase
-----------------------------------
With a tripod, offsets that leave a pause able to photograph suit every leg only at some
phases of the footfall pattern against the holes; at others some leg has no ground within its
window. The step length moves that phase: the CPG model says a step ``period + s`` moves each
leg's next touchdown by ``k_i s`` (``k_i``, 0.2-0.8, the share of the new stroke the leg walks
before it lands) and every later touchdown by ``s``. The planner builds, per leg, a periodic
table of the best ground it can land on from each phase, searches a few steps ahead for the
way to a phase where the period keeps every foot ``phase_margin_m`` clear under a drift of
``drift_m``, with the most ground on the way, and checks the best-scored step lengths exactly
with the predictor. The first step (before the holes) may take any length within half a
period: it sets the phase for the whole walk.

If some leg cannot land with at least ``min_margin_m`` of solid ground around its foot, the
planner refuses (ValueError) and the gait manager stops the robot before the holes.

Heading
-------
The hole rows are square to the walk only while the robot is: turned by ``psi`` (slip turns
it a little each step, and nothing turns it back by itself), a foot at lateral ``y`` meets the
row ``y tan(psi)`` further on (3 mm at 1 degree for a middle foot), and the robot walks off the
field. The photograph measures ``psi`` (the rows' direction, ``HolesObservation.line_yaw_rad``).
The planner works in the rows' own coordinate (``x - y tan(psi)``) and holds the heading with a
PI controller on ``psi`` whose output is the CPG's turn per step (``Plan.turn_rad``).

Photographs and blind steps
---------------------------
The photograph posture (a nose-down pitch with every foot fixed) can be taken from a pause only
when the feet stand where the legs can still pitch the body: about half of the offsets the CPG
walks with. Restricting every step to those offsets leaves too little room at some periods (at
11 cm no offsets gave every foot solid ground). So the planner prefers offsets from which the
next photograph can be taken, and otherwise uses the CPG's whole offset range and marks the plan
``photograph_next = False``: the next step is planned *blind*, from the hole map carried by the
predicted body advance, without a photograph. At most ``max_blind_steps`` blind steps follow
each other; after that the step must end in a pause that can photograph, or the planner refuses.
"""

import copy
import dataclasses
import math

import numpy as np

from hexfft_bringup.gait.error_estimate import OdometryError
from hexfft_bringup.gait.heading_hold import HeadingHold
from hexfft_bringup.gait.hole_map import HoleMap, field_changes, hole_margins
from hexfft_bringup.gait.offset_choice import OffsetChoice
from hexfft_bringup.gait.step_search import StepSearch
from hexfft_bringup.gait.touchdown_predictor import Forecasts, earlier_x, missing_methods
from hexfft_interfaces.joints import LEGS, NUM_LEGS


@dataclasses.dataclass(frozen=True)
class Plan:
    """The next step.

    Attributes
    ----------
    step_length_m : float
    offsets_m : numpy.ndarray, shape (6,)
        Stroke offsets per leg (canonical order, + forward).
    touchdowns_x_m : numpy.ndarray, shape (6,)
        Predicted touchdown x of each foot in the current ``base_footprint``, in the rows'
        coordinate ``x - y tan(heading)`` when ``feet_y`` was given (x when square).
    margins_m : numpy.ndarray, shape (6,)
        Predicted solid ground from each foot's edge to the nearest hole edge (inf: no hole
        known near), the holes grown by the measured odometry error (``uncertainty_m``).
    body_advance_m : float
    photograph_next : bool
        Whether the pause this step ends in can take the photograph posture (False: plan the
        next step blind, from the carried hole map).
    blind : bool
        Whether this plan was made without a new photograph.
    turn_rad : float
        Body yaw per step to command (rad, + counter-clockwise; heading hold).
    heading_rad : float or None
        The heading error it was planned with (rad; None: not measured).
    from_hint : int or None
        Which ``hint`` of :meth:`FootfallPlanner.plan` it is (0: the plan made ahead, 1 on:
        an alternative), None when it was searched.
    uncertainty_m : float
        How far the holes of the last photograph were grown for this step's touchdowns by the
        robot's own odometry error estimate (m; :attr:`FootfallPlanner.error_per_step_m`
        times the steps from that photograph to the touchdowns).
    """

    step_length_m: float
    offsets_m: np.ndarray
    touchdowns_x_m: np.ndarray
    margins_m: np.ndarray
    body_advance_m: float
    photograph_next: bool = True
    blind: bool = False
    turn_rad: float = 0.0
    heading_rad: float | None = None
    from_hint: int | None = None
    uncertainty_m: float = 0.0


# A blind step's touchdowns must stay this far within the photographed ground (slack for
# the offsets the next plan may change).
_BLIND_SLACK_M = 0.01


class FootfallPlanner(HoleMap, HeadingHold, StepSearch, OffsetChoice, Forecasts):
    """Plans each step from the holes, the feet and the CPG's touchdown prediction.

    Parameters
    ----------
    config : hexfft_bringup.gait.planner_config.PlannerConfig
    predictor : hexfft_bringup.gait.touchdown_predictor.TouchdownPredictor
        The walk's touchdowns, limits and checks (the CPG twin:
        :class:`~.step_planning.TwinPlanner`).

    Notes
    -----
    The planner's concepts are its parts: :class:`~.hole_map.HoleMap` (the holes carried from
    photograph to photograph), :class:`~.heading_hold.HeadingHold`,
    :class:`~.step_search.StepSearch` (the step length by a search over the phase),
    :class:`~.offset_choice.OffsetChoice` and :class:`~.touchdown_predictor.Forecasts` (the
    predictor's answers, memoised within a plan); this class sequences them in :meth:`plan`.
    """

    def __init__(self, config, predictor):
        missing = missing_methods(predictor)
        if missing:
            raise TypeError(f'the predictor must be a TouchdownPredictor; it lacks {missing}')
        self.config = config
        self._predictor = predictor
        self._blind_steps = 0
        self._turn = 0.0
        self._turn_room = config.turn_room_m
        self._heading = None
        self._heading_sum = 0.0
        self._turn_pending = 0.0  # of the last plan's turn, what the next step still walks
        self._offsets = np.zeros(NUM_LEGS)
        self._map_lo = np.zeros(0)
        self._map_hi = np.zeros(0)
        self._map_age = np.zeros(0)  # steps each hole has been carried since it was seen
        self._known_x = -np.inf
        self.map_drift_m = 0.0
        self._drifts = []  # map drift per step at the last photographs (m)
        self.scale_mismatches = 0  # photographs whose scale disagreed with the carried map
        self._steps_since_photo = 0
        self._slip_carried = 0.0  # the slip the map was carried with since the photograph (m)
        self._odometry_error = OdometryError(window=config.error_window)
        self._blind_by_error = True  # whether the odometry error allowed this plan a blind next
        self._forecasts, self._turn_key = {}, None
        self._planned_once = False
        self.last_plan = None
        self._view = None  # (nearest, farthest) hole centre of the last photograph (m)
        # Everything above that plan() changes (restore() puts it back).
        self._state_names = tuple(name for name in vars(self) if name not in (
            'config', '_predictor'))

    def snapshot(self):
        """The planner's state (hole map, heading, offsets, counters), for :meth:`restore`:
        a plan made between the two leaves no trace (the node plans ahead with it)."""
        return {name: copy.copy(getattr(self, name)) for name in self._state_names}

    def restore(self, state):
        """Return to a :meth:`snapshot`."""
        for name, value in state.items():
            setattr(self, name, copy.copy(value))

    @property
    def offsets(self):
        """numpy.ndarray (6,): the offsets of the last plan (m)."""
        return self._offsets.copy()

    def plan(self, period_m, spacing_m, holes, feet_x, blind=False, feet_y=None, hint=None):
        """Plan the next step.

        Parameters
        ----------
        period_m, spacing_m : float
            Estimated hole period and clear spacing (m); the hole width is their difference.
        holes : HolesObservation or None
            Hole centres from the photograph (``base_footprint``).
        feet_x : array_like, shape (6,)
            Where each foot stands now (``base_footprint`` x, m).
        blind : bool
            No photograph was taken in this pause (the last plan's ``photograph_next`` was
            False): plan from the carried map alone.
        feet_y : array_like, shape (6,), optional
            Lateral foot positions (m), for the heading correction of the rows.
        hint : Plan or sequence of Plan, optional
            A plan made ahead for this pause (on a :meth:`snapshot`, from the
            :meth:`expected_view` or blind), whose stroke the robot may already have: with a
            photograph, it is forecast again, with its own turn, against the fresh map, and
            taken when every foot keeps ``preferred_margin_m`` and its pause can photograph;
            else the step is searched as without it. The heading measured now then turns the
            next step. A sequence is the plan made ahead first, then alternatives made ahead
            for other maps (``TwinPlanner.plan_alternates``): when the first does not hold,
            the alternative with the first's turn that holds with the largest least margin is
            taken.

        Returns
        -------
        Plan

        Raises
        ------
        ValueError
            For bad estimates, when a leg cannot land with ``min_margin_m`` to spare, or when
            the blind steps are used up and no safe step ends in a pause that can photograph.
        """
        cfg = self.config
        if not (math.isfinite(period_m) and period_m > 0):
            raise ValueError(f'cannot plan with hole period {period_m!r}')
        width = period_m - spacing_m
        if not (math.isfinite(width) and 0 < width < period_m):
            raise ValueError(f'hole width {width!r} from period {period_m!r} and spacing '
                             f'{spacing_m!r} is not plausible')
        feet_x = np.asarray(feet_x, dtype=float)
        if feet_x.shape != (NUM_LEGS,) or not np.all(np.isfinite(feet_x)):
            raise ValueError(f'feet_x must be 6 finite positions, got {feet_x!r}')
        if self.last_plan is not None:
            # The previous plan was walked: carry the hole map into this footprint, by the
            # advance less the slip the photographs showed (else, over blind steps, the feet
            # land that much short of their plans, step after step: 8 cm, planning loop, seed
            # 4: rm kept 9.6, 5.5, 2.1, then -1.0 mm where each plan gave it 8 mm).
            self.advance_map(self.last_plan.body_advance_m, self.slip_bias_m)
            self._walked_turn(float(self.last_plan.turn_rad))
            self.last_plan = None
        fresh = holes is not None and len(holes.centres_x) and not blind
        if fresh and holes.heading_rad is not None:
            self._heading = holes.heading_rad
        hints = () if hint is None else (hint,) if isinstance(hint, Plan) else tuple(hint)
        turn = self._step_turn(fresh, hints)
        self._forecasts = {}  # the predictor's state (the pause it starts from) moves on
        applied = self._predictor.set_turn(turn)
        turn = turn if applied is None else float(applied)
        self._turn_key = turn
        # Room for this step's own turn, and at least turn_reserve_rad: offsets at their
        # limits leave the heading hold no turn to make (measured: the heading drifted to -2
        # degrees with a quarter of the turn applied, and a foot found a hole).
        self._turn_room = cfg.turn_room_m * min(
            1.0, max(abs(turn), cfg.turn_reserve_rad) / cfg.max_turn_rad) \
            if cfg.max_turn_rad > 0 else cfg.turn_room_m
        # Work in the rows' coordinate x - y tan(psi): a turned robot meets a row at a lateral
        # position y that much further on.
        slope = math.tan(self._heading) if self._heading is not None else 0.0
        if feet_y is not None:
            feet_y = np.asarray(feet_y, dtype=float)
            if feet_y.shape != (NUM_LEGS,) or not np.all(np.isfinite(feet_y)):
                raise ValueError(f'feet_y must be 6 finite positions, got {feet_y!r}')
            feet_x = feet_x - feet_y * slope
        if fresh:
            centres = np.asarray(holes.centres_x, dtype=float)
            if holes.centres_y is not None:
                centres = centres - np.asarray(holes.centres_y, dtype=float) * slope
            holes = dataclasses.replace(holes, centres_x=centres)
            self._update_map(holes, width, period_m, reach_x=float(feet_x.min()), feet_x=feet_x)
            self._steps_since_photo = 0
            self._slip_carried = 0.0
        # A plan made ahead holds for its own step; across a change of spacing the steps after
        # it matter as much (a stroke that lands now can lead where no later one can), so the
        # step is searched on the fresh map.
        if fresh and hints and field_changes(0.5 * (self._map_lo + self._map_hi)) is None:
            checked = self._check_hints(hints, feet_x, float(period_m))
            if checked is not None:
                return self._adopt(dataclasses.replace(
                    checked, turn_rad=turn, heading_rad=self._heading), blind=False)
        step = float(period_m)
        centred = (period_m - width) / 2 - cfg.foot_radius_m
        # Held offsets without phase correction are the plan itself: forecast exactly.
        held = self._held_near if cfg.phase_correction else self._held_forecast
        try:
            base, advance, _ = held(step)
        except ValueError:
            if turn == 0.0:
                raise
            # The held stroke cannot walk that turn: go straight this step.
            turn = 0.0
            self._predictor.set_turn(0.0)
            self._turn_key = 0.0
            base, advance, _ = held(step)
        base = np.asarray(base, dtype=float)
        blind = bool(blind)
        if blind and self._blind_steps >= cfg.max_blind_steps:
            raise ValueError(f'{self._blind_steps} steps without a photograph already (limit '
                             f'max_blind_steps = {cfg.max_blind_steps})')
        # Without phase correction the offsets are held for good: every pause must photograph.
        allow_blind = cfg.phase_correction and \
            self._blind_steps + (1 if blind else 0) < cfg.max_blind_steps
        # A blind next step lands two steps after this pause's photograph state: with a large
        # measured odometry error that is too uncertain, so the next pause photographs.
        self._blind_by_error = self._blind_error_m() <= cfg.blind_error_limit_m
        allow_blind = allow_blind and self._blind_by_error
        # A blind step lands only on ground a photograph has shown: the next step may be blind
        # only if its touchdowns (about one step beyond this one's) stay within it.
        # Slack for the offsets the next plan may change.
        allow_blind = allow_blind and \
            np.max(feet_x + base) + step + _BLIND_SLACK_M <= self._known_x
        if cfg.phase_correction:
            plan = self._search_steps(step, feet_x, centred, allow_blind)
        else:
            plan = self._attempt(step, feet_x, base, advance, centred, allow_blind)
        plan = dataclasses.replace(plan, blind=blind, turn_rad=turn, heading_rad=self._heading)
        if blind and np.max(plan.touchdowns_x_m) > self._known_x:
            raise ValueError(f'a blind step would land '
                             f'{np.max(plan.touchdowns_x_m) - self._known_x:.3f} m beyond the '
                             f'ground the last photograph showed')
        return self._adopt(plan, blind)

    def _blind_error_m(self):
        """The odometry error a blind next step's touchdowns would carry (m)."""
        return self.error_per_step_m * (self._steps_since_photo + 2)

    def _no_blind_note(self):
        """Why no blind step is allowed, when the odometry error forbids it ('' else)."""
        if self._blind_by_error:
            return ''
        return (f' (the measured odometry error would carry {self._blind_error_m() * 1e3:.1f} '
                f'mm into a blind step, more than blind_error_limit_m = '
                f'{self.config.blind_error_limit_m * 1e3:.1f} mm)')

    def _error_note(self):
        """What the measured odometry error adds to a refusal ('' when it is 0)."""
        error = self.error_per_step_m
        if error <= 0:
            return ''
        return (f'; the holes are grown by the measured odometry error, '
                f'{error * 1e3:.1f} mm per step ({self.touchdown_uncertainty_m * 1e3:.1f} mm '
                f'for this step: photographs found the holes up to that far from where '
                f'odometry carried them)')

    def _adopt(self, plan, blind):
        """Make ``plan`` the one walked next."""
        plan = dataclasses.replace(
            plan, uncertainty_m=self.touchdown_uncertainty_m)
        self._blind_steps = self._blind_steps + 1 if blind else 0
        self._turn = plan.turn_rad
        self._offsets = plan.offsets_m
        self._planned_once = True
        self.last_plan = plan
        return plan

    def _check_hints(self, hints, feet_x, period):
        """The first hint's plan if it holds (:meth:`_check_hint`; the robot has its stroke
        already), else that of the alternative that holds with the largest least margin, among
        those with the first's turn (the twin walks that turn now); or None."""
        checked = self._check_hint(hints[0], feet_x, period)
        if checked is not None:
            return dataclasses.replace(checked, from_hint=0)
        best = None
        for index, hint in enumerate(hints[1:], start=1):
            if float(hint.turn_rad) != float(hints[0].turn_rad):
                continue
            checked = self._check_hint(hint, feet_x, period)
            if checked is not None and (best is None or
                                        checked.margins_m.min() > best.margins_m.min()):
                best = dataclasses.replace(checked, from_hint=index)
        return best

    def _check_hint(self, hint, feet_x, period):
        """The hint's stroke forecast against the current map: the plan, or None when a
        foot keeps less than ``preferred_margin_m``, its pause cannot photograph, or the step
        after it would leave a leg less than ``min_margin_m`` (:meth:`_onward_ground`)."""
        step = float(hint.step_length_m)
        offsets = np.asarray(hint.offsets_m, dtype=float)
        try:
            moved, advance, earlier = self._forecast(step, self._offsets, offsets)
        except ValueError:
            return None
        plan = self._evaluate(step, offsets, feet_x + moved, advance,
                              earlier_x=earlier_x(feet_x, earlier))
        if not plan.photograph_next or plan.margins_m.min() < self.config.preferred_margin_m:
            return None
        if self._onward_ground(plan, period) < self.config.min_margin_m:
            return None  # a dead end on this photograph's map: search
        return plan

    def _attempt(self, step, feet_x, base, advance, centred, allow_blind, earlier=None,
                 exact=True):
        """The plan for one step length, or ValueError saying which foot finds no ground
        (``earlier``: see :meth:`_plan_within`; ``exact=False``: the offsets' touchdowns from
        the model, see :meth:`_plan_within`)."""
        cfg = self.config
        if cfg.phase_correction or not self._planned_once:
            plan = self._best_plan(step, feet_x, base, advance, centred, allow_blind, earlier,
                                   exact=exact)
        else:
            plan = self._evaluate(step, self._offsets.copy(), feet_x + base, advance)
        return self._validated(plan, allow_blind)

    def _validated(self, plan, allow_blind):
        """``plan``, or ValueError when a foot keeps less than ``min_margin_m`` or its pause
        cannot photograph and no blind step is left."""
        cfg = self.config
        bad = np.flatnonzero(plan.margins_m < cfg.min_margin_m)
        if bad.size and (cfg.phase_correction or not self._planned_once):
            legs = ', '.join(f'{LEGS[i]} ({plan.margins_m[i] * 1e3:+.1f} mm)' for i in bad)
            restricted = not allow_blind and \
                self._predictor.photograph_limits(plan.step_length_m) is not None
            raise ValueError(f'no footfall with {cfg.min_margin_m * 1e3:.1f} mm of solid ground '
                             f'for {legs} within the stroke-offset limits' + (
                                 ' that leave a pause able to take the photograph posture'
                                 + self._no_blind_note() if restricted else '') +
                             self._error_note())
        if not plan.photograph_next and not allow_blind:
            raise ValueError('no footfall with solid ground leaves a pause that can take the '
                             'photograph posture, and no blind step is left' +
                             self._no_blind_note())
        return plan

    def _exact(self, plan, feet_x):
        """``plan`` with its touchdowns, margins and body advance forecast exactly."""
        moved, advance, earlier = self._forecast(plan.step_length_m, self._offsets,
                                                 plan.offsets_m)
        return self._evaluate(plan.step_length_m, plan.offsets_m, feet_x + moved, advance,
                              earlier_x=earlier_x(feet_x, earlier))

    def _evaluate(self, step, offsets, touchdowns, advance, earlier_x=None):
        margins = hole_margins(touchdowns, *self._holes(), self.config.foot_radius_m)
        if earlier_x is not None and earlier_x[0].size:
            # Touchdowns before the last one of a leg in this walk (the entry from the ready
            # posture steps each leg twice): each must find ground too.
            legs, x = earlier_x
            np.minimum.at(margins, legs,
                          hole_margins(x, *self._holes(), self.config.foot_radius_m))
        photograph = bool(self._predictor.can_photograph(step, offsets))
        return Plan(step_length_m=step, offsets_m=offsets, touchdowns_x_m=touchdowns,
                    margins_m=margins, body_advance_m=float(advance), photograph_next=photograph)
