# mypy: disable-error-code="untyped-decorator,no-any-return"
"""Compiled right-hand side and batched integrator of the nonlinear drive.

The equations are documented in :mod:`ehsd.compute.nonlinear`; this module holds the
numba code only: the right-hand side :func:`rhs` of one design (also called from Python
by the scipy reference), and :func:`integrate`, an adaptive Dormand–Prince 5(4) scheme
run in parallel over designs, that follows every figure of the response on the fly
(band crossings, extrema and peaks located on the step's cubic Hermite interpolant);
:func:`integrate_rosenbrock` is the same with the linearly implicit, L-stable Rodas4,
whose step the spool's fast mode does not limit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ehsd.compute.jit import njit

__all__ = ["CAVITATION_BAND", "N_F", "N_P", "integrate", "integrate_rosenbrock", "orifice", "rhs"]

# ------------------------------------------------------------------ parameter slots
P_PS, P_PT, P_PATM, P_BETA = 0, 1, 2, 3
P_KV, P_DPLAM, P_KC, P_IN, P_IMAX, P_XMAX, P_T2A, P_T1A, P_TCW = 4, 5, 6, 7, 8, 9, 10, 11, 12
P_AA, P_AB, P_L, P_VDA, P_VDB, P_CIP, P_CEP, P_KSTOP = 13, 14, 15, 16, 17, 18, 19, 20
P_M, P_B, P_FC, P_FS, P_VS, P_VREG, P_FL = 21, 22, 23, 24, 25, 26, 27
P_KFB, P_KEB, P_E0, P_Y0, P_DU, P_LIMIT, P_E = 28, 29, 30, 31, 32, 33, 34
N_P = 35

# ------------------------------------------------------------------ figure slots
F_TS, F_OVER, F_BACK, F_T10, F_T90, F_IPEAK, F_ICMD, F_TSAT = 0, 1, 2, 3, 4, 5, 6, 7
F_QPEAK, F_VPEAK, F_PMIN, F_PMAX, F_YEND, F_STEPS, F_CAV, F_FAIL = 8, 9, 10, 11, 12, 13, 14, 15
F_DCMD = 16
N_F = 17

#: Absolute pressure below which the oil is taken to cavitate, as a fraction of p_atm.
CAVITATION_BAND = 0.1


@njit(cache=True, inline="always")
def orifice(dp: float, lam: float) -> float:
    """The land's law: sign(dp) sqrt|dp| above ``lam``, a C1 cubic below it."""
    if dp >= lam:
        return math.sqrt(dp)
    if dp <= -lam:
        return -math.sqrt(-dp)
    u = dp / lam
    return math.sqrt(lam) * (5.0 * u - u * u * u) * 0.25


@njit(cache=True, inline="always")
def _stiffness(p_gauge: float, patm: float, beta: float) -> float:
    """Bulk modulus, softened to 0 as the absolute pressure falls to 0 (cavitation)."""
    band = CAVITATION_BAND * patm
    pa = p_gauge + patm
    if pa >= band:
        return beta
    if pa <= 0.0:
        return 1e-6 * beta
    u = pa / band
    return max(beta * u * (2.0 - u), 1e-6 * beta)


@njit(cache=True, inline="always")
def _load(t: float, lt: np.ndarray, lf: np.ndarray, left: bool) -> float:
    """Change of the load force at time t: 0 before the table, piecewise linear in it,
    its last value after it; at a repeated time (a step) the value after the step, or
    with ``left`` the value before it (the stages inside an integration step)."""
    k = lt.size
    if k == 0:
        return 0.0
    if t < lt[0] or (left and t <= lt[0]):
        return 0.0
    if t > lt[k - 1] or (not left and t >= lt[k - 1]):
        return lf[k - 1]
    j = 0
    while j + 1 < k and (lt[j + 1] < t or (not left and lt[j + 1] <= t)):
        j += 1
    dt = lt[j + 1] - lt[j]
    if dt <= 0.0:
        return lf[j + 1]
    return lf[j] + (lf[j + 1] - lf[j]) * (t - lt[j]) / dt


