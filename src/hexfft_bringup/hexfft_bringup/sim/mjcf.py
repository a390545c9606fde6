"""MJCF of HEXA on a hole field, generated from the kinematic model (pure, no rclpy or MuJoCo).

The robot follows ``config/hexa.yaml`` (:class:`hexfft_cpg.kinematics.HexaModel`): a round body
with its ``base_link`` origin at the centre, six legs whose coxa (yaw) axes sit at
``hip_radius`` in the directions ``hip_yaw``, three hinges per leg with the model's sign
conventions (coxa about +z, femur about the leg's -y so + lifts the knee, tibia about +y so +
bends it down) and the model's joint limits. Each tibia ends in a sphere of the foot radius
whose far end along the tibia is the model's foot point, so forward kinematics of the model
and of this MJCF agree at the foot point (the contact point differs from it by
``r (1 - sin |tibia pitch|)``, 0.14 mm in the ready posture).

Masses are ESTIMATES (HEXA's are not published): body 0.90 kg (shell, battery, board, head and
camera), per leg coxa 0.035 kg, femur 0.045 kg and tibia 0.025 kg (the hip and knee servos
ride in the coxa and femur) and 1 g per foot: 1.536 kg in all. MuJoCo derives the inertias
from the geoms' shapes at those masses. Each hinge carries ``armature``, the gearbox-reflected
rotor inertia of a hobby servo (about 1e-3 kg m^2 for a 1:300 train), and ``damping``, the
motor's back-EMF (stall torque / no-load speed). The actuators are torque motors limited to
the servo's stall torque; the servo's position loop (reference lag, slew, deadband, backlash,
stiffness) runs in :class:`hexfft_bringup.sim.mujoco_plant.MujocoPlant`, which sets their
torque every step.

The ground is the hole world (:class:`hexfft_bringup.sim.world.HoleWorld`) built from boxes
whose tops are at z = 0: one box across the walkway between consecutive holes, one before
the first and one after the last hole, and two long boxes beside the holes (|y| beyond
``lateral_extent_m / 2``). The holes are the gaps between them, with the boxes' faces as
their walls and a floor plane ``hole_depth_m`` down, so a foot that lands on an edge slides
in and the body sags and tilts with it. Only the feet, the tibiae and the body touch the ground;
the legs do not collide with each other.
"""

import dataclasses
import math
import xml.etree.ElementTree as ET

import numpy as np

from hexfft_bringup.sim.world import HoleWorld
from hexfft_interfaces.joints import LEGS

BODY_NAME = 'base_link'
FOOT_SITE = '{leg}_foot'
"""Site at the model's foot point of each leg (``lf_foot`` ...)."""
FOOT_GEOM = '{leg}_foot_geom'
GROUND_MARGIN_M = 1.5
"""Ground beyond the holes: behind the start, after the last hole and to either side (m)."""
FOOT_MASS_KG = 0.001
"""Mass of each foot sphere (kg): the rubber tip."""
"""Ground beyond the holes: behind the start, after the last hole and to either side (m)."""


@dataclasses.dataclass(frozen=True)
class MjcfConfig:
    """Physical estimates of the MJCF (SI units).

    Attributes
    ----------
    foot_radius_m : float
        Radius of the foot spheres (m).
    body_radius_m, body_half_height_m : float
        Cylinder of the body shell (m); the radius defaults to the hip radius.
    body_mass_kg, coxa_mass_kg, femur_mass_kg, tibia_mass_kg : float
        ESTIMATED masses (kg).
    link_radius_m : float
        Radius of the leg links' capsules (m).
    armature_kg_m2 : float
        Reflected rotor inertia per joint (kg m^2).
    damping_nm_s : float
        Joint damping (N m s / rad): the motor's back-EMF.
    friction_loss_nm : float
        Dry friction of each joint's gear train (N m).
    max_torque_nm : float
        Stall torque of each servo (N m): the motors' force range.
    ground_friction : float
        Sliding friction coefficient of foot on ground (rubber on concrete).
    contact_time_constant_s : float
        MuJoCo ``solref`` time constant of the contacts (s): stiffness of the ground; at least
        twice the physics step.
    """

    foot_radius_m: float = 0.010
    body_radius_m: float | None = None
    body_half_height_m: float = 0.025
    body_mass_kg: float = 0.90
    coxa_mass_kg: float = 0.035
    femur_mass_kg: float = 0.045
    tibia_mass_kg: float = 0.025
    link_radius_m: float = 0.008
    armature_kg_m2: float = 1.0e-3
    damping_nm_s: float = 0.3
    friction_loss_nm: float = 0.01
    max_torque_nm: float = 2.0
    ground_friction: float = 0.8
    contact_time_constant_s: float = 0.005

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if value is None:
                continue
            value = float(value)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'mjcf {field.name} must be finite and > 0, got {value!r}')
            object.__setattr__(self, field.name, value)

    @property
    def total_mass_kg(self):
        """Mass of the whole robot (kg)."""
        return self.body_mass_kg + 6 * (self.coxa_mass_kg + self.femur_mass_kg
                                        + self.tibia_mass_kg + FOOT_MASS_KG)


