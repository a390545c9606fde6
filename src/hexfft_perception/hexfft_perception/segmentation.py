"""Hole segmentation in the bird's-eye view (paper section 3.3).

BGR -> HSV, ``cv2.inRange`` with configurable bounds (orange by default), morphological opening
and closing, ``cv2.findContours`` (Suzuki-Abe border following) and a filter that keeps only
contours shaped like holes: large enough, rectangular, lying across the walking direction, and
of a width consistent with the other holes. Everything else (a lid, a tile, a tape strip along
the walk) is rejected. Holes cut by the top or bottom edge of the view are *partial*: they are
reported but take no part in the period, so the crop holds complete holes only.

Bird's-eye conventions are those of :mod:`hexfft_perception.birdseye`: forward (+x) is up, the
walking direction is image axis 0.
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

__all__ = [
    'ORANGE_HSV_LOWER',
    'ORANGE_HSV_UPPER',
    'HoleBlob',
    'SegmentationConfig',
    'Segmentation',
    'segment_holes',
]

ORANGE_HSV_LOWER = (5, 100, 70)
"""Default lower HSV bound (OpenCV units: H 0..179, S and V 0..255)."""
ORANGE_HSV_UPPER = (25, 255, 255)
"""Default upper HSV bound."""


def _hsv_triple(name, value):
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f'{name} must be three finite numbers (H, S, V), got {value!r}')
    limits = (179, 255, 255)
    if np.any(arr < 0) or np.any(arr > limits) or np.any(arr != np.round(arr)):
        raise ValueError(f'{name} must be integers within H 0..179, S 0..255, V 0..255, '
                         f'got {value!r}')
    return tuple(int(v) for v in arr)


@dataclasses.dataclass(frozen=True)
class SegmentationConfig:
    """Colour bounds and shape filter.

    Attributes
    ----------
    hsv_lower, hsv_upper : tuple of 3 int
        Inclusive HSV bounds (OpenCV units). ``hsv_lower[0] > hsv_upper[0]`` selects a hue range
        that wraps through red (for example 170..10).
    open_px, close_px : int
        Square kernel sizes (bird's-eye pixels) of the opening (removes specks) and closing
        (fills pin holes); 0 disables either.
    min_width_m, max_width_m : float
        Accepted hole width along the walk (m).
    min_length_m : float
        Shortest accepted hole extent across the walk (m).
    min_rectangularity : float
        Contour area over its minimum-area rectangle's area.
    max_tilt_deg : float
        Largest angle between a hole's long axis and the lateral axis.
    min_aspect : float
        Smallest ratio of length (across) to width (along).
    width_tolerance : float
        Largest relative difference of a complete hole's width from the median width.
    """

    hsv_lower: tuple = ORANGE_HSV_LOWER
    hsv_upper: tuple = ORANGE_HSV_UPPER
    open_px: int = 3
    close_px: int = 5
    min_width_m: float = 0.008
    max_width_m: float = 0.20
    min_length_m: float = 0.03
    min_rectangularity: float = 0.80
    max_tilt_deg: float = 15.0
    min_aspect: float = 1.5
    width_tolerance: float = 0.35

    def __post_init__(self):
        object.__setattr__(self, 'hsv_lower', _hsv_triple('hsv_lower', self.hsv_lower))
        object.__setattr__(self, 'hsv_upper', _hsv_triple('hsv_upper', self.hsv_upper))
        lo, hi = self.hsv_lower, self.hsv_upper
        if lo[1] > hi[1] or lo[2] > hi[2]:
            raise ValueError(f'hsv_lower S and V must not exceed hsv_upper: {lo} vs {hi}')
        for name in ('open_px', 'close_px'):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or not 0 <= value <= 51:
                raise ValueError(f'{name} must be an integer 0..51, got {value!r}')
            object.__setattr__(self, name, int(value))
        for name in ('min_width_m', 'max_width_m', 'min_length_m', 'min_rectangularity',
                     'max_tilt_deg', 'min_aspect', 'width_tolerance'):
            value = float(getattr(self, name))
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f'{name} must be a finite positive number, got {value!r}')
            object.__setattr__(self, name, value)
        if self.min_width_m >= self.max_width_m:
            raise ValueError('min_width_m must be smaller than max_width_m')
        if self.min_rectangularity > 1 or self.max_tilt_deg >= 90:
            raise ValueError('min_rectangularity must be <= 1 and max_tilt_deg < 90')


@dataclasses.dataclass(frozen=True)
class HoleBlob:
    """One accepted hole in bird's-eye pixels.

    Attributes
    ----------
    row_top, row_bottom : int
        Rows of its first and last pixel (inclusive).
    col_left, col_right : int
        Columns of its first and last pixel (inclusive).
    centre_u, centre_v : float
        Centroid (pixels).
    tilt_deg : float
        Angle of the long axis from the lateral axis.
    partial : bool
        Cut by the top or bottom edge of the view (not used for the period).
    slope : float
        Signed slope ``dv/du`` of the hole's centre line (least squares over its area, from
        the contour's central moments): 0 for a hole straight across the view.
    """

    row_top: int
    row_bottom: int
    col_left: int
    col_right: int
    centre_u: float
    centre_v: float
    tilt_deg: float
    partial: bool
    slope: float = 0.0

    @property
    def width_px(self):
        return self.row_bottom - self.row_top + 1


@dataclasses.dataclass(frozen=True)
class Segmentation:
    """Output of :func:`segment_holes`.

    Attributes
    ----------
    mask : numpy.ndarray, shape (h, w), uint8
        Cleaned colour mask (255 = in the HSV range).
    holes_mask : numpy.ndarray, shape (h, w), uint8
        Filled accepted complete holes only (255).
    holes : tuple of HoleBlob
        Accepted holes, nearest last (ordered top to bottom, i.e. far to near).
    rejected : int
        Contours rejected by the shape filter.
    crop : tuple of 4 int or None
        ``(row_top, row_bottom, col_left, col_right)`` inclusive: the bounding box of the
        complete holes, or None when there are none.
    """

    mask: np.ndarray
    holes_mask: np.ndarray
    holes: tuple
    rejected: int
    crop: tuple | None

    @property
    def complete_holes(self):
        return tuple(h for h in self.holes if not h.partial)


def _colour_mask(hsv, lower, upper):
    if lower[0] <= upper[0]:
        return cv2.inRange(hsv, np.array(lower, np.uint8), np.array(upper, np.uint8))
    # Hue range wrapping through red.
    low_part = cv2.inRange(hsv, np.array(lower, np.uint8),
                           np.array((179, upper[1], upper[2]), np.uint8))
    high_part = cv2.inRange(hsv, np.array((0, lower[1], lower[2]), np.uint8),
                            np.array(upper, np.uint8))
    return cv2.bitwise_or(low_part, high_part)


def segment_holes(birdseye_bgr, scale, config=None):
    """Find the holes in a bird's-eye BGR image.

    Parameters
    ----------
    birdseye_bgr : numpy.ndarray, shape (h, w, 3), uint8
        Bird's-eye view (forward up).
    scale : float
        Bird's-eye pixels per metre.
    config : SegmentationConfig, optional

    Returns
    -------
    Segmentation
    """
    config = SegmentationConfig() if config is None else config
    if (not isinstance(birdseye_bgr, np.ndarray) or birdseye_bgr.ndim != 3
            or birdseye_bgr.shape[2] != 3 or birdseye_bgr.dtype != np.uint8
            or birdseye_bgr.size == 0):
        raise ValueError(f"bird's-eye image must be (h, w, 3) uint8 BGR, got "
                         f'{getattr(birdseye_bgr, "shape", None)} '
                         f'{getattr(birdseye_bgr, "dtype", None)}')
    if not math.isfinite(scale) or scale <= 0:
        raise ValueError(f'scale must be positive px/m, got {scale!r}')
    height, width = birdseye_bgr.shape[:2]
    hsv = cv2.cvtColor(birdseye_bgr, cv2.COLOR_BGR2HSV)
    mask = _colour_mask(hsv, config.hsv_lower, config.hsv_upper)
    if config.open_px > 1:
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((config.open_px,) * 2, np.uint8))
    if config.close_px > 1:
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE,
                                np.ones((config.close_px,) * 2, np.uint8))
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    min_w, max_w = config.min_width_m * scale, config.max_width_m * scale
    min_len = min(config.min_length_m * scale, width * 0.9)
    candidates = []
    rejected = 0
    for contour in contours:
        area = cv2.contourArea(contour)
        if area < min_w * min_len * config.min_rectangularity:
            rejected += 1
            continue
        (cu, cv), (side_a, side_b), angle = cv2.minAreaRect(contour)
        # Express the rectangle as (length across, width along, tilt of the long axis from u).
        if side_a >= side_b:
            length, breadth, tilt = side_a, side_b, angle
        else:
            length, breadth, tilt = side_b, side_a, angle + 90.0
        tilt = abs((tilt + 90.0) % 180.0 - 90.0)
        rect_area = max(length * breadth, 1e-9)
        x, y, w, h = cv2.boundingRect(contour)
        partial = y <= 0 or y + h >= height
        ok = (area / rect_area >= config.min_rectangularity and tilt <= config.max_tilt_deg
              and length >= min_len and breadth <= max_w
              and (partial or breadth >= min_w)
              and (partial or length >= config.min_aspect * breadth))
        if not ok:
            rejected += 1
            continue
        moments = cv2.moments(contour)
        centre_u = moments['m10'] / moments['m00'] if moments['m00'] else cu
        centre_v = moments['m01'] / moments['m00'] if moments['m00'] else cv
        # Regression of v on u over the hole's area: exact for a band cut by the view's sides.
        slope = moments['mu11'] / moments['mu20'] if moments['mu20'] > 0 else 0.0
        candidates.append((contour, HoleBlob(y, y + h - 1, x, x + w - 1, float(centre_u),
                                             float(centre_v), float(tilt), bool(partial),
                                             float(slope))))
    complete = [blob.width_px for _, blob in candidates if not blob.partial]
    if len(complete) >= 2:
        median = float(np.median(complete))
        kept = []
        for contour, blob in candidates:
            if not blob.partial and abs(blob.width_px - median) > config.width_tolerance * median:
                rejected += 1
            else:
                kept.append((contour, blob))
        candidates = kept
    candidates.sort(key=lambda item: item[1].centre_v)
    holes_mask = np.zeros_like(mask)
    complete_contours = [c for c, blob in candidates if not blob.partial]
    if complete_contours:
        cv2.drawContours(holes_mask, complete_contours, -1, 255, thickness=cv2.FILLED)
    blobs = tuple(blob for _, blob in candidates)
    full = [b for b in blobs if not b.partial]
    crop = None
    if full:
        crop = (min(b.row_top for b in full), max(b.row_bottom for b in full),
                min(b.col_left for b in full), max(b.col_right for b in full))
    return Segmentation(mask=mask, holes_mask=holes_mask, holes=blobs, rejected=rejected,
                        crop=crop)
