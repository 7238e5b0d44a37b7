"""The realistic device's physics: incline, payload, friction along the travel, asymmetry.

Each test names its independent check: scipy's solve_ivp on the same equations
(physics.reference), an analytic limit, a symmetry, the profile's own statistics.
"""

import copy
import os

import numpy as np
import pytest

from inertial_slider_ros.physics.config import parse_config, read_yaml
from inertial_slider_ros.physics.integrator import O_VS, O_XS, _profile_at
from inertial_slider_ros.physics.profile import FrictionProfile, catmull_rom
from inertial_slider_ros.physics.reference import Reference
from inertial_slider_ros.physics.run import make_simulator, simulate

from conftest import CONFIG

G = 9.81


def device(model="lugre", variation=None, seed=0, **slider):
    """config/paper.yaml with slider keys, a friction law and friction.variation changed."""
    data = copy.deepcopy(read_yaml(os.path.join(CONFIG, "paper.yaml")))
    data["slider"].update(slider)
    data["friction"]["model"] = model
    if variation:
        data["friction"]["variation"] = variation
    data["seed"] = seed
    return parse_config(data, os.path.join(CONFIG, "paper.yaml"))


def kernel_and_reference(config, cycles):
    """Steps per period of the compiled kernel and of the solve_ivp reference."""
    wf = config.waveform
    sim = make_simulator(config)
    out, _ = sim.advance(wf.pieces(cycles))
    per = wf.pieces_per_period
    ours = np.diff(np.concatenate(([0.0], out[per - 1::per, O_XS])))
    xs = Reference(config.build_plant(), config.friction, profile=sim.profile).run(
        wf.pieces(cycles))
    ref = np.diff(np.concatenate(([0.0], xs[per - 1::per])))
    return ours, ref


# -- the profile ---------------------------------------------------------------------------
def test_profile_statistics_and_correlation():
    """The profile's own statistics: zero mean and unit variance on its grid (exactly), and
    the autocorrelation of the Gaussian filter, exp(-(d/l)^2): 1/e at one correlation
    length, within the sampling error of ~600 correlation lengths."""
    prof = FrictionProfile(rms=0.1, correlation_length=1e-5, seed=3, span=5e-3)
    r = prof.values
    assert abs(r.mean()) < 1e-12 and np.mean(r ** 2) == pytest.approx(1.0, rel=1e-12)
    for lag_l, expect in ((0.5, np.exp(-0.25)), (1.0, np.exp(-1.0)), (2.0, np.exp(-4.0))):
        lag = int(round(lag_l * 8))
        rho = np.mean(r * np.roll(r, lag))
        assert rho == pytest.approx(expect, abs=0.05), (lag_l, rho)
    # smooth between grid points: the cubic through the grid stays near unit variance
    x = np.linspace(-2e-3, 2e-3, 200001)
    assert np.std(prof.r(x)) == pytest.approx(np.std(r), rel=0.1)


def test_profile_is_drawn_from_the_seed():
    """Determinism: the same seed draws the same profile bit for bit, another seed another."""
    a = FrictionProfile(0.05, 1e-5, seed=7).values
    b = FrictionProfile(0.05, 1e-5, seed=7).values
    c = FrictionProfile(0.05, 1e-5, seed=8).values
    assert a.tobytes() == b.tobytes()
    assert np.corrcoef(a, c)[0, 1] < 0.2


def test_kernel_profile_is_the_numpy_profile():
    """Second implementation: the compiled kernel's cubic equals the numpy one to rounding
    (also across the period's wrap-around)."""
    prof = FrictionProfile(0.05, 2e-6, seed=1, span=1e-4)
    x = np.linspace(-1.5 * prof.period, 1.5 * prof.period, 2001)
    ours = np.array([_profile_at(prof.values, prof.x0, prof.dx, xi) for xi in x])
    assert np.allclose(ours, catmull_rom(prof.values, prof.x0, prof.dx, x), atol=1e-12)


def test_bad_correlation_length_names_the_key():
    """Bad input: a profile too fine for its travel is refused with the key's name."""
    with pytest.raises(ValueError, match="friction.variation.correlation_length"):
        FrictionProfile(0.05, 1e-12, span=5e-3)


