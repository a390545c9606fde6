"""Camera image -> hole period, spacing and hole positions: the whole perception stack.

:class:`HolePipeline` is what the ROS node, the ``estimate`` CLI and the benchmark call::

    calibration = load_calibration('calibration.yaml')
    pipeline = HolePipeline(calibration)
    result = pipeline.process(bgr_image)
    if result.ok:
        print(result.period_m, result.spacing_m, result.confidence)

Stages: bird's-eye warp (Eq. 8) -> HSV mask, contours, shape filter, crop
(:mod:`.segmentation`) -> a sub-pixel hole profile along the walking direction -> period
(:func:`hexfft_perception.period.estimate_period`) -> metres (calibration scale, or the pinhole
relation of Eqs. 9-10).

The profile is soft: inside the crop each pixel's colour is projected on the line from the
ground colour to the hole colour (both measured in the crop), which is linear in the fraction of
the pixel that a hole covers, so anti-aliased edges keep their sub-pixel position; pixels away
from accepted holes (distractors) are zeroed first.
"""

from __future__ import annotations

import dataclasses
import math
import time

import cv2
import numpy as np

from .birdseye import Calibration, warp_to_birdseye
from .fields import split_runs
from .period import METHODS, NoPeriodError, PeriodEstimate, estimate_period, periodic_r2
from .pose_check import (
    PitchCheck,
    PitchCheckConfig,
    PitchTracker,
    camera_centre_from_calibration,
    check_pitch,
    correct_points,
)
from .segmentation import Segmentation, SegmentationConfig, segment_holes

__all__ = [
    'HoleEstimate',
    'HolePipeline',
    'PIPELINE_METHODS',
    'PipelineConfig',
    'PinholeScale',
    'check_bgr_image',
]

PIPELINE_METHODS = ('centres', *METHODS)
"""Period estimators of :class:`PipelineConfig`."""

_EDGE_MARGIN_PX = 2  # rows kept beyond the hole mask so anti-aliased edge ramps stay whole


@dataclasses.dataclass(frozen=True)
class PinholeScale:
    """Pixels to metres by the paper's pinhole relation ``H = oy * Z / f`` (Eqs. 9-10).

    The bird's-eye period is first expressed in camera pixels at the image centre, along the
    lateral axis (where ground lengths are not foreshortened), using the calibration's
    homography; then Eq. 10 converts it.

    Attributes
    ----------
    focal_px : float
        Focal length (px), e.g. from ``calibrate --focal-table``.
    distance_m : float
        Distance from the camera to the ground point at the image centre (m).
    """

    focal_px: float
    distance_m: float

    def __post_init__(self):
        for name in ('focal_px', 'distance_m'):
            value = float(getattr(self, name))
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f'{name} must be a finite positive number, got {value!r}')
            object.__setattr__(self, name, value)

    def metres_per_birdseye_px(self, calibration, image_size):
        """Metres per bird's-eye pixel implied by Eq. 10 at the image centre."""
        homography = calibration.homography_for(image_size)
        inverse = np.linalg.inv(homography)
        centre = np.array([(image_size[0] - 1) / 2, (image_size[1] - 1) / 2, 1.0])
        bird = homography @ centre
        bird = bird[:2] / bird[2]
        pts = np.array([[bird[0] - 0.5, bird[1]], [bird[0] + 0.5, bird[1]]])
        cam = cv2.perspectiveTransform(pts.reshape(-1, 1, 2), inverse).reshape(-1, 2)
        camera_px_per_bird_px = float(np.linalg.norm(cam[1] - cam[0]))
        return camera_px_per_bird_px * self.distance_m / self.focal_px


