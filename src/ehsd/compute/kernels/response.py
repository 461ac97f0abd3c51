"""The response of a batch of continuous designs at its samples (first-order hold)."""

from __future__ import annotations

import numpy as np
from numba import prange

from ehsd.compute.jit import njit  # numba's njit, cached where the installation can write
from ehsd.compute.kernels.linalg import Array, balance, dot, expm

__all__ = ["grid_response"]


@njit(parallel=True, cache=True)
def grid_response(A: Array, B: Array, C: Array, h: Array, u: Array, out: Array) -> None:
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
        balance(Ai, Bi, Ci)
        M = np.zeros((n + 2, n + 2))
        for r in range(n):
            for c in range(n):
                M[r, c] = Ai[r, c] * h[i]
            M[r, n] = Bi[r] * h[i]
        M[n, n + 1] = 1.0
        E = expm(M)
        x = np.zeros(n)
        xn = np.empty(n)
        for k in range(K):
            for p_ in range(P):
                out[i, p_, k] = dot(Ci[p_], x)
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
