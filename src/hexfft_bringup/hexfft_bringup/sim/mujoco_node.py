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

from hexfft_bringup.sim.fake_robot_node import FakeRobotNode
from hexfft_bringup.sim.mujoco_robot_parameters import SCHEMA
from hexfft_interfaces.ros import run_node


class MujocoRobotNode(FakeRobotNode):
    """The fake robot node's topics and time, with the MuJoCo plant.

    Parameters (``mujoco_robot: ros__parameters:``, see ``config/mujoco_robot.yaml``) are
    validated at start; a bad value raises ValueError naming it.
    """

    node_name = 'mujoco_robot'
    SCHEMA = SCHEMA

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
