"""``inertial-slider fem``: build, validate and reduce the FE models; write the plant file.

Steps (progress on stderr):

1. PZT plate (the paper's mechanical model, 20,000 hexahedra on the paper mesh): the
   coupled free stroke (patch test: exactly d15 V) and the free and clamped capacitances;
   140 N of shear on the top face, static, and under the drive's time profile (peak).
2. Stack (Cu-Be / PZT / Cu-Be, bottom fixed): short-circuit modes (with the slider's
   balls as point masses at their contacts, and without them for the plant), the free
   stroke at the contact, and the reduction to mass-normalised modes plus the static
   residual (exact DC gain); the reduced frequency response against direct harmonic
   solves of the full model up to 1.5 x the first resonance.
3. The plant file (docs/interfaces.md section 3, with provenance) and the one-mode lumped
   values.
"""

import json
import os
import resource
import sys
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import yaml

from ..physics.waveforms import Waveform
from . import models as fm
from .materials import PZT5A, STEEL_52100

#: Stack meshes: the in-plane size follows the plate's mesh up to 0.2 mm (direct
#: factorisations of the full coupled stack are the cost that bounds it).
STACK_MESH = {"coarse": "coarse", "paper": "stack", "fine": "stack_fine",
              "paper-stack": "stack_paper"}
#: plate mesh run before each stack mesh (paper-stack: the stack at the paper's 0.1 mm)
PLATE_MESH = {"paper-stack": "paper"}
fm.MESHES.setdefault("stack", (25, 6))
fm.MESHES.setdefault("stack_fine", (35, 8))
fm.MESHES.setdefault("stack_paper", (50, 8))

BALL_DIAMETER = 2e-3           # m, the config's slider (two 52100 balls)
N_MODES = 60                   # computed (--modes); the plant keeps those that matter
DAMPING_RATIO = 0.02           # modal damping written to the plant file (see paper.yaml)


def log(msg):
    """Progress line on stderr."""
    print(f"[fem] {msg}", file=sys.stderr, flush=True)


def _clock():
    return time.perf_counter(), time.process_time()


def _since(start):
    """Wall and CPU time since ``start`` (from _clock), as text."""
    wall, cpu = _clock()
    return f"{wall - start[0]:.1f} s ({cpu - start[1]:.1f} s CPU)"


def _iterative(a, b, symmetric_positive):
    d = np.abs(a.diagonal())
    d[d == 0] = 1.0
    pre = spla.LinearOperator(a.shape, matvec=lambda v: v / d)
    if symmetric_positive:
        x, info = spla.cg(a, b, rtol=1e-11, M=pre, maxiter=50000)
    else:
        x, info = spla.minres(a, b, M=pre, rtol=1e-12, maxiter=100000)
    if info != 0:
        raise RuntimeError(f"iterative solver did not converge (info={info})")
    return x


def _plate_coupled(kuu, kup, kpp, rhs_u, rhs_p, coords, free_u):
    """(u, phi) of [[K_uu, K_up], [K_pu, -K_pp]] [u, phi] = [rhs_u, rhs_p] on the plate.

    With pyamg: the potentials condensed out (K_pp factorised; a scalar, Laplace-like
    block), then conjugate gradients on K_c = K_uu + K_up K_pp^-1 K_pu, preconditioned
    by smoothed-aggregation multigrid of K_uu (K_c is K_uu stiffened by at most
    1 / (1 - k15^2) along the coupled shear, so K_uu's multigrid serves it). Without
    pyamg: MINRES with a diagonal preconditioner on the whole indefinite system.
    """
    try:
        import pyamg
    except ImportError:
        sol = _iterative(sp.bmat([[kuu, kup], [kup.T, -kpp]], format="csr"),
                         np.concatenate([rhs_u, rhs_p]), False)
        return sol[:kuu.shape[0]], sol[kuu.shape[0]:]
    from .plate_cases import rigid_body_modes
    kpp_lu = spla.splu(kpp.tocsc())
    kpu = kup.T.tocsr()
    n = kuu.shape[0]
    kc = spla.LinearOperator((n, n), dtype=float,
                             matvec=lambda x: kuu @ x + kup @ kpp_lu.solve(kpu @ x))
    ml = pyamg.smoothed_aggregation_solver(kuu, B=rigid_body_modes(coords, free_u),
                                           symmetry="symmetric", strength="symmetric",
                                           max_coarse=500)
    b = rhs_u + kup @ kpp_lu.solve(rhs_p)
    u, info = spla.cg(kc, b, rtol=1e-11, M=ml.aspreconditioner(), maxiter=2000)
    if info != 0:
        raise RuntimeError(f"plate: coupled CG did not converge (info={info})")
    return u, kpp_lu.solve(kpu @ u - rhs_p)


