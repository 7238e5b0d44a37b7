"""Bring up one simulated positioner: slider_sim, a driver, robot_state_publisher, a recorder.

    ros2 launch inertial_slider_ros bringup.launch.py
    ros2 launch inertial_slider_ros bringup.launch.py driver:=position_controller \\
        namespace:=/x config_file:=/path/to/device.yaml use_sim_time:=false record:=run.mcap

Arguments: ``config_file`` (device file; default the installed config/paper_fem.yaml),
``params_file`` (node parameters; default the installed config/nodes.yaml), ``namespace``
(topics and services move under it), ``use_sim_time`` (slider_sim then publishes /clock
and the others follow it: lock step), ``driver`` (waveform_generator | position_controller
| none) and ``record`` (a .mcap, .csv or .npz file to record to; empty: no recording).
Needs launch_ros and robot_state_publisher, which a ROS 2 installation has.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.conditions import IfCondition, LaunchConfigurationNotEquals
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node


def generate_launch_description():
    """slider_sim, the chosen driver, the robot description and an optional recorder."""
    share = get_package_share_directory("inertial_slider_ros")
    with open(os.path.join(share, "urdf", "inertial_slider.urdf"), encoding="utf-8") as f:
        description = f.read()
    config = LaunchConfiguration("config_file")
    params = LaunchConfiguration("params_file")
    namespace = LaunchConfiguration("namespace")
    sim_time = LaunchConfiguration("use_sim_time")
    driver = LaunchConfiguration("driver")
    record = LaunchConfiguration("record")
    lockstep = PythonExpression(["'", sim_time, "' == 'true'"])
    common = [params, {"config_file": config, "use_sim_time": sim_time}]
    return LaunchDescription([
        DeclareLaunchArgument("config_file",
                              default_value=os.path.join(share, "config", "paper_fem.yaml"),
                              description="device file (docs/interfaces.md section 2)"),
        DeclareLaunchArgument("params_file",
                              default_value=os.path.join(share, "config", "nodes.yaml"),
                              description="parameters of the nodes"),
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of the axis's topics and services"),
        DeclareLaunchArgument("use_sim_time", default_value="false",
                              choices=["true", "false"],
                              description="slider_sim publishes /clock, the others follow"),
        DeclareLaunchArgument("driver", default_value="waveform_generator",
                              choices=["waveform_generator", "position_controller", "none"],
                              description="open-loop stream, closed-loop controller, or none"),
        DeclareLaunchArgument("record", default_value="",
                              description="record to this .mcap/.csv/.npz file"),
        Node(package="inertial_slider_ros", executable="slider_sim", name="slider_sim",
             namespace=namespace, output="screen",
             parameters=[params, {"config_file": config, "publish_clock": lockstep,
                                  "underrun": PythonExpression(
                                      ["'wait' if ", lockstep, " else 'hold'"])}]),
        Node(package="inertial_slider_ros", executable=driver, name=driver,
             namespace=namespace, output="screen", parameters=common,
             condition=LaunchConfigurationNotEquals("driver", "none")),
        Node(package="robot_state_publisher", executable="robot_state_publisher",
             namespace=namespace, output="screen",
             parameters=[{"robot_description": description, "use_sim_time": sim_time}],
             remappings=[("joint_states", "slider/joint_states")]),
        ExecuteProcess(cmd=["inertial-slider", "record", record], output="screen",
                       condition=IfCondition(PythonExpression(["'", record, "' != ''"]))),
    ])
