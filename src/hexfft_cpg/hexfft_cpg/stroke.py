"""Strokes of the gait controller: requests, checks and the per-leg swing blend (pure).

Each leg's stroke is ``(a_i, o_i, m_i)``: its half-width, its stroke offset and the lateral slope
of its stance line (see :mod:`hexfft_cpg.controller`). :class:`StrokeRequest` merges the pieces
of a stroke that arrive one by one; :class:`StrokeControl` is the part of
:class:`~hexfft_cpg.controller.GaitController` that checks and sets strokes and blends each
leg from its old stroke to the new one during its swing.
"""

import math

import numpy as np

from .gait import LEG_NAMES, support_phase
from .posture import min_jerk


class StrokeRequest:
    """Step length, stroke offsets and turn that arrive one by one, applied as one stroke.

    The gait manager sends the three for one step on separate topics. Each may be infeasible
    with the others' old values yet feasible with their new ones, so a piece is not refused on
    its own: :meth:`combine` merges it with the pieces still pending and the controller's
    current values, and the caller applies the result if the controller accepts it (then
    :meth:`clear`), else keeps it pending until a later piece makes it feasible.
    """

    NAMES = ('step_length', 'stroke_offsets', 'step_turn')

    def __init__(self):
        self._pending = {}

    @property
    def pending(self):
        """list of str: names of the pieces not applied yet, sorted."""
        return sorted(self._pending)

    def combine(self, controller, name, value):
        """Add a piece and return the stroke it asks for with the others.

        Parameters
        ----------
        controller : GaitController
            Supplies the current value of a piece not pending.
        name : str
            One of :data:`NAMES`.
        value : float or array_like
            Step length (m), offsets (6,) (m) or turn per step (rad).

        Returns
        -------
        step_length : float
        offsets : numpy.ndarray, shape (6,)
        turn : float
        """
        if name not in self.NAMES:
            raise ValueError(f'stroke piece must be one of {self.NAMES}, got {name!r}')
        self._pending[name] = value
        return (self._pending.get('step_length', controller.step_length),
                np.asarray(self._pending.get('stroke_offsets', controller.stroke_offsets),
                           dtype=float),
                self._pending.get('step_turn', controller.turn_per_step))

    def clear(self):
        """Forget the pending pieces (they were applied)."""
        self._pending.clear()