@dataclasses.dataclass(frozen=True)
class PipelineConfig:
    """Settings of :class:`HolePipeline`.

    Attributes
    ----------
    segmentation : SegmentationConfig
    method : str
        ``'centres'`` (default): FFT with harmonic guard and sub-bin interpolation for the
        coarse period, then a least-squares line through the sub-pixel hole centres (falls back
        to the FFT's least-squares refinement when the centres do not sit on the coarse grid).
        Or any of :data:`hexfft_perception.period.METHODS` to use that estimator alone
        (``'argmax'`` is the paper's).
    min_holes : int
        Complete holes needed for an estimate (>= 2).
    pinhole : PinholeScale or None
        Convert by Eqs. 9-10 instead of the calibration's scale.
    pitch_check : PitchCheckConfig or None
        Check the camera's pitch against the calibration's from the holes
        (:mod:`hexfft_perception.pose_check`, over the frames of the postures it measures), correct
        the period and the hole centres for it, and refuse frames whose period it cannot pin;
        None (the default) skips it. Needs a calibration with intrinsics.
    run_tolerance : float
        Relative change of spacing that starts a new run of holes
        (:func:`hexfft_perception.fields.split_runs`).
    """

    segmentation: SegmentationConfig = dataclasses.field(default_factory=SegmentationConfig)
    method: str = 'centres'
    min_holes: int = 2
    pinhole: PinholeScale | None = None
    pitch_check: PitchCheckConfig | None = None
    run_tolerance: float = 0.08

    def __post_init__(self):
        if not isinstance(self.segmentation, SegmentationConfig):
            raise ValueError('segmentation must be a SegmentationConfig')
        if self.method not in PIPELINE_METHODS:
            raise ValueError(f'method must be one of {PIPELINE_METHODS}, got {self.method!r}')
        if isinstance(self.min_holes, bool) or int(self.min_holes) != self.min_holes or \
                self.min_holes < 2:
            raise ValueError(f'min_holes must be an integer >= 2, got {self.min_holes!r}')
        if self.pinhole is not None and not isinstance(self.pinhole, PinholeScale):
            raise ValueError('pinhole must be a PinholeScale or None')
        if self.pitch_check is not None and not isinstance(self.pitch_check, PitchCheckConfig):
            raise ValueError('pitch_check must be a PitchCheckConfig or None')
        if not 0 < self.run_tolerance < 0.5:
            raise ValueError(f'run_tolerance must be in (0, 0.5), got {self.run_tolerance!r}')


@dataclasses.dataclass(frozen=True, eq=False)
class HoleEstimate:
    """Result of :meth:`HolePipeline.process`.

    Attributes
    ----------
    ok : bool
        Whether an estimate was made; when False, ``reason`` says why and the metric fields
        are NaN.
    reason : str
    method : str
        The pipeline's period estimator (``PipelineConfig.method``).
    period_m, spacing_m, hole_width_m : float
        Centre-to-centre period, solid ground between holes (period - width) and hole width
        (m), along the walking direction.
    confidence : float
        0..1 (see :class:`hexfft_perception.period.PeriodEstimate`), reduced when the hole
        centres disagree with the period.
    period_px : float
        Period in bird's-eye pixels.
    hole_centres_x, hole_centres_y : tuple of float
        Complete holes' centres (m) in ``base_footprint``, nearest first.
    hole_widths_m : tuple of float
        Each complete hole's width along x (m), in the same order.
    line_yaw_rad : float
        Direction of the holes' centre lines in ``base_footprint`` (rad, median over the
        complete holes): pi/2 for holes straight across the walk; a robot turned by ``psi``
        (counter-clockwise) from square to the rows sees ``pi/2 - psi``.
    n_holes : int
        Complete holes used.
    n_partial : int
        Holes cut by the edge of the view (not used).
    n_rejected : int
        Colour blobs rejected by the shape filter (distractors).
    period : PeriodEstimate or None
        The estimator's output on the profile.
    crop : tuple of 4 int or None
        ``(row_top, row_bottom, col_left, col_right)`` of the crop in the bird's-eye image.
    timings_ms : dict
        Milliseconds per stage: ``warp``, ``segment``, ``profile``, ``period``, ``total``.
    birdseye : numpy.ndarray or None
        The bird's-eye BGR image (only with ``keep_images=True``).
    profile : numpy.ndarray or None
        The hole profile along the crop (only with ``keep_images=True``).
    segmentation : Segmentation or None
        (only with ``keep_images=True``).
    runs : tuple of HoleRun
        The complete holes in runs of one spacing, nearest first
        (:func:`hexfft_perception.fields.split_runs`): more than one where the spacing changes
        in view; then ``period_m`` is the first run's, the one the feet meet next.
    next_period_m : float
        The next field's period (m) when the view holds a change of spacing and the second run
        has at least two spacings; NaN otherwise.
    pitch_check : PitchCheck or None
        The camera pitch check (``PipelineConfig.pitch_check``): the estimated pitch error and
        its effect on the period; ``period_m``, ``spacing_m`` and the hole centres are then the
        corrected ones, and a frame it refuses is not ok (``reason`` says why).
    """

    ok: bool
    reason: str
    method: str = ''
    period_m: float = math.nan
    spacing_m: float = math.nan
    hole_width_m: float = math.nan
    confidence: float = 0.0
    period_px: float = math.nan
    hole_centres_x: tuple = ()
    hole_centres_y: tuple = ()
    hole_widths_m: tuple = ()
    line_yaw_rad: float = math.pi / 2
    n_holes: int = 0
    n_partial: int = 0
    n_rejected: int = 0
    period: PeriodEstimate | None = None
    crop: tuple | None = None
    timings_ms: dict = dataclasses.field(default_factory=dict)
    birdseye: np.ndarray | None = None
    profile: np.ndarray | None = None
    segmentation: Segmentation | None = None
    runs: tuple = ()
    next_period_m: float = math.nan
    pitch_check: PitchCheck | None = None

    def as_dict(self):
        """JSON-friendly summary (no images)."""
        out = {
            'ok': self.ok, 'reason': self.reason,
            'period_m': _num(self.period_m), 'period_px': _num(self.period_px),
            'spacing_m': _num(self.spacing_m), 'hole_width_m': _num(self.hole_width_m),
            'confidence': _num(self.confidence), 'n_holes': self.n_holes,
            'n_partial': self.n_partial, 'n_rejected': self.n_rejected,
            'hole_centres_x_m': list(self.hole_centres_x),
            'hole_centres_y_m': list(self.hole_centres_y),
            'line_yaw_rad': self.line_yaw_rad,
            'timings_ms': dict(self.timings_ms),
        }
        out['method'] = self.method
        if self.period is not None:
            out['harmonic_corrected'] = self.period.harmonic_corrected
        if self.pitch_check is not None:
            out['pitch_check'] = self.pitch_check.as_dict()
        out['runs'] = [run.as_dict() for run in self.runs]
        out['next_period_m'] = _num(self.next_period_m)
        return out


