"""Start slider_sim and a driver: waveform_generator (open loop) or position_controller.

    ros2 launch inertial_slider_ros slider.launch.py [params_file:=...] [config_file:=...]
    ros2 launch inertial_slider_ros slider.launch.py driver:=position_controller
    ros2 topic pub --once /slider/target std_msgs/msg/Float64 "{data: 10.0e-6}"

With a stage file as ``config_file``, one driver per axis A in the namespace ``/A`` (with
the stage file and ``axis:=A``: the axis's device with the stage's overrides), e.g.
``ros2 topic pub --once /x/slider/target ...``.
Needs launch_ros, which a ROS 2 installation has (it is not among the PyPI wheels).
"""

import os

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context):
    """The simulator and one driver per axis (one for a device file)."""
    params = LaunchConfiguration("params_file").perform(context)
    config = LaunchConfiguration("config_file").perform(context)
    driver = LaunchConfiguration("driver").perform(context)
    with open(config, encoding="utf-8") as handle:
        data = yaml.safe_load(handle)
    axes = [("", config)]
    if isinstance(data, dict) and "stage" in data:      # axis configs relative to the stage
        folder = os.path.dirname(os.path.abspath(config))
        axes = [(a["name"], os.path.join(folder, a["config"])) for a in data["stage"]["axes"]]
    actions = [Node(package="inertial_slider_ros", executable="slider_sim", name="slider_sim",
                    parameters=[params, {"config_file": config}], output="screen")]
    for axis, _ in axes:       # the stage file and its axis: the overrides apply
        actions.append(Node(package="inertial_slider_ros", executable=driver, name=driver,
                            namespace=f"/{axis}" if axis else None, output="screen",
                            parameters=[params, {"config_file": config, "axis": axis}]))
    return actions


def generate_launch_description():
    """The simulator and its drivers, one params file for all."""
    share = get_package_share_directory("inertial_slider_ros")
    return LaunchDescription([
        DeclareLaunchArgument("params_file",
                              default_value=os.path.join(share, "config", "nodes.yaml"),
                              description="parameters of the nodes"),
        DeclareLaunchArgument("config_file",
                              default_value=os.path.join(share, "config", "paper_fem.yaml"),
                              description="device or stage file"),
        DeclareLaunchArgument("driver", default_value="waveform_generator",
                              choices=["waveform_generator", "position_controller"],
                              description="open-loop stream or closed-loop controller"),
        OpaqueFunction(function=_nodes),
    ])
