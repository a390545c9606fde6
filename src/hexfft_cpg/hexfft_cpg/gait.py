"""From CPG outputs to joint angles, and step length <-> limit-cycle width (no rclpy).

Joint mapping (paper section 4.2)
---------------------------------
- ``x`` (rad, from lateral, positive towards the rear, :mod:`hexfft_cpg.cpg`) sets the leg's yaw
  in ``base_link``: ``phi = side * (pi/2 + x)`` (side +1 left, -1 right), so the coxa angle is
  ``phi - hip_yaw``.
- The foot is placed where that leg direction meets the leg's *stance line*: the line parallel
  to the heading (``y = Y_i``) on the ground (``z = -standing_height``). ``Y_i`` is fixed by the
  ready posture: the foot at ``neutral_reach`` from the coxa axis at ``x = c_x``. The femur and the
  tibia come from inverse kinematics of that point, so the stance foot path is exactly that
  straight line at constant height (the paper computes the distal joint by IK for the same reason).
- In swing (``y > c_y``) the femur is lifted by ``lift_gain * (y - c_y)``; the tibia keeps its
  stance-line value. In stance the foot is on the ground.

Step length
-----------
One step is one gait cycle (``docs/architecture.md``). The stance half of the cycle sweeps ``x``
from ``c_x - a`` to ``c_x + a``, and the foot moves back along its stance line by the stroke
``D_i [cot(phi_c - a) - cot(phi_c + a)]`` (``D_i``: distance of the line from the coxa axis,
``phi_c``: neutral leg angle from the heading). With the duty factor 1/2 of Eq. 12's symmetric
cycle the body advances one stroke per half cycle, so ``step_length = 2 * stroke``. Solving this
per leg gives each leg's ``a``. End legs sit 45 degrees off lateral, where a coxa swing moves the
foot further, so they need a smaller ``a`` than the middle legs for the same distance: the
reason Eq. 15 has 0.22 and 0.32.

Double support (tripod)
-----------------------
Read literally, Eq. 12's cycle hands the body from one tripod to the other in zero time: at
the handover one tripod is commanded onto the ground at full vertical speed in the same tick as
the other is commanded up at full speed. Any lag between command and foot (servos, compliance)
then lifts the old tripod before the new one bears weight: the body drops and tips onto the
wrong feet and the swinging legs drag them along the ground. With HEXA-like servos (20 ms
first-order lag) the fake robot yawed 10.7 degrees in 4 steps that way. :func:`support_phase`
therefore maps the oscillator's phase to the leg's phase with a *dwell* of ``+-dwell`` around
lift-off (0) and touchdown (pi): there every leg holds its pose, so all six feet stand still on
the ground together while the servos catch up; swing and stance are traversed correspondingly
faster between the dwells. The map satisfies ``W(theta + pi) = W(theta) + pi``, so the tripods
stay in exact antiphase, visit the same leg poses as before (same stroke, step length,
feasibility and clearance) and the stance feet of both tripods stay rigid in the dwell (none of
them moves). The duty factor becomes ``(pi + 2 dwell) / (2 pi)``. Only the tripod gets it:
in the wave and ripple gaits other legs are moving at any leg's touchdown.
"""

import dataclasses
import math

import numpy as np

from .cpg import NUM_LEGS, PAPER_CX, PAPER_CY
from .kinematics import LEG_SIDE

LEG_NAMES = ('lf', 'rf', 'lm', 'rm', 'lr', 'rr')

# Neighbouring legs whose segments may meet: along each side, and across the front and rear.
NEIGHBOUR_PAIRS = ((0, 2), (2, 4), (1, 3), (3, 5), (0, 1), (4, 5))
_PAIR_FIRST = np.array([i for i, _ in NEIGHBOUR_PAIRS])
_PAIR_SECOND = np.array([j for _, j in NEIGHBOUR_PAIRS])

TRIPOD_SUPPORT_DWELL = 0.25
"""Half-width (rad of oscillator phase) of the tripod's double-support dwell around each
handover: 2 x 0.25 rad = 80 ms of every 1 s cycle with all feet down, four time constants of a
20 ms servo lag (duty factor 0.58). Half of it (0.15 rad) already removed the yaw in the fake
robot; the rest is margin for slower or unequal servos."""


