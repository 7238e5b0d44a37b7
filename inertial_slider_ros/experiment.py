"""Run the two nodes as real processes and record them from this one (demo and tests).

``run_topic_experiment`` starts ``slider_sim`` and ``waveform_generator`` (the installed
console scripts) on a private ROS domain restricted to this machine, records
``slider/joint_states`` and ``/diagnostics`` for a while, stops both with SIGINT and
reports the steps seen over DDS next to nothing but raw data; comparison with the offline
core is the caller's.
"""

import math
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np

from .analysis import steps_from_positions


def ros_environment(domain_id):
    """Environment for a private, machine-local ROS graph."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(int(domain_id))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def executable(name):
    """Path of an installed console script: next to this Python first, then PATH."""
    here = os.path.join(os.path.dirname(sys.executable), name)
    if os.path.exists(here):
        return here
    found = shutil.which(name)
    if not found:
        raise FileNotFoundError(f"{name} is not installed (pip install -e .[ros])")
    return found


class Recording:
    """What a recorder node saw: joint states, voltages, targets, controller states."""

    def __init__(self):
        """Empty recording."""
        self.states = []        # (stamp s, x_s, x_a, v_s, effort on slider, wall s)
        self.diagnostics = []   # dicts of the slider_sim status values
        self.controller = []    # dicts of the position_controller status values
        self.voltages = []      # (stamp s, V) from slider/monitor
        self.targets = []       # (latest stamp when it arrived, accepted target m)
        self.modes = []         # (latest stamp when it arrived, controller state)

    def latest_stamp(self):
        """Stamp of the newest joint state (s), -inf before the first."""
        return self.states[-1][0] if self.states else -float("inf")

    def origin(self):
        """Stamp of the first joint state (s): the recording's t_s = stamp - origin."""
        return self.states[0][0] if self.states else 0.0

    def rows(self):
        """The recording as rows of :data:`inertial_slider_ros.recording.COLUMNS`.

        Time counts from the first joint state (:meth:`origin`). Voltages are matched to
        the state stamps; targets and controller states hold from the joint-state stamp
        at which they arrived.
        """
        from .control import STATES
        data = self.array()
        if data.size == 0:
            return np.empty((0, 6))
        t = data[:, 0]
        out = np.full((t.size, 6), np.nan)
        out[:, 0], out[:, 1], out[:, 2] = t - self.origin(), data[:, 1], data[:, 2]
        if self.voltages:
            v = np.array(self.voltages)
            order = np.argsort(v[:, 0], kind="stable")
            out[:, 3] = np.interp(t, v[order, 0], v[order, 1])
        for col, events, code in ((4, self.targets, float),
                                  (5, self.modes, lambda s: float(STATES.index(s))
                                   if s in STATES else -1.0)):
            if not events:
                if col == 5:
                    out[:, 5] = -1.0
                continue
            stamps = np.array([e[0] for e in events])
            values = np.array([code(e[1]) for e in events])
            idx = np.searchsorted(stamps, t, side="right") - 1
            out[:, col] = np.where(idx >= 0, values[np.maximum(idx, 0)],
                                   np.nan if col == 4 else -1.0)
        return out

    def array(self):
        """Joint states as an (n, 6) array."""
        return np.array(self.states).reshape(-1, 6)

    def steps(self, skip_s=0.0):
        """Steps per period after the first ``skip_s`` seconds of plant time."""
        data = self.array()
        if data.size == 0:
            return np.empty(0)
        keep = data[:, 0] >= data[0, 0] + skip_s
        return steps_from_positions(data[keep, 1], data[keep, 2])

    def last_diagnostics(self):
        """The newest slider_sim status values (empty dict if none)."""
        return self.diagnostics[-1] if self.diagnostics else {}


