"""The fake robot's hole world: rectangular holes in a flat ground plane (pure, no rclpy).

Frame ``world`` (docs/architecture.md): x along the walking direction, y left, z up, ground at
z = 0. Hole ``k`` is the rectangle ``|x - c_k| <= w_k / 2``, ``|y| <= lateral_extent / 2``, with
centres ``c_k`` that start at ``first_hole_centre_x_m`` and advance by the period of the segment
the hole belongs to. A second segment with another period models a sudden change of spacing:
the first hole of segment ``s`` lies one period of segment ``s`` after the last hole of segment
``s - 1``.

Footprint judging uses the signed distance ``d`` from the foot centre to the nearest hole edge
(negative inside a hole) and the foot radius ``r``:

- ``margin = d - r``: signed distance from the edge of the foot to the nearest hole edge,
  positive when the whole footprint is on solid ground.
- in a hole (:meth:`HoleWorld.is_in_hole`): ``margin < 0``, the footprint overlaps a hole.
- falls in (:meth:`HoleWorld.falls_in`): ``d < -r``, the footprint lies wholly inside a hole, so
  nothing holds the foot up at ground level.
"""

import dataclasses
import math

import numpy as np
import yaml

DEFAULT_HOLE_BGR = (20, 120, 245)
"""Hole colour (BGR): ``hexfft_perception.render.ORANGE_BGR``, the orange the perception's colour
mask looks for (a test keeps the two equal)."""
DEFAULT_GROUND_BGR = (150, 155, 160)
"""Ground colour (BGR), the renderer's grey concrete."""


@dataclasses.dataclass(frozen=True)
class HoleSegment:
    """A run of evenly spaced holes.

    Attributes
    ----------
    period_m : float
        Centre-to-centre distance of consecutive holes (m), > 0.
    count : int
        Number of holes in the segment, >= 0.
    width_m : float or None
        Hole width along x (m) for this segment; ``None`` takes the world's width.
    """

    period_m: float
    count: int
    width_m: float | None = None


def _positive(name, value):
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
    return value


def _finite(name, value):
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f'{name} must be a finite number, got {value!r}')
    return value


def _bgr(name, value):
    bgr = tuple(int(v) for v in value)
    if len(bgr) != 3 or any(v < 0 or v > 255 for v in bgr):
        raise ValueError(f'{name} must be three integers in 0..255 (blue, green, red), '
                         f'got {value!r}')
    return bgr


