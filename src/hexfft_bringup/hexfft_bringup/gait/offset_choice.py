"""The footfall planner's offset choice: per leg, the stroke offset that lands its foot on the
most ground within the CPG's limits (pure, no rclpy).

:class:`OffsetChoice` is that part of :class:`~.footfall_planner.FootfallPlanner`: the limits
(the CPG's, and those whose pause can photograph, narrowed to keep room for the heading hold),
the smallest offset change that gives a foot ample ground, and the preference for a pause that
can photograph. :func:`offset_limits_by_bisection` finds a CPG's per-leg limits.
"""

import numpy as np

from hexfft_bringup.gait.hole_map import hole_margins
from hexfft_bringup.gait.touchdown_predictor import earlier_x
from hexfft_interfaces.joints import NUM_LEGS


class OffsetChoice:
    """The offset choice of :class:`~.footfall_planner.FootfallPlanner` (a part of it: it works
    on the planner's own state)."""

    def _limits(self, extra, step, room=None):
        """Offset limits (lower (6,), upper (6,)) at ``step``: ``max_offset_m``, the
        predictor's offset limits and ``extra`` (lower, upper) or None, each narrowed by the
        room kept for the heading hold."""
        cfg = self.config
        lower, upper = np.full(NUM_LEGS, -cfg.max_offset_m), np.full(NUM_LEGS, cfg.max_offset_m)
        for limits in (self._predictor.offset_limits(step), extra):
            if limits is not None:
                lo, hi = limits
                # Keep room for the heading hold: a turn moves each stroke end by up to
                # turn_room_m, and offsets at a limit would leave the heading uncorrected.
                room = self._turn_room if room is None else room
                lo, hi = np.minimum(lo + room, 0.0), np.maximum(hi - room, 0.0)
                lower, upper = np.maximum(lower, lo), np.minimum(upper, hi)
        return lower, upper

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
            feet_x + base, enough, lower, upper, earlier_x=earlier_x(feet_x, earlier)))
        change = offsets - self._offsets
        moved_earlier = earlier.copy()
        if moved_earlier.size:
            moved_earlier[:, 1] += change[moved_earlier[:, 0].astype(int)]
        plan = self._evaluate(step, offsets, feet_x + base + change, advance,
                              earlier_x=earlier_x(feet_x, moved_earlier))
        return self._exact(plan, feet_x) if exact else plan

    def _best_plan(self, step, feet_x, base, advance, centred, allow_blind, earlier=None,
                   exact=True):
        """The best offsets whose pause can photograph; if they leave a foot less than the
        preferred ground and a blind step is allowed, the best within the CPG's whole range."""
        cfg = self.config
        restricted = None
        try:
            photograph = self._predictor.photograph_limits(step)
            if photograph is not None:
                restricted = self._plan_within(step, feet_x, base, advance, centred,
                                               *self._limits(photograph, step),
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
        error = None
        for fraction in np.linspace(1.0, 0.0, 11):
            trial = self._offsets + fraction * (offsets - self._offsets)
            try:
                self._predictor.check_stroke(step, trial)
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