def _num(value):
    return None if value is None or not math.isfinite(value) else float(value)


def check_bgr_image(image):
    """Raise ValueError unless ``image`` is a non-empty (H, W, 3) uint8 array."""
    if not isinstance(image, np.ndarray):
        raise ValueError(f'image must be a numpy array, got {type(image).__name__}')
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f'image must be BGR with shape (H, W, 3), got {image.shape}')
    if image.dtype != np.uint8:
        raise ValueError(f'image must be uint8 (8-bit BGR), got {image.dtype}')
    if image.shape[0] < 2 or image.shape[1] < 2:
        raise ValueError(f'image of {image.shape[1]}x{image.shape[0]} px is too small')


class HolePipeline:
    """Camera BGR image -> :class:`HoleEstimate`.

    Parameters
    ----------
    calibration : Calibration
    config : PipelineConfig, optional
    """

    def __init__(self, calibration, config=None):
        if not isinstance(calibration, Calibration):
            raise ValueError(f'calibration must be a Calibration, got '
                             f'{type(calibration).__name__}')
        self.calibration = calibration
        self.config = PipelineConfig() if config is None else config
        if not isinstance(self.config, PipelineConfig):
            raise ValueError('config must be a PipelineConfig')
        self.pitch_tracker = PitchTracker()
        self._pose_key = None  # the photograph posture of the last frame
        self._postures = 0     # postures seen (pose keys)
        self._camera_centre = None
        if self.config.pitch_check is not None:
            if self.config.pinhole is not None:
                raise ValueError('pitch_check works in the calibration\'s metric view: not '
                                 'with the pinhole scale')
            try:
                self._camera_centre = camera_centre_from_calibration(calibration)
            except ValueError as exc:
                raise ValueError(f'pitch_check: {exc}') from None

    def _mount_moved(self, prior):
        """Whether the postures measured found the mount pitched off the calibration beyond
        three standard deviations of both (then later postures are corrected by it; else
        they are not checked: their pitch is the body's own); ``prior`` is the tracker's
        ``(pitch, sigma)`` or None."""
        if prior is None:
            return False
        pitch, sigma = prior
        return abs(pitch) > 3.0 * math.hypot(sigma, self.config.pitch_check.calibration_sigma_rad)

    def metres_per_px(self, image_size):
        """Metres per bird's-eye pixel for camera images of ``(width, height)``."""
        if self.config.pinhole is not None:
            return self.config.pinhole.metres_per_birdseye_px(self.calibration, image_size)
        return 1.0 / self.calibration.scale

    def process(self, image, keep_images=False, pose_key=None):
        """Estimate the hole period in one camera frame.

        Parameters
        ----------
        image : numpy.ndarray, shape (H, W, 3), uint8
            BGR camera frame, at the calibrated size or a resized version of it.
        keep_images : bool
            Keep the bird's-eye image, profile and segmentation in the result (debug, plots).
        pose_key : hashable, optional
            The photograph posture the frame belongs to (a new key: the next posture). The
            pitch check measures in the first ``measured_postures`` postures and corrects
            later ones by what it found (:class:`~.pose_check.PitchCheckConfig`). None: the
            same posture as the frame before.

        Returns
        -------
        HoleEstimate
            ``ok`` is False (with a reason) when no holes, too few holes or no period is found.

        Raises
        ------
        ValueError
            For an image that is not 8-bit BGR, and
            :class:`hexfft_perception.birdseye.CalibrationError` for a size the calibration
            cannot serve.
        """
        check_bgr_image(image)
        if pose_key is not None and pose_key != self._pose_key:
            self._pose_key = pose_key
            self._postures += 1
            if self.config.pitch_check is not None and \
                    self.config.pitch_check.measured_postures == 0:
                self.pitch_tracker.reset()
        t0 = time.perf_counter()
        bird = warp_to_birdseye(image, self.calibration)
        t1 = time.perf_counter()
        seg = segment_holes(bird, self.calibration.scale, self.config.segmentation)
        t2 = time.perf_counter()
        complete = seg.complete_holes
        common = dict(method=self.config.method, n_holes=len(complete),
                      n_partial=len(seg.holes) - len(complete), n_rejected=seg.rejected,
                      crop=seg.crop)
        if keep_images:
            common.update(birdseye=bird, segmentation=seg)

        def timings(*stamps):
            names = ('warp', 'segment', 'profile', 'period')
            starts = (t0, *stamps[:-1])
            out = {name: (b - a) * 1e3
                   for name, a, b in zip(names[:len(stamps)], starts, stamps, strict=True)}
            out['total'] = (stamps[-1] - t0) * 1e3
            return out

        if len(complete) < self.config.min_holes:
            reason = ('no holes in view' if not seg.holes else
                      f'{len(complete)} complete hole(s) in view, need {self.config.min_holes}')
            return HoleEstimate(ok=False, reason=reason, timings_ms=timings(t1, t2), **common)
        row_lo = max(0, seg.crop[0] - _EDGE_MARGIN_PX)
        row_hi = min(bird.shape[0] - 1, seg.crop[1] + _EDGE_MARGIN_PX)
        cols = slice(seg.crop[2], seg.crop[3] + 1)
        alpha = _soft_alpha(bird[row_lo:row_hi + 1, cols], seg.holes_mask[row_lo:row_hi + 1, cols])
        profile = alpha.mean(axis=1, dtype=np.float64)
        t3 = time.perf_counter()
        widths = [b.width_px for b in complete]
        coarse_method = 'interp' if self.config.method == 'centres' else self.config.method
        min_period = max(4.0, 1.05 * min(widths))
        try:
            est = estimate_period(profile, method=coarse_method, min_period_px=min_period)
        except NoPeriodError as exc:
            return HoleEstimate(ok=False, reason=f'no period: {exc}',
                                timings_ms=timings(t1, t2, t3), **common)
        centres_v, hole_widths = _hole_centres(profile, complete, row_lo, row_hi)
        period_px = est.period_px
        if self.config.method == 'centres':
            fitted = _fit_centres(centres_v, est.period_px)
            if fitted is None:
                est = estimate_period(profile, method='fft', min_period_px=min_period)
                period_px = est.period_px
                fitted = _fit_centres(centres_v, period_px)
            else:
                period_px = fitted[0]
            consistency = 0.0 if fitted is None else fitted[1]
            support = {2: 0.6, 3: 0.85}.get(len(complete), 1.0)
            confidence = periodic_r2(profile, period_px, max_harmonics=8) * support * consistency
        else:
            fitted = _fit_centres(centres_v, period_px)
            consistency = 0.0 if fitted is None else fitted[1]
            confidence = est.confidence * consistency
        t4 = time.perf_counter()
        m_per_px = self.metres_per_px((image.shape[1], image.shape[0]))
        region = self.calibration.region
        xs = region.row_to_x(centres_v)
        order = np.argsort(xs)  # nearest (smallest x) first
        xs = xs[order]
        ys = np.array([region.pixel_to_metric([[b.centre_u, b.centre_v]])[0, 1]
                       for b in complete])[order]
        widths_m = np.asarray(hole_widths)[order] * m_per_px
        width_m = float(np.median(hole_widths)) * m_per_px
        period_m = period_px * m_per_px
        runs = tuple(split_runs(xs, self.config.run_tolerance))
        next_period_m = math.nan
        near = np.ones(xs.size, dtype=bool)
        if len(runs) > 1:
            # A change of spacing in view: the period is the run the feet meet next; the next
            # field's counts once its run has two spacings.
            first = runs[0]
            near = xs <= first.last_x_m
            period_m = first.period_m
            period_px = period_m / m_per_px
            confidence = self._run_confidence(profile, row_lo, first, m_per_px)
            if runs[1].n_holes >= 3:
                next_period_m = runs[1].period_m
        # Bird's-eye rows run along -x and columns along -y at one scale, so a centre line
        # of slope dv/du points along (slope, 1) in (x, y).
        line_yaw = math.atan2(1.0, float(np.median(_soft_slopes(alpha, complete, row_lo,
                                                                 seg.crop[2]))))
        ok, reason, pitch = True, '', None
        limit = self.config.pitch_check.measured_postures if self.config.pitch_check else 0
        measuring = self._pose_key is None or limit == 0 or self._postures <= limit
        prior = self.pitch_tracker.prior() if self._camera_centre is not None else None
        if self._camera_centre is not None and (measuring or self._mount_moved(prior)):
            # Edges from each hole's centre and area width (on rendered frames these gave
            # a smaller bias than the profile's half-plateau crossings).
            # The run the feet meet next only: a change of spacing is not a bend of the view.
            pitch = check_pitch(np.column_stack([xs - widths_m / 2, xs + widths_m / 2])[near],
                                ys[near], period_m, self._camera_centre,
                                self.config.pitch_check, prior=prior)
            if measuring:
                self.pitch_tracker.update(pitch)
            if pitch.ok:
                period_m, width_m = pitch.period_m, pitch.hole_width_m
                corrected = correct_points(np.column_stack([xs, ys]), self._camera_centre,
                                           pitch.pitch_error_rad)
                corrected[near, 0] = pitch.hole_centres_x
                xs, ys = corrected[:, 0], corrected[:, 1]
            else:
                ok, reason = False, f'pitch check: {pitch.reason}'
        return HoleEstimate(
            ok=ok, reason=reason, period_m=period_m, spacing_m=period_m - width_m,
            hole_width_m=width_m, confidence=float(confidence), period_px=float(period_px),
            hole_centres_x=tuple(float(x) for x in xs), pitch_check=pitch,
            hole_centres_y=tuple(float(y) for y in ys),
            hole_widths_m=tuple(float(w) for w in widths_m),
            line_yaw_rad=line_yaw, period=est, runs=runs, next_period_m=next_period_m,
            timings_ms=timings(t1, t2, t3, t4), profile=profile if keep_images else None,
            **common)

    def _run_confidence(self, profile, row_lo, run, m_per_px):
        """Confidence of the nearest run's period: the periodic fit of the profile over its
        holes (half a period either side), as for the whole view."""
        region = self.calibration.region
        period_px = run.period_m / m_per_px
        top = (region.x_max - (run.last_x_m + run.period_m / 2)) * region.scale - 0.5
        bottom = (region.x_max - (run.first_x_m - run.period_m / 2)) * region.scale - 0.5
        lo, hi = max(0, int(top) - row_lo), min(profile.size, int(math.ceil(bottom)) - row_lo)
        segment = profile[lo:hi]
        if segment.size < 8 or not period_px > 2:
            return 0.0
        support = {2: 0.6, 3: 0.85}.get(run.n_holes, 1.0)
        return periodic_r2(segment, period_px, max_harmonics=8) * support


