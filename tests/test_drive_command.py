"""Drive commands (inertial_slider_interfaces/DriveCommand): the rig and slider_sim.

The rig plays a command as the waveform's own analytic pieces, cut at the instants a
state is asked for. Independent checks: the offline ``simulate`` (one uncut piece per
rise, drop and delay) for the motion, the waveform's closed form (``Waveform.voltage``)
for the plate voltage, a second rig resumed from a saved state for the state file, and
the real node over DDS (domain 230) against the offline core.
"""

import math
import os

import numpy as np
import pytest

from inertial_slider_ros.physics.config import load_config
from inertial_slider_ros.physics.rig import R_V, R_XS, Rig, power_blocks
from inertial_slider_ros.physics.run import simulate
from inertial_slider_ros.physics.waveforms import Waveform, period_samples

HERE = os.path.dirname(os.path.abspath(__file__))
PAPER = os.path.join(HERE, "..", "config", "paper.yaml")
DOMAIN = 230                       # this file's ROS domain (230-232 are the RTPS limit)


@pytest.fixture(scope="module")
def config():
    """The paper's device and drive on the lumped plant."""
    return load_config(PAPER)


def _command(rig, wf, periods, continuous=False, start=None, amplitude=None):
    return rig.drive_command(wf.shape, wf.amplitude if amplitude is None else amplitude,
                             wf.rise_time, wf.drop_time, wf.delay_time, periods, continuous,
                             start)


def _run_ms(rig, ms):
    """Advance by ``ms`` milliseconds, states every millisecond (as the node asks)."""
    step = int(round(rig.sample_rate / 1000))
    return rig.advance_to(rig.samples_done + step * np.arange(1, ms + 1))


def _period_ends(rig, wf, periods):
    """Slider position at the end of each period (instants every ms and at period ends)."""
    per = int(round(wf.period * rig.sample_rate))
    ends = []
    for k in range(periods):
        inst = k * per + np.arange(1, 16) * 250
        inst = np.append(inst[inst < (k + 1) * per], (k + 1) * per)
        ends.append(rig.advance_to(inst)[-1, R_XS])
    return np.array(ends)


def test_commanded_periods_step_as_the_offline_core(config):
    """8 commanded periods, cut at 1 kHz instants: each period's step equals the offline
    simulate's (uncut pieces) within 5e-4, the integrator's own accuracy, and so does the
    250 kHz sample stream of the same drive (the sampled rise departs from the analytic
    one by ~3e-4 of the step)."""
    wf = config.waveform
    offline = simulate(config, 8)
    rig = Rig(config)
    assert _command(rig, wf, 8) is None
    ends = _period_ends(rig, wf, 8)
    steps = np.diff(np.concatenate(([0.0], ends)))
    err = np.max(np.abs(steps - offline.steps_m)) / offline.mean_step_m
    assert err < 5e-4
    stream = Rig(config, latency=0.0)
    stream.source.push_chunk(np.tile(period_samples(wf, stream.sample_rate), 8), final=True)
    sampled = np.diff(np.concatenate(([0.0], _period_ends(stream, wf, 8))))
    assert np.max(np.abs(sampled - offline.steps_m)) / offline.mean_step_m < 5e-4
    assert np.max(np.abs(sampled - steps)) > 0.0       # two paths, not one
    # counted periods over: the plate holds 0 V, the drive is done
    assert rig.command_mode == "" and rig.source.output == 0.0
    assert rig.source.mode == "setpoint"


def test_plate_voltage_is_the_waveform_closed_form(config):
    """The voltage column at every instant (1 ms apart, 5 periods, both directions)
    equals Waveform.voltage of the same drive to 1e-9 V: the pieces are the waveform."""
    for direction in (1, -1):
        wf = config.waveform
        rig = Rig(config)
        assert _command(rig, wf, 5 * direction) is None
        rows = _run_ms(rig, 74)
        want = Waveform(wf.shape, wf.amplitude, wf.rise_time, wf.drop_time, wf.delay_time,
                        direction).voltage(rows[:, 0])
        assert np.max(np.abs(rows[:, R_V] - want)) < 1e-9


