"""Renderer of a flat ground with holes, a chessboard and distractor objects, through a lens.

Used by the tests, the benchmark, calibration in the loop and the fake robot's camera.

Rendering is by inverse mapping: each pixel's four corners are cast onto the ground plane z = 0
(through the exact pixel -> ground homography of a pinhole camera), and every scene object
reports the fraction of the pixel's ground footprint it covers. The footprint is the
axis-aligned box spanned by the four corner hits; coverage of bars, bands and chessboards over
such a box is computed in closed form (separable integrals), so edges are anti-aliased and their
50 % crossings sit at the true sub-pixel positions. For the default camera (no yaw or roll) the
box is exact along the walking direction. Discs and rotated boxes use a signed-distance ramp of
one footprint width. A camera with lens distortion (``CameraIntrinsics.distortion``, plumb_bob)
casts each pixel corner along the ray of its undistorted position, so the image is the one that
lens takes.

:func:`render_optical` paints by a fast path (the same rays and closed forms, a third of the
cost, the same image within 0.02 grey levels) unless asked for the reference path.

A hand-held board is rendered the same way: the reference frame is the board's own (its plane
z = 0, the camera on its front side at z > 0).

Example
-------
>>> from hexfft_perception import camera, render
>>> field = render.HoleField(period=0.11, width=0.04, first_centre=0.2)
>>> image = render.render(camera.DEFAULT_INTRINSICS, camera.DEFAULT_MOUNT.pose(),
...                       render.Scene(objects=(field,)), render.Effects(noise_sigma=4), rng=1)
>>> image.shape, image.dtype
((480, 640, 3), dtype('uint8'))
"""

from __future__ import annotations

import dataclasses
import functools
import math

import cv2
import numpy as np

from .camera import CameraIntrinsics, pixel_to_ground_homography, project_ground_points

__all__ = [
    'ORANGE_BGR',
    'Chessboard',
    'Disc',
    'Effects',
    'GroundBox',
    'HoleField',
    'Scene',
    'expose',
    'ground_footprints',
    'prepare_lens',
    'render',
    'render_optical',
]

ORANGE_BGR = (20, 120, 245)
"""Default hole colour (HSV about (12, 234, 245) in OpenCV units), the paper's orange."""

_FAR = 1.0e6  # ground coordinate given to pixels whose rays miss the ground (m)


def _colour(name, value):
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or arr.min() < 0 or arr.max() > 255:
        raise ValueError(f'{name} must be a BGR triple in 0..255, got {value!r}')
    return tuple(float(c) for c in arr)


def _finite(name, value, positive=False, non_negative=False):
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f'{name} must be finite, got {value!r}')
    if positive and value <= 0:
        raise ValueError(f'{name} must be > 0, got {value!r}')
    if non_negative and value < 0:
        raise ValueError(f'{name} must be >= 0, got {value!r}')
    return value


def _overlap(lo, hi, a, b):
    """Length of [lo, hi] inside [a, b] (elementwise over lo, hi)."""
    return np.clip(np.minimum(hi, b) - np.maximum(lo, a), 0.0, None)


def _bars_integral(x, start, period, width, count):
    """Length of bars [start + k*period, start + k*period + width], k = 0..count-1, below x."""
    if count is None:
        shifted = x - start
        return np.floor(shifted / period) * width + np.minimum(np.mod(shifted, period), width)
    end = start + (count - 1) * period + width
    shifted = np.clip(x, start, end) - start
    return np.floor(shifted / period) * width + np.minimum(np.mod(shifted, period), width)


def _safe_span(lo, hi):
    return np.maximum(hi - lo, 1e-12)


