"""Assemble the fake robot's simulation from the configuration files (pure, no rclpy).

One call builds what the fake robot node runs, and what a script or test can step by itself:
the hole world and noise from ``config/world.yaml``, the kinematics from ``config/hexa.yaml``
(``hexfft_cpg.kinematics``), and the camera intrinsics from ``config/camera.yaml``
(``hexfft_perception.camera``). The camera sits where the HEXA model says it is mounted on the
body (``camera_mount_xyz``, ``camera_mount_pitch_deg`` of ``config/hexa.yaml``), so the
photograph posture's body pitch tilts it.
"""

import dataclasses

from hexfft_bringup.sim.fake_camera import FakeCamera, mount_from_body
from hexfft_bringup.sim.fake_robot import FakeRobot, FakeRobotConfig
from hexfft_bringup.sim.world import load_world_config
from hexfft_cpg.kinematics import load_hexa_model, standing_posture
from hexfft_interfaces.config import config_path
from hexfft_perception.camera import load_camera_config
from hexfft_perception.render import Effects


@dataclasses.dataclass
class Simulation:
    """A fake robot and its camera on one hole world.

    Attributes
    ----------
    robot : FakeRobot
    camera : FakeCamera
    model : hexfft_cpg.kinematics.HexaModel
    world_file : pathlib.Path or str
        Where the world came from.
    """

    robot: FakeRobot
    camera: FakeCamera
    model: object
    world_file: object

    @property
    def world(self):
        """The hole world (:class:`~hexfft_bringup.sim.world.HoleWorld`)."""
        return self.robot.world

    def image(self):
        """Camera image (H, W, 3) uint8 BGR at the robot's current pose."""
        return self.camera.render(self.robot.body_transform)


def camera_effects(noise):
    """The renderer's image degradations for a :class:`~hexfft_bringup.sim.world.NoiseConfig`."""
    return Effects(blur_sigma=noise.camera_blur_sigma_px, noise_sigma=noise.camera_noise_sigma,
                   jpeg_quality=noise.camera_jpeg_quality or None)


def build_simulation(world_file=None, hexa_file=None, camera_file=None, robot_config=None,
                     period_override_m=None, width_override_m=None, noise=True, seed=None,
                     initial_q=None, start=None, holes_override=None, at_calibration=False):
    """Build the fake robot's simulation from configuration files.

    Parameters
    ----------
    world_file, hexa_file, camera_file : str or os.PathLike, optional
        ``config/world.yaml``, ``config/hexa.yaml`` and ``config/camera.yaml`` by default
        (found by :func:`hexfft_interfaces.config.config_path`; camera defaults are built in).
    robot_config : FakeRobotConfig, optional
    period_override_m, width_override_m : float, optional
        Replace every segment's period (uniform field) and/or every hole's width (m).
    holes_override : int, optional
        Make the field one uniform segment of this many holes (see
        :meth:`hexfft_bringup.sim.world.HoleWorld.with_overrides`).
    noise : bool
        False turns off every noise and calibration error of the world file.
    seed : int, optional
        Replaces the world file's seed.
    initial_q : array_like, shape (6, 3), optional
        Starting posture (rad); the model's standing posture by default.
    start : hexfft_bringup.sim.world.StartPose, optional
        Replaces the world file's start pose.
    at_calibration : bool
        The camera as it was calibrated: without the mount's later shift
        (:meth:`~hexfft_bringup.sim.world.NoiseConfig.at_calibration`).

    The robot's kinematics are the model's with the world's plant errors
    (:meth:`~hexfft_bringup.sim.world.NoiseConfig.plant_model`); ``Simulation.model`` stays
    the model the planner knows.

    Returns
    -------
    Simulation

    Raises
    ------
    ValueError
        On a bad configuration (the message names the file and key).
    """
    world_file, config, world, noise_config = load_world(
        world_file, period_override_m, width_override_m, holes_override, noise, seed,
        at_calibration)
    model = load_hexa_model(hexa_file)
    q0 = standing_posture(model) if initial_q is None else initial_q
    robot = FakeRobot.from_model(noise_config.plant_model(model), world, q0,
                                 config=robot_config or FakeRobotConfig(),
                                 noise=noise_config,
                                 start=config.start if start is None else start)
    camera = build_camera(model, world, noise_config, camera_file)
    return Simulation(robot, camera, model, world_file)


def load_world(world_file=None, period_override_m=None, width_override_m=None,
               holes_override=None, noise=True, seed=None, at_calibration=False):
    """The world file with the overrides of :func:`build_simulation` applied.

    Returns
    -------
    world_file : pathlib.Path or str
        The file read.
    config : hexfft_bringup.sim.world.WorldConfig
        As read (start pose and noise of the file).
    world : hexfft_bringup.sim.world.HoleWorld
        With the overrides.
    noise_config : hexfft_bringup.sim.world.NoiseConfig
        Without noise when ``noise`` is false, with ``seed`` when given, without the camera
        mount's later shift when ``at_calibration``.
    """
    world_file = config_path('world.yaml') if world_file is None else world_file
    config = load_world_config(world_file)
    world = config.world.with_overrides(period_m=period_override_m, width_m=width_override_m,
                                        holes=holes_override)
    noise_config = config.noise if noise else config.noise.without_noise()
    if seed is not None:
        noise_config = dataclasses.replace(noise_config, seed=int(seed))
    if at_calibration:
        noise_config = noise_config.at_calibration()
    return world_file, config, world, noise_config


def build_camera(model, world, noise_config, camera_file=None):
    """The simulated camera on the HEXA model's mount, with the world's camera errors.

    Parameters
    ----------
    model : hexfft_cpg.kinematics.HexaModel
    world : hexfft_bringup.sim.world.HoleWorld
    noise_config : hexfft_bringup.sim.world.NoiseConfig
    camera_file : str or os.PathLike, optional
        ``config/camera.yaml`` by default.

    Returns
    -------
    FakeCamera
    """
    intrinsics, _ = load_camera_config(camera_file)
    mount = mount_from_body(model.camera_mount_xyz, model.camera_mount_pitch)
    return FakeCamera(intrinsics, mount, world, camera_effects(noise_config),
                      pitch_error_rad=noise_config.camera_pitch_rad,
                      height_error_m=noise_config.camera_height_m,
                      seed=noise_config.seed + 1)
