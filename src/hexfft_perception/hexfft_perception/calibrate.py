"""``python -m hexfft_perception.calibrate``: bird's-eye calibration from chessboard photographs.

Lay a chessboard flat on the ground in front of the robot in its photograph posture, its
``COLS`` inner corners running across the walking direction and its squares aligned with the
robot, its centre ``--board-x`` metres ahead of ``base_footprint`` (0.33 m by default) and
``--board-y`` to the left (0). Take one or more photographs (same placement) and run::

    python -m hexfft_perception.calibrate --image board.png --pattern 4x8 --square 0.03 \\
        --out calibration.yaml

With a real lens, first calibrate the intrinsics from a dozen views of a hand-held board
(whole board in view, tilted various ways, in every part of the image, corners included)::

    python -m hexfft_perception.calibrate --intrinsics view*.png --pattern 9x6 --square 0.02 \
        --out camera_info.yaml

which writes the ROS camera_info YAML (the file ``camera_calibration`` writes and
``camera_info_manager`` reads; one from ``ros2 run camera_calibration cameracalibrator`` works
the same), naming the views whose board was not found. Then fit the ground homography on
undistorted corners::

    python -m hexfft_perception.calibrate --image board.png --camera-info camera_info.yaml \
        --pattern 4x8 --square 0.03 --out calibration.yaml

The calibration file then carries K and the distortion, and ``estimate`` and
``perception_node`` undistort and warp every frame in one remap.

Exit status 0 on success, 2 when the board is not found (in fewer than ``--min-views`` views
for ``--intrinsics``), the re-projection error is above the bound, or an argument is wrong;
nothing is written then.

``--focal-table FILE.csv`` fits a pinhole focal length from rows of (pixel length, distance,
real length), as in the paper's Table 1 (Eqs. 9-10); alone it prints the fit, with images it
also stores the fit in the calibration file.
"""

from __future__ import annotations

import argparse
import json
import sys

import cv2

from .birdseye import DEFAULT_REGION, BirdseyeRegion, CalibrationError
from .calibration import (
    MIN_INTRINSIC_VIEWS,
    BoardPlacement,
    calibrate_birdseye,
    calibrate_intrinsics,
    fit_focal_length,
    read_focal_table,
)
from .camera_info import CameraInfoError, read_camera_info, write_camera_info


def _pattern(text):
    try:
        cols, rows = (int(v) for v in text.lower().split('x'))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f'pattern must be COLSxROWS inner corners, e.g. 4x8, got {text!r}') from None
    if cols < 2 or rows < 2:
        raise argparse.ArgumentTypeError('a pattern needs at least 2x2 inner corners')
    return cols, rows


def build_parser():
    defaults = BoardPlacement()
    parser = argparse.ArgumentParser(
        prog='python -m hexfft_perception.calibrate',
        description="Calibrate the camera -> metric bird's-eye homography from chessboard "
                    'images, and/or fit a focal length from a table (Eqs. 9-10).')
    parser.add_argument('--image', action='append', default=[], metavar='IMG',
                        help='chessboard photograph (repeat for several shots of one placement)')
    parser.add_argument('--intrinsics', nargs='+', metavar='IMG',
                        help='views of a hand-held board: calibrate K and the lens distortion '
                             'and write camera_info YAML to --out')
    parser.add_argument('--camera-info', metavar='FILE.yaml',
                        help='camera_info YAML (from --intrinsics or camera_calibration): fit '
                             'the ground homography on undistorted corners')
    parser.add_argument('--min-views', type=int, default=MIN_INTRINSIC_VIEWS, metavar='N',
                        help='views with a found board needed by --intrinsics (default '
                             '%(default)s)')
    parser.add_argument('--k-coefficients', type=int, choices=(2, 3), default=2,
                        help='radial coefficients --intrinsics fits (2: k3 = 0, default)')
    parser.add_argument('--camera-name', default='camera',
                        help='camera_name written by --intrinsics (default %(default)s)')
    parser.add_argument('--pattern', type=_pattern, metavar='COLSxROWS',
                        help='inner corners across x along the walking direction, e.g. 4x8')
    parser.add_argument('--square', type=float, metavar='METRES', help='square side (m)')
    parser.add_argument('--out', metavar='FILE.yaml', help='calibration file to write')
    parser.add_argument('--board-x', type=float, default=defaults.centre_x, metavar='M',
                        help='board centre ahead of base_footprint (m, default %(default)s)')
    parser.add_argument('--board-y', type=float, default=defaults.centre_y, metavar='M',
                        help='board centre to the left of base_footprint (m, default '
                             '%(default)s)')
    parser.add_argument('--x-range', type=float, nargs=2, metavar=('MIN', 'MAX'),
                        default=(DEFAULT_REGION.x_min, DEFAULT_REGION.x_max),
                        help="bird's-eye forward range (m, default %(default)s)")
    parser.add_argument('--y-range', type=float, nargs=2, metavar=('MIN', 'MAX'),
                        default=(DEFAULT_REGION.y_min, DEFAULT_REGION.y_max),
                        help="bird's-eye lateral range (m, default %(default)s)")
    parser.add_argument('--scale', type=float, default=DEFAULT_REGION.scale, metavar='PX_PER_M',
                        help="bird's-eye pixels per metre (default %(default)s)")
    parser.add_argument('--max-reprojection-error', type=float, default=1.0, metavar='PX',
                        help='largest accepted RMS re-projection error (camera px, default '
                             '%(default)s)')
    parser.add_argument('--focal-table', metavar='FILE.csv',
                        help='fit f from rows of pixel_length, distance, real_length')
    return parser


