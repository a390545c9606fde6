"""The fake HEXA skill on the fake robot: :class:`hexfft_bringup.hexa.fake_peer.FakeHexaPeer`
driving :class:`hexfft_bringup.sim.fake_robot.FakeRobot` on the hole world (no rclpy).

The peer speaks the protocol; this module gives it the simulated robot
(:func:`hexfft_bringup.sim.simulation.build_simulation`), runs it in a child process for the
closed-loop tests (:class:`FakeHexaPeerProcess`) and on the command line.

Run: ``python -m hexfft_bringup.tools.fake_hexa_peer --port 7590`` (or the ``fake_hexa_peer``
console script; token from ``HEXFFT_HEXA_TOKEN`` or ``--token-file``; binds 127.0.0.1 unless
``--host`` says otherwise).
"""

import argparse
import contextlib
import json
import os
import signal
import sys
import threading
import time

import hexfft_bringup.hexa.protocol as proto
from hexfft_bringup.hexa.bridge import TOKEN_ENV, Secret, load_token
from hexfft_bringup.hexa.fake_peer import FakeHexaPeer, PeerConfig
from hexfft_bringup.sim.fake_robot import FakeRobotConfig
from hexfft_bringup.sim.simulation import build_simulation


def simulated_peer(token, config=None, robot_config=None, **simulation_kwargs):
    """A :class:`FakeHexaPeer` driving the fake robot.

    Parameters
    ----------
    token : Secret
        The shared secret clients must present.
    config : PeerConfig, optional
    robot_config : hexfft_bringup.sim.fake_robot.FakeRobotConfig, optional
        Passed to :func:`build_simulation`.
    **simulation_kwargs
        More arguments of :func:`build_simulation` (``noise``, ``camera_file``,
        ``initial_q`` ...).

    Returns
    -------
    FakeHexaPeer
        Not started.
    """
    if not isinstance(token, Secret):
        raise ValueError('token must be a hexa_bridge.Secret')
    simulation = build_simulation(robot_config=robot_config or FakeRobotConfig(),
                                  **simulation_kwargs)
    return FakeHexaPeer(token, simulation, config)


def _serve_in_child(conn, token, config, peer_kwargs):
    """Child process of :class:`FakeHexaPeerProcess`: run the peer, answer requests."""
    try:
        peer = simulated_peer(Secret(token), config, **peer_kwargs).start()
    except Exception as exc:  # report any start-up failure to the parent, then end
        conn.send(('error', f'{exc!r}'))
        return
    del token
    conn.send(('ok', peer.port))
    requests = {'snapshot': peer.snapshot, 'drop_link': peer.drop_link,
                'footfalls': peer.footfalls, 'body_path': peer.body_path,
                'receive_log': lambda: list(peer.receive_log),
                'set_delay_s': lambda value: setattr(peer, 'delay_s', float(value))}
    try:
        while True:
            if not conn.poll(0.5):
                if os.getppid() == 1:  # the parent died without stopping us
                    break
                continue
            name, args = conn.recv()
            if name == 'stop':
                break
            try:
                conn.send(('ok', requests[name](*args)))
            except Exception as exc:  # a failed request must not end the peer
                conn.send(('error', f'{exc!r}'))
    except (EOFError, OSError):
        pass
    finally:
        peer.stop()


class FakeHexaPeerProcess:
    """A :class:`FakeHexaPeer` in a child process, driven over a pipe.

    The robot side of a real deployment runs on another machine; in one process the peer's
    physics and camera renderer would compete with the ROS graph for the interpreter lock and
    stall its wall-time loop (watchdog holds, late camera frames) in ways a real robot never
    does. This wrapper gives it its own process and keeps the in-process API that tests need.

    Parameters
    ----------
    token : Secret
        Sent to the child over the pipe (never logged, never on a command line).
    config : PeerConfig, optional
    **peer_kwargs
        More arguments of :func:`simulated_peer` (``initial_q``, ``noise`` ...); picklable.
    """

    def __init__(self, token, config=None, **peer_kwargs):
        import multiprocessing

        if not isinstance(token, Secret):
            raise ValueError('token must be a hexa_bridge.Secret')
        self.config = config or PeerConfig()
        context = multiprocessing.get_context('spawn')
        self._conn, child = context.Pipe()
        self._process = context.Process(
            target=_serve_in_child, args=(child, token.reveal(), self.config, peer_kwargs),
            name='fake_hexa_peer', daemon=True)
        self._child_conn = child
        self._lock = threading.Lock()
        self.port = None

    @property
    def url(self):
        """``ws://host:port/path`` of the running server."""
        return f'ws://{self.config.host}:{self.port}{self.config.path}'

    def start(self, timeout_s=60.0):
        """Start the child and wait until it serves; returns self."""
        self._process.start()
        self._child_conn.close()
        self.port = self._request(None, timeout_s=timeout_s)
        return self

    def _request(self, name, *args, timeout_s=10.0):
        with self._lock:
            if name is not None:
                self._conn.send((name, args))
            try:
                if not self._conn.poll(timeout_s):
                    raise RuntimeError(f'the fake HEXA peer process did not answer {name!r}')
                status, value = self._conn.recv()
            except (EOFError, OSError) as exc:
                raise RuntimeError(f'the fake HEXA peer process ended (exit code '
                                   f'{self._process.exitcode})') from exc
        if status != 'ok':
            raise RuntimeError(f'fake HEXA peer process: {value}')
        return value

    def snapshot(self):
        """:meth:`FakeHexaPeer.snapshot` of the child."""
        return self._request('snapshot')

    def footfalls(self):
        """:meth:`FakeHexaPeer.footfalls` of the child."""
        return self._request('footfalls')

    def body_path(self):
        """:meth:`FakeHexaPeer.body_path` of the child."""
        return self._request('body_path')

    def receive_log(self):
        """``[(seq, monotonic_ns), ...]`` of the latest joint frames the child received
        (``CLOCK_MONOTONIC`` is one clock for every process of the machine)."""
        return self._request('receive_log')

    def drop_link(self):
        """:meth:`FakeHexaPeer.drop_link` in the child."""
        self._request('drop_link')

    def set_delay_s(self, value):
        """Set the child peer's ``delay_s`` fault."""
        self._request('set_delay_s', float(value))

    @property
    def violations(self):
        """Number of frames from the bridge that broke the protocol."""
        counters = self.snapshot()['counters']
        return sum(v for k, v in counters.items() if k.startswith('violation_'))

    def stop(self, timeout_s=5.0):
        """Stop the peer and end the child process."""
        if self._process.is_alive():
            with contextlib.suppress(OSError, BrokenPipeError), self._lock:
                self._conn.send(('stop', ()))
            self._process.join(timeout_s)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(timeout_s)
        self._conn.close()


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def ready_posture(cpg_file=None):
    """The CPG controller's ready posture (6, 3) rad: where ``hexfft_bringup.run`` starts the
    fake robot, and where the bridge's start-up move goes."""
    from hexfft_cpg.controller import GaitController
    from hexfft_cpg.controller_config import controller_config_from_file
    from hexfft_cpg.kinematics import load_hexa_model

    return GaitController(load_hexa_model(), controller_config_from_file(cpg_file)).ready_q


