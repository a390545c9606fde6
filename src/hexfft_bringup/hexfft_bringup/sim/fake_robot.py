"""The fake HEXA: servos, kinematics, ground contact, body motion and footfall judging (pure).

No rclpy here: :mod:`hexfft_bringup.sim.fake_robot_node` wraps this core. The simulation is
quasi-static and kinematic, stepped at a fixed physics step:

1. **Servos** (:class:`~hexfft_bringup.sim.servo.ServoBank`): each joint follows its command with a
   first-order lag and a slew-rate limit.
2. **Kinematics**: the real HEXA model's forward kinematics gives the feet in ``base_link``.
3. **Contact**: a foot that is not in contact touches down when it reaches the ground (z <= 0
   in ``world``, or the hole floor when its footprint lies wholly inside a hole). A stance foot
   is anchored at its touchdown point; it lifts off once the legs would pull it more than
   ``release_height_m`` above that anchor (hysteresis: it must rise that high before it may
   touch down again as a new footfall).
4. **Body**: the body pose is the least-squares rigid fit (Kabsch) of the stance feet's
   ``base_link`` positions onto their world anchors, so stance feet do not slide; body height,
   roll and pitch follow from the feet like x, y and yaw. With fewer than three (non-collinear)
   stance feet the body keeps its attitude, and drops straight down until enough feet carry it.
5. **Footfalls**: every touchdown is judged against the hole world with the foot's radius:
   position, ``in_hole`` (footprint overlaps a hole) and the margin to the nearest hole edge.
   Slip noise (random plus a backward bias) moves a foot at touchdown; the footfall is judged
   where the foot comes to rest.

The body's centre of mass is taken at the ``base_link`` origin. When it lies outside the
stance feet's support polygon the body tips over the polygon edge at once, onto the next foot
that meets the ground (quasi-static: no fall dynamics); the logged support margin reports how
close the walk came.
"""

import dataclasses
import math

import numpy as np

from hexfft_bringup.sim import rigid
from hexfft_bringup.sim.plant_records import PlantRecords
from hexfft_bringup.sim.servo import ServoBank
from hexfft_bringup.sim.world import NoiseConfig, StartPose
from hexfft_cpg.kinematics import standing_posture
from hexfft_interfaces import transforms
from hexfft_interfaces.footfalls import FOOTFALL_COLUMNS

NUM_LEGS = 6
FRONT_LEGS = (0, 1)
MAX_TIP_RAD = math.radians(30.0)
"""Farthest an unstable body tips over a support edge looking for a foot to fall onto."""



@dataclasses.dataclass(frozen=True)
class FakeRobotConfig:
    """Simulation parameters of :class:`FakeRobot` (robot side; the world has its own).

    Attributes
    ----------
    physics_dt_s : float
        Fixed physics step (s).
    foot_radius_m : float
        Radius of the round footprint used to judge footfalls (m).
    servo_time_constant_s : float
        Nominal first-order time constant of every servo (s).
    servo_slew_rate_rad_s : float
        Maximum joint speed (rad/s).
    touch_tolerance_m : float
        A foot within this height (m) of the ground, or below it, is on it (it absorbs the
        round-off of feet commanded exactly onto the ground).
    release_height_m : float
        How far above its anchor the legs must pull a stance foot before it lifts off (m);
        also the height a foot must rise to before its next touchdown counts as a footfall.
        Must exceed ``touch_tolerance_m`` (the hysteresis band).
    path_log_period_s : float
        Period of the body-path log (s).
    slide_threshold_m : float
        How far (m, horizontally) the legs may strain a stance foot away from its anchor
        before it slides: beyond it the anchor is dragged along so the strain stays at the
        threshold (a kinematic stand-in for friction). Rigid stance motion never slides.
    """

    physics_dt_s: float = 0.002
    foot_radius_m: float = 0.010
    servo_time_constant_s: float = 0.040
    servo_slew_rate_rad_s: float = 6.0
    touch_tolerance_m: float = 0.0001
    release_height_m: float = 0.0005
    path_log_period_s: float = 0.02
    slide_threshold_m: float = 0.001

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = float(getattr(self, field.name))
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'fake robot {field.name} must be finite and > 0, '
                                 f'got {value!r}')
            object.__setattr__(self, field.name, value)
        if self.path_log_period_s < self.physics_dt_s:
            raise ValueError('path_log_period_s must be >= physics_dt_s')
        if self.release_height_m <= self.touch_tolerance_m:
            raise ValueError('release_height_m must exceed touch_tolerance_m (hysteresis)')


