"""The compiled integrator against independent checks.

Each test names its check: analytic limit, exact discretisation, agreement with scipy's
solve_ivp (Radau / DOP853 with events) on the same equations, symmetry, convergence.
"""

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

from inertial_slider_ros.physics.friction import MODELS, Friction
from inertial_slider_ros.physics.integrator import O_MODE, O_XA, O_XS, Ladder, Simulator
from inertial_slider_ros.physics.plant import ModalPlant
from inertial_slider_ros.physics.reference import Reference
from inertial_slider_ros.physics.run import simulate
from inertial_slider_ros.physics.waveforms import SHAPES, Waveform

from conftest import two_mode_plant


def steps_of(sim, wf, cycles):
    out, _ = sim.advance(wf.pieces(cycles))
    ends = out[wf.pieces_per_period - 1::wf.pieces_per_period, O_XS]
    return np.diff(np.concatenate(([0.0], ends)))


def reference_steps(plant, friction, wf, cycles, rtol=1e-9):
    xs = Reference(plant, friction, rtol=rtol).run(wf.pieces(cycles))
    ends = xs[wf.pieces_per_period - 1::wf.pieces_per_period]
    return np.diff(np.concatenate(([0.0], ends)))


def test_ladder_is_the_exact_discretisation(paper_plant):
    """Exact discretisation: the ladder's transition matrix is expm(A h) (scipy, unscaled)
    and its voltage response integrates a cubic input exactly (checked by quadrature)."""
    lad = Ladder(paper_plant, 1e-6, 3)
    a, b_v, _ = paper_plant.slip_system()
    for j, h in enumerate([1e-6, 5e-7, 2.5e-7]):
        assert np.allclose(lad.phi[j, 0], scipy.linalg.expm(a * h), rtol=1e-9, atol=1e-12)
    # V(s) = 1 + 2 s/h - s^2/h^2 on [0, h]: Hermite data V0=1, hV0'=2, V1=2, hV1'=0
    h = 1e-6
    s = np.linspace(0, h, 4001)
    v = 1 + 2 * s / h - (s / h) ** 2
    resp = np.array([scipy.linalg.expm(a * (h - si)) @ b_v * vi for si, vi in zip(s, v)])
    quad = np.trapezoid(resp, s, axis=0)
    assert np.allclose(lad.gv[0, 0] @ np.array([1.0, 2.0, 2.0, 0.0]), quad, rtol=1e-5,
                       atol=1e-12 * np.abs(quad).max())


def test_lumped_static_gain_is_the_free_stroke(paper_plant):
    """Limit: the lumped plant's DC gain is g_V = d15 = 584 pm/V."""
    assert paper_plant.static_gain == pytest.approx(5.84e-10, rel=1e-12)


def test_stuck_slider_follows_the_plate_without_creep(paper_plant):
    """Stick as a state: below breakaway the slider is the plate plus a constant offset,
    to rounding, and follows the quasi-static stroke g_V V."""
    sim = Simulator(paper_plant, Friction(model="coulomb"))
    slow = Waveform(shape="linear", amplitude=10.0, rise_time=50e-3, drop_time=50e-3,
                    delay_time=1e-3)
    out, _ = sim.advance(slow.pieces(3))
    assert np.all(out[:, O_MODE] == 0)                  # stuck throughout
    assert np.max(np.abs(out[:, O_XS] - out[:, O_XA])) < 1e-20
    assert sim.counter("breakaway") == 0
    rise_end = out[0]
    assert rise_end[O_XS] == pytest.approx(5.84e-10 * 10.0, rel=1e-4)


@pytest.mark.parametrize("shape", SHAPES)
def test_lugre_steps_agree_with_radau(paper_plant, shape):
    """Agreement with an independent solution: scipy Radau (rtol 1e-9, piecewise over
    rise, drop, delay) on the same LuGre ODE, within 0.1 % per step."""
    wf = Waveform(shape=shape)
    fr = Friction()
    ours = steps_of(Simulator(paper_plant, fr), wf, 1)
    ref = reference_steps(paper_plant, fr, wf, 1)
    assert np.all(np.abs(ours / ref - 1.0) < 1e-3), (ours, ref)