@dataclasses.dataclass(frozen=True)
class HoleField:
    """Evenly spaced holes (bars across the walking direction) on the ground.

    Hole k covers x in ``[first_centre + k*period - width/2, first_centre + k*period + width/2]``
    and ``|y - lateral_centre| <= lateral_extent / 2`` (reference-frame metres).

    Attributes
    ----------
    period : float
        Centre-to-centre distance (m).
    width : float
        Hole width along x (m), ``0 < width < period``.
    first_centre : float
        x of the first hole's centre (m).
    count : int or None
        Number of holes; ``None`` for an endless field in both directions.
    lateral_extent : float
        Hole length across the walk (m).
    lateral_centre : float
        y of the holes' middle (m).
    colour_bgr : tuple of 3 float
        Colour of the holes (orange by default).
    """

    period: float
    width: float
    first_centre: float = 0.0
    count: int | None = 20
    lateral_extent: float = 0.40
    lateral_centre: float = 0.0
    colour_bgr: tuple = ORANGE_BGR

    def __post_init__(self):
        period = _finite('period', self.period, positive=True)
        width = _finite('width', self.width, positive=True)
        if width >= period:
            raise ValueError(f'hole width {width} m must be smaller than the period {period} m')
        object.__setattr__(self, 'period', period)
        object.__setattr__(self, 'width', width)
        object.__setattr__(self, 'first_centre', _finite('first_centre', self.first_centre))
        object.__setattr__(self, 'lateral_extent',
                           _finite('lateral_extent', self.lateral_extent, positive=True))
        object.__setattr__(self, 'lateral_centre', _finite('lateral_centre', self.lateral_centre))
        if self.count is not None and (int(self.count) != self.count or self.count < 1):
            raise ValueError(f'count must be a positive integer or None, got {self.count!r}')
        object.__setattr__(self, 'colour_bgr', _colour('colour_bgr', self.colour_bgr))

    @property
    def spacing(self):
        """Solid ground between two holes (m): ``period - width``."""
        return self.period - self.width

    def centres_between(self, x_min, x_max):
        """x of the hole centres (m) with ``x_min <= x <= x_max``, shape (N,)."""
        k_lo = math.ceil((x_min - self.first_centre) / self.period)
        k_hi = math.floor((x_max - self.first_centre) / self.period)
        if self.count is not None:
            k_lo, k_hi = max(k_lo, 0), min(k_hi, self.count - 1)
        return self.first_centre + self.period * np.arange(k_lo, k_hi + 1, dtype=float)

    def ground_bounds(self):
        """``(x_min, x_max, y_min, y_max)`` (m) of the area the holes can cover."""
        half = self.lateral_extent / 2
        if self.count is None:
            return None
        return (self.first_centre - self.width / 2,
                self.first_centre + (self.count - 1) * self.period + self.width / 2,
                self.lateral_centre - half, self.lateral_centre + half)

    def coverage(self, x0, x1, y0, y1):
        """Fraction of each ground box ``[x0, x1] x [y0, y1]`` covered by holes."""
        start = self.first_centre - self.width / 2
        along = (_bars_integral(x1, start, self.period, self.width, self.count)
                 - _bars_integral(x0, start, self.period, self.width, self.count))
        half = self.lateral_extent / 2
        across = _overlap(y0, y1, self.lateral_centre - half, self.lateral_centre + half)
        return (along / _safe_span(x0, x1)) * (across / _safe_span(y0, y1))

    def paint(self, canvas, x0, x1, y0, y1):
        _blend(canvas, self.coverage(x0, x1, y0, y1), self.colour_bgr)

    def paint_local(self, canvas, x0, x1, y0, y1, origin):
        """:meth:`paint` for the renderer's fast path: boxes (float32) in metres from
        ``origin`` (x, y) in the reference frame; the same coverage to 1e-4."""
        ox, oy = origin
        start = self.first_centre - self.width / 2 - ox
        end = math.inf if self.count is None else start + (self.count - 1) * self.period \
            + self.width
        # Count the bars from the one nearest the origin (the camera), so the integrals
        # stay small numbers that float32 holds to 0.1 um.
        n = math.floor(-start / self.period)
        if self.count is not None:
            n = min(max(n, 0), self.count - 1)
        first = start + n * self.period
        along = _local_bars_integral(x1, start, end, first, self.period, self.width)
        along -= _local_bars_integral(x0, start, end, first, self.period, self.width)
        along /= _safe_span(x0, x1)
        half = self.lateral_extent / 2
        # For y0 <= y1 the overlap with [a, b] is clip(y1, a, b) - clip(y0, a, b).
        lo, hi = self.lateral_centre - half - oy, self.lateral_centre + half - oy
        across = np.clip(y1, lo, hi)
        across -= np.clip(y0, lo, hi)
        across /= _safe_span(y0, y1)
        along *= across
        _blend(canvas, along, self.colour_bgr)