def test_stop_and_replace_take_effect_at_the_end_of_the_running_period(config):
    """A continuous drive, then (mid-period) a half-amplitude command, then periods=0:
    each takes over at the next period end, so the voltage never jumps (closed form)."""
    wf = config.waveform
    rig = Rig(config)
    per = int(round(wf.period * rig.sample_rate))
    assert _command(rig, wf, 1, continuous=True) is None
    rig.advance_to([per + per // 3])                    # a third into period 2
    assert _command(rig, wf, 1, continuous=True, amplitude=150.0) is None
    rows = rig.advance_to(np.arange(per + per // 3 + 1, 3 * per + 1, 50))
    t = rows[:, 0]
    half = Waveform(wf.shape, 150.0, wf.rise_time, wf.drop_time, wf.delay_time)
    want = np.where(t <= 2 * wf.period + 1e-12, wf.voltage(t), half.voltage(t))
    assert np.max(np.abs(rows[:, R_V] - want)) < 1e-9
    rig.advance_to([3 * per + 100])
    assert _command(rig, wf, 0) is None                  # stop
    rows = rig.advance_to(np.arange(3 * per + 101, 5 * per, 50))
    t = rows[:, 0]
    want = np.where(t <= 4 * wf.period + 1e-12, half.voltage(t), 0.0)
    assert np.max(np.abs(rows[:, R_V] - want)) < 1e-9
    assert rig.command_mode == ""


def test_a_command_starts_at_its_stamp_and_ramps_from_a_held_voltage(config):
    """Held at 100 V, a command stamped 2 ms ahead: the plate holds until then, then
    ramps at the slew rate to the waveform's 0 V start; a stamp already past plays at
    once and is counted late."""
    wf = config.waveform
    rig = Rig(config, slew_rate=1e6)
    rig.source.set_setpoint(100.0)
    rig.advance_by(250)                                   # at 100 V (slewed at 1e6 V/s)
    start = rig.samples_done + 500
    assert _command(rig, wf, 1, start=start) is None
    assert rig.command_mode == "pending"
    rows = rig.advance_to(rig.samples_done + np.arange(1, 501))
    assert np.all(rows[:, R_V] == 100.0)
    ramp = int(math.ceil(100.0 / 1e6 * rig.sample_rate))   # 25 samples
    rows = rig.advance_to(start + np.arange(1, ramp + 1))
    assert rows[-1, R_V] == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.diff(rows[:, R_V]) < 0)
    assert rig.command_mode == "command" and rig.late_commands == 0
    assert _command(rig, wf, 1, start=0) is None
    assert rig.late_commands == 1


@pytest.mark.parametrize("field, value, words", [
    ("shape", "sine", "shape"), ("amplitude", float("nan"), "amplitude"),
    ("amplitude", 1e4, "amplitude"), ("rise_time", -1.0, "rise_time"),
    ("drop_time", 0.0, "drop_time"), ("delay_time", float("inf"), "delay_time"),
    ("periods", True, "periods")])
def test_bad_commands_are_refused_naming_the_field(config, field, value, words):
    """Each bad field gives one line naming it, and nothing plays."""
    wf = config.waveform
    args = {"shape": wf.shape, "amplitude": wf.amplitude, "rise_time": wf.rise_time,
            "drop_time": wf.drop_time, "delay_time": wf.delay_time, "periods": 3}
    args[field] = value
    rig = Rig(config)
    reason = rig.drive_command(**args)
    assert reason and words in reason and "\n" not in reason
    assert rig.command_mode == ""


def test_a_saved_command_resumes_where_it_was(config):
    """export_state mid-period, import into a fresh rig: both go on identically (the
    second rig is the independent reader of the saved numbers)."""
    wf = config.waveform
    a = Rig(config)
    assert _command(a, wf, -1, continuous=True) is None
    _run_ms(a, 23)
    saved = a.export_state()
    assert saved["drive"]["periods_left"] == -1
    b = Rig(config)
    b.import_state(saved)
    assert b.command_mode == "command"
    ra, rb = _run_ms(a, 40), _run_ms(b, 40)
    np.testing.assert_allclose(rb[:, 1:], ra[:, 1:], rtol=1e-12, atol=1e-18)
    assert ra[-1, R_XS] < -2e-7                          # it went on moving backwards


def test_a_saved_waiting_command_waits_again_after_the_import(config):
    """A command stamped 20 ms ahead, saved 10 ms before it starts, and one that waits
    for the running period's end, saved mid-period: a fresh rig importing each save goes
    on identically (it starts the command at the same sample), and a save that cannot
    be a waiting command is refused by field."""
    wf = config.waveform
    a = Rig(config)
    assert _command(a, wf, 2, start=a.samples_done + 5000) is None
    _run_ms(a, 10)
    saved = a.export_state()
    assert saved["pending_drive"]["start_in"] == 2500 and "drive" not in saved
    b = Rig(config)
    b.import_state(saved)
    assert b.command_mode == "pending"
    ra, rb = _run_ms(a, 40), _run_ms(b, 40)
    np.testing.assert_allclose(rb[:, 1:], ra[:, 1:], rtol=1e-12, atol=1e-18)
    assert ra[-1, R_XS] > 1e-7                           # the command did play
    c = Rig(config)
    assert _command(c, wf, 3) is None
    _run_ms(c, 5)
    assert _command(c, wf, -2) is None                   # waits for the period's end
    saved = c.export_state()
    assert saved["drive"]["periods_left"] == 3 and saved["pending_drive"]["start_in"] == 0
    d = Rig(config)
    d.import_state(saved)
    rc, rd = _run_ms(c, 45), _run_ms(d, 45)
    np.testing.assert_allclose(rd[:, 1:], rc[:, 1:], rtol=1e-12, atol=1e-18)
    assert rc[-1, R_XS] < rc[10, R_XS]                   # the replacing command reversed it
    for key, value in (("start_in", -1), ("shape", "wobble"), ("periods_left", "x")):
        bad = {**saved, "pending_drive": {**saved["pending_drive"], key: value}}
        with pytest.raises(ValueError, match="pending_drive"):
            Rig(config).import_state(bad)


def test_power_blocks_cover_the_count():
    """Blocks are powers of two, largest first, at most the limit, summing to the count."""
    for n in (1, 2, 3, 250, 3751, 12345):
        blocks = power_blocks(n, 4096)
        assert sum(blocks) == n
        assert all(b & (b - 1) == 0 and b <= 4096 for b in blocks)
        assert blocks == sorted(blocks, reverse=True)


# -- over DDS -------------------------------------------------------------------------------
rclpy = pytest.importorskip("rclpy")


@pytest.fixture()
def graph():
    """A probe node on this file's private domain."""
    from inertial_slider_ros.harness.recorder import Graph
    g = Graph("probe", domain_id=DOMAIN)
    yield g
    g.close()


def _drive_msg(wf, periods, continuous=False, frame=""):
    from inertial_slider_interfaces.msg import DriveCommand
    msg = DriveCommand(shape=wf.shape, amplitude=wf.amplitude, rise_time=wf.rise_time,
                       drop_time=wf.drop_time, delay_time=wf.delay_time, periods=periods,
                       continuous=continuous)
    msg.header.frame_id = frame
    return msg


@pytest.mark.ros
def test_node_plays_a_command_as_the_offline_core(graph, config, tmp_path):
    """piezo/drive_command to slider_sim over DDS: -5 periods move the slider by the
    offline simulate's five reverse periods (within 5e-4), then it holds 0 V;
    a second node's command is refused while the first one's continuous drive plays;
    a malformed one is counted; the state file resumes that drive in a new node."""
    from inertial_slider_interfaces.msg import DriveCommand
    from rclpy.parameter import Parameter

    from inertial_slider_ros.nodes import interface as api
    from inertial_slider_ros.nodes.slider_sim import SliderSim
    wf = config.waveform
    state = str(tmp_path / "slider_state.yaml")
    params = [Parameter("config_file", value=os.path.abspath(PAPER)),
              Parameter("state_file", value=state)]
    sim = graph.add(SliderSim(context=graph.context, parameter_overrides=params))
    pub = graph.node.create_publisher(DriveCommand, api.TOPIC_DRIVE_COMMAND,
                                      api.COMMAND_QOS)
    assert graph.spin_for(30.0, until=lambda: pub.get_subscription_count() > 0)
    pub.publish(_drive_msg(wf, -5, frame="piezo"))
    assert graph.spin_for(30.0, until=lambda: sim.rig.command_mode == "command")
    assert graph.spin_for(120.0, until=lambda: sim.rig.command_mode == "")
    reverse = simulate(config.with_waveform(direction=-1), 5)
    moved = sim.sim.snapshot()["x_s"]
    assert abs(moved / reverse.final_position_m - 1.0) < 5e-4
    assert sim.source.output == 0.0 and sim.source.mode == "setpoint"

    pub.publish(_drive_msg(wf, 1, continuous=True))
    assert graph.spin_for(30.0, until=lambda: sim.rig.command_mode == "command")
    other = graph.add(rclpy.create_node("intruder", context=graph.context))
    intruder = other.create_publisher(DriveCommand, api.TOPIC_DRIVE_COMMAND,
                                      api.COMMAND_QOS)
    assert graph.spin_for(30.0, until=lambda: intruder.get_subscription_count() > 0)
    intruder.publish(_drive_msg(wf, -3))
    assert graph.spin_for(30.0, until=lambda: sim.refused_drivers >= 1)
    bad = _drive_msg(wf, 2)
    bad.rise_time = float("nan")
    pub.publish(bad)
    assert graph.spin_for(30.0, until=lambda: sim.channels[0].rejected_commands == 1)
    assert sim.rig.program.waveform.direction == 1          # still the continuous drive

    sim.save_state()
    again = SliderSim(context=graph.context, parameter_overrides=params)
    try:
        assert again.rig.command_mode == "command"
        assert again.sim.snapshot()["x_s"] == pytest.approx(sim.sim.snapshot()["x_s"],
                                                            abs=1e-15)
    finally:
        again.destroy_node()


@pytest.mark.ros
def test_joint_state_rate_thins_the_joint_states_not_the_monitor(graph):
    """joint_state_rate 100 Hz with publish_rate 1 kHz (plant time on /clock): joint
    states come every 10 ms of plant time, exactly on the 10 ms grid, while the monitor
    keeps every 1 ms row (the two topics read independently)."""
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from inertial_slider_ros.nodes import interface as api
    from inertial_slider_ros.nodes.slider_sim import SliderSim
    graph.add(SliderSim(context=graph.context, parameter_overrides=[
        Parameter("config_file", value=os.path.abspath(PAPER)),
        Parameter("joint_state_rate", value=100.0), Parameter("publish_clock", value=True)]))
    joints, rows = [], []
    graph.node.create_subscription(JointState, api.TOPIC_JOINT_STATES,
                                   lambda m: joints.append(api.stamp_seconds(m.header.stamp)),
                                   api.RECORDER_QOS)
    graph.node.create_subscription(Float64MultiArray, api.TOPIC_MONITOR,
                                   lambda m: rows.extend(api.decode_monitor(m)[:, 0]),
                                   api.RECORDER_QOS)
    assert graph.spin_for(60.0, until=lambda: len(joints) >= 30)
    t_j, t_m = np.array(joints), np.array(rows)
    assert np.allclose(np.diff(t_j), 0.01, atol=1e-9)
    assert np.allclose(t_j * 100.0, np.round(t_j * 100.0), atol=1e-6)
    assert np.allclose(np.diff(t_m), 0.001, atol=1e-9)
    # over the span both topics cover (their subscriptions match at different moments)
    lo, hi = max(t_j[0], t_m[0]), min(t_j[-1], t_m[-1])
    n_j = np.count_nonzero((t_j >= lo - 1e-9) & (t_j <= hi + 1e-9))
    n_m = np.count_nonzero((t_m >= lo - 1e-9) & (t_m <= hi + 1e-9))
    assert n_j >= 20 and abs(n_m - 10 * (hi - lo) * 100.0 - 1) < 1.5
