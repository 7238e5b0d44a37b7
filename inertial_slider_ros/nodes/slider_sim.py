"""``slider_sim``: the plant in real time over ROS 2 topics, one axis or a whole stage.

Per axis (the topics of a device file; those of axis ``A`` of a stage file under ``A/``)
it subscribes ``piezo/voltage_chunks`` (inertial_slider_interfaces/VoltageChunk, a sample
stream at ``sample_rate``), the same stream in the first round's layout on
``piezo/voltage_waveform`` (std_msgs/Float64MultiArray), ``piezo/voltage``
(std_msgs/Float64, a held set-point) and ``piezo/drive_command``
(inertial_slider_interfaces/DriveCommand: periods of a parametric waveform, played
analytically, the same pieces the offline ``simulate`` integrates), and publishes
``slider/monitor`` (std_msgs/Float64MultiArray, rows of ``interface.MONITOR_COLUMNS`` at
``publish_rate``, one message per update) and ``slider/input_refused``. For all axes:
``slider/joint_states`` (sensor_msgs/JointState, names ``slider`` and ``piezo``; for a
stage ``A`` and ``A_piezo`` of every axis) at ``joint_state_rate``, ``/diagnostics`` (one
status per axis) and, with ``publish_clock``, ``/clock``; service ``slider/reset``
(std_srvs/Trigger, every axis). All physics is the core's: one
:class:`~inertial_slider_ros.physics.rig.Rig` (amplifier and plant) per axis, stepped
together on one timer; this node only keeps the rigs in lock-step with the clock and
translates messages (names and layouts: :mod:`inertial_slider_ros.nodes.interface`).
"""

import math
import os
import sys
import time

import numpy as np

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from inertial_slider_interfaces.msg import DriveCommand, VoltageChunk
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, String
from std_srvs.srv import Trigger

from ..physics.config import DEFAULT_MAX_VOLTAGE, default_config_path
from ..physics.drive import COUNT_NAMES
from ..physics.rig import COMMAND_FIELDS, R_F, R_V, R_VA, R_VS, R_XA, R_XM, R_XS, Rig
from ..physics.stage import load_stage
from . import interface as api
from .common import (ParameterNode, ParameterSpec, RecentEvents, StateFile, Throttle,
                     accepted_values, declare_all, make_status, publish_statuses,
                     replace_timer, spin_node, validate_updates)
from .interface import DEFAULT_SAMPLE_RATE


def parameter_specs():
    """The node's parameters (name -> spec)."""
    return {
        "config_file": ParameterSpec(default_config_path(), "device and drive YAML, or a "
                                     "stage file (its axes under the prefixes A/)",
                                     read_only=True),
        "sample_rate": ParameterSpec(DEFAULT_SAMPLE_RATE, "rate of the voltage stream (Hz), "
                                     "shared with waveform_generator", 1e3, 1e7,
                                     read_only=True),
        "publish_rate": ParameterSpec(1000.0, "state instants per plant second: the rows "
                                      "of slider/monitor and the joint states (Hz)", 1.0,
                                      20000.0),
        "joint_state_rate": ParameterSpec(
            1000.0, "slider/joint_states messages per plant second (Hz, at most "
            "publish_rate), at every publish_rate/joint_state_rate-th state instant; "
            "1 kHz resolves the slider's rest inside the paper's 3 ms delay (what a "
            "recorder's step table needs); "
            "robot_state_publisher and rviz need no more than 50", 1.0, 20000.0),
        "update_rate": ParameterSpec(100.0, "how often the plant catches up with the clock "
                                     "(Hz); states due since the last update are published "
                                     "together", 1.0, 20000.0),
        "latency": ParameterSpec(20e-3, "jitter buffer: delay before a new stream burst "
                                 "plays (s)", 0.0, 1.0),
        "underrun": ParameterSpec("hold", "when the stream runs dry: hold the last value, "
                                  "output zero, or wait (lock-step: plant time waits for "
                                  "the stream, up to wait_timeout)",
                                  choices=("hold", "zero", "wait")),
        "wait_timeout": ParameterSpec(1.0, "underrun 'wait': wall seconds to wait for a late "
                                      "stream before holding the last value", 0.0, 60.0),
        "driver_hold": ParameterSpec(1.0, "a stream source keeps the amplifier this long "
                                     "(wall s) after its last chunk; other sources are "
                                     "refused meanwhile", 0.0, 60.0),
        "diagnostics_window": ParameterSpec(10.0, "/diagnostics levels report what happened "
                                            "in the last this many seconds", 0.5, 3600.0),
        "state_file": ParameterSpec("", "where the plant state is kept across restarts "
                                    "(YAML); empty: none", read_only=True),
        "state_save_period": ParameterSpec(1.0, "how often the state file is written (wall "
                                           "s)", 0.05, 3600.0),
        "slew_rate": ParameterSpec(1e8, "amplifier slew rate for set-points (V/s)", 1.0,
                                   1e12),
        "max_voltage": ParameterSpec(-1.0, "plate voltage limit (V); beyond it commands are "
                                     "clipped; <= 0 takes the config's (default 450 V)",
                                     -1.0, 5000.0),
        "time_scale": ParameterSpec(1.0, "plant seconds per wall-clock second (1 = real "
                                    "time)", 0.01, 1000.0),
        "publish_clock": ParameterSpec(False, "publish /clock with plant time (for runs "
                                       "faster than real time)", read_only=True),
        "diagnostics_rate": ParameterSpec(2.0, "/diagnostics rate (Hz)", 0.1, 100.0),
        "publish_monitor": ParameterSpec(True, "publish slider/monitor: rows of (stamp s, "
                                         "plate voltage V, slider and plate position m) at "
                                         "the joint-state instants, one message per update",
                                         read_only=True),
    }


