"""``python -m hexfft_bringup.tools.bench_cpg``: timing of cpg_node's 100 Hz joint commands.

Prints, per configuration (each in its own rclpy Context on loopback, spun with
:class:`hexfft_interfaces.ros.ExecutorSet`, one thread per callback group):

- ``bare``: a bare rclpy 100 Hz timer publishing an 18-joint JointState (the baseline,
  measured in the same run);
- ``bare-thread``: the same publish from a :class:`hexfft_cpg.ticker.DeadlineTicker` with
  cpg_node's tick-thread priority (the baseline of the CPG's own tick source);
- ``cpg``: CpgNode walking, nothing else in the process;
- ``cpg+perception``: CpgNode walking while a PerceptionNode in the same process processes
  the rendered 640x480 frames sent at 30 per second (rendered once up front and published from
  a separate process, so the publisher's cost does not count against the CPG; the frames
  cross in shared memory through hexfft's Fast DDS profile, see
  :func:`hexfft_interfaces.network.ensure_large_sample_transport`; the table says how many
  arrived and were processed).

Figures: publish rate over the message stamps (Hz), stamp interval p50 / p99 / max (ms), CPU
per tick of the tick callback (thread time, ms) and the process CPU (% of one core); the notes
name the tick source (rclpy timer, or tick thread and its SCHED_FIFO priority where granted)
and the interpreter's switch interval. ``--tick``, ``--priority`` and ``--switch-interval-ms``
change them for comparisons. Targets (issue 4): 100 +/- 0.2 Hz, p99 <= 10.5 ms, max <= 12 ms.
Nothing here asserts; it prints.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import sys
import tempfile
import threading
import time

import numpy as np

TARGETS = {'rate_hz': (99.8, 100.2), 'p99_ms': 10.5, 'max_ms': 12.0}
CONFIGURATIONS = ('bare', 'bare-thread', 'cpg', 'cpg+perception')
FRAME_RATE_HZ = 30.0


def interval_stats(stamps_s):
    """Rate and interval percentiles of a stamp sequence.

    Parameters
    ----------
    stamps_s : array_like, shape (n,)
        Message stamps (s), in arrival order.

    Returns
    -------
    dict
        ``messages``, ``rate_hz``, ``p50_ms``, ``p99_ms``, ``max_ms`` (NaN with < 3 stamps).
    """
    stamps = np.asarray(stamps_s, dtype=float)
    if stamps.size < 3:
        nan = float('nan')
        return {'messages': int(stamps.size), 'rate_hz': nan, 'p50_ms': nan, 'p99_ms': nan,
                'max_ms': nan}
    intervals = np.diff(stamps) * 1e3
    return {'messages': int(stamps.size),
            'rate_hz': float((stamps.size - 1) / (stamps[-1] - stamps[0])),
            'p50_ms': float(np.percentile(intervals, 50)),
            'p99_ms': float(np.percentile(intervals, 99)),
            'max_ms': float(intervals.max())}


def _frame_publisher(domain_id, stop, ready, rate_hz, n_frames):
    """Child process: render frames once, then publish them on CAMERA_IMAGE at ``rate_hz``."""
    from hexfft_interfaces import ensure_local_discovery

    ensure_local_discovery()
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    from hexfft_interfaces import topics
    from hexfft_interfaces.image import numpy_to_image
    from hexfft_interfaces.ros import create_publisher
    from hexfft_perception import render, scenes
    from hexfft_perception.camera import DEFAULT_MOUNT, CameraIntrinsics

    intrinsics = CameraIntrinsics.centred(640, 480)
    messages = []
    for seed in range(n_frames):
        rng = np.random.default_rng(900 + seed)
        scene = scenes.random_hole_scene(rng)
        frame = render.render(intrinsics, DEFAULT_MOUNT.pose(), scene.scene,
                              scenes.HARD_EFFECTS, rng=rng)
        messages.append(numpy_to_image(frame, 'bgr8'))
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = Node('cpg_bench_camera', context=context)
    pub = create_publisher(node, topics.CAMERA_IMAGE)
    ready.set()
    try:
        next_time = time.monotonic()
        i = 0
        while not stop.is_set():
            msg = messages[i % len(messages)]
            msg.header.stamp = node.get_clock().now().to_msg()
            pub.publish(msg)
            i += 1
            next_time += 1.0 / rate_hz
            stop.wait(max(0.0, next_time - time.monotonic()))
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


class _BareTimerNode:
    """Baseline: a bare 100 Hz timer publishing the 18-joint JointState (built lazily)."""

    @staticmethod
    def make(context, thread_priority=None):
        """The baseline node; with ``thread_priority`` (int) a DeadlineTicker publishes."""
        from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
        from rclpy.node import Node

        from hexfft_interfaces import topics
        from hexfft_interfaces.joints import joint_state_from_array
        from hexfft_interfaces.ros import create_publisher

        node = Node('cpg_bench_bare_timer', context=context)
        pub = create_publisher(node, topics.JOINT_COMMANDS)
        q = np.zeros((6, 3))
        cpu = {'ticks': 0, 'cpu_s': 0.0}

        def tick():
            start = time.thread_time()
            pub.publish(joint_state_from_array(q, node.get_clock().now().to_msg()))
            cpu['ticks'] += 1
            cpu['cpu_s'] += time.thread_time() - start

        node.bench_cpu = cpu
        node.bench_ticker = None
        if thread_priority is None:
            node.create_timer(0.01, tick, callback_group=MutuallyExclusiveCallbackGroup())
        else:
            from hexfft_cpg.ticker import DeadlineTicker

            node.bench_ticker = DeadlineTicker(0.01, tick, priority=thread_priority,
                                               name='bench_tick').start()
        return node


def run_configuration(name, seconds, domain_id, calibration_file=None, tick_thread=None,
                      tick_priority=None, switch_interval_s=None, perception_process=True,
                      tick_spin_s=None):
    """Measure one configuration in a fresh Context.

    Parameters
    ----------
    name : {'bare', 'bare-thread', 'cpg', 'cpg+perception'}
    seconds : float
        Measured time after warm-up (walking, frames flowing).
    domain_id : int
    calibration_file : str, optional
        Bird's-eye calibration for the perception node (needed for ``cpg+perception``).
    tick_thread : bool or None
        CpgNode's ``tick_thread`` (None: its default, the tick thread under system time).
    tick_spin_s : float or None
        CpgNode's ``tick_spin_s`` parameter (None: its default).
    tick_priority : int or None
        CpgNode's ``tick_thread_priority`` parameter (None: its default).
    switch_interval_s : float or None
        ``ExecutorSet(switch_interval_s=...)`` (None: leave the interpreter's, 5 ms).
    perception_process : bool
        The perception node's ``pipeline_process`` (its pipeline in a child process).

    Returns
    -------
    dict
        :func:`interval_stats` plus ``cpu_per_tick_ms``, ``process_cpu_pct`` and, with
        perception, ``frames_processed_hz``.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from std_msgs.msg import String

    from hexfft_interfaces import GaitCommand, topics
    from hexfft_interfaces.ros import ExecutorSet, create_publisher, create_subscription
    from hexfft_interfaces.stamps import stamp_to_seconds

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    nodes, spinners, camera, stop = [], None, None, None
    stamps = []
    recording = threading.Event()
    result = {'name': name}
    try:
        probe = Node('cpg_bench_probe', context=context)
        nodes.append(probe)

        def on_joints(msg):
            if recording.is_set():
                stamps.append(stamp_to_seconds(msg.header.stamp))

        create_subscription(probe, topics.JOINT_COMMANDS, on_joints)
        command_pub = create_publisher(probe, topics.GAIT_COMMAND)
        if name == 'bare':
            subject = _BareTimerNode.make(context)
        elif name == 'bare-thread':
            from hexfft_cpg.cpg_node import _PARAMETERS

            default_priority = _PARAMETERS['tick_thread_priority'][1]
            subject = _BareTimerNode.make(context, thread_priority=(
                default_priority if tick_priority is None else int(tick_priority)))
        else:
            from hexfft_cpg.cpg_node import CpgNode

            overrides = [] if tick_priority is None else [
                Parameter('tick_thread_priority', value=int(tick_priority))]
            if tick_spin_s is not None:
                overrides.append(Parameter('tick_spin_s', value=float(tick_spin_s)))
            subject = CpgNode(context=context, tick_thread=tick_thread,
                              parameter_overrides=overrides)
        nodes.append(subject)
        perception = None
        if name == 'cpg+perception':
            from hexfft_perception.perception_node import PerceptionNode

            perception = PerceptionNode(context=context, parameter_overrides=[
                Parameter('calibration_file', value=calibration_file),
                Parameter('max_rate_hz', value=FRAME_RATE_HZ * 2),
                Parameter('pipeline_process', value=bool(perception_process)),
                # The load under test is a frame processed while the CPG walks.
                Parameter('require_photograph_posture', value=False)])
            nodes.append(perception)
        spinners = ExecutorSet(context=context, switch_interval_s=switch_interval_s)
        for node in nodes:
            spinners.add_node(node)
        spinners.start()
        deadline = time.monotonic() + 20.0
        while probe.count_publishers(topics.JOINT_COMMANDS.name) < 1 or (
                not name.startswith('bare') and command_pub.get_subscription_count() < 1):
            if time.monotonic() > deadline:
                raise RuntimeError(f'{name}: discovery did not complete in 20 s')
            time.sleep(0.01)
        if not name.startswith('bare'):
            command_pub.publish(String(data=str(GaitCommand.WALK)))
            while subject.status()['state'] != 'walking':
                if time.monotonic() > deadline:
                    raise RuntimeError(f'{name}: cpg_node did not start walking')
                time.sleep(0.01)
        if perception is not None:
            ctx = multiprocessing.get_context('spawn')
            stop, ready = ctx.Event(), ctx.Event()
            camera = ctx.Process(target=_frame_publisher, name='cpg_bench_camera',
                                 args=(domain_id, stop, ready, FRAME_RATE_HZ, 8), daemon=True)
            camera.start()
            if not ready.wait(120.0):
                raise RuntimeError('camera process did not start')
            while perception._stats['processed'] < 3:
                if time.monotonic() > deadline + 120.0:
                    raise RuntimeError('perception_node processed no frames')
                time.sleep(0.01)
        time.sleep(0.5)  # warm-up
        cpu_before = _tick_cpu(subject)
        stats = perception.stats() if perception is not None else {}
        frames_before = stats.get('processed', 0)
        received_before = stats.get('received', 0)
        process_before, wall_before = time.process_time(), time.monotonic()
        recording.set()
        time.sleep(seconds)
        recording.clear()
        process_cpu = time.process_time() - process_before
        wall = time.monotonic() - wall_before
        cpu_after = _tick_cpu(subject)
        result.update(interval_stats(stamps))
        ticks = max(cpu_after[0] - cpu_before[0], 1)
        result['cpu_per_tick_ms'] = (cpu_after[1] - cpu_before[1]) * 1e3 / ticks
        result['process_cpu_pct'] = 100.0 * process_cpu / wall
        if perception is not None:
            stats = perception.stats()
            result['frames_received_hz'] = (stats['received'] - received_before) / wall
            result['frames_processed_hz'] = (stats['processed'] - frames_before) / wall
            result['perception_process'] = bool(perception_process)
        if getattr(subject, 'bench_ticker', None) is not None:
            result['tick_source'] = 'thread'
            result['tick_priority'] = subject.bench_ticker.priority
        elif name == 'bare':
            result['tick_source'] = 'timer'
        else:
            status = subject.status()
            result['tick_source'] = status['tick_source']
            result['tick_priority'] = status['tick_priority']
            result['tick_spin_ms'] = status['tick_spin_s'] * 1e3
        result['switch_interval_ms'] = (switch_interval_s or sys.getswitchinterval()) * 1e3
        result['executor_errors'] = [repr(e) for e in spinners.errors]
    finally:
        if stop is not None:
            stop.set()
        if camera is not None:
            camera.join(timeout=10.0)
            if camera.is_alive():
                camera.terminate()
        if spinners is not None:
            spinners.shutdown(timeout_sec=5.0)
        for node in nodes:
            if getattr(node, 'bench_ticker', None) is not None:
                node.bench_ticker.stop()
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    return result


def _tick_cpu(node):
    """(ticks, timer-callback CPU seconds) so far."""
    if hasattr(node, 'bench_cpu'):
        return node.bench_cpu['ticks'], node.bench_cpu['cpu_s']
    status = node.status()
    return status['ticks'], status['cpu_per_tick_ms'] * 1e-3 * status['ticks']


def format_table(results):
    """The printed table (one row per configuration)."""
    lines = [f"{'configuration':16s} {'rate Hz':>8s} {'p50 ms':>7s} {'p99 ms':>7s} "
             f"{'max ms':>7s} {'CPU/tick ms':>11s} {'process CPU':>11s}  notes"]
    for r in results:
        notes = []
        if r.get('tick_source') == 'timer':
            notes.append('rclpy timer')
        elif r.get('tick_source') == 'thread':
            notes.append(f"tick thread SCHED_FIFO {r['tick_priority']}" if r.get('tick_priority')
                         else 'tick thread, normal scheduling')
        if r.get('tick_spin_ms'):
            notes.append(f"spin {r['tick_spin_ms']:g} ms")
        if 'switch_interval_ms' in r:
            notes.append(f"switch {r['switch_interval_ms']:g} ms")
        if r.get('perception_process'):
            notes.append('pipeline in a child process')
        if 'frames_processed_hz' in r:
            notes.append(f"{r.get('frames_received_hz', math.nan):.1f} frames/s in, "
                         f"{r['frames_processed_hz']:.1f} frames/s processed")
        if r.get('executor_errors'):
            notes.append('errors: ' + '; '.join(r['executor_errors']))
        lines.append(f"{r['name']:16s} {r['rate_hz']:8.3f} {r['p50_ms']:7.3f} {r['p99_ms']:7.3f} "
                     f"{r['max_ms']:7.3f} {r['cpu_per_tick_ms']:11.4f} "
                     f"{r['process_cpu_pct']:10.1f}%  {', '.join(notes)}")
    lo, hi = TARGETS['rate_hz']
    lines.append(f"targets: rate {lo:g}-{hi:g} Hz, p99 <= {TARGETS['p99_ms']:g} ms, "
                 f"max <= {TARGETS['max_ms']:g} ms")
    return '\n'.join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(prog='python -m hexfft_bringup.tools.bench_cpg',
                                     description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=30.0,
                        help='measured seconds per configuration (default 30)')
    parser.add_argument('--only', choices=CONFIGURATIONS, action='append',
                        help='run only these configurations (repeatable)')
    parser.add_argument('--json', action='store_true', help='also print one JSON object')
    parser.add_argument('--tick', choices=('auto', 'timer', 'thread'), default='auto',
                        help="what calls cpg_node's tick: its default (auto: the tick thread "
                             'under system time), the rclpy timer, or the tick thread')
    parser.add_argument('--priority', type=int, default=None,
                        help="cpg_node's tick_thread_priority (default: the node's, 10; 0: "
                             'normal scheduling)')
    parser.add_argument('--switch-interval-ms', type=float, default=None,
                        help="sys.setswitchinterval while spinning (default: the interpreter's, "
                             '5 ms)')
    parser.add_argument('--spin-ms', type=float, default=None,
                        help="cpg_node's tick_spin_s in ms (default: the node's, 1 ms; 0: the "
                             'tick thread sleeps to each deadline)')
    parser.add_argument('--perception-thread', action='store_true',
                        help="perception_node's pipeline_process false: its pipeline in the "
                             "node's worker thread, in this process (default: in a child "
                             'process, as config/perception.yaml)')
    args = parser.parse_args(argv)
    if not args.seconds > 0:
        parser.error('--seconds must be positive')
    if args.priority is not None and not 0 <= args.priority <= 99:
        parser.error('--priority must be 0-99')
    if args.switch_interval_ms is not None and not args.switch_interval_ms > 0:
        parser.error('--switch-interval-ms must be positive')
    from hexfft_interfaces import ensure_local_discovery
    from hexfft_interfaces.network import reserve_domain_id

    ensure_local_discovery()
    import cv2

    cv2.setNumThreads(1)
    domain_id, _lock = reserve_domain_id(os.getpid() + 101)
    names = args.only or list(CONFIGURATIONS)
    print(f'hexfft_bringup.tools.bench_cpg: {args.seconds:g} s per configuration, '
          f'ROS_DOMAIN_ID {domain_id}, '
          f'loadavg {_loadavg()}', flush=True)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        calibration_file = None
        if 'cpg+perception' in names:
            from hexfft_perception import scenes
            from hexfft_perception.camera import CameraIntrinsics

            calibration_file = os.path.join(tmp, 'calibration.yaml')
            scenes.calibrate_in_the_loop(
                intrinsics=CameraIntrinsics.centred(640, 480)).save(calibration_file)
        for name in names:
            tick = {'auto': None, 'timer': False, 'thread': True}[args.tick]
            sw = None if args.switch_interval_ms is None else args.switch_interval_ms * 1e-3
            results.append(run_configuration(name, args.seconds, domain_id, calibration_file,
                                             tick_thread=tick, tick_priority=args.priority,
                                             tick_spin_s=(None if args.spin_ms is None
                                                          else args.spin_ms * 1e-3),
                                             switch_interval_s=sw,
                                             perception_process=not args.perception_thread))
    print(format_table(results))
    print(f'loadavg after: {_loadavg()}')
    if args.json:
        print(json.dumps(results))
    return 0


def _loadavg():
    try:
        with open('/proc/loadavg') as handle:
            return ' '.join(handle.read().split()[:3])
    except OSError:
        return 'n/a'


if __name__ == '__main__':
    sys.exit(main())
