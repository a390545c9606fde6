"""Benchmark of the joint frame rate at the robot: the CPG's 100 Hz, as the HEXA receives it.

Run ``python -m hexfft_bringup.tools.bench_hexa_rate [--seconds S] [--cases idle,busy,gil]``.
Each case starts a robot side in its own process (the robot is another machine: by default
:class:`hexfft_bringup.hexa.scripted_peer.ScriptedPeer`, which records and simulates nothing;
``--peer simulated`` the fake HEXA peer with the simulated robot), then
the CPG node and the bridge node in this process, spun as ``hexfft_bringup.run`` spins them
(:class:`hexfft_interfaces.ros.ExecutorSet`), sends ``walk`` and, over the same window of the
walk, prints on one monotonic clock (``CLOCK_MONOTONIC`` is shared by every process):

- the CPG's own rate: when each ``joint_commands`` message was published;
- when the bridge's subscription got each command and when its link wrote each frame;
- the rate at the peer: when each ``joints`` frame was received;

each as a rate and the inter-arrival p50/p99/max, and the commands the peer never got.

Cases: ``idle`` (nothing else runs), ``busy`` (a busy-loop process keeps a second core busy),
``gil`` (the busy process, and a CPU-bound Python thread in this process, as a perception node
beside the CPG and the bridge in ``run`` would be).
"""

import argparse
import os
import threading
import time

import numpy as np

from hexfft_interfaces import ensure_local_discovery

TOKEN_VAR = 'HEXFFT_BENCH_HEXA_TOKEN'
CASES = ('idle', 'busy', 'gil')


def _busy_loop(until):
    """Keep one core busy until the monotonic time ``until`` (child process)."""
    while time.monotonic() < until:
        pass


def _gil_hog(stop):
    """CPU-bound pure Python in this process: holds the GIL except at switch intervals."""
    x = 0
    while not stop.is_set():
        for i in range(20000):
            x = (x * 31 + i) % 1000003


def timing(times_ns):
    """Rate and inter-arrival statistics of event times.

    Parameters
    ----------
    times_ns : array_like, shape (n,)
        Monotonic event times (ns), ascending.

    Returns
    -------
    dict
        ``n``, ``rate_hz``, ``p50_ms``, ``p99_ms``, ``max_ms`` (None entries for n < 3).
    """
    t = np.asarray(times_ns, dtype=np.float64) * 1e-9
    if t.size < 3:
        return {'n': int(t.size), 'rate_hz': None, 'p50_ms': None, 'p99_ms': None,
                'max_ms': None}
    gaps = np.diff(t)
    return {'n': int(t.size), 'rate_hz': float((t.size - 1) / (t[-1] - t[0])),
            'p50_ms': float(np.percentile(gaps, 50) * 1e3),
            'p99_ms': float(np.percentile(gaps, 99) * 1e3), 'max_ms': float(gaps.max() * 1e3)}


def _format(stats):
    if stats['rate_hz'] is None:
        return f'n={stats["n"]}: too few'
    return (f'{stats["rate_hz"]:7.2f} Hz  inter-arrival p50 {stats["p50_ms"]:5.2f} ms, '
            f'p99 {stats["p99_ms"]:6.2f} ms, max {stats["max_ms"]:6.2f} ms (n={stats["n"]})')