def plate_figures(mesh):
    """Plate: elements, free stroke, capacitances, 140 N static and peak displacement."""
    t0 = time.perf_counter()
    model = fm.plate_model(mesh)
    log(f"plate: {model.grid.element_count()} hexahedra, {model.grid.n_nodes} nodes "
        f"assembled in {time.perf_counter() - t0:.1f} s")
    m = model.mats
    free_u = fm._free(model.n_u, model.fixed_u)
    interior = np.setdiff1d(model.pzt_nodes, np.concatenate([model.bottom_phi,
                                                             model.top_phi]))
    kuu = m["kuu"][free_u][:, free_u].tocsr()
    kup = m["kup"][free_u]
    kpp = m["kpp"]
    phi = np.zeros(model.grid.n_nodes)
    phi[model.top_phi] = 1.0
    coords = model.grid.coordinates()
    t1 = _clock()
    u = np.zeros(model.n_u)
    u[free_u], phi[interior] = _plate_coupled(
        kuu, kup[:, interior].tocsr(), kpp[interior][:, interior].tocsr(), -kup @ phi,
        kpp[interior] @ phi, coords, free_u)
    log(f"plate: coupled static solve in {_since(t1)}")
    stroke = fm.mean_top_ux(model, u)
    c_free = float((kpp @ phi - m["kup"].T @ u)[model.top_phi].sum())
    log(f"plate: free stroke {stroke * 1e12:.3f} pm/V, free capacitance {c_free * 1e12:.2f} pF")
    c_clamped = fm.clamped_capacitance(model)
    force = fm.top_traction(model, 140.0)
    us = np.zeros(model.n_u)
    t1 = _clock()
    try:
        import pyamg  # noqa: F401  (the multigrid solve below needs it)
        from .plate_cases import spd_solve
        us[free_u] = spd_solve(kuu, force[free_u], coords, free_u, rtol=1e-11)
    except ImportError:
        us[free_u] = _iterative(kuu, force[free_u], True)
    log(f"plate: 140 N static solve in {_since(t1)}")
    static = fm.mean_top_ux(model, us)
    # what a "total deformation" contour reports: the largest displacement magnitude over
    # the plate (at the loaded top edge; its convergence: docs/paper_figures.md)
    disp = us.reshape(-1, 3)
    magnitude = np.linalg.norm(disp, axis=1)
    at = int(np.argmax(magnitude))
    # transient: Rayleigh-Ritz on the static shape (the fundamental shear mode), the load
    # following the paper's drive profile normalised to 140 N at the end of the rise
    mass = m["m"][free_u][:, free_u]
    x = us[free_u]
    k_r = x @ (kuu @ x)
    m_r = x @ (mass @ x)
    omega = np.sqrt(k_r / m_r)
    peak = static * _peak_amplification(omega, 0.0)
    log(f"plate: 140 N static {static * 1e9:.2f} nm (mean top u_x), largest |u| "
        f"{magnitude[at] * 1e9:.2f} nm, first shear mode {omega / 2 / np.pi / 1e3:.1f} kHz, "
        f"peak {peak * 1e9:.2f} nm")
    return {"elements": model.grid.element_count(), "nodes": model.grid.n_nodes,
            "free_stroke_m_per_V": stroke, "capacitance_free_F": c_free,
            "capacitance_clamped_F": c_clamped, "static_displacement_140N_m": static,
            "max_displacement_140N_m": float(magnitude[at]),
            "max_displacement_at_m": model.grid.coordinates()[at].tolist(),
            "max_displacement_components_m": disp[at].tolist(),
            "peak_displacement_140N_m": peak, "first_mode_hz": omega / 2 / np.pi}


