"""``waveform_generator``: streams the paper's drives to ``piezo/voltage_chunks``.

Samples at ``sample_rate`` (shared with slider_sim), in chunks, kept ``lead_time`` ahead
of the clock so that the simulator's jitter buffer never runs dry: the steady wall clock,
or with ``use_sim_time`` the ROS clock, which follows slider_sim's /clock (plant time, at
any ``time_scale``). Continuous by default;
a message on ``waveform/steps`` (std_msgs/Int64) runs that many periods, the sign giving
the direction, then the stream stops (its last chunk marked as the end of the burst, so
the simulator holds 0 V without counting an underrun). In a stick-slip driver's terms:
``step_frequency`` and ``amplitude`` and a number of steps on ``waveform/steps``.
Waveform parameters may change at run time; a change takes effect at the next period
boundary. Their defaults are the waveform section of the device file ``config_file``
(the paper's drive in the shipped configs).

With ``output`` ``command`` (the default) the node sends the drive's parameters instead of
its samples: one ``piezo/drive_command`` (inertial_slider_interfaces/DriveCommand, see
:mod:`inertial_slider_ros.control.drive_command`) when slider_sim appears, when a
parameter changes and per ``waveform/steps`` message, and slider_sim generates the drive
itself. While nobody subscribes to ``piezo/drive_command`` but someone does to
``piezo/voltage_chunks`` (for ``fallback_time``: a slider_sim that does not know commands)
it streams the samples as with ``output`` ``samples``.
"""

import math
import sys
import time

from inertial_slider_interfaces.msg import DriveCommand, VoltageChunk
from std_msgs.msg import Int64, String

from ..control.drive_command import TOPIC_DRIVE_COMMAND, DriveSpec
from ..physics.waveforms import SHAPES, PeriodStream, Waveform, vendor_waveform
from . import interface as api
from .common import (ParameterNode, ParameterSpec, accepted_values, declare_all,
                     declare_device, replace_timer, spin_node, validate_updates)

WAVEFORM_KEYS = ("shape", "amplitude", "rise_time", "drop_time", "delay_time", "direction")


def parameter_specs(drive):
    """The node's parameters but config_file (name -> spec).

    ``drive`` is the device file's Waveform, whose values are the defaults.
    """
    return {
        "shape": ParameterSpec(drive.shape, "rise shape of eq. 7", choices=SHAPES),
        "amplitude": ParameterSpec(float(drive.amplitude), "V0 (V)", 0.0, 5000.0),
        "rise_time": ParameterSpec(float(drive.rise_time), "t_r (s)", 1e-6, 10.0),
        "drop_time": ParameterSpec(float(drive.drop_time), "t_d (s)", 1e-7, 10.0),
        "delay_time": ParameterSpec(float(drive.delay_time), "t_D (s)", 0.0, 10.0),
        "direction": ParameterSpec(int(drive.direction), "+1 forward, -1 reverse", -1, 1),
        "step_frequency": ParameterSpec(0.0, "vendor style: steps per second (Hz); > 0 sets "
                                        "rise_time and delay_time from it (the period less "
                                        "the drop, split 4:1 as in the paper); 0 uses them "
                                        "as given", 0.0, 20000.0),
        "sample_rate": ParameterSpec(api.DEFAULT_SAMPLE_RATE, "stream rate (Hz), shared with "
                                     "slider_sim", 1e3, 1e7, read_only=True),
        "chunk_time": ParameterSpec(5e-3, "length of one published chunk (s)", 1e-5, 0.5),
        "lead_time": ParameterSpec(50e-3, "how far the stream runs ahead of the clock (s)",
                                   1e-3, 2.0),
        "continuous": ParameterSpec(True, "stream periods without end (false: only what "
                                    "waveform/steps asks for)"),
        "output": ParameterSpec("command", "command: the drive's parameters on "
                                "piezo/drive_command (samples while slider_sim does not "
                                "subscribe it); samples: the sample stream", read_only=True,
                                choices=("command", "samples")),
        "fallback_time": ParameterSpec(1.0, "output command: stream samples after this long "
                                       "(wall s) with a subscriber on piezo/voltage_chunks "
                                       "but none on piezo/drive_command", 0.0, 60.0),
    }


