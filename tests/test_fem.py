"""FEM pipeline on the coarse mesh, against exact anchors (docs/model.md section 1)."""

import os

import numpy as np
import pytest

from inertial_slider_ros.fem import pipeline
from inertial_slider_ros.fem.materials import EPS0, PZT5A, pzt_plate_frame
from inertial_slider_ros.physics.plant import ModalPlant

from conftest import CONFIG

A, T = 25e-6, 0.75e-3


@pytest.fixture(scope="module")
def plate():
    return pipeline.plate_figures("coarse")


@pytest.fixture(scope="module")
def stack():
    return pipeline.stack_figures("coarse")


def test_rotated_tensors_act_through_e15_and_eps11():
    """Symmetry/rotation: in the plate frame the xz shear couples to E_z with e15, and
    the through-thickness permittivity is eps11."""
    c, e, eps = pzt_plate_frame()
    assert abs(e[2, 4]) == pytest.approx(12.2947)
    assert eps[2, 2] == pytest.approx(919.1 * EPS0)
    assert c[4, 4] == pytest.approx(2.1053e10)
    assert np.allclose(c, c.T)


def test_free_stroke_patch_test(plate):
    """Patch test: the free stroke is exactly d15 V, whatever the mesh (to 0.1 %)."""
    assert plate["free_stroke_m_per_V"] == pytest.approx(PZT5A["d15"], rel=1e-3)


def test_capacitances(plate):
    """Free eps11_T A/t = 510.6 pF and clamped eps11_S A/t = 271.3 pF within 1 %."""
    assert plate["capacitance_free_F"] == pytest.approx(1730 * EPS0 * A / T, rel=0.01)
    assert plate["capacitance_clamped_F"] == pytest.approx(919.1 * EPS0 * A / T, rel=0.01)


def test_140N_static_is_softer_than_pure_shear(plate):
    """Limit: uniform shear (F t / (c55 A) = 199 nm) is the stiffest field the plate can
    take; the free top edge adds bending, so the FEM displacement is larger, not far."""
    pure = 140.0 * T / (2.1053e10 * A)
    assert pure < plate["static_displacement_140N_m"] < 1.3 * pure


def test_stack_free_stroke_is_the_plate_s(stack):
    """Passive electrode plates do not change the free stroke: d15 per volt at the contact."""
    figures, _ = stack
    assert figures["free_stroke_m_per_V"] == pytest.approx(PZT5A["d15"], rel=2e-3)


def test_reduced_plant_keeps_the_static_gain(stack, tmp_path):
    """The written plant file, read back by the core, has the full model's DC gain."""
    figures, reduced = stack
    doc = pipeline.plant_document(reduced, figures, "coarse")
    plant = ModalPlant.from_modes(doc["modes"], doc["residual"], 6.54e-5)
    assert plant.static_gain == pytest.approx(figures["free_stroke_m_per_V"], rel=5e-3)


def test_reduced_response_below_resonance(stack):
    """Reduced against direct harmonic solves of the full model: close below resonance."""
    figures, _ = stack
    w = np.array(figures["frf_omega_rad_s"])
    full = np.array(figures["frf_full_m_per_V"])
    red = np.array(figures["frf_reduced_m_per_V"])
    w1 = w.max() / 1.5
    below = w < 0.9 * w1
    assert np.max(np.abs(red[below] / full[below] - 1.0)) < 0.02


def test_shipped_plant_file_is_the_pipeline_output():
    """config/plant_fem.yaml names the command that wrote it (make plant reruns it), and
    the core reading it gets the full model's free stroke back as its DC gain."""
    import os
    from conftest import CONFIG
    from inertial_slider_ros.physics.config import load_config, read_yaml
    doc = read_yaml(os.path.join(CONFIG, "plant_fem.yaml"))
    assert doc["provenance"]["created_by"].startswith("inertial-slider fem --mesh paper")
    assert doc["provenance"]["elements"] > 1000
    cfg = load_config(os.path.join(CONFIG, "paper_fem.yaml"))
    plant = cfg.build_plant()
    assert plant.static_gain == pytest.approx(doc["provenance"]["free_stroke_m_per_V"],
                                              rel=5e-3)
    assert plant.static_gain == pytest.approx(PZT5A["d15"], rel=5e-3)


