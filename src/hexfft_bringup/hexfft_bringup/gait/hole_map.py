"""The footfall planner's hole map: holes seen in photographs, carried along by the predicted
body advance (pure, no rclpy).

The camera does not see the ground under the robot, so the planner keeps the holes of earlier
photographs in the current ``base_footprint``: each photograph's holes replace the carried ones
near them, the carried map moves by the drift the holes seen again show (foot slip), and every
carried hole grows by ``carry_uncertainty_m`` per step since it was last seen. That drift,
photograph by photograph, is the robot's own odometry error estimate
(:class:`~.error_estimate.OdometryError`): every hole grows by it too, per step a touchdown
lies after the photograph.
:class:`HoleMap` is that part of :class:`~.footfall_planner.FootfallPlanner`.
"""

import dataclasses
import math

import numpy as np

from hexfft_perception.fields import split_runs

FIELD_CHANGE_M = 0.004
"""Least difference between the periods of two runs of the hole map for a change of spacing (m):
a carried map scatters by a millimetre or two, a change is centimetres."""


SCALE_MISMATCH_M = 0.0015
"""Largest difference (m), end to end, between the shifts of the holes a photograph sees again
(a line fitted through them against the carried centres) for the shifts to be odometry: a body
that walked short moves every hole alike, a camera posed off its calibration scales the view
(tilted 0.2-0.3 degree, the body resting on four feet of six, it read the holes 2-4 % nearer
with the distance: 1.7-4.5 mm over one or two periods). Centres are measured to about 0.5 mm."""


def scale_mismatch(carried_x, seen_x):
    """How far a photograph's holes disagree with the carried ones they match in scale.

    Parameters
    ----------
    carried_x, seen_x : array_like, shape (N,)
        Centres (m) of the same holes in the carried map and in the photograph.

    Returns
    -------
    float
        The least-squares slope of the shifts ``seen - carried`` against ``carried`` times the
        span of ``carried`` (m; 0.003: the farthest hole moved 3 mm more than the nearest);
        0 with fewer than two distinct holes.
    """
    carried = np.asarray(carried_x, dtype=float)
    shift = np.asarray(seen_x, dtype=float) - carried
    if carried.size < 2 or np.ptp(carried) <= 0:
        return 0.0
    centred = carried - carried.mean()
    slope = centred @ (shift - shift.mean()) / (centred @ centred)
    return float(slope * np.ptp(carried))


def field_changes(centres_x):
    """The runs of a hole map when it holds a change of spacing, else None.

    Parameters
    ----------
    centres_x : array_like, shape (N,)
        Hole centres (m).

    Returns
    -------
    list of hexfft_perception.fields.HoleRun or None
        Nearest first; None when the holes are one field (or too few to tell).
    """
    runs = [run for run in split_runs(centres_x) if run.n_holes >= 2]
    periods = [run.period_m for run in runs]
    if len(periods) < 2 or max(periods) - min(periods) < FIELD_CHANGE_M:
        return None
    return runs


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


class HoleMap:
    """The hole map of :class:`~.footfall_planner.FootfallPlanner` (a part of it: it works on
    the planner's own state)."""

    @property
    def slip_bias_m(self):
        """float: the body's advance short of the prediction per step (m; median of the map
        drift per step at the last ``drift_window`` photographs, within +-5 mm; 0 before the
        planner has walked)."""
        if not self.config.drift_window or not self._drifts or not self._planned_once:
            return 0.0
        return float(np.clip(np.median(self._drifts), -0.005, 0.005))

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
            if matched.any() and abs(scale_mismatch(nearest[matched], seen[matched])) > \
                    SCALE_MISMATCH_M:
                # The photograph and the map disagree on the distance between the same holes:
                # a camera posed off its calibration (or a map made from such a photograph),
                # not the body's advance, which the shifts then cannot tell apart from it. The
                # carried map stays where odometry put it, and the odometry error is not fed a
                # false one (a 9.5 -> 12 cm walk stopped on 10.8 mm per step of it, the body
                # 1-2 mm off).
                self.map_drift_m = 0.0
                self.scale_mismatches += 1
            elif matched.any():
                drift = float(np.median(shift[matched]))
                self._map_lo, self._map_hi = self._map_lo + drift, self._map_hi + drift
                old = old + drift
                self.map_drift_m = drift
                # What odometry (before the slip correction) got wrong since the last
                # photograph: the robot's own error.
                self._odometry_error = self._odometry_error.observed(
                    drift + self._slip_carried, self._steps_since_photo)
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
        the map carries; at the far run's own period where the map holds a change of
        spacing).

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
        # Where the map holds a change of spacing, the field beyond it goes on at the far
        # run's period, not at the period the feet walk now.
        runs = field_changes(centres)
        onward = runs[-1].period_m if runs is not None else period_m
        more = np.arange(1, int((farthest - seen[-1]) / onward + 0.25) + 1)
        return HolesObservation(centres_x=np.concatenate([seen, seen[-1] + onward * more]),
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

    @property
    def odometry_error(self):
        """OdometryError: the discrepancies of the photographs against the carried map."""
        return self._odometry_error

    @property
    def error_per_step_m(self):
        """float: the odometry error per step the margins account for (m; the estimate's
        robust figure about the slip correction applied, :attr:`slip_bias_m`, times
        ``error_margin_gain``)."""
        return self.config.error_margin_gain * self._odometry_error.per_step_m(self.slip_bias_m)

    @property
    def touchdown_uncertainty_m(self):
        """float: the odometry error the next touchdowns carry (m): :attr:`error_per_step_m`
        times the steps from the last photograph to them."""
        return self.error_per_step_m * (self._steps_since_photo + 1)

    def _holes(self):
        """Hole extents (lo, hi) grown by how uncertain each carried hole has become, and by
        the measured odometry error over the steps from the last photograph to this step's
        touchdowns (each photograph moves the whole map by the drift it shows, so the
        odometry error of a carried hole starts again there)."""
        grow = self.config.carry_uncertainty_m * self._map_age + self.touchdown_uncertainty_m
        return self._map_lo - grow, self._map_hi + grow
