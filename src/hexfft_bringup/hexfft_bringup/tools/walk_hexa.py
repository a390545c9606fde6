"""A walk through the HEXA bridge, as ``run --robot hexa`` walks it, with the figures at the robot.

Run ``python -m hexfft_bringup.tools.walk_hexa [--steps 30] [--busy]``. It starts the fake
HEXA peer (simulated robot and camera) in its own process on 127.0.0.1, calibrates against the
fake robot's camera, runs the whole graph of ``hexfft_bringup.run --robot hexa`` in this
process (bridge, CPG, perception, gait manager) for ``--steps`` steps and prints, from both
sides of the link:

- the joint frames at the robot (rate and inter-arrival p50/p99/max over the stretches the robot
  was streamed, a gap over 1 s splits them) beside the CPG's own tick rate;
- the longest silence towards the robot after the handshake, and the degrees out of range,
  rate refusals and other protocol violations the peer counted;
- the walk's outcome, steps, footfalls in holes, the bridge's watchdog holds and the commands it
  took from the reader itself.

``--busy`` keeps a second core busy with a busy-loop process meanwhile.
"""

import argparse
import json
import os
import time


def _busy_loop(until):
    while time.monotonic() < until:
        pass


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--steps', type=int, default=30)
    parser.add_argument('--busy', action='store_true', help='a busy-loop process meanwhile')
    parser.add_argument('--timeout', type=float, default=900.0, help='wall-time limit (s)')
    parser.add_argument('--params', nargs='+', default=[], metavar='FILE',
                        help='parameter files passed to run (e.g. a longer camera_timeout_s '
                             'for the gait manager on a machine too loaded for 0.5 s)')
    parser.add_argument('--switch-interval', type=float, default=None, metavar='S',
                        help='sys.setswitchinterval for the run (default: the interpreter\'s)')
    parser.add_argument('--thread-priority', type=int, default=None, metavar='N',
                        help='run --thread-priority (default: run\'s, 1 with --robot hexa)')
    args = parser.parse_args(argv)
    import multiprocessing
    import sys

    if args.switch_interval is not None:
        sys.setswitchinterval(args.switch_interval)

    from hexfft_bringup.hexa.bridge import TOKEN_ENV, Secret
    from hexfft_bringup.hexa.fake_peer import PeerConfig
    from hexfft_bringup.run import Graph, parse_args
    from hexfft_bringup.sim.calibration_loop import calibrate_fake_robot_camera
    from hexfft_bringup.tools.fake_hexa_peer import FakeHexaPeerProcess
    from hexfft_interfaces import ensure_local_discovery

    ensure_local_discovery()
    token = os.urandom(16).hex()
    os.environ[TOKEN_ENV] = token
    peer = FakeHexaPeerProcess(Secret(token), PeerConfig()).start()
    busy = None
    try:
        calibration = calibrate_fake_robot_camera()
        if args.busy:
            busy = multiprocessing.get_context('spawn').Process(
                target=_busy_loop, args=(time.monotonic() + args.timeout + 60.0,), daemon=True)
            busy.start()
        graph = Graph(parse_args(['--quiet', '--robot', 'hexa', '--hexa-url', peer.url,
                                  '--calibration', str(calibration),
                                  '--steps', str(args.steps)] +
                                 (['--params', *args.params] if args.params else []) +
                                 ([] if args.thread_priority is None else
                                  ['--thread-priority', str(args.thread_priority)]))).start()
        try:
            finished = graph.wait(wall_timeout_s=args.timeout)
            manager = graph.manager
            bridge = graph.nodes['hexa_bridge'].status()
            cpg = graph.nodes['cpg'].status()
            outcome = (manager.phase.value, manager.reason, manager.steps_done)
        finally:
            summary = graph.finish()
        snapshot = peer.snapshot()
    finally:
        peer.stop()
        if busy is not None:
            busy.terminate()
            busy.join(5.0)
    counters = snapshot['counters']
    timing = snapshot['joint_frame_timing'] or {}
    violations = {k: v for k, v in counters.items() if k.startswith('violation_')}
    feet = snapshot['summary']
    print(f'walk through the bridge ({args.steps} steps asked, {os.cpu_count()} cores'
          f'{", a second core busy" if args.busy else ""}): finished {finished}, '
          f'{outcome[0]} ({outcome[1]}), {outcome[2]} steps')
    print(f'  at the robot: {timing.get("frames")} joint frames, {timing.get("rate_hz", 0):.2f} '
          f'Hz, inter-arrival p50 {timing.get("p50_ms", 0):.2f} ms, p99 '
          f'{timing.get("p99_ms", 0):.2f} ms, max {timing.get("max_ms", 0):.2f} ms')
    print(f'  the CPG: {cpg["ticks"]} ticks, overruns {cpg["overruns"]}, longest interval '
          f'{cpg["max_interval_ms"]} ms, commands cut to the servo speed '
          f'{cpg.get("rate_limit_count")}')
    print(f'  longest silence towards the robot after the handshake '
          f'{counters.get("bridge_max_silence_ms")} ms '
          f'({counters.get("bridge_silences_over_100ms", 0)} over 100 ms); peer watchdog holds '
          f'{counters.get("held_watchdog", 0)}; protocol violations {violations or "none"}')
    print(f'  bridge: frames {bridge["frames_sent"]}, commands {bridge["commands_received"]}, '
          f'slew-limited frames {bridge["slew_limited_frames"]}, clamped values '
          f'{bridge["clamped_values"]}, watchdog holds {bridge["watchdog_holds"]}, commands '
          f'taken by the link {bridge.get("commands_taken_by_the_link", 0)}, over rate '
          f'{bridge["commands_over_rate"]}')
    print(f'  footfalls {feet["footfalls"]}, in holes {feet["footfalls_in_holes"]}; run summary '
          f'{json.dumps({k: summary[k] for k in ("steps", "outcome", "reason")})}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
