"""hexa_bridge_node: the real HEXA on the hexfft topics (thin wrapper of the pure core).

Subscribes ``joint_commands`` and ``gait_command``; publishes ``joint_states`` (robot feedback),
``camera/image_raw`` + ``camera/camera_info`` (JPEG frames from the robot, intrinsics from
``config/camera.yaml``) and ``robot/link_state`` (``up``, ``down``, ``connecting``, ``held``;
latched).
The decisions are :class:`hexfft_bringup.hexa.bridge.HexaBridge`'s; the WebSocket client is
:class:`hexfft_bringup.hexa.link.HexaLink` (its own thread), whose loop also runs the bridge's
periodic work (heartbeats, the start-up move, clock-sync pings: :meth:`HexaBridgeNode.on_tick`)
from the welcome on, whether or not an executor spins the node yet; each joint command is sent
from its subscription callback as one frame. JPEG decoding runs in a camera worker thread
(newest frame wins), so neither blocks the joint stream.

Stop and resume: ``stop`` on ``gait_command`` sends an immediate hold and ignores joint commands
until ``walk``, ``stand`` or ``photograph`` arrives (or :meth:`HexaBridgeNode.resume` is called).
After a reconnect, and after a hold mid-walk (the watchdog: no joint command for 100 ms, or a
hold the robot reports), the bridge holds the same way: it never resumes walking by itself, and
``robot/link_state`` says ``held`` until the resume, so the gait manager stops the walk.

Run: ``HEXFFT_HEXA_TOKEN=... python -m hexfft_bringup.hexa.bridge_node --ros-args
--params-file config/hexa_bridge.yaml -p url:=ws://127.0.0.1:7590/hexfft``
"""

import array
import collections
import dataclasses
import math
import sys
import threading
import time

import cv2
import numpy as np
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.duration import Duration
from rclpy.node import Node

import hexfft_bringup.hexa.protocol as proto
from hexfft_bringup.hexa.bridge import (
    BridgeConfig,
    HexaBridge,
    JointMapper,
    load_token,
)
from hexfft_bringup.hexa.bridge_parameters import SCHEMA
from hexfft_bringup.hexa.clock_sync import ClockSync
from hexfft_bringup.hexa.link import Backoff, HexaLink, LinkHandlers
from hexfft_cpg.kinematics import load_hexa_model, standing_posture
from hexfft_cpg.ticker import set_fifo_priority
from hexfft_interfaces import GaitCommand, frames, topics
from hexfft_interfaces.command_sources import create_owned_subscription
from hexfft_interfaces.image import camera_info, numpy_to_image
from hexfft_interfaces.joints import JOINT_NAMES, array_from_joint_state, joint_state_from_array
from hexfft_interfaces.logs import ReasonLogger, ReasonThrottle, describe_clamps, reason_of
from hexfft_interfaces.parameters import ParameterError
from hexfft_interfaces.ros import create_publisher, create_subscription, run_node
from hexfft_perception.camera import load_camera_config
from hexfft_perception.camera_info import CameraInfoError, read_camera_info

_PARAMETERS = SCHEMA.defaults()
"""name -> default (the schema's, as shipped in config/hexa_bridge.yaml)."""


def _camera_intrinsics(camera_file, camera_info_file):
    """The robot camera's intrinsics and lens: from ``camera_info_file`` (a ROS camera_info
    YAML) when set, else from ``camera_file`` (the project's camera YAML; '' its default).

    Raises
    ------
    ValueError
        For a missing or unusable file (CameraInfoError is one).
    """
    if not camera_info_file:
        return load_camera_config(camera_file or None)[0]
    info = read_camera_info(camera_info_file)
    info.check_monocular(camera_info_file)
    try:
        return info.intrinsics()
    except CameraInfoError as exc:
        raise CameraInfoError(f'{camera_info_file}: {exc}') from None


