"""A camera pitch that no longer matches the calibration, seen in the holes themselves.

Pure (no rclpy). The bird's-eye view is made for the camera pose of the calibration. A camera
pitched ``delta`` further down (a bumped mount, a sagging body, a slope) sees each ground point
nearer than the view says, by a factor that grows along the view: evenly spaced holes then show
an apparent period that grows (or, pitched up, shrinks) with distance, and hole widths that do
the same. :func:`check_pitch` fits the pitch error that makes the holes' edges evenly spaced
again, corrects the period and the hole centres for it, and refuses when it cannot:

- the true edges are ``a + k P +- W / 2`` (hole k on the period P, width W), and a point the
  view puts at ``q`` lies where the ray from the calibrated camera centre through ``q``,
  turned down by ``delta`` about the lateral axis, meets the ground (:func:`correct_points`);
- for a given ``delta`` the best ``a, P, W`` are a linear least-squares fit, so ``delta`` is
  a one-dimensional search; its uncertainty, and the period's, follow from the fit's Jacobian
  with the edge noise (:attr:`PitchCheckConfig.edge_sigma_m`, or the fit's own residual when
  that is larger);
- beyond :attr:`PitchCheckConfig.max_pitch_error_rad`, or with a period uncertain by more than
  :attr:`PitchCheckConfig.max_period_sigma_m` after correction, the estimate is refused.

A height error of the camera scales the view evenly (the ground map of a camera raised by
``dh`` is the calibrated one scaled by ``1 + dh / h`` about the camera's foot point): evenly
spaced holes cannot show it, and neither can this check; only the body height from the leg
kinematics can (``height_error_m``, when the caller knows it).

The camera centre comes from the calibration: its homography on undistorted pixels and K
(``calibrate --camera-info``) give the camera pose over the ground
(:func:`camera_centre_from_calibration`); a calibration without intrinsics cannot be checked.
"""

from __future__ import annotations

import collections
import dataclasses
import math

import numpy as np
from scipy.optimize import minimize_scalar

__all__ = [
    'PitchCheck',
    'PitchCheckConfig',
    'PitchTracker',
    'camera_centre_from_calibration',
    'check_pitch',
    'correct_points',
]


@dataclasses.dataclass(frozen=True)
class PitchCheckConfig:
    """Settings of :func:`check_pitch`.

    Attributes
    ----------
    max_pitch_error_rad : float
        Largest pitch error corrected (rad); beyond it the frame is refused (recalibrate).
    max_period_sigma_m : float
        Largest period uncertainty (1 sigma, m) after correction that is published.
    edge_sigma_m : float
        Noise of one hole edge in the bird's-eye view (m), the floor of the fit's own estimate.
    search_rad : float
        The pitch error is searched in ``[-search_rad, search_rad]`` (rad).
    min_pitch_sigma_rad : float
        Floor of the pitch's uncertainty (rad), however many frames agree.
    calibration_sigma_rad : float
        How well the calibration knows the pitch (rad): the estimate is fused with a pitch
        error of 0 at this uncertainty unless the holes disagree beyond three standard
        deviations of the two.
    measured_postures : int
        Photograph postures whose frames measure the pitch (the first ones, >= 0): the robot
        stands there as it stood for the calibration, so a pitch seen there is the mount's.
        Later postures are corrected by what those found, not measured again: the body
        stands on other feet in each, and its own tilt (a few tenths of a degree where the
        legs are off the model) would be taken for the mount's. 0: every posture measured
        afresh. (:meth:`hexfft_perception.pipeline.HolePipeline.process` is told the
        posture of each frame; frames with no posture are all measured.)
    """

    max_pitch_error_rad: float = math.radians(1.5)
    max_period_sigma_m: float = 0.0005
    edge_sigma_m: float = 0.0002
    search_rad: float = math.radians(4.0)
    min_pitch_sigma_rad: float = math.radians(0.01)
    calibration_sigma_rad: float = math.radians(0.03)
    measured_postures: int = 1

    def __post_init__(self):
        postures = self.measured_postures
        if isinstance(postures, bool) or int(postures) != postures or postures < 0:
            raise ValueError(f'measured_postures must be an integer >= 0, got {postures!r}')
        object.__setattr__(self, 'measured_postures', int(postures))
        for field in dataclasses.fields(self):
            if field.name == 'measured_postures':
                continue
            value = float(getattr(self, field.name))
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f'{field.name} must be a finite positive number, got '
                                 f'{value!r}')
            object.__setattr__(self, field.name, value)
        if self.search_rad < self.max_pitch_error_rad:
            raise ValueError('search_rad must be at least max_pitch_error_rad')