@njit(cache=True)
def rhs(
    t: float,
    z: np.ndarray,
    P: np.ndarray,
    LA: np.ndarray,
    LB: np.ndarray,
    LC: np.ndarray,
    LD: float,
    FA: np.ndarray,
    FB: np.ndarray,
    FC: np.ndarray,
    FD: float,
    fsig: int,
    lt: np.ndarray,
    lf: np.ndarray,
    left: bool,
    dz: np.ndarray,
    aux: np.ndarray,
) -> None:
    """d/dt of the state ``z = (link, i, x, w, p_A, p_B, v, y, feedback)`` into ``dz``;
    ``aux`` gets (commanded current, limited current, q_A, q_B, acceleration)."""
    m = LA.shape[0]
    mf = FA.shape[0]
    i = z[m]
    x = z[m + 1]
    w = z[m + 2]
    pA = z[m + 3]
    pB = z[m + 4]
    v = z[m + 5]
    y = z[m + 6]
    # mechanics first: the acceleration is a feedback signal and needs no current
    AA, AB, L = P[P_AA], P[P_AB], P[P_L]
    fr = P[P_B] * v
    if P[P_FC] > 0.0 or P[P_FS] > 0.0:
        vs = v / P[P_VS]
        fr += (P[P_FC] + (P[P_FS] - P[P_FC]) * math.exp(-vs * vs)) * math.tanh(v / P[P_VREG])
    c_stop = 2.0 * math.sqrt(P[P_KSTOP] * P[P_M])
    f_stop = 0.0
    if y < 0.0:
        f_stop = max(0.0, -P[P_KSTOP] * y - c_stop * v)
    elif y > L:
        f_stop = -max(0.0, P[P_KSTOP] * (y - L) + c_stop * v)
    acc = (AA * pA - AB * pB - fr - P[P_FL] - _load(t, lt, lf, left) + f_stop) / P[P_M]
    # the loop: error, feedback, link, current
    sig = v if fsig == 1 else acc
    uf = 0.0
    if fsig > 0:
        uf = FD * sig
        for j in range(mf):
            uf += FC[j] * z[m + 7 + j]
    e = P[P_E0] + P[P_DU] - P[P_KFB] * (y - P[P_Y0]) - uf
    u = LD * e - P[P_E] * P[P_KFB] * v  # E de/dt: the step's impulse is handled at t = 0
    for j in range(m):
        u += LC[j] * z[j]
    i_cmd = P[P_KEB] * u
    i_lim = i_cmd
    if P[P_LIMIT] > 0.0:
        i_lim = min(max(i_cmd, -P[P_IMAX]), P[P_IMAX])
    dz[m] = (i_lim - i) / P[P_TCW]
    # spool with its stop
    T2, T1, xm = P[P_T2A], P[P_T1A], P[P_XMAX]
    dx = w / T2
    dw = (i / P[P_IN] - x - T1 * w / T2) / T2
    if (x >= xm and w >= 0.0 and dw > 0.0) or (x <= -xm and w <= 0.0 and dw < 0.0):
        dx = 0.0
        dw = -w / T2
    dz[m + 1] = dx
    dz[m + 2] = dw
    # valve: four lands, critical centre, laminar null leakage
    xv = min(max(x, -xm), xm)
    K, lam = P[P_KV], P[P_DPLAM]
    ps, pt = P[P_PS], P[P_PT]
    if xv >= 0.0:
        qA = K * xv * orifice(ps - pA, lam)
        qB = -K * xv * orifice(pB - pt, lam)
    else:
        qA = K * xv * orifice(pA - pt, lam)
        qB = -K * xv * orifice(ps - pB, lam)
    qA += P[P_KC] * (ps + pt - 2.0 * pA)
    qB += P[P_KC] * (ps + pt - 2.0 * pB)
    # chambers
    VA = max(P[P_VDA] + AA * y, 1e-3 * P[P_VDA])
    VB = max(P[P_VDB] + AB * (L - y), 1e-3 * P[P_VDB])
    leak = P[P_CIP] * (pA - pB)
    dz[m + 3] = _stiffness(pA, P[P_PATM], P[P_BETA]) / VA * (qA - AA * v - leak - P[P_CEP] * pA)
    dz[m + 4] = _stiffness(pB, P[P_PATM], P[P_BETA]) / VB * (qB + AB * v + leak - P[P_CEP] * pB)
    dz[m + 5] = acc
    dz[m + 6] = v
    for j in range(m):
        s = LB[j] * e
        for k in range(m):
            s += LA[j, k] * z[k]
        dz[j] = s
    for j in range(mf):
        s = FB[j] * sig
        for k in range(mf):
            s += FA[j, k] * z[m + 7 + k]
        dz[m + 7 + j] = s
    aux[0] = i_cmd
    aux[1] = i_lim
    aux[2] = qA
    aux[3] = qB
    aux[4] = acc


