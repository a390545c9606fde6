"""Fake robot camera: renders the hole world from the body pose through hexfft_perception."""

import math

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_bringup.sim import world as world_module
from hexfft_bringup.sim.fake_camera import (
    FakeCamera,
    mount_from_body,
    pitch_mount,
    scene_from_world,
)
from hexfft_bringup.sim.simulation import build_simulation
from hexfft_bringup.sim.world import HoleSegment, HoleWorld
from hexfft_interfaces.transforms import rotation_from_rpy
from hexfft_perception import render
from hexfft_perception.camera import DEFAULT_INTRINSICS, camera_pose, project_ground_points


def world():
    return HoleWorld([HoleSegment(0.1, 20)], 0.04, 0.6, 0.5)


def body(x=0.0, z=0.08, pitch=0.0):
    T = np.eye(4)
    T[:3, :3] = rotation_from_rpy(0.0, pitch, 0.0)
    T[:3, 3] = (x, 0.0, z)
    return T


def orange_mask(image):
    b, g, r = (image[..., i].astype(int) for i in range(3))
    return (r > 200) & (g > 80) & (g < 160) & (b < 80)


def test_default_hole_colour_is_the_renderers_orange():
    assert world_module.DEFAULT_HOLE_BGR == tuple(int(c) for c in render.ORANGE_BGR)


def test_scene_has_one_field_per_segment_with_the_right_holes():
    w = HoleWorld([HoleSegment(0.1, 3), HoleSegment(0.2, 0), HoleSegment(0.15, 2, 0.05)],
                  0.04, 0.6, 1.0)
    scene = scene_from_world(w)
    fields = [o for o in scene.objects if isinstance(o, render.HoleField)]
    assert [(f.period, f.count, f.width) for f in fields] == [(0.1, 3, 0.04), (0.15, 2, 0.05)]
    centres = np.concatenate([f.centres_between(-10, 10) for f in fields])
    npt.assert_allclose(centres, w.centres_x)


def test_mount_matches_the_perception_camera_convention():
    mount = mount_from_body((0.08, 0.0, 0.07), math.radians(30))
    npt.assert_allclose(mount, camera_pose((0.08, 0.0, 0.07), math.radians(30)), atol=1e-12)
    tipped = pitch_mount(mount, 0.01, 0.002)
    npt.assert_allclose(tipped, camera_pose((0.08, 0.0, 0.072), math.radians(30) + 0.01),
                        atol=1e-12)


