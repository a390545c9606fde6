"""mujoco_robot node: HEXA simulated by MuJoCo on ROS topics (thin wrapper of the pure plant).

The same topics, time handling and camera as :mod:`hexfft_bringup.sim.fake_robot_node` (this
node is that node with another plant): subscribes ``joint_commands``; steps
:class:`hexfft_bringup.sim.mujoco_plant.MujocoPlant`; publishes ``joint_states`` (true angles,
or the echoed commands with ``joint_readback: false``), ``body_pose``, ``footfalls`` (from
MuJoCo's contacts), ``camera/image_raw`` + ``camera/camera_info`` (the project's renderer posed
from the MuJoCo body pose; MuJoCo's own renderer needs GL) and, with ``publish_clock``,
``/clock``.

Run: ``python -m hexfft_bringup.sim.mujoco_node --ros-args --params-file
config/mujoco_robot.yaml``, or ``python -m hexfft_bringup.run --robot mujoco``.
"""

import math
import sys

from rcl_interfaces.msg import ParameterDescriptor

from hexfft_bringup.sim.fake_robot_node import FakeRobotNode
from hexfft_interfaces.ros import run_node

_PARAMETERS = {
    'world_file': ('', "hole world YAML; '' = config/world.yaml"),
    'hexa_model_file': ('', "HEXA kinematic model YAML; '' = config/hexa.yaml"),
    'camera_file': ('', "camera intrinsics YAML; '' = config/camera.yaml"),
    'override_hole_period_m': (0.0, 'uniform hole period (m); 0 keeps the world file'),
    'override_hole_width_m': (0.0, 'hole width (m); 0 keeps the world file'),
    'override_hole_count': (0, '> 0: one uniform segment of this many holes'),
    'noise': (True, "false switches off the world file's noise and calibration errors"),
    'seed': (-1, "random seed; -1 takes the world file's"),
    'physics_dt_s': (0.002, 'MuJoCo time step (s)'),
    'update_period_s': (0.01, 'simulated time advanced per timer tick (s)'),
    'max_catch_up_s': (0.1, 'following the node clock, most time advanced per tick (s)'),
    'publish_clock': (False, 'own simulated time and publish /clock'),
    'real_time_factor': (1.0, 'simulated seconds per wall second (needs publish_clock)'),
    'path_log_period_s': (0.02, 'period of the body-path log (s)'),
    'camera_enabled': (True, 'render and publish camera images'),
    'camera_rate_hz': (15.0, 'camera frame rate in simulated time (Hz)'),
    'camera_always': (False, 'render even when nobody subscribes'),
    'camera_encoding': ('bgr8', "image encoding: 'bgr8' or 'rgb8'"),
    'warn_period_s': (2.0, 'seconds between repeated warnings of one kind'),
    'initial_joint_positions': ([0.0], 'start posture (18 rad, canonical order); [0.0] = '
                                       "the model's standing posture"),
    'joint_readback': (True, 'report true joint angles (true) or echo the commands (false, '
                             'as a HEXA skill without read-back)'),
    'settle_s': (0.5, 'time to come to rest on the ground before time 0 (s)'),
    'release_height_m': (0.003, 'rise above the last contact that arms the next touchdown (m)'),
    'servo_time_constant_s': (0.03, 'first-order lag of the servo motor side (s)'),
    'servo_slew_rate_rad_s': (6.0, 'largest servo speed (rad/s)'),
    'servo_deadband_rad': (math.radians(0.3), 'full width of the servo deadband (rad)'),
    'servo_backlash_rad': (math.radians(0.3), 'full width of the gear play (rad)'),
    'servo_stiffness_nm_rad': (40.0, 'stiffness holding the output to the motor (N m/rad)'),
    'servo_max_torque_nm': (2.0, 'servo stall torque (N m), an estimate'),
    'joint_damping_nm_s': (0.3, 'joint damping, the motor back-EMF (N m s/rad)'),
    'joint_armature_kg_m2': (1.0e-3, 'reflected rotor inertia per joint (kg m^2)'),
    'joint_friction_nm': (0.01, 'dry friction of each gear train (N m)'),
    'foot_radius_m': (0.01, 'foot sphere radius, also the footprint of footfall judging (m)'),
    'ground_friction': (0.8, 'foot-ground sliding friction coefficient'),
    'contact_time_constant_s': (0.005, 'MuJoCo contact solref time constant (s)'),
    'body_mass_kg': (0.90, 'body mass (kg), an estimate'),
    'coxa_mass_kg': (0.035, 'coxa link mass per leg (kg), an estimate'),
    'femur_mass_kg': (0.045, 'femur link mass per leg (kg), an estimate'),
    'tibia_mass_kg': (0.025, 'tibia link mass per leg (kg), an estimate'),
}


class MujocoRobotNode(FakeRobotNode):
    """The fake robot node's topics and time, with the MuJoCo plant.

    Parameters (``mujoco_robot: ros__parameters:``, see ``config/mujoco_robot.yaml``) are
    validated at start; a bad value raises ValueError naming it.
    """

    node_name = 'mujoco_robot'

    def _declare_parameters(self):
        for name, (default, text) in _PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text))
        return {name: self.get_parameter(name).value for name in _PARAMETERS}

    def _build_simulation(self, p, positive, files_and_world):
        from hexfft_bringup.sim.mjcf import MjcfConfig
        from hexfft_bringup.sim.mujoco_plant import MujocoPlantConfig, build_mujoco_simulation

        def non_negative(name):
            value = float(p[name])
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f'{name} must be a finite number >= 0, got {p[name]!r}')
            return value

        mjcf = MjcfConfig(
            foot_radius_m=positive('foot_radius_m'), body_mass_kg=positive('body_mass_kg'),
            coxa_mass_kg=positive('coxa_mass_kg'), femur_mass_kg=positive('femur_mass_kg'),
            tibia_mass_kg=positive('tibia_mass_kg'),
            armature_kg_m2=positive('joint_armature_kg_m2'),
            damping_nm_s=positive('joint_damping_nm_s'),
            friction_loss_nm=positive('joint_friction_nm'),
            max_torque_nm=positive('servo_max_torque_nm'),
            ground_friction=positive('ground_friction'),
            contact_time_constant_s=positive('contact_time_constant_s'))
        config = MujocoPlantConfig(
            physics_dt_s=positive('physics_dt_s'),
            servo_time_constant_s=positive('servo_time_constant_s'),
            servo_slew_rate_rad_s=positive('servo_slew_rate_rad_s'),
            servo_deadband_rad=non_negative('servo_deadband_rad'),
            servo_backlash_rad=non_negative('servo_backlash_rad'),
            servo_stiffness_nm_rad=positive('servo_stiffness_nm_rad'),
            joint_readback=bool(p['joint_readback']), settle_s=non_negative('settle_s'),
            release_height_m=positive('release_height_m'),
            path_log_period_s=positive('path_log_period_s'), mjcf=mjcf)
        return build_mujoco_simulation(plant_config=config, **files_and_world)


def main(args=None):
    return run_node(MujocoRobotNode, args, config_errors=(ValueError,), multithreaded=False)


if __name__ == '__main__':
    sys.exit(main())