# Dormand–Prince 5(4) tableau
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_A = np.array(
    [
        [0, 0, 0, 0, 0, 0],
        [1 / 5, 0, 0, 0, 0, 0],
        [3 / 40, 9 / 40, 0, 0, 0, 0],
        [44 / 45, -56 / 15, 32 / 9, 0, 0, 0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0],
        [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
    ]
)
_E = np.array([71 / 57600, 0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])


@njit(cache=True, inline="always")
def _hermite(y0: float, f0: float, y1: float, f1: float, h: float, th: float) -> float:
    """Cubic Hermite interpolant between (y0, f0) and (y1, f1) over h at fraction th."""
    t2 = th * th
    t3 = t2 * th
    return (
        (2 * t3 - 3 * t2 + 1) * y0
        + (t3 - 2 * t2 + th) * h * f0
        + (-2 * t3 + 3 * t2) * y1
        + (t3 - t2) * h * f1
    )


@njit(cache=True, inline="always")
def _hermite_slope(y0: float, f0: float, y1: float, f1: float, h: float, th: float) -> float:
    t2 = th * th
    return (
        (6 * t2 - 6 * th) * y0
        + (3 * t2 - 4 * th + 1) * h * f0
        + (-6 * t2 + 6 * th) * y1
        + (3 * t2 - 2 * th) * h * f1
    ) / h


@njit(cache=True)
def _cross(y0: float, f0: float, y1: float, f1: float, h: float, level: float) -> float:
    """Fraction of the step where the Hermite interpolant crosses ``level`` (bisection;
    its ends are on opposite sides)."""
    lo, hi = 0.0, 1.0
    g0 = y0 - level
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        g = _hermite(y0, f0, y1, f1, h, mid) - level
        if (g > 0.0) == (g0 > 0.0):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@njit(cache=True)
def _extremum(y0: float, f0: float, y1: float, f1: float, h: float) -> float:
    """Value of the interpolant at its extremum in the step (its slope changes sign)."""
    lo, hi = 0.0, 1.0
    s0 = f0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        s = _hermite_slope(y0, f0, y1, f1, h, mid)
        if (s > 0.0) == (s0 > 0.0):
            lo = mid
        else:
            hi = mid
    return _hermite(y0, f0, y1, f1, h, 0.5 * (lo + hi))


# ------------------------------------------------------------------ figures, step by step
# the state of the figures while a response is integrated (one float array per design)
TR_TIN, TR_INSIDE, TR_T10, TR_T90, TR_SMAX, TR_BACK, TR_IPEAK, TR_ICMD = 0, 1, 2, 3, 4, 5, 6, 7
TR_DCMD, TR_TSAT, TR_SAT0, TR_QPEAK, TR_VPEAK, TR_PMIN, TR_PMAX, TR_KOUT = (
    8,
    9,
    10,
    11,
    12,
    13,
    14,
    15,
)
TR_IREST = 16
TR_N = 17


@njit(cache=True, inline="always")
def _project_stop(z: np.ndarray, ix: int, iw: int, xm: float) -> bool:
    """Hold the spool at its stop after a step that passed it (its velocity outwards set to
    0); True if it moved the state."""
    if z[ix] > xm:
        z[ix] = xm
        z[iw] = min(z[iw], 0.0)
        return True
    if z[ix] < -xm:
        z[ix] = -xm
        z[iw] = max(z[iw], 0.0)
        return True
    return False


@njit(cache=True, inline="always")
def _next_stop(t: float, t_end: float, lt: np.ndarray, jb: int) -> tuple[float, int]:
    """The time no step may cross (the next breakpoint of the load, else ``t_end``) and the
    index of that breakpoint."""
    while jb < lt.size and lt[jb] <= t:
        jb += 1
    if jb < lt.size and lt[jb] < t_end:
        return lt[jb], jb
    return t_end, jb


@njit(cache=True)
def _track_start(
    tr: np.ndarray,
    z: np.ndarray,
    aux: np.ndarray,
    P: np.ndarray,
    m: int,
    y_ss: float,
    band: float,
    out_t: np.ndarray,
    out_z: np.ndarray,
    store: bool,
) -> None:
    """The figures at t = 0 (and the output samples at 0)."""
    iy, iv, ii, ix = m + 6, m + 5, m, m + 1
    ipA, ipB = m + 3, m + 4
    amp = abs(y_ss - P[P_Y0])
    tr[TR_TIN] = 0.0  # last entry into the band
    tr[TR_INSIDE] = 1.0 if abs(z[iy] - y_ss) <= band * amp else 0.0
    tr[TR_T10] = -1.0
    tr[TR_T90] = -1.0
    tr[TR_SMAX] = 0.0  # running maximum of the signed displacement
    tr[TR_BACK] = 0.0
    tr[TR_IPEAK] = abs(z[ii])
    tr[TR_ICMD] = abs(aux[0])
    tr[TR_IREST] = P[P_IN] * z[ix]  # the command that held the spool before the step
    tr[TR_DCMD] = abs(aux[0] - tr[TR_IREST])
    tr[TR_TSAT] = 0.0
    tr[TR_SAT0] = 1.0 if (P[P_LIMIT] > 0 and abs(aux[0]) > P[P_IMAX]) else 0.0
    tr[TR_QPEAK] = max(abs(aux[2]), abs(aux[3]))
    tr[TR_VPEAK] = abs(z[iv])
    tr[TR_PMIN] = min(z[ipA], z[ipB])
    tr[TR_PMAX] = max(z[ipA], z[ipB])
    k_out = 0
    if store:
        while k_out < out_t.size and out_t[k_out] <= 0.0:
            for j in range(z.size):
                out_z[k_out, j] = z[j]
            k_out += 1
    tr[TR_KOUT] = k_out


@njit(cache=True)
def _track_step(
    tr: np.ndarray,
    t: float,
    hh: float,
    t1: float,
    z: np.ndarray,
    f0: np.ndarray,
    znew: np.ndarray,
    f1: np.ndarray,
    aux1: np.ndarray,
    P: np.ndarray,
    m: int,
    y_ss: float,
    band: float,
    out_t: np.ndarray,
    out_z: np.ndarray,
    store: bool,
) -> None:
    """The figures after an accepted step from (t, z, f0) to (t1, znew, f1): events on the
    step's cubic Hermite interpolant, peaks at its ends, and the output samples in it."""
    n = z.size
    iy, iv, ii, ix = m + 6, m + 5, m, m + 1
    ipA, ipB = m + 3, m + 4
    dy_ref = y_ss - P[P_Y0]
    sgn = 1.0 if dy_ref >= 0.0 else -1.0
    tol_band = band * abs(dy_ref)
    y0, fy0, y1, fy1 = z[iy], z[iv], znew[iy], znew[iv]
    # settling: the last entry into the band
    e0, e1 = y0 - y_ss, y1 - y_ss
    now_in = abs(e1) <= tol_band
    inside = tr[TR_INSIDE] > 0.0
    if now_in and not inside:
        lev = y_ss + (tol_band if e1 > 0.0 or (e1 == 0.0 and e0 > 0) else -tol_band)
        if (y0 - lev) * (y1 - lev) <= 0.0:
            tr[TR_TIN] = t + _cross(y0, fy0, y1, fy1, hh, lev) * hh
        else:
            tr[TR_TIN] = t1
    elif not now_in and inside:
        tr[TR_TIN] = -1.0  # left the band again
    tr[TR_INSIDE] = 1.0 if now_in else 0.0
    # rise: first crossings of 10 % and 90 % of the step
    for slot, frac in ((TR_T10, 0.1), (TR_T90, 0.9)):
        lev = P[P_Y0] + frac * dy_ref
        if tr[slot] < 0.0 and sgn * (y1 - lev) >= 0.0 and sgn * (y0 - lev) < 0.0:
            tr[slot] = t + _cross(y0, fy0, y1, fy1, hh, lev) * hh
    # extrema of the signed displacement: overshoot and back travel
    s0 = sgn * (y0 - P[P_Y0])
    s1 = sgn * (y1 - P[P_Y0])
    if sgn * fy0 > 0.0 and sgn * fy1 < 0.0:  # a maximum in the step
        s_ext = sgn * (_extremum(y0, fy0, y1, fy1, hh) - P[P_Y0])
        tr[TR_SMAX] = max(tr[TR_SMAX], s_ext)
    elif sgn * fy0 < 0.0 and sgn * fy1 > 0.0:  # a minimum
        s_ext = sgn * (_extremum(y0, fy0, y1, fy1, hh) - P[P_Y0])
        tr[TR_BACK] = max(tr[TR_BACK], tr[TR_SMAX] - s_ext)
    tr[TR_SMAX] = max(tr[TR_SMAX], s0, s1)
    tr[TR_BACK] = max(tr[TR_BACK], tr[TR_SMAX] - s1)
    # peaks
    tr[TR_IPEAK] = max(tr[TR_IPEAK], abs(znew[ii]))
    tr[TR_ICMD] = max(tr[TR_ICMD], abs(aux1[0]))
    tr[TR_DCMD] = max(tr[TR_DCMD], abs(aux1[0] - tr[TR_IREST]))
    if P[P_LIMIT] > 0:
        sat0 = tr[TR_SAT0] > 0.0
        sat1 = abs(aux1[0]) > P[P_IMAX]
        if sat0 and sat1:
            tr[TR_TSAT] += hh
        elif sat0 or sat1:
            tr[TR_TSAT] += 0.5 * hh
        tr[TR_SAT0] = 1.0 if sat1 else 0.0
    tr[TR_QPEAK] = max(tr[TR_QPEAK], abs(aux1[2]), abs(aux1[3]))
    tr[TR_VPEAK] = max(tr[TR_VPEAK], abs(znew[iv]))
    tr[TR_PMIN] = min(tr[TR_PMIN], znew[ipA], znew[ipB])
    tr[TR_PMAX] = max(tr[TR_PMAX], znew[ipA], znew[ipB])
    # dense output
    if store:
        k_out = int(tr[TR_KOUT])
        while k_out < out_t.size and out_t[k_out] <= t1:
            th = (out_t[k_out] - t) / hh if hh > 0 else 1.0
            for j in range(n):
                out_z[k_out, j] = _hermite(z[j], f0[j], znew[j], f1[j], hh, th)
            # the interpolant may pass the stop between two steps; the spool does not
            out_z[k_out, ix] = min(max(out_z[k_out, ix], -P[P_XMAX]), P[P_XMAX])
            k_out += 1
        tr[TR_KOUT] = k_out


@njit(cache=True)
def _track_end(
    tr: np.ndarray,
    z: np.ndarray,
    P: np.ndarray,
    m: int,
    y_ss: float,
    steps: int,
    fail: float,
    out_t: np.ndarray,
    out_z: np.ndarray,
    store: bool,
    fig: np.ndarray,
) -> None:
    """The figures at the end of the response (and the output samples after it)."""
    if store:
        k_out = int(tr[TR_KOUT])
        while k_out < out_t.size:
            for j in range(z.size):
                out_z[k_out, j] = z[j]
            k_out += 1
    amp = abs(y_ss - P[P_Y0])
    inside = tr[TR_INSIDE] > 0.0
    fig[F_TS] = tr[TR_TIN] if (inside and tr[TR_TIN] >= 0.0) else np.nan
    fig[F_OVER] = max(0.0, tr[TR_SMAX] - amp) / amp * 100.0 if amp > 0 else 0.0
    fig[F_BACK] = tr[TR_BACK]
    fig[F_T10] = tr[TR_T10]
    fig[F_T90] = tr[TR_T90]
    fig[F_IPEAK] = tr[TR_IPEAK]
    fig[F_ICMD] = tr[TR_ICMD]
    fig[F_DCMD] = tr[TR_DCMD]
    fig[F_TSAT] = tr[TR_TSAT]
    fig[F_QPEAK] = tr[TR_QPEAK]
    fig[F_VPEAK] = tr[TR_VPEAK]
    fig[F_PMIN] = tr[TR_PMIN]
    fig[F_PMAX] = tr[TR_PMAX]
    fig[F_YEND] = z[m + 6]
    fig[F_STEPS] = steps
    fig[F_CAV] = 1.0 if tr[TR_PMIN] + P[P_PATM] < CAVITATION_BAND * P[P_PATM] else 0.0
    fig[F_FAIL] = fail


@njit(cache=True)
def _one(
    P: np.ndarray,
    LA: np.ndarray,
    LB: np.ndarray,
    LC: np.ndarray,
    LD: float,
    FA: np.ndarray,
    FB: np.ndarray,
    FC: np.ndarray,
    FD: float,
    fsig: int,
    z0: np.ndarray,
    scale: np.ndarray,
    y_ss: float,
    band: float,
    t_end: float,
    rtol: float,
    lt: np.ndarray,
    lf: np.ndarray,
    out_t: np.ndarray,
    out_z: np.ndarray,
    store: bool,
    fig: np.ndarray,
    max_steps: int,
) -> None:
    n = z0.size
    m = LA.shape[0]
    ix, iw = m + 1, m + 2
    z = z0.copy()
    K = np.empty((7, n))
    aux = np.empty(5)
    aux1 = np.empty(5)
    zt = np.empty(n)
    znew = np.empty(n)
    rhs(0.0, z, P, LA, LB, LC, LD, FA, FB, FC, FD, fsig, lt, lf, False, K[0], aux)
    tr = np.empty(TR_N)
    _track_start(tr, z, aux, P, m, y_ss, band, out_t, out_z, store)
    # the time grid: breakpoints of the load, and the output samples
    h = min(1e-5, t_end / 100.0)
    # an initial step from the scales: a fraction of the fastest time constant
    tau = min(P[P_T2A], P[P_TCW])
    h = min(tau * 0.05, t_end)
    t = 0.0
    jb = 0
    steps = 0
    fail = 0.0
    while t < t_end:
        if steps >= max_steps:
            fail = 1.0
            break
        # do not step across a breakpoint of the load
        t_stop, jb = _next_stop(t, t_end, lt, jb)
        hh = min(h, t_stop - t)
        last = hh >= t_stop - t
        for s in range(1, 7):
            for j in range(n):
                acc = z[j]
                for r in range(s):
                    acc += hh * _A[s, r] * K[r, j]
                zt[j] = acc
            if s == 6:
                for j in range(n):
                    znew[j] = zt[j]
            rhs(
                t + _C[s] * hh,
                zt,
                P,
                LA,
                LB,
                LC,
                LD,
                FA,
                FB,
                FC,
                FD,
                fsig,
                lt,
                lf,
                True,
                K[s],
                aux1,
            )
        err = 0.0
        for j in range(n):
            e = 0.0
            for r in range(7):
                e += _E[r] * K[r, j]
            sc = scale[j] + rtol * max(abs(z[j]), abs(znew[j]))
            q = hh * e / sc
            err += q * q
        err = math.sqrt(err / n)
        steps += 1
        if err > 1.0 and hh > 1e-14 * max(t_end, 1.0):
            h = hh * max(0.2, 0.9 * err**-0.2)
            continue
        # accepted: the spool's stop is a constraint on the state
        moved = _project_stop(znew, ix, iw, P[P_XMAX])
        t1 = t + hh if not last else t_stop
        if moved or (last and t_stop < t_end):  # the derivative after the stop or the load step
            rhs(t1, znew, P, LA, LB, LC, LD, FA, FB, FC, FD, fsig, lt, lf, False, K[6], aux1)
        _track_step(tr, t, hh, t1, z, K[0], znew, K[6], aux1, P, m, y_ss, band, out_t, out_z, store)
        t = t1
        for j in range(n):
            z[j] = znew[j]
            K[0, j] = K[6, j]
        fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err**-0.2))
        h = hh * fac if not last else max(h, hh)
    _track_end(tr, z, P, m, y_ss, steps, fail, out_t, out_z, store, fig)


