"""Converged, faster-than-real-time integrator of the stick-slip plant (docs/model.md section 6).

How it works
------------
* **Exact linear part.** Between friction updates the plant is linear. For each step
  length ``h`` of a *ladder* ``h_j = h_0 / 2**j`` the transition matrix and the input
  responses are precomputed once with a matrix exponential (Van Loan's block method): the
  voltage enters through a cubic Hermite hold (values and derivatives of the analytic drive
  at both ends, error O(h**4) on a 12 ms rise), the friction force through a linear hold.
  The 400 kHz actuator mode is therefore propagated exactly with any step.
* **Implicit friction.** The end-of-step friction force ``F1`` is found from one scalar
  equation in the end-of-step relative velocity ``v1 = v_pred + kappa F1(v1)``: the
  ideal laws in closed form or by Newton, LuGre with its bristle state integrated by the
  exponential formula for ``z' = v - alpha z`` (stable for the stiff bristle rate
  ``alpha = sigma0 |v| / g(v)`` of order 1e8 1/s).
* **Stick as a state.** Coulomb, Stribeck, Karnopp and the exponential law switch to the
  stuck system (slider and contact one body, its own exact matrices) when the relative
  velocity reaches zero and the contact can carry the force ``|F_a| <= F_s``; the slider is
  then *projected* onto the contact each step, so nothing creeps while stuck. Breakaway
  when ``|F_a| > F_s``. Events are located by halving down the ladder to ``min_step``;
  at a stick, the last step's slide past the crossing gets the force the stuck contact
  carries (``F_a``) from the crossing on, so the projection drops no relative momentum
  (the error would be of the order of ``min_step`` at every stick).
* **Steps sized to what happens.** While sliding (and always for LuGre) each step is
  checked by step doubling; the step grows to ``h_0`` while stuck and shrinks to
  nanoseconds around slip reversals. All step positions are integers on the finest grid,
  so runs are bit-for-bit deterministic (and a run handed over in several calls gives the
  floats of one call).
* **Predicted reversals.** A sliding step that ends reversed (or whose cubic Hermite of
  the relative velocity, from the accelerations at its ends, dips through zero) predicts
  where the reversal lies; the kernel steps to just before it and probes a small window
  (1/16 of the step, 1/256 on short steps), instead of halving level by level. With an
  exact force hold (Coulomb, Karnopp, no viscosity, no friction profile) the step then
  grows back at once.
* **Reversals inside a step.** When the contact is pulled the new way well past F_s at
  both ends of a step that crosses (so it cannot stick), the ideal laws take the reversal
  inside the step: the crossing time from the Hermite of the half step it lies in, and a
  force hold with the impulse and first moment of the force switching there (linear
  either side, the new side's end force implicit), which the slider sees exactly. The
  plate ringing after the drop reverses the slip ~130 times a period; each used to be
  searched for down to ``min_step``.
* **LuGre's local extrapolation.** The error estimate's two half steps are the better
  solution; on a plant whose modes are all lightly damped a LuGre sliding step takes it
  (with one Newton correction of the end velocity) and is accepted while the estimate of
  the full step's error is within ``EXTRAPOLATED_BOUND`` times the bounds: the paper's
  lumped LuGre step in 0.56x the steps at a smaller error. Not when a mode has a damping
  ratio of 0.5 or more, as the FEM plant's static residual (a stiff pseudo-mode) has: it
  makes the contact's velocity follow the force's slope, and the extrapolated state there
  departs from convergence.
* **LuGre pre-sliding.** While ``sigma0 |z|`` stays within ``PRESLIDING`` of F_c the
  bristle is a linear spring and damper (the neglected ``alpha z`` is that fraction of
  v), and the step is the exact discretisation of that linear system (its own ladder),
  with neither Newton nor step doubling: the paper's rise in 32 steps of ``h_0``.

The compiled kernel is :func:`_run`. :class:`Simulator` holds the state and the ladders.
"""

import math

import numpy as np
import scipy.linalg
from numba import njit

from .friction import (MODEL_ID, P_ASYM, P_DELTA, P_DV, P_DX, P_FC, P_FS, P_KV, P_MODEL,
                       P_RMS, P_SIGMA0, P_SIGMA1, P_VS, P_X0)
from .waveforms import PIECE_COLUMNS

LUGRE = MODEL_ID["lugre"]
KARNOPP = MODEL_ID["karnopp"]
COULOMB = MODEL_ID["coulomb"]

MODE_STICK = 0
INCLINED_POSITION_FACTOR = 1e-3   # tightens the position bound on an inclined axis
RING_STEPS = 4.0  # steps per period of the fastest lightly damped mode while it rings
MODE_SMOOTH = 2   # LuGre: no stick state, one smooth system
#: LuGre steps as the linear pre-sliding system while sigma0 |z| stays below this
#: fraction of F_c at both step ends (the neglected alpha z is that fraction of v)
PRESLIDING = 0.05
WINDOW_FINE = 8  # levels between a short step and its reversal probe window
SLIP_GROW = 2   # levels a Stribeck-type law's sliding step may grow by after a good one
#: an ideal law's slip reversal is taken inside a step no longer than IN_STEP_RING / w
#: (w the fastest lightly damped mode: the step's longest ring step is 1.57 / w; the
#: crossing comes from the Hermite of the half step it lies in) when the contact is pulled
#: the new way by more than IN_STEP_MARGIN F_s at both ends
IN_STEP_RING = 1.6
#: ... and when the step's cubic Hermite of the relative velocity is within this fraction
#: of |v0| + |v1| of the exact mid-step value
IN_STEP_HERMITE = 0.05
IN_STEP_MARGIN = 1.5

#: LuGre on a plant of lightly damped modes: a sliding step takes its two half steps'
#: solution (_extrapolate, local extrapolation) and is accepted while the estimate of the
#: step's own error is within this many times the bounds. Calibrated against the Radau
#: reference (benchmarks/accuracy.py): paper.yaml's step was -0.044 % off in 723 steps a
#: period at the bounds without extrapolation, and is -0.037 % off in 403
EXTRAPOLATED_BOUND = 8.0
NEWTON_TOL = 1e-8     # LuGre's Newton: a correction this small (relative to |v|) ends it
NEWTON_LINEAR = 1e-2  # ... and one this small is taken with the moments to first order

# The kernel's vectors are read through index constants, each derived from the one tuple
# that names the vector's slots (numba folds module-level integers into constants).

#: Counter slots of :attr:`Simulator.counters`.
COUNTERS = ("accepted", "rejected", "floor", "breakaway", "stick", "reversal", "solver",
            "evaluations", "end_stop")
(C_ACCEPTED, C_REJECTED, C_FLOOR, C_BREAKAWAY, C_STICK, C_REVERSAL, C_SOLVER,
 C_EVALUATIONS, C_END_STOP) = (COUNTERS.index(n) for n in COUNTERS)

#: Slots of the integration state :attr:`Simulator.state` (besides the vector y).
#: ``F_hold`` is LuGre's last force hold value, the solver's first guess of the next step:
#: kept so that a run handed over in several calls gives the floats of one call.
STATE_FIELDS = ("t", "z", "F", "delta", "mode", "trace_count", "t_last", "F_hold")
(S_T, S_Z, S_F, S_DELTA, S_MODE, S_TRACE_COUNT, S_T_LAST,
 S_HOLD) = (STATE_FIELDS.index(n) for n in STATE_FIELDS)

#: Columns of the per-piece output rows (SI units; mode -1/+1 sliding, 0 stuck, 2 LuGre).
OUT_COLUMNS = ("t", "x_s", "v_s", "x_a", "v_a", "F", "mode", "V")
O_T, O_XS, O_VS, O_XA, O_VA, O_F, O_MODE, O_V = (OUT_COLUMNS.index(n) for n in OUT_COLUMNS)

#: Columns of the trace rows (``trace_dt``); v is the relative velocity x_s' - x_a'.
TRACE_COLUMNS = ("t", "x_s", "x_a", "V", "F", "v")
TR_T, TR_XS, TR_XA, TR_V, TR_F, TR_VREL = (TRACE_COLUMNS.index(n) for n in TRACE_COLUMNS)

#: Slots of the error-bound vector: the slider's position (m) and velocity (m/s).
TOLERANCE_FIELDS = ("x", "v")
TOL_X, TOL_V = (TOLERANCE_FIELDS.index(n) for n in TOLERANCE_FIELDS)

#: Piece columns (:data:`~inertial_slider_ros.physics.waveforms.PIECE_COLUMNS`).
PC_DURATION, PC_C0, PC_C1, PC_C2, PC_C3, PC_CE, PC_MU = (PIECE_COLUMNS.index(n)
                                                         for n in PIECE_COLUMNS)

#: What a LuGre step's error estimate leaves for _extrapolate: the two half steps'
#: impulse and first moment, z at the end and their derivatives in the end velocity;
#: then the solution's hold end value
COMPOSITE_FIELDS = ("j0", "j1", "z", "dz", "dj0", "dj1", "fb")
X_J0, X_J1, X_Z, X_DZ, X_DJ0, X_DJ1, X_FB = (COMPOSITE_FIELDS.index(n)
                                             for n in COMPOSITE_FIELDS)

#: What one LuGre step's moments solve returns: z at the step's end, the friction impulse
#: and first moment, and their derivatives with respect to the end velocity.
MOMENT_FIELDS = ("z1", "j0", "j1", "dz1", "dj0", "dj1")
M_Z1, M_J0, M_J1, M_DZ1, M_DJ0, M_DJ1 = (MOMENT_FIELDS.index(n) for n in MOMENT_FIELDS)


# -------------------------------------------------------------------------------------------
# Precomputation: the ladder of exact discretisations
# -------------------------------------------------------------------------------------------
def _balancing(n_modes, omega, d):
    """Diagonal scaling that makes each modal block [[0, w], [-w, -2 z w]]: keeps expm accurate."""
    t = np.ones(d)
    t[n_modes:2 * n_modes] = 1.0 / omega
    return t


