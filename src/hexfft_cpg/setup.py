"""ament_python setup for hexfft_cpg (works with colcon and with pip install -e)."""

from setuptools import find_packages, setup

PACKAGE = 'hexfft_cpg'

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
    description=('Coupled modified Hopf oscillators and HEXA kinematics: '
                 '18 joint commands at 100 Hz.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'cpg_node = hexfft_cpg.cpg_node:main',
        ],
    },
)
