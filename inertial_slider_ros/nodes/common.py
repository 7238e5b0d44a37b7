"""What the nodes share: declared parameters, their validation, diagnostics, main().

Parameters follow rclpy's pattern: declared with a descriptor (description, range,
read-only), so rclpy itself refuses wrong types, out-of-range numbers and read-only
changes; the node's on-set callback checks once what a descriptor cannot say (the
choices of a string, constraints between parameters); its post-set callback applies the
accepted values. :class:`ParameterNode` counts every refused update, whoever refused it.
"""

import faulthandler
import functools
import math
import os
import time

import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.action import ActionClient, ActionServer
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from .interface import HARDWARE_ID


#: seconds after a stop request when a node still shutting down dumps its threads' stacks
SHUTDOWN_TRACE_AFTER = 3.0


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
            if self.low is not None and not (self.low <= value <= self.high) and not \
                    any(math.isclose(value, b, rel_tol=1e-6) for b in (self.low, self.high)):
                # (rclpy's descriptor check accepts 1e-6 relative beyond a bound: so do we)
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


#: The ``axis`` parameter of the drivers (declared by :func:`declare_device`).
AXIS_SPEC = ParameterSpec("", "the axis this node drives: with a stage file as config_file, "
                          "its device with the stage's overrides (payload, incline, "
                          "preload, seed); empty: the node's namespace", read_only=True)


def declare_device(node, description):
    """Declare ``config_file`` and ``axis`` (read-only); return (device config, axis).

    ``config_file`` is a device file, or a stage file whose axis ``axis`` (empty: the
    node's namespace, ``/z`` -> ``z``) this node drives: that axis's device with the
    stage's overrides and seed, as slider_sim simulates it. With a device file the axis
    selects nothing (it is only the name a position_controller's goals may use). Raises
    ConfigError naming the problem (a stage file's error lists its axes).
    """
    from ..physics.stage import load_stage
    path = declare_config_file(node, description)
    axis = node.declare_parameter("axis", AXIS_SPEC.default, AXIS_SPEC.descriptor("axis")).value
    stage = load_stage(path)
    if not stage.is_stage:
        return stage.axes[0].config, axis
    return stage.axis(axis or node.get_namespace().strip("/")).config, axis