def problem_kind(code, detail):
    """The kind of a protocol problem, one reason of the warning throttle: its code and its
    description up to the value it got, numbers masked ("deg[2][1] must be a finite number,
    got nan" and "deg[4][0] ..., got inf" are one kind, "seq must be an integer" another)."""
    return f'{code}: {reason_of(detail.split(", got ", 1)[0])}'


class _CameraWorker:
    """Decodes the newest JPEG and publishes it; older undecoded frames are dropped."""

    def __init__(self, process):
        self._process = process
        self._cond = threading.Condition()
        self._item = None
        self._stopped = False
        self.replaced = 0
        self.errors = 0
        self._thread = threading.Thread(target=self._run, name='hexa_camera', daemon=True)
        self._thread.start()

    def put(self, item):
        with self._cond:
            if self._item is not None:
                self.replaced += 1
            self._item = item
            self._cond.notify()

    def stop(self):
        with self._cond:
            self._stopped = True
            self._cond.notify()
        self._thread.join(2.0)

    def _run(self):
        while True:
            with self._cond:
                while self._item is None and not self._stopped:
                    self._cond.wait()
                if self._stopped:
                    return
                item, self._item = self._item, None
            try:
                self._process(*item)
            except Exception:  # noqa: BLE001 - e.g. publishing while the context shuts down
                if self._stopped:
                    return
                self.errors += 1


