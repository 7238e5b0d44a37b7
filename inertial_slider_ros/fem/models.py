"""The paper's FE models: the PZT plate alone and the electrode-plate stack.

Plate (paper section III-A): 5 x 5 x 0.75 mm PZT-5A, bottom face fixed; mechanical load
cases (140 N of shear on the top face, static and under the drive's time profile) and
the coupled electro-mechanical ones (free stroke, free and clamped capacitance).
Stack: Cu-Be 5 x 6 x 0.25 mm below (its bottom fixed: the mounting block), the PZT plate,
Cu-Be 5 x 6 x 0.25 mm on top; electrodes are the plate's faces (bottom grounded, top at
V); the slider's balls are point masses at their contact points on the top plate.
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .assembly import Grid, Layer, assemble
from .materials import CUBE, PZT5A, STEEL_52100, isotropic, pzt_plate_frame

PLATE = (5e-3, 5e-3, 0.75e-3)             # m: x (poling), y, thickness z
ELECTRODE = (5e-3, 6e-3, 0.25e-3)         # m
#: meshes: in-plane divisions of the 5 mm edge, divisions of the PZT's thickness
MESHES = {"coarse": (10, 2), "paper": (50, 8), "fine": (60, 10)}


def material_table():
    """Layer material key -> matrices for the assembler."""
    c, e, eps = pzt_plate_frame()
    return {"pzt": {"C": c, "e": e, "eps": eps, "rho": PZT5A["rho"]},
            "cube": {"C": isotropic(CUBE), "rho": CUBE["rho"]},
            "steel": {"C": isotropic(STEEL_52100), "rho": STEEL_52100["rho"]}}


@dataclass
class Model:
    """An assembled model with its boundary sets."""

    grid: Grid
    mats: dict
    fixed_u: np.ndarray         # u dofs held at zero
    bottom_phi: np.ndarray      # nodes on the grounded electrode
    top_phi: np.ndarray         # nodes on the driven electrode
    pzt_nodes: np.ndarray       # nodes that carry a potential unknown
    top_nodes: np.ndarray       # nodes of the top face (load or contact)

    @property
    def n_u(self):
        """Number of displacement unknowns (3 per node)."""
        return 3 * self.grid.n_nodes


def _face_nodes(grid, k, mask=None):
    i, j = np.meshgrid(np.arange(grid.nx + 1), np.arange(grid.ny + 1), indexing="ij")
    nodes = grid.node(i, j, k)
    if mask is not None:
        nodes = nodes[mask]
    return np.unique(nodes.ravel())


def plate_model(mesh="paper"):
    """The PZT plate alone, bottom face fixed (20,000 hexahedra on the paper mesh)."""
    n, nz = MESHES[mesh]
    grid = Grid(PLATE[0], PLATE[1], n, n, [Layer(PLATE[2], nz, "pzt")])
    mats = assemble(grid, material_table())
    bottom = _face_nodes(grid, 0)
    top = _face_nodes(grid, grid.nz)
    fixed = (3 * bottom[:, None] + np.arange(3)).ravel()
    return Model(grid, mats, fixed, bottom, top, np.arange(grid.n_nodes), top)


def stack_model(mesh="paper"):
    """Cu-Be / PZT / Cu-Be stack; the bottom plate's lower face is fixed."""
    n, nz = MESHES[mesh]
    dx = PLATE[0] / n
    ny = int(round(ELECTRODE[1] / dx))          # the electrodes are 6 mm along y
    mask = np.zeros((n, ny), dtype=bool)
    off = (ny - n) // 2
    mask[:, off:off + n] = True                 # the PZT sits centred on the electrodes
    ne = max(1, int(round(nz * ELECTRODE[2] / PLATE[2])))
    grid = Grid(PLATE[0], ELECTRODE[1], n, ny,
                [Layer(ELECTRODE[2], ne, "cube"), Layer(PLATE[2], nz, "pzt", mask),
                 Layer(ELECTRODE[2], ne, "cube")])
    mats = assemble(grid, material_table())
    bottom = _face_nodes(grid, 0)
    used = np.unique(np.concatenate([grid.elements(r).ravel() for r in range(grid.nz)]))
    orphans = np.setdiff1d(np.arange(grid.n_nodes), used)   # grid points in the PZT's gap
    held = np.concatenate([bottom, orphans])
    fixed = (3 * held[:, None] + np.arange(3)).ravel()
    node_mask = np.zeros((n + 1, ny + 1), dtype=bool)
    node_mask[:, off:off + n + 1] = True
    k_bot, k_top = ne, ne + nz
    bot_phi = _face_nodes(grid, k_bot, node_mask)
    top_phi = _face_nodes(grid, k_top, node_mask)
    pzt = np.unique(np.concatenate([_face_nodes(grid, k, node_mask)
                                    for k in range(k_bot, k_top + 1)]))
    return Model(grid, mats, fixed, bot_phi, top_phi, pzt, _face_nodes(grid, grid.nz))


