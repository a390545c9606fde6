"""ament_python setup for hexfft_bringup (works with colcon and with pip install -e)."""

from setuptools import find_packages, setup

PACKAGE = 'hexfft_bringup'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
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
            'fake_hexa_peer = hexfft_bringup.hexa.fake_peer:main',
            'gait_manager_node = hexfft_bringup.gait.gait_manager_node:main',
        ],
    },
)
