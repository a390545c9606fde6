"""HEXA in MuJoCo on the hole field: servos, contacts, body pose, footfalls (pure, no rclpy).

The model is :func:`hexfft_bringup.sim.mjcf.hexa_mjcf` (real gaps with walls and a floor for the
holes). :class:`MujocoPlant` steps it at a fixed physics step and has the interface of
:class:`hexfft_bringup.sim.fake_robot.FakeRobot` that the robot node uses (``set_command``,
``advance``, joint read-back, body pose, footfalls, ``summary``).

Servos (per joint, every physics step):

1. The command, clipped to the joint limits, drives the motor side through
   :class:`hexfft_bringup.sim.servo.ServoBank`: first-order lag (``servo_time_constant_s``),
   slew limit and deadband.
2. The motor holds the output through the gear train with stiffness
   ``servo_stiffness_nm_rad`` and play ``servo_backlash_rad`` (no torque within half the play):
   ``torque = k * deadzone(motor - q, backlash / 2)``, clipped to the stall torque by the
   actuator's range; the joint's damping (back-EMF) and dry friction act in MuJoCo. Under load
   a stance leg therefore gives a little (about 0.5 N m / k) and the body stands slightly
   lower than the planner's model says.

Footfalls come from MuJoCo's contacts: a foot that has risen ``release_height_m`` above where it
last touched anything and then touches the ground (a box top, an edge, a wall or the hole
floor) is a touchdown. Its row (:data:`hexfft_interfaces.footfalls.FOOTFALL_COLUMNS`) holds the
foot sphere's centre x, y at that instant, the sphere's lowest z, and the judgement of
:class:`hexfft_bringup.sim.world.HoleWorld` (``in_hole``, ``margin``) for a round footprint of
the foot radius, as the fake robot reports it.

Joint read-back: with ``joint_readback`` the true angles (plus the world's measurement noise);
without it, the last command, as a HEXA skill that can only echo what it commanded reports.
"""

import dataclasses
import math

import mujoco
import numpy as np

from hexfft_bringup.sim import rigid
from hexfft_bringup.sim.fake_robot import FRONT_LEGS, NUM_LEGS
from hexfft_bringup.sim.mjcf import BODY_NAME, FOOT_GEOM, MjcfConfig, hexa_mjcf
from hexfft_bringup.sim.plant_records import PlantRecords
from hexfft_bringup.sim.servo import ServoBank
from hexfft_bringup.sim.simulation import Simulation, build_camera, load_world
from hexfft_bringup.sim.world import NoiseConfig, StartPose
from hexfft_cpg.kinematics import load_hexa_model, standing_posture
from hexfft_interfaces import transforms
from hexfft_interfaces.footfalls import FOOTFALL_COLUMNS
from hexfft_interfaces.joints import JOINT_NAMES, LEGS


@dataclasses.dataclass(frozen=True)
class MujocoPlantConfig:
    """Parameters of :class:`MujocoPlant` (SI units).

    Attributes
    ----------
    physics_dt_s : float
        MuJoCo time step (s).
    servo_time_constant_s : float
        First-order lag of the servo's motor side (s).
    servo_slew_rate_rad_s : float
        Largest motor speed (rad/s).
    servo_deadband_rad, servo_backlash_rad : float
        Full widths (rad, >= 0) of the deadband and the gear play.
    servo_stiffness_nm_rad : float
        Stiffness of the gear train and position loop holding the output (N m / rad).
    joint_readback : bool
        Report true joint angles (True) or echo the commands (False).
    settle_s : float
        Time the robot stands in its initial posture before time 0, to come to rest on the
        ground (s, not part of the run).
    release_height_m : float
        How far above its last contact a foot must rise before its next touchdown counts (m).
    path_log_period_s : float
        Period of the body-path log (s).
    mjcf : MjcfConfig
        Masses, joint physics, stall torque, foot radius and ground friction.
    """

    physics_dt_s: float = 0.002
    servo_time_constant_s: float = 0.03
    servo_slew_rate_rad_s: float = 6.0
    servo_deadband_rad: float = math.radians(0.3)
    servo_backlash_rad: float = math.radians(0.3)
    servo_stiffness_nm_rad: float = 40.0
    joint_readback: bool = True
    settle_s: float = 0.5
    release_height_m: float = 0.003
    path_log_period_s: float = 0.02
    mjcf: MjcfConfig = dataclasses.field(default_factory=MjcfConfig)

    def __post_init__(self):
        for name in ('physics_dt_s', 'servo_time_constant_s', 'servo_slew_rate_rad_s',
                     'servo_stiffness_nm_rad', 'release_height_m', 'path_log_period_s'):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'mujoco plant {name} must be finite and > 0, got {value!r}')
            object.__setattr__(self, name, value)
        for name in ('servo_deadband_rad', 'servo_backlash_rad', 'settle_s'):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f'mujoco plant {name} must be finite and >= 0, got {value!r}')
            object.__setattr__(self, name, value)
        if not isinstance(self.mjcf, MjcfConfig):
            raise ValueError('mujoco plant mjcf must be an MjcfConfig')
        if self.path_log_period_s < self.physics_dt_s:
            raise ValueError('path_log_period_s must be >= physics_dt_s')

    @property
    def foot_radius_m(self):
        """Foot sphere radius (m), also the footprint radius of footfall judging."""
        return self.mjcf.foot_radius_m


