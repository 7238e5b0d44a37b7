"""position_controller with slider_sim over real DDS, against the offline closed loop.

Installed executables in their own processes, each test on its own ROS_DOMAIN_ID with
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST. Agreement with the offline core is the check;
no timed assertions (times are compared as ratios with generous bands).
"""

import math
import os
import subprocess

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from inertial_slider_ros.control.closed_loop import run_closed_loop  # noqa: E402
from inertial_slider_ros.control.controller import ControllerSettings  # noqa: E402
from inertial_slider_ros.harness.experiments import (LOCKSTEP_SIM_ARGS,  # noqa: E402
                                                     run_closed_loop_over_topics)
from inertial_slider_ros.harness.processes import (executable, ros_environment,  # noqa: E402
                                                   start_nodes, stop_nodes)
from inertial_slider_ros.harness.recorder import Graph, Recording  # noqa: E402
from inertial_slider_ros.physics.config import default_config_path, load_config  # noqa: E402
from inertial_slider_ros.physics.run import simulate  # noqa: E402
from inertial_slider_ros.control.recording import read_recording, write_recording  # noqa: E402

from conftest import CONFIG  # noqa: E402

pytestmark = pytest.mark.ros
# fixed blocks per test file (test_ros_control 10-19, test_action 30-39, test_ros 100-129,
# test_ros_drivers 51-53 (benchmarks/node_cpu.py 54-58), test_properties 160,
# test_trust 140-149, test_bag 190-199, test_interfaces 200-229, test_realism_ros 40,
# benchmarks/stage_targets.py 60-69, test_drive_command 230, test_stage_ros 231-232;
# Fast DDS maps no domain above 232 to ports): no two tests share one
_BASE_DOMAIN = 10
FAST_DIAG = ["-p", "diagnostics_rate:=10.0"]


def _no_traceback(folder, names=("slider_sim", "position_controller")):
    for name in names:
        log = (folder / f"{name}.log").read_text()
        assert "Traceback" not in log, log


def test_closed_loop_over_dds_agrees_with_the_offline_core(tmp_path):
    """+10 um then -3.217 um and 50 nm through the real nodes: on target, within the
    tolerance, with the offline closed loop's step counts (+-2) and settling times
    (within 50 %); NaN, inf and a target beyond the travel are refused with a reason
    and the next target is reached. The recording reads back with every column."""
    targets = [10e-6, -3.217e-6, math.nan, math.inf, 1.0, 50e-9]
    moves, rec, stopped = run_closed_loop_over_topics(
        targets, _BASE_DOMAIN, sim_args=LOCKSTEP_SIM_ARGS, ctrl_args=FAST_DIAG,
        log_dir=str(tmp_path))
    config = load_config(default_config_path())
    tol = ControllerSettings.for_config(config).tolerance
    # the node's controller steps with drive commands (output command; as samples to a
    # slider_sim that does not take commands): the offline loop runs the same core
    offline, _ = run_closed_loop(config, [t for t in targets if math.isfinite(t)
                                          and abs(t) < 1e-3], hold_time=0.3,
                                 parametric=True)
    good = [m for m in moves if m["state"] != "refused"]
    assert [m["state"] for m in moves] == ["on_target", "on_target", "refused", "refused",
                                           "refused", "on_target"], moves
    assert all(m["reason"] for m in moves if m["state"] == "refused")
    assert "travel" in moves[4]["reason"]
    for topic, core in zip(good, offline):
        assert abs(topic["final_error"]) <= 2 * tol, topic
        assert abs(topic["steps"] - core.steps) <= 2, (topic, core)
        assert 0.5 < topic["controller_settling_time"] / core.settling_time < 1.5
    assert [code for code, _ in stopped] == [0, 0]
    _no_traceback(tmp_path)
    diag = rec.last_diagnostics()
    assert int(diag["underruns"]) == 0 and int(diag["rejected_inputs"]) == 0
    path = write_recording(str(tmp_path / "run.csv"), rec.rows(),
                           {"tolerance_m": tol, "origin_stamp_s": rec.origin()})
    cols, _ = read_recording(path)
    assert cols["t_s"][0] == 0.0 and np.all(np.diff(cols["t_s"]) > 0)
    assert np.median(np.diff(cols["t_s"])) == pytest.approx(1e-3, rel=1e-3)   # 1 kHz
    assert np.isfinite(cols["voltage_V"]).all() and np.nanmax(np.abs(cols["voltage_V"])) > 100
    assert np.nanmax(cols["target_m"]) == pytest.approx(10e-6)
    assert {1, 2, 3} <= set(cols["controller_state"].astype(int))