class ParameterNode(Node):
    """A node that counts refused parameter updates and survives its own callbacks.

    rclpy refuses some updates itself (descriptor type, range, read-only) before any
    callback runs; both public setters, which the parameter services call, pass through
    here, so every refusal is counted whoever made it. Every callback the node registers
    (subscriptions, timers, services, parameter callbacks) is guarded: an exception is
    logged with its traceback, counted in :attr:`callback_errors`, and the node goes on.
    """

    def __init__(self, name, **kwargs):
        """Create the node with nothing counted."""
        super().__init__(name, **kwargs)
        self.rejected_params = 0
        self.callback_errors = 0
        self.last_callback_error = ""
        self._error_throttle = Throttle(5.0)

    def __init_subclass__(cls, **kwargs):
        """Wrap each subclass's constructor: a half-built node is destroyed when it raises.

        A bad config or a refused start-up parameter raises after rclpy created the node;
        without this its rcl handles would outlive the caller's context and be freed later
        by the garbage collector (rclpy handles freed in arbitrary order after their
        context has shut down can end the process with a segmentation fault).
        """
        super().__init_subclass__(**kwargs)
        init = cls.__dict__.get("__init__")
        if init is None:
            return

        @functools.wraps(init)
        def guarded_init(self, *args, **kw):
            try:
                init(self, *args, **kw)
            except BaseException:
                self._destroy_half_built()
                raise

        cls.__init__ = guarded_init

    def _destroy_half_built(self):
        """destroy_node once, whatever part of the constructor ran."""
        if self.__dict__.get("_half_built_destroyed"):
            return
        self.__dict__["_half_built_destroyed"] = True
        try:
            self.destroy_node()
        except Exception:  # noqa: BLE001 - rclpy's Node.__init__ itself may have failed
            pass

    def destroy_node(self):
        """Destroy the node's action servers and clients, then the node.

        rclpy's Node.destroy_node leaves action servers and clients to the garbage
        collector, which may free them after the context has shut down.
        """
        try:
            for waitable in list(self.waitables):
                if isinstance(waitable, (ActionServer, ActionClient)):
                    waitable.destroy()
        finally:
            super().destroy_node()

    # -- parameters ------------------------------------------------------------------------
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

    # -- guarded callbacks -----------------------------------------------------------------
    def callback_failed(self, where, exc):
        """Log an exception raised in a callback (with traceback) and count it."""
        import traceback
        self.callback_errors += 1
        self.last_callback_error = f"{where}: {type(exc).__name__}: {exc}"
        if self._error_throttle.ready(where):
            self.get_logger().error(
                f"exception in {where} (counted in /diagnostics, the node goes on):\n"
                + "".join(traceback.format_exception(exc)))

    def _guard(self, callback, where, failed=None):
        """``callback`` wrapped so that an exception is counted and does not escape."""
        import functools
        import inspect
        try:
            required = [p for p in inspect.signature(callback).parameters.values()
                        if p.default is inspect.Parameter.empty]
            two = len(required) == 2
        except (TypeError, ValueError):
            two = False
        if two:
            @functools.wraps(callback)
            def guarded(a, b):
                try:
                    return callback(a, b)
                except Exception as exc:  # noqa: BLE001 - a callback must not end the node
                    self.callback_failed(where, exc)
                    return failed(a, b, exc) if failed else None
        else:
            @functools.wraps(callback)
            def guarded(*args):
                try:
                    return callback(*args)
                except Exception as exc:  # noqa: BLE001 - a callback must not end the node
                    self.callback_failed(where, exc)
                    return failed(*args, exc) if failed else None
        return guarded

    def create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
        """As rclpy's, with the callback guarded."""
        return super().create_subscription(msg_type, topic,
                                           self._guard(callback, f"subscription {topic}"),
                                           qos_profile, **kwargs)

    def create_timer(self, timer_period_sec, callback, callback_group=None, clock=None,
                     **kwargs):
        """As rclpy's, with the callback guarded and, by default, on the steady clock.

        The nodes' timers pace work against wall time; under use_sim_time a timer on the
        ROS clock would stop with /clock, and a simulator waiting for its stream (lock
        step) would then wait for ever.
        """
        from rclpy.clock import Clock, ClockType
        name = getattr(callback, "__name__", "timer")
        return super().create_timer(timer_period_sec, self._guard(callback, f"timer {name}"),
                                    callback_group=callback_group,
                                    clock=clock or Clock(clock_type=ClockType.STEADY_TIME),
                                    **kwargs)

    def create_service(self, srv_type, srv_name, callback, **kwargs):
        """As rclpy's, with the callback guarded: a failure answers success = false."""
        def failed(request, response, exc):
            if hasattr(response, "success"):
                response.success = False
            if hasattr(response, "message"):
                response.message = f"failed: {type(exc).__name__}: {exc}"
            return response
        return super().create_service(srv_type, srv_name,
                                      self._guard(callback, f"service {srv_name}", failed),
                                      **kwargs)

    def add_on_set_parameters_callback(self, callback):
        """As rclpy's, guarded: a failing check refuses the update with the reason."""
        def failed(params, exc):
            return SetParametersResult(successful=False,
                                       reason=f"check failed: {type(exc).__name__}: {exc}")
        return super().add_on_set_parameters_callback(
            self._guard(callback, "parameter check", failed))

    def add_post_set_parameters_callback(self, callback):
        """As rclpy's, guarded."""
        return super().add_post_set_parameters_callback(
            self._guard(callback, "parameter update"))

    def apply_housekeeping(self, accepted):
        """Apply the parameters every node shares.

        The diagnostics rate and window and the state save period (the node's
        ``diag_timer``, ``recent`` and ``save_timer``).
        """
        if "diagnostics_rate" in accepted:
            self.diag_timer = replace_timer(self, self.diag_timer,
                                            1.0 / accepted["diagnostics_rate"],
                                            self.on_diagnostics)
        if "diagnostics_window" in accepted:
            self.recent.window = accepted["diagnostics_window"]
        if "state_save_period" in accepted and getattr(self, "save_timer", None) is not None:
            self.save_timer = replace_timer(self, self.save_timer,
                                            accepted["state_save_period"], self.save_state)

    def hardware_id(self):
        """This node's hardware_id in /diagnostics."""
        return f"{HARDWARE_ID}:{self.get_fully_qualified_name()}"


