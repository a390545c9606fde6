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

from hexfft_interfaces.joints import LEGS, NUM_LEGS


@dataclasses.dataclass(frozen=True)
class HolesObservation:
    """Hole centres seen in one frame.

    Attributes
    ----------
    centres_x : numpy.ndarray, shape (N,)
        Hole centres along x in ``base_footprint`` (m).
    stamp_s : float
        Source image time (s).
    centres_y : numpy.ndarray or None, shape (N,)
        Lateral centres (m); None: on the centre line.
    line_yaw_rad : float or None
        Direction of the rows in ``base_footprint`` (rad; pi/2 square to the walk); None:
        not measured (taken as square).
    """

    centres_x: np.ndarray
    stamp_s: float
    centres_y: np.ndarray | None = None
    line_yaw_rad: float | None = None

    @property
    def heading_rad(self):
        """float or None: the robot's yaw from square to the rows (rad, + counter-clockwise)."""
        if self.line_yaw_rad is None or not math.isfinite(self.line_yaw_rad):
            return None
        return float(math.remainder(math.pi / 2 - self.line_yaw_rad, math.pi))


@dataclasses.dataclass(frozen=True)
class PlannerConfig:
    """Parameters of :class:`FootfallPlanner` (metres).

    Attributes
    ----------
    phase_correction : bool
        Re-plan the offsets before every step (off: plan them once, then hold them).
    foot_radius_m : float
        Radius of a foot.
    min_margin_m : float
        Least solid ground between the foot's edge and a hole edge; below it the planner
        refuses to step.
    max_offset_m : float
        Largest stroke offset of a leg (the CPG's limit).
    max_offset_change_m : float
        Largest change of one leg's offset in one step (not for the first step, whose entry
        from the ready posture places every leg anyway).
    max_step_correction_m : float
        Largest difference between the step length and the period in one step (the first
        step, before the holes, may differ by up to half a period). The step length moves the
        whole footfall pattern against the holes; see :meth:`FootfallPlanner._step_scores`.
        0 keeps every step at the period.
    step_resolution_m : float
        Grid of the step lengths searched around the period.
    phase_margin_m : float
        Phase search goal: a phase at which the period itself keeps every foot this much
        ground (within offsets that can photograph), for drifts up to ``drift_m``; more
        counts for nothing.
    drift_m : float
        Drift of the whole pattern (foot slip, estimate error) the goal must tolerate.
    horizon_steps : int
        Steps the phase search looks ahead.
    step_change_cost : float
        Score (m of ground) given up per metre of step change: among equally good steps the
        one nearest the period wins.
    max_step_trials : int
        Step lengths checked exactly (with the predictor), best-scored first.
    ample_margin_m : float
        Ground beyond this is no better when choosing a leg's offset: the smallest offset
        change that gives it wins (offsets far off strain the legs and bring them close).
    drift_window : int
        Photographs whose map drift per step (the body's advance short of the prediction,
        foot slip) the step length makes up for (median); 0 disables it.
    resolution_m : float
        Search step of the offsets.
    max_blind_steps : int
        Most consecutive steps planned without a new photograph (see the module text); 0 makes
        every step end in a pause that can take the photograph posture.
    preferred_margin_m : float
        A plan whose next pause can photograph is preferred when each foot keeps at least this
        much solid ground (or as much as without the photograph restriction).
    heading_gain : float
        Turn per step (rad) per rad of heading error.
    heading_integral_gain : float
        Turn per step (rad) per rad of heading error summed over the photographs (removes a
        steady drift, e.g. from unequal strokes).
    turn_when_blind : bool
        A blind step turns for the heading the last photograph measured, carried on by the
        turns planned since (the CPG walks nearly all of a turn); False walks it straight (the
        node's default is ``config/gait_manager.yaml``'s, true as here).
    max_turn_rad : float
        Largest turn per step (rad; the CPG's ``max_turn_per_step``); 0 disables heading hold.
    turn_carry : float
        Share of a step's turn the robot walks only in the next step (the tripod standing at
        the pause strides its old stroke first: 0.5, measured 0.48 and 0.48 of a 1 degree
        turn in the two steps); the heading hold counts it as pending, so that a turn is not
        asked for twice.
    carry_uncertainty_m : float
        A carried hole grows by this much on each side per step since it was last seen (the
        predicted body advance drifts from the real one by foot slip; the camera never sees
        the holes under the robot again).
    turn_room_m : float
        Offset limits are narrowed by up to this much on each side (for a turn of
        ``max_turn_rad``), so a stroke keeps room for the heading hold's turn.
    turn_reserve_rad : float
        The offset limits keep room for the step's own turn, and at least this much.
    search_offset_m : float
        The phase search plans with offsets within +-this (the exact plans may use the
        CPG's whole range); 0: the whole range.
    """

    phase_correction: bool = True
    foot_radius_m: float = 0.01
    min_margin_m: float = 0.004
    max_offset_m: float = 0.055
    max_offset_change_m: float = 0.055
    max_step_correction_m: float = 0.02
    resolution_m: float = 0.0005
    max_blind_steps: int = 4
    preferred_margin_m: float = 0.006
    heading_gain: float = 1.0
    turn_when_blind: bool = True
    heading_integral_gain: float = 0.1
    max_turn_rad: float = 0.0
    turn_carry: float = 0.5
    turn_room_m: float = 0.0
    carry_uncertainty_m: float = 0.0005
    step_resolution_m: float = 0.0025
    phase_margin_m: float = 0.010
    drift_m: float = 0.003
    horizon_steps: int = 4
    step_change_cost: float = 0.1
    max_step_trials: int = 16
    ample_margin_m: float = 0.016
    drift_window: int = 5
    turn_reserve_rad: float = 0.026
    search_offset_m: float = 0.045

    def __post_init__(self):
        for name in ('horizon_steps', 'max_step_trials'):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise ValueError(f'{name} must be an integer >= 1, got {value!r}')
        if int(self.drift_window) != self.drift_window or self.drift_window < 0:
            raise ValueError(f'drift_window must be an integer >= 0, got {self.drift_window!r}')
        if int(self.max_blind_steps) != self.max_blind_steps or self.max_blind_steps < 0:
            raise ValueError(f'max_blind_steps must be an integer >= 0, got '
                             f'{self.max_blind_steps!r}')
        for name in ('foot_radius_m', 'min_margin_m', 'max_offset_m', 'max_offset_change_m',
                     'max_step_correction_m', 'resolution_m', 'preferred_margin_m',
                     'heading_gain', 'heading_integral_gain', 'max_turn_rad',
                     'step_resolution_m', 'turn_room_m', 'carry_uncertainty_m',
                     'phase_margin_m', 'drift_m', 'step_change_cost', 'ample_margin_m',
                     'turn_reserve_rad', 'search_offset_m'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f'{name} must be a non-negative length in metres, got '
                                 f'{value!r}')
        if not (isinstance(self.turn_carry, (int, float)) and 0.0 <= self.turn_carry <= 1.0):
            raise ValueError(f'turn_carry must be within [0, 1], got {self.turn_carry!r}')
        for name in ('resolution_m', 'step_resolution_m'):
            if getattr(self, name) <= 0:
                raise ValueError(f'{name} must be positive')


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
        known near).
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


