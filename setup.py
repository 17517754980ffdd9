# Copyright 2026 ship_dmd_forecast contributors
# SPDX-License-Identifier: Apache-2.0
"""Build script of the ament_python package ship_dmd_forecast."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'ship_dmd_forecast'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={PACKAGE: ['simulation/data/*.json', 'display/assets/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools', 'numpy', 'scipy', 'mcap', 'mcap-ros2-support', 'rosbags',
                      'osqp', 'tqdm', 'PyYAML'],
    extras_require={
        'test': ['pytest', 'pydmd', 'shipmmg==0.0.11'],
        'report': ['matplotlib'],
        'hydro': ['capytaine==3.0.0'],
        'distributed': ['dask[distributed]'],
    },
    zip_safe=True,
    maintainer='ship_dmd_forecast maintainers',
    maintainer_email='maintainers@ship-dmd-forecast.org',
    description='ADMD forecasting of ships in waves for ROS 2 (see README.md).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'forecaster = ship_dmd_forecast.ros.forecaster_node:main',
            'replay = ship_dmd_forecast.ros.replay:main',
            'record = ship_dmd_forecast.ros.record:main',
            'roll_monitor = ship_dmd_forecast.ros.roll_monitor:main',
            'bridge_display = ship_dmd_forecast.ros.bridge_display:main',
            'heave_compensator = ship_dmd_forecast.ros.heave_compensator:main',
            'evaluate = ship_dmd_forecast.evaluation.cli:main',
            'make_bags = ship_dmd_forecast.bagio.make_bags:main',
            'reindex = ship_dmd_forecast.bagio.reindex:main',
            'convert = ship_dmd_forecast.bagio.convert:main',
        ],
    },
)