class MujocoPlant(PlantRecords):
    """HEXA simulated by MuJoCo on a hole world.

    Parameters
    ----------
    model : hexfft_cpg.kinematics.HexaModel
        Kinematics and joint limits the MJCF is built from.
    world : hexfft_bringup.sim.world.HoleWorld
    initial_q : array_like, shape (6, 3)
        Joint angles (rad) the robot stands in at the start; also the first command.
    config : MujocoPlantConfig, optional
    noise : hexfft_bringup.sim.world.NoiseConfig, optional
        Servo time-constant spread and joint measurement noise are used here (the contacts
        make their own slip; camera noise is the camera's).
    start : hexfft_bringup.sim.world.StartPose, optional
        Front feet over the centre of the gap before the first hole by default.
    """

    def __init__(self, model, world, initial_q, config=None, noise=None, start=None):
        self.config = config or MujocoPlantConfig()
        self.noise = noise or NoiseConfig()
        self.start = start or StartPose()
        self.world = world
        self.hexa_model = model
        cfg = self.config
        q0 = np.asarray(initial_q, dtype=np.float64)
        if q0.shape != (NUM_LEGS, 3) or not np.all(np.isfinite(q0)):
            raise ValueError(f'initial_q must be a finite (6, 3) array, got {q0.shape}')
        self.xml = hexa_mjcf(model, world, cfg.mjcf, cfg.physics_dt_s,
                             x_start_m=world.first_gap_centre_x_m + self.start.gap_offset_m)
        self.mj_model = mujoco.MjModel.from_xml_string(self.xml)
        self.mj_data = mujoco.MjData(self.mj_model)
        m = self.mj_model
        self._qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in JOINT_NAMES])
        self._qvel = np.array([m.jnt_dofadr[m.joint(n).id] for n in JOINT_NAMES])
        self._body = m.body(BODY_NAME).id
        self._feet = np.array([m.geom(FOOT_GEOM.format(leg=leg)).id for leg in LEGS])
        self._ground = np.zeros(m.ngeom, dtype=bool)
        self._ground[m.geom_contype == 1] = True
        # Leg of each geom (-1: not a foot): a contact's foot by one look-up per physics step.
        self._leg_of_geom = np.full(m.ngeom, -1, dtype=np.intp)
        self._leg_of_geom[self._feet] = np.arange(NUM_LEGS)

        seeds = np.random.SeedSequence(int(self.noise.seed)).spawn(3)
        self._measure_rng = np.random.default_rng(seeds[1])
        spread = self.noise.servo_time_constant_spread
        factors = 1.0 + spread * np.clip(
            np.random.default_rng(seeds[2]).standard_normal((NUM_LEGS, 3)), -3.0, 3.0)
        limits = model.limits
        self.servos = ServoBank(cfg.servo_time_constant_s * factors, cfg.servo_slew_rate_rad_s,
                                q0, limits[..., 0], limits[..., 1],
                                deadband_rad=cfg.servo_deadband_rad)
        self._half_play = 0.5 * cfg.servo_backlash_rad
        self._steps = 0
        self._target_steps = 0.0
        self._footfalls = []
        self._fell = []
        self._path = []
        self._next_log_step = 0
        self._place(self.servos.position_rad)
        self._settle()
        self._contact = self._feet_in_contact()
        self._armed = np.zeros(NUM_LEGS, dtype=bool)
        self._last_contact_z = self._foot_low_z()
        self.min_body_height_m = self.body_position[2]
        self.max_tilt_rad = 0.0
        self._log_path()

    # ----------------------------------------------------------------- set-up
    def _place(self, q):
        """Put the body over the start, feet just above the ground, joints at ``q``."""
        d, m = self.mj_data, self.mj_model
        d.qpos[self._qpos] = q.ravel()
        d.qpos[0:3] = 0.0
        yaw = self.start.yaw_rad
        d.qpos[3:7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        mujoco.mj_kinematics(m, d)
        centres = d.geom_xpos[self._feet]
        front_x = self.world.first_gap_centre_x_m + self.start.gap_offset_m
        feet_points = self.hexa_model.forward_kinematics(q) @ transforms.rotation_from_rpy(
            0.0, 0.0, yaw).T
        d.qpos[0] = front_x - feet_points[list(FRONT_LEGS), 0].mean()
        d.qpos[1] = self.start.y_m
        d.qpos[2] = self.config.foot_radius_m - centres[:, 2].min() + 1e-4
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)

    def _settle(self):
        for _ in range(round(self.config.settle_s / self.config.physics_dt_s)):
            self._physics_step()
        self.mj_data.time = 0.0

    # ----------------------------------------------------------------- commands and time
    def set_command(self, q_rad):
        """Command joint angles (6, 3) rad, held until the next command.

        Returns
        -------
        bool
            True if some joint was clipped to its limits.

        Raises
        ------
        ValueError
            For a wrong shape or non-finite values; the previous command stays in force.
        """
        return self.servos.set_command(q_rad)

    @property
    def time_s(self):
        """Simulated time (s) since the start (after settling)."""
        return self._steps * self.config.physics_dt_s

    def advance(self, duration_s):
        """Simulate ``duration_s`` seconds (>= 0) in fixed physics steps.

        Durations that are not a multiple of the physics step are carried over.

        Returns
        -------
        numpy.ndarray, shape (K, 7)
            The footfalls of this interval, columns ``FOOTFALL_COLUMNS``.
        """
        if not (math.isfinite(duration_s) and duration_s >= 0):
            raise ValueError(f'duration_s must be finite and >= 0, got {duration_s!r}')
        first = len(self._footfalls)
        self._target_steps += duration_s / self.config.physics_dt_s
        while self._steps < math.floor(self._target_steps + 1e-9):
            self._physics_step()
            self._steps += 1
            self._judge_contacts()
            if self._steps >= self._next_log_step:
                self._log_path()
        rows = self._footfalls[first:]
        return np.array(rows, dtype=np.float64).reshape(len(rows), len(FOOTFALL_COLUMNS))

    # ----------------------------------------------------------------- physics
    def _physics_step(self):
        d = self.mj_data
        motor = self.servos.step(self.config.physics_dt_s).ravel()
        error = motor - d.qpos[self._qpos]
        error = np.sign(error) * np.maximum(np.abs(error) - self._half_play, 0.0)
        d.ctrl[:] = self.config.servo_stiffness_nm_rad * error  # ctrlrange: the stall torque
        mujoco.mj_step(self.mj_model, d)

    def _feet_in_contact(self):
        d = self.mj_data
        n = d.ncon
        touching = np.zeros(NUM_LEGS, dtype=bool)
        if n == 0:
            return touching
        pairs = d.contact.geom[:n]
        ground_1 = self._ground[pairs[:, 0]]
        ground_2 = self._ground[pairs[:, 1]]
        legs = self._leg_of_geom[np.concatenate([pairs[ground_1, 1], pairs[ground_2, 0]])]
        touching[legs[legs >= 0]] = True
        return touching

    def _foot_low_z(self):
        return self.mj_data.geom_xpos[self._feet, 2] - self.config.foot_radius_m

    def _judge_contacts(self):
        contact = self._feet_in_contact()
        low = self._foot_low_z()
        self._armed |= ~contact & (low > self._last_contact_z + self.config.release_height_m)
        radius = self.config.foot_radius_m
        for leg in np.flatnonzero(contact & self._armed):
            x, y = self.mj_data.geom_xpos[self._feet[leg], :2]
            margin = float(self.world.margin((x, y), radius))
            self._footfalls.append((self.time_s, float(leg), float(x), float(y),
                                    float(low[leg]), float(margin < 0.0), margin))
            self._fell.append(bool(self.world.falls_in((x, y), radius)))
        self._armed &= ~contact
        self._last_contact_z = np.where(contact, low, self._last_contact_z)
        self._contact = contact
        z = self.mj_data.qpos[2]
        self.min_body_height_m = min(self.min_body_height_m, float(z))

    def _log_path(self):
        roll, pitch, yaw = self._logged_rpy()
        self.max_tilt_rad = max(self.max_tilt_rad, abs(roll), abs(pitch))
        stance = np.flatnonzero(self._contact)
        feet = self.mj_data.geom_xpos[self._feet[stance], :2]
        t = self.body_position
        margin = rigid.support_margin(feet, t[:2])
        self._path.append((self.time_s, *t, roll, pitch, yaw, float(stance.size), margin))
        self._next_log_step = self._steps + max(
            1, round(self.config.path_log_period_s / self.config.physics_dt_s))

    def _logged_rpy(self):
        """:attr:`body_rpy` in closed form (scipy's route costs 0.2 ms, at 50 Hz a tenth of the
        physics); the same angles to rounding, and scipy's own near gimbal lock."""
        R = self.mj_data.xmat[self._body]
        if abs(R[6]) > 1.0 - 1e-9:
            return self.body_rpy
        return math.atan2(R[7], R[8]), math.asin(-R[6]), math.atan2(R[3], R[0])

    # ----------------------------------------------------------------- state
    @property
    def joint_positions(self):
        """True joint angles (6, 3) rad."""
        return self.mj_data.qpos[self._qpos].reshape(NUM_LEGS, 3).copy()

    @property
    def joint_velocities(self):
        """Joint velocities (6, 3) rad/s as reported: true ones with read-back, else zero."""
        if not self.config.joint_readback:
            return np.zeros((NUM_LEGS, 3))
        return self.mj_data.qvel[self._qvel].reshape(NUM_LEGS, 3).copy()

    def measured_joint_positions(self):
        """Joint angles (6, 3) rad as reported: measured (with noise) or the echoed command."""
        if not self.config.joint_readback:
            return self.servos.command_rad.copy()
        q = self.joint_positions
        sigma = self.noise.joint_measurement_sigma_rad
        return q if sigma == 0.0 else q + sigma * self._measure_rng.standard_normal(q.shape)

    @property
    def body_position(self):
        """Position (3,) m of the ``base_link`` origin in ``world``."""
        return self.mj_data.xpos[self._body].copy()

    @property
    def body_rotation(self):
        """Rotation (3, 3) from ``base_link`` to ``world``."""
        return self.mj_data.xmat[self._body].reshape(3, 3).copy()

    @property
    def body_transform(self):
        """``T_world_base_link``, shape (4, 4)."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.body_rotation, self.body_position
        return T

    @property
    def body_rpy(self):
        """(roll, pitch, yaw) rad of ``base_link`` in ``world``."""
        return transforms.rpy_from_rotation(self.body_rotation)

    @property
    def body_quaternion(self):
        """Unit quaternion (x, y, z, w) of ``base_link`` in ``world``."""
        w, x, y, z = self.mj_data.xquat[self._body]
        q = np.array([x, y, z, w]) / math.sqrt(w * w + x * x + y * y + z * z)
        return q if q[3] >= 0 else -q

    @property
    def feet_world(self):
        """Foot points (6, 3) m in ``world`` (the model's foot point of each leg)."""
        body = self.body_transform
        feet = self.hexa_model.forward_kinematics(self.joint_positions)
        return feet @ body[:3, :3].T + body[:3, 3]

    @property
    def foot_centres(self):
        """Centres (6, 3) m of the foot spheres in ``world``."""
        return self.mj_data.geom_xpos[self._feet].copy()

    @property
    def contacts(self):
        """Which feet (6,) bool touch the ground."""
        return self._contact.copy()

    def summary(self):
        """Counts and figures of the run so far (plain Python types, JSON-ready)."""
        return {
            **self.footfall_summary(),
            'body_x_m': float(self.body_position[0]),
            'min_body_height_m': self.min_body_height_m,
            'max_tilt_rad': self.max_tilt_rad,
            'clipped_commands': int(self.servos.clipped_commands),
        }


def build_mujoco_simulation(world_file=None, hexa_file=None, camera_file=None,
                            plant_config=None, period_override_m=None, width_override_m=None,
                            noise=True, seed=None, initial_q=None, start=None,
                            holes_override=None, at_calibration=False):
    """The MuJoCo plant and its camera from the configuration files.

    Parameters are those of :func:`hexfft_bringup.sim.simulation.build_simulation`, with
    ``plant_config`` (:class:`MujocoPlantConfig`) in place of the fake robot's configuration.
    The MJCF is built from the model with the world's plant errors; the world's servo
    deadband, backlash and read-back are the fake robot's (this plant has its own).

    Returns
    -------
    hexfft_bringup.sim.simulation.Simulation
        Its ``robot`` is the :class:`MujocoPlant`.
    """
    world_file, config, world, noise_config = load_world(
        world_file, period_override_m, width_override_m, holes_override, noise, seed,
        at_calibration)
    model = load_hexa_model(hexa_file)
    q0 = standing_posture(model) if initial_q is None else initial_q
    plant = MujocoPlant(noise_config.plant_model(model), world, q0, config=plant_config,
                        noise=noise_config,
                        start=config.start if start is None else start)
    return Simulation(plant, build_camera(model, world, noise_config, camera_file), model,
                      world_file)
