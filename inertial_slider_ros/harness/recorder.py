"""Recording the topics of running nodes from an in-process rclpy node.

:class:`Recording` holds what a recorder saw (joint states, diagnostics, monitor
voltages, the controller's targets and states); :func:`make_recorder` attaches the
subscriptions to any rclpy node; :class:`Graph` is an rclpy node on its own context
with a recorder, spun from the caller's thread.
"""

import gc
import os
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, String

from ..control.controller import STATES
from ..control.recording import COLUMNS, steps_from_positions
from ..nodes import interface as api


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
        """The recording as rows of :data:`inertial_slider_ros.control.recording.COLUMNS`.

        Time counts from the first joint state (:meth:`origin`). Voltages are matched to
        the state stamps; targets and controller states hold from the joint-state stamp
        at which they arrived.
        """
        data = self.array()
        if data.size == 0:
            return np.empty((0, len(COLUMNS)))
        t = data[:, 0]
        out = np.full((t.size, len(COLUMNS)), np.nan)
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


def diagnostics_callback(recording):
    """A /diagnostics callback filing slider_sim's and position_controller's values."""
    def on_diag(msg):
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name.startswith("slider_sim"):
                recording.diagnostics.append(values)
            elif status.name.startswith("position_controller"):
                recording.controller.append(values)
    return on_diag


def make_recorder(node, recording):
    """Attach recording subscriptions to an rclpy node."""
    def on_state(msg):
        stamp = api.stamp_seconds(msg.header.stamp)
        recording.states.append((stamp, msg.position[0], msg.position[1], msg.velocity[0],
                                 msg.effort[0], time.monotonic()))

    on_diag = diagnostics_callback(recording)

    def on_monitor(msg):
        try:
            rows = api.decode_monitor(msg)
        except ValueError:
            return
        recording.voltages.extend(map(tuple, rows[:, [api.M_STAMP, api.M_VOLTAGE]]))

    def on_target(msg):
        recording.targets.append((recording.latest_stamp(), float(msg.data)))

    def on_mode(msg):
        recording.modes.append((recording.latest_stamp(), msg.data))

    deep, latched = api.RECORDER_QOS, api.LATCHED_QOS
    node.create_subscription(JointState, api.TOPIC_JOINT_STATES, on_state, deep)
    node.create_subscription(DiagnosticArray, api.TOPIC_DIAGNOSTICS, on_diag, 100)
    node.create_subscription(Float64MultiArray, api.TOPIC_MONITOR, on_monitor, deep)
    node.create_subscription(Float64, api.TOPIC_ACTIVE_TARGET, on_target, latched)
    node.create_subscription(String, api.TOPIC_CONTROLLER_STATE, on_mode, latched)


class Graph:
    """rclpy nodes in this process on their own context and executor, spun on demand.

    ``Graph(name, recording)`` creates the node ``name`` (with a recorder attached when
    ``recording`` is given); :meth:`add` puts more nodes (a simulator, a generator) on the
    same executor; :meth:`spin_for` spins them from the caller's thread.
    """

    def __init__(self, name, recording=None, domain_id=None):
        """Create the context and the node ``name``; a private domain if one is given."""
        if domain_id is not None:
            os.environ["ROS_DOMAIN_ID"] = str(int(domain_id))
            os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []
        self.node = self.add(rclpy.create_node(name, context=self.context))
        if recording is not None:
            make_recorder(self.node, recording)

    def add(self, node):
        """Spin ``node`` (created with ``context=graph.context``) with the others."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_for(self, seconds, until=None):
        """Spin for up to ``seconds``; stop early when ``until()`` is true.

        Returns whether ``until()`` became true (True after the full time without one).
        """
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
            if until is not None and until():
                return True
        return until is None

    def close(self):
        """Shut the executor, the nodes and the context down.

        Garbage is collected before the context shuts down, so that rclpy objects the
        caller dropped (a subscription's owner, a client) are freed while it is valid.
        """
        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()
        gc.collect()
        rclpy.try_shutdown(context=self.context)
