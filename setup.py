"""ament_python package amb_ros (colcon build, or pip install via ./amb)."""
import os
import sys
from glob import glob

from setuptools import find_packages, setup

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from amb_ros.executables import CONSOLE_SCRIPTS, ROS_EXECUTABLES  # noqa: E402 (stdlib only)
sys.path.pop(0)

PACKAGE = 'amb_ros'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'bench']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', sorted(glob('config/*.yaml') + glob('config/*.xml'))),
        ('share/' + PACKAGE + '/config/faults', sorted(glob('config/faults/*.yaml'))),
        ('share/' + PACKAGE + '/config/sweeps', sorted(glob('config/sweeps/*.yaml'))),
        ('share/' + PACKAGE + '/layouts', sorted(glob('layouts/*.json') + glob('layouts/*.xml'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='amb_ros developers',
    maintainer_email='amb-ros@example.invalid',
    description='Simulation and control of a rotor in active magnetic bearings on ROS 2 Jazzy',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': ['%s = %s' % kv for kv in sorted(
            {**ROS_EXECUTABLES, **CONSOLE_SCRIPTS}.items())],
    },
)
