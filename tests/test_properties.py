"""Property-based tests (hypothesis) of what crosses the boundary into the simulator.

Random input of random shapes and types is thrown at the amplifier and the rig, the stream
decoder, the parameter callbacks of real in-process nodes and the config parser. The
independent check in each is a model written here from the contract (docs/interfaces.md,
"Stream chunks", the refusals table and the parameter tables), not from the code: which
inputs must be refused, which counter each refusal lands in, how many samples must be
clipped or dropped, and the invariants (finite state, |V| <= the plate's rating, the
slider between its end stops, accepted values visible, refusals counted with a reason).

Each property prints how many examples it ran (``pytest -s`` shows them).
"""

import math
import os

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")

from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from inertial_slider_ros.physics.config import (ConfigError, load_config,  # noqa: E402
                                                parse_config, read_yaml)
from inertial_slider_ros.physics.drive import COUNT_NAMES, VoltageSource  # noqa: E402
from inertial_slider_ros.physics.rig import R_V, R_XS, Rig  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAPER = os.path.join(ROOT, "config", "paper.yaml")
MAX_V = 450.0                 # config/paper.yaml: actuator.max_voltage (V)
FS = 250000.0                 # the default stream rate (Hz)

# derandomized: the suite runs the same examples every time (it must never flake);
# PROPERTY_RANDOM=1 explores new ones
COMMON = dict(deadline=None, derandomize=os.environ.get("PROPERTY_RANDOM") != "1",
              database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                     HealthCheck.filter_too_much])
COUNTS = {}                   # property -> examples run


def _n(examples):
    """Example count, scaled by PROPERTY_EXAMPLES_SCALE (default 1) for quick or long runs."""
    return max(5, int(examples * float(os.environ.get("PROPERTY_EXAMPLES_SCALE", "1"))))


def _count(name):
    COUNTS[name] = COUNTS.get(name, 0) + 1


def _report(capsys, name, at_least):
    outcomes = ", ".join(f"{k.split(' / ', 1)[1]} {v}" for k, v in sorted(COUNTS.items())
                         if k.startswith(name + " / "))
    with capsys.disabled():
        print(f"\n[property] {name}: {COUNTS.get(name, 0)} examples ({outcomes})")
    assert COUNTS.get(name, 0) >= min(at_least, _n(at_least))


# -- samples, chunks and set-points --------------------------------------------------------
_ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)
_IN_RANGE = st.floats(-MAX_V, MAX_V)
_HUGE = st.sampled_from([1e300, -1e300, 1e20, -5e3, 451.0, -450.0000001, 2.0 ** 1023,
                         float(np.finfo(float).max), 5e-324])
_SAMPLE = st.one_of(_IN_RANGE, _IN_RANGE, _HUGE, _ANY_FLOAT)


