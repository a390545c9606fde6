"""joint_relay_node: ``joint_commands`` -> a ros2_control forward position controller.

Each ``joint_commands`` JointState (18 joints, any name order, rad) becomes one
``std_msgs/Float64MultiArray`` on ``forward_position_controller/commands`` in the controller's
joint order (:class:`hexfft_bringup.controller_map.ControllerJointMap`), so the relay runs at
the CPG's rate (100 Hz). Remap the output for another controller name
(``-r forward_position_controller/commands:=/my_controller/commands``).

Parameters: ``joints`` (the controller's joint names in its order; default the hexfft names),
``source_joints`` (the hexfft joint each follows; default ``joints``), ``signs`` (+-1 each),
``offsets_rad``.
"""

import sys

from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from hexfft_interfaces import topics
from hexfft_interfaces.joints import JOINT_NAMES, array_from_joint_state
from hexfft_interfaces.ros import create_publisher, create_subscription, run_node

from .controller_map import ControllerJointMap


class RelayConfigError(ValueError):
    """A parameter of joint_relay_node is invalid; the message says which and how to fix it."""


class JointRelayNode(Node):
    """Relays the CPG's joint commands to a forward position controller."""

    def __init__(self, **kwargs):
        super().__init__('joint_relay', **kwargs)

        def describe(text, kind):
            return ParameterDescriptor(description=text, type=kind)

        self.declare_parameter('joints', list(JOINT_NAMES), describe(
            "the controller's joint names, in its order", ParameterType.PARAMETER_STRING_ARRAY))
        self.declare_parameter('source_joints', [''], describe(
            'the hexfft joint each controller joint follows ([""]: the same names)',
            ParameterType.PARAMETER_STRING_ARRAY))
        self.declare_parameter('signs', [0.0], describe(
            '+1 or -1 per controller joint ([0.0]: all +1)',
            ParameterType.PARAMETER_DOUBLE_ARRAY))
        self.declare_parameter('offsets_rad', [0.0], describe(
            "controller zero minus hexfft zero per joint (rad; [0.0]: none)",
            ParameterType.PARAMETER_DOUBLE_ARRAY))
        value = {name: list(self.get_parameter(name).value) for name in (
            'joints', 'source_joints', 'signs', 'offsets_rad')}
        if value['source_joints'] == ['']:
            value['source_joints'] = []
        for name in ('signs', 'offsets_rad'):
            if value[name] == [0.0]:
                value[name] = []
        try:
            self.map = ControllerJointMap(value['joints'], value['source_joints'],
                                          value['signs'], value['offsets_rad'])
        except ValueError as exc:
            raise RelayConfigError(f'joint_relay parameters: {exc}') from None
        self.relayed = 0
        self._pub = create_publisher(self, topics.POSITION_COMMANDS)
        create_subscription(self, topics.JOINT_COMMANDS, self._on_command)
        self.get_logger().info(f'relaying joint_commands to {self._pub.topic_name} for '
                               f'{len(self.map.joints)} joints: {", ".join(self.map.joints)}')

    def _on_command(self, msg):
        try:
            q = array_from_joint_state(msg)
        except ValueError as exc:
            self.get_logger().warning(f'joint command not relayed: {exc}',
                                      throttle_duration_sec=2.0)
            return
        self._pub.publish(Float64MultiArray(data=self.map.command(q).tolist()))
        self.relayed += 1


def main(args=None):
    return run_node(JointRelayNode, args, config_errors=(RelayConfigError,))


if __name__ == '__main__':
    sys.exit(main())