def make_recorder(node, recording):
    """Attach recording subscriptions to an rclpy node."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, Float64MultiArray, String

    def on_state(msg):
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        recording.states.append((stamp, msg.position[0], msg.position[1], msg.velocity[0],
                                 msg.effort[0], time.monotonic()))

    def on_diag(msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name.startswith("slider_sim"):
                recording.diagnostics.append(values)
            elif status.name.startswith("position_controller"):
                recording.controller.append(values)

    def on_monitor(msg):
        rows = np.asarray(msg.data, dtype=float).reshape(-1, 4)
        recording.voltages.extend(map(tuple, rows[:, :2]))

    def on_target(msg):
        recording.targets.append((recording.latest_stamp(), float(msg.data)))

    def on_mode(msg):
        recording.modes.append((recording.latest_stamp(), msg.data))

    deep = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(JointState, "slider/joint_states", on_state, deep)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100)
    node.create_subscription(Float64MultiArray, "slider/monitor", on_monitor, deep)
    node.create_subscription(Float64, "position_controller/active_target", on_target, latched)
    node.create_subscription(String, "position_controller/state", on_mode, latched)


def start_nodes(env, sim_args=(), gen_args=(), log_dir=None, second="waveform_generator"):
    """Start slider_sim and ``second`` (waveform_generator); returns the Popen objects."""
    procs = []
    for name, extra in (("slider_sim", sim_args), (second, gen_args)):
        cmd = [executable(name)]
        if extra:
            cmd += ["--ros-args", *extra]
        out = (open(os.path.join(log_dir, f"{name}.log"), "w") if log_dir
               else subprocess.DEVNULL)
        procs.append(subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT))
    return procs


def stop_nodes(procs, timeout=5.0):
    """SIGINT each process; returns [(exit code, seconds to exit)]."""
    t0 = time.monotonic()
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    result = []
    for p in procs:
        try:
            code = p.wait(timeout=max(0.1, timeout - (time.monotonic() - t0)))
        except subprocess.TimeoutExpired:
            p.kill()
            code = p.wait()
        result.append((code, time.monotonic() - t0))
    return result


def run_topic_experiment(duration, domain_id, sim_args=(), gen_args=(), log_dir=None,
                         progress=None):
    """Start both nodes, record ``duration`` s after the first state arrives, stop them.

    Returns (recording, [(exit code, stop seconds)] for slider_sim and waveform_generator).
    """
    import rclpy
    env = ros_environment(domain_id)
    os.environ["ROS_DOMAIN_ID"] = env["ROS_DOMAIN_ID"]
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    recording = Recording()
    procs = start_nodes(env, sim_args, gen_args, log_dir)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("experiment_recorder", context=context)
    make_recorder(node, recording)
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        start = time.monotonic()
        first = None
        while time.monotonic() - start < duration + 60.0:
            executor.spin_once(timeout_sec=0.05)
            if first is None and recording.states:
                first = time.monotonic()
            if first is not None:
                elapsed = time.monotonic() - first
                if progress:
                    progress(min(elapsed / duration, 1.0))
                if elapsed >= duration:
                    break
            if any(p.poll() is not None for p in procs):
                break
    finally:
        stopped = stop_nodes(procs)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return recording, stopped


class _Graph:
    """An in-process rclpy node on its own context, with a recorder attached."""

    def __init__(self, name, recording, domain_id=None):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        if domain_id is not None:
            os.environ["ROS_DOMAIN_ID"] = str(int(domain_id))
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        make_recorder(self.node, recording)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds, until=None):
        """Spin for up to ``seconds``; stop early when ``until()`` is true."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
            if until is not None and until():
                return True
        return False

    def close(self):
        import rclpy
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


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
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger

    env = ros_environment(domain_id)
    recording = Recording()
    procs = start_nodes(env, sim_args, ctrl_args, log_dir, second="position_controller")
    graph = _Graph("closed_loop_experiment", recording, domain_id)
    pub = graph.node.create_publisher(Float64, "slider/target",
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
        reset = graph.node.create_client(Trigger, "slider/reset")
        cancel = graph.node.create_client(Trigger, "position_controller/cancel")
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


def record_topics(duration, domain_id=None, wait=60.0, recording=None):
    """Record the topics of a running experiment for ``duration`` s from the first state.

    Waits up to ``wait`` s for the first message on slider/joint_states (a simulator that
    is still starting), then records ``duration`` s of wall-clock time into
    ``recording`` (a new :class:`Recording` if None), which it returns.
    """
    recording = Recording() if recording is None else recording
    graph = _Graph("experiment_recorder", recording, domain_id)
    try:
        if graph.spin_for(wait, lambda: bool(recording.states)):
            graph.spin_for(duration)
    finally:
        graph.close()
    return recording