class WaveformGenerator(ParameterNode):
    """Publishes the drive as a contiguous sample stream."""

    def __init__(self, **kwargs):
        """Declare parameters and start streaming."""
        super().__init__("waveform_generator", **kwargs)
        device, _ = declare_device(self, "device YAML whose waveform section gives the "
                                   "drive's defaults, or a stage file (see axis)")
        self.specs = parameter_specs(device.waveform)
        self.values = declare_all(self, self.specs)
        self.waveform = self._waveform_from(self.values)
        self.stream = PeriodStream(self.values["sample_rate"])
        self.pub = self.create_publisher(VoltageChunk, api.TOPIC_CHUNKS, api.COMMAND_QOS)
        self.create_subscription(Int64, api.TOPIC_STEPS, self.on_steps, api.COMMAND_QOS)
        self.create_subscription(String, api.TOPIC_INPUT_REFUSED, self.on_refused, 10)
        self.refused_by_sim = 0
        self.add_on_set_parameters_callback(self.check_parameters)
        self.add_post_set_parameters_callback(self.apply_parameters)
        self.sent = 0                  # samples published since the stream (re)started
        self.wall0 = None              # clock reading at the stream's (re)start
        self.last_now = None
        self.pub_command = None
        self.mode = "samples"           # what goes out: samples, or command (decided live)
        self.commands_sent = 0
        self.command_listeners = 0      # subscribers of piezo/drive_command last seen
        self.alone_since = None         # wall time since chunks but no commands are heard
        if self.values["output"] == "command":
            self.mode = "undecided"
            self.pub_command = self.create_publisher(DriveCommand, TOPIC_DRIVE_COMMAND,
                                                     api.COMMAND_QOS)
            # parameters and steps are sent when they come; this timer only notices
            # slider_sim (re)appearing: a few wake-ups a second instead of 200
            self.timer = self.create_timer(0.25, self.on_watch)
        else:
            self.timer = self.create_timer(self.values["chunk_time"], self.on_timer)
        self.get_logger().info(f"{self.waveform.shape} drive, {self.waveform.amplitude:g} V, "
                               f"{'continuous' if self.values['continuous'] else 'on demand'}")

    @staticmethod
    def _waveform_from(values, direction=None):
        """The drive the parameters describe (vendor-style when step_frequency > 0)."""
        d = values["direction"] if direction is None else direction
        if values["step_frequency"] > 0:
            return vendor_waveform(values["step_frequency"], values["amplitude"],
                                   values["shape"], values["drop_time"], d)
        return Waveform(**{**{k: values[k] for k in WAVEFORM_KEYS}, "direction": d})

    def _check_waveform(self, accepted):
        merged = {**self.values, **accepted}
        if merged["direction"] == 0:
            return "direction must be +1 or -1"
        try:
            self._waveform_from(merged)
        except ValueError as exc:
            return str(exc)
        return None

    def check_parameters(self, params):
        """On-set: the drive the new values describe must be valid (all or nothing)."""
        return validate_updates(self.specs, params, extra=self._check_waveform)

    def apply_parameters(self, params):
        """Post-set: waveform changes apply from the next period."""
        accepted = accepted_values(self.specs, params)
        self.values.update(accepted)
        if any(k in accepted for k in WAVEFORM_KEYS + ("step_frequency",)):
            self.waveform = self._waveform_from(self.values)
            if self.mode == "command" and self.values["continuous"]:
                self._send_command(DriveSpec.repeating(self.waveform))
        if "continuous" in accepted and self.mode == "command":
            self._send_command(DriveSpec.repeating(self.waveform) if accepted["continuous"]
                               else DriveSpec.stop(self.waveform))
        if "chunk_time" in accepted and self.mode != "command" and \
                self.values["output"] == "samples":
            self.timer = replace_timer(self, self.timer, accepted["chunk_time"],
                                       self.on_timer)

    def on_steps(self, msg):
        """Run |n| periods in the direction of n's sign, then stop."""
        n = int(msg.data)
        if n == 0 or abs(n) > 10_000_000:
            self.get_logger().warning(f"waveform/steps: {n} refused (need 1 <= |n| <= 1e7)")
            return
        if self.values["continuous"]:
            self.values["continuous"] = False
            self.get_logger().info("waveform/steps received: switching to counted periods")
        if self.mode == "command":
            self._send_command(DriveSpec.counted(self.waveform, n * self.values["direction"]))
        else:
            self.stream.add_periods(n)
        self.get_logger().info(f"running {abs(n)} period(s) {'forward' if n > 0 else 'back'}")

    # -- output command ------------------------------------------------------------------
    def _send_command(self, spec):
        msg = DriveCommand(**spec.fields())
        msg.header.frame_id = api.JOINT_NAMES[1]
        self.pub_command.publish(msg)
        self.commands_sent += 1

    def on_watch(self):
        """Follow slider_sim appearing and going (output command); fall back to samples."""
        listeners = self.pub_command.get_subscription_count()
        if listeners and self.mode != "command":
            self.mode, self.alone_since = "command", None
            self.get_logger().info(f"sending the drive as commands on {TOPIC_DRIVE_COMMAND}")
            if self.values["continuous"]:
                self._send_command(DriveSpec.repeating(self.waveform))
            elif self.stream.periods_left:
                # steps asked for before slider_sim was seen: they go as one command
                n = self.stream.periods_left * self.stream.direction
                self.stream.periods_left = 0
                self._send_command(DriveSpec.counted(self.waveform,
                                                     n * self.values["direction"]))
        elif listeners > self.command_listeners and self.values["continuous"]:
            self._send_command(DriveSpec.repeating(self.waveform))   # a new receiver
        self.command_listeners = listeners
        if listeners:
            return
        if self.mode == "command":
            self.mode = "undecided"      # slider_sim went away: wait for the next one
        if self.pub.get_subscription_count() == 0:
            self.alone_since = None
            return
        now = time.monotonic()
        self.alone_since = self.alone_since or now
        if now - self.alone_since >= self.values["fallback_time"]:
            self.get_logger().info(f"nobody subscribes {TOPIC_DRIVE_COMMAND}: streaming "
                                   f"samples on {api.TOPIC_CHUNKS}")
            self.mode = "samples"
            self.timer = replace_timer(self, self.timer, self.values["chunk_time"],
                                       self.on_timer)

    def _factory(self, direction):
        if direction is None:
            return self.waveform
        return self._waveform_from(self.values, direction * self.values["direction"])

    def on_refused(self, msg):
        """slider_sim refused a driver's input: say so if it was this node's."""
        name, _, reason = msg.data.partition(": ")
        if name == self.get_fully_qualified_name():
            self.refused_by_sim += 1
            self.get_logger().warning(f"slider_sim refuses this stream: {reason}")

    def _now(self):
        """Seconds on the clock the stream keeps pace with (None before the first /clock).

        /clock under use_sim_time (plant time when slider_sim publishes it), else the
        steady wall clock.
        """
        if self.get_parameter("use_sim_time").value:
            ns = self.get_clock().now().nanoseconds
            return ns * 1e-9 if ns > 0 else None      # no /clock yet
        return time.monotonic()

    def on_timer(self):
        """Publish chunks until the stream is lead_time ahead of the clock."""
        now = self._now()
        if now is None:
            return
        if self.last_now is not None and now < self.last_now - 1e-3:
            self.wall0, self.sent = None, 0     # the clock went back (a reset): afresh
        self.last_now = now
        fs = self.values["sample_rate"]
        if self.wall0 is None:
            if self.pub.get_subscription_count() == 0:
                return                  # nobody listens yet: do not stream into the void
            self.wall0 = now
        chunk = max(1, int(round(self.values["chunk_time"] * fs)))
        ahead = self.sent / fs - (now - self.wall0)
        if ahead < -0.5:
            # idle for a while (or the process stalled): restart the stream's clock
            self.wall0, self.sent, ahead = now, 0, 0.0
        while ahead < self.values["lead_time"]:
            samples = self.stream.take(chunk, self._factory, self.values["continuous"])
            if samples.size == 0:
                self.wall0, self.sent = None, 0     # idle: the next burst starts afresh
                return
            last = not self.values["continuous"] and self.stream.idle
            self.pub.publish(api.encode_voltage_chunk(samples, last, fs))
            self.sent += samples.size
            ahead = self.sent / fs - (now - self.wall0)
            if not math.isfinite(ahead):
                return


def main(args=None):
    """Console entry point (``ros2 run inertial_slider_ros waveform_generator``)."""
    return spin_node(WaveformGenerator, args)


if __name__ == "__main__":
    sys.exit(main())
