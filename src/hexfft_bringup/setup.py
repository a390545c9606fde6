"""ament_python setup for hexfft_bringup (works with colcon and with pip install -e)."""

from setuptools import find_packages, setup

PACKAGE = 'hexfft_bringup'
# The files of the repository's config/ that this package owns (the table
# hexfft_interfaces.config.CONFIG_OWNERS), installed to share/hexfft_bringup/config,
# where config_path finds them in a workspace built without --symlink-install.
# Paths relative to this directory, where colcon and pip run setup.py.
CONFIG_FILES = [
    '../../config/fake_robot.yaml',
    '../../config/gait_manager.yaml',
    '../../config/hexa_bridge.yaml',
    '../../config/joint_relay.yaml',
    '../../config/markers.yaml',
    '../../config/mujoco_robot.yaml',
    '../../config/offset_limits.yaml',
    '../../config/plant_ideal.yaml',
    '../../config/recorder.yaml',
    '../../config/robot_generic_hexapod.yaml',
    '../../config/world.yaml',
    '../../config/world_ideal.yaml',
]

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', CONFIG_FILES),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='hexfft developers',
    maintainer_email='hexfft@example.org',
    description=('Fake robot, gait manager, HEXA bridge and the plain-Python bringup '
                 'of the hexfft graph.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'fake_robot_node = hexfft_bringup.sim.fake_robot_node:main',
            'mujoco_robot_node = hexfft_bringup.sim.mujoco_node:main',
            'hexa_bridge_node = hexfft_bringup.hexa.bridge_node:main',
            'fake_hexa_peer = hexfft_bringup.tools.fake_hexa_peer:main',
            'gait_manager_node = hexfft_bringup.gait.gait_manager_node:main',
            'recorder_node = hexfft_bringup.recorder_node:main',
            'markers_node = hexfft_bringup.markers_node:main',
            'joint_relay_node = hexfft_bringup.joint_relay_node:main',
        ],
    },
)