def _fmt(values):
    return ' '.join(f'{float(v):.9g}' for v in np.atleast_1d(values))


def _sub(parent, tag, **attributes):
    return ET.SubElement(parent, tag, {k: str(v) for k, v in attributes.items()})


def ground_boxes(world, x_start_m):
    """The solid ground of a hole world as boxes with tops at z = 0.

    Parameters
    ----------
    world : HoleWorld
    x_start_m : float
        Smallest x (m) the ground must cover (behind the robot's start).

    Returns
    -------
    numpy.ndarray, shape (B, 6)
        ``(x_min, x_max, y_min, y_max, z_min, z_max)`` of each box (m); z spans the hole
        depth, so the boxes' faces are the hole walls.
    """
    if not isinstance(world, HoleWorld):
        raise ValueError(f'world must be a HoleWorld, got {type(world).__name__}')
    rects = world.hole_rectangles()
    x_lo = min(float(x_start_m), float(rects[0, 0])) - GROUND_MARGIN_M
    x_hi = float(rects[-1, 1]) + GROUND_MARGIN_M
    half = 0.5 * world.lateral_extent_m
    outer = half + GROUND_MARGIN_M
    depth = world.hole_depth_m
    edges = np.concatenate([[x_lo], rects[:, :2].ravel(), [x_hi]]).reshape(-1, 2)
    boxes = [(a, b, -half, half, -depth, 0.0) for a, b in edges]
    boxes += [(x_lo, x_hi, half, outer, -depth, 0.0), (x_lo, x_hi, -outer, -half, -depth, 0.0)]
    return np.asarray(boxes, dtype=np.float64)


