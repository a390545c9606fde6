"""Commands only from one writer (hexfft_interfaces.command_sources): the pure rule, then the
rule on a real subscription with a second publisher in another participant."""

import pytest
from ros_helpers import spin_until
from std_msgs.msg import String

from hexfft_interfaces import topics
from hexfft_interfaces.command_sources import (
    OWNERS,
    CommandSource,
    create_owned_subscription,
    is_stop,
    publisher_names,
)
from hexfft_interfaces.ros import create_publisher


def test_one_writer_is_obeyed_and_says_nothing():
    source = CommandSource(topics.STEP_LENGTH.name)
    verdicts = [source.admit(1, sequence) for sequence in (1, 2, 3, 7)]  # 4-6 lost: fine
    assert all(v.accepted and v.announce is None for v in verdicts)
    assert source.refused == 0 and source.foreign is None


def test_a_second_writer_is_refused_announced_once_and_stop_still_obeyed():
    source = CommandSource(topics.GAIT_COMMAND.name)
    names = lambda: ['/gait_manager', '/intruder']  # noqa: E731
    first = source.admit(2, 10, names)
    assert not first.accepted and first.refusing
    assert '2 publishers on gait_command (/gait_manager, /intruder)' in first.announce
    assert 'only from gait_manager' in first.announce and 'stop from anyone' in first.announce
    later = [source.admit(2, s, names) for s in (11, 1, 12)]
    assert not any(v.accepted for v in later)
    assert all(v.announce is None for v in later)  # said once
    stop = source.admit(2, 13, names, always=True)
    assert stop.accepted and stop.announce is None
    assert source.refused == 4
    back = source.admit(1, 14, lambda: ['/gait_manager'])
    assert back.accepted and not back.refusing
    assert 'one publisher again (/gait_manager)' in back.announce
    assert '4 refused meanwhile' in back.announce
    assert source.admit(1, 15).announce is None


def test_a_writer_that_left_before_its_message_was_read_is_caught_by_its_numbering():
    source = CommandSource(topics.STEP_LENGTH.name)
    assert source.admit(1, 40).accepted
    impostor = source.admit(1, 1)  # another writer's first message, its writer gone
    assert not impostor.accepted
    assert 'sequence number 1 after 40' in impostor.announce
    assert source.admit(1, 41).accepted  # the owner's next one


def test_every_command_topic_has_an_owner_and_stop_is_recognised():
    for spec in (topics.GAIT_COMMAND, topics.STEP_LENGTH, topics.STROKE_OFFSETS,
                 topics.STEP_TURN, topics.JOINT_COMMANDS):
        assert OWNERS[spec.name]
    assert is_stop(String(data=' STOP '))
    assert not is_stop(String(data='walk'))
    assert not is_stop(String(data='\x00garbage'))


@pytest.mark.ros
def test_a_subscription_refuses_a_second_publisher_from_another_participant(
        ros_context, executor):
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    node = Node('command_sources_subject', context=ros_context)
    owner = Node('command_sources_owner', context=ros_context)
    received, refused = [], []
    subscription, source = create_owned_subscription(
        node, topics.GAIT_COMMAND, lambda msg: received.append(msg.data), always=is_stop,
        on_refused=lambda msg: refused.append(msg.data))
    owner_pub = create_publisher(owner, topics.GAIT_COMMAND)
    executor.add_node(node)
    executor.add_node(owner)
    other = Context()
    rclpy.init(context=other)
    intruder = Node('command_sources_intruder', context=other)
    intruder_executor = SingleThreadedExecutor(context=other)
    intruder_executor.add_node(intruder)
    try:
        assert spin_until(executor, lambda: subscription.get_publisher_count() == 1)
        owner_pub.publish(String(data='walk 1'))
        assert spin_until(executor, lambda: received == ['walk 1'])

        intruder_pub = create_publisher(intruder, topics.GAIT_COMMAND)
        assert spin_until(executor, lambda: subscription.get_publisher_count() == 2,
                          timeout_s=10.0)
        assert spin_until(executor, lambda: intruder_pub.get_subscription_count() == 1)
        # The refusal names the intruder once discovery has named its node (it does not wait
        # for that): wait until the topic's publisher list names it (the node list can know
        # the name before the topic's endpoint does), so the check below is about the naming.
        assert spin_until(executor, lambda: any(
            'command_sources_intruder' in name
            for name in publisher_names(node, subscription.topic_name)),
                          timeout_s=10.0)
        intruder_pub.publish(String(data='walk'))
        owner_pub.publish(String(data='photograph'))
        intruder_pub.publish(String(data='stop'))
        assert spin_until(executor, lambda: 'stop' in received, timeout_s=10.0)
        assert received == ['walk 1', 'stop']
        assert source.refused == 2
        assert sorted(refused) == ['photograph', 'walk']  # the subscriber's safe reaction ran
        assert 'command_sources_intruder' in source.foreign

        intruder.destroy_publisher(intruder_pub)
        assert spin_until(executor, lambda: subscription.get_publisher_count() == 1,
                          timeout_s=10.0)
        owner_pub.publish(String(data='walk 2'))
        assert spin_until(executor, lambda: received[-1] == 'walk 2')
        assert source.foreign is None
    finally:
        intruder_executor.shutdown(timeout_sec=5.0)
        intruder.destroy_node()
        rclpy.try_shutdown(context=other)
        executor.remove_node(node)
        executor.remove_node(owner)
        node.destroy_node()
        owner.destroy_node()