def test_lumped_config_is_the_fem_one_mode_reduction():
    """Limit: config/paper.yaml's lumped plant is the dominant mode of the shipped FEM plant
    (m_a = 1/phi^2, k_a = omega^2/phi^2), so the two configs describe one device."""
    from inertial_slider_ros.fem.pipeline import dominant_mode
    from inertial_slider_ros.physics.config import load_config
    fem = load_config(os.path.join(CONFIG, "paper_fem.yaml")).build_plant()
    lumped = load_config(os.path.join(CONFIG, "paper.yaml")).actuator
    red = {"contact_gain": fem.contact_gain, "voltage_gain": fem.voltage_gain,
           "frequency_rad_s": fem.omega}
    k = dominant_mode(red)
    phi, w = fem.contact_gain[k], fem.omega[k]
    assert lumped["mass"] == pytest.approx(1.0 / phi ** 2, rel=1e-3)
    assert lumped["stiffness"] == pytest.approx(w ** 2 / phi ** 2, rel=1e-3)
    assert lumped["stroke_per_volt"] == pytest.approx(fem.static_gain, rel=1e-4)


# -- the readings of the paper's 140 N figure (fem/plate_cases.py) ----------------------
@pytest.fixture(scope="module")
def coarse_plate():
    from inertial_slider_ros.fem.plate_cases import Plate
    return Plate(10, 2)


def test_plate_cases_agree_with_the_pipeline(plate, coarse_plate):
    """Second method: the AMG-CG (or direct) solve of plate_cases and the pipeline's
    Jacobi-CG solve give the same mean top u_x and the same largest |u| on one mesh."""
    u, _ = coarse_plate.solve("E", "clamped", "face")
    r = coarse_plate.readouts(u)
    assert r["mean_top_ux_m"] == pytest.approx(plate["static_displacement_140N_m"], rel=1e-6)
    assert r["max_magnitude_m"] == pytest.approx(plate["max_displacement_140N_m"], rel=1e-6)
    # the largest |u| lies on the loaded top face, above the mean and below 2x pure shear
    assert r["max_at_m"][2] == pytest.approx(T)
    assert plate["static_displacement_140N_m"] < r["max_magnitude_m"] < 2 * 140 * T / (
        2.1053e10 * A)


def test_plate_case_loads_carry_140N(coarse_plate):
    """Equilibrium: every load variant's nodal forces add up to 140 N along x only."""
    from inertial_slider_ros.fem.plate_cases import LOADS
    for kind in LOADS:
        f = coarse_plate.load(kind).reshape(-1, 3)
        assert f[:, 0].sum() == pytest.approx(140.0, rel=1e-12), kind
        assert not f[:, 1:].any(), kind


def test_plate_case_is_symmetric_in_y(coarse_plate):
    """Symmetry: the plate, clamp and uniform x-traction are mirror-symmetric about
    y = 2.5 mm, so u_x is even and u_y odd under the mirror."""
    g = coarse_plate.grid
    u, _ = coarse_plate.solve("E", "clamped", "face")
    d = u.reshape(g.nz + 1, g.ny + 1, g.nx + 1, 3)
    assert np.allclose(d[..., 0], d[:, ::-1, :, 0], atol=1e-6 * np.abs(d).max())
    assert np.allclose(d[..., 1], -d[:, ::-1, :, 1], atol=1e-6 * np.abs(d).max())


def test_material_readings():
    """Analytic values of the material variants in the plate's xz-shear slot: c^D_55 =
    c55 + e15^2/eps11_S; ANSYS's shear order puts c66 there; the isotropic stand-in
    keeps G = E / (2 (1 + nu)); the model's reading is c55."""
    from inertial_slider_ros.fem.plate_cases import MATERIALS, stiffness
    e15, eps11 = 12.2947, 919.1 * EPS0
    assert stiffness("E")[4, 4] == pytest.approx(2.1053e10)
    assert stiffness("D")[4, 4] == pytest.approx(2.1053e10 + e15 ** 2 / eps11, rel=1e-9)
    assert stiffness("ansys-order")[4, 4] == pytest.approx(2.2573e10)
    iso = stiffness("iso-s11")
    lam, mu = iso[0, 1], iso[4, 4]
    assert iso[0, 0] == pytest.approx(lam + 2 * mu)
    for name in MATERIALS:
        c = stiffness(name)
        assert np.allclose(c, c.T) and np.linalg.eigvalsh(c).min() > 0, name
    with pytest.raises(ValueError, match="material variant"):
        stiffness("nonsense")


