"""slider_sim serving a stage file: every axis under its prefix, one joint-state topic.

A three-axis stage (x, y, z) built in a temporary folder from config/paper.yaml. Over
real DDS (domains 231 and 232, localhost only): the topics and joint names of the
contract (docs/interfaces.md, "Stage file"); an axis driven moves by the offline core's
periods (the independent check) while the others stay exactly at rest; slider/reset
resets all; waveform_generator and position_controller started in the namespace of one
axis drive that axis unchanged. Lock step (/clock, underrun wait) where timing matters.
"""

import os
import shutil

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray, Int64  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from inertial_slider_ros.harness.recorder import Graph  # noqa: E402
from inertial_slider_ros.nodes import interface as api  # noqa: E402
from inertial_slider_ros.physics.config import load_config  # noqa: E402
from inertial_slider_ros.physics.run import simulate  # noqa: E402
from inertial_slider_ros.physics.stage import load_stage  # noqa: E402

pytestmark = pytest.mark.ros
HERE = os.path.dirname(os.path.abspath(__file__))
PAPER = os.path.join(HERE, "..", "config", "paper.yaml")
DOMAINS = (231, 232)               # this file's ROS domains (232 is the RTPS limit)
AXES = ("x", "y", "z")
LOCKSTEP = [Parameter("underrun", value="wait"), Parameter("wait_timeout", value=60.0),
            Parameter("publish_clock", value=True)]


@pytest.fixture()
def stage_file(tmp_path):
    """x, y, z: three paper devices (the device file copied beside the stage file)."""
    shutil.copy(PAPER, tmp_path / "paper.yaml")
    text = "stage:\n  description: three paper axes\n  axes:\n" + "".join(
        f"    - name: {a}\n      config: paper.yaml\n" for a in AXES)
    path = tmp_path / "stage.yaml"
    path.write_text(text)
    return str(path)


class Probe:
    """The probe's view: the last joint state and the last monitor row of each axis."""

    def __init__(self, node):
        """Subscribe slider/joint_states and every axis's slider/monitor."""
        self.joints = None
        self.monitor = {}
        node.create_subscription(JointState, api.TOPIC_JOINT_STATES, self._on_joints,
                                 api.RECORDER_QOS)
        for a in AXES:
            node.create_subscription(Float64MultiArray, f"{a}/{api.TOPIC_MONITOR}",
                                     lambda msg, a=a: self._on_monitor(a, msg),
                                     api.RECORDER_QOS)

    def _on_joints(self, msg):
        self.joints = msg

    def _on_monitor(self, axis, msg):
        self.monitor[axis] = api.decode_monitor(msg)[-1]

    def position(self, joint):
        """Position of a joint in the last joint state."""
        return self.joints.position[list(self.joints.name).index(joint)]


def test_stage_topics_names_one_axis_driven_and_reset(stage_file):
    """Joint names x, x_piezo, y, y_piezo, z, z_piezo on one topic, a monitor per axis;
    three commanded periods on y/piezo/drive_command move y by the offline core's three
    periods (5e-4) while x and z stay exactly at zero; slider/reset zeroes every axis."""
    from inertial_slider_interfaces.msg import DriveCommand

    from inertial_slider_ros.nodes.slider_sim import SliderSim
    g = Graph("probe", domain_id=DOMAINS[0])
    try:
        sim = g.add(SliderSim(context=g.context, parameter_overrides=[
            Parameter("config_file", value=stage_file)]))
        assert [ch.axis.name for ch in sim.channels] == list(AXES)
        probe = Probe(g.node)
        pub = g.node.create_publisher(DriveCommand, "y/" + api.TOPIC_DRIVE_COMMAND,
                                      api.COMMAND_QOS)
        assert g.spin_for(30.0, until=lambda: pub.get_subscription_count() > 0
                          and probe.joints is not None and len(probe.monitor) == 3)
        assert list(probe.joints.name) == ["x", "x_piezo", "y", "y_piezo", "z", "z_piezo"]
        names = {name for name, _ in g.node.get_topic_names_and_types()}
        for a in AXES:
            for topic in (api.TOPIC_CHUNKS, api.TOPIC_WAVEFORM, api.TOPIC_VOLTAGE,
                          api.TOPIC_DRIVE_COMMAND, api.TOPIC_MONITOR):
                assert f"/{a}/{topic}" in names
        assert "/piezo/voltage_chunks" not in names      # no unprefixed axis
        wf = load_config(PAPER).waveform
        pub.publish(DriveCommand(shape=wf.shape, amplitude=wf.amplitude,
                                 rise_time=wf.rise_time, drop_time=wf.drop_time,
                                 delay_time=wf.delay_time, periods=3))
        y = sim.channels[1].rig
        assert g.spin_for(30.0, until=lambda: y.command_mode == "command")
        assert g.spin_for(120.0, until=lambda: y.command_mode == "")
        offline = simulate(load_config(PAPER), 3).final_position_m
        final = y.sim.snapshot()["x_s"]
        assert abs(final / offline - 1.0) < 5e-4
        # the probe may still work through states queued before: wait for later ones
        ended = sim.stamp0 * 1e-9 + sim.plant_time()
        assert g.spin_for(60.0, until=lambda: api.stamp_seconds(
            probe.joints.header.stamp) > ended + 0.01 and probe.monitor["y"][
                api.M_STAMP] > ended + 0.01)
        assert probe.position("y") == pytest.approx(final, abs=1e-12)   # LuGre settles
        assert probe.position("x") == 0.0 and probe.position("z") == 0.0
        assert probe.monitor["y"][api.M_SLIDER] == pytest.approx(final, abs=1e-12)
        assert probe.monitor["x"][api.M_SLIDER] == 0.0
        client = g.node.create_client(Trigger, api.SERVICE_RESET)
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(Trigger.Request())
        assert g.spin_for(10.0, until=future.done) and future.result().success
        assert all(ch.sim.snapshot()["x_s"] == 0.0 for ch in sim.channels)
        assert sim.plant_time() < 0.5
    finally:
        g.close()


