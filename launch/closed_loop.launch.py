"""Start slider_sim and position_controller: closed-loop moves on slider/target.

    ros2 launch inertial_slider_ros closed_loop.launch.py [params_file:=...]
    ros2 topic pub --once /slider/target std_msgs/msg/Float64 "{data: 10.0e-6}"

Needs launch_ros, which a ROS 2 installation has (it is not among the PyPI wheels).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """The simulator and the closed-loop controller, one params file for both."""
    share = get_package_share_directory("inertial_slider_ros")
    params = LaunchConfiguration("params_file")
    return LaunchDescription([
        DeclareLaunchArgument("params_file",
                              default_value=os.path.join(share, "config", "nodes.yaml"),
                              description="parameters of the nodes"),
        Node(package="inertial_slider_ros", executable="slider_sim", name="slider_sim",
             parameters=[params], output="screen"),
        Node(package="inertial_slider_ros", executable="position_controller",
             name="position_controller", parameters=[params], output="screen"),
    ])
