"""mujoco_robot's parameters (pure: no rclpy); shipped as ``config/mujoco_robot.yaml``.

The node is the fake robot node with the MuJoCo plant: the parameters it shares with
``fake_robot`` keep their meaning (:mod:`hexfft_bringup.sim.fake_robot_parameters`), the
others describe the plant. Masses, torques and the servo's stiffness are estimates (HEXA's are
not published; see :mod:`hexfft_bringup.sim.mjcf`). ``camera_enabled`` changes live.
"""

import dataclasses
import math

from hexfft_bringup.sim.fake_robot_parameters import SCHEMA as FAKE_ROBOT_SCHEMA
from hexfft_interfaces.parameters import NodeSchema, ParameterSpec

_POSITIVE = {'range': (0.0, None), 'min_exclusive': True}
_ZERO_OR_MORE = {'range': (0.0, None)}

_SHARED = ('world_file', 'hexa_model_file', 'camera_file', 'override_hole_period_m',
           'override_hole_width_m', 'override_hole_count', 'noise', 'seed', 'physics_dt_s',
           'update_period_s', 'max_catch_up_s', 'publish_clock', 'real_time_factor',
           'path_log_period_s', 'camera_enabled', 'camera_rate_hz', 'camera_always',
           'camera_encoding', 'warn_period_s', 'initial_joint_positions')
_DEFAULTS = {'physics_dt_s': 0.002}
"""Shared parameters whose default differs for the MuJoCo plant (s: MuJoCo's time step)."""

_shared = {spec.name: spec for spec in FAKE_ROBOT_SCHEMA.specs}

SCHEMA = NodeSchema(
    node='mujoco_robot',
    package='hexfft_bringup.sim.mujoco_node',
    yaml_file='mujoco_robot.yaml',
    summary='Run: python -m hexfft_bringup.sim.mujoco_node --ros-args --params-file '
            'config/mujoco_robot.yaml, or python -m hexfft_bringup.run --robot mujoco.\n'
            'The hole world (real gaps with walls and a floor), the start pose and the noise '
            'are in config/world.yaml; masses, torques and servo stiffness are estimates.',
    specs=tuple(dataclasses.replace(_shared[name], default=_DEFAULTS[name])
                if name in _DEFAULTS else _shared[name] for name in _SHARED) + (
        ParameterSpec('joint_readback', 'bool', False, 'report the true joint angles (true) or '
                      'echo the commands (false, as a HEXA skill without read-back)'),
        ParameterSpec('settle_s', 'float', 0.5, 'time to come to rest on the ground before '
                      'time 0', 's', **_ZERO_OR_MORE),
        ParameterSpec('release_height_m', 'float', 0.003, 'rise above the last contact that '
                      'arms the next touchdown', 'm', **_POSITIVE),
        ParameterSpec('servo_time_constant_s', 'float', 0.03, 'first-order lag of the servo '
                      "motor side", 's', **_POSITIVE),
        ParameterSpec('servo_slew_rate_rad_s', 'float', 6.0, 'largest servo speed', 'rad/s',
                      **_POSITIVE),
        ParameterSpec('servo_deadband_rad', 'float', math.radians(0.3), 'full width of the '
                      'servo deadband', 'rad', **_ZERO_OR_MORE),
        ParameterSpec('servo_backlash_rad', 'float', math.radians(0.3), 'full width of the '
                      'gear play', 'rad', **_ZERO_OR_MORE),
        ParameterSpec('servo_stiffness_nm_rad', 'float', 40.0, 'stiffness holding the output '
                      'to the motor (an estimate)', 'N m/rad', **_POSITIVE),
        ParameterSpec('servo_max_torque_nm', 'float', 2.0, 'servo stall torque (an estimate)',
                      'N m', **_POSITIVE),
        ParameterSpec('joint_damping_nm_s', 'float', 0.3, 'joint damping, the motor back-EMF',
                      'N m s/rad', **_ZERO_OR_MORE),
        ParameterSpec('joint_armature_kg_m2', 'float', 1.0e-3, 'reflected rotor inertia per '
                      'joint', 'kg m^2', **_ZERO_OR_MORE),
        ParameterSpec('joint_friction_nm', 'float', 0.01, 'dry friction of each gear train',
                      'N m', **_ZERO_OR_MORE),
        ParameterSpec('foot_radius_m', 'float', 0.01, 'foot sphere radius, also the footprint '
                      'of footfall judging', 'm', **_POSITIVE),
        ParameterSpec('ground_friction', 'float', 0.8, 'foot-ground sliding friction '
                      'coefficient', **_POSITIVE),
        ParameterSpec('contact_time_constant_s', 'float', 0.005, "MuJoCo contact solref time "
                      'constant', 's', **_POSITIVE),
        ParameterSpec('body_mass_kg', 'float', 0.90, 'body mass (an estimate)', 'kg',
                      **_POSITIVE),
        ParameterSpec('coxa_mass_kg', 'float', 0.035, 'coxa link mass per leg (an estimate)',
                      'kg', **_POSITIVE),
        ParameterSpec('femur_mass_kg', 'float', 0.045, 'femur link mass per leg (an estimate)',
                      'kg', **_POSITIVE),
        ParameterSpec('tibia_mass_kg', 'float', 0.025, 'tibia link mass per leg (an estimate)',
                      'kg', **_POSITIVE),
    ),
)


def plant_config(values):
    """The MuJoCo plant's settings from the node's parameters.

    Parameters
    ----------
    values : dict
        ``{name: value}`` of this schema (missing names take their defaults).

    Returns
    -------
    hexfft_bringup.sim.mujoco_plant.MujocoPlantConfig

    Raises
    ------
    ValueError
        For a value out of its range (the message names it).
    """
    from hexfft_bringup.sim.mjcf import MjcfConfig
    from hexfft_bringup.sim.mujoco_plant import MujocoPlantConfig

    p = {**SCHEMA.defaults(), **values}
    mjcf = MjcfConfig(
        foot_radius_m=p['foot_radius_m'], body_mass_kg=p['body_mass_kg'],
        coxa_mass_kg=p['coxa_mass_kg'], femur_mass_kg=p['femur_mass_kg'],
        tibia_mass_kg=p['tibia_mass_kg'], armature_kg_m2=p['joint_armature_kg_m2'],
        damping_nm_s=p['joint_damping_nm_s'], friction_loss_nm=p['joint_friction_nm'],
        max_torque_nm=p['servo_max_torque_nm'], ground_friction=p['ground_friction'],
        contact_time_constant_s=p['contact_time_constant_s'])
    return MujocoPlantConfig(
        physics_dt_s=p['physics_dt_s'], servo_time_constant_s=p['servo_time_constant_s'],
        servo_slew_rate_rad_s=p['servo_slew_rate_rad_s'],
        servo_deadband_rad=p['servo_deadband_rad'], servo_backlash_rad=p['servo_backlash_rad'],
        servo_stiffness_nm_rad=p['servo_stiffness_nm_rad'],
        joint_readback=bool(p['joint_readback']), settle_s=p['settle_s'],
        release_height_m=p['release_height_m'], path_log_period_s=p['path_log_period_s'],
        mjcf=mjcf)
