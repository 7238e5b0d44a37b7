"""Start slider_sim and waveform_generator with the paper's parameters (ROS 2 install).

    ros2 launch inertial_slider_ros slider.launch.py [params_file:=...]

Needs launch_ros, which a ROS 2 installation has (it is not among the PyPI wheels).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Both nodes, one params file for both."""
    share = get_package_share_directory("inertial_slider_ros")
    params = LaunchConfiguration("params_file")
    return LaunchDescription([
        DeclareLaunchArgument("params_file",
                              default_value=os.path.join(share, "config", "nodes.yaml"),
                              description="parameters of both nodes"),
        Node(package="inertial_slider_ros", executable="slider_sim", name="slider_sim",
             parameters=[params], output="screen"),
        Node(package="inertial_slider_ros", executable="waveform_generator",
             name="waveform_generator", parameters=[params], output="screen"),
    ])