def _peak_amplification(omega, zeta):
    """Peak of x/x_static for an SDOF driven by one period of the paper's drive profile.

    Exact piecewise integration of x'' + 2 z w x' + w^2 x = w^2 f(t), f the exponential
    drive normalised to 1 at the end of the rise.
    """
    wf = Waveform()
    t = np.concatenate([np.linspace(0, wf.rise_time, 4001),
                        wf.rise_time + np.linspace(0, wf.drop_time, 401)[1:],
                        wf.rise_time + wf.drop_time + np.linspace(0, 200e-6, 4001)[1:]])
    f = wf.voltage(t) / wf.end_of_rise
    a = np.array([[0.0, 1.0], [-omega ** 2, -2 * zeta * omega]])
    state = np.zeros(2)
    peak = 0.0
    import scipy.linalg
    cache = {}
    for i in range(1, t.size):
        h = t[i] - t[i - 1]
        key = round(h, 15)
        if key not in cache:
            z = np.zeros((4, 4))
            z[:2, :2] = a * h
            z[1, 2] = omega ** 2 * h
            z[2, 3] = 1.0
            cache[key] = scipy.linalg.expm(z)
        e = cache[key]
        state = e[:2, :2] @ state + e[:2, 2] * f[i - 1] + e[:2, 3] * (f[i] - f[i - 1])
        peak = max(peak, abs(state[0]))
    return peak


def _contact_nodes(model):
    """Top-face nodes nearest the two ball contacts (at y = 1/4 and 3/4 of the plate)."""
    coords = model.grid.coordinates()
    top = model.top_nodes
    xy = coords[top, :2]
    points = [(fm.ELECTRODE[0] / 2, model.grid.ly / 2 + s * fm.PLATE[1] / 4) for s in (-1, 1)]
    return np.array([top[np.argmin(np.hypot(*(xy - p).T))] for p in points])


def stack_figures(mesh, with_frf=True, vtk_dir=None, n_modes=None):
    """Stack: modes, free stroke at the contact, reduced plant and its FRF check."""
    t0 = time.perf_counter()
    model = fm.stack_model(STACK_MESH[mesh])
    log(f"stack: {model.grid.element_count()} hexahedra, {model.grid.n_nodes} nodes")
    log(f"stack: assembled in {time.perf_counter() - t0:.1f} s")
    c0 = _clock()
    sc = fm.ShortCircuit(model)
    log(f"stack: coupled matrix factorised in {_since(c0)}")
    contact = _contact_nodes(model)
    sel = np.zeros(model.n_u)
    sel[3 * contact] = 1.0 / contact.size       # x_c = mean x-displacement at the contacts
    sel_f = sel[sc.free_u]
    # static free stroke per volt at the contact, and the equivalent nodal force of 1 V
    u_v, _, _ = sc.voltage_static(1.0)
    x_v = float(sel @ u_v)
    f_v = sc.stiffness_times(u_v[sc.free_u])
    c0 = _clock()
    freq, vecs = sc.modes(n_modes or N_MODES)
    log(f"stack: {freq.size} short-circuit modes in {_since(c0)}")
    phi = vecs.T @ sel_f
    b = vecs.T @ f_v
    # keep the modes that carry the voltage-to-contact path in the band; fold the rest
    # (higher ones, and in-band ones that barely touch the contact) into the residual
    share = np.abs(phi * b / freq ** 2) / abs(x_v)
    keep = share > 1e-5
    all_freq, all_vecs = freq, vecs
    freq, vecs, phi, b = freq[keep], vecs[:, keep], phi[keep], b[keep]
    flex = sc.solve(sel_f)                      # unit contact force -> displacements
    r_f = float(sel_f @ flex - np.sum(phi ** 2 / freq ** 2))
    r_v = float(x_v - np.sum(phi * b / freq ** 2))
    log(f"stack: free stroke {x_v * 1e12:.2f} pm/V at the contact; lowest modes "
        + ", ".join(f"{w / 2 / np.pi / 1e3:.1f}" for w in all_freq[:6]) + " kHz; kept "
        + ", ".join(f"{w / 2 / np.pi / 1e3:.1f}" for w in freq) + " kHz")
    # with the balls as point masses at the contacts
    ball = 4.0 / 3.0 * np.pi * (BALL_DIAMETER / 2) ** 3 * STEEL_52100["rho"]
    extra = np.zeros(model.n_u)
    coords = model.grid.coordinates()
    for node in contact:
        # each ball's mass spread over the top-face nodes within 0.3 mm of its contact,
        # so that the result does not hang on one node's local flexibility
        dist = np.hypot(*(coords[model.top_nodes, :2] - coords[node, :2]).T)
        near = model.top_nodes[dist <= 0.3e-3 + 1e-12]
        for d in range(3):
            extra[3 * near + d] += ball / near.size
    sc.mass = (sc.mass + sp.diags(extra[sc.free_u])).tocsr()
    freq_balls, _ = sc.modes(3)
    sc.mass = (sc.mass - sp.diags(extra[sc.free_u])).tocsr()
    out = {"elements": model.grid.element_count(), "free_stroke_m_per_V": x_v,
           "modes_hz": (all_freq / 2 / np.pi).tolist(),
           "kept_modes_hz": (freq / 2 / np.pi).tolist(),
           "modes_with_balls_hz": (freq_balls / 2 / np.pi).tolist(),
           "ball_mass_kg": ball}
    reduced = {"frequency_rad_s": freq, "contact_gain": phi, "voltage_gain": b,
               "residual_voltage": r_v, "residual_force": r_f}
    dc_red = float(np.sum(phi * b / freq ** 2) + r_v)
    out["dc_gain_error"] = abs(dc_red / x_v - 1.0)
    if with_frf:
        out.update(_frf_check(model, sc, sel_f, f_v, reduced))
    if vtk_dir:
        _write_vtk(vtk_dir, model, sc, u_v, all_vecs[:, :6])
    return out, reduced


