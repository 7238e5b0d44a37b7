"""Run the two nodes as real processes and record them from this one (demo and tests).

``run_topic_experiment`` starts ``slider_sim`` and ``waveform_generator`` (the installed
console scripts) on a private ROS domain restricted to this machine, records
``slider/joint_states`` and ``/diagnostics`` for a while, stops both with SIGINT and
reports the steps seen over DDS next to nothing but raw data; comparison with the offline
core is the caller's.
"""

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
    """What a recorder node saw: joint states and diagnostics."""

    def __init__(self):
        """Empty recording."""
        self.states = []        # (stamp s, x_s, x_a, v_s, effort on slider, wall s)
        self.diagnostics = []   # dicts of the slider_sim status values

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
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    def on_state(msg):
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        recording.states.append((stamp, msg.position[0], msg.position[1], msg.velocity[0],
                                 msg.effort[0], time.monotonic()))

    def on_diag(msg):
        for status in msg.status:
            if status.name.startswith("slider_sim"):
                recording.diagnostics.append({kv.key: kv.value for kv in status.values})

    deep = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(JointState, "slider/joint_states", on_state, deep)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100)


def start_nodes(env, sim_args=(), gen_args=(), log_dir=None):
    """Start slider_sim and waveform_generator; returns the Popen objects."""
    procs = []
    for name, extra in (("slider_sim", sim_args), ("waveform_generator", gen_args)):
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
