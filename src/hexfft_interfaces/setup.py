"""ament_python setup for hexfft_interfaces (works with colcon and with pip install -e)."""

from setuptools import find_packages, setup

PACKAGE = 'hexfft_interfaces'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['fastdds_profiles.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='hexfft developers',
    maintainer_email='hexfft@example.org',
    description=('The hexfft contract: topic names, message types, QoS, units, joint names '
                 'and message/numpy conversions.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
        ],
    },
)
