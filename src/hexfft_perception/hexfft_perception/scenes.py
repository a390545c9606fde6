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
    'INTRINSICS_BOARD',
    'VIEW_EFFECTS',
    'calibrate_in_the_loop',
    'default_board',
    'handheld_board_views',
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
                          region=DEFAULT_REGION, effects=HARD_EFFECTS, seed=0, camera=None):
    """Render the default chessboard through a camera and calibrate from that image.

    The calibration never sees the true camera: it is made exactly as a user makes it, from a
    photograph of the board (``python -m hexfft_perception.calibrate``).

    Parameters
    ----------
    camera : hexfft_perception.camera_info.CameraInfoFile, optional
        Calibrated intrinsics (``calibrate --intrinsics``) to fit on undistorted corners.

    Returns
    -------
    hexfft_perception.birdseye.Calibration
    """
    board = default_board()
    image = render.render(intrinsics, mount.pose(), render.Scene(objects=(board,)), effects,
                          rng=seed)
    placement = BoardPlacement()
    return calibrate_birdseye([image], placement, region, image_names=[f'rendered seed {seed}'],
                              camera=camera)


INTRINSICS_BOARD = render.Chessboard(cols=9, rows=6, square=0.02, centre_x=0.0, centre_y=0.0,
                                     margin=0.015)
"""The hand-held board of :func:`handheld_board_views`: 9x6 inner corners, 20 mm squares."""

VIEW_EFFECTS = render.Effects(lighting_gradient=0.08, lighting_angle=0.5, blur_sigma=0.7,
                              noise_sigma=3.0, jpeg_quality=92)
"""Image effects of the hand-held views."""


def handheld_board_views(intrinsics, count=14, seed=0, board=INTRINSICS_BOARD,
                         effects=VIEW_EFFECTS, distance_m=(0.32, 0.5), tilt_deg=35.0):
    """Views of a hand-held chessboard, as a user takes them for ``calibrate --intrinsics``.

    The board is placed in front of the camera at random distances and tilts, its centre on
    a grid over the image (corners and edges included, where the lens shows most), wholly in
    view. Each view is rendered in the board's own frame (its plane is the renderer's ground).

    Parameters
    ----------
    intrinsics : CameraIntrinsics
        The camera, lens included.
    count : int
        Views.
    seed : int
    board : render.Chessboard
        Centred at its frame's origin.
    effects : render.Effects
    distance_m : tuple of float
        Range of the camera-to-board-centre distance (m).
    tilt_deg : float
        Largest tilt of the board about the camera's x and y axes (deg).

    Returns
    -------
    list of numpy.ndarray
        ``count`` BGR images (H, W, 3) uint8.
    """
    from .camera import project_ground_points

    rng = np.random.default_rng(seed)
    w, h = intrinsics.width, intrinsics.height
    spots = [(fu, fv) for fv in (0.25, 0.5, 0.75) for fu in (0.22, 0.5, 0.78)]
    x0, x1, y0, y1 = board.ground_bounds()
    t = np.linspace(0.0, 1.0, 9)
    outline = np.concatenate([np.column_stack([x0 + t * (x1 - x0), np.full_like(t, y0)]),
                              np.column_stack([x0 + t * (x1 - x0), np.full_like(t, y1)]),
                              np.column_stack([np.full_like(t, x0), y0 + t * (y1 - y0)]),
                              np.column_stack([np.full_like(t, x1), y0 + t * (y1 - y0)])])
    # Board axes in the camera frame, facing it: x up the image, y to its left, z at the lens.
    frontal = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]).T
    scene = render.Scene(objects=(board,), ground_bgr=(95.0, 100.0, 105.0))
    views = []
    for i in range(count):
        fu, fv = spots[i % len(spots)]
        for attempt in range(300):
            u = (fu + rng.uniform(-0.08, 0.08)) * w
            v = (fv + rng.uniform(-0.08, 0.08)) * h
            ray = np.array([(u - intrinsics.cx) / intrinsics.fx,
                            (v - intrinsics.cy) / intrinsics.fy, 1.0])
            # Farther after each miss: near the image corners the board must be smaller.
            reach = 1.0 + attempt / 60.0
            centre = rng.uniform(*distance_m) * reach * ray / np.linalg.norm(ray)
            a, b, c = np.radians(rng.uniform(-tilt_deg, tilt_deg, 2)).tolist() + [
                float(np.radians(rng.uniform(-20.0, 20.0)))]
            rotation = _rot_x(a) @ _rot_y(b) @ _rot_z(c) @ frontal
            T_board_camera = np.eye(4)
            T_board_camera[:3, :3] = rotation.T
            T_board_camera[:3, 3] = -rotation.T @ centre
            if T_board_camera[2, 3] < 0.05:
                continue
            uv, in_front = project_ground_points(intrinsics, T_board_camera, outline)
            if in_front.all() and np.all(np.isfinite(uv)) and np.all(
                    (uv >= 6) & (uv <= np.array([w, h]) - 7)):
                break
        else:
            raise RuntimeError('no board pose in view found; widen the distance range')
        views.append(render.render(intrinsics, T_board_camera, scene, effects, rng=rng))
    return views


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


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
    renders a hole field with one distractor under the hard effects; ``views OUT_DIR`` writes
    ``--count`` views of the hand-held board (:data:`INTRINSICS_BOARD`, pattern 9x6, 0.02 m)
    for ``calibrate --intrinsics``. The camera (lens included) is ``config/camera.yaml``'s.
    """
    import argparse
    import sys

    import cv2

    from .camera import load_camera_config

    parser = argparse.ArgumentParser(prog='python -m hexfft_perception.scenes',
                                     description=main.__doc__.splitlines()[0])
    parser.add_argument('kind', choices=('board', 'holes', 'views'))
    parser.add_argument('out', help='PNG file to write (views: a directory)')
    parser.add_argument('--count', type=int, default=14, help='views to write (views)')
    parser.add_argument('--period', type=float, default=0.11, help='hole period (m)')
    parser.add_argument('--width', type=float, default=0.04, help='hole width (m)')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--camera-config', default=None,
                        help='camera YAML (default config/camera.yaml)')
    args = parser.parse_args(argv)
    intrinsics, mount = load_camera_config(args.camera_config)
    rng = np.random.default_rng(args.seed)
    if args.kind == 'views':
        from pathlib import Path

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        for i, view in enumerate(handheld_board_views(intrinsics, args.count, seed=args.seed)):
            if not cv2.imwrite(str(out / f'view{i:02d}.png'), view):
                print(f'error: cannot write {out / f"view{i:02d}.png"}', file=sys.stderr)
                return 2
        return 0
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
