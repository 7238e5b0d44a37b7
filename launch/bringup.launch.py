"""Bring up a simulated positioner or stage: slider_sim, drivers, robot_state_publisher, recorder.

    ros2 launch inertial_slider_ros bringup.launch.py
    ros2 launch inertial_slider_ros bringup.launch.py driver:=position_controller \\
        namespace:=/lab config_file:=/path/to/device_or_stage.yaml use_sim_time:=false \\
        record:=run.mcap

Arguments: ``config_file`` (a device file, or a stage file; default the installed
config/paper_fem.yaml), ``params_file`` (node parameters; default the installed
config/nodes.yaml), ``namespace`` (topics and services move under it), ``use_sim_time``
(slider_sim then publishes /clock and the others follow it: lock step), ``driver``
(waveform_generator | position_controller | none) and ``record`` (a .mcap, .csv or .npz
file to record to; empty: no recording).

With a stage file, slider_sim serves every axis A under ``A/`` and one driver is started
per axis in the namespace ``<namespace>/A`` with the stage file as its ``config_file``
and ``axis:=A`` (the axis's device with the stage's overrides; docs/interfaces.md,
"Stage file"); robot_state_publisher gets
``urdf/<stage file name>.urdf`` when the package installs one. Needs launch_ros and
robot_state_publisher, which a ROS 2 installation has.
"""

import os

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, LogInfo, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node


def stage_axes(config_file):
    """[(axis name, device file)] of a stage file; None for a device file.

    The same rule as the simulator's (inertial_slider_ros.physics.stage): each axis's
    ``config`` is relative to the stage file.
    """
    with open(config_file, encoding="utf-8") as handle:
        data = yaml.safe_load(handle)
    if not (isinstance(data, dict) and "stage" in data):
        return None
    folder = os.path.dirname(os.path.abspath(config_file))
    return [(axis["name"], os.path.join(folder, axis["config"]))
            for axis in data["stage"]["axes"]]


def _nodes(context):
    """slider_sim, one driver per axis and robot_state_publisher, for the config given."""
    share = get_package_share_directory("inertial_slider_ros")
    config = LaunchConfiguration("config_file").perform(context)
    params = LaunchConfiguration("params_file").perform(context)
    namespace = LaunchConfiguration("namespace").perform(context).rstrip("/")
    sim_time = LaunchConfiguration("use_sim_time").perform(context) == "true"
    driver = LaunchConfiguration("driver").perform(context)
    axes = stage_axes(config)
    actions = [Node(package="inertial_slider_ros", executable="slider_sim", name="slider_sim",
                    namespace=namespace or None, output="screen",
                    parameters=[params, {"config_file": config, "publish_clock": sim_time,
                                         "underrun": "wait" if sim_time else "hold"}])]
    if driver != "none":
        # each driver reads the stage file for its axis: the axis's device with the
        # stage's overrides (payload, incline, preload) and seed, as slider_sim has it
        for axis, _ in axes or [("", config)]:
            actions.append(Node(package="inertial_slider_ros", executable=driver, name=driver,
                                namespace=f"{namespace}/{axis}".rstrip("/") or None,
                                output="screen", parameters=[params, {
                                    "config_file": config, "axis": axis,
                                    "use_sim_time": sim_time}]))
    if axes is None:
        urdf = os.path.join(share, "urdf", "inertial_slider.urdf")
    else:
        name = os.path.splitext(os.path.basename(config))[0]
        urdf = os.path.join(share, "urdf", name + ".urdf")
    if os.path.exists(urdf):
        with open(urdf, encoding="utf-8") as handle:
            description = handle.read()
        actions.append(Node(package="robot_state_publisher",
                            executable="robot_state_publisher",
                            namespace=namespace or None, output="screen",
                            parameters=[{"robot_description": description,
                                         "use_sim_time": sim_time}],
                            remappings=[("joint_states", "slider/joint_states")]))
    else:
        actions.append(LogInfo(msg=f"no {urdf}: robot_state_publisher not started"))
    return actions


def generate_launch_description():
    """The arguments, then the nodes for the config file given (device or stage)."""
    share = get_package_share_directory("inertial_slider_ros")
    record = LaunchConfiguration("record")
    return LaunchDescription([
        DeclareLaunchArgument("config_file",
                              default_value=os.path.join(share, "config", "paper_fem.yaml"),
                              description="device or stage file (docs/interfaces.md)"),
        DeclareLaunchArgument("params_file",
                              default_value=os.path.join(share, "config", "nodes.yaml"),
                              description="parameters of the nodes"),
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace of the topics and services"),
        DeclareLaunchArgument("use_sim_time", default_value="false",
                              choices=["true", "false"],
                              description="slider_sim publishes /clock, the others follow"),
        DeclareLaunchArgument("driver", default_value="waveform_generator",
                              choices=["waveform_generator", "position_controller", "none"],
                              description="open-loop drive, closed-loop controller, or none "
                              "(one per axis of a stage)"),
        DeclareLaunchArgument("record", default_value="",
                              description="record to this .mcap/.csv/.npz file"),
        OpaqueFunction(function=_nodes),
        ExecuteProcess(cmd=["inertial-slider", "record", record], output="screen",
                       condition=IfCondition(PythonExpression(["'", record, "' != ''"]))),
    ])