def main(argv=None):
    parser = argparse.ArgumentParser(description='Fake HEXA skill on loopback for hexfft.')
    parser.add_argument('--host', default='127.0.0.1',
                        help='address to bind (default 127.0.0.1, loopback only)')
    parser.add_argument('--port', type=int, default=proto.DEFAULT_PORT)
    parser.add_argument('--token-file', default='',
                        help=f'file with the shared token (default: ${TOKEN_ENV})')
    parser.add_argument('--world-file', default=None)
    parser.add_argument('--camera-file', default=None)
    parser.add_argument('--no-noise', action='store_true', help='switch off world noise')
    parser.add_argument('--no-camera', action='store_true')
    parser.add_argument('--initial-posture', choices=('ready', 'standing'), default='standing',
                        help="where the robot's joints start: the model's standing posture "
                             "(default: away from the CPG's ready posture, as a robot that "
                             'just stood up, so the bridge makes its start-up move) or the '
                             'ready posture of config/cpg.yaml')
    parser.add_argument('--delay-ms', type=float, default=0.0,
                        help='fault: delay every message by this much')
    parser.add_argument('--drop-every-s', type=float, default=0.0,
                        help='fault: drop the link this often (0 = never)')
    parser.add_argument('--refuse-token', action='store_true', help='fault: refuse every token')
    parser.add_argument('--clock-offset-s', type=float, default=0.0,
                        help="the robot clock's offset from this machine's monotonic clock "
                             '(s); the bridge measures it with time_sync')
    parser.add_argument('--no-time-sync', action='store_true',
                        help='behave as a protocol revision 1.0 skill (no time_sync: the '
                             'bridge stamps camera frames on arrival)')
    parser.add_argument('--priority', type=int, default=PeerConfig.priority,
                        help='SCHED_FIFO priority of the peer\'s receive, physics and camera '
                             'threads where allowed (0: normal scheduling)')
    args = parser.parse_args(argv)
    try:
        token, warning = load_token(args.token_file)
    except (ValueError, OSError) as exc:
        print(f'fake_hexa_peer: {exc}', file=sys.stderr)
        return 2
    if warning:
        print(f'fake_hexa_peer: warning: {warning}', file=sys.stderr)
    if args.host not in ('127.0.0.1', 'localhost', '::1'):
        print(f'fake_hexa_peer: warning: listening on {args.host}, beyond loopback',
              file=sys.stderr)
    initial_q = ready_posture() if args.initial_posture == 'ready' else None
    peer = simulated_peer(token, PeerConfig(host=args.host, port=args.port,
                                            camera_enabled=not args.no_camera,
                                            clock_offset_s=args.clock_offset_s,
                                            time_sync=not args.no_time_sync,
                                            priority=args.priority),
                          world_file=args.world_file, camera_file=args.camera_file,
                          noise=not args.no_noise, initial_q=initial_q)
    peer.delay_s = args.delay_ms * 1e-3
    peer.refuse_token = args.refuse_token
    signal.signal(signal.SIGTERM, _interrupt)  # a clean stop and the summary on kill, too
    peer.start()
    print(f'fake_hexa_peer: serving {peer.url} (pid {os.getpid()}); Ctrl-C to stop', flush=True)
    try:
        next_drop = time.monotonic() + args.drop_every_s
        while True:
            time.sleep(0.2)
            if args.drop_every_s > 0 and time.monotonic() >= next_drop:
                peer.drop_link()
                next_drop += args.drop_every_s
    except KeyboardInterrupt:
        pass
    finally:
        peer.stop()
        snapshot = peer.snapshot()
        print(f'fake_hexa_peer: {snapshot["counters"]}', flush=True)
        # The footfalls are judged here, on the robot side (the ROS graph never sees them).
        print(f'fake_hexa_peer: robot summary {json.dumps(snapshot["summary"])}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
