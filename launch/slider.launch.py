"""Start slider_sim and a driver: waveform_generator (open loop) or position_controller.

    ros2 launch inertial_slider_ros slider.launch.py [params_file:=...]
    ros2 launch inertial_slider_ros slider.launch.py driver:=position_controller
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
    """The simulator and one driver, one params file for both."""
    share = get_package_share_directory("inertial_slider_ros")
    params = LaunchConfiguration("params_file")
    driver = LaunchConfiguration("driver")
    return LaunchDescription([
        DeclareLaunchArgument("params_file",
                              default_value=os.path.join(share, "config", "nodes.yaml"),
                              description="parameters of the nodes"),
        DeclareLaunchArgument("driver", default_value="waveform_generator",
                              choices=["waveform_generator", "position_controller"],
                              description="open-loop stream or closed-loop controller"),
        Node(package="inertial_slider_ros", executable="slider_sim", name="slider_sim",
             parameters=[params], output="screen"),
        Node(package="inertial_slider_ros", executable=driver, name=driver,
             parameters=[params], output="screen"),
    ])
