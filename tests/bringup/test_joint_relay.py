"""joint_relay_node against a stand-in forward position controller: order, units and rate."""

import numpy as np
import numpy.testing as npt
import pytest
import yaml
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import Collector, spin_until

from hexfft_bringup.controller_map import (
    ControllerJointMap,
    load_robot_file,
    robot_map_from_mapping,
)
from hexfft_bringup.joint_relay_node import JointRelayNode, RelayConfigError
from hexfft_interfaces import topics
from hexfft_interfaces.config import config_path
from hexfft_interfaces.joints import JOINT_NAMES, joint_state_from_array
from hexfft_interfaces.ros import create_publisher, create_subscription
from hexfft_interfaces.stamps import seconds_to_stamp

# A robot description of another hexapod: legs numbered 1-6 counter-clockwise from the
# right front, joints named j1..j3, the right legs' coxa turned the other way.
CONTROLLER_ORDER = ('rf', 'rm', 'rr', 'lr', 'lm', 'lf')
CONTROLLER_JOINTS = [f'leg{i + 1}_j{k + 1}' for i in range(6) for k in range(3)]
SOURCE = [f'{leg}_{j}' for leg in CONTROLLER_ORDER for j in ('coxa', 'femur', 'tibia')]
SIGNS = [-1.0 if leg.startswith('r') and j == 'coxa' else 1.0
         for leg in CONTROLLER_ORDER for j in ('coxa', 'femur', 'tibia')]
OFFSETS = [0.5 if j == 'tibia' else 0.0 for _ in CONTROLLER_ORDER for j in ('coxa', 'femur',
                                                                          'tibia')]


def test_map_reorders_turns_and_shifts():
    q = np.arange(18) * 0.01
    mapped = ControllerJointMap(CONTROLLER_JOINTS, SOURCE, SIGNS, OFFSETS).command(q)
    for i, (source, sign, offset) in enumerate(zip(SOURCE, SIGNS, OFFSETS, strict=True)):
        assert mapped[i] == pytest.approx(sign * q[JOINT_NAMES.index(source)] + offset)
    npt.assert_allclose(ControllerJointMap(JOINT_NAMES).command(q), q)


@pytest.mark.parametrize('kwargs, match', [
    (dict(joints=['a', 'a']), 'distinct'),
    (dict(joints=['a']), 'not hexfft joints'),
    (dict(joints=['a', 'b'], source_joints=['lf_coxa', 'lf_coxa']), 'two controller joints'),
    (dict(joints=['a'], source_joints=['lf_coxa'], signs=[2.0]), r'\+1 or -1'),
    (dict(joints=['a'], source_joints=['lf_coxa'], offsets_rad=[1.0, 2.0]), 'offsets_rad'),
])
def test_bad_maps_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ControllerJointMap(**kwargs)


def _robot_file(tmp_path):
    entries = [{'name': n, 'follows': f, 'sign': s, 'offset_rad': o}
               for n, f, s, o in zip(CONTROLLER_JOINTS, SOURCE, SIGNS, OFFSETS, strict=True)]
    path = tmp_path / 'robot.yaml'
    path.write_text(yaml.safe_dump({'robot': 'other_hexapod', 'joints': entries}))
    return path


def test_robot_file_gives_the_same_map(tmp_path):
    q = np.random.default_rng(3).uniform(-1.0, 1.0, 18)
    npt.assert_array_equal(load_robot_file(_robot_file(tmp_path)).command(q),
                           ControllerJointMap(CONTROLLER_JOINTS, SOURCE, SIGNS, OFFSETS)
                           .command(q))
    # Defaults: follows = name, sign +1, offset 0.
    default = robot_map_from_mapping({'joints': [{'name': 'rf_tibia'}, {'name': 'lf_coxa'}]})
    npt.assert_array_equal(default.command(q), q[[JOINT_NAMES.index('rf_tibia'), 0]])


def test_the_example_robot_file_loads():
    example = load_robot_file(config_path('robot_generic_hexapod.yaml'))
    assert len(example.joints) == 18 and len(set(example.source_index)) == 18
    npt.assert_allclose(example.command(np.zeros(18))[2::3], np.pi / 2, atol=1e-6)


@pytest.mark.parametrize('data, match', [
    ({'robot': 'x'}, 'non-empty list'),
    ({'joints': [{'name': 'lf_coxa', 'sgn': -1}]}, 'unknown keys'),
    ({'joints': [{'follows': 'lf_coxa'}]}, 'name'),
    ({'joints': [{'name': 'a', 'follows': 'lf_cox'}]}, 'not hexfft joints'),
    ({'joints': [{'name': 'lf_coxa', 'sign': 'minus'}]}, 'numbers'),
    ({'joints': [{'name': 'lf_coxa'}], 'links': {}}, 'unknown keys'),
])
def test_bad_robot_files_raise(data, match):
    with pytest.raises(ValueError, match=match):
        robot_map_from_mapping(data)


