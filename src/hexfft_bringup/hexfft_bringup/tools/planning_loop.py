"""The closed loop without ROS and without rendering, for planner work (no rclpy).

``python -m hexfft_bringup.tools.planning_loop --spacing 0.105 --steps 50`` walks the fake robot's
physics (servos, FK, stance-foot body fit, slip noise, footfall judging; ``config/world.yaml``)
with the CPG controller (``config/cpg.yaml``), the gait manager and the footfall planner built
exactly as ``gait_manager_node`` builds them (``config/gait_manager.yaml``). Only perception is
replaced: at each camera frame in the photograph posture it reports the true holes in the
bird's-eye region the in-loop calibration would choose (inset 2 cm), with 0.3 mm of noise on each
centre, the true heading with 0.06 degrees, and the true period with 0.1 mm. Planning takes
``plan_time_s`` of robot time (the robot holds meanwhile), so runs are repeatable.

With ``--perception camera`` the fake camera renders each frame of the photograph posture and
the real pipeline (``hexfft_perception.pipeline.HolePipeline``, calibrated in the loop as the
demo is) measures it, as the perception node would; the summary then says how far the
measured hole centres lay from the true ones (``hole_errors_m``: mean, spread and the largest,
per hole seen), which the stand-in leaves out. ``--pose-diagnostics`` (with ``--perception
camera``) adds, per photograph, the plant's true camera pose against the calibration's (the
pose the in-loop calibration photographed from, carried to this pause's footprint) and the
period measured from a frame rendered at that calibration pose over the same holes: a diagnostic
that reads the plant's truth (nothing in the loop uses it).

It runs about 5 times faster than the ROS graph (a 50-step walk in about 45 s on one core), so
a sweep of planner settings takes minutes. What it does not test: DDS, timing, and perception
unless ``--perception camera``.
The figures it prints are the fake robot's own (footfalls in holes, least margin), and
``margin_errors``: per plan and leg, the least true margin of the leg's footfalls until the
next plan against the margin the plan promised on its map (a diagnostic that reads the plant's
truth, like ``unsafe``: where the plans are too hopeful, and by how much).
"""

import argparse
import json
import math
import sys

import numpy as np
import yaml

from hexfft_bringup.gait.gait_manager import GaitManager
from hexfft_bringup.gait.hole_map import HolesObservation
from hexfft_bringup.gait.manager_types import Estimate, Phase
from hexfft_bringup.gait.planning_process import PlanningProcess
from hexfft_bringup.gait.step_planning import (
    GAIT_MANAGER_PARAMETERS,
    build_planner,
    build_twin,
    manager_config,
)
from hexfft_bringup.sim.calibration_loop import pose_region
from hexfft_bringup.sim.simulation import build_simulation
from hexfft_cpg.stroke import StrokeRequest
from hexfft_interfaces.config import config_path
from hexfft_interfaces.gait import GaitCommand
from hexfft_interfaces.transforms import homogeneous, rotation_from_rpy, rpy_from_rotation
from hexfft_perception.fields import split_runs

DT_S = 0.01             # CPG tick (s)
CAMERA_RATE_HZ = 15.0   # the fake robot's camera rate
REGION_INSET_M = 0.02    # holes reported: centres within the bird's-eye region, inset this much