@njit(parallel=True, cache=True)
def integrate(
    P: np.ndarray,
    LA: np.ndarray,
    LB: np.ndarray,
    LC: np.ndarray,
    LD: np.ndarray,
    FA: np.ndarray,
    FB: np.ndarray,
    FC: np.ndarray,
    FD: np.ndarray,
    fsig: int,
    z0: np.ndarray,
    scale: np.ndarray,
    y_ss: np.ndarray,
    band: float,
    t_end: np.ndarray,
    rtol: float,
    lt: np.ndarray,
    lf: np.ndarray,
    out_t: np.ndarray,
    out_z: np.ndarray,
    figs: np.ndarray,
    max_steps: int,
) -> None:
    """Integrate N designs; ``out_z`` (N, K, n) is filled when it has N rows (else it
    has 0 rows and only the figures ``figs`` (N, N_F) are computed)."""
    N = P.shape[0]
    store = out_z.shape[0] == N and out_t.size > 0
    for d in prange(N):
        oz = out_z[d] if store else out_z[0]
        _one(
            P[d],
            LA[d],
            LB[d],
            LC[d],
            LD[d],
            FA[d],
            FB[d],
            FC[d],
            FD[d],
            fsig,
            z0[d],
            scale[d],
            y_ss[d],
            band,
            t_end[d],
            rtol,
            lt,
            lf,
            out_t,
            oz,
            store,
            figs[d],
            max_steps,
        )


