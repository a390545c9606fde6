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
stance line), where each foot's next touchdown lands. The planner keeps L equal to the period
(so the pattern repeats) and chooses, per leg, the offset change that puts the next touchdown
as far from every hole edge as it can within the offset limits. With ``phase_correction`` off,
offsets are chosen once, from the first photograph, and then held (the paper's open-ended
``step = period``, plus the initial tripod pattern): slip then accumulates.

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
        Largest difference between the step length and the period in one step. The step
        length moves the whole footfall pattern against the holes (see ``phase_tolerance_m``);
        without a phase target, the part of the correction all legs share (a slip bias, say)
        goes into it, so the offsets do not creep to their limits.
    phase_tolerance_m : float
        Phase seeking: of the shifts of the whole pattern whose least ground over the legs
        (each with its best offset that can photograph) is within this of the best shift's,
        the step length moves towards the nearest (at most ``max_step_correction_m`` a step).
        With a tripod the legs' windows overlap only at some phases of the body against the
        holes (at 12 cm about 5 % of a period); 0 disables it.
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
    max_turn_rad : float
        Largest turn per step (rad; the CPG's ``max_turn_per_step``); 0 disables heading hold.
    carry_uncertainty_m : float
        A carried hole grows by this much on each side per step since it was last seen (the
        predicted body advance drifts from the real one by foot slip; the camera never sees
        the holes under the robot again).
    turn_room_m : float
        Offset limits are narrowed by this much on each side, so a stroke keeps room for the
        heading hold's turn.
    rephase_step_m, max_rephase_m : float
        When no offsets give every foot ground, step lengths this much (and multiples, up to
        ``max_rephase_m``) longer or shorter than the period are tried: that shifts every
        next touchdown together. 0 disables it.
    """

    phase_correction: bool = True
    foot_radius_m: float = 0.01
    min_margin_m: float = 0.002
    max_offset_m: float = 0.06
    max_offset_change_m: float = 0.06
    max_step_correction_m: float = 0.02
    resolution_m: float = 0.0005
    max_blind_steps: int = 4
    preferred_margin_m: float = 0.006
    heading_gain: float = 2.0
    heading_integral_gain: float = 0.3
    max_turn_rad: float = 0.0
    turn_room_m: float = 0.0
    carry_uncertainty_m: float = 0.0005
    rephase_step_m: float = 0.005
    max_rephase_m: float = 0.02
    phase_tolerance_m: float = 0.002

    def __post_init__(self):
        if int(self.max_blind_steps) != self.max_blind_steps or self.max_blind_steps < 0:
            raise ValueError(f'max_blind_steps must be an integer >= 0, got '
                             f'{self.max_blind_steps!r}')
        for name in ('foot_radius_m', 'min_margin_m', 'max_offset_m', 'max_offset_change_m',
                     'max_step_correction_m', 'resolution_m', 'preferred_margin_m',
                     'heading_gain', 'heading_integral_gain', 'max_turn_rad',
                     'rephase_step_m', 'max_rephase_m', 'turn_room_m', 'phase_tolerance_m',
                     'carry_uncertainty_m'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f'{name} must be a non-negative length in metres, got '
                                 f'{value!r}')
        if self.resolution_m <= 0:
            raise ValueError('resolution_m must be positive')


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


def _earlier_x(feet_x, earlier):
    """(legs (K,), world x (K,)) of the touchdowns before a leg's last, from the predictor's
    rows (leg, displacement) and where the feet stand now."""
    legs = earlier[:, 0].astype(int)
    return legs, feet_x[legs] + earlier[:, 1]


def _rephase_deltas(resolution, limit):
    """Step corrections to try, smallest first, alternating in sign (m)."""
    count = int(round(limit / resolution)) if resolution > 0 else 0
    return [sign * k * resolution for k in range(1, count + 1) for sign in (1.0, -1.0)]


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
    """

    def __init__(self, config, predictor, offset_limits=None, offset_check=None,
                 photograph_limits=None, photograph_check=None, turn_hook=None):
        self.config = config
        self._predict = predictor
        self._offset_limits = offset_limits
        self._offset_check = offset_check
        self._photograph_limits = photograph_limits
        self._photograph_check = photograph_check
        self._blind_steps = 0
        self._turn_hook = turn_hook
        self._turn = 0.0
        self._heading = None
        self._heading_sum = 0.0
        self._offsets = np.zeros(NUM_LEGS)
        self._map_lo = np.zeros(0)
        self._map_hi = np.zeros(0)
        self._map_age = np.zeros(0)  # steps each hole has been carried since it was seen
        self._known_x = -np.inf
        self.map_drift_m = 0.0
        self.phase_target_m = None
        self._forecasts, self._turn_key = {}, None
        self._planned_once = False
        self.last_plan = None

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
        if seen.size:
            keep = np.min(np.abs(old[:, None] - seen[None, :]), axis=1) > period / 2 \
                if old.size else np.zeros(0, bool)
        else:
            keep = np.ones(old.size, bool)
        lo = np.concatenate([self._map_lo[keep], seen - width / 2])
        hi = np.concatenate([self._map_hi[keep], seen + width / 2])
        age = np.concatenate([self._map_age[keep], np.zeros(seen.size)])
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

    def advance_map(self, body_advance_m):
        """Carry the hole map into the next footprint after the body moved forward (done by
        :meth:`plan` itself for the step it planned last)."""
        self._map_lo = self._map_lo - body_advance_m
        self._map_hi = self._map_hi - body_advance_m
        self._map_age = self._map_age + 1
        self._known_x -= body_advance_m

    def _holes(self):
        """Hole extents (lo, hi) grown by how uncertain each carried hole has become."""
        grow = self.config.carry_uncertainty_m * self._map_age
        return self._map_lo - grow, self._map_hi + grow

    @property
    def turn(self):
        """float: the turn per step of the last plan (rad)."""
        return self._turn

    def _hold_heading(self, heading):
        """PI heading hold: the turn per step for a measured heading error (rad)."""
        cfg = self.config
        if cfg.max_turn_rad <= 0 or heading is None:
            return self._turn
        limit = cfg.max_turn_rad
        if cfg.heading_integral_gain > 0:
            # Anti-windup: the sum alone never asks for more than the largest turn.
            bound = limit / cfg.heading_integral_gain
            self._heading_sum = float(np.clip(self._heading_sum + heading, -bound, bound))
        turn = -(cfg.heading_gain * heading + cfg.heading_integral_gain * self._heading_sum)
        return float(np.clip(turn, -limit, limit))

    def plan(self, period_m, spacing_m, holes, feet_x, blind=False, feet_y=None):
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
            # The previous plan was walked: carry the hole map into this footprint.
            self.advance_map(self.last_plan.body_advance_m)
            self.last_plan = None
        fresh = holes is not None and len(holes.centres_x) and not blind
        if fresh and holes.heading_rad is not None:
            self._heading = holes.heading_rad
        # No photograph, no heading measurement: walk straight rather than repeat the last turn.
        turn = self._hold_heading(self._heading) if fresh else 0.0
        self._forecasts = {}  # the predictor's state (the pause it starts from) moves on
        if self._turn_hook is not None:
            applied = self._turn_hook(turn)
            turn = turn if applied is None else float(applied)
        self._turn_key = turn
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
        step = float(period_m)
        centred = (period_m - width) / 2 - cfg.foot_radius_m
        try:
            base, advance, _ = self._forecast(step, self._offsets, self._offsets)
        except ValueError:
            if turn == 0.0 or self._turn_hook is None:
                raise
            # The held stroke cannot walk that turn: go straight this step.
            turn = 0.0
            self._turn_hook(0.0)
            self._turn_key = 0.0
            base, advance, _ = self._forecast(step, self._offsets, self._offsets)
        base = np.asarray(base, dtype=float)
        self.phase_target_m = None
        if cfg.phase_correction:
            # Move the whole footfall pattern, through the step length, towards the phase at
            # which every leg finds ground within offsets that can photograph; without one,
            # towards the median leg's centred landing.
            # At a good phase, the share of the correction all legs have in common (a slip
            # bias) still goes into the step, as far as the phase stays good.
            target, good_range = self._phase_target(feet_x + base, period_m, centred, step)
            self.phase_target_m = target
            shared = self._shared_correction(feet_x + base, period_m, centred) \
                if self._planned_once else 0.0
            if target is not None:
                shared = float(np.clip(shared, *good_range)) if target == 0.0 else target
            # The first step starts from the ready posture, before the holes: its length may
            # take the whole way to the target phase.
            limit = cfg.max_step_correction_m if self._planned_once else \
                max(cfg.max_step_correction_m, period_m / 2)
            corrected = step + float(np.clip(shared, -limit, limit))
            try:
                moved, moved_advance, _ = self._forecast(corrected, self._offsets,
                                                         self._offsets)
            except ValueError:
                pass  # the held offsets do not fit that step: correct with offsets alone
            else:
                step, base, advance = corrected, np.asarray(moved, float), moved_advance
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
            np.max(feet_x + base) + step + 2 * cfg.rephase_step_m <= self._known_x
        try:
            plan = self._attempt(step, feet_x, base, advance, centred, allow_blind)
        except ValueError as first_error:
            if not cfg.phase_correction or cfg.rephase_step_m <= 0:
                raise
            # Re-phase the whole pattern: a step a little longer or shorter than the period
            # moves every next touchdown together (the next plan returns to the period).
            # Around the phase-seeking step first, then around the period itself.
            plan = None
            deltas = _rephase_deltas(cfg.rephase_step_m, cfg.max_rephase_m)
            tried = {round(step, 6)}
            trials = [step + d for d in deltas] + [float(period_m) + d for d in [0.0] + deltas]
            if not self._planned_once:
                # The first step (before the holes) may take any length within half a period:
                # the nearest to the phase-seeking one that works.
                grid = period_m + cfg.rephase_step_m * np.arange(
                    -int(period_m / 2 / cfg.rephase_step_m),
                    int(period_m / 2 / cfg.rephase_step_m) + 1)
                trials = sorted(grid.tolist(), key=lambda t: abs(t - step)) + trials
            for trial in trials:
                if round(trial, 6) in tried:
                    continue
                tried.add(round(trial, 6))
                try:
                    moved, moved_advance, _ = self._forecast(trial, self._offsets,
                                                             self._offsets)
                    plan = self._attempt(trial, feet_x, moved, moved_advance, centred,
                                         allow_blind)
                    break
                except ValueError:
                    continue
            if plan is None:
                raise first_error from None
        plan = dataclasses.replace(plan, blind=blind, turn_rad=turn, heading_rad=self._heading)
        if blind and np.max(plan.touchdowns_x_m) > self._known_x:
            raise ValueError(f'a blind step would land '
                             f'{np.max(plan.touchdowns_x_m) - self._known_x:.3f} m beyond the '
                             f'ground the last photograph showed')
        offsets = plan.offsets_m
        self._blind_steps = self._blind_steps + 1 if blind else 0
        self._turn = turn
        self._offsets = offsets
        self._planned_once = True
        self.last_plan = plan
        return plan

    def _attempt(self, step, feet_x, base, advance, centred, allow_blind):
        """The plan for one step length, or ValueError saying which foot finds no ground."""
        cfg = self.config
        if cfg.phase_correction or not self._planned_once:
            plan = self._best_plan(step, feet_x, base, centred, allow_blind)
        else:
            plan = self._evaluate(step, self._offsets.copy(), feet_x + base, advance)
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

    def _limits(self, source, step, room=None):
        cfg = self.config
        lower, upper = np.full(NUM_LEGS, -cfg.max_offset_m), np.full(NUM_LEGS, cfg.max_offset_m)
        for limits in (self._offset_limits, source):
            if limits is not None:
                lo, hi = limits(step)
                # Keep room for the heading hold: a turn moves each stroke end by up to
                # turn_room_m, and offsets at a limit would leave the heading uncorrected.
                room = cfg.turn_room_m if room is None else room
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

    def _plan_within(self, step, feet_x, base, centred, lower, upper):
        _, _, earlier = self._forecast(step, self._offsets, self._offsets)
        offsets = self._feasible(step, self._choose_offsets(
            feet_x + base, centred, lower, upper, earlier_x=_earlier_x(feet_x, earlier)))
        moved, advance, earlier = self._forecast(step, self._offsets, offsets)
        return self._evaluate(step, offsets, feet_x + moved, advance,
                              earlier_x=_earlier_x(feet_x, earlier))

    def _best_plan(self, step, feet_x, base, centred, allow_blind):
        """The best offsets whose pause can photograph; if they leave a foot less than the
        preferred ground and a blind step is allowed, the best within the CPG's whole range."""
        cfg = self.config
        restricted = None
        if self._photograph_limits is not None or self._photograph_check is not None:
            try:
                restricted = self._plan_within(step, feet_x, base, centred,
                                               *self._limits(self._photograph_limits, step))
            except ValueError:
                restricted = None
            if restricted is not None and not restricted.photograph_next:
                restricted = None  # per-leg limits; together the legs may still not pitch
        if restricted is not None and (
                not allow_blind or restricted.margins_m.min() >= cfg.preferred_margin_m):
            return restricted
        free = self._plan_within(step, feet_x, base, centred, *self._limits(None, step))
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

    def phase_quality(self, landing_x, period, centred_margin, lower, upper):
        """Least ground over the legs, per shift of the whole footfall pattern.

        Parameters
        ----------
        landing_x : numpy.ndarray, shape (6,)
            Next touchdowns with the current offsets (m, the rows' coordinate).
        period, centred_margin : float
            Hole period, and the ground a foot centred in its gap has (m).
        lower, upper : numpy.ndarray, shape (6,)
            Offset limits per leg (m).

        Returns
        -------
        shifts : numpy.ndarray, shape (K,)
            Shifts of every touchdown together (m, + forward), over one period.
        quality : numpy.ndarray, shape (K,)
            For each shift, the least over the legs of the most ground (m, up to
            ``centred_margin``) a leg can land with by an offset within its limits.
        """
        res = max(self.config.resolution_m, 0.0005)
        half = int(round(period / 2 / res))
        shifts = np.arange(-half, half) * res  # an exact 0: no move when none is needed
        lo, hi = self._holes()
        quality = np.full(shifts.size, np.inf)
        for leg in range(NUM_LEGS):
            changes = np.arange(lower[leg], upper[leg] + res / 2, res) - self._offsets[leg]
            if changes.size == 0:
                changes = np.zeros(1)
            x = landing_x[leg] + shifts[:, None] + changes[None, :]
            margins = hole_margins(x.ravel(), lo, hi, self.config.foot_radius_m)
            best = np.minimum(margins.reshape(x.shape), centred_margin).max(axis=1)
            quality = np.minimum(quality, best)
        return shifts, quality

    def _phase_target(self, landing_x, period, centred_margin, step):
        """The pattern shift to move towards, and the good range around the current phase.

        The target is the nearest shift whose quality (:meth:`phase_quality`, offsets that can
        photograph) is within ``phase_tolerance_m`` of the best, reached without passing a
        shift at which some leg finds no ground even with the CPG's whole offset range.

        Returns
        -------
        move : float or None
            The shift (m); None when no shift qualifies or no hole is near.
        good_range : tuple of float or None
            With ``move == 0``, the shifts (lowest, highest; m) the current phase can move by
            and stay good.
        """
        cfg = self.config
        if cfg.phase_tolerance_m <= 0 or self._map_lo.size == 0:
            return None, None
        shifts, quality = self.phase_quality(landing_x, period, centred_margin,
                                             *self._limits(self._photograph_limits, step, 0.0))
        best = float(quality.max())
        if not np.isfinite(best) or best < cfg.min_margin_m:
            return None, None
        target = quality >= best - cfg.phase_tolerance_m
        _, walkable = self.phase_quality(landing_x, period, centred_margin,
                                         *self._limits(None, step, 0.0))
        walkable = walkable >= cfg.min_margin_m
        # Shifts are a circle of one period: search outwards from 0 both ways, through
        # walkable shifts only (the pattern moves at most max_step_correction_m a step).
        count, zero = shifts.size, int(np.argmin(np.abs(shifts)))

        def scan(sign):
            for distance in range(count):
                index = (zero + sign * distance) % count
                if distance and not walkable[index]:
                    return None
                if target[index]:
                    return sign * distance
            return None

        found = [d for d in (scan(1), scan(-1)) if d is not None]
        if not found:
            return None, None
        res = shifts[1] - shifts[0]
        move = min(found, key=abs)
        if move:
            return float(move * res), None  # shifts[zero] is exactly 0
        # Already at a good phase: how far it extends either way.
        ends = []
        for sign in (1, -1):
            distance = 0
            while distance < count - 1 and target[(zero + sign * (distance + 1)) % count]:
                distance += 1
            ends.append(sign * distance * res)
        return 0.0, (float(ends[1]), float(ends[0]))

    def _shared_correction(self, landing_x, period, centred_margin):
        """Median over the legs near holes of the move that would centre each landing."""
        res = self.config.resolution_m
        deltas = np.arange(-period / 2, period / 2 + res / 2, res)
        moves = []
        for leg in range(NUM_LEGS):
            margins = hole_margins(landing_x[leg] + deltas, *self._holes(),
                                   self.config.foot_radius_m)
            if np.min(margins) > centred_margin:
                continue  # no hole within half a period: this leg does not care
            margins = np.minimum(margins, centred_margin)
            good = margins >= margins.max() - res
            moves.append(deltas[good][np.argmin(np.abs(deltas[good]))])
        return float(np.median(moves)) if moves else 0.0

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
