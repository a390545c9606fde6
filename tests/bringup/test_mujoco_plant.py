"""The MuJoCo plant: MJCF geometry, real holes, standing, walking and contact footfalls."""

import math

import mujoco
import numpy as np
import numpy.testing as npt
import pytest

from hexfft_bringup.sim.mjcf import FOOT_SITE, MjcfConfig, ground_boxes, hexa_mjcf
from hexfft_bringup.sim.mujoco_plant import MujocoPlant, MujocoPlantConfig, build_mujoco_simulation
from hexfft_bringup.sim.world import HoleSegment, HoleWorld, StartPose
from hexfft_cpg.controller import ControllerConfig, GaitController
from hexfft_cpg.kinematics import load_hexa_model, standing_posture
from hexfft_interfaces.joints import JOINT_NAMES, LEGS

PERIOD = 0.095
STEP = 0.10


@pytest.fixture(scope='module')
def model():
    return load_hexa_model()


@pytest.fixture(scope='module')
def world():
    return HoleWorld([HoleSegment(PERIOD, 40)], 0.04, 0.6, 0.30, hole_depth_m=0.03)


def test_mjcf_forward_kinematics_matches_the_model(model, world):
    mj_model = mujoco.MjModel.from_xml_string(hexa_mjcf(model, world))
    data = mujoco.MjData(mj_model)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(model.joint_lower, model.joint_upper, (6, 3))
        for k, name in enumerate(JOINT_NAMES):
            data.qpos[mj_model.jnt_qposadr[mj_model.joint(name).id]] = q.ravel()[k]
        data.qpos[:7] = (0, 0, 0, 1, 0, 0, 0)
        mujoco.mj_kinematics(mj_model, data)
        sites = np.array([data.site(FOOT_SITE.format(leg=leg)).xpos for leg in LEGS])
        npt.assert_allclose(sites, model.forward_kinematics(q), atol=1e-9)
    npt.assert_allclose(mj_model.body_mass.sum(), MjcfConfig().total_mass_kg, rtol=1e-9)
    assert 1.5 <= MjcfConfig().total_mass_kg <= 2.0
    # Joint ranges are the model's limits.
    coxa = mj_model.joint('lf_coxa')
    npt.assert_allclose(coxa.range, [model.joint_lower[0], model.joint_upper[0]])


def test_ground_boxes_leave_exactly_the_holes_open(world):
    boxes = ground_boxes(world, x_start_m=0.0)
    rng = np.random.default_rng(0)
    xy = np.column_stack([rng.uniform(-1.0, world.centres_x[-1] + 1.0, 4000),
                          rng.uniform(-1.0, 1.0, 4000)])
    covered = np.zeros(len(xy), dtype=bool)
    for x0, x1, y0, y1, z0, z1 in boxes:
        covered |= (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)
        assert z1 == 0.0 and z0 == -world.hole_depth_m
    npt.assert_array_equal(covered, world.signed_distance(xy) >= 0.0)


def _plant(model, world, config=None, gap_offset_m=0.0, q=None):
    q = standing_posture(model) if q is None else q
    return MujocoPlant(model, world, q, config=config, start=StartPose(gap_offset_m=gap_offset_m))


def test_standing_robot_stays_up(model, world):
    plant = _plant(model, world)
    z0 = plant.body_position[2]
    heights = []
    for _ in range(200):
        plant.advance(0.01)
        heights.append(plant.body_position[2])
    heights = np.asarray(heights)
    # Within a few mm of where it settled, and near the planner's standing height (the servos
    # give a little under the body's weight).
    assert np.ptp(np.append(heights, z0)) < 0.003, np.ptp(heights)
    assert abs(heights[-1] - model.standing_height) < 0.005, heights[-1]
    assert max(abs(a) for a in plant.body_rpy[:2]) < math.radians(1.0)
    assert plant.contacts.all()
    assert plant.footfalls.shape == (0, 7)