# ------------------------------------------------------------------ Rosenbrock (Rodas4)
# Rodas4 (Hairer & Wanner, Solving ODEs II, 2nd ed., Springer 1996, sec. IV.7): a
# stiffly accurate, L-stable Rosenbrock method of order 4 with 6 stages and an embedded
# order-3 solution.  Coefficients in the transformed form of KPP's Rosenbrock integrator
# (A. Sandu, the Kinetic PreProcessor; e.g. lanl/palm_lanl,
# trunk/UTIL/chemistry/gasphase_preproc/kpp4palm/templates/rosenbrock_vec.f90, ``Rodas4``):
#   (I/(h g) - J) U_i = f(t + alpha_i h, z + sum_j a_ij U_j) + sum_j c_ij/h U_j
#                       + h gamma_i df/dt,
#   z_new = z + sum_i m_i U_i,   error = sum_i e_i U_i (= U_6).
_RG = 0.25
_RALPHA = np.array([0.0, 0.386, 0.210, 0.630, 1.0, 1.0])
_RGAMMA = np.array([0.25, -0.1043, 0.1035, -0.3620000000000023e-01, 0.0, 0.0])
_RA = np.zeros((6, 6))
_RA[1, 0] = 0.1544000000000000e01
_RA[2, 0] = 0.9466785280815826e00
_RA[2, 1] = 0.2557011698983284e00
_RA[3, 0] = 0.3314825187068521e01
_RA[3, 1] = 0.2896124015972201e01
_RA[3, 2] = 0.9986419139977817e00
_RA[4, 0] = 0.1221224509226641e01
_RA[4, 1] = 0.6019134481288629e01
_RA[4, 2] = 0.1253708332932087e02
_RA[4, 3] = -0.6878860361058950e00
_RA[5, :4] = _RA[4, :4]
_RA[5, 4] = 1.0
_RC = np.zeros((6, 6))
_RC[1, 0] = -0.5668800000000000e01
_RC[2, 0] = -0.2430093356833875e01
_RC[2, 1] = -0.2063599157091915e00
_RC[3, 0] = -0.1073529058151375e00
_RC[3, 1] = -0.9594562251023355e01
_RC[3, 2] = -0.2047028614809616e02
_RC[4, 0] = 0.7496443313967647e01
_RC[4, 1] = -0.1024680431464352e02
_RC[4, 2] = -0.3399990352819905e02
_RC[4, 3] = 0.1170890893206160e02
_RC[5, 0] = 0.8083246795921522e01
_RC[5, 1] = -0.7981132988064893e01
_RC[5, 2] = -0.3152159432874371e02
_RC[5, 3] = 0.1631930543123136e02
_RC[5, 4] = -0.6058818238834054e01
_RM = np.array([_RA[4, 0], _RA[4, 1], _RA[4, 2], _RA[4, 3], 1.0, 1.0])


