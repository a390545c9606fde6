"""The footfall planner's step search: the step length chosen by a search over the phase of
the footfall pattern against the holes (pure, no rclpy).

A step ``period + s`` moves each leg's next touchdown by ``k_i s`` and every later touchdown by
``s``: the step length moves the pattern's phase. :class:`StepSearch` builds per-leg periodic
tables of the ground each leg can land on, searches a few steps ahead for the way to a phase
that keeps every foot clear, and checks the best-scored step lengths exactly (see the
footfall planner's module text). It is that part of :class:`~.footfall_planner.FootfallPlanner`.

Where the hole map holds a change of spacing (runs of two periods,
:func:`~.hole_map.field_changes`), the field is not periodic and a phase says nothing: the
search then works on the landing positions themselves (:meth:`StepSearch._path_values_along`),
over the holes the map carries and, past them, the far run continued at its own period.
"""

import math

import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d

from hexfft_bringup.gait.hole_map import field_changes, hole_margins
from hexfft_bringup.gait.touchdown_predictor import ENTRY_GRID_M
from hexfft_interfaces.joints import NUM_LEGS

TRANSITION_OVERSTEP_M = 0.01
"""Longest step across a change of spacing beyond the longer period (m): from a pause after a
step much longer than the field's, a leg with a forward offset is put down again before it
walks (14.1 cm after 12 cm holes, lf 10 mm forward: 9 mm back, into a hole's edge), a touchdown
the step search does not see ahead."""

_TRANSITION_TRIALS = 4
"""How many times ``max_step_trials`` a search across a change of spacing tries."""


def _lookup(table, x, reference, res, size):
    """Values of the per-leg periodic tables (6, size) at landings ``x`` (6, ...) (m)."""
    index = np.round((np.asarray(x) - reference) / res).astype(int) % size
    legs = np.arange(NUM_LEGS).reshape((NUM_LEGS,) + (1,) * (index.ndim - 1))
    return table[legs, index]


