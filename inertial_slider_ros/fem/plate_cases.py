"""Readings of the paper's 140 N plate result (322.13 nm), each computed with this FEM.

The paper's mechanical model (docs/model.md section 1): the PZT plate alone, 20,000 hexahedra
of 0.1 mm, bottom fixed, 140 N on the top face; it reports 322.13 nm. The mean
x-displacement of the top face on the same mesh is 224.4 nm (pure shear: 199.5 nm), and
the mesh does not explain the gap (docs/fem_convergence.txt). This module evaluates the
plausible readings of the load case and of the material input - the readout (mean of the
top face, largest x-displacement, largest displacement magnitude: what a "total
deformation" contour shows), the support, the way the load is applied and the way the
PZT-5A data may have been entered - and writes them as one table (docs/plate_candidates.txt).

Mechanical only, as the paper's model: stiffness c^E (short circuit) unless a candidate
says otherwise. Solved with conjugate gradients and a smoothed-aggregation multigrid
preconditioner (pyamg, with the rigid-body modes as near-null space) when pyamg is
installed, else with a direct factorisation.

    python -m inertial_slider_ros.fem.plate_cases --mesh paper [--convergence]
"""

import argparse
import sys
import time

import numpy as np
import scipy.sparse.linalg as spla

from .assembly import Grid, Layer, assemble
from .materials import PZT5A, _to_tensor4, _to_voigt4, isotropic, pzt_plate_frame, \
    pzt_voigt, PLATE_ROTATION
from .models import MESHES, PLATE

FORCE = 140.0                    # N, the paper's load ("equivalent to 300 V")
PAPER_FIGURE = 322.13e-9         # m, the paper's ANSYS result for that load
BALL_PATCH_RADIUS = 0.3e-3       # m, as the stack's ball masses (pipeline.stack_figures)

#: plate meshes for the convergence study: in-plane divisions, divisions of the thickness
CONVERGENCE_MESHES = [("coarse", 10, 2), ("paper", 50, 8), ("fine", 60, 10),
                      ("0.0625 mm", 80, 12), ("0.05 mm", 100, 15)]


def log(msg):
    """Progress line on stderr."""
    print(f"[plate-cases] {msg}", file=sys.stderr, flush=True)


# -- materials ------------------------------------------------------------------------
def _rotate(cm, rotation=PLATE_ROTATION):
    r = rotation
    return _to_voigt4(np.einsum("ia,jb,kc,ld,abcd->ijkl", r, r, r, r, _to_tensor4(cm)))


def stiffness(variant):
    """6x6 Voigt stiffness (xx, yy, zz, yz, xz, xy) in the plate frame for one reading.

    E: c^E as in docs/model.md, poling along x (the model's reading).
    D: the open-circuit stiffness c^D = c^E + e^T eps_S^-1 e (no electrodes defined).
    ansys-order: the data's 44, 55, 66 entries put into ANSYS's shear slots, which are
        ordered xy, yz, xz: the material's xz shear then gets c66, xy gets c44.
    poling-z: the material axes left unrotated (poling through the thickness).
    poling-y: poling along y, in the plane but across the sliding direction.
    tensor-shear: the shear entries halved (a tensor-strain convention read as
        engineering strain).
    iso-s11 / iso-s33: isotropic stand-ins with E = 1/s11^E or 1/s33^E and
        nu = -s12^E/s11^E or -s13^E/s33^E, s^E = (c^E)^-1 of the same data.
    """
    cm, em, eps = pzt_voigt()
    if variant == "E":
        return pzt_plate_frame()[0]
    if variant == "D":
        c, e, eps_p = pzt_plate_frame()
        return c + e.T @ np.linalg.solve(eps_p, e)
    if variant == "ansys-order":
        c = cm.copy()
        # ANSYS slot 4 = xy, 5 = yz, 6 = xz; the data's c44, c55, c66 entered in that order
        c[5, 5], c[3, 3], c[4, 4] = cm[3, 3], cm[4, 4], cm[5, 5]
        return _rotate(c)
    if variant == "poling-z":
        return cm.copy()
    if variant == "poling-y":
        return _rotate(cm, np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]))
    if variant == "tensor-shear":
        c = pzt_plate_frame()[0].copy()
        c[3:, 3:] /= 2.0
        return c
    if variant in ("iso-s11", "iso-s33"):
        s = np.linalg.inv(cm)
        if variant == "iso-s11":
            young, nu = 1.0 / s[0, 0], -s[0, 1] / s[0, 0]
        else:
            young, nu = 1.0 / s[2, 2], -s[0, 2] / s[2, 2]
        return isotropic({"E": young, "nu": nu})
    raise ValueError(f"material variant {variant!r}: allowed {', '.join(MATERIALS)}")


