"""cpg_node: the gait controller at a steady rate, 18 joint commands out.

Publishes ``JOINT_COMMANDS`` (the stamped 18-joint JointState) once per timer period,
``GAIT_STATE`` and ``STEP_COUNT`` whenever they change, and ``CPG_STATUS`` (JSON diagnostics:
step length, ``a``, stroke offsets, pose, feasible range, overruns, clamp counts, tick timing)
about once a second and after every accepted input. Subscribes ``STEP_LENGTH``,
``STROKE_OFFSETS`` (6 values, m, canonical leg order) and ``GAIT_COMMAND`` (see
:mod:`hexfft_interfaces.topics`). Gait semantics (pause at the tripod handover after ``walk N``,
strokes taken up in each leg's swing) are those of :mod:`hexfft_cpg.controller`.

Threading: the timer runs in its own MutuallyExclusiveCallbackGroup and only ticks the pure
:class:`~hexfft_cpg.controller.GaitController` (under a millisecond). A new step length is a
closed-form solve (tens of microseconds); offsets are checked against the kinematics (a few
ms) outside the controller lock, in the subscription callback group.

Each tick integrates exactly one nominal period ``1 / rate_hz``; a timer callback that comes
more than one period late (interval above two periods) counts as an overrun.

Parameters (validated at start; see ``config/cpg.yaml``): ``rate_hz``, ``gait``, ``omega``,
``b``, ``d``, ``gamma``, ``coupling_strength``, ``equalise_periods``, ``lift_gain``,
``step_length_m``, ``min_step_length_m``, ``min_leg_clearance_m``, ``max_stroke_offset_m``,
``network_a``, ``start_time_s``, ``photograph_pitch_rad``, ``photograph_dz_m``,
``photograph_dx_m``, ``photograph_time_s``, ``hexa_model_file``, ``status_period_s``,
``warn_period_s``.
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from std_msgs.msg import String, UInt32

from hexfft_interfaces import GaitCommand, topics
from hexfft_interfaces.joints import joint_state_from_array
from hexfft_interfaces.ros import create_publisher, create_subscription, run_node

from .controller import ControllerConfig, GaitController
from .kinematics import load_hexa_model

# parameter name -> (ControllerConfig field or None, default, description)
_DEFAULTS = ControllerConfig()
_PARAMETERS = {
    'rate_hz': ('rate_hz', _DEFAULTS.rate_hz, 'timer and integration rate (Hz)'),
    'gait': ('gait', _DEFAULTS.gait, 'tripod, wave or ripple'),
    'omega': ('omega', _DEFAULTS.omega, 'gait angular frequency (rad/s); 2 pi = 1 cycle/s'),
    'b': ('b', _DEFAULTS.b, 'limit-cycle half-height (rad, Eq. 15)'),
    'd': ('d', _DEFAULTS.d, 'superellipse exponent (Eq. 11)'),
    'gamma': ('gamma', _DEFAULTS.gamma, 'convergence rate to the limit cycle (Eq. 12)'),
    'coupling_strength': ('coupling_strength', _DEFAULTS.coupling_strength,
                          'lambda of Eq. 12'),
    'equalise_periods': ('equalise_periods', _DEFAULTS.equalise_periods,
                         'scale omega per leg so every leg has the same period'),
    'network_a': ('network_a', _DEFAULTS.network_a,
                  'common limit-cycle half-width of the oscillators (rad)'),
    'lift_gain': ('lift_gain', _DEFAULTS.lift_gain, 'femur lift per rad of y - c_y in swing'),
    'step_length_m': ('step_length', _DEFAULTS.step_length,
                      'initial body advance per gait cycle (m)'),
    'min_step_length_m': ('min_step_length', _DEFAULTS.min_step_length,
                          'floor of the feasible step length range (m)'),
    'min_leg_clearance_m': ('min_leg_clearance', _DEFAULTS.min_leg_clearance,
                            'smallest distance between neighbouring legs (m)'),
    'max_stroke_offset_m': ('max_stroke_offset', _DEFAULTS.max_stroke_offset,
                            'largest accepted stroke offset of a leg (m)'),
    'start_time_s': ('start_time', _DEFAULTS.start_time,
                     'each tripod step into and out of the ready posture (s)'),
    'photograph_pitch_rad': ('photograph_pitch', _DEFAULTS.photograph_pitch,
                             'nose-down body pitch of the photograph posture (rad)'),
    'photograph_dz_m': ('photograph_dz', _DEFAULTS.photograph_dz,
                        'body height change in the photograph posture (m)'),
    'photograph_dx_m': ('photograph_dx', _DEFAULTS.photograph_dx,
                        'body forward shift in the photograph posture (m)'),
    'photograph_time_s': ('photograph_time', _DEFAULTS.photograph_time,
                          'duration of each photograph transition (s)'),
    'hexa_model_file': (None, '', 'HEXA model YAML (empty: config/hexa.yaml)'),
    'status_period_s': (None, 1.0, 'period of cpg/status (s)'),
    'warn_period_s': (None, 5.0, 'seconds between repeated warnings of one kind'),
}


class CpgConfigError(ValueError):
    """A parameter of cpg_node is invalid; the message says which and how to fix it."""


class CpgNode(Node):
    """Gait controller node (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('cpg_node', **kwargs)
        for name, (_field, default, text) in _PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text))
        self._controller, self._status_period, self._warn_period = self._read_parameters()
        controller = self._controller
        self._period = controller.dt
        self._lock = threading.Lock()
        self._joint_pub = create_publisher(self, topics.JOINT_COMMANDS)
        self._state_pub = create_publisher(self, topics.GAIT_STATE)
        self._count_pub = create_publisher(self, topics.STEP_COUNT)
        self._status_pub = create_publisher(self, topics.CPG_STATUS)
        self._published_state = None
        self._published_count = None
        self._ticks = 0
        self._overruns = 0
        self._slow_ticks = 0
        self._max_interval = 0.0
        self._max_tick_s = 0.0
        self._tick_cpu_s = 0.0
        self._last_callback = None
        self._last_status = None
        self._rejected = {'step_length': 0, 'gait_command': 0, 'stroke_offsets': 0}
        self._step_clamps = 0
        self._timer_group = MutuallyExclusiveCallbackGroup()
        self._input_group = MutuallyExclusiveCallbackGroup()
        self._timer = self.create_timer(self._period, self._on_timer,
                                        callback_group=self._timer_group)
        self._step_sub = create_subscription(self, topics.STEP_LENGTH, self._on_step_length,
                                             callback_group=self._input_group)
        self._command_sub = create_subscription(self, topics.GAIT_COMMAND, self._on_command,
                                                callback_group=self._input_group)
        self._offsets_sub = create_subscription(self, topics.STROKE_OFFSETS, self._on_offsets,
                                                callback_group=self._input_group)
        self._publish_changes()
        self._publish_status()
        rng = controller.step_range
        self.get_logger().info(
            f'{controller.config.gait} gait at {controller.config.rate_hz:g} Hz, step length '
            f'{controller.step_length:.3f} m (feasible {rng.minimum:.3f}-{rng.maximum:.3f} m), '
            f'period {2 * math.pi / controller.config.omega:.3f} s')

    # -- parameters ---------------------------------------------------------------------------

    def _read_parameters(self):
        values = {name: self.get_parameter(name).value for name in _PARAMETERS}
        fields = {}
        for name, (field, default, _text) in _PARAMETERS.items():
            if field is None:
                continue
            value = values[name]
            if isinstance(default, bool):
                if not isinstance(value, bool):
                    raise CpgConfigError(f'parameter {name} must be true or false, got '
                                         f'{value!r}')
            elif isinstance(default, str):
                if not isinstance(value, str):
                    raise CpgConfigError(f'parameter {name} must be a string, got {value!r}')
            elif isinstance(value, bool) or not isinstance(value, (int, float)):
                raise CpgConfigError(f'parameter {name} must be a number, got {value!r}')
            else:
                value = float(value)
            fields[field] = value
        for name in ('status_period_s', 'warn_period_s'):
            value = values[name]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not math.isfinite(value) or value <= 0:
                raise CpgConfigError(f'parameter {name} must be a positive number of seconds, '
                                     f'got {value!r}')
        if not isinstance(values['hexa_model_file'], str):
            raise CpgConfigError('parameter hexa_model_file must be a path string')
        try:
            config = ControllerConfig(**fields)
        except ValueError as exc:
            raise CpgConfigError(f'{exc} (cpg_node parameters, config/cpg.yaml)') from None
        if config.rate_hz > 1000.0:
            raise CpgConfigError(f'parameter rate_hz must be <= 1000, got {config.rate_hz}')
        try:
            model = load_hexa_model(values['hexa_model_file'] or None)
        except (OSError, ValueError) as exc:
            raise CpgConfigError(f'parameter hexa_model_file: {exc}') from None
        try:
            controller = GaitController(model, config)
        except ValueError as exc:
            raise CpgConfigError(f'{exc}; fix step_length_m or the gait parameters in '
                                 f'config/cpg.yaml') from None
        return controller, float(values['status_period_s']), float(values['warn_period_s'])

    # -- timer --------------------------------------------------------------------------------

    def _on_timer(self):
        wall_start = time.monotonic()
        cpu_start = time.thread_time()
        if self._last_callback is not None:
            interval = wall_start - self._last_callback
            self._max_interval = max(self._max_interval, interval)
            if interval > 2.0 * self._period:
                self._overruns += 1
        self._last_callback = wall_start
        with self._lock:
            q = self._controller.tick()
        stamp = self.get_clock().now().to_msg()
        self._joint_pub.publish(joint_state_from_array(q, stamp))
        self._ticks += 1
        self._publish_changes()
        if self._last_status is None or wall_start - self._last_status >= self._status_period:
            self._publish_status()
        elapsed = time.monotonic() - wall_start
        self._max_tick_s = max(self._max_tick_s, elapsed)
        if elapsed > self._period:
            self._slow_ticks += 1
        self._tick_cpu_s += time.thread_time() - cpu_start

    def _publish_changes(self):
        state = self._controller.state_name
        count = self._controller.step_count
        if state != self._published_state:
            self._state_pub.publish(String(data=str(state)))
            self._published_state = state
        if count != self._published_count:
            self._count_pub.publish(UInt32(data=int(count)))
            self._published_count = count

    def status(self):
        """Diagnostics dict (what ``CPG_STATUS`` carries)."""
        with self._lock:
            status = self._controller.status()
        status.update({
            'rate_hz': self._controller.config.rate_hz,
            'ticks': self._ticks,
            'overruns': self._overruns,
            'slow_ticks': self._slow_ticks,
            'max_interval_ms': round(self._max_interval * 1e3, 3),
            'max_tick_ms': round(self._max_tick_s * 1e3, 3),
            'cpu_per_tick_ms': round(self._tick_cpu_s * 1e3 / max(self._ticks, 1), 4),
            'step_length_clamped': self._step_clamps,
            'rejected': dict(self._rejected),
        })
        return status

    def _publish_status(self):
        self._last_status = time.monotonic()
        self._status_pub.publish(String(data=json.dumps(self.status())))

    # -- inputs -------------------------------------------------------------------------------

    def _on_step_length(self, msg):
        controller = self._controller
        try:
            applied, warning = controller.check_step_length(msg.data)
        except (TypeError, ValueError) as exc:
            self._rejected['step_length'] += 1
            self.get_logger().warning(f'step_length refused: {exc}',
                                      throttle_duration_sec=self._warn_period)
            return
        if warning:
            self._step_clamps += 1
            self.get_logger().warning(warning, throttle_duration_sec=self._warn_period)
        try:
            # The kinematic check of the current offsets (a few ms, cached) runs outside the
            # lock, so the timer keeps ticking; the locked call then only looks it up.
            controller.check_stroke_offsets(controller.stroke_offsets, applied)
            with self._lock:
                controller.set_step_length(applied)
        except ValueError as exc:  # infeasible with the current stroke offsets
            self._rejected['step_length'] += 1
            self.get_logger().warning(f'step_length refused: {exc}',
                                      throttle_duration_sec=self._warn_period)
            return
        self.get_logger().info(f'step length {applied:.4f} m requested (a = '
                               f'{controller.a[0]:.4f}/{controller.a[2]:.4f} rad end/middle)')
        self._publish_status()

    def _on_offsets(self, msg):
        controller = self._controller
        try:
            values = np.asarray(list(msg.data), dtype=np.float64)
            # The kinematic check runs outside the lock, so the timer keeps ticking.
            offsets = controller.check_stroke_offsets(values)
            with self._lock:
                controller.set_stroke_offsets(offsets)
        except (TypeError, ValueError) as exc:
            self._rejected['stroke_offsets'] += 1
            self.get_logger().warning(f'stroke_offsets refused, keeping '
                                      f'{controller.stroke_offsets.round(4).tolist()} m: {exc}',
                                      throttle_duration_sec=self._warn_period)
            return
        self.get_logger().info(f'stroke offsets {offsets.round(4).tolist()} m requested')
        self._publish_status()

    def _on_command(self, msg):
        try:
            command, count = GaitCommand.parse(msg.data)
            with self._lock:
                self._controller.command(str(command), count)
        except ValueError as exc:
            self._rejected['gait_command'] += 1
            self.get_logger().warning(f'gait_command ignored: {exc}',
                                      throttle_duration_sec=self._warn_period)
            return
        self.get_logger().info(f'gait command {msg.data.strip()!r}')


def main(args=None):
    return run_node(CpgNode, args, config_errors=(CpgConfigError,), multithreaded=True)


if __name__ == '__main__':
    sys.exit(main())
