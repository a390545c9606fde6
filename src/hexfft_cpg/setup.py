"""ament_python setup for hexfft_cpg (works with colcon and with pip install -e)."""

import glob
import os

from setuptools import find_packages, setup

PACKAGE = 'hexfft_cpg'
HERE = os.path.dirname(os.path.abspath(__file__))
# The repository's config/ (two levels up), installed to share/hexfft_cpg/config: there
# hexfft_cpg.config.config_path finds it in a workspace built without --symlink-install.
# Relative to the working directory, as setuptools wants data_files sources.
CONFIG_FILES = sorted(os.path.relpath(path) for path in
                      glob.glob(os.path.join(HERE, '..', '..', 'config', '*.yaml')))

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
    description=('Coupled modified Hopf oscillators and HEXA kinematics: '
                 '18 joint commands at 100 Hz.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'cpg_node = hexfft_cpg.cpg_node:main',
        ],
    },
)
