"""Renderer: geometry against the pinhole projection, sub-pixel edges, effects, validation."""

import math

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_perception import camera, render

INTR = camera.DEFAULT_INTRINSICS
POSE = camera.DEFAULT_MOUNT.pose()


def test_camera_pose_axes_follow_rep103():
    pose = camera.camera_pose((0.0, 0.0, 1.0), pitch=math.pi / 2 - 1e-9)
    # Looking straight down: optical z is -z of the world, optical x is world -y (right).
    npt.assert_allclose(pose[:3, 2], [0, 0, -1], atol=1e-8)
    npt.assert_allclose(pose[:3, 0], [0, -1, 0], atol=1e-8)
    level = camera.camera_pose((0.0, 0.0, 1.0), pitch=0.0, yaw=math.pi / 2)
    npt.assert_allclose(level[:3, 2], [0, 1, 0], atol=1e-12)  # yaw left looks along +y


def test_ground_homography_agrees_with_projection():
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(0.2, 0.6, 50), rng.uniform(-0.1, 0.1, 50)])
    uv, in_front = camera.project_ground_points(INTR, POSE, pts)
    assert in_front.all()
    g = camera.pixel_to_ground_homography(INTR, POSE)
    back = (g @ np.column_stack([uv, np.ones(50)]).T).T
    npt.assert_allclose(back[:, :2] / back[:, 2:], pts, atol=1e-12)


def test_hole_edges_are_sub_pixel_faithful():
    field = render.HoleField(period=0.11, width=0.04, first_centre=0.30, count=1)
    image = render.render(INTR, POSE, render.Scene(objects=(field,)))
    column = image[:, 320, 0].astype(float)  # blue: 150 on the floor, 20 in the hole
    level = (150.0 + 20.0) / 2
    edges = []
    for v in range(1, image.shape[0]):
        a, b = column[v - 1], column[v]
        if (a - level) * (b - level) < 0:
            edges.append(v - 1 + (a - level) / (a - b))
    truth, _ = camera.project_ground_points(INTR, POSE, [[0.32, 0.0], [0.28, 0.0]])
    npt.assert_allclose(sorted(edges), sorted(truth[:, 1]), atol=0.05)


def test_chessboard_corners_match_projection():
    import cv2
    board = render.Chessboard()
    image = render.render(INTR, POSE, render.Scene(objects=(board,)))
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    found, corners = cv2.findChessboardCorners(gray, (board.cols, board.rows))
    assert found
    corners = cv2.cornerSubPix(gray, corners, (4, 4), (-1, -1),
                               (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4))
    truth, _ = camera.project_ground_points(INTR, POSE, board.inner_corners())
    # Nearest truth for every detected corner, whatever the order.
    dist = np.linalg.norm(corners.reshape(-1, 1, 2) - truth[None], axis=2).min(axis=1)
    assert np.max(dist) < 0.15


def test_effects_are_seeded_and_change_the_image():
    scene = render.Scene(objects=(render.HoleField(0.1, 0.04, 0.2),))
    clean = render.render(INTR, POSE, scene)
    fx = render.Effects(noise_sigma=4, blur_sigma=0.8, jpeg_quality=90, lighting_gradient=0.12)
    a = render.render(INTR, POSE, scene, fx, rng=3)
    b = render.render(INTR, POSE, scene, fx, rng=np.random.default_rng(3))
    c = render.render(INTR, POSE, scene, fx, rng=4)
    npt.assert_array_equal(a, b)
    assert np.any(a != c)
    assert a.shape == (480, 640, 3) and a.dtype == np.uint8
    noise = a.astype(float) - clean
    assert 3.0 < np.std(noise[200:280, 280:360]) < 30.0


def test_lighting_gradient_is_twelve_percent():
    scene = render.Scene(ground_bgr=(100.0, 100.0, 100.0))
    image = render.render(INTR, POSE, scene, render.Effects(lighting_gradient=0.12))
    npt.assert_allclose(image[240, 0, 0], 88, atol=1)
    npt.assert_allclose(image[240, -1, 0], 112, atol=1)


def test_hexa_resolution_and_horizon():
    intr = camera.CameraIntrinsics.centred(1280, 720)
    level = camera.camera_pose((0.0, 0.0, 0.14), pitch=0.1)
    scene = render.Scene(far_bgr=(255.0, 0.0, 0.0))
    image = render.render(intr, level, scene)
    assert image.shape == (720, 1280, 3)
    assert tuple(image[0, 640]) == (255, 0, 0)  # above the horizon
    assert tuple(image[-1, 640]) == (150, 155, 160)


def test_hole_field_truth_helpers():
    field = render.HoleField(period=0.1, width=0.04, first_centre=0.05, count=5)
    npt.assert_allclose(field.centres_between(0.1, 0.4), [0.15, 0.25, 0.35])
    npt.assert_allclose(field.spacing, 0.06)