@st.composite
def chunks(draw):
    """(kind, payload, final): a stream chunk of a given kind and its expected fate.

    kinds: "numbers" (finite real numbers in some layout; may need clipping), "nonfinite"
    (some NaN or inf), "empty", "oversized" (more than 1 s of samples), "garbage" (not an
    array of real numbers).
    """
    kind = draw(st.sampled_from(["numbers"] * 4 + ["nonfinite", "empty", "oversized",
                                                   "garbage"]))
    final = draw(st.booleans())
    if kind == "numbers":
        values = draw(st.lists(st.one_of(_IN_RANGE, _IN_RANGE, _HUGE), min_size=1,
                               max_size=3000))
        layout = draw(st.sampled_from(["list", "float64", "float32", "int", "2d",
                                       "array.array"]))
        if layout == "float32":
            values = [float(np.float32(np.clip(v, -3e38, 3e38))) for v in values]
        if layout == "int":
            values = [int(round(max(-1e6, min(1e6, v)))) for v in values]
        return kind, _layout(values, layout), final
    if kind == "nonfinite":
        values = draw(st.lists(_SAMPLE, min_size=0, max_size=200))
        bad = draw(st.lists(st.sampled_from([math.nan, math.inf, -math.inf]), min_size=1,
                            max_size=5))
        for b in bad:
            values.insert(draw(st.integers(0, len(values))), b)
        return kind, _layout(values, draw(st.sampled_from(["list", "float64"]))), final
    if kind == "empty":
        return kind, draw(st.sampled_from([[], (), np.empty(0), np.empty((0, 3))])), final
    if kind == "oversized":
        n = int(FS) + draw(st.integers(1, 1000))
        return kind, np.full(n, draw(_IN_RANGE)), final
    garbage = draw(st.one_of(
        st.text(min_size=1, max_size=5), st.binary(min_size=1, max_size=5), st.none(),
        st.just([[1.0, 2.0], [3.0]]), st.just({"a": 1.0}), st.just([1j, 2.0]),
        st.lists(st.booleans(), min_size=1, max_size=5),
        st.lists(st.text(alphabet="0123456789.", min_size=1, max_size=4), min_size=1,
                 max_size=3),
        st.just([10 ** 400]), st.just([1.0, None]), st.just(object())))
    return kind, garbage, final


def _layout(values, layout):
    import array
    if layout == "float64":
        return np.asarray(values, dtype=float)
    if layout == "float32":
        return np.asarray(values, dtype=np.float32)
    if layout == "int":
        return np.asarray(values, dtype=np.int64)
    if layout == "2d":
        arr = np.asarray(values, dtype=float)
        return arr.reshape(-1, 1) if arr.size % 2 else arr.reshape(2, -1)
    if layout == "array.array":
        return array.array("d", values)
    return list(values)


@st.composite
def setpoints(draw):
    """(valid, value): a set-point and whether it is a finite real number."""
    valid = st.one_of(_IN_RANGE, _HUGE, st.integers(-10 ** 6, 10 ** 6),
                      st.builds(np.float32, _IN_RANGE),
                      st.builds(np.int64, st.integers(-999, 999)))
    invalid = st.one_of(
        st.sampled_from([math.nan, math.inf, -math.inf, 10 ** 400, -10 ** 400, None, True,
                         False, 1j, "12", "abc", b"1", [1.0], (2.0,), {"v": 1.0}]),
        st.text(max_size=4))
    if draw(st.booleans()):
        return True, draw(valid)
    return False, draw(invalid)


def _snapshot(source):
    return dict(source.counts)


def _delta(before, source):
    return {k: source.counts[k] - before[k] for k in COUNT_NAMES}


_RIG = {}


def _rig(latency):
    """Rigs of config/paper.yaml for the whole module, per latency (reset per example)."""
    if latency not in _RIG:
        _RIG[latency] = Rig(load_config(PAPER), latency=latency)
    rig = _RIG[latency]
    rig.reset()
    return rig


def _check_push(source, kind, payload, final):
    """Push one chunk; check its fate and the counts against the model.

    Returns None if refused, else the voltage the amplifier must hold once it has played
    (its last sample, clipped; NaN if samples were dropped).
    """
    before = _snapshot(source)
    buffered = round(source.buffered_seconds * source.sample_rate)
    reason = source.push_chunk(payload, final=final)
    delta = _delta(before, source)
    refused = {"nonfinite": "rejected_chunks", "garbage": "rejected_chunks",
               "empty": "empty_chunks", "oversized": "oversized_chunks"}
    if kind in refused:
        assert isinstance(reason, str) and reason, (kind, reason)
        assert delta[refused[kind]] == 1
        assert sum(delta.values()) == 1, delta          # nothing else moved
        assert round(source.buffered_seconds * source.sample_rate) == buffered
        return None
    values = np.asarray(payload, dtype=float).ravel()
    limit = source.max_voltage
    over = int(np.sum(np.abs(values) > limit))
    room = source.max_buffer - buffered
    dropped = max(0, values.size - room)
    assert delta["clipped_samples"] == over
    assert delta["overflow_samples"] == dropped
    assert delta["rejected_chunks"] == delta["empty_chunks"] == delta["oversized_chunks"] == 0
    assert (reason is None) == (dropped == 0), reason
    if dropped:
        assert isinstance(reason, str) and reason
        return math.nan
    return float(np.clip(values[-1], -limit, limit))


