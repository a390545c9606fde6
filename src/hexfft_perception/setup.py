"""ament_python setup for hexfft_perception (works with colcon and with pip install -e)."""

from setuptools import find_packages, setup

PACKAGE = 'hexfft_perception'
# The files of the repository's config/ that this package owns (the table
# hexfft_interfaces.config.CONFIG_OWNERS), installed to share/hexfft_perception/config,
# where config_path finds them in a workspace built without --symlink-install.
# Paths relative to this directory, where colcon and pip run setup.py.
CONFIG_FILES = [
    '../../config/camera.yaml',
    '../../config/perception.yaml',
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
    package_data={PACKAGE: ['data/*.csv']},
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='hexfft developers',
    maintainer_email='hexfft@example.org',
    description="Camera image to hole period: bird's-eye homography, HSV mask, contours, FFT.",
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'perception_node = hexfft_perception.perception_node:main',
            'hexfft_calibrate = hexfft_perception.calibrate:main',
            'hexfft_estimate = hexfft_perception.estimate:main',
            'hexfft_replay = hexfft_perception.replay:main',
            'hexfft_perception_bench = hexfft_perception.bench:main',
        ],
    },
)