def test_hole_edges_appear_where_the_body_pose_projects_them():
    cam = FakeCamera(DEFAULT_INTRINSICS, mount_from_body((0.08, 0, 0.07), math.radians(25)),
                     world())
    for pitch in (0.0, 0.3):
        T = body(x=0.3, pitch=pitch)
        image = cam.render(T)
        column = orange_mask(image)[:, DEFAULT_INTRINSICS.width // 2]
        # Expected rows of every hole edge at the image centre column.
        T_cam = T @ cam.true_mount
        edges = np.column_stack([np.sort(np.r_[world().centres_x - 0.02,
                                               world().centres_x + 0.02]), np.zeros(40)])
        uv, in_front = project_ground_points(DEFAULT_INTRINSICS, T_cam, edges)
        rows = uv[in_front & (uv[:, 1] > 5) & (uv[:, 1] < DEFAULT_INTRINSICS.height - 5), 1]
        assert len(rows) >= 4
        transitions = np.flatnonzero(np.diff(column.astype(int)) != 0) + 0.5
        for v in rows[:4]:
            assert np.min(np.abs(transitions - v)) < 1.5


def test_image_changes_with_body_pitch_and_calibration_error():
    mount = mount_from_body((0.08, 0, 0.07), math.radians(5))
    cam = FakeCamera(DEFAULT_INTRINSICS, mount, world())
    level = cam.render(body())
    pitched = cam.render(body(pitch=0.4))
    # Level, the camera looks almost straight ahead and sees the horizon; nose down it sees
    # ground only.
    def sky(image):
        return np.all(image == np.asarray(render.Scene().far_bgr, dtype=np.uint8), axis=-1)

    assert sky(level).mean() > 0.2
    assert not sky(pitched).any()
    assert orange_mask(pitched).any()
    assert np.abs(level.astype(int) - pitched.astype(int)).mean() > 10
    off = FakeCamera(DEFAULT_INTRINSICS, mount, world(), pitch_error_rad=0.01)
    axis_nominal = (body() @ cam.true_mount)[:3, 2]
    axis_true = (body() @ off.true_mount)[:3, 2]
    assert math.acos(np.clip(axis_nominal @ axis_true, -1, 1)) == pytest.approx(0.01)
    assert not np.array_equal(off.render(body()), level)


def test_noise_is_seeded():
    effects = render.Effects(noise_sigma=5.0, jpeg_quality=80)
    mount = mount_from_body((0.08, 0, 0.07), math.radians(20))
    a = FakeCamera(DEFAULT_INTRINSICS, mount, world(), effects, seed=3).render(body())
    b = FakeCamera(DEFAULT_INTRINSICS, mount, world(), effects, seed=3).render(body())
    c = FakeCamera(DEFAULT_INTRINSICS, mount, world(), effects, seed=4).render(body())
    npt.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_simulation_camera_follows_the_robot():
    sim = build_simulation(noise=False)
    before = sim.image()
    assert before.shape == (DEFAULT_INTRINSICS.height, DEFAULT_INTRINSICS.width, 3)
    T = sim.robot.body_transform
    npt.assert_allclose(sim.camera.pose_in_world(T)[:3, 3],
                        T[:3, :3] @ sim.model.camera_mount_xyz + T[:3, 3], atol=1e-12)
    # Pitch the body nose down about its origin with every foot kept in place (what the
    # photograph posture does): the fitted body pitches and the view follows.
    feet = sim.model.forward_kinematics(sim.robot.joint_positions)
    solution = sim.model.inverse_kinematics(feet @ rotation_from_rpy(0.0, 0.15, 0.0))
    solution.raise_if_invalid()
    sim.robot.set_command(solution.q)
    sim.robot.advance(1.0)
    npt.assert_allclose(sim.robot.body_rpy, (0.0, 0.15, 0.0), atol=1e-6)
    assert sim.robot.contacts.all()
    assert np.abs(sim.image().astype(int) - before.astype(int)).mean() > 5


def test_a_still_camera_reuses_its_optical_image_and_draws_fresh_noise():
    mount = mount_from_body((0.08, 0.0, 0.07), math.radians(30))
    effects = render.Effects(blur_sigma=0.7, noise_sigma=3.0, jpeg_quality=85)
    camera = FakeCamera(DEFAULT_INTRINSICS, mount, world(), effects=effects, seed=5)
    still = body(x=0.1)
    moved = body(x=0.1 + 1e-3)  # 1 mm: about a pixel on the ground
    frames = [camera.render(still), camera.render(still + 1e-8), camera.render(moved)]
    assert camera.optical_reused == 1  # the second frame; the moved one is rendered anew
    # Bit for bit what rendering every frame gives, noise included.
    rng = np.random.default_rng(5)
    for frame, pose in zip(frames, (still, still + 1e-8, moved), strict=True):
        npt.assert_array_equal(frame, render.render(DEFAULT_INTRINSICS, pose @ camera.true_mount,
                                                    camera.scene, effects, rng=rng))
    assert not np.array_equal(frames[0], frames[1])  # the sensor noise is new in every frame


def test_a_mount_shifted_after_calibration_is_in_the_walk_but_not_in_the_calibration(
        tmp_path):
    import yaml

    from hexfft_interfaces.config import config_path

    world = yaml.safe_load(config_path('world.yaml').read_text())
    world['noise'].update(camera_pitch_shift_rad=0.01, camera_height_shift_m=0.002)
    path = tmp_path / 'shifted.yaml'
    path.write_text(yaml.safe_dump(world))
    walk = build_simulation(path).camera.true_mount
    calibrated = build_simulation(path, at_calibration=True).camera.true_mount
    shipped = build_simulation().camera.true_mount
    npt.assert_allclose(calibrated, shipped, atol=1e-12)
    # Raised by the height shift, turned by the pitch shift.
    assert walk[2, 3] - calibrated[2, 3] == pytest.approx(0.002, abs=1e-9)
    turned = calibrated[:3, :3].T @ walk[:3, :3]
    assert math.acos(np.clip((np.trace(turned) - 1) / 2, -1, 1)) == pytest.approx(0.01,
                                                                                abs=1e-9)
