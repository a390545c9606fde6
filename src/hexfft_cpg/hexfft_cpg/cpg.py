"""Coupled modified Hopf oscillators of the paper (Eqs. 11-15), vectorised numpy (no rclpy).

Equations
---------
Each leg ``i`` has an oscillator state ``(x_i, y_i)``: ``x`` is the shoulder angle in the axial
plane (drives the coxa), ``y`` the angle in the sagittal plane (lifts the femur in swing). The
limit cycle is the superellipse (Eq. 11)::

    H_i(x, y) = |(x - c_x,i) / a_i|^d + |(y - c_y,i) / b_i|^d = 1

and the dynamics are Eq. 12::

    dx_i/dt = -w_i dH_i/dy + gamma (1 - H_i) dH_i/dx
    dy_i/dt = +w_i dH_i/dx + gamma (1 - H_i) dH_i/dy + lambda sum_j K_ij (y_j - c_y,j)

Period equalisation (a documented deviation, on by default)
-----------------------------------------------------------
On the limit cycle, Eq. 12 moves at the rate ``w / (a b)`` in the normalised coordinates
``((x - c_x)/a, (y - c_y)/b)``, so its period is ``T = C(d) a b / w`` with
``C(d) = 4 B(1/d, 1/d) / d**2`` (``C(2) = pi``). With one scalar ``w`` the paper's middle legs
(``a = 0.32``) would run 1.45 times slower than its end legs (``a = 0.22``), and changing ``a`` to
change the step length would change the cadence. With ``equalise_periods`` each leg uses
``w_i = omega a_i b_i C(d) / (2 pi)``: every oscillator then has the angular frequency ``omega``
(rad/s, period ``2 pi / omega``) whatever its ``a`` and ``b``. This is Eq. 12 with a per-leg
``w``; ``equalise_periods=False`` gives the literal scalar form (``w_i = omega``).

Leg numbering (one, consistent)
-------------------------------
Canonical order ``lf, rf, lm, rm, lr, rr`` = the paper's Eq. 14 numbering 1..6 (Snake Monster
order), so K of Eq. 14 is used exactly as printed. The vectors of Eqs. 13 and 15 are printed in
another numbering: their middle legs sit at positions 3 and 6 and their ends come in pairs
(1, 2) and (4, 5) - HEXA's own round-the-body order (0 lf, 1 rf, 2 rm, 3 rr, 4 lr, 5 lm), which
has its middle legs at 1-based positions 3 and 6. Read that way, front legs have
``c_x = -pi/4``, rear legs ``+pi/4``, middle legs 0, and ``a`` is 0.22 at the ends and 0.32 in the
middle; re-ordered into canonical order::

    c_x = [-pi/4, -pi/4, 0, 0, +pi/4, +pi/4]     a = [0.22, 0.22, 0.32, 0.32, 0.22, 0.22]

Here ``x`` is measured from the lateral direction, positive towards the rear on both sides (the
Snake Monster convention): front legs point 45 degrees forward of lateral, rear legs 45 degrees
behind, and in swing ``x`` decreases (the foot moves forward). :mod:`hexfft_cpg.gait` converts
``x`` to our coxa angle.

Phase convention
----------------
``theta = atan2((y - c_y)/b, (x - c_x)/a)`` in [0, 2 pi): lift-off at 0 (rear extreme), mid-swing
at pi/2, touchdown at pi (front extreme), mid-stance at 3 pi/2. Swing is ``y > c_y``.
"""

import dataclasses
import math

import numpy as np
from scipy.special import beta as _beta_function

NUM_LEGS = 6

GAITS = ('tripod', 'wave', 'ripple')

# Eq. 14 exactly as printed; in canonical order it couples tripod A = {lf, rm, lr} against
# tripod B = {rf, lm, rr}.
TRIPOD_COUPLING = np.array([
    [0, -1, -1, 1, 1, -1],
    [-1, 0, 1, -1, -1, 1],
    [-1, 1, 0, -1, -1, 1],
    [1, -1, -1, 0, 1, -1],
    [1, -1, -1, 1, 0, -1],
    [-1, 1, 1, -1, -1, 0],
], dtype=np.float64)
TRIPOD_COUPLING.setflags(write=False)