@dataclasses.dataclass(frozen=True)
class Chessboard:
    """A flat chessboard on the ground, its rows across the walking direction.

    The board has ``cols + 1`` squares across (along y) and ``rows + 1`` squares along x, so
    ``cols x rows`` inner corners (OpenCV's ``patternSize`` is ``(cols, rows)``), plus a white
    margin. Its centre is at ``(centre_x, centre_y)``.

    Attributes
    ----------
    cols, rows : int
        Inner corners across (y) and along (x).
    square : float
        Square side (m).
    centre_x, centre_y : float
        Board centre (m) in the reference frame.
    margin : float
        White border around the squares (m).
    """

    cols: int = 4
    rows: int = 8
    square: float = 0.03
    centre_x: float = 0.33
    centre_y: float = 0.0
    margin: float = 0.02
    black_bgr: tuple = (25.0, 25.0, 25.0)
    white_bgr: tuple = (235.0, 235.0, 235.0)

    def __post_init__(self):
        for name in ('cols', 'rows'):
            value = getattr(self, name)
            if int(value) != value or value < 2:
                raise ValueError(f'{name} (inner corners) must be an integer >= 2, got {value!r}')
        object.__setattr__(self, 'square', _finite('square', self.square, positive=True))
        object.__setattr__(self, 'margin', _finite('margin', self.margin, non_negative=True))
        object.__setattr__(self, 'centre_x', _finite('centre_x', self.centre_x))
        object.__setattr__(self, 'centre_y', _finite('centre_y', self.centre_y))
        object.__setattr__(self, 'black_bgr', _colour('black_bgr', self.black_bgr))
        object.__setattr__(self, 'white_bgr', _colour('white_bgr', self.white_bgr))

    def inner_corners(self):
        """Inner corners (x, y) in metres, shape (rows * cols, 2), row-major from the far-left.

        Row r (0 = farthest, largest x) and column c (0 = leftmost, largest y) give index
        ``r * cols + c``; this is the order the bird's-eye view uses (forward is up).
        """
        r = np.arange(self.rows)
        c = np.arange(self.cols)
        xs = self.centre_x + ((self.rows - 1) / 2 - r) * self.square
        ys = self.centre_y + ((self.cols - 1) / 2 - c) * self.square
        grid_x, grid_y = np.meshgrid(xs, ys, indexing='ij')
        return np.column_stack([grid_x.ravel(), grid_y.ravel()])

    def ground_bounds(self):
        """``(x_min, x_max, y_min, y_max)`` (m) of the board including its margin."""
        hx = (self.rows + 1) * self.square / 2 + self.margin
        hy = (self.cols + 1) * self.square / 2 + self.margin
        return (self.centre_x - hx, self.centre_x + hx, self.centre_y - hy, self.centre_y + hy)

    def _axis_terms(self, lo, hi, centre, n_squares, integral=None):
        integral = _bars_integral if integral is None else integral
        half = n_squares * self.square / 2
        a, b = centre - half, centre + half
        inside = _overlap(lo, hi, a, b)
        odd = (integral(hi, a + self.square, 2 * self.square, self.square, n_squares // 2)
               - integral(lo, a + self.square, 2 * self.square, self.square,
                          n_squares // 2)) if n_squares >= 2 else np.zeros_like(lo)
        span = _safe_span(lo, hi)
        return inside / span, odd / span

    def paint(self, canvas, x0, x1, y0, y1, integral=None):
        nx, ny = self.rows + 1, self.cols + 1
        hx = nx * self.square / 2 + self.margin
        hy = ny * self.square / 2 + self.margin
        board = (_overlap(x0, x1, self.centre_x - hx, self.centre_x + hx) / _safe_span(x0, x1)
                 * _overlap(y0, y1, self.centre_y - hy, self.centre_y + hy) / _safe_span(y0, y1))
        _blend(canvas, board, self.white_bgr)
        in_x, odd_x = self._axis_terms(x0, x1, self.centre_x, nx, integral)
        in_y, odd_y = self._axis_terms(y0, y1, self.centre_y, ny, integral)
        # Black where exactly one of the two square indices is odd (separable XOR integral).
        black = odd_x * (in_y - odd_y) + (in_x - odd_x) * odd_y
        _blend(canvas, black, self.black_bgr)

    def paint_fast(self, canvas, x0, x1, y0, y1):
        """:meth:`paint` with the fast path's bar integral (the same to rounding)."""
        self.paint(canvas, x0, x1, y0, y1, integral=_bars_integral_fast)


@dataclasses.dataclass(frozen=True)
class Disc:
    """A flat disc on the ground (a distractor: a lid, a ball's shadow, a coin of colour)."""

    x: float
    y: float
    radius: float
    colour_bgr: tuple = ORANGE_BGR

    def __post_init__(self):
        object.__setattr__(self, 'x', _finite('x', self.x))
        object.__setattr__(self, 'y', _finite('y', self.y))
        object.__setattr__(self, 'radius', _finite('radius', self.radius, positive=True))
        object.__setattr__(self, 'colour_bgr', _colour('colour_bgr', self.colour_bgr))

    def ground_bounds(self):
        """``(x_min, x_max, y_min, y_max)`` (m) of the disc."""
        return (self.x - self.radius, self.x + self.radius,
                self.y - self.radius, self.y + self.radius)

    def paint(self, canvas, x0, x1, y0, y1):
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        footprint = np.maximum(np.maximum(x1 - x0, y1 - y0), 1e-9)
        distance = np.hypot(cx - self.x, cy - self.y) - self.radius
        _blend(canvas, np.clip(0.5 - distance / footprint, 0.0, 1.0), self.colour_bgr)


@dataclasses.dataclass(frozen=True)
class GroundBox:
    """A flat rectangle on the ground with any yaw (a distractor: a tile, a tape strip)."""

    x: float
    y: float
    length: float
    breadth: float
    yaw: float = 0.0
    colour_bgr: tuple = ORANGE_BGR

    def __post_init__(self):
        for name in ('x', 'y', 'yaw'):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        object.__setattr__(self, 'length', _finite('length', self.length, positive=True))
        object.__setattr__(self, 'breadth', _finite('breadth', self.breadth, positive=True))
        object.__setattr__(self, 'colour_bgr', _colour('colour_bgr', self.colour_bgr))

    def ground_bounds(self):
        """``(x_min, x_max, y_min, y_max)`` (m) of the rotated rectangle."""
        half = math.hypot(self.length, self.breadth) / 2
        return (self.x - half, self.x + half, self.y - half, self.y + half)

    def paint(self, canvas, x0, x1, y0, y1):
        cx, cy = (x0 + x1) / 2 - self.x, (y0 + y1) / 2 - self.y
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        along = np.abs(c * cx + s * cy) - self.length / 2
        across = np.abs(-s * cx + c * cy) - self.breadth / 2
        outside = np.hypot(np.maximum(along, 0), np.maximum(across, 0))
        distance = outside + np.minimum(np.maximum(along, across), 0)
        footprint = np.maximum(np.maximum(x1 - x0, y1 - y0), 1e-9)
        _blend(canvas, np.clip(0.5 - distance / footprint, 0.0, 1.0), self.colour_bgr)


def _blend(canvas, coverage, colour):
    """canvas = canvas * (1 - coverage) + colour * coverage, in place (canvas (H, W, 3))."""
    # As canvas -= coverage * (canvas - colour), by OpenCV on whole 3-channel rows: numpy's
    # broadcasting over a last axis of 3 costs seven times as much.
    cov = coverage.astype(np.float32)
    step = cv2.subtract(canvas, (*colour, 0.0))
    cv2.multiply(step, cv2.merge([cov, cov, cov]), dst=step)
    cv2.subtract(canvas, step, dst=canvas)


@dataclasses.dataclass(frozen=True)
class Scene:
    """Ground colour, far colour and objects painted in order (later ones on top).

    Attributes
    ----------
    objects : tuple
        :class:`HoleField`, :class:`Chessboard`, :class:`Disc`, :class:`GroundBox` or any object
        with ``paint(canvas, x0, x1, y0, y1)``.
    ground_bgr : tuple of 3 float
        Colour of the floor (grey concrete by default).
    far_bgr : tuple of 3 float
        Colour of pixels whose rays do not hit the ground (above the horizon).
    """

    objects: tuple = ()
    ground_bgr: tuple = (150.0, 155.0, 160.0)
    far_bgr: tuple = (200.0, 190.0, 180.0)

    def __post_init__(self):
        object.__setattr__(self, 'objects', tuple(self.objects))
        for obj in self.objects:
            if not callable(getattr(obj, 'paint', None)):
                raise ValueError(f'scene object {obj!r} has no paint() method')
        object.__setattr__(self, 'ground_bgr', _colour('ground_bgr', self.ground_bgr))
        object.__setattr__(self, 'far_bgr', _colour('far_bgr', self.far_bgr))


@dataclasses.dataclass(frozen=True)
class Effects:
    """Image degradations, applied in this order: lighting (gradient, shadow band, brightness,
    white balance), blur, noise, JPEG.

    Attributes
    ----------
    lighting_gradient : float
        Peak relative brightness change of a linear ramp across the image: 0.12 makes one edge
        12 % brighter and the opposite edge 12 % darker.
    lighting_angle : float
        Direction of the ramp in the image (rad, 0 = brighter to the right, pi/2 = brighter
        towards the bottom).
    blur_sigma : float
        Standard deviation of a Gaussian blur (px), 0 for none.
    noise_sigma : float
        Standard deviation of additive Gaussian noise (grey levels of 0..255).
    jpeg_quality : int or None
        Encode and decode as JPEG with this quality (1..100), or not at all.
    brightness : float
        Overall exposure factor (0.5 half as bright; the sensor clips at 255).
    white_balance_bgr : tuple of 3 float
        Gains of the B, G and R channels (a colour cast: (0.8, 1.0, 1.2) is warm).
    shadow_band : tuple of 4 float or None
        ``(angle_rad, offset_px, width_px, depth)``: a straight shadow across the image, its
        centre line at ``offset_px`` from the image centre along the direction ``angle_rad``
        (0: a vertical band, pi/2: a horizontal one), ``width_px`` wide with 6 px soft edges,
        darkening by the fraction ``depth``.
    """

    lighting_gradient: float = 0.0
    lighting_angle: float = 0.0
    blur_sigma: float = 0.0
    noise_sigma: float = 0.0
    jpeg_quality: int | None = None
    brightness: float = 1.0
    white_balance_bgr: tuple = (1.0, 1.0, 1.0)
    shadow_band: tuple | None = None

    def __post_init__(self):
        gradient = _finite('lighting_gradient', self.lighting_gradient)
        if not -1 < gradient < 1:
            raise ValueError(f'lighting_gradient must be in (-1, 1), got {gradient}')
        object.__setattr__(self, 'lighting_gradient', gradient)
        object.__setattr__(self, 'lighting_angle', _finite('lighting_angle', self.lighting_angle))
        object.__setattr__(self, 'blur_sigma',
                           _finite('blur_sigma', self.blur_sigma, non_negative=True))
        object.__setattr__(self, 'noise_sigma',
                           _finite('noise_sigma', self.noise_sigma, non_negative=True))
        if self.jpeg_quality is not None and (
                int(self.jpeg_quality) != self.jpeg_quality or not 1 <= self.jpeg_quality <= 100):
            raise ValueError(f'jpeg_quality must be an integer 1..100 or None, '
                             f'got {self.jpeg_quality!r}')
        object.__setattr__(self, 'brightness',
                           _finite('brightness', self.brightness, positive=True))
        gains = np.asarray(self.white_balance_bgr, dtype=float)
        if gains.shape != (3,) or not np.all(np.isfinite(gains)) or gains.min() <= 0:
            raise ValueError(f'white_balance_bgr must be 3 positive gains, got '
                             f'{self.white_balance_bgr!r}')
        object.__setattr__(self, 'white_balance_bgr', tuple(float(g) for g in gains))
        if self.shadow_band is not None:
            band = np.asarray(self.shadow_band, dtype=float)
            if band.shape != (4,) or not np.all(np.isfinite(band)) or band[2] <= 0 or \
                    not 0 <= band[3] < 1:
                raise ValueError(f'shadow_band must be (angle_rad, offset_px, width_px > 0, '
                                 f'0 <= depth < 1), got {self.shadow_band!r}')
            object.__setattr__(self, 'shadow_band', tuple(float(b) for b in band))


def ground_footprints(intrinsics, T_ref_camera):
    """Ground boxes seen by every pixel.

    Parameters
    ----------
    intrinsics : CameraIntrinsics
    T_ref_camera : array_like, shape (4, 4)
        Camera optical frame in the ground's reference frame.

    Returns
    -------
    x0, x1 : numpy.ndarray, shape (height, width) or (height, 1)
        Extent of each pixel's ground box along x (m). When x depends on the image row only
        (no camera yaw or roll), the arrays have shape (height, 1) and broadcast.
    y0, y1 : numpy.ndarray, shape (height, width)
        Extent along y (m).
    misses : numpy.ndarray of bool, shape (height, width)
        Pixels with a corner ray that does not hit the ground in front of the camera.
    """
    if not isinstance(intrinsics, CameraIntrinsics):
        raise ValueError(f'intrinsics must be a CameraIntrinsics, got {type(intrinsics).__name__}')
    g = pixel_to_ground_homography(intrinsics, T_ref_camera)
    scale = np.abs(g).max()
    separable = (abs(g[0, 0]) <= 1e-12 * scale and abs(g[2, 0]) <= 1e-12 * scale
                 and not intrinsics.distorted)
    u = np.arange(intrinsics.width + 1, dtype=np.float64) - 0.5
    v = np.arange(intrinsics.height + 1, dtype=np.float64)[:, None] - 0.5
    if intrinsics.distorted:
        # A lens bends each corner ray: cast the ideal pinhole ray of its undistorted position.
        u, v = _undistorted_corner_grid(intrinsics)
    w = g[2, 1] * v + g[2, 2] if separable else g[2, 0] * u + g[2, 1] * v + g[2, 2]
    # Rays towards the ground have w < 0 (dz < 0); the others never reach it.
    miss = w > -1e-9
    w = np.where(miss, -1.0, w)
    inv_w = 1.0 / w
    if separable:
        gx = np.where(miss, _FAR, (g[0, 1] * v + g[0, 2]) * inv_w)
    else:
        gx = np.where(miss, _FAR, (g[0, 0] * u + g[0, 1] * v + g[0, 2]) * inv_w)
    gy = np.where(miss, _FAR, (g[1, 0] * u + (g[1, 1] * v + g[1, 2])) * inv_w)

    def corners_min_max(grid):
        if grid.shape[1] == 1:
            a, b = grid[:-1], grid[1:]
            return np.minimum(a, b), np.maximum(a, b)
        a, b, c, d = grid[:-1, :-1], grid[:-1, 1:], grid[1:, :-1], grid[1:, 1:]
        return (np.minimum(np.minimum(a, b), np.minimum(c, d)),
                np.maximum(np.maximum(a, b), np.maximum(c, d)))

    x0, x1 = corners_min_max(gx)
    y0, y1 = corners_min_max(gy)
    miss = np.broadcast_to(miss, gy.shape)
    misses = miss[:-1, :-1] | miss[:-1, 1:] | miss[1:, :-1] | miss[1:, 1:]
    return x0, x1, y0, y1, misses


def prepare_lens(intrinsics):
    """Compute and keep what every render through this lens needs (the undistorted pixel
    corners: a few hundred milliseconds for 640x480), so the first frame costs no more than
    the next. Rendering calls it itself; a camera with a frame deadline calls it at start."""
    if not isinstance(intrinsics, CameraIntrinsics):
        raise ValueError(f'intrinsics must be a CameraIntrinsics, got {type(intrinsics).__name__}')
    _corner_rays32(intrinsics)
    _corner_row_bounds(intrinsics)


@functools.lru_cache(maxsize=4)
def _undistorted_corner_grid(intrinsics):
    """Ideal pinhole positions (u, v), each (height + 1, width + 1), of the pixel corners of a
    lens (the costly part of a distorted render, the same for every pose: kept)."""
    u = np.arange(intrinsics.width + 1, dtype=np.float64) - 0.5
    v = np.arange(intrinsics.height + 1, dtype=np.float64) - 0.5
    grid_u, grid_v = np.meshgrid(u, v)
    ideal = intrinsics.undistort_pixels(np.column_stack([grid_u.ravel(), grid_v.ravel()]))
    ideal_u = ideal[:, 0].reshape(grid_u.shape)
    ideal_v = ideal[:, 1].reshape(grid_u.shape)
    ideal_u.setflags(write=False)
    ideal_v.setflags(write=False)
    return ideal_u, ideal_v


def _outline_points(intrinsics, bounds):
    """Ground points (N, 2) whose image bounds a ground rectangle's (its corners; with a lens,
    which bends the edges, points along them)."""
    x_lo, x_hi, y_lo, y_hi = bounds
    if intrinsics.distorted:
        t = np.linspace(0.0, 1.0, 33)
        xs, ys = x_lo + t * (x_hi - x_lo), y_lo + t * (y_hi - y_lo)
        return np.concatenate([np.column_stack([xs, np.full_like(xs, y_lo)]),
                               np.column_stack([xs, np.full_like(xs, y_hi)]),
                               np.column_stack([np.full_like(ys, x_lo), ys]),
                               np.column_stack([np.full_like(ys, x_hi), ys])])
    return np.array([[x_lo, y_lo], [x_lo, y_hi], [x_hi, y_lo], [x_hi, y_hi]])


def _pixel_windows(intrinsics, T_ref_camera, bounds_seq):
    """:func:`_pixel_window` of several rectangles (None: the whole image) by one projection."""
    full = (slice(0, intrinsics.height), slice(0, intrinsics.width))
    points = [None if b is None else _outline_points(intrinsics, b) for b in bounds_seq]
    given = [pts for pts in points if pts is not None]
    if not given:
        return [full] * len(bounds_seq)
    uv, in_front = project_ground_points(intrinsics, T_ref_camera, np.concatenate(given))
    windows, at = [], 0
    for pts in points:
        if pts is None:
            windows.append(full)
            continue
        windows.append(_window_of(intrinsics, uv[at:at + len(pts)], in_front[at:at + len(pts)]))
        at += len(pts)
    return windows


def _window_of(intrinsics, uv, in_front, margin_px=2):
    full = (slice(0, intrinsics.height), slice(0, intrinsics.width))
    if intrinsics.distorted:
        margin_px += 1
    if not in_front.all() or not np.all(np.isfinite(uv)):
        return full
    c0 = int(np.clip(np.floor(uv[:, 0].min()) - margin_px, 0, intrinsics.width))
    c1 = int(np.clip(np.ceil(uv[:, 0].max()) + margin_px + 1, 0, intrinsics.width))
    r0 = int(np.clip(np.floor(uv[:, 1].min()) - margin_px, 0, intrinsics.height))
    r1 = int(np.clip(np.ceil(uv[:, 1].max()) + margin_px + 1, 0, intrinsics.height))
    return slice(r0, r1), slice(c0, c1)


def _pixel_window(intrinsics, T_ref_camera, bounds, margin_px=2):
    """Row and column slices that contain a ground rectangle's image, or the whole image."""
    if bounds is None:
        return (slice(0, intrinsics.height), slice(0, intrinsics.width))
    # A ground rectangle maps to a convex quadrilateral; its corners bound it (with a lens,
    # the points along its edges do).
    uv, in_front = project_ground_points(intrinsics, T_ref_camera,
                                         _outline_points(intrinsics, bounds))
    return _window_of(intrinsics, uv, in_front, margin_px)


def _take(arr, rows, cols):
    return arr[rows] if arr.shape[1] == 1 else arr[rows, cols]


def render(intrinsics, T_ref_camera, scene, effects=None, rng=None):
    """Render a BGR camera image of a scene on the ground plane.

    The same as :func:`render_optical` followed by :func:`expose`.

    Parameters
    ----------
    intrinsics : CameraIntrinsics
        Image size and pinhole parameters.
    T_ref_camera : array_like, shape (4, 4)
        Pose of the camera optical frame in the scene's reference frame (``world`` for the fake
        robot, ``base_footprint`` for the perception tests); see
        :func:`hexfft_perception.camera.camera_pose`.
    scene : Scene
    effects : Effects, optional
        Degradations; none by default.
    rng : numpy.random.Generator or int, optional
        Source of the noise; an int is a seed; ``None`` means seed 0 (deterministic). The
        Gaussian noise itself is drawn by OpenCV's generator, seeded from ``rng`` (three times
        faster than numpy's for a full frame).

    Returns
    -------
    numpy.ndarray, shape (height, width, 3), uint8
        The image, BGR.
    """
    effects = Effects() if effects is None else effects
    return expose(render_optical(intrinsics, T_ref_camera, scene, effects), effects, rng)


def render_optical(intrinsics, T_ref_camera, scene, effects=None, reference=False):
    """The deterministic part of :func:`render`: the scene through the lens, with the
    lighting and the blur of ``effects``, before the sensor adds noise and quantises.

    Parameters
    ----------
    reference : bool
        Paint by the reference path (:func:`ground_footprints` over the whole image, each
        object's ``paint``) instead of the fast one (the same rays and closed forms, cheaper:
        see the fast path's notes below; the same image within 0.02 grey levels, which the
        render tests check).

    Other parameters are those of :func:`render`.

    Returns
    -------
    numpy.ndarray, shape (height, width, 3), float32
        Grey levels (0..255 scale, not clipped), BGR. :func:`expose` does not modify it, so a
        still camera can expose the same optical image many times.
    """
    if not isinstance(scene, Scene):
        raise ValueError(f'scene must be a Scene, got {type(scene).__name__}')
    effects = Effects() if effects is None else effects
    if not isinstance(effects, Effects):
        raise ValueError(f'effects must be an Effects, got {type(effects).__name__}')
    if not isinstance(intrinsics, CameraIntrinsics):
        raise ValueError(f'intrinsics must be a CameraIntrinsics, got {type(intrinsics).__name__}')
    h, w = intrinsics.height, intrinsics.width
    canvas = _uniform_image(h, w, scene.ground_bgr).copy()
    if reference:
        _paint_reference(intrinsics, T_ref_camera, scene, canvas)
    else:
        _paint_fast(intrinsics, T_ref_camera, scene, canvas)
    if effects.lighting_gradient:
        ramp = _unit_ramp(w, h, effects.lighting_angle)
        canvas *= (1.0 + effects.lighting_gradient * ramp)[..., None]
    if effects.shadow_band is not None:
        angle, offset, width, depth = effects.shadow_band
        c, s = math.cos(angle), math.sin(angle)
        u = (np.arange(w, dtype=np.float32) - (w - 1) / 2)[None, :]
        v = (np.arange(h, dtype=np.float32) - (h - 1) / 2)[:, None]
        inside = np.clip((width / 2 - np.abs(c * u + s * v - offset)) / 6.0 + 0.5, 0.0, 1.0)
        canvas *= (1.0 - depth * inside)[..., None]
    gains = effects.brightness * np.asarray(effects.white_balance_bgr, dtype=np.float32)
    if np.any(gains != 1.0):
        canvas *= gains.astype(np.float32)
    if effects.blur_sigma > 0:
        canvas = cv2.GaussianBlur(canvas, (0, 0), effects.blur_sigma)
    return canvas


@functools.lru_cache(maxsize=8)
def _uniform_image(height, width, colour):
    """A read-only (height, width, 3) float32 image of one colour (copying it is 20 times
    cheaper than numpy's fill of a last axis of 3)."""
    image = np.empty((height, width, 3), dtype=np.float32)
    image[...] = np.asarray(colour, dtype=np.float32)
    image.setflags(write=False)
    return image


def _paint_reference(intrinsics, T_ref_camera, scene, canvas):
    """Paint ``scene`` into ``canvas`` (h, w, 3) float32 (filled with the ground colour)."""
    x0, x1, y0, y1, misses = ground_footprints(intrinsics, T_ref_camera)
    for obj in scene.objects:
        bounds = obj.ground_bounds() if hasattr(obj, 'ground_bounds') else None
        rows, cols = _pixel_window(intrinsics, T_ref_camera, bounds)
        if rows.start >= rows.stop or cols.start >= cols.stop:
            continue
        obj.paint(canvas[rows, cols], _take(x0, rows, cols), _take(x1, rows, cols),
                  y0[rows, cols], y1[rows, cols])
    if misses.any():
        canvas[misses] = np.asarray(scene.far_bgr, dtype=np.float32)


# ----------------------------------------------------------------- the fast path
# The same pixel-corner rays and closed forms as the reference path, arranged to cost a third:
# the lens' corner table is kept (float32 and as row bounds); rays that miss the ground are
# found only in the horizon's band of rows; footprints are made only below the horizon and in
# the columns where objects are, by one cv2.perspectiveTransform, in float32 about the
# camera's ground point; hole coverage counts bars from the one nearest the camera and takes
# the remainder from the floor (numpy's float mod costs ten times a floor); blending runs on
# whole 3-channel rows in OpenCV. tests/perception/test_perception_render.py holds it to the
# reference path (``render_optical(..., reference=True)``) within 0.02 grey levels.

_MISS_W = -1e-9  # w of a corner ray at or above which it misses the ground (as above)


@functools.lru_cache(maxsize=4)
def _corner_rays(intrinsics):
    """Pixel-corner positions of the ideal pinhole, shape (height + 1, width + 1, 2) float64,
    and the outline of that grid (its first and last rows and columns), shape (M, 2)."""
    if intrinsics.distorted:
        u, v = _undistorted_corner_grid(intrinsics)
    else:
        u, v = np.meshgrid(np.arange(intrinsics.width + 1, dtype=np.float64) - 0.5,
                           np.arange(intrinsics.height + 1, dtype=np.float64) - 0.5)
    grid = np.ascontiguousarray(np.stack([u, v], axis=-1))
    outline = np.concatenate([grid[0], grid[-1], grid[:, 0], grid[:, -1]])
    grid.setflags(write=False)
    return grid, outline


@functools.lru_cache(maxsize=4)
def _corner_rays32(intrinsics):
    """:func:`_corner_rays`' grid in float32 (6e-5 px at 640 px)."""
    grid = _corner_rays(intrinsics)[0].astype(np.float32)
    grid.setflags(write=False)
    return grid


@functools.lru_cache(maxsize=4)
def _corner_planes(intrinsics):
    """:func:`_corner_rays`' grid as two contiguous planes u, v (height + 1, width + 1)."""
    grid, _ = _corner_rays(intrinsics)
    u, v = np.ascontiguousarray(grid[..., 0]), np.ascontiguousarray(grid[..., 1])
    u.setflags(write=False)
    v.setflags(write=False)
    return u, v


@functools.lru_cache(maxsize=4)
def _corner_row_bounds(intrinsics):
    """Least and largest u and v of each row of :func:`_corner_planes`, each (height + 1,)."""
    u, v = _corner_planes(intrinsics)
    return u.min(axis=1), u.max(axis=1), v.min(axis=1), v.max(axis=1)


def _corner_misses(intrinsics, g):
    """Which pixel-corner rays (height + 1, width + 1) miss the ground for the pixel -> ground
    homography ``g``. w = g[2] . (u, v, 1) is bounded on each corner row by the row's u and v
    ranges: w is computed only on the rows (the horizon's band) where the bounds straddle
    the threshold."""
    u_lo, u_hi, v_lo, v_hi = _corner_row_bounds(intrinsics)
    a, b, c = g[2]
    w_lo = np.minimum(a * u_lo, a * u_hi) + np.minimum(b * v_lo, b * v_hi) + c
    w_hi = np.maximum(a * u_lo, a * u_hi) + np.maximum(b * v_lo, b * v_hi) + c
    misses = np.empty((u_lo.size, _corner_planes(intrinsics)[0].shape[1]), dtype=bool)
    misses[w_lo > _MISS_W] = True
    misses[w_hi <= _MISS_W] = False
    band = np.flatnonzero((w_lo <= _MISS_W) & (w_hi > _MISS_W))
    if band.size:
        u, v = _corner_planes(intrinsics)
        w = u[band] * a
        w += v[band] * b
        w += c
        misses[band] = w > _MISS_W
    return misses


def _min_max_of_corners(grid, lo, hi):
    """Per pixel, the least and the largest of its four corners' values: ``lo``, ``hi`` (h, w)
    from ``grid`` (h + 1, w + 1)."""
    pair_lo = cv2.min(grid[:, :-1], grid[:, 1:])
    pair_hi = cv2.max(grid[:, :-1], grid[:, 1:])
    cv2.min(pair_lo[:-1], pair_lo[1:], dst=lo)
    cv2.max(pair_hi[:-1], pair_hi[1:], dst=hi)


def _bars_below(s, period, width):
    """Signed length of the bars [k*period, k*period + width] (integers k) from 0 to ``s``
    (elementwise), the remainder from the floor (numpy's float mod costs ten times a floor)."""
    k = s / period
    np.floor(k, out=k)
    rest = k * period
    np.subtract(s, rest, out=rest)
    np.minimum(rest, width, out=rest)
    k *= width
    k += rest
    return k


def _bars_integral_fast(x, start, period, width, count):
    """:func:`_bars_integral` with the remainder from the floor (no float mod): the same to
    rounding (where ``s / period`` rounds up to an integer, the remainder is a rounding error
    below zero instead of nearly a period: the same integral)."""
    if count is None:
        s = x - start
    else:
        s = np.clip(x, start, start + (count - 1) * period + width)
        s -= start
    return _bars_below(s, period, width)


def _local_bars_integral(x, start, end, first, period, width):
    """Length of bars [first + k*period, first + k*period + width] (all integers k) below
    ``clip(x, start, end)``, less their length below ``first``: :func:`_bars_integral` up to
    a constant (which cancels between a box's two sides), with the remainder from the
    floor (numpy's float mod costs ten times a floor)."""
    s = np.clip(x, start, end) if math.isfinite(end) else x.copy()
    s -= first
    return _bars_below(s, period, width)


def _union(windows):
    rows = slice(min(r.start for r, _ in windows), max(r.stop for r, _ in windows))
    cols = slice(min(c.start for _, c in windows), max(c.stop for _, c in windows))
    return rows, cols


def _paint_fast(intrinsics, T_ref_camera, scene, canvas):
    """:func:`_paint_reference` by the fast path."""
    g = pixel_to_ground_homography(intrinsics, T_ref_camera)
    _, outline = _corner_rays(intrinsics)
    far = np.asarray(scene.far_bgr, dtype=np.float32)
    # Rays that miss the ground: none when none of the outline's does (w is linear in the
    # ideal corner position, so its largest value over the grid is on the grid's outline,
    # to within the outline's bulge between samples: a margin of 1e-6 covers it).
    top = 0
    misses = None
    if (outline @ g[2, :2]).max() + g[2, 2] > _MISS_W - 1e-6:
        corner_miss = _corner_misses(intrinsics, g)
        pair = corner_miss[:, :-1] | corner_miss[:, 1:]
        misses = pair[:-1] | pair[1:]
        hit_rows = np.flatnonzero(~misses.all(axis=1))
        if hit_rows.size == 0:
            canvas[...] = far
            return
        top, bottom = int(hit_rows[0]), int(hit_rows[-1]) + 1
        far_image = _uniform_image(*canvas.shape[:2], scene.far_bgr)
        canvas[:top] = far_image[:top]
        canvas[bottom:] = far_image[bottom:]
        # Within [top, bottom), the rows that have a pixel which misses (the horizon's band).
        partial = top + np.flatnonzero(misses[top:bottom].any(axis=1))
    windows = []
    bounds = [obj.ground_bounds() if hasattr(obj, 'ground_bounds') else None
              for obj in scene.objects]
    for obj, (rows, cols) in zip(scene.objects,
                                 _pixel_windows(intrinsics, T_ref_camera, bounds), strict=True):
        rows = slice(max(rows.start, top), rows.stop)
        if rows.start < rows.stop and cols.start < cols.stop:
            windows.append((obj, rows, cols))
    if windows:
        rows, cols = _union([(r, c) for _, r, c in windows])
        # Footprints in float32 about the camera's ground point (within a few metres of
        # it, float32 resolves 0.1 um where pixels see 0.3 mm or more); objects with a
        # paint_local shift themselves to that origin, others get world coordinates back.
        origin = tuple(float(c) for c in np.asarray(T_ref_camera, dtype=np.float64)[:2, 3])
        to_local = np.array([[1.0, 0.0, -origin[0]], [0.0, 1.0, -origin[1]], [0.0, 0.0, 1.0]])
        corners = _corner_rays32(intrinsics)[rows.start:rows.stop + 1, cols.start:cols.stop + 1]
        hits = cv2.perspectiveTransform(corners, to_local @ g)
        gx, gy = cv2.split(hits)
        if misses is not None:
            miss_here = corner_miss[rows.start:rows.stop + 1, cols.start:cols.stop + 1]
            gx[miss_here] = _FAR
            gy[miss_here] = _FAR
        shape = (rows.stop - rows.start, cols.stop - cols.start)
        x0, x1, y0, y1 = (np.empty(shape, dtype=np.float32) for _ in range(4))
        _min_max_of_corners(gx, x0, x1)
        _min_max_of_corners(gy, y0, y1)
        for obj, r, c in windows:
            local = (slice(r.start - rows.start, r.stop - rows.start),
                     slice(c.start - cols.start, c.stop - cols.start))
            boxes = (x0[local], x1[local], y0[local], y1[local])
            if hasattr(obj, 'paint_local'):
                obj.paint_local(canvas[r, c], *boxes, origin)
                continue
            xa0, xa1, ya0, ya1 = (b.astype(np.float64) for b in boxes)
            for arr, offset in ((xa0, origin[0]), (xa1, origin[0]), (ya0, origin[1]),
                                (ya1, origin[1])):
                arr += offset
            getattr(obj, 'paint_fast', obj.paint)(canvas[r, c], xa0, xa1, ya0, ya1)
    if misses is not None and partial.size:
        band = slice(int(partial[0]), int(partial[-1]) + 1)
        canvas[band][misses[band]] = far


def expose(optical, effects=None, rng=None):
    """The sensor's part of :func:`render`: noise, quantisation to uint8 and JPEG.

    Parameters
    ----------
    optical : numpy.ndarray, shape (height, width, 3), float32
        From :func:`render_optical` (not modified).
    effects : Effects, optional
        Only ``noise_sigma`` and ``jpeg_quality`` are used here.
    rng : numpy.random.Generator or int, optional
        As for :func:`render`.

    Returns
    -------
    numpy.ndarray, shape (height, width, 3), uint8
    """
    effects = Effects() if effects is None else effects
    if not isinstance(effects, Effects):
        raise ValueError(f'effects must be an Effects, got {type(effects).__name__}')
    optical = np.asarray(optical)
    if optical.ndim != 3 or optical.shape[2] != 3 or optical.dtype != np.float32:
        raise ValueError(f'optical must be a (height, width, 3) float32 image, got '
                         f'{optical.shape} {optical.dtype}')
    if not isinstance(rng, np.random.Generator):
        rng = np.random.default_rng(0 if rng is None else rng)
    if effects.noise_sigma > 0:
        noise = np.empty_like(optical)
        cv2.setRNGSeed(int(rng.integers(0, 2**31 - 1)))
        cv2.randn(noise, 0.0, float(effects.noise_sigma))
        # One pass: the sum rounded half to even and saturated to 0..255 (np.rint, clip).
        image = cv2.add(noise, optical, dtype=cv2.CV_8U)
    else:
        canvas = np.rint(optical)
        np.clip(canvas, 0, 255, out=canvas)
        image = canvas.astype(np.uint8)
    if effects.jpeg_quality is not None:
        ok, data = cv2.imencode('.jpg', image, [cv2.IMWRITE_JPEG_QUALITY,
                                                int(effects.jpeg_quality)])
        if not ok:  # pragma: no cover - OpenCV always encodes uint8 BGR
            raise RuntimeError('JPEG encoding failed')
        image = cv2.imdecode(data, cv2.IMREAD_COLOR)
    return image


def _unit_ramp(width, height, angle):
    """Linear ramp over the image, -1 at one extreme and +1 at the other, shape (H, W)."""
    c, s = math.cos(angle), math.sin(angle)
    u = (np.arange(width, dtype=np.float32) - (width - 1) / 2)[None, :]
    v = (np.arange(height, dtype=np.float32) - (height - 1) / 2)[:, None]
    proj = c * u + s * v
    extent = abs(c) * (width - 1) / 2 + abs(s) * (height - 1) / 2
    return proj / np.float32(max(extent, 1e-9))