class RecentEvents:
    """Which counters grew within the last ``window`` seconds (diagnostics of the present).

    Counters stay cumulative in /diagnostics; the level follows what happened recently,
    so it returns to OK once the cause is gone.
    """

    def __init__(self, window=10.0):
        """Remember counter values for ``window`` seconds."""
        self.window = float(window)
        self.history = []            # (time s, {name: value})

    def changed(self, now, counts):
        """Names whose value differs from ``window`` seconds ago (or from the first seen)."""
        self.history.append((now, dict(counts)))
        while len(self.history) > 2 and self.history[1][0] <= now - self.window:
            self.history.pop(0)
        old = self.history[0][1]
        return [k for k, v in counts.items() if v != old.get(k, 0)]

    def clear(self):
        """Forget the history (a reset: counters start again from zero)."""
        self.history = []


class StateFile:
    """A node's persistent state: a small YAML file written atomically, read at start.

    A missing file starts fresh; a corrupt or foreign one is refused with one clear line
    (the node starts fresh and the file stays as it is until the first good save replaces
    it).
    """

    FORMAT = "inertial_slider_ros state"

    def __init__(self, path, kind, logger):
        """``kind`` names the owner (``slider_sim``, ``position_controller``)."""
        self.path, self.kind, self.logger = path, kind, logger
        self.saves = 0
        self.refused = ""

    def load(self, check=None):
        """The saved fields (a dict), or None. ``check(data)`` returns a reason or None."""
        import yaml
        if not self.path or not os.path.exists(self.path):
            return None
        try:
            with open(self.path, encoding="utf-8") as handle:
                data = yaml.safe_load(handle)
            if not isinstance(data, dict) or data.get("format") != self.FORMAT:
                raise ValueError("not a state file of inertial_slider_ros")
            if data.get("kind") != self.kind:
                raise ValueError(f"a state file of {data.get('kind')!r}, not {self.kind}")
            reason = check(data) if check else None
            if reason:
                raise ValueError(reason)
        except (OSError, ValueError, TypeError, KeyError, yaml.YAMLError) as exc:
            self.refused = str(exc).splitlines()[0]
            self.logger.error(f"state_file {self.path} refused ({self.refused}): starting "
                              "fresh; the file is kept until the first good save")
            return None
        return data

    def save(self, fields):
        """Write the fields atomically (a temporary file renamed over the old one)."""
        import yaml
        if not self.path:
            return
        data = {"format": self.FORMAT, "kind": self.kind, "saved_unix_s": time.time(),
                **fields}
        folder = os.path.dirname(os.path.abspath(self.path))
        os.makedirs(folder, exist_ok=True)
        tmp = f"{self.path}.tmp{os.getpid()}"
        with open(tmp, "w", encoding="utf-8") as handle:
            yaml.safe_dump(data, handle, sort_keys=False)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, self.path)
        self.saves += 1
        self.refused = ""


def replace_timer(node, timer, period, callback):
    """Cancel and destroy ``timer``; return a new one of ``period`` s (a rate changed)."""
    timer.cancel()
    node.destroy_timer(timer)
    return node.create_timer(period, callback)


def make_status(node, name, level, message, values):
    """One DiagnosticStatus of ``node`` (values: str -> str)."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
    hardware = node.hardware_id() if hasattr(node, "hardware_id") else HARDWARE_ID
    status = DiagnosticStatus(level=level, name=name, message=message,
                              hardware_id=hardware)
    status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    return status


def publish_statuses(node, publisher, statuses):
    """Publish DiagnosticStatus messages in one DiagnosticArray on /diagnostics, stamped now."""
    from diagnostic_msgs.msg import DiagnosticArray
    arr = DiagnosticArray(status=list(statuses))
    arr.header.stamp = node.get_clock().now().to_msg()
    publisher.publish(arr)


def publish_status(node, publisher, name, level, message, values):
    """Publish one DiagnosticStatus (values: str -> str) on /diagnostics, stamped now."""
    publish_statuses(node, publisher, [make_status(node, name, level, message, values)])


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
        try:
            node = node_factory()
        except (ValueError, ParameterException) as exc:
            # a bad parameter or config at start-up: one line, non-zero exit
            print(f"error: {exc}", flush=True)
            return 2
        executor = make_executor()
        executor.add_node(node)
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        # a shutdown (here or in the interpreter's exit) that takes longer than this
        # writes every thread's stack to stderr: the trace of a rare hang, for the log
        faulthandler.dump_traceback_later(SHUTDOWN_TRACE_AFTER)
        if node is not None:
            if hasattr(node, "on_shutdown"):
                try:
                    node.on_shutdown()
                except Exception as exc:  # noqa: BLE001 - shut down whatever happens
                    print(f"error while saving state at shutdown: {exc}", flush=True)
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
