"""``position_controller``: closed-loop moves and open-loop stepping over ROS 2 topics.

Serves the action ``move_to`` (inertial_slider_interfaces/MoveTo: goal accepted or
rejected, feedback while it moves, result with error, settling time, steps and outcome;
cancel stops the move). Subscribes ``slider/target`` (std_msgs/Float64, m: move there in
closed loop), ``joint_commands`` (sensor_msgs/JointState: position targets by joint name,
as ros2_control's topic-based hardware interfaces send them),
``position_controller/steps`` (std_msgs/Int64: that many open-loop steps, the sign
giving the direction) and ``slider/monitor`` (slider_sim's batched read-back: stamp,
plate voltage, slider position, at the joint-state instants); drives ``slider_sim``
with bursts of steps or fine ramps: with ``output`` ``command`` (the default) its steps
go as one parametric ``piezo/drive_command`` (inertial_slider_interfaces/DriveCommand,
see :mod:`inertial_slider_ros.control.drive_command`) per burst and only the fine ramps
(and a ramp back to 0 V before steps) as samples on ``piezo/voltage_chunks``; with
``samples``, or while nobody subscribes to ``piezo/drive_command`` (a slider_sim that
does not know commands), everything as samples on ``piezo/voltage_chunks``; a burst's
last chunk ends it so that its last value is held after it. Publishes its state (idle,
stepping, fine, on_target, failed) on ``position_controller/state`` (std_msgs/String,
latched), the target it accepted on ``position_controller/active_target``
(std_msgs/Float64, latched) and details on ``/diagnostics``. Service ``position_controller/cancel``
(std_srvs/Trigger). The decisions are the core's
(:class:`~inertial_slider_ros.control.controller.PositionController`); this node only
translates (names and layouts: :mod:`inertial_slider_ros.nodes.interface`).
"""

import math
import os
import sys
import time

from action_msgs.msg import GoalStatus
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from inertial_slider_interfaces.action import MoveTo
from inertial_slider_interfaces.msg import DriveCommand, VoltageChunk
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, Int64, String
from std_srvs.srv import Trigger

from ..control.controller import ControllerSettings, PositionController
from ..control.drive_command import TOPIC_DRIVE_COMMAND, command_samples
from ..physics.waveforms import SHAPES
from . import interface as api
from .common import (ParameterNode, ParameterSpec, RecentEvents, StateFile, Throttle,
                     accepted_values, declare_all, declare_device, publish_status,
                     spin_node, validate_updates)

#: Samples per published stream message (50 ms at 250 kHz).
CHUNK_SAMPLES = 12500


