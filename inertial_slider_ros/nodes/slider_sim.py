"""``slider_sim``: the plant in real time over ROS 2 topics.

Subscribes ``piezo/voltage_waveform`` (std_msgs/Float64MultiArray, a sample stream at
``sample_rate``) and ``piezo/voltage`` (std_msgs/Float64, a held set-point); publishes
``slider/joint_states`` (sensor_msgs/JointState, names ``slider`` and ``piezo``) at
``publish_rate``, the same instants batched with the plate voltage on ``slider/monitor``
(std_msgs/Float64MultiArray, :data:`MONITOR_COLUMNS`), ``/diagnostics`` and, with
``publish_clock``, ``/clock``. Service
``slider/reset`` (std_srvs/Trigger). All physics is the core's
(:class:`~inertial_slider_ros.physics.integrator.Simulator` and
:class:`~inertial_slider_ros.physics.drive.VoltageSource`); this node only keeps the
plant in lock-step with the clock and translates messages.
"""

import array
import math
import sys
import time

import numpy as np

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension
from std_srvs.srv import Trigger

from ..physics.config import DEFAULT_MAX_VOLTAGE, default_config_path, load_config
from ..physics.drive import COUNT_NAMES, VoltageSource
from ..physics.run import make_simulator
from .common import (COMMAND_QOS, STATE_QOS, ParameterSpec, Throttle, declare_all,
                     publish_status, replace_timer, spin_node, validate_updates)

