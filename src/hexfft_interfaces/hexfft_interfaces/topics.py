"""Every hexfft topic: name, message type, QoS, units and meaning.

Names are relative, so ``--namespace`` (or ``ros2 run ... --ros-args -r __ns:=/hexa1``) moves
the whole graph; only ``/clock`` is absolute, as ROS defines it. Nodes import these specs and
never spell a topic name themselves (a test checks).
"""

import dataclasses

from geometry_msgs.msg import PoseArray, PoseStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64, Float64MultiArray, String, UInt32
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from . import frames, qos


@dataclasses.dataclass(frozen=True)
class TopicSpec:
    """One topic of the contract.

    Attributes
    ----------
    name : str
        Topic name, relative unless ROS defines it as global.
    msg_type : type
        The ROS message class.
    qos : rclpy.qos.QoSProfile
        Profile both ends use.
    units : str
        Units and frame of the payload.
    description : str
        What the topic carries and who publishes it.
    """

    name: str
    msg_type: type
    qos: object
    units: str
    description: str

    @property
    def type_name(self):
        """ROS type name, for example ``std_msgs/msg/Float64``."""
        module = self.msg_type.__module__.split('.')[0]
        return f'{module}/msg/{self.msg_type.__name__}'


CAMERA_IMAGE = TopicSpec(
    'camera/image_raw', Image, qos.SENSOR, 'pixels (bgr8, rgb8, mono8 ...)',
    'Camera frames from the robot (fake robot or HEXA bridge).')
CAMERA_INFO = TopicSpec(
    'camera/camera_info', CameraInfo, qos.SENSOR, 'pixels',
    'Intrinsics of the camera frames, same stamp as the image.')
HOLE_PERIOD = TopicSpec(
    'hole_period', Float64, qos.LATCHED, 'm',
    'Centre-to-centre distance of consecutive holes along the walking direction.')
HOLE_SPACING = TopicSpec(
    'hole_spacing', Float64, qos.LATCHED, 'm',
    'Clear ground between two holes (period minus hole width).')
HOLE_CONFIDENCE = TopicSpec(
    'hole_period/confidence', Float64, qos.LATCHED, '0..1',
    'Confidence of the latest period estimate.')
HOLES = TopicSpec(
    'holes', PoseArray, qos.LATCHED, f'm, frame {frames.BASE_FOOTPRINT}',
    'Hole centre lines (position = centre, orientation along the line), stamped with the '
    'source image time.')
PERCEPTION_DEBUG_IMAGE = TopicSpec(
    'perception/debug_image', Image, qos.SENSOR, 'pixels (bgr8)',
    "Cropped bird's-eye view with the detected holes and period drawn; only when subscribed.")
PERCEPTION_STATUS = TopicSpec(
    'perception/status', String, qos.LATCHED, 'JSON object',
    'Perception diagnostics: frames received, processed and published, and frames not '
    'published with the reason (taken out of the settled photograph posture, no estimate, '
    'low confidence, errors).')
STEP_LENGTH = TopicSpec(
    'step_length', Float64, qos.COMMAND, 'm',
    'Requested body advance per gait cycle (= touchdown-to-touchdown foot displacement).')
STROKE_OFFSETS = TopicSpec(
    'stroke_offsets', Float64MultiArray, qos.COMMAND, 'm, 6 values in canonical leg order',
    "Shift of each leg's stroke centre along the heading (+ forward), so each foot lands in "
    'a gap; applied during that leg\'s swing.')
STEP_TURN = TopicSpec(
    'step_turn', Float64, qos.COMMAND, 'rad per gait cycle, + counter-clockwise',
    'Requested body yaw per step, to hold the heading square to the hole rows: the legs on '
    'the outside of the turn stride further; applied during each leg\'s swing.')
GAIT_COMMAND = TopicSpec(
    'gait_command', String, qos.COMMAND, 'walk [N], stop, photograph, stand, hold',
    'Command to the CPG node.')
GAIT_STATE = TopicSpec(
    'gait_state', String, qos.LATCHED,
    'standing, walking, to_photograph, photograph, from_photograph, stopped',
    'State of the CPG node.')