@njit(cache=True)
def _lu_factor(M: np.ndarray, piv: np.ndarray) -> bool:
    """In place LU of the small dense M with partial pivoting (rows swapped, ``piv``
    records them); False if a pivot is 0."""
    n = M.shape[0]
    for c in range(n):
        p = c
        best = abs(M[c, c])
        for r in range(c + 1, n):
            if abs(M[r, c]) > best:
                best = abs(M[r, c])
                p = r
        piv[c] = p
        if best == 0.0 or not math.isfinite(best):
            return False
        if p != c:
            for j in range(n):
                M[c, j], M[p, j] = M[p, j], M[c, j]
        inv = 1.0 / M[c, c]
        for r in range(c + 1, n):
            f = M[r, c] * inv
            M[r, c] = f
            if f != 0.0:
                for j in range(c + 1, n):
                    M[r, j] -= f * M[c, j]
    return True


@njit(cache=True)
def _lu_apply(M: np.ndarray, piv: np.ndarray, b: np.ndarray) -> None:
    """Solve in place with the factors of :func:`_lu_factor`."""
    n = M.shape[0]
    for c in range(n):
        p = piv[c]
        if p != c:
            b[c], b[p] = b[p], b[c]
    for r in range(1, n):
        s = b[r]
        for k in range(r):
            s -= M[r, k] * b[k]
        b[r] = s
    for r in range(n - 1, -1, -1):
        s = b[r]
        for k in range(r + 1, n):
            s -= M[r, k] * b[k]
        b[r] = s / M[r, r]


@njit(cache=True, inline="always")
def _orifice_slope(dp: float, lam: float) -> float:
    """d/d(dp) of :func:`orifice`."""
    if dp >= lam:
        return 0.5 / math.sqrt(dp)
    if dp <= -lam:
        return 0.5 / math.sqrt(-dp)
    u = dp / lam
    return math.sqrt(lam) * (5.0 - 3.0 * u * u) * 0.25 / lam


@njit(cache=True, inline="always")
def _stiffness_slope(p_gauge: float, patm: float, beta: float) -> float:
    """d/dp of :func:`_stiffness`."""
    band = CAVITATION_BAND * patm
    pa = p_gauge + patm
    if pa >= band or pa <= 0.0:
        return 0.0
    u = pa / band
    if beta * u * (2.0 - u) <= 1e-6 * beta:
        return 0.0
    return beta * (2.0 - 2.0 * u) / band