def test_drivers_in_an_axis_namespace_drive_that_axis(stage_file):
    """waveform_generator in /x (in this process, four counted periods) and the installed
    position_controller started with ``--ros-args -r __ns:=/y`` and the stage file (the
    namespace names its axis; a 3 um target), in lock
    step: x moves by four offline periods (2 %), y reaches its target within 10 nm with
    the controller on target, z stays exactly at zero."""
    import subprocess

    from std_msgs.msg import String

    from inertial_slider_ros.harness.processes import (executable, ros_environment,
                                                       stop_nodes)
    from inertial_slider_ros.nodes.slider_sim import SliderSim
    from inertial_slider_ros.nodes.waveform_generator import WaveformGenerator
    g = Graph("probe", domain_id=DOMAINS[1])
    try:
        sim = g.add(SliderSim(context=g.context, parameter_overrides=[
            Parameter("config_file", value=stage_file)] + LOCKSTEP))
        device = os.path.join(os.path.dirname(stage_file), "paper.yaml")
        ctrl = None
        common = [Parameter("config_file", value=device), Parameter("use_sim_time", value=True)]
        gen = g.add(WaveformGenerator(context=g.context, namespace="/x",
                                      parameter_overrides=common + [
                                          Parameter("continuous", value=False)]))
        ctrl = subprocess.Popen(
            [executable("position_controller"), "--ros-args", "-r", "__ns:=/y", "-p",
             f"config_file:={stage_file}", "-p", "use_sim_time:=true"],
            env=ros_environment(DOMAINS[1]), stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True)
        state = []
        g.node.create_subscription(String, "/y/" + api.TOPIC_CONTROLLER_STATE,
                                   lambda msg: state.append(msg.data), api.LATCHED_QOS)
        steps = g.node.create_publisher(Int64, "/x/" + api.TOPIC_STEPS, api.COMMAND_QOS)
        target = g.node.create_publisher(Float64, "/y/" + api.TOPIC_TARGET, api.COMMAND_QOS)
        assert g.spin_for(30.0, until=lambda: steps.get_subscription_count() > 0
                          and target.get_subscription_count() > 0
                          and gen.pub.get_subscription_count() > 0
                          and sim.plant_time() > 0.05)
        steps.publish(Int64(data=4))
        target.publish(Float64(data=3e-6))
        x, y, z = sim.channels
        # the generator sends the four periods as one drive command (or, without a
        # receiver of commands, as samples): x plays it, then holds 0 V
        assert g.spin_for(300.0, until=lambda: x.rig.command_mode == "command"
                          or x.source.mode == "stream")
        assert g.spin_for(300.0, until=lambda: not x.rig.command_mode
                          and x.source.mode == "setpoint" and gen.stream.idle
                          and abs(y.sim.snapshot()["x_s"] - 3e-6) < 1e-8
                          and state and state[-1] == "on_target")
        offline = simulate(load_config(PAPER), 4).final_position_m
        assert x.sim.snapshot()["x_s"] == pytest.approx(offline, rel=0.02)
        assert z.sim.snapshot()["x_s"] == 0.0
        assert np.isfinite(y.sim.snapshot()["x_s"])
        stopped = stop_nodes([ctrl])
        assert stopped[0][0] == 0
        assert "Traceback" not in ctrl.stdout.read()
    finally:
        if ctrl is not None and ctrl.poll() is None:
            ctrl.kill()
        g.close()


