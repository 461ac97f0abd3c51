"""Compiled per-design kernels (numba) behind the batched simulation and step metrics.

Why compiled: a measured profile of the numpy formulation on 10^4 designs of order 7
(batched ``scipy.linalg.expm`` 13 µs/design, ``numpy.linalg.eigvals`` 7 µs/design, batched
7×7 matmul over a 512-sample horizon 80 µs/design) put it above python-control's own
per-design cost divided by the 300× target.  Here every design runs start to finish in
one compiled call, in parallel over designs; there is no Python loop per design or per
time step.

Numerics (all exact up to rounding):

* The matrix exponential uses a [7/7] Padé approximant with scaling and squaring
  (Higham 2005, θ₇ = 0.95).
* Stability is the Routh–Hurwitz test on the closed-loop characteristic polynomial built
  from the blocks' polynomials; the decay rate σ* = −max Re λ is found by bisection on
  Hurwitz tests of the shifted polynomial p(s − σ), and the spectral radius is bounded
  above by Fujiwara's bound after three Graeffe root-squaring steps.
* The step response on the grid is exact: ``d_{k+1} = Φ d_k`` with ``d = x − x_ss`` and
  ``Φ = e^{A h}``.  Between samples the exact solution is the Taylor series of
  ``e^{Aτ} d_k``, summed to machine precision (``‖A h‖`` is kept small by the choice of
  ``h``); event times (level crossings, extrema, band exits, zero crossings of the
  error, minima of the velocity) are roots of that series, found by safeguarded Newton
  iteration.  Extrema are
  bracketed by sign changes of the velocity at the samples, and, where the velocity keeps
  its sign but its slope changes sign, by the sign of the velocity at its own extremum
  (a dip through zero and back between two samples).
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ehsd.compute._jit import njit  # numba's njit, cached where the installation can write
from ehsd.compute.reversal import MIN_RTOL

__all__ = [
    "F_BACK",
    "F_ISE",
    "F_ITAE",
    "F_MAX",
    "F_MAX_T",
    "F_MIN",
    "F_REVERSE",
    "F_RHO",
    "F_RISE",
    "F_SETTLING",
    "F_SIGMA",
    "F_T10",
    "F_T90",
    "F_T_END",
    "F_YSS",
    "I_EXTREMA",
    "I_INTERVALS",
    "I_REVERSALS",
    "I_SETTLED",
    "I_STABLE",
    "N_FLOAT",
    "N_INT",
    "TAIL",
    "grid_response",
    "hurwitz_many",
    "poly_decay_rate",
    "poly_hurwitz",
    "poly_rho_bound",
    "poly_step_radius",
    "step_metrics",
    "step_metrics_serial",
]

_PADE7 = np.array([17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0])
_THETA7 = 0.9504178996162932


# ---------------------------------------------------------------- small dense algebra


@njit(cache=True, inline="always")
def _matmul(A, B, out):  # type: ignore[no-untyped-def]
    n = A.shape[0]
    m = B.shape[1]
    p = A.shape[1]
    for i in range(n):
        for j in range(m):
            s = 0.0
            for k in range(p):
                s += A[i, k] * B[k, j]
            out[i, j] = s


@njit(cache=True)
def _matvec(A, x, out):  # type: ignore[no-untyped-def]
    n = A.shape[0]
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += A[i, j] * x[j]
        out[i] = s


@njit(cache=True)
def _lu_solve(M, R):  # type: ignore[no-untyped-def]
    """Solve ``M X = R`` in place (R is overwritten by X); partial pivoting. Returns ok."""
    n = M.shape[0]
    m = R.shape[1]
    for c in range(n):
        piv = c
        best = abs(M[c, c])
        for r in range(c + 1, n):
            if abs(M[r, c]) > best:
                best = abs(M[r, c])
                piv = r
        if best == 0.0:
            return False
        if piv != c:
            for j in range(n):
                M[c, j], M[piv, j] = M[piv, j], M[c, j]
            for j in range(m):
                R[c, j], R[piv, j] = R[piv, j], R[c, j]
        inv = 1.0 / M[c, c]
        for r in range(c + 1, n):
            f = M[r, c] * inv
            if f != 0.0:
                for j in range(c + 1, n):
                    M[r, j] -= f * M[c, j]
                for j in range(m):
                    R[r, j] -= f * R[c, j]
    for c in range(n - 1, -1, -1):
        inv = 1.0 / M[c, c]
        for j in range(m):
            s = R[c, j]
            for k in range(c + 1, n):
                s -= M[c, k] * R[k, j]
            R[c, j] = s * inv
    return True


@njit(cache=True)
def _norm1(A):  # type: ignore[no-untyped-def]
    n = A.shape[0]
    best = 0.0
    for j in range(A.shape[1]):
        s = 0.0
        for i in range(n):
            s += abs(A[i, j])
        best = max(best, s)
    return best


@njit(cache=True)
def _expm_ws(A, W, out):  # type: ignore[no-untyped-def]
    """out = e^A by [7/7] Padé with scaling and squaring; W is a (5, n, n) workspace."""
    n = A.shape[0]
    nrm = _norm1(A)
    s = 0
    if nrm > _THETA7:
        s = math.ceil(math.log2(nrm / _THETA7))
    scale = 0.5**s
    X = W[0]
    X2 = W[1]
    X4 = W[2]
    X6 = W[3]
    T = W[4]
    U = X4  # X4 is free once T and V are formed
    for i in range(n):
        for j in range(n):
            X[i, j] = A[i, j] * scale
    _matmul(X, X, X2)
    _matmul(X2, X2, X4)
    _matmul(X4, X2, X6)
    b = _PADE7
    for i in range(n):
        for j in range(n):
            T[i, j] = b[7] * X6[i, j] + b[5] * X4[i, j] + b[3] * X2[i, j]
            out[i, j] = b[6] * X6[i, j] + b[4] * X4[i, j] + b[2] * X2[i, j]  # V
        T[i, i] += b[1]
        out[i, i] += b[0]
    _matmul(X, T, U)
    # P = V + U into out, Q = V - U into X2; solve Q R = P
    for i in range(n):
        for j in range(n):
            v = out[i, j]
            out[i, j] = v + U[i, j]
            X2[i, j] = v - U[i, j]
    _lu_solve(X2, out)
    for _ in range(s):
        _matmul(out, out, T)
        for i in range(n):
            for j in range(n):
                out[i, j] = T[i, j]


@njit(cache=True)
def _expm(A):  # type: ignore[no-untyped-def]
    """Matrix exponential by [7/7] Padé with scaling and squaring."""
    n = A.shape[0]
    out = np.empty((n, n))
    _expm_ws(A, np.empty((5, n, n)), out)
    return out


@njit(cache=True)
def _balance(A, B, C):  # type: ignore[no-untyped-def]
    """In place: diagonal similarity by powers of two that equalises row and column norms
    (Osborne/LAPACK-style); ``B`` (n,) and the rows ``C`` (p, n) follow.  Exact in floating
    point; keeps ‖A h‖ near the spectral radius for the series between samples."""
    n = A.shape[0]
    for _ in range(8):
        changed = False
        for j in range(n):
            col = 0.0
            row = 0.0
            for r in range(n):
                if r != j:
                    col += abs(A[r, j])
                    row += abs(A[j, r])
            if col == 0.0 or row == 0.0:
                continue
            f = 2.0 ** round(0.5 * math.log2(row / col))
            if f != 1.0:
                changed = True
                for r in range(n):
                    A[r, j] *= f
                    A[j, r] /= f
                B[j] /= f
                for p_ in range(C.shape[0]):
                    C[p_, j] *= f
        if not changed:
            break


# ---------------------------------------------------------------- polynomial tests


@njit(cache=True)
def _normalised(p):  # type: ignore[no-untyped-def]
    """Strip leading zeros, make the leading coefficient positive and scale the roots by
    ω0 = (|p_n / p_0|)^(1/n).  Returns (coefficients, ω0); ω0 = 0 flags a zero root."""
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
def _routh_ws(c, rows):  # type: ignore[no-untyped-def]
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
    return rows[1 - a, 0] > 0.0


@njit(cache=True)
def _routh(c):  # type: ignore[no-untyped-def]
    return _routh_ws(c, np.zeros((2, c.size // 2 + 2)))


@njit(cache=True)
def _shift_into(c, a, q):  # type: ignore[no-untyped-def]
    """q = coefficients of p(x + a) (Taylor shift by repeated synthetic division)."""
    n = c.size - 1
    for j in range(n + 1):
        q[j] = c[j]
    for i in range(n):
        for j in range(1, n - i + 1):
            q[j] += a * q[j - 1]


@njit(cache=True)
def poly_hurwitz(p):  # type: ignore[no-untyped-def]
    """Routh–Hurwitz stability of the polynomial ``p`` (descending coefficients)."""
    c, w0 = _normalised(p)
    if w0 == 0.0:
        return False
    return _routh(c)


@njit(parallel=True, cache=True)
def hurwitz_many(den, out):  # type: ignore[no-untyped-def]
    """out[i] = Routh–Hurwitz stability of the polynomial den[i] (descending)."""
    for i in prange(den.shape[0]):
        out[i] = poly_hurwitz(den[i])


@njit(cache=True)
def poly_rho_bound(p):  # type: ignore[no-untyped-def]
    """Upper bound of the largest root modulus, within a factor (2n)^(1/8) of it."""
    c, w0 = _normalised(p)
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
    return w0 * (2.0 * bound) ** 0.125


#: A fast real mode only has to be sampled this many times more coarsely than an
#: oscillatory one (h·|λ| <= FAST_REAL·h·ρ): it is monotone, and the Taylor series between
#: samples stay accurate for ‖A h/2‖ up to ~6 (largest term ~6^6/6! = 65).
FAST_REAL = 6.0


@njit(cache=True)
def _newton_left(q, m, bound):  # type: ignore[no-untyped-def]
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
def poly_step_radius(p, rho):  # type: ignore[no-untyped-def]
    """Radius that sets the sample step: ρ (a bound of the spectral radius), unless the
    fastest roots are real and isolated — a real-PD link's inertia T_in, a lead-lag's T_2
    or a PID's derivative filter put one far out on the negative real axis.  Such a root r
    is found by Newton's method from −ρ, checked by its residual and deflated (forward
    deflation, stable for the largest roots); the radius is then the larger of the rest's
    bound and |r|/FAST_REAL.  Any failure keeps the safe bound."""
    c, w0 = _normalised(p)  # a copy: deflated in place below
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
    return result * w0


@njit(cache=True)
def poly_decay_rate(p, rho):  # type: ignore[no-untyped-def]
    """σ* = −max Re λ of a Hurwitz polynomial, from below within 3 %, by bisection in
    log σ on Hurwitz tests of p(s − σ) (σ* only sets the simulated span; below 1e-9 of
    the spectral radius it is returned as that floor)."""
    c, w0 = _normalised(p)
    q = np.empty_like(c)
    rows = np.zeros((2, c.size // 2 + 2))
    hi = rho / w0
    lo = hi * 1e-9
    _shift_into(c, -lo, q)
    if not _routh_ws(q, rows):
        return lo * w0
    for _ in range(64):
        mid = math.sqrt(lo * hi)
        _shift_into(c, -mid, q)
        if _routh_ws(q, rows):
            lo = mid
        else:
            hi = mid
        if hi < 1.03 * lo:
            break
    return lo * w0


@njit(cache=True)
def _ise(den, err):  # type: ignore[no-untyped-def]
    """∫₀^∞ g(t)² dt of the impulse response of err(s)/den(s), den Hurwitz.

    Åström's reduction (Introduction to Stochastic Control Theory, 1970, ch. 5), the
    Routh-table form of the Lyapunov equation, O(n²); the roots are first scaled by ω0
    (``I = ω0·I_z`` for the scaled polynomials).  Checked against a Lyapunov solution.
    """
    c, w0 = _normalised(den)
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
    return total * w0


# ---------------------------------------------------------------- step metrics


@njit(cache=True, inline="always")
def _dot(a, b):  # type: ignore[no-untyped-def]
    s = 0.0
    for i in range(a.size):
        s += a[i] * b[i]
    return s


@njit(cache=True)
def _coeffs(R, d, J, out):  # type: ignore[no-untyped-def]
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
def _horner(c, J, th):  # type: ignore[no-untyped-def]
    f = c[J]
    g = 0.0
    for j in range(J - 1, -1, -1):
        g = g * th + f
        f = f * th + c[j]
    return f, g


@njit(cache=True)
def _root(c, J, level, lo, hi, flo, fhi):  # type: ignore[no-untyped-def]
    """Root of poly(c) − level on [lo, hi] where the values at the ends bracket it;
    Newton from the secant point, safeguarded by bisection."""
    slo = flo - level
    den = fhi - flo
    th = lo + (hi - lo) * (level - flo) / den if den != 0.0 else 0.5 * (lo + hi)
    if not lo < th < hi:
        th = 0.5 * (lo + hi)
    for _ in range(100):
        f, g = _horner(c, J, th)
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
def _t_integral(c, J, tk, h, sz):  # type: ignore[no-untyped-def]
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
def _taylor_order(nrm):  # type: ignore[no-untyped-def]
    """Smallest J with nrm^(J+1)/(J+1)! < 1e-18 (relative truncation of the series)."""
    term = 1.0
    for j in range(1, 200):
        term *= nrm / j
        if term < 1e-18 and j > 2:
            return j
    return 199


@njit(cache=True)
def _rows_table(row, Ah, J, scale, out):  # type: ignore[no-untyped-def]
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


@njit(cache=True)
def _zigzag(yv, rtol, st):  # type: ignore[no-untyped-def]
    """Turning-point count with hysteresis; st = [dir, extreme, min, max, count]."""
    if st[0] == 0.0:
        st[3] = max(st[3], yv)
        st[2] = min(st[2], yv)
        if yv - st[2] > rtol:
            st[0] = 1.0
            st[1] = yv
        elif st[3] - yv > rtol:
            st[0] = -1.0
            st[1] = yv
    elif st[0] > 0.0:
        if yv >= st[1]:
            st[1] = yv
        elif st[1] - yv > rtol:
            st[4] += 1.0
            st[0] = -1.0
            st[1] = yv
    else:
        if yv <= st[1]:
            st[1] = yv
        elif yv - st[1] > rtol:
            st[4] += 1.0
            st[0] = 1.0
            st[1] = yv


#: Padded size of the hot stepping loop: a compile-time constant lets LLVM unroll and
#: vectorise it (measured 2× faster than a loop over the runtime order n).
_NP = 8


@njit(cache=True, inline="always")
def _step_m(PT, d, dn, ry, rv, ra, m):  # type: ignore[no-untyped-def]
    """dn = Φ d with PT = Φᵀ (m×m used); returns (ry·dn, rv·dn, ra·dn).  Called with a
    literal m the loops unroll (measured: 12 ns a step at m = 6, 20 ns at 8 padded)."""
    for r in range(m):
        dn[r] = 0.0
    for c in range(m):
        dc = d[c]
        for r in range(m):
            dn[r] += PT[c, r] * dc
    e = 0.0
    v = 0.0
    a = 0.0
    for r in range(m):
        e += ry[r] * dn[r]
        v += rv[r] * dn[r]
        a += ra[r] * dn[r]
    return e, v, a


@njit(cache=True)
def _step6(PT, d, dn, ry, rv, ra):  # type: ignore[no-untyped-def]
    return _step_m(PT, d, dn, ry, rv, ra, 6)


@njit(cache=True)
def _step8(PT, d, dn, ry, rv, ra):  # type: ignore[no-untyped-def]
    return _step_m(PT, d, dn, ry, rv, ra, _NP)


@njit(cache=True)
def _stepn(PT, d, dn, ry, rv, ra):  # type: ignore[no-untyped-def]
    return _step_m(PT, d, dn, ry, rv, ra, PT.shape[0])


#: Slots of the per-design float output ``out_f`` of :func:`step_metrics`: y_ss, rise
#: time, t10, t90, settling time, max(y/y_ss), its time, min(y/y_ss), ITAE, ISE, the
#: simulated span, the decay rate σ* and the spectral bound ρ, the largest back travel
#: (÷ |y_ss|) and the largest speed against the step (÷ |y_ss|, 1/s).
(
    F_YSS,
    F_RISE,
    F_T10,
    F_T90,
    F_SETTLING,
    F_MAX,
    F_MAX_T,
    F_MIN,
    F_ITAE,
    F_ISE,
    F_T_END,
    F_SIGMA,
    F_RHO,
    F_BACK,
    F_REVERSE,
) = range(15)
#: Number of float slots.
N_FLOAT = 15
#: Slots of the per-design integer output ``out_i``: stable, velocity reversals, settled,
#: sample intervals run, extrema found.
I_STABLE, I_REVERSALS, I_SETTLED, I_INTERVALS, I_EXTREMA = range(5)
#: Number of integer slots.
N_INT = 5

#: Largest Taylor degree of the series between samples (the automatic grid needs ~30).
JMAX = 199

#: Resolution of the figures, relative to |y_ss|: past the nominal span the response is
#: followed until the envelope of the error (and of the velocity times 1/ρ) is below it,
#: so no event larger than TAIL·|y_ss| (0.025 nm on the paper's drive) can follow.
TAIL = 1e-10


@njit(cache=True, inline="always")
def _figures_at_rest():  # type: ignore[no-untyped-def]
    """The running figures of the event loop before the step: ``(t10, t90, ts, pending,
    mx, mx_t, mn, top, back, vlow, extrema)``, ``pending`` whether the response is
    outside the band, ``mx``/``mn`` the largest and smallest y/y_ss at the extrema and
    ``mx_t`` the time of the largest, ``top`` the largest error e = y/y_ss − 1 reached
    so far (at rest −1), ``back`` the largest retreat from it, ``vlow`` the lowest
    velocity ÷ y_ss (< 0 against the step)."""
    nan = np.nan
    return (nan, nan, nan, True, 0.0, nan, 0.0, -1.0, 0.0, 0.0, 0)


@njit(cache=True, inline="always")
def _candidates(e0, e1, v0, v1, a0, a1, vsign, band):  # type: ignore[no-untyped-def]
    """What the values at the ends of an interval say it may hold: ``(turn, dip, low,
    crossing)``.

    ``e``, ``v`` and ``a`` are the normalised error, velocity and velocity slope at the
    interval's start (0) and end (1), ``vsign`` the sign of the last non-zero velocity.
    ``turn``: the velocity changes sign.  ``dip``: it has an extremum inside the interval
    but the same sign at its ends, so it may dip through zero and back (two turns of the
    piston between samples).  ``low``: a minimum of the velocity that may lie against the
    step.  ``crossing``: the error crosses a level (10 %, 90 %, zero) or enters the band.
    None of them (the common case): the interval needs no series, and only
    :func:`_interval_tail` moves the figures.  Scalars only, inlined: a few comparisons.
    """
    turn = vsign != 0.0 and v1 * vsign < 0.0
    dip = vsign != 0.0 and not turn and a0 * a1 < 0.0 and (a0 * vsign < 0.0)
    low = a0 < 0.0 <= a1 and (v0 < 0.0 or v1 < 0.0 or (dip and vsign > 0.0))
    crossing = (
        (e0 < -0.9 <= e1)
        or (e0 < -0.1 <= e1)
        or (e0 < 0.0 <= e1)
        or (e0 > 0.0 >= e1)
        or (abs(e0) > band >= abs(e1))
    )
    return turn, dip, low, crossing


@njit(cache=True, inline="always")
def _interval_tail(fig, e1, v1, band):  # type: ignore[no-untyped-def]
    """What every interval moves in the running figures (after :func:`_interval_events`
    where it ran, which leaves these two as they are): the lowest velocity takes the end
    value, and an end outside the band leaves the response unsettled."""
    t10, t90, ts, pending, mx, mx_t, mn, top, back, vlow, next_ = fig
    vlow = min(vlow, v1)
    if abs(e1) > band:
        pending = True
    return (t10, t90, ts, pending, mx, mx_t, mn, top, back, vlow, next_)


@njit(cache=True, inline="always")
def _interval_events(  # type: ignore[no-untyped-def]
    k,
    h,
    band,
    rtol,
    e0,
    e1,
    v0,
    v1,
    a0,
    a1,
    vsign,
    turn,
    dip,
    low,
    crossing,
    d,
    Phh,
    Ry,
    Rv,
    J,
    dmid,
    ce,
    cw,
    cdw,
    pieces,
    zz,
    fig,
):
    """The events of the interval [t_k, t_k + h], shared by the continuous kernel and the
    sampled one, each refined to a root of the interval's Taylor series: the 10 % and
    90 % crossings, the extrema and turns of the piston (a dip of the velocity through
    zero and back included), the last entry into the band, the lowest velocity, and the
    zeros of the error.

    Called only where :func:`_candidates` flags something (``turn, dip, low, crossing``
    are its verdicts; a call per interval would cost more than the interval's step).
    ``e0 … vsign`` as there; ``d`` the state at t_k (``dmid = Phh d`` the midpoint's),
    ``Ry``/``Rv`` the Taylor rows of the error and velocity, of degree ``J``; ``ce, cw,
    cdw`` (JMAX + 1,) and ``pieces`` (5, >= 3) workspaces (the pieces' ends in σ and their
    errors, then the zeros); ``zz`` the reversal count's state, ``fig`` the running
    figures (:func:`_figures_at_rest`).  (At most 30 arguments: CPython passes more as a
    tuple, which numba cannot inline.)

    Returns ``(nz, Je, fig)``: the zeros of the error at σ = ``pieces[4, :nz]`` (σ = 2θ − 1 on
    the interval), in order, roots of the series ``ce[:Je + 1]`` (each kernel adds its
    own ITAE there), and the figures.
    """
    t10, t90, ts, pending, mx, mx_t, mn, top, back, vlow, next_ = fig
    nz = 0
    Je = 0
    Jw = 0
    tha = 0.0
    va = 0.0
    have_mid = False
    if dip:
        # the velocity at its own extremum σa decides (the series of v, then of v')
        _matvec(Phh, d, dmid)
        have_mid = True
        Jw = _coeffs(Rv, dmid, J, cw)
        for j in range(Jw):
            cdw[j] = (j + 1) * cw[j + 1]
        tha = _root(cdw, max(Jw - 1, 0), 0.0, -1.0, 1.0, a0, a1)
        va, _g = _horner(cw, Jw, tha)
        dip = va * vsign < 0.0
    if low:
        # its exact value (found above when the velocity dips from the step's direction)
        if have_mid:
            vlow = min(vlow, va)
        else:
            _matvec(Phh, d, dmid)
            have_mid = True
            Jw = _coeffs(Rv, dmid, J, cw)
            if Jw >= 1:
                for j in range(Jw):
                    cdw[j] = (j + 1) * cw[j + 1]
                thm = _root(cdw, Jw - 1, 0.0, -1.0, 1.0, a0, a1)
                vm, _g = _horner(cw, Jw, thm)
                vlow = min(vlow, vm)
    if turn or dip or crossing:
        if not have_mid:
            _matvec(Phh, d, dmid)
        Je = _coeffs(Ry, dmid, J, ce)
        npieces = 1
        pieces[0, 0] = -1.0
        pieces[1, 0] = 1.0
        pieces[2, 0] = e0
        pieces[3, 0] = e1
        if turn:
            Jw = _coeffs(Rv, dmid, J, cw)
            the = _root(cw, Jw, 0.0, -1.0, 1.0, v0 if v0 != 0.0 else vsign, v1)
            ee, _g = _horner(ce, Je, the)
            npieces = 2
            pieces[1, 0] = the
            pieces[3, 0] = ee
            pieces[0, 1] = the
            pieces[1, 1] = 1.0
            pieces[2, 1] = ee
            pieces[3, 1] = e1
        elif dip:
            # two sign changes of the velocity: a turn on each side of θa
            r1_ = _root(cw, Jw, 0.0, -1.0, tha, v0, va)
            r2_ = _root(cw, Jw, 0.0, tha, 1.0, va, v1)
            e_r1, _g = _horner(ce, Je, r1_)
            e_r2, _g = _horner(ce, Je, r2_)
            npieces = 3
            pieces[1, 0] = r1_
            pieces[3, 0] = e_r1
            pieces[0, 1] = r1_
            pieces[1, 1] = r2_
            pieces[2, 1] = e_r1
            pieces[3, 1] = e_r2
            pieces[0, 2] = r2_
            pieces[1, 2] = 1.0
            pieces[2, 2] = e_r2
            pieces[3, 2] = e1
        for pc in range(npieces):
            ta = pieces[0, pc]
            tb = pieces[1, pc]
            ea = pieces[2, pc]
            eb = pieces[3, pc]
            if math.isnan(t10) and ea < -0.9 <= eb:
                t10 = (k + 0.5 * (_root(ce, Je, -0.9, ta, tb, ea, eb) + 1.0)) * h
            if math.isnan(t90) and ea < -0.1 <= eb:
                t90 = (k + 0.5 * (_root(ce, Je, -0.1, ta, tb, ea, eb) + 1.0)) * h
            if (ea < 0.0 and eb >= 0.0) or (ea > 0.0 and eb <= 0.0):
                pieces[4, nz] = _root(ce, Je, 0.0, ta, tb, ea, eb)
                nz += 1
            if abs(eb) > band:
                pending = True
            elif abs(ea) > band:
                lvl = band if ea > 0.0 else -band
                ts = (k + 0.5 * (_root(ce, Je, lvl, ta, tb, ea, eb) + 1.0)) * h
                pending = False
            if pc < npieces - 1:
                # an extremum of the displacement at σ = tb, value y/y_ss = 1 + eb
                next_ += 1
                yv = 1.0 + eb
                if yv > mx:
                    mx = yv
                    mx_t = (k + 0.5 * (tb + 1.0)) * h
                mn = min(mn, yv)
                if eb > top:
                    top = eb
                else:
                    back = max(back, top - eb)
                _zigzag(yv, rtol, zz)
    return nz, Je, (t10, t90, ts, pending, mx, mx_t, mn, top, back, vlow, next_)


@njit(cache=True)
def _store_events(fig, zz, rtol, k, h, of, oi):  # type: ignore[no-untyped-def]
    """Close the reversal count (the limit y/y_ss = 1 is its last turning point) and store
    the event figures after ``k`` intervals of ``h``: every slot but y_ss, ITAE, ISE, σ
    and ρ, which each kernel computes its own way."""
    t10, t90, ts, pending, mx, mx_t, mn, top, back, vlow, next_ = fig
    if zz[0] > 0.0 and zz[1] - 1.0 > rtol:
        zz[4] += 1.0
    elif zz[0] < 0.0 and 1.0 - zz[1] > rtol:
        zz[4] += 1.0
    of[F_RISE] = t90 - t10
    of[F_T10] = t10
    of[F_T90] = t90
    of[F_SETTLING] = ts if not pending else np.nan
    of[F_MAX] = mx
    of[F_MAX_T] = mx_t
    of[F_MIN] = mn
    of[F_T_END] = k * h
    of[F_BACK] = max(back, top)  # the limit y_ss closes the last retreat
    of[F_REVERSE] = max(0.0, -vlow)
    oi[I_REVERSALS] = int(zz[4])
    oi[I_SETTLED] = 0 if pending else 1
    oi[I_INTERVALS] = k
    oi[I_EXTREMA] = next_


#: Designs whose nominal grid is at least this many times its least number of intervals
#: (2048 intervals at the default resolution: a slow mode near the stability boundary) look
#: for the tail in which only that mode is left (:func:`_slow_pair`), and there step over
#: whole periods of it in closed form instead of one interval at a time.  Relative to the
#: least number, so that a refined grid (``refine``) jumps where the default one does.
JUMP_SPAN = 32.0


@njit(cache=True)
def _slow_pair(A, p):  # type: ignore[no-untyped-def]
    """``(σ1, ω1, σ2)``: the decay rate and angular frequency of the slowest mode of A
    (whose characteristic polynomial is ``p``, descending; ω1 = 0: a real mode) and the
    slowest decay rate of the others (a pair's conjugate skipped)."""
    n = A.shape[0]
    Z = np.empty((n, n), dtype=np.complex128)
    for r in range(n):
        for c in range(n):
            Z[r, c] = A[r, c]
    lam = np.linalg.eigvals(Z)
    i1 = 0
    for i in range(n):
        if lam[i].real > lam[i1].real or (lam[i].real == lam[i1].real and lam[i].imag > 0.0):
            i1 = i
    l1 = lam[i1]
    real = abs(l1.imag) <= 1e-9 * abs(l1)
    if real:
        l1 = l1.real + 0.0j
    # the conjugate: the other root nearest to conj(λ1)
    ic = -1
    if not real:
        for i in range(n):
            if i != i1 and (ic < 0 or abs(lam[i] - l1.conjugate()) < abs(lam[ic] - l1.conjugate())):
                ic = i
    s2 = np.inf
    for i in range(n):
        if i != i1 and i != ic:
            s2 = min(s2, -lam[i].real)
    # polish λ1 by Newton on the characteristic polynomial (roots scaled by ω0): the
    # eigenvalue of a non-normal A may be off by far more than the tail's closed forms
    # allow in the period's phase and the decay
    c, w0 = _normalised(p)
    if w0 > 0.0:
        z = l1 / w0
        for _ in range(4):
            f = 0.0j
            df = 0.0j
            for j in range(c.size):
                df = df * z + f
                f = f * z + c[j]
            if df == 0.0:
                break
            z -= f / df
        if abs(z * w0 - l1) <= 1e-6 * abs(l1):
            l1 = z * w0
    return -l1.real, 0.0 if real else abs(l1.imag), s2


@njit(cache=True)
def _s_integral(c, J, sz):  # type: ignore[no-untyped-def]
    """∫_0^θz e(θ) dθ for the series e = poly(c)(σ), σ = 2θ − 1, up to σ = sz."""
    s1 = 0.0
    p = sz
    m = -1.0
    for j in range(J + 1):
        s1 += c[j] * (p - m) / (j + 1)
        p *= sz
        m *= -1.0
    return 0.5 * s1


@njit(cache=True)
def _geometric_sums(r, M):  # type: ignore[no-untyped-def]
    """``(Σ r^j, Σ j·r^j)`` over j = 0 … M − 1 (0 < r < 1), by doubling blocks: sums of
    positive terms only, no cancellation where 1 − r is tiny."""
    S0 = 0.0
    S1 = 0.0
    length = 0
    rL = 1.0  # r^length
    b0 = 1.0  # the block j = 0 … blen − 1
    b1 = 0.0
    blen = 1
    br = r  # r^blen
    rest = M
    while rest > 0:
        if rest & 1:
            S1 += rL * (length * b0 + b1)
            S0 += rL * b0
            length += blen
            rL *= br
        b1 = b1 + br * (b1 + blen * b0)
        b0 = b0 * (1.0 + br)
        blen *= 2
        br *= br
        rest >>= 1
    return S0, S1


#: Intervals between the checks whether a slow real mode is alone (see :func:`_real_tail`).
REAL_CHECK = 64


@njit(cache=True)
def _real_tail(fig, t_b, e_b, band, sig1):  # type: ignore[no-untyped-def]
    """The figures complete, where only a slow real mode is left at ``t_b`` (checked by
    the caller): e = e_b·e^(−σ1 (t − t_b)) keeps its sign and decays, so no extremum,
    turn or zero follows (the ITAE's last lobe, to infinity, is closed as it is), and the
    only events left are the entry into the band and the 10 % and 90 % levels where the
    response still creeps up to them, each in closed form."""
    t10, t90, ts, pending, mx, mx_t, mn, top, back, vlow, next_ = fig
    size = abs(e_b)
    if e_b < 0.0:
        if math.isnan(t10) and size > 0.9:
            t10 = t_b + math.log(size / 0.9) / sig1
        if math.isnan(t90) and size > 0.1:
            t90 = t_b + math.log(size / 0.1) / sig1
    if size > band:
        ts = t_b + math.log(size / band) / sig1
        pending = False
    return (t10, t90, ts, pending, mx, mx_t, mn, top, back, vlow, next_)


@njit(cache=True)
def _tail_jump(  # type: ignore[no-untyped-def]
    kt,
    h,
    K,
    band,
    rtol,
    sigma,
    sig1,
    L2,
    P,
    E,
    pending,
    env,
    Fprev,
    itae,
    tz,
    vz,
    zz,
    fig,
):
    """How many whole periods of the slow pair to step over, where nothing but it is
    left (checked by the caller) and no figure can change on the way, and the counters
    after them.

    The caller has stepped a whole period of the pair alone (its extrema and velocity
    minima are in the figures; the later ones are smaller and change none of them) and is
    at the end ``(kt + 1)·h`` of an interval that holds a zero of the error
    at ``tz``, where the velocity is ``vz`` [m/s]; ``E`` is the size of the last extremum
    of e = y/y_ss − 1, ``P`` the pair's period, ``sig1`` its decay rate and ``L2`` = |λ|²:
    each later half period is the last one times −r, r = e^(−σ1·P/2).  So the extrema are
    E·r^j and the swings between them E·r^j·(1 + r), and m periods can be skipped as long
    as the thresholds the figures depend on — the band (exits and entries) and the
    reversal tolerance (each extremum a reversal) — are still ahead two half periods
    after the landing: the counters take 2m extrema, 2m reversals, 2m lobes of the ITAE
    (in closed form, below), and the state (landed by the caller) the factor r^2m.  With
    both thresholds behind and the response in the band, nothing but the ITAE's lobes can
    follow: they are summed to infinity and the run ends where the envelope would have
    fallen below :data:`TAIL`.

    Returns ``(m, t_stop, Fprev, itae, env, fig)``: m = 0 no jump, m < 0 finished (the
    figures are complete, the span ends at ``t_stop``).
    """
    t10, t90, ts, pend, mx, mx_t, mn, top, back, vlow, next_ = fig
    a = 0.5 * sig1 * P
    rr = math.exp(-a)
    t_b = (kt + 1.0) * h
    band_ahead = E * rr > band
    rtol_ahead = E * (1.0 + rr) > rtol
    finish = not band_ahead and not rtol_ahead and not pending
    m = int((8.0 * K - kt - 1.0) * h / P) - 1
    if band_ahead:
        m = min(m, math.floor((math.log(E / band) / a - 1.0) / 2.0) - 1)
    if rtol_ahead:
        m = min(m, math.floor((math.log(E * (1.0 + rr) / rtol) / a - 3.0) / 2.0))
    if not finish and m < 2:
        return 0, 0.0, Fprev, itae, env, fig
    # the pair's ITAE antiderivatives at the zero, from its velocity there: with
    # e = Re(w e^{λt}), Re w = 0 at the zero and v = −ω·Im w, so H = CA⁻¹d = −v/|λ|² and
    # G = C(tA⁻¹ − A⁻²)d = t·H − 2σ1·v/|λ|⁴ (the other modes' share of them, amplified by
    # A⁻¹, is left out with those modes).  Half a period later both take the factor −r and
    # G also picks up (P/2)·H: lobe j (from z + jP/2 to the next zero) holds
    # r^j·(L0 + j·(P/2)·I0)
    H0 = -vz / L2
    G0 = tz * H0 - 2.0 * sig1 * vz / (L2 * L2)
    L0 = abs(-rr * (G0 + 0.5 * P * H0) - G0)
    I0 = abs(H0) * (1.0 + rr)
    if finish:
        S0 = 1.0 / -math.expm1(-a)
        itae += L0 * S0 + 0.5 * P * I0 * rr * S0 * S0
        span = math.log(env / TAIL) / sigma if env > TAIL else 0.0
        t_stop = max(K * h, t_b + span)
        next_ += 2 * int((t_stop - t_b) / P)
        fig = (t10, t90, ts, pend, mx, mx_t, mn, top, back, vlow, next_)
        return -1, t_stop, 0.0, itae, env, fig
    S0, S1 = _geometric_sums(rr, 2 * m)
    itae += L0 * S0 + 0.5 * P * I0 * S1
    qm = math.exp(-2.0 * a * m)
    Fprev = qm * (G0 + m * P * H0)
    if rtol_ahead:
        zz[4] += 2.0 * m
        zz[1] = 1.0 + (zz[1] - 1.0) * qm
    next_ += 2 * m
    env *= math.exp(-sigma * m * P)  # as the envelope's own leak would have taken it
    fig = (t10, t90, ts, pend, mx, mx_t, mn, top, back, vlow, next_)
    return m, 0.0, Fprev, itae, env, fig


@njit(cache=True)
def _expm_times(A, s, AS, W, out):  # type: ignore[no-untyped-def]
    """out = e^{A·s}; AS (n, n) and W (5, n, n) are workspaces."""
    n = A.shape[0]
    for r in range(n):
        for c in range(n):
            AS[r, c] = A[r, c] * s
    _expm_ws(AS, W, out)


@njit(cache=True)
def _mode_alone(Phi, d, tmp, q, ry, rv, rho, size):  # type: ignore[no-untyped-def]
    """Whether the state ``d`` is one slow mode's alone: ``Φ d = q d`` for the propagator
    ``Φ`` over a span the mode decays by ``q``, on the error (row ``ry``) and the velocity
    ÷ ρ (row ``rv``), to 1e-9 of q·``size`` (the rest of Φ d − q d is what the other modes
    still hold)."""
    n = Phi.shape[0]
    _matvec(Phi, d, tmp)
    fe = 0.0
    fv = 0.0
    for r in range(n):
        res = tmp[r] - q * d[r]
        fe += ry[r] * res
        fv += rv[r] * res
    tol = q * (1e-9 * size + 1e-3 * TAIL)
    return abs(fe) <= tol and abs(fv) / rho <= tol


@njit(cache=True)
def _one_design(  # type: ignore[no-untyped-def]
    A0,
    b0,
    cy0,
    cv0,
    p,
    e,
    yscale,
    t_final,
    n_int,
    band,
    rtol_abs,
    rtol_rel,
    decay_L,
    rho_h,
    k_min,
    k_max,
    max_span,
    of,
    oi,
    WM,
    WV,
    WT,
    WC,
    PM,
    PV,
):
    """Figures of one design (see :func:`step_metrics`); WM (14, n, n), WV (13, n),
    WT (2, JMAX + 1, n), WC (3, JMAX + 1), PM (p, p) and PV (5, p) with p = max(n, 8) are
    the calling thread's workspaces."""
    n = A0.shape[0]
    if not poly_hurwitz(p):
        return
    Ai = WM[6]
    Phi = WM[7]
    Ah = WM[8]
    M = WM[9]
    R = WM[10]
    bi = WV[0]
    rows_ = WV[1:3]
    for r in range(n):
        bi[r] = b0[r]
        rows_[0, r] = cy0[r]
        rows_[1, r] = cv0[r]
        for c in range(n):
            Ai[r, c] = A0[r, c]
    _balance(Ai, bi, rows_)
    cyi = rows_[0]
    cvi = rows_[1]
    for r in range(n):
        for c in range(n):
            M[r, c] = Ai[r, c]
    rhs = R[:, 0:1]
    for r in range(n):
        rhs[r, 0] = -bi[r]
    if not _lu_solve(M, rhs):
        return
    xss = WV[3]
    for r in range(n):
        xss[r] = rhs[r, 0]
    yss = _dot(cyi, xss)
    if yss == 0.0 or not math.isfinite(yss):
        return
    oi[I_STABLE] = 1
    # the hysteresis of the reversal count in units of |y_ss|: a length, or a fraction
    rtol = rtol_abs / abs(yss) if rtol_abs > 0.0 else rtol_rel
    rtol = max(rtol, MIN_RTOL)
    rho = poly_rho_bound(p)
    sigma = poly_decay_rate(p, rho)
    rho_s = poly_step_radius(p, rho)
    t_end = t_final if t_final > 0.0 else decay_L / sigma
    need = math.ceil(t_end * rho_s / rho_h) if n_int <= 0 else n_int
    if t_final <= 0.0 and (t_end > max_span or need > k_max):
        # too slow to matter (a tuner's outlier), or a mode so slow next to the fastest
        # that the grid would exceed k_max intervals (a PID's integrator with k_i -> 0):
        # stable, but no figures beyond y_ss rather than figures from too coarse a grid
        of[F_YSS] = yss
        of[F_T_END] = t_end
        of[F_SIGMA] = sigma
        of[F_RHO] = rho
        return
    K = int(max(need, k_min)) if n_int <= 0 else n_int
    h = t_end / K
    # the series between samples are taken about the interval's midpoint: in the
    # variable σ = 2θ − 1 ∈ [−1, 1] their terms fall like ‖A h/2‖^j / j!
    Ahh = Ah
    for r in range(n):
        for c in range(n):
            Ahh[r, c] = Ai[r, c] * (0.5 * h)
    Phh = WM[5]
    _expm_ws(Ahh, WM[0:5], Phh)
    _matmul(Phh, Phh, Phi)
    J = min(_taylor_order(_norm1(Ahh)), JMAX)
    # Taylor rows of the normalised error and velocity: R[j] = c (A h/2)^j / j! / y_ss
    Ry = WT[0]
    Rv = WT[1]
    _rows_table(cyi, Ahh, J, 1.0 / yss, Ry)
    _rows_table(cvi, Ahh, J, 1.0 / yss, Rv)
    dmid = WV[6]
    r1 = WV[4]
    r2 = WV[5]
    have_r12 = False

    # padded copies for the stepping loop (pad entries stay exactly zero)
    npad = PM.shape[0]
    PT = PM
    d8 = PV[0]
    dn8 = PV[1]
    ry8 = PV[2]
    rv8 = PV[3]
    ra8 = PV[4]
    for r in range(npad):
        d8[r] = 0.0
        ry8[r] = 0.0
        rv8[r] = 0.0
        ra8[r] = 0.0
        for c in range(npad):
            PT[r, c] = 0.0
    for r in range(n):
        d8[r] = -xss[r]
        ry8[r] = Ry[0, r]
        rv8[r] = Rv[0, r]
        ra8[r] = Rv[1, r]  # h·dv/dt: the slope of the velocity series at θ = 0
        for c in range(n):
            PT[c, r] = Phi[r, c]
    d = d8[:n]
    ce = WC[0]
    cw = WC[1]
    cdw = WC[2]
    pieces = WV[8:13]
    zz = np.zeros(5)  # zigzag state: direction, extreme, min, max, count
    e0 = -1.0
    v0 = 0.0
    a0 = 0.0
    vsign = 0.0
    fig = _figures_at_rest()
    Fprev = 0.0  # ITAE antiderivative F(t) = C(tA^-1 - A^-2)d(t) at the last zero of e
    itae = 0.0
    # peak-hold of |e|/|y_ss| leaking at the slowest decay rate: an envelope of the error
    env = 0.0
    leak = math.exp(-sigma * h)
    # the tail of a slow oscillatory mode (see JUMP_SPAN): its pair's decay rate, period,
    # |λ|², its decay over one period q and Φ over one period; the last extremum of e
    tail = False
    tail_real = False
    sig1 = 0.0
    P = 0.0
    L2 = 0.0
    q = 1.0
    t_pure = 0.0
    PhP = WM[11]
    tmp = WV[7]
    if t_final <= 0.0 and n_int <= 0 and t_end * rho_s >= JUMP_SPAN * rho_h * k_min:
        sig1, w1, sig2 = _slow_pair(Ai, p)
        if w1 > 0.0 and sig1 > 0.0 and sig2 >= 3.0 * sig1:
            tail = True
            P = 2.0 * math.pi / w1
            L2 = sig1 * sig1 + w1 * w1
            q = math.exp(-sig1 * P)
        elif w1 == 0.0 and sig1 > 0.0 and sig2 >= 3.0 * sig1:
            # a slow real mode (a PID's integrator): once it is alone, e keeps its sign and
            # decays as e^(−σ1 t); checked every REAL_CHECK intervals over that span
            tail_real = True
            P = REAL_CHECK * h
            q = math.exp(-sig1 * P)
        if tail or tail_real:
            t_pure = 20.0 / sig2  # the other modes down by e^-20 of their start
            _expm_times(Ai, P, WM[12], WM[0:5], PhP)
    e_ext = 0.0
    finished = False
    t_stop = 0.0
    k = -1
    kt = -1.0  # the interval's start ÷ h: k, advanced further by the tail's jumps
    while True:
        k += 1
        kt += 1.0
        if kt >= K:
            # past the nominal span: step on while an event above the resolution can
            # still follow (the envelope of the error, leaking at the slowest decay rate,
            # is above TAIL), or while the error still crosses zero and the rest of the
            # ITAE, ∫_t^∞ τ|e| dτ <= env·|y_ss|·(t/σ + 1/σ²), exceeds 1e-7 of it (its
            # t-weighted lobes would cancel in |F(t)|)
            t_now = kt * h
            rest = env * abs(yss) * (t_now / sigma + 1.0 / (sigma * sigma))
            open_itae = have_r12 and rest > 1e-7 * (itae + abs(Fprev))
            if kt >= 8 * K or not (env > TAIL or open_itae):
                break
        if npad == 6:
            e1, v1, a1 = _step6(PT, d8, dn8, ry8, rv8, ra8)
        elif npad == _NP:
            e1, v1, a1 = _step8(PT, d8, dn8, ry8, rv8, ra8)
        else:
            e1, v1, a1 = _stepn(PT, d8, dn8, ry8, rv8, ra8)
        turn, dip, low, crossing = _candidates(e0, e1, v0, v1, a0, a1, vsign, band)
        nz = 0
        Je = 0
        if turn or dip or low or crossing:
            extrema_before = fig[10]
            nz, Je, fig = _interval_events(
                kt,
                h,
                band,
                rtol,
                e0,
                e1,
                v0,
                v1,
                a0,
                a1,
                vsign,
                turn,
                dip,
                low,
                crossing,
                d,
                Phh,
                Ry,
                Rv,
                J,
                dmid,
                ce,
                cw,
                cdw,
                pieces,
                zz,
                fig,
            )
            if fig[10] > extrema_before:
                e_ext = pieces[3, fig[10] - extrema_before - 1]
        fig = _interval_tail(fig, e1, v1, band)
        for iz in range(nz):
            if not have_r12:
                # rows C A^-1 and C A^-2 of the ITAE antiderivative, once
                for r in range(n):
                    for c in range(n):
                        M[r, c] = Ai[c, r]
                    rhs[r, 0] = cyi[r]
                _lu_solve(M, rhs)
                for r in range(n):
                    r1[r] = rhs[r, 0]
                    for c in range(n):
                        M[r, c] = Ai[c, r]
                _lu_solve(M, rhs)
                for r in range(n):
                    r2[r] = rhs[r, 0]
                have_r12 = True
                Fprev = _dot(r2, xss)  # F(0) = -C A^-2 d0 with d0 = -x_ss
            tk = kt * h
            Fz = (
                tk * _dot(r1, d) - _dot(r2, d) + yss * h * _t_integral(ce, Je, tk, h, pieces[4, iz])
            )
            itae += abs(Fz - Fprev)
            Fprev = Fz
        if tail_real and k % REAL_CHECK == 0 and (kt + 1.0) * h >= t_pure and e1 != 0.0:
            if e1 * v1 < 0.0 and _mode_alone(PhP, dn8[:n], tmp, q, ry8, rv8, rho, abs(e1)):
                t_b = (kt + 1.0) * h
                fig = _real_tail(fig, t_b, e1, band, sig1)
                t_stop = max(K * h, t_b + (math.log(env / TAIL) / sigma if env > TAIL else 0.0))
                finished = True
                break
        if tail and nz > 0 and (kt + 1.0) * h >= t_pure + P and e_ext != 0.0:
            # only the slow pair left (Φ_P d = q d)?  A whole period of the pair alone
            # has been stepped, so its extrema and velocity minima are in the figures
            # (top, back, mn, vlow) and every later one is smaller: the jumps only have
            # to count them
            E = abs(e_ext)
            t10_, t90_, _ts, pending_ = fig[0], fig[1], fig[2], fig[3]
            if (
                not math.isnan(t10_)
                and not math.isnan(t90_)
                and _mode_alone(PhP, dn8[:n], tmp, q, ry8, rv8, rho, E)
            ):
                # the velocity at the (last) zero, from its series
                Jw = _coeffs(Rv, dmid, J, cw)
                vz, _g = _horner(cw, Jw, pieces[4, nz - 1])
                tz = (kt + 0.5 * (pieces[4, nz - 1] + 1.0)) * h
                m, t_stop, Fprev, itae, env, fig = _tail_jump(
                    kt,
                    h,
                    K,
                    band,
                    rtol,
                    sigma,
                    sig1,
                    L2,
                    P,
                    E,
                    pending_,
                    env,
                    Fprev,
                    itae,
                    tz,
                    vz * yss,
                    zz,
                    fig,
                )
                if m < 0:
                    finished = True
                    break
                if m > 0:
                    # land: the state m periods on, exactly (the other modes decay as
                    # they do), and the values at the interval's end from it
                    _expm_times(Ai, m * P, WM[12], WM[0:5], WM[13])
                    _matvec(WM[13], dn8[:n], tmp)
                    e1 = 0.0
                    v1 = 0.0
                    a1 = 0.0
                    for r in range(n):
                        dn8[r] = tmp[r]
                        e1 += ry8[r] * tmp[r]
                        v1 += rv8[r] * tmp[r]
                        a1 += ra8[r] * tmp[r]
                    kt += m * P / h
        if v1 != 0.0:
            vsign = 1.0 if v1 > 0.0 else -1.0
        for r in range(npad):
            d8[r] = dn8[r]
        e0 = e1
        v0 = v1
        a0 = a1
        env = max(env * leak, abs(e1), abs(v1) / rho)
    _store_events(fig, zz, rtol, k, h, of, oi)
    of[F_T_END] = t_stop if finished else kt * h
    if have_r12:
        itae += abs(Fprev)  # F(∞) = 0
    else:
        # no zero of the error: ∫ t|e| = |F(∞) − F(0)| = |C A^-2 x_ss|
        for r in range(n):
            for c in range(n):
                M[r, c] = Ai[c, r]
            rhs[r, 0] = cyi[r]
        _lu_solve(M, rhs)
        for r in range(n):
            for c in range(n):
                M[r, c] = Ai[c, r]
        _lu_solve(M, rhs)
        s = 0.0
        for r in range(n):
            s += rhs[r, 0] * xss[r]
        itae = abs(s)
    of[F_YSS] = yss
    of[F_ITAE] = itae
    of[F_ISE] = _ise(p, e) * yscale * yscale
    of[F_SIGMA] = sigma
    of[F_RHO] = rho


@njit(cache=True)
def _designs_of(  # type: ignore[no-untyped-def]
    t,
    T,
    A,
    b,
    cy,
    cv,
    den,
    errp,
    yscale,
    t_final,
    n_int,
    band,
    rtol_abs,
    rtol_rel,
    decay_L,
    rho_h,
    k_min,
    k_max,
    max_span,
    nthreads,
    out_f,
    out_i,
):
    """The designs ``t, t + T, t + 2T, ...`` of :func:`step_metrics`, in one thread, with
    that thread's workspaces."""
    N = A.shape[0]
    n = A.shape[1]
    WM = np.empty((14, n, n))
    WV = np.empty((13, n))
    WT = np.empty((2, JMAX + 1, n))
    WC = np.empty((3, JMAX + 1))
    npad = n if n == 6 else max(n, _NP)  # the paper's order runs unpadded
    PM = np.empty((npad, npad))
    PV = np.empty((5, npad))
    for i in range(t, N, T):
        for j in range(out_f.shape[1]):
            out_f[i, j] = np.nan
        for j in range(out_i.shape[1]):
            out_i[i, j] = 0
        _one_design(
            A[i],
            b[i],
            cy[i],
            cv[i],
            den[i],
            errp[i],
            yscale[i],
            t_final[i],
            n_int[i],
            band,
            rtol_abs,
            rtol_rel,
            decay_L,
            rho_h,
            k_min,
            k_max,
            max_span,
            out_f[i],
            out_i[i],
            WM,
            WV,
            WT,
            WC,
            PM,
            PV,
        )


@njit(parallel=True, cache=True)
def step_metrics(  # type: ignore[no-untyped-def]
    A,
    b,
    cy,
    cv,
    den,
    errp,
    yscale,
    t_final,
    n_int,
    band,
    rtol_abs,
    rtol_rel,
    decay_L,
    rho_h,
    k_min,
    k_max,
    max_span,
    nthreads,
    out_f,
    out_i,
):
    """Exact step metrics of N designs; see :mod:`ehsd.compute.quality` for the definitions.

    ``den`` (N, m) is the characteristic polynomial, ``errp`` (N, m - 1) the numerator of
    the step error ``(W(s) - W(0))/s = -k_yu·err/den``; ``yscale`` (N,) is ``k_yu·ΔU``
    (used for the ISE).  The hysteresis of the reversal count is the length ``rtol_abs``
    [m] if it is positive, else the fraction ``rtol_rel`` of |y_ss| (at least
    :data:`MIN_RTOL`).  ``out_f`` (N, 15) receives, per design: y_ss, rise_time, t10,
    t90, settling_time, max(y/y_ss), its time, min(y/y_ss), itae, ise, t_end, σ*, ρ, the
    largest back travel ÷ |y_ss| and the largest speed against the step ÷ |y_ss|.
    ``out_i`` (N, 5): stable, reversals, settled, intervals, extrema.  The span is
    ``decay_L/σ*``, extended until no event above :data:`TAIL` can follow; designs whose
    span exceeds ``max_span`` [s] get only y_ss (``settled`` = 0).
    """
    N = A.shape[0]
    # designs differ widely in cost (the span grows near the stability boundary):
    # interleave them over the threads instead of giving each thread one contiguous block
    T = min(N, 4 * nthreads)
    for t in prange(T):
        _designs_of(
            t,
            T,
            A,
            b,
            cy,
            cv,
            den,
            errp,
            yscale,
            t_final,
            n_int,
            band,
            rtol_abs,
            rtol_rel,
            decay_L,
            rho_h,
            k_min,
            k_max,
            max_span,
            nthreads,
            out_f,
            out_i,
        )


@njit(cache=True)
def step_metrics_serial(  # type: ignore[no-untyped-def]
    A,
    b,
    cy,
    cv,
    den,
    errp,
    yscale,
    t_final,
    n_int,
    band,
    rtol_abs,
    rtol_rel,
    decay_L,
    rho_h,
    k_min,
    k_max,
    max_span,
    nthreads,
    out_f,
    out_i,
):
    """:func:`step_metrics` in the calling thread: for a batch too small to pay for waking
    the thread pool (whose idle threads spin, and on a busy machine wait for a core).
    ``nthreads`` is ignored."""
    _designs_of(
        0,
        1,
        A,
        b,
        cy,
        cv,
        den,
        errp,
        yscale,
        t_final,
        n_int,
        band,
        rtol_abs,
        rtol_rel,
        decay_L,
        rho_h,
        k_min,
        k_max,
        max_span,
        nthreads,
        out_f,
        out_i,
    )


# ---------------------------------------------------------------- sampled responses


@njit(parallel=True, cache=True)
def grid_response(A, B, C, h, u, out):  # type: ignore[no-untyped-def]
    """Exact response to a piecewise-linear input (first-order hold).

    ``A`` (N, n, n), ``B`` (N, n), ``C`` (N, p, n) output rows, ``h`` (N,) sample step,
    ``u`` (N, K) input samples, ``out`` (N, p, K) receives the outputs at the samples,
    from the zero initial state.  Exact for steps and ramps; for a sampled input, exact
    for its linear interpolation.
    """
    N = A.shape[0]
    n = A.shape[1]
    P = C.shape[1]
    K = u.shape[1]
    for i in prange(N):
        Ai = A[i].copy()
        Bi = B[i].copy()
        Ci = C[i].copy()
        _balance(Ai, Bi, Ci)
        M = np.zeros((n + 2, n + 2))
        for r in range(n):
            for c in range(n):
                M[r, c] = Ai[r, c] * h[i]
            M[r, n] = Bi[r] * h[i]
        M[n, n + 1] = 1.0
        E = _expm(M)
        x = np.zeros(n)
        xn = np.empty(n)
        for k in range(K):
            for p_ in range(P):
                out[i, p_, k] = _dot(Ci[p_], x)
            if k == K - 1:
                break
            u0 = u[i, k]
            du = u[i, k + 1] - u0
            for r in range(n):
                s = E[r, n] * u0 + E[r, n + 1] * du
                for c in range(n):
                    s += E[r, c] * x[c]
                xn[r] = s
            for r in range(n):
                x[r] = xn[r]