# -- solving ---------------------------------------------------------------------------
def _free(n, fixed):
    keep = np.ones(n, dtype=bool)
    keep[fixed] = False
    return np.flatnonzero(keep)


def coupled_static(model, volts, force=None):
    """Static coupled solve with the electrodes at (0, volts) and optional nodal forces.

    Returns (u (3n), phi (n), charge on the top electrode).
    """
    m = model.mats
    n_u = model.n_u
    free_u = _free(n_u, model.fixed_u)
    interior = np.setdiff1d(model.pzt_nodes, np.concatenate([model.bottom_phi,
                                                             model.top_phi]))
    kuu = m["kuu"][free_u][:, free_u]
    kup = m["kup"][free_u]
    kpp = m["kpp"]
    a = sp.bmat([[kuu, kup[:, interior]],
                 [kup[:, interior].T, -kpp[interior][:, interior]]], format="csc")
    phi = np.zeros(model.grid.n_nodes)
    phi[model.top_phi] = volts
    rhs_u = -kup @ phi
    if force is not None:
        rhs_u = rhs_u + force[free_u]
    rhs_p = kpp[interior] @ phi
    sol = spla.spsolve(a, np.concatenate([rhs_u, rhs_p]))
    u = np.zeros(n_u)
    u[free_u] = sol[:free_u.size]
    phi[interior] = sol[free_u.size:]
    charge = (kpp @ phi - m["kup"].T @ u)[model.top_phi].sum()
    return u, phi, charge


def clamped_capacitance(model):
    """Capacitance with every displacement held at zero (F)."""
    kpp = model.mats["kpp"]
    interior = np.setdiff1d(model.pzt_nodes, np.concatenate([model.bottom_phi,
                                                             model.top_phi]))
    phi = np.zeros(model.grid.n_nodes)
    phi[model.top_phi] = 1.0
    if interior.size:
        phi[interior] = spla.spsolve(kpp[interior][:, interior].tocsc(),
                                     -(kpp[interior] @ phi))
    return float((kpp @ phi)[model.top_phi].sum())


def top_traction(model, total):
    """Consistent nodal forces of a uniform shear traction along x on the top face (N)."""
    grid = model.grid
    f = np.zeros(model.n_u)
    area = grid.lx * grid.ly
    dx, dy = grid.lx / grid.nx, grid.ly / grid.ny
    i, j = np.meshgrid(np.arange(grid.nx), np.arange(grid.ny), indexing="ij")
    per_face = total * dx * dy / area / 4.0
    for a, b in ((0, 0), (1, 0), (0, 1), (1, 1)):
        np.add.at(f, 3 * grid.node(i + a, j + b, grid.nz).ravel(), per_face)
    return f


def mean_top_ux(model, u):
    """Mean x-displacement of the top face (m)."""
    return float(u[3 * model.top_nodes].mean())


def nested_dissection(grid, free_u, interior, leaf=4):
    """Fill-reducing order of the unknowns [free u dofs, interior potentials] of a grid.

    Geometric nested dissection of the in-plane node columns (the layered grids are thin
    in z, so every separator is a full-height plane of nodes): split the longer side in
    the middle, order the two halves first and the separating plane last, down to blocks
    of ``leaf`` columns. On the 6,750-hexahedra stack it halves the LU's fill (29 instead
    of 54 million entries with SuperLU's COLAMD) and cuts the factorisation time by 4.
    """
    n = free_u.size
    upos = -np.ones(3 * grid.n_nodes, dtype=np.int64)
    upos[free_u] = np.arange(n)
    ppos = -np.ones(grid.n_nodes, dtype=np.int64)
    ppos[interior] = n + np.arange(interior.size)
    blocks = []

    def split(i0, i1, j0, j1):
        if i1 < i0 or j1 < j0:
            return
        if (i1 - i0 + 1) * (j1 - j0 + 1) <= leaf:
            blocks.append((i0, i1, j0, j1))
        elif i1 - i0 >= j1 - j0:
            mid = (i0 + i1) // 2
            split(i0, mid - 1, j0, j1)
            split(mid + 1, i1, j0, j1)
            blocks.append((mid, mid, j0, j1))
        else:
            mid = (j0 + j1) // 2
            split(i0, i1, j0, mid - 1)
            split(i0, i1, mid + 1, j1)
            blocks.append((i0, i1, mid, mid))

    split(0, grid.nx, 0, grid.ny)
    perm = []
    for i0, i1, j0, j1 in blocks:
        i, j, k = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1),
                              np.arange(grid.nz + 1), indexing="ij")
        nodes = grid.node(i, j, k).ravel()
        idx = np.concatenate([upos[3 * nodes[:, None] + np.arange(3)], ppos[nodes][:, None]],
                             axis=1).ravel()
        perm.append(idx[idx >= 0])
    perm = np.concatenate(perm)
    if perm.size != n + interior.size or np.unique(perm).size != perm.size:
        raise RuntimeError("nested dissection: the order does not cover every unknown once")
    return perm