@pytest.mark.parametrize('make', [
    lambda: render.HoleField(period=0.1, width=0.1),
    lambda: render.HoleField(period=float('nan'), width=0.04),
    lambda: render.HoleField(period=0.1, width=0.04, count=0),
    lambda: render.HoleField(period=0.1, width=0.04, colour_bgr=(0, 0, 300)),
    lambda: render.Chessboard(cols=1),
    lambda: render.Effects(noise_sigma=-1),
    lambda: render.Effects(jpeg_quality=0),
    lambda: render.Effects(lighting_gradient=1.5),
    lambda: render.Disc(0.0, 0.0, radius=0.0),
    lambda: camera.CameraIntrinsics(0, 480, 685, 685, 0, 0),
    lambda: camera.CameraMount(0.0, 0.0, -0.1, 0.5),
    lambda: camera.CameraMount(0.0, 0.0, 0.1, 0.0),
    lambda: camera.camera_pose((0, 0, float('nan')), 0.3),
    lambda: render.render(INTR, np.eye(3), render.Scene()),
    lambda: render.render(INTR, POSE, 'scene'),
])
def test_invalid_arguments_raise_value_error(make):
    with pytest.raises(ValueError):
        make()


def test_camera_config_file_matches_builtin_defaults():
    intrinsics, mount = camera.load_camera_config(camera.default_camera_config_path())
    assert intrinsics == camera.DEFAULT_CAMERA
    assert mount == camera.DEFAULT_MOUNT


FAST_TOLERANCE = 0.02
"""Largest difference (grey levels of 0..255) allowed between the fast path's optical image and
the reference path's: it keeps its footprints in float32 about the camera (measured: 0.006)."""


def _fast_and_reference(intrinsics, pose, scene, effects=None):
    fast = render.render_optical(intrinsics, pose, scene, effects)
    reference = render.render_optical(intrinsics, pose, scene, effects, reference=True)
    return fast, reference


@pytest.mark.parametrize('lens', [(0.0, 0.0), (-0.2, 0.05)], ids=['pinhole', 'barrel'])
@pytest.mark.parametrize('where', ['photograph mount', 'turned and rolled', 'horizon in view',
                                   '5 m down the field'])
def test_fast_path_gives_the_reference_image(lens, where):
    intr = INTR.with_distortion(*lens)
    pose = {'photograph mount': POSE,
            'turned and rolled': camera.camera_pose((0.02, 0.01, 0.15), pitch=0.5, yaw=0.2,
                                                    roll=0.05),
            'horizon in view': camera.camera_pose((0.0, 0.0, 0.15), pitch=0.09, roll=0.02),
            '5 m down the field': camera.camera_pose((5.0, 0.03, 0.14), pitch=0.6)}[where]
    scene = render.Scene(objects=(
        render.HoleField(period=0.095, width=0.04, first_centre=0.3, count=60,
                         lateral_extent=0.3),
        render.HoleField(period=0.12, width=0.04, first_centre=6.0, count=None),
        render.Chessboard(centre_x=0.4, centre_y=0.05, square=0.02),
        render.Disc(0.3, -0.06, 0.02, colour_bgr=(200, 30, 30)),
        render.GroundBox(5.3, 0.0, 0.1, 0.03, yaw=0.4, colour_bgr=(30, 200, 30)),
    ))
    effects = render.Effects(blur_sigma=0.7, noise_sigma=3.0, jpeg_quality=85)
    fast, reference = _fast_and_reference(intr, pose, scene, effects)
    assert fast.dtype == reference.dtype == np.float32
    # The scene is there (the comparison is not of two empty images).
    assert np.ptp(reference[..., 0]) > 100
    npt.assert_allclose(fast, reference, rtol=0, atol=FAST_TOLERANCE)
    # Exposed with the same noise (before JPEG, which spreads a difference over its block), a
    # value differs, by one level, only where the two land on either side of a rounding edge.
    sensor = render.Effects(noise_sigma=3.0)
    a = render.expose(fast, sensor, rng=5).astype(int)
    b = render.expose(reference, sensor, rng=5).astype(int)
    assert np.abs(a - b).max() <= 1 and np.mean(a != b) < 1e-3


def test_fast_path_paints_a_hand_held_board_and_an_object_without_its_own_fast_paint():
    class Stripe:
        """A scene object with only paint(): the fast path gives it world coordinates."""

        def paint(self, canvas, x0, x1, y0, y1):
            render.HoleField(0.05, 0.02, 0.0, count=3).paint(canvas, x0, x1, y0, y1)

    T_board_camera = camera.camera_pose((-0.05, 0.02, 0.35), pitch=1.2, yaw=0.1, roll=-0.15)
    scene = render.Scene(objects=(render.Chessboard(centre_x=0.0, centre_y=0.0), Stripe()))
    fast, reference = _fast_and_reference(INTR.with_distortion(-0.2, 0.05), T_board_camera,
                                          scene)
    assert np.ptp(reference[..., 0]) > 100
    npt.assert_allclose(fast, reference, rtol=0, atol=FAST_TOLERANCE)
