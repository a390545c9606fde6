"""gait_manager_node records the feet of a pause from a joint measurement of that pause.

The CPG reports ``standing`` as it commands the pause; the robot's joint feedback lags it (its
servos, and through the HEXA bridge the link both ways). Through the bridge on a loaded machine
the latest measurement at the report showed the left-rear leg still in its swing, 26 mm behind
its touchdown; the planner took that for where the foot stood and the next step put it in a
hole (issue 25). These tests drive the node's callbacks directly, in the order the messages
come, without spinning.
"""

import numpy as np
import pytest
from rclpy.duration import Duration
from rclpy.parameter import Parameter

from hexfft_bringup.gait.gait_manager_node import GaitManagerNode
from hexfft_cpg.kinematics import standing_posture
from hexfft_interfaces.joints import joint_state_from_array

pytestmark = pytest.mark.ros

LEFT_REAR = 4


@pytest.fixture
def node(ros_context):
    node = GaitManagerNode(context=ros_context, parameter_overrides=[
        Parameter('update_rate_hz', value=0.001), Parameter('planning_process', value=False),
        Parameter('plan_ahead', value=False)])
    yield node
    node.destroy_node()


def _msg(q, node, dt_s=0.0):
    """JointState of ``q`` stamped ``dt_s`` from now on the node's clock."""
    stamp = node.get_clock().now() + Duration(nanoseconds=int(dt_s * 1e9))
    return joint_state_from_array(q, stamp=stamp.to_msg())


def _walk_then_pause(node, pause, moving_leg=LEFT_REAR, pause_dt_s=(-0.02, -0.01)):
    """The CPG's commands of the end of a step (one leg still moving each tick) and of the
    pause (repeated), stamped 10 ms apart up to the standing report, after the still
    photograph posture the step started from."""
    for dt_s in (-0.2, -0.19):
        node._on_joint_commands(_msg(pause + 0.3, node, dt_s))
    for k in range(5, 0, -1):
        q = pause.copy()
        q[moving_leg, 0] += 0.02 * k
        node._on_joint_commands(_msg(q, node, -0.01 * (k + 2)))
    for dt_s in pause_dt_s:
        node._on_joint_commands(_msg(pause, node, dt_s))


def _feet_x(node, q):
    return node._twin.model.forward_kinematics(q)[:, 0]


def test_the_feet_come_from_a_measurement_on_the_pause_not_the_latest_one(node):
    model = node._twin.model
    pause = standing_posture(model)
    in_swing = pause.copy()
    in_swing[LEFT_REAR, 0] += 0.15   # coxa still swinging forward (rad)
    in_swing[LEFT_REAR, 1] += 0.10   # foot still in the air
    assert abs(_feet_x(node, in_swing)[LEFT_REAR] - _feet_x(node, pause)[LEFT_REAR]) > 0.01

    node._on_joint_states(_msg(in_swing, node, -0.08))   # the latest at the report
    _walk_then_pause(node, pause)
    node._on_standing()
    landing = pause.copy()
    landing[LEFT_REAR, 1] += 0.03                    # the foot 0.03 rad from down
    node._on_joint_states(_msg(landing, node, 0.02))
    settled = pause + 0.002                          # within posture_tolerance_rad (0.01)
    node._on_joint_states(_msg(settled, node, 0.04))
    posture = pause.copy()
    posture[:, 1] += 0.2                             # on to the photograph posture
    node._on_joint_states(_msg(posture, node, 0.06))

    feet = node._planning._feet_x
    np.testing.assert_allclose(feet, _feet_x(node, settled), atol=1e-9)
    assert node.feet_records == {'measured': 1}


def test_without_a_measurement_on_the_pause_the_plan_takes_the_commanded_pause(node):
    model = node._twin.model
    pause = standing_posture(model)
    in_swing = pause.copy()
    in_swing[LEFT_REAR, 0] += 0.15
    node._on_joint_states(_msg(in_swing, node, -0.08))
    node._on_standing()                          # before the pause's commands are read
    _walk_then_pause(node, pause)
    node._on_joint_states(_msg(in_swing, node, 0.01))  # measured before it landed, read late
    posture = pause.copy()
    posture[:, 1] += 0.2
    node._on_joint_states(_msg(posture, node, 0.2))    # on to the posture unseen
    node._feet_for_plan()                        # what _plan does first
    np.testing.assert_allclose(node._planning._feet_x, _feet_x(node, pause), atol=1e-9)
    assert node.feet_records == {'command': 1}
    # Later measurements leave the recorded feet alone until the next standing report.
    node._on_joint_states(_msg(pause + 0.001, node, 0.3))
    np.testing.assert_allclose(node._planning._feet_x, _feet_x(node, pause), atol=1e-9)


def test_the_pause_is_found_when_its_first_command_is_stamped_after_the_report(node):
    """The CPG reports the tick it computes and publishes that command with the next tick."""
    pause = standing_posture(node._twin.model)
    node._on_standing()
    _walk_then_pause(node, pause, pause_dt_s=(0.01, 0.02, 0.03))
    node._on_joint_states(_msg(pause + 0.001, node, 0.05))
    np.testing.assert_allclose(node._planning._feet_x, _feet_x(node, pause + 0.001), atol=1e-9)
    assert node.feet_records == {'measured': 1}


def test_no_pause_among_the_commands_refuses_the_plan(node):
    pause = standing_posture(node._twin.model)
    node._on_joint_states(_msg(pause, node, -0.05))
    node._on_standing()
    for k in range(8):  # still walking, by the stamps, through the search
        q = pause.copy()
        q[LEFT_REAR, 0] += 0.02 * k
        node._on_joint_commands(_msg(q, node, -0.02 + 0.02 * k))
    with pytest.raises(ValueError, match='feet of the pause are not known'):
        node._feet_for_plan()
    assert node.feet_records == {'none': 1}