def _soft_alpha(crop_bgr, crop_holes_mask):
    """Per-pixel hole fraction over the crop, float32 (rows, cols): 0 = ground, ~1 = hole, from
    each pixel's colour between the mean ground and hole colours (anti-aliased edges give
    sub-pixel positions); the binary mask where the colours cannot be told apart."""
    support = cv2.dilate(crop_holes_mask, np.ones((2 * _EDGE_MARGIN_PX + 1, 1), np.uint8))
    ground_mask = cv2.bitwise_not(support)
    hole_colour = np.array(cv2.mean(crop_bgr, mask=crop_holes_mask)[:3])
    if cv2.countNonZero(ground_mask) < crop_bgr.shape[1]:
        return (crop_holes_mask > 0).astype(np.float32)
    ground_colour = np.array(cv2.mean(crop_bgr, mask=ground_mask)[:3])
    axis = hole_colour - ground_colour
    norm2 = float(axis @ axis)
    if norm2 < 100.0:  # colours too close to separate: fall back to the binary mask
        return (crop_holes_mask > 0).astype(np.float32)
    weights = (axis / norm2).astype(np.float32)
    offset = np.float32(ground_colour @ axis / norm2)
    alpha = cv2.transform(crop_bgr.astype(np.float32), weights.reshape(1, 3)) - offset
    np.clip(alpha, 0.0, 1.0, out=alpha)
    alpha[support == 0] = 0.0
    return alpha


