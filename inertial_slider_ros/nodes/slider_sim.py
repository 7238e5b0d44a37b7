"""``slider_sim``: the plant in real time over ROS 2 topics.

Subscribes ``piezo/voltage_chunks`` (inertial_slider_interfaces/VoltageChunk, a sample
stream at ``sample_rate``), the same stream in the first round's layout on
``piezo/voltage_waveform`` (std_msgs/Float64MultiArray) and ``piezo/voltage``
(std_msgs/Float64, a held set-point); publishes
``slider/joint_states`` (sensor_msgs/JointState, names ``slider`` and ``piezo``) at
``publish_rate``, the same instants batched with the plate voltage on ``slider/monitor``
(std_msgs/Float64MultiArray, rows of ``interface.MONITOR_COLUMNS``), ``/diagnostics`` and,
with ``publish_clock``, ``/clock``. Service ``slider/reset`` (std_srvs/Trigger). All
physics is the core's: one :class:`~inertial_slider_ros.physics.rig.Rig` (amplifier and
plant); this node only keeps the rig in lock-step with the clock and translates messages
(names and layouts: :mod:`inertial_slider_ros.nodes.interface`).
"""

import math
import os
import sys
import time

import numpy as np

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from inertial_slider_interfaces.msg import VoltageChunk
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, String
from std_srvs.srv import Trigger

from ..physics.config import DEFAULT_MAX_VOLTAGE, default_config_path, load_config
from ..physics.drive import COUNT_NAMES
from ..physics.rig import R_F, R_V, R_VA, R_VS, R_XA, R_XS, Rig
from . import interface as api
from .common import (ParameterNode, ParameterSpec, RecentEvents, StateFile, Throttle,
                     accepted_values, declare_all, publish_status, replace_timer, spin_node,
                     validate_updates)
from .interface import DEFAULT_SAMPLE_RATE