def dominant_mode(red):
    """Index of the mode that carries most of the voltage-to-contact static gain."""
    return int(np.argmax(np.abs(red["contact_gain"] * red["voltage_gain"]
                                / red["frequency_rad_s"] ** 2)))


def _frf_check(model, sc, sel_f, f_v, red, points=14):
    """Voltage -> contact displacement, full model against reduced.

    Both with the same structural damping (stiffness times d = 1 + 2 i zeta), up to 1.5 x
    the resonance of the dominant mode. The full model's harmonic responses solve
    (d K_c - w^2 M) u = d f_V at every frequency: with K_c's factors this is
    (I - sigma S) u = u_0, S = K_c^-1 M, sigma = w^2 / d, u_0 = K_c^-1 f_V, and one Krylov
    basis of S from u_0 (Arnoldi, M-orthonormal) serves all the shifts, since the Krylov
    space of S does not depend on sigma. The basis grows until every frequency's residual
    is below 1e-10 of u_0, and each is then checked once more against the full matrices.
    """
    w1 = red["frequency_rad_s"][dominant_mode(red)]
    omegas = np.linspace(0.05, 1.5, points) * w1
    damp = 1.0 + 2j * DAMPING_RATIO
    sigma = omegas ** 2 / damp
    full = _multi_shift_solve(sc, f_v, sigma, sel_f)
    wn, phi, b = red["frequency_rad_s"], red["contact_gain"], red["voltage_gain"]
    # residual (static) terms act unchanged across the band
    reduced = np.array([np.sum(phi * b * damp / (wn ** 2 * damp - w ** 2))
                        + red["residual_voltage"] for w in omegas])
    err = np.abs(reduced - full) / np.abs(full)
    log(f"stack: reduced FRF against {omegas.size} harmonic solves of the full model, max "
        f"error {err.max() * 100:.3f} %")
    return {"frf_omega_rad_s": omegas.tolist(), "frf_full_m_per_V": np.abs(full).tolist(),
            "frf_reduced_m_per_V": np.abs(reduced).tolist(),
            "frf_max_error": float(err.max())}