def _soft_slopes(alpha, complete, row_lo, col_lo):
    """Slope ``dv/du`` of each hole's centre line: the regression of v on u weighted by the
    hole fraction ``alpha`` (from :func:`_soft_alpha`, crop origin ``row_lo, col_lo``) over
    the hole's rows and columns. A binary mask's moments do not move until an edge crosses a
    pixel: a row turned 0.2 degrees, 0.5 px over a 150 px view, measured exactly square in
    8 of 36 frames of the fake robot's camera."""
    slopes = []
    for blob in complete:
        lo = max(blob.row_top - _EDGE_MARGIN_PX - row_lo, 0)
        hi = min(blob.row_bottom + _EDGE_MARGIN_PX - row_lo + 1, alpha.shape[0])
        left = max(blob.col_left - col_lo, 0)
        right = min(blob.col_right - col_lo + 1, alpha.shape[1])
        w = alpha[lo:hi, left:right].astype(np.float64)
        total = w.sum()
        if hi - lo < 2 or right - left < 2 or total <= 0:
            slopes.append(blob.slope)
            continue
        v, u = np.mgrid[lo:hi, left:right]
        du = u - (w * u).sum() / total
        dv = v - (w * v).sum() / total
        spread = (w * du * du).sum()
        slopes.append(float((w * du * dv).sum() / spread) if spread > 0 else blob.slope)
    return slopes