def _check_state(rig, rows=None):
    limit = rig.source.max_voltage
    row = rig.state_row()
    assert np.all(np.isfinite(row)), row
    assert abs(row[R_V]) <= limit
    half = 0.5 * rig.config.travel
    assert -half * (1 + 1e-9) <= row[R_XS] <= half * (1 + 1e-9)
    if rows is not None:
        assert np.all(np.isfinite(rows))
        # the kernel rebuilds V at a piece's end as v0 + dt (v1 - v0) / dt: exact to
        # rounding (450 V + 1 ulp = 450 + 5.7e-14 V seen), not bit-exact
        assert np.all(np.abs(rows[:, R_V]) <= limit * (1 + 1e-12)), rows[:, R_V] - limit


_OPS = st.lists(st.one_of(
    st.tuples(st.just("chunk"), chunks()),
    st.tuples(st.just("setpoint"), setpoints()),
    st.tuples(st.just("advance"), st.integers(1, 6000)),
    st.tuples(st.just("limit"), st.sampled_from([1.0, 50.0, 100.0, 300.0, 450.0]))),
    min_size=1, max_size=8)


@settings(max_examples=_n(150), **COMMON)
@given(ops=_OPS, latency=st.sampled_from([0.0, 20e-3]))
@example(ops=[("chunk", ("garbage", [10 ** 400], False)),          # OverflowError before
              ("setpoint", (False, 10 ** 400)), ("chunk", ("garbage", b"12", True)),
              ("setpoint", (False, "1e3")), ("chunk", ("garbage", ["1", "2"], False)),
              ("setpoint", (False, True)), ("chunk", ("numbers", [1.0, 500.0], True)),
              ("advance", 10)], latency=0.0)
@example(ops=[("chunk", ("numbers", [1e300], False)), ("advance", 1),   # ramp 450 V -> 6e-54 V
              ("setpoint", (True, 6.423110271173743e-54))], latency=0.0)   # ended at 0.0
def _prop_stream_through_rig(ops, latency):
    _count("stream chunks and set-points through a Rig")
    rig = _rig(latency)
    rig.source.max_voltage = MAX_V
    hold = 0.0                    # what the last accepted input leaves on the plate (V)
    for op, arg in ops:
        if op == "limit":         # slider_sim's max_voltage parameter, changed live
            before = _snapshot(rig.source)
            queued = np.concatenate([c for c, _ in rig.source._chunks] + [np.empty(0)])
            held = int(abs(rig.source.setpoint) > arg)
            rig.source.max_voltage = arg
            assert _delta(before, rig.source)["clipped_samples"] == held + int(
                np.sum(np.abs(queued) > arg))
            hold = float(np.clip(hold, -arg, arg))
            _check_state(rig)
            continue
        if op == "chunk":
            last = _check_push(rig.source, *arg)
        elif op == "setpoint":
            last = _check_setpoint(rig.source, *arg)
        if op in ("chunk", "setpoint"):
            _count(f"stream chunks and set-points through a Rig / {op}s "
                   f"{'refused' if last is None else 'accepted'}")
        else:
            rows = rig.advance_to(rig.samples_done + np.linspace(0, arg, 4).astype(np.int64))
            _check_state(rig, rows)
            continue
        hold = hold if last is None else last
    # play all that is queued: the buffer, the jitter delay and a few samples of slew
    rest = round(rig.source.buffered_seconds * FS) + round(latency * FS) + 16
    rows = rig.advance_to(rig.samples_done + np.linspace(0, rest, 5).astype(np.int64))
    _check_state(rig, rows)
    # the last input to arrive drives: the plate holds its last value (underrun "hold")
    if not math.isnan(hold):
        assert rig.source.output == hold, (rig.source.output, hold)


