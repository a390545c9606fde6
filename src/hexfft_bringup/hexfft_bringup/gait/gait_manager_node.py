"""gait_manager_node: sequences photograph, estimate, step length and walk (thin ROS wrapper).

All decisions are in :mod:`hexfft_bringup.gait.gait_manager`; this node converts messages at the
boundary, feeds the core with robot time (``use_sim_time`` aware) and publishes its actions.

Trust: the CPG's and perception's topics are read only while one node publishes each
(:mod:`hexfft_interfaces.command_sources`), and every update looks at the ROS graph: a second
publisher on a topic the manager commands (``gait_command``, ``step_length``,
``stroke_offsets``, ``step_turn``) or reads from the CPG or perception, or on
``joint_commands``, stops the robot, naming the publishers. Perception's ``holes``,
``hole_period``, ``hole_spacing`` and ``hole_confidence`` are put back together per frame and
cross-checked (:mod:`hexfft_bringup.gait.estimate_check`) before the core sees an estimate.
"""

import collections
import json
import math
import sys
import threading

import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from std_msgs.msg import Float64, Float64MultiArray, String

from hexfft_bringup.gait.estimate_check import FrameMeasurements
from hexfft_bringup.gait.gait_manager import GaitManager
from hexfft_bringup.gait.gait_manager_parameters import SCHEMA
from hexfft_bringup.gait.hole_map import HolesObservation
from hexfft_bringup.gait.manager_types import Phase, state_line_phase
from hexfft_bringup.gait.pause_feet import PauseFeet
from hexfft_bringup.gait.planning_process import PlanningProcess
from hexfft_bringup.gait.step_planning import (
    build_planner,
    build_twin,
    describe_plan,
    manager_config,
)
from hexfft_interfaces import topics
from hexfft_interfaces.command_sources import OWNERS, create_owned_subscription, publisher_names
from hexfft_interfaces.holes import holes_to_pose_array, pose_array_to_holes
from hexfft_interfaces.joints import array_from_joint_state
from hexfft_interfaces.parameters import ParameterError
from hexfft_interfaces.ros import create_publisher, create_subscription, run_node
from hexfft_interfaces.stamps import stamp_to_seconds


def planned_touchdowns_xy(plan, feet_y):
    """A plan's six touchdowns in the ``base_footprint`` of its pause.

    Parameters
    ----------
    plan : hexfft_bringup.gait.footfall_planner.Plan
        Its ``touchdowns_x_m`` are in the rows' coordinate ``x - y tan(heading)``.
    feet_y : array_like, shape (6,)
        Where the feet stand across the walk (m); the planner predicts x only, and a foot
        steps along its line.

    Returns
    -------
    numpy.ndarray, shape (6, 2)
        (x, y) per leg, canonical order (m).
    """
    y = np.asarray(feet_y, dtype=float).reshape(6)
    x = np.asarray(plan.touchdowns_x_m, dtype=float).reshape(6)
    if plan.heading_rad is not None:
        x = x + y * math.tan(plan.heading_rad)
    return np.column_stack([x, y])


_NAME_TRIES = 200
"""Updates that may look up the name of a second publisher discovery had not named at the stop
(a few seconds at the default rate)."""


