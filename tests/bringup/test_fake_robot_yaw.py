"""The walking fake robot keeps its heading with the ideal profile's servo lag (20 ms, 6 rad/s).

Without double support at the tripod handover the lagging servos lifted the old tripod before
the new one had landed: the body tipped onto the wrong feet, the swinging legs dragged them, and
the robot yawed 3-11 degrees in 4-10 steps (see ``hexfft_cpg.gait.support_phase``).
"""

import math

import numpy as np
import pytest

from hexfft_bringup.sim.fake_robot import FakeRobotConfig
from hexfft_bringup.sim.simulation import build_simulation
from hexfft_cpg.controller import GaitController
from hexfft_cpg.controller_config import ControllerConfig
from hexfft_cpg.kinematics import load_hexa_model

PERIOD = 0.095
IDEAL_SERVO = FakeRobotConfig(servo_time_constant_s=0.02)  # config/plant_ideal.yaml's


@pytest.fixture(scope='module')
def model():
    return load_hexa_model()


def walk(model, controller, robot, steps):
    controller.command('walk', steps)
    for _ in range(int((steps + 3) * 1.5 / controller.dt)):
        robot.set_command(controller.tick())
        robot.advance(controller.dt)
        if controller.state_name == 'standing' and controller.pose == 'paused':
            break
    else:
        raise AssertionError('the walk did not end in a pause')
    robot.advance(0.1)  # let the servos settle


def test_ten_steps_with_default_servo_lag_keep_heading_and_line(model):
    controller = GaitController(model, ControllerConfig(step_length=PERIOD))
    sim = build_simulation(noise=False, initial_q=controller.ready_q,
                           robot_config=IDEAL_SERVO)  # 20 ms lag, 6 rad/s
    robot = sim.robot
    start = robot.body_position.copy()
    walk(model, controller, robot, 10)
    moved = robot.body_position - start
    yaw = math.degrees(robot.body_rpy[2])
    assert abs(yaw) < 1.0, yaw                       # was 3.2 degrees
    assert abs(moved[1]) < 0.005, moved              # was 40 mm sideways
    assert abs(moved[0] - 10 * PERIOD) < 0.01, moved  # was 0.80 m for 0.95 m
    # The tripods hand the body over with all six feet down: it never drops onto 1-2 feet,
    # and stance feet slide only by the commanded non-rigidity (was 2.5 m in total).
    assert robot.unsupported_time_s == 0.0
    assert robot.slide_distance_m < 0.3, robot.slide_distance_m
    # Every foot came down a step apart on the ground, none on the wrong side of the body.
    falls = robot.footfalls
    for leg in range(6):
        x = falls[falls[:, 1] == leg, 2]
        np.testing.assert_allclose(np.diff(x)[1:], PERIOD, atol=3e-3)


def test_prediction_matches_touchdowns_with_default_servo_lag(model):
    controller = GaitController(model, ControllerConfig(step_length=PERIOD))
    sim = build_simulation(noise=False, initial_q=controller.ready_q,
                           robot_config=IDEAL_SERVO)
    robot = sim.robot
    walk(model, controller, robot, 1)
    offsets = np.array([0.012, -0.01, 0.0, 0.02, -0.005, 0.0])
    controller.set_stroke(0.11, offsets)
    prediction = controller.predict_walk()
    start_feet = robot.feet_world.copy()
    start_body = robot.body_position.copy()
    first = len(robot.footfalls)
    walk(model, controller, robot, 1)
    measured = np.full(6, np.nan)
    for row in robot.footfalls[first:]:
        leg = int(row[1])
        if np.isnan(measured[leg]):
            measured[leg] = row[2] - start_feet[leg, 0]
    np.testing.assert_allclose(measured, prediction.next_touchdowns, atol=1e-3)
    advance = robot.body_position[0] - start_body[0]
    assert abs(advance - prediction.body_advance) <= 1e-3


def test_a_commanded_turn_turns_the_body_the_same_way_and_nearly_as_much():
    from hexfft_bringup.tools.turn_response import turn_response

    left = turn_response(0.11, math.radians(2.0), steps=2)
    right = turn_response(0.11, math.radians(-2.0), steps=2)
    # Counter-clockwise, and (the stance lines tilted for the turn) nearly all of it: on
    # straight lines the body walked a quarter.
    assert math.radians(1.8) < left < math.radians(2.0)
    assert right == pytest.approx(-left, rel=0.05)  # the robot is symmetric
