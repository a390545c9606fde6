"""Offline calibration: chessboard -> bird's-eye homography (paper Eqs. 6-7), focal length (Eq. 9).

A chessboard lies flat on the ground in front of the robot in its photograph posture, its
squares aligned with ``base_footprint``: ``cols`` inner corners across the walking direction,
``rows`` inner corners along it, its centre at ``(board_x, board_y)`` (default 0.33 m straight
ahead; see :class:`BoardPlacement`). The corners are found with ``cv2.findChessboardCorners``,
refined with ``cv2.cornerSubPix``, put into a known order from their image geometry (forward is
up in the image), and matched to their metric positions in the bird's-eye image; the homography
minimises the back-projection error of Eq. 7 (``cv2.findHomography``, least squares with
Levenberg-Marquardt refinement).
"""

from __future__ import annotations

import csv
import dataclasses
import datetime
import math
from pathlib import Path

import cv2
import numpy as np

from .birdseye import DEFAULT_REGION, BirdseyeRegion, Calibration, CalibrationError

__all__ = [
    'BoardPlacement',
    'FocalFit',
    'calibrate_birdseye',
    'find_board_corners',
    'fit_focal_length',
    'read_focal_table',
]


@dataclasses.dataclass(frozen=True)
class BoardPlacement:
    """The calibration chessboard and where it lies in ``base_footprint``.

    Attributes
    ----------
    cols : int
        Inner corners across the walking direction (along y).
    rows : int
        Inner corners along the walking direction (along x).
    square : float
        Side of one square (m).
    centre_x, centre_y : float
        Centre of the inner-corner grid (m) in ``base_footprint``.
    """

    cols: int = 4
    rows: int = 8
    square: float = 0.03
    centre_x: float = 0.33
    centre_y: float = 0.0

    def __post_init__(self):
        for name in ('cols', 'rows'):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 2:
                raise ValueError(f'{name} (inner corners) must be an integer >= 2, got {value!r}')
            object.__setattr__(self, name, int(value))
        for name in ('square', 'centre_x', 'centre_y'):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f'{name} must be finite, got {value!r}')
            object.__setattr__(self, name, value)
        if self.square <= 0:
            raise ValueError(f'square must be positive (m), got {self.square}')

    @property
    def pattern_size(self):
        """``(cols, rows)``: OpenCV's ``patternSize``."""
        return (self.cols, self.rows)

    def corner_positions(self):
        """Metric inner corners (x, y), shape (rows * cols, 2).

        Index ``r * cols + c``: row r = 0 is the farthest (largest x), column c = 0 the leftmost
        (largest y), matching :func:`find_board_corners`.
        """
        r = np.arange(self.rows)
        c = np.arange(self.cols)
        xs = self.centre_x + ((self.rows - 1) / 2 - r) * self.square
        ys = self.centre_y + ((self.cols - 1) / 2 - c) * self.square
        gx, gy = np.meshgrid(xs, ys, indexing='ij')
        return np.column_stack([gx.ravel(), gy.ravel()])


def _gray(image):
    if not isinstance(image, np.ndarray) or image.size == 0 or image.ndim not in (2, 3):
        raise CalibrationError(f'calibration image must be a non-empty (H, W[, C]) array, got '
                               f'{getattr(image, "shape", type(image).__name__)}')
    if image.dtype != np.uint8:
        raise CalibrationError(f'calibration image must be 8-bit, got {image.dtype}')
    if image.ndim == 2:
        return image
    if image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    if image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
    raise CalibrationError(f'calibration image needs 1, 3 or 4 channels, got {image.shape[2]}')


