"""The Taylor series of the response between two samples, and their roots and integrals.

Between samples the exact solution is the Taylor series of ``e^{Aτ} d_k``, taken about
the interval's midpoint in the variable σ = 2θ − 1 ∈ [−1, 1] (θ = τ/h), where its terms
fall like ‖A h/2‖^j / j!; ``h`` is chosen so that this is small, and the series is summed
to machine precision.  A row ``c`` of the output (the error, the velocity) gives the
table ``c (A h/2)^j / j!`` (:func:`rows_table`); on the state at the midpoint it gives
the series' coefficients (:func:`coefficients`), whose values, roots and integrals on the
interval are the figures' events.
"""

from __future__ import annotations

from ehsd.compute.jit import njit  # numba's njit, cached where the installation can write
from ehsd.compute.kernels.linalg import Array

__all__ = [
    "JMAX",
    "coefficients",
    "horner",
    "root",
    "rows_table",
    "t_integral",
    "taylor_order",
]

#: Largest Taylor degree of the series between samples (the automatic grid needs ~30).
JMAX = 199


@njit(cache=True)
def coefficients(R: Array, d: Array, J: int, out: Array) -> int:
    """out[j] = R[j]·d; returns the degree beyond which the terms are below 1e-18 of the
    largest (the series evaluated on θ ∈ [0, 1] needs no more)."""
    big = 0.0
    for j in range(J + 1):
        s = 0.0
        for i in range(d.size):
            s += R[j, i] * d[i]
        out[j] = s
        big = max(big, abs(s))
    tail = 0.0
    for j in range(J, 0, -1):
        tail += abs(out[j])
        if tail > 1e-18 * big:
            return j
    return 0


@njit(cache=True, inline="always")
def horner(c: Array, J: int, th: float) -> tuple[float, float]:
    f = c[J]
    g = 0.0
    for j in range(J - 1, -1, -1):
        g = g * th + f
        f = f * th + c[j]
    return f, g


@njit(cache=True)
def root(c: Array, J: int, level: float, lo: float, hi: float, flo: float, fhi: float) -> float:
    """Root of poly(c) − level on [lo, hi] where the values at the ends bracket it;
    Newton from the secant point, safeguarded by bisection."""
    slo = flo - level
    den = fhi - flo
    th = lo + (hi - lo) * (level - flo) / den if den != 0.0 else 0.5 * (lo + hi)
    if not lo < th < hi:
        th = 0.5 * (lo + hi)
    for _ in range(100):
        f, g = horner(c, J, th)
        f -= level
        if f == 0.0:
            return th
        if (f < 0.0) == (slo < 0.0):
            lo = th
        else:
            hi = th
        if hi - lo <= 1e-15:
            break
        nt = th - f / g if g != 0.0 else -1.0
        if lo < nt < hi:
            if abs(nt - th) <= 1e-15:
                return nt
            th = nt
        else:
            th = 0.5 * (lo + hi)
    return th


@njit(cache=True)
def t_integral(c: Array, J: int, tk: float, h: float, sz: float) -> float:
    """∫_0^θz (t_k + h θ) e(θ) dθ (the ITAE antiderivative's increment ÷ h) for the series
    e = poly(c)(σ) about the interval's midpoint, σ = 2θ − 1, up to σ = sz."""
    s1 = 0.0
    s2 = 0.0
    p = sz
    m = -1.0
    for j in range(J + 1):
        s1 += c[j] * (p - m) / (j + 1)
        s2 += c[j] * (p * sz - m * -1.0) / (j + 2)
        p *= sz
        m *= -1.0
    return 0.5 * ((tk + 0.5 * h) * s1 + 0.5 * h * s2)


@njit(cache=True)
def taylor_order(nrm: float) -> int:
    """Smallest J with nrm^(J+1)/(J+1)! < 1e-18 (relative truncation of the series)."""
    term = 1.0
    for j in range(1, 200):
        term *= nrm / j
        if term < 1e-18 and j > 2:
            return j
    return 199


@njit(cache=True)
def rows_table(row: Array, Ah: Array, J: int, scale: float, out: Array) -> None:
    """out[j] = scale · row (A h)^j / j!, j = 0..J."""
    n = row.size
    for r in range(n):
        out[0, r] = row[r] * scale
    for j in range(1, J + 1):
        for r in range(n):
            s = 0.0
            for c in range(n):
                s += out[j - 1, c] * Ah[c, r]
            out[j, r] = s / j