def support_dwell_for(gait):
    """Double-support dwell (rad) of :func:`support_phase` for a gait: tripod only."""
    return TRIPOD_SUPPORT_DWELL if gait == 'tripod' else 0.0


def support_phase(theta, dwell):
    """Leg phase for an oscillator phase, with a dwell around lift-off and touchdown.

    The leg phase stays at 0 for ``theta`` within ``dwell`` of 0 (mod 2 pi) and at pi within
    ``dwell`` of pi, and runs linearly (faster by ``pi / (pi - 2 dwell)``) in between. See the
    module docstring.

    Parameters
    ----------
    theta : float or array_like
        Oscillator phases (rad).
    dwell : float
        Half-width of each dwell (rad), ``0 <= dwell < pi / 2``; 0 returns ``theta`` mod 2 pi.

    Returns
    -------
    numpy.ndarray
        Leg phases in [0, 2 pi) (rad), same shape as ``theta``.

    Raises
    ------
    ValueError
        For a dwell outside [0, pi / 2).
    """
    dwell = float(dwell)
    if not 0.0 <= dwell < 0.5 * math.pi:
        raise ValueError(f'support dwell must be in [0, pi/2) rad, got {dwell}')
    theta = np.mod(np.asarray(theta, dtype=np.float64), 2.0 * math.pi)
    if dwell == 0.0:
        return theta
    # Around lift-off the dwell straddles 0: shift by dwell so each half is one interval.
    shifted = np.mod(theta + dwell, 2.0 * math.pi)
    half = np.minimum(np.floor(shifted / math.pi), 1.0)
    within = shifted - half * math.pi  # [0, pi): dwell, motion, dwell
    s = np.minimum(np.maximum((within - 2.0 * dwell) / (math.pi - 2.0 * dwell), 0.0), 1.0)
    return np.mod(half * math.pi + math.pi * s, 2.0 * math.pi)


@dataclasses.dataclass(frozen=True)
class StepRange:
    """Feasible step lengths and what limits them.

    Attributes
    ----------
    minimum, maximum : float
        Feasible step lengths (m), inclusive.
    lower_reason, upper_reason : str
        What sets each bound.
    """

    minimum: float
    maximum: float
    lower_reason: str
    upper_reason: str

    def contains(self, step_length):
        """Whether ``step_length`` (m) is inside the range."""
        return self.minimum <= step_length <= self.maximum

    def clamp(self, step_length):
        """``step_length`` (m) clamped into the range."""
        return min(max(step_length, self.minimum), self.maximum)

    def describe(self):
        """For warnings: ``'0.020..0.150 m (upper bound: ...)'``."""
        return (f'{self.minimum:.3f}..{self.maximum:.3f} m '
                f'(lower bound: {self.lower_reason}; upper bound: {self.upper_reason})')