def _input_responses(a, b, h, order, scale):
    """Responses at t=h of x' = A x + b u to u(s) = (s/h)**k, k < order, and e^{Ah}."""
    d = a.shape[0]
    inv = 1.0 / scale
    at = (a * scale[:, None]) * inv[None, :]
    bt = b * scale
    z = np.zeros((d + order, d + order))
    z[:d, :d] = at * h
    z[:d, d] = bt * h
    for k in range(order - 1):
        z[d + k, d + k + 1] = 1.0
    e = scipy.linalg.expm(z)
    phi = (e[:d, :d] * inv[:, None]) * scale[None, :]
    resp = e[:d, d:] * inv[:, None]
    # column k holds the response to (s/h)**k / k!
    fact = np.array([math.factorial(k) for k in range(order)], dtype=float)
    return phi, resp * fact[None, :]


# Hermite basis on [0, 1] in monomials: columns V0, h V0', V1, h V1'; rows s^0..s^3.
_HERMITE = np.array([[1.0, 0.0, 0.0, 0.0],
                     [0.0, 1.0, 0.0, 0.0],
                     [-3.0, -2.0, 3.0, -1.0],
                     [2.0, 1.0, -2.0, 1.0]])
_LINEAR = np.array([[1.0, 0.0],
                    [-1.0, 1.0]])


def gravity_inputs(plant):
    """Inputs of the weight along the axis, per newton of G = M g sin(incline) (section 7).

    Sliding, the weight pulls the slider alone: x_s'' gets -G/M. Stuck, slider and contact
    move as one body and the contact carries the share ``f_g G`` of it, f_g = -1/(1 + M
    |phi|^2), in its force F_a = f_y.y + f_V V + f_g G. Returns (b_slip, b_stick, f_g).
    """
    _, _, b_f = plant.slip_system()
    phi = plant.contact_gain
    f_g = -1.0 / (1.0 + plant.slider_mass * float(np.dot(phi, phi)))
    b_slip = np.zeros(plant.state_size())
    b_slip[2 * plant.n_modes + 1] = -1.0 / plant.slider_mass
    return b_slip, b_slip + b_f * f_g, f_g


def presliding_system(plant, sigma0, sigma12):
    """(A, B_V, B_G) of LuGre's linear pre-sliding system on the state [y, z].

    With the bristle far from its sliding deflection (sigma0 |z| << F_c) the rate
    alpha z = sigma0 |v| z / g(v) is a small fraction sigma0 |z| / g of v, and dropping it
    leaves z' = v, F = sigma0 z + (sigma1 + sigma2) v: a spring and a damper between the
    slider and the contact, linear and time-invariant, exactly discretised like the others.
    B_G is the input of the weight along the axis (per newton, on the slider alone).
    """
    a, b_v, b_f = plant.slip_system()
    d = a.shape[0]
    c = plant.rows()[4]
    big = np.zeros((d + 1, d + 1))
    big[:d, :d] = a + sigma12 * np.outer(b_f, c)
    big[:d, d] = sigma0 * b_f
    big[d, :d] = c
    return big, np.append(b_v, 0.0), np.append(gravity_inputs(plant)[0], 0.0)


class Ladder:
    """Exact step matrices for ``h_j = h0 / 2**j``, j < levels, slip and stick systems.

    ``gv[j, m]`` holds the voltage's Hermite-hold responses, ``gg[j, m]`` the response to
    the weight along the axis (:func:`gravity_inputs`; zero on a level axis). The kernel
    reads them stacked as five input columns, so the weight enters each step exactly as
    the constant input u[4] = G. With ``presliding`` = (sigma0, sigma1 + sigma2) also
    LuGre's linear pre-sliding system (:func:`presliding_system`) in ``phi_pre`` and
    ``gv_pre`` (the same five input columns).
    """

    def __init__(self, plant, h0, levels, presliding=None):
        """Compute the matrices; ``h0`` is the longest step, ``levels`` the ladder depth."""
        d = plant.state_size()
        self.h0, self.levels = h0, levels
        inclined = getattr(plant, "gravity_force", 0.0) != 0.0
        self.phi_pre = np.zeros((levels, 1, 1))
        self.gv_pre = np.zeros((levels, 1, 5))
        if presliding is not None:
            a_pre, b_pre, g_pre = presliding_system(plant, *presliding)
            scale_pre = np.append(_balancing(plant.n_modes, plant.omega, d), 1.0)
            self.phi_pre = np.zeros((levels, d + 1, d + 1))
            self.gv_pre = np.zeros((levels, d + 1, 5))
            for j in range(levels):
                h = h0 / 2.0 ** j
                phi, rv = _input_responses(a_pre, b_pre, h, 4, scale_pre)
                self.phi_pre[j] = phi
                self.gv_pre[j, :, :4] = rv @ _HERMITE
                if inclined:
                    self.gv_pre[j, :, 4] = _input_responses(a_pre, g_pre, h, 1,
                                                            scale_pre)[1][:, 0]
        a_slip, bv_slip, bf = plant.slip_system()
        a_stick, bv_stick = plant.stick_system()
        bg_slip, bg_stick, _ = gravity_inputs(plant)
        scale = _balancing(plant.n_modes, plant.omega, d)
        self.phi = np.zeros((levels, 2, d, d))
        self.gv = np.zeros((levels, 2, d, 4))
        self.gg = np.zeros((levels, 2, d))
        self.gf = np.zeros((levels, d, 2))
        for j in range(levels):
            h = h0 / 2.0 ** j
            for m, (a, bv, bg) in enumerate(((a_slip, bv_slip, bg_slip),
                                             (a_stick, bv_stick, bg_stick))):
                phi, rv = _input_responses(a, bv, h, 4, scale)
                self.phi[j, m] = phi
                self.gv[j, m] = rv @ _HERMITE
                if inclined:
                    self.gg[j, m] = _input_responses(a, bg, h, 1, scale)[1][:, 0]
            _, rf = _input_responses(a_slip, bf, h, 2, scale)
            self.gf[j] = rf @ _LINEAR


# -------------------------------------------------------------------------------------------
# Compiled kernel
# -------------------------------------------------------------------------------------------
@njit(cache=True, inline='always', error_model='numpy')
def _voltage(pc, s):
    """Value and derivative of a piece's analytic voltage at local time s."""
    e = 0.0
    if pc[PC_CE] != 0.0:
        e = pc[PC_CE] * math.exp(pc[PC_MU] * s)
    v = pc[PC_C0] + s * (pc[PC_C1] + s * (pc[PC_C2] + s * pc[PC_C3])) + e
    dv = pc[PC_C1] + s * (2.0 * pc[PC_C2] + 3.0 * s * pc[PC_C3]) + pc[PC_MU] * e
    return v, dv


@njit(cache=True, inline='always', error_model='numpy')
def _propagate(phi, g, y, u, out):
    """Set out = phi @ y + g @ u (small dense, written out for speed)."""
    d = y.size
    for i in range(d):
        acc = 0.0
        for k in range(d):
            acc += phi[i, k] * y[k]
        for k in range(u.size):
            acc += g[i, k] * u[k]
        out[i] = acc


@njit(cache=True, inline='always', error_model='numpy')
def _propagate_modal(phi, g, y, u, out):
    """Set out = phi @ y + g @ u for the sliding system, whose phi is block-diagonal.

    The modes are uncoupled while the slider slides (2 x 2 blocks on (q_i, q_i')) and the
    slider is a free mass: O(n) instead of O(n^2) for an n-mode plant.
    """
    d = y.size
    n = (d - 2) // 2
    for i in range(n):
        j = n + i
        out[i] = phi[i, i] * y[i] + phi[i, j] * y[j]
        out[j] = phi[j, i] * y[i] + phi[j, j] * y[j]
    a, b = d - 2, d - 1
    out[a] = phi[a, a] * y[a] + phi[a, b] * y[b]
    out[b] = phi[b, a] * y[a] + phi[b, b] * y[b]
    driven = False
    for k in range(u.size):
        driven = driven or u[k] != 0.0
    if not driven:
        return          # no voltage and no weight (the delay of a level axis): nothing to add
    for i in range(d):
        acc = out[i]
        for k in range(u.size):
            acc += g[i, k] * u[k]
        out[i] = acc


@njit(cache=True, inline='always', error_model='numpy')
def _log2_floor(n):
    """floor(log2(n)) of an integer n >= 1."""
    k = 0
    while n > 1:
        n >>= 1
        k += 1
    return k


@njit(cache=True, inline='always', error_model='numpy')
def _dot(a, b):
    acc = 0.0
    for i in range(a.size):
        acc += a[i] * b[i]
    return acc