class StepSearch:
    """The step search of :class:`~.footfall_planner.FootfallPlanner` (a part of it: it works
    on the planner's own state)."""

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
            k = self._shares_at(period, base)

        onward_k = k if modelled else None

        def search_key(plan, score):
            # A step that lands now but leaves some leg no ground for the step after it is a
            # dead end (the robot stops a step later): it ranks below every step with a way on.
            onward = self._onward_ground(plan, period, onward_k)
            return (onward >= cfg.min_margin_m, plan.photograph_next,
                    min(float(plan.margins_m.min()), cfg.preferred_margin_m),
                    min(onward, cfg.preferred_margin_m), score)

        trials = cfg.max_step_trials
        if self._planned_once and field_changes(0.5 * (self._map_lo + self._map_hi)) is not None:
            # Across a change of spacing the legs on either field rank the steps differently
            # from the exact checks more often (each field's own limits and shares): more of
            # them are tried (a trial the model does not make best costs no forecast).
            trials *= _TRANSITION_TRIALS
        for index in order[:trials]:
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
            # Done at the first with ample ground now and after: the look-ahead is a model
            # (a millimetre or two off the twin), so a way on with just min_margin_m is not.
            if plan.photograph_next and \
                    min(plan.margins_m.min(), key[3]) >= cfg.preferred_margin_m:
                break
        if best is None:
            raise first_error
        return best

    def _onward_ground(self, plan, period, k=None):
        """The least ground (m) over the legs that the step after ``plan`` can keep at best,
        against a drift of the map by up to ``+-drift_m`` that the next photograph may show
        (the next plan sees it before it chooses): a look-ahead of one step, on the model.

        From the pause after a step ``L1`` a step ``L2`` moves leg ``i``'s touchdown by
        ``L1 + k_i (L2 - L1)`` plus its offset change; each leg may take any offset within the
        CPG's limits at ``L2`` (narrowed for the heading hold) and within
        ``max_offset_change_m`` of the plan's, and ``L2`` any step the search could take next
        (the period, or the runs' periods across a change of spacing, +-
        ``max_step_correction_m``). The holes are the map's, grown as for one step more, and
        continued past the farthest at the far run's period. Legs are taken one by one (their
        clearance is left to the plan's own check): an upper bound of what the next plan can
        find, so a value below ``min_margin_m`` means the next step has no safe footfall.

        Parameters
        ----------
        plan : Plan
            The step considered (its touchdowns in the current footprint, m).
        period : float
            Hole period (m).
        k : numpy.ndarray, shape (6,), optional
            Shares of the step change, where the predictor has none (``step_shares``) at
            ``period``; with neither, no look-ahead (inf).

        Returns
        -------
        float
            inf when no hole is known near.
        """
        cfg = self.config
        if self._map_lo.size == 0:
            return math.inf
        step1 = float(plan.step_length_m)
        # The shares at the period (the search's own; constant within 0.01 over the step
        # range): those at each trial's length would cost two simulated walks per millimetre.
        shares = self._predictor.step_shares(period)
        if shares is not None:
            k = np.asarray(shares, dtype=float)
        if k is None:
            return math.inf  # no model of the step after: no look-ahead
        centres = 0.5 * (self._map_lo + self._map_hi)
        runs = field_changes(centres)
        periods = [period] if runs is None else [period] + [run.period_m for run in runs]
        far = period if runs is None else runs[-1].period_m
        res = cfg.step_resolution_m
        low, high = min(periods) - cfg.max_step_correction_m, \
            max(periods) + cfg.max_step_correction_m
        steps = self._predictor.step_range()
        if steps is not None:
            low, high = max(low, steps[0]), min(high, steps[1])
        if high < low:
            return -math.inf
        lengths = np.arange(low, high + res / 2, res) + self.slip_bias_m
        lo, hi = self._holes()
        grow = cfg.carry_uncertainty_m + self.error_per_step_m
        lo, hi = lo - grow, hi + grow
        # The field past the farthest hole known, at the far run's period.
        last = int(np.argmax(hi))
        reach = float(np.max(plan.touchdowns_x_m)) + high + 2 * cfg.max_offset_m
        more = np.arange(1, max(0, math.ceil((reach - hi[last]) / far)) + 1) * far
        lo, hi = np.concatenate([lo, lo[last] + more]), np.concatenate([hi, hi[last] + more])
        offsets = np.asarray(plan.offsets_m, dtype=float)
        grid = np.arange(-cfg.max_offset_m, cfg.max_offset_m + 1e-9, cfg.resolution_m * 2)
        change = min(2 * cfg.max_offset_m, cfg.max_offset_change_m)
        drifts = np.linspace(-cfg.drift_m, cfg.drift_m, 5) if cfg.drift_m > 0 else np.zeros(1)
        touchdowns = np.asarray(plan.touchdowns_x_m, dtype=float)
        # Only the holes the next touchdowns can reach count (fewer to measure against).
        near = (hi >= touchdowns.min() + low - step1 - 2 * cfg.max_offset_m - 0.05) & \
            (lo <= touchdowns.max() + high + 2 * cfg.max_offset_m + 0.05)
        lo, hi = lo[near], hi[near]
        if lo.size == 0:
            return math.inf
        ground = np.full((drifts.size, lengths.size), -np.inf)
        for j, step2 in enumerate(lengths):
            lower, upper = self._limits(None, float(step2))
            lower = np.maximum(lower, offsets - change)
            upper = np.minimum(upper, offsets + change)
            allowed = (grid[None, :] >= lower[:, None] - 1e-12) & \
                (grid[None, :] <= upper[:, None] + 1e-12)
            # Where each leg lands with each offset (6, M), from where it stands after plan,
            # against the holes moved by each drift (D, 6, M).
            x = touchdowns[:, None] + step1 + k[:, None] * (step2 - step1) + grid[None, :] - \
                offsets[:, None]
            shifted = x[None, :, :] - drifts[:, None, None]
            margins = hole_margins(shifted.ravel(), lo, hi,
                                   cfg.foot_radius_m).reshape(shifted.shape)
            margins = np.where(allowed[None], margins, -np.inf)
            ground[:, j] = margins.max(axis=2).min(axis=1)
        return float(ground.max(axis=1).min())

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
        centres = 0.5 * (self._map_lo + self._map_hi)
        runs = field_changes(centres) if not first and centres.size else None
        count = int(round(limit / cfg.step_resolution_m))
        shifts = np.arange(-count, count + 1) * cfg.step_resolution_m
        if runs is not None:
            shifts = self._transition_shifts(period, runs)
        penalty = cfg.step_change_cost * np.abs(shifts)
        if centres.size == 0:
            return shifts, -penalty
        res = max(cfg.resolution_m, 0.0005)
        size = int(round(period / res))
        reference = float(centres.max())
        # The holes as the exact checks see them: grown by the measured odometry error.
        width = float(np.median(self._map_hi - self._map_lo)) + \
            2 * self.touchdown_uncertainty_m
        lower, upper = self._limits(self._predictor.photograph_limits(period), period)
        if cfg.search_offset_m > 0:
            # Phases that need a leg far off its stroke centre strain it and bring lf and lm
            # (rf and rm) within their clearance: the search plans with a narrower range.
            lower = np.maximum(lower, -cfg.search_offset_m)
            upper = np.minimum(upper, cfg.search_offset_m)
        table = self._landing_table(period, width, reference, lower, upper, centred, size, res)
        base, _, _ = self._held_near(period)
        landing = feet_x + np.asarray(base, dtype=float)
        k = self._shares_at(period, base)
        if runs is not None:
            now, values = self._path_values_along(period, landing, k, runs, lower, upper,
                                                  centred, res, shifts)
            score = np.minimum(now(shifts), values(shifts))
            return shifts, score - penalty
        if not first:
            now, values = self._path_values(landing, k, table, reference, res, size)
            score = np.minimum(now(shifts), values(shifts))
            return shifts, score - penalty
        # The entry from the ready posture moves each leg by its own share of the step (the
        # touchdowns come from forecasts on a 2 cm grid, over which they are all but linear;
        # each forecast is a simulated walk); the steps after it follow the model. With an
        # entry forecast from the predictor the grid is the fixed one it may have made ahead (the
        # first plan then waits for none of those walks).
        lengths = period + shifts
        at = ENTRY_GRID_M * np.arange(math.floor(lengths.min() / ENTRY_GRID_M),
                                      math.ceil(lengths.max() / ENTRY_GRID_M) + 1) - period
        forecasts = self._entry_grid(period, at, self._predictor.entry_forecast)
        if forecasts is None:  # none made ahead: the predictor's walks, on a grid at the period
            at = np.unique(np.concatenate([shifts[::8], shifts[-1:]]))
            forecasts = self._entry_grid(period, at,
                                         lambda length: self._held_forecast(length)[0])
        grid, entry = forecasts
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

    @staticmethod
    def _entry_grid(period, at, forecast):
        """The walks from the ready posture at steps ``period + at`` (m) that the CPG can walk,
        as (shifts (G,) list, touchdowns list of (6,)); None when ``forecast`` answers None
        (its forecasts were not made ahead)."""
        grid, entry = [], []
        for s in at:
            try:
                answer = forecast(period + float(s))
            except ValueError:
                continue  # outside the step lengths the CPG can walk
            if answer is None:
                return None
            entry.append(np.asarray(answer, dtype=float))
            grid.append(float(s))
        return grid, entry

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

    def _transition_shifts(self, period, runs):
        """Step changes (m) to try where the map holds a change of spacing: from the shortest
        run's period less ``max_step_correction_m`` to the longest's plus
        :data:`TRANSITION_OVERSTEP_M`, within the steps the CPG walks (a step between the two
        periods keeps both fields' legs near their gaps)."""
        cfg = self.config
        periods = [run.period_m for run in runs]
        low = min(periods) - cfg.max_step_correction_m - period
        high = max(periods) + TRANSITION_OVERSTEP_M - period
        steps = self._predictor.step_range()
        if steps is not None:
            low, high = max(low, steps[0] - period), min(high, steps[1] - period)
        res = cfg.step_resolution_m
        return np.arange(math.ceil(low / res - 1e-9), math.floor(high / res + 1e-9) + 1) * res

    def _ground_along(self, x_lo, x_hi, far_period, lower, upper, centred, res):
        """(6, M) per leg, the most ground (up to ``centred``) it can land on with an offset
        within its limits (``lower``, ``upper`` (6,)) and a change within
        ``max_offset_change_m``, from a touchdown at ``x_lo + j res`` (m): over the map's
        holes as the exact checks see them (grown), continued past the farthest one at
        ``far_period``."""
        lo, hi = self._holes()
        last = int(np.argmax(hi))
        more = np.arange(1, max(0, math.ceil((x_hi + 0.1 - hi[last]) / far_period)) + 1) * \
            far_period
        lo, hi = np.concatenate([lo, lo[last] + more]), np.concatenate([hi, hi[last] + more])
        # An offset moves at most max_offset_change_m a step (the offset choice's own reach).
        reach = int(math.ceil(min(2 * self.config.max_offset_m,
                                  self.config.max_offset_change_m) / res))
        cells = int(math.ceil((x_hi - x_lo) / res)) + 1
        x = x_lo + np.arange(-reach, cells + reach) * res
        ground = np.minimum(hole_margins(x, lo, hi, self.config.foot_radius_m), centred)
        table = np.empty((NUM_LEGS, cells))
        for leg in range(NUM_LEGS):
            first = int(math.floor((lower[leg] - self._offsets[leg]) / res + 1e-9))
            last_cell = int(math.ceil((upper[leg] - self._offsets[leg]) / res - 1e-9))
            first = max(min(first, 0), -reach)
            last_cell = min(max(last_cell, 0), reach)
            width = last_cell - first + 1
            # best[j] = max(ground[j - width // 2 ... j + (width - 1) // 2])
            best = maximum_filter1d(ground, size=width, mode='nearest')
            start = reach + first + width // 2
            table[leg] = best[start:start + cells]
        return table

    def _band_limits(self, step, lower, upper):
        """The search's offset limits at ``step`` (m): the predictor's photograph limits there
        (else ``lower``, ``upper``), whole: across a change of spacing the legs on the field
        left behind need their whole range (``search_offset_m`` does not narrow them)."""
        limits = self._predictor.photograph_limits(step)
        if limits is None:
            return lower, upper
        return self._limits(limits, step)

    def _path_values_along(self, period, landing, k, runs, lower, upper, centred, res,
                           shifts):
        """As :meth:`_path_values`, on a field that changes its spacing: the legs' touchdowns
        ``n`` steps on lie at ``landing + n period`` plus the steps' changes so far (and
        ``k_i`` times this step's own), and the ground is looked up where they land, over
        ``horizon_steps`` steps; the last must keep every foot ``phase_margin_m`` clear
        under a drift of ``+-drift_m``, holding the step. Each step changes by one of
        ``shifts`` (m, from ``period``).

        Returns ``now(s)`` and ``values(s)`` (callables of shifts in m), as
        :meth:`_path_values`.
        """
        cfg = self.config
        horizon = max(1, cfg.horizon_steps)
        step = max(1, int(round(cfg.step_resolution_m / res)))
        moves = np.unique(np.round(np.asarray(shifts) / res / step).astype(int)) * step
        reach = int(np.abs(moves).max()) if moves.size else 0  # in cells
        span = (horizon + 1) * reach + int(round(cfg.drift_m / res)) + 1
        x_lo = float(landing.min()) - span * res
        x_hi = float(landing.max()) + (horizon + 1) * period + span * res
        # The offset limits change with the step length (2 cm of step moves a front leg's by
        # 5-7 mm): one table per 5 mm of step, each with the limits there.
        band_m = 0.005
        bands = np.round((period + moves * res) / band_m).astype(int)
        known, band_of_move = np.unique(bands, return_inverse=True)
        tables = np.stack([self._ground_along(
            x_lo, x_hi, runs[-1].period_m, *self._band_limits(band * band_m, lower, upper),
            centred, res) for band in known])
        hold_band = int(np.argmin(np.abs(known * band_m - period)))
        # The steps after this one land where the next photographs find the holes: the map
        # moves by the foot slip they show (+-drift_m), so their ground is the least within it.
        drift = int(round(cfg.drift_m / res))
        later = minimum_filter1d(tables, size=2 * drift + 1, axis=2, mode='nearest')
        cells = tables.shape[2]
        legs = np.arange(NUM_LEGS)[:, None, None]
        sigma = np.arange(-span, span + 1)  # cumulative change of the steps so far, in cells

        def ground(n, shift_cells, move_cells, band):
            """(S, C): least over the legs at step ``n`` from changes so far ``shift_cells``
            (S,) with this step's ``move_cells`` (C,), on the tables ``band`` (C,)."""
            x = landing[:, None, None] + n * period + \
                (shift_cells[None, :, None] + k[:, None, None] * move_cells[None, None, :]) * res
            index = np.clip(np.round((x - x_lo) / res).astype(int), 0, cells - 1)
            source = tables if n == 0 else later
            return source[band[None, None, :], legs, index].min(axis=0)

        hold = ground(horizon, sigma, np.zeros(1), np.array([hold_band]))[:, 0]
        values = np.minimum(hold, cfg.phase_margin_m)
        for n in range(horizon - 1, 0, -1):
            onward_index = np.arange(sigma.size)[:, None] + moves[None, :]
            valid = (onward_index >= 0) & (onward_index < sigma.size)
            onward = np.where(valid, values[np.clip(onward_index, 0, sigma.size - 1)],
                              -np.inf)
            values = np.minimum(ground(n, sigma, moves, band_of_move), onward).max(axis=1)

        def now(shifts):
            shifts = np.asarray(shifts, dtype=float)
            band = np.searchsorted(known, np.round((period + shifts) / band_m).astype(int))
            return ground(0, np.zeros(1), shifts / res,
                          np.clip(band, 0, known.size - 1))[0]

        def onward_from(shifts):
            index = np.round(np.asarray(shifts) / res).astype(int) + span
            return values[np.clip(index, 0, sigma.size - 1)]
        return now, onward_from
