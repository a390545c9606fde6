"""fake_robot_node: the simulated HEXA on ROS topics (thin wrapper of the pure core).

Subscribes ``joint_commands``; steps :class:`hexfft_bringup.sim.fake_robot.FakeRobot` on a timer;
publishes ``joint_states`` (measured), ``body_pose`` (``world`` frame), ``footfalls`` (one
message per instant with touchdowns), ``camera/image_raw`` + ``camera/camera_info`` and,
optionally, ``/clock``.

Time
----
- ``publish_clock: false`` (default): the simulation follows this node's clock; each tick
  advances it by the clock time elapsed since the previous tick (at most ``max_catch_up_s``).
- ``publish_clock: true``: the node owns simulated time. Each tick of a steady wall timer
  advances the simulation by exactly ``update_period_s`` and publishes ``/clock``; the timer
  period is ``update_period_s / real_time_factor``, so a factor of 4 runs four times faster
  than real time (as fast as the machine allows). Every other node then runs with
  ``use_sim_time: true``; this node must not (it would wait for its own clock).

Run: ``python -m hexfft_bringup.sim.fake_robot_node --ros-args --params-file
config/fake_robot.yaml``
"""

import math
import sys

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg

from hexfft_bringup.sim.fake_robot_parameters import SCHEMA, robot_config
from hexfft_bringup.sim.simulation import build_simulation
from hexfft_interfaces import frames, topics
from hexfft_interfaces.command_sources import create_owned_subscription
from hexfft_interfaces.footfalls import footfalls_to_msg
from hexfft_interfaces.image import camera_info, numpy_to_image
from hexfft_interfaces.joints import JOINT_NAMES, array_from_joint_state, joint_state_from_array
from hexfft_interfaces.logs import ReasonLogger, describe_clamps
from hexfft_interfaces.parameters import ParameterError
from hexfft_interfaces.ros import create_publisher, run_node
from hexfft_interfaces.stamps import seconds_to_stamp

_PARAMETERS = SCHEMA.defaults()
"""name -> default (the schema's, as shipped in config/fake_robot.yaml)."""