def test_end_stop_makes_an_unreachable_target_fail(tmp_path):
    """slider_sim with end stops at +-2 um: a target at 5 um (inside the controller's
    travel) fails with a reason instead of stepping for ever; slider_sim reports the end
    stop in /diagnostics; the next target is reached."""
    text = open(os.path.join(CONFIG, "paper.yaml")).read()
    text = text.replace("  preload: 0.0\n", "  preload: 0.0\n  travel: 4.0e-6\n")
    cfg = tmp_path / "short_travel.yaml"
    cfg.write_text(text)
    moves, rec, stopped = run_closed_loop_over_topics(
        [5e-6, 1e-6], _BASE_DOMAIN + 1,
        sim_args=[*LOCKSTEP_SIM_ARGS, "-p", f"config_file:={cfg}"],
        ctrl_args=FAST_DIAG + ["-p", f"config_file:={cfg}", "-p", "travel_max:=1.0e-3"],
        log_dir=str(tmp_path))
    assert moves[0]["state"] == "failed" and "no progress" in moves[0]["reason"]
    assert moves[0]["final_position"] == pytest.approx(2e-6, abs=0.1e-6)
    assert moves[1]["state"] == "on_target"
    assert any(d.get("end_stop") == "upper" for d in rec.diagnostics)
    assert max(int(d["end_stop_contact_steps"]) for d in rec.diagnostics) > 0
    assert [code for code, _ in stopped] == [0, 0]
    _no_traceback(tmp_path)


