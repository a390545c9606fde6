"""mujoco_robot node in-process: joint commands in; joint states (measured or echoed), body
pose, contact footfalls, camera and /clock out; bad parameters refused."""

import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_helpers import Collector, spin_until, wait_for_subscribers

from hexfft_bringup.sim.mujoco_node import MujocoRobotNode
from hexfft_interfaces import frames, topics
from hexfft_interfaces.footfalls import footfalls_from_msg
from hexfft_interfaces.joints import array_from_joint_state, joint_state_from_array
from hexfft_interfaces.ros import create_publisher, create_subscription
from hexfft_interfaces.stamps import stamp_to_seconds

pytestmark = pytest.mark.ros


@pytest.fixture
def graph(ros_context, executor):
    from rclpy.node import Node

    created = []

    def build(**params):
        overrides = [Parameter(name, value=value) for name, value in params.items()]
        robot = MujocoRobotNode(context=ros_context, parameter_overrides=overrides)
        probe = Node('mujoco_robot_probe', context=ros_context)
        created.extend([robot, probe])
        executor.add_node(robot)
        executor.add_node(probe)
        return robot, probe

    yield build
    for node in created:
        executor.remove_node(node)
        node.destroy_node()


def lifted_lf(robot_node, height_m):
    sim = robot_node.simulation
    feet = sim.model.forward_kinematics(sim.robot.servos.command_rad)
    feet[0, 2] += height_m
    solution = sim.model.inverse_kinematics(feet)
    solution.raise_if_invalid()
    return solution.q


@pytest.mark.parametrize('readback', [True, False])
def test_commands_in_states_pose_clock_camera_and_footfalls_out(graph, executor, readback):
    robot, probe = graph(noise=False, publish_clock=True, real_time_factor=4.0,
                         camera_always=True, camera_rate_hz=5.0, joint_readback=readback)
    states, poses, infos, falls, clock = (Collector() for _ in range(5))
    create_subscription(probe, topics.JOINT_STATES, states)
    create_subscription(probe, topics.BODY_POSE, poses)
    create_subscription(probe, topics.CAMERA_INFO, infos)
    create_subscription(probe, topics.FOOTFALLS, falls)
    create_subscription(probe, topics.CLOCK, clock)
    commands = create_publisher(probe, topics.JOINT_COMMANDS)
    assert wait_for_subscribers(executor, commands, 1, timeout_s=10.0)

    q0 = robot.simulation.robot.servos.command_rad.copy()
    up = lifted_lf(robot, 0.02)
    commands.publish(joint_state_from_array(up))
    assert spin_until(executor, lambda: robot.commands_received >= 1, timeout_s=10.0)
    if readback:  # the measured joints come near the command (the servos give a little)
        assert spin_until(executor, lambda: len(states) and np.allclose(
            array_from_joint_state(states.last), up, atol=0.02), timeout_s=20.0)
    else:  # the command is echoed at once
        assert spin_until(executor, lambda: len(states) and np.array_equal(
            array_from_joint_state(states.last), up), timeout_s=20.0)
    assert spin_until(executor, lambda: not robot.simulation.robot.contacts[0], timeout_s=20.0)
    commands.publish(joint_state_from_array(q0))
    assert spin_until(executor, lambda: len(falls) >= 1, timeout_s=20.0)
    rows = footfalls_from_msg(falls.last)
    assert rows[0, 1] == 0 and rows[0, 5] == 0.0 and rows[0, 6] > 0  # lf, on solid ground
    assert abs(rows[0, 4]) < 2e-3
    assert spin_until(executor, lambda: len(infos) >= 1 and len(clock) >= 2, timeout_s=20.0)
    assert poses.last.header.frame_id == frames.WORLD
    assert abs(poses.last.pose.position.z - robot.simulation.model.standing_height) < 0.005
    # /clock is this node's simulated time, and the footfall stamps are on it.
    assert rows[0, 0] > 0
    assert spin_until(executor, lambda: stamp_to_seconds(clock.last.clock) >= rows[0, 0],
                      timeout_s=10.0)


def test_bad_parameters_are_refused(ros_context):
    with pytest.raises(ValueError, match='servo_backlash_rad'):
        MujocoRobotNode(context=ros_context,
                        parameter_overrides=[Parameter('servo_backlash_rad', value=-0.1)])
    with pytest.raises(ValueError, match='servo_max_torque_nm'):
        MujocoRobotNode(context=ros_context,
                        parameter_overrides=[Parameter('servo_max_torque_nm', value=0.0)])


@pytest.mark.parametrize('robot, node', [('fake', 'fake_robot'), ('mujoco', 'mujoco_robot')])
def test_run_starts_the_chosen_robot_node_only(robot, node):
    from hexfft_bringup import run

    args = run.parse_args(['--robot', robot])
    robots = [k for k in args.nodes if k in run.ROBOT_NODES.values()]
    assert robots == [node]
    assert {'cpg', 'perception', 'gait_manager'} <= set(args.nodes)
    assert run._world_for(args).num_holes > 0
