"""The realistic device (docs/model.md section 7): sensor, amplifier, temperature.

Each test names its independent check: a statistic against its sampling distribution, an
analytic response, a second method (the sampled amplifier against the analytic stretched
drop), or an exact scaling law.
"""

import json
import math
import os

import numpy as np
import pytest

from conftest import CONFIG
from inertial_slider_ros.physics.config import ConfigError, parse_config, read_yaml
from inertial_slider_ros.physics.drive import DEFAULT_SAMPLE_RATE, Amplifier, VoltageSource
from inertial_slider_ros.physics.rig import R_V, R_XM, R_XS, Rig
from inertial_slider_ros.physics.run import drive_pieces, simulate
from inertial_slider_ros.physics.sensor import Sensor, quantise
from inertial_slider_ros.physics.temperature import D15_TABLE, d15_ratio
from inertial_slider_ros.physics.waveforms import period_samples

PAPER = os.path.join(CONFIG, "paper.yaml")
PAPER_FEM = os.path.join(CONFIG, "paper_fem.yaml")


def device(path=PAPER, seed=None, **sections):
    """A device file's config with some realistic-device sections set."""
    data = read_yaml(path)
    for name, values in sections.items():
        data.setdefault(name, {}).update(values)
    if seed is not None:
        data["seed"] = seed
    return parse_config(data, path)


# -- sensor -------------------------------------------------------------------------------
def test_sensor_noise_is_white_with_the_given_rms():
    """200 000 readings of a still slider: the sample rms lies within 5 standard errors
    (1/sqrt(2N) relative) of the set rms, the mean within 5 sigma/sqrt(N) of zero, and the
    lag-1 autocorrelation within 5/sqrt(N) of zero (white)."""
    n, sigma = 200000, 2.0e-9
    sensor = Sensor(noise=sigma, seed=3)
    err = sensor.measure(np.arange(n) * 1e-5, np.full(n, 1.0e-6)) - 1.0e-6
    rms = math.sqrt(np.mean(err ** 2))
    assert abs(rms / sigma - 1.0) < 5.0 / math.sqrt(2 * n)
    assert abs(err.mean()) < 5.0 * sigma / math.sqrt(n)
    lag1 = np.corrcoef(err[:-1], err[1:])[0, 1]
    assert abs(lag1) < 5.0 / math.sqrt(n)


def test_quantiser_error_is_uniform_within_half_a_step():
    """A slow ramp over 10 000 steps of 1 nm: every reading is a whole number of steps,
    the error never exceeds half a step, and its rms is res/sqrt(12) (uniform) within 2 %."""
    res = 1.0e-9
    x = np.linspace(0.0, 1.0e-5, 100003)
    reading = Sensor(resolution=res).measure(np.arange(x.size) * 1e-6, x)
    steps = reading / res
    assert np.allclose(steps, np.rint(steps), atol=1e-6)
    err = reading - x
    assert np.max(np.abs(err)) <= 0.5 * res * (1 + 1e-9)
    assert abs(math.sqrt(np.mean(err ** 2)) / (res / math.sqrt(12.0)) - 1.0) < 0.02
    assert np.array_equal(quantise([0.5e-9, -0.5e-9], res), [1e-9, 0.0])   # ties round up


def test_lowpass_step_response_is_the_analytic_exponential():
    """A unit step at t = 0 seen through the 1 kHz first-order low-pass at irregular
    sample times (split into uneven blocks): 1 - exp(-2 pi f t) to 1e-12 at every sample;
    the exact discretisation has no sampling error for a held input."""
    f = 1.0e3
    rng = np.random.default_rng(7)
    t = np.concatenate(([0.0, 0.0], np.cumsum(rng.uniform(1e-6, 1e-4, 3000))))
    x = np.ones_like(t)
    x[0] = 0.0                                   # at rest on 0, then the step
    sensor = Sensor(bandwidth=f)
    out = np.concatenate([sensor.measure(t[a:b], x[a:b]) for a, b in
                          ((0, 1), (1, 700), (700, 701), (701, t.size))])
    assert np.max(np.abs(out[1:] - (1.0 - np.exp(-2 * np.pi * f * t[1:])))) < 1e-12


