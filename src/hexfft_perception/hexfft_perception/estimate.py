"""``python -m hexfft_perception.estimate``: hole period of image files.

::

    python -m hexfft_perception.estimate IMG [IMG ...] --calibration calibration.yaml \\
        [--json] [--plot DIR]

Prints one line per image (one JSON object per line with ``--json``: ``period_m``,
``period_px``, ``spacing_m``, ``confidence`` and more). ``--plot DIR`` writes
``<image>_spectrum.png`` (single-sided amplitude spectrum, like the paper's Fig. 4) and
``<image>_crop.png`` (the cropped bird's-eye view with the holes, like Fig. 6).

A calibration made with ``calibrate --camera-info`` carries the camera's intrinsics: the lens
is then undistorted in the same remap as the bird's-eye warp.

Exit status: 0 when every image gave an estimate, 1 when no holes (or no period) were found in
at least one image, 2 for unusable arguments, files or calibration.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2

from .birdseye import CalibrationError, load_calibration
from .debug_view import annotate_crop, save_spectrum_plot
from .pipeline import PIPELINE_METHODS, HolePipeline, PinholeScale, PipelineConfig
from .segmentation import ORANGE_HSV_LOWER, ORANGE_HSV_UPPER, SegmentationConfig


def build_parser():
    parser = argparse.ArgumentParser(prog='python -m hexfft_perception.estimate',
                                     description='Estimate the hole period in image files.')
    parser.add_argument('images', nargs='+', metavar='IMG')
    parser.add_argument('--calibration', required=True, metavar='FILE.yaml')
    parser.add_argument('--json', action='store_true', help='one JSON object per line')
    parser.add_argument('--plot', metavar='DIR', help='write spectrum and crop PNGs here')
    parser.add_argument('--method', choices=PIPELINE_METHODS, default='centres')
    parser.add_argument('--hsv-lower', type=int, nargs=3, default=ORANGE_HSV_LOWER,
                        metavar=('H', 'S', 'V'))
    parser.add_argument('--hsv-upper', type=int, nargs=3, default=ORANGE_HSV_UPPER,
                        metavar=('H', 'S', 'V'))
    parser.add_argument('--pinhole', type=float, nargs=2, metavar=('FOCAL_PX', 'DISTANCE_M'),
                        help='convert by Eqs. 9-10 instead of the calibration scale')
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        calibration = load_calibration(args.calibration)
        config = PipelineConfig(
            segmentation=SegmentationConfig(hsv_lower=tuple(args.hsv_lower),
                                            hsv_upper=tuple(args.hsv_upper)),
            method=args.method,
            pinhole=None if args.pinhole is None else PinholeScale(*args.pinhole))
    except (CalibrationError, ValueError) as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    pipeline = HolePipeline(calibration, config)
    plot_dir = Path(args.plot) if args.plot else None
    if plot_dir is not None:
        plot_dir.mkdir(parents=True, exist_ok=True)
    status = 0
    for path in args.images:
        image = cv2.imread(path, cv2.IMREAD_COLOR)
        if image is None:
            print(f'error: cannot read image {path}', file=sys.stderr)
            return 2
        try:
            result = pipeline.process(image, keep_images=plot_dir is not None)
        except ValueError as exc:  # includes CalibrationError (image size)
            print(f'error: {path}: {exc}', file=sys.stderr)
            return 2
        if plot_dir is not None:
            stem = Path(path).stem
            cv2.imwrite(str(plot_dir / f'{stem}_crop.png'), annotate_crop(result))
            if result.profile is not None:
                save_spectrum_plot(result, plot_dir / f'{stem}_spectrum.png', title=stem)
        if not result.ok:
            print(f'{path}: no estimate: {result.reason}. Check the HSV bounds '
                  f'(--hsv-lower/--hsv-upper), the lighting and that the holes lie in the '
                  f"bird's-eye region.", file=sys.stderr)
            status = 1
            if args.json:
                print(json.dumps({'image': path, **result.as_dict()}))
            continue
        if args.json:
            print(json.dumps({'image': path, **result.as_dict()}))
        else:
            print(f'{path}: period {result.period_m * 1000:.2f} mm ({result.period_px:.2f} px), '
                  f'spacing {result.spacing_m * 1000:.2f} mm, confidence '
                  f'{result.confidence:.2f}, {result.n_holes} holes')
    return status


if __name__ == '__main__':
    sys.exit(main())