def _lower_left_front_foot(model, plant, x_world, depth_m):
    """Lift the left-front foot, carry it over ``x_world`` and push it ``depth_m`` below the
    ground plane (the body is level and square, so base_link x offsets are world x offsets)."""
    target = model.forward_kinematics(standing_posture(model)).copy()
    target[0, 0] += x_world - plant.feet_world[0, 0]
    lifted = target.copy()
    lifted[0, 2] += 0.03
    plant.set_command(model.inverse_kinematics(lifted).q)
    plant.advance(0.5)
    assert not plant.contacts[0]
    z_lifted = plant.body_position[2]
    below = target.copy()
    below[0, 2] -= depth_m
    solution = model.inverse_kinematics(below)
    solution.raise_if_invalid()
    plant.set_command(solution.q)
    plant.advance(1.0)
    return z_lifted


def test_a_foot_put_over_a_gap_falls_in_and_is_reported_in_the_hole(model):
    # A shallow hole (12 mm) so the foot finds its floor within reach.
    world = HoleWorld([HoleSegment(PERIOD, 10)], 0.04, 0.6, 0.30, hole_depth_m=0.012)
    plant = _plant(model, world, gap_offset_m=0.01)
    hole_x = world.centres_x[0]
    _lower_left_front_foot(model, plant, hole_x, 0.015)
    radius = plant.config.foot_radius_m
    centre = plant.foot_centres[0]
    assert abs(centre[0] - hole_x) < 0.02 - radius
    assert centre[2] - radius < -0.010, centre  # below ground level, on the hole floor
    falls = plant.footfalls
    assert set(falls[:, 1].astype(int)) == {0}  # no other foot came down anywhere
    first = falls[0]
    assert first[5] == 1.0 and first[6] < 0, first
    npt.assert_allclose(first[4], -world.hole_depth_m, atol=1e-3)
    npt.assert_allclose(first[6], world.margin(first[2:4], radius))
    assert plant.footfall_fell_in[0]


def test_a_loaded_foot_on_an_edge_slips_in_and_the_body_sags_and_tilts(model, world):
    plant = _plant(model, world, gap_offset_m=0.01)
    edge_x = world.centres_x[0] - 0.5 * world.widths[0]
    # The left-front foot stands with its centre 7 mm inside the hole: the edge meets the
    # sphere 44 degrees off vertical, steeper than the friction cone (atan 0.8 = 39 degrees).
    _lower_left_front_foot(model, plant, edge_x + 0.007, 0.0)
    z_four = plant.body_position[2]
    # Lift the other tripod (rf, lm, rr): the body now rests on lf, rm and lr.
    feet = model.forward_kinematics(plant.servos.command_rad)
    feet[[1, 2, 5], 2] += 0.03
    plant.set_command(model.inverse_kinematics(feet).q)
    plant.advance(1.0)
    radius = plant.config.foot_radius_m
    assert plant.foot_centres[0, 2] - radius < -0.005, plant.foot_centres[0]
    first = plant.footfalls[plant.footfalls[:, 1] == 0][0]
    assert first[5] == 1.0 and first[6] < 0
    roll, pitch, _ = plant.body_rpy
    # The left-front corner went down with the foot: nose down (+pitch) and left down (-roll).
    assert pitch > math.radians(1.0) and roll < -math.radians(1.0), (roll, pitch)
    assert plant.body_position[2] < z_four - 0.002