# -- against the reference -----------------------------------------------------------------
@pytest.mark.parametrize("model", ["coulomb", "stribeck"])
def test_vertical_axis_agrees_with_reference(model):
    """Agreement with an independent solution: solve_ivp (DOP853 between located events, the
    stuck force solved afresh from the constraint) on a vertical axis with payload and
    preload, drive downwards, within 0.1 % per step (Stribeck: 0.003 %; -0.34 % when its
    reversals inside a step ignored the axis's tight position bound)."""
    config = device(model, incline=90.0, preload=5e-3, payload=5e-5)
    ours, ref = kernel_and_reference(config.with_waveform(direction=-1), 2)
    assert np.all(np.abs(ours / ref - 1.0) < 1e-3), (ours, ref)


def test_friction_variation_agrees_with_reference():
    """Agreement with solve_ivp, which evaluates the profile continuously where the kernel
    holds it per step: a profile of 0.1 um correlation length (it changes within one step's
    travel), 20 % rms and 30 % asymmetry, within 0.1 % per step."""
    config = device("stribeck", variation={"rms": 0.2, "correlation_length": 1e-7,
                                           "asymmetry": 0.3})
    ours, ref = kernel_and_reference(config, 2)
    assert np.all(np.abs(ours / ref - 1.0) < 1e-3), (ours, ref)


# -- symmetry and analytic limits ----------------------------------------------------------
def test_mirror_image_moves_as_mirror_image():
    """Symmetry: on a level axis, driving backwards over a profile r(x) with asymmetry a gives
    the mirror image of driving forwards over r(-x) with asymmetry -a (to rounding)."""
    config = device(variation={"rms": 0.1, "correlation_length": 2e-7, "asymmetry": 0.2})
    back = make_simulator(config.with_waveform(direction=-1))
    fwd = make_simulator(config)
    twin = type(fwd)(fwd.plant, fwd.friction, **config.simulator_options(),
                     profile=back.profile.mirrored())
    wf = config.waveform
    xb = back.advance(config.with_waveform(direction=-1).waveform.pieces(4))[0][:, O_XS]
    xf = twin.advance(wf.pieces(4))[0][:, O_XS]
    assert np.allclose(xb, -xf, rtol=1e-9, atol=1e-15)
    # and without asymmetry and variation the two directions mirror exactly
    plain = device()
    up = simulate(plain, 3).steps_m
    down = simulate(plain.with_waveform(direction=-1), 3).steps_m
    assert np.array_equal(np.array(up), -np.array(down))


def test_load_the_contact_cannot_hold_falls_freely():
    """Analytic: a payload whose weight exceeds the static friction (M g > F_s) breaks loose at
    once and slides down under M x'' = F_c - M g (Coulomb) whatever the plate does: after
    the first microseconds (the plate, loaded from rest, rings and flips the friction a few
    times) v_s falls by (g - F_c/M) per second exactly; and a drive makes no upward
    progress, which the run's lift verdict says."""
    preload, mass = 5e-3, 6.54e-5
    payload = 3.2e-3 / G - mass              # M g = 3.2 mN > F_s = 0.53 * 5 mN
    config = device("coulomb", incline=90.0, preload=preload, payload=payload)
    m = mass + payload
    assert m * G > 0.53 * preload
    sim = make_simulator(config)
    out, _ = sim.advance(np.array([[1e-3, 0, 0, 0, 0, 0, 0.0]] * 6))
    a = G - 0.36 * preload / m
    dt = np.diff(out[1:, 0])
    assert np.allclose(np.diff(out[1:, O_VS]), -a * dt, rtol=1e-9, atol=0)
    assert np.allclose(np.diff(out[1:, O_XS]), out[1:-1, O_VS] * dt - 0.5 * a * dt ** 2,
                       rtol=1e-9, atol=0)
    result = simulate(config, 2)
    assert result.mean_step_m < 0.0
    assert result.lift is not None and not result.lift.lifts
    assert "does not lift the load" in result.lift.message


