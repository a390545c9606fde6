"""Offline calibration: intrinsics and lens, chessboard -> bird's-eye homography (paper Eqs. 6-7),
focal length (Eq. 9).

Intrinsics (:func:`calibrate_intrinsics`): views of a hand-held board, ``cv2.calibrateCamera``
(plumb_bob lens, the ROS camera_info model). The bird's-eye step can then fit its homography on
undistorted corners (``calibrate_birdseye(..., camera=...)``).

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

from .birdseye import (
    DEFAULT_REGION,
    BirdseyeRegion,
    Calibration,
    CalibrationError,
    distort_points,
)

__all__ = [
    'BoardPlacement',
    'FocalFit',
    'IntrinsicsFit',
    'MIN_INTRINSIC_VIEWS',
    'calibrate_birdseye',
    'calibrate_intrinsics',
    'detect_corners',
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


def detect_corners(image, cols, rows):
    """``cv2.findChessboardCorners`` + ``cv2.cornerSubPix``, in OpenCV's own corner order.

    Parameters
    ----------
    image : numpy.ndarray, shape (H, W) or (H, W, 3), uint8
    cols, rows : int
        OpenCV's ``patternSize`` (inner corners).

    Returns
    -------
    numpy.ndarray, shape (rows * cols, 2), float64
        Sub-pixel corners (u, v), camera pixels.

    Raises
    ------
    CalibrationError
        When the board is not found.
    """
    gray = _gray(image)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(gray, (cols, rows), flags=flags)
    if not found:
        raise CalibrationError(
            f'no {cols}x{rows} chessboard (inner corners) found in the image. Check that the '
            f'whole board with its white margin is in view, evenly lit and in focus, and that '
            f'--pattern counts inner corners (squares minus one).')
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
    return refined.reshape(-1, 2).astype(np.float64)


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
    grid = detect_corners(image, cols, rows).reshape(rows, cols, 2)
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
                       image_names=None, require_in_view=True, camera=None):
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
    camera : hexfft_perception.camera_info.CameraInfoFile, optional
        The camera's intrinsics and lens (``calibrate --intrinsics``, or ROS
        ``camera_calibration``): the corners are undistorted before the fit, the homography
        maps undistorted pixels, and the calibration carries K and the distortion. The images
        must have the camera_info's size.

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
    lens = {}
    if camera is not None:
        from .camera_info import CameraInfoFile

        if not isinstance(camera, CameraInfoFile):
            raise ValueError(f'camera must be a CameraInfoFile, got {type(camera).__name__}')
        camera.check_monocular()
        if camera.size != size:
            raise CalibrationError(
                f'the images are {size[0]}x{size[1]} but the camera_info describes '
                f'{camera.width}x{camera.height}: calibrate the intrinsics at this size')
        lens = dict(camera_matrix=camera.camera_matrix, distortion=camera.distortion,
                    distortion_model=camera.distortion_model)
    metric = board.corner_positions()
    target = region.metric_to_pixel(metric)
    source = np.concatenate(detected)
    if lens:
        source = cv2.undistortPoints(
            source.reshape(-1, 1, 2), lens['camera_matrix'], lens['distortion'],
            P=lens['camera_matrix'],
            criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)).reshape(-1, 2)
    destination = np.tile(target, (len(detected), 1))
    homography, _ = cv2.findHomography(source, destination, 0)
    if homography is None:
        raise CalibrationError('the homography could not be computed from the corners')
    # Re-projection error of the board corners into the camera image (camera pixels, through
    # the lens when it is known).
    inverse = np.linalg.inv(homography)
    predicted = cv2.perspectiveTransform(target.reshape(-1, 1, 2), inverse).reshape(-1, 2)
    if lens:
        predicted = distort_points(predicted, lens['camera_matrix'], lens['distortion'])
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
    to_camera = Calibration(homography=homography, image_size=size, region=region,
                            **lens).birdseye_to_camera
    in_view = _region_in_view(to_camera, region, size)
    if require_in_view and not in_view:
        seen = visible_x_range(to_camera, region, size)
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
        'method': ('findChessboardCorners + cornerSubPix + findHomography (least squares, LM)'
                   + (' on corners undistorted with the camera_info' if lens else '')),
    }
    if camera is not None:
        provenance['camera_info'] = {'camera_name': camera.camera_name,
                                     'distortion_model': camera.distortion_model}
    return Calibration(homography=homography, image_size=size, region=region,
                       reprojection_rms_px=rms, reprojection_max_px=worst,
                       provenance=provenance, **lens)


def _as_mapping(to_camera):
    """A 3x3 homography (bird's-eye -> camera pixels) or a mapping (N, 2) -> (N, 2)."""
    if callable(to_camera):
        return to_camera
    inverse = np.asarray(to_camera, dtype=np.float64)
    return lambda uv: cv2.perspectiveTransform(
        np.asarray(uv, dtype=np.float64).reshape(-1, 1, 2), inverse).reshape(-1, 2)


def _inside(cam, size):
    with np.errstate(invalid='ignore'):
        return np.all(np.isfinite(cam), axis=1) & np.all(
            (cam >= -0.5) & (cam <= np.array(size) - 0.5), axis=1)


def _region_in_view(to_camera, region, size):
    w, h = region.size
    # The border, densely: through a lens the region's straight edges are curves in the image.
    us = np.linspace(-0.5, w - 0.5, 64)
    vs = np.linspace(-0.5, h - 0.5, 64)
    border = np.concatenate([np.column_stack([us, np.full_like(us, -0.5)]),
                             np.column_stack([us, np.full_like(us, h - 0.5)]),
                             np.column_stack([np.full_like(vs, -0.5), vs]),
                             np.column_stack([np.full_like(vs, w - 0.5), vs])])
    return bool(np.all(_inside(_as_mapping(to_camera)(border), size)))


def visible_x_range(to_camera, region, size, step_m=0.0005):
    """Forward range of ``region`` whose full width lies inside the camera image.

    Parameters
    ----------
    to_camera : numpy.ndarray, shape (3, 3), or callable
        Bird's-eye pixels -> camera pixels: a homography, or a function of (N, 2) points
        (:meth:`~hexfft_perception.birdseye.Calibration.birdseye_to_camera`, which goes through
        the lens).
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
    # The ends of each row, and its middle: a barrel lens bows a row towards the image centre,
    # so its ends are the parts that leave the image first.
    ends = np.concatenate([np.column_stack([xs, np.full_like(xs, y)]) for y in (
        region.y_min, region.y_max, (region.y_min + region.y_max) / 2)])
    inside = _inside(_as_mapping(to_camera)(region.metric_to_pixel(ends)), size)
    ok = inside[:xs.size] & inside[xs.size:2 * xs.size] & inside[2 * xs.size:]
    if not ok.any():
        return None
    return float(xs[ok].min()), float(xs[ok].max())


MIN_INTRINSIC_VIEWS = 5
"""Board views with found corners that :func:`calibrate_intrinsics` needs at least."""


@dataclasses.dataclass(frozen=True, eq=False)
class IntrinsicsFit:
    """Result of :func:`calibrate_intrinsics`.

    Attributes
    ----------
    camera_info : hexfft_perception.camera_info.CameraInfoFile
        K, the plumb_bob distortion and P (``cv2.getOptimalNewCameraMatrix`` with alpha 0, as
        ROS ``camera_calibration`` writes it).
    rms_px : float
        RMS re-projection error over all corners of the used views (px), as
        ``cv2.calibrateCamera`` reports it.
    per_view_rms_px : tuple of float
        RMS error of each used view (px).
    used : tuple of str
        Views whose corners were found.
    skipped : tuple of (str, str)
        Views without corners, with the reason.
    """

    camera_info: object
    rms_px: float
    per_view_rms_px: tuple
    used: tuple
    skipped: tuple


def calibrate_intrinsics(images, cols, rows, square, image_names=None,
                         min_views=MIN_INTRINSIC_VIEWS, k_coefficients=2, camera_name='camera'):
    """Camera matrix and lens distortion from views of a chessboard (``cv2.calibrateCamera``).

    Parameters
    ----------
    images : sequence of numpy.ndarray
        Views of one flat board held at different angles and places, covering the image
        (corners and edges too: that is where the lens shows), all of one size.
    cols, rows : int
        Inner corners (OpenCV's ``patternSize``).
    square : float
        Square side (m); it sets the unit of the board poses, not K.
    image_names : sequence of str, optional
        Names used in the skipped list.
    min_views : int
        Views with found corners needed.
    k_coefficients : int
        Radial coefficients estimated: 2 (k1, k2; k3 fixed at 0, ROS ``camera_calibration``'s
        default) or 3.
    camera_name : str

    Returns
    -------
    IntrinsicsFit

    Raises
    ------
    CalibrationError
        Fewer than ``min_views`` usable views, or images of different sizes.
    """
    from .camera_info import CameraInfoFile

    if k_coefficients not in (2, 3):
        raise ValueError(f'k_coefficients must be 2 or 3, got {k_coefficients!r}')
    if int(min_views) != min_views or min_views < 3:
        raise ValueError(f'min_views must be an integer >= 3, got {min_views!r}')
    BoardPlacement(cols, rows, square)  # validates the pattern
    images = list(images)
    names = list(image_names) if image_names is not None else [
        f'image {i}' for i in range(len(images))]
    if len(names) != len(images):
        raise ValueError(f'{len(names)} names for {len(images)} images')
    objp = np.zeros((rows * cols, 3), np.float32)
    objp[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square
    size = None
    object_points, image_points, used, skipped = [], [], [], []
    for name, image in zip(names, images, strict=True):
        if not isinstance(image, np.ndarray) or image.ndim < 2:
            skipped.append((name, 'not an image'))
            continue
        this = (image.shape[1], image.shape[0])
        if size is not None and this != size:
            raise CalibrationError(f'{name} is {this[0]}x{this[1]} but the first view is '
                                   f'{size[0]}x{size[1]}; use views of one camera mode')
        size = this
        try:
            corners = detect_corners(image, cols, rows)
        except CalibrationError as exc:
            skipped.append((name, str(exc).split('. ')[0]))
            continue
        object_points.append(objp)
        image_points.append(corners.astype(np.float32).reshape(-1, 1, 2))
        used.append(name)
    if len(used) < min_views:
        raise CalibrationError(
            f'corners found in {len(used)} of {len(images)} views, need at least {min_views}: '
            f'hold the whole {cols}x{rows} board (inner corners) in view, at different angles '
            f'and in every part of the image')
    flags = cv2.CALIB_FIX_K3 if k_coefficients == 2 else 0
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    rms, k, d, _rvecs, _tvecs, _std_in, _std_ex, per_view = cv2.calibrateCameraExtended(
        object_points, image_points, size, None, None, flags=flags, criteria=criteria)
    d = np.asarray(d, dtype=np.float64).ravel()[:5]
    new_k, _roi = cv2.getOptimalNewCameraMatrix(k, d, size, 0.0, size)
    info = CameraInfoFile(size[0], size[1], k, d, 'plumb_bob', np.eye(3),
                          np.hstack([new_k, np.zeros((3, 1))]), camera_name)
    return IntrinsicsFit(camera_info=info, rms_px=float(rms),
                         per_view_rms_px=tuple(float(v) for v in np.ravel(per_view)),
                         used=tuple(used), skipped=tuple(skipped))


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
