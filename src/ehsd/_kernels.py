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
  error) are roots of that series, found by safeguarded Newton iteration.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

__all__ = ["grid_response", "poly_decay_rate", "poly_hurwitz", "poly_rho_bound", "step_metrics"]

_PADE7 = np.array(
    [17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0]
)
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
def _expm(A):  # type: ignore[no-untyped-def]
    """Matrix exponential by [7/7] Padé with scaling and squaring."""
    n = A.shape[0]
    nrm = _norm1(A)
    s = 0
    if nrm > _THETA7:
        s = int(math.ceil(math.log2(nrm / _THETA7)))
    scale = 0.5**s
    X = A * scale
    X2 = np.empty((n, n))
    X4 = np.empty((n, n))
    X6 = np.empty((n, n))
    _matmul(X, X, X2)
    _matmul(X2, X2, X4)
    _matmul(X4, X2, X6)
    b = _PADE7
    T = b[7] * X6 + b[5] * X4 + b[3] * X2
    V = b[6] * X6 + b[4] * X4 + b[2] * X2
    for i in range(n):
        T[i, i] += b[1]
        V[i, i] += b[0]
    U = np.empty((n, n))
    _matmul(X, T, U)
    P = V + U
    Q = V - U
    _lu_solve(Q, P)
    R = P
    tmp = np.empty((n, n))
    for _ in range(s):
        _matmul(R, R, tmp)
        R, tmp = tmp, R
    return R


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
def _shift(c, a):  # type: ignore[no-untyped-def]
    """Coefficients of p(x + a)."""
    q = np.empty_like(c)
    _shift_into(c, a, q)
    return q


@njit(cache=True)
def poly_hurwitz(p):  # type: ignore[no-untyped-def]
    """Routh–Hurwitz stability of the polynomial ``p`` (descending coefficients)."""
    c, w0 = _normalised(p)
    if w0 == 0.0:
        return False
    return _routh(c)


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


