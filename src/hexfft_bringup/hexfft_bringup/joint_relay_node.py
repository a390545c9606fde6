"""joint_relay_node: ``joint_commands`` -> a ros2_control position or trajectory controller.

Each ``joint_commands`` JointState (18 joints, any name order, rad) becomes one message in the
controller's joint order (:class:`hexfft_bringup.controller_map.ControllerJointMap`), so the
relay runs at the CPG's rate (100 Hz):

- ``output: position``: a ``std_msgs/Float64MultiArray`` on
  ``forward_position_controller/commands``, for a ``forward_command_controller``
  (``position_controllers/JointGroupPositionController``);
- ``output: trajectory``: a ``trajectory_msgs/JointTrajectory`` of one point on
  ``joint_trajectory_controller/joint_trajectory``, for a ``joint_trajectory_controller``: the
  point's ``time_from_start`` is ``time_from_start_s`` (one CPG tick, or more to look ahead),
  the header stamp is zero (the controller starts it on receipt, replacing the last one).

Joint commands are relayed only while one node publishes them (the CPG): with a second
publisher on ``joint_commands`` nothing is relayed, so the controller holds its last command,
until one is left (:mod:`hexfft_interfaces.command_sources`, logged once each way).

Remap the output for another controller name
(``-r forward_position_controller/commands:=/my_controller/commands``).

Parameters: :mod:`hexfft_bringup.joint_relay_parameters` (shipped in
``config/joint_relay.yaml``, listed in ``docs/parameters.md``, all applied at start):
``output``, ``time_from_start_s``, and the joint map: either ``robot_file`` (one YAML,
:func:`hexfft_bringup.controller_map.load_robot_file`) or ``joints`` (the controller's joint
names in its order; default the hexfft names), ``source_joints`` (the hexfft joint each
follows; default ``joints``), ``signs`` (+-1 each), ``offsets_rad``.
"""

import pathlib
import sys

from builtin_interfaces.msg import Duration
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hexfft_interfaces import topics
from hexfft_interfaces.command_sources import create_owned_subscription
from hexfft_interfaces.config import config_path
from hexfft_interfaces.joints import array_from_joint_state
from hexfft_interfaces.logs import ReasonLogger
from hexfft_interfaces.parameters import ParameterError
from hexfft_interfaces.ros import create_publisher, run_node

from .controller_map import ControllerJointMap, load_robot_file
from .joint_relay_parameters import SCHEMA

_MAP_PARAMETERS = ('joints', 'source_joints', 'signs', 'offsets_rad')


class RelayConfigError(ValueError):
    """A parameter of joint_relay_node is invalid; the message says which and how to fix it."""


def _resolve_robot_file(name):
    """A path as given, or else a file of hexfft's ``config/`` by that name."""
    path = pathlib.Path(name)
    if path.is_file() or path.parent != pathlib.Path('.'):
        return path
    try:
        return config_path(name)
    except ValueError:
        return path  # load_robot_file names the missing file


def duration_from_seconds(seconds):
    """``builtin_interfaces/Duration`` of ``seconds`` (>= 0)."""
    nanoseconds = round(seconds * 1e9)
    return Duration(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


class JointRelayNode(Node):
    """Relays the CPG's joint commands to a ros2_control controller."""

    def __init__(self, **kwargs):
        super().__init__('joint_relay', **kwargs)
        self._log = ReasonLogger(self.get_logger(), 2.0)
        try:
            values = SCHEMA.declare(self)
        except ParameterError as exc:
            raise RelayConfigError(str(exc)) from None
        self.add_on_set_parameters_callback(SCHEMA.on_set_callback())
        self.output = values['output']
        lookahead = values['time_from_start_s']
        self.time_from_start = duration_from_seconds(lookahead)
        self.map = self._joint_map(values)
        self.relayed = 0
        if self.output == 'position':
            self._pub = create_publisher(self, topics.POSITION_COMMANDS)
        else:
            self._pub = create_publisher(self, topics.JOINT_TRAJECTORY)
        # Relayed only while the CPG is the one publisher (hexfft_interfaces.command_sources):
        # otherwise nothing is relayed and the controller holds its last command.
        _, self.command_source = create_owned_subscription(self, topics.JOINT_COMMANDS,
                                                           self._on_command)
        self.get_logger().info(f'relaying joint_commands to {self._pub.topic_name} '
                               f'({self.output}) for {len(self.map.joints)} joints: '
                               f'{", ".join(self.map.joints)}')

    @staticmethod
    def _joint_map(values):
        value = {name: list(values[name]) for name in _MAP_PARAMETERS}
        defaults = SCHEMA.defaults()
        robot_file = values['robot_file']
        if robot_file:
            overridden = [name for name in _MAP_PARAMETERS if value[name] != defaults[name]]
            if overridden:
                raise RelayConfigError(
                    f'joint_relay parameters: robot_file is set, so leave {overridden} unset '
                    '(the robot file defines the joint map)')
            try:
                return load_robot_file(_resolve_robot_file(robot_file))
            except ValueError as exc:
                raise RelayConfigError(f'joint_relay parameters: {exc}') from None
        if value['source_joints'] == ['']:
            value['source_joints'] = []
        for name in ('signs', 'offsets_rad'):
            if value[name] == [0.0]:
                value[name] = []
        try:
            return ControllerJointMap(value['joints'], value['source_joints'],
                                      value['signs'], value['offsets_rad'])
        except ValueError as exc:
            raise RelayConfigError(f'joint_relay parameters: {exc}') from None

    def _on_command(self, msg):
        try:
            q = array_from_joint_state(msg)
        except ValueError as exc:
            self._log.warning(f'joint command not relayed: {exc}')
            return
        positions = self.map.command(q).tolist()
        if self.output == 'position':
            self._pub.publish(Float64MultiArray(data=positions))
        else:
            trajectory = JointTrajectory(joint_names=list(self.map.joints))
            trajectory.points = [JointTrajectoryPoint(positions=positions,
                                                      time_from_start=self.time_from_start)]
            self._pub.publish(trajectory)
        self.relayed += 1


def main(args=None):
    return run_node(JointRelayNode, args, config_errors=(RelayConfigError,))


if __name__ == '__main__':
    sys.exit(main())
