"""The shipped stage files, their robot description and ``simulate --axis``.

Checks: the stack's payloads add up (each axis carries the axis above plus what that one
carries), the vertical axis's preload holds its load, the URDF read by an independent
parser (urdf_parser_py) has the joints and directions the stage file implies, and the
command line runs one axis, mirrors it with --direction -1, and refuses what it cannot run
with one line.
"""

import json
import os

import pytest

from conftest import CONFIG, ROOT
from inertial_slider_ros.cli.main import main
from inertial_slider_ros.physics.friction import GRAVITY
from inertial_slider_ros.physics.stage import load_stage

XYZ = os.path.join(CONFIG, "xyz_stage.yaml")
LAB = os.path.join(CONFIG, "lab_stage.yaml")
#: One axis module riding on the axis below (config/xyz_stage.yaml's comment): block,
#: plate, electrodes and the module's own balls (kg).
MODULE = 5.289e-4


@pytest.mark.parametrize("path", [XYZ, LAB], ids=["xyz", "lab"])
def test_stack_payloads_add_up(path):
    """x carries y's slider and payload plus y's module; y carries z's likewise; z is the
    only vertical axis, positive up, and its preload holds the moving mass three times
    over (mu_static N > 3 M g); the axes' seeds are the file's seed plus their index."""
    stage = load_stage(path)
    assert stage.is_stage and stage.names == ["x", "y", "z"]
    x, y, z = (stage.axis(n).config for n in stage.names)
    assert x.payload == pytest.approx(y.payload + MODULE, rel=1e-4)
    assert y.payload == pytest.approx(z.payload + MODULE, rel=1e-4)
    assert (x.incline, y.incline, z.incline) == (0.0, 0.0, 90.0)
    plant = z.build_plant()
    assert plant.normal_force == z.slider["preload"]
    assert z.friction.mu_static * plant.normal_force > 3.0 * z.moving_mass * GRAVITY
    assert [c.seed for c in (x, y, z)] == [x.seed, x.seed + 1, x.seed + 2]


def test_lab_stage_is_the_xyz_stage_with_non_idealities():
    """Axis by axis, lab_stage.yaml has xyz_stage.yaml's slider, drive and friction law;
    only its realistic-device sections differ (and are all set)."""
    for ideal, lab in zip(load_stage(XYZ).axes, load_stage(LAB).axes):
        a, b = ideal.config, lab.config
        assert a.slider == b.slider and a.waveform == b.waveform
        assert a.friction == b.friction
        assert all(v > 0 for v in b.sensor.values())
        assert b.amplifier["noise"] > 0 and b.amplifier["max_current"] > 0
        assert b.environment["temperature"] < 10.0 and b.environment["drift"] > 0
        assert b.variation["rms"] > 0 and b.variation["asymmetry"] != 0


@pytest.mark.parametrize("stage_file", [XYZ, LAB])
def test_urdf_matches_the_stage_joints(stage_file):
    """urdf_parser_py reads urdf/<stage>.urdf (lab_stage.urdf is xyz_stage.urdf: the same
    stack): its prismatic joints are the stage's joint names (x, y, z and x_piezo,
    y_piezo, z_piezo), each slider and its plate move along the same axis (x, y,
    horizontal; z up), the root is the joint states' frame, and the sliders' limits are
    the end stops (+-travel/2) of that stage's axes."""
    urdf = pytest.importorskip("urdf_parser_py.urdf")
    from inertial_slider_ros.nodes.interface import FRAME_ID
    name = os.path.splitext(os.path.basename(stage_file))[0]
    with open(os.path.join(ROOT, "urdf", name + ".urdf"), encoding="utf-8") as handle:
        robot = urdf.URDF.from_xml_string(handle.read())
    stage = load_stage(stage_file)
    prismatic = {j.name: j for j in robot.joints if j.type == "prismatic"}
    names = {a.slider_joint for a in stage.axes} | {a.piezo_joint for a in stage.axes}
    assert set(prismatic) == names
    assert robot.get_root() == FRAME_ID
    directions = {"x": [1.0, 0.0, 0.0], "y": [0.0, 1.0, 0.0], "z": [0.0, 0.0, 1.0]}
    for axis in stage.axes:
        for joint in (axis.slider_joint, axis.piezo_joint):
            assert list(prismatic[joint].axis) == directions[axis.name]
        half = axis.config.travel / 2
        limit = prismatic[axis.slider_joint].limit
        assert (limit.lower, limit.upper) == (-half, half)
    # the stack: y's base rides on x's slider, z's on y's
    chain = robot.get_chain(FRAME_ID, "z", links=True, joints=False)
    assert chain.index("x") < chain.index("y") < chain.index("z")


def _run(capsys, *argv):
    code = main(["simulate", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_simulate_one_axis_and_its_mirror(capsys):
    """simulate --axis y runs the y axis of the stage (its payload, so not the bare
    device's step); --direction -1 gives the mirrored step (the plant and friction are
    symmetric) to 1e-6."""
    code, out, _ = _run(capsys, XYZ, "--axis", "y", "--cycles", "2", "--json")
    assert code == 0
    forward = json.loads(out)
    assert forward["axis"] == "y"
    code, out, _ = _run(capsys, XYZ, "--axis", "y", "--cycles", "2", "--json",
                        "--direction", "-1")
    backward = json.loads(out)
    assert backward["mean_step_m"] == pytest.approx(-forward["mean_step_m"], rel=1e-6)
    code, out, _ = _run(capsys, os.path.join(CONFIG, "paper_fem.yaml"), "--cycles", "2",
                        "--json")
    assert json.loads(out)["mean_step_m"] != pytest.approx(forward["mean_step_m"], rel=1e-4)


@pytest.mark.parametrize("argv, message", [
    ((XYZ,), "--axis: .*stage file; choose one of its axes: x, y, z"),
    ((XYZ, "--axis", "w"), "no axis 'w' \\(axes: x, y, z\\)"),
    ((os.path.join(CONFIG, "paper.yaml"), "--axis", "x"), "--axis: .*device file"),
])
def test_simulate_refuses_a_missing_or_unknown_axis(capsys, argv, message):
    """A stage without --axis, an unknown axis, and --axis on a device file: exit 2 with
    one line that says what to do."""
    code, _, err = _run(capsys, *argv)
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    import re
    assert re.search(message, err), err