# Swing order of the wave and ripple gaits (canonical leg indices); consecutive legs lag by
# 2 pi / 6. Wave: a metachronal wave up the left side, then up the right. Ripple: each side a
# back-to-front wave with 2 pi / 3 between neighbours, the two sides in antiphase.
WAVE_SEQUENCE = (4, 2, 0, 5, 3, 1)      # lr, lm, lf, rr, rm, rf
RIPPLE_SEQUENCE = (4, 1, 2, 5, 0, 3)    # lr, rf, lm, rr, lf, rm

PAPER_A = np.array([0.22, 0.22, 0.32, 0.32, 0.22, 0.22])
"""Eq. 15's a in canonical order (rad)."""
PAPER_B = np.full(NUM_LEGS, 1.0 / math.sqrt(2.0))
"""Eq. 15's b (rad)."""
PAPER_CX = np.array([-1.0, -1.0, 0.0, 0.0, 1.0, 1.0]) * math.pi / 4.0
"""Eq. 13's c_x in canonical order (rad, from lateral, positive towards the rear)."""
PAPER_CY = np.zeros(NUM_LEGS)
"""Eq. 13's c_y (rad)."""
DEFAULT_OMEGA = 2.0 * math.pi
"""Default angular frequency (rad/s): one gait cycle per second. The paper gives none for HEXA."""


def superellipse_period_factor(d):
    """``C(d)``: period of Eq. 12 on its limit cycle is ``C(d) a b / w``.

    Parameters
    ----------
    d : float
        Superellipse exponent (>= 2).

    Returns
    -------
    float
        ``4 B(1/d, 1/d) / d**2``; ``pi`` for ``d = 2``.
    """
    return 4.0 * float(_beta_function(1.0 / d, 1.0 / d)) / (d * d)


def ring_coupling(sequence):
    """Symmetric nearest-neighbour coupling of a ring of legs.

    With equal lags of 2 pi / 6 between consecutive legs of ``sequence`` (closing the ring), the
    ring is phase-locked in that travelling wave (its twisted state is stable because the lag is
    below pi / 2). The in-phase state is stable too, so the wave is selected by the initial
    phases (:func:`nominal_phase_offsets`), which the gait controller always sets.

    Parameters
    ----------
    sequence : sequence of int, length 6
        A permutation of the canonical leg indices, in swing order.

    Returns
    -------
    numpy.ndarray, shape (6, 6)
        K with +1 between ring neighbours, 0 elsewhere.
    """
    sequence = tuple(int(i) for i in sequence)
    if sorted(sequence) != list(range(NUM_LEGS)):
        raise ValueError(f'sequence must be a permutation of 0..5, got {sequence}')
    K = np.zeros((NUM_LEGS, NUM_LEGS))
    for k, leg in enumerate(sequence):
        nxt = sequence[(k + 1) % NUM_LEGS]
        K[leg, nxt] = K[nxt, leg] = 1.0
    return K


def coupling_matrix(gait):
    """Coupling matrix K of a gait.

    Parameters
    ----------
    gait : {'tripod', 'wave', 'ripple'}

    Returns
    -------
    numpy.ndarray, shape (6, 6)
    """
    if gait == 'tripod':
        return TRIPOD_COUPLING.copy()
    if gait == 'wave':
        return ring_coupling(WAVE_SEQUENCE)
    if gait == 'ripple':
        return ring_coupling(RIPPLE_SEQUENCE)
    raise ValueError(f'unknown gait {gait!r}; expected one of {GAITS}')