#: Default stream rate: 250 kHz puts the paper's 4 us drop on exactly one sample interval.
DEFAULT_SAMPLE_RATE = 250000.0
#: Label of the first layout dimension of a stream chunk that ends a burst: after it the
#: amplifier holds the chunk's last value (no underrun). Other chunks say "samples".
BURST_END_LABEL = "samples_end"
#: Columns of slider/monitor: what a controller needs, batched (one message per update,
#: rather than one joint state per instant, whose callbacks cost a Python node a core).
MONITOR_COLUMNS = ("stamp_s", "voltage_V", "slider_position_m", "piezo_position_m")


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
        "underrun": ParameterSpec("hold", "what the amplifier outputs when the stream runs "
                                  "dry", choices=("hold", "zero")),
        "slew_rate": ParameterSpec(1e8, "amplifier slew rate for set-points (V/s)", 1.0,
                                   1e12),
        "max_voltage": ParameterSpec(-1.0, "plate voltage limit (V); beyond it commands are "
                                     "clipped; -1 takes the config's (default 450 V)",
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


class SliderSim(Node):
    """The simulated positioner."""

    def __init__(self, **kwargs):
        """Declare parameters, load the plant, start the timers."""
        super().__init__("slider_sim", **kwargs)
        self.specs = parameter_specs()
        self.values = declare_all(self, self.specs)
        self.config = load_config(self.values["config_file"])
        self.sim = make_simulator(self.config)
        fs = self.values["sample_rate"]
        max_v = self.values["max_voltage"]
        if max_v < 0:
            max_v = self.config.max_voltage or DEFAULT_MAX_VOLTAGE
        self.source = VoltageSource(fs, max_v, self.values["slew_rate"],
                                    self.values["latency"], self.values["underrun"])
        one_sample = [[1.0 / fs, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]
        self.sim.prepare(one_sample)            # step matrices for the sample interval
        self.sim.advance(one_sample)            # load the compiled kernel before the clock
        self.sim.reset()
        self.throttle = Throttle(1.0)
        self.rejected_params = 0
        self.late_updates = 0
        self.pub_state = self.create_publisher(JointState, "slider/joint_states", STATE_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.pub_clock = (self.create_publisher(Clock, "/clock", 10)
                          if self.values["publish_clock"] else None)
        self.pub_monitor = (self.create_publisher(Float64MultiArray, "slider/monitor",
                                                  STATE_QOS)
                            if self.values["publish_monitor"] else None)
        self.end_stop_seen = 0                   # end-stop contacts counted at diagnostics
        self.create_subscription(Float64MultiArray, "piezo/voltage_waveform",
                                 self.on_waveform, COMMAND_QOS)
        self.create_subscription(Float64, "piezo/voltage", self.on_setpoint, COMMAND_QOS)
        self.create_service(Trigger, "slider/reset", self.on_reset)
        self.add_pre_set_parameters_callback(self.count_invalid_parameters)
        self.add_on_set_parameters_callback(self.on_parameters)
        self._restart_clock()
        self.timer = self.create_timer(self._tick_period(), self.on_tick)
        self.diag_timer = self.create_timer(1.0 / self.values["diagnostics_rate"],
                                            self.on_diagnostics)
        self.get_logger().info(
            f"simulating {self.values['config_file']} ({self.config.actuator['model']} plant, "
            f"{self.config.friction.model} friction), stream at {fs:g} Hz")

    # -- time keeping -------------------------------------------------------------------
    def _wall(self):
        if self.get_parameter("use_sim_time").value and self.pub_clock is None:
            return self.get_clock().now().nanoseconds * 1e-9
        return time.monotonic()

    def _restart_clock(self):
        self.samples_done = 0                    # samples integrated since the (re)start
        self.next_publish = 0                    # index of the next published instant
        self.wall0 = self._wall()
        self.stamp0 = 0 if self.pub_clock else self.get_clock().now().nanoseconds
        self.window = (self.wall0, 0.0)          # (wall, plant time) at the last diagnostics
        self.rtf = 1.0

    def plant_time(self):
        """Plant time since the last (re)start (s)."""
        return self.samples_done / self.source.sample_rate

    # -- callbacks ------------------------------------------------------------------------
    def _refused(self, kind, reason):
        if self.throttle.ready(kind):
            self.get_logger().warning(f"refused {kind}: {reason} (counted in /diagnostics; "
                                      "further ones logged at most once a second)")

    def on_waveform(self, msg):
        """Queue a chunk of the stream; refuse malformed ones."""
        layout = msg.layout.dim
        if layout and layout[0].size not in (0, len(msg.data)):
            self.source.counts["rejected_chunks"] += 1
            self._refused("waveform chunk", "layout size does not match the data length")
            return
        final = bool(layout) and layout[0].label == BURST_END_LABEL
        reason = self.source.push_chunk(msg.data, final=final)
        if reason:
            self._refused("waveform chunk", reason)

    def on_setpoint(self, msg):
        """Hold a voltage set-point."""
        reason = self.source.set_setpoint(msg.data)
        if reason:
            self._refused("voltage set-point", reason)

    def on_reset(self, request, response):
        """Put the plant back at rest at zero."""
        self.sim.reset()
        self.source.reset()
        self._restart_clock()
        response.success = True
        response.message = "plant at rest at zero"
        self.get_logger().info("reset: plant at rest at zero")
        return response

    def count_invalid_parameters(self, params):
        """Count refused updates, including those rclpy's descriptor checks refuse."""
        result, _ = validate_updates(self.specs, params)
        if not result.successful:
            self.rejected_params += 1
            self.get_logger().warning(f"parameter update refused: {result.reason}")
        return params

    def on_parameters(self, params):
        """Validate run-time parameter changes; apply only after success."""
        result, accepted = validate_updates(self.specs, params)
        if not result.successful:
            return result
        self.values.update(accepted)
        src = self.source
        for name in ("latency", "underrun", "slew_rate"):
            if name in accepted:
                setattr(src, name, accepted[name])
        if "max_voltage" in accepted and accepted["max_voltage"] > 0:
            src.max_voltage = accepted["max_voltage"]
        if "time_scale" in accepted:
            self.wall0 = self._wall() - self.plant_time() / accepted["time_scale"]
        if "publish_rate" in accepted or "update_rate" in accepted:
            self.next_publish = math.ceil(self.plant_time() * self.values["publish_rate"])
            self.timer = replace_timer(self, self.timer, self._tick_period(), self.on_tick)
        if "diagnostics_rate" in accepted:
            self.diag_timer = replace_timer(self, self.diag_timer,
                                            1.0 / accepted["diagnostics_rate"],
                                            self.on_diagnostics)
        return result

    def _tick_period(self):
        return 1.0 / min(self.values["publish_rate"], self.values["update_rate"])

    def _merge_block(self):
        """Largest block (<= 64 samples) that divides the samples per publish interval."""
        per = self.source.sample_rate / self.values["publish_rate"]
        if abs(per - round(per)) > 1e-9:
            return 1
        per = int(round(per))
        return max(d for d in range(1, min(64, per) + 1) if per % d == 0)

    def on_tick(self):
        """Advance the plant to the clock; publish the state at each publish instant.

        One integration call per tick: the pieces of all due publish intervals go in
        together (merged blocks never straddle a publish instant) and the states at the
        instants are read from the per-piece output rows.
        """
        fs = self.source.sample_rate
        rate = self.values["publish_rate"]
        target = (self._wall() - self.wall0) * self.values["time_scale"]
        due = int(math.floor(target * rate)) - self.next_publish + 1
        if due <= 0:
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
        bounds = np.rint(instants / rate * fs).astype(np.int64) - self.samples_done
        total = int(bounds[-1])
        if total > 0:
            rows = self.source.pieces(total, block=self._merge_block())
            out, _ = self.sim.advance(rows)
            ends = np.rint(np.cumsum(rows[:, 0]) * fs).astype(np.int64)
            picks = np.searchsorted(ends, bounds)
            self.samples_done += total
        else:
            out, picks = None, None
        monitor = np.empty((due, len(MONITOR_COLUMNS)))
        for j in range(due):
            if out is None or bounds[j] <= 0:
                snap = self.sim.snapshot()
                volts = self.source.output
            else:
                row = out[min(picks[j], out.shape[0] - 1)]
                snap = {"x_s": row[1], "v_s": row[2], "x_a": row[3], "v_a": row[4],
                        "F": row[5]}
                volts = row[7]
            self._publish_snapshot(instants[j] / rate, snap)
            monitor[j, 1:] = volts, snap["x_s"], snap["x_a"]
        if self.pub_monitor is not None:
            monitor[:, 0] = self.stamp0 * 1e-9 + instants / rate    # the states' stamps
            msg = Float64MultiArray()
            msg.layout.dim = [
                MultiArrayDimension(label="instants", size=due, stride=monitor.size),
                MultiArrayDimension(label=",".join(MONITOR_COLUMNS), size=monitor.shape[1],
                                    stride=monitor.shape[1])]
            msg.data = array.array("d", monitor.ravel())
            self.pub_monitor.publish(msg)
        self.next_publish += due
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=self._stamp(self.plant_time())))

    def _stamp(self, plant_t):
        ns = self.stamp0 + int(round(plant_t * 1e9))
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _publish_snapshot(self, plant_t, snap):
        msg = JointState()
        msg.header.stamp = self._stamp(plant_t)
        msg.header.frame_id = "slider_base"
        msg.name = ["slider", "piezo"]
        msg.position = array.array("d", (snap["x_s"], snap["x_a"]))
        msg.velocity = array.array("d", (snap["v_s"], snap["v_a"]))
        msg.effort = array.array("d", (-snap["F"], snap["F"]))
        self.pub_state.publish(msg)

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
            "state": "stick" if snap["stuck"] else "slip",
            "slider_position_m": f"{snap['x_s']:.6e}",
            "voltage_V": f"{self.source.output:.3f}",
            "input_mode": self.source.mode,
            "buffered_s": f"{self.source.buffered_seconds:.6f}",
            "rejected_inputs": str(rejected),
            "rejected_parameters": str(self.rejected_params),
        }
        values.update({k: str(counts[k]) for k in COUNT_NAMES})
        values.update({f"integrator_{k}": str(v) for k, v in
                       zip(("accepted_steps", "rejected_steps"), self.sim.counters[:2])})
        hits = int(self.sim.counters[8])
        if hits > self.end_stop_seen or snap["end_stop"]:
            side = "upper" if snap["x_s"] > 0 else "lower"
            values["end_stop"] = side
        else:
            values["end_stop"] = "none"
        self.end_stop_seen = hits
        values["end_stop_contact_steps"] = str(hits)
        values["travel_m"] = f"{self.config.travel:g}"
        level = DiagnosticStatus.OK
        message = "running"
        if abs(self.rtf - self.values["time_scale"]) > 0.05 * self.values["time_scale"]:
            level, message = DiagnosticStatus.WARN, "plant time does not keep pace"
        elif values["end_stop"] != "none":
            level, message = DiagnosticStatus.WARN, f"slider at the {values['end_stop']} end stop"
        elif rejected or counts["clipped_samples"] or counts["underruns"]:
            level, message = DiagnosticStatus.WARN, "inputs refused, clipped or late"
        publish_status(self, self.pub_diag, "slider_sim: plant", level, message, values)


def main(args=None):
    """Console entry point (``ros2 run inertial_slider_ros slider_sim``)."""
    return spin_node(SliderSim, args)


if __name__ == "__main__":
    sys.exit(main())