def test_lowpass_of_a_ramp_lags_by_the_time_constant():
    """A ramp through the low-pass: after the transient the reading trails the input by
    exactly slope/(2 pi f) (the first-order filter's velocity lag), any sample spacing."""
    f, slope = 500.0, 1.0e-3
    t = np.linspace(0.0, 0.05, 1237)
    out = Sensor(bandwidth=f).measure(t, slope * t)
    late = t > 10.0 / (2 * np.pi * f)
    assert np.allclose(slope * t[late] - out[late], slope / (2 * np.pi * f), rtol=1e-9)


def test_latency_is_a_pure_delay():
    """With only a latency of 0.3 ms the reading at t is the input at t - 0.3 ms (linear
    between samples, as the plant's output is), the first position before that, in blocks."""
    latency = 3.0e-4
    t = np.arange(4000) * 7.0e-6
    x = 1e-7 * np.sin(2 * np.pi * 150.0 * t) + 2e-8
    sensor = Sensor(latency=latency)
    out = np.concatenate([sensor.measure(t[i:i + 333], x[i:i + 333])
                          for i in range(0, t.size, 333)])
    expected = np.interp(t - latency, t, x, left=x[0])
    assert np.max(np.abs(out - expected)) < 1e-20
    assert np.all(out[t < latency] == x[0])


def test_drift_is_a_ramp_against_the_frame():
    """Drift alone: reading minus true position is drift * t exactly."""
    t = np.linspace(0.0, 2.0, 101)
    x = 1e-6 * np.cos(t)
    out = Sensor(drift=5e-11).measure(t, x)
    assert np.allclose(out - x, 5e-11 * t, rtol=0, atol=1e-21)


def test_sensor_is_deterministic_resumable_and_seeded():
    """The same seed gives the same readings bit for bit whatever the blocks; a JSON
    round trip of the exported state continues identically; another seed differs."""
    kw = dict(noise=1e-9, resolution=1e-10, latency=1e-4, bandwidth=2e3, drift=1e-9)
    t = np.arange(2000) * 1e-5
    x = 1e-7 * np.sin(300.0 * t)
    whole = Sensor(seed=11, **kw).measure(t, x)
    a = Sensor(seed=11, **kw)
    first = a.measure(t[:777], x[:777])
    saved = json.loads(json.dumps(a.export_state()))
    b = Sensor(seed=11, **kw)
    b.import_state(saved)
    rest = b.measure(t[777:], x[777:])
    assert np.array_equal(np.concatenate((first, rest)), whole)
    other = Sensor(seed=12, **kw).measure(t, x)
    assert not np.array_equal(other, whole)


def test_rig_publishes_the_measured_position_beside_the_true_one():
    """Through the rig: the ideal device's measured column is x_s itself; a sensor with
    1 nm rms noise reads x_s plus noise of that rms (within 5 standard errors)."""
    samples = period_samples(device().waveform, 250000.0)
    for config, sigma in ((device(), 0.0), (device(seed=5, sensor={"noise": 1e-9}), 1e-9)):
        rig = Rig(config)
        rig.source.push_chunk(samples, final=True)
        rows = rig.advance_to(np.arange(1, 3001) * 5)
        err = rows[:, R_XM] - rows[:, R_XS]
        if sigma == 0.0:
            assert np.array_equal(rows[:, R_XM], rows[:, R_XS])
        else:
            assert abs(math.sqrt(np.mean(err ** 2)) / sigma - 1) < 5 / math.sqrt(2 * err.size)
        assert rows[-1, R_XS] > 1e-7                # the drive moved the slider