def run_case(case, seconds, peer_kind='scripted', settle_s=1.0, switch_interval_s=None,
             thread_priority=0):
    """One walk of ``seconds``; returns the CPG's and the peer's timing over one window.
    ``thread_priority``: SCHED_FIFO for this process's other Python threads once spinning,
    as ``run --thread-priority`` (not the CPU-bound thread of the ``gil`` case)."""
    import multiprocessing

    import rclpy
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from std_msgs.msg import String

    from hexfft_bringup.hexa.bridge import Mode, Secret
    from hexfft_bringup.hexa.bridge_node import HexaBridgeNode
    from hexfft_bringup.hexa.fake_peer import PeerConfig
    from hexfft_bringup.tools.fake_hexa_peer import FakeHexaPeerProcess, ready_posture
    from hexfft_cpg.cpg_node import CpgNode
    from hexfft_interfaces import topics
    from hexfft_interfaces.realtime import share_fifo_priority
    from hexfft_interfaces.ros import ExecutorSet, create_publisher

    token = 'bench-' + os.urandom(8).hex()
    os.environ[TOKEN_VAR] = token
    ready = ready_posture()
    if peer_kind == 'scripted':
        from hexfft_bringup.hexa.bridge import JointMapper
        from hexfft_bringup.hexa.scripted_peer import ScriptedPeerProcess
        from hexfft_cpg.kinematics import load_hexa_model

        peer = ScriptedPeerProcess(token, JointMapper(load_hexa_model()).to_hexa(ready)).start()
        peer_times = peer.joint_frame_times_ns
        asked_speed = peer.max_asked_speed_deg_s
    else:
        peer = FakeHexaPeerProcess(Secret(token), PeerConfig(camera_enabled=False), noise=False,
                                   initial_q=ready).start()

        def peer_times():
            return [ns for _, ns in peer.receive_log()]

        def asked_speed():
            return None
    busy = None
    stop_hog = threading.Event()
    if case in ('busy', 'gil'):
        busy = multiprocessing.get_context('spawn').Process(
            target=_busy_loop, args=(time.monotonic() + seconds + 30.0,), daemon=True)
        busy.start()
    if case == 'gil':
        threading.Thread(target=_gil_hog, args=(stop_hog,), name='cpu_hog', daemon=True).start()
    ensure_local_discovery()  # also when this case is run without main()
    context = rclpy.Context()
    rclpy.init(context=context)
    published = []
    spinners = None
    nodes = []
    try:
        bridge = HexaBridgeNode(context=context, parameter_overrides=[
            Parameter('url', value=peer.url), Parameter('token_env', value=TOKEN_VAR),
            Parameter('camera_rate_hz', value=0.0),
            Parameter('ready_joint_positions', value=[float(v) for v in ready.ravel()])])
        nodes.append(bridge)
        if not bridge.wait_for_link(10.0):
            raise RuntimeError(f'the link did not come up: {bridge.link.last_error}')
        cpg = CpgNode(context=context)
        nodes.append(cpg)
        publish = cpg._joint_pub.publish

        def recorded_publish(msg):
            published.append(time.monotonic_ns())
            publish(msg)

        cpg._joint_pub.publish = recorded_publish
        commander = Node('bench_hexa_rate_commander', context=context)
        nodes.append(commander)
        gait_pub = create_publisher(commander, topics.GAIT_COMMAND)
        spinners = ExecutorSet(context=context, switch_interval_s=switch_interval_s)
        for node in nodes:
            spinners.add_node(node)
        spinners.start()
        # The CPU-bound thread stays at normal scheduling, as run leaves perception's worker.
        _raised, refused = share_fifo_priority(thread_priority, exclude=('cpu_hog',))
        if refused:
            print(f'  (thread priority {thread_priority}: {refused})')
        deadline = time.monotonic() + 20.0
        while bridge.bridge.mode is Mode.STARTUP and time.monotonic() < deadline:
            time.sleep(0.05)
        for _ in range(20):  # until the bridge and the CPG have the walk (discovery)
            gait_pub.publish(String(data='walk'))
            time.sleep(0.05)
            if bridge.bridge.mode in (Mode.ENGAGING, Mode.FOLLOWING) and \
                    cpg.status()['state'] != 'stand':
                break
        start_ns = time.monotonic_ns() + int(settle_s * 1e9)
        time.sleep(settle_s + seconds)
        end_ns = time.monotonic_ns()
        status = bridge.status()
        cpg_status = cpg.status()
        arrivals = peer_times()
        fastest = asked_speed()
        received = [ns for _, ns in bridge.command_receipts]
        written = list(bridge.link.write_log)
        from_robot = list(bridge.link.receive_log)
    finally:
        stop_hog.set()
        if spinners is not None:
            spinners.shutdown(timeout_sec=5.0)
        for node in reversed(nodes):
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        peer.stop()
        if busy is not None:
            busy.terminate()
            busy.join(5.0)
    def window(times):
        return timing([t for t in times if start_ns <= t <= end_ns])

    return {'case': case, 'cpg': window(published), 'peer': window(arrivals),
            'bridge_received': window(received), 'bridge_written': window(written),
            'from_robot': window(from_robot), 'max_asked_deg_s': fastest,
            'cpg_rate_limit_count': cpg_status.get('rate_limit_count'),
            'bridge_mode': status['mode'], 'commands_over_rate': status['commands_over_rate'],
            'commands_ignored': status['commands_ignored'],
            'watchdog_holds': status['watchdog_holds'],
            'backpressure_drops': status.get('link_frames_dropped_backpressure', 0),
            'cpg_state': cpg_status.get('state'), 'cpg_overruns': cpg_status['overruns']}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=15.0, help='walk length per case')
    parser.add_argument('--peer', choices=('scripted', 'simulated'), default='scripted',
                        help='the robot side: the scripted peer (records, simulates nothing: '
                             'the bridge\'s own timing) or the fake peer with the simulated '
                             'robot (its physics shares the peer\'s loop)')
    parser.add_argument('--switch-interval', type=float, default=None, metavar='S',
                        help='sys.setswitchinterval while the nodes spin (as ExecutorSet '
                             'allows; default: the interpreter\'s 5 ms)')
    parser.add_argument('--thread-priority', type=int, default=1, metavar='N',
                        help='SCHED_FIFO priority of the other Python threads, as run '
                             '--thread-priority with --robot hexa (default 1; 0: normal)')
    parser.add_argument('--cases', default=','.join(CASES),
                        help=f'comma-separated subset of {",".join(CASES)}')
    args = parser.parse_args(argv)
    cases = [c for c in args.cases.split(',') if c]
    unknown = set(cases) - set(CASES)
    if unknown:
        parser.error(f'unknown cases {sorted(unknown)}')
    ensure_local_discovery()
    print(f'joint frame rate at the robot ({args.peer} peer in its own process, loopback, '
          f'{os.cpu_count()} cores, {args.seconds:g} s of walking per case)')
    for case in cases:
        result = run_case(case, args.seconds, args.peer,
                          switch_interval_s=args.switch_interval,
                          thread_priority=args.thread_priority)
        missing = result['cpg']['n'] - result['peer']['n']
        print(f'  {case:5s} CPG published {_format(result["cpg"])}')
        print(f'        bridge got    {_format(result["bridge_received"])}')
        print(f'        bridge wrote  {_format(result["bridge_written"])}')
        print(f'        peer received {_format(result["peer"])}')
        print(f'        (robot -> bridge messages: {_format(result["from_robot"])})')
        print(f'        commands not at the peer {missing:+d}; bridge {result["bridge_mode"]}, '
              f'over rate {result["commands_over_rate"]}, ignored {result["commands_ignored"]}, '
              f'watchdog holds {result["watchdog_holds"]}, backpressure drops '
              f'{result["backpressure_drops"]}; CPG {result["cpg_state"]}, overruns '
              f'{result["cpg_overruns"]}', flush=True)
        if result['max_asked_deg_s'] is not None:
            print(f'        fastest joint move a frame asked (step / duration_ms): '
                  f'{result["max_asked_deg_s"]:.1f} deg/s (slew limit 360); CPG commands cut '
                  f'to the servo speed {result["cpg_rate_limit_count"]}', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
