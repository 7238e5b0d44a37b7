"""The robot description and the launch files, checked as far as this machine allows.

The URDF is read by an independent parser (urdf_parser_py, ROS's own): its joints must be
the joints of slider/joint_states and its root the joint states' frame_id. launch_ros is
not installable from PyPI, so the launch files are parsed instead of run: every
executable they start, every parameter they set and every file they name must exist.
"""

import ast
import os

import pytest

from conftest import ROOT

URDF = os.path.join(ROOT, "urdf", "inertial_slider.urdf")
LAUNCH = [os.path.join(ROOT, "launch", n) for n in sorted(os.listdir(os.path.join(ROOT,
                                                                                  "launch")))]


def test_urdf_joints_are_those_of_the_joint_states():
    """urdf_parser_py reads the file: prismatic joints 'slider' and 'piezo' along x, both
    children of the joint states' frame 'slider_base', the root link."""
    urdf = pytest.importorskip("urdf_parser_py.urdf")
    from inertial_slider_ros.nodes.interface import FRAME_ID, JOINT_NAMES
    with open(URDF, encoding="utf-8") as handle:
        robot = urdf.URDF.from_xml_string(handle.read())
    joints = {j.name: j for j in robot.joints}
    assert set(joints) == set(JOINT_NAMES)
    assert robot.get_root() == FRAME_ID
    for joint in joints.values():
        assert joint.type == "prismatic" and list(joint.axis) == [1.0, 0.0, 0.0]
        assert joint.parent == FRAME_ID
    # the slider's limits are the shipped device's end stops (+-travel/2)
    from inertial_slider_ros.physics.config import load_config
    half = load_config(os.path.join(ROOT, "config", "paper.yaml")).travel / 2
    assert (joints["slider"].limit.lower, joints["slider"].limit.upper) == (-half, half)


def _calls(tree, name):
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)
            and getattr(n.func, "id", getattr(n.func, "attr", None)) == name]


def _keyword(call, key):
    return next((k.value for k in call.keywords if k.arg == key), None)


@pytest.mark.parametrize("path", LAUNCH, ids=os.path.basename)
def test_launch_file_names_only_what_exists(path):
    """Each Node's package/executable is ours (a console script in setup.py) or
    robot_state_publisher; each parameter set in a dict literal is declared by that node;
    each share file named exists in the repository and is installed by setup.py."""
    from inertial_slider_ros.nodes import position_controller, slider_sim, waveform_generator
    from inertial_slider_ros.physics.waveforms import Waveform
    with open(os.path.join(ROOT, "setup.py"), encoding="utf-8") as handle:
        setup_text = handle.read()
    with open(path, encoding="utf-8") as handle:
        tree = ast.parse(handle.read())
    declared = {
        "slider_sim": set(slider_sim.parameter_specs()),
        "waveform_generator": {"config_file", "axis"} | set(waveform_generator.parameter_specs(
            Waveform())),
        "position_controller": {"config_file", "axis"} | set(position_controller.parameter_specs(
            position_controller.ControllerSettings())),
    }
    choices = [c for c in _calls(tree, "DeclareLaunchArgument")
               if isinstance(c.args[0], ast.Constant) and c.args[0].value == "driver"]
    drivers = [e.value for e in _keyword(choices[0], "choices").elts] if choices else []
    for d in drivers:
        assert d == "none" or f"'{d} = " in setup_text, d
    for call in _calls(tree, "Node"):
        package = _keyword(call, "package").value
        exe = _keyword(call, "executable")
        if package == "robot_state_publisher":
            continue
        assert package == "inertial_slider_ros"
        names = [exe.value] if isinstance(exe, ast.Constant) else [d for d in drivers
                                                                   if d != "none"]
        params = _keyword(call, "parameters")
        keys = {k.value for d in ast.walk(params) if isinstance(d, ast.Dict)
                for k in d.keys if isinstance(k, ast.Constant)} if params else set()
        for name in names:
            assert f"'{name} = " in setup_text, name
            assert keys <= declared[name] | {"use_sim_time"}, (name, keys - declared[name])
    for call in _calls(tree, "join"):
        parts = [a.value for a in call.args if isinstance(a, ast.Constant)]
        if len(parts) >= 2 and parts[0] in ("config", "urdf", "rviz", "launch"):
            rel = os.path.join(*parts)
            assert os.path.exists(os.path.join(ROOT, rel)), rel
            assert f"glob('{parts[0]}/" in setup_text, parts[0]