def find_board_corners(image, cols, rows):
    """Find and order a chessboard's inner corners.

    Parameters
    ----------
    image : numpy.ndarray, shape (H, W) or (H, W, 3), uint8
        Camera image (BGR or grey).
    cols, rows : int
        Inner corners across (lateral) and along (forward) the walking direction.

    Returns
    -------
    numpy.ndarray, shape (rows, cols, 2), float64
        Sub-pixel corners (u, v) in camera pixels; ``[0, 0]`` is the farthest-left corner, rows
        run towards the robot (down the image), columns to the right, whatever order OpenCV
        returned them in.

    Raises
    ------
    CalibrationError
        When the board is not found or lies across the other way round.
    """
    gray = _gray(image)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(gray, (cols, rows), flags=flags)
    if not found:
        raise CalibrationError(
            f'no {cols}x{rows} chessboard (inner corners, across x along) found in the image. '
            f'Check that the whole board with its white margin is in view, evenly lit and in '
            f'focus, and that --pattern counts inner corners (squares minus one).')
    pts = corners.reshape(-1, 2).astype(np.float64)
    # The refinement window must stay inside one square in both image directions: seen at a
    # shallow angle the squares are much shorter than wide (a window sized from the width
    # alone reached into the neighbouring corners: 2 px re-projection error at 13 degrees).
    grid_pts = pts.reshape(rows, cols, 2)
    spacing = min(np.min(np.linalg.norm(np.diff(grid_pts, axis=1), axis=2)),
                  np.min(np.linalg.norm(np.diff(grid_pts, axis=0), axis=2)))
    half = int(np.clip(math.floor(spacing * 0.4), 2, 11))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 60, 1e-4)
    refined = cv2.cornerSubPix(gray, corners.astype(np.float32), (half, half), (-1, -1),
                               criteria)
    grid = refined.reshape(rows, cols, 2).astype(np.float64)
    along_cols = np.mean(np.diff(grid, axis=1).reshape(-1, 2), axis=0)  # col index + 1
    along_rows = np.mean(np.diff(grid, axis=0).reshape(-1, 2), axis=0)  # row index + 1
    if abs(along_cols[0]) < abs(along_cols[1]):
        # OpenCV's rows run up/down the image: the board lies rotated by 90 degrees.
        if rows != cols:
            raise CalibrationError(
                f'the board lies rotated by 90 degrees: its {cols}-corner side should run '
                f'across the walking direction. Turn the board or swap --pattern to '
                f'{rows}x{cols}.')
        grid = grid.transpose(1, 0, 2)
        along_cols, along_rows = along_rows, along_cols
    if along_cols[0] < 0:
        grid = grid[:, ::-1]
    if along_rows[1] < 0:
        grid = grid[::-1]
    return np.ascontiguousarray(grid)