STEP_COUNT = TopicSpec(
    'step_count', UInt32, qos.LATCHED, 'steps',
    'Completed gait cycles since the CPG node started.')
CPG_STATUS = TopicSpec(
    'cpg/status', String, qos.LATCHED, 'JSON object',
    'CPG diagnostics: the stroke in effect (step length, a, offsets, turn; published again '
    'each time one is applied, and the gait manager sends `walk` only once it reports the '
    'planned one), feasible range, overruns, clamp counts.')
JOINT_COMMANDS = TopicSpec(
    'joint_commands', JointState, qos.JOINT_COMMAND_STREAM, 'rad, 18 joints, 100 Hz',
    'Commanded joint angles from the CPG node.')
JOINT_STATES = TopicSpec(
    'joint_states', JointState, qos.COMMAND, 'rad, 18 joints',
    'Measured joint angles from the robot.')
POSITION_COMMANDS = TopicSpec(
    'forward_position_controller/commands', Float64MultiArray, qos.COMMAND,
    'rad, 100 Hz', 'joint_relay_node output position.')
JOINT_TRAJECTORY = TopicSpec(
    'joint_trajectory_controller/joint_trajectory', JointTrajectory, qos.COMMAND,
    'rad, s', 'joint_relay_node output trajectory.')
FOOTFALLS = TopicSpec(
    'footfalls', Float64MultiArray, qos.EVENTS,
    f'rows of (t_s, leg, x_m, y_m, z_m, in_hole, margin_m), frame {frames.WORLD}',
    'Every touchdown: where, and whether the foot is on solid ground or in a hole.')
BODY_POSE = TopicSpec(
    'body_pose', PoseStamped, qos.COMMAND, f'm, rad, frame {frames.WORLD}',
    'Pose of base_link in the world (fake robot ground truth).')
MARKERS = TopicSpec(
    'markers', MarkerArray, qos.LATCHED, f'm, frame {frames.WORLD}',
    'The walk for RViz and Foxglove: measured holes, footfalls (green safe, red in a hole) '
    'and the body path, one list marker each (markers_node, fake robot).')
PLANNED_TOUCHDOWNS = TopicSpec(
    'gait_manager/planned_touchdowns', PoseArray, qos.LATCHED, f'm, {frames.BASE_FOOTPRINT}',
    "Each plan's six touchdowns.")
GAIT_MANAGER_STATE = TopicSpec(
    'gait_manager/state', String, qos.LATCHED, 'state name and reason',
    'State of the gait manager; says why it stopped.')
LINK_STATE = TopicSpec(
    'robot/link_state', String, qos.LATCHED, 'up, down, connecting, held',
    'State of the link to the robot (HEXA bridge; held: up, but the robot holds until a walk, '
    'stand or photograph); the gait manager stops on anything but up.')
CLOCK = TopicSpec(
    '/clock', Clock, qos.CLOCK, 's',
    'Simulated time from the fake robot when use_sim_time is on.')

TOPICS = (
    CAMERA_IMAGE, CAMERA_INFO, HOLE_PERIOD, HOLE_SPACING, HOLE_CONFIDENCE, HOLES,
    PERCEPTION_DEBUG_IMAGE, PERCEPTION_STATUS, STEP_LENGTH, STROKE_OFFSETS, STEP_TURN,
    GAIT_COMMAND, GAIT_STATE, STEP_COUNT, CPG_STATUS,
    JOINT_COMMANDS, JOINT_STATES, POSITION_COMMANDS, JOINT_TRAJECTORY, FOOTFALLS, BODY_POSE,
    MARKERS, PLANNED_TOUCHDOWNS,
    GAIT_MANAGER_STATE, LINK_STATE, CLOCK,
)
"""All topics of the contract, in the order of the README table."""


def topic_table_markdown():
    """The README's topic table, generated from :data:`TOPICS` (a test keeps them equal)."""
    lines = ['| topic | type | QoS | units | meaning |', '|---|---|---|---|---|']
    for spec in TOPICS:
        lines.append(f'| `{spec.name}` | `{spec.type_name}` | {qos.describe(spec.qos)} | '
                     f'{spec.units} | {spec.description} |')
    return '\n'.join(lines)