class GaitKinematics:
    """Map CPG states to joint angles on a HEXA model.

    Parameters
    ----------
    model : hexfft_cpg.kinematics.HexaModel
    c_x : array_like, shape (6,), optional
        Limit-cycle centres (rad, Eq. 13 in canonical order by default).
    c_y : array_like, shape (6,), optional
        Vertical centres (rad); swing is ``y > c_y``.
    lift_gain : float
        Femur lift per radian of ``y - c_y`` in swing (dimensionless), > 0.
    """

    def __init__(self, model, c_x=PAPER_CX, c_y=PAPER_CY, lift_gain=1.0):
        self.model = model
        self.c_x = np.asarray(c_x, dtype=np.float64)
        self.c_y = np.asarray(c_y, dtype=np.float64)
        if self.c_x.shape != (NUM_LEGS,) or self.c_y.shape != (NUM_LEGS,):
            raise ValueError('c_x and c_y must have shape (6,)')
        if not (math.isfinite(lift_gain) and lift_gain > 0):
            raise ValueError(f'lift_gain must be positive, got {lift_gain}')
        self.lift_gain = float(lift_gain)
        self.side = LEG_SIDE
        hips = model.hip_positions
        self._hip_xy = hips[:, :2]
        neutral_yaw = self.leg_yaw(self.c_x)
        # Angle of the neutral leg direction from the heading (+x), in (0, pi) on both sides.
        self.neutral_angle = np.abs(neutral_yaw)
        self.line_y = hips[:, 1] + model.neutral_reach * np.sin(neutral_yaw)
        self.line_distance = np.abs(self.line_y - hips[:, 1])
        # Where each foot meets its line in the neutral leg direction (mid-stroke), x (m).
        self.neutral_x = hips[:, 0] + model.neutral_reach * np.cos(neutral_yaw)
        if np.any(self.line_distance < 1e-3):
            raise ValueError('a stance line passes through a coxa axis; check c_x and hip_yaw')
        ready = self.joint_angles(self.c_x, self.c_y)
        if not ready.ok:
            raise ValueError('ready posture infeasible: ' + '; '.join(ready.problems))
        self._ready_q = ready.q

    # ------------------------------------------------------------------ mapping
    def leg_yaw(self, x):
        """Leg direction in ``base_link`` (rad) for CPG outputs ``x`` (..., 6)."""
        return self.side * (0.5 * math.pi + np.asarray(x, dtype=np.float64))

    def stance_feet(self, x, offsets=None, slopes=None):
        """Foot on its stance line for CPG outputs ``x``.

        Parameters
        ----------
        x : array_like, shape (..., 6)
            Axial CPG output (rad).
        offsets : array_like, shape (..., 6), optional
            Stroke offsets (m): each foot is moved along its stance line by this much (+
            forward) after the leg direction has placed it, so the stroke keeps its length and
            its speed profile and only its position on the line changes.
        slopes : array_like, shape (..., 6), optional
            Lateral slope of each stance line (dy/dx, through the mid-stroke foot), for a turn
            (:meth:`turn_slopes`); default: lines along x.

        Returns
        -------
        numpy.ndarray, shape (..., 6, 3)
            Foot positions on the ground in ``base_link`` (m); NaN where the leg direction does
            not meet its line (leg turned past the heading).
        """
        phi = self.leg_yaw(x)
        s = np.sin(phi)
        hip_x, hip_y = self._hip_xy[:, 0], self._hip_xy[:, 1]
        if slopes is None:
            with np.errstate(divide='ignore', invalid='ignore'):
                t = (self.line_y - hip_y) / s
        else:
            # The leg direction meets y = line_y + m (x - neutral_x).
            m = np.asarray(slopes, dtype=np.float64)
            with np.errstate(divide='ignore', invalid='ignore'):
                t = (self.line_y + m * (hip_x - self.neutral_x) - hip_y) / (s - m * np.cos(phi))
        t = np.where(t > 0, t, np.nan)
        fx = hip_x + t * np.cos(phi)
        # The offset moves the whole stroke along x, its lateral sweep with it.
        fy = self.line_y + 0.0 * t if slopes is None else self.line_y + m * (fx - self.neutral_x)
        if offsets is not None:
            fx = fx + np.asarray(offsets, dtype=np.float64)
        # Filled in place: np.stack's checks cost more than the arithmetic on one pose.
        feet = np.empty(fx.shape + (3,))
        feet[..., 0] = fx
        feet[..., 1] = fy
        feet[..., 2] = self.model.ground_z
        feet[~np.isfinite(t), 1:] = np.nan
        return feet

    def joint_angles(self, x, y, offsets=None, slopes=None):
        """Joint angles for CPG outputs.

        Parameters
        ----------
        x, y : array_like, shape (..., 6)
            CPG state (rad).
        offsets : array_like, shape (..., 6), optional
            Stroke offsets along the stance lines (m, + forward), see :meth:`stance_feet`.
        slopes : array_like, shape (..., 6), optional
            Lateral slopes of the stance lines, see :meth:`stance_feet`.

        Returns
        -------
        JointTargets
            ``q`` (..., 6, 3) rad (NaN where infeasible), and feasibility flags.
        """
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        feet = self.stance_feet(x, offsets, slopes)
        finite = np.isfinite(feet).all(axis=-1)
        if finite.all():  # the usual case, per tick: no placeholder feet to swap in
            solution = self.model.inverse_kinematics(feet)
            q = solution.q
        else:
            safe_feet = np.where(finite[..., None], feet,
                                 self.model.hip_positions + [0.1, 0, 0])
            solution = self.model.inverse_kinematics(safe_feet)
            q = np.where(finite[..., None], solution.q, np.nan)
        lift = self.lift_gain * np.maximum(y - self.c_y, 0.0)
        q[..., 1] = q[..., 1] + lift
        reachable = solution.reachable & finite
        within = self.model.within_limits(np.where(np.isfinite(q), q, 0.0)) & \
            reachable[..., None]
        return JointTargets(q=q, reachable=reachable, within_limits=within)

    def ready_posture(self):
        """numpy.ndarray, shape (6, 3): joints of the ready posture (rad), all feet mid-stroke."""
        return self._ready_q.copy()

    def ready_feet(self):
        """numpy.ndarray, shape (6, 3): feet of the ready posture in ``base_link`` (m)."""
        return self.model.forward_kinematics(self._ready_q)

    # ------------------------------------------------------------------ step length
    def stroke(self, a):
        """Distance each stance foot travels along its line for half-widths ``a``.

        Parameters
        ----------
        a : array_like, shape (..., 6)
            Limit-cycle half-widths (rad), ``0 < a < neutral_angle``.

        Returns
        -------
        numpy.ndarray, shape (..., 6)
            Stroke (m).
        """
        a = np.asarray(a, dtype=np.float64)
        ang = self.neutral_angle
        with np.errstate(divide='ignore', invalid='ignore'):
            out = self.line_distance * (1.0 / np.tan(ang - a) - 1.0 / np.tan(ang + a))
        valid = (a > 0) & (ang - a > 0) & (ang + a < math.pi)
        return np.where(valid, out, np.nan)

    def step_length_of(self, a, slopes=None):
        """Step length (m) of each leg for half-widths ``a`` (rad): twice the stroke (along x,
        on stance lines of ``slopes``, :meth:`turn_slopes`; default: along x)."""
        if slopes is None or not np.any(slopes):
            return 2.0 * self.stroke(a)
        return 2.0 * self._x_extent(np.asarray(a, dtype=np.float64), slopes)

    def turn_slopes(self, turn, step_length, offsets=None):
        """Lateral slopes of the stance lines that make a turn one rigid motion of the body.

        A body that advances ``L`` and yaws ``turn`` per cycle about its centre moves a stance
        foot at ``(x, y)`` by ``(-L + turn y, -turn x)`` (body frame, per cycle): the stride
        part is the leg's step length ``L - turn y`` (:meth:`amplitude_for`), the lateral part
        needs the line tilted by ``turn x / (L - turn y)``. On straight lines the stance feet
        of a turn fit no rigid motion: the body turns by a fifth of the request while the feet
        strain or scrub.

        Parameters
        ----------
        turn : float
            Yaw per gait cycle (rad, + counter-clockwise).
        step_length : float
            Body advance per gait cycle (m), > 0.
        offsets : array_like, shape (6,), optional
            Stroke offsets (m): a foot's mid-stroke x moves with them.

        Returns
        -------
        numpy.ndarray, shape (6,)
            ``dy/dx`` of each stance line (dimensionless); zeros for no turn.
        """
        x_mid = self.neutral_x if offsets is None else \
            self.neutral_x + np.asarray(offsets, dtype=np.float64)
        turn = float(turn)
        return turn * x_mid / (float(step_length) - turn * self.line_y)

    def _x_extent(self, a, slopes):
        """Stroke along x (m) of half-widths ``a`` on lines of ``slopes`` (6,)."""
        ends = self.stance_feet(self.c_x + np.stack([a, -a]), slopes=slopes)[..., 0]
        return np.abs(ends[0] - ends[1])

    def amplitude_for(self, step_length, slopes=None):
        """Half-width ``a`` per leg that gives a step length (closed form, microseconds).

        With ``k = cot(phi_c)`` and ``r = stroke / D`` (stroke = step_length / 2), the stroke
        relation ``r = cot(phi_c - a) - cot(phi_c + a) = 2 u (1 + k^2) / (1 - k^2 u^2)`` with
        ``u = tan a`` is a quadratic in ``u``; its positive root, written without
        cancellation, is ``u = r / ((1 + k^2) + sqrt((1 + k^2)^2 + r^2 k^2))``.

        Parameters
        ----------
        step_length : float or array_like, shape (6,)
            Body advance per gait cycle (m), > 0; per leg, a stride of each foot along its
            stance line (legs on the outside of a turn stride further).
        slopes : array_like, shape (6,), optional
            Lateral slopes of the stance lines (:meth:`turn_slopes`): the stride along x on
            a tilted line differs from the closed form by about the slope; a few Newton steps
            from it make it exact.

        Returns
        -------
        numpy.ndarray, shape (6,)
            ``a`` (rad) with :meth:`step_length_of` equal to ``step_length`` on every leg.

        Raises
        ------
        ValueError
            If ``step_length`` is not positive or no ``a`` keeps the leg on its line.
        """
        lengths = np.asarray(step_length, dtype=np.float64)
        if lengths.shape not in ((), (NUM_LEGS,)) or not np.all(np.isfinite(lengths)) or \
                not np.all(lengths > 0):
            raise ValueError(f'step_length must be positive (m), one or one per leg, got '
                             f'{step_length}')
        r = 0.5 * lengths / self.line_distance
        k = 1.0 / np.tan(self.neutral_angle)
        k2 = k * k
        a = np.arctan(r / ((1.0 + k2) + np.sqrt((1.0 + k2) ** 2 + r * r * k2)))
        limit = np.minimum(self.neutral_angle, math.pi - self.neutral_angle)
        bad = np.flatnonzero(~(a < limit))
        if bad.size:
            raise ValueError(f'step length {np.broadcast_to(lengths, (NUM_LEGS,))[bad[0]]} m is '
                             f'geometrically impossible for leg {int(bad[0])}')
        if slopes is None or not np.any(slopes):
            return a
        target = 0.5 * np.broadcast_to(lengths, (NUM_LEGS,))
        slopes = np.asarray(slopes, dtype=np.float64)
        h = 1e-7
        for _ in range(6):
            extent = self._x_extent(a, slopes)
            error = extent - target
            if np.all(np.abs(error) < 1e-12):
                break
            derivative = (self._x_extent(a + h, slopes) - extent) / h
            a = a - error / derivative
        if not np.all(np.isfinite(a) & (a > 0) & (a < limit)):
            raise ValueError(f'step lengths {np.round(target * 2, 4).tolist()} m cannot be walked '
                             f'on stance lines of slopes {np.round(slopes, 4).tolist()}')
        return a

    # ------------------------------------------------------------------ feasibility
    def cycle_joint_angles(self, a, b, samples=181, offsets=None, slopes=None):
        """Joint angles over the nominal cycle ``x = c_x + a cos t, y = c_y + b sin t``.

        Parameters
        ----------
        a, b : array_like, shape (6,)
            Half-widths and half-heights (rad).
        samples : int
            Phases sampled in [0, 2 pi).
        offsets : array_like, shape (6,), optional
            Stroke offsets (m).
        slopes : array_like, shape (6,), optional
            Lateral slopes of the stance lines (:meth:`turn_slopes`).

        Returns
        -------
        JointTargets
            Shape (samples, 6, 3).
        """
        t = np.linspace(0.0, 2.0 * math.pi, samples, endpoint=False)[:, None]
        x = self.c_x + np.asarray(a) * np.cos(t)
        y = self.c_y + np.asarray(b) * np.sin(t)
        return self.joint_angles(x, y, offsets, slopes)

    def min_neighbour_clearance(self, a, b, phase_offsets, samples=181, offsets=None,
                                return_pair=False, slopes=None):
        """Smallest distance between the leg segments of neighbouring legs over one cycle.

        Parameters
        ----------
        a, b : array_like, shape (6,)
            Half-widths and half-heights (rad).
        phase_offsets : array_like, shape (6,)
            Gait phases of the legs (rad), e.g. :func:`hexfft_cpg.cpg.nominal_phase_offsets`.
        samples : int
        offsets : array_like, shape (6,), optional
            Stroke offsets (m).
        return_pair : bool
            Also return the closest pair of legs.
        slopes : array_like, shape (6,), optional
            Lateral slopes of the stance lines (:meth:`turn_slopes`).

        Returns
        -------
        float or (float, (int, int))
            Minimum distance (m) between femur-tibia polylines of :data:`NEIGHBOUR_PAIRS`
            (and the pair, with ``return_pair``).
        """
        t = np.linspace(0.0, 2.0 * math.pi, samples, endpoint=False)[:, None]
        phase = t + np.asarray(phase_offsets)
        x = self.c_x + np.asarray(a) * np.cos(phase)
        y = self.c_y + np.asarray(b) * np.sin(phase)
        q = self.joint_angles(x, y, offsets, slopes).q
        if not np.all(np.isfinite(q)):
            return (float('nan'), None) if return_pair else float('nan')
        pts = self.model.leg_points(q)[..., 1:, :]  # femur axis, knee, foot: (samples, 6, 3, 3)
        # Sample points along the femur and tibia segments.
        w = np.linspace(0.0, 1.0, 9)[:, None]
        femur = pts[..., 0:1, :] + w * (pts[..., 1:2, :] - pts[..., 0:1, :])
        tibia = pts[..., 1:2, :] + w * (pts[..., 2:3, :] - pts[..., 1:2, :])
        poly = np.concatenate([femur, tibia], axis=-2)  # (samples, 6, 18, 3)
        # Every pair at once, per coordinate (a planner checks strokes by the hundred): squared
        # distances summed in the order a sum over the last axis takes, and the root taken of
        # each pair's least only (the root is monotonic): the same figures as pair by pair.
        squared = None
        for coordinate in np.moveaxis(poly, -1, 0):  # (samples, 6, 18)
            d = coordinate[:, _PAIR_FIRST, :, None] - coordinate[:, _PAIR_SECOND, None, :]
            np.multiply(d, d, out=d)
            squared = d if squared is None else np.add(squared, d, out=squared)
        least = squared.min(axis=(0, 2, 3))  # (pairs,)
        index = int(np.argmin(least))
        best = float(np.sqrt(least[index]))
        return (best, NEIGHBOUR_PAIRS[index]) if return_pair else best

    def stroke_problem(self, a, b, phase_offsets, offsets, min_clearance, lift_margin=1.0,
                       samples=181, slopes=None):
        """Why a stroke (``a`` and offsets) is infeasible, or None.

        Checks every phase of the nominal cycle of every leg with its stroke shifted by its
        offset: the foot on its line (reach), the joint limits (``b`` scaled by
        ``lift_margin``) and the clearance between neighbouring legs.

        Parameters
        ----------
        a, b : array_like, shape (6,)
            Half-widths and half-heights (rad).
        phase_offsets : array_like, shape (6,)
            Gait phases (rad).
        offsets : array_like, shape (6,)
            Stroke offsets (m, + forward).
        min_clearance : float
            Smallest allowed distance between neighbouring legs (m).
        lift_margin : float
            Scale of ``b`` for the limit check.
        samples : int
            Phases sampled per cycle.
        slopes : array_like, shape (6,), optional
            Lateral slopes of the stance lines (:meth:`turn_slopes`): a turn's are checked.

        Returns
        -------
        str or None
            The first problem, naming the leg (or the pair of legs) and the limit.
        """
        b = np.asarray(b, dtype=np.float64) * lift_margin
        cycle = self.cycle_joint_angles(a, b, samples, offsets=offsets, slopes=slopes)
        if not cycle.ok:
            return cycle.problems[0]
        clearance, pair = self.min_neighbour_clearance(a, b, phase_offsets, samples,
                                                       offsets=offsets, return_pair=True,
                                                       slopes=slopes)
        if not clearance >= min_clearance:
            names = '/'.join(LEG_NAMES[i] for i in pair) if pair else 'legs'
            return (f'{names} leg-to-leg clearance {clearance * 1000:.1f} mm below '
                    f'{min_clearance * 1000:.0f} mm')
        return None

    def feasible_step_range(self, b, phase_offsets, min_step_length, min_clearance,
                            lift_margin=1.15, resolution=1e-4, upper_search=0.4):
        """Step lengths the legs can walk: joint limits, line geometry and leg clearance.

        Parameters
        ----------
        b : array_like, shape (6,)
            Half-heights of the limit cycles (rad).
        phase_offsets : array_like, shape (6,)
            Gait phases (rad), for the clearance check.
        min_step_length : float
            Configured floor (m); see ``ControllerConfig.min_step_length``.
        min_clearance : float
            Smallest allowed distance between neighbouring legs' segments (m).
        lift_margin : float
            ``b`` is scaled by this for the limit check: the coupled network's cycle is taller
            than ``b`` (about 9 % with Eq. 15).
        resolution : float
            Precision (m) of the upper bound (bisection).
        upper_search : float
            Largest step length tried (m).

        Returns
        -------
        StepRange

        Raises
        ------
        ValueError
            If not even ``min_step_length`` is feasible.
        """
        b = np.asarray(b, dtype=np.float64) * lift_margin

        def problem(step):
            try:
                a = self.amplitude_for(step)
            except ValueError:
                return 'the legs cannot follow their stance lines'
            cycle = self.cycle_joint_angles(a, b)
            if not cycle.ok:
                return 'kinematics: ' + cycle.problems[0]
            clearance = self.min_neighbour_clearance(a, b, phase_offsets)
            if not clearance >= min_clearance:
                return (f'leg-to-leg clearance below {min_clearance * 1000:.0f} mm '
                        f'({clearance * 1000:.1f} mm)')
            return None

        first = problem(min_step_length)
        if first is not None:
            raise ValueError(f'even the minimum step length {min_step_length} m is infeasible: '
                             f'{first}')
        # Feasibility shrinks monotonically with the step length (wider sweeps reach further
        # and bring neighbours closer), so bisect between a feasible and an infeasible length.
        reason = problem(upper_search)
        if reason is None:
            step, reason = float(upper_search), f'upper search bound {upper_search} m'
        else:
            lo, hi = float(min_step_length), float(upper_search)
            while hi - lo > resolution:
                mid = 0.5 * (lo + hi)
                why = problem(mid)
                if why is None:
                    lo = mid
                else:
                    hi, reason = mid, why
            step = lo
        return StepRange(minimum=float(min_step_length), maximum=step,
                         lower_reason='configured min_step_length',
                         upper_reason=reason)


