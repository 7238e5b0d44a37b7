"""What the nodes share: declared parameters, their validation, diagnostics, main().

Parameters follow rclpy's pattern: declared with a descriptor (description, range,
read-only), so rclpy itself refuses wrong types, out-of-range numbers and read-only
changes; the node's on-set callback checks once what a descriptor cannot say (the
choices of a string, constraints between parameters); its post-set callback applies the
accepted values. :class:`ParameterNode` counts every refused update, whoever refused it.
"""

import math
import os
import time

import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from .interface import HARDWARE_ID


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
        """None if ``value`` is acceptable, else the reason.

        The full check, as at start-up; for updates rclpy has already applied the
        descriptor (type, range, read-only) and :meth:`check_beyond_descriptor` is enough.
        """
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
        return self.check_beyond_descriptor(name, value)

    def check_beyond_descriptor(self, name, value):
        """What a descriptor cannot enforce: a string's choices, finiteness without a range.

        None if fine, else the reason.
        """
        if self.choices and value not in self.choices:
            return f"{name}={value!r} is not one of {', '.join(self.choices)}"
        if isinstance(value, float) and self.low is None and not math.isfinite(value):
            return f"{name} must be finite"
        return None

    def coerce(self, value):
        """The value in the parameter's own type (an integer given for a float)."""
        if isinstance(self.default, float) and isinstance(value, int) \
                and not isinstance(value, bool):
            return float(value)
        return value


def declare_all(node, specs):
    """Declare every spec on the node; returns the validated values as a dict.

    rclpy applies each descriptor to the start-up value (params file or ``-p``); what it
    cannot check raises ValueError here (the node then exits 2 with one line).
    """
    values = {}
    for name, spec in specs.items():
        param = node.declare_parameter(name, spec.default, spec.descriptor(name))
        value = spec.coerce(param.value)
        reason = spec.check(name, value)
        if reason:
            raise ValueError(f"parameter {reason}")
        values[name] = value
    return values


def validate_updates(specs, params, extra=None):
    """On-set check of a batch of updates, all or nothing, beyond the descriptors.

    rclpy has already refused wrong types, out-of-range numbers and read-only changes;
    this checks each string's choices and then ``extra({name: value})`` (constraints
    between parameters; returns a reason or None). Returns a SetParametersResult.
    """
    accepted = {}
    for p in params:
        spec = specs.get(p.name)
        if spec is None:
            continue                    # rclpy's own (use_sim_time)
        value = spec.coerce(p.value)
        reason = spec.check_beyond_descriptor(p.name, value)
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        accepted[p.name] = value
    reason = extra(accepted) if extra and accepted else None
    if reason:
        return SetParametersResult(successful=False, reason=reason)
    return SetParametersResult(successful=True)


def accepted_values(specs, params):
    """{name: value} of a batch that rclpy has set (post-set), in the specs' types."""
    return {p.name: specs[p.name].coerce(p.value) for p in params if p.name in specs}


def declare_config_file(node, description):
    """Declare the read-only ``config_file`` parameter and return its value.

    Its default is the shipped device file. It is declared first, since the other
    parameters' defaults come from the device it names.
    """
    from ..physics.config import default_config_path
    spec = ParameterSpec(default_config_path(), description, read_only=True)
    return node.declare_parameter("config_file", spec.default,
                                  spec.descriptor("config_file")).value


class ParameterNode(Node):
    """A node that counts (and logs) every refused parameter update.

    rclpy refuses some updates itself (descriptor type, range, read-only) before any
    callback runs; both public setters, which the parameter services call, pass through
    here, so every refusal is counted whoever made it.
    """

    def __init__(self, name, **kwargs):
        """Create the node with no refusals counted."""
        super().__init__(name, **kwargs)
        self.rejected_params = 0

    def _count_refusals(self, results):
        for result in results:
            if not result.successful:
                self.rejected_params += 1
                self.get_logger().warning(f"parameter update refused: {result.reason}")

    def set_parameters(self, parameter_list):
        """As rclpy's, counting the refused updates."""
        results = super().set_parameters(parameter_list)
        self._count_refusals(results)
        return results

    def set_parameters_atomically(self, parameter_list):
        """As rclpy's, counting a refused batch."""
        result = super().set_parameters_atomically(parameter_list)
        self._count_refusals([result])
        return result


def replace_timer(node, timer, period, callback):
    """Cancel and destroy ``timer``; return a new one of ``period`` s (a rate changed)."""
    timer.cancel()
    node.destroy_timer(timer)
    return node.create_timer(period, callback)


def publish_status(node, publisher, name, level, message, values):
    """Publish one DiagnosticStatus (values: str -> str) on /diagnostics, stamped now."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    status = DiagnosticStatus(level=level, name=name, message=message,
                              hardware_id=HARDWARE_ID)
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