def test_relay_feeds_a_stand_in_controller(ros_context, executor):
    relay = JointRelayNode(context=ros_context, parameter_overrides=[
        Parameter('joints', value=CONTROLLER_JOINTS), Parameter('source_joints', value=SOURCE),
        Parameter('signs', value=SIGNS), Parameter('offsets_rad', value=OFFSETS)])
    controller = Node('forward_position_controller_stand_in', context=ros_context)
    commands = Collector()
    create_subscription(controller, topics.POSITION_COMMANDS, commands)
    cpg = Node('cpg_stand_in', context=ros_context)
    pub = create_publisher(cpg, topics.JOINT_COMMANDS)
    for node in (relay, controller, cpg):
        executor.add_node(node)
    assert spin_until(executor, lambda: pub.get_subscription_count() >= 1 and
                      relay._pub.get_subscription_count() >= 1, 10.0)
    rng = np.random.default_rng(7)
    sent = []
    for k in range(100):  # one second of a 100 Hz CPG, names in a shuffled order
        q = rng.uniform(-0.8, 0.8, 18)
        msg = joint_state_from_array(q, stamp=seconds_to_stamp(0.01 * k))
        order = rng.permutation(18)
        msg.name = [msg.name[i] for i in order]
        msg.position = [msg.position[i] for i in order]
        pub.publish(msg)
        sent.append(q)
        assert spin_until(executor, lambda n=k + 1: len(commands) == n, 5.0)
    bad = joint_state_from_array(np.zeros(18))
    bad.name = bad.name[:17]
    bad.position = bad.position[:17]
    pub.publish(bad)  # not relayed: a joint is missing
    spin_until(executor, lambda: False, 0.3)
    assert len(commands) == 100 and relay.relayed == 100  # one command per CPG tick
    expected = np.array([ControllerJointMap(CONTROLLER_JOINTS, SOURCE, SIGNS, OFFSETS)
                         .command(q) for q in sent])
    got = np.array([m.data for m in commands.messages])
    assert got.shape == (100, 18)
    npt.assert_allclose(got, expected, atol=0)
    # Units are radians as sent: the first controller joint follows rf_coxa, turned.
    npt.assert_allclose(got[:, 0], -np.array(sent)[:, JOINT_NAMES.index('rf_coxa')])
    # A second publisher on joint_commands: nothing reaches the controller, from either.
    intruder = Node('joint_commands_intruder', context=ros_context)
    executor.add_node(intruder)
    intruder_pub = create_publisher(intruder, topics.JOINT_COMMANDS)
    assert spin_until(executor, lambda: intruder_pub.get_subscription_count() >= 1, 10.0)
    intruder_pub.publish(joint_state_from_array(np.full(18, 0.3)))
    pub.publish(joint_state_from_array(np.zeros(18)))
    assert spin_until(executor, lambda: relay.command_source.refused == 2, 5.0)
    assert len(commands) == 100
    intruder.destroy_node()
    relay.destroy_node()


def test_bad_parameters_fail_at_start(ros_context):
    with pytest.raises(RelayConfigError, match='signs'):
        JointRelayNode(context=ros_context, parameter_overrides=[
            Parameter('signs', value=[1.0, -1.0])])


def test_relay_feeds_a_stand_in_trajectory_controller(ros_context, executor, tmp_path):
    relay = JointRelayNode(context=ros_context, parameter_overrides=[
        Parameter('output', value='trajectory'),
        Parameter('robot_file', value=str(_robot_file(tmp_path))),
        Parameter('time_from_start_s', value=0.05)])
    controller = Node('joint_trajectory_controller_stand_in', context=ros_context)
    trajectories = Collector()
    create_subscription(controller, topics.JOINT_TRAJECTORY, trajectories)
    cpg = Node('cpg_stand_in', context=ros_context)
    pub = create_publisher(cpg, topics.JOINT_COMMANDS)
    for node in (relay, controller, cpg):
        executor.add_node(node)
    assert spin_until(executor, lambda: pub.get_subscription_count() >= 1 and
                      relay._pub.get_subscription_count() >= 1, 10.0)
    rng = np.random.default_rng(11)
    sent = []
    for k in range(50):
        q = rng.uniform(-0.8, 0.8, 18)
        pub.publish(joint_state_from_array(q, stamp=seconds_to_stamp(0.01 * k)))
        sent.append(q)
        assert spin_until(executor, lambda n=k + 1: len(trajectories) == n, 5.0)
    spin_until(executor, lambda: False, 0.2)
    assert len(trajectories) == 50 and relay.relayed == 50  # one trajectory per CPG tick
    expected = ControllerJointMap(CONTROLLER_JOINTS, SOURCE, SIGNS, OFFSETS)
    for msg, q in zip(trajectories.messages, sent, strict=True):
        assert list(msg.joint_names) == CONTROLLER_JOINTS
        assert len(msg.points) == 1
        point = msg.points[0]
        assert (point.time_from_start.sec, point.time_from_start.nanosec) == (0, 50_000_000)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (0, 0)  # start on receipt
        npt.assert_allclose(point.positions, expected.command(q), atol=0)
        # Radians as sent: leg1_j3 follows rf_tibia plus its 0.5 rad offset.
        assert point.positions[2] == pytest.approx(q[JOINT_NAMES.index('rf_tibia')] + 0.5)
    relay.destroy_node()


@pytest.mark.parametrize('overrides, match', [
    ([Parameter('output', value='effort')], 'output: must be one of position, trajectory'),
    ([Parameter('output', value='trajectory'), Parameter('time_from_start_s', value=0.0)],
     'time_from_start_s'),
    ([Parameter('robot_file', value='/nonexistent/robot.yaml')], 'robot file'),
    ([Parameter('robot_file', value='robot_generic_hexapod.yaml'),
      Parameter('signs', value=[1.0] * 18)], 'leave'),
])
def test_bad_output_parameters_fail_at_start(ros_context, overrides, match):
    with pytest.raises(RelayConfigError, match=match):
        JointRelayNode(context=ros_context, parameter_overrides=overrides)


def test_robot_file_by_name_from_config(ros_context):
    relay = JointRelayNode(context=ros_context, parameter_overrides=[
        Parameter('robot_file', value='robot_generic_hexapod.yaml')])
    assert relay.map.joints[0] == 'leg1_coxa_joint'
    relay.destroy_node()