# -- amplifier ----------------------------------------------------------------------------
def test_current_limit_stretches_the_drop_into_the_delay():
    """10 mA into 510.6 pF allows 19.58 V/us: the 297.8 V drop takes V C / I = 15.2 us,
    the delay gives up the difference, the period is unchanged."""
    config = device(amplifier={"max_current": 0.01})
    wf = config.waveform
    assert config.slew_limit == pytest.approx(0.01 / 5.106e-10)
    pieces, ends = drive_pieces(config, 2)
    drop = abs(wf.end_of_rise) * 5.106e-10 / 0.01
    assert pieces[1, 0] == pytest.approx(drop, rel=1e-12)
    assert pieces[2, 0] == pytest.approx(wf.delay_time - (drop - wf.drop_time), rel=1e-12)
    assert np.sum(pieces[:3, 0]) == pytest.approx(wf.period, rel=1e-14)
    assert list(ends) == [2, 5]
    unlimited, _ = drive_pieces(device(amplifier={"max_current": 0.1}), 1)  # 1.5 us: no change
    assert np.array_equal(unlimited, wf.pieces(1))


def test_sampled_amplifier_agrees_with_the_analytic_stretched_drop():
    """Second method: the sample-stream amplifier (slew limit on 250 kHz samples) against
    the analytic stretched drop, at a current that makes the drop exactly four sample
    intervals (16 us). The stretch changes the step by the same amount in both (to 5e-3 of
    the change; measured 2.7e-3: Radau on the analytic drives gives -7.666 nm, the
    analytic path -7.616 and the sampled -7.636, each step within 4e-4 of Radau's, so the
    change is known to ~1 %); each sampled step is within 5e-4 of the analytic one (the
    sampled exponential rise, measured 2.9e-4). The stream's steepest sample step is the
    limit itself."""
    end = abs(device().waveform.end_of_rise)
    current = end * 5.106e-10 / 16e-6
    tiny = 1e-15                                   # V rms: forces the sampled path
    a0 = simulate(device(), 3).mean_step_m
    a1 = simulate(device(amplifier={"max_current": current}), 3).mean_step_m
    s0 = simulate(device(amplifier={"noise": tiny}), 3).mean_step_m
    sampled_cfg = device(amplifier={"max_current": current, "noise": tiny})
    s1 = simulate(sampled_cfg, 3).mean_step_m
    assert a1 < a0 - 5e-9                          # the stretch matters here
    assert (s1 - s0) == pytest.approx(a1 - a0, rel=5e-3)
    assert s0 == pytest.approx(a0, rel=5e-4) and s1 == pytest.approx(a1, rel=5e-4)
    amp = Amplifier(slew_limit=sampled_cfg.slew_limit)
    out = amp.limit(period_samples(sampled_cfg.waveform, 250000.0), 250000.0, 0.0)
    assert np.max(np.abs(np.diff(out))) == pytest.approx(end / 4, rel=1e-9)


def test_step_falls_as_the_drop_is_stretched():
    """The step against the current limit: unchanged while the limit allows the 4 us drop
    (100 mA), then falling monotonically as the drop lengthens (20, 10, 5, 2 mA)."""
    steps = [simulate(device(amplifier={"max_current": i}), 3).mean_step_m
             for i in (0.0, 0.1, 0.02, 0.01, 0.005, 0.002)]
    assert steps[1] == steps[0]
    assert all(a > b for a, b in zip(steps[1:], steps[2:]))
    assert steps[-1] < 0.95 * steps[0]


def test_too_weak_an_amplifier_is_refused_by_name():
    """A current that cannot follow the rise, or whose drop outlasts drop and delay, is
    refused with a line naming amplifier.max_current."""
    for current in (1e-7, 5e-8):
        with pytest.raises(ConfigError, match="amplifier.max_current"):
            drive_pieces(device(amplifier={"max_current": current}), 1)