@dataclasses.dataclass(frozen=True)
class PitchCheck:
    """Result of :func:`check_pitch`.

    Attributes
    ----------
    ok : bool
        Whether the corrected period may be published; when False, ``reason`` says why.
    reason : str
    pitch_error_rad : float
        Estimated pitch of the camera further down than at calibration (rad, NaN when not
        estimated).
    pitch_sigma_rad : float
        Its uncertainty (1 sigma, rad).
    period_m : float
        Period after correction (m).
    period_sigma_m : float
        Its uncertainty (1 sigma, m), the pitch's uncertainty included.
    uncorrected_period_m : float
        The same fit with no pitch error (m): ``period_m - uncorrected_period_m`` is the
        pitch error's effect on the period.
    hole_centres_x, hole_centres_y : tuple of float
        Hole centres (m, base_footprint) after correction, in the order given.
    hole_width_m : float
        Hole width after correction (m).
    edge_rms_m : float
        RMS of the edges about the corrected, evenly spaced model (m).
    source : str
        ``'holes'`` when the holes overruled the calibration, ``'calibration and holes'`` when
        the estimate is the two fused.
    frame_pitch_error_rad, frame_pitch_sigma_rad : float
        This frame's own estimate and its uncertainty (rad), before any fusion with earlier
        frames (``pitch_error_rad`` is the fused one, used for the correction).
    """

    ok: bool
    reason: str
    pitch_error_rad: float = math.nan
    pitch_sigma_rad: float = math.nan
    period_m: float = math.nan
    period_sigma_m: float = math.nan
    uncorrected_period_m: float = math.nan
    hole_centres_x: tuple = ()
    hole_centres_y: tuple = ()
    hole_width_m: float = math.nan
    edge_rms_m: float = math.nan
    frame_pitch_error_rad: float = math.nan
    frame_pitch_sigma_rad: float = math.nan
    source: str = ''

    @property
    def period_effect_m(self):
        """What the pitch error did to the period: uncorrected minus corrected (m)."""
        return self.uncorrected_period_m - self.period_m

    def as_dict(self):
        """JSON-friendly summary."""
        def num(value):
            return None if not math.isfinite(value) else float(value)

        return {'ok': self.ok, 'reason': self.reason,
                'pitch_error_rad': num(self.pitch_error_rad),
                'pitch_sigma_rad': num(self.pitch_sigma_rad), 'source': self.source,
                'period_m': num(self.period_m), 'period_sigma_m': num(self.period_sigma_m),
                'period_effect_m': num(self.period_effect_m),
                'frame_pitch_error_rad': num(self.frame_pitch_error_rad)}