def test_gait_walks_forward_the_predicted_distance(model):
    # Far from the holes (the first hole 3 m ahead of the start): a clean walk.
    world = HoleWorld([HoleSegment(PERIOD, 5)], 0.04, 0.6, 3.3)
    controller = GaitController(model, ControllerConfig(step_length=STEP))
    steps = 4
    predicted = GaitController(model, ControllerConfig(step_length=STEP)).predict_walk(
        state='ready', steps=steps).body_advance
    plant = MujocoPlant(model, world, controller.ready_q, start=StartPose(gap_offset_m=-3.0))
    start = plant.body_position.copy()
    controller.command('walk', steps)
    for _ in range(int((steps + 3) * 1.5 / controller.dt)):
        plant.set_command(controller.tick())
        plant.advance(controller.dt)
        if controller.state_name == 'standing' and controller.pose == 'paused':
            break
    else:
        raise AssertionError('the walk did not end in a pause')
    plant.advance(0.2)
    moved = plant.body_position - start
    # Physics loses some stride the kinematic prediction (no slip) does not: the stance feet
    # fight the lagging swing feet at each handover and slip a little. Measured: 4.6 % short
    # at 10 cm steps (30 ms servos); tolerance 7 %.
    assert abs(moved[0] - predicted) < 0.07 * predicted, (moved, predicted)
    assert abs(moved[1]) < 0.01 and abs(math.degrees(plant.body_rpy[2])) < 2.0
    falls = plant.footfalls
    assert falls.shape[0] >= 6 * (steps - 1)
    assert not falls[:, 5].any()
    for leg in range(6):
        x = falls[falls[:, 1] == leg, 2]
        npt.assert_allclose(np.diff(x)[1:], moved[0] / steps, atol=0.01)


def test_read_back_off_echoes_the_commands(model, world):
    plant = _plant(model, world, MujocoPlantConfig(joint_readback=False))
    q = standing_posture(model).copy()
    q[0, 1] += 0.2
    plant.set_command(q)
    plant.advance(0.004)  # the servo has hardly moved yet
    npt.assert_array_equal(plant.measured_joint_positions(), q)
    assert np.abs(plant.joint_positions - q).max() > 0.1
    npt.assert_array_equal(plant.joint_velocities, 0.0)
    on = _plant(model, world)
    on.set_command(q)
    on.advance(0.004)
    npt.assert_allclose(on.measured_joint_positions(), on.joint_positions)


def test_build_from_the_config_files_and_camera_from_the_body_pose():
    sim = build_mujoco_simulation(noise=False)
    image = sim.image()
    assert image.ndim == 3 and image.dtype == np.uint8
    # The holes ahead show in the orange of the world (the renderer posed from MuJoCo).
    orange = np.all(np.abs(image.astype(int) - sim.world.hole_bgr) < 40, axis=-1)
    assert orange.mean() > 0.01
    npt.assert_allclose(sim.camera.pose_in_world(sim.robot.body_transform)[2, 3],
                        sim.robot.body_position[2] + sim.camera.true_mount[2, 3], atol=2e-3)
    quat = sim.robot.body_quaternion
    npt.assert_allclose(np.linalg.norm(quat), 1.0)


def test_bad_configuration_is_refused():
    with pytest.raises(ValueError, match='servo_time_constant_s'):
        MujocoPlantConfig(servo_time_constant_s=0.0)
    with pytest.raises(ValueError, match='servo_backlash_rad'):
        MujocoPlantConfig(servo_backlash_rad=-0.01)
    with pytest.raises(ValueError, match='max_torque_nm'):
        MjcfConfig(max_torque_nm=-1.0)


def test_in_loop_calibration_photographs_the_board_from_the_mujoco_plant(tmp_path):
    from hexfft_bringup.sim.calibration_loop import calibrate_fake_robot_camera
    from hexfft_perception.birdseye import load_calibration

    mujoco_file = calibrate_fake_robot_camera(noise=False, cache_dir=tmp_path, plant='mujoco')
    fake_file = calibrate_fake_robot_camera(noise=False, cache_dir=tmp_path, plant='fake')
    assert mujoco_file.name.startswith('mujoco_robot_') and mujoco_file != fake_file
    mujoco_h = load_calibration(mujoco_file).homography
    fake_h = load_calibration(fake_file).homography
    # Two pictures from two slightly different body poses (the MuJoCo body sags on its servos).
    assert not np.allclose(mujoco_h / mujoco_h[2, 2], fake_h / fake_h[2, 2], rtol=1e-6)
    with pytest.raises(ValueError, match='plant'):
        calibrate_fake_robot_camera(noise=False, cache_dir=tmp_path, plant='gazebo')