def test_random_chunks_and_setpoints_through_a_rig(capsys):
    """Random chunks (lists, float32/int/2-D arrays, array('d'), NaN/inf, huge values,
    empty, oversized, text, bytes, None, ragged), set-points of random types and live
    changes of the plate's rating, pushed into a Rig's amplifier and advanced: never an
    exception, the state stays finite, |V| <= the rating in force (also just after it was
    lowered below a held or queued voltage), the slider within its end stops, every
    refusal has a reason and lands in the counter the contract names, clipped and
    dropped samples counted exactly, and once all has played the plate holds the last
    accepted input's last value (the last input to arrive drives)."""
    _prop_stream_through_rig()
    _report(capsys, "stream chunks and set-points through a Rig", 20)


def _check_setpoint(source, valid, value):
    """Command one set-point; check its fate and counts. None if refused, else the
    voltage it must hold."""
    before = _snapshot(source)
    reason = source.set_setpoint(value)
    delta = _delta(before, source)
    if not valid:
        assert isinstance(reason, str) and reason
        assert delta["rejected_setpoints"] == 1 and sum(delta.values()) == 1
        return None
    clipped = abs(float(value)) > source.max_voltage
    assert delta["clipped_samples"] == int(clipped) and sum(delta.values()) == int(clipped)
    assert (reason is None) == (not clipped)
    assert abs(source.setpoint) <= source.max_voltage
    if not clipped:
        assert source.setpoint == float(value)
    return source.setpoint


@settings(max_examples=_n(300), **COMMON)
@given(points=st.lists(setpoints(), min_size=1, max_size=6),
       slew=st.sampled_from([1.0, 1e4, 1e8, 1e12]))
def _prop_setpoints(points, slew):
    _count("set-points on a VoltageSource")
    source = VoltageSource(FS, MAX_V, slew_rate=slew)
    for valid, value in points:
        start = source.output
        _check_setpoint(source, valid, value)
        out = source.take(100)
        if 100 * slew / FS >= abs(source.setpoint - start):
            assert out[-1] == source.setpoint          # reached: held exactly, not +- 1 ulp
        assert np.all(np.isfinite(out)) and np.all(np.abs(out) <= MAX_V)
        # the slew limit: no sample moves further than slew / fs from the one before
        steps = np.abs(np.diff(np.concatenate(([source.output], out))))
        assert np.all(steps <= slew / FS * (1 + 1e-9) + 1e-9)
        source.output = float(out[-1])


def test_random_setpoints(capsys):
    """Set-points of random types (numbers, numpy scalars, NaN, inf, integers beyond the
    float range, None, booleans, text, bytes, containers): refused ones counted once in
    rejected_setpoints with a reason, beyond-rating ones clipped and counted, and the
    amplifier's output stays finite, within the rating and within its slew rate."""
    _prop_setpoints()
    _report(capsys, "set-points on a VoltageSource", 50)


# -- the stream's message layout -----------------------------------------------------------
@st.composite
def chunk_messages(draw):
    """(msg, expected): a Float64MultiArray and what the contract says of it.

    expected is "malformed" (layout.dim[0].size is neither 0 nor the data length) or
    (final,) for a well-formed chunk.
    """
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension
    data = draw(st.lists(_SAMPLE, max_size=300))
    n_dims = draw(st.integers(0, 3))
    dims = []
    for _ in range(n_dims):
        size = draw(st.one_of(st.just(len(data)), st.just(0), st.integers(0, 2 ** 32 - 1)))
        label = draw(st.one_of(st.sampled_from(["samples", "samples_end", ""]),
                               st.text(max_size=12)))
        stride = draw(st.one_of(st.just(size), st.integers(0, 2 ** 32 - 1)))
        dims.append(MultiArrayDimension(label=label, size=size, stride=stride))
    msg = Float64MultiArray()
    msg.layout.dim = dims
    msg.data = data
    if dims and dims[0].size not in (0, len(data)):
        return msg, "malformed"
    return msg, (bool(dims) and dims[0].label == "samples_end",)


