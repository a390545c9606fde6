"""The camera pose in the photograph posture on servos with backlash and deadband: with the
unidirectional approach it repeats whatever the robot did before (the in-loop calibration sees
the pose every later photograph sees); without it, it depends on the direction each joint last
moved. Plant truth (the fake robot's body pose) is read here, in a test, only."""

import dataclasses
import math

import numpy as np
import pytest

from hexfft_bringup.sim.fake_camera import mount_from_body
from hexfft_bringup.sim.fake_robot import FakeRobot
from hexfft_bringup.sim.world import HoleSegment, HoleWorld, NoiseConfig
from hexfft_cpg.controller import GaitController
from hexfft_cpg.controller_config import controller_config_from_file
from hexfft_cpg.kinematics import load_hexa_model

PLAY = NoiseConfig(servo_deadband_rad=0.005, servo_backlash_rad=0.005)
"""The realistic plant's servo play (config/world.yaml), nothing else: the model is exact."""
HISTORIES = (None, (0.0,) * 6, (0.012, -0.015, 0.02, -0.02, 0.012, 0.0),
             (-0.02, 0.02, -0.02, 0.02, -0.02, 0.02))
"""What the robot does before the photograph: nothing (the calibration's photograph from the
ready posture), or one step with these stroke offsets (m) to a pause."""
HEIGHT_TOLERANCE_M = 0.02e-3
PITCH_TOLERANCE_RAD = math.radians(0.003)
"""With the approach the camera repeats to within these (the pose the approach settles in
depends a little on where the feet stand); 0.1 degree of pitch costs about 1 mm of period."""


@pytest.fixture(scope='module')
def model():
    return load_hexa_model()


def _camera_after(model, config, offsets, after_s=0.5):
    """Camera height (m) and downward pitch (rad) over the ground in the photograph posture
    taken after ``offsets`` (see HISTORIES), ``after_s`` after the controller reports it
    (state ``photograph``)."""
    controller = GaitController(model, config)
    # Ground only where the robot stands: the holes start far ahead.
    world = HoleWorld(segments=(HoleSegment(period_m=0.095, count=3),), hole_width_m=0.04,
                      lateral_extent_m=0.6,
                      first_hole_centre_x_m=5.0)
    robot = FakeRobot.from_model(model, world, controller.ready_q, noise=PLAY)
    mount = mount_from_body(model.camera_mount_xyz, model.camera_mount_pitch)
    dt = controller.dt

    def run(ticks):
        for _ in range(ticks):
            robot.set_command(controller.tick())
            robot.advance(dt)

    if offsets is not None:
        controller.set_stroke_request(0.095, offsets, 0.0)
        controller.command('walk', 1)
        run(1)
        for _ in range(int(3.0 / dt)):
            if (controller.state_name, controller.pose) == ('standing', 'paused'):
                break
            run(1)
        assert (controller.state_name, controller.pose) == ('standing', 'paused')
        run(round(0.2 / dt))  # the servos catch up with the pause
    controller.command('photograph')
    while controller.state_name != 'photograph':
        run(1)
    run(round(after_s / dt))
    assert controller.state_name == 'photograph' and controller.photograph_fallbacks == 0
    camera = robot.body_transform @ mount
    axis = camera[:3, 2]  # optical axis in world
    return camera[2, 3], math.atan2(-axis[2], math.hypot(axis[0], axis[1]))


def _spread(model, config):
    poses = np.array([_camera_after(model, config, offsets) for offsets in HISTORIES])
    return np.ptp(poses[:, 0]), np.ptp(poses[:, 1])


def test_the_camera_pose_repeats_after_any_history_with_the_approach(model):
    height, pitch = _spread(model, controller_config_from_file())
    assert height <= HEIGHT_TOLERANCE_M
    assert pitch <= PITCH_TOLERANCE_RAD


def test_without_the_approach_it_does_not(model):
    config = dataclasses.replace(controller_config_from_file(), photograph_approach_time=0.0)
    height, pitch = _spread(model, config)
    assert height > 2 * HEIGHT_TOLERANCE_M or pitch > 2 * PITCH_TOLERANCE_RAD


def test_frames_perception_admits_see_the_settled_pose(model):
    # The state `photograph` comes once the approach has ended, so the settle rules need no
    # extra time for it: perception's settle_time_s (the gait manager's plus 3 twin servo time
    # constants) after it, the camera is where it settles.
    from hexfft_perception.perception_parameters import SCHEMA

    settle_s = SCHEMA['settle_time_s'].default
    config = controller_config_from_file()
    offsets = HISTORIES[2]
    early = _camera_after(model, config, offsets, after_s=settle_s)
    settled = _camera_after(model, config, offsets)
    assert abs(early[0] - settled[0]) <= HEIGHT_TOLERANCE_M
    assert abs(early[1] - settled[1]) <= PITCH_TOLERANCE_RAD