def test_load_stage_of_the_test_file(stage_file):
    """The stage file reads as three axes with the contract's prefixes and joint names."""
    stage = load_stage(stage_file)
    assert stage.is_stage and stage.names == list(AXES)
    assert [a.prefix for a in stage.axes] == ["x/", "y/", "z/"]
    assert [a.piezo_joint for a in stage.axes] == ["x_piezo", "y_piezo", "z_piezo"]


def _launch_nodes(path, arguments, monkeypatch):
    """The nodes a launch file's OpaqueFunction starts, with launch and launch_ros stubbed.

    launch_ros is not installable here: the stubs record each Node's keywords, and a
    LaunchConfiguration performs to the value given in ``arguments``.
    """
    import importlib.util
    import sys
    import types

    class Recorded:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs

    class Configuration:
        def __init__(self, name):
            self.name = name

        def perform(self, context):
            return context[self.name]

    modules = {name: types.ModuleType(name) for name in (
        "launch", "launch.actions", "launch.conditions", "launch.substitutions",
        "launch_ros", "launch_ros.actions", "ament_index_python",
        "ament_index_python.packages")}
    modules["launch"].LaunchDescription = Recorded
    for name in ("DeclareLaunchArgument", "ExecuteProcess", "LogInfo", "OpaqueFunction"):
        setattr(modules["launch.actions"], name, Recorded)
    modules["launch.conditions"].IfCondition = Recorded
    modules["launch.substitutions"].LaunchConfiguration = Configuration
    modules["launch.substitutions"].PythonExpression = Recorded
    modules["launch_ros.actions"].Node = Recorded
    modules["ament_index_python.packages"].get_package_share_directory = \
        lambda package: os.path.join(HERE, "..")
    for name, module in modules.items():
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location("launch_under_test", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    opaque = [a for a in description.args[0] if "function" in getattr(a, "kwargs", {})]
    assert len(opaque) == 1
    return [a.kwargs for a in opaque[0].kwargs["function"](arguments)
            if isinstance(a, Recorded) and "executable" in a.kwargs]


def test_a_driver_given_the_stage_and_its_axis_sees_the_axis_overrides(tmp_path):
    """position_controller and waveform_generator with a stage file and ``axis``: the
    controller knows z's incline (90 deg, the stage's override; the device file is
    level), also when only its namespace /z names the axis; the generator its drive; with
    a device file the axis selects nothing; a stage file without an axis or with an
    unknown one is refused with a line naming the axes. Destroyed and refused nodes are
    gone from the graph (before, the action server kept a destroyed controller alive and
    a refused one was never destroyed: the garbage collector freed them later)."""
    from inertial_slider_ros.nodes.position_controller import PositionControllerNode
    from inertial_slider_ros.nodes.waveform_generator import WaveformGenerator
    from inertial_slider_ros.physics.config import ConfigError
    shutil.copy(PAPER, tmp_path / "paper.yaml")
    stage = tmp_path / "stage.yaml"
    stage.write_text("stage:\n  axes:\n    - name: x\n      config: paper.yaml\n"
                     "    - name: z\n      config: paper.yaml\n      incline: 90.0\n"
                     "      payload: 1.0e-4\n      preload: 0.02\n")
    g = Graph("probe", domain_id=DOMAINS[0])
    try:
        for axis, incline in (("z", 90.0), ("x", 0.0)):
            ctrl = PositionControllerNode(context=g.context, parameter_overrides=[
                Parameter("config_file", value=str(stage)), Parameter("axis", value=axis)])
            assert ctrl.ctrl.incline == incline
            ctrl.destroy_node()
        gen = WaveformGenerator(context=g.context, parameter_overrides=[
            Parameter("config_file", value=str(stage)), Parameter("axis", value="z"),
            Parameter("continuous", value=False)])
        assert gen.values["amplitude"] == load_config(PAPER).waveform.amplitude
        gen.destroy_node()
        ctrl = PositionControllerNode(context=g.context, namespace="/z", parameter_overrides=[
            Parameter("config_file", value=str(stage))])     # the namespace names the axis
        assert ctrl.ctrl.incline == 90.0 and ctrl.axis == "z"
        ctrl.destroy_node()
        ctrl = PositionControllerNode(context=g.context, parameter_overrides=[
            Parameter("config_file", value=str(tmp_path / "paper.yaml")),
            Parameter("axis", value="z")])       # a device file: the axis selects nothing
        assert ctrl.ctrl.incline == 0.0 and ctrl.axis == "z"
        ctrl.destroy_node()
        for axis, words in (("", r"needs an axis name \(one of x, z\)"),
                            ("y", r"no axis 'y' \(axes: x, z\)")):
            with pytest.raises(ConfigError, match=words):
                PositionControllerNode(context=g.context, parameter_overrides=[
                    Parameter("config_file", value=str(stage)),
                    Parameter("axis", value=axis)])
        # destroyed and refused controllers leave the graph, their move_to servers too:
        # no rcl handle is left for the garbage collector to free after the shutdown
        assert g.spin_for(10.0, until=lambda: "position_controller" not in
                          g.node.get_node_names() and not any(
                              "move_to" in name for name, _ in
                              g.node.get_service_names_and_types()))
    finally:
        g.close()


@pytest.mark.parametrize("launch_file", ["bringup.launch.py", "slider.launch.py"])
def test_launch_files_start_one_driver_per_axis_in_its_namespace(stage_file, launch_file,
                                                                 monkeypatch):
    """A stage file: slider_sim once with the stage file, a driver per axis in /A with the
    stage file and its axis; a device file: one driver, no namespace (today's graph)."""
    path = os.path.join(HERE, "..", "launch", launch_file)
    device = os.path.join(os.path.dirname(stage_file), "paper.yaml")
    for config, want in ((stage_file, [(f"/{a}", stage_file, a) for a in AXES]),
                         (device, [(None, device, "")])):
        nodes = _launch_nodes(path, {"config_file": config, "params_file": "nodes.yaml",
                                     "namespace": "", "use_sim_time": "false",
                                     "driver": "waveform_generator"}, monkeypatch)
        sims = [n for n in nodes if n["executable"] == "slider_sim"]
        drivers = [n for n in nodes if n["executable"] == "waveform_generator"]
        assert len(sims) == 1 and sims[0]["parameters"][1]["config_file"] == config
        assert [(n.get("namespace"), n["parameters"][1]["config_file"],
                 n["parameters"][1]["axis"]) for n in drivers] == want


def test_stage_state_file_keeps_every_axis(stage_file, tmp_path):
    """Each axis's plant, plate voltage and playing command are saved under its name and
    restored into a new node (the second node is the independent reader); a device's
    state file does not fit the stage (refused with its reason, started fresh)."""
    from inertial_slider_ros.nodes.slider_sim import SliderSim
    g = Graph("probe", domain_id=DOMAINS[0])
    state = str(tmp_path / "stage_state.yaml")
    params = [Parameter("config_file", value=stage_file), Parameter("state_file", value=state)]
    try:
        sim = SliderSim(context=g.context, parameter_overrides=params)
        wf = load_config(PAPER).waveform
        x, y, z = sim.channels
        assert x.rig.drive_command(wf.shape, wf.amplitude, wf.rise_time, wf.drop_time,
                                   wf.delay_time, -2, True) is None
        z.source.set_setpoint(40.0)
        for rig in sim.rigs:
            rig.advance_to([rig.samples_done + 5000])
        sim.save_state()
        saved = {ch.axis.name: ch.rig.export_state() for ch in sim.channels}
        sim.destroy_node()
        again = SliderSim(context=g.context, parameter_overrides=params)
        try:
            for ch in again.channels:
                assert ch.rig.export_state() == saved[ch.axis.name]
            assert again.channels[0].rig.command_mode == "command"
            assert again.channels[2].source.output == pytest.approx(40.0)
        finally:
            again.destroy_node()
        device_state = tmp_path / "device_state.yaml"
        device_state.write_text(open(state).read().replace(
            os.path.abspath(stage_file), "/elsewhere/device.yaml"))
        other = SliderSim(context=g.context, parameter_overrides=[
            Parameter("config_file", value=stage_file),
            Parameter("state_file", value=str(device_state))])
        try:
            assert "saved for" in other.state_file.refused
            assert all(ch.sim.snapshot()["x_s"] == 0.0 for ch in other.channels)
        finally:
            other.destroy_node()
    finally:
        g.close()


def test_a_device_file_keeps_the_unprefixed_topics():
    """A device file: the first round's topics and joint names, no axis prefix, one
    diagnostics status named as before (what existing drivers and recorders rely on)."""
    from inertial_slider_ros.nodes.slider_sim import SliderSim
    g = Graph("probe", domain_id=DOMAINS[1])
    try:
        sim = g.add(SliderSim(context=g.context, parameter_overrides=[
            Parameter("config_file", value=os.path.abspath(PAPER))]))
        assert sim.joint_names == ["slider", "piezo"]
        want = {"/" + t for t in (api.TOPIC_CHUNKS, api.TOPIC_WAVEFORM, api.TOPIC_VOLTAGE,
                                  api.TOPIC_DRIVE_COMMAND, api.TOPIC_MONITOR,
                                  api.TOPIC_JOINT_STATES, api.TOPIC_INPUT_REFUSED)}
        assert g.spin_for(20.0, until=lambda: want <= {
            n for n, _ in g.node.get_topic_names_and_types()})
        names = {n for n, _ in g.node.get_topic_names_and_types()}
        assert not any(n.startswith(("/x/", "/y/", "/z/")) for n in names)
        values, _ = sim._axis_values(sim.channels[0])
        assert "axis" not in values
    finally:
        g.close()
