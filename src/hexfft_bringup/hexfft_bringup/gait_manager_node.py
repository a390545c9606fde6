"""gait_manager_node: sequences photograph, estimate, step length and walk (thin ROS wrapper).

All decisions are in :mod:`hexfft_bringup.gait_manager`; this node converts messages at the
boundary, feeds the core with robot time (``use_sim_time`` aware) and publishes its actions.
"""

import collections
import math
import sys

import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from std_msgs.msg import Float64, Float64MultiArray, String

from hexfft_cpg.controller import GaitController, PausedState
from hexfft_cpg.kinematics import load_hexa_model
from hexfft_interfaces import topics
from hexfft_interfaces.holes import pose_array_to_holes
from hexfft_interfaces.joints import array_from_joint_state
from hexfft_interfaces.ros import create_publisher, create_subscription, run_node
from hexfft_interfaces.stamps import stamp_to_seconds

from .calibration_loop import controller_config_from_file
from .footfall_planner import (
    FootfallPlanner,
    HolesObservation,
    PlannerConfig,
    offset_limits_by_bisection,
)
from .gait_manager import Estimate, GaitManager, ManagerConfig, Phase

_PARAMETERS = {
    'steps_per_photograph': 1,
    'total_steps': 0,
    'settle_time_s': 0.1,
    'estimate_timeout_s': 1.5,
    'min_estimates': 3,
    'min_confidence': 0.5,
    'max_estimate_spread_m': 0.003,
    'change_threshold_m': 0.004,
    'feasible_period_min_m': 0.0,
    'feasible_period_max_m': 0.0,
    'camera_timeout_s': 0.5,
    'robot_timeout_s': 0.5,
    'transition_timeout_s': 5.0,
    'update_rate_hz': 50.0,
    'phase_correction': True,
    'open_loop_step_m': 0.0,
    'foot_radius_m': 0.01,
    'min_margin_m': 0.005,
    'max_step_correction_m': 0.02,
    'max_blind_steps': 4,
    'max_offset_change_m': 0.0,
    'carry_uncertainty_m': 0.0005,
    'preferred_margin_m': 0.006,
    'step_resolution_m': 0.0025,
    'phase_margin_m': 0.010,
    'drift_m': 0.003,
    'horizon_steps': 4,
    'step_change_cost': 0.1,
    'max_step_trials': 16,
    'ample_margin_m': 0.016,
    'drift_window': 5,
    'heading_hold': True,
    'heading_gain': 1.0,
    'heading_integral_gain': 0.1,
    # The CPG parameters the touchdown prediction uses (must match the CPG node's).
    'cpg_params_file': '',
    'hexa_model_file': '',
}


def _last_touchdowns(walk):
    """Each leg's last touchdown displacement (6,) in a predicted walk, and the touchdowns
    before a leg's last as rows (leg, displacement) (the entry from the ready posture steps
    each leg twice)."""
    final = np.full(6, np.nan)
    earlier = []
    for touchdown in walk.touchdowns:  # in time order
        if np.isfinite(final[touchdown.leg]):
            earlier.append((touchdown.leg, final[touchdown.leg]))
        final[touchdown.leg] = touchdown.displacement[0]
    if not np.all(np.isfinite(final)):
        final = np.where(np.isfinite(final), final, walk.next_touchdowns)
    return final, np.asarray(earlier, dtype=float).reshape(-1, 2)


