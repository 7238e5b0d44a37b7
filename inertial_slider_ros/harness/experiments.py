"""Experiments through real node processes, recorded from this one (demo, tests, benchmarks).

:func:`run_topic_experiment` runs ``slider_sim`` and ``waveform_generator`` and records
them; :func:`run_closed_loop_over_topics` sends targets to ``slider_sim`` and
``position_controller``, :func:`run_moves_over_action` sends them as ``move_to`` goals;
:func:`record_topics` records a running experiment. Comparison with the offline core is
the caller's.
"""

import math
import time

import numpy as np
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from ..nodes import interface as api
from .processes import ros_environment, start_nodes, stop_nodes
from .recorder import Graph, Recording, diagnostics_callback


#: Node arguments for lock step: slider_sim's plant time waits for its stream and runs on
#: /clock, waveform_generator paces itself by that clock. The physics is then the same
#: whatever the machine's load (tests use it; the demo runs in real time).
LOCKSTEP_SIM_ARGS = ("-p", "underrun:=wait", "-p", "wait_timeout:=60.0",
                     "-p", "publish_clock:=true")
LOCKSTEP_GEN_ARGS = ("-p", "use_sim_time:=true")


def bag_topics():
    """The topics :func:`run_topic_experiment` writes to a bag, with their QoS."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    return [(api.TOPIC_JOINT_STATES, JointState, api.RECORDER_QOS),
            (api.TOPIC_DIAGNOSTICS, DiagnosticArray, 100),
            (api.TOPIC_MONITOR, Float64MultiArray, api.RECORDER_QOS)]


def run_topic_experiment(duration, domain_id, sim_args=(), gen_args=(), log_dir=None,
                         progress=None, plant_time=False, timeout=300.0, bag=None):
    """Start both nodes, record ``duration`` s after the first state arrives, stop them.

    ``duration`` is wall time, or plant time (the states' stamps) with ``plant_time``,
    within ``timeout`` wall seconds. ``bag``: also write the topics of :func:`bag_topics`
    to this rosbag2 MCAP file. Returns (recording, [(exit code, stop seconds)] for
    slider_sim and waveform_generator).
    """
    from .bag import BagRecorder, BagWriter
    env = ros_environment(domain_id)
    recording = Recording()
    procs = start_nodes(env, sim_args, gen_args, log_dir)
    graph = Graph("experiment_recorder", recording, domain_id)
    writer = BagWriter(bag) if bag else None
    bag_recorder = BagRecorder(graph.node, writer, bag_topics()) if writer else None
    try:
        start = time.monotonic()
        first = None
        while time.monotonic() - start < (timeout if plant_time else duration + 60.0):
            graph.spin_for(0.05)
            if first is None and recording.states:
                first = recording.states[0][0] if plant_time else time.monotonic()
            if first is not None:
                now = recording.latest_stamp() if plant_time else time.monotonic()
                if progress:
                    progress(min((now - first) / duration, 1.0))
                if now - first >= duration:
                    break
            if any(p.poll() is not None for p in procs):
                break
    finally:
        stopped = stop_nodes(procs)
        if bag_recorder is not None:
            graph.spin_for(0.2)             # what is still in flight
            bag_recorder.destroy()
            writer.close()
        graph.close()
    return recording, stopped


def run_closed_loop_over_topics(targets, domain_id, hold_time=0.3, sim_args=(),
                                ctrl_args=(), log_dir=None, move_timeout=120.0,
                                progress=None, reset_between=False):
    """Closed-loop moves through real nodes: slider_sim and position_controller processes.

    Publishes each target on ``slider/target`` once the previous move has ended (on
    target or failed, then ``hold_time`` s) and records everything. A target the
    controller refuses is reported as refused (seen in its diagnostics). With
    ``reset_between`` every move starts from rest at zero (service slider/reset).
    Returns (list of move dicts, Recording, [(exit code, stop s)] of the two processes).
    """
    env = ros_environment(domain_id)
    recording = Recording()
    procs = start_nodes(env, sim_args, ctrl_args, log_dir, second="position_controller")
    graph = Graph("closed_loop_experiment", recording, domain_id)
    pub = graph.node.create_publisher(Float64, api.TOPIC_TARGET,
                                      QoSProfile(depth=10,
                                                 reliability=ReliabilityPolicy.RELIABLE))
    moves = []

    def refused_count():
        last = recording.controller[-1] if recording.controller else {}
        return int(last.get("refused_targets", 0))

    try:
        # ready: states flow, and the controller has a measurement and hears targets
        ready = graph.spin_for(60.0, lambda: (
            recording.states and recording.modes and recording.controller
            and recording.controller[-1].get("measured_position_m")
            and pub.get_subscription_count() > 0))
        if not ready or any(p.poll() is not None for p in procs):
            raise RuntimeError("slider_sim or position_controller did not come up "
                               f"(logs in {log_dir})" if log_dir else
                               "slider_sim or position_controller did not come up")
        reset = graph.node.create_client(Trigger, api.SERVICE_RESET)
        cancel = graph.node.create_client(Trigger, api.SERVICE_CANCEL)
        for i, target in enumerate(targets):
            if reset_between:
                # the controller holds its last target against disturbances: cancel first
                for client in (cancel, reset):
                    if not client.wait_for_service(timeout_sec=10.0):
                        raise RuntimeError(f"{client.srv_name} is not available")
                    future = client.call_async(Trigger.Request())
                    graph.spin_for(10.0, future.done)
                n_diag = len(recording.controller)
                # at rest at zero, and the controller has seen it (states queued before
                # the reset must not start the next move)
                graph.spin_for(10.0, lambda: any(
                    abs(float(d.get("measured_position_m") or "nan")) < 1e-12
                    for d in recording.controller[n_diag:]))
            n_modes, n_refused = len(recording.modes), refused_count()
            t_pub = recording.latest_stamp()
            pub.publish(Float64(data=float(target)))

            def ended():
                new = [m for _, m in recording.modes[n_modes:]]
                return any(m in ("on_target", "failed") for m in new) \
                    or refused_count() > n_refused

            graph.spin_for(move_timeout + 5.0, ended)
            new = recording.modes[n_modes:]
            done = next(((t, m) for t, m in new if m in ("on_target", "failed")), None)
            if done is None:
                moves.append({"target": float(target), "state": "refused" if
                              refused_count() > n_refused else "timeout",
                              "reason": (recording.controller[-1].get("last_refusal", "")
                                         if recording.controller else "")})
                continue
            graph.spin_for(hold_time)

            def this_move():
                # the controller's newest report on this target, once it has settled
                # (or failed): it carries the steps and the settling time
                for d in reversed(recording.controller):
                    try:
                        same = math.isclose(float(d.get("target_m") or "nan"), target,
                                            rel_tol=1e-6, abs_tol=1e-15)
                    except ValueError:
                        same = False
                    if same and (d.get("settling_time_s") or d.get("failure")):
                        return d
                return None

            graph.spin_for(5.0, lambda: this_move() is not None)
            data = recording.array()
            tail = data[data[:, 0] >= data[-1, 0] - 0.05]
            x = float(np.mean(tail[:, 1]))
            diag = this_move() or {}
            moves.append({"target": float(target), "state": done[1],
                          "final_position": x, "final_error": float(target) - x,
                          "settling_time": done[0] - t_pub, "start_time": t_pub,
                          "steps": int(diag.get("steps", 0)),
                          "fine_moves": int(diag.get("fine_moves", 0)),
                          "controller_settling_time": float(diag.get("settling_time_s")
                                                            or "nan"),
                          "reason": diag.get("failure", "")})
            if progress:
                progress(i + 1, len(targets))
    finally:
        stopped = stop_nodes(procs)
        graph.close()
    return moves, recording, stopped


def _light_recorder(node, recording):
    """Attach a recorder without joint states: positions from slider/monitor.

    One monitor message per slider_sim update, so that a run far faster than real time
    does not flood this process.

    ``recording.states`` gets (stamp, x_s, x_a, nan, nan, wall) rows from the monitor.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64MultiArray, String

    def on_monitor(msg):
        try:
            rows = api.decode_monitor(msg)
        except ValueError:
            return
        wall = time.monotonic()
        recording.voltages.append((rows[-1, api.M_STAMP], rows[-1, api.M_VOLTAGE]))
        recording.states.append((rows[-1, api.M_STAMP], rows[-1, api.M_SLIDER],
                                 rows[-1, api.M_PIEZO], math.nan, math.nan, wall))

    on_diag = diagnostics_callback(recording)

    node.create_subscription(Float64MultiArray, api.TOPIC_MONITOR, on_monitor,
                             api.RECORDER_QOS)
    node.create_subscription(DiagnosticArray, api.TOPIC_DIAGNOSTICS, on_diag, 100)
    node.create_subscription(String, api.TOPIC_CONTROLLER_STATE, lambda m: recording.modes
                             .append((recording.latest_stamp(), m.data)), api.LATCHED_QOS)


def run_moves_over_action(targets, domain_id, sim_args=(), ctrl_args=(), log_dir=None,
                          move_timeout=120.0, sim_command=None, progress=None):
    """Closed-loop moves through real nodes, each a ``move_to`` goal (MoveTo action).

    Starts slider_sim (or ``sim_command``) and position_controller, sends the targets in
    turn, each once the previous goal has its result, and records slider/monitor (not the
    joint states: light enough for runs far faster than real time), and after the last
    result waits (up to 5 s) for slider_sim's next /diagnostics. Returns (list of
    result dicts: target, accepted, outcome, position, error, settling_time, steps,
    feedback count, wall_s; the Recording; [(exit code, stop s)] of the two processes).
    """
    from rclpy.action import ActionClient
    from inertial_slider_interfaces.action import MoveTo
    env = ros_environment(domain_id)
    recording = Recording()
    procs = start_nodes(env, sim_args, ctrl_args, log_dir, second="position_controller",
                        sim_command=sim_command)
    graph = Graph("move_to_experiment", None, domain_id)
    _light_recorder(graph.node, recording)
    client = ActionClient(graph.node, MoveTo, api.ACTION_MOVE_TO)
    results = []
    try:
        ready = graph.spin_for(60.0, lambda: (
            recording.states and recording.controller
            and recording.controller[-1].get("measured_position_m")
            and client.server_is_ready()))
        if not ready or any(p.poll() is not None for p in procs):
            raise RuntimeError("slider_sim or position_controller did not come up"
                               + (f" (logs in {log_dir})" if log_dir else ""))
        for i, target in enumerate(targets):
            feedback = []
            wall0, plant0 = time.monotonic(), recording.latest_stamp()
            sent = client.send_goal_async(MoveTo.Goal(target=float(target)),
                                          feedback_callback=feedback.append)
            graph.spin_for(30.0, sent.done)
            handle = sent.result() if sent.done() else None
            entry = {"target": float(target), "accepted": bool(handle and handle.accepted)}
            if entry["accepted"]:
                got = handle.get_result_async()
                graph.spin_for(move_timeout + 30.0, got.done)
                if got.done():
                    r = got.result().result
                    entry.update(outcome=r.outcome, position=r.position, error=r.error,
                                 settling_time=r.settling_time, steps=int(r.steps))
                else:
                    entry["outcome"] = "no result"
            entry.update(feedback=len(feedback), wall_s=time.monotonic() - wall0,
                         plant_s=recording.latest_stamp() - plant0)
            results.append(entry)
            if progress:
                progress(i + 1, len(targets))
        # slider_sim's counters as of after the last move: its next /diagnostics (at 20x
        # the moves can take less wall time than its 2 Hz period)
        seen = len(recording.diagnostics)
        graph.spin_for(5.0, lambda: len(recording.diagnostics) > seen)
    finally:
        stopped = stop_nodes(procs)
        client.destroy()
        graph.close()
    return results, recording, stopped


def record_topics(duration, domain_id=None, wait=60.0, recording=None, bag=None):
    """Record the topics of a running experiment for ``duration`` s from the first state.

    Waits up to ``wait`` s for the first message on slider/joint_states (a simulator that
    is still starting), then records ``duration`` s of wall-clock time into
    ``recording`` (a new :class:`Recording` if None), which it returns; with ``bag``, the
    topics of :func:`bag_topics` (and the controller's) also go to that MCAP file.
    """
    from .bag import BagRecorder, BagWriter
    recording = Recording() if recording is None else recording
    graph = Graph("experiment_recorder", recording, domain_id)
    writer = BagWriter(bag) if bag else None
    bag_recorder = None
    if writer is not None:
        from std_msgs.msg import String
        topics = bag_topics() + [(api.TOPIC_ACTIVE_TARGET, Float64, api.LATCHED_QOS),
                                 (api.TOPIC_CONTROLLER_STATE, String, api.LATCHED_QOS)]
        bag_recorder = BagRecorder(graph.node, writer, topics)
    try:
        if graph.spin_for(wait, lambda: bool(recording.states)):
            graph.spin_for(duration)
    finally:
        if bag_recorder is not None:
            bag_recorder.destroy()
            writer.close()
        graph.close()
    return recording