@pytest.mark.parametrize("model", ["coulomb", "stribeck", "exponential"])
def test_ideal_laws_agree_with_event_located_reference(paper_plant, model):
    """Agreement with an independent hybrid solution: DOP853 (rtol 1e-10) between
    stick/slip events located by solve_ivp, within 0.1 % per step, and since the slip
    reversals are taken inside a step: Coulomb within 0.002 % (measured 0.0004 %), the
    Stribeck-type laws within 0.01 % (measured 0.0024 %; 0.0167 % before)."""
    wf = Waveform()
    fr = Friction(model=model)
    ours = steps_of(Simulator(paper_plant, fr), wf, 2)
    ref = reference_steps(paper_plant, fr, wf, 2, rtol=1e-10)
    bound = 2e-5 if model == "coulomb" else 1e-4
    assert np.all(np.abs(ours / ref - 1.0) < bound), (ours, ref)


def test_sticking_on_the_fem_plant_agrees_with_reference_and_converges():
    """Coulomb on the 27-mode FEM plant, where the ringing plate makes the contact stick
    and break loose ~95 times a period: against DOP853 with located events within
    0.05 % (measured 0.011 %; 0.41 % when each stick dropped the relative momentum gained
    in its last step), and convergent in the event floor: min_step 10x smaller moves
    the step by under 0.01 % (0.36 % before)."""
    import os

    from conftest import CONFIG
    from inertial_slider_ros.physics.config import load_config
    cfg = load_config(os.path.join(CONFIG, "paper_fem.yaml"))
    plant, fr, wf = cfg.build_plant(), replace(cfg.friction, model="coulomb"), cfg.waveform
    ours = steps_of(Simulator(plant, fr), wf, 1)
    finer = steps_of(Simulator(plant, fr, min_step=2e-11), wf, 1)
    ref = reference_steps(plant, fr, wf, 1, rtol=1e-10)
    assert abs(ours[0] / ref[0] - 1.0) < 5e-4, (ours, ref)
    assert abs(finer[0] / ours[0] - 1.0) < 1e-4, (ours, finer)


@pytest.mark.parametrize("model", ["coulomb", "karnopp", "stribeck"])
def test_slip_reversals_are_taken_inside_a_step(paper_plant, model):
    """Cost, counted: each of the ~130 slip reversals a period (the plate ringing after
    the drop) is taken inside one step, not searched for down to the finest step: under
    900 step evaluations a period (2,200-2,800 when each reversal was located to 0.2 ns)
    and no more than a few steps at the floor."""
    wf = Waveform()
    sim = Simulator(paper_plant, Friction(model=model))
    sim.advance(wf.pieces(2))
    per_period = {name: sim.counter(name) / 2 for name in ("accepted", "rejected",
                                                           "reversal", "floor")}
    assert per_period["reversal"] > 100, per_period
    assert per_period["accepted"] + per_period["rejected"] < 900, per_period
    assert per_period["floor"] < 10, per_period


def test_modal_plant_agrees_with_radau():
    """Agreement with Radau on a two-mode modal plant (the FEM-reduced form), at the
    tolerance the FEM configs ship with (simulation.tolerance: 0.3)."""
    plant = two_mode_plant()
    wf = Waveform()
    fr = Friction()
    ours = steps_of(Simulator(plant, fr, tolerance=0.3), wf, 1)
    ref = reference_steps(plant, fr, wf, 1)
    assert np.all(np.abs(ours / ref - 1.0) < 1e-3), (ours, ref)


