"""Helpers the nodes share: parameter declaration with ranges, validation, QoS, main()."""

import math
import os
import time

import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

#: Reliable, deep queue: losing a drive sample changes the physics.
COMMAND_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE,
                         history=HistoryPolicy.KEEP_LAST, depth=200)
STATE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                       history=HistoryPolicy.KEEP_LAST, depth=50)


class ParameterSpec:
    """One declared parameter: default, description, range, whether it may change live."""

    def __init__(self, default, description, low=None, high=None, choices=None,
                 read_only=False, step=0.0):
        """Describe a parameter; ``low``/``high`` bound numbers, ``choices`` strings."""
        self.default, self.description = default, description
        self.low, self.high, self.choices = low, high, choices
        self.read_only, self.step = read_only, step

    def descriptor(self, name):
        """The ParameterDescriptor ROS shows for this parameter."""
        text = self.description
        if self.choices:
            text += f" (one of: {', '.join(map(str, self.choices))})"
        desc = ParameterDescriptor(name=name, description=text, read_only=self.read_only)
        if isinstance(self.default, bool):
            desc.type = ParameterType.PARAMETER_BOOL
        elif isinstance(self.default, int):
            desc.type = ParameterType.PARAMETER_INTEGER
            if self.low is not None:
                desc.integer_range = [IntegerRange(from_value=int(self.low),
                                                   to_value=int(self.high), step=1)]
        elif isinstance(self.default, float):
            desc.type = ParameterType.PARAMETER_DOUBLE
            if self.low is not None:
                desc.floating_point_range = [FloatingPointRange(
                    from_value=float(self.low), to_value=float(self.high), step=self.step)]
        else:
            desc.type = ParameterType.PARAMETER_STRING
        return desc

    def check(self, name, value):
        """None if ``value`` is acceptable, else the reason."""
        if isinstance(self.default, bool):
            return None if isinstance(value, bool) else f"{name} must be true or false"
        if isinstance(self.default, (int, float)):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return f"{name} must be a number"
            if isinstance(self.default, int) and not isinstance(value, int):
                return f"{name} must be a whole number"
            if not math.isfinite(value):
                return f"{name} must be finite"
            if self.low is not None and not (self.low <= value <= self.high):
                return f"{name}={value} is out of range [{self.low}, {self.high}]"
            return None
        if not isinstance(value, str):
            return f"{name} must be a string"
        if self.choices and value not in self.choices:
            return f"{name}={value!r} is not one of {', '.join(self.choices)}"
        return None


def declare_all(node, specs):
    """Declare every spec on the node; returns the validated values as a dict."""
    values = {}
    for name, spec in specs.items():
        param = node.declare_parameter(name, spec.default, spec.descriptor(name))
        value = param.value
        if isinstance(spec.default, float) and isinstance(value, int) \
                and not isinstance(value, bool):
            value = float(value)
        reason = spec.check(name, value)
        if reason:
            raise ValueError(f"parameter {reason}")
        values[name] = value
    return values


def validate_updates(specs, params, extra=None):
    """Check a batch of parameter updates: every name answered, all or nothing.

    Returns (SetParametersResult, {name: value}) where the dict is empty on refusal.
    """
    accepted = {}
    for p in params:
        spec = specs.get(p.name)
        if spec is None:
            if p.name == "use_sim_time":
                continue
            return SetParametersResult(successful=False,
                                       reason=f"unknown parameter {p.name}"), {}
        if spec.read_only:
            return SetParametersResult(successful=False,
                                       reason=f"{p.name} cannot change at run time"), {}
        value = p.value
        if isinstance(spec.default, float) and isinstance(value, int) \
                and not isinstance(value, bool):
            value = float(value)
        reason = spec.check(p.name, value)
        if reason:
            return SetParametersResult(successful=False, reason=reason), {}
        accepted[p.name] = value
    if extra:
        reason = extra(accepted)
        if reason:
            return SetParametersResult(successful=False, reason=reason), {}
    return SetParametersResult(successful=True), accepted


def replace_timer(node, timer, period, callback):
    """Cancel and destroy ``timer``; return a new one of ``period`` s (a rate changed)."""
    timer.cancel()
    node.destroy_timer(timer)
    return node.create_timer(period, callback)


def publish_status(node, publisher, name, level, message, values):
    """Publish one DiagnosticStatus (values: str -> str) on /diagnostics, stamped now."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    status = DiagnosticStatus(level=level, name=name, message=message,
                              hardware_id="inertial_slider_sim")
    status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    arr = DiagnosticArray(status=[status])
    arr.header.stamp = node.get_clock().now().to_msg()
    publisher.publish(arr)


class Throttle:
    """Log a kind of event at most once per ``period`` seconds (once per burst)."""

    def __init__(self, period=1.0):
        """Start with nothing logged."""
        self.period, self.last = period, {}

    def ready(self, kind):
        """True if a message of this kind may be logged now."""
        now = time.monotonic()
        if now - self.last.get(kind, -math.inf) >= self.period:
            self.last[kind] = now
            return True
        return False


def make_executor():
    """SingleThreadedExecutor; rclpy's C++ EventsExecutor with INERTIAL_SLIDER_EXECUTOR=events.

    The events executor (``rclpy.experimental``) halves position_controller's CPU (its
    Python wait-set rebuild per message is what costs); opt-in while it is experimental.
    """
    if os.environ.get("INERTIAL_SLIDER_EXECUTOR") == "events":
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor()
        except ImportError:
            pass                     # an rclpy without it: the standard executor
    return SingleThreadedExecutor()


def spin_node(node_factory, args=None):
    """Init, spin one node on a SingleThreadedExecutor, shut down cleanly.

    SIGINT and SIGTERM only set a flag that the spin loop checks between callbacks, so
    the context is shut down by this thread after the last callback, never from the
    signal while the executor is taking a message (rclpy's own handler races there and
    can end the process with a RuntimeError). Returns the exit status: 0, or 2 after one
    line on a bad start-up parameter or config.
    """
    import signal
    stop = []

    def request_stop(signum, frame):
        stop.append(signum)

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    previous = {sig: signal.signal(sig, request_stop)
                for sig in (signal.SIGINT, signal.SIGTERM)}
    node = None
    try:
        node = node_factory()
        executor = make_executor()
        executor.add_node(node)
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as exc:
        # a bad parameter or config at start-up: one line, non-zero exit
        print(f"error: {exc}", flush=True)
        return 2
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
