"""perception_node: camera frames in, hole period, spacing and hole positions out.

Subscribes ``CAMERA_IMAGE`` (sensor QoS, newest frame only) and publishes, per accepted frame
and in this order, ``HOLES`` (stamped with the source image's time), ``HOLE_PERIOD``,
``HOLE_SPACING`` and ``HOLE_CONFIDENCE``; ``PERCEPTION_DEBUG_IMAGE`` only while someone
subscribes to it (see :mod:`hexfft_interfaces.topics`).

Where the view holds a change of spacing, ``HOLE_PERIOD`` is the period of the run of holes
the feet meet next and ``HOLES`` carries every hole; ``PERCEPTION_STATUS`` names the runs and
the next field's period once two of its spacings are seen (:mod:`.fields`).

Only frames whose camera pose is the calibrated one are measured and published: with
``require_photograph_posture`` (the default) a frame counts when its stamp lies in the CPG's
photograph posture (``GAIT_STATE``), at least ``settle_time_s`` after it was reported and, once
``JOINT_STATES`` and ``JOINT_COMMANDS`` are seen, after the first joint measurement within
``posture_tolerance_rad`` of the command (:mod:`.pose_gate`). Every other frame is counted,
not processed, and ``PERCEPTION_STATUS`` (JSON) says how many and why. ``GAIT_STATE`` and
``JOINT_COMMANDS`` count only while the CPG is their one publisher
(:mod:`hexfft_interfaces.command_sources`): a ``gait_state`` that comes while another node
publishes there too ends the known posture (``gait_state_refused``) until the owner's next.

Threading: the subscription callback only stores the message (microseconds) in its own callback
group; a worker thread owned by the node takes the newest stored frame, at most
``max_rate_hz`` times a second, and runs the pipeline. Frames that arrive meanwhile replace the
stored one, so stale frames are dropped, never queued, and no executor thread is ever blocked
by image processing: a CPG timer in the same process keeps its 100 Hz with any executor
(a MultiThreadedExecutor is still recommended when several nodes share a process).

With ``pipeline_process`` true the worker thread hands each frame to a child process (one
spawned worker, :class:`concurrent.futures.ProcessPoolExecutor`) and waits for the result with
the GIL released, so the pipeline's Python no longer competes for the GIL with other nodes of
this process (a CPG tick thread); the node, its topics and its threads stay in this process.
The frame and the result are pickled (a 640x480 frame: a fraction of a millisecond). The node's
constructor waits until the child has started (imports: 1-3 s), so the first frame after start
is processed at once; a child that dies is started again (logged) and the frame is skipped, and
so is a child that gives no result within ``child_timeout_s`` (hung, or stopped with SIGSTOP):
it is killed first. ``PERCEPTION_STATUS`` counts the restarts and says why the last one was.

Frames whose size is not the calibration's, or a rescale of it at the same aspect ratio, are
refused (counted as errors, logged); log lines about bad input are rate-limited per reason
(:class:`hexfft_interfaces.logs.ReasonLogger`), so one kind of error never hides another.

Parameters: :mod:`hexfft_perception.perception_parameters` (shipped in
``config/perception.yaml``, listed in ``docs/parameters.md``), checked at start (a bad value:
:class:`PerceptionConfigError`, exit status 2 from ``main``). ``min_confidence`` and
``max_rate_hz`` change live with ``ros2 param set``; the others are read-only.
"""

from __future__ import annotations

import concurrent.futures
import json
import multiprocessing
import os
import signal
import sys
import threading
import time
from concurrent.futures.process import BrokenProcessPool

import cv2
import numpy as np
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from std_msgs.msg import Float64, String

from hexfft_interfaces import topics
from hexfft_interfaces.command_sources import create_owned_subscription
from hexfft_interfaces.holes import holes_to_pose_array
from hexfft_interfaces.image import image_to_numpy, numpy_to_image
from hexfft_interfaces.joints import array_from_joint_state
from hexfft_interfaces.logs import ReasonLogger
from hexfft_interfaces.parameters import ParameterError
from hexfft_interfaces.ros import create_publisher, create_subscription, run_node
from hexfft_interfaces.stamps import stamp_to_seconds

