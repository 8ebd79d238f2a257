r"""Launch the tract_estimator node on a stock ROS 2 install (``ros2 launch``).

Arguments: ``params_file`` (a ROS parameter file, default the package's config/default.yaml),
``namespace`` (default none) and ``use_sim_time`` (default false)::

    ros2 launch tract_estimator tract_estimator.launch.py \\
        params_file:=/path/to/car.yaml namespace:=car1 use_sim_time:=true
"""

from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def generate_launch_description() -> LaunchDescription:
    """The node with its parameter file, namespace and sim-time switch as launch arguments."""
    default_params = os.path.join(get_package_share_directory('tract_estimator'), 'config',
                                  'default.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS parameter file of the vehicle'),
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