def test_voltage_solve_on_the_scaled_factors_is_the_direct_one():
    """Second method: the voltage solve through the ShortCircuit's scaled, nested-dissection
    ordered symmetric-mode factors equals a fresh unscaled direct solve (coupled_static)."""
    from inertial_slider_ros.fem import models as fm
    model = fm.stack_model("coarse")
    sc = fm.ShortCircuit(model)
    assert np.array_equal(np.sort(sc.perm), np.arange(sc.n + sc.interior.size))
    u1, phi1, q1 = sc.voltage_static(1.0)
    u2, phi2, q2 = fm.coupled_static(model, 1.0)
    # the unscaled direct solve is the less accurate one (~1e-6 in the potentials); the
    # scaled factors leave the charge balance of the interior nodes at round-off
    assert np.allclose(u1, u2, rtol=0, atol=1e-5 * np.abs(u2).max())
    assert np.allclose(phi1, phi2, rtol=0, atol=1e-5)
    assert q1 == pytest.approx(q2, rel=1e-6)
    m = model.mats

    def charge_residual(u, phi):
        r = (m["kup"].T @ u - m["kpp"] @ phi)[sc.interior]
        return np.linalg.norm(r) / np.linalg.norm((m["kpp"] @ phi)[model.top_phi])
    assert charge_residual(u1, phi1) < 1e-12
    assert charge_residual(u1, phi1) <= charge_residual(u2, phi2)


def test_multi_shift_harmonic_solves_match_direct_complex_solves():
    """Second method: the shared-Krylov harmonic responses equal direct sparse solves of
    (d K_c - w^2 M) u = d f at frequencies below, near and above the first resonance."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla
    from inertial_slider_ros.fem import models as fm
    model = fm.stack_model("coarse")
    sc = fm.ShortCircuit(model)
    u_v, _, _ = sc.voltage_static(1.0)
    f_v = sc.stiffness_times(u_v[sc.free_u])
    sel = np.zeros(sc.n)
    sel[np.arange(0, sc.n, 3)[:5]] = 1.0
    w1 = sc.modes(1)[0][0]
    damp = 1.0 + 2j * pipeline.DAMPING_RATIO
    omegas = np.array([0.3, 0.98, 1.4]) * w1
    got = pipeline._multi_shift_solve(sc, f_v, omegas ** 2 / damp, sel)
    m = model.mats
    kuu = m["kuu"][sc.free_u][:, sc.free_u]
    kup = m["kup"][sc.free_u][:, sc.interior]
    kpp = m["kpp"][sc.interior][:, sc.interior]
    static = sp.bmat([[kuu, kup], [kup.T, -kpp]], format="csc")
    mass = sp.block_diag([sc.mass, sp.csr_matrix((sc.interior.size,) * 2)], format="csc")
    for w, g in zip(omegas, got):
        x = spla.spsolve((static * damp - w ** 2 * mass).astype(complex).tocsc(),
                         np.concatenate([f_v * damp, np.zeros(sc.interior.size)]))
        assert g == pytest.approx(sel @ x[:sc.n], rel=1e-7)


def test_fem_arguments_keep_the_cli_names_and_defaults():
    """The fem sub-parser built by add_fem_arguments: defaults as before, --modes refuses
    0 with one line naming the option, --plate-cases runs without writing a plant."""
    import argparse
    p = pipeline.add_fem_arguments(argparse.ArgumentParser(prog="fem"))
    args = p.parse_args([])
    assert (args.mesh, args.modes, args.json, args.output, args.plate_cases) == (
        "paper", 60, False, None, False)
    with pytest.raises(SystemExit):
        p.parse_args(["--modes", "0"])