def _intrinsics(args):
    missing = [name for name, value in (('--pattern', args.pattern), ('--square', args.square),
                                        ('--out', args.out)) if value is None]
    if missing:
        print(f'error: --intrinsics needs {", ".join(missing)}', file=sys.stderr)
        return 2
    if args.image or args.camera_info:
        print('error: --intrinsics writes a camera_info; run the ground calibration (--image '
              '--camera-info) as a second command', file=sys.stderr)
        return 2
    images, names = [], []
    for path in args.intrinsics:
        image = cv2.imread(path, cv2.IMREAD_COLOR)
        if image is None:
            print(f'warning: {path}: cannot read the image; skipped', file=sys.stderr)
            continue
        images.append(image)
        names.append(path)
    try:
        fit = calibrate_intrinsics(images, args.pattern[0], args.pattern[1], args.square,
                                   image_names=names, min_views=args.min_views,
                                   k_coefficients=args.k_coefficients,
                                   camera_name=args.camera_name)
    except (CalibrationError, ValueError) as exc:
        print(f'error: intrinsics failed: {exc}; nothing written to {args.out}',
              file=sys.stderr)
        return 2
    for name, reason in fit.skipped:
        print(f'warning: {name}: {reason}; skipped', file=sys.stderr)
    try:
        write_camera_info(args.out, fit.camera_info)
    except OSError as exc:
        print(f'error: cannot write {args.out}: {exc}', file=sys.stderr)
        return 2
    info = fit.camera_info
    k = info.camera_matrix
    print(json.dumps({
        'out': args.out, 'image_size': [info.width, info.height],
        'views_used': len(fit.used), 'views_skipped': [name for name, _ in fit.skipped],
        'rms_px': round(fit.rms_px, 4),
        'worst_view': {'image': fit.used[int(max(range(len(fit.used)),
                                                 key=lambda i: fit.per_view_rms_px[i]))],
                       'rms_px': round(max(fit.per_view_rms_px), 4)},
        'fx': round(float(k[0, 0]), 3), 'fy': round(float(k[1, 1]), 3),
        'cx': round(float(k[0, 2]), 3), 'cy': round(float(k[1, 2]), 3),
        'distortion_model': info.distortion_model,
        'distortion_coefficients': [round(float(c), 6) for c in info.distortion]}))
    return 0


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.intrinsics:
        return _intrinsics(args)
    focal = None
    if args.focal_table:
        try:
            focal = fit_focal_length(read_focal_table(args.focal_table))
        except (OSError, ValueError) as exc:
            print(f'error: focal table: {exc}', file=sys.stderr)
            return 2
        print(f'focal length: {focal.focal_px:.1f} px (least squares), mean of rows '
              f'{focal.mean_px:.1f} px, std {focal.std_px:.1f} px, rms residual '
              f'{focal.rms_residual_px:.2f} px over {len(focal.per_row_px)} rows')
        if not args.image:
            return 0
    if not args.image:
        parser.print_usage(sys.stderr)
        print('error: give --intrinsics or --image (and --pattern, --square, --out), or '
              '--focal-table', file=sys.stderr)
        return 2
    missing = [name for name, value in (('--pattern', args.pattern), ('--square', args.square),
                                        ('--out', args.out)) if value is None]
    if missing:
        print(f'error: calibration needs {", ".join(missing)}', file=sys.stderr)
        return 2
    try:
        board = BoardPlacement(args.pattern[0], args.pattern[1], args.square, args.board_x,
                               args.board_y)
        region = BirdseyeRegion(args.x_range[0], args.x_range[1], args.y_range[0],
                                args.y_range[1], args.scale)
    except ValueError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    camera = None
    if args.camera_info:
        try:
            camera = read_camera_info(args.camera_info)
        except CameraInfoError as exc:
            print(f'error: {exc}', file=sys.stderr)
            return 2
    images = []
    for path in args.image:
        image = cv2.imread(path, cv2.IMREAD_COLOR)
        if image is None:
            print(f'error: cannot read image {path}', file=sys.stderr)
            return 2
        images.append(image)
    try:
        calibration = calibrate_birdseye(images, board, region, args.max_reprojection_error,
                                         image_names=args.image, camera=camera)
    except (CalibrationError, ValueError) as exc:
        print(f'error: calibration failed: {exc}', file=sys.stderr)
        print(f'nothing written to {args.out}', file=sys.stderr)
        return 2
    if focal is not None:
        calibration.provenance['focal_fit'] = {
            'file': args.focal_table, 'focal_px': focal.focal_px, 'mean_px': focal.mean_px,
            'std_px': focal.std_px}
    try:
        calibration.save(args.out)
    except OSError as exc:
        print(f'error: cannot write {args.out}: {exc}', file=sys.stderr)
        return 2
    w, h = calibration.birdseye_size
    summary = {'out': args.out, 'image_size': list(calibration.image_size),
               'birdseye_size': [w, h], 'scale_px_per_m': calibration.scale,
               'reprojection_rms_px': round(calibration.reprojection_rms_px, 4),
               'reprojection_max_px': round(calibration.reprojection_max_px, 4),
               'region_fully_in_view': calibration.provenance['region_fully_in_view'],
               'undistorted': calibration.has_intrinsics}
    print(json.dumps(summary))
    if not calibration.provenance['region_fully_in_view']:
        print("warning: part of the bird's-eye region lies outside the camera view; it will be "
              'black. Narrow --x-range/--y-range if holes there matter.', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