class GaitManagerNode(Node):
    """Runs :class:`GaitManager` on ROS topics.

    Parameters (``gait_manager: ros__parameters:``) are those of :class:`ManagerConfig` and
    :class:`PlannerConfig`; ``open_loop_step_m > 0`` walks the paper's open-loop baseline
    (fixed step, no photographs).
    """

    def __init__(self, **kwargs):
        super().__init__('gait_manager', **kwargs)
        for name, default in _PARAMETERS.items():
            self.declare_parameter(name, default)
        p = {name: self.get_parameter(name).value for name in _PARAMETERS}
        try:
            self._twin = GaitController(
                load_hexa_model(p['hexa_model_file'] or None),
                controller_config_from_file(p['cpg_params_file'] or None))
            # 0 (the default): the periods the CPG can step, from its kinematics.
            steps = self._twin.step_range
            feasible = (float(p['feasible_period_min_m']) or steps.minimum,
                        float(p['feasible_period_max_m']) or steps.maximum)
            self._config = ManagerConfig(
                steps_per_photograph=int(p['steps_per_photograph']),
                total_steps=int(p['total_steps']),
                settle_time_s=float(p['settle_time_s']),
                estimate_timeout_s=float(p['estimate_timeout_s']),
                min_estimates=int(p['min_estimates']),
                min_confidence=float(p['min_confidence']),
                max_estimate_spread_m=float(p['max_estimate_spread_m']),
                change_threshold_m=float(p['change_threshold_m']),
                feasible_period_m=feasible,
                camera_timeout_s=float(p['camera_timeout_s']),
                robot_timeout_s=float(p['robot_timeout_s']),
                transition_timeout_s=float(p['transition_timeout_s']),
                open_loop_step_m=float(p['open_loop_step_m']) or None,
            )
            limit = self._twin.config.max_stroke_offset
            self._planner = FootfallPlanner(PlannerConfig(
                phase_correction=bool(p['phase_correction']),
                foot_radius_m=float(p['foot_radius_m']),
                min_margin_m=float(p['min_margin_m']),
                max_offset_m=limit,
                max_offset_change_m=float(p['max_offset_change_m']) or limit,
                max_step_correction_m=float(p['max_step_correction_m']),
                max_blind_steps=int(p['max_blind_steps']),
                preferred_margin_m=float(p['preferred_margin_m']),
                # A turn changes a leg's stride by turn * y: its stroke ends move by half that.
                turn_room_m=(0.5 * self._twin.config.max_turn_per_step *
                             float(np.max(np.abs(self._twin.kinematics.line_y)))
                             if bool(p['heading_hold']) else 0.0),
                carry_uncertainty_m=float(p['carry_uncertainty_m']),
                step_resolution_m=float(p['step_resolution_m']),
                phase_margin_m=float(p['phase_margin_m']),
                drift_m=float(p['drift_m']),
                horizon_steps=int(p['horizon_steps']),
                step_change_cost=float(p['step_change_cost']),
                max_step_trials=int(p['max_step_trials']),
                ample_margin_m=float(p['ample_margin_m']),
                drift_window=int(p['drift_window']),
                heading_gain=float(p['heading_gain']),
                heading_integral_gain=float(p['heading_integral_gain']),
                max_turn_rad=(self._twin.config.max_turn_per_step
                              if bool(p['heading_hold']) else 0.0),
            ), self._predict, offset_limits=self._offset_limits, offset_check=self._check_stroke,
                photograph_limits=self._photograph_limits,
                photograph_check=self._can_photograph, turn_hook=self._set_twin_turn,
                step_shares=self._step_shares)
            self._limits_cache = {}
            self._shares_cache = {}
            rate = float(p['update_rate_hz'])
            if not (math.isfinite(rate) and rate > 0):
                raise ValueError(f'update_rate_hz must be positive, got {rate}')
        except (TypeError, ValueError) as exc:
            raise ValueError(f'gait_manager: bad parameter: {exc}') from exc
        self._pause_state = 'ready'  # where the next walk starts, for the prediction
        self._q = None
        self._feet_x = None
        self._feet_y = None
        self.manager = GaitManager(self._config, self._plan, on_standing=self._record_feet)

        self._command_pub = create_publisher(self, topics.GAIT_COMMAND)
        self._step_pub = create_publisher(self, topics.STEP_LENGTH)
        self._offsets_pub = create_publisher(self, topics.STROKE_OFFSETS)
        self._turn_pub = create_publisher(self, topics.STEP_TURN)
        self._state_pub = create_publisher(self, topics.GAIT_MANAGER_STATE)
        self._latest = {'period': None, 'spacing': None, 'confidence': 1.0, 'holes': None}
        # Inputs run in their own callback group (their own thread under ExecutorSet) and only
        # hand events over, stamped on arrival: a planning step that takes a while in the timer
        # then delays no input, and the silence watchdogs see when frames really arrived.
        self._events = collections.deque()
        inputs = MutuallyExclusiveCallbackGroup()
        for spec, callback in ((topics.GAIT_STATE, self._on_gait_state),
                               (topics.STEP_COUNT, self._on_step_count),
                               (topics.CAMERA_INFO, self._on_camera_info),
                               (topics.JOINT_STATES, self._on_joint_states),
                               (topics.HOLES, self._on_holes),
                               (topics.HOLE_SPACING, self._on_spacing),
                               (topics.HOLE_CONFIDENCE, self._on_confidence),
                               (topics.HOLE_PERIOD, self._on_period),
                               (topics.LINK_STATE, self._on_link_state)):
            create_subscription(self, spec, callback, callback_group=inputs)
        self._timer = self.create_timer(1.0 / rate, self._tick,
                                        callback_group=MutuallyExclusiveCallbackGroup())
        low, high = self._config.feasible_period_m
        self.get_logger().info('gait manager ready: ' + (
            f'open loop, fixed step {self._config.open_loop_step_m:.3f} m'
            if self._config.open_loop_step_m else
            f'closed loop, hole periods {low:.3f}-{high:.3f} m'))

    # ------------------------------------------------------------------ planning
    def _predict(self, step_length, offsets_from, offsets_to):
        """Each leg's last touchdown in the next step, the body advance, and the touchdowns
        before a leg's last (the entry from the ready posture steps each leg twice)."""
        walk = self._twin.predict_walk(step_length, offsets_to, self._pause_state, steps=1)
        final, earlier = _last_touchdowns(walk)
        return final, walk.body_advance, earlier

    def _step_shares(self, period):
        """Per leg, how far the next touchdown moves per metre of step change, from a pause
        after a step of ``period`` (the planner's phase model; constant within 0.01 over the
        step range, so cached per millimetre of period)."""
        key = round(float(period), 3)
        if key not in self._shares_cache:
            delta = 0.005
            turn = self._twin.turn_per_step
            self._twin.set_turn(0.0)
            try:
                pause = PausedState(key, (0.0,) * 6)
                lengths = (key, key + delta) if key + delta <= self._twin.step_range.maximum \
                    else (key - delta, key)
                base, moved = (_last_touchdowns(self._twin.predict_walk(
                    length, np.zeros(6), pause, steps=1))[0] for length in lengths)
            finally:
                self._twin.set_turn(turn)
            self._shares_cache[key] = (moved - base) / delta
        return self._shares_cache[key]

    def _set_twin_turn(self, turn):
        """The CPG twin walks the planned turn, so its predictions and checks match the CPG's;
        a turn the stroke cannot walk is halved until it can."""
        for fraction in (1.0, 0.5, 0.25, 0.0):
            try:
                return self._twin.set_turn(turn * fraction)
            except ValueError as exc:
                error = exc
        raise error

    def _check_stroke(self, step_length, offsets):
        """The CPG accepts the stroke (ValueError if not)."""
        self._twin.check_stroke_offsets(offsets, step_length)

    def _check_photograph(self, step_length, offsets):
        """The CPG accepts the stroke, and the pause it ends in can take the photograph posture
        (else the CPG would step to the ready posture first, with touchdowns nobody planned)."""
        self._twin.check_stroke_offsets(offsets, step_length)
        self._twin.check_photograph_from_pause(step_length, offsets)

    def _can_photograph(self, step_length, offsets):
        try:
            self._check_photograph(step_length, offsets)
        except ValueError:
            return False
        return True

    _LIMITS_GRID_M = 0.005

    def _cached_limits(self, check, step_length):
        """Offset limits at a step length, interpolated between a 5 mm grid of step lengths
        (each found once, by bisection at zero turn: up to ~0.7 s). Phase seeking varies the
        step by up to a period; the limits only guide the search (the plan's own stroke, with
        its turn, is checked exactly)."""
        grid = self._LIMITS_GRID_M
        steps = self._twin.step_range
        position = (float(step_length) - steps.minimum) / grid
        below = math.floor(position)
        weight = position - below
        ends = []
        for index in (below, below + 1):
            key = (check.__name__, index)
            if key not in self._limits_cache:
                length = min(max(steps.minimum + index * grid, steps.minimum), steps.maximum)
                turn = self._twin.turn_per_step
                self._twin.set_turn(0.0)
                try:
                    self._limits_cache[key] = offset_limits_by_bisection(
                        check, length, self._twin.config.max_stroke_offset)
                finally:
                    self._twin.set_turn(turn)
            ends.append(self._limits_cache[key])
        return tuple((1 - weight) * a + weight * b
                     for a, b in zip(ends[0], ends[1], strict=True))

    def _offset_limits(self, step_length):
        return self._cached_limits(self._check_stroke, step_length)

    def _photograph_limits(self, step_length):
        return self._cached_limits(self._check_photograph, step_length)

    def _record_feet(self):
        """Where the feet stand, before the photograph (FK of the measured joints)."""
        if self._q is not None:
            feet = self._twin.model.forward_kinematics(self._q)
            self._feet_x, self._feet_y = feet[:, 0].copy(), feet[:, 1].copy()

    def _plan(self, period, spacing, holes, blind=False):
        if self._feet_x is None:
            self._record_feet()  # joint feedback may have come after the robot stood
        if self._feet_x is None:
            raise ValueError('no joint feedback from the robot: the feet are not known')
        plan = self._planner.plan(period, spacing, holes, self._feet_x, blind=blind,
                                  feet_y=self._feet_y)
        self._pause_state = PausedState(plan.step_length_m, tuple(plan.offsets_m),
                                        float(plan.turn_rad))
        margins = ', '.join(f'{m * 1e3:.0f}' if np.isfinite(m) else '-' for m in plan.margins_m)
        drift = self._planner.map_drift_m
        heading = '' if plan.heading_rad is None else \
            f' (heading {math.degrees(plan.heading_rad):+.2f} deg)'
        self.get_logger().info(f'plan{" (blind)" if blind else ""}: step '
                               f'{plan.step_length_m:.4f} m, offsets '
                               f'{np.round(plan.offsets_m * 1e3, 1).tolist()} mm, margins '
                               f'[{margins}] mm, turn {math.degrees(plan.turn_rad):+.2f} deg'
                               f'{heading}, map drift {drift * 1e3:+.1f} mm'
                               f'{"" if plan.photograph_next else "; next step blind"}')
        return plan

    # ------------------------------------------------------------------ boundary
    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _post(self, method, *args):
        """Hand an observation to the timer thread (deque appends are thread-safe)."""
        self._events.append((method, args))

    def _on_gait_state(self, msg):
        self._post(self.manager.on_gait_state, msg.data, self._now())

    def _on_step_count(self, msg):
        self._post(self.manager.on_step_count, msg.data, self._now())

    def _on_camera_info(self, msg):
        self._post(self.manager.on_camera_frame, self._now())

    def _on_joint_states(self, msg):
        try:
            q = array_from_joint_state(msg)
        except ValueError as exc:
            self.get_logger().warning(f'ignoring joint_states: {exc}', throttle_duration_sec=2.0)
            return
        self._post(self.manager.on_robot_alive, self._now())
        self._q = q

    def _on_holes(self, msg):
        centres, yaw = pose_array_to_holes(msg)
        self._latest['holes'] = HolesObservation(
            centres_x=centres[:, 0].copy(), stamp_s=stamp_to_seconds(msg.header.stamp),
            centres_y=centres[:, 1].copy(),
            line_yaw_rad=float(np.median(yaw)) if len(yaw) else None)
        self._post(self.manager.on_holes, self._latest['holes'])

    def _on_spacing(self, msg):
        self._latest['spacing'] = msg.data

    def _on_confidence(self, msg):
        self._latest['confidence'] = msg.data

    def _on_period(self, msg):
        holes = self._latest['holes']
        if holes is None:
            return
        spacing = self._latest['spacing']
        self._post(self.manager.on_estimate, Estimate(
            period_m=float(msg.data),
            spacing_m=float(spacing) if spacing is not None else float('nan'),
            confidence=float(self._latest['confidence']),
            stamp_s=holes.stamp_s))

    def _on_link_state(self, msg):
        self._post(self.manager.on_link_state, msg.data == 'up', self._now())

    def _tick(self):
        while self._events:
            method, args = self._events.popleft()
            method(*args)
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
                # One call site per severity: rclpy refuses to change it at a call site.
                if self.manager.phase is Phase.STOPPED:
                    self.get_logger().warning(action.value)
                else:
                    self.get_logger().info(action.value)

    @property
    def finished(self):
        """True once the manager is DONE or STOPPED."""
        return self.manager.phase in (Phase.DONE, Phase.STOPPED)


def main(args=None):
    return run_node(GaitManagerNode, args, config_errors=(ValueError,), multithreaded=True)


if __name__ == '__main__':
    sys.exit(main())