def test_amplifier_noise_has_its_rms_and_follows_the_seed():
    """Amplifier noise on a held 100 V: rms within 5 standard errors of 1 mV; the same
    seed repeats it bit for bit, another seed does not; the stream source carries it."""
    n = 100000
    amp = Amplifier(noise=1e-3, seed=4)
    out = amp.apply(np.full(n, 100.0), 250000.0, 100.0)
    assert abs(math.sqrt(np.mean((out - 100.0) ** 2)) / 1e-3 - 1) < 5 / math.sqrt(2 * n)
    amp.reset()
    assert np.array_equal(amp.apply(np.full(n, 100.0), 250000.0, 100.0), out)
    other = Amplifier(noise=1e-3, seed=5).apply(np.full(n, 100.0), 250000.0, 100.0)
    assert not np.array_equal(other, out)


def test_stream_source_slews_at_the_current_limit():
    """The sample-stream amplifier with a 1 V/us limit: a commanded 0 -> 100 V step arrives
    as a ramp of 4 V per 4 us sample, reaching 100 V after 25 samples, and back."""
    source = VoltageSource(250000.0, 450.0, latency=0.0, amplifier=Amplifier(slew_limit=1e6))
    source.push_chunk(np.r_[np.full(40, 100.0), np.zeros(40)], final=True)
    out = source.take(80)
    assert np.allclose(out[:25], 4.0 * np.arange(1, 26))
    assert np.all(out[25:40] == 100.0)
    assert np.allclose(out[40:65], 100.0 - 4.0 * np.arange(1, 26)) and out[79] == 0.0


def test_rig_amplifier_slews_the_stream_at_the_current_limit():
    """Through the rig the nodes step: with 2 mA into 510.6 pF (3.92 V/us) the plate
    voltage, read at every 4 us sample, never moves faster than the limit, and the drop
    takes |V_end| C / I_max = 76 us (to one sample) instead of one sample."""
    config = device(amplifier={"max_current": 0.002})
    rig = Rig(config, latency=0.0)
    wf = config.waveform
    rig.source.push_chunk(period_samples(wf, 250000.0), final=True)
    volts = rig.advance_to(np.arange(1, int(round(wf.period * 250000.0)) + 1))[:, R_V]
    step = config.slew_limit / 250000.0
    assert np.max(np.abs(np.diff(volts))) <= step * (1 + 1e-12)
    peak = int(np.argmax(volts))
    drop_samples = int(np.flatnonzero(volts[peak:] == 0.0)[0])
    expected = abs(wf.end_of_rise) * 5.106e-10 / 0.002 * 250000.0
    assert abs(drop_samples - expected) <= 1.0


# -- temperature --------------------------------------------------------------------------
def test_d15_table_keeps_a_fifth_to_a_third_at_4_kelvin():
    """The table: exactly 1 at 293.15 K, increasing with temperature, between a fifth and
    a third at 4.2 K (docs/model.md section 7) and a factor of about 4 down at 1 K."""
    ratios = [r for _, r in D15_TABLE]
    assert d15_ratio(293.15) == 1.0
    assert all(a < b for a, b in zip(ratios, ratios[1:]))
    assert 0.2 <= d15_ratio(4.2) <= 1.0 / 3.0
    assert d15_ratio(1.0) == pytest.approx(0.25, abs=0.01)
    with pytest.raises(ValueError, match="environment.temperature"):
        d15_ratio(0.5)


@pytest.mark.parametrize("path", [PAPER, PAPER_FEM], ids=["lumped", "fem"])
def test_temperature_scales_the_static_stroke_exactly(path):
    """Lumped and FEM plants: the free stroke per volt (the static gain, with the FEM's
    residual voltage term) at 77 K and 4.2 K is the room-temperature one times the d15
    ratio; the modes themselves (frequencies, contact gains) are unchanged."""
    room = device(path).build_plant()
    for temperature in (77.0, 4.2):
        cold = device(path, environment={"temperature": temperature}).build_plant()
        ratio = d15_ratio(temperature)
        assert cold.static_gain == pytest.approx(ratio * room.static_gain, rel=1e-12)
        assert np.array_equal(cold.omega, room.omega)
        assert np.array_equal(cold.contact_gain, room.contact_gain)