@njit(cache=True)
def poly_decay_rate(p, rho):  # type: ignore[no-untyped-def]
    """σ* = −max Re λ of a Hurwitz polynomial, from below within 0.5 %, by bisection in
    log σ on Hurwitz tests of p(s − σ) (σ* only sets the simulated span)."""
    c, w0 = _normalised(p)
    q = np.empty_like(c)
    rows = np.zeros((2, c.size // 2 + 2))
    hi = rho / w0
    lo = hi * 1e-12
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
        if hi < 1.005 * lo:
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
    for j in range(J + 1):
        s = 0.0
        for i in range(d.size):
            s += R[j, i] * d[i]
        out[j] = s


@njit(cache=True, inline="always")
def _horner(c, J, th):  # type: ignore[no-untyped-def]
    f = c[J]
    g = 0.0
    for j in range(J - 1, -1, -1):
        g = g * th + f
        f = f * th + c[j]
    return f, g


@njit(cache=True)
def _root(c, J, level, lo, hi, flo):  # type: ignore[no-untyped-def]
    """Root of poly(c) − level on [lo, hi] (bracketing), safeguarded Newton."""
    slo = flo - level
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
def _state_at(Ah, d, J, th, out, w, tmp):  # type: ignore[no-untyped-def]
    """out = e^{A h θ} d by its Taylor series."""
    n = d.size
    for i in range(n):
        w[i] = d[i]
        out[i] = d[i]
    p = 1.0
    for j in range(1, J + 1):
        for i in range(n):
            s = 0.0
            for k in range(n):
                s += Ah[i, k] * w[k]
            tmp[i] = s / j
        p *= th
        for i in range(n):
            w[i] = tmp[i]
            out[i] += p * w[i]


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


@njit(cache=True)
def _one_design(  # type: ignore[no-untyped-def]
    Ai, bi, cyi, cvi, p, e, yscale, t_final, n_int, band, rtol, decay_L, rho_h, k_min, k_max,
    of, oi,
):
    n = Ai.shape[0]
    nan = np.nan
    if not poly_hurwitz(p):
        return
    M = Ai.copy()
    rhs = np.empty((n, 1))
    for r in range(n):
        rhs[r, 0] = -bi[r]
    if not _lu_solve(M, rhs):
        return
    xss = rhs[:, 0].copy()
    yss = _dot(cyi, xss)
    if yss == 0.0 or not math.isfinite(yss):
        return
    oi[0] = 1
    rho = poly_rho_bound(p)
    sigma = poly_decay_rate(p, rho)
    t_end = t_final if t_final > 0.0 else decay_L / sigma
    if n_int > 0:
        K = n_int
    else:
        K = int(min(max(math.ceil(t_end * rho / rho_h), k_min), k_max))
    h = t_end / K
    Ah = Ai * h
    Phi = _expm(Ah)
    J = _taylor_order(_norm1(Ah))
    # Taylor rows of the normalised error and velocity: R[j] = c (A h)^j / j! / y_ss
    Ry = np.empty((J + 1, n))
    Rv = np.empty((J + 1, n))
    _rows_table(cyi, Ah, J, 1.0 / yss, Ry)
    _rows_table(cvi, Ah, J, 1.0 / yss, Rv)
    R1 = np.empty((J + 1, n))
    R2 = np.empty((J + 1, n))
    have_r12 = False
    r1 = np.empty(n)
    r2 = np.empty(n)

    d = -xss
    dn = np.empty(n)
    ce = np.empty(J + 1)
    cw = np.empty(J + 1)
    c1 = np.empty(J + 1)
    c2 = np.empty(J + 1)
    pa = np.empty(2)
    pb = np.empty(2)
    pea = np.empty(2)
    peb = np.empty(2)
    zz = np.zeros(5)  # zigzag state
    e0 = -1.0
    vsign = 0.0
    t10 = nan
    t90 = nan
    ts = nan
    pending = True
    mx = 0.0
    mx_t = nan
    mn = 0.0
    Fprev = nan  # ITAE antiderivative at the last zero of the error (set lazily)
    itae = 0.0
    next_ = 0
    for k in range(K):
        for r in range(n):
            s = 0.0
            for c_ in range(n):
                s += Phi[r, c_] * d[c_]
            dn[r] = s
        e1 = 0.0
        v1 = 0.0
        for r in range(n):
            e1 += Ry[0, r] * dn[r]
            v1 += Rv[0, r] * dn[r]
        turn = vsign != 0.0 and v1 * vsign < 0.0
        if not (
            turn
            or (e0 < -0.9 <= e1)
            or (e0 < -0.1 <= e1)
            or (e0 < 0.0 <= e1)
            or (e0 > 0.0 >= e1)
            or (abs(e0) > band >= abs(e1))
        ):
            # fast path: one monotone piece with no event in it
            if abs(e1) > band:
                pending = True
        else:
            _coeffs(Ry, d, J, ce)
            npieces = 1
            pa[0] = 0.0
            pb[0] = 1.0
            pea[0] = e0
            peb[0] = e1
            the = -1.0
            ee = 0.0
            if turn:
                _coeffs(Rv, d, J, cw)
                the = _root(cw, J, 0.0, 0.0, 1.0, vsign)
                ee, _g = _horner(ce, J, the)
                npieces = 2
                pb[0] = the
                peb[0] = ee
                pa[1] = the
                pb[1] = 1.0
                pea[1] = ee
                peb[1] = e1
            for pc in range(npieces):
                ta = pa[pc]
                tb = pb[pc]
                ea = pea[pc]
                eb = peb[pc]
                if math.isnan(t10) and ea < -0.9 <= eb:
                    t10 = (k + _root(ce, J, -0.9, ta, tb, ea)) * h
                if math.isnan(t90) and ea < -0.1 <= eb:
                    t90 = (k + _root(ce, J, -0.1, ta, tb, ea)) * h
                if (ea < 0.0 and eb >= 0.0) or (ea > 0.0 and eb <= 0.0):
                    if not have_r12:
                        # rows c A^-1 and c A^-2 of the ITAE antiderivative, first time only
                        MT = Ai.T.copy()
                        rr = np.empty((n, 1))
                        for r in range(n):
                            rr[r, 0] = cyi[r]
                        _lu_solve(MT, rr)
                        for r in range(n):
                            r1[r] = rr[r, 0]
                        MT = Ai.T.copy()
                        _lu_solve(MT, rr)
                        for r in range(n):
                            r2[r] = rr[r, 0]
                        _rows_table(r1, Ah, J, 1.0, R1)
                        _rows_table(r2, Ah, J, 1.0, R2)
                        have_r12 = True
                        Fprev = _dot(r2, xss)  # F(0) = -r2·d0 with d0 = -x_ss
                    thz = _root(ce, J, 0.0, ta, tb, ea)
                    _coeffs(R1, d, J, c1)
                    _coeffs(R2, d, J, c2)
                    f1, _g = _horner(c1, J, thz)
                    f2, _g = _horner(c2, J, thz)
                    tz = (k + thz) * h
                    Fz = tz * f1 - f2
                    itae += abs(Fz - Fprev)
                    Fprev = Fz
                if abs(eb) > band:
                    pending = True
                elif abs(ea) > band:
                    lvl = band if ea > 0.0 else -band
                    ts = (k + _root(ce, J, lvl, ta, tb, ea)) * h
                    pending = False
                if pc == 0 and npieces == 2:
                    # an extremum of the displacement at θ = the, value y/y_ss = 1 + ee
                    next_ += 1
                    yv = 1.0 + ee
                    if yv > mx:
                        mx = yv
                        mx_t = (k + the) * h
                    mn = min(mn, yv)
                    _zigzag(yv, rtol, zz)
        if v1 != 0.0:
            vsign = 1.0 if v1 > 0.0 else -1.0
        d, dn = dn, d
        e0 = e1
    # the limit y/y_ss = 1 closes the zigzag
    if zz[0] > 0.0 and zz[1] - 1.0 > rtol:
        zz[4] += 1.0
    elif zz[0] < 0.0 and 1.0 - zz[1] > rtol:
        zz[4] += 1.0
    if have_r12:
        itae += abs(Fprev)
    else:
        # no zero of the error: ∫ t|e| = |F(∞) − F(0)| with F(0) = c A^-2 x_ss
        MT = Ai.T.copy()
        rr = np.empty((n, 1))
        for r in range(n):
            rr[r, 0] = cyi[r]
        _lu_solve(MT, rr)
        MT = Ai.T.copy()
        _lu_solve(MT, rr)
        s = 0.0
        for r in range(n):
            s += rr[r, 0] * xss[r]
        itae = abs(s)
    of[0] = yss
    of[1] = t90 - t10
    of[2] = t10
    of[3] = t90
    of[4] = ts if not pending else nan
    of[5] = mx
    of[6] = mx_t
    of[7] = mn
    of[8] = itae
    of[9] = _ise(p, e) * yscale * yscale
    of[10] = t_end
    of[11] = sigma
    of[12] = rho
    oi[1] = int(zz[4])
    oi[2] = 0 if pending else 1
    oi[3] = K
    oi[4] = next_


@njit(parallel=True, cache=True)
def step_metrics(  # type: ignore[no-untyped-def]
    A, b, cy, cv, den, errp, yscale, t_final, n_int, band, rtol, decay_L, rho_h, k_min, k_max,
    out_f, out_i,
):
    """Exact step metrics of N designs; see :mod:`ehsd._quality` for the definitions.

    ``den`` (N, m) is the characteristic polynomial, ``errp`` (N, m - 1) the numerator of
    the step error ``(W(s) - W(0))/s = -k_yu·err/den``; ``yscale`` (N,) is ``k_yu·ΔU``
    (used for the ISE).  ``out_f`` (N, 13) receives, per design: y_ss, rise_time, t10,
    t90, settling_time, max(y/y_ss), its time, min(y/y_ss), itae, ise, t_end, σ*, ρ.
    ``out_i`` (N, 5): stable, reversals, settled, intervals, extrema.
    """
    N = A.shape[0]
    for i in prange(N):
        for j in range(out_f.shape[1]):
            out_f[i, j] = np.nan
        for j in range(out_i.shape[1]):
            out_i[i, j] = 0
        _one_design(
            A[i], b[i], cy[i], cv[i], den[i], errp[i], yscale[i], t_final[i], n_int[i], band,
            rtol, decay_L, rho_h, k_min, k_max, out_f[i], out_i[i],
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
        M = np.zeros((n + 2, n + 2))
        for r in range(n):
            for c in range(n):
                M[r, c] = A[i, r, c] * h[i]
            M[r, n] = B[i, r] * h[i]
        M[n, n + 1] = 1.0
        E = _expm(M)
        x = np.zeros(n)
        xn = np.empty(n)
        for k in range(K):
            for p_ in range(P):
                out[i, p_, k] = _dot(C[i, p_], x)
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