def test_one_mode_modal_plant_is_the_lumped_plant(paper, paper_plant):
    """Limit: a plant file with the lumped plant's single mode gives the same steps."""
    p = paper_plant
    modes = [{"frequency_hz": p.omega[0] / (2 * np.pi), "damping_ratio": p.zeta[0],
              "contact_gain": p.contact_gain[0], "voltage_gain": p.voltage_gain[0]}]
    modal = ModalPlant.from_modes(modes, {}, p.slider_mass)
    wf = paper.waveform
    a = steps_of(Simulator(p, paper.friction), wf, 2)
    b = steps_of(Simulator(modal, paper.friction), wf, 2)
    assert np.allclose(a, b, rtol=1e-9)


def test_residual_pseudo_mode_keeps_the_static_gain():
    """Limit: folding a static residual into a pseudo-mode adds exactly r_V to the DC gain."""
    base = two_mode_plant()
    modes = [{"frequency_hz": w / (2 * np.pi), "damping_ratio": z, "contact_gain": f,
              "voltage_gain": b} for w, z, f, b in
             zip(base.omega, base.zeta, base.contact_gain, base.voltage_gain)]
    plant = ModalPlant.from_modes(modes, {"voltage": 2e-12, "force": 1e-10}, 6.54e-5)
    assert plant.static_gain == pytest.approx(base.static_gain + 2e-12, rel=1e-12)
    assert plant.static_compliance == pytest.approx(base.static_compliance + 1e-10, rel=1e-12)


def test_reversed_voltage_mirrors_the_step(paper):
    """Symmetry: the opposite voltage gives the mirrored step."""
    fwd = simulate(paper, 3).steps_m
    rev = simulate(paper.with_waveform(direction=-1), 3).steps_m
    assert np.allclose(rev, -np.array(fwd), rtol=1e-9)


@pytest.mark.parametrize("model", MODELS)
def test_every_friction_model_steps_forward(paper, model):
    """Every law advances the slider at the paper's drive, by about the free stroke."""
    cfg = replace(paper, friction=replace(paper.friction, model=model))
    steps = simulate(cfg, 3).steps_m
    stroke = 5.84e-10 * paper.waveform.amplitude
    assert all(0.5 * stroke < s < 1.5 * stroke for s in steps), steps


def test_halving_the_tolerance_changes_the_step_little(paper_plant):
    """Convergence: halving the tolerance changes the step by less than the 0.1 % accuracy
    target (measured: 0.02 %; benchmarks/accuracy.py lists every shape)."""
    wf = Waveform()
    fr = Friction()
    a = steps_of(Simulator(paper_plant, fr, tolerance=1.0), wf, 2)[-1]
    b = steps_of(Simulator(paper_plant, fr, tolerance=0.5), wf, 2)[-1]
    assert abs(a / b - 1.0) < 1e-3


def test_runs_are_bit_identical(paper):
    """Determinism: the same input gives bit-identical output."""
    a = simulate(paper, 2)
    b = simulate(paper, 2)
    assert a.steps_m == b.steps_m and a.counters == b.counters


def test_slow_drop_gives_no_net_step(paper):
    """Limit: a drop as slow as the rise lets the slider follow the plate back: no step."""
    cfg = paper.with_waveform(shape="linear", drop_time=12e-3)
    steps = simulate(cfg, 2).steps_m
    assert abs(steps[-1]) < 1e-3 * 5.84e-10 * 300.0


def test_karnopp_tends_to_coulomb_as_its_stick_band_shrinks(paper):
    """Limit: Karnopp with a stick band dv -> 0 is Coulomb (itself checked against DOP853
    with located events): the step converges to Coulomb's as dv shrinks."""
    coulomb = simulate(replace(paper, friction=replace(paper.friction, model="coulomb")),
                       2).steps_m[-1]
    gaps = []
    for dv in (1e-6, 1e-8):
        fr = replace(paper.friction, model="karnopp", stick_velocity=dv)
        gaps.append(abs(simulate(replace(paper, friction=fr), 2).steps_m[-1] / coulomb - 1))
    assert gaps[0] < 1e-4 and gaps[1] < gaps[0]