class HexaBridgeNode(Node, LinkHandlers):
    """Runs the HEXA bridge core on ROS topics.

    Parameters (``hexa_bridge: ros__parameters:``, see ``config/hexa_bridge.yaml``) are
    validated at start; a bad value raises ValueError naming it. The token comes from the
    environment variable ``token_env`` or the file ``token_file`` and is never logged.

    Attributes
    ----------
    bridge : hexfft_bringup.hexa.bridge.HexaBridge
    link : hexfft_bringup.hexa.link.HexaLink
    link_state : str
        Last published link state.
    command_receipts : collections.deque of (int, int)
        ``(seq, monotonic_ns)``: when the joint command behind each joint frame was received
        (diagnostics and the latency benchmark).
    camera_latencies_ns : collections.deque of (int, int)
        ``(received_ns, published_ns)`` of the latest camera frames.
    camera_stamps : collections.deque of tuple
        ``(robot_t, stamp_ns, error_bound_s, received_ns)`` of the latest published frames:
        the capture time the frame carried (skill clock, s), the stamp it got (ROS time, ns),
        the bound on the clock-sync error behind that stamp (s; None for an arrival stamp) and
        when it arrived (monotonic ns).
    clock_sync : hexfft_bringup.hexa.clock_sync.ClockSync
        Offset of the skill's clock (bridge monotonic clock); reset at every session.
    """

    def __init__(self, start_link=True, **kwargs):
        Node.__init__(self, 'hexa_bridge', **kwargs)
        try:
            p = SCHEMA.declare(self)
        except ParameterError as exc:
            raise ValueError(str(exc)) from None
        try:
            self._configure(p)
        except (TypeError, ValueError, FileNotFoundError) as exc:
            raise ValueError(f'hexa_bridge: bad parameter: {exc}') from exc
        if self._token_warning:
            self.get_logger().warning(self._token_warning)
        self._lock = threading.Lock()
        self.counters = collections.Counter()
        self.command_receipts = collections.deque(maxlen=4096)
        self.camera_latencies_ns = collections.deque(maxlen=1024)
        self.camera_stamps = collections.deque(maxlen=1024)
        self.link_state = None
        self.link_warnings = collections.deque(maxlen=512)
        """``(level, line)`` of the latest warnings and errors about the link and the robot's
        messages, as logged (diagnostics)."""
        self._warn_lock = threading.Lock()
        self._warn_throttle = ReasonThrottle(self._warn_period_s)
        self._clock_lock = threading.Lock()
        self._time_sync = False
        self._warned_no_time_sync = False
        self._announced_clock = False

        self._joint_pub = create_publisher(self, topics.JOINT_STATES)
        self._image_pub = create_publisher(self, topics.CAMERA_IMAGE)
        self._frame_buffer = array.array('B')  # camera/image_raw data, reused (camera worker)
        self._info_pub = create_publisher(self, topics.CAMERA_INFO)
        self._link_pub = create_publisher(self, topics.LINK_STATE)
        # Joint commands only while one node (the CPG) publishes them (else the robot holds:
        # the watchdog sees no commands). gait_command is read from anyone: stop, and the
        # resume after a hold, which is a person's decision (a second publisher by nature) and
        # only lets the CPG's joint commands through again.
        self._last_command_stamp_ns = 0
        # In a callback group of its own: hexfft_bringup.run gives it an executor thread of its
        # own, which the first command puts at link_thread_priority (_on_joint_commands).
        self._prioritised_threads = set()
        self._command_sub, self.command_source = create_owned_subscription(
            self, topics.JOINT_COMMANDS, self._on_joint_commands,
            callback_group=MutuallyExclusiveCallbackGroup())
        create_subscription(self, topics.GAIT_COMMAND, self._on_gait_command)
        self._publish_link_state('down', 'starting')
        self.add_on_set_parameters_callback(SCHEMA.on_set_callback(apply=self._apply_parameter))
        self._camera = _CameraWorker(self._process_camera)
        self.link = HexaLink(
            self._url, self._token, self._hello, self, backoff=self._backoff,
            connect_timeout_s=self._connect_timeout_s, link_timeout_s=self._link_timeout_s,
            max_text_bytes=self._max_text_bytes, max_jpeg_bytes=self._max_jpeg_bytes,
            tick_period_s=1.0 / self._tick_rate_hz, priority=self._link_priority)
        self.get_logger().info(
            f'HEXA bridge for {self._url}: watchdog {self.bridge.config.watchdog_timeout_s:g} s, '
            f'slew {list(self.bridge.config.max_speed_deg_s)} deg/s, ready move '
            f'{self.bridge.config.ready_speed_deg_s:g} deg/s, camera {self._intrinsics.width}x'
            f'{self._intrinsics.height}, token from '
            f'{self._token_source}')
        if start_link:
            self.link.start()

    def _apply_parameter(self, name, value):
        """A live parameter changed (``engage_ramp_s``, ``engage_tolerance_deg``): the bridge
        reads both at every engage."""
        with self._lock:
            self.bridge.config = dataclasses.replace(self.bridge.config, **{name: value})
        self.get_logger().info(f'parameter {name} set to {value!r}')

    # ------------------------------------------------------------------ set-up
    def _configure(self, p):
        def positive(name):
            value = float(p[name])
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a finite number > 0, got {p[name]!r}')
            return value

        self._url = str(p['url'])
        from hexfft_bringup.hexa.link import validate_url
        validate_url(self._url)
        token_file = str(p['token_file'])
        env_var = str(p['token_env'])
        if not env_var and not token_file:
            raise ValueError('set token_env or token_file')
        self._token, self._token_warning = load_token(token_file, env_var)
        self._token_source = f'file {token_file}' if token_file else f'${env_var}'
        model = load_hexa_model(p['hexa_model_file'] or None)
        self._tick_rate_hz = positive('tick_rate_hz')
        self._link_priority = int(p['link_thread_priority'])
        speeds = [float(v) for v in p['max_speed_deg_s']]
        config = BridgeConfig(
            watchdog_timeout_s=positive('watchdog_timeout_s'), max_speed_deg_s=tuple(speeds),
            ready_speed_deg_s=positive('ready_speed_deg_s'),
            engage_ramp_s=positive('engage_ramp_s'),
            engage_tolerance_deg=positive('engage_tolerance_deg'),
            command_rate_hz=positive('command_rate_hz'),
            max_send_rate_hz=positive('max_send_rate_hz'), min_move_ms=int(p['min_move_ms']),
            max_move_ms=int(p['max_move_ms']), tick_period_s=1.0 / self._tick_rate_hz,
            heartbeat_period_s=positive('heartbeat_period_s'))
        self._robot_hold_timeout_s = positive('robot_hold_timeout_s')
        if not 0.02 <= self._robot_hold_timeout_s <= 9.999:
            raise ValueError('robot_hold_timeout_s must lie in [0.02, 9.999] s')
        if config.heartbeat_period_s >= self._robot_hold_timeout_s / 2:
            raise ValueError('heartbeat_period_s must be under half of robot_hold_timeout_s, '
                             'or the skill holds while the bridge is idle')
        mapper = JointMapper(model, margin_deg=float(p['range_margin_deg']))
        ready_q = self._ready_q(p['ready_joint_positions'])
        self.bridge = HexaBridge(mapper, standing_posture(model) if ready_q is None else ready_q,
                                 config)
        self._backoff = Backoff(positive('reconnect_initial_s'), positive('reconnect_max_s'),
                                positive('reconnect_factor'))
        self._connect_timeout_s = positive('connect_timeout_s')
        self._link_timeout_s = positive('link_timeout_s')
        self._max_text_bytes = int(p['max_text_bytes'])
        self._max_jpeg_bytes = int(p['max_jpeg_bytes'])
        self._camera_rate_hz = float(p['camera_rate_hz'])
        self._feedback_rate_hz = float(p['feedback_rate_hz'])
        if not (0 <= self._camera_rate_hz <= 100 and 0 <= self._feedback_rate_hz <= 1000):
            raise ValueError('camera_rate_hz must be 0..100 and feedback_rate_hz 0..1000')
        self._camera_quality = int(p['camera_quality'])
        if not 1 <= self._camera_quality <= 100:
            raise ValueError('camera_quality must be 1..100')
        self._warn_period_s = positive('warn_period_s')
        self._log = ReasonLogger(self.get_logger(), self._warn_period_s)
        window = int(p['clock_sync_window'])
        if not 1 <= window <= 1000:
            raise ValueError(f'clock_sync_window must be 1..1000, got {window}')
        self.clock_sync = ClockSync(period_s=positive('clock_sync_period_s'), window=window)
        self._intrinsics = _camera_intrinsics(p['camera_file'], p['camera_info_file'])

    @staticmethod
    def _ready_q(values):
        values = [float(v) for v in values]
        if values == [0.0] or not values:
            return None
        if len(values) != 18 or not all(math.isfinite(v) for v in values):
            raise ValueError('ready_joint_positions must be 18 finite joint angles (rad) in '
                             f'canonical order, or [0.0] for the standing posture; got {values}')
        return np.asarray(values, dtype=np.float64).reshape(6, 3)

    def _hello(self, token):
        return proto.hello(token, self.bridge.config.command_rate_hz,
                           int(round(self._robot_hold_timeout_s * 1e3)),
                           self._feedback_rate_hz, self._camera_rate_hz, self._camera_quality)

    # ------------------------------------------------------------------ outgoing
    def _send(self, messages):
        for msg in messages:
            self.link.send(proto.encode(msg))

    def _publish_link_state(self, state, detail):
        msg = topics.LINK_STATE.msg_type(data=state)
        self._link_pub.publish(msg)
        if state != self.link_state and self.link_state is not None:
            if state == 'down':
                self.link_warnings.append(('warning', f'link down: {detail}'))
                self.get_logger().warning(f'link down: {detail}')
            else:
                self.get_logger().info(f'link {state}: {detail}')
        self.link_state = state

    def _warn(self, kind, line, level='warning'):
        """Log ``line`` unless a line of the same ``kind`` went out within ``warn_period_s``
        (each kind of problem is named, none hides another); says how many were held back."""
        with self._warn_lock:
            allowed, held_back = self._warn_throttle.allow(kind)
            if not allowed:
                self.counters['warnings_held_back'] += 1
                return
            if held_back:
                line = f'{line} ({held_back} more of this kind since the last report)'
            self.link_warnings.append((level, line))
        getattr(self.get_logger(), level)(line)

    # ------------------------------------------------------------------ ROS callbacks
    def _on_joint_commands(self, msg):
        received_ns = time.monotonic_ns()
        if threading.get_ident() not in self._prioritised_threads:
            self._prioritise_this_thread()
        try:
            q = array_from_joint_state(msg)
        except ValueError as exc:
            self.counters['commands_rejected'] += 1
            self._warn('joint_commands', f'ignoring joint_commands: {exc}')
            return
        stamp_ns = msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec
        with self._lock:
            # The link's loop may take a command (see _take_pending_commands) while the executor
            # takes the next: the CPG's stamps keep them in order.
            if stamp_ns and stamp_ns <= self._last_command_stamp_ns:
                self.counters['commands_out_of_order'] += 1
                return
            self._last_command_stamp_ns = max(stamp_ns, self._last_command_stamp_ns)
            out = self.bridge.on_command(q, received_ns * 1e-9, stamp_ns * 1e-9)
            if out:
                self.command_receipts.append((self.bridge.seq, received_ns))
            self._send(out)
            clamp, self.bridge.last_clamp = self.bridge.last_clamp, None
        if clamp is not None:
            self._log.warning('joint_commands beyond HEXA\'s ranges were clamped: '
                              + describe_clamps(JOINT_NAMES, *clamp, unit='deg'), key='clamp')

    def _prioritise_this_thread(self):
        """Put the thread that delivers joint commands at ``link_thread_priority`` (once per
        thread): at normal scheduling on a loaded machine the commands waited in the reader
        until the link's loop took them itself at half the watchdog timeout (950 of 2160 in a
        walk beside a busy core), each such batch a gap at the robot."""
        self._prioritised_threads.add(threading.get_ident())
        _applied, reason = set_fifo_priority(self._link_priority)
        if reason:
            self.counters['command_thread_priority_refused'] += 1

    def _on_gait_command(self, msg):
        try:
            command, _ = GaitCommand.parse(msg.data)
        except ValueError:
            return  # the CPG node reports bad commands; the bridge only needs to know stop
        now = time.monotonic()
        with self._lock:
            if command is GaitCommand.STOP:
                self._send(self.bridge.on_stop(now))
            elif command in (GaitCommand.WALK, GaitCommand.STAND, GaitCommand.PHOTOGRAPH):
                self._send(self.bridge.resume(now))  # a person's decision to move again
            self._refresh_link_state()

    def _refresh_link_state(self):
        """``held`` while the link is up but the robot waits for a resume, ``up`` after it.

        The gait manager stops on anything but ``up``: a robot that held mid-walk (our watchdog,
        its own, a stop) must not be walked on as if nothing happened. Call with the lock held.
        """
        if self.link_state not in ('up', 'held'):
            return
        held = self.bridge.awaiting_resume
        want = 'held' if held else 'up'
        if want != self.link_state:
            self._publish_link_state(want, (
                f'the robot holds ({self.bridge.hold_reason}); joint commands wait for walk, '
                f'stand or photograph on gait_command') if held else 'resumed')

    def _take_pending_commands(self):
        """Handle the joint commands the middleware holds but no executor has delivered yet.

        The watchdog asks whether the CPG still publishes, not whether this node's executor got
        the GIL in time: on a loaded machine the subscription's callback can run 100 ms late
        while the commands already wait in the reader. Returns how many were taken.
        """
        sub, taken = self._command_sub, 0
        try:
            with sub.handle:
                while taken < 64:
                    info = sub.handle.take_message(sub.msg_type, sub.raw)
                    if info is None:
                        break
                    taken += 1
                    sub.callback(*info)  # the owned subscription's check, as the executor
        except Exception:  # noqa: BLE001 - the node is being destroyed under the link's loop
            self.counters['command_take_errors'] += 1
        self.counters['commands_taken_by_the_link'] += taken
        return taken

    def on_tick(self, now):
        """The bridge's periodic work, called by the link's own loop while a session is up:
        heartbeats, the start-up move and clock-sync pings never wait for an executor, and the
        watchdog holds only when no command is waiting either: from half its timeout on, the
        loop takes the waiting commands itself (:meth:`_take_pending_commands`).
        """
        with self._lock:
            age = self.bridge.command_age_s(now)
        # From half the watchdog timeout on: the reader's queue (25 commands, 250 ms at 100 Hz)
        # has not overflowed yet, so none is lost.
        if age is not None and age >= 0.5 * self.bridge.config.watchdog_timeout_s and \
                self._take_pending_commands():
            now = time.monotonic()
        with self._lock:
            self._send(self.bridge.tick(now))
            self._refresh_link_state()
            if self._time_sync:
                with self._clock_lock:
                    due = self.clock_sync.due(now)
                    if due:
                        self.clock_sync.requested(now)
                seq = self.bridge.time_sync_seq(now) if due else None
                if seq is not None:  # queued under the lock: seq order is send order
                    self.link.send(lambda: self._time_sync_text(seq))

    def _time_sync_text(self, seq):
        """The ping, stamped as it leaves (called by the link right before the write)."""
        t0 = time.monotonic()
        with self._clock_lock:
            self.clock_sync.sent(seq, t0)
        return proto.encode(proto.time_sync(seq, t0))

    def wait_for_link(self, timeout_s):
        """Block until the link is up (True), refused for good or ``timeout_s`` passed (False).

        The link runs in its own thread, so this works whether or not the node spins yet.
        """
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.link_state == 'up':
                return True
            if self.link.refused:
                return False
            time.sleep(0.01)
        return self.link_state == 'up'

    def resume(self):
        """Allow joint commands again after a stop or a reconnect (like a ``walk``)."""
        with self._lock:
            self._send(self.bridge.resume(time.monotonic()))
            self._refresh_link_state()

    def stop_robot(self):
        """Hold the robot now and ignore joint commands until :meth:`resume`."""
        with self._lock:
            self._send(self.bridge.on_stop(time.monotonic()))
            self._refresh_link_state()

    def status(self):
        """Bridge mode and every counter (core, link, camera, node), plain types."""
        with self._lock:
            status = self.bridge.status()
        status.update({f'link_{k}': v for k, v in self.link.counters.items()})
        status.update(self.counters)
        status['camera_frames_replaced'] = self._camera.replaced
        status['camera_worker_errors'] = self._camera.errors
        status['link_state'] = self.link_state
        status['link_refused'] = self.link.refused
        with self._clock_lock:
            estimator = self.clock_sync.estimator
            status.update({f'clock_sync_{k}': v for k, v in self.clock_sync.counters.items()})
            status['time_sync'] = self._time_sync
            status['clock_offset_s'] = estimator.offset_s
            status['clock_error_bound_s'] = estimator.error_bound_s
        return status

    # ------------------------------------------------------------------ link handlers
    def on_link_state(self, state, detail):
        with self._lock:  # one order of link states, whichever thread reports
            if state != 'up':
                self.bridge.on_session_down(time.monotonic())
            self._publish_link_state(state, detail)
            self._refresh_link_state()
        if self.link.refused:
            self.get_logger().error(f'HEXA link refused: {self.link.refused}; not retrying '
                                    f'(token from {self._token_source})')

    def on_priority_refused(self, priority, reason):
        self.get_logger().warning(
            f'link_thread_priority {priority}: {reason}; the link thread runs with normal '
            f'scheduling, so on a loaded machine its frames and heartbeats come late. Allow it '
            f'with CAP_SYS_NICE or an rtprio limit (ulimit -r {priority}), or set '
            f'link_thread_priority 0.')

    def on_welcome(self, msg, now):
        with self._clock_lock:
            self.clock_sync.reset()
            self._time_sync = proto.FEATURE_TIME_SYNC in msg['features']
        if not self._time_sync and not self._warned_no_time_sync:
            self._warned_no_time_sync = True
            self.get_logger().warning(
                'the robot skill does not offer time_sync (protocol revision 1.0): camera '
                'frames are stamped on arrival, later than they were taken (give the gait '
                'manager a longer settle_time_s)')
        with self._lock:
            out = self.bridge.on_session_up(np.asarray(msg['deg']), now, msg['max_rate_hz'])
            self._send(out)
        cam = msg['camera']
        if cam['width'] and (cam['width'], cam['height']) != self._intrinsics.size:
            self.get_logger().error(
                f'the robot announces {cam["width"]}x{cam["height"]} camera frames but '
                f'camera_file describes {self._intrinsics.width}x{self._intrinsics.height}; '
                f'frames will be dropped until camera_file matches the robot\'s camera')

    def on_robot_message(self, msg, now):
        kind = msg['type']
        if kind == proto.JOINT_STATE:
            deg = np.asarray(msg['deg'])
            with self._lock:
                self.bridge.on_robot_joints(deg, now)
                q = self.bridge.mapper.from_hexa(deg)
            # Stamped with the time the skill read (or commanded) them, like camera frames:
            # the feedback lags the robot by the link, and a consumer that took an arrival
            # stamp for the measurement time would take a leg still in its swing for one
            # that has landed (issue 25).
            stamp, _bound = self._stamp_robot_time(msg['t'], int(round(now * 1e9)),
                                                   'joint_state')
            self._joint_pub.publish(joint_state_from_array(q, stamp=stamp))
            self.counters['joint_states_published'] += 1
        elif kind == proto.HELD:
            with self._lock:
                counters = self.bridge.counters
                before = counters['robot_holds_superseded'] + counters['robot_holds_acknowledged']
                self.bridge.on_robot_held(np.asarray(msg['deg']), msg['reason'], now,
                                          msg.get('seq', proto.NO_SEQ))
                obeyed = before == (counters['robot_holds_superseded'] +
                                    counters['robot_holds_acknowledged'])
                self._refresh_link_state()
            if obeyed:
                reason = msg['reason'][:proto.MAX_REASON_LENGTH]
                self._warn(f'held {reason}', f'the robot holds ({reason}): joint commands wait '
                                             f'for walk, stand or photograph on gait_command')
        elif kind == proto.TIME_SYNC_REPLY:
            with self._clock_lock:
                used = self.clock_sync.on_reply(msg['seq'], msg['t0'], msg['t1'], msg['t2'], now)
                estimator = self.clock_sync.estimator
                offset, bound = estimator.offset_s, estimator.error_bound_s
            if used and not self._announced_clock:
                self._announced_clock = True
                self.get_logger().info(
                    f'clock sync: robot clock = bridge clock {offset:+.6f} s (within '
                    f'{bound * 1e3:.2f} ms); camera frames stamped with their capture time')
        elif kind == proto.ERROR:
            with self._lock:
                self.bridge.on_robot_error(msg['code'])
            self._warn(f'robot error {msg["code"]}',
                       f'robot error {msg["code"]}: {msg["message"][:200]}', 'error')

    def on_camera_frame(self, frame, received_ns):
        self._camera.put((frame, received_ns))

    def on_dropped(self, code, detail):
        self._warn(problem_kind(code, detail),
                   f'dropped a frame from the robot ({code}): {detail[:200]}')

    def on_malformed_held(self, detail, now):
        """The robot says it holds, in a frame that broke the schema: obeyed all the same
        (from the last known posture), never streamed over."""
        with self._lock:
            self.bridge.on_robot_held(None, 'malformed held', now)
            self._refresh_link_state()
        self._warn(f'held {problem_kind(proto.SCHEMA, detail)}',
                   f'the robot holds (its held broke the schema: {detail[:160]}): joint '
                   f'commands wait for walk, stand or photograph on gait_command')

    # ------------------------------------------------------------------ camera worker
    def _process_camera(self, frame, received_ns):
        image = cv2.imdecode(np.frombuffer(frame.jpeg, np.uint8), cv2.IMREAD_COLOR)
        if image is None or image.ndim != 3:
            self.counters['camera_undecodable'] += 1
            self._warn('camera undecodable', 'dropped a camera frame that does not decode as '
                                             'JPEG')
            return
        cam = self._intrinsics
        if (image.shape[1], image.shape[0]) != cam.size:
            self.counters['camera_size_mismatch'] += 1
            self._warn('camera size', f'dropped a {image.shape[1]}x{image.shape[0]} camera '
                                      f'frame: camera_file describes {cam.width}x{cam.height}',
                       'error')
            return
        stamp, bound = self._stamp_robot_time(frame.t, received_ns, 'camera')
        # One buffer for every frame: publish serialises synchronously, so it is free again.
        self._image_pub.publish(numpy_to_image(image, 'bgr8', stamp=stamp,
                                               frame_id=frames.CAMERA_OPTICAL,
                                               buffer=self._frame_buffer))
        self._info_pub.publish(camera_info(cam.width, cam.height, cam.fx, cam.fy, cam.cx,
                                           cam.cy, stamp=stamp, frame_id=frames.CAMERA_OPTICAL,
                                           distortion=cam.distortion))
        self.camera_latencies_ns.append((received_ns, time.monotonic_ns()))
        self.camera_stamps.append((frame.t, stamp.sec * 10 ** 9 + stamp.nanosec, bound,
                                   received_ns))
        self.counters['camera_published'] += 1

    def _stamp_robot_time(self, robot_t, received_ns, kind):
        """ROS stamp of a robot message: its robot time ``robot_t`` (s, the skill's clock:
        a camera frame's capture, a ``joint_state``'s reading) when the clock is synced,
        else its arrival ``received_ns`` (monotonic ns).

        Parameters
        ----------
        robot_t : float
        received_ns : int
        kind : str
            ``camera`` or ``joint_state``: names the counters ``<kind>_stamped_capture``,
            ``<kind>_stamped_arrival`` and ``<kind>_stamp_implausible``.

        Returns
        -------
        (builtin_interfaces.msg.Time, float or None)
            The stamp and the bound on its clock-sync error (s; None for an arrival stamp).
        """
        with self._clock_lock:
            capture = self.clock_sync.estimator.to_local(robot_t) if self._time_sync else None
            bound = self.clock_sync.estimator.error_bound_s
        now_ns = time.monotonic_ns()
        ros_now = self.get_clock().now()
        arrival_age_s = (now_ns - received_ns) * 1e-9
        age_s = arrival_age_s
        if capture is not None:
            capture_age_s = now_ns * 1e-9 - capture
            # Taken after it arrived, or a minute before: not this clock (a skill restarted
            # without a new session, or a wrong t); the arrival is the safer stamp.
            if capture_age_s < arrival_age_s - bound - 1e-3 or capture_age_s > 60.0:
                self.counters[f'{kind}_stamp_implausible'] += 1
                self._warn(f'{kind} stamp', f'{kind} time {robot_t:.6f} s maps '
                                            f'{capture_age_s:+.3f} s before now, arrival '
                                            f'{arrival_age_s:.3f} s: stamped on arrival')
                capture = None
            else:
                age_s = capture_age_s
        self.counters[f'{kind}_stamped_capture' if capture is not None
                      else f'{kind}_stamped_arrival'] += 1
        stamp = ros_now - Duration(nanoseconds=int(round(age_s * 1e9)))
        return stamp.to_msg(), (bound if capture is not None else None)

    # ------------------------------------------------------------------ shutdown
    def destroy_node(self):
        """Hold the robot, close the link, stop the worker threads, then destroy the node."""
        with self._lock:
            if self.bridge.mode.value != 'disconnected':
                self._send(self.bridge.on_stop(time.monotonic(), 'shutdown'))
        self.link.stop()
        self._camera.stop()
        return super().destroy_node()


def main(args=None):
    return run_node(HexaBridgeNode, args, config_errors=(ValueError,), multithreaded=False)


if __name__ == '__main__':
    sys.exit(main())
