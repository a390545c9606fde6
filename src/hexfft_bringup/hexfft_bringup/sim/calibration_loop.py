"""Calibration in the loop: the bird's-eye calibration of the fake robot's own camera.

The demo calibrates exactly as a user calibrates a real HEXA, in two steps. First the
intrinsics: a hand-held chessboard is shown to the camera in a dozen poses
(:func:`hexfft_perception.scenes.handheld_board_views`, rendered through the camera's lens) and
:func:`hexfft_perception.calibration.calibrate_intrinsics` fits K and the lens distortion (what
``calibrate --intrinsics`` does). Then the ground: the robot takes its photograph posture
(driven by the CPG controller, with the same parameters as the CPG node), a chessboard lies flat
in front of it, the camera takes a picture, and
:func:`hexfft_perception.calibration.calibrate_birdseye` fits the homography on the undistorted
corners (``calibrate --camera-info``). The true camera pose and lens of the simulation are never
handed over; the simulated mount error (``camera_pitch_error_rad``, ``camera_height_error_m`` of
``config/world.yaml``) and the lens of ``config/camera.yaml`` are what the calibration must
absorb. The board is not put down exactly where the user is told to put it either: it lies
``calibration_board_position_error_m`` off and turned by ``calibration_board_yaw_error_rad``
(world.yaml's noise, in a direction drawn from its seed, :func:`board_placement_error`), and the
calibration assumes the nominal placement, as a user's does.

The result is cached under ``config/calibration/`` with a key made from everything that
decides the camera geometry (camera and lens, HEXA and CPG configuration and the world's camera
error), so it is recomputed only when one of them changes; the camera_info of the first step is
kept beside it (``fake_robot_<key>_camera_info.yaml``).
"""

import dataclasses
import hashlib
import json
import math
import os
import pathlib

import numpy as np

from hexfft_cpg.controller_config import controller_config_from_file
from hexfft_interfaces.config import config_path

CACHE_DIR_NAME = 'calibration'
SETTLE_S = 0.5
"""Time the robot stands still in the posture before the calibration picture (s)."""
BOARD_CENTRES_X_M = (0.33, 0.40, 0.45, 0.50)
"""Board placements tried, nearest first (m ahead of base_footprint)."""
MAX_REGION_X_M = 0.65
"""Farthest bird's-eye row (m). Farther, blur that grows with distance biases the period (about
1 % with the camera at 13 degrees down and rows to 0.75 m); to 0.65 m, rendered photographs at
9-15 cm gave periods within 0.21 mm and hole centres within 0.42 mm. The rows from 0.31 m (what
the 13-degree camera sees whole near) to 0.65 m hold two whole 4 cm holes at any phase up to
14 cm (1 of 8 frames at 15 cm had one); to 0.61 m, 13 cm was the limit, and a 13 cm walk whose
gait kept the holes at the region's edges stopped for want of estimates."""


INTRINSIC_VIEWS = 12
"""Hand-held board views the in-loop intrinsics calibration takes."""


def take_photograph_posture(controller, robot, dt):
    """Drive ``robot`` with ``controller`` from its ready posture into the photograph posture
    as the CPG's ``photograph`` command takes it (the unidirectional approach included), then
    :data:`SETTLE_S` more, so the servos have caught up: a still robot is photographed.

    Parameters
    ----------
    controller : hexfft_cpg.controller.CpgController
    robot : the fake robot (``set_command``, ``advance``, ``body_transform``)
    dt : float
        The controller's tick (s).

    Returns
    -------
    numpy.ndarray
        (4, 4) body pose after the first tick, before the posture (the standing robot).

    Raises
    ------
    RuntimeError
        When the controller does not reach the photograph posture within 30 s.
    """
    robot.set_command(controller.tick())
    robot.advance(dt)
    standing = robot.body_transform.copy()
    controller.command('photograph')
    for _ in range(int(30.0 / dt)):
        robot.set_command(controller.tick())
        robot.advance(dt)
        if controller.state_name == 'photograph':
            break
    else:
        raise RuntimeError('the CPG controller did not reach the photograph posture')
    for _ in range(int(SETTLE_S / dt)):
        robot.set_command(controller.tick())
        robot.advance(dt)
    return standing