@settings(max_examples=_n(400), **COMMON)
@given(case=chunk_messages())
def _prop_decode_chunk(case):
    from inertial_slider_ros.nodes.interface import decode_chunk
    _count("Float64MultiArray chunks through decode_chunk")
    msg, expected = case
    _count("Float64MultiArray chunks through decode_chunk / "
           + ("malformed" if expected == "malformed" else "well-formed"))
    source = VoltageSource(FS, MAX_V)
    try:
        samples, final = decode_chunk(msg)
    except ValueError as exc:
        assert expected == "malformed", (expected, exc)
        assert str(exc) and "\n" not in str(exc)
        return
    assert expected != "malformed"
    assert final == expected[0]
    assert list(samples) == list(msg.data) or np.array_equal(
        np.asarray(samples), np.asarray(msg.data), equal_nan=True)
    before = _snapshot(source)
    reason = source.push_chunk(samples, final=final)
    data = np.asarray(msg.data, dtype=float)
    if data.size == 0 or not np.all(np.isfinite(data)):
        assert isinstance(reason, str) and reason and sum(_delta(before, source).values()) == 1
    else:
        assert reason is None
        assert source.counts["clipped_samples"] == int(np.sum(np.abs(data) > MAX_V))


def test_random_chunk_messages(capsys):
    """Random Float64MultiArray messages (0..3 layout dims of random size, stride and
    label; data with NaN, inf and huge values): decode_chunk raises ValueError with a
    one-line reason exactly when layout.dim[0].size is neither 0 nor the data length,
    marks the burst's end exactly for the label 'samples_end', and what it returns the
    amplifier refuses (non-finite, empty) or accepts as the contract says."""
    pytest.importorskip("std_msgs")
    _prop_decode_chunk()
    _report(capsys, "Float64MultiArray chunks through decode_chunk", 50)


# -- parameters of real nodes ----------------------------------------------------------------
_PARAM_VALUES = st.one_of(
    st.booleans(), st.integers(-2 ** 63, 2 ** 63 - 1), st.integers(-10, 10),
    st.floats(allow_nan=True, allow_infinity=True), st.floats(-2.0, 2.0),
    st.floats(1e-9, 1e4), st.sampled_from([0.0, -1.0, 1e-12, 1e-3, 0.5, 1.5, 20000.0, 1e12]),
    st.text(max_size=8), st.sampled_from(["hold", "zero", "sawtooth", "exponential",
                                          "triangle", "linear", "config/paper.yaml"]),
    st.lists(st.floats(-1e3, 1e3), max_size=3), st.lists(st.integers(-5, 5), max_size=3),
    st.lists(st.booleans(), max_size=3), st.lists(st.text(max_size=3), max_size=3),
    st.none())


def _expected_refusal(spec, value):
    """Whether the descriptor or the spec must refuse ``value`` (None: it may pass).

    The contract: read-only parameters never change; the type is the default's (an
    integer is not a double); numbers are finite and within [low, high]; strings are one
    of their choices. Values within 1e-9 of a bound are left undecided.
    """
    if spec.read_only:
        return True
    default = spec.default
    kind = bool if isinstance(default, bool) else type(default)
    if type(value) is not kind:
        return True
    if kind is float:
        if not math.isfinite(value):
            return True
        if spec.low is not None:
            margin = 1e-9 * max(1.0, abs(spec.low), abs(spec.high))
            if spec.low + margin < value < spec.high - margin:
                return False
            if value < spec.low - margin or value > spec.high + margin:
                return True
            return None
    if kind is int and spec.low is not None:
        return not spec.low <= value <= spec.high
    if kind is str and spec.choices:
        return value not in spec.choices
    return False


