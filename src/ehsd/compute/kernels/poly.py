"""Polynomial tests of the kernels, on the closed loop's characteristic polynomial.

Stability is the Routh–Hurwitz test on the polynomial built from the blocks'
polynomials; the decay rate σ* = −max Re λ is found by bisection on Hurwitz tests of the
shifted polynomial p(s − σ), and the spectral radius is bounded above by Fujiwara's
bound after three Graeffe root-squaring steps.  The ISE of a step error comes from the
same coefficients (Åström's reduction).  Polynomials are numpy arrays of descending
coefficients.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange
from numpy.typing import NDArray

from ehsd.compute.jit import njit  # numba's njit, cached where the installation can write
from ehsd.compute.kernels.linalg import Array

__all__ = [
    "FAST_REAL",
    "hurwitz_many",
    "ise",
    "normalised",
    "poly_decay_rate",
    "poly_hurwitz",
    "poly_rho_bound",
    "poly_step_radius",
]


@njit(cache=True)
def normalised(p: Array) -> tuple[Array, float]:
    """The polynomial ``p`` normalised: leading zeros stripped, the leading coefficient made
    positive, the roots scaled by ω0 = (|p_n / p_0|)^(1/n).  Returns (coefficients, ω0);
    ω0 = 0 flags a zero root."""
    start = 0
    while start < p.size - 1 and p[start] == 0.0:
        start += 1
    c = p[start:].copy()
    n = c.size - 1
    if c[0] < 0.0:
        c = -c
    if n == 0:
        return c, 1.0
    if c[n] == 0.0:
        return c, 0.0
    w0 = (abs(c[n]) / c[0]) ** (1.0 / n)
    f = 1.0
    for j in range(n, -1, -1):
        c[j] = c[j] * f
        f *= w0
    lead = c[0]
    for j in range(n + 1):
        c[j] /= lead
    return c, w0


@njit(cache=True)
def _routh_ws(c: Array, rows: Array) -> bool:
    """True when all roots of ``c`` (descending, c[0] > 0) lie in the open left half-plane.

    ``rows`` is a (2, n//2 + 2) work buffer: row k+1 of the Routh table is formed in
    place of row k-1.
    """
    n = c.size - 1
    for j in range(n + 1):
        if not c[j] > 0.0:
            return False
    if n <= 2:
        return True
    m = n // 2 + 1
    for j in range(m + 1):
        rows[0, j] = 0.0
        rows[1, j] = 0.0
    for j in range(0, n + 1, 2):
        rows[0, j // 2] = c[j]
    for j in range(1, n + 1, 2):
        rows[1, j // 2] = c[j]
    a = 0
    for _ in range(n - 1):
        b_ = 1 - a
        if not rows[b_, 0] > 0.0:
            return False
        f = rows[a, 0] / rows[b_, 0]
        for j in range(m):
            rows[a, j] = rows[a, j + 1] - f * rows[b_, j + 1]
        rows[a, m] = 0.0
        a = b_
    stable: bool = rows[1 - a, 0] > 0.0
    return stable


@njit(cache=True)
def _routh(c: Array) -> bool:
    stable: bool = _routh_ws(c, np.zeros((2, c.size // 2 + 2)))
    return stable


@njit(cache=True)
def _shift_into(c: Array, a: float, q: Array) -> None:
    """q = coefficients of p(x + a) (Taylor shift by repeated synthetic division)."""
    n = c.size - 1
    for j in range(n + 1):
        q[j] = c[j]
    for i in range(n):
        for j in range(1, n - i + 1):
            q[j] += a * q[j - 1]


@njit(cache=True)
def poly_hurwitz(p: Array) -> bool:
    """Routh–Hurwitz stability of the polynomial ``p`` (descending coefficients)."""
    c, w0 = normalised(p)
    if w0 == 0.0:
        return False
    stable: bool = _routh(c)
    return stable


@njit(parallel=True, cache=True)
def hurwitz_many(den: Array, out: NDArray[np.bool_]) -> None:
    """out[i] = Routh–Hurwitz stability of the polynomial den[i] (descending)."""
    for i in prange(den.shape[0]):
        out[i] = poly_hurwitz(den[i])


@njit(cache=True)
def poly_rho_bound(p: Array) -> float:
    """Upper bound of the largest root modulus, within a factor (2n)^(1/8) of it."""
    c, w0 = normalised(p)
    n = c.size - 1
    if n == 0 or w0 == 0.0:
        return 0.0
    a = c[::-1].copy()  # ascending
    for _ in range(3):
        b = np.zeros(n + 1)
        for m in range(n + 1):
            s = 0.0
            for k in range(max(0, 2 * m - n), min(2 * m, n) + 1):
                term = a[k] * a[2 * m - k]
                s += term if k % 2 == 0 else -term
            b[m] = s
        lead = abs(b[n])
        for m in range(n + 1):
            b[m] /= lead
        a = b
    bound = 0.0
    for k in range(1, n + 1):
        v = abs(a[n - k])
        if k == n:
            v *= 0.5
        bound = max(bound, v ** (1.0 / k))
    radius: float = w0 * (2.0 * bound) ** 0.125
    return radius


#: A fast real mode only has to be sampled this many times more coarsely than an
#: oscillatory one (h·|λ| <= FAST_REAL·h·ρ): it is monotone, and the Taylor series between
#: samples stay accurate for ‖A h/2‖ up to ~6 (largest term ~6^6/6! = 65).
FAST_REAL = 6.0


@njit(cache=True)
def _newton_left(q: Array, m: int, bound: float) -> tuple[bool, float]:
    """Newton's method on q[:m+1] from −bound: (converged, root).  Gives up early when
    heading for a root below 0.45·bound, too small to be the fastest (ρ >= bound/1.42)."""
    x = -bound
    for _ in range(80):
        f = q[0]
        df = 0.0
        for j in range(1, m + 1):
            df = df * x + f
            f = f * x + q[j]
        if df == 0.0:
            return False, x
        dx = f / df
        x -= dx
        if abs(dx) <= 1e-13 * abs(x):
            return x < 0.0, x
        if -x < 0.45 * bound:
            return False, x
    return False, x


@njit(cache=True)
def poly_step_radius(p: Array, rho: float) -> float:
    """Radius that sets the sample step: ρ (a bound of the spectral radius), unless the
    fastest roots are real and isolated — a real-PD link's inertia T_in, a lead-lag's T_2
    or a PID's derivative filter put one far out on the negative real axis.  Such a root r
    is found by Newton's method from −ρ, checked by its residual and deflated (forward
    deflation, stable for the largest roots); the radius is then the larger of the rest's
    bound and |r|/FAST_REAL.  Any failure keeps the safe bound."""
    c, w0 = normalised(p)  # a copy: deflated in place below
    n = c.size - 1
    if n < 2 or w0 == 0.0:
        return rho
    bound = rho / w0
    ok, x = _newton_left(c, n, bound)
    if not ok:
        return rho  # the common case: the fastest modes are oscillatory
    m = n
    result = bound
    floor = 0.0
    b = np.empty(n + 1)
    while ok:
        f = c[0]
        scale = abs(c[0])
        b[0] = c[0]
        for j in range(1, m + 1):
            f = f * x + c[j]
            scale = scale * abs(x) + abs(c[j])
            if j < m:
                b[j] = f
        if abs(f) > 1e-10 * scale:
            break
        rest = poly_rho_bound(b[:m]) if m >= 2 else 0.0
        if rest * 1.5 >= -x:
            break  # not isolated: the fastest modes are not a lone real root
        floor = max(floor, -x / FAST_REAL)
        result = max(rest, floor)
        for j in range(m):
            c[j] = b[j]
        m -= 1
        if m < 2:
            break
        ok, x = _newton_left(c, m, poly_rho_bound(c[: m + 1]))
    radius: float = result * w0
    return radius


@njit(cache=True)
def poly_decay_rate(p: Array, rho: float) -> float:
    """σ* = −max Re λ of a Hurwitz polynomial, from below within 3 %, by bisection in
    log σ on Hurwitz tests of p(s − σ) (σ* only sets the simulated span; below 1e-9 of
    the spectral radius it is returned as that floor)."""
    c, w0 = normalised(p)
    q = np.empty_like(c)
    rows = np.zeros((2, c.size // 2 + 2))
    hi = rho / w0
    lo = hi * 1e-9
    _shift_into(c, -lo, q)
    if not _routh_ws(q, rows):
        floor: float = lo * w0
        return floor
    for _ in range(64):
        mid = math.sqrt(lo * hi)
        _shift_into(c, -mid, q)
        if _routh_ws(q, rows):
            lo = mid
        else:
            hi = mid
        if hi < 1.03 * lo:
            break
    rate: float = lo * w0
    return rate


@njit(cache=True)
def ise(den: Array, err: Array) -> float:
    """∫₀^∞ g(t)² dt of the impulse response of err(s)/den(s), den Hurwitz.

    Åström's reduction (Introduction to Stochastic Control Theory, 1970, ch. 5), the
    Routh-table form of the Lyapunov equation, O(n²); the roots are first scaled by ω0
    (``I = ω0·I_z`` for the scaled polynomials).  Checked against a Lyapunov solution.
    """
    c, w0 = normalised(den)
    n = c.size - 1
    lead0 = den[den.size - 1 - n]
    # err scaled the same way: err(ω0 z) / (den's leading coefficient · ω0^n)
    m = err.size
    b = np.zeros(n)
    f = 1.0
    scale = 1.0 / (abs(lead0) * w0**n) if lead0 != 0.0 else 0.0
    for j in range(n):
        idx = m - 1 - j
        coef = err[idx] if idx >= 0 else 0.0
        b[n - 1 - j] = coef * f * scale * (1.0 if lead0 > 0 else -1.0)
        f *= w0
    a = c.copy()
    total = 0.0
    for k in range(n, 0, -1):
        al = a[0] / a[1]
        be = b[0] / a[1]
        total += be * be / (2.0 * al)
        # b first: its reduction uses the coefficients of a before a is reduced
        for i in range(k - 1):
            nxt = a[i + 2] if (i % 2 == 1 and i + 2 <= k) else 0.0
            b[i] = b[i + 1] - be * nxt
        for i in range(k):
            nxt = a[i + 2] if i + 2 <= k else 0.0
            a[i] = a[i + 1] - (al * nxt if i % 2 == 1 else 0.0)
    integral: float = total * w0
    return integral
