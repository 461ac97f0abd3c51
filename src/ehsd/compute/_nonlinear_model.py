# mypy: disable-error-code="untyped-decorator,no-any-return"
"""The nonlinear drive's equations, compiled: the right-hand side and its Jacobian.

The equations are documented in :mod:`ehsd.compute.nonlinear`.  A design is given as
``P, LA, LB, LC, LD, FA, FB, FC, FD, fsig``: its parameter row ``P`` (slots ``P_*``),
the correcting link's realisation ``(LA, LB, LC, LD)``, the additional feedback's
``(FA, FB, FC, FD)`` and the feedback's signal ``fsig`` (0 none, 1 velocity,
2 acceleration).  :func:`rhs` is also called from Python by the scipy reference;
:func:`jacobian` is the Rosenbrock scheme's (:mod:`ehsd.compute._nonlinear_methods`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ehsd.compute.jit import njit

__all__ = [
    "CAVITATION_BAND",
    "N_P",
    "Design",
    "jacobian",
    "jacobian_of",
    "load",
    "orifice",
    "rhs",
    "rhs_of",
]


# ------------------------------------------------------------------ parameter slots
P_PS, P_PT, P_PATM, P_BETA = 0, 1, 2, 3
P_KV, P_DPLAM, P_KC, P_IN, P_IMAX, P_XMAX, P_T2A, P_T1A, P_TCW = 4, 5, 6, 7, 8, 9, 10, 11, 12
P_AA, P_AB, P_L, P_VDA, P_VDB, P_CIP, P_CEP, P_KSTOP = 13, 14, 15, 16, 17, 18, 19, 20
P_M, P_B, P_FC, P_FS, P_VS, P_VREG, P_FL = 21, 22, 23, 24, 25, 26, 27
P_KFB, P_KEB, P_E0, P_Y0, P_DU, P_LIMIT, P_E = 28, 29, 30, 31, 32, 33, 34
N_P = 35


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
def load(t: float, lt: np.ndarray, lf: np.ndarray, left: bool) -> float:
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
    """d/dt of the state ``z = (link, i, x, w, p_A, p_B, v, y, feedback)`` of a design
    into ``dz``, under the load table ``(lt, lf)`` (:func:`load`, with ``left``); ``aux``
    gets (commanded current, limited current, q_A, q_B, acceleration)."""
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
    acc = (AA * pA - AB * pB - fr - P[P_FL] - load(t, lt, lf, left) + f_stop) / P[P_M]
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


@njit(cache=True, inline="always")
def _valve_slopes(
    x: float, pA: float, pB: float, P: np.ndarray
) -> tuple[float, float, float, float, float, float]:
    """The valve's flows into A and B and their slopes: (q_A, q_B, dq_A/dx, dq_A/dp_A,
    dq_B/dx, dq_B/dp_B), the spool clipped at its stop."""
    xm = P[P_XMAX]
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
    return qA, qB, qA_x, qA_p, qB_x, qB_p


@njit(cache=True, inline="always")
def _volumes(y: float, P: np.ndarray) -> tuple[float, float, float, float]:
    """The chambers' volumes at the rod's position y and their slopes: (V_A, dV_A/dy,
    V_B, dV_B/dy), each held at 1e-3 of its dead volume at the end of the stroke."""
    AA, AB, L = P[P_AA], P[P_AB], P[P_L]
    VA = P[P_VDA] + AA * y
    dVA = AA
    if VA < 1e-3 * P[P_VDA]:
        VA, dVA = 1e-3 * P[P_VDA], 0.0
    VB = P[P_VDB] + AB * (L - y)
    dVB = -AB
    if VB < 1e-3 * P[P_VDB]:
        VB, dVB = 1e-3 * P[P_VDB], 0.0
    return VA, dVA, VB, dVB


@njit(cache=True)
def jacobian(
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
    qA, qB, qA_x, qA_p, qB_x, qB_p = _valve_slopes(x, pA, pB, P)
    # chambers
    VA, dVA, VB, dVB = _volumes(y, P)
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


class Design(NamedTuple):
    """One design's model as the compiled loop carries it: the arguments of :func:`rhs`
    and :func:`jacobian` that do not change over a response."""

    #: (N_P,) the parameter row (slots ``P_*``).
    P: np.ndarray
    #: The correcting link's realisation: (m, m), (m,), (m,) and its feedthrough.
    LA: np.ndarray
    LB: np.ndarray
    LC: np.ndarray
    LD: float
    #: The additional feedback's realisation: (mf, mf), (mf,), (mf,) and its feedthrough.
    FA: np.ndarray
    FB: np.ndarray
    FC: np.ndarray
    FD: float
    #: The feedback's signal: 0 none, 1 velocity, 2 acceleration.
    fsig: int
    #: The load table: its times and its changes of force (:func:`load`).
    lt: np.ndarray
    lf: np.ndarray


@njit(cache=True, inline="always")
def rhs_of(t: float, z: np.ndarray, d: Design, left: bool, dz: np.ndarray, aux: np.ndarray) -> None:
    """:func:`rhs` of the design ``d``."""
    rhs(
        t, z, d.P, d.LA, d.LB, d.LC, d.LD, d.FA, d.FB, d.FC, d.FD, d.fsig, d.lt, d.lf, left, dz, aux
    )


@njit(cache=True, inline="always")
def jacobian_of(
    z: np.ndarray, d: Design, ld: float, J: np.ndarray, de: np.ndarray, dsig: np.ndarray
) -> None:
    """:func:`jacobian` of the design ``d``."""
    jacobian(z, d.P, d.LA, d.LB, d.LC, d.LD, d.FA, d.FB, d.FC, d.FD, d.fsig, ld, J, de, dsig)