def _hole_centres(profile, complete, row_lo, row_hi):
    """Sub-pixel centres (bird's-eye rows) and widths (px) of holes from the soft profile."""
    centres, widths = [], []
    for blob in complete:
        lo = max(blob.row_top - _EDGE_MARGIN_PX, row_lo) - row_lo
        hi = min(blob.row_bottom + _EDGE_MARGIN_PX, row_hi) - row_lo
        segment = profile[lo:hi + 1]
        total = float(segment.sum())
        # Plateau: mean of the hole's middle half (away from the edge ramps).
        quarter = segment.size // 4
        plateau = float(segment[quarter:segment.size - quarter].mean()) if segment.size else 0.0
        if total <= 0 or plateau <= 0:
            centres.append(blob.centre_v)
            widths.append(float(blob.width_px))
            continue
        centres.append(row_lo + lo + float(np.arange(segment.size) @ segment) / total)
        widths.append(total / plateau)
    return np.asarray(centres), widths


def _fit_centres(centres_v, period_px, tolerance=0.3):
    """Least-squares period through hole centres indexed on a coarse period.

    Consecutive centres are assigned index steps ``round(diff / period_px)`` (>= 1, so a hole
    hidden by a distractor is skipped, not merged); the line ``c = a + k T`` is then fitted.

    Returns
    -------
    tuple of (float, float) or None
        ``(period_px, consistency)`` with consistency 1 for centres exactly on the grid,
        falling to 0 at 15 % of a period off; None when a step is off the coarse grid by more
        than ``tolerance`` periods or is shorter than one period.
    """
    if centres_v.size < 2 or not math.isfinite(period_px) or period_px <= 0:
        return None
    order = np.sort(centres_v)
    ratio = np.diff(order) / period_px
    steps = np.round(ratio)
    if np.any(steps < 1) or np.any(np.abs(ratio - steps) > tolerance):
        return None
    k = np.concatenate([[0.0], np.cumsum(steps)])
    k_mean = k.mean()
    period = float(((k - k_mean) @ (order - order.mean())) / ((k - k_mean) @ (k - k_mean)))
    if centres_v.size == 2:
        consistency = 1.0
    else:
        residual = order - (order.mean() + (k - k_mean) * period)
        consistency = float(np.clip(1 - np.sqrt(np.mean(residual ** 2)) / (0.15 * period), 0, 1))
    return period, consistency