class GaitManagerNode(Node):
    """Runs :class:`GaitManager` on ROS topics.

    Parameters (``gait_manager: ros__parameters:``) are those of :class:`ManagerConfig` and
    :class:`PlannerConfig`; ``open_loop_step_m > 0`` walks the paper's open-loop baseline
    (fixed step, no photographs).
    """

    def __init__(self, **kwargs):
        super().__init__('gait_manager', **kwargs)
        try:
            p = SCHEMA.declare(self)
        except ParameterError as exc:
            raise ValueError(str(exc)) from None
        try:
            self._twin = build_twin(p)
            self._config = manager_config(p, self._twin)
            planning = build_planner(p, self._twin)
            rate = p['update_rate_hz']
            timeout = p['planning_timeout_s']
        except (TypeError, ValueError) as exc:
            raise ValueError(f'gait_manager: bad parameter: {exc}') from exc
        # Validated above in this process; the child builds the same planner from ``p``.
        self._planning = PlanningProcess(p, timeout) if p['planning_process'] else planning
        self.manager = GaitManager(self._config, self._plan,
                                   on_standing=self._on_standing,
                                   plan_ahead=self._plan_ahead if p['plan_ahead'] else None,
                                   planner_ready=getattr(self._planning, 'poll_ready', None))

        self._command_pub = create_publisher(self, topics.GAIT_COMMAND)
        self._step_pub = create_publisher(self, topics.STEP_LENGTH)
        self._offsets_pub = create_publisher(self, topics.STROKE_OFFSETS)
        self._turn_pub = create_publisher(self, topics.STEP_TURN)
        self._state_pub = create_publisher(self, topics.GAIT_MANAGER_STATE)
        self._touchdowns_pub = create_publisher(self, topics.PLANNED_TOUCHDOWNS)
        self._joints = None           # the latest measured joints (6, 3) rad
        self._standing_feet_y = None  # where the feet stood at the last pause (6,) m
        self._standing_stamp = None
        # The feet are recorded from a joint measurement of the pause itself (pause_feet); the
        # lock guards it against the inputs' thread.
        self._feet_lock = threading.Lock()
        self._pause_feet = PauseFeet(self._config.posture_tolerance_rad,
                                     self._config.settle_time_s)
        self._latest = {'holes': None, 'command': None, 'estimate': None}
        self._frames = FrameMeasurements()
        # Inputs run in their own callback group (their own thread under ExecutorSet) and only
        # hand events over, stamped on arrival: a planning step that takes a while in the timer
        # then delays no input, and the silence watchdogs see when frames really arrived.
        self._events = collections.deque()
        inputs = MutuallyExclusiveCallbackGroup()
        # Topics whose publishers every update counts: those it publishes, and those it reads
        # from one owner (the subscription's matched writers).
        self._watched = [(spec.name, None) for spec in (
            topics.GAIT_COMMAND, topics.STEP_LENGTH, topics.STROKE_OFFSETS, topics.STEP_TURN)]
        self._foreign_reported = {}   # topic -> (reason, a publisher unnamed, count)
        self._name_tries = 0
        for spec, callback in ((topics.GAIT_STATE, self._on_gait_state),
                               (topics.STEP_COUNT, self._on_step_count),
                               (topics.JOINT_STATES, self._on_joint_states),
                               (topics.JOINT_COMMANDS, self._on_joint_commands),
                               (topics.HOLES, self._on_holes),
                               (topics.HOLE_SPACING, self._on_spacing),
                               (topics.HOLE_CONFIDENCE, self._on_confidence),
                               (topics.HOLE_PERIOD, self._on_period),
                               (topics.LINK_STATE, self._on_link_state),
                               (topics.CPG_STATUS, self._on_cpg_status)):
            if spec.name in OWNERS:
                subscription, _ = create_owned_subscription(self, spec, callback,
                                                            callback_group=inputs)
                self._watched.append((spec.name, subscription))
            else:
                subscription = create_subscription(self, spec, callback, callback_group=inputs)
                if spec is topics.JOINT_COMMANDS:
                    self._watched.append((spec.name, subscription))
        # The camera watchdog is fed by the frames themselves, serialized (never decoded): a
        # camera_info from anyone else must not hide a dead camera.
        create_subscription(self, topics.CAMERA_IMAGE, self._on_camera_frame,
                            callback_group=inputs, raw=True)
        updates = MutuallyExclusiveCallbackGroup()
        self._timer = self.create_timer(1.0 / rate, self._tick, callback_group=updates)
        # The inputs that move a pause on (the CPG standing or reporting a stroke, an estimate)
        # wake the update at once: waiting for the next tick added up to 1/update_rate_hz to
        # each of the pause's hand-overs. Same group as the timer, so updates never overlap.
        self._wake = self.create_guard_condition(self._tick, callback_group=updates)
        self.add_on_set_parameters_callback(SCHEMA.on_set_callback(apply=self._apply_parameter))
        low, high = self._config.feasible_period_m
        self.get_logger().info('gait manager ready: ' + (
            f'open loop, fixed step {self._config.open_loop_step_m:.3f} m'
            if self._config.open_loop_step_m else
            f'closed loop, hole periods {low:.3f}-{high:.3f} m; {planning.limits_loaded}'))

    def _apply_parameter(self, name, value):
        """A live parameter changed (``update_rate_hz``: the update timer's period)."""
        if name == 'update_rate_hz':
            self._timer.timer_period_ns = round(1e9 / value)
        self.get_logger().info(f'parameter {name} set to {value!r}')

    # ------------------------------------------------------------------ planning
    def _on_standing(self):
        """The CPG reports the robot standing before a photograph (or a blind step): the feet
        are recorded from a joint measurement on the pause (:mod:`.pause_feet`), not from the
        latest one, which can show the step's last leg still in its swing. The time of the
        report goes with the feet: the plan's base_footprint is the one they were recorded in.
        """
        with self._feet_lock:
            self._standing_stamp = self.get_clock().now().to_msg()
            self._pause_feet.on_standing(stamp_to_seconds(self._standing_stamp))

    @property
    def feet_records(self):
        """collections.Counter: how the feet of each pause were recorded
        (:attr:`.pause_feet.PauseFeet.records`)."""
        return self._pause_feet.records

    def _record_feet(self, q):
        """The planner's feet and the touchdowns' y from joints ``q`` (with the lock held)."""
        latest = self._joints
        self._planning.set_joints(q)
        self._planning.record_feet()
        if latest is not None:
            self._planning.set_joints(latest)
        self._standing_feet_y = self._twin.model.forward_kinematics(q)[:, 1]

    def _feet_for_plan(self):
        """Before a plan: feet still waiting for a measurement on the pause are the pause the
        CPG commanded, said once per pause; ValueError (the manager stops, no safe step) when
        no pause is found (:meth:`.pause_feet.PauseFeet.for_plan`)."""
        with self._feet_lock:
            q = self._pause_feet.for_plan()
            if q is None:
                return
            self._record_feet(q)
        self.get_logger().info('feet recorded from the commanded pause: no joint measurement on '
                               'it came in before the plan')

    def _publish_touchdowns(self, plan):
        if self._standing_feet_y is None:
            return
        xy = planned_touchdowns_xy(plan, self._standing_feet_y)
        self._touchdowns_pub.publish(holes_to_pose_array(
            xy[:, 0], xy[:, 1], line_yaw=0.0, stamp=self._standing_stamp))

    def _plan(self, period, spacing, holes, blind=False, hint=None):
        self._feet_for_plan()
        plan = self._planning.plan(period, spacing, holes, blind=blind, hint=hint)
        self._publish_touchdowns(plan)
        taken = '' if plan.from_hint is None else ' (the plan made ahead holds)' \
            if plan.from_hint == 0 else ' (an alternative made ahead holds)'
        self.get_logger().info(describe_plan(plan, self._planning.map_drift_m) + taken)
        return plan

    def _plan_ahead(self, period, spacing):
        with self._feet_lock:
            if self._pause_feet.pending:
                # Right after the standing report no measurement is on the pause yet: plan
                # from the commanded one (ValueError, no pause seen yet: no plan ahead).
                self._record_feet(self._pause_feet.commanded())
        plan = self._planning.plan_ahead(period, spacing)
        self.get_logger().debug('planned ahead: ' + describe_plan(plan, 0.0))
        return plan

    # ------------------------------------------------------------------ boundary
    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _post(self, method, *args):
        """Hand an observation to the timer thread (deque appends are thread-safe)."""
        self._events.append((method, args))

    def _on_gait_state(self, msg):
        self._post(self.manager.on_gait_state, msg.data, self._now())
        self._wake.trigger()

    def _on_step_count(self, msg):
        self._post(self.manager.on_step_count, msg.data, self._now())

    def _on_camera_frame(self, _serialized):
        self._post(self.manager.on_camera_frame, self._now())

    def _on_joint_commands(self, msg):
        self._latest['command'] = msg  # converted only while a photograph needs it
        with self._feet_lock:
            self._pause_feet.on_command(stamp_to_seconds(msg.header.stamp), msg.position,
                                        lambda: array_from_joint_state(msg))

    def _on_joint_states(self, msg):
        try:
            q = array_from_joint_state(msg)
        except ValueError as exc:
            self.get_logger().warning(f'ignoring joint_states: {exc}', throttle_duration_sec=2.0)
            return
        now = self._now()
        self._post(self.manager.on_robot_alive, now)
        self._joints = q
        with self._feet_lock:
            self._planning.set_joints(q)
            measured = self._pause_feet.on_measurement(q, stamp_to_seconds(msg.header.stamp)
                                                       or now)
            if measured is not None:
                self._record_feet(measured)
        command = self._latest['command']
        if command is not None and self.manager.phase in (Phase.PHOTOGRAPH, Phase.ESTIMATE):
            # How far the robot's joints are from the posture the CPG commands: frames count
            # only once they are there (the CPG reports the posture as it commands it).
            try:
                error = float(np.max(np.abs(q - array_from_joint_state(command))))
            except ValueError:
                return
            stamp = stamp_to_seconds(msg.header.stamp) or now
            self._post(self.manager.on_posture_error, error, stamp)

    def _on_holes(self, msg):
        centres, yaw = pose_array_to_holes(msg)
        self._latest['holes'] = HolesObservation(
            centres_x=centres[:, 0].copy(), stamp_s=stamp_to_seconds(msg.header.stamp),
            centres_y=centres[:, 1].copy(),
            line_yaw_rad=float(np.median(yaw)) if len(yaw) else None)
        self._frames.on_holes(self._latest['holes'])
        self._post(self.manager.on_holes, self._latest['holes'])

    def _on_spacing(self, msg):
        self._on_frame_value('spacing', msg.data)

    def _on_confidence(self, msg):
        self._on_frame_value('confidence', msg.data)

    def _on_period(self, msg):
        self._on_frame_value('period', msg.data)

    def _on_frame_value(self, kind, value):
        """One of a frame's period, spacing and confidence; the estimate once all are in and
        consistent with the frame's holes (:class:`FrameMeasurements`)."""
        accepted = self.manager.accepted_periods
        previous = self._latest['estimate']
        estimate, refusal = self._frames.on_value(
            kind, value, field_period_m=accepted[-1] if accepted else None,
            previous_m=previous.period_m if previous is not None else None)
        if refusal is not None:
            reason, stamp = refusal
            self.get_logger().warning(reason, throttle_duration_sec=2.0)
            self._post(self.manager.on_estimate_refused, reason, stamp)
            self._wake.trigger()
        if estimate is not None:
            self._latest['estimate'] = estimate
            self._post(self.manager.on_estimate, estimate)
            self._wake.trigger()

    def _on_cpg_status(self, msg):
        try:
            status = json.loads(msg.data)
            stroke = (float(status['step_length_m']),
                      [float(o) for o in status['stroke_offsets_m']],
                      float(status['turn_rad']))
            if len(stroke[1]) != 6:
                raise ValueError(f'{len(stroke[1])} stroke offsets, expected 6')
        except (TypeError, ValueError, KeyError) as exc:
            self.get_logger().warning(f'ignoring cpg/status without a stroke: {exc!r}',
                                      throttle_duration_sec=5.0)
            return
        self._post(self.manager.on_stroke_applied, *stroke, self._now())
        self._wake.trigger()

    def _on_link_state(self, msg):
        self._post(self.manager.on_link_state, msg.data == 'up', self._now(), msg.data)

    def _check_publishers(self):
        """A second publisher on a watched topic: the core stops the robot (said once). A
        publisher whose node discovery has not named yet is named in the reason later."""
        for name, subscription in self._watched:
            reported = self._foreign_reported.get(name)
            if reported is not None:
                if reported[1] and self._name_tries < _NAME_TRIES:
                    self._name_tries += 1
                    reason, unnamed = self._foreign_reason(name, subscription, reported[2])
                    if not unnamed:
                        self.manager.amend_reason(reported[0], reason, self._now())
                        self._foreign_reported[name] = (reason, False, reported[2])
                continue
            if self.finished:
                continue
            count = (self.count_publishers(name) if subscription is None
                     else subscription.get_publisher_count())
            if count <= 1:
                continue
            reason, unnamed = self._foreign_reason(name, subscription, count)
            self._foreign_reported[name] = (reason, unnamed, count)
            self.manager.on_foreign_publisher(reason, self._now())

    def _foreign_reason(self, name, subscription, count):
        names = sorted(publisher_names(self, name))
        owner = 'the gait manager' if subscription is None else OWNERS.get(name, 'the CPG')
        unnamed = len(names) < count or any(n.startswith('a node not named') for n in names)
        return (f'{count} publishers on {name} ({", ".join(names)}), which only {owner} '
                'publishes'), unnamed

    def _tick(self):
        while self._events:
            method, args = self._events.popleft()
            method(*args)
        self._check_publishers()
        for action in self.manager.update(self._now()):
            if action.kind == 'gait_command':
                self._command_pub.publish(String(data=action.value))
            elif action.kind == 'step_length':
                self._step_pub.publish(Float64(data=float(action.value)))
            elif action.kind == 'stroke_offsets':
                self._offsets_pub.publish(Float64MultiArray(data=list(action.value)))
            elif action.kind == 'turn':
                self._turn_pub.publish(Float64(data=float(action.value)))
            elif action.kind == 'state':
                self._state_pub.publish(String(data=action.value))
                # One call site per severity: rclpy refuses to change it at a call site. The
                # line's own phase decides (an update that plans and then stops also reports
                # the planning it entered first).
                if state_line_phase(action.value) is Phase.STOPPED:
                    self.get_logger().warning(action.value)
                else:
                    self.get_logger().info(action.value)

    def stop_planning(self, timeout_s=5.0):
        """End the planning child process, if any (idempotent; no ROS call)."""
        if isinstance(self._planning, PlanningProcess):
            self._planning.close(timeout_s=timeout_s)

    def destroy_node(self):
        self.stop_planning()
        return super().destroy_node()

    @property
    def finished(self):
        """True once the manager is DONE or STOPPED."""
        return self.manager.phase in (Phase.DONE, Phase.STOPPED)


def main(args=None):
    return run_node(GaitManagerNode, args, config_errors=(ValueError,), multithreaded=True)


if __name__ == '__main__':
    sys.exit(main())