def camera_centre_from_calibration(calibration):
    """The calibrated camera centre over the ground, from the homography and K.

    Parameters
    ----------
    calibration : hexfft_perception.birdseye.Calibration
        With intrinsics (its homography then maps undistorted pixels through K).

    Returns
    -------
    numpy.ndarray, shape (3,)
        Camera centre (m) in ``base_footprint`` (z: height above the ground).

    Raises
    ------
    ValueError
        For a calibration without intrinsics, or one that puts the camera below the ground.
    """
    if not calibration.has_intrinsics:
        raise ValueError('the calibration has no intrinsics (calibrate --camera-info): the '
                         'camera pose cannot be recovered from it')
    region = calibration.region
    s = region.scale
    pixel_from_metric = np.array([[0.0, -s, region.y_max * s - 0.5],
                                  [-s, 0.0, region.x_max * s - 0.5], [0.0, 0.0, 1.0]])
    # ground (x, y, 1) -> undistorted pixel ~ K [r1 r2 t] (x, y, 1)
    columns = np.linalg.inv(calibration.camera_matrix) @ np.linalg.inv(
        calibration.homography) @ pixel_from_metric
    scale = 2.0 / (np.linalg.norm(columns[:, 0]) + np.linalg.norm(columns[:, 1]))
    middle = np.array([(region.x_min + region.x_max) / 2, (region.y_min + region.y_max) / 2, 1])
    if (columns @ middle)[2] < 0:  # the view's middle lies in front of the camera
        scale = -scale
    r1, r2, t = (columns * scale).T
    u, _, vt = np.linalg.svd(np.column_stack([r1, r2, np.cross(r1, r2)]))
    rotation = u @ vt
    centre = -rotation.T @ t
    if centre[2] <= 0:
        raise ValueError(f'the calibration puts the camera {centre[2]:.3f} m above the ground')
    return centre


def correct_points(points_xy, camera_centre, pitch_error_rad, height_error_m=0.0):
    """Where ground points of the bird's-eye view really lie for a camera pitched further down.

    Parameters
    ----------
    points_xy : array_like, shape (N, 2)
        Points (m) as the calibrated view places them, ``base_footprint``.
    camera_centre : array_like, shape (3,)
        Calibrated camera centre (m).
    pitch_error_rad : float
        The camera's pitch further down than at calibration (rad), about the lateral axis
        through its centre.
    height_error_m : float
        The camera's height above the calibrated one (m).

    Returns
    -------
    numpy.ndarray, shape (N, 2)
        NaN where the turned ray no longer meets the ground ahead.
    """
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    centre = np.asarray(camera_centre, dtype=float)
    rays = np.column_stack([pts - centre[:2], np.full(len(pts), -centre[2])])
    c, s = math.cos(pitch_error_rad), math.sin(pitch_error_rad)
    turned = rays @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]).T
    height = centre[2] + height_error_m
    with np.errstate(divide='ignore', invalid='ignore'):
        t = np.where(turned[:, 2] < 0, height / -turned[:, 2], np.nan)
    return centre[:2] + turned[:, :2] * t[:, None]


def _fit_edges(edges_x, index):
    """Linear fit of edges ``e = a + k P +- W / 2``: (a, P, W), residuals."""
    k = np.concatenate([index, index])
    sign = np.concatenate([np.full(index.size, 0.5), np.full(index.size, -0.5)])
    design = np.column_stack([np.ones(k.size), k, sign])
    coeffs, *_ = np.linalg.lstsq(design, edges_x, rcond=None)
    return coeffs, edges_x - design @ coeffs