def test_open_loop_steps_and_the_record_command(tmp_path):
    """Vendor-style open loop: -20 steps on position_controller/steps move 20 offline
    steps back; `inertial-slider record` running beside it writes a CSV that holds them."""
    from std_msgs.msg import Int64
    domain = _BASE_DOMAIN + 2
    env = ros_environment(domain)
    procs = start_nodes(env, LOCKSTEP_SIM_ARGS, FAST_DIAG, str(tmp_path),
                        second="position_controller")
    out = tmp_path / "open_loop.csv"
    recorder = subprocess.Popen([executable("inertial-slider"), "record", str(out),
                                 "--duration", "6", "--domain-id", str(domain)], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rec = Recording()
    graph = Graph("probe", rec, domain)
    try:
        pub = graph.node.create_publisher(Int64, "position_controller/steps", 10)
        assert graph.spin_for(60.0, lambda: rec.states and rec.modes
                              and pub.get_subscription_count() > 0)
        pub.publish(Int64(data=-20))           # runs from the controller's first measurement
        assert graph.spin_for(10.0, lambda: any(m == "stepping" for _, m in rec.modes))
        assert graph.spin_for(10.0, lambda: rec.modes[-1][1] == "idle")
        graph.spin_for(0.2)
        x = rec.states[-1][1]
    finally:
        graph.close()
        recorder_out = recorder.communicate(timeout=60)[0]
        stopped = stop_nodes(procs)
    step = simulate(load_config(default_config_path()).with_waveform(direction=-1),
                    20).final_position_m
    assert x == pytest.approx(step, rel=0.01)
    assert recorder.returncode == 0, recorder_out
    cols, meta = read_recording(str(out))
    assert meta["source"] == "inertial-slider record"
    assert cols["slider_position_m"].min() == pytest.approx(step, rel=0.02)
    assert np.nanmin(cols["voltage_V"]) < -250
    assert [code for code, _ in stopped] == [0, 0]
    _no_traceback(tmp_path)


def test_controller_refuses_invalid_parameter_updates():
    """Invalid run-time updates are refused with a reason and counted; valid ones apply."""
    from rclpy.parameter import Parameter
    from inertial_slider_ros.nodes.position_controller import PositionControllerNode
    os.environ["ROS_DOMAIN_ID"] = str(_BASE_DOMAIN + 3)
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = PositionControllerNode(context=context)
        bad = [("tolerance", -1.0), ("shape", "sine"), ("step_frequency", float("nan")),
               ("travel_min", 0.5), ("sample_rate", 1e5), ("fine_gain", "high")]
        results = [node.set_parameters([Parameter(n, value=v)])[0] for n, v in bad]
        assert not any(r.successful for r in results)
        assert all(r.reason for r in results)
        assert node.rejected_params == len(bad)
        assert node.set_parameters([Parameter("tolerance", value=2e-9)])[0].successful
        assert node.ctrl.settings.tolerance == 2e-9
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_bad_start_up_parameter_is_one_line():
    """position_controller started with an out-of-range parameter exits 2 with one line."""
    env = ros_environment(_BASE_DOMAIN + 4)
    proc = subprocess.run([executable("position_controller"), "--ros-args", "-p",
                           "tolerance:=-1.0"], env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stdout + proc.stderr
    assert "tolerance" in proc.stdout


def test_closed_loop_faster_than_real_time(tmp_path):
    """slider_sim at time_scale 3 on /clock (publish_clock): the controller works in the
    stamps' plant time, so the moves end on target with the offline loop's steps (+-2)."""
    paper = os.path.join(CONFIG, "paper.yaml")
    moves, rec, stopped = run_closed_loop_over_topics(
        [10e-6, -3.217e-6], _BASE_DOMAIN + 5,
        sim_args=[*LOCKSTEP_SIM_ARGS, "-p", "time_scale:=3.0",
                  "-p", f"config_file:={paper}"],
        ctrl_args=FAST_DIAG + ["-p", f"config_file:={paper}"], log_dir=str(tmp_path))
    offline, _ = run_closed_loop(load_config(paper), [10e-6, -3.217e-6], hold_time=0.3,
                                 parametric=True)
    stamps = np.array([s[0] for s in rec.states])
    assert stamps[0] < 120.0                        # plant time from zero, not the epoch
    for topic, core in zip(moves, offline):
        assert topic["state"] == "on_target", topic
        assert abs(topic["final_error"]) <= 2e-9
        assert abs(topic["steps"] - core.steps) <= 2, (topic, core)
    assert [code for code, _ in stopped] == [0, 0]


def test_example_client_moves_the_slider(tmp_path):
    """examples/move_client.py, the action client a user's own node follows, against the
    real nodes: two moves on target with feedback; a goal beyond the travel is rejected,
    exit status 1."""
    import sys
    domain = _BASE_DOMAIN + 6
    env = ros_environment(domain)
    procs = start_nodes(env, (), (), str(tmp_path), second="position_controller")
    client = os.path.join(os.path.dirname(CONFIG), "examples", "move_client.py")
    try:
        good = subprocess.run([sys.executable, client, "2e-6", "-1e-6"], env=env,
                              capture_output=True, text=True, timeout=180)
        bad = subprocess.run([sys.executable, client, "1.0"], env=env,
                             capture_output=True, text=True, timeout=180)
    finally:
        stopped = stop_nodes(procs)
    assert good.returncode == 0, good.stdout + good.stderr
    assert good.stdout.count("on_target") == 2
    assert " 0 feedback" not in good.stdout and "feedback messages" in good.stdout
    assert bad.returncode == 1 and "rejected" in bad.stdout
    logs = "".join(open(tmp_path / f"{name}.log").read()[-4000:]
                   for name in ("slider_sim", "position_controller"))
    assert [code for code, _ in stopped] == [0, 0], (stopped, logs)