def _multi_shift_solve(sc, f, sigma, sel, rtol=1e-10, max_basis=600):
    """Contact readout sel . u of (I - sigma_k S) u = K_c^-1 f at every shift sigma_k."""
    mass = sc.mass
    u0 = sc.solve(f)
    beta0 = np.sqrt(u0 @ (mass @ u0))
    basis = np.zeros((u0.size, max_basis + 1))
    mbasis = np.zeros_like(basis)
    h = np.zeros((max_basis + 1, max_basis))
    basis[:, 0] = u0 / beta0
    mbasis[:, 0] = mass @ basis[:, 0]
    t0 = _clock()
    for j in range(max_basis):
        w = sc.solve(mbasis[:, j])
        for _ in range(2):                      # Gram-Schmidt, twice (M inner product)
            c = mbasis[:, :j + 1].T @ w
            w -= basis[:, :j + 1] @ c
            h[:j + 1, j] += c
        mw = mass @ w
        h[j + 1, j] = np.sqrt(max(w @ mw, 0.0))
        m = j + 1
        if h[j + 1, j] > 0:
            basis[:, m] = w / h[j + 1, j]
            mbasis[:, m] = mw / h[j + 1, j]
        if m % 10 and h[j + 1, j] > 0:
            continue
        e1 = np.zeros(m)
        e1[0] = beta0
        ys = [np.linalg.solve(np.eye(m) - s * h[:m, :m], e1) for s in sigma]
        res = max(abs(s * h[m, m - 1] * y[-1]) for s, y in zip(sigma, ys)) / beta0
        if res < rtol or h[j + 1, j] == 0:
            break
    else:
        raise RuntimeError(f"harmonic solves: no convergence with {max_basis} basis vectors "
                           f"(residual {res:.1e})")
    out = []
    worst = 0.0
    for s, y in zip(sigma, ys):
        u = basis[:, :m] @ y
        # check with the assembled matrices, without the factors: K_c u - sigma M u = f
        r = (sc.stiffness_times(u.real) + 1j * sc.stiffness_times(u.imag)
             - s * (mass @ u) - f)
        worst = max(worst, np.linalg.norm(r) / np.linalg.norm(f))
        out.append(sel @ u)
    if worst > 1e-6:
        raise RuntimeError(f"harmonic solves: residual {worst:.1e} against the full model")
    log(f"stack: {m} Krylov vectors for {len(sigma)} harmonic solves in {_since(t0)}, "
        f"largest residual {worst:.1e}")
    return np.array(out)


def _write_vtk(folder, model, sc, u_v, vecs):
    import meshio
    os.makedirs(folder, exist_ok=True)
    cells = np.vstack([model.grid.elements(r) for r in range(model.grid.nz)])
    pts = model.grid.coordinates()
    data = {"static_1V": u_v.reshape(-1, 3)}
    for i in range(vecs.shape[1]):
        full = np.zeros(model.n_u)
        full[sc.free_u] = vecs[:, i]
        data[f"mode_{i + 1}"] = full.reshape(-1, 3)
    meshio.write(os.path.join(folder, "stack.vtu"),
                 meshio.Mesh(pts, [("hexahedron", cells)], point_data=data))
    log(f"VTK written to {folder}/stack.vtu")


def plant_document(reduced, stack, mesh, n_modes=None):
    """The plant file's content (docs/interfaces.md section 3)."""
    modes = [{"frequency_hz": float(w / 2 / np.pi), "damping_ratio": DAMPING_RATIO,
              "contact_gain": float(p), "voltage_gain": float(b)}
             for w, p, b in zip(reduced["frequency_rad_s"], reduced["contact_gain"],
                                reduced["voltage_gain"])]
    return {"modes": modes,
            "residual": {"voltage": reduced["residual_voltage"],
                         "force": reduced["residual_force"]},
            "provenance": {"mesh": f"stack, {mesh} mesh", "elements": stack["elements"],
                           "source": "Cu-Be/PZT-5A/Cu-Be stack, bottom fixed, short-circuit "
                                     "modes, contact = mean of the two ball contacts",
                           "created_by": f"inertial-slider fem --mesh {mesh} --modes "
                                         f"{n_modes or N_MODES}",
                           "free_stroke_m_per_V": stack["free_stroke_m_per_V"]}}


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        import argparse
        raise argparse.ArgumentTypeError(f"{text!r}: need an integer >= 1")
    return value


