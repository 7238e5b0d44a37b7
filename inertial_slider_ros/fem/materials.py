"""Material data in one table (docs/model.md section 1), PZT tensors in the plate's frame.

Source of the PZT-5A set: the stress-charge data of the common FE material libraries, as
given in docs/model.md (c in 1e10 Pa, e in C/m^2, relative permittivities at constant strain);
Cu-Be C17200 and AISI 52100 steel: isotropic handbook values, also from docs/model.md.
Voigt order (11, 22, 33, 23, 13, 12), engineering shear strains.
"""

import numpy as np

EPS0 = 8.8541878128e-12  # F/m

PZT5A = {
    "c": {"11": 12.0346e10, "12": 7.5179e10, "13": 7.5090e10, "33": 11.0867e10,
          "44": 2.1053e10, "66": 2.2573e10},
    "e": {"31": -5.35116, "33": 15.7835, "15": 12.2947},
    "eps_S": {"11": 919.1 * EPS0, "33": 826.6 * EPS0},
    "rho": 7750.0,
    # d-form values used by the analytic anchors
    "d15": 584e-12, "s55_E": 47.5e-12, "eps11_T": 1730 * EPS0,
}
CUBE = {"E": 128e9, "nu": 0.30, "rho": 8250.0}      # Cu-Be C17200
STEEL_52100 = {"E": 210e9, "nu": 0.29, "rho": 7810.0}

_VOIGT = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]


def pzt_voigt():
    """(C 6x6, e 3x6, eps 3x3) of PZT-5A in its material frame (poling along axis 3)."""
    c = PZT5A["c"]
    cm = np.zeros((6, 6))
    cm[0, 0] = cm[1, 1] = c["11"]
    cm[2, 2] = c["33"]
    cm[0, 1] = cm[1, 0] = c["12"]
    cm[0, 2] = cm[2, 0] = cm[1, 2] = cm[2, 1] = c["13"]
    cm[3, 3] = cm[4, 4] = c["44"]
    cm[5, 5] = c["66"]
    e = PZT5A["e"]
    em = np.zeros((3, 6))
    em[2, 0] = em[2, 1] = e["31"]
    em[2, 2] = e["33"]
    em[0, 4] = em[1, 3] = e["15"]
    eps = np.diag([PZT5A["eps_S"]["11"], PZT5A["eps_S"]["11"], PZT5A["eps_S"]["33"]])
    return cm, em, eps


def _to_tensor4(cv):
    c = np.zeros((3, 3, 3, 3))
    for a, (i, j) in enumerate(_VOIGT):
        for b, (k, m) in enumerate(_VOIGT):
            for p, q in {(i, j), (j, i)}:
                for r, s in {(k, m), (m, k)}:
                    c[p, q, r, s] = cv[a, b]
    return c


def _to_voigt4(c):
    return np.array([[c[i, j, k, m] for (k, m) in _VOIGT] for (i, j) in _VOIGT])


def _to_tensor3(ev):
    e = np.zeros((3, 3, 3))
    for a, (i, j) in enumerate(_VOIGT):
        e[:, i, j] = ev[:, a]
        e[:, j, i] = ev[:, a]
    return e


def _to_voigt3(e):
    return np.array([[e[k, i, j] for (i, j) in _VOIGT] for k in range(3)])


#: Rotation from the material frame to the plate's: global x = poling (material 3, sign
#: chosen so that a positive top-electrode voltage moves the top face towards +x),
#: global z = thickness (material 1), global y = material 2. Proper (det = +1).
PLATE_ROTATION = np.array([[0.0, 0.0, -1.0],
                           [0.0, 1.0, 0.0],
                           [1.0, 0.0, 0.0]])


def pzt_plate_frame(rotation=PLATE_ROTATION):
    """PZT-5A (C, e, eps) rotated into the plate's frame (shear plate, field along z)."""
    cm, em, eps = pzt_voigt()
    r = rotation
    c4 = np.einsum("ia,jb,kc,ld,abcd->ijkl", r, r, r, r, _to_tensor4(cm))
    e3 = np.einsum("ka,ib,jc,abc->kij", r, r, r, _to_tensor3(em))
    return _to_voigt4(c4), _to_voigt3(e3), r @ eps @ r.T


def isotropic(material):
    """Voigt stiffness of an isotropic material (E, nu)."""
    e, nu = material["E"], material["nu"]
    lam = e * nu / ((1 + nu) * (1 - 2 * nu))
    mu = e / (2 * (1 + nu))
    c = np.zeros((6, 6))
    c[:3, :3] = lam
    c[[0, 1, 2], [0, 1, 2]] += 2 * mu
    c[[3, 4, 5], [3, 4, 5]] = mu
    return c
