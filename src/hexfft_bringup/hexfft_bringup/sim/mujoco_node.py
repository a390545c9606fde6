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
        from hexfft_bringup.sim.mujoco_plant import build_mujoco_simulation
        from hexfft_bringup.sim.mujoco_robot_parameters import plant_config

        return build_mujoco_simulation(plant_config=plant_config(p), **files_and_world)


def main(args=None):
    return run_node(MujocoRobotNode, args, config_errors=(ValueError,), multithreaded=False)


if __name__ == '__main__':
    sys.exit(main())
