"""The standard ROS faces of position_controller: the move_to action, ros2_control-style
joint commands, and the VoltageChunk stream beside the first round's layout.

Real nodes (slider_sim in lock step, position_controller) and a client in one process on
a private domain over real DDS; the checks are outcomes, counts and positions, compared
with the offline closed loop where it applies.
"""

import math
import os

import pytest

rclpy = pytest.importorskip("rclpy")

from action_msgs.msg import GoalStatus  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from inertial_slider_interfaces.action import MoveTo  # noqa: E402
from inertial_slider_ros.harness.recorder import Graph, Recording, make_recorder  # noqa: E402
from inertial_slider_ros.nodes import interface as api  # noqa: E402

from conftest import CONFIG  # noqa: E402

pytestmark = pytest.mark.ros
_BASE_DOMAIN = 30                  # tests/test_ros_control.py lists the blocks
PAPER = os.path.join(CONFIG, "paper.yaml")


def _travel(path):
    text = open(PAPER).read().replace("  preload: 0.0\n", "  preload: 0.0\n  travel: 4.0e-6\n")
    path.write_text(text)
    return str(path)


@pytest.fixture()
def rig(request, tmp_path):
    """slider_sim (lock step) and position_controller in one process, and a probe."""
    from inertial_slider_ros.nodes.position_controller import PositionControllerNode
    from inertial_slider_ros.nodes.slider_sim import SliderSim
    config = _travel(tmp_path / "short.yaml") if getattr(request, "param", "") == "short" \
        else PAPER
    g = Graph("probe", domain_id=_BASE_DOMAIN + (1 if config != PAPER else 0))
    g.sim = g.add(SliderSim(context=g.context, parameter_overrides=[
        Parameter("config_file", value=config), Parameter("underrun", value="wait"),
        Parameter("wait_timeout", value=60.0), Parameter("publish_clock", value=True)]))
    extra = [Parameter("travel_max", value=1e-3)] if config != PAPER else []
    g.ctrl = g.add(PositionControllerNode(context=g.context, parameter_overrides=[
        Parameter("config_file", value=config), *extra]))
    g.client = ActionClient(g.node, MoveTo, api.ACTION_MOVE_TO)
    assert g.client.wait_for_server(timeout_sec=30.0)
    assert g.spin_for(60.0, until=lambda: g.ctrl.latest is not None)
    yield g
    g.client.destroy()
    g.close()


def _send(g, target, axis=""):
    feedback = []
    sent = g.client.send_goal_async(MoveTo.Goal(axis=axis, target=target),
                                    feedback_callback=feedback.append)
    assert g.spin_for(30.0, until=sent.done)
    return sent.result(), feedback


def _result(g, handle, timeout=300.0):
    done = handle.get_result_async()
    assert g.spin_for(timeout, until=done.done)
    return done.result()


def test_move_to_round_trip_agrees_with_the_offline_loop(rig):
    """A goal of 3 um: accepted, feedback while it moves (states stepping then fine),
    result on target within the tolerance, with the offline closed loop's steps (+-2)."""
    from inertial_slider_ros.control.closed_loop import run_closed_loop
    from inertial_slider_ros.physics.config import load_config
    handle, feedback = _send(rig, 3e-6)
    assert handle.accepted
    result = _result(rig, handle)
    assert result.status == 4                                    # SUCCEEDED
    r = result.result
    assert r.outcome == "on_target" and abs(r.error) <= 1e-9
    assert r.position == pytest.approx(3e-6, abs=1e-9)
    assert r.settling_time > 0
    offline, _ = run_closed_loop(load_config(PAPER), [3e-6], hold_time=0.05)
    assert abs(r.steps - offline[0].steps) <= 2
    assert len(feedback) >= 3
    states = [f.feedback.state for f in feedback]
    assert "stepping" in states and "fine" in states
    assert all(math.isfinite(f.feedback.position) for f in feedback)


@pytest.mark.parametrize("target, axis", [(math.nan, ""), (math.inf, ""), (-math.inf, ""),
                                          (1.0, ""), (1e-6, "z")])
def test_bad_goals_are_rejected_and_counted(rig, target, axis):
    """NaN, inf, beyond the travel, another axis: rejected at once and counted; the
    controller stays idle and the next goal is accepted."""
    before = rig.ctrl.ctrl.refused
    handle, _ = _send(rig, target, axis)
    assert not handle.accepted
    assert rig.ctrl.ctrl.refused == before + 1 and rig.ctrl.ctrl.state == "idle"
    ok, _ = _send(rig, 50e-9)
    assert ok.accepted and _result(rig, ok).result.outcome == "on_target"


def test_cancel_stops_the_move_and_holds(rig):
    """Cancel during a 200 um move: the goal ends cancelled with its steps so far, the
    controller is idle, and the slider then stays where the last burst left it.

    While the move goes on the client sees the goal EXECUTING, and no callback task is
    left pending in the executor (one that is, an execute coroutine awaiting the move's
    end, is resumed at every spin: a full core on the EventsExecutor for the whole move).
    """
    handle, _ = _send(rig, 200e-6)
    assert handle.accepted
    assert rig.spin_for(60.0, until=lambda: rig.ctrl.ctrl.move is not None
                        and rig.ctrl.ctrl.move.steps > 20)
    assert rig.spin_for(30.0, until=lambda: handle.status == GoalStatus.STATUS_EXECUTING)
    assert not [task for task, _, _ in rig.executor._tasks if not task.done()]
    cancel = handle.cancel_goal_async()
    assert rig.spin_for(30.0, until=cancel.done)
    result = _result(rig, handle)
    assert result.status == 5 and result.result.outcome == "canceled"   # CANCELED
    assert 20 <= result.result.steps < 1000 and rig.ctrl.ctrl.state == "idle"
    rig.spin_for(1.5)                                  # a burst in flight still plays
    x = rig.sim.sim.snapshot()["x_s"]
    rig.spin_for(1.0)
    assert rig.sim.sim.snapshot()["x_s"] == pytest.approx(x, abs=1e-10)
    assert x < 150e-6