def check_pitch(edges_x, centres_y, coarse_period_m, camera_centre, config=None,
                height_error_m=0.0, prior=None):
    """Estimate the camera's pitch error from hole edges, and the period corrected for it.

    Parameters
    ----------
    edges_x : array_like, shape (N, 2)
        Each hole's near and far edge (m along x) in the calibrated bird's-eye view,
        ``base_footprint``; a hole with a NaN edge is left out.
    centres_y : array_like, shape (N,)
        Each hole's lateral centre (m).
    coarse_period_m : float
        A period (m) to number the holes by (a hole hidden between two is skipped).
    camera_centre : array_like, shape (3,)
        :func:`camera_centre_from_calibration`.
    config : PitchCheckConfig, optional
    height_error_m : float
        The camera's height above the calibrated one, when known (m; the holes cannot tell).
    prior : tuple of float, optional
        ``(pitch_rad, sigma_rad)`` of earlier frames (:meth:`PitchTracker.prior`), fused with
        this frame's own estimate.

    Returns
    -------
    PitchCheck
        Hole centres (corrected) for the holes used, nearest first.
    """
    config = PitchCheckConfig() if config is None else config
    pairs = np.asarray(edges_x, dtype=float).reshape(-1, 2)
    cy = np.asarray(centres_y, dtype=float).ravel()
    if pairs.shape[0] != cy.size:
        raise ValueError('edges_x and centres_y must describe the same holes')
    if not math.isfinite(coarse_period_m) or coarse_period_m <= 0:
        raise ValueError(f'coarse_period_m must be positive, got {coarse_period_m!r}')
    keep = np.all(np.isfinite(pairs), axis=1)
    pairs, cy = pairs[keep], cy[keep]
    if pairs.shape[0] < 2:
        return PitchCheck(ok=False, reason=f'{pairs.shape[0]} hole(s) with both edges: the '
                                           f'pitch check needs 2')
    order = np.argsort(pairs.mean(axis=1))
    pairs, cy = pairs[order], cy[order]
    cx = pairs.mean(axis=1)
    index = np.round((cx - cx[0]) / coarse_period_m)
    if np.unique(index).size != index.size:
        return PitchCheck(ok=False, reason='two holes on one period: cannot number them')
    # Far edges first, then near ones, as _fit_edges orders them (+W/2, then -W/2).
    edges = np.concatenate([np.column_stack([pairs[:, 1], cy]),
                            np.column_stack([pairs[:, 0], cy])])

    def residual_of(pitch):
        moved = correct_points(edges, camera_centre, pitch, height_error_m)[:, 0]
        if not np.all(np.isfinite(moved)):
            return None, None, None
        coeffs, residual = _fit_edges(moved, index)
        return coeffs, residual, moved

    def cost(pitch):
        residual = residual_of(pitch)[1]
        return math.inf if residual is None else float(residual @ residual)

    uncorrected, _, _ = residual_of(0.0)
    if uncorrected is None:
        return PitchCheck(ok=False, reason='a hole edge lies beyond the camera horizon')
    # The cost is smooth and has one minimum over a few degrees: a coarse grid, then refined.
    grid = np.linspace(-config.search_rad, config.search_rad, 33)
    start = grid[int(np.argmin([cost(p) for p in grid]))]
    step = grid[1] - grid[0]
    pitch = float(minimize_scalar(cost, bounds=(start - step, start + step), method='bounded',
                                  options={'xatol': 1e-7}).x)
    coeffs, residual, moved = residual_of(pitch)
    if coeffs is None:
        return PitchCheck(ok=False, reason='the corrected view lies beyond the horizon')
    dof = residual.size - 4
    sigma = max(config.edge_sigma_m, math.sqrt(float(residual @ residual) / dof)
                if dof > 0 else 0.0)
    # Gauss-Newton covariance of (a, P, W, pitch) from the edges' Jacobian.
    h = 1e-6
    plus = correct_points(edges, camera_centre, pitch + h, height_error_m)[:, 0]
    minus = correct_points(edges, camera_centre, pitch - h, height_error_m)[:, 0]
    d_pitch = (plus - minus) / (2 * h)
    k = np.concatenate([index, index])
    sign = np.concatenate([np.full(index.size, 0.5), np.full(index.size, -0.5)])
    jacobian = np.column_stack([np.ones(k.size), k, sign, -d_pitch])
    try:
        covariance = np.linalg.inv(jacobian.T @ jacobian) * sigma ** 2
    except np.linalg.LinAlgError:
        covariance = np.full((4, 4), np.inf)
    frame_pitch, frame_sigma = pitch, math.sqrt(max(covariance[3, 3], 0.0))
    # Earlier frames' estimate of the same camera (PitchTracker): fused by inverse variance.
    if prior is not None and math.isfinite(prior[0]) and prior[1] > 0:
        weights = (1.0 / frame_sigma ** 2, 1.0 / prior[1] ** 2)
        pitch = (weights[0] * frame_pitch + weights[1] * prior[0]) / sum(weights)
        pitch_sigma = 1.0 / math.sqrt(sum(weights))
    else:
        pitch_sigma = frame_sigma
    # The calibration says the pitch error is 0 within calibration_sigma_rad; the holes overrule
    # it only when they disagree beyond three standard deviations (2 holes a frame cannot).
    source = 'holes'
    spread = math.hypot(pitch_sigma, config.calibration_sigma_rad)
    if abs(pitch) <= 3.0 * spread:
        source = 'calibration and holes'
        weights = (1.0 / pitch_sigma ** 2, 1.0 / config.calibration_sigma_rad ** 2)
        pitch = weights[0] * pitch / sum(weights)
        pitch_sigma = 1.0 / math.sqrt(sum(weights))
    pitch_sigma = max(pitch_sigma, config.min_pitch_sigma_rad)
    coeffs, residual, _ = residual_of(pitch)
    if coeffs is None:
        return PitchCheck(ok=False, reason='the corrected view lies beyond the horizon')
    # Period uncertainty at that pitch, plus what the pitch's own uncertainty does to it.
    fixed = np.linalg.inv(jacobian[:, :3].T @ jacobian[:, :3]) * sigma ** 2
    slope = (residual_of(pitch + 1e-5)[0][1] - residual_of(pitch - 1e-5)[0][1]) / 2e-5
    period_sigma = math.sqrt(max(fixed[1, 1], 0.0) + (slope * pitch_sigma) ** 2)
    n = index.size
    # A hole's centre is the middle of its corrected edges (the map is not linear across it).
    centres = correct_points(np.column_stack([cx, cy]), camera_centre, pitch, height_error_m)
    moved = correct_points(edges, camera_centre, pitch, height_error_m)[:, 0]
    centres[:, 0] = (moved[:n] + moved[n:]) / 2
    common = dict(pitch_error_rad=pitch, pitch_sigma_rad=pitch_sigma, source=source,
                  frame_pitch_error_rad=frame_pitch, frame_pitch_sigma_rad=frame_sigma,
                  period_m=float(coeffs[1]), period_sigma_m=period_sigma,
                  uncorrected_period_m=float(uncorrected[1]),
                  hole_centres_x=tuple(float(v) for v in centres[:, 0]),
                  hole_centres_y=tuple(float(v) for v in centres[:, 1]),
                  hole_width_m=float(coeffs[2]),
                  edge_rms_m=float(np.sqrt(np.mean(residual ** 2))))
    if abs(pitch) > config.max_pitch_error_rad:
        return PitchCheck(ok=False, reason=(
            f'camera pitched {math.degrees(pitch):+.2f} deg against the calibration, beyond '
            f'the {math.degrees(config.max_pitch_error_rad):.2f} deg corrected: recalibrate'),
            **common)
    if not period_sigma <= config.max_period_sigma_m:
        return PitchCheck(ok=False, reason=(
            f'camera pitch not yet measured well enough ({n} holes): after correcting '
            f'{math.degrees(pitch):+.3f} +- {math.degrees(pitch_sigma):.3f} deg the period is '
            f'uncertain by {period_sigma * 1e3:.2f} mm'), **common)
    return PitchCheck(ok=True, reason='', **common)