def _earlier_x(feet_x, earlier):
    """(legs (K,), world x (K,)) of the touchdowns before a leg's last, from the predictor's
    rows (leg, displacement) and where the feet stand now."""
    legs = earlier[:, 0].astype(int)
    return legs, feet_x[legs] + earlier[:, 1]


# A blind step's touchdowns must stay this far within the photographed ground (slack for
# the offsets the next plan may change).
_BLIND_SLACK_M = 0.01
ENTRY_GRID_M = 0.02
"""Step lengths (m) at which ``entry_forecast`` is asked: its multiples."""


def _lookup(table, x, reference, res, size):
    """Values of the per-leg periodic tables (6, size) at landings ``x`` (6, ...) (m)."""
    index = np.round((np.asarray(x) - reference) / res).astype(int) % size
    legs = np.arange(NUM_LEGS).reshape((NUM_LEGS,) + (1,) * (index.ndim - 1))
    return table[legs, index]


def hole_margins(x, hole_lo, hole_hi, radius):
    """Solid ground (m) from a round foot's edge to the nearest hole edge, along x.

    Parameters
    ----------
    x : array_like, shape (M,)
        Foot centres (m).
    hole_lo, hole_hi : array_like, shape (N,)
        Hole extents along x (m).
    radius : float
        Foot radius (m).

    Returns
    -------
    numpy.ndarray, shape (M,)
        Negative when the footprint overlaps a hole; ``inf`` with no holes.
    """
    x = np.asarray(x, dtype=float)[:, None]
    lo, hi = np.asarray(hole_lo, float)[None, :], np.asarray(hole_hi, float)[None, :]
    if lo.size == 0:
        return np.full(x.shape[0], np.inf)
    # Signed distance from the centre to each hole interval: negative inside.
    outside = np.maximum(lo - x, x - hi)
    return outside.min(axis=1) - radius