class FakeRobotNode(Node):
    """Runs the fake robot core on ROS topics.

    Parameters (``fake_robot: ros__parameters:``, see ``config/fake_robot.yaml``) are
    validated at start; a bad value raises ValueError naming it.

    Attributes
    ----------
    simulation : hexfft_bringup.sim.simulation.Simulation
        The pure simulation (robot, camera, world); its ``robot`` holds the footfall log and
        the body path for summaries and plots.
    """

    node_name = 'fake_robot'
    SCHEMA = SCHEMA
    """This node's parameters (a subclass with another plant brings its own)."""

    def __init__(self, **kwargs):
        super().__init__(self.node_name, **kwargs)
        try:
            p = self.SCHEMA.declare(self)
        except ParameterError as exc:
            raise ValueError(str(exc)) from None
        try:
            self._configure(p)
        except (TypeError, ValueError, FileNotFoundError) as exc:
            raise ValueError(f'{self.node_name}: bad parameter: {exc}') from exc
        robot = self.simulation.robot

        self._joint_pub = create_publisher(self, topics.JOINT_STATES)
        self._pose_pub = create_publisher(self, topics.BODY_POSE)
        self._footfall_pub = create_publisher(self, topics.FOOTFALLS)
        self._image_pub = create_publisher(self, topics.CAMERA_IMAGE)
        self._info_pub = create_publisher(self, topics.CAMERA_INFO)
        self._clock_pub = create_publisher(self, topics.CLOCK) if self._publish_clock else None
        # Joint commands only while one node (the CPG) publishes them: a second publisher's
        # commands cannot be told apart, so the robot holds the last command until one is left.
        _, self.command_source = create_owned_subscription(self, topics.JOINT_COMMANDS,
                                                           self._on_joint_commands)

        self.commands_received = 0
        self.commands_rejected = 0
        self.frames_published = 0
        self._next_frame_s = 0.0
        if self._publish_clock:
            self._time_origin_s = 0.0
            self._last_clock_s = None
            wall = Clock(clock_type=ClockType.STEADY_TIME)
            self._timer = self.create_timer(self._update_period_s / self._real_time_factor,
                                            self._tick, clock=wall)
        else:
            self._time_origin_s = self._clock_now_s()
            self._last_clock_s = self._time_origin_s
            self._timer = self.create_timer(self._update_period_s, self._tick)
        self._publish_state()
        self.add_on_set_parameters_callback(self.SCHEMA.on_set_callback(apply=self._apply_parameter))
        world = robot.world
        self.get_logger().info(
            f'{self.node_name} ready: {world!r}; start body x {robot.body_position[0]:.4f} m; '
            f'physics {1.0 / robot.config.physics_dt_s:.0f} Hz, '
            + (f'owning /clock at {self._real_time_factor:g}x real time'
               if self._publish_clock else 'following the node clock')
            + (f', camera {self._camera_rate_hz:g} Hz '
               f'({"always" if self._camera_always else "when subscribed"})'
               if self._camera_enabled else ', camera off'))

    def _apply_parameter(self, name, value):
        """A live parameter changed (only ``camera_enabled``: ``ros2 param set``, a lost
        camera)."""
        if name == 'camera_enabled':
            self._camera_enabled = value
            self.get_logger().warning(f'camera {"enabled" if value else "disabled"} at run time')

    # ------------------------------------------------------------------ set-up
    def _configure(self, p):
        def positive(name):
            value = float(p[name])
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a finite number > 0, got {p[name]!r}')
            return value

        def override(name):
            value = float(p[name])
            if value == 0.0:
                return None
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be > 0, or 0 to keep the world file value')
            return value

        self._update_period_s = positive('update_period_s')
        self._max_catch_up_s = positive('max_catch_up_s')
        self._real_time_factor = positive('real_time_factor')
        self._camera_rate_hz = positive('camera_rate_hz')
        self._warn_period_s = positive('warn_period_s')
        self._log = ReasonLogger(self.get_logger(), self._warn_period_s)
        self._publish_clock = bool(p['publish_clock'])
        self._camera_enabled = bool(p['camera_enabled'])
        self._camera_always = bool(p['camera_always'])
        self._encoding = str(p['camera_encoding'])
        if self._encoding not in ('bgr8', 'rgb8'):
            raise ValueError(f"camera_encoding must be 'bgr8' or 'rgb8', got {self._encoding!r}")
        if not self._publish_clock and self._real_time_factor != 1.0:
            raise ValueError('real_time_factor other than 1 needs publish_clock: true (the node '
                             'must own simulated time to run faster or slower than real time)')
        if self._publish_clock and self.get_parameter('use_sim_time').value:
            raise ValueError('publish_clock: true with use_sim_time: true would make the node '
                             'wait for its own clock; leave use_sim_time false on the fake robot')
        holes = int(p['override_hole_count'])
        if holes < 0:
            raise ValueError(f'override_hole_count must be >= 1, or 0 to keep the world file '
                             f'field, got {holes}')
        seed = int(p['seed'])
        if seed < -1:
            raise ValueError(f'seed must be >= 0, or -1 for the world file seed, got {seed}')
        self.simulation = self._build_simulation(p, positive, dict(
            world_file=p['world_file'] or None, hexa_file=p['hexa_model_file'] or None,
            camera_file=p['camera_file'] or None,
            period_override_m=override('override_hole_period_m'),
            width_override_m=override('override_hole_width_m'),
            holes_override=holes or None,
            noise=bool(p['noise']), seed=None if seed == -1 else seed,
            initial_q=self._initial_q(p['initial_joint_positions'])))
        if self._update_period_s < self.simulation.robot.config.physics_dt_s:
            raise ValueError('update_period_s must be >= physics_dt_s')

    def _build_simulation(self, p, positive, files_and_world):
        """The simulation this node runs, from its parameters ``p``; ``positive(name)`` reads
        a parameter that must be > 0, ``files_and_world`` holds the keyword arguments of
        :func:`~hexfft_bringup.sim.simulation.build_simulation` shared by every plant."""
        return build_simulation(robot_config=robot_config(p), **files_and_world)

    @staticmethod
    def _initial_q(values):
        values = [float(v) for v in values]
        if values == [0.0] or not values:
            return None
        if len(values) != 18 or not all(math.isfinite(v) for v in values):
            raise ValueError('initial_joint_positions must be 18 finite joint angles (rad) in '
                             f'canonical order, or [0.0] for the standing posture; got {values}')
        return [values[i:i + 3] for i in range(0, 18, 3)]

    # ------------------------------------------------------------------ time
    def _clock_now_s(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def sim_time_s(self):
        """Simulated time (s) on the ROS time line this node stamps with."""
        return self._time_origin_s + self.simulation.robot.time_s

    def _stamp(self, seconds):
        return seconds_to_stamp(max(seconds, 0.0))

    # ------------------------------------------------------------------ callbacks
    def _on_joint_commands(self, msg):
        try:
            q = array_from_joint_state(msg)
            clipped = self.simulation.robot.set_command(q)
        except ValueError as exc:
            self.commands_rejected += 1
            self.get_logger().warning(f'ignoring joint_commands (holding the last command): '
                                      f'{exc}', throttle_duration_sec=self._warn_period_s)
            return
        self.commands_received += 1
        if clipped:
            self._log.warning('joint_commands beyond the joint limits were clipped: '
                              + describe_clamps(JOINT_NAMES, q, self._clipped(q)), key='clip')

    def _clipped(self, q):
        """``q`` (6, 3) rad clipped to the servos' limits, as the robot applies it."""
        servos = self.simulation.robot.servos
        return np.clip(q, servos.lower_rad, servos.upper_rad)

    def _tick(self):
        robot = self.simulation.robot
        if self._publish_clock:
            step = self._update_period_s
        else:
            now = self._clock_now_s()
            step = now - self._last_clock_s
            self._last_clock_s = now
            if step <= 0.0:
                return  # the clock stood still or jumped back (e.g. a replayed /clock)
            if step > self._max_catch_up_s:
                self.get_logger().warning(
                    f'simulation fell {step:.3f} s behind the clock; advancing '
                    f'{self._max_catch_up_s:.3f} s only',
                    throttle_duration_sec=self._warn_period_s)
                step = self._max_catch_up_s
        rows = robot.advance(step)
        if self._publish_clock:
            self._clock_pub.publish(ClockMsg(clock=self._stamp(self.sim_time_s())))
        if rows.shape[0]:
            rows[:, 0] += self._time_origin_s
            self._footfall_pub.publish(footfalls_to_msg(rows))
        self._publish_state()
        self._maybe_publish_camera()

    def _publish_state(self):
        robot = self.simulation.robot
        stamp = self._stamp(self.sim_time_s())
        self._joint_pub.publish(joint_state_from_array(
            robot.measured_joint_positions(), stamp=stamp, velocities=robot.joint_velocities))
        pose = topics.BODY_POSE.msg_type()
        pose.header.stamp = stamp
        pose.header.frame_id = frames.WORLD
        x, y, z = robot.body_position
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = x, y, z
        qx, qy, qz, qw = robot.body_quaternion
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = qx, qy, qz, qw
        self._pose_pub.publish(pose)

    def _maybe_publish_camera(self):
        if not self._camera_enabled:
            return
        robot = self.simulation.robot
        if robot.time_s + 1e-9 < self._next_frame_s:
            return
        self._next_frame_s = max(self._next_frame_s + 1.0 / self._camera_rate_hz,
                                 robot.time_s)
        wanted = (self._camera_always or self._image_pub.get_subscription_count() > 0
                  or self._info_pub.get_subscription_count() > 0)
        if not wanted:
            return
        stamp = self._stamp(self.sim_time_s())
        image = self.simulation.image()
        if self._encoding == 'rgb8':
            image = image[..., ::-1]
        cam = self.simulation.camera.intrinsics
        self._image_pub.publish(numpy_to_image(image, self._encoding, stamp=stamp,
                                               frame_id=frames.CAMERA_OPTICAL))
        self._info_pub.publish(camera_info(cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy,
                                           stamp=stamp, frame_id=frames.CAMERA_OPTICAL,
                                           distortion=cam.distortion))
        self.frames_published += 1


def main(args=None):
    return run_node(FakeRobotNode, args, config_errors=(ValueError,), multithreaded=False)


if __name__ == '__main__':
    sys.exit(main())