def test_a_goal_preempted_ends_with_its_own_figures(rig):
    """A 200 um goal under way, then a target (-100 um) on slider/target, then a second
    goal: each preempted goal ends ABORTED with its outcome saying by what, and with the
    steps it made (not the new move's zero); the last goal reaches its target."""
    from std_msgs.msg import Float64
    pub = rig.node.create_publisher(Float64, api.TOPIC_TARGET, api.COMMAND_QOS)
    assert rig.spin_for(30.0, until=lambda: pub.get_subscription_count() > 0)
    first, _ = _send(rig, 200e-6)
    assert first.accepted
    assert rig.spin_for(60.0, until=lambda: rig.ctrl.ctrl.move.steps > 10)
    pub.publish(Float64(data=-100e-6))
    r1 = _result(rig, first, 60.0)
    assert r1.status == 6 and "slider/target" in r1.result.outcome       # ABORTED
    assert r1.result.steps > 10 and math.isfinite(r1.result.error)
    assert rig.spin_for(60.0, until=lambda: rig.ctrl.ctrl.move.target == -100e-6
                        and rig.ctrl.ctrl.move.steps < -10)          # signed steps
    second, _ = _send(rig, 100e-6)
    assert second.accepted
    assert rig.spin_for(60.0, until=lambda: rig.ctrl.ctrl.move.target == 100e-6
                        and rig.ctrl.ctrl.move.steps > 10)
    third, _ = _send(rig, 1e-6)
    r2 = _result(rig, second, 60.0)
    assert r2.status == 6 and "new move_to goal" in r2.result.outcome
    assert r2.result.steps > 10 and math.isfinite(r2.result.error)
    assert _result(rig, third).result.outcome == "on_target"


@pytest.mark.parametrize("rig", ["short"], indirect=True)
def test_a_stalled_move_aborts_with_its_reason(rig):
    """End stops at +-2 um and a goal of 5 um: the goal is aborted and the outcome says
    why (no progress), the slider resting at the stop."""
    handle, _ = _send(rig, 5e-6)
    assert handle.accepted
    result = _result(rig, handle)
    assert result.status == 6 and "no progress" in result.result.outcome   # ABORTED
    assert result.result.position == pytest.approx(2e-6, abs=0.1e-6)


def test_joint_commands_move_the_slider_and_refuse_other_names(rig):
    """ros2_control's topic-based interface sends JointState position commands: 'slider'
    moves there (repeated identical commands do not restart the move); names that are
    not joints, and the plate joint, are refused and counted."""
    pub = rig.node.create_publisher(JointState, api.TOPIC_JOINT_COMMANDS, api.COMMAND_QOS)
    assert rig.spin_for(30.0, until=lambda: pub.get_subscription_count() > 0)
    for _ in range(3):
        pub.publish(JointState(name=["slider"], position=[1.5e-6]))
    pub.publish(JointState(name=["gripper", "piezo"], position=[0.1, 1e-8]))
    assert rig.spin_for(120.0, until=lambda: rig.ctrl.ctrl.state == "on_target")
    assert rig.sim.sim.snapshot()["x_s"] == pytest.approx(1.5e-6, abs=1.5e-9)
    assert rig.ctrl.rejected_joint_commands == 2
    move = rig.ctrl.ctrl.move
    assert move.target == 1.5e-6 and len(move.history) >= 1
    first = move.start_time
    pub.publish(JointState(name=["slider"], position=[1.5e-6 + 1e-13]))
    rig.spin_for(0.5)
    assert rig.ctrl.ctrl.move.start_time == first         # the same target: no new move


def test_both_stream_layouts_play(rig):
    """The VoltageChunk topic (what the drivers publish) and the first round's
    Float64MultiArray layout both reach the amplifier; a VoltageChunk at another sample
    rate is refused and counted."""
    chunks = rig.node.create_publisher(api.VoltageChunk, api.TOPIC_CHUNKS, api.COMMAND_QOS)
    arrays = rig.node.create_publisher(Float64MultiArray, api.TOPIC_WAVEFORM,
                                       api.COMMAND_QOS)
    rec = Recording()
    make_recorder(rig.node, rec)
    assert rig.spin_for(30.0, until=lambda: chunks.get_subscription_count() > 0
                        and arrays.get_subscription_count() > 0)
    before = rig.sim.source.counts["rejected_chunks"]
    chunks.publish(api.encode_voltage_chunk([1.0] * 10, True, sample_rate=1e5))
    assert rig.spin_for(30.0, until=lambda: rig.sim.source.counts["rejected_chunks"]
                        == before + 1)
    chunks.publish(api.encode_voltage_chunk([20.0] * 250, True))
    assert rig.spin_for(30.0, until=lambda: abs(rig.sim.source.output - 20.0) < 1e-9)
    arrays.publish(api.encode_chunk([40.0] * 250, final=True))
    assert rig.spin_for(30.0, until=lambda: abs(rig.sim.source.output - 40.0) < 1e-9)