def _make_graph():
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from inertial_slider_ros.nodes.position_controller import PositionControllerNode
    from inertial_slider_ros.nodes.slider_sim import SliderSim
    os.environ["ROS_DOMAIN_ID"] = "160"          # tests/test_ros_control.py lists the blocks
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    context = rclpy.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    nodes = {"slider_sim": SliderSim(context=context),
             "position_controller": PositionControllerNode(context=context)}
    for node in nodes.values():
        executor.add_node(node)
    return context, executor, nodes


@pytest.fixture(scope="module")
def ros_nodes():
    """SliderSim and PositionControllerNode on a private context and domain."""
    pytest.importorskip("rclpy")
    import rclpy
    saved = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    context, executor, nodes = _make_graph()
    yield executor, nodes
    executor.shutdown()
    for node in nodes.values():
        node.destroy_node()
    rclpy.try_shutdown(context=context)
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


def _timer_period(timer):
    return timer.timer_period_ns * 1e-9


def _check_node_state(name, node):
    """The node's working state agrees with its accepted parameters."""
    from rclpy.node import Node
    for pname, spec in node.specs.items():
        value = node.values[pname]
        reason = spec.check(pname, value)
        if reason and isinstance(value, float) and spec.low is not None and any(
                math.isclose(value, bound, rel_tol=Node.PARAM_REL_TOL)
                for bound in (spec.low, spec.high)):
            # rclpy accepts a value within PARAM_REL_TOL beyond a bound, which the node's
            # start-up check then refuses (reported; not the property tested here)
            _count("parameter updates on SliderSim and PositionControllerNode / values "
                   "held just beyond a bound")
            reason = None
        assert reason is None, (pname, value)
        assert node.get_parameter(pname).value == value
    if name == "slider_sim":
        src, values = node.source, node.values
        assert src.latency == values["latency"] and src.slew_rate == values["slew_rate"]
        # 'wait' (lock step) is the node's: its amplifier holds when the wait times out
        assert src.underrun == ("hold" if values["underrun"] == "wait" else values["underrun"])
        expect_v = (values["max_voltage"] if values["max_voltage"] > 0
                    else node.config.max_voltage)
        assert src.max_voltage == expect_v and math.isfinite(src.max_voltage)
        assert abs(src.setpoint) <= src.max_voltage and abs(src.output) <= src.max_voltage
        tick = 1.0 / min(values["publish_rate"], values["update_rate"])
        # rclpy keeps a timer's period in whole nanoseconds
        assert math.isclose(_timer_period(node.timer), tick, rel_tol=1e-6, abs_tol=1e-9), (
            _timer_period(node.timer), tick, values["publish_rate"], values["update_rate"],
            node.callback_errors, node.last_callback_error)
        assert math.isclose(_timer_period(node.diag_timer), 1.0 / values["diagnostics_rate"],
                            rel_tol=1e-6)
        assert np.all(np.isfinite(node.rig.state_row()))
    else:
        settings_now = node.ctrl.settings
        settings_now.check()
        for key, value in node.values.items():
            if hasattr(settings_now, key):
                assert getattr(settings_now, key) == value, key
        assert math.isclose(_timer_period(node.diag_timer),
                            1.0 / node.values["diagnostics_rate"], rel_tol=1e-6)


@st.composite
def parameter_updates(draw, specs):
    """A batch of 1..3 (name, value) updates with names among the declared ones.

    Half the values are of any type; half are of the parameter's own type and mostly in
    its range or among its choices (so that accepted updates are common too).
    """
    names = sorted(specs) + ["use_sim_time"]
    out = []
    for _ in range(draw(st.integers(1, 3))):
        name = draw(st.sampled_from(names))
        out.append((name, draw(st.one_of(_PARAM_VALUES, _plausible(specs.get(name))))))
    return out


