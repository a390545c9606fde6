"""gait_manager_node in-process: the inputs that move a pause on wake its update at once."""

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import Collector, spin_until, wait_for_publishers, wait_for_subscribers
from std_msgs.msg import String

from hexfft_bringup.gait.gait_manager_node import GaitManagerNode
from hexfft_interfaces import GaitCommand, GaitState, topics
from hexfft_interfaces.ros import create_publisher, create_subscription

pytestmark = pytest.mark.ros


def test_a_standing_report_is_answered_before_the_next_update_tick(ros_context, executor):
    # One timer update every 1000 s: only the wake-up on the CPG's report can answer it.
    node = GaitManagerNode(context=ros_context, parameter_overrides=[
        Parameter('update_rate_hz', value=0.001), Parameter('planning_process', value=False),
        Parameter('plan_ahead', value=False)])
    peer = Node('gait_manager_test_peer', context=ros_context)
    try:
        executor.add_node(node)
        executor.add_node(peer)
        commands = Collector()
        subscription = create_subscription(peer, topics.GAIT_COMMAND, commands)
        state_pub = create_publisher(peer, topics.GAIT_STATE)
        assert wait_for_publishers(executor, subscription, timeout_s=10.0)
        assert wait_for_subscribers(executor, state_pub, timeout_s=10.0)
        assert not commands.messages  # no update has run yet

        state_pub.publish(String(data=GaitState.STANDING.value))
        assert spin_until(executor, lambda: any(
            m.data == GaitCommand.PHOTOGRAPH.value for m in commands.messages), timeout_s=10.0)
        assert node.manager.phase.value == 'photograph'
    finally:
        executor.remove_node(node)
        executor.remove_node(peer)
        node.destroy_node()
        peer.destroy_node()