def nominal_phase_offsets(gait):
    """Phase of each leg relative to leg 0 (lf) in the locked gait.

    Parameters
    ----------
    gait : {'tripod', 'wave', 'ripple'}

    Returns
    -------
    numpy.ndarray, shape (6,)
        Offsets in [0, 2 pi) (rad); a leg with offset ``-k 2 pi / 6`` swings ``k`` sixths of a
        cycle after leg 0.
    """
    if gait == 'tripod':
        offsets = np.array([0.0, math.pi, math.pi, 0.0, 0.0, math.pi])
    elif gait in ('wave', 'ripple'):
        sequence = WAVE_SEQUENCE if gait == 'wave' else RIPPLE_SEQUENCE
        lag = np.empty(NUM_LEGS)
        for k, leg in enumerate(sequence):
            lag[leg] = k
        offsets = -(lag - lag[0]) * 2.0 * math.pi / NUM_LEGS
    else:
        raise ValueError(f'unknown gait {gait!r}; expected one of {GAITS}')
    return np.mod(offsets, 2.0 * math.pi)


def _vector(value, name):
    arr = np.broadcast_to(np.asarray(value, dtype=np.float64), (NUM_LEGS,)).copy()
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name} must be finite, got {arr}')
    arr.setflags(write=False)
    return arr


@dataclasses.dataclass(frozen=True)
class CpgParameters:
    """Parameters of the CPG network, canonical leg order.

    Attributes
    ----------
    a, b : numpy.ndarray, shape (6,)
        Half-width (x, rad) and half-height (y, rad) of each limit cycle; positive.
    c_x, c_y : numpy.ndarray, shape (6,)
        Centres of the limit cycles (rad).
    omega : float
        Angular frequency (rad/s): of every leg with ``equalise_periods``, else Eq. 12's ``w``.
    d : float
        Superellipse exponent, >= 2 (keeps the vector field continuously differentiable).
    gamma : float
        Forcing strength towards the limit cycle (1/s), >= 0.
    coupling_strength : float
        lambda of Eq. 12 (1/s).
    coupling : numpy.ndarray, shape (6, 6)
        K of Eq. 12 (zero diagonal).
    equalise_periods : bool
        Per-leg ``w_i`` so that all legs share the period ``2 pi / omega`` (module docstring).
    """

    a: np.ndarray = dataclasses.field(default_factory=lambda: PAPER_A.copy())
    b: np.ndarray = dataclasses.field(default_factory=lambda: PAPER_B.copy())
    c_x: np.ndarray = dataclasses.field(default_factory=lambda: PAPER_CX.copy())
    c_y: np.ndarray = dataclasses.field(default_factory=lambda: PAPER_CY.copy())
    omega: float = DEFAULT_OMEGA
    d: float = 2.0
    gamma: float = 1.0
    coupling_strength: float = 0.3
    coupling: np.ndarray = dataclasses.field(default_factory=lambda: TRIPOD_COUPLING.copy())
    equalise_periods: bool = True

    def __post_init__(self):
        for name in ('a', 'b', 'c_x', 'c_y'):
            object.__setattr__(self, name, _vector(getattr(self, name), name))
        if np.any(self.a <= 0) or np.any(self.b <= 0):
            raise ValueError(f'a and b must be positive, got a={self.a}, b={self.b}')
        if not (math.isfinite(self.omega) and self.omega > 0):
            raise ValueError(f'omega must be positive (rad/s), got {self.omega}')
        if not (math.isfinite(self.d) and self.d >= 2.0):
            raise ValueError(f'd must be >= 2, got {self.d}')
        if not (math.isfinite(self.gamma) and self.gamma >= 0):
            raise ValueError(f'gamma must be >= 0, got {self.gamma}')
        if not math.isfinite(self.coupling_strength):
            raise ValueError(f'coupling_strength must be finite, got {self.coupling_strength}')
        K = np.array(self.coupling, dtype=np.float64)
        if K.shape != (NUM_LEGS, NUM_LEGS) or not np.all(np.isfinite(K)):
            raise ValueError(f'coupling must be a finite (6, 6) matrix, got shape {K.shape}')
        if np.any(np.diag(K) != 0):
            raise ValueError('coupling must have a zero diagonal (no self-coupling)')
        K.setflags(write=False)
        object.__setattr__(self, 'coupling', K)

    @classmethod
    def for_gait(cls, gait='tripod', **overrides):
        """The paper's defaults (Eqs. 13-15, canonical order) with the coupling of ``gait``."""
        return cls(coupling=coupling_matrix(gait), **overrides)

    @property
    def w(self):
        """numpy.ndarray, shape (6,): Eq. 12's rotation factor ``w_i`` per leg."""
        if not self.equalise_periods:
            return np.full(NUM_LEGS, self.omega)
        return self.omega * self.a * self.b * superellipse_period_factor(self.d) / (2 * math.pi)

    @property
    def periods(self):
        """numpy.ndarray, shape (6,): natural period of each uncoupled oscillator (s)."""
        return superellipse_period_factor(self.d) * self.a * self.b / self.w

    def replace(self, **changes):
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)


