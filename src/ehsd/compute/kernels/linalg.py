"""Small dense algebra of the kernels: products, LU solves, the 1-norm, the matrix
exponential, balancing, and the padded step of the stepping loops.

Every function works in place on arrays the caller owns (no allocation in the loops),
for the small orders (n <= ~12) of the drive's realisations.  The matrix exponential
uses a [7/7] Padé approximant with scaling and squaring (Higham 2005, θ₇ = 0.95).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ehsd.compute.jit import njit  # numba's njit, cached where the installation can write

__all__ = [
    "PAD",
    "Array",
    "balance",
    "dot",
    "expm",
    "expm_into",
    "lu_apply",
    "lu_factor",
    "lu_solve",
    "matmul",
    "matvec",
    "norm1",
    "step6",
    "step8",
    "stepn",
]

#: An array of float64 (the kernels take no other kind).
Array = NDArray[np.float64]

_PADE7 = np.array([17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0])
_THETA7 = 0.9504178996162932

#: Padded size of the hot stepping loop: a compile-time constant lets LLVM unroll and
#: vectorise it (measured 2× faster than a loop over the runtime order n).
PAD = 8


@njit(cache=True, inline="always")
def matmul(A: Array, B: Array, out: Array) -> None:
    """out = A B (``out`` distinct from both)."""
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
def matvec(A: Array, x: Array, out: Array) -> None:
    """out = A x for a square A (``out`` distinct from x)."""
    n = A.shape[0]
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += A[i, j] * x[j]
        out[i] = s


@njit(cache=True, inline="always")
def dot(a: Array, b: Array) -> float:
    """Σ a_i b_i, in index order."""
    s = 0.0
    for i in range(a.size):
        s += a[i] * b[i]
    return s


@njit(cache=True, inline="always")
def _pivot(M: Array, c: int) -> tuple[int, float]:
    """The partial pivot of column ``c``: the first row at or below ``c`` with the largest
    ``|M[r, c]|``, and that magnitude; the row is swapped into row ``c`` of ``M``."""
    n = M.shape[0]
    piv = c
    best = abs(M[c, c])
    for r in range(c + 1, n):
        if abs(M[r, c]) > best:
            best = abs(M[r, c])
            piv = r
    if piv != c:
        for j in range(n):
            M[c, j], M[piv, j] = M[piv, j], M[c, j]
    return piv, best


@njit(cache=True)
def lu_solve(M: Array, R: Array) -> bool:
    """Solve ``M X = R`` in place (R is overwritten by X, M by its factors); partial
    pivoting.  Returns False (R half done) when M is singular."""
    n = M.shape[0]
    m = R.shape[1]
    for c in range(n):
        piv, best = _pivot(M, c)
        if best == 0.0:
            return False
        if piv != c:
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
def lu_factor(M: Array, piv: NDArray[np.int64]) -> bool:
    """In place LU of the small dense ``M`` with partial pivoting, for solving with
    :func:`lu_apply` as often as wanted (Rosenbrock's stages): rows swapped, ``piv``
    records them, L's multipliers below the diagonal.  False if a pivot is 0 or not
    finite."""
    n = M.shape[0]
    for c in range(n):
        p, best = _pivot(M, c)
        piv[c] = p
        if best == 0.0 or not math.isfinite(best):
            return False
        inv = 1.0 / M[c, c]
        for r in range(c + 1, n):
            f = M[r, c] * inv
            M[r, c] = f
            if f != 0.0:
                for j in range(c + 1, n):
                    M[r, j] -= f * M[c, j]
    return True


@njit(cache=True)
def lu_apply(M: Array, piv: NDArray[np.int64], b: Array) -> None:
    """Solve ``M x = b`` in place with the factors of :func:`lu_factor`."""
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


@njit(cache=True)
def norm1(A: Array) -> float:
    """The 1-norm (largest column sum of |a_ij|)."""
    n = A.shape[0]
    best = 0.0
    for j in range(A.shape[1]):
        s = 0.0
        for i in range(n):
            s += abs(A[i, j])
        best = max(best, s)
    return best


@njit(cache=True)
def expm_into(A: Array, W: Array, out: Array) -> None:
    """out = e^A by [7/7] Padé with scaling and squaring; W is a (5, n, n) workspace."""
    n = A.shape[0]
    nrm = norm1(A)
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
    matmul(X, X, X2)
    matmul(X2, X2, X4)
    matmul(X4, X2, X6)
    b = _PADE7
    for i in range(n):
        for j in range(n):
            T[i, j] = b[7] * X6[i, j] + b[5] * X4[i, j] + b[3] * X2[i, j]
            out[i, j] = b[6] * X6[i, j] + b[4] * X4[i, j] + b[2] * X2[i, j]  # V
        T[i, i] += b[1]
        out[i, i] += b[0]
    matmul(X, T, U)
    # P = V + U into out, Q = V - U into X2; solve Q R = P
    for i in range(n):
        for j in range(n):
            v = out[i, j]
            out[i, j] = v + U[i, j]
            X2[i, j] = v - U[i, j]
    lu_solve(X2, out)
    for _ in range(s):
        matmul(out, out, T)
        for i in range(n):
            for j in range(n):
                out[i, j] = T[i, j]


@njit(cache=True)
def expm(A: Array) -> Array:
    """Matrix exponential by [7/7] Padé with scaling and squaring (a new array)."""
    n = A.shape[0]
    out = np.empty((n, n))
    expm_into(A, np.empty((5, n, n)), out)
    return out


@njit(cache=True)
def balance(A: Array, B: Array, C: Array) -> None:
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


@njit(cache=True, inline="always")
def _step_m(
    PT: Array, d: Array, dn: Array, ry: Array, rv: Array, ra: Array, m: int
) -> tuple[float, float, float]:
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
def step6(
    PT: Array, d: Array, dn: Array, ry: Array, rv: Array, ra: Array
) -> tuple[float, float, float]:
    """One step of a stepping loop of order 6 (the paper's drive, unpadded):
    ``dn = PTᵀ d`` and the three rows' values ``(ry·dn, rv·dn, ra·dn)``."""
    values: tuple[float, float, float] = _step_m(PT, d, dn, ry, rv, ra, 6)
    return values


@njit(cache=True)
def step8(
    PT: Array, d: Array, dn: Array, ry: Array, rv: Array, ra: Array
) -> tuple[float, float, float]:
    """:func:`step6` for a loop padded with exact zeros to :data:`PAD` (= 8) states."""
    values: tuple[float, float, float] = _step_m(PT, d, dn, ry, rv, ra, PAD)
    return values


@njit(cache=True)
def stepn(
    PT: Array, d: Array, dn: Array, ry: Array, rv: Array, ra: Array
) -> tuple[float, float, float]:
    """:func:`step6` for any order (the loop's bounds at run time: not unrolled)."""
    values: tuple[float, float, float] = _step_m(PT, d, dn, ry, rv, ra, PT.shape[0])
    return values