class HoleWorld:
    """A flat ground plane with segments of evenly spaced rectangular holes.

    Parameters
    ----------
    segments : sequence of HoleSegment
        At least one segment; the total number of holes must be >= 1.
    hole_width_m : float
        Default hole width along x (m); every width must be smaller than the periods on
        either side of the hole so holes never touch.
    lateral_extent_m : float
        Hole length along y (m); holes span ``|y| <= lateral_extent_m / 2``.
    first_hole_centre_x_m : float
        x of the first hole's centre (m).
    hole_depth_m : float
        Depth of the hole floor below the ground (m), > 0. A foot that falls into a hole
        finds support there.
    hole_bgr, ground_bgr : tuple of 3 int
        Colours for the renderer (blue, green, red; 0..255).

    Raises
    ------
    ValueError
        On non-positive sizes, an empty field or holes that would touch or overlap.
    """

    def __init__(self, segments, hole_width_m, lateral_extent_m, first_hole_centre_x_m,
                 hole_depth_m=0.03, hole_bgr=DEFAULT_HOLE_BGR, ground_bgr=DEFAULT_GROUND_BGR):
        self.hole_width_m = _positive('hole_width_m', hole_width_m)
        self.lateral_extent_m = _positive('lateral_extent_m', lateral_extent_m)
        self.first_hole_centre_x_m = _finite('first_hole_centre_x_m', first_hole_centre_x_m)
        self.hole_depth_m = _positive('hole_depth_m', hole_depth_m)
        self.hole_bgr = _bgr('hole_bgr', hole_bgr)
        self.ground_bgr = _bgr('ground_bgr', ground_bgr)
        segs = []
        for i, seg in enumerate(segments):
            if not isinstance(seg, HoleSegment):
                raise ValueError(f'segment {i} must be a HoleSegment, got {type(seg).__name__}')
            count = int(seg.count)
            if count < 0 or count != seg.count:
                raise ValueError(f'segment {i}: count must be an integer >= 0, got {seg.count!r}')
            width = None if seg.width_m is None else _positive(f'segment {i} width_m',
                                                               seg.width_m)
            segs.append(HoleSegment(_positive(f'segment {i} period_m', seg.period_m), count,
                                    width))
        if not segs or sum(s.count for s in segs) == 0:
            raise ValueError('the hole field needs at least one segment with at least one hole')
        self.segments = tuple(segs)

        centres, widths, periods = [], [], []
        x = self.first_hole_centre_x_m
        for seg in self.segments:
            for _ in range(seg.count):
                if centres:
                    x += seg.period_m
                centres.append(x)
                widths.append(self.hole_width_m if seg.width_m is None else seg.width_m)
                periods.append(seg.period_m)
        self.centres_x = np.asarray(centres)
        self.widths = np.asarray(widths)
        self.periods = np.asarray(periods)
        """Per hole: centre x (m), width (m) and the period of its segment (m)."""
        gaps = np.diff(self.centres_x) - 0.5 * (self.widths[1:] + self.widths[:-1])
        if gaps.size and np.min(gaps) <= 0:
            k = int(np.argmin(gaps))
            raise ValueError(f'holes {k} and {k + 1} touch or overlap: the hole width must be '
                             f'smaller than the period (gap {gaps[k]:.4f} m)')
        self._lo = self.centres_x - 0.5 * self.widths
        self._hi = self.centres_x + 0.5 * self.widths

    # ----------------------------------------------------------------- construction
    @classmethod
    def from_dict(cls, config):
        """Build from the ``world`` mapping of ``config/world.yaml``.

        Parameters
        ----------
        config : mapping
            Keys ``segments`` (list of ``{period_m, holes[, width_m]}``), ``hole_width_m``,
            ``lateral_extent_m``, ``first_hole_centre_x_m`` and optional ``hole_depth_m``,
            ``hole_bgr``, ``ground_bgr``.

        Raises
        ------
        ValueError
            On a missing or unknown key, or a bad value.
        """
        allowed = {'segments', 'hole_width_m', 'lateral_extent_m', 'first_hole_centre_x_m',
                   'hole_depth_m', 'hole_bgr', 'ground_bgr'}
        config = dict(config)
        unknown = sorted(set(config) - allowed)
        if unknown:
            raise ValueError(f'unknown world keys {unknown}; allowed: {sorted(allowed)}')
        missing = sorted({'segments', 'hole_width_m', 'lateral_extent_m',
                          'first_hole_centre_x_m'} - set(config))
        if missing:
            raise ValueError(f'world config lacks {missing}')
        segments = []
        for i, seg in enumerate(config['segments'] or []):
            seg = dict(seg)
            bad = sorted(set(seg) - {'period_m', 'holes', 'width_m'})
            if bad or 'period_m' not in seg or 'holes' not in seg:
                raise ValueError(f'world segment {i} needs keys period_m and holes '
                                 f'(optional width_m), got {sorted(seg)}')
            segments.append(HoleSegment(seg['period_m'], seg['holes'], seg.get('width_m')))
        return cls(segments, config['hole_width_m'], config['lateral_extent_m'],
                   config['first_hole_centre_x_m'], config.get('hole_depth_m', 0.03),
                   config.get('hole_bgr', DEFAULT_HOLE_BGR),
                   config.get('ground_bgr', DEFAULT_GROUND_BGR))

    def with_overrides(self, period_m=None, width_m=None, holes=None):
        """A copy with every segment's period and/or every hole's width replaced.

        Parameters
        ----------
        period_m : float, optional
            New period (m) for all segments: the field becomes uniform, same hole count.
        width_m : float, optional
            New width (m) for all holes (per-segment widths are dropped).
        holes : int, optional
            Number of holes: the field becomes one uniform segment of this many holes, at
            ``period_m`` or else the first segment's period (and its width unless ``width_m``
            is given). For walks longer than the world file's field.

        Raises
        ------
        ValueError
            If ``holes`` is not a positive integer.
        """
        segs = [HoleSegment(s.period_m if period_m is None else period_m, s.count,
                            None if width_m is not None else s.width_m)
                for s in self.segments]
        if holes is not None:
            if isinstance(holes, bool) or int(holes) != holes or holes < 1:
                raise ValueError(f'holes must be a positive integer, got {holes!r}')
            first = next(s for s in segs if s.count > 0)
            segs = [HoleSegment(first.period_m, int(holes), first.width_m)]
        return HoleWorld(segs, self.hole_width_m if width_m is None else width_m,
                         self.lateral_extent_m, self.first_hole_centre_x_m, self.hole_depth_m,
                         self.hole_bgr, self.ground_bgr)

    # ----------------------------------------------------------------- geometry
    @property
    def num_holes(self):
        """Total number of holes."""
        return int(self.centres_x.size)

    @property
    def first_gap_centre_x_m(self):
        """x (m) of the centre of the gap before the first hole.

        That gap has no hole behind it, so its centre is defined as if the first segment's
        pattern extended backwards: half a period before the first hole's centre.
        """
        return float(self.first_hole_centre_x_m - 0.5 * self.segments_with_holes[0].period_m)

    @property
    def segments_with_holes(self):
        """The segments that hold at least one hole, in order."""
        return tuple(s for s in self.segments if s.count > 0)

    def period_at(self, x):
        """Period (m) of the segment that governs position ``x`` (m).

        Before the first hole this is the first segment's period; between two holes of
        different segments it is the period of the segment ahead.
        """
        k = int(np.searchsorted(self.centres_x, float(x)))
        return float(self.periods[min(k, self.num_holes - 1)])

    def hole_rectangles(self):
        """Hole outlines in ``world``.

        Returns
        -------
        numpy.ndarray, shape (H, 4)
            ``(x_min, x_max, y_min, y_max)`` of each hole (m).
        """
        half = 0.5 * self.lateral_extent_m
        return np.column_stack([self._lo, self._hi, np.full(self.num_holes, -half),
                                np.full(self.num_holes, half)])

    def signed_distance(self, xy):
        """Signed distance (m) from points to the nearest hole edge, negative inside a hole.

        Parameters
        ----------
        xy : array_like, shape (N, 2) or (2,)
            Points in ``world`` (m); z, if given as a third column, is ignored.

        Returns
        -------
        numpy.ndarray, shape (N,) or ()
            Exact Euclidean signed distance to the union of the hole rectangles.
        """
        pts = np.asarray(xy, dtype=np.float64)
        single = pts.ndim == 1
        pts = np.atleast_2d(pts)
        if pts.shape[1] < 2:
            raise ValueError(f'xy must have shape (N, 2), got {np.shape(xy)}')
        if not np.all(np.isfinite(pts[:, :2])):
            raise ValueError('xy must be finite')
        x, y = pts[:, 0], pts[:, 1]
        # Holes are sorted and disjoint: the nearest is one of the two around x.
        k = np.searchsorted(self.centres_x, x)
        best = np.full(x.shape, np.inf)
        half_y = 0.5 * self.lateral_extent_m
        qy = np.abs(y) - half_y
        for idx in (np.clip(k - 1, 0, self.num_holes - 1), np.clip(k, 0, self.num_holes - 1)):
            qx = np.abs(x - self.centres_x[idx]) - 0.5 * self.widths[idx]
            outside = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))
            inside = np.minimum(np.maximum(qx, qy), 0.0)
            best = np.minimum(best, outside + inside)
        return best[0] if single else best

    def margin(self, xy, radius_m):
        """Signed distance (m) from a foot's edge to the nearest hole edge (+ on solid ground).

        Parameters
        ----------
        xy : array_like, shape (N, 2) or (2,)
            Foot centres in ``world`` (m).
        radius_m : float
            Foot radius (m), >= 0.
        """
        if not radius_m >= 0:
            raise ValueError(f'radius_m must be >= 0, got {radius_m!r}')
        return self.signed_distance(xy) - float(radius_m)

    def is_in_hole(self, xy, radius_m):
        """Whether a round footprint overlaps a hole (is not wholly on solid ground).

        Parameters
        ----------
        xy : array_like, shape (N, 2) or (2,)
            Foot centres in ``world`` (m).
        radius_m : float
            Foot radius (m), >= 0.

        Returns
        -------
        numpy.ndarray of bool, shape (N,) or ()
        """
        return self.margin(xy, radius_m) < 0.0

    def falls_in(self, xy, radius_m):
        """Whether a round footprint lies wholly inside a hole, so the ground cannot hold it.

        Parameters and returns as :meth:`is_in_hole`.
        """
        if not radius_m >= 0:
            raise ValueError(f'radius_m must be >= 0, got {radius_m!r}')
        return self.signed_distance(xy) < -float(radius_m)

    def support_height(self, xy, radius_m):
        """Height (m) at which the ground holds a foot: 0, or ``-hole_depth_m`` in a hole.

        Parameters and shapes as :meth:`is_in_hole`; returns float heights.
        """
        return np.where(self.falls_in(xy, radius_m), -self.hole_depth_m, 0.0)

    def to_dict(self):
        """The ``world`` mapping that :meth:`from_dict` reads back."""
        return {
            'segments': [{'period_m': s.period_m, 'holes': s.count,
                          **({} if s.width_m is None else {'width_m': s.width_m})}
                         for s in self.segments],
            'hole_width_m': self.hole_width_m,
            'lateral_extent_m': self.lateral_extent_m,
            'first_hole_centre_x_m': self.first_hole_centre_x_m,
            'hole_depth_m': self.hole_depth_m,
            'hole_bgr': list(self.hole_bgr),
            'ground_bgr': list(self.ground_bgr),
        }

    def __repr__(self):
        segs = ', '.join(f'{s.count} x {s.period_m:.4f} m' for s in self.segments)
        return (f'HoleWorld({segs}; width {self.hole_width_m:.4f} m, first centre '
                f'{self.first_hole_centre_x_m:.4f} m)')


