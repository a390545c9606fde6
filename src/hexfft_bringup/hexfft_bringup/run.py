"""Start the hexfft graph from plain Python: ``python -m hexfft_bringup.run``.

Launch is not needed: this module builds the nodes in one process (each callback group in its
own single-threaded executor and thread, :class:`hexfft_interfaces.ros.ExecutorSet`, so
perception never delays a CPG tick), waits for the gait manager to finish, and prints a progress
line per step and a summary.

With the fake robot (default) the fake robot owns simulated time and publishes ``/clock``; every
other node runs with ``use_sim_time``. Before the graph starts, the bird's-eye view is
calibrated from the simulated camera's picture of a chessboard through the real calibration
code (:mod:`hexfft_bringup.sim.calibration_loop`, cached in ``config/calibration/``).

Examples::

    python -m hexfft_bringup.run --steps 30 --summary out.json --plot out.png
    python -m hexfft_bringup.run --open-loop --steps 10        # the paper's fixed 10 cm step
    python -m hexfft_bringup.run --plant ideal                  # the planner's own model
    python -m hexfft_bringup.run --robot mujoco --steps 30      # HEXA in MuJoCo physics
    python -m hexfft_bringup.run --spacing 0.11 --hole-width 0.035
    python -m hexfft_bringup.run --nodes perception             # one part, over DDS
    python -m hexfft_bringup.run --robot hexa --hexa-url ws://127.0.0.1:7590/hexfft \\
        --calibration my_hexa_calibration.yaml
    python -m hexfft_bringup.run --offline                      # no ROS graph: the pieces only

Exit status: 0 when the run completed (the gait manager walked its steps, or ``--duration``
passed), 1 when the robot stopped safely before that (the reason is printed) or the run was
interrupted, 2 for bad arguments or configuration.

``--duration`` counts robot time while a robot publishes ``/clock`` (the fake or MuJoCo robot,
in this process or another) and system time otherwise (``--robot hexa``, or ``--nodes`` without
a simulated robot), so ``--nodes cpg --duration 30`` ends after 30 s. SIGINT (Ctrl-C) and
SIGTERM end the run at once, whatever it is doing: the nodes are torn down, the summary says
``"outcome": "interrupted"`` with the signal, and a second signal during the teardown exits
immediately.

Before anything starts, each ``--params FILE`` is checked against the nodes' parameter schemas
(:func:`hexfft_interfaces.parameter_files.check_parameter_file`: YAML syntax, node sections,
parameter names, types, ranges; an integer given for a float is accepted) and the ``--world``
file is read; a problem ends the run with one line naming the file and what to fix (exit 2).
The parameters are listed in ``docs/parameters.md``.
"""

import argparse
import json
import math
import os
import sys
import threading
import time

from hexfft_bringup.footfall_map import plot_footfalls
from hexfft_bringup.interrupts import Interrupted, InterruptHandlers, exit_now
from hexfft_interfaces import ensure_local_discovery
from hexfft_interfaces.realtime import share_fifo_priority
from hexfft_interfaces.ros import ExecutorSet, freeze_startup_heap, thaw_heap

NODE_KEYS = ('fake_robot', 'mujoco_robot', 'hexa_bridge', 'cpg', 'perception', 'gait_manager')
ROBOT_NODES = {'fake': 'fake_robot', 'mujoco': 'mujoco_robot', 'hexa': 'hexa_bridge'}
SIMULATED = ('fake', 'mujoco')  # robots that own /clock and calibrate in the loop
OPEN_LOOP_STEP_M = 0.10  # the paper's open-loop step (section 4.4)