def parameter_specs():
    """The node's parameters (name -> spec)."""
    return {
        "config_file": ParameterSpec(default_config_path(), "device and drive YAML",
                                     read_only=True),
        "sample_rate": ParameterSpec(DEFAULT_SAMPLE_RATE, "rate of the voltage stream (Hz), "
                                     "shared with waveform_generator", 1e3, 1e7,
                                     read_only=True),
        "publish_rate": ParameterSpec(1000.0, "joint state rate (Hz of plant time)", 1.0,
                                      20000.0),
        "update_rate": ParameterSpec(250.0, "how often the plant catches up with the clock "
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


class SliderSim(ParameterNode):
    """The simulated positioner."""

    def __init__(self, **kwargs):
        """Declare parameters, load the plant, start the timers."""
        super().__init__("slider_sim", **kwargs)
        self.specs = parameter_specs()
        self.values = declare_all(self, self.specs)
        self.config = load_config(self.values["config_file"])
        max_v = self.values["max_voltage"]
        if max_v <= 0:
            max_v = self.config.max_voltage or DEFAULT_MAX_VOLTAGE
        underrun = "hold" if self.values["underrun"] == "wait" else self.values["underrun"]
        self.rig = Rig(self.config, self.values["sample_rate"], max_v,
                       self.values["slew_rate"], self.values["latency"], underrun)
        self.sim, self.source = self.rig.sim, self.rig.source
        self.throttle = Throttle(1.0)
        self.late_updates = 0
        self.waits = 0                           # updates that waited for the stream
        self.waiting_since = None
        self.refused_drivers = 0                 # chunks and set-points of a second source
        self.driver = None                       # {gids, name, last: wall time of its chunk}
        self._names = {}                         # publisher gid -> node name
        self.recent = RecentEvents(self.values["diagnostics_window"])
        self.state_file = StateFile(self.values["state_file"], "slider_sim", self.get_logger())
        self._restore_state()
        self.pub_state = self.create_publisher(JointState, api.TOPIC_JOINT_STATES,
                                               api.STATE_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, api.TOPIC_DIAGNOSTICS, 10)
        self.pub_clock = (self.create_publisher(Clock, api.TOPIC_CLOCK, 10)
                          if self.values["publish_clock"] else None)
        self.pub_monitor = (self.create_publisher(Float64MultiArray, api.TOPIC_MONITOR,
                                                  api.STATE_QOS)
                            if self.values["publish_monitor"] else None)
        self.end_stop_seen = 0                   # end-stop contacts counted at diagnostics
        self.pub_refused = self.create_publisher(String, api.TOPIC_INPUT_REFUSED, 10)
        self.create_subscription(VoltageChunk, api.TOPIC_CHUNKS, self.on_chunk,
                                 api.COMMAND_QOS)
        self.create_subscription(Float64MultiArray, api.TOPIC_WAVEFORM, self.on_waveform,
                                 api.COMMAND_QOS)
        self.create_subscription(Float64, api.TOPIC_VOLTAGE, self.on_setpoint,
                                 api.COMMAND_QOS)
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
        self.get_logger().info(
            f"simulating {self.values['config_file']} ({self.config.actuator['model']} plant, "
            f"{self.config.friction.model} friction), stream at "
            f"{self.values['sample_rate']:g} Hz")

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

    # -- one driver at a time -------------------------------------------------------------
    def _source(self, topic, gid):
        """(gid, node name or None while the graph does not know it) of a publisher."""
        if gid is None:
            return None
        if gid not in self._names:
            for info in self.get_publishers_info_by_topic(topic):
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
        if source[1] is not None and source[1] == d["name"]:
            d["gids"].add(source[0])     # another publisher of the same node
            return True
        return False

    def _foreign(self, source):
        """The name of the driver that holds the amplifier, if it is not ``source``."""
        d = self.driver
        if d is None or source is None or self._same_driver(source):
            return None
        if time.monotonic() - d["last"] > self.values["driver_hold"] and (
                self.source.mode != "stream" or self.source.playable_samples == 0):
            return None                 # its burst is over and it has been quiet
        return d["name"] or f"publisher {next(iter(d['gids'])).hex()[:12]}"

    def _take_driver(self, source):
        """``source``'s stream plays: it drives the axis (its name learnt when known)."""
        d = self.driver
        if d is None or not self._same_driver(source):
            self.driver = d = {"gids": {source[0]}, "name": source[1], "last": 0.0}
            self.get_logger().info(f"the stream of {self._label(source)} drives the axis")
        if d["name"] is None and source[1] is not None:
            d["name"] = source[1]
        d["last"] = time.monotonic()

    def _refuse_driver(self, source, kind, owner):
        self.refused_drivers += 1
        name = self._label(source)
        reason = f"{kind} from {name} refused: {owner} is driving this axis"
        if self.throttle.ready(f"driver {name}"):
            self.get_logger().warning(f"{reason} (counted in /diagnostics)")
            self.pub_refused.publish(String(data=f"{name}: {reason}"))

    @staticmethod
    def _gid(info):
        gid = info.get("publisher_gid") if isinstance(info, dict) else None
        return bytes(gid["data"]) if gid and gid.get("data") is not None else None

    def on_chunk(self, msg, info):
        """A VoltageChunk of the stream (piezo/voltage_chunks)."""
        self._take_chunk(api.TOPIC_CHUNKS, info, lambda: api.decode_voltage_chunk(
            msg, self.source.sample_rate))

    def on_waveform(self, msg, info):
        """A Float64MultiArray chunk of the stream (piezo/voltage_waveform, first layout)."""
        self._take_chunk(api.TOPIC_WAVEFORM, info, lambda: api.decode_chunk(msg))

    def _take_chunk(self, topic, info, decode):
        """Queue a chunk of the stream; refuse malformed ones and a second driver's."""
        source = self._source(topic, self._gid(info))
        owner = self._foreign(source)
        if owner:
            self._refuse_driver(source, "waveform chunk", owner)
            return
        try:
            samples, final = decode()
        except ValueError as exc:
            self.source.counts["rejected_chunks"] += 1
            self._refused("waveform chunk", str(exc))
            return
        reason = self.source.push_chunk(samples, final=final)
        if reason:
            self._refused("waveform chunk", reason)
        if source is not None:
            self._take_driver(source)

    def on_setpoint(self, msg, info):
        """Hold a voltage set-point (refused while another source's stream plays)."""
        source = self._source(api.TOPIC_VOLTAGE, self._gid(info))
        owner = self._foreign(source)
        if owner:
            self._refuse_driver(source, "voltage set-point", owner)
            return
        reason = self.source.set_setpoint(msg.data)
        self.driver = None
        if reason:
            self._refused("voltage set-point", reason)

    def on_reset(self, request, response):
        """Put the plant back at rest at zero; the diagnostics' counters start again."""
        self.rig.reset()
        self.source.clear_counts()
        self.late_updates = self.waits = self.refused_drivers = 0
        self.recent.clear()
        self._restart_clock()
        response.success = True
        response.message = "plant at rest at zero"
        self.get_logger().info("reset: plant at rest at zero")
        return response

    # -- state across restarts --------------------------------------------------------------
    def _state_fits(self, data):
        """Load the saved state into the rig; the reason if it does not fit (rig reset)."""
        here = os.path.abspath(self.values["config_file"])
        if data.get("config_file") != here:
            return f"it was saved for {data.get('config_file')!r}, this node simulates {here!r}"
        try:
            self.rig.import_state(data["rig"])
        except (KeyError, TypeError, ValueError) as exc:
            self.rig.reset()
            return f"its plant state does not fit: {exc}"
        return None

    def _restore_state(self):
        if self.state_file.load(self._state_fits) is not None:
            self.get_logger().info(f"state restored from {self.state_file.path}: slider at "
                                   f"{self.sim.snapshot()['x_s']:.9g} m, plate at "
                                   f"{self.source.output:.3f} V")

    def save_state(self):
        """Write the plant state and position to the state file (atomically)."""
        snap = self.sim.snapshot()
        self.state_file.save({"config_file": os.path.abspath(self.values["config_file"]),
                              "slider_position_m": snap["x_s"], "rig": self.rig.export_state()})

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
        src = self.source
        for name in ("latency", "underrun", "slew_rate"):
            if name in accepted:
                setattr(src, name, accepted[name])
        if "max_voltage" in accepted:
            src.max_voltage = (accepted["max_voltage"] if accepted["max_voltage"] > 0 else
                               self.config.max_voltage or DEFAULT_MAX_VOLTAGE)
        if "time_scale" in accepted:
            self.wall0 = self._wall() - self.plant_time() / accepted["time_scale"]
        if "publish_rate" in accepted or "update_rate" in accepted:
            self.next_publish = math.ceil(self.plant_time() * self.values["publish_rate"])
            self.timer = replace_timer(self, self.timer, self._tick_period(), self.on_tick)
        self.apply_housekeeping(accepted)
        if "underrun" in accepted:
            src.underrun = "hold" if accepted["underrun"] == "wait" else accepted["underrun"]

    def _tick_period(self):
        return 1.0 / min(self.values["publish_rate"], self.values["update_rate"])

    def on_tick(self):
        """Advance the rig to the clock; publish the state at each publish instant."""
        fs = self.source.sample_rate
        rate = self.values["publish_rate"]
        target = (self._wall() - self.wall0) * self.values["time_scale"]
        due = int(math.floor(target * rate)) - self.next_publish + 1
        if due > 0 and self.values["underrun"] == "wait":
            due = self._playable_instants(due, rate, fs)
        if due <= 0:
            self._publish_clock()
            return
        if due > 50:
            # far behind (a stalled process): resynchronise rather than run away
            self.late_updates += 1
            due = 50
            self.wall0 = self._wall() - ((self.next_publish + due) / rate
                                         / self.values["time_scale"])
        elif due > 2 * max(1.0, rate / self.values["update_rate"]):
            self.late_updates += 1      # the update came more than one period late
        instants = self.next_publish + np.arange(due)
        rows = self.rig.advance_to(np.maximum(np.rint(instants / rate * fs).astype(np.int64),
                                              self.rig.samples_done))
        stamps_s = instants / rate
        for j in range(due):
            r = rows[j]
            self.pub_state.publish(api.joint_state(self._stamp(stamps_s[j]), r[R_XS],
                                                   r[R_XA], r[R_VS], r[R_VA], r[R_F]))
        if self.pub_monitor is not None:
            monitor = np.column_stack([self.stamp0 * 1e-9 + stamps_s, rows[:, R_V],
                                       rows[:, R_XS], rows[:, R_XA]])
            self.pub_monitor.publish(api.encode_monitor(monitor))
        self.next_publish += due
        self._publish_clock()

    def _playable_instants(self, due, rate, fs):
        """Lock-step: of the due instants, those the stream's samples reach.

        While the stream is late the plant clock waits (up to wait_timeout wall seconds,
        then the amplifier holds its last value and the gap counts as an underrun).
        """
        playable = self.source.playable_samples
        if not math.isfinite(playable):
            self.waiting_since = None
            return due
        instants = self.next_publish + np.arange(due)
        reach = np.rint(instants / rate * fs).astype(np.int64) - self.rig.samples_done
        ok = int(np.count_nonzero(reach <= playable))
        if ok >= due:
            self.waiting_since = None
            return due
        now = time.monotonic()
        if self.waiting_since is None:
            self.waiting_since = now
            self.waits += 1
        if now - self.waiting_since > self.values["wait_timeout"]:
            return due                 # the stream has stopped: hold, count the underrun
        # pause the plant clock at the last instant the samples reach
        self.wall0 = self._wall() - (self.next_publish + ok) / rate / self.values["time_scale"]
        return ok

    def _publish_clock(self):
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=self._stamp(self.plant_time())))

    def _stamp(self, plant_t):
        return api.time_msg(self.stamp0 + int(round(plant_t * 1e9)))

    def on_diagnostics(self):
        """Publish real-time factor, late updates, underruns, stick/slip, rejected inputs."""
        wall, plant = self._wall(), self.plant_time()
        w0, p0 = self.window
        if wall > w0:
            self.rtf = (plant - p0) / (wall - w0)
        self.window = (wall, plant)
        snap = self.sim.snapshot()
        counts = self.source.counts
        rejected = sum(counts[k] for k in ("rejected_chunks", "empty_chunks",
                                           "oversized_chunks", "rejected_setpoints"))
        values = {
            "real_time_factor": f"{self.rtf:.4f}",
            "plant_time_s": f"{plant:.6f}",
            "late_updates": str(self.late_updates),
            "stream_waits": str(self.waits),
            "driver": (self.driver["name"] or "an unnamed publisher") if self.driver else "",
            "refused_driver_inputs": str(self.refused_drivers),
            "callback_errors": str(self.callback_errors),
            "last_callback_error": self.last_callback_error,
            "state_file_saves": str(self.state_file.saves),
            "state_file_refused": self.state_file.refused,
            "state": "stick" if snap["stuck"] else "slip",
            "slider_position_m": f"{snap['x_s']:.6e}",
            "voltage_V": f"{self.source.output:.3f}",
            "input_mode": self.source.mode,
            "buffered_s": f"{self.source.buffered_seconds:.6f}",
            "rejected_inputs": str(rejected),
            "rejected_parameters": str(self.rejected_params),
        }
        values.update({k: str(counts[k]) for k in COUNT_NAMES})
        values["integrator_accepted_steps"] = str(self.sim.counter("accepted"))
        values["integrator_rejected_steps"] = str(self.sim.counter("rejected"))
        hits = self.sim.counter("end_stop")
        if hits > self.end_stop_seen or snap["end_stop"]:
            side = "upper" if snap["x_s"] > 0 else "lower"
            values["end_stop"] = side
        else:
            values["end_stop"] = "none"
        self.end_stop_seen = hits
        values["end_stop_contact_steps"] = str(hits)
        values["travel_m"] = f"{self.config.travel:g}"
        recent = set(self.recent.changed(wall, {
            "rejected": rejected, "clipped": counts["clipped_samples"],
            "underruns": counts["underruns"], "drivers": self.refused_drivers,
            "errors": self.callback_errors, "parameters": self.rejected_params}))
        window = f"in the last {self.recent.window:g} s"
        level = DiagnosticStatus.OK
        message = "running"
        if "errors" in recent:
            level, message = DiagnosticStatus.ERROR, f"callback errors {window}"
        elif abs(self.rtf - self.values["time_scale"]) > 0.05 * self.values["time_scale"]:
            level = DiagnosticStatus.WARN
            message = (f"plant time runs at {self.rtf:.3g} x wall time, not "
                       f"{self.values['time_scale']:g}: the machine is too slow or the "
                       "stream is late")
        elif values["end_stop"] != "none":
            level, message = DiagnosticStatus.WARN, f"slider at the {values['end_stop']} end stop"
        elif recent & {"rejected", "clipped", "underruns", "drivers", "parameters"}:
            level = DiagnosticStatus.WARN
            message = f"inputs refused, clipped or late {window}: " + ", ".join(sorted(recent))
        publish_status(self, self.pub_diag, "slider_sim: plant", level, message, values)


def main(args=None):
    """Console entry point (``ros2 run inertial_slider_ros slider_sim``)."""
    return spin_node(SliderSim, args)


if __name__ == "__main__":
    sys.exit(main())