from .birdseye import CalibrationError, load_calibration
from .debug_view import annotate_crop
from .perception_parameters import SCHEMA, pitch_check_config
from .pipeline import HolePipeline, PinholeScale, PipelineConfig
from .pose_gate import PHOTOGRAPH_STATE, REASONS, GateConfig, PoseGate
from .segmentation import SegmentationConfig

_TO_BGR = {
    'bgr8': None,
    '8UC3': None,
    'rgb8': cv2.COLOR_RGB2BGR,
    'bgra8': cv2.COLOR_BGRA2BGR,
    'rgba8': cv2.COLOR_RGBA2BGR,
}


_WORKER_PIPELINE = None


def _init_worker(pipeline):
    """Child process: keep the pipeline (sent once, pickled) for every frame."""
    global _WORKER_PIPELINE
    # Ctrl-C reaches the whole process group: the node shuts its child down, so the child
    # must not die of it first (with a KeyboardInterrupt traceback) while a frame is in flight.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    cv2.setNumThreads(1)
    _WORKER_PIPELINE = pipeline
    # The worker holds both ends of its task queue, so a node killed outright (SIGKILL, a
    # crash) never closes it: without this it waited for frames forever, an orphan.
    threading.Thread(target=_exit_with_parent, args=(os.getppid(),), daemon=True,
                     name='perception-worker-parent-watch').start()


def _exit_with_parent(parent_pid, poll_s=0.5):
    """Child process: end once the parent has gone (the child is then reparented)."""
    while os.getppid() == parent_pid:
        time.sleep(poll_s)
    os._exit(0)


def _process_in_worker(image, keep_images, pose_key):
    """Child process: one frame through the pipeline."""
    return _WORKER_PIPELINE.process(image, keep_images=keep_images, pose_key=pose_key)


def _worker_pid():
    """Child process: its pid once the initializer ran (0 before; the constructor waits)."""
    return os.getpid() if _WORKER_PIPELINE is not None else 0


