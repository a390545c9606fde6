"""What the footfall planner asks of the walk it plans for: the :class:`TouchdownPredictor`
protocol, and the planner's memoised forecasts on it (pure, no rclpy).

The gait manager's predictor is the CPG twin (:class:`~.step_planning.TwinPlanner`); tests use
simpler models of a walk.
"""

import math
import typing

import numpy as np

from hexfft_interfaces.joints import NUM_LEGS

ENTRY_GRID_M = 0.02
"""Step lengths (m) at which :meth:`TouchdownPredictor.entry_forecast` is asked: its
multiples."""


class TouchdownPredictor(typing.Protocol):
    """The walk the footfall planner plans for: its touchdowns, its limits and its checks.

    The planner asks these questions of the CPG (through its twin,
    :class:`~.step_planning.TwinPlanner`). Lengths in metres, turns in radians, offsets per leg
    in canonical order (``lf, rf, lm, rm, lr, rr``, + forward). A method may answer None where
    its docstring says so: the planner then does without that knowledge.
    """

    def predict(self, step_length, offsets_from, offsets_to):
        """The next step's touchdowns from a pause, with the turn of the last :meth:`set_turn`.

        Parameters
        ----------
        step_length : float
        offsets_from, offsets_to : numpy.ndarray, shape (6,)
            The stroke offsets the legs stand in now, and those of the step.

        Returns
        -------
        displacements : numpy.ndarray, shape (6,)
            World x displacement of each foot's last touchdown in the step (where it stands at
            the next pause) from where it stands now (m).
        advance : float
            Body advance over the step (m).
        earlier : array_like, shape (K, 2), optional third item
            The touchdowns before a leg's last one in the step, as rows (leg, displacement):
            they must find ground too (a walk from the ready posture steps each leg twice).

        Raises
        ------
        ValueError
            For a stroke the walk cannot take.
        """

    def set_turn(self, turn_rad):
        """Walk every following prediction and check with this turn per step.

        Returns
        -------
        float or None
            The turn applied (it may be less than asked); None: as asked.
        """

    def check_stroke(self, step_length, offsets):
        """Raise ValueError for a stroke (step length and offsets (6,)) the walk refuses."""

    def offset_limits(self, step_length):
        """Per-leg offsets the walk takes at a step length.

        Returns
        -------
        (lower, upper) : numpy.ndarray, shape (6,) each, or None
            None: no limit but the planner's ``max_offset_m``.
        """

    def photograph_limits(self, step_length):
        """As :meth:`offset_limits`, for offsets whose pause can take the photograph posture.

        Returns
        -------
        (lower, upper) : numpy.ndarray, shape (6,) each, or None
            None: every pause can photograph (no restriction).
        """

    def can_photograph(self, step_length, offsets):
        """bool: the pause a step with this stroke ends in can take the photograph posture."""

    def step_shares(self, period):
        """From a pause after a step of ``period`` (m), how far each leg's next touchdown moves
        per metre of step change (``k_i``, shape (6,)); None: the planner measures them with
        :meth:`predict` from the current pause."""

    def entry_forecast(self, step_length):
        """Each leg's last touchdown (displacement (6,), m) in a walk from the ready posture at
        this step, zero offsets and no turn, asked only at multiples of :data:`ENTRY_GRID_M`
        (so it can be made ahead and kept); None: not made ahead (the planner asks
        :meth:`predict` instead, on a grid anchored at the period).

        Raises
        ------
        ValueError
            For a step the walk cannot take.
        """

    def step_range(self):
        """(float, float) or None: the shortest and longest step the walk takes (m). With it,
        the first step's search ranks its trials on the held stroke interpolated between
        :meth:`entry_forecast` answers at the multiples of :data:`ENTRY_GRID_M` within it,
        instead of forecasting each trial's."""


def missing_methods(predictor):
    """list of str: the :class:`TouchdownPredictor` methods ``predictor`` lacks (sorted)."""
    names = (name for name, value in vars(TouchdownPredictor).items()
             if not name.startswith('_') and callable(value))
    return sorted(name for name in names if not callable(getattr(predictor, name, None)))


def earlier_x(feet_x, earlier):
    """(legs (K,), world x (K,)) of the touchdowns before a leg's last, from the predictor's
    rows (leg, displacement) and where the feet stand now."""
    legs = earlier[:, 0].astype(int)
    return legs, feet_x[legs] + earlier[:, 1]


class Forecasts:
    """The forecasts of :class:`~.footfall_planner.FootfallPlanner` (a part of it: it works on
    the planner's own state): the predictor's answers for the held stroke and for a plan's
    own, memoised within one plan."""

    def _forecast(self, step, offsets_from, offsets_to):
        """The predictor's answer as (final (6,), advance, earlier (K, 2)), memoised within
        one :meth:`plan` (a prediction simulates the whole step)."""
        key = (float(step), tuple(np.asarray(offsets_from, float)),
               tuple(np.asarray(offsets_to, float)), self._turn_key)
        if key not in self._forecasts:
            answer = self._predictor.predict(step, offsets_from, offsets_to)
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
        k = self._shares_at(reference, base)
        return base + k * (period - reference), advance + (period - reference), earlier

    def _held_on_grid(self, step):
        """The held stroke at ``step``, as :meth:`_held_forecast`, interpolated between its
        forecasts at the multiples of :data:`ENTRY_GRID_M` on either side: the first step's
        search ranks its trials on it (from the ready posture: within 0.035 mm of the
        forecast, body advance exact, over the whole step range, measured every 1.5 mm), so
        it waits for two or three walks instead of one per trial. A forecast where no
        ``step_range`` is known, or the grid steps leave it, or their touchdowns differ in
        kind."""
        step_range = self._predictor.step_range()
        if step_range is None:
            return self._held_forecast(step)
        index = math.floor(step / ENTRY_GRID_M)
        lower, upper = round(index * ENTRY_GRID_M, 6), round((index + 1) * ENTRY_GRID_M, 6)
        shortest, longest = (float(v) for v in step_range)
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

    def _shares_at(self, period, base):
        """``k_i`` at ``period``: the predictor's, else measured (:meth:`_step_shares`) from
        the held stroke's touchdowns ``base`` there."""
        k = self._predictor.step_shares(period)
        return self._step_shares(period, base) if k is None else np.asarray(k, dtype=float)

    def _step_shares(self, period, base):
        """``k_i``: how far each leg's next touchdown moves per metre of step change."""
        delta = 0.005  # m: the shares are constant over the step range (within 0.01)
        try:
            moved, _, _ = self._held_forecast(period + delta)
        except ValueError:
            moved, _, _ = self._held_forecast(period - delta)
            delta = -delta
        return (np.asarray(moved, dtype=float) - np.asarray(base, dtype=float)) / delta