def calibrate_birdseye(images, board=None, region=None, max_reprojection_error_px=1.0,
                       image_names=None, require_in_view=True):
    """Bird's-eye calibration from one or more images of the same board placement.

    Parameters
    ----------
    images : sequence of numpy.ndarray
        Camera images (BGR or grey, uint8), all of one size, all showing the board where
        ``board`` says it is (several shots average the corner noise).
    board : BoardPlacement, optional
        Default: 4x8 inner corners, 30 mm squares, centred 0.33 m ahead.
    region : BirdseyeRegion, optional
        Default :data:`hexfft_perception.birdseye.DEFAULT_REGION`.
    max_reprojection_error_px : float
        Largest accepted RMS re-projection error in camera pixels.
    image_names : sequence of str, optional
        Recorded in the provenance.
    require_in_view : bool
        Refuse a region that the camera does not see entirely. Out-of-view parts of the
        bird's-eye image are blank, so a hole cut by the edge of the view looks complete and
        biases the period (measured: +6.7 mm on one hole centre, 2 % on the period).

    Returns
    -------
    Calibration

    Raises
    ------
    CalibrationError
        When a board is not found, the images differ in size, the error exceeds the bound, or
        (``require_in_view``) the region is not entirely in view; the message then gives the
        forward range the camera does see.
    """
    board = BoardPlacement() if board is None else board
    region = DEFAULT_REGION if region is None else region
    if not isinstance(region, BirdseyeRegion) or not isinstance(board, BoardPlacement):
        raise ValueError('board must be a BoardPlacement and region a BirdseyeRegion')
    if not math.isfinite(max_reprojection_error_px) or max_reprojection_error_px <= 0:
        raise ValueError(f'max_reprojection_error_px must be positive, got '
                         f'{max_reprojection_error_px!r}')
    images = list(images)
    if not images:
        raise CalibrationError('no calibration images given')
    names = list(image_names) if image_names is not None else [
        f'image {i}' for i in range(len(images))]
    size = None
    detected = []
    for name, image in zip(names, images, strict=True):
        if not isinstance(image, np.ndarray) or image.ndim < 2:
            raise CalibrationError(f'{name}: not an image')
        this = (image.shape[1], image.shape[0])
        if size is not None and this != size:
            raise CalibrationError(f'{name} is {this[0]}x{this[1]} but the first image is '
                                   f'{size[0]}x{size[1]}; use images of one camera mode')
        size = this
        try:
            detected.append(find_board_corners(image, board.cols, board.rows).reshape(-1, 2))
        except CalibrationError as exc:
            raise CalibrationError(f'{name}: {exc}') from None
    metric = board.corner_positions()
    target = region.metric_to_pixel(metric)
    source = np.concatenate(detected)
    destination = np.tile(target, (len(detected), 1))
    homography, _ = cv2.findHomography(source, destination, 0)
    if homography is None:
        raise CalibrationError('the homography could not be computed from the corners')
    # Re-projection error of the board corners into the camera image (camera pixels).
    inverse = np.linalg.inv(homography)
    predicted = cv2.perspectiveTransform(target.reshape(-1, 1, 2), inverse).reshape(-1, 2)
    errors = np.linalg.norm(np.concatenate(detected).reshape(len(detected), -1, 2)
                            - predicted[None], axis=2)
    rms = float(np.sqrt(np.mean(errors ** 2)))
    worst = float(errors.max())
    if rms > max_reprojection_error_px:
        raise CalibrationError(
            f're-projection error {rms:.3f} px RMS (max {worst:.3f} px) exceeds the bound '
            f'{max_reprojection_error_px:g} px: the board is not flat, not where --board-x/'
            f'--board-y say, the lens distorts strongly (rectify the images first), or the '
            f'images show different placements. Fix that and recalibrate.')
    in_view = _region_in_view(inverse, region, size)
    if require_in_view and not in_view:
        seen = visible_x_range(inverse, region, size)
        hint = ('the camera sees no full-width strip of it' if seen is None else
                f'the camera sees its full width only for x in {seen[0]:.3f}..{seen[1]:.3f} m; '
                f'use --x-range {math.ceil(seen[0] * 100) / 100:.2f} '
                f'{math.floor(seen[1] * 100) / 100:.2f} (or a narrower --y-range)')
        raise CalibrationError(
            f"the bird's-eye region x {region.x_min:g}..{region.x_max:g} m, "
            f'y {region.y_min:g}..{region.y_max:g} m is not entirely in the camera view: {hint}')
    provenance = {
        'tool': 'hexfft_perception.calibrate',
        'created': datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds'),
        'images': [str(n) for n in names],
        'pattern_inner_corners': {'cols_across': board.cols, 'rows_along': board.rows},
        'square_m': board.square,
        'board_centre_m': {'x': board.centre_x, 'y': board.centre_y,
                           'frame': 'base_footprint'},
        'per_image_rms_px': [float(np.sqrt(np.mean(e ** 2))) for e in errors],
        'region_fully_in_view': bool(in_view),
        'opencv': cv2.__version__,
        'method': 'findChessboardCorners + cornerSubPix + findHomography (least squares, LM)',
    }
    return Calibration(homography=homography, image_size=size, region=region,
                       reprojection_rms_px=rms, reprojection_max_px=worst,
                       provenance=provenance)


def _region_in_view(inverse, region, size):
    w, h = region.size
    corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [-0.5, h - 0.5], [w - 0.5, h - 0.5]])
    cam = cv2.perspectiveTransform(corners.reshape(-1, 1, 2), inverse).reshape(-1, 2)
    return bool(np.all((cam >= -0.5) & (cam <= np.array(size) - 0.5)))