def gait_manager_parameters(path=None, overrides=None):
    """The node's parameters: defaults, then the YAML file's ``ros__parameters`` for
    gait_manager (a file without them, such as a ``run --params`` file for other nodes only,
    changes nothing), then ``overrides`` (dict)."""
    params = dict(GAIT_MANAGER_PARAMETERS)
    path = config_path('gait_manager.yaml') if path is None else path
    with open(path, encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    section = data.get('gait_manager') if isinstance(data, dict) else None
    params.update((section or {}).get('ros__parameters') or {})
    for name, value in (overrides or {}).items():
        if name not in params:
            raise ValueError(f'unknown gait_manager parameter {name!r}')
        params[name] = type(GAIT_MANAGER_PARAMETERS[name])(value)
    return params


def fake_robot_config(path=None):
    """The fake robot's settings (servo lag and slew, physics step, ...): the shipped
    ``config/fake_robot.yaml``, then the ``fake_robot`` section of the file at ``path`` (a
    ``run --params`` file, such as a robustness row's), as the ROS graph would run them.

    Returns
    -------
    FakeRobotConfig
    """
    from hexfft_bringup.sim.fake_robot_parameters import robot_config
    from hexfft_interfaces.parameter_files import parameters_from_files

    files = [config_path('fake_robot.yaml')] + ([path] if path else [])
    return robot_config(parameters_from_files('fake_robot', files))


def walk(spacing_m, steps, seed=1, params=None, plan_time_s=0.3, max_time_s=600.0,
         log=None, perception='truth', holes=None, planning_process=False, world_file=None,
         pose_diagnostics=False, robot_config=None, params_file=None):
    """Walk ``steps`` on a uniform field of period ``spacing_m``; returns a summary dict.

    Parameters
    ----------
    spacing_m : float or None
        Hole period (m); None: the world file's segments as they are.
    steps : int
    seed : int
        Noise seed of the world and of the perception stand-in.
    params : dict, optional
        Gait manager parameters (:func:`gait_manager_parameters`).
    plan_time_s : float
        Robot time a plan takes (s).
    max_time_s : float
        Robot time after which the walk is abandoned (s).
    log : callable, optional
        ``log(text)`` for the manager's state changes and plans.
    perception : {'truth', 'camera'}
        The stand-in (true holes with small noise) or the rendered camera and real pipeline.
    holes : int, optional
        Holes in the field (default: the world file's count).
    planning_process : bool
        Plan in a child process (:class:`~.planning_process.PlanningProcess`), as the node does
        by default; the plans are the same.
    world_file : str or os.PathLike, optional
        The world (default ``config/world.yaml``).
    pose_diagnostics : bool
        With ``perception='camera'``: the camera pose of each photograph against the
        calibration's (module docstring), in the summary's ``photographs``.
    robot_config : FakeRobotConfig, optional
        The fake robot's settings (default :func:`fake_robot_config`: the shipped ones).
    params_file : str or os.PathLike, optional
        A ``run --params`` file whose ``perception_node`` section the camera perception takes
        (over ``config/perception.yaml``).
    """
    if perception not in ('truth', 'camera'):
        raise ValueError(f"perception must be 'truth' or 'camera', got {perception!r}")
    if pose_diagnostics and perception != 'camera':
        raise ValueError("pose_diagnostics needs perception='camera'")
    params = dict(gait_manager_parameters() if params is None else params)
    params['total_steps'] = int(steps)
    twin = build_twin(params)
    planning = PlanningProcess(params) if planning_process else \
        build_planner(params, twin)
    try:
        return _walk(spacing_m, seed, params, plan_time_s, max_time_s, log, perception, holes,
                     twin, planning, world_file, pose_diagnostics,
                     robot_config or fake_robot_config(), params_file)
    finally:
        if planning_process:
            planning.close()


def _walk(spacing_m, seed, params, plan_time_s, max_time_s, log, perception, holes, twin,
          planning, world_file, pose_diagnostics, robot_config, params_file):
    def plan_ahead(period, spacing):
        plan = planning.plan_ahead(period, spacing)
        # As the node's planning process does between requests, but all of them (repeatable).
        planning.plan_alternates()
        return plan

    plans = []  # (robot time, plan) of every plan the manager was given

    def plan_and_keep(*args, **kwargs):
        plan = planning.plan(*args, **kwargs)
        plans.append((t, plan))
        return plan

    manager = GaitManager(manager_config(params, twin), plan_and_keep,
                          on_standing=planning.record_feet,
                          plan_ahead=plan_ahead if params['plan_ahead'] else None)
    cpg = build_twin(params)  # the CPG node's controller, ticked
    sim = build_simulation(world_file, period_override_m=spacing_m, noise=True, seed=seed,
                           initial_q=cpg.ready_q, holes_override=holes,
                           robot_config=robot_config)
    robot, world = sim.robot, sim.world
    camera = _CameraPerception(
        sim, world_file, robot_config,
        _calibration_camera_pose(world_file, params, robot_config) if pose_diagnostics
        else None, params_file) if perception == 'camera' else None
    rng = np.random.default_rng(seed + 7)
    pending, state, footprint, settled_at = StrokeRequest(), None, None, math.inf
    view_x = None  # what the stand-in reports: found at the first photograph
    t, next_frame, busy_until, command = 0.0, 0.0, 0.0, None
    while manager.phase not in (Phase.DONE, Phase.STOPPED) and t < max_time_s:
        if cpg.state_name != state:
            state = cpg.state_name
            manager.on_gait_state(state, t)
            if state == 'to_photograph':
                pause_pose = robot.body_transform.copy()
                footprint = (pause_pose[0, 3], math.atan2(pause_pose[1, 0], pause_pose[0, 0]))
            elif state == 'photograph':
                settled_at = t + manager.config.settle_time_s
        manager.on_step_count(cpg.step_count, t)
        measured = robot.measured_joint_positions()
        planning.set_joints(measured)
        if command is not None:  # as gait_manager_node: measured joints against the command
            manager.on_posture_error(float(np.max(np.abs(measured - command))), t)
        manager.on_robot_alive(t)
        if t >= next_frame - 1e-9:
            next_frame += 1.0 / CAMERA_RATE_HZ
            manager.on_camera_frame(t)
            if state == 'photograph' and footprint is not None:
                if camera is None:
                    if view_x is None:
                        view_x = _view_x(sim, pause_pose)
                    _observe(manager, world, footprint, view_x, t, rng)
                else:
                    camera.observe(manager, footprint, t, settled=t >= settled_at - 1e-9,
                                   pause_pose=pause_pose)
        if t >= busy_until and round(t / DT_S) % 2 == 0:  # the node's 50 Hz timer
            for action in manager.update(t):
                if action.kind == 'state' and log is not None:
                    log(f'[{t:7.2f}] {action.value}')
                if action.kind == 'step_length' and plan_time_s > 0:
                    busy_until = t + plan_time_s
                _apply(cpg, action, pending)
                if action.kind in _STROKE_PIECES:  # cpg_node reports each stroke it applies
                    manager.on_stroke_applied(cpg.step_length, cpg.stroke_offsets,
                                              cpg.turn_per_step, t)
        command = cpg.tick()
        robot.set_command(command)
        robot.advance(DT_S)
        t += DT_S
    summary = robot.summary()
    falls = robot.footfalls
    extra = {} if camera is None else camera.summary()
    return {**extra,
        'spacing_m': spacing_m, 'steps': manager.steps_done, 'outcome': manager.phase.value,
        'reason': manager.reason, 'footfalls': summary['footfalls'],
        'footfalls_in_holes': summary['footfalls_in_holes'],
        'min_margin_m': summary['min_margin_m'], 'blind_steps': manager.blind_steps,
        'step_lengths_m': [round(s, 5) for s in manager.step_lengths],
        'photograph_fallbacks': cpg.photograph_fallbacks,
        'blend_fallbacks': cpg.blend_fallbacks, 'robot_time_s': round(t, 2),
        'plans_ahead_taken': manager.hints_taken,
        'alternatives_taken': manager.alternates_taken,
        'plans_ahead_refused': manager.hints_refused,
        'median_photograph_pause_s': (round(float(np.median(manager.photograph_pauses)), 3)
                                      if manager.photograph_pauses else None),
        'unsafe': [{'t_s': round(f[0], 2), 'leg': int(f[1]), 'x_m': round(f[2], 4),
                    'margin_m': round(f[6], 4)} for f in falls[falls[:, 5] > 0]],
        'margin_errors': margin_errors(plans, falls),
    }


def margin_errors(plans, falls):
    """How much less ground each leg had than its plan promised (a diagnostic that reads the
    plant's truth: the fake robot's footfalls).

    For every plan walked and every leg with a hole near it, the least true margin of that
    leg's footfalls from the plan to the next one (a stance foot set down again counts too)
    against the plan's margin on the holes as the map held them (``margins_m`` plus the growth
    ``uncertainty_m``): negative where the plan promised more than the leg had.

    Parameters
    ----------
    plans : list of (float, Plan)
        Robot time (s) each plan was made, and the plan, in order.
    falls : numpy.ndarray, shape (N, 7)
        The fake robot's footfalls (columns ``FOOTFALL_COLUMNS``).

    Returns
    -------
    dict
        ``worst``: the 6 most negative, each with the step (index of the plan), leg name,
        planned and true margin (m); ``per_leg_min_m``: the most negative per leg (m, None
        where no footfall was compared).
    """
    from hexfft_interfaces.joints import LEGS

    rows = []
    for k, (t, plan) in enumerate(plans):
        until = plans[k + 1][0] if k + 1 < len(plans) else math.inf
        during = falls[(falls[:, 0] > t) & (falls[:, 0] <= until)] if len(falls) else falls
        for leg in range(len(LEGS)):
            mine = during[during[:, 1] == leg] if len(during) else during
            planned = float(plan.margins_m[leg]) + float(plan.uncertainty_m)
            if not len(mine) or not math.isfinite(planned):
                continue
            true = float(mine[:, 6].min())
            rows.append((true - planned, k, leg, planned, true))
    rows.sort()
    per_leg = {}
    for error, _, leg, _, _ in rows:
        per_leg.setdefault(LEGS[leg], round(error, 4))
    return {'worst': [{'step': k, 'leg': LEGS[leg], 'planned_m': round(planned, 4),
                       'true_m': round(true, 4), 'error_m': round(error, 4)}
                      for error, k, leg, planned, true in rows[:6]],
            'per_leg_min_m': {leg: per_leg.get(leg) for leg in LEGS}}


def _view_x(sim, pause_pose):
    """Forward range (m) of the holes the stand-in reports: the region the in-loop calibration
    chooses for this camera in the photograph posture it holds now, measured from the footprint
    of the pause it was taken from (``pause_pose``, the level body's (4, 4) pose), inset by
    :data:`REGION_INSET_M` (the pipeline keeps the holes whole inside its crop)."""
    footprint = homogeneous(
        rotation_from_rpy(0.0, 0.0, math.atan2(pause_pose[1, 0], pause_pose[0, 0])),
        (pause_pose[0, 3], pause_pose[1, 3], 0.0))
    region = pose_region(sim.camera.intrinsics, np.linalg.inv(footprint) @
                         sim.camera.pose_in_world(sim.robot.body_transform))
    if region is None:
        raise RuntimeError("the fake robot's camera sees none of the bird's-eye region")
    return region.x_min + REGION_INSET_M, region.x_max - REGION_INSET_M


def _observe(manager, world, footprint, view_x, t, rng):
    """The perception stand-in: true holes, heading and period, with small noise."""
    x0, yaw = footprint
    ahead = (world.centres_x - x0) / math.cos(yaw)
    seen = ahead[(ahead > view_x[0]) & (ahead < view_x[1])]
    centres = seen + rng.normal(0.0, 0.0003, seen.size)
    manager.on_holes(HolesObservation(centres_x=centres, stamp_s=t,
                                      centres_y=np.zeros(centres.size),
                                      line_yaw_rad=math.pi / 2 - yaw + rng.normal(0, 0.001)))
    # As the pipeline: where the view holds a change of spacing, the run the feet meet next.
    runs = split_runs(seen)
    period = runs[0].period_m if len(runs) > 1 else world.period_at(x0 + 0.4)
    manager.on_estimate(Estimate(period_m=period + rng.normal(0, 0.0001),
                                 spacing_m=period - world.hole_width_m + rng.normal(0, 0.0001),
                                 confidence=0.9, stamp_s=t))


class _CameraPerception:
    """The rendered camera and the real pipeline in place of the perception node."""

    def __init__(self, sim, world_file, robot_config, calibration_pose=None,
                 params_file=None):
        from hexfft_bringup.sim.calibration_loop import calibrate_fake_robot_camera
        from hexfft_interfaces.parameter_files import parameters_from_files
        from hexfft_perception.birdseye import load_calibration
        from hexfft_perception.perception_parameters import pitch_check_config
        from hexfft_perception.pipeline import HolePipeline, PipelineConfig
        from hexfft_perception.segmentation import SegmentationConfig

        self._sim = sim
        # The perception node's own settings (config/perception.yaml, then the --params
        # file's perception_node section).
        p = parameters_from_files('perception_node', [config_path('perception.yaml')] +
                            ([params_file] if params_file else []))
        segmentation = SegmentationConfig(hsv_lower=tuple(p['hsv_lower']),
                                          hsv_upper=tuple(p['hsv_upper']))
        # Calibrated as the run does: this world's camera, this robot's servos.
        calibration = load_calibration(calibrate_fake_robot_camera(world_file=world_file,
                                                                   robot_config=robot_config))
        pitch_check = pitch_check_config(p) if calibration.has_intrinsics else None
        self._pipeline = HolePipeline(calibration, PipelineConfig(
            segmentation=segmentation, method=p['method'], pitch_check=pitch_check))
        # As the node: frames of the posture before it settled are not measured (the pitch
        # check fuses the frames it measures).
        self._settled_only = bool(p['require_photograph_posture'])
        self._min_confidence = float(p['min_confidence'])
        self.errors = []   # measured minus true centre (m), every hole of every settled frame
        self.rejected = 0
        # Pose diagnostics: T_footprint_camera of the calibration (None: off), and per settled
        # frame (time, period, period at the calibration pose, T_calibration_camera).
        self._calibration_pose = calibration_pose
        self._poses = []

    def observe(self, manager, footprint, t, settled=True, pause_pose=None):
        """Measure a frame and hand it to the manager (which drops frames taken before the
        posture settled, by their stamp: only settled frames count in ``errors``);
        ``pause_pose`` (4, 4), the body before the posture, for the pose diagnostics."""
        if self._settled_only and not settled:
            return
        result = self._pipeline.process(self._sim.camera.render(self._sim.robot.body_transform),
                                        pose_key=footprint if self._settled_only else None)
        if settled and self._calibration_pose is not None and pause_pose is not None:
            self._diagnose(result, t, pause_pose)
        if not result.ok or result.confidence < self._min_confidence:
            self.rejected += 1
            return
        x0, yaw = footprint
        measured = np.asarray(result.hole_centres_x, dtype=float)
        truth = (self._sim.world.centres_x - x0) / math.cos(yaw)
        nearest = truth[np.argmin(np.abs(truth[None, :] - measured[:, None]), axis=1)]
        if settled:
            self.errors.extend((measured - nearest).tolist())
        manager.on_holes(HolesObservation(
            centres_x=measured, stamp_s=t, centres_y=np.asarray(result.hole_centres_y, float),
            line_yaw_rad=result.line_yaw_rad))
        manager.on_estimate(Estimate(period_m=result.period_m, spacing_m=result.spacing_m,
                                     confidence=result.confidence, stamp_s=t))

    def _diagnose(self, result, t, pause_pose):
        from hexfft_perception import render

        camera = self._sim.camera
        reference = _level_footprint(pause_pose) @ self._calibration_pose
        image = render.render(camera.intrinsics, reference, camera.scene, camera.effects,
                              rng=len(self._poses))
        at_calibration = self._pipeline.process(image)
        true = camera.pose_in_world(self._sim.robot.body_transform)
        self._poses.append((t, result.period_m if result.ok else math.nan,
                            at_calibration.period_m if at_calibration.ok else math.nan,
                            np.linalg.inv(reference) @ true))

    def photographs(self):
        """Per photograph (settled frames 0.5 s apart or more start a new one): the median
        period (m), the median period at the calibration pose (m), and the true camera's
        offset from the calibration pose in the optical frame (x right, y down, z forward;
        mm) with its rotation (roll, pitch, yaw of that offset, deg)."""
        groups, last = [], None
        for row in self._poses:
            if last is None or row[0] - last > 0.5:
                groups.append([])
            groups[-1].append(row)
            last = row[0]
        out = []
        for group in groups:
            offset = group[-1][3]
            out.append({
                't_s': round(group[0][0], 2),
                'period_m': round(float(np.nanmedian([g[1] for g in group])), 6),
                'period_at_calibration_pose_m': round(
                    float(np.nanmedian([g[2] for g in group])), 6),
                'camera_offset_mm': [round(float(v) * 1e3, 3) for v in offset[:3, 3]],
                'camera_rotation_deg': [round(math.degrees(v), 4)
                                        for v in rpy_from_rotation(offset[:3, :3])]})
        return out

    def summary(self):
        errors = np.asarray(self.errors)
        stats = {'mean': None, 'std': None, 'max_abs': None} if errors.size == 0 else {
            'mean': round(float(errors.mean()), 5), 'std': round(float(errors.std()), 5),
            'max_abs': round(float(np.abs(errors).max()), 5)}
        out = {'hole_errors_m': stats, 'frames_rejected': self.rejected}
        if self._calibration_pose is not None:
            out['photographs'] = self.photographs()
        return out


def _level_footprint(body):
    """The level footprint (4, 4) under a body pose (4, 4): its x, y and yaw."""
    return homogeneous(rotation_from_rpy(0.0, 0.0, math.atan2(body[1, 0], body[0, 0])),
                       (body[0, 3], body[1, 3], 0.0))


def _calibration_camera_pose(world_file, params, robot_config):
    """``T_footprint_camera`` (4, 4) of the in-loop calibration's photograph: the plant's true
    camera in the photograph posture the CPG takes from the ready posture, settled as
    :func:`~hexfft_bringup.sim.calibration_loop.calibrate_fake_robot_camera` settles it, in the
    footprint of the robot standing before it (plant truth: diagnostics only)."""
    from hexfft_bringup.sim.calibration_loop import take_photograph_posture

    controller = build_twin(params)
    sim = build_simulation(world_file, noise=True, initial_q=controller.ready_q,
                           robot_config=robot_config, at_calibration=True)
    robot = sim.robot
    footprint = _level_footprint(take_photograph_posture(controller, robot, DT_S))
    return np.linalg.inv(footprint) @ sim.camera.pose_in_world(robot.body_transform)


_STROKE_PIECES = {'step_length': 'step_length', 'stroke_offsets': 'stroke_offsets',
                  'turn': 'step_turn'}
"""Gait manager action kinds -> :class:`hexfft_cpg.stroke.StrokeRequest` pieces."""


def _apply(cpg, action, pending):
    """Hand an action to the CPG as cpg_node does (step, offsets and turn as one stroke)."""
    if action.kind == 'gait_command':
        command, count = GaitCommand.parse(action.value)
        cpg.command(str(command), count)
    elif action.kind in _STROKE_PIECES:
        length, offsets, turn = pending.combine(cpg, _STROKE_PIECES[action.kind], action.value)
        try:
            cpg.check_stroke_request(length, offsets, turn)
        except ValueError:
            return  # as cpg_node: kept until a later piece makes the stroke feasible
        cpg.set_stroke_request(length, offsets, turn)
        pending.clear()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--spacing', type=float, nargs='+', metavar='M',
                        help='hole periods, one walk each (default 0.095, or with --world its '
                             'segments as they are)')
    parser.add_argument('--world', metavar='FILE', help="world YAML (default config/world.yaml); "
                        "without --spacing its segments as they are")
    parser.add_argument('--steps', type=int, default=50)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--params', metavar='FILE',
                        help='a run --params YAML: its gait_manager, fake_robot (servo lag '
                             'and slew) and perception_node sections apply (default: config/)')
    parser.add_argument('--set', nargs='+', default=[], metavar='NAME=VALUE',
                        help='override gait_manager parameters')
    parser.add_argument('--no-phase-correction', action='store_true')
    parser.add_argument('--perception', choices=('truth', 'camera'), default='truth',
                        help='true holes with small noise (default), or the rendered camera '
                             'and the real pipeline')
    parser.add_argument('--pose-diagnostics', action='store_true',
                        help='with --perception camera: per photograph, the true camera pose '
                             "against the calibration's and the period measured at the latter "
                             '(reads the plant truth; a diagnostic)')
    parser.add_argument('--holes', type=int, help='holes in the field (default: the world '
                                                  "file's count)")
    parser.add_argument('--plan-time', type=float, default=0.3, metavar='S',
                        help='robot time each plan takes (default 0.3 s)')
    parser.add_argument('--verbose', action='store_true', help='print states and plans')
    args = parser.parse_args(argv)
    if args.pose_diagnostics and args.perception != 'camera':
        parser.error('--pose-diagnostics needs --perception camera')
    if not (math.isfinite(args.plan_time) and args.plan_time >= 0):
        parser.error('--plan-time must be >= 0 s')
    overrides = dict(item.split('=', 1) for item in args.set)
    overrides = {name: yaml.safe_load(value) for name, value in overrides.items()}
    if args.no_phase_correction:
        overrides['phase_correction'] = False
    params = gait_manager_parameters(args.params, overrides)
    robot_config = fake_robot_config(args.params)
    failed = False
    spacings = args.spacing or ([None] if args.world else [0.095])
    for spacing in spacings:
        result = walk(spacing, args.steps, seed=args.seed, params=params,
                      plan_time_s=args.plan_time,
                      log=print if args.verbose else None, perception=args.perception,
                      holes=args.holes, world_file=args.world,
                      pose_diagnostics=args.pose_diagnostics,
                      robot_config=robot_config, params_file=args.params)
        print(json.dumps(result), flush=True)
        failed |= result['footfalls_in_holes'] > 0
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