class PitchTracker:
    """The camera's pitch error over recent frames: each frame's own estimate
    (:attr:`PitchCheck.frame_pitch_error_rad`) fused by inverse variance.

    A mount that was bumped, or a calibration that no longer fits, stays so from frame to
    frame; one frame shows 2-4 holes, too few to pin the pitch alone.

    Parameters
    ----------
    window : int
        Frames remembered.
    """

    def __init__(self, window=30):
        if int(window) != window or window < 1:
            raise ValueError(f'window must be a positive integer, got {window!r}')
        self._frames = collections.deque(maxlen=int(window))

    def prior(self):
        """``(pitch_rad, sigma_rad)`` of the frames so far, or None before the first."""
        if not self._frames:
            return None
        weights = np.array([1.0 / s ** 2 for _, s in self._frames])
        values = np.array([p for p, _ in self._frames])
        return float(weights @ values / weights.sum()), float(1.0 / math.sqrt(weights.sum()))

    def update(self, check):
        """Add a frame's :class:`PitchCheck` (one without an estimate is ignored)."""
        pitch, sigma = check.frame_pitch_error_rad, check.frame_pitch_sigma_rad
        if math.isfinite(pitch) and math.isfinite(sigma) and sigma > 0:
            self._frames.append((float(pitch), float(sigma)))

    def reset(self):
        self._frames.clear()