def visible_x_range(inverse, region, size, step_m=0.0005):
    """Forward range of ``region`` whose full width lies inside the camera image.

    Parameters
    ----------
    inverse : numpy.ndarray, shape (3, 3)
        Bird's-eye pixels -> camera pixels.
    region : BirdseyeRegion
    size : tuple of int
        Camera image ``(width, height)``.
    step_m : float
        Sampling step along x (m).

    Returns
    -------
    tuple of float or None
        ``(x_min, x_max)`` in metres, or None when no full-width line is in view.
    """
    xs = np.arange(region.x_min, region.x_max + step_m / 2, step_m)
    ends = np.concatenate([np.column_stack([xs, np.full_like(xs, region.y_min)]),
                           np.column_stack([xs, np.full_like(xs, region.y_max)])])
    cam = cv2.perspectiveTransform(region.metric_to_pixel(ends).reshape(-1, 1, 2),
                                   inverse).reshape(-1, 2)
    inside = np.all((cam >= -0.5) & (cam <= np.array(size) - 0.5), axis=1)
    ok = inside[:xs.size] & inside[xs.size:]
    if not ok.any():
        return None
    return float(xs[ok].min()), float(xs[ok].max())


@dataclasses.dataclass(frozen=True)
class FocalFit:
    """Focal length fitted from (pixel length, distance, real length) rows (Eq. 9).

    Attributes
    ----------
    focal_px : float
        Least-squares fit of ``pixel = f * real / distance`` (minimises pixel residuals).
    mean_px : float
        Mean of the per-row ``pixel * distance / real`` (the paper's "average").
    std_px : float
        Standard deviation of the per-row values.
    per_row_px : tuple of float
    rms_residual_px : float
        RMS of ``pixel - focal_px * real / distance``.
    """

    focal_px: float
    mean_px: float
    std_px: float
    per_row_px: tuple
    rms_residual_px: float


def fit_focal_length(rows):
    """Fit a pinhole focal length from rows of (pixel length, distance, real length).

    Parameters
    ----------
    rows : array_like, shape (N, 3)
        Pixel length (px), distance to the camera and real length (same unit, any).

    Returns
    -------
    FocalFit

    Raises
    ------
    ValueError
        For fewer than one row, or non-finite or non-positive values.
    """
    data = np.asarray(rows, dtype=float)
    if data.ndim != 2 or data.shape[1] != 3 or data.shape[0] < 1:
        raise ValueError(f'focal table needs rows of 3 numbers, got shape {data.shape}')
    if not np.all(np.isfinite(data)) or np.any(data <= 0):
        raise ValueError('focal table values must be finite and positive')
    pixel, distance, real = data.T
    ratio = real / distance
    per_row = pixel / ratio
    focal = float(np.sum(pixel * ratio) / np.sum(ratio ** 2))
    residual = pixel - focal * ratio
    return FocalFit(focal_px=focal, mean_px=float(per_row.mean()), std_px=float(per_row.std()),
                    per_row_px=tuple(float(f) for f in per_row),
                    rms_residual_px=float(np.sqrt(np.mean(residual ** 2))))


def read_focal_table(path):
    """Read a focal table CSV: three columns pixel_length, distance, real_length.

    A header row and extra columns after the third (such as the paper's own focal column) are
    allowed; ``#`` starts a comment line.

    Raises
    ------
    ValueError
        When the file has no numeric rows or a row has fewer than three numbers.
    """
    rows = []
    header_seen = False
    with Path(path).open(newline='') as handle:
        for line_no, row in enumerate(csv.reader(handle), start=1):
            if not row or not ''.join(row).strip() or row[0].lstrip().startswith('#'):
                continue
            try:
                rows.append([float(v) for v in row[:3]])
            except ValueError:
                if rows or header_seen:
                    raise ValueError(f'{path}:{line_no}: expected three numbers, got {row}') \
                        from None
                header_seen = True
                continue
            if len(rows[-1]) < 3:
                raise ValueError(f'{path}:{line_no}: expected three numbers, got {row}')
    if not rows:
        raise ValueError(f'{path}: no rows of (pixel length, distance, real length)')
    return np.asarray(rows)
