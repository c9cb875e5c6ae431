"""ament_python package ul_inverse: inverse dynamics of underactuated systems in partly
specified motion (Blajer & Kolodziejczyk 2008), offline and as ROS 2 nodes."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'ul_inverse'
EXECUTABLES = ['ul-inverse', 'feedforward', 'plant', 'recorder', 'replay', 'goal']

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml') + glob('config/*.csv')),
        ('share/' + PACKAGE + '/config/models', glob('config/models/*.yaml')),
    ],
    package_data={PACKAGE: ['core/kernel_driver.c', 'data/*.csv', 'data/*.yaml']},
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='ul_inverse developers',
    maintainer_email='ul-inverse@example.invalid',
    description='Feedforward control of underactuated machines in partly specified motion '
                '(servo-constraints, index-3 DAE), offline and as ROS 2 nodes.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'ul-inverse = ul_inverse.cli:main',
            'feedforward = ul_inverse.cli:feedforward_main',
            'plant = ul_inverse.cli:plant_main',
            'recorder = ul_inverse.cli:recorder_main',
            'replay = ul_inverse.cli:replay_main',
            'goal = ul_inverse.cli:goal_main',
        ],
    },
)