class FootfallPlanner:
    """Plans each step from the holes, the feet and the CPG's touchdown prediction.

    Parameters
    ----------
    config : PlannerConfig
    predictor : callable
        ``predictor(step_length, offsets_from, offsets_to) -> (displacements (6,), advance[,
        earlier (K, 2)])``: the world x displacement of each foot's last touchdown in the next
        step (where it stands at the pause) from where it stands now, and the body advance
        (see ``hexfft_cpg``); optionally the touchdowns before a leg's last one in that step,
        as rows (leg, displacement), which must find ground too (a walk from the ready posture
        steps each leg twice).
    offset_limits : callable, optional
        ``offset_limits(step_length) -> (lower (6,), upper (6,))``: offsets the CPG walks with.
    offset_check : callable, optional
        ``offset_check(step_length, offsets)`` raising ValueError for offsets the CPG refuses.
    photograph_limits : callable, optional
        As ``offset_limits``, for offsets whose pause can take the photograph posture.
    photograph_check : callable, optional
        ``photograph_check(step_length, offsets) -> bool``: the pause can photograph. Without
        it every pause is taken to be able to.
    turn_hook : callable, optional
        ``turn_hook(turn_rad) -> applied or None``, called before any prediction of a step
        with that turn (the node sets its CPG twin's turn; it may apply less).
    step_shares : callable, optional
        ``step_shares(period) -> k (6,)``: from a pause after a step of ``period``, how far
        each leg's next touchdown moves per metre of step change (see
        :meth:`_step_scores`). Without it they are measured with the predictor from the
        current pause, which for the first step (from the ready posture) is not a pause.
    entry_forecast : callable, optional
        ``entry_forecast(step_length) -> (6,)``: each leg's last touchdown (displacement, m)
        in a walk from the ready posture at that step, zero offsets and no turn, asked only at
        multiples of :data:`ENTRY_GRID_M` (so it can be made ahead and kept; ValueError for a
        step the CPG cannot walk). The first step's search scores its step lengths on it.
        Without it the predictor is asked, on a grid anchored at the period.
    step_range : (float, float), optional
        The shortest and longest step the CPG walks (m). With it the first step's search
        ranks its trials on the held stroke interpolated between forecasts at the multiples
        of :data:`ENTRY_GRID_M` within it, instead of forecasting each trial's.
    """

    def __init__(self, config, predictor, offset_limits=None, offset_check=None,
                 photograph_limits=None, photograph_check=None, turn_hook=None,
                 step_shares=None, entry_forecast=None, step_range=None):
        self.config = config
        self._predict = predictor
        self._offset_limits = offset_limits
        self._offset_check = offset_check
        self._photograph_limits = photograph_limits
        self._photograph_check = photograph_check
        self._blind_steps = 0
        self._turn_hook = turn_hook
        self._shares = step_shares
        self._entry_forecast = entry_forecast
        self._step_range = None if step_range is None else tuple(float(v) for v in step_range)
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
        self._steps_since_photo = 0
        self._slip_carried = 0.0  # the slip the map was carried with since the photograph (m)
        self._forecasts, self._turn_key = {}, None
        self._planned_once = False
        self.last_plan = None
        self._view = None  # (nearest, farthest) hole centre of the last photograph (m)
        # Everything above that plan() changes (restore() puts it back).
        self._state_names = tuple(name for name in vars(self) if name not in (
            'config', '_predict', '_offset_limits', '_offset_check', '_photograph_limits',
            '_photograph_check', '_turn_hook', '_shares', '_entry_forecast', '_step_range'))

    def snapshot(self):
        """The planner's state (hole map, heading, offsets, counters), for :meth:`restore`:
        a plan made between the two leaves no trace (the node plans ahead with it)."""
        return {name: copy.copy(getattr(self, name)) for name in self._state_names}

    def restore(self, state):
        """Return to a :meth:`snapshot`."""
        for name, value in state.items():
            setattr(self, name, copy.copy(value))

    @property
    def slip_bias_m(self):
        """float: the body's advance short of the prediction per step (m; median of the map
        drift per step at the last ``drift_window`` photographs, within +-5 mm; 0 before the
        planner has walked)."""
        if not self.config.drift_window or not self._drifts or not self._planned_once:
            return 0.0
        return float(np.clip(np.median(self._drifts), -0.005, 0.005))

    @property
    def offsets(self):
        """numpy.ndarray (6,): the offsets of the last plan (m)."""
        return self._offsets.copy()

    def _update_map(self, holes, width, period, reach_x=None, feet_x=None):
        """Merge the photograph's holes with earlier ones carried into this frame: a hole seen
        now replaces any earlier one within half a period of it; the rest are kept (the
        camera does not see the ground under and just ahead of the robot)."""
        seen = np.sort(np.asarray(holes.centres_x, dtype=float))
        old = 0.5 * (self._map_lo + self._map_hi)
        if seen.size and old.size:
            # Holes seen again show how far the carried map drifted (the body advance is
            # predicted, and foot slip makes it shorter): move the whole carried map by that,
            # so the holes behind the view, which only the map knows, move with it.
            nearest = old[np.argmin(np.abs(old[:, None] - seen[None, :]), axis=0)]
            shift = seen - nearest
            matched = np.abs(shift) < period / 4
            if matched.any():
                drift = float(np.median(shift[matched]))
                self._map_lo, self._map_hi = self._map_lo + drift, self._map_hi + drift
                old = old + drift
                self.map_drift_m = drift
                # The slip per step: what the map drifted beyond the slip it was carried with.
                steps = max(1, self._steps_since_photo)
                self._drifts = (self._drifts + [(drift + self._slip_carried) / steps])[
                    -max(1, self.config.drift_window):]
        if seen.size:
            keep = np.min(np.abs(old[:, None] - seen[None, :]), axis=1) > period / 2 \
                if old.size else np.zeros(0, bool)
        else:
            keep = np.ones(old.size, bool)
        lo = np.concatenate([self._map_lo[keep], seen - width / 2])
        hi = np.concatenate([self._map_hi[keep], seen + width / 2])
        age = np.concatenate([self._map_age[keep], np.zeros(seen.size)])
        behind = old[keep][old[keep] < seen[0]] if seen.size and keep.any() else np.zeros(0)
        if behind.size:
            # After blind steps the view can begin more than a period past the last hole
            # carried: a hole between them was seen by no photograph, and its ground looked
            # solid (8 cm, planning loop, seed 2: lf planned 21.8 mm clear, landed -4.3 mm in
            # it). The field goes on at the period there (an inferred hole only forbids ground).
            fill = np.arange(seen[0] - period, behind.max() + period / 2, -period)
            lo = np.concatenate([lo, fill - width / 2])
            hi = np.concatenate([hi, fill + width / 2])
            age = np.concatenate([age, np.zeros(fill.size)])
        if not keep.any() and seen.size >= 1 and reach_x is not None:
            # Nothing known nearer than the view: holes may hide between the feet and the
            # view's near edge, so extend the seen pattern towards the robot, past the
            # rearmost foot (conservative: behind the field this only forbids ground).
            back = np.arange(seen[0] - period, reach_x - period, -period)
            if feet_x is not None and back.size:
                # A foot stands there now, so that hole is not there: the field starts after
                # the foremost such one (the robot starts before the field).
                stood = np.any(np.abs(back[:, None] - np.asarray(feet_x)[None, :]) < width / 2,
                               axis=1)
                if stood.any():
                    back = back[:int(np.argmax(stood))]
            lo = np.concatenate([back - width / 2, lo])
            hi = np.concatenate([back + width / 2, hi])
            age = np.concatenate([np.zeros(back.size), age])
        order = np.argsort(lo)
        self._map_lo, self._map_hi, self._map_age = lo[order], hi[order], age[order]
        if seen.size:
            # Ground is known up to half a period past the farthest hole seen.
            self._known_x = float(seen[-1] + period / 2)
            self._view = (float(seen[0]), float(seen[-1]))

    def expected_view(self, period_m):
        """The holes the next photograph should show, from the carried map: those within the
        last photograph's view once the planned step is walked, as far on as the foot slip of
        the last photographs makes the map drift per step, and the field continued at
        ``period_m`` to the far end of the view (where the last photograph saw beyond what
        the map carries).

        Parameters
        ----------
        period_m : float
            Hole period (m).

        Returns
        -------
        HolesObservation or None
            Centres in the rows' coordinate (no heading: the last one holds); None before a
            photograph, or when no walked plan is pending.
        """
        if self._view is None or self.last_plan is None or self._map_lo.size == 0:
            return None
        centres = 0.5 * (self._map_lo + self._map_hi) - self.last_plan.body_advance_m + \
            self.slip_bias_m
        nearest, farthest = self._view
        seen = np.sort(centres[(centres >= nearest - period_m / 4) &
                               (centres <= farthest + period_m / 4)])
        if seen.size == 0:
            return None
        more = np.arange(1, int((farthest - seen[-1]) / period_m + 0.25) + 1)
        return HolesObservation(centres_x=np.concatenate([seen, seen[-1] + period_m * more]),
                                stamp_s=math.nan)

    def advance_map(self, body_advance_m, slip_m=0.0):
        """Carry the hole map into the next footprint after the body moved forward by
        ``body_advance_m`` less ``slip_m`` (m; done by :meth:`plan` itself for the step it
        planned last, with the slip of the last photographs, :attr:`slip_bias_m`)."""
        moved = body_advance_m - slip_m
        self._steps_since_photo += 1
        self._slip_carried += slip_m
        self._map_lo = self._map_lo - moved
        self._map_hi = self._map_hi - moved
        self._map_age = self._map_age + 1
        self._known_x -= moved

    def _holes(self):
        """Hole extents (lo, hi) grown by how uncertain each carried hole has become."""
        grow = self.config.carry_uncertainty_m * self._map_age
        return self._map_lo - grow, self._map_hi + grow

    @property
    def turn(self):
        """float: the turn per step of the last plan (rad)."""
        return self._turn

    def _hold_heading(self, heading, integrate=True):
        """PI heading hold: the turn per step for a heading error (rad); ``integrate`` adds
        it to the sum (once per photograph)."""
        cfg = self.config
        if cfg.max_turn_rad <= 0 or heading is None:
            return self._turn
        limit = cfg.max_turn_rad
        if cfg.heading_integral_gain > 0 and integrate:
            # Anti-windup: the sum alone never asks for more than the largest turn.
            bound = limit / cfg.heading_integral_gain
            self._heading_sum = float(np.clip(self._heading_sum + heading, -bound, bound))
        turn = -(cfg.heading_gain * heading + cfg.heading_integral_gain * self._heading_sum)
        return float(np.clip(turn, -limit, limit))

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
            # The heading at this pause as the turns walked leave it (the CPG walks 97-98 % of
            # a turn, but a step walks only part of its own and the rest of the last one: the
            # tripod standing at the pause strides its old stroke first). A plan made ahead or
            # blind then turns for what is left, not again for what the last photograph saw;
            # a photograph measures the heading anew.
            turn = float(self.last_plan.turn_rad)
            if self._heading is not None:
                self._heading += self._turn_pending + (1.0 - cfg.turn_carry) * turn
            self._turn_pending = cfg.turn_carry * turn
            self.last_plan = None
        fresh = holes is not None and len(holes.centres_x) and not blind
        if fresh and holes.heading_rad is not None:
            self._heading = holes.heading_rad
        hints = () if hint is None else (hint,) if isinstance(hint, Plan) else tuple(hint)
        # The heading once the turn still pending is walked: what this step's turn corrects.
        ahead = None if self._heading is None else self._heading + self._turn_pending
        if fresh:
            turn = self._hold_heading(ahead)
            if hints:
                turn = float(hints[0].turn_rad)  # the stroke made ahead, which the CPG may have
        else:
            # No photograph: the heading carried on from the last one, or straight.
            turn = self._hold_heading(ahead, integrate=False) if cfg.turn_when_blind else 0.0
        self._forecasts = {}  # the predictor's state (the pause it starts from) moves on
        if self._turn_hook is not None:
            applied = self._turn_hook(turn)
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
        if fresh and hints:
            checked = self._check_hints(hints, feet_x)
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
            if turn == 0.0 or self._turn_hook is None:
                raise
            # The held stroke cannot walk that turn: go straight this step.
            turn = 0.0
            self._turn_hook(0.0)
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

    def _adopt(self, plan, blind):
        """Make ``plan`` the one walked next."""
        self._blind_steps = self._blind_steps + 1 if blind else 0
        self._turn = plan.turn_rad
        self._offsets = plan.offsets_m
        self._planned_once = True
        self.last_plan = plan
        return plan

    def _check_hints(self, hints, feet_x):
        """The first hint's plan if it holds (:meth:`_check_hint`; the robot has its stroke
        already), else that of the alternative that holds with the largest least margin, among
        those with the first's turn (the twin walks that turn now); or None."""
        checked = self._check_hint(hints[0], feet_x)
        if checked is not None:
            return dataclasses.replace(checked, from_hint=0)
        best = None
        for index, hint in enumerate(hints[1:], start=1):
            if float(hint.turn_rad) != float(hints[0].turn_rad):
                continue
            checked = self._check_hint(hint, feet_x)
            if checked is not None and (best is None or
                                        checked.margins_m.min() > best.margins_m.min()):
                best = dataclasses.replace(checked, from_hint=index)
        return best

    def _check_hint(self, hint, feet_x):
        """The hint's stroke forecast against the current map: the plan, or None when a
        foot keeps less than ``preferred_margin_m`` or its pause cannot photograph."""
        step = float(hint.step_length_m)
        offsets = np.asarray(hint.offsets_m, dtype=float)
        try:
            moved, advance, earlier = self._forecast(step, self._offsets, offsets)
        except ValueError:
            return None
        plan = self._evaluate(step, offsets, feet_x + moved, advance,
                              earlier_x=_earlier_x(feet_x, earlier))
        if not plan.photograph_next or plan.margins_m.min() < self.config.preferred_margin_m:
            return None
        return plan

    def _search_steps(self, period, feet_x, centred, allow_blind):
        """The step length by a search in phase space (:meth:`_step_scores`), each candidate
        checked exactly in order: the first whose plan ends in a pause that can photograph
        with ``preferred_margin_m`` for every foot, else the best found."""
        cfg = self.config
        shifts, scores = self._step_scores(period, feet_x, centred)
        order = np.argsort(-scores, kind='stable')
        best, best_key, first_error = None, None, None
        # Foot slip makes the body advance a little less than the CPG model says, every step
        # alike (the map drift at each photograph shows how much): the step makes up for it,
        # so the phase stays where the search puts it and the offsets do not creep to their
        # limits.
        bias = self.slip_bias_m
        # Where the held stroke lands at a trial step comes from the phase model (the touchdowns
        # at the period plus k_i times the change, linear within 0.01 of k_i over the step
        # range), and so do the offsets chosen on it (an offset moves its leg's touchdown by
        # itself: within 0.09 mm of the forecast, measured at 8 and 11 cm). A trial is forecast
        # exactly only when the model makes it the best so far, so a search costs a forecast or
        # two instead of two per trial, and every margin of the plan it returns is still exact.
        # The first step from the ready posture (whose entry steps each leg twice) has its held
        # stroke interpolated between forecasts on the entry grid (:meth:`_held_on_grid`); its
        # offsets move both touchdowns of a leg by themselves (exactly, measured at 8, 9.5 and
        # 12 cm), so they come from the model too.
        base, held_advance, earlier = self._held_near(period)
        modelled = self._planned_once and earlier.size == 0
        if modelled:
            k = np.asarray(self._shares(period), dtype=float) if self._shares is not None \
                else self._step_shares(period, base)

        def search_key(plan, score):
            return (plan.photograph_next,
                    min(float(plan.margins_m.min()), cfg.preferred_margin_m), score)

        for index in order[:cfg.max_step_trials]:
            trial = period + float(shifts[index]) + bias
            try:
                if modelled:
                    change = trial - period
                    moved, advance = base + k * change, held_advance + change
                else:
                    moved, advance, trial_earlier = self._held_on_grid(trial)
                plan = self._attempt(trial, feet_x, moved, advance, centred, allow_blind,
                                     earlier=earlier if modelled else trial_earlier,
                                     exact=False)
                key = search_key(plan, scores[index])
                if best_key is not None and key <= best_key:
                    continue
                plan = self._validated(self._exact(plan, feet_x), allow_blind)
                key = search_key(plan, scores[index])
            except ValueError as exc:
                first_error = first_error or exc
                continue
            if best_key is None or key > best_key:
                best, best_key = plan, key
            if plan.photograph_next and plan.margins_m.min() >= cfg.preferred_margin_m:
                break
        if best is None:
            raise first_error
        return best

    def _step_scores(self, period, feet_x, centred):
        """Step-length changes to try and how good each is, from a search over the phase of
        the footfall pattern against the field.

        Model (the CPG's, measured with the predictor): from a pause after a step ``L1``, a
        step ``L2`` moves leg ``i``'s touchdown by ``L1 + k_i (L2 - L1)`` plus its offset
        change; ``k_i`` (0.2-0.8 for a tripod) is the share of the new stroke a leg walks
        before its touchdown. So a step ``period + s`` moves the legs by ``k_i s`` now and
        every leg by ``s`` in all later touchdowns: the pattern's phase ``sigma`` moves by
        ``s`` a step, with a leg-dependent transient on the way. Each leg has a periodic
        table of the best ground it can land on from a phase, within offsets that can
        photograph; a bottleneck search over ``horizon`` steps finds, for each first move,
        the least ground on the best way to a phase where the period itself keeps every
        foot ``phase_margin_m`` clear of the holes under a drift of ``+-drift_m``.

        Returns
        -------
        shifts, scores : numpy.ndarray, shape (C,)
            Changes of the step from the period (m) and their scores (m; higher is better).
        """
        cfg = self.config
        first = not self._planned_once
        limit = max(cfg.max_step_correction_m, period / 2) if first and \
            cfg.max_step_correction_m > 0 else cfg.max_step_correction_m
        count = int(round(limit / cfg.step_resolution_m))
        shifts = np.arange(-count, count + 1) * cfg.step_resolution_m
        penalty = cfg.step_change_cost * np.abs(shifts)
        centres = 0.5 * (self._map_lo + self._map_hi)
        if centres.size == 0:
            return shifts, -penalty
        res = max(cfg.resolution_m, 0.0005)
        size = int(round(period / res))
        reference = float(centres.max())
        width = float(np.median(self._map_hi - self._map_lo))
        lower, upper = self._limits(self._photograph_limits, period)
        if cfg.search_offset_m > 0:
            # Phases that need a leg far off its stroke centre strain it and bring lf and lm
            # (rf and rm) within their clearance: the search plans with a narrower range.
            lower = np.maximum(lower, -cfg.search_offset_m)
            upper = np.minimum(upper, cfg.search_offset_m)
        table = self._landing_table(period, width, reference, lower, upper, centred, size, res)
        base, _, _ = self._held_near(period)
        landing = feet_x + np.asarray(base, dtype=float)
        k = np.asarray(self._shares(period), dtype=float) if self._shares is not None else \
            self._step_shares(period, base)
        if not first:
            now, values = self._path_values(landing, k, table, reference, res, size)
            score = np.minimum(now(shifts), values(shifts))
            return shifts, score - penalty
        # The entry from the ready posture moves each leg by its own share of the step (the
        # touchdowns come from forecasts on a 2 cm grid, over which they are all but linear;
        # each forecast is a simulated walk); the steps after it follow the model. With an
        # entry_forecast the grid is the fixed one it may have made ahead (the first plan then
        # waits for none of those walks).
        if self._entry_forecast is not None:
            lengths = period + shifts
            at = ENTRY_GRID_M * np.arange(math.floor(lengths.min() / ENTRY_GRID_M),
                                          math.ceil(lengths.max() / ENTRY_GRID_M) + 1) - period
            forecast = self._entry_forecast
        else:
            at = np.unique(np.concatenate([shifts[::8], shifts[-1:]]))

            def forecast(length):
                return self._held_forecast(length)[0]
        grid, entry = [], []
        for s in at:
            try:
                entry.append(np.asarray(forecast(period + float(s)), dtype=float))
            except ValueError:
                continue  # outside the step lengths the CPG can walk
            grid.append(float(s))
        if not grid:
            return shifts, -penalty
        grid, entry = np.array(grid), np.array(entry)
        inside = (shifts >= grid.min()) & (shifts <= grid.max())
        shifts, penalty = shifts[inside], penalty[inside]
        score = np.empty(shifts.size)
        for index, s in enumerate(shifts):
            moved = np.array([np.interp(s, grid, entry[:, leg]) for leg in range(NUM_LEGS)])
            now = _lookup(table, feet_x + moved, reference, res, size).min()
            # The pause after the entry, then steps at the period: each leg's touchdowns are
            # where it lands now, plus the period, minus its share k_i of the step change.
            after = feet_x + moved + period + s - k * s
            _, values = self._path_values(after, k, table, reference, res, size)
            score[index] = min(now, float(values(np.zeros(1))[0]))
        return shifts, score - penalty

    def _step_shares(self, period, base):
        """``k_i``: how far each leg's next touchdown moves per metre of step change."""
        delta = 0.005  # m: the shares are constant over the step range (within 0.01)
        try:
            moved, _, _ = self._held_forecast(period + delta)
        except ValueError:
            moved, _, _ = self._held_forecast(period - delta)
            delta = -delta
        return (np.asarray(moved, dtype=float) - np.asarray(base, dtype=float)) / delta

    def _landing_table(self, period, width, reference, lower, upper, centred, size, res):
        """(6, size): per leg, the most ground (up to ``centred``) it can land on with an
        offset change within its limits, per landing phase ``reference + j res``, on the field
        continued periodically."""
        x = reference + np.arange(size) * res
        table = np.empty((NUM_LEGS, size))
        for leg in range(NUM_LEGS):
            changes = np.arange(lower[leg], upper[leg] + res / 2, res) - self._offsets[leg]
            if changes.size == 0:
                changes = np.zeros(1)
            d = np.abs(np.mod(x[:, None] + changes[None, :] - reference + period / 2, period)
                       - period / 2)
            table[leg] = np.minimum(d - width / 2 - self.config.foot_radius_m,
                                    centred).max(axis=1)
        return table

    def _path_values(self, landing, k, table, reference, res, size):
        """Bottleneck search over phases (see :meth:`_step_scores`).

        Returns ``now(s)``, the least ground over the legs for a step ``period + s`` from the
        current phase, and ``values(s)``, the least ground on the best way on from the phase
        that step leads to, including the goal's robust margin (callables of shifts in m).
        """
        cfg = self.config
        sigma = np.arange(size) * res
        step = max(1, int(round(cfg.step_resolution_m / res)))
        reach = int(round(cfg.max_step_correction_m / res / step))
        moves = np.arange(-reach, reach + 1) * step  # in table cells
        # ground[j, c]: least over the legs for a step by moves[c] from phase sigma_j.
        x = landing[:, None, None] + sigma[None, :, None] + k[:, None, None] * \
            (moves * res)[None, None, :]
        ground = _lookup(table, x, reference, res, size).min(axis=0)
        hold = _lookup(table, landing[:, None] + sigma[None, :], reference, res, size).min(axis=0)
        drift = int(round(cfg.drift_m / res))
        goal = np.min([np.roll(hold, -d) for d in range(-drift, drift + 1)], axis=0)
        values = np.minimum(goal, cfg.phase_margin_m)
        cells = np.arange(size)
        for _ in range(cfg.horizon_steps):
            onward = values[(cells[:, None] + moves[None, :]) % size]
            values = np.maximum(values, np.minimum(ground, onward).max(axis=1))

        def now(shifts):
            return _lookup(table, landing[:, None] + k[:, None] * np.asarray(shifts)[None, :],
                           reference, res, size).min(axis=0)

        def onward_from(shifts):
            return values[np.round(np.asarray(shifts) / res).astype(int) % size]
        return now, onward_from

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
            restricted = not allow_blind and (self._photograph_limits is not None or
                                              self._photograph_check is not None)
            raise ValueError(f'no footfall with {cfg.min_margin_m * 1e3:.1f} mm of solid ground '
                             f'for {legs} within the stroke-offset limits' + (
                                 ' that leave a pause able to take the photograph posture'
                                 if restricted else ''))
        if not plan.photograph_next and not allow_blind:
            raise ValueError('no footfall with solid ground leaves a pause that can take the '
                             'photograph posture, and no blind step is left')
        return plan

    def _exact(self, plan, feet_x):
        """``plan`` with its touchdowns, margins and body advance forecast exactly."""
        moved, advance, earlier = self._forecast(plan.step_length_m, self._offsets,
                                                 plan.offsets_m)
        return self._evaluate(plan.step_length_m, plan.offsets_m, feet_x + moved, advance,
                              earlier_x=_earlier_x(feet_x, earlier))

    def _limits(self, source, step, room=None):
        cfg = self.config
        lower, upper = np.full(NUM_LEGS, -cfg.max_offset_m), np.full(NUM_LEGS, cfg.max_offset_m)
        for limits in (self._offset_limits, source):
            if limits is not None:
                lo, hi = limits(step)
                # Keep room for the heading hold: a turn moves each stroke end by up to
                # turn_room_m, and offsets at a limit would leave the heading uncorrected.
                room = self._turn_room if room is None else room
                lo, hi = np.minimum(lo + room, 0.0), np.maximum(hi - room, 0.0)
                lower, upper = np.maximum(lower, lo), np.minimum(upper, hi)
        return lower, upper

    def _forecast(self, step, offsets_from, offsets_to):
        """The predictor's answer as (final (6,), advance, earlier (K, 2)), memoised within
        one :meth:`plan` (a prediction simulates the whole step)."""
        key = (float(step), tuple(np.asarray(offsets_from, float)),
               tuple(np.asarray(offsets_to, float)), self._turn_key)
        if key not in self._forecasts:
            answer = self._predict(step, offsets_from, offsets_to)
            earlier = np.asarray(answer[2], dtype=float).reshape(-1, 2) if len(answer) > 2 \
                else np.zeros((0, 2))
            self._forecasts[key] = (np.asarray(answer[0], dtype=float), float(answer[1]),
                                    earlier)
        final, advance, earlier = self._forecasts[key]
        return final.copy(), advance, earlier.copy()

    _HELD_GRID_M = 0.0005

    def _held_near(self, period):
        """The held stroke at ``period`` for a search to work from, as :meth:`_held_forecast`:
        the forecast at the nearest 0.5 mm of step moved by the phase model (``k_i`` times
        the difference). The predictor keeps that forecast across plans, so the plan made
        ahead and the plan after the photograph (whose periods differ by the estimate's
        noise) share it. It only guides: each plan's own stroke is forecast exactly. From
        the ready posture (a first plan), exact."""
        grid = self._HELD_GRID_M
        reference = round(float(period) / grid) * grid
        if not self._planned_once or abs(reference - period) < 1e-12:
            return self._held_forecast(period)
        base, advance, earlier = self._held_forecast(reference)
        if earlier.size:
            return self._held_forecast(period)
        k = np.asarray(self._shares(reference), dtype=float) if self._shares is not None \
            else self._step_shares(reference, base)
        return base + k * (period - reference), advance + (period - reference), earlier

    def _held_on_grid(self, step):
        """The held stroke at ``step``, as :meth:`_held_forecast`, interpolated between its
        forecasts at the multiples of :data:`ENTRY_GRID_M` on either side: the first step's
        search ranks its trials on it (from the ready posture: within 0.035 mm of the
        forecast, body advance exact, over the whole step range, measured every 1.5 mm), so
        it waits for two or three walks instead of one per trial. A forecast where no
        ``step_range`` is known, or the grid steps leave it, or their touchdowns differ in
        kind."""
        if self._step_range is None:
            return self._held_forecast(step)
        index = math.floor(step / ENTRY_GRID_M)
        lower, upper = round(index * ENTRY_GRID_M, 6), round((index + 1) * ENTRY_GRID_M, 6)
        shortest, longest = self._step_range
        if lower < shortest or upper > longest:
            return self._held_forecast(step)
        try:
            below, above = self._held_forecast(lower), self._held_forecast(upper)
        except ValueError:
            return self._held_forecast(step)
        if below[2].shape != above[2].shape or np.any(below[2][:, 0] != above[2][:, 0]):
            return self._held_forecast(step)
        w = (step - lower) / (upper - lower)
        earlier = below[2].copy()
        earlier[:, 1] += w * (above[2][:, 1] - below[2][:, 1])
        return (below[0] + w * (above[0] - below[0]), below[1] + w * (above[1] - below[1]),
                earlier)

    def _held_forecast(self, step):
        """:meth:`_forecast` of a step with the offsets held, as (final, advance, earlier).

        When the held offsets do not fit this step length (a shorter step's offsets may leave
        a leg unable to reach at a longer one), the forecast with zero offsets is moved by the
        held ones: a stroke offset moves a leg's touchdowns by itself, which is the model the
        offset choice works with anyway (its result is forecast exactly).
        """
        try:
            return self._forecast(step, self._offsets, self._offsets)
        except ValueError:
            if not np.any(self._offsets):
                raise
        final, advance, earlier = self._forecast(step, self._offsets, np.zeros(NUM_LEGS))
        final = final + self._offsets
        if earlier.size:
            earlier[:, 1] += self._offsets[earlier[:, 0].astype(int)]
        return final, advance, earlier

    def _evaluate(self, step, offsets, touchdowns, advance, earlier_x=None):
        margins = hole_margins(touchdowns, *self._holes(), self.config.foot_radius_m)
        if earlier_x is not None and earlier_x[0].size:
            # Touchdowns before the last one of a leg in this walk (the entry from the ready
            # posture steps each leg twice): each must find ground too.
            legs, x = earlier_x
            np.minimum.at(margins, legs,
                          hole_margins(x, *self._holes(), self.config.foot_radius_m))
        photograph = True if self._photograph_check is None else \
            bool(self._photograph_check(step, offsets))
        return Plan(step_length_m=step, offsets_m=offsets, touchdowns_x_m=touchdowns,
                    margins_m=margins, body_advance_m=float(advance), photograph_next=photograph)

    def _plan_within(self, step, feet_x, base, advance, centred, lower, upper, earlier=None,
                     exact=True):
        """The plan with offsets chosen from the held stroke's touchdowns ``feet_x + base`` and
        its earlier touchdowns ``earlier`` (K, 2) (default: forecast), forecast exactly; with
        ``exact=False`` the model's instead (each leg's touchdown moved by its offset change,
        the body by the held stroke's ``advance``), for a search to rank trials by."""
        if earlier is None:
            _, _, earlier = self._held_forecast(step)
        # Ground beyond ample_margin_m is no better: the smallest offset change that gives it
        # keeps the legs away from their limits and from each other.
        enough = min(centred, self.config.ample_margin_m) if self.config.ample_margin_m > 0 \
            else centred
        offsets = self._feasible(step, self._choose_offsets(
            feet_x + base, enough, lower, upper, earlier_x=_earlier_x(feet_x, earlier)))
        change = offsets - self._offsets
        moved_earlier = earlier.copy()
        if moved_earlier.size:
            moved_earlier[:, 1] += change[moved_earlier[:, 0].astype(int)]
        plan = self._evaluate(step, offsets, feet_x + base + change, advance,
                              earlier_x=_earlier_x(feet_x, moved_earlier))
        return self._exact(plan, feet_x) if exact else plan

    def _best_plan(self, step, feet_x, base, advance, centred, allow_blind, earlier=None,
                   exact=True):
        """The best offsets whose pause can photograph; if they leave a foot less than the
        preferred ground and a blind step is allowed, the best within the CPG's whole range."""
        cfg = self.config
        restricted = None
        if self._photograph_limits is not None or self._photograph_check is not None:
            try:
                restricted = self._plan_within(step, feet_x, base, advance, centred,
                                               *self._limits(self._photograph_limits, step),
                                               earlier=earlier, exact=exact)
            except ValueError:
                restricted = None
            if restricted is not None and not restricted.photograph_next:
                restricted = None  # per-leg limits; together the legs may still not pitch
        if restricted is not None and (
                not allow_blind or restricted.margins_m.min() >= cfg.preferred_margin_m):
            return restricted
        free = self._plan_within(step, feet_x, base, advance, centred, *self._limits(None, step),
                                 earlier=earlier, exact=exact)
        if restricted is not None and \
                restricted.margins_m.min() >= min(free.margins_m.min(), cfg.preferred_margin_m):
            return restricted
        return free

    def _feasible(self, step, offsets):
        """The offsets, pulled towards the previous ones until the CPG accepts them."""
        if self._offset_check is None:
            return offsets
        error = None
        for fraction in np.linspace(1.0, 0.0, 11):
            trial = self._offsets + fraction * (offsets - self._offsets)
            try:
                self._offset_check(step, trial)
                return trial
            except ValueError as exc:
                error = exc
        raise ValueError(f'no feasible stroke offsets: {error}')

    def _choose_offsets(self, landing_x, centred_margin, lower, upper, earlier_x=None):
        """Per leg, the smallest offset change (within limits) that lands the foot as far from
        the holes as it can be, up to ``centred_margin`` (a foot centred in its gap); with
        ``earlier_x`` (legs, x), the leg's earlier touchdowns in the walk count too (an offset
        moves them alike)."""
        cfg = self.config
        res = cfg.resolution_m
        # From the ready posture the entry steps every leg to its stroke anyway: any change.
        span = cfg.max_offset_change_m if self._planned_once else 2 * cfg.max_offset_m
        deltas = np.arange(-span, span + res / 2, res)
        chosen = self._offsets.copy()
        for leg in range(NUM_LEGS):
            candidates = self._offsets[leg] + deltas
            candidates = candidates[(candidates >= lower[leg] - 1e-12) &
                                    (candidates <= upper[leg] + 1e-12)]
            if candidates.size == 0:
                candidates = np.array([float(np.clip(0.0, lower[leg], upper[leg]))])
            changes = candidates - self._offsets[leg]
            margins = np.minimum(hole_margins(landing_x[leg] + changes, *self._holes(),
                                              cfg.foot_radius_m), centred_margin)
            if earlier_x is not None:
                for x in earlier_x[1][earlier_x[0] == leg]:
                    margins = np.minimum(margins, hole_margins(x + changes, *self._holes(),
                                                               cfg.foot_radius_m))
            # More ground than a centred foot has is no better: among the landings within a
            # resolution step of the best, take the smallest move.
            best = margins.max()
            good = margins >= min(best, best - res)
            moves = np.abs(candidates - self._offsets[leg])
            moves[~good] = np.inf
            chosen[leg] = candidates[int(np.argmin(moves))]
        return chosen