class FakeRobot(PlantRecords):
    """Kinematic, quasi-static HEXA on a hole world.

    Parameters
    ----------
    forward_kinematics : callable
        ``forward_kinematics(q) -> feet``: joint angles (6, 3) rad -> foot contact points
        (6, 3) m in ``base_link`` (``hexfft_cpg.kinematics.HexaModel.forward_kinematics``).
    world : hexfft_bringup.sim.world.HoleWorld
        The ground.
    initial_q : array_like, shape (6, 3)
        Joint angles (rad) of the standing posture the robot starts in; also the first command.
    config : FakeRobotConfig, optional
    noise : hexfft_bringup.sim.world.NoiseConfig, optional
        Foot slip, servo spread and joint measurement noise are used here (camera noise is
        the camera's).
    start : hexfft_bringup.sim.world.StartPose, optional
        Where the robot starts: by default its front feet in the centre of the gap before the
        first hole.
    joint_lower_rad, joint_upper_rad : array_like, shape (6, 3), optional
        Joint limits (rad); commands are clipped to them.

    Raises
    ------
    ValueError
        For a bad initial posture or an FK that does not return (6, 3) finite feet.
    """

    def __init__(self, forward_kinematics, world, initial_q, config=None, noise=None,
                 start=None, joint_lower_rad=None, joint_upper_rad=None):
        self.config = config or FakeRobotConfig()
        self.noise = noise or NoiseConfig()
        self.start = start or StartPose()
        self.world = world
        self._fk = forward_kinematics
        seeds = np.random.SeedSequence(int(self.noise.seed)).spawn(3)
        self._slip_rng = np.random.default_rng(seeds[0])
        self._measure_rng = np.random.default_rng(seeds[1])
        servo_rng = np.random.default_rng(seeds[2])
        spread = self.noise.servo_time_constant_spread
        factors = 1.0 + spread * np.clip(servo_rng.standard_normal((NUM_LEGS, 3)), -3.0, 3.0)
        self.servos = ServoBank(self.config.servo_time_constant_s * factors,
                                self.config.servo_slew_rate_rad_s, initial_q,
                                joint_lower_rad, joint_upper_rad,
                                deadband_rad=self.noise.servo_deadband_rad,
                                backlash_rad=self.noise.servo_backlash_rad)
        self._steps = 0
        self._target_steps = 0.0
        feet_b = self._forward(self.servos.position_rad)
        self._place_at_start(feet_b)

        self._footfalls = []
        self._fell = []
        self._path = []
        self._next_log_step = 0
        self.max_stance_residual_m = 0.0
        """Largest distance (m) seen between a stance foot and its anchor after a fit: how far
        the commanded leg motion strained the stance before the feet slid (bounded by about
        ``slide_threshold_m`` horizontally; vertical strain does not slide)."""
        self.slide_distance_m = 0.0
        """Total distance (m) stance feet slid because the legs strained them beyond
        ``slide_threshold_m`` (non-rigid stance commands); slip noise is not included."""
        self.unsupported_time_s = 0.0
        """Time (s) with fewer than three stance feet, when the body had to drop."""
        self.unstable_time_s = 0.0
        """Logged time (s) with the body centre outside the support polygon."""
        self.tips = 0
        """How often the body tipped over a support edge onto another foot."""
        self._log_path()

    @classmethod
    def from_model(cls, model, world, initial_q=None, **kwargs):
        """A fake robot with the kinematics and joint limits of a HEXA model.

        Parameters
        ----------
        model : hexfft_cpg.kinematics.HexaModel
        world : hexfft_bringup.sim.world.HoleWorld
        initial_q : array_like, shape (6, 3), optional
            Starting posture (rad); :func:`standing_posture` of the model by default.
        **kwargs
            ``config``, ``noise`` and ``start`` as for :class:`FakeRobot`.
        """
        q0 = standing_posture(model) if initial_q is None else initial_q
        limits = model.limits
        return cls(model.forward_kinematics, world, q0, joint_lower_rad=limits[..., 0],
                   joint_upper_rad=limits[..., 1], **kwargs)

    # ----------------------------------------------------------------- set-up
    def _forward(self, q):
        feet = np.asarray(self._fk(q), dtype=np.float64)
        if feet.shape != (NUM_LEGS, 3) or not np.all(np.isfinite(feet)):
            raise ValueError(f'forward kinematics must return finite (6, 3) feet, got '
                             f'{feet.shape}')
        return feet

    def _place_at_start(self, feet_b):
        """Stand the robot on the ground with its front feet at the start position."""
        R = transforms.rotation_from_rpy(0.0, 0.0, self.start.yaw_rad)
        rotated = feet_b @ R.T
        front_x = self.world.first_gap_centre_x_m + self.start.gap_offset_m
        t = np.array([front_x - rotated[list(FRONT_LEGS), 0].mean(), self.start.y_m,
                      -rotated[:, 2].min()])
        self._R, self._t = R, t
        self._feet_body = feet_b
        world_feet = rotated + t
        self._feet_world = world_feet
        lowest = world_feet[:, 2] <= self.config.release_height_m
        self._contact = lowest.copy()
        self._armed = ~lowest
        self._anchor = world_feet.copy()
        self._anchor[:, 2] = self.world.support_height(world_feet[:, :2],
                                                       self.config.foot_radius_m)
        self._fit()

    # ----------------------------------------------------------------- commands and time
    def set_command(self, q_rad):
        """Command joint angles (6, 3) rad; held until the next command.

        Returns
        -------
        bool
            True if some joint was clipped to its limit.

        Raises
        ------
        ValueError
            For a wrong shape or non-finite values; the previous command stays in force.
        """
        return self.servos.set_command(q_rad)

    @property
    def time_s(self):
        """Simulated time (s) since the start."""
        return self._steps * self.config.physics_dt_s

    def advance(self, duration_s):
        """Simulate ``duration_s`` seconds (>= 0) in fixed physics steps.

        Durations that are not a multiple of the physics step are carried over, so many short
        calls add up to the same simulated time as one long one.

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
            self._substep()
        rows = self._footfalls[first:]
        return np.array(rows, dtype=np.float64).reshape(len(rows), len(FOOTFALL_COLUMNS))

    # ----------------------------------------------------------------- physics
    def _substep(self):
        dt = self.config.physics_dt_s
        q = self.servos.step(dt)
        self._steps += 1
        feet_b = self._forward(q)
        self._feet_body = feet_b
        self._fit()
        self._release()
        self._touch_down()
        if not self._supported():
            self.unsupported_time_s += dt
            self._drop()
        else:
            self._tip()
        self._feet_world = feet_b @ self._R.T + self._t
        self._track_residual()
        self._slide()
        if self._steps >= self._next_log_step:
            self._log_path()

    def _supported(self):
        """Whether the last fit had enough (non-collinear) stance feet to fix the pose."""
        return self._fully_fitted

    def _fit(self):
        """Body pose from the stance feet (least squares), or translation only with 1-2 feet."""
        idx = np.flatnonzero(self._contact)
        body = self._feet_body[idx]
        fit = rigid.try_fit_rigid(body, self._anchor[idx])
        self._fully_fitted = fit is not None
        if fit is not None:
            self._R, self._t = fit
        elif idx.size:
            self._t = (self._anchor[idx] - body @ self._R.T).mean(axis=0)

    def _world_feet(self):
        return self._feet_body @ self._R.T + self._t

    def _release(self):
        """Lift off stance feet that the legs pull above their anchors, highest first."""
        limit = self.config.release_height_m
        while True:
            idx = np.flatnonzero(self._contact)
            if not idx.size:
                return
            rise = self._world_feet()[idx, 2] - self._anchor[idx, 2]
            j = int(np.argmax(rise))
            if rise[j] <= limit:
                return
            self._contact[idx[j]] = False
            self._fit()

    def _touch_down(self):
        """Turn feet that reached the ground into stance feet; record new footfalls."""
        radius = self.config.foot_radius_m
        touch = self.config.touch_tolerance_m
        world_feet = self._world_feet()
        previous = self._feet_world
        changed = False
        for leg in np.flatnonzero(~self._contact):
            p = world_feet[leg]
            if self._armed[leg] and p[2] <= touch:
                # Where the foot reached the ground during this step.
                prev = previous[leg]
                s = 1.0 if prev[2] <= p[2] else float(
                    np.clip((prev[2] - touch) / (prev[2] - p[2]), 0.0, 1.0))
                rest = prev[:2] + s * (p[:2] - prev[:2])
                if not self.world.falls_in(rest, radius):
                    rest = rest + self._slip()
                fell = bool(self.world.falls_in(rest, radius))
                margin = float(self.world.margin(rest, radius))
                z = -self.world.hole_depth_m if fell else 0.0
                self._footfalls.append((self.time_s, float(leg), rest[0], rest[1], z,
                                        float(margin < 0.0), margin))
                self._fell.append(fell)
                self._armed[leg] = False
                if not fell:
                    self._anchor[leg] = (rest[0], rest[1], 0.0)
                    self._contact[leg] = True
                    changed = True
            elif not self._armed[leg]:
                # A foot hanging in a hole, or lifted less than the release height.
                support = float(self.world.support_height(p[:2], radius))
                if p[2] <= support + touch:
                    self._anchor[leg] = (p[0], p[1], support)
                    self._contact[leg] = True
                    changed = True
            if not self._contact[leg] and p[2] > self.config.release_height_m:
                self._armed[leg] = True
        if changed:
            self._fit()

    def _drop(self):
        """Lower the body (attitude kept) until at least three feet carry it."""
        radius = self.config.foot_radius_m
        for _ in range(4 * NUM_LEGS):
            if self._supported():
                return
            free = np.flatnonzero(~self._contact)
            if not free.size:
                return
            world_feet = self._world_feet()[free]
            support = np.where(self._armed[free], 0.0,
                               self.world.support_height(world_feet[:, :2], radius))
            gaps = world_feet[:, 2] - support - self.config.touch_tolerance_m
            self._t = self._t - np.array([0.0, 0.0, max(float(gaps.min()), 0.0)])
            self._touch_down()

    def _tip(self):
        """Tip a body whose centre lies outside its support polygon onto its next foot.

        Quasi-static, like the rest: a real robot on stance feet that do not surround its
        centre of mass falls over the polygon edge until another foot meets the ground. The
        body turns about that edge (through the two anchors) as far as the first free foot on
        the falling side needs to touch down, at most ``MAX_TIP_RAD``; stance feet the turn
        lifts off their anchors lift off. Without it, the least-squares fit would hold the
        body on such a tripod however the legs move, tilting it as they lift.
        """
        idx = np.flatnonzero(self._contact)
        free = np.flatnonzero(~self._contact)
        if idx.size < 3 or not free.size:
            return
        edge = rigid.tipping_edge(self._anchor[idx, :2], self._t[:2])
        if edge is None:
            return
        a, b = self._anchor[idx[edge[0]]], self._anchor[idx[edge[1]]]
        axis = (b - a) / np.linalg.norm(b - a)
        radius = self.config.foot_radius_m
        feet = self._world_feet()

        def rotation(angle):
            """Rotation (3, 3) by ``angle`` (rad) about the edge's direction."""
            return transforms.rotation_from_axis_angle(axis, angle)

        def turned(points, angle):
            """Points (..., 3) turned by ``angle`` about the edge."""
            return a + (points - a) @ rotation(angle).T

        # The sense that lowers the body centre is the falling one.
        sense = 1.0 if turned(self._t, 1e-3)[2] < self._t[2] else -1.0
        support = np.where(self._armed[free], 0.0,
                           self.world.support_height(feet[free, :2], radius))
        touch = self.config.touch_tolerance_m

        def lowest_gap(angle):
            return float(np.min(turned(feet[free], sense * angle)[:, 2] - support))

        if lowest_gap(MAX_TIP_RAD) > 0.5 * touch:
            return  # no foot to fall onto within reach: it stands as the fit says
        lo, hi = 0.0, MAX_TIP_RAD
        if lowest_gap(lo) > 0.5 * touch:
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if lowest_gap(mid) > 0.5 * touch else (lo, mid)
        turn = rotation(sense * hi)
        self._R = turn @ self._R
        self._t = a + turn @ (self._t - a)
        self.tips += 1
        lifted = self._world_feet()[idx, 2] - self._anchor[idx, 2] > self.config.release_height_m
        self._contact[idx[lifted]] = False
        self._touch_down()
        self._fit()

    def _slip(self):
        sigma, bias = self.noise.foot_slip_sigma_m, self.noise.foot_slip_bias_m
        if sigma == 0.0 and bias == 0.0:
            return np.zeros(2)
        forward = self._R[:2, 0]
        norm = math.hypot(forward[0], forward[1])
        forward = forward / norm if norm > 1e-9 else np.array([1.0, 0.0])
        return -bias * forward + sigma * self._slip_rng.standard_normal(2)

    def _track_residual(self):
        idx = np.flatnonzero(self._contact)
        if idx.size:
            residual = np.linalg.norm(self._feet_world[idx] - self._anchor[idx], axis=1).max()
            self.max_stance_residual_m = max(self.max_stance_residual_m, float(residual))

    def _slide(self):
        """Drag strained stance feet: their anchors follow beyond the slide threshold."""
        idx = np.flatnonzero(self._contact)
        if not idx.size:
            return
        strain = self._feet_world[idx, :2] - self._anchor[idx, :2]
        length = np.hypot(strain[:, 0], strain[:, 1])
        limit = self.config.slide_threshold_m
        over = length > limit
        if over.any():
            moved = strain[over] * (1.0 - limit / length[over])[:, None]
            self._anchor[idx[over], :2] += moved
            self.slide_distance_m += float(np.hypot(moved[:, 0], moved[:, 1]).sum())

    def _log_path(self):
        roll, pitch, yaw = transforms.rpy_from_rotation(self._R)
        idx = np.flatnonzero(self._contact)
        margin = rigid.support_margin(self._anchor[idx, :2], self._t[:2])
        period = self.config.path_log_period_s
        if margin < 0 and self._path:
            self.unstable_time_s += period
        self._path.append((self.time_s, *self._t, roll, pitch, yaw, float(idx.size), margin))
        self._next_log_step = self._steps + max(1, round(period / self.config.physics_dt_s))

    # ----------------------------------------------------------------- state
    @property
    def joint_positions(self):
        """True joint angles (6, 3) rad."""
        return self.servos.position_rad.copy()

    @property
    def joint_velocities(self):
        """Joint velocities (6, 3) rad/s over the last physics step; zero without read-back."""
        if not self.noise.joint_readback:
            return np.zeros_like(self.servos.velocity_rad_s)
        return self.servos.velocity_rad_s.copy()

    def measured_joint_positions(self):
        """Joint angles (6, 3) rad as the robot reports them: measured (with measurement
        noise), or the last command when the world has no joint read-back."""
        if not self.noise.joint_readback:
            return self.servos.command_rad.copy()
        sigma = self.noise.joint_measurement_sigma_rad
        q = self.servos.position_rad
        if sigma == 0.0:
            return q.copy()
        return q + sigma * self._measure_rng.standard_normal(q.shape)

    @property
    def body_rotation(self):
        """Rotation (3, 3) from ``base_link`` to ``world``."""
        return self._R.copy()

    @property
    def body_position(self):
        """Position (3,) m of the ``base_link`` origin in ``world``."""
        return self._t.copy()

    @property
    def body_transform(self):
        """``T_world_base_link``, shape (4, 4)."""
        return transforms.homogeneous(self._R, self._t)

    @property
    def body_rpy(self):
        """(roll, pitch, yaw) rad of ``base_link`` in ``world``."""
        return transforms.rpy_from_rotation(self._R)

    @property
    def body_quaternion(self):
        """Unit quaternion (x, y, z, w) of ``base_link`` in ``world``."""
        return transforms.quaternion_from_rotation(self._R)

    @property
    def feet_world(self):
        """Foot positions (6, 3) m in ``world``."""
        return self._feet_world.copy()

    @property
    def feet_body(self):
        """Foot positions (6, 3) m in ``base_link``."""
        return self._feet_body.copy()

    @property
    def contacts(self):
        """Which feet (6,) bool are in stance."""
        return self._contact.copy()

    def summary(self):
        """Counts and figures of the run so far (plain Python types, JSON-ready)."""
        return {
            **self.footfall_summary(),
            'body_x_m': float(self._t[0]),
            'max_stance_residual_m': self.max_stance_residual_m,
            'slide_distance_m': self.slide_distance_m,
            'unsupported_time_s': self.unsupported_time_s,
            'unstable_time_s': self.unstable_time_s,
            'tips': self.tips,
            'clipped_commands': int(self.servos.clipped_commands),
        }