class StrokeControl:
    """Stroke requests, their checks and the per-leg swing blend of
    :class:`~hexfft_cpg.controller.GaitController` (a part of it: it works on the
    controller's own state)."""

    # ------------------------------------------------------------------ strokes
    def check_step_length(self, step_length):
        """Validate and clamp a step length request without applying it.

        Returns
        -------
        applied : float
            The request clamped into :attr:`step_range` (m).
        warning : str or None
            Why it was clamped, naming the feasible range.

        Raises
        ------
        ValueError
            For NaN, infinite, zero or negative requests.
        """
        value = float(step_length)
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f'step length must be a positive number of metres, got {value}; '
                             f'keeping {self.step_length:.4f} m')
        applied = self.step_range.clamp(value)
        warning = None
        if applied != value:
            warning = (f'step length {value:.4f} m is outside the feasible range '
                       f'{self.step_range.describe()}; using {applied:.4f} m')
        return applied, warning

    def check_stroke_offsets(self, offsets, step_length=None, turn=None):
        """Validate stroke offsets against the limits and the kinematics.

        Parameters
        ----------
        offsets : array_like, shape (6,)
            Stroke offsets (m, + forward), canonical leg order.
        step_length : float, optional
            Step length to check them with (default: the requested one, :attr:`step_length`).
        turn : float, optional
            Turn per step to check them with (default: the requested one).

        Returns
        -------
        numpy.ndarray, shape (6,)
            The offsets as floats.

        Raises
        ------
        ValueError
            Naming the leg and the limit: wrong shape, not finite, ``|o| >`` the configured
            ``max_stroke_offset``, or the shifted stroke leaves the reach, the joint limits or
            the neighbour-leg clearance.
        """
        o = self.validate_offsets(offsets)
        length = self.step_length if step_length is None else float(step_length)
        self._check_stroke(self._amplitudes(length, turn, o), o, length, turn)
        return o

    def validate_offsets(self, offsets):
        """Stroke offsets as floats, checked for shape, finiteness and ``max_stroke_offset``
        only (no kinematics: :meth:`check_stroke_offsets`).

        Raises
        ------
        ValueError
            Naming the leg and the limit.
        """
        o = np.asarray(offsets, dtype=np.float64)
        if o.shape != (6,):
            raise ValueError(f'stroke offsets need 6 values (lf, rf, lm, rm, lr, rr), got shape '
                             f'{o.shape}')
        for leg in range(6):
            if not math.isfinite(o[leg]):
                raise ValueError(f'stroke offset of {LEG_NAMES[leg]} is not finite ({o[leg]})')
            if abs(o[leg]) > self.config.max_stroke_offset:
                raise ValueError(f'stroke offset of {LEG_NAMES[leg]} {o[leg]:+.4f} m exceeds '
                                 f'max_stroke_offset {self.config.max_stroke_offset:.4f} m')
        return o

    def validate_turn(self, turn):
        """A turn per step as a float, checked for finiteness and ``max_turn_per_step`` only
        (no kinematics: :meth:`check_turn`)."""
        value = float(turn)
        limit = self.config.max_turn_per_step
        if not math.isfinite(value) or abs(value) > limit + 1e-12:
            raise ValueError(f'turn must be a finite yaw per step within +-{limit:.4f} rad, got '
                             f'{value}; keeping {self.turn_per_step:.4f} rad')
        return value

    def _amplitudes(self, length, turn=None, offsets=None):
        """Per-leg ``a`` and stance-line slopes for a step length, a turn (default: the
        requested turn) and offsets (default: the requested ones).

        A body yaw of ``turn`` per cycle about the body centre needs each stance foot to
        stride ``length - turn * y_i`` (``y_i``: its stance line's lateral position; the legs
        on the outside of the turn stride further) and to move sideways by ``-turn * x_i``
        (its line tilted, ``GaitKinematics.turn_slopes``): one rigid motion of the body.
        """
        turn = self.turn_per_step if turn is None else float(turn)
        kin = self.kinematics
        if turn == 0.0:
            return kin.amplitude_for(length), np.zeros(6)
        offsets = self.stroke_offsets if offsets is None else offsets
        # A stroke is checked, then set (the node checks it outside the lock and sets it in
        # it): the Newton steps run once per stroke.
        key = (round(float(length), 12), round(turn, 12),
               tuple(np.round(np.asarray(offsets, dtype=float), 12)))
        shape = self._shapes.get(key)
        if shape is None:
            slopes = kin.turn_slopes(turn, length, offsets)
            shape = (kin.amplitude_for(float(length) - turn * kin.line_y, slopes), slopes)
            if len(self._shapes) > 1024:
                self._shapes.clear()
            self._shapes[key] = shape
        return shape[0].copy(), shape[1].copy()

    def _check_stroke(self, shape, o, length, turn=None):
        """Raise ValueError unless the stroke of ``shape`` (a, slopes from
        :meth:`_amplitudes`) with offsets ``o`` is feasible (cached)."""
        a, slopes = shape
        turn = self.turn_per_step if turn is None else float(turn)
        if not np.any(o) and turn == 0.0:
            return  # the zero-offset strokes of the feasible range are checked at start
        key = (round(float(length), 12), round(turn, 12), tuple(np.round(o, 12)))
        problem = self._stroke_checks.get(key, False)
        if problem is False:  # not checked yet (a few ms; cached, so a node can pre-check)
            problem = self.kinematics.stroke_problem(
                a, self.network.params.b, self.phase_offsets, o, self.config.min_leg_clearance,
                samples=73, slopes=slopes if turn else None)
            if len(self._stroke_checks) > 1024:
                self._stroke_checks.clear()
            self._stroke_checks[key] = problem
        if problem is not None:
            raise ValueError(f'stroke offsets {np.round(o, 4).tolist()} m infeasible with step '
                             f'length {length:.4f} m: {problem}')

    def set_stroke_offsets(self, offsets):
        """Request per-leg stroke offsets; each leg takes them up during its next swing.

        Parameters
        ----------
        offsets : array_like, shape (6,)
            Shift of each leg's stroke along its stance line (m, + forward).

        Returns
        -------
        numpy.ndarray, shape (6,)
            The accepted offsets.

        Raises
        ------
        ValueError
            See :meth:`check_stroke_offsets`; the previous offsets are kept.
        """
        o = self.check_stroke_offsets(offsets)
        self.stroke_offsets = o.copy()
        self.a, self.slopes = self._amplitudes(self.step_length, None, o)
        return o.copy()

    def set_step_length(self, step_length):
        """Request a step length; each leg takes it up during its next swing.

        The half-widths come in closed form (:meth:`GaitKinematics.amplitude_for`); with
        non-zero stroke offsets the shifted strokes are checked too (a few ms).

        Parameters
        ----------
        step_length : float
            Body advance per gait cycle (m).

        Returns
        -------
        applied : float
            The step length that will be used (clamped into :attr:`step_range`).
        warning : str or None
            Why the request was clamped, naming the feasible range.

        Raises
        ------
        ValueError
            For NaN, infinite, zero or negative requests, or a length the current offsets make
            infeasible (the last valid value is kept).
        """
        applied, warning = self.check_step_length(step_length)
        shape = self._amplitudes(applied)
        self._check_stroke(shape, self.stroke_offsets, applied)
        self.step_length, (self.a, self.slopes) = applied, shape
        return applied, warning

    def set_stroke(self, step_length, offsets):
        """Set step length and offsets together, checked as one stroke (atomic).

        Returns
        -------
        applied : float
        warning : str or None
        offsets : numpy.ndarray, shape (6,)

        Raises
        ------
        ValueError
            As :meth:`set_step_length` and :meth:`check_stroke_offsets`; nothing changes.
        """
        applied, warning = self.check_step_length(step_length)
        o = self.check_stroke_offsets(offsets, applied)
        self.step_length, (self.a, self.slopes) = applied, self._amplitudes(applied, None, o)
        self.stroke_offsets = o.copy()
        return applied, warning, o.copy()

    def check_stroke_request(self, step_length, offsets, turn):
        """Validate step length, offsets and turn as one stroke, without applying it.

        The three arrive on separate topics; each may be infeasible with the others' old
        values and feasible with their new ones, so a node checks the combination.

        Returns
        -------
        applied : float
            The step length, clamped into :attr:`step_range` (m).
        warning : str or None
            Why it was clamped.
        offsets : numpy.ndarray, shape (6,)
        turn : float

        Raises
        ------
        ValueError
            As :meth:`check_step_length`, :meth:`check_stroke_offsets` and :meth:`check_turn`,
            for the combination.
        """
        applied, warning = self.check_step_length(step_length)
        value = self.validate_turn(turn)
        o = self.check_stroke_offsets(offsets, applied, turn=value)
        return applied, warning, o, value

    def set_stroke_request(self, step_length, offsets, turn):
        """Apply step length, offsets and turn together (see :meth:`check_stroke_request`);
        nothing changes when the combination is infeasible.

        Returns
        -------
        applied : float
        warning : str or None
        """
        applied, warning, o, value = self.check_stroke_request(step_length, offsets, turn)
        self.step_length, self.stroke_offsets, self.turn_per_step = applied, o.copy(), value
        self.a, self.slopes = self._amplitudes(applied, value, o)
        return applied, warning

    def set_turn(self, turn):
        """Request a body yaw per gait cycle (rad, + counter-clockwise, REP 103).

        The legs on the outside of the turn stride further and the stance lines tilt, so the
        stance feet move as one rigid motion of the body (:meth:`_amplitudes`); like the step
        length, each leg takes the new stroke up during its next swing. Used to hold the
        heading: a small correction per step, not for sharp turns.

        Parameters
        ----------
        turn : float
            Yaw per gait cycle (rad), ``|turn| <= max_turn_per_step``.

        Returns
        -------
        float
            The turn applied.

        Raises
        ------
        ValueError
            For a non-finite turn, one beyond ``max_turn_per_step``, or one the current step
            length and offsets cannot walk (nothing changes).
        """
        value, shape = self.check_turn(turn)
        self.turn_per_step, (self.a, self.slopes) = value, shape
        return value

    def check_turn(self, turn):
        """Validate a turn for :meth:`set_turn` without applying it (cached kinematic check).

        Returns
        -------
        turn : float
        shape : (numpy.ndarray, numpy.ndarray), shapes (6,) and (6,)
            The half-widths and stance-line slopes it gives at the requested step length.
        """
        value = self.validate_turn(turn)
        shape = self._amplitudes(self.step_length, value)
        self._check_stroke(shape, self.stroke_offsets, self.step_length, value)
        return value, shape

    # ------------------------------------------------------------------ per-leg swing blend
    def _update_latches(self, phase, v):
        """Latch a new stroke at lift-off and make it current at touchdown."""
        swing = v > 0
        start = swing & ~self._latched
        if start.any():
            self._a_from[start], self._o_from[start] = self._a_cur[start], self._o_cur[start]
            self._a_to[start], self._o_to[start] = self.a[start], self.stroke_offsets[start]
            self._m_from[start], self._m_to[start] = self._m_cur[start], self.slopes[start]
            self._latched |= start
        land = ~swing & self._latched
        if land.any():
            self._a_cur[land], self._o_cur[land] = self._a_to[land], self._o_to[land]
            self._m_cur[land] = self._m_to[land]
            self._latched &= ~land

    def _leg_strokes(self, phase):
        """Half-widths, offsets and line slopes in effect at the given phases (the swing
        blends)."""
        leg_phase = support_phase(phase, self._support_dwell)
        s = np.where(self._latched, min_jerk(leg_phase / math.pi), 0.0)  # clips to [0, 1]
        a = np.where(self._latched, self._a_from + (self._a_to - self._a_from) * s, self._a_cur)
        o = np.where(self._latched, self._o_from + (self._o_to - self._o_from) * s, self._o_cur)
        m = np.where(self._latched, self._m_from + (self._m_to - self._m_from) * s, self._m_cur)
        return a, o, m