@dataclasses.dataclass(frozen=True)
class StartPose:
    """Where the robot starts.

    The front feet's touchdown points (mean x of ``lf`` and ``rf`` in the standing posture)
    sit at the centre of the gap before the first hole plus ``gap_offset_m``; the body yaw is
    ``yaw_rad`` and the body centre's y is ``y_m``.
    """

    gap_offset_m: float = 0.0
    y_m: float = 0.0
    yaw_rad: float = 0.0

    @classmethod
    def from_dict(cls, config):
        """From the ``start`` mapping of ``config/world.yaml`` (all keys optional)."""
        config = dict(config or {})
        unknown = sorted(set(config) - {'gap_offset_m', 'y_m', 'yaw_rad'})
        if unknown:
            raise ValueError(f'unknown start keys {unknown}; allowed: gap_offset_m, y_m, '
                             'yaw_rad')
        return cls(*(_finite(k, config.get(k, 0.0)) for k in ('gap_offset_m', 'y_m', 'yaw_rad')))


@dataclasses.dataclass(frozen=True)
class NoiseConfig:
    """Noise and calibration error of the simulation (all default to none).

    Attributes
    ----------
    seed : int
        Seed of the simulation's random generator.
    foot_slip_sigma_m : float
        Standard deviation (m) of the random horizontal slide of a foot at each touchdown,
        per axis.
    foot_slip_bias_m : float
        Mean slide (m) of a foot at each touchdown, backwards along the body's x axis
        (a stance foot pushing the ground loses a little of the stride).
    servo_time_constant_spread : float
        Relative standard deviation of each servo's time constant around the nominal one
        (drawn once per joint, clipped at +-3 sigma).
    joint_measurement_sigma_rad : float
        Standard deviation (rad) of the noise on the measured joint angles.
    camera_noise_sigma : float
        Standard deviation of additive image noise (grey levels, 0..255).
    camera_blur_sigma_px : float
        Gaussian blur of the image (px), 0 for none.
    camera_jpeg_quality : int
        JPEG round-trip quality 1..100, 0 for none.
    camera_pitch_error_rad, camera_height_error_m : float
        Error of the true camera mount against the nominal calibration: the renderer uses
        the nominal mount pitched down by ``camera_pitch_error_rad`` and raised by
        ``camera_height_error_m``; the perception side only knows the nominal mount. The
        in-loop calibration sees this error (and so takes it out).
    camera_pitch_shift_rad, camera_height_shift_m : float
        How far the camera mount moved after the calibration (a knock, a loose screw): pitched
        further down by ``camera_pitch_shift_rad`` and raised by ``camera_height_shift_m`` on
        top of the errors above. The walk's camera has it; the in-loop calibration's does not
        (:meth:`at_calibration`).
    calibration_board_position_error_m, calibration_board_yaw_error_rad : float
        How far (m, >= 0) from where the user is told to put it the ground chessboard of the
        in-loop calibration lies, and how much it is turned (rad, >= 0); direction and sign
        come from ``seed`` (:func:`hexfft_bringup.sim.calibration_loop.board_placement_error`).
        The calibration assumes the board lies where it should.
    servo_deadband_rad, servo_backlash_rad : float
        Full widths (rad, >= 0) of the fake robot's servo deadband and gear play
        (:class:`hexfft_bringup.sim.servo.ServoBank`; the MuJoCo plant has its own servo
        parameters).
    joint_readback : bool
        True: the robot reports its measured joint angles. False: it echoes the commanded
        angles, as a HEXA skill must (the MIND SDK has no joint getter). True is the ideal.
    plant_coxa_length_error_m, plant_femur_length_error_m, plant_tibia_length_error_m : float
        How much longer (m) the simulated robot's links are than the HEXA model's.
    plant_hip_radius_error_m : float
        How much further out (m) the simulated robot's hips sit than the model's.
    plant_standing_height_error_m : float
        How much higher (m) the simulated body stands than the model says for the same joint
        angles (its hips sit that much lower in ``base_link``). The planner, the CPG and the
        camera calibration only know the model.
    """

    seed: int = 0
    foot_slip_sigma_m: float = 0.0
    foot_slip_bias_m: float = 0.0
    servo_time_constant_spread: float = 0.0
    joint_measurement_sigma_rad: float = 0.0
    camera_noise_sigma: float = 0.0
    camera_blur_sigma_px: float = 0.0
    camera_jpeg_quality: int = 0
    camera_pitch_error_rad: float = 0.0
    camera_height_error_m: float = 0.0
    camera_pitch_shift_rad: float = 0.0
    camera_height_shift_m: float = 0.0
    calibration_board_position_error_m: float = 0.0
    calibration_board_yaw_error_rad: float = 0.0
    servo_deadband_rad: float = 0.0
    servo_backlash_rad: float = 0.0
    joint_readback: bool = True
    plant_coxa_length_error_m: float = 0.0
    plant_femur_length_error_m: float = 0.0
    plant_tibia_length_error_m: float = 0.0
    plant_hip_radius_error_m: float = 0.0
    plant_standing_height_error_m: float = 0.0

    def __post_init__(self):
        for name in ('foot_slip_sigma_m', 'servo_time_constant_spread',
                     'joint_measurement_sigma_rad', 'camera_noise_sigma', 'camera_blur_sigma_px',
                     'servo_deadband_rad', 'servo_backlash_rad',
                     'calibration_board_position_error_m', 'calibration_board_yaw_error_rad'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f'noise {name} must be finite and >= 0, got {value!r}')
        for name in ('foot_slip_bias_m', 'camera_pitch_error_rad', 'camera_height_error_m',
                     'camera_pitch_shift_rad', 'camera_height_shift_m', *self.PLANT_ERRORS):
            _finite(f'noise {name}', getattr(self, name))
        if not isinstance(self.joint_readback, bool):
            raise ValueError(f'noise joint_readback must be true or false, got '
                             f'{self.joint_readback!r}')
        if self.servo_time_constant_spread >= 1.0 / 3.0:
            raise ValueError('noise servo_time_constant_spread must be < 1/3 so that every '
                             'time constant stays positive')
        if not (self.camera_jpeg_quality == 0 or 1 <= self.camera_jpeg_quality <= 100):
            raise ValueError(f'noise camera_jpeg_quality must be 0 (off) or 1..100, got '
                             f'{self.camera_jpeg_quality!r}')

    @classmethod
    def from_dict(cls, config):
        """From the ``noise`` mapping of ``config/world.yaml`` (all keys optional)."""
        config = dict(config or {})
        fields = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(config) - set(fields))
        if unknown:
            raise ValueError(f'unknown noise keys {unknown}; allowed: {sorted(fields)}')
        values = {}
        for name, value in config.items():
            kind = fields[name].type
            if kind in (bool, 'bool'):
                values[name] = value
            else:
                values[name] = int(value) if kind in (int, 'int') else float(value)
        return cls(**values)

    def at_calibration(self):
        """The configuration as it was when the camera was calibrated: the mount's later
        shift (``camera_*_shift_*``) not there yet."""
        return dataclasses.replace(self, camera_pitch_shift_rad=0.0, camera_height_shift_m=0.0)

    @property
    def camera_pitch_rad(self):
        """float: the camera's pitch off the nominal mount during the walk (rad, + down)."""
        return self.camera_pitch_error_rad + self.camera_pitch_shift_rad

    @property
    def camera_height_m(self):
        """float: the camera's height off the nominal mount during the walk (m, + up)."""
        return self.camera_height_error_m + self.camera_height_shift_m

    def without_noise(self):
        """The same configuration with every noise and error set to zero (seed kept)."""
        return NoiseConfig(seed=self.seed)

    PLANT_ERRORS = ('plant_coxa_length_error_m', 'plant_femur_length_error_m',
                    'plant_tibia_length_error_m', 'plant_hip_radius_error_m',
                    'plant_standing_height_error_m')
    """The fields that make the simulated robot's kinematics differ from the model's."""

    def plant_model(self, model):
        """The simulated robot's kinematics: ``model`` with this configuration's plant errors.

        Parameters
        ----------
        model : hexfft_cpg.kinematics.HexaModel
            What the planner knows.

        Returns
        -------
        hexfft_cpg.kinematics.HexaModel
            ``model`` itself when every plant error is zero.

        Raises
        ------
        ValueError
            If the errors leave no valid model (e.g. a link of length <= 0).
        """
        if not any(getattr(self, name) for name in self.PLANT_ERRORS):
            return model
        return dataclasses.replace(
            model, coxa_length=model.coxa_length + self.plant_coxa_length_error_m,
            femur_length=model.femur_length + self.plant_femur_length_error_m,
            tibia_length=model.tibia_length + self.plant_tibia_length_error_m,
            hip_radius=model.hip_radius + self.plant_hip_radius_error_m,
            hip_height=model.hip_height - self.plant_standing_height_error_m)