class CpgNetwork:
    """Eq. 12 for six legs with a fixed-step RK4 integrator.

    States have shape ``(..., 6, 2)``: ``[..., leg, (x, y)]`` in radians.

    Parameters
    ----------
    params : CpgParameters
    """

    def __init__(self, params):
        if not isinstance(params, CpgParameters):
            raise ValueError(f'params must be CpgParameters, got {type(params).__name__}')
        self._p = params
        self._w = params.w
        self._lam_K = params.coupling_strength * params.coupling

    @property
    def params(self):
        """CpgParameters: the parameters in use."""
        return self._p

    @staticmethod
    def _check_state(state):
        state = np.asarray(state, dtype=np.float64)
        if state.ndim < 2 or state.shape[-2:] != (NUM_LEGS, 2):
            raise ValueError(f'state must have shape (..., 6, 2), got {state.shape}')
        return state

    def shape_function(self, state):
        """``H_c`` of Eq. 11 per leg.

        Parameters
        ----------
        state : array_like, shape (..., 6, 2)

        Returns
        -------
        numpy.ndarray, shape (..., 6)
        """
        state = self._check_state(state)
        p = self._p
        u = (state[..., 0] - p.c_x) / p.a
        v = (state[..., 1] - p.c_y) / p.b
        return np.abs(u) ** p.d + np.abs(v) ** p.d

    def derivative(self, state):
        """Right-hand side of Eq. 12.

        Parameters
        ----------
        state : array_like, shape (..., 6, 2)
            ``(x, y)`` per leg (rad).

        Returns
        -------
        numpy.ndarray, shape (..., 6, 2)
            ``(dx/dt, dy/dt)`` (rad/s).
        """
        state = self._check_state(state)
        p = self._p
        dx = state[..., 0] - p.c_x
        dy = state[..., 1] - p.c_y
        u = dx / p.a
        v = dy / p.b
        if p.d == 2.0:
            H = u * u + v * v
            dHdx = 2.0 * u / p.a
            dHdy = 2.0 * v / p.b
        else:
            H = np.abs(u) ** p.d + np.abs(v) ** p.d
            dHdx = p.d * np.sign(u) * np.abs(u) ** (p.d - 1.0) / p.a
            dHdy = p.d * np.sign(v) * np.abs(v) ** (p.d - 1.0) / p.b
        radial = p.gamma * (1.0 - H)
        coupling = dy @ self._lam_K.T
        out = np.empty_like(state)
        out[..., 0] = -self._w * dHdy + radial * dHdx
        out[..., 1] = self._w * dHdx + radial * dHdy + coupling
        return out

    def stiffness(self, state=None):
        """Largest relaxation rate of the dynamics (1/s), for choosing sub-steps.

        Parameters
        ----------
        state : array_like, shape (..., 6, 2), optional
            Off the limit cycle the radial term grows like ``H ** (2 (d - 1) / d)``; with a state
            the estimate covers it.

        Returns
        -------
        float
            An upper estimate: ``gamma d**2 max(1, H)**(2 (d-1)/d) / min(a, b)**2`` plus the
            rotation and coupling rates.
        """
        p = self._p
        growth = 1.0
        if state is not None:
            h_max = float(np.max(self.shape_function(state)))
            if not math.isfinite(h_max):
                raise ValueError('state is not finite')
            growth = max(1.0, h_max) ** (2.0 * (p.d - 1.0) / p.d)
        return float(p.gamma * p.d ** 2 * growth / min(p.a.min(), p.b.min()) ** 2
                     + np.max(self._w * p.d / (p.a * p.b))
                     + np.abs(self._lam_K).sum(axis=1).max())

    def substeps_for(self, dt, state=None, max_rate_dt=0.5):
        """Number of RK4 sub-steps that keeps ``stiffness * dt_sub <= max_rate_dt``.

        Parameters
        ----------
        dt : float
            Step (s).
        state : array_like, shape (..., 6, 2), optional
            Current state (see :meth:`stiffness`).
        max_rate_dt : float
            Bound on stiffness times sub-step (dimensionless; RK4 is stable up to about 2.7).

        Returns
        -------
        int
        """
        return max(1, math.ceil(self.stiffness(state) * dt / max_rate_dt))

    def step(self, state, dt, substeps=None):
        """Advance the network by ``dt`` with fixed-step classical RK4.

        Parameters
        ----------
        state : array_like, shape (..., 6, 2)
        dt : float
            Step (s), > 0.
        substeps : int, optional
            RK4 sub-steps per ``dt``; default :meth:`substeps_for` the current state (2 on the
            tripod's cycle at 100 Hz).

        Returns
        -------
        numpy.ndarray, shape (..., 6, 2)
        """
        state = self._check_state(state)
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f'dt must be positive (s), got {dt}')
        n = self.substeps_for(dt, state) if substeps is None else int(substeps)
        if n < 1:
            raise ValueError(f'substeps must be >= 1, got {substeps}')
        h = dt / n
        f = self.derivative
        for _ in range(n):
            k1 = f(state)
            k2 = f(state + 0.5 * h * k1)
            k3 = f(state + 0.5 * h * k2)
            k4 = f(state + h * k3)
            state = state + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return state

    def simulate(self, state, dt, n_steps, substeps=None):
        """Trajectory of ``n_steps`` steps.

        Parameters
        ----------
        state : array_like, shape (..., 6, 2)
        dt : float
            Step (s).
        n_steps : int
        substeps : int, optional
            As in :meth:`step` (default: chosen per step from the state).

        Returns
        -------
        numpy.ndarray, shape (n_steps + 1, ..., 6, 2)
            The initial state followed by the state after each step.
        """
        state = self._check_state(state)
        out = np.empty((int(n_steps) + 1,) + state.shape)
        out[0] = state
        for k in range(int(n_steps)):
            state = self.step(state, dt, substeps)
            out[k + 1] = state
        return out

    def phase(self, state):
        """Phase of each oscillator on its cycle (see the module docstring).

        Parameters
        ----------
        state : array_like, shape (..., 6, 2)

        Returns
        -------
        numpy.ndarray, shape (..., 6)
            In [0, 2 pi) (rad).
        """
        state = self._check_state(state)
        p = self._p
        theta = np.arctan2((state[..., 1] - p.c_y) / p.b, (state[..., 0] - p.c_x) / p.a)
        return np.mod(theta, 2.0 * math.pi)

    def state_at_phase(self, phase):
        """Point of each leg's limit cycle at the given phases.

        Parameters
        ----------
        phase : array_like, shape (..., 6)
            Phases (rad).

        Returns
        -------
        numpy.ndarray, shape (..., 6, 2)
            States with ``H_c = 1`` and :meth:`phase` equal to ``phase`` (mod 2 pi).
        """
        phase = np.asarray(phase, dtype=np.float64)
        p = self._p
        c, s = np.cos(phase), np.sin(phase)
        # Scale the direction (c, s) onto the superellipse |u|^d + |v|^d = 1 (same angle).
        scale = (np.abs(c) ** p.d + np.abs(s) ** p.d) ** (-1.0 / p.d)
        return np.stack([p.c_x + p.a * scale * c, p.c_y + p.b * scale * s], axis=-1)
