"""Calibration in the loop: the bird's-eye calibration of the fake robot's own camera.

The demo calibrates exactly as a user calibrates a real HEXA: the robot takes its photograph
posture (driven by the CPG controller, with the same parameters as the CPG node), a chessboard
lies flat in front of it, the camera takes a picture, and the real calibration code
(:func:`hexfft_perception.calibration.calibrate_birdseye`) fits the homography from that
picture. The true camera pose of the simulation is never handed over; the simulated mount
error (``camera_pitch_error_rad``, ``camera_height_error_m`` of ``config/world.yaml``) is what
the calibration must absorb.

The result is cached under ``config/calibration/`` with a key made from everything that
decides the camera geometry (camera, HEXA and CPG configuration and the world's camera error),
so it is recomputed only when one of them changes.
"""

import dataclasses
import hashlib
import json
import math
import pathlib

import numpy as np

from hexfft_cpg.config import config_path, node_parameters

CACHE_DIR_NAME = 'calibration'


def controller_config_from_file(cpg_file=None):
    """The CPG controller's configuration from a ``cpg_node`` parameter file.

    Parameters
    ----------
    cpg_file : path, optional
        Default ``config/cpg.yaml``.

    Returns
    -------
    hexfft_cpg.controller.ControllerConfig
    """
    from hexfft_cpg.controller import ControllerConfig
    from hexfft_cpg.cpg_node import _PARAMETERS as CPG_PARAMETERS

    path = pathlib.Path(cpg_file) if cpg_file else config_path('cpg.yaml')
    values = node_parameters(path, 'cpg_node')
    fields = {}
    for name, (field, _default, _text) in CPG_PARAMETERS.items():
        if field is not None and name in values:
            fields[field] = values[name]
    return ControllerConfig(**fields)


def _cache_key(world, controller_config, files):
    world_noise = world.get('noise', {}) if isinstance(world, dict) else {}
    parts = {
        'camera_errors': {k: world_noise.get(k) for k in ('camera_pitch_error_rad',
                                                          'camera_height_error_m')},
        "noise": bool(world_noise),
        'controller': repr(controller_config),
        'files': {str(name): hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()
                  for name, path in files.items()},
    }
    text = json.dumps(parts, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def calibrate_fake_robot_camera(noise=True, cpg_file=None, world_file=None, cache_dir=None,
                                log=None):
    """Calibrate the fake robot's camera from a rendered chessboard, with caching.

    Parameters
    ----------
    noise : bool
        Whether the fake robot runs with the world's noise (its camera then has the mount
        error the calibration must see).
    cpg_file, world_file : path, optional
        Parameter files (default ``config/cpg.yaml``, ``config/world.yaml``).
    cache_dir : path, optional
        Default ``config/calibration`` next to the other configuration files.
    log : callable, optional
        Progress messages.

    Returns
    -------
    pathlib.Path
        The calibration YAML for ``perception_node``'s ``calibration_file``.

    Raises
    ------
    hexfft_perception.calibration.CalibrationError
        When the board is not found or the fit is poor (the camera cannot see the region).
    """
    import yaml

    from hexfft_cpg.controller import GaitController
    from hexfft_cpg.kinematics import load_hexa_model
    from hexfft_perception import render
    from hexfft_perception.birdseye import CalibrationError
    from hexfft_perception.calibration import (
        BoardPlacement,
        calibrate_birdseye,
        visible_x_range,
    )

    from .simulation import build_simulation

    log = log or (lambda text: None)
    world_path = pathlib.Path(world_file) if world_file else config_path('world.yaml')
    config = controller_config_from_file(cpg_file)
    files = {'camera': config_path('camera.yaml'), 'hexa': config_path('hexa.yaml'),
             'world': world_path}
    world = yaml.safe_load(world_path.read_text()) if noise else {}
    key = _cache_key(world, config, files)
    cache = pathlib.Path(cache_dir) if cache_dir else config_path('camera.yaml').parent / \
        CACHE_DIR_NAME
    target = cache / f'fake_robot_{key}.yaml'
    if target.is_file():
        log(f'calibration: cached {target}')
        return target

    model = load_hexa_model()
    controller = GaitController(model, config)
    sim = build_simulation(world_file=world_path, noise=noise, initial_q=controller.ready_q)
    robot = sim.robot
    dt = 1.0 / config.rate_hz
    robot.set_command(controller.tick())
    robot.advance(dt)
    footprint = robot.body_transform.copy()
    controller.command('photograph')
    for _ in range(int(30.0 / dt)):
        robot.set_command(controller.tick())
        robot.advance(dt)
        if controller.state_name == 'photograph':
            break
    else:
        raise RuntimeError('the CPG controller did not reach the photograph posture')
    placement = BoardPlacement()
    # The board lies where the user is told to put it: centred placement.centre_x ahead of
    # base_footprint (the standing robot's footprint; the feet do not move for the photograph).
    ahead = footprint[:3, :3] @ np.array([placement.centre_x, placement.centre_y, 0.0])
    board = render.Chessboard(cols=placement.cols, rows=placement.rows, square=placement.square,
                              centre_x=float(footprint[0, 3] + ahead[0]),
                              centre_y=float(footprint[1, 3] + ahead[1]))
    scene = render.Scene(objects=(board,), ground_bgr=sim.world.ground_bgr)
    image = render.render(sim.camera.intrinsics, sim.camera.pose_in_world(robot.body_transform),
                          scene, sim.camera.effects, rng=0)
    # The default region may reach nearer than this camera sees: shrink it to the forward
    # range the camera sees at full width, as the calibrate CLI's message tells a user to.
    probe = calibrate_birdseye([image], placement, image_names=['fake robot camera'],
                               require_in_view=False)
    region = probe.region
    seen = visible_x_range(np.linalg.inv(probe.homography), region, probe.image_size)
    if seen is None:
        raise CalibrationError("the fake robot's camera sees none of the bird's-eye region")
    region = dataclasses.replace(region, x_min=max(region.x_min, math.ceil(seen[0] * 100) / 100),
                                 x_max=min(region.x_max, math.floor(seen[1] * 100) / 100))
    calibration = calibrate_birdseye([image], placement, region,
                                     image_names=['fake robot camera'])
    cache.mkdir(parents=True, exist_ok=True)
    calibration.save(target)
    log(f'calibration: made {target} from a rendered chessboard '
        f'(re-projection error {calibration.reprojection_rms_px:.3f} px RMS)')
    return target
