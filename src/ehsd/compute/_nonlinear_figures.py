# mypy: disable-error-code="untyped-decorator,no-any-return"
"""The figures of a nonlinear response, followed step by step while it is integrated.

Each accepted step of :mod:`ehsd.compute._nonlinear_kernel` hands its two ends (states
and derivatives) to :func:`track_step`: band crossings, extrema and peaks are located on
the step's cubic Hermite interpolant, and the output samples that fall in the step are
interpolated on it.  :func:`track_start` and :func:`track_end` open and close a response;
the figures land in the slots ``F_*`` of a row of ``N_F``.
"""

from __future__ import annotations

import numpy as np

from ehsd.compute._nonlinear_model import (
    CAVITATION_BAND,
    P_IMAX,
    P_IN,
    P_LIMIT,
    P_PATM,
    P_XMAX,
    P_Y0,
)
from ehsd.compute.jit import njit

__all__ = ["N_F", "TR_N", "track_end", "track_start", "track_step"]


# ------------------------------------------------------------------ figure slots
F_TS, F_OVER, F_BACK, F_T10, F_T90, F_IPEAK, F_ICMD, F_TSAT = 0, 1, 2, 3, 4, 5, 6, 7
F_QPEAK, F_VPEAK, F_PMIN, F_PMAX, F_YEND, F_STEPS, F_CAV, F_FAIL = 8, 9, 10, 11, 12, 13, 14, 15
F_DCMD = 16
N_F = 17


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


@njit(cache=True)
def track_start(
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
def track_step(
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
def track_end(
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
    """The figures at the end of the response (and the output samples after it); ``steps``
    taken, ``fail`` 1.0 if they did not reach the end."""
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