@dataclasses.dataclass(frozen=True)
class WorldConfig:
    """Everything in ``config/world.yaml``: the hole field, the start pose and the noise."""

    world: HoleWorld
    start: StartPose
    noise: NoiseConfig


def load_world_config(path):
    """Read ``config/world.yaml``.

    Parameters
    ----------
    path : str or os.PathLike
        YAML file with top-level keys ``world``, ``start`` (optional) and ``noise`` (optional).

    Returns
    -------
    WorldConfig

    Raises
    ------
    ValueError
        If the file is not a mapping, has unknown top-level keys or bad values.
    """
    with open(path, encoding='utf-8') as f:
        data = yaml.safe_load(f)
    if not isinstance(data, dict) or 'world' not in data:
        raise ValueError(f'{path}: expected a mapping with a "world" key')
    unknown = sorted(set(data) - {'world', 'start', 'noise'})
    if unknown:
        raise ValueError(f'{path}: unknown top-level keys {unknown}; allowed: world, start, '
                         'noise')
    try:
        return WorldConfig(HoleWorld.from_dict(data['world']),
                           StartPose.from_dict(data.get('start')),
                           NoiseConfig.from_dict(data.get('noise')))
    except (TypeError, ValueError) as exc:
        raise ValueError(f'{path}: {exc}') from exc
