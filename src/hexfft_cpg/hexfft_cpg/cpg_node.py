"""cpg_node: the gait controller at a steady rate, 18 joint commands out.

Publishes ``JOINT_COMMANDS`` (the stamped 18-joint JointState) once per timer period,
``GAIT_STATE`` and ``STEP_COUNT`` whenever they change, and ``CPG_STATUS`` (JSON diagnostics:
step length, ``a``, stroke offsets, pose, feasible range, overruns, clamp counts, tick timing)
about once a second and after every accepted input. Subscribes ``STEP_LENGTH``,
``STROKE_OFFSETS`` (6 values, m, canonical leg order), ``STEP_TURN`` (rad per step) and
``GAIT_COMMAND`` (see
:mod:`hexfft_interfaces.topics`). Gait semantics (pause at the tripod handover after ``walk N``,
strokes taken up in each leg's swing) are those of :mod:`hexfft_cpg.controller`.

Threading: each tick publishes the command computed in the tick before, then runs the pure
:class:`~hexfft_cpg.controller.GaitController` (about a millisecond, varying) for the next one:
the publish follows the wake-up at once, so the controller's compute time does not jitter the
output, at the cost of one period (10 ms) before an input shows in the commands. What calls
the tick depends on the node's clock:

- system time (the default): a tick thread owned by the node sleeps to absolute deadlines on
  ``time.monotonic`` and publishes from that thread (rclpy publishers are thread-safe). A
  wake-up then needs the GIL once, while an rclpy timer's wake-up goes through the executor's
  wait set and several hundred lines of executor Python per tick, each stretch a chance to
  lose the GIL to a CPU-bound thread in the same process (a perception node);
- ``use_sim_time`` true: the ``/clock`` messages themselves, in a subscription of their own
  MutuallyExclusiveCallbackGroup (:class:`~hexfft_cpg.ticker.ClockDeadlines`): each message
  runs one tick for every deadline of the grid ``k / rate_hz`` of simulated time it crossed,
  in order, each command stamped with its deadline. So there are exactly ``rate_hz`` commands
  per simulated second, and the CPG integrates the time the simulation ran, however the
  process delays a ``/clock`` message (the fake robot can run faster than real time). A
  deadline ticked a period or more after it passed counts in ``late_ticks``; a jump beyond
  ``max_catch_up_s`` ticks once and counts the rest in ``skipped_ticks``; a clock that goes
  back starts the grid again (``clock_restarts``). Why not an rclpy timer on the ROS clock:
  rcl runs it once for a clock that moved several periods past its deadline and skips the
  rest, which lost 10 % of the ticks of a 5-step run. The choice is made at start: changing
  ``use_sim_time`` later is refused (restart the node).

Under system time the thread keeps a fixed grid of deadlines one period apart; a tick that
comes late runs at once. When a whole period or more was missed (a stall: another thread held
the interpreter), ``tick_catch_up_s`` 0 (the default) skips the missed deadlines as an rcl timer
does (``skipped_ticks``); above 0, each missed deadline up to that old is ticked, one after the
other at once, each command stamped with its own deadline (``late_ticks``), so the robot gets
``rate_hz`` commands a second through stalls, compressed in time (docs/cpg.md says why it is
off). Each tick integrates exactly one nominal period
``1 / rate_hz``; a tick that starts more than one period late on the wall clock (interval above
two periods) counts as an overrun. The tick thread
asks for SCHED_FIFO (``tick_thread_priority``, default 10): measured beside a perception node
on a loaded 2-core machine it was the change that mattered (see docs/cpg.md, Timing).

A new step length is a closed-form solve (tens of microseconds); offsets are checked against
the kinematics (a few ms) outside the controller lock, in the subscription callback group.
So is whether a ``walk`` can blend straight out of the photograph posture (about 12 ms of
ticks on a copy): worked out once the posture is reached and for each stroke applied in it,
so the command itself only looks the answer up.

Parameters: :mod:`hexfft_cpg.cpg_parameters` (shipped in ``config/cpg.yaml``, listed in
``docs/parameters.md``), checked at start (a bad value: :class:`CpgConfigError`, exit status 2
from ``main``). ``status_period_s`` changes live with ``ros2 param set``; every other parameter
is read-only (applies at start) and ``ros2 param set`` refuses it with the reason.
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.duration import Duration
from rclpy.node import Node
from std_msgs.msg import String, UInt32

from hexfft_interfaces import GaitCommand, topics
from hexfft_interfaces.command_sources import create_owned_subscription, is_stop
from hexfft_interfaces.joints import JOINT_NAMES, joint_state_from_array
from hexfft_interfaces.logs import ReasonLogger, describe_clamps
from hexfft_interfaces.parameters import ParameterError
from hexfft_interfaces.ros import create_publisher, create_subscription, run_node

from .controller import GaitController
from .controller_config import ControllerConfig
from .cpg_parameters import CONTROLLER_FIELDS, SCHEMA
from .gait_states import PHOTOGRAPH
from .kinematics import load_hexa_model
from .stroke import StrokeRequest
from .ticker import ClockDeadlines, DeadlineTicker

# parameter name -> (ControllerConfig field or None, default, description), from the schema
_PARAMETERS = {spec.name: (CONTROLLER_FIELDS.get(spec.name), spec.default,
                           spec.full_description()) for spec in SCHEMA.specs}


class CpgConfigError(ValueError):
    """A parameter of cpg_node is invalid; the message says which and how to fix it."""


class CpgNode(Node):
    """Gait controller node (see the module docstring)."""

    def __init__(self, tick_thread=None, **kwargs):
        """Build the node; ``tick_thread`` picks what calls the tick.

        Parameters
        ----------
        tick_thread : bool or None
            None (default): the tick thread under system time, ``/clock`` under
            ``use_sim_time``. Under system time, True or False force the thread or an rclpy
            timer (the benchmark compares both); True with ``use_sim_time`` is a
            configuration error (the thread cannot follow ``/clock``).
        **kwargs
            For :class:`rclpy.node.Node` (``context``, ``parameter_overrides``, ...).
        """
        super().__init__('cpg_node', **kwargs)
        try:
            values = SCHEMA.declare(self)
        except ParameterError as exc:
            raise CpgConfigError(str(exc)) from None
        self._controller, self._status_period, self._warn_period = self._read_parameters(values)
        # Per-reason rate limits (a line held back goes to debug level).
        self._log = ReasonLogger(self.get_logger(), self._warn_period)
        self._clamps_logged = 0
        controller = self._controller
        self._period = controller.dt
        self._lock = threading.Lock()
        self._joint_pub = create_publisher(self, topics.JOINT_COMMANDS)
        self._state_pub = create_publisher(self, topics.GAIT_STATE)
        self._count_pub = create_publisher(self, topics.STEP_COUNT)
        self._status_pub = create_publisher(self, topics.CPG_STATUS)
        self._published_state = None
        self._published_count = None
        self._ahead = None  # (JointState, gait state, step count) for the next tick
        self._stroke = StrokeRequest()  # stroke pieces not applied yet (see _request_stroke)
        self._deferred = 0
        self._zero_stamp = TimeMsg()
        self._ticks = 0
        self._overruns = 0
        self._slow_ticks = 0
        self._max_interval = 0.0
        self._max_tick_s = 0.0
        self._tick_cpu_s = 0.0
        self._last_callback = None
        self._last_status = None
        self._rejected = {'step_length': 0, 'gait_command': 0, 'stroke_offsets': 0,
                          'step_turn': 0}
        self._step_clamps = 0
        sim_time = self._sim_time = bool(self.get_parameter('use_sim_time').value)
        if tick_thread is None:
            tick_thread = not sim_time
        elif tick_thread and sim_time:
            raise CpgConfigError('the tick thread runs on the system clock and cannot follow '
                                 '/clock; leave tick_thread unset with use_sim_time true')
        self._input_group = MutuallyExclusiveCallbackGroup()
        self._tick_group = None
        self._timer = None
        self._ticker = None
        self._clock_deadlines = None
        if sim_time:
            self._tick_group = MutuallyExclusiveCallbackGroup()
            self._clock_deadlines = ClockDeadlines(
                round(1e9 / controller.config.rate_hz),
                max(round(self._max_catch_up_s * 1e9), round(1e9 / controller.config.rate_hz)))
            # The contract's /clock QoS (keep last 1): a message handled late is replaced by
            # the newest, whose reading yields every deadline crossed meanwhile.
            self._clock_sub = create_subscription(self, topics.CLOCK, self._on_clock,
                                                  callback_group=self._tick_group)
        elif not tick_thread:
            self._tick_group = MutuallyExclusiveCallbackGroup()
            self._timer = self.create_timer(self._period, self._on_timer,
                                            callback_group=self._tick_group)
        self.add_on_set_parameters_callback(SCHEMA.on_set_callback(
            apply=self._apply_parameter, extra=self._check_use_sim_time))
        # Each input is obeyed only while one node publishes it (the gait manager, or a
        # person driving the CPG by hand); a 'stop' is obeyed from anyone.
        self._step_sub, step_source = create_owned_subscription(
            self, topics.STEP_LENGTH, self._on_step_length, callback_group=self._input_group)
        self._offsets_sub, offsets_source = create_owned_subscription(
            self, topics.STROKE_OFFSETS, self._on_offsets, callback_group=self._input_group)
        self._turn_sub, turn_source = create_owned_subscription(
            self, topics.STEP_TURN, self._on_turn, callback_group=self._input_group)
        # Created last: when inputs queue up (a busy process), the executor takes ready
        # subscriptions in creation order, so a 'walk' is applied after the stroke sent before it.
        self._command_sub, command_source = create_owned_subscription(
            self, topics.GAIT_COMMAND, self._on_command, always=is_stop,
            callback_group=self._input_group)
        self._sources = (step_source, offsets_source, turn_source, command_source)
        # Whether a walk can start from the photograph posture takes ~12 ms of ticks on a copy:
        # checked once the posture is reached or a stroke arrives there, not inside 'walk',
        # which would hold the lock (and the next tick) and delay the step by as much.
        self._blend_guard = self.create_guard_condition(self._check_blend_ahead,
                                                        callback_group=self._input_group)
        self._publish_changes()
        self._publish_status()
        rng = controller.step_range
        self.get_logger().info(
            f'{controller.config.gait} gait at {controller.config.rate_hz:g} Hz '
            f'({self.tick_source}), step length {controller.step_length:.3f} m (feasible '
            f'{rng.minimum:.3f}-{rng.maximum:.3f} m), period '
            f'{2 * math.pi / controller.config.omega:.3f} s')
        if tick_thread:
            # Kept before it starts: the first tick reads it.
            self._ticker = DeadlineTicker(
                self._period, self._on_tick_thread, priority=self._requested_priority,
                on_priority_refused=self._on_priority_refused, name='cpg_tick',
                spin_s=self._tick_spin_s, max_catch_up_s=self._tick_catch_up_s)
            self._ticker.start()

    def _on_clock(self, msg):
        """One tick per deadline the ``/clock`` reading crossed, stamped with its deadline."""
        now_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        restarts = self._clock_deadlines.restarts
        deadlines = self._clock_deadlines.update(now_ns)
        if self._clock_deadlines.restarts != restarts:
            self.get_logger().warning(
                f'/clock went back to {now_ns * 1e-9:.3f} s: ticking from there',
                throttle_duration_sec=self._warn_period)
        for deadline_ns in deadlines:
            self._on_timer(TimeMsg(sec=deadline_ns // 1_000_000_000,
                                   nanosec=deadline_ns % 1_000_000_000))

    def _on_tick_thread(self):
        # Stamped with the deadline served (a caught-up tick's is in the past), in ROS time;
        # the monotonic reads bracket the ROS one, so a preemption between them halves.
        before = time.monotonic()
        now = self.get_clock().now()
        age_ns = int((0.5 * (before + time.monotonic()) - self._ticker.deadline) * 1e9)
        stamp = now - Duration(nanoseconds=max(age_ns, 0))
        try:
            self._on_timer(stamp.to_msg())
        except Exception as exc:
            if self._ticker.stopped or not self.context.ok():
                self._ticker.stop()  # shutting down: the publisher may already be gone
                return
            self.get_logger().error(f'tick thread stopped, no more joint commands: {exc!r}')
            raise

    def _on_priority_refused(self, reason):
        priority = self._requested_priority
        self.get_logger().warning(
            f'tick_thread_priority {priority}: {reason}; the tick thread runs with normal '
            f'scheduling, so its timing beside CPU-heavy work suffers. Allow it with '
            f'CAP_SYS_NICE or an rtprio limit (ulimit -r {priority}, '
            f'/etc/security/limits.conf), or set tick_thread_priority 0.')

    @property
    def tick_source(self):
        """``'thread'`` (deadline thread, system time), ``'timer'`` (rclpy timer, system
        time) or ``'clock'`` (the deadlines ``/clock`` crossed, ``use_sim_time``)."""
        if self._clock_deadlines is not None:
            return 'clock'
        return 'timer' if self._timer is not None else 'thread'

    def _check_use_sim_time(self, parameter):
        if parameter.name == 'use_sim_time' and bool(parameter.value) != self._sim_time:
            return ('cpg_node picks its tick source (thread or /clock) at start; '
                    'restart it with the new use_sim_time')
        return None

    def _apply_parameter(self, name, value):
        """A live parameter (schema: ``read_only=False``) changed through ``ros2 param set``."""
        if name == 'status_period_s':
            self._status_period = value
        self.get_logger().info(f'parameter {name} set to {value!r}')

    # -- parameters ---------------------------------------------------------------------------

    def _read_parameters(self, values):
        """The controller and periods from the declared values (types and ranges were
        checked by the schema; what spans several parameters is checked here)."""
        fields = {CONTROLLER_FIELDS[name]: value for name, value in values.items()
                  if name in CONTROLLER_FIELDS}
        self._requested_priority = values['tick_thread_priority']
        self._tick_spin_s = values['tick_spin_s']
        self._max_catch_up_s = values['max_catch_up_s']
        self._tick_catch_up_s = values['tick_catch_up_s']
        try:
            config = ControllerConfig(**fields)
        except ValueError as exc:
            raise CpgConfigError(f'{exc} (cpg_node parameters, config/cpg.yaml)') from None
        if self._max_catch_up_s < 1.0 / config.rate_hz:
            raise CpgConfigError(f'parameter max_catch_up_s ({self._max_catch_up_s:g} s) must '
                                 f'be at least one tick period ({1.0 / config.rate_hz:g} s)')
        if self._tick_spin_s > 0.5 / config.rate_hz:
            raise CpgConfigError(f'parameter tick_spin_s ({self._tick_spin_s:g} s) must be at '
                                 f'most half the tick period ({0.5 / config.rate_hz:g} s)')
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

    def _on_timer(self, stamp=None):
        """One tick; ``stamp`` (builtin_interfaces/Time): the deadline it serves (default:
        the node clock's now)."""
        wall_start = time.monotonic()
        cpu_start = time.thread_time()
        if self._last_callback is not None:
            interval = wall_start - self._last_callback
            self._max_interval = max(self._max_interval, interval)
            if interval > 2.0 * self._period:
                self._overruns += 1
        self._last_callback = wall_start
        # Publish first, compute after: the command for this tick was computed in the last one,
        # so the publish follows the wake-up at once and the controller's varying compute time
        # (about 1 ms) does not jitter the output. An input takes effect one period later.
        ahead = self._ahead if self._ahead is not None else self._compute_next()
        msg, state, count = ahead
        msg.header.stamp = stamp if stamp is not None else self.get_clock().now().to_msg()
        self._joint_pub.publish(msg)
        self._ticks += 1
        self._publish_changes(state, count)
        if self._last_status is None or wall_start - self._last_status >= self._status_period:
            self._publish_status()
        self._ahead = self._compute_next()
        if self._controller.clamp_count != self._clamps_logged:
            self._log_clamp()
        elapsed = time.monotonic() - wall_start
        self._max_tick_s = max(self._max_tick_s, elapsed)
        if elapsed > self._period:
            self._slow_ticks += 1
        self._tick_cpu_s += time.thread_time() - cpu_start

    def _log_clamp(self):
        with self._lock:
            self._clamps_logged = self._controller.clamp_count
            asked, applied = self._controller.last_clamp
        self._log.warning('joint command clamped to the joint limits: '
                          + describe_clamps(JOINT_NAMES, asked, applied), key='clamp')

    def _compute_next(self):
        """The next tick's JointState (unstamped), with the gait state and step count it
        goes with."""
        with self._lock:
            q = self._controller.tick()
            state, count = self._controller.state_name, self._controller.step_count
        return joint_state_from_array(q, self._zero_stamp), state, count

    def _publish_changes(self, state=None, count=None):
        if state is None:
            state, count = self._controller.state_name, self._controller.step_count
        if state != self._published_state:
            self._state_pub.publish(String(data=str(state)))
            self._published_state = state
            if state == PHOTOGRAPH:
                self._blend_guard.trigger()
        if count != self._published_count:
            self._count_pub.publish(UInt32(data=int(count)))
            self._published_count = count

    def status(self):
        """Diagnostics dict (what ``CPG_STATUS`` carries)."""
        with self._lock:
            status = self._controller.status()
        ticker, deadlines = self._ticker, self._clock_deadlines
        if ticker is not None:
            skipped = ticker.skipped
        else:
            skipped = deadlines.skipped if deadlines is not None else 0
        status.update({
            'rate_hz': self._controller.config.rate_hz,
            'tick_source': self.tick_source,
            'tick_priority': ticker.priority if ticker is not None else 0,
            'tick_spin_s': ticker.spin_s if ticker is not None else 0.0,
            'ticks': self._ticks,
            'overruns': self._overruns,
            'skipped_ticks': skipped,
            'late_ticks': (ticker.late if ticker is not None else
                           deadlines.late if deadlines is not None else 0),
            'clock_restarts': deadlines.restarts if deadlines is not None else 0,
            'tick_error': repr(ticker.error) if ticker is not None and ticker.error else None,
            'slow_ticks': self._slow_ticks,
            'max_interval_ms': round(self._max_interval * 1e3, 3),
            'max_tick_ms': round(self._max_tick_s * 1e3, 3),
            'cpu_per_tick_ms': round(self._tick_cpu_s * 1e3 / max(self._ticks, 1), 4),
            'step_length_clamped': self._step_clamps,
            'rejected': dict(self._rejected),
            'refused_second_publisher': {source.topic: source.refused
                                         for source in self._sources},
            'deferred_stroke_requests': self._deferred,
            'pending_stroke_request': self._stroke.pending,
        })
        return status

    def _publish_status(self):
        self._last_status = time.monotonic()
        self._status_pub.publish(String(data=json.dumps(self.status())))

    # -- inputs -------------------------------------------------------------------------------

    def _on_step_length(self, msg):
        try:
            value, warning = self._controller.check_step_length(msg.data)
        except (TypeError, ValueError) as exc:
            self._rejected['step_length'] += 1
            self.get_logger().warning(f'step_length refused: {exc}',
                                      throttle_duration_sec=self._warn_period)
            return
        if warning:
            self._step_clamps += 1
            self.get_logger().warning(warning, throttle_duration_sec=self._warn_period)
        self._request_stroke('step_length', value)

    def _on_offsets(self, msg):
        try:
            values = self._controller.validate_offsets(list(msg.data))
        except (TypeError, ValueError) as exc:
            self._rejected['stroke_offsets'] += 1
            self.get_logger().warning(f'stroke_offsets refused, keeping '
                                      f'{self._controller.stroke_offsets.round(4).tolist()} m: '
                                      f'{exc}', throttle_duration_sec=self._warn_period)
            return
        self._request_stroke('stroke_offsets', values)

    def _on_turn(self, msg):
        try:
            value = self._controller.validate_turn(msg.data)
        except (TypeError, ValueError) as exc:
            self._rejected['step_turn'] += 1
            self.get_logger().warning(f'step_turn refused: {exc}',
                                      throttle_duration_sec=self._warn_period)
            return
        self._request_stroke('step_turn', value)

    def _request_stroke(self, name, value):
        """Apply a step length, offsets or turn together with the latest of the other two
        (:class:`~hexfft_cpg.stroke.StrokeRequest`): an infeasible combination is kept
        until a later piece makes it feasible; until then the CPG walks the last feasible
        stroke, and says so."""
        controller = self._controller
        length, offsets, turn = self._stroke.combine(controller, name, value)
        try:
            # The kinematic check (a few ms, cached) runs outside the lock, so the ticks go
            # on; the locked call then only looks it up.
            controller.check_stroke_request(length, offsets, turn)
            with self._lock:
                controller.set_stroke_request(length, offsets, turn)
                if controller.state_name == PHOTOGRAPH:
                    self._blend_guard.trigger()
        except ValueError as exc:
            self._deferred += 1
            self.get_logger().warning(
                f'{name} not applied yet: step {length:.4f} m, offsets '
                f'{np.round(offsets, 4).tolist()} m, turn {math.degrees(turn):+.2f} deg '
                f'together are infeasible ({exc}); walking on with step '
                f'{controller.step_length:.4f} m, offsets '
                f'{controller.stroke_offsets.round(4).tolist()} m until a later step_length, '
                f'stroke_offsets or step_turn makes the request feasible',
                throttle_duration_sec=self._warn_period)
            return
        self._stroke.clear()
        # Once a warn period at info (a stroke per step, or a flood), every one at debug.
        self._log.info(f'stroke: step {controller.step_length:.4f} m (a = '
                       f'{controller.a[0]:.4f}/{controller.a[2]:.4f} rad end/middle), '
                       f'offsets {controller.stroke_offsets.round(4).tolist()} m, '
                       f'turn {math.degrees(controller.turn_per_step):+.2f} deg', key='stroke')
        self._publish_status()

    def _check_blend_ahead(self):
        """Work out whether ``walk`` can blend out of this photograph posture with the stroke
        in effect (see ``GaitController.walk_from_photograph_check``), without the lock."""
        with self._lock:
            probe = self._controller.walk_from_photograph_check()
        if probe is None:
            return
        key, twin = probe
        feasible = GaitController.blend_feasible(twin)
        with self._lock:
            self._controller.record_walk_from_photograph(key, feasible)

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

    def destroy_node(self):
        """Stop and join the tick thread, then destroy the node."""
        if self._ticker is not None:
            self._ticker.stop(timeout_s=5.0)
        return super().destroy_node()


def main(args=None):
    return run_node(CpgNode, args, config_errors=(CpgConfigError,), multithreaded=True)


if __name__ == '__main__':
    sys.exit(main())