@njit(cache=True)
def _jacobian(
    z: np.ndarray,
    P: np.ndarray,
    LA: np.ndarray,
    LB: np.ndarray,
    LC: np.ndarray,
    LD: float,
    FA: np.ndarray,
    FB: np.ndarray,
    FC: np.ndarray,
    FD: float,
    fsig: int,
    ld: float,
    J: np.ndarray,
    de: np.ndarray,
    dsig: np.ndarray,
) -> None:
    """The Jacobian of :func:`rhs` with respect to ``z`` (the branch each switch of the
    model is on at ``z``), into ``J``; ``ld`` is the load's change at this time, ``de``
    and ``dsig`` (size n) are scratch."""
    n = z.size
    m = LA.shape[0]
    mf = FA.shape[0]
    ii, ix, iw, ipA, ipB, iv, iy = m, m + 1, m + 2, m + 3, m + 4, m + 5, m + 6
    for r in range(n):
        for c in range(n):
            J[r, c] = 0.0
    i = z[ii]
    x = z[ix]
    w = z[iw]
    pA = z[ipA]
    pB = z[ipB]
    v = z[iv]
    y = z[iy]
    AA, AB, L, M = P[P_AA], P[P_AB], P[P_L], P[P_M]
    # mechanics: row iv is d(acc)
    fr = P[P_B] * v
    dfr = P[P_B]
    if P[P_FC] > 0.0 or P[P_FS] > 0.0:
        vs = v / P[P_VS]
        g = math.exp(-vs * vs)
        th = math.tanh(v / P[P_VREG])
        a = P[P_FC] + (P[P_FS] - P[P_FC]) * g
        fr += a * th
        dfr += (P[P_FS] - P[P_FC]) * g * (-2.0 * vs / P[P_VS]) * th
        dfr += a * (1.0 - th * th) / P[P_VREG]
    c_stop = 2.0 * math.sqrt(P[P_KSTOP] * P[P_M])
    f_stop = 0.0
    dfs_y = 0.0
    dfs_v = 0.0
    if y < 0.0:
        f_stop = max(0.0, -P[P_KSTOP] * y - c_stop * v)
        if -P[P_KSTOP] * y - c_stop * v > 0.0:
            dfs_y, dfs_v = -P[P_KSTOP], -c_stop
    elif y > L:
        f_stop = -max(0.0, P[P_KSTOP] * (y - L) + c_stop * v)
        if P[P_KSTOP] * (y - L) + c_stop * v > 0.0:
            dfs_y, dfs_v = -P[P_KSTOP], -c_stop
    acc = (AA * pA - AB * pB - fr - P[P_FL] - ld + f_stop) / M
    J[iv, ipA] = AA / M
    J[iv, ipB] = -AB / M
    J[iv, iv] = (-dfr + dfs_v) / M
    J[iv, iy] = dfs_y / M
    J[iy, iv] = 1.0
    # the loop: d(e)/dz into the row of the first link state's scratch (de), then rows
    sig = v if fsig == 1 else acc
    for c in range(n):
        de[c] = 0.0
        dsig[c] = 0.0
    if fsig == 1:
        dsig[iv] = 1.0
    elif fsig == 2:
        for c in range(n):
            dsig[c] = J[iv, c]
    if fsig > 0:
        for c in range(n):
            de[c] = -FD * dsig[c]
        for j in range(mf):
            de[m + 7 + j] -= FC[j]
    de[iy] -= P[P_KFB]
    uf = 0.0
    if fsig > 0:
        uf = FD * sig
        for j in range(mf):
            uf += FC[j] * z[m + 7 + j]
    e = P[P_E0] + P[P_DU] - P[P_KFB] * (y - P[P_Y0]) - uf
    u = LD * e - P[P_E] * P[P_KFB] * v
    for j in range(m):
        u += LC[j] * z[j]
    i_cmd = P[P_KEB] * u
    free = True
    if P[P_LIMIT] > 0.0 and (i_cmd > P[P_IMAX] or i_cmd < -P[P_IMAX]):
        free = False
    if free:
        k = P[P_KEB] / P[P_TCW]
        for c in range(n):
            J[ii, c] = k * LD * de[c]
        J[ii, iv] -= k * P[P_E] * P[P_KFB]
        for j in range(m):
            J[ii, j] += k * LC[j]
    J[ii, ii] -= 1.0 / P[P_TCW]
    # spool with its stop
    T2, T1, xm = P[P_T2A], P[P_T1A], P[P_XMAX]
    dw = (i / P[P_IN] - x - T1 * w / T2) / T2
    if (x >= xm and w >= 0.0 and dw > 0.0) or (x <= -xm and w <= 0.0 and dw < 0.0):
        J[iw, iw] = -1.0 / T2
    else:
        J[ix, iw] = 1.0 / T2
        J[iw, ii] = 1.0 / (P[P_IN] * T2)
        J[iw, ix] = -1.0 / T2
        J[iw, iw] = -T1 / (T2 * T2)
    # valve
    xv = min(max(x, -xm), xm)
    dxv = 1.0 if -xm < x < xm else 0.0
    K, lam = P[P_KV], P[P_DPLAM]
    ps, pt = P[P_PS], P[P_PT]
    if xv >= 0.0:
        qA = K * xv * orifice(ps - pA, lam)
        qB = -K * xv * orifice(pB - pt, lam)
        qA_x = K * orifice(ps - pA, lam) * dxv
        qA_p = -K * xv * _orifice_slope(ps - pA, lam)
        qB_x = -K * orifice(pB - pt, lam) * dxv
        qB_p = -K * xv * _orifice_slope(pB - pt, lam)
    else:
        qA = K * xv * orifice(pA - pt, lam)
        qB = -K * xv * orifice(ps - pB, lam)
        qA_x = K * orifice(pA - pt, lam) * dxv
        qA_p = K * xv * _orifice_slope(pA - pt, lam)
        qB_x = -K * orifice(ps - pB, lam) * dxv
        qB_p = K * xv * _orifice_slope(ps - pB, lam)
    qA += P[P_KC] * (ps + pt - 2.0 * pA)
    qB += P[P_KC] * (ps + pt - 2.0 * pB)
    qA_p -= 2.0 * P[P_KC]
    qB_p -= 2.0 * P[P_KC]
    # chambers
    VA = P[P_VDA] + AA * y
    dVA = AA
    if VA < 1e-3 * P[P_VDA]:
        VA, dVA = 1e-3 * P[P_VDA], 0.0
    VB = P[P_VDB] + AB * (L - y)
    dVB = -AB
    if VB < 1e-3 * P[P_VDB]:
        VB, dVB = 1e-3 * P[P_VDB], 0.0
    cip, cep = P[P_CIP], P[P_CEP]
    QA = qA - AA * v - cip * (pA - pB) - cep * pA
    QB = qB + AB * v + cip * (pA - pB) - cep * pB
    bA = _stiffness(pA, P[P_PATM], P[P_BETA])
    bB = _stiffness(pB, P[P_PATM], P[P_BETA])
    gA = bA / VA
    gB = bB / VB
    J[ipA, ipA] = _stiffness_slope(pA, P[P_PATM], P[P_BETA]) / VA * QA + gA * (qA_p - cip - cep)
    J[ipA, ipB] = gA * cip
    J[ipA, ix] = gA * qA_x
    J[ipA, iv] = -gA * AA
    J[ipA, iy] = -gA * QA / VA * dVA
    J[ipB, ipB] = _stiffness_slope(pB, P[P_PATM], P[P_BETA]) / VB * QB + gB * (qB_p - cip - cep)
    J[ipB, ipA] = gB * cip
    J[ipB, ix] = gB * qB_x
    J[ipB, iv] = gB * AB
    J[ipB, iy] = -gB * QB / VB * dVB
    # the link and the feedback block (as rhs writes them)
    for j in range(m):
        for c in range(n):
            J[j, c] = LB[j] * de[c]
        for k in range(m):
            J[j, k] += LA[j, k]
    for j in range(mf):
        for c in range(n):
            J[m + 7 + j, c] = FB[j] * dsig[c]
        for k in range(mf):
            J[m + 7 + j, m + 7 + k] += FA[j, k]