def add_fem_arguments(parser):
    """The options of ``inertial-slider fem`` (the CLI calls this on its sub-parser)."""
    parser.add_argument("--mesh", choices=tuple(STACK_MESH), default="paper",
                        help="mesh density (paper: 50 x 50 x 8 hexahedra on the plate, the "
                             "stack at 0.2 mm; paper-stack: the stack too at the paper's "
                             "0.1 mm, 50 x 60 x 14: about 5 minutes and 5 GB)")
    parser.add_argument("--json", action="store_true",
                        help="print the figures as one JSON object")
    parser.add_argument("--output", metavar="PATH", help="where to write the plant file "
                        "(default plant_fem.yaml in the current directory, never inside the "
                        "installed package; make plant writes config/plant_fem.yaml)")
    parser.add_argument("--vtk", metavar="DIR",
                        help="write deformation and mode shapes for ParaView")
    parser.add_argument("--plot", metavar="FILE.png",
                        help="full against reduced frequency response")
    parser.add_argument("--modes", type=_positive_int, default=N_MODES,
                        help="short-circuit modes to compute (default 60; the plant keeps "
                             "those that carry the voltage-to-contact path)")
    parser.add_argument("--plate-cases", action="store_true",
                        help="only the readings of the paper's 140 N plate figure "
                             "(322.13 nm) on --mesh, as a table (docs/paper_figures.md); "
                             "writes no plant file")
    return parser


def main(args):
    """CLI entry: run the pipeline, write the plant file, print figures."""
    start = time.perf_counter()
    if getattr(args, "plate_cases", False):
        from . import plate_cases
        result = plate_cases.candidates(PLATE_MESH.get(args.mesh, args.mesh))
        print(json.dumps(result) if args.json else plate_cases.format_table(result))
        return 0
    plate = plate_figures(PLATE_MESH.get(args.mesh, args.mesh))
    stack, reduced = stack_figures(args.mesh, vtk_dir=args.vtk,
                                   n_modes=getattr(args, "modes", None))
    doc = plant_document(reduced, stack, args.mesh, getattr(args, "modes", None))
    # never inside the installed package: the current directory unless told otherwise
    output = args.output or os.path.abspath("plant_fem.yaml")
    with open(output, "w", encoding="utf-8") as handle:
        handle.write("# Reduced plant of the FEM stack (written by inertial-slider fem;"
                     " regenerate with make plant)\n")
        yaml.safe_dump(doc, handle, sort_keys=False)
    k = dominant_mode(reduced)
    phi1, w1 = reduced["contact_gain"][k], reduced["frequency_rad_s"][k]
    lumped = {"mass": float(1.0 / phi1 ** 2), "stiffness": float(w1 ** 2 / phi1 ** 2),
              "stroke_per_volt": stack["free_stroke_m_per_V"]}
    log(f"plant file written to {output}; one-mode lumped plant: m_a "
        f"{lumped['mass']:.4e} kg, k_a {lumped['stiffness']:.4e} N/m")
    figures = {"plate": plate, "stack": {k: v for k, v in stack.items()
                                         if not k.startswith("frf_")},
               "reduced": {"dc_gain_error": stack["dc_gain_error"],
                           "frf_max_error": stack.get("frf_max_error"),
                           "modes": len(doc["modes"])},
               "lumped": lumped, "plant_file": output,
               "anchors": {"free_stroke_m_per_V": PZT5A["d15"],
                           "pure_shear_140N_m": 140.0 / (2.1053e10 * 25e-6 / 0.75e-3)},
               "wall_time_s": time.perf_counter() - start,
               "peak_memory_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}
    if args.plot:
        _plot_frf(args.plot, stack)
    if args.json:
        print(json.dumps(figures))
    else:
        print(json.dumps(figures, indent=2))
    return 0


def _plot_frf(path, stack):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    f = np.array(stack["frf_omega_rad_s"]) / 2 / np.pi / 1e3
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ax.semilogy(f, np.abs(stack["frf_full_m_per_V"]) * 1e12, "o",
                label="full FEM (harmonic solves)")
    ax.semilogy(f, np.abs(stack["frf_reduced_m_per_V"]) * 1e12, "-", label="reduced plant")
    ax.set_xlabel("frequency (kHz)")
    ax.set_ylabel("|contact displacement / V| (pm/V)")
    ax.legend()
    ax.set_title(f"voltage to contact, max error {stack['frf_max_error'] * 100:.2f} %",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    import argparse
    _parser = add_fem_arguments(argparse.ArgumentParser(
        prog="python -m inertial_slider_ros.fem.pipeline",
        description="Build, validate and reduce the FEM models; write the plant file "
                    "(the same as inertial-slider fem)."))
    sys.exit(main(_parser.parse_args()))
