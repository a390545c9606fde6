"""gait_manager_node in-process: the inputs that move a pause on wake its update at once."""

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_helpers import Collector, spin_until, wait_until
from std_msgs.msg import String

from hexfft_bringup.gait.gait_manager_node import GaitManagerNode
from hexfft_interfaces import GaitCommand, GaitState, topics
from hexfft_interfaces.ros import ExecutorSet, create_publisher, create_subscription

pytestmark = pytest.mark.ros


@pytest.mark.parametrize('spinning', ['executor_set', 'single_executor'])
def test_a_standing_report_is_answered_before_the_next_update_tick(ros_context, executor,
                                                                    spinning):
    """Under ExecutorSet (as hexfft_bringup.run spins it) the report arrives in the inputs'
    own thread and must wake the update in another; with one executor, in the same one."""
    # One timer update every 1000 s: only the wake-up on the CPG's report can answer it.
    node = GaitManagerNode(context=ros_context, parameter_overrides=[
        Parameter('update_rate_hz', value=0.001), Parameter('planning_process', value=False),
        Parameter('plan_ahead', value=False)])
    peer = Node('gait_manager_test_peer', context=ros_context)
    commands = Collector()
    subscription = create_subscription(peer, topics.GAIT_COMMAND, commands)
    state_pub = create_publisher(peer, topics.GAIT_STATE)
    spinners = ExecutorSet(context=ros_context)
    if spinning == 'executor_set':
        spinners.add_node(node)
        spinners.add_node(peer)
        spinners.start()

        def wait(predicate):
            return wait_until(predicate, timeout_s=10.0)
    else:
        executor.add_node(node)
        executor.add_node(peer)

        def wait(predicate):
            return spin_until(executor, predicate, timeout_s=10.0)
    try:
        assert wait(lambda: subscription.get_publisher_count() >= 1)
        assert wait(lambda: state_pub.get_subscription_count() >= 1)
        assert not commands.messages  # no update has run yet

        state_pub.publish(String(data=GaitState.STANDING.value))
        assert wait(lambda: any(m.data == GaitCommand.PHOTOGRAPH.value
                                for m in commands.messages))
        assert node.manager.phase.value == 'photograph'
    finally:
        assert spinners.shutdown(timeout_sec=5.0)
        assert not spinners.errors
        executor.remove_node(node)
        executor.remove_node(peer)
        node.destroy_node()
        peer.destroy_node()


def test_parameters_are_described_checked_on_set_and_live_where_declared(ros_context,
                                                                         executor):
    from param_helpers import RemoteParameters, assert_refused

    node = GaitManagerNode(context=ros_context, parameter_overrides=[
        Parameter('update_rate_hz', value=50), Parameter('planning_process', value=False),
        Parameter('plan_ahead', value=False)])
    client = Node('gait_manager_param_client', context=ros_context)
    try:
        executor.add_node(node)
        executor.add_node(client)
        remote = RemoteParameters(executor, client, 'gait_manager')
        steps = remote.describe('total_steps')
        assert steps.read_only and steps.integer_range[0].from_value == 0
        assert_refused(remote.set('total_steps', -1), 'read-only')
        assert_refused(remote.set('update_rate_hz', 0.0), 'update_rate_hz', '> 0')
        assert node._timer.timer_period_ns == 20_000_000
        assert remote.set('update_rate_hz', 20.0).successful
        assert node._timer.timer_period_ns == 50_000_000
    finally:
        executor.remove_node(node)
        executor.remove_node(client)
        node.destroy_node()
        client.destroy_node()


def test_a_bad_override_fails_in_one_line(ros_context):
    with pytest.raises(ValueError, match='total_steps: must be >= 0') as info:
        GaitManagerNode(context=ros_context, parameter_overrides=[
            Parameter('total_steps', value=-1), Parameter('planning_process', value=False)])
    assert '\n' not in str(info.value)