@njit(cache=True)
def _one_ros(
    P: np.ndarray,
    LA: np.ndarray,
    LB: np.ndarray,
    LC: np.ndarray,
    LD: float,
    FA: np.ndarray,
    FB: np.ndarray,
    FC: np.ndarray,
    FD: float,
    fsig: int,
    z0: np.ndarray,
    scale: np.ndarray,
    y_ss: float,
    band: float,
    t_end: float,
    rtol: float,
    lt: np.ndarray,
    lf: np.ndarray,
    out_t: np.ndarray,
    out_z: np.ndarray,
    store: bool,
    fig: np.ndarray,
    max_steps: int,
) -> None:
    """:func:`_one` with the Rodas4 step: the same figures, stop and breakpoints."""
    n = z0.size
    m = LA.shape[0]
    ix, iw = m + 1, m + 2
    z = z0.copy()
    f0 = np.empty(n)
    f1 = np.empty(n)
    ft = np.empty(n)
    ftmp = np.empty(n)
    U = np.empty((6, n))
    J = np.empty((n, n))
    G = np.empty((n, n))
    piv = np.zeros(n, dtype=np.int64)
    aux = np.empty(5)
    aux1 = np.empty(5)
    auxj = np.empty(5)
    zt = np.empty(n)
    znew = np.empty(n)
    rhs(0.0, z, P, LA, LB, LC, LD, FA, FB, FC, FD, fsig, lt, lf, False, f0, aux)
    tr = np.empty(TR_N)
    _track_start(tr, z, aux, P, m, y_ss, band, out_t, out_z, store)
    tau = min(P[P_T2A], P[P_TCW])
    h = min(tau * 0.05, t_end)
    t = 0.0
    jb = 0
    steps = 0
    fail = 0.0
    need_jac = True
    while t < t_end:
        if steps >= max_steps:
            fail = 1.0
            break
        t_stop, jb = _next_stop(t, t_end, lt, jb)
        hh = min(h, t_stop - t)
        last = hh >= t_stop - t
        if need_jac:  # at the step's start (kept over rejections)
            _jacobian(
                z, P, LA, LB, LC, LD, FA, FB, FC, FD, fsig, _load(t, lt, lf, False), J, zt, ftmp
            )
            need_jac = False
        # the load's rate (piecewise linear in time: exact by a difference inside the piece)
        for j in range(n):
            ft[j] = 0.0
        if lt.size > 0:
            dt = 0.5 * (t_stop - t)
            rhs(t + dt, z, P, LA, LB, LC, LD, FA, FB, FC, FD, fsig, lt, lf, True, ftmp, auxj)
            for j in range(n):
                ft[j] = (ftmp[j] - f0[j]) / dt
        gi = 1.0 / (hh * _RG)
        for r in range(n):
            for c in range(n):
                G[r, c] = -J[r, c]
            G[r, r] += gi
        ok = _lu_factor(G, piv)
        err = np.inf
        if ok:
            for s in range(6):
                if s == 0:
                    for j in range(n):
                        ftmp[j] = f0[j]
                else:
                    for j in range(n):
                        a = z[j]
                        for r in range(s):
                            a += _RA[s, r] * U[r, j]
                        zt[j] = a
                    rhs(
                        t + _RALPHA[s] * hh,
                        zt,
                        P,
                        LA,
                        LB,
                        LC,
                        LD,
                        FA,
                        FB,
                        FC,
                        FD,
                        fsig,
                        lt,
                        lf,
                        True,
                        ftmp,
                        auxj,
                    )
                for j in range(n):
                    b = ftmp[j] + hh * _RGAMMA[s] * ft[j]
                    for r in range(s):
                        b += _RC[s, r] / hh * U[r, j]
                    U[s, j] = b
                _lu_apply(G, piv, U[s])
            err = 0.0
            for j in range(n):
                a = z[j]
                for r in range(6):
                    a += _RM[r] * U[r, j]
                znew[j] = a
                sc = scale[j] + rtol * max(abs(z[j]), abs(a))
                q = U[5, j] / sc
                err += q * q
            err = math.sqrt(err / n)
        steps += 1
        if not err <= 1.0 and hh > 1e-14 * max(t_end, 1.0):
            h = hh * (max(0.2, 0.9 * err**-0.25) if math.isfinite(err) else 0.2)
            continue
        # accepted: the spool's stop is a constraint on the state
        _project_stop(znew, ix, iw, P[P_XMAX])
        t1 = t + hh if not last else t_stop
        # the derivative at the new point (after a load step: its value after it)
        rhs(t1, znew, P, LA, LB, LC, LD, FA, FB, FC, FD, fsig, lt, lf, False, f1, aux1)
        _track_step(tr, t, hh, t1, z, f0, znew, f1, aux1, P, m, y_ss, band, out_t, out_z, store)
        t = t1
        for j in range(n):
            z[j] = znew[j]
            f0[j] = f1[j]
        need_jac = True
        fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err**-0.25))
        h = hh * fac if not last else max(h, hh)
    _track_end(tr, z, P, m, y_ss, steps, fail, out_t, out_z, store, fig)


@njit(parallel=True, cache=True)
def integrate_rosenbrock(
    P: np.ndarray,
    LA: np.ndarray,
    LB: np.ndarray,
    LC: np.ndarray,
    LD: np.ndarray,
    FA: np.ndarray,
    FB: np.ndarray,
    FC: np.ndarray,
    FD: np.ndarray,
    fsig: int,
    z0: np.ndarray,
    scale: np.ndarray,
    y_ss: np.ndarray,
    band: float,
    t_end: np.ndarray,
    rtol: float,
    lt: np.ndarray,
    lf: np.ndarray,
    out_t: np.ndarray,
    out_z: np.ndarray,
    figs: np.ndarray,
    max_steps: int,
) -> None:
    """:func:`integrate` with the linearly implicit Rodas4 scheme (L-stable: its step
    follows the accuracy, not the spool's fast mode); same arguments and outputs."""
    N = P.shape[0]
    store = out_z.shape[0] == N and out_t.size > 0
    for d in prange(N):
        oz = out_z[d] if store else out_z[0]
        _one_ros(
            P[d],
            LA[d],
            LB[d],
            LC[d],
            LD[d],
            FA[d],
            FB[d],
            FC[d],
            FD[d],
            fsig,
            z0[d],
            scale[d],
            y_ss[d],
            band,
            t_end[d],
            rtol,
            lt,
            lf,
            out_t,
            oz,
            store,
            figs[d],
            max_steps,
        )