class AxisChannel:
    """One axis of the node: its rig, its driver and its topics (under ``axis.prefix``).

    A device file is one axis with the empty prefix (today's topics); a stage file's axis
    ``x`` subscribes ``x/piezo/...`` and publishes ``x/slider/monitor``.
    """

    def __init__(self, node, axis, rig):
        """Create the axis's subscriptions and publishers on ``node``."""
        self.node, self.axis, self.rig = node, axis, rig
        self.sim, self.source = rig.sim, rig.source
        self.driver = None                       # {gids, name, last: wall time of its input}
        self.refused_drivers = 0                 # inputs of a second source
        self.rejected_commands = 0               # malformed drive commands
        self.waits = 0                           # updates that waited for the stream
        self.waiting_since = None
        self.end_stop_seen = 0                   # end-stop contacts counted at diagnostics
        self.lift_mark = None                    # (x_s, plant s) when driven up an incline
        self._names = {}                         # publisher gid -> node name
        p = axis.prefix
        self.topic = {name: p + getattr(api, name) for name in (
            "TOPIC_CHUNKS", "TOPIC_WAVEFORM", "TOPIC_VOLTAGE", "TOPIC_DRIVE_COMMAND",
            "TOPIC_MONITOR", "TOPIC_INPUT_REFUSED")}
        self.pub_refused = node.create_publisher(String, self.topic["TOPIC_INPUT_REFUSED"], 10)
        self.pub_monitor = (node.create_publisher(Float64MultiArray,
                                                  self.topic["TOPIC_MONITOR"], api.STATE_QOS)
                            if node.values["publish_monitor"] else None)
        node.create_subscription(VoltageChunk, self.topic["TOPIC_CHUNKS"], self.on_chunk,
                                 api.COMMAND_QOS)
        node.create_subscription(Float64MultiArray, self.topic["TOPIC_WAVEFORM"],
                                 self.on_waveform, api.COMMAND_QOS)
        node.create_subscription(Float64, self.topic["TOPIC_VOLTAGE"], self.on_setpoint,
                                 api.COMMAND_QOS)
        node.create_subscription(DriveCommand, self.topic["TOPIC_DRIVE_COMMAND"],
                                 self.on_drive_command, api.COMMAND_QOS)

    @property
    def label(self) -> str:
        """How log lines name the axis ('' for a single device)."""
        return f"axis {self.axis.name}: " if self.axis.name else ""

    # -- one driver at a time -------------------------------------------------------------
    def _source(self, topic, gid):
        """(gid, node name or None while the graph does not know it) of a publisher."""
        if gid is None:
            return None
        if gid not in self._names:
            for info in self.node.get_publishers_info_by_topic(topic):
                if "_UNKNOWN_" in info.node_name:
                    continue            # the graph does not know the node's name yet
                ns = info.node_namespace.rstrip("/")
                self._names[bytes(info.endpoint_gid)] = f"{ns}/{info.node_name}"
        return gid, self._names.get(gid)

    @staticmethod
    def _label(source):
        return source[1] or f"publisher {source[0].hex()[:12]}"

    def _same_driver(self, source):
        """Whether ``source`` is the driver: one of its publishers, or the same node."""
        d = self.driver
        if source[0] in d["gids"]:
            return True
        if d["name"] is None and source[1] is not None:
            # the driver's first input came before the graph knew its node: look again
            for key in ("TOPIC_DRIVE_COMMAND", "TOPIC_CHUNKS", "TOPIC_WAVEFORM",
                        "TOPIC_VOLTAGE"):
                names = [self._source(self.topic[key], g)[1] for g in d["gids"]]
                d["name"] = next((n for n in names if n), None)
                if d["name"]:
                    break
        if source[1] is not None and source[1] == d["name"]:
            d["gids"].add(source[0])     # another publisher of the same node
            return True
        return False

    def _foreign(self, source):
        """The name of the driver that holds the amplifier, if it is not ``source``.

        A driver holds the axis while its stream plays or its drive command plays or
        waits, and for ``driver_hold`` wall seconds after its last input.
        """
        d = self.driver
        if d is None or source is None or self._same_driver(source):
            return None
        if time.monotonic() - d["last"] > self.node.values["driver_hold"] and (
                self.source.mode != "stream" or self.source.playable_samples == 0) \
                and not self.rig.command_mode:
            return None                 # its burst is over and it has been quiet
        return d["name"] or f"publisher {next(iter(d['gids'])).hex()[:12]}"

    def _take_driver(self, source, what="stream"):
        """``source``'s input plays: it drives the axis (its name learnt when known)."""
        d = self.driver
        if d is None or not self._same_driver(source):
            self.driver = d = {"gids": {source[0]}, "name": source[1], "last": 0.0}
            self.node.get_logger().info(f"{self.label}the {what} of {self._label(source)} "
                                        "drives the axis")
        if d["name"] is None and source[1] is not None:
            d["name"] = source[1]
        d["last"] = time.monotonic()

    def _refuse_driver(self, source, kind, owner):
        self.refused_drivers += 1
        name = self._label(source)
        reason = f"{kind} from {name} refused: {owner} is driving this axis"
        if self.node.throttle.ready(f"driver {self.axis.name} {name}"):
            self.node.get_logger().warning(f"{self.label}{reason} (counted in /diagnostics)")
            self.pub_refused.publish(String(data=f"{name}: {reason}"))

    def on_chunk(self, msg, info):
        """A VoltageChunk of the stream (piezo/voltage_chunks)."""
        self._take_chunk(self.topic["TOPIC_CHUNKS"], info, lambda: api.decode_voltage_chunk(
            msg, self.source.sample_rate))

    def on_waveform(self, msg, info):
        """A Float64MultiArray chunk of the stream (piezo/voltage_waveform, first layout)."""
        self._take_chunk(self.topic["TOPIC_WAVEFORM"], info, lambda: api.decode_chunk(msg))

    def _take_chunk(self, topic, info, decode):
        """Queue a chunk of the stream; refuse malformed ones and a second driver's."""
        source = self._source(topic, _gid(info))
        owner = self._foreign(source)
        if owner:
            self._refuse_driver(source, "waveform chunk", owner)
            return
        try:
            samples, final = decode()
        except ValueError as exc:
            self.source.counts["rejected_chunks"] += 1
            self.node._refused("waveform chunk", self.label + str(exc))
            return
        before = self.source.counts["rejected_chunks"] + self.source.counts["empty_chunks"] \
            + self.source.counts["oversized_chunks"]
        reason = self.source.push_chunk(samples, final=final)
        after = self.source.counts["rejected_chunks"] + self.source.counts["empty_chunks"] \
            + self.source.counts["oversized_chunks"]
        if after == before:
            self.rig.cancel_command()       # samples queued: the last input drives
        if reason:
            self.node._refused("waveform chunk", self.label + reason)
        if source is not None:
            self._take_driver(source)
        self._resume()

    def on_setpoint(self, msg, info):
        """Hold a voltage set-point (refused while another source's input plays)."""
        source = self._source(self.topic["TOPIC_VOLTAGE"], _gid(info))
        owner = self._foreign(source)
        if owner:
            self._refuse_driver(source, "voltage set-point", owner)
            return
        rejected = self.source.counts["rejected_setpoints"]
        reason = self.source.set_setpoint(msg.data)
        if self.source.counts["rejected_setpoints"] == rejected:
            self.rig.cancel_command()       # a set-point held: the last input drives
        self.driver = None
        if reason:
            self.node._refused("voltage set-point", self.label + reason)
        self._resume()

    def on_drive_command(self, msg, info):
        """A DriveCommand (piezo/drive_command): play its periods analytically.

        Refused (counted, one line) when malformed, meant for another axis, or sent while
        another driver holds the axis; see inertial_slider_interfaces/msg/DriveCommand.msg.
        """
        source = self._source(self.topic["TOPIC_DRIVE_COMMAND"], _gid(info))
        owner = self._foreign(source)
        if owner:
            self._refuse_driver(source, "drive command", owner)
            return
        reason = self.command(msg)
        if reason:
            self.rejected_commands += 1
            self.node._refused("drive command", self.label + reason)
            return
        if source is not None:
            self._take_driver(source, "drive command")
        self._resume()

    def _resume(self):
        """Lock-step: a plant clock paused for this axis's input goes on now, not a tick later.

        The controller's next command answers the state it saw where the plant paused;
        waiting for the next timer tick would add up to one update period to every such
        round trip.
        """
        if self.waiting_since is not None:
            self.node.on_tick()

    def command(self, msg):
        """Hand a DriveCommand to the rig; None if accepted, else the reason."""
        frame = msg.header.frame_id
        if frame and frame not in {self.axis.name, self.axis.slider_joint,
                                   self.axis.piezo_joint, *api.JOINT_NAMES}:
            return (f"frame_id {frame!r} names another axis than this topic's "
                    f"({self.axis.slider_joint!r}; empty is accepted)")
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        start = None
        if stamp:
            start = int(round((stamp - self.node.stamp0) * 1e-9 * self.source.sample_rate))
        return self.rig.drive_command(msg.shape, msg.amplitude, msg.rise_time, msg.drop_time,
                                      msg.delay_time, int(msg.periods),
                                      bool(msg.continuous), start)

    def reset(self):
        """Plant at rest at zero; the axis's counters start again.

        A continuous drive command goes on from the start of a period (as a sample stream
        does, whose driver goes on streaming): its driver sent it once and still drives.
        """
        program = self.rig.program
        self.rig.reset()
        if program is not None and program.periods_left is None:
            saved = program.export()
            self.rig.drive_command(*(saved[k] for k in COMMAND_FIELDS),
                                   periods=int(saved["direction"]), continuous=True)
        self.source.clear_counts()
        self.refused_drivers = self.waits = self.rejected_commands = 0
        self.rig.late_commands = 0
        self.waiting_since = None


