"""Build script of the ament_python package tract_estimator."""

from __future__ import annotations

from glob import glob

from setuptools import find_packages, setup

PACKAGE_NAME = 'tract_estimator'

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(include=['tract_estimator', 'tract_estimator.*']),
    package_data={PACKAGE_NAME: ['py.typed']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE_NAME}']),
        (f'share/{PACKAGE_NAME}', ['package.xml']),
        (f'share/{PACKAGE_NAME}/config', sorted(glob('config/*.yaml'))),
        (f'share/{PACKAGE_NAME}/launch', sorted(glob('launch/*.launch.*'))),
    ],
    zip_safe=True,
    maintainer='tract_estimator maintainers',
    maintainer_email='maintainers@tract-estimator.dev',
    description=(
        'Traction-limit estimator for road vehicles: expected wheel loads, traction limit '
        'and engine torque cap.'
    ),
    license='Apache-2.0',
    python_requires='>=3.11',
    extras_require={'test': ['pytest', 'hypothesis']},
    entry_points={
        'console_scripts': [
            'tract = tract_estimator.cli.entry_points:tract',
            'tract_estimator_node = tract_estimator.cli.entry_points:tract_estimator_node',
            'tract_can_bridge = tract_estimator.cli.entry_points:tract_can_bridge',
        ],
    },
)