def _plausible(spec):
    """Values of the spec's type, mostly acceptable ones."""
    if spec is None or isinstance(spec.default, bool):
        return st.booleans()
    if isinstance(spec.default, float):
        if spec.low is None:
            return st.floats(allow_nan=False, allow_infinity=False)
        return st.one_of(st.floats(spec.low, spec.high),
                         st.sampled_from([float(spec.low), float(spec.high), spec.default]))
    if isinstance(spec.default, int):
        return st.integers(-3, 3)
    if spec.choices:
        return st.sampled_from(list(spec.choices))
    return st.text(max_size=8)


def _prop_parameters(executor, nodes):
    from rclpy.parameter import Parameter

    @settings(max_examples=_n(300), **COMMON)
    @given(which=st.sampled_from(sorted(nodes)), data=st.data())
    def prop(which, data):
        _count("parameter updates on SliderSim and PositionControllerNode")
        node = nodes[which]
        updates = data.draw(parameter_updates(node.specs))
        if which == "slider_sim":         # a voltage on the plate for max_voltage to cut
            node.source.set_setpoint(data.draw(st.floats(-MAX_V, MAX_V)))
        before = node.rejected_params
        old = dict(node.values)
        results = node.set_parameters([Parameter(n, value=v) for n, v in updates])
        assert len(results) == len(updates)
        refused = 0
        expected = dict(old)
        for (pname, value), result in zip(updates, results):
            if pname == "use_sim_time":
                must = not isinstance(value, bool)
            else:
                must = _expected_refusal(node.specs[pname], value)
            if must:
                assert not result.successful, (which, pname, value)
            _count("parameter updates on SliderSim and PositionControllerNode / updates "
                   + ("accepted" if result.successful else "refused"))
            if result.successful:
                if pname in node.specs:
                    expected[pname] = value
            else:
                refused += 1
                assert isinstance(result.reason, str) and result.reason.strip()
            if which == "slider_sim" and must is False and pname != "use_sim_time":
                assert result.successful, (pname, value, result.reason)  # no cross-checks
        assert node.rejected_params - before == refused
        assert node.values == expected                  # accepted ones show, refused don't
        for pname, value in expected.items():
            assert node.get_parameter(pname).value == value
        if node.get_parameter("use_sim_time").value:
            node.set_parameters([Parameter("use_sim_time", value=False)])
        for _ in range(3):                 # the timers and callbacks run with the new values
            executor.spin_once(timeout_sec=0.002)
        _check_node_state(which, node)

    prop()


@pytest.mark.ros
def test_random_parameter_updates_on_real_nodes(ros_nodes, capsys):
    """Random batches of updates (declared names, values of every ROS parameter type:
    bools, huge integers, NaN/inf, out-of-range and in-range floats, strings, lists, None)
    set on a live SliderSim and PositionControllerNode: never an exception; what the
    contract forbids (read-only, wrong type, non-finite, out of range, not a choice) is
    refused; every refusal has a reason and is counted in rejected_params; accepted values
    show in node.values and the node's amplifier, timers and controller settings follow."""
    executor, nodes = ros_nodes
    _prop_parameters(executor, nodes)
    _report(capsys, "parameter updates on SliderSim and PositionControllerNode", 30)


# -- mutated config files ----------------------------------------------------------------------
_REPLACEMENTS = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, None, "abc", "", [1.0], [], {}, True,
                     1e300, -1e300, 10 ** 400, -10 ** 400, 0, 0.0, -1.0, 1.0, 2, -1,
                     "lugre", "lumped", "fem", "sawtooth", "karnopp", "plant.yaml"]),
    st.floats(allow_nan=True, allow_infinity=True), st.integers(), st.text(max_size=6))