def _stop_pool(pool, grace_s):
    """Shut a pipeline pool down: its child may finish the frame in hand for up to
    ``grace_s`` seconds, then it is killed (a hung or stopped child never ends by itself)."""
    # ProcessPoolExecutor keeps its processes in _processes (CPython); shutdown() alone
    # waits for a hung child forever, or returns leaving it running.
    processes = list((getattr(pool, '_processes', None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + grace_s
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join(5.0)


WORKER_START_TIMEOUT_S = 60.0
"""How long the constructor waits for the pipeline's child process to start."""


class PerceptionConfigError(ValueError):
    """A parameter of perception_node is invalid; the message says which and how to fix it."""


class PipelineChildError(RuntimeError):
    """The pipeline's child process died or hung on a frame (it has been replaced)."""


class PerceptionNode(Node):
    """Hole period from camera frames (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('perception_node', **kwargs)
        values = self._declare_parameters()
        self._pipeline, self._min_confidence, self._min_interval, self._warn_period = (
            self._read_parameters(values))
        self._log = ReasonLogger(self.get_logger(), self._warn_period)
        self._child_timeout = values['child_timeout_s']
        self._child = {'pid': 0, 'restarts': 0, 'last_failure': ''}
        self.add_on_set_parameters_callback(SCHEMA.on_set_callback(apply=self._apply_parameter))
        self._holes_pub = create_publisher(self, topics.HOLES)
        self._period_pub = create_publisher(self, topics.HOLE_PERIOD)
        self._spacing_pub = create_publisher(self, topics.HOLE_SPACING)
        self._confidence_pub = create_publisher(self, topics.HOLE_CONFIDENCE)
        self._debug_pub = create_publisher(self, topics.PERCEPTION_DEBUG_IMAGE)
        self._status_pub = create_publisher(self, topics.PERCEPTION_STATUS)
        self._condition = threading.Condition()
        self._latest = None
        self._stopping = False
        self._stats = {'received': 0, 'dropped': 0, 'processed': 0, 'published': 0,
                       'rejected': 0, 'errors': 0, 'not_in_pose': 0, 'pitch_refused': 0}
        self._last_pitch = None
        self._last_fields = {'runs': [], 'next_period_m': None}
        self._not_in_pose = dict.fromkeys(REASONS, 0)
        self._last_refusal = ''
        self._joint_command = None
        self._joints_seen = False
        self._pose_group = MutuallyExclusiveCallbackGroup()
        if self._require_pose:
            # The pose is known from the CPG's own topics only: while a second publisher
            # shares one, its messages are refused and the posture counts as unknown.
            create_owned_subscription(self, topics.GAIT_STATE, self._on_gait_state,
                                      on_refused=self._on_gait_state_refused,
                                      callback_group=self._pose_group)
            create_owned_subscription(self, topics.JOINT_COMMANDS, self._on_joint_commands,
                                      on_refused=self._on_joint_commands_refused,
                                      callback_group=self._pose_group)
            create_subscription(self, topics.JOINT_STATES, self._on_joint_states,
                                callback_group=self._pose_group)
        self._pool = None
        if self._use_process:
            self._pool, self._child['pid'] = self._start_pool()
        self._image_group = MutuallyExclusiveCallbackGroup()
        self._image_sub = create_subscription(self, topics.CAMERA_IMAGE, self._on_image,
                                              callback_group=self._image_group)
        self._worker = threading.Thread(target=self._work, name='perception_worker',
                                        daemon=True)
        self._worker.start()
        cal = self._pipeline.calibration
        self.get_logger().info(
            f'calibration {self.get_parameter("calibration_file").value}: camera '
            f'{cal.image_size[0]}x{cal.image_size[1]}, bird\'s-eye {cal.birdseye_size[0]}x'
            f'{cal.birdseye_size[1]} px at {cal.scale:g} px/m; at most '
            f'{1.0 / self._min_interval:g} Hz, min confidence {self._min_confidence:g}, '
            + ('lens undistorted in the warp, ' if cal.has_intrinsics else
               'no intrinsics in the calibration (an ideal pinhole is assumed), ')
            + ('frames measured only in the settled photograph posture' if self._require_pose
               else 'every frame measured (require_photograph_posture false)')
            + ('; camera pitch checked from the holes' if cal.has_intrinsics and
               self._pipeline.config.pitch_check is not None else
               f'; pitch check {self._pitch_note}' if self._pitch_note else '')
            + (f'; pipeline in child process {self._child["pid"]} (hung after '
               f'{self._child_timeout:g} s)' if self._pool is not None else ''))

    # -- parameters ---------------------------------------------------------------------------

    def _declare_parameters(self):
        try:
            return SCHEMA.declare(self)
        except ParameterError as exc:
            raise PerceptionConfigError(str(exc)) from None

    def _apply_parameter(self, name, value):
        """A live parameter changed through ``ros2 param set`` (the worker reads both per
        frame)."""
        if name == 'min_confidence':
            self._min_confidence = value
        elif name == 'max_rate_hz':
            self._min_interval = 1.0 / value
        self.get_logger().info(f'parameter {name} set to {value!r}')

    def _read_parameters(self, p):
        """The pipeline and settings from the declared values (each checked by the schema)."""
        self._require_pose = p['require_photograph_posture']
        self._gate = PoseGate(GateConfig(settle_time_s=p['settle_time_s'],
                                         posture_tolerance_rad=p['posture_tolerance_rad']))
        pinhole = None
        if p['metric'] == 'pinhole':
            pinhole = PinholeScale(p['focal_px'], p['pinhole_distance_m'])
        try:
            segmentation = SegmentationConfig(hsv_lower=tuple(p['hsv_lower']),
                                              hsv_upper=tuple(p['hsv_upper']))
        except (TypeError, ValueError) as exc:
            raise PerceptionConfigError(f'parameters hsv_lower/hsv_upper: {exc}') from None
        try:
            calibration = load_calibration(p['calibration_file'])
        except CalibrationError as exc:
            raise PerceptionConfigError(
                f'parameter calibration_file: {exc} Then start the node with '
                f'--ros-args -p calibration_file:=/path/to/calibration.yaml') from None
        self._pitch_note = ''
        pitch_check = None
        if p['pitch_check']:
            if not calibration.has_intrinsics:
                self._pitch_note = ('off: the calibration has no intrinsics (calibrate '
                                    '--camera-info)')
            elif pinhole is not None:
                self._pitch_note = 'off: metric pinhole'
            else:
                pitch_check = pitch_check_config(p)
        pipeline = HolePipeline(calibration, PipelineConfig(
            segmentation=segmentation, method=p['method'], pinhole=pinhole,
            pitch_check=pitch_check))
        self._use_process = p['pipeline_process']
        return pipeline, p['min_confidence'], 1.0 / p['max_rate_hz'], p['warn_period_s']

    def _start_pool(self):
        """The pipeline's child process, started and ready (spawn, not fork: forking a process
        with DDS and executor threads is unsafe); returns (pool, the child's pid)."""
        pool = concurrent.futures.ProcessPoolExecutor(
            max_workers=1, mp_context=multiprocessing.get_context('spawn'),
            initializer=_init_worker, initargs=(self._pipeline,))
        try:
            pid = pool.submit(_worker_pid).result(timeout=WORKER_START_TIMEOUT_S)
            if not pid:
                raise RuntimeError('the initializer did not run')
        except Exception as exc:
            _stop_pool(pool, grace_s=0.0)
            raise PerceptionConfigError(
                f'pipeline_process: the pipeline\'s child process did not start ({exc!r}). '
                f'The child is spawned and imports the main script again: a script that '
                f'creates the node must do so under `if __name__ == \'__main__\':`. Or set '
                f'pipeline_process false to run the pipeline in this process') from None
        return pool, pid

    def _process_in_child(self, image, want_debug, pose_key):
        """One frame through the child; a child that died or hangs is replaced
        (:class:`PipelineChildError`: this frame is skipped)."""
        future = self._pool.submit(_process_in_worker, image, want_debug, pose_key)
        try:
            return future.result(timeout=self._child_timeout)
        except BrokenProcessPool:
            failure, action = 'died', 'started'
        except concurrent.futures.TimeoutError:
            failure = (f'gave no result for a frame in {self._child_timeout:g} s (hung or '
                       f'stopped)')
            action = 'killed it and started'
        if self._stopping:
            raise PipelineChildError(failure)
        old = self._child['pid']
        _stop_pool(self._pool, grace_s=0.0)
        self._pool, pid = self._start_pool()
        with self._condition:
            self._child.update(pid=pid, restarts=self._child['restarts'] + 1,
                               last_failure=f'process {old} {failure}')
        self._log.error(f'the pipeline\'s child process {old} {failure}: {action} process '
                        f'{pid} (this frame is skipped)', key='child')
        raise PipelineChildError(failure)

    # -- frames -------------------------------------------------------------------------------

    def _on_image(self, msg):
        with self._condition:
            self._stats['received'] += 1
            if self._latest is not None:
                self._stats['dropped'] += 1
            self._latest = msg
            self._condition.notify()

    def _now_s(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_gait_state(self, msg):
        with self._condition:
            self._gate.on_gait_state(msg.data, self._now_s())

    def _on_gait_state_refused(self, _msg):
        with self._condition:
            self._gate.on_gait_state_refused(self._now_s())

    def _on_joint_commands(self, msg):
        self._joint_command = msg  # converted only when a measurement is compared with it

    def _on_joint_commands_refused(self, _msg):
        self._joint_command = None  # no posture settles against a command of unknown origin

    def _on_joint_states(self, msg):
        command = self._joint_command
        if command is None:
            return
        if self._gate.state != PHOTOGRAPH_STATE:
            # Only the posture's own measurements matter: no conversions at 100 Hz while the
            # robot walks (this callback shares the process with the CPG's tick).
            self._joints_seen = True
            return
        try:
            error = float(np.max(np.abs(array_from_joint_state(msg)
                                        - array_from_joint_state(command))))
        except ValueError as exc:
            self._log.warning(f'ignoring joint_states for the posture check: {exc}')
            return
        stamp = stamp_to_seconds(msg.header.stamp) or self._now_s()
        with self._condition:
            self._joints_seen = True
            self._gate.on_posture_error(error, stamp)

    def stats(self):
        """Counters: received, dropped (replaced before processing), processed, published,
        rejected (no holes / low confidence), errors (bad frames) and not_in_pose (frames
        taken out of the settled photograph posture, not processed)."""
        with self._condition:
            return dict(self._stats)

    def status(self):
        """The ``PERCEPTION_STATUS`` payload (a dict)."""
        with self._condition:
            return {
                'frames': {k: self._stats[k] for k in ('received', 'dropped', 'processed',
                                                       'published', 'errors')},
                'not_published': {'not_in_pose': dict(self._not_in_pose),
                                  'no_estimate_or_low_confidence': self._stats['rejected'],
                                  'pitch_check': self._stats['pitch_refused'],
                                  'errors': self._stats['errors']},
                'last_refusal': self._last_refusal,
                # The camera pitch against the calibration's (pose_check), from the last
                # frame that had holes to check: estimate (rad), its effect on the period (m).
                # The runs of one spacing in the last measured view, nearest first (two or
                # more where the spacing changes: hole_period is then the first run's), and
                # the next field's period once its run has two spacings.
                'fields': dict(self._last_fields),
                'pitch_check': (self._last_pitch if self._last_pitch is not None else
                                {'enabled': self._pipeline.config.pitch_check is not None,
                                 'note': self._pitch_note}),
                'require_photograph_posture': self._require_pose,
                'gait_state': self._gate.state,
                'joint_feedback': self._joints_seen,
                'child_process': dict(self._child) if self._pool is not None else None,
            }

    def _publish_status(self):
        self._status_pub.publish(String(data=json.dumps(self.status())))

    def _pose_refusal(self, msg):
        """Why the frame's camera pose is not the calibrated one ('' when it is)."""
        if not self._require_pose:
            return ''
        with self._condition:
            reason = self._gate.check(stamp_to_seconds(msg.header.stamp),
                                      joints_expected=self._joints_seen)
            if reason:
                self._stats['not_in_pose'] += 1
                self._not_in_pose[reason] += 1
                self._last_refusal = reason
        return reason

    def _pose_key(self, msg):
        """The photograph posture a frame belongs to (None: every frame measured)."""
        if not self._require_pose:
            return None
        with self._condition:
            return self._gate.posture_of(stamp_to_seconds(msg.header.stamp))

    def _work(self):
        next_allowed = 0.0
        while True:
            with self._condition:
                while not self._stopping and (
                        self._latest is None or time.monotonic() < next_allowed):
                    timeout = None if self._latest is None else next_allowed - time.monotonic()
                    self._condition.wait(timeout)
                if self._stopping:
                    return
                msg, self._latest = self._latest, None
            if self._pose_refusal(msg):
                # Not measured at all: the next frame may be the first one in the posture.
                self._publish_status()
                continue
            next_allowed = time.monotonic() + self._min_interval
            try:
                self._process(msg)
                self._publish_status()
            except PipelineChildError:
                if self._stopping:
                    return
                with self._condition:
                    self._stats['errors'] += 1
                self._publish_status()
            except Exception as exc:  # noqa: BLE001 - one bad frame must not stop the node
                if not rclpy.ok(context=self.context) or self._stopping:
                    return
                with self._condition:
                    self._stats['errors'] += 1
                self._log.error(f'frame skipped after an unexpected error: {exc!r}')

    def _process(self, msg):
        log = self.get_logger()
        try:
            image = self._to_bgr(msg)
            want_debug = self._debug_pub.get_subscription_count() > 0
            pose_key = self._pose_key(msg)
            if self._pool is not None:
                result = self._process_in_child(image, want_debug, pose_key)
            else:
                result = self._pipeline.process(image, keep_images=want_debug,
                                                pose_key=pose_key)
        except ValueError as exc:  # bad encoding, truncated data, size, ... (and calibration)
            with self._condition:
                self._stats['errors'] += 1
            self._log.warning(f'frame skipped: {exc}')
            return
        with self._condition:
            self._stats['processed'] += 1
        if want_debug:
            self._debug_pub.publish(numpy_to_image(annotate_crop(result), 'bgr8',
                                                   stamp=msg.header.stamp,
                                                   frame_id=msg.header.frame_id))
        with self._condition:
            if result.pitch_check is not None:
                self._last_pitch = {'enabled': True, **result.pitch_check.as_dict()}
            if result.runs:
                self._last_fields = {'runs': [run.as_dict() for run in result.runs],
                                     'next_period_m': (float(result.next_period_m) if
                                                       np.isfinite(result.next_period_m) else
                                                       None)}
        if not result.ok and result.pitch_check is not None and not result.pitch_check.ok \
                and result.n_holes >= 2:
            with self._condition:
                self._stats['pitch_refused'] += 1
                self._last_refusal = result.reason
            log.warning(f'estimate {result.period_m:.4f} m not published: {result.reason}',
                        throttle_duration_sec=self._warn_period)
            return
        if not result.ok:
            with self._condition:
                self._stats['rejected'] += 1
            self._log.warning(f'no estimate: {result.reason}; check the camera view and the '
                              f'HSV bounds')
            return
        if result.confidence < self._min_confidence:
            with self._condition:
                self._stats['rejected'] += 1
            # A note, not a warning: the gait manager says when it waited for an estimate in
            # vain.
            self._log.info(f'estimate {result.period_m:.4f} m dropped: confidence '
                           f'{result.confidence:.2f} < min_confidence {self._min_confidence:g}')
            return
        self._holes_pub.publish(holes_to_pose_array(
            result.hole_centres_x, result.hole_centres_y, line_yaw=result.line_yaw_rad,
            stamp=msg.header.stamp))
        self._period_pub.publish(Float64(data=float(result.period_m)))
        self._spacing_pub.publish(Float64(data=float(result.spacing_m)))
        self._confidence_pub.publish(Float64(data=float(result.confidence)))
        with self._condition:
            self._stats['published'] += 1
        log.debug(f'period {result.period_m:.4f} m, spacing {result.spacing_m:.4f} m, '
                  f'confidence {result.confidence:.2f}, {result.timings_ms["total"]:.1f} ms')

    @staticmethod
    def _to_bgr(msg):
        if msg.encoding not in _TO_BGR:
            raise ValueError(f'encoding {msg.encoding!r} is not a colour image; the hole mask '
                             f'needs one of {sorted(_TO_BGR)}')
        image = image_to_numpy(msg)
        code = _TO_BGR[msg.encoding]
        return image if code is None else cv2.cvtColor(image, code)

    def stop_pipeline(self, grace_s=1.0):
        """Stop the worker thread and the child process (idempotent; no ROS call, so a
        caller may run it beside other nodes' teardown). The child may finish the frame in
        hand for up to ``grace_s`` seconds; a hung one is killed."""
        with self._condition:
            self._stopping = True
            self._condition.notify_all()
        pool = self._pool
        if pool is not None:
            _stop_pool(pool, grace_s=grace_s)
        if self._worker.is_alive() and threading.current_thread() is not self._worker:
            self._worker.join(timeout=5.0)
        if self._pool is not None and self._pool is not pool:  # started while stopping
            _stop_pool(self._pool, grace_s=0.0)

    def destroy_node(self):
        self.stop_pipeline()
        return super().destroy_node()


def main(args=None):
    return run_node(PerceptionNode, args, config_errors=(PerceptionConfigError,),
                    multithreaded=True)


if __name__ == '__main__':
    sys.exit(main())