class ShortCircuit:
    """The stack with both electrodes grounded, interior potentials condensed out.

    Applies the condensed stiffness K_c = K_uu + K_up K_pp^-1 K_pu and its inverse
    through one factorisation of the full coupled matrix, never forming K_c. The
    potentials are scaled by ``s`` = sqrt(mean diag K_uu / mean diag K_pp) before the
    factorisation: the scaled matrix [[K_uu, s K_up], [s K_pu, -s^2 K_pp]] is
    quasi-definite with blocks of one size, so a symmetric-mode LU without pivoting is
    stable on it (relative residual ~1e-15 instead of ~1e-5 unscaled); the unknowns are
    ordered by :func:`nested_dissection`.
    """

    def __init__(self, model):
        """Factorise the coupled matrix of the free displacements and interior potentials."""
        m = model.mats
        self.model = model
        self.free_u = _free(model.n_u, model.fixed_u)
        self.interior = np.setdiff1d(model.pzt_nodes,
                                     np.concatenate([model.bottom_phi, model.top_phi]))
        kuu = m["kuu"][self.free_u][:, self.free_u]
        kup = m["kup"][self.free_u][:, self.interior]
        kpp = m["kpp"][self.interior][:, self.interior]
        self.kuu, self.kup = kuu.tocsr(), kup.tocsr()
        self.kpp_lu = spla.splu(kpp.tocsc()) if self.interior.size else None
        self.scale = (float(np.sqrt(kuu.diagonal().mean() / kpp.diagonal().mean()))
                      if self.interior.size else 1.0)
        s = self.scale
        full = sp.bmat([[kuu, kup * s], [kup.T * s, -kpp * (s * s)]], format="csr")
        self.n = self.free_u.size
        self.perm = nested_dissection(model.grid, self.free_u, self.interior)
        self.lu = spla.splu(full[self.perm][:, self.perm].tocsc(), permc_spec="NATURAL",
                            options={"SymmetricMode": True}, diag_pivot_thresh=0.0)
        self.mass = m["m"][self.free_u][:, self.free_u].tocsr()

    def _lu_solve(self, rhs):
        x = np.empty_like(rhs)
        x[self.perm] = self.lu.solve(rhs[self.perm])
        return x

    def solve_coupled(self, rhs_u, rhs_p):
        """(u, phi) of [[K_uu, K_up], [K_pu, -K_pp]] [u, phi] = [rhs_u, rhs_p]."""
        x = self._lu_solve(np.concatenate([rhs_u, self.scale * np.asarray(rhs_p)]))
        return x[:self.n], self.scale * x[self.n:]

    def stiffness_times(self, x):
        """K_c x."""
        out = self.kuu @ x
        if self.kpp_lu is not None:
            out = out + self.kup @ self.kpp_lu.solve(self.kup.T @ x)
        return out

    def solve(self, f):
        """Displacements under forces f on the free dofs (both electrodes grounded)."""
        rhs = np.concatenate([f, np.zeros(self.interior.size)])
        return self._lu_solve(rhs)[:self.n]

    def voltage_static(self, volts):
        """Static coupled solve with the top electrode at ``volts``, reusing the factors.

        Same result as :func:`coupled_static` (one factorisation fewer). Returns
        (u (3n), phi (n), charge on the top electrode).
        """
        model, m = self.model, self.model.mats
        phi = np.zeros(model.grid.n_nodes)
        phi[model.top_phi] = volts
        u_f, phi_i = self.solve_coupled(-(m["kup"][self.free_u] @ phi),
                                        m["kpp"][self.interior] @ phi)
        u = np.zeros(model.n_u)
        u[self.free_u] = u_f
        phi[self.interior] = phi_i
        charge = (m["kpp"] @ phi - m["kup"].T @ u)[model.top_phi].sum()
        return u, phi, charge

    def modes(self, count):
        """Lowest natural frequencies (rad/s) and mass-normalised modes (free dofs).

        Deterministic: a fixed start vector for the Lanczos iteration, and each mode's
        sign chosen so that its largest component is positive.
        """
        n = self.n
        a_op = spla.LinearOperator((n, n), matvec=self.stiffness_times, dtype=float)
        inv = spla.LinearOperator((n, n), matvec=self.solve, dtype=float)
        v0 = np.random.default_rng(0).standard_normal(n)
        vals, vecs = spla.eigsh(a_op, k=count, M=self.mass, sigma=0.0, OPinv=inv,
                                which="LM", v0=v0)
        order = np.argsort(vals)
        vals, vecs = vals[order], vecs[:, order]
        norms = np.sqrt(np.einsum("ij,ij->j", vecs, self.mass @ vecs))
        vecs = vecs / norms
        big = np.argmax(np.abs(vecs), axis=0)
        vecs *= np.sign(vecs[big, np.arange(vecs.shape[1])])
        return np.sqrt(np.abs(vals)), vecs
