"""Trilinear hexahedra on a structured, layered grid, assembled vectorised over elements.

The mesh is a tensor grid (uniform in x and y, any layer thicknesses in z) in which
elements may be switched off (the electrode plates overhang the PZT in y). Every active
element of one layer and material has the same element matrices, so each is integrated
once (2x2x2 Gauss) and scattered with numpy into COO triplets: the whole paper mesh
assembles in about a second. Unknowns: u_x, u_y, u_z at every node (3 n + c), and the
electric potential at every node (a second block, used only where PZT is).
"""

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

_CORNERS = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                     [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float)
_GAUSS = np.array([-1.0, 1.0]) / np.sqrt(3.0)


@dataclass
class Layer:
    """One layer of elements: thickness split into ``n`` elements, a material, a mask."""

    thickness: float
    n: int
    material: str                   # key into the material table of the model
    mask: np.ndarray = None         # (nx, ny) bool: which in-plane cells exist


@dataclass
class Grid:
    """Structured hexahedral grid."""

    lx: float
    ly: float
    nx: int
    ny: int
    layers: list
    z: np.ndarray = field(init=False)
    layer_of_row: np.ndarray = field(init=False)

    def __post_init__(self):
        """Node coordinates along z and the layer of each element row."""
        zs = [0.0]
        rows = []
        for li, layer in enumerate(self.layers):
            dz = layer.thickness / layer.n
            for _ in range(layer.n):
                zs.append(zs[-1] + dz)
                rows.append(li)
        self.z = np.array(zs)
        self.layer_of_row = np.array(rows)

    @property
    def nz(self):
        """Element rows through the thickness."""
        return self.z.size - 1

    @property
    def n_nodes(self):
        """Nodes of the full grid (some may belong to no element)."""
        return (self.nx + 1) * (self.ny + 1) * (self.nz + 1)

    def node(self, i, j, k):
        """Node index of grid point (i, j, k)."""
        return i + (self.nx + 1) * (j + (self.ny + 1) * k)

    def coordinates(self):
        """(n_nodes, 3) node coordinates."""
        x = np.linspace(0.0, self.lx, self.nx + 1)
        y = np.linspace(0.0, self.ly, self.ny + 1)
        zz, yy, xx = np.meshgrid(self.z, y, x, indexing="ij")
        return np.column_stack([xx.ravel(), yy.ravel(), zz.ravel()])

    def elements(self, row):
        """(n_el, 8) connectivity of the active elements of element row ``row``."""
        layer = self.layers[self.layer_of_row[row]]
        i, j = np.meshgrid(np.arange(self.nx), np.arange(self.ny), indexing="ij")
        if layer.mask is not None:
            keep = layer.mask
            i, j = i[keep], j[keep]
        i, j = i.ravel(), j.ravel()
        off = (_CORNERS > 0).astype(int)
        return np.column_stack([self.node(i + a, j + b, row + c) for a, b, c in off])

    def element_count(self):
        """Number of active elements."""
        return sum(self.elements(r).shape[0] for r in range(self.nz))


def brick_matrices(a, b, c, stiffness, rho, piezo=None, permittivity=None):
    """Element matrices of an a x b x c brick: K_uu, M, and K_up, K_pp if piezoelectric.

    Voigt strains (xx, yy, zz, yz, xz, xy) with engineering shears. ``piezo`` is the 3x6
    e matrix, ``permittivity`` the 3x3 eps matrix (stress-charge form).
    """
    scale = np.array([2.0 / a, 2.0 / b, 2.0 / c])
    det = a * b * c / 8.0
    kuu = np.zeros((24, 24))
    mass = np.zeros((24, 24))
    kup = np.zeros((24, 8))
    kpp = np.zeros((8, 8))
    for gx in _GAUSS:
        for gy in _GAUSS:
            for gz in _GAUSS:
                g = np.array([gx, gy, gz])
                terms = 1.0 + _CORNERS * g                  # (8, 3)
                n = np.prod(terms, axis=1) / 8.0
                dn = np.empty((8, 3))
                for d in range(3):
                    other = np.prod(np.delete(terms, d, axis=1), axis=1)
                    dn[:, d] = _CORNERS[:, d] * other / 8.0 * scale[d]
                bm = np.zeros((6, 24))
                bm[0, 0::3] = dn[:, 0]
                bm[1, 1::3] = dn[:, 1]
                bm[2, 2::3] = dn[:, 2]
                bm[3, 1::3] = dn[:, 2]
                bm[3, 2::3] = dn[:, 1]
                bm[4, 0::3] = dn[:, 2]
                bm[4, 2::3] = dn[:, 0]
                bm[5, 0::3] = dn[:, 1]
                bm[5, 1::3] = dn[:, 0]
                kuu += bm.T @ stiffness @ bm * det
                nn = np.outer(n, n) * rho * det
                for d in range(3):
                    mass[d::3, d::3] += nn
                if piezo is not None:
                    bp = dn.T                                # (3, 8): gradient of phi
                    kup += bm.T @ piezo.T @ bp * det
                    kpp += bp.T @ permittivity @ bp * det
    return kuu, mass, kup, kpp


def _scatter(conn_a, conn_b, block, rows, cols, vals):
    n_el = conn_a.shape[0]
    rows.append(np.repeat(conn_a, conn_b.shape[1], axis=1).ravel())
    cols.append(np.tile(conn_b, (1, conn_a.shape[1])).ravel())
    vals.append(np.broadcast_to(block.ravel(), (n_el, block.size)).ravel())


def assemble(grid, materials, parts=("kuu", "m", "kup", "kpp")):
    """Global K_uu, M, K_up, K_pp (CSR) of the grid (only those named in ``parts``).

    ``materials`` maps a layer's material key to a dict with "C" (6x6), "rho" and,
    for piezoelectric layers, "e" (3x6) and "eps" (3x3).
    """
    dx, dy = grid.lx / grid.nx, grid.ly / grid.ny
    wanted = set(parts)
    parts = {name: ([], [], []) for name in ("kuu", "m", "kup", "kpp") if name in wanted}
    cache = {}
    for row in range(grid.nz):
        conn = grid.elements(row)
        if conn.size == 0:
            continue
        li = grid.layer_of_row[row]
        layer = grid.layers[li]
        mat = materials[layer.material]
        dz = grid.z[row + 1] - grid.z[row]
        key = (layer.material, round(dz, 15))
        if key not in cache:
            cache[key] = brick_matrices(dx, dy, dz, mat["C"], mat["rho"], mat.get("e"),
                                        mat.get("eps"))
        kuu, mass, kup, kpp = cache[key]
        udofs = (3 * conn[:, :, None] + np.arange(3)[None, None, :]).reshape(conn.shape[0], 24)
        if "kuu" in parts:
            _scatter(udofs, udofs, kuu, *parts["kuu"])
        if "m" in parts:
            _scatter(udofs, udofs, mass, *parts["m"])
        if mat.get("e") is not None:
            if "kup" in parts:
                _scatter(udofs, conn, kup, *parts["kup"])
            if "kpp" in parts:
                _scatter(conn, conn, kpp, *parts["kpp"])
    nu, npot = 3 * grid.n_nodes, grid.n_nodes
    shapes = {"kuu": (nu, nu), "m": (nu, nu), "kup": (nu, npot), "kpp": (npot, npot)}
    out = {}
    for name, (r, c, v) in parts.items():
        if r:
            out[name] = sp.coo_matrix((np.concatenate(v), (np.concatenate(r),
                                                           np.concatenate(c))),
                                      shape=shapes[name]).tocsr()
        else:
            out[name] = sp.csr_matrix(shapes[name])
    return out