@njit(cache=True, inline='always', error_model='numpy')
def _dot_q(a, b):
    """Return a . b for a row over the modal displacements q only (x_a; zero elsewhere)."""
    acc = 0.0
    for i in range((a.size - 2) // 2):
        acc += a[i] * b[i]
    return acc


@njit(cache=True, inline='always', error_model='numpy')
def _dot_v(a, b):
    """Return a . b for a row zero over q (v, v_a, the relative velocity): _dot's sum."""
    acc = 0.0
    for i in range((a.size - 2) // 2, a.size):
        acc += a[i] * b[i]
    return acc


@njit(cache=True, error_model='numpy')
def _hold_gains(gf_all, c, out):
    """out[..., k] = c . gf_all[..., :, k]: the relative velocity's response to hold value k.

    Constants of each ladder step, summed in :func:`_dot`'s order.
    """
    for a in range(gf_all.shape[0]):
        for b in range(gf_all.shape[1]):
            for k in range(2):
                acc = 0.0
                for i in range(c.size):
                    acc += c[i] * gf_all[a, b, i, k]
                out[a, b, k] = acc


@njit(cache=True, inline='always', error_model='numpy')
def _profile_at(values, x0, dx, x):
    """The friction profile r(x): the periodic Catmull-Rom cubic through the grid values.

    The same formula as :func:`~inertial_slider_ros.physics.profile.catmull_rom`.
    """
    n = values.size
    u = (x - x0) / dx
    fi = math.floor(u)
    t = u - fi
    i = int(fi) % n
    p0, p1, p2, p3 = values[(i - 1) % n], values[i], values[(i + 1) % n], values[(i + 2) % n]
    return 0.5 * (2.0 * p1 + t * ((p2 - p0) + t * ((2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3)
                                                   + t * (3.0 * (p1 - p2) + p3 - p0))))


@njit(cache=True, inline='always', error_model='numpy')
def _contact(p, pk, k, s):
    """Fill pk's F_c, F_s with p's scaled by k (1 + rms r(x)) and direction s's asymmetry."""
    f = k * (1.0 + 0.5 * p[P_ASYM] * s)
    pk[P_FC] = p[P_FC] * f
    pk[P_FS] = p[P_FS] * f


@njit(cache=True, inline='always', error_model='numpy')
def _level_of(speed, p):
    """Sliding force level g(|v|) = F_c + (F_s - F_c) exp(-(|v|/v_s)^delta)."""
    if p[P_MODEL] == COULOMB or p[P_MODEL] == KARNOPP:
        return p[P_FC]
    r = speed / p[P_VS]
    x = r * r if p[P_DELTA] == 2.0 else r ** p[P_DELTA]
    return p[P_FC] + (p[P_FS] - p[P_FC]) * math.exp(-x)


@njit(cache=True, inline='always', error_model='numpy')
def _slip_law(v, s, p):
    """Ideal-law sliding force in direction s and its derivative d F / d v."""
    speed = abs(v)
    f = s * _level_of(speed, p) + p[P_KV] * v
    df = p[P_KV]
    if p[P_MODEL] != COULOMB and p[P_MODEL] != KARNOPP and speed > 0.0:
        x = (speed / p[P_VS]) ** p[P_DELTA]
        df += (-s * (p[P_FS] - p[P_FC]) * math.exp(-x) * p[P_DELTA] * x / speed
               * (1.0 if v > 0 else -1.0))
    return f, df


@njit(cache=True, inline='always', error_model='numpy')
def _solve_ideal(vpred, kap, s, p):
    """End-of-step relative velocity and force for an ideal law while sliding."""
    if p[P_MODEL] == COULOMB or p[P_MODEL] == KARNOPP:
        v = (vpred + kap * s * p[P_FC]) / (1.0 - kap * p[P_KV])
        return v, s * p[P_FC] + p[P_KV] * v, True
    v = vpred + kap * _slip_law(vpred, s, p)[0]
    for _ in range(50):
        f, df = _slip_law(v, s, p)
        r = v - vpred - kap * f
        step = r / (1.0 - kap * df)
        v -= step
        if abs(step) <= 1e-13 * abs(v) + 1e-22:
            return v, _slip_law(v, s, p)[0], True
    return v, _slip_law(v, s, p)[0], False


@njit(cache=True, inline='always', error_model='numpy')
def _speed_law(speed, p):
    """Bristle rate alpha = sigma0 |v| / g(|v|) and its derivative in |v|."""
    r = speed / p[P_VS]
    x = r * r if p[P_DELTA] == 2.0 else r ** p[P_DELTA]
    ex = (p[P_FS] - p[P_FC]) * math.exp(-x)
    s0_over_g = p[P_SIGMA0] / (p[P_FC] + ex)
    # d alpha / d speed = (sigma0/g) (1 - speed g'/g), speed g' = -delta x (g - F_c)
    return s0_over_g * speed, s0_over_g * (1.0 + p[P_DELTA] * x * ex * s0_over_g / p[P_SIGMA0])


@njit(cache=True, inline='always', error_model='numpy')
def _mean_speed(v0, v1):
    """Mean of |v| over a step with v linear from v0 to v1, and its derivative in v1."""
    a0, a1 = abs(v0), abs(v1)
    s1 = 1.0 if v1 >= 0.0 else -1.0
    if (v0 >= 0.0) == (v1 >= 0.0):
        return 0.5 * (a0 + a1), 0.5 * s1
    den = a0 + a1
    mean = 0.5 * (v0 * v0 + v1 * v1) / den
    return mean, (v1 - mean * s1) / den


_RECIP = 1.0 / np.arange(1.0, 24.0)   # 1/1 .. 1/23, for the series below


@njit(cache=True, inline='always', error_model='numpy')
def _phi_functions(alpha, h, out):
    """Fill out[k] = C_k = int_0^h e^{-alpha s} (h-s)^(k-1)/(k-1)! ds (C_0 = e^{-alpha h}).

    These weigh the bristle solution and its moments: h^k phi_k(-alpha h) in the language
    of exponential integrators. For small alpha*h the highest one by its series and the
    others by the recurrence run backwards; above, the recurrence
    C_k = (h^(k-1)/(k-1)! - C_(k-1)) / alpha forwards.
    """
    x = alpha * h
    n = out.size
    if x < 0.5:
        # C_(n-1) by its series h^k sum_m (-x)^m / (m+k)! (15 terms reach 1e-17 at
        # x = 0.5), the lower ones by the backward recurrence C_(k-1) = h^(k-1)/(k-1)!
        # - alpha C_k, which damps rounding (each step multiplies it by x/k < 1)
        k = n - 1
        top = 1.0          # h^k / k!, then h^(j-1) / (j-1)! going down
        for m in range(1, k + 1):
            top *= h * _RECIP[m - 1]
        term = 1.0
        acc = 1.0
        for m in range(1, 16):
            term *= -x * _RECIP[m + k - 1]
            acc += term
        out[k] = top * acc
        for j in range(k, 0, -1):
            top *= j / h
            out[j - 1] = top - alpha * out[j]
    else:
        out[0] = math.exp(-x)
        inv = 1.0 / alpha
        hp = 1.0
        for k in range(1, n):
            out[k] = (hp - out[k - 1]) * inv
            hp *= h * _RECIP[k - 1]


@njit(cache=True, inline='always', error_model='numpy')
def _lugre_force(z, v, p):
    """F = sigma0 z + sigma1 z' + sigma2 v with z' = v - alpha(v) z."""
    alpha = _speed_law(abs(v), p)[0]
    return p[P_SIGMA0] * z + p[P_SIGMA1] * (v - alpha * z) + p[P_KV] * v


@njit(cache=True, inline='always', error_model='numpy')
def _lugre_moments(z0, v0, v1, h, p, cf, res):
    """One LuGre step with v linear from v0 to v1 and alpha frozen at the mean |v|.

    The slider feels the friction only through its impulse J0 = int F ds and first moment
    J1 = int s F ds, and sigma1 int z' ds = sigma1 (z1 - z0) holds exactly, so the stiff
    micro-damping spikes at slip reversals need no resolving:

        J0 = sigma0 Z0 + sigma1 (z1 - z0) + sigma2 h (v0 + v1)/2
        J1 = sigma0 Z1 + sigma1 (h z1 - Z0) + sigma2 h^2 (v0 + 2 v1)/6

    with z(s) = z0 C0 + v0 C1 + g C2 (g the slope of v), Z0 = int z, Z1 = int s z.
    res receives [z1, J0, J1, dz1, dJ0, dJ1] (derivatives with respect to v1).
    """
    mean_speed, dmean = _mean_speed(v0, v1)
    alpha, dalpha = _speed_law(mean_speed, p)
    _phi_functions(alpha, h, cf)
    c0, c1, c2, c3, c4, c5 = cf[0], cf[1], cf[2], cf[3], cf[4], cf[5]
    g = (v1 - v0) / h
    # derivatives of C_k with alpha: dC_k = k C_(k+1) - h C_k (dC_0 = -h C_0)
    d0 = -h * c0
    d1 = c2 - h * c1
    d2 = 2.0 * c3 - h * c2
    d3 = 3.0 * c4 - h * c3
    d4 = 4.0 * c5 - h * c4
    z1 = z0 * c0 + v0 * c1 + g * c2
    z_int = z0 * c1 + v0 * c2 + g * c3
    z_mom = z0 * (h * c1 - c2) + v0 * (h * c2 - c3) + g * (h * c3 - c4)
    da = dalpha * dmean
    dz1 = c2 / h + (z0 * d0 + v0 * d1 + g * d2) * da
    dz_int = c3 / h + (z0 * d1 + v0 * d2 + g * d3) * da
    dz_mom = (h * c3 - c4) / h + (z0 * (h * d1 - d2) + v0 * (h * d2 - d3)
                                  + g * (h * d3 - d4)) * da
    s0, s1, s2 = p[P_SIGMA0], p[P_SIGMA1], p[P_KV]
    res[M_Z1] = z1
    res[M_J0] = s0 * z_int + s1 * (z1 - z0) + s2 * h * 0.5 * (v0 + v1)
    res[M_J1] = s0 * z_mom + s1 * (h * z1 - z_int) + s2 * h * h * (v0 + 2.0 * v1) / 6.0
    res[M_DZ1] = dz1
    res[M_DJ0] = s0 * dz_int + s1 * dz1 + s2 * h * 0.5
    res[M_DJ1] = s0 * dz_mom + s1 * (h * dz1 - dz_int) + s2 * h * h / 3.0


@njit(cache=True, inline='always', error_model='numpy')
def _hold_of_moments(j0, j1, h):
    """Values (F_a, F_b) of the linear hold with impulse j0 and first moment j1."""
    fb = 6.0 * j1 / (h * h) - 2.0 * j0 / h
    return 2.0 * j0 / h - fb, fb


@njit(cache=True, inline='always', error_model='numpy')
def _switch_hold(f0, f_old, f_new0, tau, h, vfree, kk, snew, p):
    """The force hold of a sliding step in which the slip reverses at ``tau``.

    The force runs linearly from f0 to f_old (the old direction's law at v = 0) until
    tau, then from f_new0 (the new direction's, at v = 0) to the end force F1, which the
    law fixes implicitly with the end velocity. Returns the linear hold (F_a, F_b) with
    that force's impulse and first moment, F1, the end velocity and whether the law's
    solve converged. ``vfree`` is the relative velocity at the step's end without
    friction, ``kk`` its responses to the two hold values.
    """
    r = h - tau
    # impulse and first moment of the force before F1 (F1 = 0), and their rates in F1
    j0 = 0.5 * tau * (f0 + f_old) + 0.5 * r * f_new0
    j1 = tau * tau * (f0 + 2.0 * f_old) / 6.0 + r * f_new0 * (2.0 * tau + h) / 6.0
    dj0 = 0.5 * r
    dj1 = r * (tau + 2.0 * h) / 6.0
    fa, fb = _hold_of_moments(j0, j1, h)
    dfa, dfb = _hold_of_moments(dj0, dj1, h)
    v1, f1, ok = _solve_ideal(vfree + kk[0] * fa + kk[1] * fb, kk[0] * dfa + kk[1] * dfb,
                              snew, p)
    return fa + dfa * f1, fb + dfb * f1, f1, v1, ok


@njit(cache=True, inline='always', error_model='numpy')
def _solve_lugre(vpred, k0, k1, v0, z0, f0, h, p, cnt, cf, res):
    """Solve R(v1) = v1 - vpred - k0 F_a(v1) - k1 F_b(v1) = 0 for a LuGre step.

    (F_a, F_b) is the linear hold with the step's friction moments. Newton's method,
    kept inside a bracket that is narrowed as the residual's sign tells; bisection when a
    Newton step would leave it. Returns (v1, ok); res holds the moments at v1.
    """
    lo, hi = -np.inf, np.inf
    v = vpred + (k0 + k1) * f0
    for _ in range(100):
        cnt[C_EVALUATIONS] += 1
        _lugre_moments(z0, v0, v, h, p, cf, res)
        fa, fb = _hold_of_moments(res[M_J0], res[M_J1], h)
        dfa, dfb = _hold_of_moments(res[M_DJ0], res[M_DJ1], h)
        r = v - vpred - k0 * fa - k1 * fb
        if r > 0.0:
            hi = min(hi, v)
        elif r < 0.0:
            lo = max(lo, v)
        else:
            return v, True
        slope = 1.0 - k0 * dfa - k1 * dfb
        step = r / slope if slope > 0.0 else np.nan
        scale = abs(v) + abs(vpred)
        if abs(step) <= NEWTON_TOL * scale + 1e-20:
            return v, True
        if abs(step) <= NEWTON_LINEAR * scale and lo < v - step < hi:
            # the last correction is small: take it, and the moments to first order with
            # it (their derivatives are at hand), instead of evaluating them once more;
            # what this leaves out is of the order of the next Newton correction
            res[M_Z1] -= step * res[M_DZ1]
            res[M_J0] -= step * res[M_DJ0]
            res[M_J1] -= step * res[M_DJ1]
            return v - step, True
        vn = v - step
        if not (lo < vn < hi):
            if np.isfinite(lo) and np.isfinite(hi):
                vn = 0.5 * (lo + hi)
            else:
                vn = v - r
        v = vn
    return v, False


@njit(cache=True, inline='always', error_model='numpy')
def _presliding_step(phi, gv, y, z, u, yz, yz1, z_lin):
    """One exact step of LuGre's linear pre-sliding system into yz1 = [y, z].

    False (and nothing to take) when the bristle ends it beyond z_lin.
    """
    d = y.size
    for i in range(d):
        yz[i] = y[i]
    yz[d] = z
    _propagate(phi, gv, yz, u, yz1)
    return abs(yz1[d]) <= z_lin


@njit(cache=True, inline='always', error_model='numpy')
def _slip_step(phi, gv, gf, kk, y0, u, f0, z0, h, s, p, c, y1, cnt, cf, res):
    """One sliding step from y0 into y1. Returns (F1, z1, hold start, hold end, ok).

    ``f0`` is the force at the step's start (ideal laws) or the last hold value, the
    solver's first guess (LuGre); ``kk`` the relative velocity's responses to the two
    hold values (:func:`_hold_gains`).

    Ideal laws hold the force linearly from F0 to the implicit F1; LuGre holds it with
    the values that reproduce the step's exact friction moments (see _lugre_moments).
    """
    _propagate_modal(phi, gv, y0, u, y1)
    vpred = _dot_v(c, y1)
    k0, k1 = kk[0], kk[1]
    if p[P_MODEL] == LUGRE:
        v1, ok = _solve_lugre(vpred, k0, k1, _dot_v(c, y0), z0, f0, h, p, cnt, cf, res)
        fa, fb = _hold_of_moments(res[M_J0], res[M_J1], h)
        z1 = res[M_Z1]
        f1 = _lugre_force(z1, v1, p)
    else:
        v1, f1, ok = _solve_ideal(vpred + k0 * f0, k1, s, p)
        fa, fb, z1 = f0, f1, 0.0
    for i in range(y0.size):
        y1[i] += gf[i, 0] * fa + gf[i, 1] * fb
    return f1, z1, fa, fb, ok


@njit(cache=True, inline='always', error_model='numpy')
def _half_input(pc, s0, h, v0, dv0, um):
    """Fill um with the voltage hold of the first half of the step [s0, s0 + h].

    ``pc`` is the piece, v0 and dv0 the voltage and its slope at s0; returns the voltage
    mid-step.
    """
    hm = 0.5 * h
    vm, dvm = _voltage(pc, s0 + hm)
    um[0] = v0
    um[1] = hm * dv0
    um[2] = vm
    um[3] = hm * dvm
    return vm


@njit(cache=True, inline='always', error_model='numpy')
def _mid_state(phi_h, gv_h, gf_h, y0, um, fa, fb, ym):
    """The exact half step from y0 into ym under the step's force hold (fa, fb)."""
    _propagate_modal(phi_h, gv_h, y0, um, ym)
    f_mid = 0.5 * (fa + fb)
    for i in range(y0.size):
        ym[i] += gf_h[i, 0] * fa + gf_h[i, 1] * f_mid


@njit(cache=True, inline='always', error_model='numpy')
def _step_error(phi_h, gv_h, gf_h, y0, y1, um, fa, fb, z0, h, s, p, c, ym, cf, res, m_s,
                tol, comp):
    """Error estimate of a sliding step, relative to the tolerances (<= 1 is good).

    The mid-step state comes from the exact half step under the same hold, so the
    estimate sees the true velocity there. Ideal laws: how far the force at mid-step
    departs from the hold, as impulse. LuGre: the step's friction impulse and moment
    against those of two half steps, which it leaves in ``comp`` (COMPOSITE_FIELDS) for
    _extrapolate.
    """
    f_mid = 0.5 * (fa + fb)
    _mid_state(phi_h, gv_h, gf_h, y0, um, fa, fb, ym)
    vm = _dot_v(c, ym)
    if p[P_MODEL] != LUGRE:
        dj0 = 0.6667 * h * abs(_slip_law(vm, s, p)[0] - f_mid)
        dj1 = 0.5 * h * dj0
    else:
        # res still holds the full step's moments from the solver's last evaluation
        v0, v1 = _dot_v(c, y0), _dot_v(c, y1)
        j0, j1, z1 = res[M_J0], res[M_J1], res[M_Z1]
        hm = 0.5 * h
        _lugre_moments(z0, v0, vm, hm, p, cf, res)
        j0a, j1a, zm = res[M_J0], res[M_J1], res[M_Z1]
        _lugre_moments(zm, vm, v1, hm, p, cf, res)
        comp[X_J0] = j0a + res[M_J0]
        comp[X_J1] = j1a + res[M_J1] + hm * res[M_J0]
        comp[X_Z] = res[M_Z1]
        comp[X_DZ] = res[M_DZ1]
        comp[X_DJ0] = res[M_DJ0]
        comp[X_DJ1] = res[M_DJ1] + hm * res[M_DJ0]
        dj0 = abs(comp[X_J0] - j0)
        dj1 = abs(comp[X_J1] - j1)
        dj0 = max(dj0, p[P_SIGMA0] * abs(comp[X_Z] - z1) * h)
    return max(dj0 / (m_s * tol[TOL_V]), abs(h * dj0 - dj1) / (m_s * tol[TOL_X]))


@njit(cache=True, inline='always', error_model='numpy')
def _extrapolate(gf, kk, y1, fa, fb, h, comp):
    """LuGre: the step's solution from its two half steps (local extrapolation), into y1.

    _step_error left the two half steps' friction moments in ``comp``; their linear hold,
    with one Newton correction of the end velocity it implies, replaces the step's hold
    (fa, fb). The half steps were evaluated at the mid-step velocity of the step's hold;
    the new hold changes it little unless a mode follows the force quasi-statically (the
    FEM plant's static residual: the contact's velocity then follows the force's slope,
    and the extrapolated state departs from convergence, so the kernel does not call this
    there). comp receives the new hold's end value and the end bristle state; False when
    the correction's slope is below 0.5 (y1 and comp untouched).
    """
    fa2, fb2 = _hold_of_moments(comp[X_J0], comp[X_J1], h)
    dfa2, dfb2 = _hold_of_moments(comp[X_DJ0], comp[X_DJ1], h)
    # the step's end velocity solved v1 = vpred + kk.(fa, fb); the residual of the same
    # equation with the new hold, and its slope
    r = kk[0] * (fa - fa2) + kk[1] * (fb - fb2)
    slope = 1.0 - kk[0] * dfa2 - kk[1] * dfb2
    if not slope >= 0.5:
        # friction that grows with the slip makes the slope >= 1; near zero the
        # correction would be unbounded (and the error estimate did not see it)
        return False
    dv = -r / slope
    fa2 += dfa2 * dv
    fb2 += dfb2 * dv
    for i in range(y1.size):
        y1[i] += gf[i, 0] * (fa2 - fa) + gf[i, 1] * (fb2 - fb)
    comp[X_FB] = fb2
    comp[X_Z] += comp[X_DZ] * dv
    return True


@njit(cache=True, inline='always', error_model='numpy')
def _crossed(y0, y1, s, c, p):
    """Tell whether a sliding step ends reversed or (Karnopp) enters the stick band.

    A Karnopp step that starts inside the band (the contact could not stick there and
    slides the way F_a pulls) is reversed only when it leaves the band on the other side.
    """
    v1 = _dot_v(c, y1)
    if p[P_MODEL] == KARNOPP:
        if abs(_dot_v(c, y0)) < p[P_DV]:
            return s * v1 <= -p[P_DV]
        if abs(v1) < p[P_DV]:
            return True
    return s * v1 <= 0.0


@njit(cache=True, inline='always', error_model='numpy')
def _hermite(v0, m0, v1, m1, th):
    """Cubic Hermite on [0, 1] with values v0, v1 and slopes m0, m1 (per unit th)."""
    t2 = th * th
    t3 = t2 * th
    return ((2.0 * t3 - 3.0 * t2 + 1.0) * v0 + (t3 - 2.0 * t2 + th) * m0
            + (3.0 * t2 - 2.0 * t3) * v1 + (t3 - t2) * m1)


@njit(cache=True, inline='always', error_model='numpy')
def _hermite_dip(v0, a0, v1, a1, h, s):
    """Fraction in (0, 1) of a reversal and return inside one step, or -1.

    Where s times the relative velocity's cubic Hermite over a step has a minimum <= 0
    though both ends have the sign s.
    """
    m0, m1 = h * a0, h * a1
    # p'(th) = A th^2 + B th + C
    qa = 6.0 * v0 + 3.0 * m0 - 6.0 * v1 + 3.0 * m1
    qb = -6.0 * v0 - 4.0 * m0 + 6.0 * v1 - 2.0 * m1
    qc = m0
    best, where = math.inf, -1.0
    if qa == 0.0:
        if qb != 0.0:
            r = -qc / qb
            if 0.0 < r < 1.0:
                best, where = s * _hermite(v0, m0, v1, m1, r), r
    else:
        disc = qb * qb - 4.0 * qa * qc
        if disc >= 0.0:
            sq = math.sqrt(disc)
            for r in ((-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa)):
                if 0.0 < r < 1.0:
                    val = s * _hermite(v0, m0, v1, m1, r)
                    if val < best:
                        best, where = val, r
    return where if best <= 0.0 else -1.0


@njit(cache=True, inline='always', error_model='numpy')
def _crossing_fraction(v0, a0, v1, a1, h):
    """Fraction in (0, 1) where the relative velocity's cubic Hermite crosses zero.

    The Hermite has v0, a0 at the start and v1, a1 at the end of a step of length h, v0
    and v1 of opposite signs or v1 zero.

    A prediction only: the step is then cut just before it and the crossing is found again,
    so its accuracy costs steps, never accuracy. Bisection safeguarded Newton.
    """
    m0, m1 = h * a0, h * a1
    lo, hi = 0.0, 1.0
    flo = v0
    th = v0 / (v0 - v1) if v0 != v1 else 0.5
    for _ in range(30):
        t2 = th * th
        t3 = t2 * th
        f = ((2.0 * t3 - 3.0 * t2 + 1.0) * v0 + (t3 - 2.0 * t2 + th) * m0
             + (3.0 * t2 - 2.0 * t3) * v1 + (t3 - t2) * m1)
        df = ((6.0 * t2 - 6.0 * th) * v0 + (3.0 * t2 - 4.0 * th + 1.0) * m0
              + (6.0 * th - 6.0 * t2) * v1 + (3.0 * t2 - 2.0 * th) * m1)
        if (f > 0.0) == (flo > 0.0):
            lo = th
        else:
            hi = th
        if hi - lo < 1e-6:
            break
        tn = th - f / df if df != 0.0 else -1.0
        th = tn if lo < tn < hi else 0.5 * (lo + hi)
    return th


@njit(cache=True, inline='always', error_model='numpy')
def _ring_speed(y, volts, dvolts, force, ring_w, ring_lag, phi_c, b_v):
    """Velocity amplitude of the actuator's free vibration about its quasi-static motion.

    Sum over oscillatory modes of |phi_i| sqrt((q_i' - q_i,s')^2 + w_i^2 (q_i - q_i,s)^2)
    with q_i,s = (b_i V + phi_i F) / w_i^2 - (2 zeta_i / w_i) q_i,s' (the damping lag of a
    slow drive; ``ring_lag`` holds 2 zeta_i / w_i). Also returns the matching acceleration
    amplitude (each term times w_i) and the displacement amplitude (divided by w_i).
    """
    n = ring_w.size
    speed = 0.0
    accel = 0.0
    disp = 0.0
    for i in range(n):
        w_i = ring_w[i]
        if w_i == 0.0:
            continue
        w2 = w_i * w_i
        qd_static = b_v[i] * dvolts / w2
        dq = y[i] - (b_v[i] * volts + phi_c[i] * force) / w2 + ring_lag[i] * qd_static
        dqd = y[n + i] - qd_static
        amp = abs(phi_c[i]) * math.sqrt(dqd * dqd + w2 * dq * dq)
        speed += amp
        accel += w_i * amp
        disp += amp / w_i
    return speed, accel, disp


@njit(cache=True, inline='always', error_model='numpy')
def _end_stop(y, mode, force, delta, ixs, ivs, xa_row, c, stops, p):
    """The slider hit an end stop: inelastic impact, it rests against the stop.

    Its outward velocity is lost; a stuck contact whose plate goes on moving starts to
    slide under the stopped slider (the stop carries the friction force). LuGre's
    bristles simply see the new relative velocity. Returns (mode, force, delta).
    """
    upper = y[ixs] > stops[1]
    y[ixs] = stops[1] if upper else stops[0]
    if (y[ivs] > 0.0) == upper and y[ivs] != 0.0:
        y[ivs] = 0.0
    if mode == MODE_STICK:
        vr = _dot_v(c, y)
        if vr == 0.0:
            delta = y[ixs] - _dot_q(xa_row, y)
        else:
            mode = 1 if vr > 0.0 else -1
            force = _slip_law(vr, float(mode), p)[0]
    return mode, force, delta


@njit(cache=True, error_model='numpy')
def _run(y, st, cnt, pieces, piece_ladder, ladder, rows, p, profile, m_s, tol, stops, out,
         trace, trace_dt):
    """Advance the state through all pieces; returns the number of trace rows written.

    y: the plant state [q, q', x_s, x_s']; st: :data:`STATE_FIELDS`; cnt:
    :data:`COUNTERS`; pieces: rows of :data:`PIECE_COLUMNS`, piece_ladder[i] the ladder
    of piece i; ladder: the stacked ladders (see :meth:`Simulator._stacked`); rows: the
    plant's output rows and ring data (see :meth:`Simulator._kernel_rows`); p: the
    friction vector (:data:`~inertial_slider_ros.physics.friction.PARAM_FIELDS`); profile:
    the grid of the friction profile r (read when p's rms is set); m_s:
    the slider's mass (kg); tol: :data:`TOLERANCE_FIELDS`; stops: (lower, upper) end
    stops (m); out: one row of :data:`OUT_COLUMNS` per piece; trace: rows of
    :data:`TRACE_COLUMNS` about every trace_dt seconds.
    """
    (lad_m, lad_levels, lad_h0, lad_cap, phi_all, gv_all, gf_all, kk_all, phi_pre,
     gv_pre) = ladder
    (c, xa_row, va_row, fy, fv, ixs, ivs, ring_w, ring_lag, phi_c, b_v, grav, f_g,
     acc) = rows
    acc_row, acc_v, acc_f, acc_g = acc
    d = y.size
    y1 = np.empty(d)
    ym = np.empty(d)
    u = np.empty(5)
    um = np.empty(5)
    u[4] = um[4] = grav          # the weight along the axis, a constant input (Ladder)
    # the contact's coefficients where the slider is (friction along the travel): pk is p
    # with F_c, F_s scaled; fs_up / fs_dn the stick limits for the contact pulled + / -
    pk = p.copy()
    varied = p[P_RMS] != 0.0 or p[P_ASYM] != 0.0
    k = 1.0
    yz = np.empty(d + 1)
    yz1 = np.empty(d + 1)
    # LuGre's pre-sliding steps: while sigma0 |z| <= PRESLIDING F_c (the contact's F_c
    # where the slider is) the bristle is linear
    presliding = phi_pre.shape[2] == d + 1
    w_ring = 0.0                  # the fastest lightly damped mode (rad/s)
    for i in range(ring_w.size):
        w_ring = max(w_ring, ring_w[i])
    cf = np.empty(6)
    res = np.empty(6)
    comp = np.zeros(len(COMPOSITE_FIELDS))
    t = st[S_T]
    z = st[S_Z]
    force = st[S_F]
    delta = st[S_DELTA]
    mode = int(st[S_MODE])
    n_trace = int(st[S_TRACE_COUNT])
    t_last = st[S_T_LAST]
    fs_up = fs_dn = p[P_FS]
    hold_end = st[S_HOLD]
    # levels a step may grow by after an accepted one: one, except for a constant sliding
    # force (Coulomb, Karnopp without viscosity, no friction profile), where the force
    # hold is exact
    exact_hold = ((p[P_MODEL] == COULOMB or p[P_MODEL] == KARNOPP) and p[P_KV] == 0.0
                  and p[P_RMS] == 0.0)
    max_grow = 16 if exact_hold else (1 if p[P_MODEL] == LUGRE else SLIP_GROW)
    # the ideal laws with the same contact everywhere: slip reversals taken inside a step
    # (Karnopp's force switches where the relative velocity enters its band) when the
    # force's departure from linear either side of the crossing is within the error bounds
    # (it is not on an inclined axis's tight position bound: a vertical Stribeck axis was
    # -0.34 % off without this check)
    in_step = p[P_MODEL] != LUGRE and not varied
    band = p[P_DV] if p[P_MODEL] == KARNOPP else 0.0
    aligned = p[P_MODEL] == LUGRE
    # LuGre's sliding steps take their two half steps' solution (_extrapolate) unless a
    # mode has a damping ratio of 0.5 or more (ring_w 0; the FEM plant's static residual
    # is such a pseudo-mode)
    extrapolating = p[P_MODEL] == LUGRE
    for i in range(ring_w.size):
        if ring_w[i] == 0.0:
            extrapolating = False
    for ip in range(pieces.shape[0]):
        pc = pieces[ip]
        lad = piece_ladder[ip]
        finest = lad_levels[lad] - 1
        cap = lad_cap[lad]
        total = np.int64(1) << (lad_m[lad] + finest)
        h_unit = lad_h0[lad] / (np.int64(1) << finest)
        pos = np.int64(0)
        level = 0
        v_pos = np.int64(-1)
        goal = np.int64(-1)       # a predicted slip reversal's window, and the probe level
        probe = goal_level = 0
        v0 = dv0 = 0.0
        while pos < total:
            s0 = pos * h_unit
            if v_pos != pos:
                v0, dv0 = _voltage(pc, s0)
            if varied:
                if p[P_RMS] != 0.0:
                    k = 1.0 + p[P_RMS] * _profile_at(profile, p[P_X0], p[P_DX], y[ixs])
                if mode == MODE_STICK:
                    _contact(p, pk, k, 1.0 if force >= 0.0 else -1.0)
                elif mode == MODE_SMOOTH:
                    _contact(p, pk, k, 1.0 if _dot_v(c, y) >= 0.0 else -1.0)
                else:
                    _contact(p, pk, k, float(mode))
                fs_up = p[P_FS] * k * (1.0 + 0.5 * p[P_ASYM])
                fs_dn = p[P_FS] * k * (1.0 - 0.5 * p[P_ASYM])
            if level < cap:
                # long steps only while no free vibration could reverse the slip or
                # break the contact loose between two step ends
                ring_v, ring_a, ring_x = _ring_speed(y, v0, dv0, force, ring_w, ring_lag,
                                                     phi_c, b_v)
                if mode == MODE_STICK:
                    risky = m_s * ring_a > 0.5 * ((fs_up if force >= 0.0 else fs_dn)
                                                  - abs(force))
                else:
                    risky = ring_v > 0.25 * abs(_dot_v(c, y))
                    if mode == MODE_SMOOTH:
                        # in pre-sliding a vibration far below the bristle deflection
                        # stays linear; only one that can reverse gross sliding matters
                        risky = risky and ring_x > 0.05 * p[P_FC] / p[P_SIGMA0]
                if risky:
                    level = cap
            if goal > pos:
                # towards a predicted slip reversal: the longest step that stays short of it
                level = max(goal_level, finest - _log2_floor(goal - pos))
            elif goal == pos:
                level = max(level, probe)
                goal = np.int64(-1)
            span = np.int64(1) << (finest - level)
            # LuGre keeps its steps aligned to their length (its error control was
            # calibrated so); the hybrid laws step from anywhere on the grid
            while level < finest and (pos + span > total or (aligned and pos % span != 0)):
                level += 1
                span >>= 1
            h = span * h_unit
            v1, dv1 = _voltage(pc, (pos + span) * h_unit)
            u[0] = v0
            u[1] = h * dv0
            u[2] = v1
            u[3] = h * dv1
            err = 0.0
            reversed_here = False
            if mode == MODE_STICK:
                _propagate(phi_all[lad, level, 1], gv_all[lad, level, 1], y, u, y1)
                fa = _dot(fy, y1) + fv * v1 + f_g
                slips = fa > fs_up or -fa > fs_dn
                if slips and level < finest:
                    level += 1
                    cnt[C_REJECTED] += 1
                    continue
                for i in range(d):
                    y[i] = y1[i]
                # projection: the slider is the contact plus the stuck offset
                y[ixs] = _dot_q(xa_row, y) + delta
                y[ivs] = _dot_v(va_row, y)
                force = fa
                if slips:
                    cnt[C_BREAKAWAY] += 1
                    mode = 1 if fa > 0.0 else -1
                    _contact(p, pk, k, float(mode))
                    force = _slip_law(0.0, float(mode), pk)[0]
            elif presliding and abs(z) <= PRESLIDING * pk[P_FC] / p[P_SIGMA0] and \
                    _presliding_step(phi_pre[lad, level], gv_pre[lad, level], y, z, u, yz,
                                     yz1, PRESLIDING * pk[P_FC] / p[P_SIGMA0]):
                z = yz1[d]
                for i in range(d):
                    y[i] = yz1[i]
                force = _lugre_force(z, _dot_v(c, y), pk)
                hold_end = force
            else:
                sdir = float(mode) if mode != MODE_SMOOTH else 0.0
                f1, z1, fa, fb, ok = _slip_step(
                    phi_all[lad, level, 0], gv_all[lad, level, 0], gf_all[lad, level],
                    kk_all[lad, level], y, u, hold_end if mode == MODE_SMOOTH else force, z,
                    h, sdir, pk, c, y1, cnt, cf, res)
                if level < finest:
                    crossed = mode != MODE_SMOOTH and _crossed(y, y1, sdir, c, p)
                    dip = -1.0
                    if mode != MODE_SMOOTH:
                        vr0, vr1 = _dot_v(c, y), _dot_v(c, y1)
                        ar0 = _dot(acc_row, y) + acc_v * v0 + acc_f * fa + acc_g
                        ar1 = _dot(acc_row, y1) + acc_v * v1 + acc_f * fb + acc_g
                        if not crossed and sdir * vr0 > 0.0 and sdir * vr1 > 0.0:
                            dip = _hermite_dip(vr0, ar0, vr1, ar1, h, sdir)
                    if (crossed and in_step and w_ring * h <= IN_STEP_RING
                            and sdir * vr0 >= band):
                        # the reversal inside this step, where the step's (old-force)
                        # Hermite of v crosses zero, when the contact is pulled the new
                        # way well past F_s at both ends (it cannot stick there); the
                        # step's force hold then has the impulse and first moment of the
                        # force switching at the crossing (_switch_hold), which the
                        # slider's velocity and position see exactly
                        fe0 = _dot(fy, y) + fv * v0 + f_g
                        fe1 = _dot(fy, y1) + fv * v1 + f_g
                        snew = -sdir
                        if (snew * fe0 > IN_STEP_MARGIN * p[P_FS]
                                and snew * fe1 > IN_STEP_MARGIN * p[P_FS]):
                            # the crossing from the Hermite of the half it lies in (the
                            # exact half step under the same force gives v, a mid-step)
                            hm = 0.5 * h
                            vm = _half_input(pc, s0, h, v0, dv0, um)
                            _mid_state(phi_all[lad, level + 1, 0], gv_all[lad, level + 1, 0],
                                       gf_all[lad, level + 1], y, um, fa, fb, ym)
                            f_mid = 0.5 * (fa + fb)
                            vrm = _dot_v(c, ym)
                            arm = _dot(acc_row, ym) + acc_v * vm + acc_f * f_mid + acc_g
                            vb = sdir * band    # where the force switches (Karnopp:
                            if sdir * vrm > band:   # the edge of the stick band)
                                tau = hm * (1.0 + _crossing_fraction(vrm - vb, arm, vr1 - vb,
                                                                     ar1, hm))
                            else:
                                tau = hm * _crossing_fraction(vr0 - vb, ar0, vrm - vb, arm, hm)
                            kkl = kk_all[lad, level]
                            # the laws where the force switches (v = 0; Karnopp: the
                            # band's edge, which its viscous term sees)
                            f_old = _slip_law(vb, sdir, pk)[0]
                            f_new0 = _slip_law(vb, snew, pk)[0]
                            fa2, fb2, f_new, v_new, solved = _switch_hold(
                                fa, f_old, f_new0, tau, h, vr1 - kkl[0] * fa - kkl[1] * fb,
                                kkl, snew, pk)
                            # the linear force either side against the law mid-way (v
                            # from the step's Hermite before, linear after), as impulse
                            v_a = _hermite(vr0, h * ar0, vr1, h * ar1, 0.5 * tau / h)
                            dj = 0.6667 * (tau * abs(_slip_law(v_a, sdir, pk)[0]
                                                     - 0.5 * (fa + f_old))
                                           + (h - tau) * abs(_slip_law(0.5 * v_new, snew,
                                                                       pk)[0]
                                                             - 0.5 * (f_new0 + f_new)))
                            gfl = gf_all[lad, level]
                            for i in range(d):
                                ym[i] = y1[i] + gfl[i, 0] * (fa2 - fa) + gfl[i, 1] * (fb2 - fb)
                            # the step's Hermite of v must foresee the exact mid-step
                            # value (without a ringing mode nothing else bounds h here)
                            foresees = abs(vrm - _hermite(vr0, h * ar0, vr1, h * ar1, 0.5)) \
                                <= IN_STEP_HERMITE * (abs(vr0) + abs(vr1))
                            if foresees and sdir * _dot_v(c, ym) < band and max(
                                    dj / (m_s * tol[TOL_V]),
                                    0.5 * h * dj / (m_s * tol[TOL_X])) <= 1.0:
                                if not solved:
                                    cnt[C_SOLVER] += 1
                                for i in range(d):
                                    y[i] = ym[i]
                                mode = int(snew)
                                force = hold_end = f_new
                                cnt[C_REVERSAL] += 1
                                reversed_here = True
                    if not reversed_here and (crossed or dip > 0.0):
                        # go to just before the predicted crossing in few steps, then probe
                        # a window around it (a sixteenth of this step) to find it again
                        if crossed:
                            th = _crossing_fraction(vr0, ar0, vr1, ar1, h)
                        else:
                            # reversed and back within the step: the first crossing lies
                            # before the dip
                            th = _crossing_fraction(vr0, ar0, _hermite(
                                vr0, h * ar0, vr1, h * ar1, dip), 0.0, h * dip) * dip
                        # the Hermite's error falls as (w h)^4: a finer window on short steps
                        wl = min(level + (4 if w_ring * h > 0.5 else WINDOW_FINE), finest)
                        win = np.int64(1) << (finest - wl)
                        g = math.floor(th * (span // win) - 0.5)
                        goal = pos + max(0, g) * win
                        probe = min(wl - 1 if wl - 1 > level else wl, finest)
                        if goal == pos:
                            level = probe
                            goal = np.int64(-1)
                        else:
                            level += 1
                            goal_level = level
                        cnt[C_REJECTED] += 1
                        continue
                if reversed_here:
                    goal = np.int64(-1)
                elif level < finest:
                    _half_input(pc, s0, h, v0, dv0, um)
                    err = _step_error(phi_all[lad, level + 1, 0], gv_all[lad, level + 1, 0],
                                      gf_all[lad, level + 1], y, y1, um, fa, fb, z, h, sdir,
                                      pk, c, ym, cf, res, m_s, tol, comp)
                    if extrapolating and err <= EXTRAPOLATED_BOUND and _extrapolate(
                            gf_all[lad, level], kk_all[lad, level], y1, fa, fb, h, comp):
                        # y1 is now the two half steps' solution: its own error is far
                        # below the estimate of the step's (calibrated: see the constant)
                        fb = comp[X_FB]
                        z1 = comp[X_Z]
                        f1 = _lugre_force(z1, _dot_v(c, y1), pk)
                        err /= EXTRAPOLATED_BOUND
                    if err > 1.0 or (mode != MODE_SMOOTH and sdir * _dot_v(c, ym) <= (
                            -p[P_DV] if p[P_MODEL] == KARNOPP
                            and abs(_dot_v(c, y)) < p[P_DV] else 0.0)):
                        # (or the slip reversed at mid-step and back: two events unseen)
                        level += 1
                        goal = np.int64(-1)
                        cnt[C_REJECTED] += 1
                        continue
                else:
                    cnt[C_FLOOR] += 1
                if not ok:
                    cnt[C_SOLVER] += 1
                event = (not reversed_here and mode != MODE_SMOOTH
                         and _crossed(y, y1, sdir, c, p))
                crossing = event
                vs0 = _dot_v(c, y) - sdir * band if crossing else 0.0
                if not reversed_here:
                    for i in range(d):
                        y[i] = y1[i]
                    force, z, hold_end = f1, z1, fb
                if p[P_MODEL] == KARNOPP and abs(_dot_v(c, y)) < p[P_DV]:
                    event = True      # inside the band: stick as soon as the contact can
                if event:
                    goal = np.int64(-1)
                    fa = _dot(fy, y) + fv * v1 + f_g
                    if fa <= fs_up and -fa <= fs_dn:
                        vs1 = _dot_v(c, y) - sdir * band
                        if crossing and vs0 != vs1:
                            # the step slid on past the crossing (linear in this short
                            # step) to its end: from there on the contact carries F_a,
                            # not the sliding force; without this the projection below
                            # drops the relative momentum gained since, an error of
                            # the order of the step at every stick (0.4 % of the FEM
                            # plant's step at the 0.2 ns floor)
                            tau = h * min(max(vs0 / (vs0 - vs1), 0.0), 1.0)
                            dfs = fa - fb
                            dfa, dfb = _hold_of_moments(dfs * (h - tau),
                                                        0.5 * dfs * (h * h - tau * tau), h)
                            gfl = gf_all[lad, level]
                            for i in range(d):
                                y[i] += gfl[i, 0] * dfa + gfl[i, 1] * dfb
                        mode = MODE_STICK
                        cnt[C_STICK] += 1
                        y[ivs] = _dot_v(va_row, y)
                        delta = y[ixs] - _dot_q(xa_row, y)
                        force = fa
                    else:
                        # the contact cannot stick: it slides the way F_a pulls
                        new = 1 if fa > 0.0 else -1
                        if new != mode:
                            cnt[C_REVERSAL] += 1
                        mode = new
                        _contact(p, pk, k, float(mode))
                        force = _slip_law(_dot_v(c, y), float(mode), pk)[0]
            if y[ixs] < stops[0] or y[ixs] > stops[1]:
                mode, force, delta = _end_stop(y, mode, force, delta, ixs, ivs, xa_row, c,
                                               stops, pk)
                cnt[C_END_STOP] += 1
            pos += span
            v_pos, v0, dv0 = pos, v1, dv1
            cnt[C_ACCEPTED] += 1
            # longer steps while the error estimate allows (it grows about as h^3)
            grow = 0
            while (err < 0.1 and level > 0 and grow < max_grow and goal < 0
                   and not (aligned and pos % (span << 1) != 0)):
                level -= 1
                grow += 1
                err *= 8.0
            if trace.shape[0] > 0 and n_trace < trace.shape[0]:
                tn = t + pos * h_unit
                if tn - t_last >= trace_dt:
                    trace[n_trace, TR_T] = tn
                    trace[n_trace, TR_XS] = y[ixs]
                    trace[n_trace, TR_XA] = _dot_q(xa_row, y)
                    trace[n_trace, TR_V] = v1
                    trace[n_trace, TR_F] = force
                    trace[n_trace, TR_VREL] = _dot_v(c, y)
                    n_trace += 1
                    t_last = tn
        t += pc[PC_DURATION]
        out[ip, O_T] = t
        out[ip, O_XS] = y[ixs]
        out[ip, O_VS] = y[ivs]
        out[ip, O_XA] = _dot_q(xa_row, y)
        out[ip, O_VA] = _dot_v(va_row, y)
        out[ip, O_F] = force
        out[ip, O_MODE] = mode
        out[ip, O_V] = _voltage(pc, pc[PC_DURATION])[0]
    st[S_T] = t
    st[S_Z] = z
    st[S_F] = force
    st[S_DELTA] = delta
    st[S_MODE] = mode
    st[S_TRACE_COUNT] = n_trace
    st[S_T_LAST] = t_last
    st[S_HOLD] = hold_end
    return n_trace


# -------------------------------------------------------------------------------------------
# Python front
# -------------------------------------------------------------------------------------------
class Simulator:
    """A plant with a friction law and its integration state.

    ``advance(pieces)`` integrates through piece rows (see
    :mod:`inertial_slider_ros.physics.waveforms`) and returns one output row per piece
    (:data:`OUT_COLUMNS`). ``tolerance`` scales the local error bounds (smaller is tighter);
    ``max_step`` and ``min_step`` bound the ladder.
    """

    def __init__(self, plant, friction, tolerance=1.0, max_step=400e-6, min_step=2e-10,
                 end_stops=(-math.inf, math.inf), profile=None):
        """Set up matrices for ``plant`` (a ModalPlant) and ``friction`` (a Friction).

        ``end_stops`` = (lower, upper) limits of the slider's travel (m): the slider stops
        there (an inelastic stop), counted in the ``end_stop`` counter. ``profile`` (a
        :class:`~inertial_slider_ros.physics.profile.FrictionProfile`) makes the friction
        vary along the travel and with the sliding direction; the plant's
        ``gravity_force`` (an inclined axis) pulls the slider towards -x.
        """
        if not (np.isfinite(tolerance) and tolerance > 0.0):
            raise ValueError("tolerance must be a finite number > 0")
        if not (0.0 < min_step < max_step):
            raise ValueError("need 0 < min_step < max_step")
        lo, hi = (float(v) for v in end_stops)
        if math.isnan(lo) or math.isnan(hi) or not lo < 0.0 < hi:
            raise ValueError(f"end_stops {end_stops!r} must satisfy lower < 0 < upper")
        self.end_stops = np.array([lo, hi])
        self.plant, self.friction = plant, friction
        self.tolerance, self.max_step, self.min_step = tolerance, max_step, min_step
        self.profile = profile
        self.params = friction.params(plant.normal_force, profile)
        self._profile = profile.kernel_values()[1] if profile else np.zeros(4)
        gravity = float(getattr(plant, "gravity_force", 0.0))
        x_a, v_a, x_s, v_s, vrel = plant.rows()
        self._rows = (vrel, x_a, v_a)
        n = plant.n_modes
        self._ixs, self._ivs = 2 * n, 2 * n + 1
        self._fy, self._fv = plant.stick_force_rows()
        # Error bounds on the estimate of each sliding step (one step against two halves):
        # the slider's velocity 1e-5 m/s, calibrated against the Radau reference
        # (benchmarks/accuracy.py: about 0.05 % on the paper's step), and its position
        # 1e-12 m: at rest a looser bound (1e-10 m was tried) lets LuGre's bristles creep
        # numerically by ~2 nm/s, which closed-loop positioning at the nanometre sees.
        tol = {"x": 1e-12 * tolerance, "v": 1e-5 * tolerance}
        if gravity != 0.0:
            # an inclined axis: the contact carries the weight throughout, and after each
            # drop the slider slides back slowly under the ringing plate; there position
            # errors accumulate (1 % on a vertical LuGre axis at 1e-12 m). The tighter
            # bound keeps it to ~0.02 % against Radau (docs/realism_accuracy.txt), for
            # ~6x the steps (1e-2 instead: ~0.1-0.3 % for ~3x).
            tol["x"] *= INCLINED_POSITION_FACTOR
        self._tol = np.array([tol[name] for name in TOLERANCE_FIELDS])
        # free vibration of the lightly damped modes limits the step while sliding
        oscillatory = plant.zeta < 0.5
        self._ring_w = np.where(oscillatory, plant.omega, 0.0)
        self._ring_step = (2.0 * np.pi / plant.omega[oscillatory].max() / RING_STEPS
                           if oscillatory.any() else max_step)
        self._kernel_rows = (vrel, x_a, v_a, self._fy, float(self._fv), self._ixs, self._ivs,
                             self._ring_w, 2.0 * plant.zeta / plant.omega, plant.contact_gain,
                             plant.voltage_gain, gravity, gravity_inputs(plant)[2] * gravity,
                             self._acceleration_rows(gravity))
        self._ladders = {}
        self._ladder_keys = []
        self._stack = None
        self.counters = np.zeros(len(COUNTERS), dtype=np.int64)
        self.reset()

    def _acceleration_rows(self, gravity):
        """Rows (a_y, a_V, a_F, a_G) of the sliding relative acceleration.

        v' = a_y.y + a_V V + a_F F + a_G, a_G = -G / m_s the weight's pull along the axis
        (G = ``gravity``):

        v' = x_s'' - x_a'' = -(F + G) / m_s - sum phi_i (b_i V - w_i^2 q_i - 2 z_i w_i q_i'
        + phi_i F).
        """
        pl = self.plant
        n, phi = pl.n_modes, pl.contact_gain
        a_y = np.zeros(pl.state_size())
        a_y[:n] = phi * pl.omega ** 2
        a_y[n:2 * n] = phi * 2.0 * pl.zeta * pl.omega
        return (a_y, float(-np.dot(phi, pl.voltage_gain)),
                float(-1.0 / pl.slider_mass - np.dot(phi, phi)), -gravity / pl.slider_mass)

    # ladders are keyed by piece duration
    def _ladder_index(self, duration):
        key = float(duration)
        if key not in self._ladders:
            if not (np.isfinite(key) and key > 0.0):
                raise ValueError(f"piece duration {duration!r} must be finite and > 0")
            m = max(0, int(math.ceil(math.log2(key / self.max_step) - 1e-12)))
            h0 = key / 2.0 ** m
            levels = max(1, int(math.ceil(math.log2(h0 / self.min_step))) + 1)
            cap = min(levels - 1, max(0, int(math.ceil(math.log2(h0 / self._ring_step)))))
            pre = None
            if self.params[P_MODEL] == LUGRE:
                pre = (self.params[P_SIGMA0], self.params[P_SIGMA1] + self.params[P_KV])
            self._ladders[key] = (len(self._ladder_keys), m,
                                  Ladder(self.plant, h0, levels, presliding=pre), cap)
            self._ladder_keys.append(key)
            self._stack = None
        return self._ladders[key][0]

    def _stacked(self):
        if self._stack is None:
            entries = [self._ladders[k] for k in self._ladder_keys]
            lmax = max(e[2].levels for e in entries)
            d = self.plant.state_size()
            nl = len(entries)
            phi = np.zeros((nl, lmax, 2, d, d))
            gv = np.zeros((nl, lmax, 2, d, 5))    # voltage hold (4) and weight (1)
            gf = np.zeros((nl, lmax, d, 2))
            for i, (_, _, lad, _) in enumerate(entries):
                phi[i, :lad.levels] = lad.phi
                gv[i, :lad.levels, :, :, :4] = lad.gv
                gv[i, :lad.levels, :, :, 4] = lad.gg
                gf[i, :lad.levels] = lad.gf
            kk = np.zeros((nl, lmax, 2))
            _hold_gains(gf, self._rows[0], kk)
            dp = entries[0][2].phi_pre.shape[1]
            phi_pre = np.zeros((nl, lmax, dp, dp))
            gv_pre = np.zeros((nl, lmax, dp, 5))
            for i, (_, _, lad, _) in enumerate(entries):
                phi_pre[i, :lad.levels] = lad.phi_pre
                gv_pre[i, :lad.levels] = lad.gv_pre
            self._stack = (np.array([e[1] for e in entries], dtype=np.int64),
                           np.array([e[2].levels for e in entries], dtype=np.int64),
                           np.array([e[2].h0 for e in entries]),
                           np.array([e[3] for e in entries], dtype=np.int64), phi, gv, gf, kk,
                           phi_pre, gv_pre)
        return self._stack

    def reset(self):
        """Back to rest at zero: everything zero, stuck (ideal laws) or unloaded bristles."""
        self.y = np.zeros(self.plant.state_size())
        smooth = self.params[P_MODEL] == LUGRE
        start = {"t": 0.0, "z": 0.0, "F": 0.0, "delta": 0.0,
                 "mode": MODE_SMOOTH if smooth else MODE_STICK, "trace_count": 0.0,
                 "t_last": -np.inf, "F_hold": 0.0}
        self.state = np.array([start[name] for name in STATE_FIELDS])
        self.counters[:] = 0

    def export_state(self) -> dict:
        """The integration state as plain numbers (to save it and resume later)."""
        st = self.state
        return {"y": [float(v) for v in self.y], "z": float(st[S_Z]), "F": float(st[S_F]),
                "delta": float(st[S_DELTA]), "mode": int(st[S_MODE]),
                "F_hold": float(st[S_HOLD])}

    def import_state(self, saved):
        """Resume from :meth:`export_state`'s numbers (plant time starts again at 0).

        Raises ValueError with the reason if they do not fit this plant and friction law.
        """
        y = np.asarray(saved["y"], dtype=float)
        if y.shape != self.y.shape:
            raise ValueError(f"state has {y.size} plant coordinates, this plant "
                             f"{self.y.size}")
        values = np.array([saved["z"], saved["F"], saved["delta"], saved["mode"]], dtype=float)
        if not (np.all(np.isfinite(y)) and np.all(np.isfinite(values))):
            raise ValueError("state holds NaN or inf")
        mode = int(saved["mode"])
        smooth = self.params[P_MODEL] == LUGRE
        if (mode == MODE_SMOOTH) != smooth or mode not in (-1, MODE_STICK, 1, MODE_SMOOTH):
            raise ValueError(f"mode {mode} does not fit the {self.friction.model} law")
        self.reset()
        self.y[:] = y
        self.state[S_Z], self.state[S_F], self.state[S_DELTA] = values[:3]
        self.state[S_MODE] = mode
        # older saves lack the hold value: the force is the solver's first guess then
        self.state[S_HOLD] = float(saved.get("F_hold", values[1]))

    def counter(self, name) -> int:
        """One of the kernel's :data:`COUNTERS` since the last reset."""
        return int(self.counters[COUNTERS.index(name)])

    def counts(self) -> dict:
        """All counters by name."""
        return dict(zip(COUNTERS, (int(c) for c in self.counters)))

    @property
    def time(self) -> float:
        """Plant time (s)."""
        return float(self.state[S_T])

    @property
    def stuck(self) -> bool:
        """Whether the contact sticks now (for LuGre: |v| below the stick velocity)."""
        if self.state[S_MODE] == MODE_SMOOTH:
            return abs(float(self._rows[0] @ self.y)) < self.friction.stick_velocity
        return self.state[S_MODE] == MODE_STICK

    @property
    def at_end_stop(self) -> int:
        """+1 / -1 when the slider rests against the upper / lower end stop, else 0."""
        x = self.y[self._ixs]
        return 1 if x >= self.end_stops[1] else (-1 if x <= self.end_stops[0] else 0)

    def snapshot(self) -> dict:
        """The observable state: positions (m), velocities (m/s), friction force (N)."""
        vrel, x_a, v_a = self._rows
        return {"t": self.time, "x_s": float(self.y[self._ixs]),
                "v_s": float(self.y[self._ivs]), "x_a": float(x_a @ self.y),
                "v_a": float(v_a @ self.y), "F": float(self.state[S_F]), "stuck": self.stuck,
                "end_stop": self.at_end_stop}

    def prepare(self, pieces):
        """Build the step matrices for these pieces' durations (otherwise done lazily)."""
        for duration in np.unique(np.asarray(pieces, dtype=float)[:, 0]):
            self._ladder_index(duration)
        self._stacked()

    def advance(self, pieces, trace_capacity=0, trace_dt=0.0):
        """Integrate through ``pieces`` (rows of 7). Returns (out rows, trace rows)."""
        pieces = np.ascontiguousarray(pieces, dtype=float)
        if pieces.ndim != 2 or pieces.shape[1] != 7:
            raise ValueError("pieces must be an array of shape (n, 7)")
        if not np.all(np.isfinite(pieces)):
            raise ValueError("pieces must be finite")
        durations, inverse = np.unique(pieces[:, 0], return_inverse=True)
        lookup = np.array([self._ladder_index(dur) for dur in durations], dtype=np.int64)
        idx = lookup[inverse.ravel()]
        out = np.zeros((pieces.shape[0], len(OUT_COLUMNS)))
        trace = np.zeros((int(trace_capacity), len(TRACE_COLUMNS)))
        self.state[S_TRACE_COUNT] = 0.0
        n = _run(self.y, self.state, self.counters, pieces, idx, self._stacked(),
                 self._kernel_rows, self.params, self._profile,
                 float(self.plant.slider_mass), self._tol,
                 self.end_stops, out, trace, float(trace_dt))
        return out, trace[:n]
