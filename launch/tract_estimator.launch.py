r"""Launch the tract_estimator node on a stock ROS 2 install (``ros2 launch``).

Arguments: ``params_file`` (the vehicle's ROS parameter file: required, as the node has no
default vehicle; the package's ``config/`` holds examples), ``namespace`` (default none) and
``use_sim_time`` (default false)::

    ros2 launch tract_estimator tract_estimator.launch.py \\
        params_file:=/path/to/car.yaml namespace:=car1 use_sim_time:=true

This file needs the ``launch`` and ``launch_ros`` packages of a ROS installation; the PyPI
environment of this repository has neither (``docs/node.md`` gives the equivalent command).
"""

from __future__ import annotations

from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def generate_launch_description() -> LaunchDescription:
    """The node with its parameter file, namespace and sim-time switch as launch arguments."""
    return LaunchDescription([
        DeclareLaunchArgument('params_file',
                              description='ROS parameter file of the vehicle (required: the '
                                          'node runs no vehicle it is not given)'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='Namespace of the node and its topics'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='Follow /clock (bag replay with --clock)'),
        Node(
            package='tract_estimator',
            executable='tract_estimator_node',
            name='tract_estimator',
            namespace=LaunchConfiguration('namespace'),
            parameters=[LaunchConfiguration('params_file'),
                        {'use_sim_time': LaunchConfiguration('use_sim_time')}],
            output='screen',
        ),
    ])