def _cache_key(world, controller_config, files, lens=None, robot=None):
    world_noise = world.get('noise', {}) if isinstance(world, dict) else {}
    parts = {
        # The camera's intrinsics and lens (also in the camera file's hash; explicit because
        # they decide the whole calibration), and the two-step procedure itself.
        'lens': None if lens is None else [float(c) for c in lens],
        'steps': f'intrinsics ({INTRINSIC_VIEWS} hand-held views) + ground board',
        'camera_errors': {k: world_noise.get(k) for k in (
            'camera_pitch_error_rad', 'camera_height_error_m',
            'calibration_board_position_error_m', 'calibration_board_yaw_error_rad')},
        "noise": bool(world_noise),
        'controller': repr(controller_config),
        'max_region_x_m': MAX_REGION_X_M,  # the region's rule, not only the geometry
        'files': {str(name): hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()
                  for name, path in files.items()},
    }
    if robot is not None and robot != type(robot)():
        parts['robot'] = repr(robot)  # only where it differs: default runs keep their cache
    text = json.dumps(parts, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


BOARD_ERROR_STREAM = 23
"""Second seed word of the placement error's random stream (apart from the world's other
noise drawn from the same seed)."""


def board_placement_error(noise):
    """Where the in-loop calibration's ground board really lies against where it should.

    Parameters
    ----------
    noise : hexfft_bringup.sim.world.NoiseConfig
        ``calibration_board_position_error_m`` (distance), ``calibration_board_yaw_error_rad``
        (turn) and ``seed`` (the direction of the one and the sign of the other).

    Returns
    -------
    tuple of float
        ``(dx, dy, dyaw)``: offset (m) of the board centre in ``base_footprint`` and its turn
        (rad, counter-clockwise) about its centre.
    """
    rng = np.random.default_rng((int(noise.seed), BOARD_ERROR_STREAM))
    direction = float(rng.uniform(0.0, 2.0 * math.pi))
    sign = 1.0 if rng.uniform() < 0.5 else -1.0
    distance = noise.calibration_board_position_error_m
    return (distance * math.cos(direction), distance * math.sin(direction),
            sign * noise.calibration_board_yaw_error_rad)


def board_frame(footprint, placement, error):
    """``T_world_board``, shape (4, 4): the ground board's own frame (origin at its centre, x
    along its rows of corners), where ``placement`` (in ``base_footprint``) puts it, moved and
    turned by ``error`` (:func:`board_placement_error`).

    Parameters
    ----------
    footprint : array_like, shape (4, 4)
        ``base_footprint`` in ``world`` (only its x, y and yaw count: the board lies flat).
    placement : hexfft_perception.calibration.BoardPlacement
    error : tuple of float
        ``(dx, dy, dyaw)``.
    """
    footprint = np.asarray(footprint, dtype=float)
    yaw = math.atan2(footprint[1, 0], footprint[0, 0])
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy, dyaw = error
    local = np.array([placement.centre_x + dx, placement.centre_y + dy])
    frame = np.eye(4)
    frame[:2, 3] = footprint[:2, 3] + np.array([[c, -s], [s, c]]) @ local
    cb, sb = math.cos(yaw + dyaw), math.sin(yaw + dyaw)
    frame[:2, :2] = [[cb, -sb], [sb, cb]]
    return frame


def default_cache_dir():
    """Where fake-robot calibrations are cached when no ``cache_dir`` is given.

    Returns
    -------
    pathlib.Path
        ``config/calibration`` beside the configuration files when that can be written (a source
        checkout), else the user's cache directory: an installed workspace's share directory
        is read-only to its users, and must not collect files.
    """
    config_dir = config_path('camera.yaml').parent
    in_config = config_dir / CACHE_DIR_NAME
    if os.access(in_config if in_config.is_dir() else config_dir, os.W_OK):
        return in_config
    base = os.environ.get('XDG_CACHE_HOME') or pathlib.Path.home() / '.cache'
    return pathlib.Path(base) / 'hexfft' / CACHE_DIR_NAME


def calibrate_fake_robot_camera(noise=True, cpg_file=None, world_file=None, cache_dir=None,
                                log=None, plant='fake', robot_config=None):
    """Calibrate the fake robot's camera from a rendered chessboard, with caching.

    Parameters
    ----------
    noise : bool
        Whether the fake robot runs with the world's noise (its camera then has the mount
        error the calibration must see).
    cpg_file, world_file : path, optional
        Parameter files (default ``config/cpg.yaml``, ``config/world.yaml``).
    cache_dir : path, optional
        Default ``config/calibration`` next to the other configuration files, or, where that
        directory cannot be written (an installed share directory),
        ``$XDG_CACHE_HOME/hexfft/calibration`` (``~/.cache/hexfft/calibration``).
    log : callable, optional
        Progress messages.
    plant : str
        The simulated robot that takes the picture: ``'fake'`` (kinematic) or ``'mujoco'``
        (:mod:`hexfft_bringup.sim.mujoco_plant`, with its default parameters: a body that
        sags under its weight sees the board from where it really stands).
    robot_config : FakeRobotConfig or MujocoPlantConfig, optional
        The simulated robot's settings (servo lag, slew, ...) as the run has them, so the
        robot photographs the board with the servos it walks with (a real robot is calibrated
        on its own servos: their play and lag in the photograph posture are in the
        calibration); default: the plant's built-in settings.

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

    from hexfft_bringup.sim.simulation import build_simulation
    from hexfft_cpg.controller import GaitController
    from hexfft_cpg.kinematics import load_hexa_model
    from hexfft_perception import render
    from hexfft_perception.birdseye import CalibrationError
    from hexfft_perception.calibration import (
        BoardPlacement,
        calibrate_birdseye,
        find_board_corners,
    )
    from hexfft_perception.camera_info import write_camera_info

    log = log or (lambda text: None)
    world_path = pathlib.Path(world_file) if world_file else config_path('world.yaml')
    config = controller_config_from_file(cpg_file)
    files = {'camera': config_path('camera.yaml'), 'hexa': config_path('hexa.yaml'),
             'world': world_path}
    world = yaml.safe_load(world_path.read_text()) if noise else {}
    from hexfft_bringup.sim.world import NoiseConfig

    placement_error = board_placement_error(NoiseConfig.from_dict(
        world.get('noise') if isinstance(world, dict) else None))
    from hexfft_perception.camera import load_camera_config

    camera_intrinsics, _ = load_camera_config(files['camera'])
    key = _cache_key(world, config, files, robot=robot_config,
                     lens=(*camera_intrinsics.size, camera_intrinsics.fx, camera_intrinsics.fy,
                           camera_intrinsics.cx, camera_intrinsics.cy,
                           *camera_intrinsics.distortion))
    cache = pathlib.Path(cache_dir) if cache_dir else default_cache_dir()
    if plant not in ('fake', 'mujoco'):
        raise ValueError(f"plant must be 'fake' or 'mujoco', got {plant!r}")
    target = cache / f'{plant}_robot_{key}.yaml'
    if target.is_file():
        log(f'calibration: cached {target}')
        return target

    model = load_hexa_model()
    controller = GaitController(model, config)
    if plant == 'mujoco':
        from hexfft_bringup.sim.mujoco_plant import build_mujoco_simulation

        sim = build_mujoco_simulation(world_file=world_path, noise=noise,
                                      initial_q=controller.ready_q, plant_config=robot_config,
                                      at_calibration=True)
    else:
        sim = build_simulation(world_file=world_path, noise=noise, initial_q=controller.ready_q,
                               robot_config=robot_config, at_calibration=True)
    robot = sim.robot
    camera_info = _calibrate_intrinsics(sim.camera, log)
    info_target = cache / f'fake_robot_{key}_camera_info.yaml'
    write_camera_info(info_target, camera_info)
    footprint = take_photograph_posture(controller, robot, 1.0 / config.rate_hz)
    image, placement = None, None
    camera_pose = sim.camera.pose_in_world(robot.body_transform)
    # The board lies about where the user is told to put it, centred ahead of base_footprint
    # (the standing robot's footprint; the feet do not move for the photograph), off by the
    # placement error. It is rendered in its own frame (the only object: the ground is plain).
    # Nearer placements first; one the camera sees whole is used.
    for centre_x in BOARD_CENTRES_X_M:
        candidate = BoardPlacement(centre_x=centre_x)
        board = render.Chessboard(cols=candidate.cols, rows=candidate.rows,
                                  square=candidate.square, centre_x=0.0, centre_y=0.0)
        scene = render.Scene(objects=(board,), ground_bgr=sim.world.ground_bgr)
        pose_in_board = np.linalg.inv(board_frame(footprint, candidate, placement_error)) \
            @ camera_pose
        picture = render.render(sim.camera.intrinsics, pose_in_board, scene,
                                sim.camera.effects, rng=0)
        try:
            find_board_corners(picture, candidate.cols, candidate.rows)
        except CalibrationError:
            continue
        image, placement = picture, candidate
        break
    if image is None:
        raise CalibrationError("the fake robot's camera sees no whole chessboard at x = "
                               f'{BOARD_CENTRES_X_M} m ahead')
    # Cover what this camera sees at full width, up to MAX_REGION_X_M: the default region may
    # reach nearer than it sees (the calibrate CLI's message tells a user the same).
    probe = calibrate_birdseye([image], placement, image_names=['fake robot camera'],
                               require_in_view=False, camera=camera_info)
    region = visible_region(
        lambda r: dataclasses.replace(probe, region=r,
                                      homography=region_homography(probe, r)).birdseye_to_camera,
        probe.region, probe.image_size)
    if region is None:
        raise CalibrationError("the fake robot's camera sees none of the bird's-eye region")
    calibration = calibrate_birdseye([image], placement, region,
                                     image_names=['fake robot camera'], camera=camera_info)
    cache.mkdir(parents=True, exist_ok=True)
    calibration.save(target)
    dx, dy, dyaw = placement_error
    log(f'calibration: made {target} from a rendered chessboard on undistorted corners '
        f'(re-projection error {calibration.reprojection_rms_px:.3f} px RMS; the board lay '
        f'{dx * 1e3:+.1f} mm, {dy * 1e3:+.1f} mm off, turned {math.degrees(dyaw):+.2f} deg), '
        f'intrinsics {info_target}')
    return target


def _calibrate_intrinsics(fake_camera, log):
    """Step one: K and the lens from rendered views of a hand-held board (camera_info)."""
    from hexfft_perception import scenes
    from hexfft_perception.calibration import calibrate_intrinsics

    board = scenes.INTRINSICS_BOARD
    views = scenes.handheld_board_views(fake_camera.intrinsics, INTRINSIC_VIEWS, seed=0)
    fit = calibrate_intrinsics(views, board.cols, board.rows, board.square,
                               camera_name='fake_robot_camera')
    k, d = fit.camera_info.camera_matrix, fit.camera_info.distortion
    log(f'calibration: intrinsics from {len(fit.used)} hand-held views, fx {k[0, 0]:.1f} px, '
        f'k1 {d[0]:.3f}, {fit.rms_px:.3f} px RMS')
    return fit.camera_info


def visible_region(inverse_for, region, image_size):
    """The region the in-loop calibration uses: ``region`` with its forward range cut to what
    the camera sees at full width (whole centimetres), up to :data:`MAX_REGION_X_M`.

    Parameters
    ----------
    inverse_for : callable
        ``inverse_for(region)``: the map from that region's bird's-eye pixels to camera pixels,
        a homography (3, 3) or a function of (N, 2) points (through the lens).
    region : hexfft_perception.birdseye.BirdseyeRegion
        Lateral range and scale to keep.
    image_size : tuple of int
        Camera image ``(width, height)``.

    Returns
    -------
    hexfft_perception.birdseye.BirdseyeRegion or None
        None when no full-width row is in view.
    """
    from hexfft_perception.calibration import visible_x_range

    region = dataclasses.replace(region, x_max=MAX_REGION_X_M)
    seen = visible_x_range(inverse_for(region), region, image_size)
    if seen is None:
        return None
    return dataclasses.replace(region, x_min=math.ceil(seen[0] * 100) / 100,
                               x_max=math.floor(seen[1] * 100) / 100)


def pose_region(intrinsics, T_footprint_camera, region=None):
    """:func:`visible_region` of a camera at a known pose, without a chessboard (the planning
    loop's stand-in for perception reports the holes the calibrated camera would see).

    Parameters
    ----------
    intrinsics : hexfft_perception.camera.CameraIntrinsics
    T_footprint_camera : array_like, shape (4, 4)
        Camera pose in the footprint frame the region is measured in.
    region : hexfft_perception.birdseye.BirdseyeRegion, optional
        Lateral range and scale (default: perception's default region).

    Returns
    -------
    hexfft_perception.birdseye.BirdseyeRegion or None
    """
    from hexfft_perception.birdseye import BirdseyeRegion
    from hexfft_perception.camera import project_ground_points

    def to_camera(r):  # bird's-eye pixels -> camera pixels, through the lens
        return lambda uv: project_ground_points(intrinsics, T_footprint_camera,
                                                r.pixel_to_metric(uv))[0]

    return visible_region(to_camera, BirdseyeRegion() if region is None else region,
                          (intrinsics.width, intrinsics.height))


def _pixel_from_metric(region):
    """3x3 matrix: ground (x, y, 1) in metres -> bird's-eye pixel (u, v, 1) of ``region``
    (the same map as ``BirdseyeRegion.metric_to_pixel``)."""
    s = region.scale
    return np.array([[0.0, -s, region.y_max * s - 0.5], [-s, 0.0, region.x_max * s - 0.5],
                     [0.0, 0.0, 1.0]])


def region_homography(calibration, region):
    """The calibration's camera -> bird's-eye homography re-targeted to another region."""
    metric_from_old = np.linalg.inv(_pixel_from_metric(calibration.region))
    return _pixel_from_metric(region) @ metric_from_old @ calibration.homography
