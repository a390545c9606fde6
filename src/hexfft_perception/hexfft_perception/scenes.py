"""Standard rendered scenes: the accuracy suite of the tests, the benchmark and the docs.

Everything is seeded; the same seed gives the same images on every machine.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from . import render
from .birdseye import DEFAULT_REGION
from .calibration import BoardPlacement, calibrate_birdseye
from .camera import DEFAULT_INTRINSICS, DEFAULT_MOUNT

__all__ = [
    'HARD_EFFECTS',
    'HoleScene',
    'calibrate_in_the_loop',
    'default_board',
    'random_hole_scene',
]

HARD_EFFECTS = render.Effects(lighting_gradient=0.12, lighting_angle=1.2, blur_sigma=0.8,
                              noise_sigma=4.0, jpeg_quality=90)
"""The issue's accuracy conditions: +-12 % lighting, blur, noise sigma 4, JPEG 90."""


def default_board():
    """The rendered chessboard that matches :class:`~.calibration.BoardPlacement` defaults."""
    placement = BoardPlacement()
    return render.Chessboard(cols=placement.cols, rows=placement.rows, square=placement.square,
                             centre_x=placement.centre_x, centre_y=placement.centre_y)


def calibrate_in_the_loop(intrinsics=DEFAULT_INTRINSICS, mount=DEFAULT_MOUNT,
                          region=DEFAULT_REGION, effects=HARD_EFFECTS, seed=0):
    """Render the default chessboard through a camera and calibrate from that image.

    The calibration never sees the true camera: it is made exactly as a user makes it, from a
    photograph of the board (``python -m hexfft_perception.calibrate``).

    Returns
    -------
    hexfft_perception.birdseye.Calibration
    """
    board = default_board()
    image = render.render(intrinsics, mount.pose(), render.Scene(objects=(board,)), effects,
                          rng=seed)
    placement = BoardPlacement()
    return calibrate_birdseye([image], placement, region, image_names=[f'rendered seed {seed}'])


@dataclasses.dataclass(frozen=True)
class HoleScene:
    """A random hole field with one distractor, and its truth."""

    scene: render.Scene
    field: render.HoleField
    distractor: object


def random_hole_scene(rng, period_range=(0.09, 0.13), width=0.04, region=DEFAULT_REGION):
    """A hole field of random period and phase, with one orange distractor in a gap.

    Parameters
    ----------
    rng : numpy.random.Generator
    period_range : tuple of float
        Uniform range of the period (m).
    width : float
        Hole width (m).
    region : BirdseyeRegion
        The distractor is put inside the region, in the gap between two holes.

    Returns
    -------
    HoleScene
    """
    period = float(rng.uniform(*period_range))
    first = float(region.x_min - rng.uniform(0.0, period))
    field = render.HoleField(period=period, width=width, first_centre=first, count=12)
    gaps = field.centres_between(region.x_min, region.x_max - period) + period / 2
    gap = float(rng.choice(gaps)) if gaps.size else (region.x_min + region.x_max) / 2
    kind = rng.integers(3)
    lateral = float(rng.uniform(region.y_min + 0.03, region.y_max - 0.03))
    room = (period - width) / 2 - 0.008  # keep clear of the neighbouring holes
    if kind == 0:
        distractor = render.Disc(gap, lateral, radius=min(0.018, room))
    elif kind == 1:  # a tile turned 45 degrees
        side = min(0.025, room * 1.4)
        distractor = render.GroundBox(gap, lateral, side, side, yaw=np.pi / 4)
    else:  # a tape strip along the walking direction
        distractor = render.GroundBox(gap, lateral, min(0.045, 2 * room), 0.012)
    scene = render.Scene(objects=(field, distractor))
    return HoleScene(scene=scene, field=field, distractor=distractor)


def main(argv=None):
    """``python -m hexfft_perception.scenes``: write rendered example images (PNG).

    ``board OUT.png`` renders the default calibration chessboard; ``holes OUT.png --period P``
    renders a hole field with one distractor under the hard effects.
    """
    import argparse
    import sys

    import cv2

    from .camera import load_camera_config

    parser = argparse.ArgumentParser(prog='python -m hexfft_perception.scenes',
                                     description=main.__doc__.splitlines()[0])
    parser.add_argument('kind', choices=('board', 'holes'))
    parser.add_argument('out', help='PNG file to write')
    parser.add_argument('--period', type=float, default=0.11, help='hole period (m)')
    parser.add_argument('--width', type=float, default=0.04, help='hole width (m)')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--camera-config', default=None,
                        help='camera YAML (default config/camera.yaml)')
    args = parser.parse_args(argv)
    intrinsics, mount = load_camera_config(args.camera_config)
    rng = np.random.default_rng(args.seed)
    if args.kind == 'board':
        scene = render.Scene(objects=(default_board(),))
    else:
        hole_scene = random_hole_scene(rng, (args.period, args.period), args.width)
        scene = hole_scene.scene
    image = render.render(intrinsics, mount.pose(), scene, HARD_EFFECTS, rng=rng)
    if not cv2.imwrite(args.out, image):
        print(f'error: cannot write {args.out}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
