"""Footfall planning: the step length for the next walk, from the holes and the feet (no rclpy).

The paper sets the step length to the measured hole period. That keeps every foot at the same
place relative to the holes from one step to the next, but only if the feet start centred in
their gaps, and errors (slip, estimate error) accumulate. This planner also measures where the
feet stand relative to the holes (the hole centres in ``base_footprint`` from perception, the
feet from forward kinematics of the measured joints) and corrects the step by the mean phase
error of the feet, bounded by ``max_phase_correction_m``: the paper's future work ("correct the
accumulated error from where the holes sit in the image").

Known limitation (see README, "What is unfinished"): with a tripod gait the two tripods touch
down half a cycle apart, so with ``step = period`` their footfalls sit half a period apart
relative to the holes; mirrored legs (``lf``/``rf``) cannot both be centred in gaps by the step
length alone. Per-leg stroke offsets in the CPG are the planned fix.
"""

import dataclasses
import math

import numpy as np


@dataclasses.dataclass(frozen=True)
class HolesObservation:
    """Hole centres seen in one frame.

    Attributes
    ----------
    centres_x : numpy.ndarray, shape (N,)
        Hole centres along x in ``base_footprint`` (m).
    stamp_s : float
        Source image time (s).
    """

    centres_x: np.ndarray
    stamp_s: float


@dataclasses.dataclass(frozen=True)
class PlannerConfig:
    """Parameters of :class:`FootfallPlanner` (metres).

    Attributes
    ----------
    phase_correction : bool
        Correct the step by the feet's phase error (off: the paper's ``step = period``).
    foot_radius_m : float
        Radius of a foot, for margins.
    max_phase_correction_m : float
        Largest change of one step for phase correction.
    """

    phase_correction: bool = True
    foot_radius_m: float = 0.01
    max_phase_correction_m: float = 0.01

    def __post_init__(self):
        for name in ('foot_radius_m', 'max_phase_correction_m'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f'{name} must be a non-negative length, got {value!r}')


def wrap_phase(offset, period):
    """Wrap distances to ``[-period/2, period/2)``."""
    return (np.asarray(offset, dtype=float) + period / 2) % period - period / 2


def phase_errors(feet_x, hole_centres_x, period):
    """Signed distance of each foot from the centre of its gap (m).

    Parameters
    ----------
    feet_x : array_like, shape (M,)
        Foot x positions in the frame of the holes (m).
    hole_centres_x : array_like, shape (N,), N >= 1
        Hole centres (m); the lattice is fitted to all of them.
    period : float
        Hole period (m).

    Returns
    -------
    numpy.ndarray, shape (M,)
        Positive when the foot is ahead of its gap centre.
    """
    centres = np.asarray(hole_centres_x, dtype=float)
    if centres.size == 0:
        raise ValueError('no hole centres to measure the phase against')
    # Least-squares lattice origin: the circular mean of the centres' phases.
    angles = 2 * np.pi * centres / period
    origin = period * math.atan2(np.sin(angles).mean(), np.cos(angles).mean()) / (2 * np.pi)
    gap_centre = origin + period / 2
    return wrap_phase(np.asarray(feet_x, dtype=float) - gap_centre, period)


class FootfallPlanner:
    """Step length from the period, corrected by where the feet stand relative to the holes.

    Parameters
    ----------
    config : PlannerConfig
    forward_kinematics : callable, optional
        ``q (6, 3) -> feet (6, 3)`` in ``base_link``; defaults to the HEXA model of
        ``config/hexa.yaml``.
    """

    def __init__(self, config, forward_kinematics=None):
        self.config = config
        if forward_kinematics is None:
            from hexfft_cpg.kinematics import load_hexa_model

            forward_kinematics = load_hexa_model().forward_kinematics
        self._fk = forward_kinematics
        self._q = None
        self.last_phase_errors = None

    def observe_joints(self, q):
        """Latest measured joint angles, shape (6, 3), rad."""
        self._q = np.asarray(q, dtype=float)

    def plan(self, period_m, spacing_m, holes):
        """Step length (m) for the next walk.

        Raises
        ------
        ValueError
            For a non-positive or non-finite period.
        """
        if not (math.isfinite(period_m) and period_m > 0):
            raise ValueError(f'cannot plan with hole period {period_m!r}')
        if not self.config.phase_correction or holes is None or self._q is None or \
                len(holes.centres_x) == 0:
            return float(period_m)
        feet_x = self._fk(self._q)[:, 0]
        errors = phase_errors(feet_x, holes.centres_x, period_m)
        self.last_phase_errors = errors
        # Circular mean: feet a whole period apart are at the same phase.
        angles = 2 * np.pi * errors / period_m
        mean_error = period_m * math.atan2(np.sin(angles).mean(), np.cos(angles).mean()) / (
            2 * np.pi)
        limit = self.config.max_phase_correction_m
        return float(period_m - np.clip(mean_error, -limit, limit))