def _gid(info):
    gid = info.get("publisher_gid") if isinstance(info, dict) else None
    return bytes(gid["data"]) if gid and gid.get("data") is not None else None


class SliderSim(ParameterNode):
    """The simulated positioner: one axis (a device file) or several (a stage file)."""

    def __init__(self, **kwargs):
        """Declare parameters, load the plant(s), start the timers."""
        super().__init__("slider_sim", **kwargs)
        self.specs = parameter_specs()
        self.values = declare_all(self, self.specs)
        self.stage = load_stage(self.values["config_file"])
        self.config = self.stage.axes[0].config
        underrun = "hold" if self.values["underrun"] == "wait" else self.values["underrun"]
        self.rigs = [Rig(axis.config, self.values["sample_rate"], self._max_voltage(axis),
                         self.values["slew_rate"], self.values["latency"], underrun)
                     for axis in self.stage.axes]
        # the step matrices of drive commands, now: the first command must not stall
        interval = self.values["sample_rate"] / self.values["publish_rate"]
        for rig in self.rigs:
            rig.prepare_commands(int(round(interval)) if interval == round(interval) else 0)
        # the first axis under the names of the one-axis node (tests, tools)
        self.rig = self.rigs[0]
        self.sim, self.source = self.rig.sim, self.rig.source
        self.throttle = Throttle(1.0)
        self.late_updates = 0
        self.recent = RecentEvents(self.values["diagnostics_window"])
        self.state_file = StateFile(self.values["state_file"], "slider_sim", self.get_logger())
        self.pub_state = self.create_publisher(JointState, api.TOPIC_JOINT_STATES,
                                               api.STATE_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, api.TOPIC_DIAGNOSTICS, 10)
        self.pub_clock = (self.create_publisher(Clock, api.TOPIC_CLOCK, 10)
                          if self.values["publish_clock"] else None)
        self.stamp0 = 0
        self.channels = [AxisChannel(self, axis, rig)
                         for axis, rig in zip(self.stage.axes, self.rigs)]
        self.joint_names = [name for axis in self.stage.axes
                            for name in (axis.slider_joint, axis.piezo_joint)]
        self._state_msg = api.JointStateBuffer(self.joint_names)
        self._restore_state()
        self.create_service(Trigger, api.SERVICE_RESET, self.on_reset)
        self.add_on_set_parameters_callback(self.check_parameters)
        self.add_post_set_parameters_callback(self.apply_parameters)
        self._restart_clock()
        self.timer = self.create_timer(self._tick_period(), self.on_tick)
        self.diag_timer = self.create_timer(1.0 / self.values["diagnostics_rate"],
                                            self.on_diagnostics)
        self.save_timer = (self.create_timer(self.values["state_save_period"],
                                             self.save_state)
                           if self.values["state_file"] else None)
        what = (f"stage {self.stage.description or self.values['config_file']} (axes "
                f"{', '.join(self.stage.names)})" if self.stage.is_stage
                else self.values["config_file"])
        self.get_logger().info(
            f"simulating {what} ({self.config.actuator['model']} plant, "
            f"{self.config.friction.model} friction), stream at "
            f"{self.values['sample_rate']:g} Hz")

    def _max_voltage(self, axis):
        max_v = self.values["max_voltage"]
        return max_v if max_v > 0 else axis.config.max_voltage or DEFAULT_MAX_VOLTAGE

    # -- time keeping -------------------------------------------------------------------
    def _wall(self):
        if self.get_parameter("use_sim_time").value and self.pub_clock is None:
            return self.get_clock().now().nanoseconds * 1e-9
        return time.monotonic()

    def _restart_clock(self):
        self.next_publish = 0                    # index of the next published instant
        self.wall0 = self._wall()
        self.stamp0 = 0 if self.pub_clock else self.get_clock().now().nanoseconds
        self.window = (self.wall0, 0.0)          # (wall, plant time) at the last diagnostics
        self.rtf = 1.0

    def plant_time(self):
        """Plant time since the last (re)start (s)."""
        return self.rig.time

    # -- callbacks ------------------------------------------------------------------------
    def _refused(self, kind, reason):
        if self.throttle.ready(kind):
            self.get_logger().warning(f"refused {kind}: {reason} (counted in /diagnostics; "
                                      "further ones logged at most once a second)")

    @property
    def refused_drivers(self) -> int:
        """Inputs of a second driver refused, over all axes."""
        return sum(ch.refused_drivers for ch in self.channels)

    @property
    def waits(self) -> int:
        """Updates that waited for a late stream, over all axes."""
        return sum(ch.waits for ch in self.channels)

    @property
    def driver(self):
        """The first axis's driver (the one-axis node's attribute)."""
        return self.channels[0].driver

    def on_reset(self, request, response):
        """Put every axis back at rest at zero; the diagnostics' counters start again."""
        for ch in self.channels:
            ch.reset()
        self.late_updates = 0
        self.recent.clear()
        self._restart_clock()
        response.success = True
        response.message = ("plant at rest at zero" if not self.stage.is_stage else
                            f"axes {', '.join(self.stage.names)} at rest at zero")
        self.get_logger().info(f"reset: {response.message}")
        return response

    # -- state across restarts --------------------------------------------------------------
    def _state_fits(self, data):
        """Load the saved state into the rigs; the reason if it does not fit (rigs reset)."""
        here = os.path.abspath(self.values["config_file"])
        if data.get("config_file") != here:
            return f"it was saved for {data.get('config_file')!r}, this node simulates {here!r}"
        try:
            if self.stage.is_stage:
                axes = data["axes"]
                for ch in self.channels:
                    ch.rig.import_state(axes[ch.axis.name]["rig"])
            else:
                self.rig.import_state(data["rig"])
        except (KeyError, TypeError, ValueError) as exc:
            for rig in self.rigs:
                rig.reset()
            return f"its plant state does not fit: {exc}"
        return None

    def _restore_state(self):
        if self.state_file.load(self._state_fits) is not None:
            where = ", ".join(f"{ch.label}slider at {ch.sim.snapshot()['x_s']:.9g} m, plate "
                              f"at {ch.source.output:.3f} V" for ch in self.channels)
            self.get_logger().info(f"state restored from {self.state_file.path}: {where}")

    def save_state(self):
        """Write the plant state and position of every axis to the state file (atomically)."""
        fields = {"config_file": os.path.abspath(self.values["config_file"])}
        if self.stage.is_stage:
            fields["axes"] = {ch.axis.name: {"slider_position_m": ch.sim.snapshot()["x_s"],
                                             "rig": ch.rig.export_state()}
                              for ch in self.channels}
        else:
            fields.update({"slider_position_m": self.sim.snapshot()["x_s"],
                           "rig": self.rig.export_state()})
        self.state_file.save(fields)

    def on_shutdown(self):
        """Save the state one last time (spin_node calls this before destroying the node)."""
        if self.values["state_file"]:
            self.save_state()

    def check_parameters(self, params):
        """On-set: what the descriptors cannot check (rclpy checked type and range)."""
        return validate_updates(self.specs, params)

    def apply_parameters(self, params):
        """Post-set: apply the accepted values."""
        if any(p.name == "use_sim_time" for p in params):
            # another clock: keep plant time where it is on the new one
            self.wall0 = self._wall() - self.plant_time() / self.values["time_scale"]
        accepted = accepted_values(self.specs, params)
        self.values.update(accepted)
        for ch in self.channels:
            src = ch.source
            for name in ("latency", "slew_rate"):
                if name in accepted:
                    setattr(src, name, accepted[name])
            if "max_voltage" in accepted:
                src.max_voltage = self._max_voltage(ch.axis)
            if "underrun" in accepted:
                src.underrun = "hold" if accepted["underrun"] == "wait" else accepted["underrun"]
        if "time_scale" in accepted:
            self.wall0 = self._wall() - self.plant_time() / accepted["time_scale"]
        if "publish_rate" in accepted or "update_rate" in accepted:
            self.next_publish = math.ceil(self.plant_time() * self.values["publish_rate"])
            self.timer = replace_timer(self, self.timer, self._tick_period(), self.on_tick)
        self.apply_housekeeping(accepted)

    def _tick_period(self):
        return 1.0 / min(self.values["publish_rate"], self.values["update_rate"])

    def _joint_state_every(self):
        """Joint states go out at every this many state instants (joint_state_rate)."""
        return max(1, int(round(self.values["publish_rate"] / self.values["joint_state_rate"])))

    def on_tick(self):
        """Advance every axis to the clock; publish the states at the state instants."""
        fs = self.rig.sample_rate
        rate = self.values["publish_rate"]
        target = (self._wall() - self.wall0) * self.values["time_scale"]
        due = int(math.floor(target * rate)) - self.next_publish + 1
        if due > 0 and self.values["underrun"] == "wait":
            due = self._playable_instants(due, rate, fs)
        if due <= 0:
            self._publish_clock()
            return
        # state instants one update brings at this time scale
        per_update = max(1.0, rate * self.values["time_scale"] * self._tick_period())
        cap = max(50, 5 * round(per_update))
        if due > cap:
            # far behind (a stalled process): resynchronise rather than run away
            self.late_updates += 1
            due = cap
            self.wall0 = self._wall() - ((self.next_publish + due) / rate
                                         / self.values["time_scale"])
        elif due > 2 * per_update:
            self.late_updates += 1      # the update came more than one period late
        instants = self.next_publish + np.arange(due)
        samples = np.maximum(np.rint(instants / rate * fs).astype(np.int64),
                             self.rig.samples_done)
        stamps_ns = self.stamp0 + np.rint(instants / rate * 1e9).astype(np.int64)
        every = self._joint_state_every()
        picks = np.flatnonzero(instants % every == 0)
        table = np.empty((due, 3, 2 * len(self.channels)))   # position, velocity, effort
        for k, ch in enumerate(self.channels):
            rows = ch.rig.advance_to(samples)
            # the slider's position as its sensor reads it (true for an ideal sensor)
            table[:, 0, 2 * k], table[:, 0, 2 * k + 1] = rows[:, R_XM], rows[:, R_XA]
            table[:, 1, 2 * k], table[:, 1, 2 * k + 1] = rows[:, R_VS], rows[:, R_VA]
            table[:, 2, 2 * k], table[:, 2, 2 * k + 1] = -rows[:, R_F], rows[:, R_F]
            if ch.pub_monitor is not None:
                monitor = np.column_stack([stamps_ns * 1e-9, rows[:, R_V], rows[:, R_XM],
                                           rows[:, R_XA], rows[:, R_XS]])
                ch.pub_monitor.publish(api.encode_monitor(monitor))
        if picks.size:
            self._state_msg.publish_rows(self.pub_state, stamps_ns[picks], table[picks])
        self.next_publish += due
        self._publish_clock()

    def _playable_instants(self, due, rate, fs):
        """Lock-step: of the due instants, those the streams' samples reach on every axis.

        While a stream is late the plant clock waits (up to wait_timeout wall seconds,
        then the amplifier holds its last value and the gap counts as an underrun).
        """
        instants = self.next_publish + np.arange(due)
        ok = due
        late = []
        for ch in self.channels:
            playable = ch.rig.playable_samples
            if not math.isfinite(playable):
                ch.waiting_since = None
                continue
            reach = np.rint(instants / rate * fs).astype(np.int64) - ch.rig.samples_done
            n = int(np.count_nonzero(reach <= playable))
            if n >= due:
                ch.waiting_since = None
                continue
            late.append(ch)
            ok = min(ok, n)
        if not late:
            return due
        now = time.monotonic()
        timed_out = False
        for ch in late:
            if ch.waiting_since is None:
                ch.waiting_since = now
                ch.waits += 1
            timed_out |= now - ch.waiting_since > self.values["wait_timeout"]
        if timed_out:
            return due                 # a stream has stopped: hold, count the underrun
        # pause the plant clock at the last instant the samples reach
        self.wall0 = self._wall() - (self.next_publish + ok) / rate / self.values["time_scale"]
        return ok

    def _publish_clock(self):
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=self._stamp(self.plant_time())))

    def _stamp(self, plant_t):
        return api.time_msg(self.stamp0 + int(round(plant_t * 1e9)))

    def on_diagnostics(self):
        """Publish, per axis, real-time factor, late updates, underruns, stick/slip, refusals."""
        wall, plant = self._wall(), self.plant_time()
        w0, p0 = self.window
        if wall > w0:
            self.rtf = (plant - p0) / (wall - w0)
        self.window = (wall, plant)
        statuses = []
        totals = {"rejected": 0, "clipped": 0, "underruns": 0, "drivers": 0}
        per_axis = []
        for ch in self.channels:
            values, counts = self._axis_values(ch)
            totals["rejected"] += int(values["rejected_inputs"])
            totals["clipped"] += counts["clipped_samples"]
            totals["underruns"] += counts["underruns"]
            totals["drivers"] += ch.refused_drivers
            per_axis.append((ch, values))
        recent = set(self.recent.changed(wall, {
            **totals, "errors": self.callback_errors, "parameters": self.rejected_params}))
        window = f"in the last {self.recent.window:g} s"
        for ch, values in per_axis:
            level = DiagnosticStatus.OK
            message = "running"
            if "errors" in recent:
                level, message = DiagnosticStatus.ERROR, f"callback errors {window}"
            elif abs(self.rtf - self.values["time_scale"]) > 0.05 * self.values["time_scale"]:
                level = DiagnosticStatus.WARN
                message = (f"plant time runs at {self.rtf:.3g} x wall time, not "
                           f"{self.values['time_scale']:g}: the machine is too slow or the "
                           "stream is late")
            elif values.get("lifts") == "no":
                level = DiagnosticStatus.WARN
                message = ("the drive does not lift the load: the slider fell "
                           f"{values['lift_change_m']} m while driven up the incline")
            elif values["end_stop"] != "none":
                level = DiagnosticStatus.WARN
                message = f"slider at the {values['end_stop']} end stop"
            elif recent & {"rejected", "clipped", "underruns", "drivers", "parameters"}:
                level = DiagnosticStatus.WARN
                message = (f"inputs refused, clipped or late {window}: "
                           + ", ".join(sorted(recent)))
            name = "slider_sim: plant" + (f" {ch.axis.name}" if ch.axis.name else "")
            statuses.append(make_status(self, name, level, message, values))
        publish_statuses(self, self.pub_diag, statuses)

    def _axis_values(self, ch):
        """The /diagnostics values of one axis, and its amplifier's counters."""
        snap = ch.sim.snapshot()
        counts = ch.source.counts
        rejected = sum(counts[k] for k in ("rejected_chunks", "empty_chunks",
                                           "oversized_chunks", "rejected_setpoints"))
        rejected += ch.rejected_commands
        plant = self.plant_time()
        values = {
            "real_time_factor": f"{self.rtf:.4f}",
            "plant_time_s": f"{plant:.6f}",
            "late_updates": str(self.late_updates),
            "stream_waits": str(ch.waits),
            "driver": (ch.driver["name"] or "an unnamed publisher") if ch.driver else "",
            "refused_driver_inputs": str(ch.refused_drivers),
            "callback_errors": str(self.callback_errors),
            "last_callback_error": self.last_callback_error,
            "state_file_saves": str(self.state_file.saves),
            "state_file_refused": self.state_file.refused,
            "state": "stick" if snap["stuck"] else "slip",
            "slider_position_m": f"{ch.rig.state_row()[R_XM]:.6e}",   # as measured
            "true_slider_position_m": f"{snap['x_s']:.6e}",
            "voltage_V": f"{ch.source.output:.3f}",
            "input_mode": ch.rig.command_mode or ch.source.mode,
            "buffered_s": f"{ch.source.buffered_seconds:.6f}",
            "rejected_inputs": str(rejected),
            "rejected_commands": str(ch.rejected_commands),
            "late_commands": str(ch.rig.late_commands),
            "rejected_parameters": str(self.rejected_params),
        }
        if ch.axis.name:
            values["axis"] = ch.axis.name
        values.update({k: str(counts[k]) for k in COUNT_NAMES})
        values["integrator_accepted_steps"] = str(ch.sim.counter("accepted"))
        values["integrator_rejected_steps"] = str(ch.sim.counter("rejected"))
        hits = ch.sim.counter("end_stop")
        if hits > ch.end_stop_seen or snap["end_stop"]:
            values["end_stop"] = "upper" if snap["x_s"] > 0 else "lower"
        else:
            values["end_stop"] = "none"
        ch.end_stop_seen = hits
        values["end_stop_contact_steps"] = str(hits)
        values["travel_m"] = f"{ch.axis.config.travel:g}"
        self._lift_values(ch, snap["x_s"], plant, values)
        return values, counts

    @staticmethod
    def _lift_values(ch, x, plant, values):
        """On an axis inclined upwards, whether a drive up it lifts the load.

        Between two diagnostics during which a drive command plays upwards (at least one
        period apart), the slider must have risen; if it fell, the drive does not lift
        the load (docs/model.md section 7), and the status says so.
        """
        incline = ch.axis.config.incline
        program = ch.rig.program
        up = (incline > 0.0 and program is not None and program.live
              and program.waveform.direction > 0)
        if not up:
            ch.lift_mark = None
            return
        mark = ch.lift_mark
        if mark is None or plant - mark[1] < program.waveform.period:
            if mark is None:
                ch.lift_mark = (x, plant)
            return
        change = x - mark[0]
        values["lifts"] = "yes" if change > 0.0 else "no"
        values["lift_change_m"] = f"{change:.3e}"
        ch.lift_mark = (x, plant)


def main(args=None):
    """Console entry point (``ros2 run inertial_slider_ros slider_sim``)."""
    return spin_node(SliderSim, args)


if __name__ == "__main__":
    sys.exit(main())
