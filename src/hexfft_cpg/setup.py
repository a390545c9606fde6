"""ament_python setup for hexfft_cpg (works with colcon and with pip install -e)."""

from setuptools import find_packages, setup

PACKAGE = 'hexfft_cpg'
# The files of the repository's config/ that this package owns (the table
# hexfft_interfaces.config.CONFIG_OWNERS), installed to share/hexfft_cpg/config,
# where config_path finds them in a workspace built without --symlink-install.
# Paths relative to this directory, where colcon and pip run setup.py.
CONFIG_FILES = [
    '../../config/cpg.yaml',
    '../../config/hexa.yaml',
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
    description=('Coupled modified Hopf oscillators and HEXA kinematics: '
                 '18 joint commands at 100 Hz.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'cpg_node = hexfft_cpg.cpg_node:main',
        ],
    },
)