def parameter_specs(defaults):
    """The node's parameters; ``defaults`` are ControllerSettings for the device."""
    d = defaults
    return {
        "tolerance": ParameterSpec(d.tolerance, "on target when |target - position| <= this "
                                   "(m)", 1e-12, 1e-3),
        "step_frequency": ParameterSpec(d.step_frequency, "maximum step frequency (Hz); the "
                                        "period less the drop is split 4:1 between rise and "
                                        "delay as in the paper", 0.01, 20000.0),
        "amplitude": ParameterSpec(d.amplitude, "step amplitude (V)", 0.1, 5000.0),
        "shape": ParameterSpec(d.shape, "rise shape of the steps", choices=SHAPES),
        "drop_time": ParameterSpec(d.drop_time, "drop time of a step (s)", 1e-7, 1e-2),
        "stroke_per_volt": ParameterSpec(d.stroke_per_volt, "the plate's free stroke (m/V), "
                                         "the fine mode's model", -1e-6, 1e-6),
        "fine_voltage": ParameterSpec(d.fine_voltage, "fine positioning keeps |V| below this "
                                      "(V)", 0.1, 5000.0),
        "fine_gain": ParameterSpec(d.fine_gain, "fraction of the error one fine move "
                                   "corrects", 0.05, 1.5),
        "fine_slew_rate": ParameterSpec(d.fine_slew_rate, "slew rate of fine ramps (V/s); "
                                        "above ~1e5 V/s the slider slips", 1.0, 1e9),
        "dead_time": ParameterSpec(d.dead_time, "command to measurable effect: transport and "
                                   "slider_sim's latency (s)", 0.0, 2.0),
        "settle_time": ParameterSpec(d.settle_time, "wait after a burst before measuring (s)",
                                     0.0, 2.0),
        "max_batch_time": ParameterSpec(d.max_batch_time, "longest burst of steps between "
                                        "measurements (s)", 1e-3, 0.9),
        "travel_min": ParameterSpec(d.travel_min, "lowest target accepted (m)", -1.0, 1.0),
        "travel_max": ParameterSpec(d.travel_max, "highest target accepted (m)", -1.0, 1.0),
        "move_timeout": ParameterSpec(d.move_timeout, "a move fails after this long (s of "
                                      "plant time)", 0.01, 1e5),
        "sensor_resolution": ParameterSpec(d.sensor_resolution, "position read-out "
                                           "quantisation (m); 0 = ideal", 0.0, 1e-6),
        "voltage_noise": ParameterSpec(d.voltage_noise, "rms noise of the plate-voltage "
                                       "read-back (V), the amplifier's; 0 = ideal", 0.0, 10.0),
        "sample_rate": ParameterSpec(api.DEFAULT_SAMPLE_RATE, "stream rate (Hz), shared with "
                                     "slider_sim", 1e3, 1e7, read_only=True),
        "diagnostics_rate": ParameterSpec(2.0, "/diagnostics rate (Hz)", 0.1, 100.0),
        "feedback_period": ParameterSpec(0.05, "move_to feedback at most this often (s of "
                                         "plant time and of wall time: faster than real "
                                         "time it is sent no more often)", 0.0, 10.0),
        "output": ParameterSpec("command", "how steps are sent: command (one DriveCommand "
                                "per burst, samples while slider_sim does not subscribe "
                                "piezo/drive_command) or samples (always the sample "
                                "stream)", choices=("command", "samples"), read_only=True),
        "diagnostics_window": ParameterSpec(10.0, "/diagnostics levels report what happened "
                                            "in the last this many seconds", 0.5, 3600.0),
        "state_file": ParameterSpec("", "where the target and the learnt step and gain are "
                                    "kept across restarts (YAML); empty: none",
                                    read_only=True),
        "state_save_period": ParameterSpec(1.0, "how often the state file is written (wall "
                                           "s)", 0.05, 3600.0),
    }


SETTING_NAMES = tuple(f for f in ControllerSettings.__dataclass_fields__)


def _mark_executing(goal_handle):
    """Move an accepted goal to EXECUTING without starting its execute callback.

    rclpy's public ``execute()`` does both; the state change alone is its private
    ``_update_state`` (rclpy of ROS 2 Kilted). A goal being cancelled stays CANCELING.
    """
    if not goal_handle.is_cancel_requested:
        goal_handle._update_state(_rclpy.GoalEvent.EXECUTE)