def test_cold_plate_has_less_capacitance_so_more_slew():
    """The permittivity follows d15, so at 4.2 K the same current slews faster by 1/ratio."""
    room = device(amplifier={"max_current": 0.01})
    cold = device(amplifier={"max_current": 0.01}, environment={"temperature": 4.2})
    assert cold.slew_limit == pytest.approx(room.slew_limit / d15_ratio(4.2), rel=1e-12)


def test_step_falls_on_cooling():
    """The step at 293, 77 and 4.2 K falls with d15 (and stays positive)."""
    steps = [simulate(device(environment={"temperature": t}), 3).mean_step_m
             for t in (293.15, 77.0, 4.2)]
    assert steps[0] > steps[1] > steps[2] > 0.0
    assert steps[2] < 0.5 * steps[0]


# -- the ideal device stays the paper's ----------------------------------------------------
@pytest.mark.parametrize("path", [PAPER, PAPER_FEM], ids=["lumped", "fem"])
def test_explicit_ideal_keys_reproduce_the_paper_bit_for_bit(path):
    """Every realistic-device key written out at its ideal default gives the shipped
    file's steps bit for bit."""
    ideal = device(path, seed=0, sensor={"noise": 0.0, "resolution": 0.0, "latency": 0.0,
                                         "bandwidth": 0.0},
                   amplifier={"noise": 0.0, "max_current": 0.0, "capacitance": 5.106e-10},
                   environment={"temperature": 293.15, "drift": 0.0})
    assert ideal.is_ideal
    assert simulate(ideal, 2).steps_m == simulate(device(path), 2).steps_m


def test_drive_commands_pass_the_realistic_amplifier_as_the_stream_does():
    """Second method: with 0.5 V rms amplifier noise and a 5 mA current limit (the 298 V
    drop takes 30 us), three periods played as a DriveCommand and the same periods pushed
    as a 250 kHz sample stream go through one seeded amplifier each: the plate voltage at
    every millisecond agrees to 1e-9 V and the slider to 1e-13 m. Both show the amplifier:
    the plate departs from the waveform's closed form by about the noise, and the step is
    smaller than the ideal amplifier's (the stretched drop)."""
    config = device(amplifier={"noise": 0.5, "max_current": 0.005}, seed=7)
    wf = config.waveform
    fs = DEFAULT_SAMPLE_RATE
    instants = np.arange(1, int(round(3 * wf.period * 1000)) + 1) * int(fs / 1000)
    commanded = Rig(config)
    assert commanded.drive_command(wf.shape, wf.amplitude, wf.rise_time, wf.drop_time,
                                   wf.delay_time, 3) is None
    rows_c = commanded.advance_to(instants)
    streamed = Rig(config, latency=0.0)
    streamed.source.push_chunk(np.tile(period_samples(wf, fs), 3), final=True)
    rows_s = streamed.advance_to(instants)
    assert np.max(np.abs(rows_c[:, R_V] - rows_s[:, R_V])) < 1e-9
    assert np.max(np.abs(rows_c[:, R_XS] - rows_s[:, R_XS])) < 1e-13
    clean = np.array([wf.voltage(t) for t in instants / fs])
    assert 0.3 < np.sqrt(np.mean((rows_c[:, R_V] - clean) ** 2)) < 0.7
    ideal = Rig(device())
    ideal.drive_command(wf.shape, wf.amplitude, wf.rise_time, wf.drop_time, wf.delay_time, 3)
    assert rows_c[-1, R_XS] < ideal.advance_to(instants)[-1, R_XS] - 1e-9