def offset_limits_by_bisection(check, step_length, max_offset, tolerance=0.0005):
    """Per-leg offset range the CPG accepts at a step length, found by bisection.

    Parameters
    ----------
    check : callable
        ``check(step_length, offsets (6,))`` raising ValueError for an infeasible stroke
        (``hexfft_cpg.controller.GaitController.check_stroke_offsets`` with the arguments
        swapped).
    step_length : float
    max_offset : float
        Search no further than this (m).
    tolerance : float
        Bisection tolerance (m).

    Returns
    -------
    lower, upper : numpy.ndarray, shape (6,)
        Each leg alone shifted within ``[lower, upper]`` is feasible (legs interact only
        through clearance, which the final check covers).
    """
    def ok(leg, value):
        offsets = np.zeros(NUM_LEGS)
        offsets[leg] = value
        try:
            check(step_length, offsets)
        except ValueError:
            return False
        return True

    bounds = np.zeros((2, NUM_LEGS))
    for leg in range(NUM_LEGS):
        for side, sign in enumerate((-1.0, 1.0)):
            if ok(leg, sign * max_offset):
                bounds[side, leg] = sign * max_offset
                continue
            good, bad = 0.0, sign * max_offset
            while abs(bad - good) > tolerance:
                middle = 0.5 * (good + bad)
                good, bad = (middle, bad) if ok(leg, middle) else (good, middle)
            bounds[side, leg] = good
    return bounds[0], bounds[1]