def test_vertical_axis_steps_up_less_than_down():
    """Physics of section 7: the weight acts during every slip, so the step up is smaller
    than the step down and both differ from the level axis's by a similar amount."""
    config = device(incline=90.0, preload=5e-3)
    up = simulate(config, 3)
    down = simulate(config.with_waveform(direction=-1), 3)
    level = simulate(device(preload=5e-3), 3)
    assert 0 < up.mean_step_m < level.mean_step_m < -down.mean_step_m
    assert up.lift.lifts and down.lift is None


def test_same_seed_same_run_other_seed_other_stage():
    """Determinism: the same device file gives bit-identical steps, another seed others."""
    var = {"rms": 0.05, "correlation_length": 2e-7}
    a = simulate(device(variation=var, seed=1), 4).steps_m
    b = simulate(device(variation=var, seed=1), 4).steps_m
    c = simulate(device(variation=var, seed=2), 4).steps_m
    assert a == b and a != c


def test_vertical_lugre_axis_agrees_with_radau():
    """Agreement with scipy Radau on the default law (LuGre) on a vertical axis with payload,
    one period, within 0.1 % (the inclined axis's tighter position bound is what makes it:
    the long slow slide after the drop accumulates the error of each step)."""
    config = device(incline=90.0, preload=5e-3, payload=5e-5)
    ours, ref = kernel_and_reference(config, 1)
    assert np.all(np.abs(ours / ref - 1.0) < 1e-3), (ours, ref)


# -- the command line ----------------------------------------------------------------------
def test_payload_table_finds_where_the_axis_stops_lifting(capsys):
    """Analytic bounds: the measured lifting limit lies between the payloads where the weight
    meets the kinetic and the static friction (F_c/g - m < limit < F_s/g - m), and the CLI
    prints the table and reports the drive that cannot lift."""
    from inertial_slider_ros.cli.main import main
    from inertial_slider_ros.cli.realism import payload_table
    path = os.path.join(CONFIG, "paper.yaml")
    table = payload_table(path, [0.0, 1e-4, 1.5e-4, 2.5e-4], incline=90.0, preload=5e-3,
                          cycles=3)
    ups = [r["step_up_m"] for r in table["rows"]]
    downs = [r["step_down_m"] for r in table["rows"]]
    assert ups[0] > ups[1] > 0.0 > ups[2] and all(u < d for u, d in zip(ups, downs))
    lim = table["limits"]
    assert lim["stops_a_slip_below_kg"] < table["stops_lifting_at_kg"] \
        < lim["holds_at_rest_below_kg"]
    assert not table["rows"][3]["lifts"] and table["rows"][3]["falls_to_end_stop"]
    assert main(["payload", path, "--incline", "90", "--preload", "5e-3", "--payloads",
                 "0,2.5e-4", "--cycles", "3"]) == 0
    text = capsys.readouterr().out
    assert "does not lift: falls to the end stop" in text and "stops lifting" in text
    assert main(["payload", path, "--incline", "90", "--payloads", "0"]) == 2
    assert "slider.preload" in capsys.readouterr().err


def test_variation_statistics_match_the_sensitivities():
    """Second method: the steps over the travel follow the first-order prediction from the
    step's sensitivity to the friction level (two runs at mu (1 +- rms)) and to the asymmetry,
    applied to the profile at the slider's positions: means within 0.1 nm, rms within 15 %,
    correlated > 0.95."""
    from inertial_slider_ros.cli.realism import device as load, variation_study
    config = load(os.path.join(CONFIG, "paper.yaml"),
                  variation={"rms": 0.2, "correlation_length": 2e-6, "asymmetry": 0.1})
    study = variation_study(config, cycles=40)
    for name in ("forward", "backward"):
        r = study[name]
        meas, pred = r["measured"], r["predicted_from_profile"]
        assert abs(meas["mean_m"] - pred["mean_m"]) < 0.1e-9, (name, meas, pred)
        assert meas["rms_m"] == pytest.approx(pred["rms_m"], rel=0.15)
        assert r["correlation"] > 0.95
    assert study["same_seed_bit_identical"] and study["other_seed"]["differs"]