@st.composite
def mutations(draw):
    """1..2 mutations of config/paper.yaml: (op, section, key, value)."""
    paper = read_yaml(PAPER)
    places = [(s, k) for s, keys in paper.items() if isinstance(keys, dict) for k in keys]
    out = []
    for _ in range(draw(st.integers(1, 2))):
        op = draw(st.sampled_from(["delete", "delete", "unknown", "replace", "replace",
                                   "replace", "replace", "negate", "section"]))
        section, key = draw(st.sampled_from(places))
        if op == "unknown":
            key = draw(st.sampled_from(["color", "mass_kg", "Mass", "stiffnes", "x"]))
            section = draw(st.sampled_from(list(paper) + ["solver"]))
        if op == "section":
            section = draw(st.sampled_from(["slider", "actuator", "friction", "waveform",
                                            "description"]))
            key = None
        out.append((op, section, key, draw(_REPLACEMENTS)))
    return out


def _apply(data, op, section, key, value):
    """Apply one mutation in place; returns the names it involves."""
    if op == "section":
        if value is None:                     # a section mutation with None deletes it
            data.pop(section, None)
        else:
            data[section] = value
        return [section]
    if op == "unknown":
        if section == "description" or section not in data:
            data[section] = {key: 1.0}
            return [section]
        if not isinstance(data[section], dict):
            return []
        data[section][key] = 1.0
        return [f"{section}.{key}"]
    sec = data.get(section)
    if not isinstance(sec, dict):
        return []                     # an earlier mutation replaced the section
    if op == "delete":
        sec.pop(key, None)
    elif op == "negate":
        old = sec.get(key)
        sec[key] = -old if isinstance(old, (int, float)) and not isinstance(old, bool) else value
    else:
        sec[key] = value
    return [f"{section}.{key}"]


def _names_involved(message, names):
    for name in names:
        section, _, key = name.partition(".")
        if key:
            if f"{section}.{key}" in message or (message.startswith(section) and key in message):
                return True
        elif message.startswith(f"{section}:") or message.startswith(f"{section}."):
            return True
    return False


@settings(max_examples=_n(500), **COMMON)
@given(muts=mutations())
@example(muts=[("replace", "slider", "mass", 10 ** 400)])
@example(muts=[("replace", "friction", "mu_static", -10 ** 400)])
def _prop_config(muts):
    _count("mutations of config/paper.yaml through parse_config")
    data = read_yaml(PAPER)
    names = []
    for mutation in muts:
        names += _apply(data, *mutation)
    try:
        config = parse_config(data, PAPER)
    except ConfigError as exc:
        _count("mutations of config/paper.yaml through parse_config / ConfigError")
        message = str(exc)
        assert message and "\n" not in message, message
        assert len(message) < 400, message
        assert _names_involved(message, names), (message, muts)
        return
    _count("mutations of config/paper.yaml through parse_config / parsed")
    # accepted: every number in it is finite, and the checks the contract lists hold
    for section in (config.slider, config.actuator, config.simulation):
        for value in section.values():
            if isinstance(value, float):
                assert math.isfinite(value)
    assert config.slider["mass"] > 0 and config.max_voltage > 0
    assert config.friction.mu_static >= config.friction.mu_kinetic > 0
    assert config.waveform.amplitude > 0 and config.waveform.rise_time > 0


def test_random_config_mutations(capsys):
    """config/paper.yaml with keys deleted, unknown keys added, values replaced by NaN,
    inf, negatives, text, lists, None, huge floats and integers beyond the float range
    (integers of 400 digits: an OverflowError before the fix), sections removed or
    replaced: parse_config either builds a config whose numbers are finite and in range,
    or raises ConfigError with one line that names the section.key (or the section)
    that was mutated."""
    _prop_config()
    _report(capsys, "mutations of config/paper.yaml through parse_config", 50)