MATERIALS = ("E", "D", "ansys-order", "poling-z", "poling-y", "tensor-shear", "iso-s11",
             "iso-s33")
SUPPORTS = ("clamped", "slide-y", "roller")
LOADS = ("face", "equal-nodes", "edge-line", "centre-line", "ball-patches")


# -- the plate, its supports and loads ----------------------------------------------
class Plate:
    """The PZT plate on an n x n x nz grid, stiffness assembled once per material."""

    def __init__(self, n, nz):
        """Grid of the 5 x 5 x 0.75 mm plate."""
        self.grid = Grid(PLATE[0], PLATE[1], n, n, [Layer(PLATE[2], nz, "pzt")])
        self.coords = self.grid.coordinates()
        self._k = {}
        self.mass = None

    def face(self, k):
        """Node indices of the grid face z-row ``k``, as an (nx+1, ny+1) array."""
        g = self.grid
        i, j = np.meshgrid(np.arange(g.nx + 1), np.arange(g.ny + 1), indexing="ij")
        return g.node(i, j, k)

    def stiffness(self, variant):
        """Global stiffness (CSR) for a material variant, cached."""
        if variant not in self._k:
            t0 = time.perf_counter()
            mats = assemble(self.grid, {"pzt": {"C": stiffness(variant),
                                                "rho": PZT5A["rho"]}},
                            parts=("kuu", "m") if self.mass is None else ("kuu",))
            self._k[variant] = mats["kuu"]
            if self.mass is None:
                self.mass = mats["m"]
            log(f"{self.grid.element_count()} hexahedra, material {variant}: assembled in "
                f"{time.perf_counter() - t0:.1f} s")
        return self._k[variant]

    def fixed_dofs(self, support):
        """Held displacement dofs for a support of the bottom face.

        clamped: u = 0 on the bottom face (the paper's "bottom fixed").
        slide-y: u_x = u_z = 0 there, u_y free (one node held in y).
        roller: u_z = 0 on the bottom face (frictionless support), u_x = 0 only along
            its edge at x = 0 (a stop behind the plate), one node held in y.
        """
        bottom = self.face(0)
        corner = np.array([bottom[0, 0]])
        if support == "clamped":
            held = [3 * bottom.ravel() + d for d in range(3)]
        elif support == "slide-y":
            held = [3 * bottom.ravel(), 3 * bottom.ravel() + 2, 3 * corner + 1]
        elif support == "roller":
            held = [3 * bottom.ravel() + 2, 3 * bottom[0, :], 3 * corner + 1]
        else:
            raise ValueError(f"support {support!r}: allowed {', '.join(SUPPORTS)}")
        return np.unique(np.concatenate(held))

    def load(self, kind, total=FORCE):
        """Nodal forces along x that add up to ``total``.

        face: uniform traction on the top face, consistent nodal forces (the model's).
        equal-nodes: the force split equally over the top face's nodes (edge and corner
            nodes get as much as interior ones).
        edge-line: uniform line load along the top face's edge at x = 0.
        centre-line: uniform line load along the top face's centre line x = 2.5 mm.
        ball-patches: two patches of 0.3 mm radius at the ball contacts
            (x = 2.5 mm, y = 1.25 and 3.75 mm), half the force each, equal nodal shares.
        """
        g = self.grid
        f = np.zeros(3 * g.n_nodes)
        top = self.face(g.nz)
        if kind == "face":
            w = np.ones(g.nx + 1)
            w[[0, -1]] = 0.5
            f[3 * top] = total * np.outer(w, w) / (g.nx * g.ny)
        elif kind == "equal-nodes":
            f[3 * top.ravel()] = total / top.size
        elif kind in ("edge-line", "centre-line"):
            if kind == "centre-line" and g.nx % 2:
                raise ValueError("centre-line load needs an even in-plane division")
            row = top[0 if kind == "edge-line" else g.nx // 2]
            w = np.ones(g.ny + 1)
            w[[0, -1]] = 0.5
            f[3 * row] = total * w / g.ny
        elif kind == "ball-patches":
            xy = self.coords[top.ravel(), :2]
            for yc in (PLATE[1] / 4, 3 * PLATE[1] / 4):
                near = top.ravel()[np.hypot(xy[:, 0] - PLATE[0] / 2, xy[:, 1] - yc)
                                   <= BALL_PATCH_RADIUS + 1e-12]
                f[3 * near] += total / 2 / near.size
        else:
            raise ValueError(f"load {kind!r}: allowed {', '.join(LOADS)}")
        return f

    def solve(self, variant="E", support="clamped", load="face"):
        """Static displacements (3 n_nodes) and the solve's wall time."""
        k = self.stiffness(variant)
        fixed = self.fixed_dofs(support)
        keep = np.ones(k.shape[0], dtype=bool)
        keep[fixed] = False
        free = np.flatnonzero(keep)
        t0 = time.perf_counter()
        kf = k[free][:, free].tocsr()
        u = np.zeros(k.shape[0])
        u[free] = spd_solve(kf, self.load(load)[free], self.coords, free)
        return u, time.perf_counter() - t0

    def readouts(self, u):
        """Mean top-face u_x, largest u_x, largest |u| and where (m)."""
        top = self.face(self.grid.nz).ravel()
        disp = u.reshape(-1, 3)
        mag = np.linalg.norm(disp, axis=1)
        i = int(np.argmax(mag))
        return {"mean_top_ux_m": float(disp[top, 0].mean()),
                "max_ux_m": float(disp[:, 0].max()),
                "max_magnitude_m": float(mag[i]),
                "max_at_m": self.coords[i].tolist(),
                "max_components_m": disp[i].tolist()}

    def first_mode_rad_s(self, u, variant="E"):
        """Rayleigh quotient of a static shape (the fundamental shear mode, rad/s)."""
        k = self.stiffness(variant)
        return float(np.sqrt((u @ (k @ u)) / (u @ (self.mass @ u))))


def rigid_body_modes(coords, free):
    """(len(free), 6) translations and rotations restricted to the free dofs."""
    n = coords.shape[0]
    b = np.zeros((3 * n, 6))
    for d in range(3):
        b[d::3, d] = 1.0
    x, y, z = (coords[:, d] - coords[:, d].mean() for d in range(3))
    b[0::3, 3], b[1::3, 3] = -y, x
    b[1::3, 4], b[2::3, 4] = -z, y
    b[0::3, 5], b[2::3, 5] = z, -x
    return b[free]


def spd_solve(k, f, coords, free, rtol=1e-10):
    """Solve K u = f (K symmetric positive definite): AMG-preconditioned CG, else direct."""
    try:
        import pyamg
    except ImportError:
        return spla.spsolve(k.tocsc(), f)
    ml = pyamg.smoothed_aggregation_solver(k, B=rigid_body_modes(coords, free),
                                           symmetry="symmetric", strength="symmetric",
                                           max_coarse=500)
    residuals = []
    u = ml.solve(f, tol=rtol, accel="cg", maxiter=500, residuals=residuals)
    rel = np.linalg.norm(f - k @ u) / np.linalg.norm(f)
    if rel > 100 * rtol:
        raise RuntimeError(f"AMG-CG stopped at relative residual {rel:.1e}")
    return u


# -- the study ------------------------------------------------------------------------
#: (label, material, support, load); every case reports all three readouts
CANDIDATES = [
    ("model: c^E, clamped, uniform traction", "E", "clamped", "face"),
    ("open-circuit stiffness c^D", "D", "clamped", "face"),
    ("data in ANSYS shear order (xy, yz, xz)", "ansys-order", "clamped", "face"),
    ("poling left along the thickness (z)", "poling-z", "clamped", "face"),
    ("poling along y", "poling-y", "clamped", "face"),
    ("shear entries halved (tensor shear)", "tensor-shear", "clamped", "face"),
    ("isotropic, E = 1/s11, nu = -s12/s11", "iso-s11", "clamped", "face"),
    ("isotropic, E = 1/s33, nu = -s13/s33", "iso-s33", "clamped", "face"),
    ("bottom free to slide in y", "E", "slide-y", "face"),
    ("roller bottom, x-stop on its back edge", "E", "roller", "face"),
    ("140 N split equally over the top nodes", "E", "clamped", "equal-nodes"),
    ("line load on the top's edge x = 0", "E", "clamped", "edge-line"),
    ("line load on the top's centre line", "E", "clamped", "centre-line"),
    ("two 0.3 mm ball patches", "E", "clamped", "ball-patches"),
]


def candidates(mesh="paper"):
    """Every candidate reading on one mesh, plus the dynamic peak of the model's case."""
    n, nz = MESHES[mesh]
    plate = Plate(n, nz)
    rows = []
    for label, material, support, load in CANDIDATES:
        u, took = plate.solve(material, support, load)
        r = plate.readouts(u)
        r.update(label=label, material=material, support=support, load=load,
                 solve_s=took)
        if material == "E" and support == "clamped" and load == "face":
            from .pipeline import _peak_amplification
            omega = plate.first_mode_rad_s(u)
            r["first_mode_hz"] = omega / 2 / np.pi
            r["dynamic_amplification"] = _peak_amplification(omega, 0.0)
        rows.append(r)
        log(f"{label}: mean {r['mean_top_ux_m'] * 1e9:.2f} nm, max u_x "
            f"{r['max_ux_m'] * 1e9:.2f} nm, max |u| {r['max_magnitude_m'] * 1e9:.2f} nm "
            f"({took:.1f} s)")
    return {"mesh": mesh, "elements": plate.grid.element_count(),
            "paper_m": PAPER_FIGURE, "pure_shear_m": FORCE * PLATE[2] /
            (PZT5A["c"]["44"] * PLATE[0] * PLATE[1]), "rows": rows}


def convergence(meshes=CONVERGENCE_MESHES, variant="E"):
    """Mean top u_x and the largest |u| of the model's load case on refined meshes."""
    out = []
    for name, n, nz in meshes:
        plate = Plate(n, nz)
        u, took = plate.solve(variant, "clamped", "face")
        r = plate.readouts(u)
        r.update(mesh=name, n=n, nz=nz, elements=plate.grid.element_count(), solve_s=took)
        out.append(r)
        log(f"{name} ({n} x {n} x {nz}): mean {r['mean_top_ux_m'] * 1e9:.3f} nm, max |u| "
            f"{r['max_magnitude_m'] * 1e9:.3f} nm ({took:.1f} s)")
        del plate
    return out


def format_table(result):
    """The candidates as a text table (nm), closest to the paper's figure marked."""
    paper = result["paper_m"]
    lines = [f"140 N on the PZT plate, {result['mesh']} mesh ({result['elements']:,} "
             f"hexahedra); paper (ANSYS): {paper * 1e9:.2f} nm; pure shear "
             f"{result['pure_shear_m'] * 1e9:.1f} nm",
             f"{'reading':42s} {'mean top ux':>11s} {'max ux':>8s} {'max |u|':>8s} "
             f"{'|u| vs paper':>12s}"]
    for r in result["rows"]:
        lines.append(f"{r['label']:42s} {r['mean_top_ux_m'] * 1e9:11.2f} "
                     f"{r['max_ux_m'] * 1e9:8.2f} {r['max_magnitude_m'] * 1e9:8.2f} "
                     f"{(r['max_magnitude_m'] / paper - 1) * 100:+11.1f} %")
    base = result["rows"][0]
    if "dynamic_amplification" in base:
        a = base["dynamic_amplification"]
        lines.append(f"{'dynamic peak, drive force profile (x' + f'{a:.5f})':42s} "
                     f"{base['mean_top_ux_m'] * a * 1e9:11.2f} "
                     f"{base['max_ux_m'] * a * 1e9:8.2f} "
                     f"{base['max_magnitude_m'] * a * 1e9:8.2f} "
                     f"{(base['max_magnitude_m'] * a / paper - 1) * 100:+11.1f} %")
    return "\n".join(lines)


def format_convergence(rows):
    """Convergence rows as text (nm)."""
    lines = [f"{'mesh':10s} {'grid':>12s} {'hexahedra':>10s} {'mean top ux':>11s} "
             f"{'max |u|':>9s} {'ux at max':>9s} {'uz at max':>9s}  where (mm)"]
    for r in rows:
        x, y, z = (c * 1e3 for c in r["max_at_m"])
        ux, _, uz = (c * 1e9 for c in r["max_components_m"])
        lines.append(f"{r['mesh']:10s} {r['n']:>4d} x {r['n']:>2d} x {r['nz']:<2d} "
                     f"{r['elements']:>10,d} {r['mean_top_ux_m'] * 1e9:11.3f} "
                     f"{r['max_magnitude_m'] * 1e9:9.3f} {ux:9.2f} {uz:9.2f}  "
                     f"({x:.2f}, {y:.2f}, {z:.2f})")
    return "\n".join(lines)


def main(argv=None):
    """Command line: the candidates table, and optionally the convergence of max |u|."""
    p = argparse.ArgumentParser(prog="python -m inertial_slider_ros.fem.plate_cases",
                                description="Readings of the paper's 140 N plate figure "
                                            "(322.13 nm), computed with this FEM.")
    p.add_argument("--mesh", choices=("coarse", "paper", "fine"), default="paper",
                   help="plate mesh of the candidates table (default paper)")
    p.add_argument("--convergence", action="store_true",
                   help="also refine the model's case up to 0.05 mm elements")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args(argv)
    out = {"candidates": candidates(args.mesh)}
    if args.convergence:
        out["convergence"] = convergence()
    if args.json:
        import json
        print(json.dumps(out))
    else:
        print(format_table(out["candidates"]))
        if args.convergence:
            print()
            print(format_convergence(out["convergence"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