def hexa_mjcf(model, world, config=None, physics_dt_s=0.002, x_start_m=0.0):
    """MJCF text of HEXA standing over a hole world.

    Parameters
    ----------
    model : hexfft_cpg.kinematics.HexaModel
        Kinematics and joint limits.
    world : HoleWorld
        Ground and holes.
    config : MjcfConfig, optional
        Physical estimates.
    physics_dt_s : float
        MuJoCo's time step (s).
    x_start_m : float
        Where the robot starts (m along x): the ground extends ``GROUND_MARGIN_M`` behind it.

    Returns
    -------
    str
        An MJCF document: joints named ``<leg>_<coxa|femur|tibia>`` (hexfft_interfaces.joints),
        one motor per joint in the same order, a free ``base_link`` body and a foot site per leg.
    """
    config = config or MjcfConfig()
    if not (math.isfinite(physics_dt_s) and physics_dt_s > 0):
        raise ValueError(f'physics_dt_s must be > 0, got {physics_dt_s!r}')
    if config.contact_time_constant_s < 2.0 * physics_dt_s:
        raise ValueError('contact_time_constant_s must be at least twice physics_dt_s '
                         '(MuJoCo cannot resolve stiffer contacts)')
    root = ET.Element('mujoco', model='hexa_hole_field')
    _sub(root, 'compiler', angle='radian', autolimits='true')
    _sub(root, 'option', timestep=f'{physics_dt_s:.9g}', integrator='implicitfast',
         cone='pyramidal')
    default = _sub(root, 'default')
    _sub(default, 'joint', armature=f'{config.armature_kg_m2:.9g}',
         damping=f'{config.damping_nm_s:.9g}', frictionloss=f'{config.friction_loss_nm:.9g}')
    # Collision classes: the ground (type 1) touches the robot's contact geoms (affinity 1);
    # leg links are contype 0 / conaffinity 0 and never collide.
    _sub(default, 'geom', contype='0', conaffinity='0', condim='3',
         friction=f'{config.ground_friction:.9g} 0.005 0.0001',
         solref=f'{config.contact_time_constant_s:.9g} 1')

    world_body = _sub(root, 'worldbody')
    _sub(world_body, 'geom', name='hole_floor', type='plane', size='0 0 1',
         pos=f'0 0 {-world.hole_depth_m:.9g}', contype='1', conaffinity='0')
    for i, (x0, x1, y0, y1, z0, z1) in enumerate(ground_boxes(world, x_start_m)):
        _sub(world_body, 'geom', name=f'ground_{i}', type='box', contype='1', conaffinity='0',
             pos=_fmt([(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2]),
             size=_fmt([(x1 - x0) / 2, (y1 - y0) / 2, (z1 - z0) / 2]))

    body = _sub(world_body, 'body', name=BODY_NAME, pos=f'0 0 {model.standing_height:.9g}')
    _sub(body, 'freejoint', name='base_free')
    body_radius = config.body_radius_m or model.hip_radius
    _sub(body, 'geom', name='body_shell', type='cylinder', contype='0', conaffinity='1',
         size=_fmt([body_radius, config.body_half_height_m]), mass=f'{config.body_mass_kg:.9g}')
    lower, upper = model.joint_lower, model.joint_upper
    r_link, r_foot = config.link_radius_m, config.foot_radius_m
    for leg, name in enumerate(LEGS):
        yaw = float(model.hip_yaw[leg])
        hip = model.hip_positions[leg]
        coxa = _sub(body, 'body', name=f'{name}_coxa_link', pos=_fmt(hip), euler=f'0 0 {yaw:.9g}')
        _sub(coxa, 'joint', name=f'{name}_coxa', axis='0 0 1',
             range=_fmt([lower[0], upper[0]]))
        _sub(coxa, 'geom', type='capsule', size=_fmt(r_link),
             fromto=_fmt([0, 0, 0, model.coxa_length, 0, 0]), mass=f'{config.coxa_mass_kg:.9g}')
        femur = _sub(coxa, 'body', name=f'{name}_femur_link', pos=_fmt([model.coxa_length, 0, 0]))
        _sub(femur, 'joint', name=f'{name}_femur', axis='0 -1 0',
             range=_fmt([lower[1], upper[1]]))
        _sub(femur, 'geom', type='capsule', size=_fmt(r_link),
             fromto=_fmt([0, 0, 0, model.femur_length, 0, 0]),
             mass=f'{config.femur_mass_kg:.9g}')
        tibia = _sub(femur, 'body', name=f'{name}_tibia_link',
                     pos=_fmt([model.femur_length, 0, 0]))
        _sub(tibia, 'joint', name=f'{name}_tibia', axis='0 1 0',
             range=_fmt([lower[2], upper[2]]))
        shank = model.tibia_length - r_foot
        _sub(tibia, 'geom', name=f'{name}_tibia_geom', type='capsule', conaffinity='1',
             size=_fmt(0.6 * r_link), fromto=_fmt([0, 0, 0, shank - r_foot, 0, 0]),
             mass=f'{config.tibia_mass_kg:.9g}')
        _sub(tibia, 'geom', name=FOOT_GEOM.format(leg=name), type='sphere', conaffinity='1',
             size=_fmt(r_foot), pos=_fmt([shank, 0, 0]), mass=f'{FOOT_MASS_KG:.9g}')
        _sub(tibia, 'site', name=FOOT_SITE.format(leg=name),
             pos=_fmt([model.tibia_length, 0, 0]), size='0.002')

    actuators = _sub(root, 'actuator')
    limit = config.max_torque_nm
    for name in LEGS:
        for joint in ('coxa', 'femur', 'tibia'):
            _sub(actuators, 'motor', name=f'{name}_{joint}_motor', joint=f'{name}_{joint}',
                 ctrlrange=_fmt([-limit, limit]))
    ET.indent(root)
    return ET.tostring(root, encoding='unicode')