@dataclasses.dataclass(frozen=True)
class JointTargets:
    """Joint angles from :meth:`GaitKinematics.joint_angles` with feasibility flags.

    Attributes
    ----------
    q : numpy.ndarray, shape (..., 6, 3)
        Joint angles (rad), NaN where the target is infeasible.
    reachable : numpy.ndarray of bool, shape (..., 6)
    within_limits : numpy.ndarray of bool, shape (..., 6, 3)
    """

    q: np.ndarray
    reachable: np.ndarray
    within_limits: np.ndarray

    @property
    def ok(self):
        """bool: every leg reachable and every joint within its limits."""
        return bool(np.all(self.reachable) and np.all(self.within_limits))

    @property
    def problems(self):
        """list of str: the first few infeasible legs/joints, readable."""
        legs = LEG_NAMES
        joints = ('coxa', 'femur', 'tibia')
        out = [f'{legs[i[-1]]} cannot reach its stance line' for i in np.argwhere(~self.reachable)]
        bad = np.argwhere(self.reachable[..., None] & ~self.within_limits)
        out += [f'{legs[i[-2]]}_{joints[i[-1]]} outside its limits' for i in bad]
        seen, unique = set(), []
        for item in out:
            if item not in seen:
                seen.add(item)
                unique.append(item)
        return unique[:6]