class PositionControllerNode(ParameterNode):
    """Closed-loop positioning of the simulated slider."""

    def __init__(self, **kwargs):
        """Read the device, declare parameters, wire topics."""
        super().__init__("position_controller", **kwargs)
        device, axis = declare_device(self, "device YAML the defaults (stroke, travel, "
                                      "drive shape) come from, or a stage file (see axis)")
        defaults = ControllerSettings.for_config(device)
        self.specs = parameter_specs(defaults)
        self.values = declare_all(self, self.specs)
        self.ctrl = PositionController(ControllerSettings(
            **{k: self.values[k] for k in SETTING_NAMES if k in self.values}),
            parametric=self.values["output"] == "command", incline=device.incline)
        self.throttle = Throttle(1.0)
        self.rejected_monitor = 0              # malformed slider/monitor messages
        self.refused_by_sim = 0                # bursts slider_sim refused (another driver)
        self.latest = None                     # (plant time s, position m)
        self.recent = RecentEvents(self.values["diagnostics_window"])
        self.state_file = StateFile(self.values["state_file"], "position_controller",
                                    self.get_logger())
        self.resume_target = None              # a saved move to resume at the first monitor
        self._restore_state()
        self.pub_stream = self.create_publisher(VoltageChunk, api.TOPIC_CHUNKS,
                                                api.COMMAND_QOS)
        self.pub_command = (self.create_publisher(DriveCommand, TOPIC_DRIVE_COMMAND,
                                                  api.COMMAND_QOS)
                            if self.ctrl.parametric else None)
        self.sent_as = None                    # "command" or "samples": how steps went last
        self.pub_state = self.create_publisher(String, api.TOPIC_CONTROLLER_STATE,
                                               api.LATCHED_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, api.TOPIC_DIAGNOSTICS, 10)
        self.pub_target = self.create_publisher(Float64, api.TOPIC_ACTIVE_TARGET,
                                                api.LATCHED_QOS)
        self.create_subscription(Float64MultiArray, api.TOPIC_MONITOR, self.on_monitor,
                                 api.STATE_QOS)
        self.create_subscription(Float64, api.TOPIC_TARGET, self.on_target, api.COMMAND_QOS)
        self.create_subscription(Int64, api.TOPIC_CONTROLLER_STEPS, self.on_steps,
                                 api.COMMAND_QOS)
        self.create_service(Trigger, api.SERVICE_CANCEL, self.on_cancel)
        self.create_subscription(String, api.TOPIC_INPUT_REFUSED, self.on_refused, 10)
        self.create_subscription(JointState, api.TOPIC_JOINT_COMMANDS, self.on_joint_commands,
                                 api.COMMAND_QOS)
        self.rejected_joint_commands = 0
        self.goal = None                        # the move_to goal under way (a dict)
        self._results = {}                      # goal id -> result of an ended goal
        # the axis a move_to goal may name (besides empty)
        self.axis = axis or self.get_namespace().strip("/")
        self.action = ActionServer(self, MoveTo, api.ACTION_MOVE_TO,
                                   execute_callback=self._deliver_result,
                                   goal_callback=self.on_goal,
                                   handle_accepted_callback=self.on_goal_accepted,
                                   cancel_callback=lambda handle: CancelResponse.ACCEPT)
        self.add_on_set_parameters_callback(self.check_parameters)
        self.add_post_set_parameters_callback(self.apply_parameters)
        self.diag_timer = self.create_timer(1.0 / self.values["diagnostics_rate"],
                                            self.on_diagnostics)
        self.save_timer = (self.create_timer(self.values["state_save_period"],
                                             self.save_state)
                           if self.values["state_file"] else None)
        self._published_state = None
        self._publish_state()
        self.get_logger().info(
            f"ready: {defaults.shape} steps at {self.values['step_frequency']:.4g} Hz, "
            f"{self.values['amplitude']:g} V; tolerance {self.values['tolerance']:g} m; "
            f"travel [{self.values['travel_min']:g}, {self.values['travel_max']:g}] m")

    # -- state across restarts --------------------------------------------------------------
    @staticmethod
    def _state_fits(data):
        for key in ("target_m", "step_estimate_m", "gain_estimate_m_per_V"):
            value = data.get(key)
            if value is not None and not (isinstance(value, (int, float))
                                          and math.isfinite(value)):
                return f"{key} = {value!r} is not a finite number or null"
        return None

    def _restore_state(self):
        data = self.state_file.load(self._state_fits)
        if data is None:
            return
        self.ctrl.step_estimate = data.get("step_estimate_m")
        gain = data.get("gain_estimate_m_per_V")
        if gain is not None and self.ctrl.settings.stroke_per_volt * gain > 0:
            self.ctrl.gain_estimate = gain
        target = data.get("target_m")
        if target is not None and not self.ctrl.check_target(target):
            self.resume_target = float(target)
        self.get_logger().info(
            f"state restored from {self.state_file.path}: target "
            f"{'none' if self.resume_target is None else f'{self.resume_target:.9g} m'}, "
            f"step {self.ctrl.step_estimate}, gain {self.ctrl.gain_estimate}")

    def save_state(self):
        """Write the target and the learnt step and gain to the state file (atomically)."""
        move = self.ctrl.move
        active = move is not None and self.ctrl.state in ("stepping", "fine", "on_target")
        target = move.target if active else self.resume_target
        self.state_file.save({"target_m": target, "state": self.ctrl.state,
                              "step_estimate_m": self.ctrl.step_estimate,
                              "gain_estimate_m_per_V": self.ctrl.gain_estimate})

    def on_shutdown(self):
        """Save the state one last time (spin_node calls this before destroying the node)."""
        if self.values["state_file"]:
            self.save_state()

    def on_refused(self, msg):
        """slider_sim refused this node's bursts (another driver holds the axis): log it."""
        name, _, reason = msg.data.partition(": ")
        if name == self.get_fully_qualified_name():
            self.refused_by_sim += 1
            self.get_logger().warning(f"slider_sim refuses this controller's bursts: {reason}")

    # -- inputs ---------------------------------------------------------------------------
    def on_monitor(self, msg):
        """New measurements (a batch of instants): read back the voltage, then decide."""
        try:
            rows = api.decode_monitor(msg)
        except ValueError as exc:
            self.rejected_monitor += 1
            self._refuse("monitor message", str(exc))
            return
        ctrl = self.ctrl
        stamp, x = float(rows[-1, api.M_STAMP]), float(rows[-1, api.M_SLIDER])
        if self.resume_target is not None:
            target, self.resume_target = self.resume_target, None
            if not ctrl.set_target(target, float(rows[0, api.M_STAMP]),
                                   float(rows[0, api.M_SLIDER])):
                self.get_logger().info(f"resuming the saved move to {target:.9g} m")
                self.pub_target.publish(Float64(data=target))
        move = ctrl.move
        seen = len(move.history) if move is not None else 0
        # every instant in turn, as the offline loop sees them (read-back, then decide),
        # so that a decision falls on the same instant whatever the batching
        for t, volts, xi in rows[:, [api.M_STAMP, api.M_VOLTAGE, api.M_SLIDER]].tolist():
            ctrl.observe_voltage(t, volts)
            if ctrl.due(t):
                self._send(ctrl.update(t, xi))
        self.latest = (stamp, x)
        if move is not None and len(move.history) > seen:
            t, kind, pos, err, arg = move.history[-1]
            what = f"{arg:+d} steps" if kind == "steps" else f"fine ramp to {arg:.2f} V"
            self.get_logger().debug(f"t={t:.4f} s at {pos:.9g} m, error {err:.3g} m: {what}")
        self._publish_state()
        self._goal_progress(stamp, x)

    # -- the move_to action ---------------------------------------------------------------
    def on_goal(self, goal):
        """Accept a goal for this axis with a finite target inside the travel."""
        reason = None
        if goal.axis not in ("", self.axis):
            reason = f"axis {goal.axis!r} is not this controller's ({self.axis or 'none'})"
        else:
            reason = self.ctrl.check_target(goal.target)
        if reason:
            self.ctrl.refuse(reason)
            self._refuse("move_to goal", reason)
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def on_goal_accepted(self, goal_handle):
        """Start an accepted move now; its result goes out when the move ends (_end_goal).

        No execute coroutine waits for the move: a callback task left pending is resumed
        at every spin of the executor (the EventsExecutor's spin_once returns at once
        while one is pending), which kept this node at a full core for the whole move
        (0.99 of a core against 0.12, measured with `benchmarks/closed_loop.py`'s
        goals). The goal is marked executing here, and the execute callback runs only
        once the outcome is known, to hand over the result.
        """
        try:
            target = float(goal_handle.request.target)
            self._end_goal("aborted", "preempted by a new move_to goal")
            now, x = self.latest if self.latest is not None else (None, None)
            reason = self.ctrl.set_target(target, now, x)
            if reason:
                self._finish(goal_handle, "aborted", MoveTo.Result(
                    position=math.nan if x is None else x, error=math.nan,
                    settling_time=math.nan, steps=0, outcome=reason))
                return
            self.get_logger().info(f"move_to {target:.9g} m accepted")
            _mark_executing(goal_handle)
            self.pub_target.publish(Float64(data=target))
            self.goal = {"handle": goal_handle, "feedback_at": -math.inf,
                         "feedback_wall": -math.inf}
            self._publish_state()
        except Exception as exc:  # noqa: BLE001 - the goal must end, the node go on
            # no execute callback waits to catch this: end the goal here with the reason
            self.callback_failed("move_to goal", exc)
            if self.goal is not None and self.goal["handle"] is goal_handle:
                self.goal = None
            self._finish(goal_handle, "aborted", MoveTo.Result(
                position=math.nan, error=math.nan, settling_time=math.nan, steps=0,
                outcome=f"error: {type(exc).__name__}: {exc}"))

    def _finish(self, goal_handle, how, result):
        """Give a goal its terminal state (if it has none yet) and hand its result over."""
        if goal_handle.is_active:
            if goal_handle.status == GoalStatus.STATUS_ACCEPTED:
                _mark_executing(goal_handle)
            getattr(goal_handle, {"succeeded": "succeed", "aborted": "abort",
                                  "canceled": "canceled"}[how])()
        self._hand_over(goal_handle, result)

    def _hand_over(self, goal_handle, result):
        """Run the execute callback of a goal that has ended: it returns ``result``."""
        self._results[bytes(goal_handle.goal_id.uuid)] = result
        self.action.notify_execute(goal_handle, None)

    def _deliver_result(self, goal_handle):
        """The execute callback: the goal has its terminal state; return its result."""
        return self._results.pop(bytes(goal_handle.goal_id.uuid), MoveTo.Result())

    def _result(self, outcome):
        move = self.ctrl.move
        x = self.latest[1] if self.latest is not None else math.nan
        if move is None:
            return MoveTo.Result(position=x, error=math.nan, settling_time=math.nan, steps=0,
                                 outcome=outcome)
        return MoveTo.Result(position=x, error=float(move.error),
                             settling_time=float(move.settling_time), steps=int(move.steps),
                             outcome=outcome)

    def _end_goal(self, how, outcome, result=None):
        """Finish the goal under way: ``how`` is succeeded, aborted or canceled.

        ``result``: the goal's result made beforehand (a move that replaces the goal's
        must not lend it its figures); by default from the move under way.
        """
        goal, self.goal = self.goal, None
        if goal is None:
            return
        self._finish(goal["handle"], how, result or self._result(outcome))

    def _goal_progress(self, stamp, x):
        """Feedback, cancellation and the end of the goal under way, at each measurement."""
        goal = self.goal
        if goal is None:
            return
        handle, move = goal["handle"], self.ctrl.move
        if handle.is_cancel_requested:
            self._end_goal("canceled", "canceled")     # the result has the move's figures
            self.ctrl.cancel()
            self._publish_state()
            return
        if move is None:
            self._end_goal("aborted", "the move was ended by another command")
            return
        period = self.values["feedback_period"]
        wall = time.monotonic()
        if stamp - goal["feedback_at"] >= period and wall - goal["feedback_wall"] >= period:
            goal["feedback_at"], goal["feedback_wall"] = stamp, wall
            handle.publish_feedback(MoveTo.Feedback(
                position=x, error=float(move.target - x), state=self.ctrl.state,
                steps=int(move.steps)))
        if self.ctrl.state == "on_target":
            self._end_goal("succeeded", "on_target")
        elif self.ctrl.state == "failed":
            self._end_goal("aborted", move.reason)

    # -- ros2_control's topic-based hardware interface --------------------------------------
    def on_joint_commands(self, msg):
        """Position targets by joint name: ``slider`` moves there; other names refused.

        A hardware interface sends the same command again at its update rate; a command
        within half the tolerance of the target under way changes nothing.
        """
        for i, name in enumerate(msg.name):
            if name != api.JOINT_NAMES[0]:
                reason = (f"joint {name!r} cannot be commanded (the plate follows the "
                          "voltage)" if name in api.JOINT_NAMES else
                          f"{name!r} is not a joint of this axis ({api.JOINT_NAMES[0]})")
                self.rejected_joint_commands += 1
                self.ctrl.refuse(reason)
                self._refuse("joint command", reason)
                continue
            if i >= len(msg.position):
                self.rejected_joint_commands += 1
                self.ctrl.refuse("joint command without a position")
                continue
            target = float(msg.position[i])
            move = self.ctrl.move
            if move is not None and math.isfinite(target) and \
                    abs(target - move.target) <= 0.5 * self.ctrl.settings.tolerance:
                continue
            self.on_target(Float64(data=target))

    def on_target(self, msg):
        """Start a closed-loop move, or refuse the target with a reason."""
        now, x = self.latest if self.latest is not None else (None, None)
        outcome = "preempted by a target on slider/target"
        preempted = self._result(outcome) if self.goal is not None else None
        reason = self.ctrl.set_target(msg.data, now, x)
        if reason:
            self._refuse("target", reason)
            return
        self._end_goal("aborted", outcome, preempted)
        where = (f"from {x:.9g} m" if x is not None else
                 "from the first measurement on slider/monitor")
        self.get_logger().info(f"moving to {msg.data:.9g} m ({where})")
        self.pub_target.publish(Float64(data=float(msg.data)))
        self._publish_state()

    def on_steps(self, msg):
        """Open-loop stepping: |n| steps in the direction of n's sign.

        Needs no measurement: the steps start with the next slider/monitor message.
        """
        reason = self.ctrl.open_loop(int(msg.data))
        if reason:
            self._refuse("steps", reason)
            return
        self.get_logger().info(f"open loop: {msg.data} step(s)")
        self._publish_state()

    def on_cancel(self, request, response):
        """Stop the move; the plate keeps its voltage."""
        self._end_goal("aborted", "cancelled by position_controller/cancel")
        self.ctrl.cancel()
        self._publish_state()
        response.success = True
        response.message = (f"cancelled: a burst in flight (at most max_batch_time) still "
                            f"plays, then {self.ctrl.volts:.3f} V is held")
        return response

    def _refuse(self, kind, reason):
        if self.throttle.ready(kind):
            self.get_logger().warning(f"refused {kind}: {reason} (counted in /diagnostics)")

    # -- outputs --------------------------------------------------------------------------
    def _send(self, commands):
        fs = self.ctrl.settings.sample_rate
        as_commands = self.pub_command is not None and \
            self.pub_command.get_subscription_count() > 0
        for kind, what, final in commands:
            if kind == "drive":
                self._say_output("command" if as_commands else "samples")
                if as_commands:
                    msg = DriveCommand(**what.fields())
                    msg.header.frame_id = api.JOINT_NAMES[1]
                    self.pub_command.publish(msg)
                    continue
                samples = command_samples(what, fs)
            else:
                samples = what
            for k in range(0, samples.size, CHUNK_SAMPLES):
                last = final and k + CHUNK_SAMPLES >= samples.size
                self.pub_stream.publish(api.encode_voltage_chunk(
                    samples[k:k + CHUNK_SAMPLES], last, fs))

    def _say_output(self, how):
        if how != self.sent_as:
            self.sent_as = how
            self.get_logger().info(
                "steps go as parametric drive commands on " + TOPIC_DRIVE_COMMAND
                if how == "command" else "steps go as samples on " + api.TOPIC_CHUNKS +
                (" (nobody subscribes " + TOPIC_DRIVE_COMMAND + ")"
                 if self.pub_command is not None else ""))

    def _publish_state(self):
        if self.ctrl.state != self._published_state:
            self._published_state = self.ctrl.state
            self.pub_state.publish(String(data=self.ctrl.state))
            move = self.ctrl.move
            if self.ctrl.state == "on_target" and move is not None:
                self.get_logger().info(f"on target {move.target:.9g} m: error "
                                       f"{move.error:.3g} m after {move.settling_time:.3f} s")
            elif self.ctrl.state == "failed" and move is not None:
                self.get_logger().error(f"move to {move.target:.9g} m failed: {move.reason}")

    # -- parameters -----------------------------------------------------------------------
    def _check_settings(self, accepted):
        changes = {k: v for k, v in accepted.items() if k in SETTING_NAMES}
        try:
            ControllerSettings(**{**self.ctrl.settings.__dict__, **changes}).check()
        except (TypeError, ValueError) as exc:
            return str(exc)
        return None

    def check_parameters(self, params):
        """On-set: the settings the new values make must be valid (all or nothing)."""
        return validate_updates(self.specs, params, extra=self._check_settings)

    def apply_parameters(self, params):
        """Post-set: apply the accepted values; they take effect from the next burst."""
        accepted = accepted_values(self.specs, params)
        self.values.update(accepted)
        changes = {k: v for k, v in accepted.items() if k in SETTING_NAMES}
        if changes:
            self.ctrl.update_settings(**changes)
        self.apply_housekeeping(accepted)

    def on_diagnostics(self):
        """State, target, error, steps, settling time, refusals."""
        if self.goal is not None and self.goal["handle"].is_cancel_requested:
            self._end_goal("canceled", "canceled")  # while no measurement arrives
            self.ctrl.cancel()
            self._publish_state()
        values = self.ctrl.status()
        values["rejected_parameters"] = str(self.rejected_params)
        values["rejected_monitor_messages"] = str(self.rejected_monitor)
        values["measured_position_m"] = "" if self.latest is None else f"{self.latest[1]:.9e}"
        values["refused_by_slider_sim"] = str(self.refused_by_sim)
        values["rejected_joint_commands"] = str(self.rejected_joint_commands)
        values["move_to_goal"] = "" if self.goal is None else \
            f"{self.goal['handle'].request.target:.9e}"
        values["callback_errors"] = str(self.callback_errors)
        values["last_callback_error"] = self.last_callback_error
        values["state_file_saves"] = str(self.state_file.saves)
        values["state_file_refused"] = self.state_file.refused
        values["steps_sent_as"] = self.sent_as or ""
        recent = self.recent.changed(self.get_clock().now().nanoseconds * 1e-9, {
            "targets": self.ctrl.refused, "parameters": self.rejected_params,
            "monitor": self.rejected_monitor, "slider_sim": self.refused_by_sim,
            "errors": self.callback_errors})
        window = f"in the last {self.recent.window:g} s"
        state = self.ctrl.state
        if state == "failed":
            level, message = DiagnosticStatus.ERROR, f"move failed: {self.ctrl.move.reason}"
        elif "errors" in recent:
            level, message = DiagnosticStatus.ERROR, f"{state}; callback errors {window}"
        elif recent:
            level = DiagnosticStatus.WARN
            message = f"{state}; refused {window}: " + ", ".join(sorted(recent))
        else:
            level, message = DiagnosticStatus.OK, state
        publish_status(self, self.pub_diag, "position_controller: move", level, message, values)


def main(args=None):
    """Console entry point (``ros2 run inertial_slider_ros position_controller``).

    Spins on rclpy's EventsExecutor unless INERTIAL_SLIDER_EXECUTOR says otherwise (any
    other value: the SingleThreadedExecutor): this node wakes for every slider/monitor
    message, and the standard executor's wait-set rebuild per wake-up is most of its CPU.
    """
    os.environ.setdefault("INERTIAL_SLIDER_EXECUTOR", "events")
    return spin_node(PositionControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