def parse_args(argv=None):
    parser = argparse.ArgumentParser(
        prog='python -m hexfft_bringup.run',
        description='Start the hexfft graph (fake robot or HEXA bridge, CPG, perception, gait '
                    'manager) in one process.')
    parser.add_argument('--robot', choices=tuple(ROBOT_NODES), default='fake',
                        help='fake (kinematic), mujoco (physics) or hexa (the bridge)')
    parser.add_argument('--hexa-url', help='ws://HOST:PORT/PATH of the HEXA skill (--robot hexa)')
    parser.add_argument('--hexa-token-file', metavar='FILE',
                        help='file holding the shared HEXA token (default: the environment '
                             'variable HEXFFT_HEXA_TOKEN)')
    parser.add_argument('--hexa-link-timeout', type=float, default=10.0, metavar='S',
                        help='wall seconds to wait for the HEXA link before giving up '
                             '(default 10)')
    parser.add_argument('--params', nargs='+', default=[], metavar='FILE',
                        help='ROS 2 parameter files (ros__parameters), applied by node name '
                             'after the defaults of config/ (later files win)')
    parser.add_argument('--namespace', default='', help='ROS namespace for every node')
    parser.add_argument('--nodes', nargs='+', choices=NODE_KEYS,
                        help='start only these nodes (the others may run in another process)')
    parser.add_argument('--steps', type=int, default=30, help='steps to walk (default 30)')
    parser.add_argument('--duration', type=float, default=0.0,
                        help='stop after this many seconds of robot time (0: no limit)')
    parser.add_argument('--plant', choices=('realistic', 'ideal'), default='realistic',
                        help='simulated robot: realistic (config/world.yaml, the servo models '
                             'of config/) or ideal, the planner\'s own model '
                             '(config/world_ideal.yaml and config/plant_ideal.yaml before '
                             '--params)')
    parser.add_argument('--world', metavar='FILE', help='world YAML of the fake robot (default '
                                                         'config/world.yaml)')
    parser.add_argument('--spacing', type=float, help='hole period of the fake world (m)')
    parser.add_argument('--hole-width', type=float, help='hole width of the fake world (m)')
    parser.add_argument('--holes', type=int,
                        help='make the fake world one uniform field of this many holes (at '
                             '--spacing, or the first segment\'s period), for longer walks')
    parser.add_argument('--open-loop', action='store_true',
                        help=f'paper baseline: fixed {OPEN_LOOP_STEP_M} m step, no photographs')
    parser.add_argument('--no-phase-correction', action='store_true',
                        help='step = estimated period, no correction from the hole positions')
    parser.add_argument('--no-noise', action='store_true', help='fake robot without noise')
    parser.add_argument('--calibration', help="bird's-eye calibration YAML (default for the "
                                              'fake robot: calibrated in the loop)')
    parser.add_argument('--real-time-factor', type=float, default=1.0,
                        help='simulated seconds per wall second (fake robot; as fast as the '
                             'machine allows)')
    parser.add_argument('--summary', metavar='FILE', help='write a JSON summary')
    parser.add_argument('--plot', metavar='FILE.png', help='write the footfall map')
    parser.add_argument('--record', metavar='DIR',
                        help='record every topic into this new rosbag2 directory (MCAP)')
    parser.add_argument('--record-camera-every', type=int, default=1, metavar='N',
                        help='with --record: keep every N-th camera frame (default 1: all)')
    parser.add_argument('--quiet', action='store_true', help='no progress lines')
    parser.add_argument('--switch-interval', type=float, default=None, metavar='S',
                        help='sys.setswitchinterval while the graph spins (default 0.001 with '
                             '--robot hexa: it halved the gaps at the robot beside a CPU-bound '
                             'thread, docs/design_decisions.md; 0: the interpreter\'s 0.005)')
    parser.add_argument('--thread-priority', type=int, default=None, metavar='N',
                        help='SCHED_FIFO priority for the graph\'s other Python threads, below '
                             'the CPG tick\'s and the link\'s (default 1 with --robot hexa: a '
                             'thread preempted while holding the interpreter lock made the '
                             'tick miss deadlines, docs/cpg.md; 0: normal scheduling)')
    parser.add_argument('--offline', action='store_true',
                        help='run the pieces in plain Python without a ROS graph')
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error('--steps must be >= 1')
    for name in ('spacing', 'hole_width'):
        value = getattr(args, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            parser.error(f'--{name.replace("_", "-")} must be a positive length in metres')
    if args.holes is not None and args.holes < 1:
        parser.error('--holes must be >= 1')
    if not (math.isfinite(args.real_time_factor) and args.real_time_factor > 0):
        parser.error('--real-time-factor must be positive')
    if args.record_camera_every < 1:
        parser.error('--record-camera-every must be >= 1')
    if args.record and os.path.exists(args.record):
        parser.error(f'--record {args.record} exists: a recording is never overwritten')
    if args.robot == 'hexa' and not args.hexa_url:
        parser.error('--robot hexa needs --hexa-url ws://HOST:PORT/PATH')
    if not (math.isfinite(args.hexa_link_timeout) and args.hexa_link_timeout > 0):
        parser.error('--hexa-link-timeout must be positive')
    if args.switch_interval is None:
        args.switch_interval = 0.001 if args.robot == 'hexa' else 0.0
    if not (math.isfinite(args.switch_interval) and args.switch_interval >= 0):
        parser.error('--switch-interval must be >= 0 s')
    if args.thread_priority is None:
        args.thread_priority = 1 if args.robot == 'hexa' else 0
    if not 0 <= args.thread_priority <= 99:
        parser.error('--thread-priority must be 0-99')
    if args.plant == 'ideal':
        from hexfft_interfaces.config import config_path

        args.world = args.world or str(config_path('world_ideal.yaml'))
        args.params = [str(config_path('plant_ideal.yaml'))] + list(args.params)
    args.nodes = tuple(args.nodes) if args.nodes else tuple(
        k for k in NODE_KEYS
        if k not in ROBOT_NODES.values() or k == ROBOT_NODES[args.robot])
    return args


def build_nodes(args, context, calibration_file, initial_q):
    """Construct the requested nodes with their parameter overrides."""
    from rclpy.parameter import Parameter

    sim = args.robot in SIMULATED
    common = dict(context=context, namespace=args.namespace)
    use_sim_time = [Parameter('use_sim_time', value=sim)]
    nodes = {}
    for key in ('fake_robot', 'mujoco_robot'):
        if key not in args.nodes:
            continue
        if key == 'fake_robot':
            from hexfft_bringup.sim.fake_robot_node import FakeRobotNode as RobotNode
        else:
            from hexfft_bringup.sim.mujoco_node import MujocoRobotNode as RobotNode

        overrides = [Parameter('publish_clock', value=True),
                     Parameter('real_time_factor', value=float(args.real_time_factor)),
                     Parameter('noise', value=not args.no_noise),
                     Parameter('camera_always', value=True)]
        if initial_q is not None:
            overrides.append(Parameter('initial_joint_positions',
                                       value=[float(v) for v in initial_q.ravel()]))
        if args.world:
            overrides.append(Parameter('world_file', value=str(args.world)))
        if args.spacing:
            overrides.append(Parameter('override_hole_period_m', value=float(args.spacing)))
        if args.hole_width:
            overrides.append(Parameter('override_hole_width_m', value=float(args.hole_width)))
        if args.holes:
            overrides.append(Parameter('override_hole_count', value=int(args.holes)))
        nodes[key] = RobotNode(parameter_overrides=overrides, **common)
    if 'hexa_bridge' in args.nodes:
        from hexfft_bringup.hexa.bridge_node import HexaBridgeNode

        overrides = [Parameter('url', value=args.hexa_url)]
        if args.hexa_token_file:
            overrides.append(Parameter('token_file', value=str(args.hexa_token_file)))
        ready_q = initial_q
        if ready_q is None:  # start-up move to the CPG's ready posture: no dragged feet after
            from hexfft_cpg.controller import GaitController
            from hexfft_cpg.controller_config import controller_config_from_file
            from hexfft_cpg.kinematics import load_hexa_model

            ready_q = GaitController(load_hexa_model(), controller_config_from_file()).ready_q
        overrides.append(Parameter('ready_joint_positions',
                                   value=[float(v) for v in ready_q.ravel()]))
        nodes['hexa_bridge'] = HexaBridgeNode(parameter_overrides=overrides, start_link=False,
                                              **common)
    if 'cpg' in args.nodes:
        from hexfft_cpg.cpg_node import CpgNode

        nodes['cpg'] = CpgNode(parameter_overrides=list(use_sim_time), **common)
    if 'perception' in args.nodes:
        from hexfft_perception.perception_node import PerceptionNode

        nodes['perception'] = PerceptionNode(parameter_overrides=use_sim_time + [
            Parameter('calibration_file', value=str(calibration_file))], **common)
    if 'gait_manager' in args.nodes:
        from hexfft_bringup.gait.gait_manager_node import GaitManagerNode

        overrides = use_sim_time + [
            Parameter('total_steps', value=int(args.steps)),
            Parameter('phase_correction', value=not args.no_phase_correction)]
        if args.open_loop:
            overrides.append(Parameter('open_loop_step_m', value=OPEN_LOOP_STEP_M))
        nodes['gait_manager'] = GaitManagerNode(parameter_overrides=overrides, **common)
    bridge = nodes.get('hexa_bridge')
    if bridge is not None:
        # The link starts once the other nodes are built: their construction (imports, the
        # planner's twin) holds the interpreter in long stretches, and from the welcome on the
        # robot must hear the bridge every 50 ms. The gait manager stops for good on a link
        # that is not up, so nothing spins before the first session (wall time: the HEXA
        # side has no /clock). The start-up heap is frozen first: the full collection in
        # freeze_startup_heap holds the interpreter for hundreds of milliseconds in a process
        # that has run many graphs (the tests), long enough for the robot's watchdog to hold.
        freeze_startup_heap()
        bridge.link.start()
        if not bridge.wait_for_link(args.hexa_link_timeout):
            why = bridge.link.refused or bridge.link.last_error or bridge.link_state
            for node in nodes.values():
                node.destroy_node()
            raise ValueError(f'the HEXA link to {args.hexa_url} did not come up within '
                             f'{args.hexa_link_timeout:g} s: {why}')
    return nodes


DEFAULT_PARAMETER_FILES = ('fake_robot.yaml', 'mujoco_robot.yaml', 'hexa_bridge.yaml',
                           'cpg.yaml', 'perception.yaml', 'gait_manager.yaml',
                           'markers.yaml', 'recorder.yaml')


def default_parameter_files():
    """The node parameter files of ``config/`` that exist (what ``ros2 run`` users pass)."""
    from hexfft_interfaces.config import config_path

    found = []
    for name in DEFAULT_PARAMETER_FILES:
        try:
            found.append(config_path(name))
        except (FileNotFoundError, ValueError):
            continue
    return found


def simulated_robot_config(args):
    """The simulated robot's settings (servo lag, slew, ...) the run starts its node with:
    ``config/`` and the ``--params`` files, as the node reads them.

    Returns
    -------
    FakeRobotConfig or MujocoPlantConfig
    """
    from hexfft_interfaces.parameter_files import parameters_from_files

    files = [*default_parameter_files(), *args.params]
    if args.robot == 'mujoco':
        from hexfft_bringup.sim.mujoco_robot_parameters import plant_config

        return plant_config(parameters_from_files('mujoco_robot', files))
    from hexfft_bringup.sim.fake_robot_parameters import robot_config

    return robot_config(parameters_from_files('fake_robot', files))


def check_configuration(args):
    """Check the ``--params`` files and the world file before any node starts.

    Raises
    ------
    ValueError
        One line: the file, and for a parameter file the node, parameter and reason.
    """
    import yaml

    from hexfft_interfaces.parameter_files import check_parameter_file

    for path in args.params:
        check_parameter_file(path)
    if args.robot != 'fake':
        return
    try:
        _world_for(args)
    except FileNotFoundError as exc:
        raise ValueError(f'{exc.filename or args.world}: no such world file') from None
    except OSError as exc:
        raise ValueError(f'{exc.filename or args.world}: cannot read: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise ValueError(f'{args.world}: YAML syntax error{where}: {problem}') from None
    except (TypeError, ValueError) as exc:
        raise ValueError(' '.join(str(exc).split())) from None


def _world_for(args):
    from hexfft_bringup.sim.world import load_world_config
    from hexfft_interfaces.config import config_path

    world = load_world_config(args.world or config_path('world.yaml')).world
    return world.with_overrides(period_m=args.spacing, width_m=args.hole_width,
                                holes=args.holes)


def _closest_footfalls(footfalls, count=6):
    """The ``count`` footfalls of least margin, least first: robot time (s), leg, foot x (m),
    margin (m) and whether it is in a hole (JSON-able list of dicts)."""
    import numpy as np

    from hexfft_interfaces.joints import LEGS

    if not len(footfalls):
        return []
    order = np.argsort(footfalls[:, 6], kind='stable')[:count]
    return [{'t_s': round(float(row[0]), 3), 'leg': LEGS[int(row[1])],
             'x_m': round(float(row[2]), 4), 'margin_m': round(float(row[6]), 4),
             'in_hole': bool(row[5] > 0.5)} for row in footfalls[order]]


def summarise(args, nodes, monitor, world, interrupted='', wall_time_s=None):
    """The run's summary (JSON-able dict).

    ``interrupted`` names the signal that ended the run ('' when it ended by itself): the
    outcome is then ``'interrupted'`` and the reason says in which state of the gait manager.
    ``wall_time_s`` is the system time the graph ran (s).
    """
    import numpy as np

    footfalls = monitor.footfall_rows()
    manager = nodes['gait_manager'].manager if 'gait_manager' in nodes else None
    pauses = manager.photograph_pauses if manager else []
    in_hole = footfalls[:, 5] > 0.5 if len(footfalls) else np.zeros(0, bool)
    outcome = manager.phase.value if manager else 'no gait manager in this process'
    reason = manager.reason if manager else ''
    if interrupted:
        reason = f'{interrupted} during {outcome}' + (f' ({reason})' if reason else '')
        outcome = 'interrupted'
    return {
        'steps': int(monitor.step_count or 0),
        'footfalls': int(len(footfalls)),
        'footfalls_in_holes': int(np.count_nonzero(in_hole)),
        'min_margin_m': float(footfalls[:, 6].min()) if len(footfalls) else None,
        # The footfalls nearest a hole edge (or in a hole), so a walk's weakest leg shows.
        'closest_footfalls': _closest_footfalls(footfalls),
        'estimated_periods_m': [float(p) for p in (
            manager.accepted_periods if manager else monitor.periods)],
        'step_lengths_m': [float(s) for s in (manager.step_lengths if manager else [])],
        'true_period_m': float(world.segments[0].period_m) if world is not None else None,
        'mean_photograph_pause_s': float(np.mean(pauses)) if pauses else None,
        'photograph_pauses_s': [float(p) for p in pauses],
        # The first plan on a spacing takes seconds (the robot holds): the median shows the
        # pause of a settled walk.
        'median_photograph_pause_s': float(np.median(pauses)) if pauses else None,
        'blind_steps': int(manager.blind_steps) if manager else 0,
        # Photographs whose plan was made ahead (the plan itself, or an alternative made for a
        # shifted map), and those searched again in the pause.
        'plans_ahead_taken': int(manager.hints_taken) if manager else 0,
        'alternatives_taken': int(manager.alternates_taken) if manager else 0,
        'plans_ahead_refused': int(manager.hints_refused) if manager else 0,
        # How long after the CPG reported the photograph posture the robot's measured joints
        # were on it, per photograph (s; frames before that do not count).
        'posture_settled_after_s': ([None if t is None else round(float(t), 3)
                                     for t in manager.posture_settled_after] if manager else []),
        # How the feet of each pause were recorded for the planner: 'measured' on the pause,
        # or 'command' (no measurement on it came before the plan); 'none': a plan refused.
        'feet_records': (dict(nodes['gait_manager'].feet_records) if manager else {}),
        'mean_blind_pause_s': (float(np.mean(manager.blind_pauses))
                               if manager and manager.blind_pauses else None),
        # Mean of each part of the pause: to the posture, estimating, planning and committing,
        # and leaving the posture until the CPG walks (robot time, s).
        'mean_pause_breakdown_s': ({key: float(np.mean([b[key] for b in manager.pause_breakdowns]))
                                    for key in manager.pause_breakdowns[0]}
                                   if manager and manager.pause_breakdowns else None),
        'pause_breakdowns_s': ([{key: round(float(value), 3) for key, value in b.items()}
                                for b in manager.pause_breakdowns] if manager else []),
        'outcome': outcome,
        'reason': reason,
        'robot_time_s': monitor.robot_time_s(),
        'wall_time_s': None if wall_time_s is None else round(float(wall_time_s), 3),
        'robot': args.robot,
        'plant': getattr(args, 'plant', 'realistic') if args.robot in SIMULATED else None,
        'open_loop': bool(args.open_loop),
        'phase_correction': not args.no_phase_correction,
    }


def use_sim_time_override(args):
    """``[use_sim_time]``: on with the fake robot (it publishes ``/clock``)."""
    from rclpy.parameter import Parameter

    return [Parameter('use_sim_time', value=args.robot == 'fake')]


def _start_recorder(args, context):
    """The recorder node of ``--record``."""
    from rclpy.parameter import Parameter

    from hexfft_bringup.recorder_node import RecorderNode

    return RecorderNode(context=context, namespace=args.namespace, parameter_overrides=[
        *use_sim_time_override(args), Parameter('output_dir', value=str(args.record)),
        Parameter('camera_every', value=int(args.record_camera_every))])


def _store_replay_inputs(recorder, nodes, calibration_file):
    """The calibration and the perception and gait manager nodes' parameters, beside the
    recording."""
    import yaml

    if calibration_file:
        with open(calibration_file) as handle:
            recorder.add_side_file('calibration.yaml', handle.read())
    perception = nodes.get('perception')
    if perception is not None:
        values = {name: param.value for name, param in
                  perception.get_parameters_by_prefix('').items() if name != 'use_sim_time'}
        recorder.add_side_file('perception_parameters.yaml', yaml.safe_dump(
            {perception.get_name(): {'ros__parameters': values}}, sort_keys=True))
    manager = nodes.get('gait_manager')
    if manager is not None:  # for python -m hexfft_bringup.tools.replay_gait
        values = {name: param.value for name, param in
                  manager.get_parameters_by_prefix('').items() if name != 'use_sim_time'}
        recorder.add_side_file('gait_manager_parameters.yaml', yaml.safe_dump(
            {manager.get_name(): {'ros__parameters': values}}, sort_keys=True))


class Graph:
    """The hexfft graph of one process: build, spin, watch, tear down.

    ``python -m hexfft_bringup.run`` uses it, and so do the integration tests, which can reach
    the nodes (``graph.nodes['fake_robot']``) to inject faults while it runs.

    Parameters
    ----------
    args : argparse.Namespace
        From :func:`parse_args`.
    """

    def __init__(self, args):
        self.args = args
        self.nodes = {}
        self.monitor = None
        self.recorder = None
        self.markers = None
        self.context = None
        self._spinners = None
        self._frozen = False
        self._started_wall = None  # time.monotonic() when the nodes began to spin
        self.interrupted = ''  # the signal that ended the run, if one did
        self.duration_reached = False
        self.world = _world_for(args) if args.robot in SIMULATED else None
        self.calibration_file = args.calibration

    def start(self):
        """Calibrate if needed, then build and spin the nodes."""
        import rclpy
        from rclpy.context import Context

        from hexfft_bringup.run_monitor import RunMonitor

        args = self.args
        ensure_local_discovery()
        if 'perception' in args.nodes and not self.calibration_file:
            if args.robot not in SIMULATED:
                raise ValueError('--robot hexa needs --calibration FILE (python -m '
                                 'hexfft_perception.calibrate on a photograph of the board)')
            from hexfft_bringup.sim.calibration_loop import calibrate_fake_robot_camera

            self.calibration_file = calibrate_fake_robot_camera(
                noise=not args.no_noise, world_file=args.world,
                log=lambda t: print(f'hexfft: {t}'), plant=args.robot,
                robot_config=simulated_robot_config(args))
        initial_q = None
        if 'fake_robot' in args.nodes or 'mujoco_robot' in args.nodes:
            from hexfft_cpg.controller import GaitController
            from hexfft_cpg.controller_config import controller_config_from_file
            from hexfft_cpg.kinematics import load_hexa_model

            initial_q = GaitController(load_hexa_model(), controller_config_from_file()).ready_q
        self.context = Context()
        files = [str(f) for f in default_parameter_files()] + list(args.params)
        ros_args = ['--ros-args'] + [a for f in files for a in ('--params-file', f)]
        rclpy.init(args=ros_args, context=self.context)
        # The recorder and the markers are built first: the fake robot's clock runs from its
        # construction, so slow start-ups after it read as a silent robot.
        if 'fake_robot' in args.nodes:  # the markers need the fake robot's ground truth
            from hexfft_bringup.markers_node import MarkersNode

            self.markers = MarkersNode(context=self.context, namespace=args.namespace,
                                       parameter_overrides=use_sim_time_override(args))
        if args.record:
            self.recorder = _start_recorder(args, self.context)
        self.nodes = build_nodes(args, self.context, self.calibration_file, initial_q)
        if self.recorder is not None:
            _store_replay_inputs(self.recorder, self.nodes, self.calibration_file)
        self.monitor = RunMonitor(context=self.context, namespace=args.namespace,
                                  use_sim_time=args.robot in SIMULATED, total_steps=args.steps,
                                  quiet=args.quiet)
        # Every callback group of every node gets its own executor and thread, so a CPG tick
        # never waits behind a camera render, a perception frame or a step-length solve.
        self._spinners = ExecutorSet(context=self.context,
                                     switch_interval_s=args.switch_interval or None)
        for node in list(self.nodes.values()) + [self.monitor] + self._extra_nodes():
            self._spinners.add_node(node)
        freeze_startup_heap()  # full collections of the start-up heap stalled CPG ticks
        self._frozen = True
        self._spinners.start()
        if args.thread_priority:
            # Perception's worker runs the pipeline itself when it is not in a child process.
            raised, refused = share_fifo_priority(args.thread_priority,
                                                  exclude=('perception_worker',))
            if refused:
                print(f'hexfft: --thread-priority {args.thread_priority}: {refused} (needs '
                      f'root, CAP_SYS_NICE or an rtprio limit); {raised} of the threads '
                      f'raised, the others at normal scheduling', file=sys.stderr, flush=True)
        self._started_wall = time.monotonic()
        print(f'hexfft: running {", ".join(self.nodes)} ({args.robot} robot'
              + (', open loop' if args.open_loop else '') + ')', flush=True)
        return self

    def _extra_nodes(self):
        return [n for n in (self.markers, self.recorder) if n is not None]

    @property
    def manager(self):
        """The in-process gait manager core, or None."""
        node = self.nodes.get('gait_manager')
        return node.manager if node is not None else None

    def wall_time_s(self):
        """System time (s) since the nodes began to spin (0 before)."""
        return 0.0 if self._started_wall is None else time.monotonic() - self._started_wall

    def run_time_s(self):
        """The time ``--duration`` counts (s): robot time while a robot publishes ``/clock``,
        system time since the start otherwise (no simulated robot in the graph, or the HEXA
        side, which has no ``/clock``)."""
        if self.monitor is not None and self.monitor.sim_clock_running():
            return self.monitor.robot_time_s()
        return self.wall_time_s()

    def wait(self, stop=None, until=None, wall_timeout_s=None):
        """Block until the gait manager finishes, ``until()`` is true, ``--duration`` passed
        (:meth:`run_time_s`), ``stop`` is set, or ``wall_timeout_s`` passed. Returns True if
        finished."""
        deadline = None if wall_timeout_s is None else time.monotonic() + wall_timeout_s
        node = self.nodes.get('gait_manager')
        while not (stop is not None and stop.is_set()):
            if node is not None and node.finished:
                return True
            if until is not None and until():
                return True
            if self.args.duration and self.run_time_s() >= self.args.duration:
                self.duration_reached = True
                return True
            if deadline is not None and time.monotonic() > deadline:
                return False
            time.sleep(0.02)
        return False

    def _final_markers(self, settle_s=0.3, timeout_s=2.0):
        """Publish the markers once more at the end, with the walk's last footfalls: the
        tripod that lands after the last step touches down within ``settle_s`` of robot time,
        often after the timer's last publish. With ``--record``, wait until the recorder has
        the picture. Wall time is bounded by ``timeout_s``."""
        markers, monitor = self.markers, self.monitor
        if markers is None or monitor is None or self._spinners is None:
            return
        deadline = time.monotonic() + timeout_s
        settled_s = monitor.robot_time_s() + settle_s
        while time.monotonic() < deadline and (
                monitor.robot_time_s() < settled_s
                or markers.footfall_count < len(monitor.footfall_rows())):
            time.sleep(0.01)
        topic = markers.topic_name
        seen = self.recorder.received().get(topic, 0) if self.recorder is not None else 0
        if not markers.publish_if_changed() or self.recorder is None:
            return
        while self.recorder.received().get(topic, 0) <= seen and time.monotonic() < deadline:
            time.sleep(0.01)

    def _stop_children(self):
        """Interrupted: end the nodes' child processes side by side, at short notice (each
        takes up to a second to exit on a busy machine, one after the other they added up)."""
        short_notice = {'stop_pipeline': {'grace_s': 0.2}, 'stop_planning': {'timeout_s': 0.3}}
        stoppers = [threading.Thread(target=getattr(node, name), kwargs=kwargs, daemon=True)
                    for node in self.nodes.values() for name, kwargs in short_notice.items()
                    if hasattr(node, name)]
        for thread in stoppers:
            thread.start()
        for thread in stoppers:
            thread.join(timeout=5.0)

    def finish(self):
        """Stop spinning, destroy every node, shut the context down; returns the summary."""
        wall_time_s = self.wall_time_s()
        if not self.interrupted:
            time.sleep(0.2)  # let the last footfalls and states arrive
            self._final_markers()
        summary = summarise(self.args, self.nodes, self.monitor, self.world,
                            interrupted=self.interrupted, wall_time_s=wall_time_s) \
            if self.monitor is not None else None
        if summary is not None:
            summary['duration_reached'] = self.duration_reached
        self.footfalls = self.monitor.footfall_rows() if self.monitor is not None else None
        self.body_path = self.monitor.body_path() if self.monitor is not None else None
        monitor = self.monitor
        self.timeline = None if monitor is None else dict(
            step_times_s=list(monitor.step_length_times), step_lengths_m=list(
                monitor.step_lengths), period_times_s=list(monitor.period_times),
            periods_m=list(monitor.periods))
        if self.interrupted:
            self._stop_children()
        if self._spinners is not None:
            self._spinners.shutdown(timeout_sec=5.0)
            for error in self._spinners.errors:
                print(f'hexfft: a callback raised: {error!r}', file=sys.stderr)
        for node in list(self.nodes.values()) + ([self.monitor] if self.monitor else []) + (
                [self.markers] if self.markers else []):
            node.destroy_node()
        if self.recorder is not None:  # last: it has every message the others sent
            counts = self.recorder.close()
            print(f'hexfft: recorded {sum(counts.values())} messages on '
                  f'{sum(1 for c in counts.values() if c)} topics into {self.recorder.path}',
                  flush=True)
            self.recorder.destroy_node()
        self.nodes, self.monitor, self._spinners = {}, None, None
        self.markers, self.recorder = None, None
        if self._frozen:
            thaw_heap()
            self._frozen = False
        if self.context is not None:
            import rclpy

            rclpy.try_shutdown(context=self.context)
        return summary


_INTERRUPTED = False  # the last run_graph ended on a signal


def run_graph(args):
    """Run the graph until done, ``--duration``, Ctrl-C or SIGTERM; returns (exit status,
    summary)."""
    graph = Graph(args)
    status, summary = 0, None
    with InterruptHandlers() as handlers:
        try:
            graph.start()
            graph.wait()
            manager = graph.manager
            if manager is not None:
                status = 0 if manager.phase.value == 'done' else 1
                print(f'hexfft: {manager.phase.value}: {manager.reason}', flush=True)
            if graph.duration_reached:
                print(f'hexfft: --duration {args.duration:g} s passed', flush=True)
                if manager is None or manager.phase.value != 'stopped':
                    status = 0
        except Interrupted as exc:
            graph.interrupted = exc.signal_name
            print(f'hexfft: interrupted by {exc.signal_name}: stopping the graph',
                  file=sys.stderr, flush=True)
            status = 1
        except ValueError as exc:
            print(f'hexfft: {exc}', file=sys.stderr)
            status = 2
        finally:
            handlers.tearing_down()
            summary = graph.finish()
    global _INTERRUPTED
    _INTERRUPTED = bool(graph.interrupted)
    if summary is None and graph.interrupted:
        summary = {'outcome': 'interrupted', 'reason': f'{graph.interrupted} while starting',
                   'robot': args.robot, 'wall_time_s': round(graph.wall_time_s(), 3)}
    if summary is not None and args.plot and graph.world is not None:
        plot_footfalls(args.plot, graph.world, graph.footfalls, graph.body_path,
                       title=f'{summary["footfalls_in_holes"]} of {summary["footfalls"]} '
                             f'footfalls in holes, {summary["steps"]} steps, period '
                             f'{summary["true_period_m"] * 100:.1f} cm'
                             + (' (open loop)' if args.open_loop else ''))
        _plot_timeline(args.plot, graph, summary)
    return status, summary


def _plot_timeline(footfall_png, graph, summary):
    """The per-step time line next to the footfall map (``x.png`` -> ``x_timeline.png``)."""
    from hexfft_bringup.timeline import plot_timeline, step_table, timeline_path

    data = graph.timeline
    table = step_table(data['step_times_s'], data['step_lengths_m'], graph.footfalls,
                       summary['photograph_pauses_s'])
    plot_timeline(timeline_path(footfall_png), table, data['period_times_s'], data['periods_m'],
                  true_period_m=summary['true_period_m'],
                  title=f'{summary["steps"]} steps: period estimates, step length, least '
                        f'margin and photograph pause per step')


def main(argv=None):
    args = parse_args(argv)
    ensure_local_discovery()
    if args.offline:
        from hexfft_bringup.tools.offline_demo import run

        summary = run(period_m=args.spacing or 0.095, steps=args.steps)
        status = 0
    else:
        try:
            check_configuration(args)
        except ValueError as exc:
            print(f'hexfft: {exc}', file=sys.stderr)
            return 2
        status, summary = run_graph(args)
    if summary is not None:
        print(json.dumps(summary, indent=2))
        if args.summary:
            with open(args.summary, 'w') as handle:
                json.dump(summary, handle, indent=2)
    return status


if __name__ == '__main__':
    _status = main()
    if _INTERRUPTED:
        exit_now(_status)
    sys.exit(_status)
