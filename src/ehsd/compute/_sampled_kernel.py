"""Compiled kernels (numba) of the sampled-data loop: a digital link, its output held.

Between two sample instants the held command ``δw`` is constant, so the plant's state
deviation ``d = x_p − x_p,ss`` and ``δw`` obey the autonomous system

.. math:: \\dot z = \\bar A z,\\qquad z = \\begin{bmatrix} d \\\\ δw \\end{bmatrix},\\qquad
          \\bar A = \\begin{bmatrix} A_p & B_p \\\\ 0 & 0 \\end{bmatrix},

and at each sample instant only the last component of ``z`` jumps (the digital link's new
output).  Each sample interval is cut into ``M`` sub-intervals ``h = T_s/M`` with
``h·ρ <= 2`` (ρ the plant's spectral radius), on which the solution is the Taylor series
of ``e^{\\bar A τ} z`` about the sub-interval's midpoint; the events of the step figures
are roots of those series.  The helpers (Padé exponential, balancing, Taylor rows) and
the events of an interval with the figures they make (``interval_events``,
``store_events``) are those of :mod:`ehsd.compute.kernels`; only the stepping loop,
which applies the link's update at the sample instants, the ITAE's lobes (accumulated
per sub-interval, in units of y_ss) and the ISE (a Stein sum) are this module's own.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ehsd.compute.jit import njit  # numba's njit, cached where the installation can write
from ehsd.compute.kernels import events
from ehsd.compute.kernels.events import TAIL, advance, candidates, interval_events, interval_tail
from ehsd.compute.kernels.linalg import (
    PAD,
    balance,
    dot,
    expm_into,
    matmul,
    matvec,
    norm1,
    step8,
    stepn,
)
from ehsd.compute.kernels.series import JMAX, rows_table, t_integral, taylor_order
from ehsd.compute.kernels.slots import F_ISE, F_ITAE, F_RHO, F_SIGMA, F_T_END, F_YSS, I_STABLE
from ehsd.compute.kernels.step import Grid, interval_work
from ehsd.compute.kernels.tail import expm_times
from ehsd.compute.reversal import MIN_RTOL

__all__ = ["LOOP_ARRAYS", "expm_many", "sampled_metrics", "sampled_response"]

#: The arrays of a batch of sampled-data loops, as :func:`sampled_metrics` and
#: :func:`sampled_response` take them (``loop``): ``(Ap, Bp, cy, cv, Ad, Bd, Cd, Dd, kfb)``.
LOOP_ARRAYS = ("Ap", "Bp", "cy", "cv", "Ad", "Bd", "Cd", "Dd", "kfb")


@njit(parallel=True, cache=True)
def expm_many(A, out):  # type: ignore[no-untyped-def]
    """out[i] = e^{A[i]} (the Padé [7/7] with scaling and squaring of
    :func:`~ehsd.compute.kernels.linalg.expm_into`), in parallel: scipy's batched expm
    loops over the batch in Python (14 µs a 7×7 matrix)."""
    n = A.shape[1]
    for i in prange(A.shape[0]):
        expm_into(A[i], np.empty((5, n, n)), out[i])


@njit(cache=True)
def _ise_rows(Ahh, c, M, half_h, out):  # type: ignore[no-untyped-def]
    """out = Q_{T_s} = Σ_{j<2M} (Φ^j)ᵀ Q_{h/2} Φ^j with Φ = e^{Ahh}, the Gram matrix of
    ∫_0^{T_s} (c z(τ))² dτ = z₀ᵀ Q z₀; ``Q_{h/2}`` by Van Loan's block exponential
    (Van Loan 1978) over the half sub-step, where ‖Ahh‖ is small."""
    n = Ahh.shape[0]
    H = np.zeros((2 * n, 2 * n))
    for r in range(n):
        for q in range(n):
            H[r, q] = -Ahh[q, r]
            H[n + r, n + q] = Ahh[r, q]
    # (h/2)·cᵀc in the upper right block (Ahh already carries the factor h/2)
    for r in range(n):
        for q in range(n):
            H[r, n + q] = c[r] * c[q] * half_h
    E = np.empty((2 * n, 2 * n))
    expm_into(H, np.empty((5, 2 * n, 2 * n)), E)
    Phh = E[n:, n:].copy()
    Q = np.empty((n, n))
    for r in range(n):
        for q in range(n):
            s = 0.0
            for p in range(n):
                s += Phh[p, r] * E[p, n + q]
            Q[r, q] = s
    # symmetrise, then Horner: out = Q + Φᵀ out Φ, 2M times
    for r in range(n):
        for q in range(r + 1, n):
            m = 0.5 * (Q[r, q] + Q[q, r])
            Q[r, q] = m
            Q[q, r] = m
    T1 = np.empty((n, n))
    T2 = np.empty((n, n))
    for r in range(n):
        for q in range(n):
            out[r, q] = Q[r, q]
    PhT = Phh.T.copy()
    for _ in range(2 * M - 1):
        matmul(out, Phh, T1)
        matmul(PhT, T1, T2)
        for r in range(n):
            for q in range(n):
                out[r, q] = Q[r, q] + T2[r, q]


@njit(cache=True)
def _ise_sum(Q, Tin, Tend, Ms, na, S0):  # type: ignore[no-untyped-def]
    """∫_0^∞ (y − y_ss)² dt = Σ_j z_jᵀ Q z_j = S_0ᵀ P S_0 with P = Σ_j 𝒯^{jT} Q 𝒯^j and
    𝒯 = T_end T_in^{M−1} the transition over one sample: the Stein equation summed by
    doubling (P ← P + AᵀPA, A ← A², 2^i terms after i steps)."""
    npad = Tin.shape[0]
    A = Tend.copy()
    W = np.empty((npad, npad))
    for _ in range(Ms - 1):
        matmul(A, Tin, W)
        for r in range(npad):
            for c in range(npad):
                A[r, c] = W[r, c]
    P = np.zeros((npad, npad))
    for r in range(na):
        for c in range(na):
            P[r, c] = Q[r, c]
    W2 = np.empty((npad, npad))
    AT = np.empty((npad, npad))
    for _ in range(80):
        matmul(P, A, W)
        for r in range(npad):
            for c in range(npad):
                AT[r, c] = A[c, r]
        matmul(AT, W, W2)
        for r in range(npad):
            for c in range(npad):
                P[r, c] += W2[r, c]
        matmul(A, A, W)
        for r in range(npad):
            for c in range(npad):
                A[r, c] = W[r, c]
        if norm1(A) < 1e-10:  # the next terms are below 1e-20 of P's
            break
    total = 0.0
    for r in range(npad):
        s = 0.0
        for c in range(npad):
            s += P[r, c] * S0[c]
        total += S0[r] * s
    return total


@njit(cache=True)
def _augmented(Ap, Bp, cy0, cv0):  # type: ignore[no-untyped-def]
    """The plant with its held command as a last state, balanced: ``(Aa, sc, rows)``,
    ``Aa`` (n + 1, n + 1), ``sc`` the balancing's scale of each state (z'_j = z_j·sc_j)
    and ``rows`` (2, n + 1) the rows of the displacement and the velocity."""
    n = Ap.shape[0]
    na = n + 1
    Aa = np.zeros((na, na))
    for r in range(n):
        for c in range(n):
            Aa[r, c] = Ap[r, c]
        Aa[r, n] = Bp[r]
    sc = np.ones(na)  # becomes 1/f_j: z'_j = z_j·sc_j
    rows = np.zeros((2, na))
    for r in range(n):
        rows[0, r] = cy0[r]
        rows[1, r] = cv0[r]
    balance(Aa, sc, rows)
    return Aa, sc, rows


@njit(cache=True)
def _sampled_grid(yss, Ts, rho, r_cl, settings, of):  # type: ignore[no-untyped-def]
    """The grid of one design: ``(grid, Ms)``, ``Ms`` sub-intervals a sample;
    ``grid.K = 0`` where the span would need more than ``k_max`` intervals (then only
    y_ss, σ, ρ and the span are stored in ``of``)."""
    band, rtol_abs, rtol_rel, decay_L, rho_h, k_min, k_max = settings
    rtol = rtol_abs / abs(yss) if rtol_abs > 0.0 else rtol_rel
    rtol = max(rtol, MIN_RTOL)
    # the decay rate of the discrete loop: |λ|^k = e^{−σ t_k}
    if r_cl > 0.0:
        sigma = -math.log(r_cl) / Ts
    else:
        sigma = max(rho, 1.0 / Ts)
    sigma = min(sigma, max(rho, 1.0 / Ts))
    Ms = max(1, math.ceil(Ts * rho / rho_h))
    h = Ts / Ms
    t_end = decay_L / sigma
    K = max(math.ceil(t_end / h), k_min)
    of[F_SIGMA] = sigma
    of[F_RHO] = rho
    if K > k_max:
        of[F_T_END] = t_end
        K = 0
    return Grid(K, h, 0, band, rtol, sigma, rho, yss), Ms


@njit(cache=True)
def _sub_series(Aa, h, yss, cy, cv, work):  # type: ignore[no-untyped-def]
    """The propagators over h/2 (into ``work.phi_half``) and h, the Taylor rows
    (``work.rows_e``, ``work.rows_v``) and the rows ``(w0, w1)`` of ∫ (t_k + τ)·e over a
    sub-interval on the state at its start.  Returns ``(Ahh, Phi, J, w0, w1)``, Ahh = Aa·h/2."""
    na = Aa.shape[0]
    Ahh = np.empty((na, na))
    for r in range(na):
        for c in range(na):
            Ahh[r, c] = Aa[r, c] * (0.5 * h)
    Phh = work.phi_half
    expm_into(Ahh, np.empty((5, na, na)), Phh)
    Phi = np.empty((na, na))
    matmul(Phh, Phh, Phi)
    J = min(taylor_order(norm1(Ahh)), JMAX)
    Ry = work.rows_e
    rows_table(cy, Ahh, J, 1.0 / yss, Ry)
    rows_table(cv, Ahh, J, 1.0 / yss, work.rows_v)
    # ∫ over a sub-interval of (t_k + τ)·e: rows on the midpoint state, moved to its start
    W0m = np.zeros(na)
    W1m = np.zeros(na)
    for j in range(J + 1):
        for r in range(na):
            if j % 2 == 0:
                W0m[r] += Ry[j, r] / (j + 1)
            else:
                W1m[r] += Ry[j, r] / (j + 2)
    W0 = np.zeros(na)
    W1 = np.zeros(na)
    for c in range(na):
        s0 = 0.0
        s1 = 0.0
        for r in range(na):
            s0 += W0m[r] * Phh[r, c]
            s1 += W1m[r] * Phh[r, c]
        W0[c] = s0
        W1[c] = s1
    return Ahh, Phi, J, W0, W1


@njit(cache=True)
def _transitions(Phi, cy, sc, Ad, Bd, Cd, Dd, kfb):  # type: ignore[no-untyped-def]
    """The transitions of the stepping loop's state S = [z; x_l] (x_l: the link's state
    for the next sample), padded to a compile-time size for the unrolled step:
    ``(U, Tin, Tend)``, the update at a sample instant, a sub-step inside a sample
    interval, and the last sub-step with the next sample's update."""
    na = Phi.shape[0]
    n = na - 1
    m = Ad.shape[0]
    p = na + m
    npad = PAD if p <= PAD else p
    U = np.zeros((npad, npad))  # the update at a sample instant
    for r in range(npad):
        U[r, r] = 1.0
    # e_k = −k_fb·y-deviation; w_k = C_d x_l + D_d e_k; x_l ← A_d x_l + B_d e_k
    U[n, n] = 0.0
    for c in range(n):
        U[n, c] = -kfb * Dd * cy[c] * sc[n]
        for r in range(m):
            U[na + r, c] = -kfb * Bd[r] * cy[c]
    for r in range(m):
        U[n, na + r] = Cd[r] * sc[n]
        for c in range(m):
            U[na + r, na + c] = Ad[r, c]
    Tin = np.zeros((npad, npad))  # a sub-step inside a sample interval
    for r in range(npad):
        Tin[r, r] = 1.0
    for r in range(na):
        for c in range(na):
            Tin[r, c] = Phi[r, c]
    Tend = np.empty((npad, npad))  # the last sub-step, the next sample's update included
    matmul(U, Tin, Tend)
    return U, Tin, Tend


@njit(cache=True)
def _run_sampled(grid, Ms, PTin, PTend, PV, work):  # type: ignore[no-untyped-def]
    """The stepping loop from the first sample: the events of every sub-interval and the
    ITAE's lobes (÷ y_ss).  ``PV`` holds the loop's padded vectors: the rows of the
    error, the velocity, its slope and the ITAE's (0 … 4), the state S at the
    sub-interval's start (5) and at its end (6).  Returns ``(k, fig, itae)``."""
    K, h, J, band, rtol, sigma, rho, _yss = grid
    npad = PTin.shape[0]
    na = work.phi_half.shape[0]
    # the rows of the error, the velocity and (h/2)·dv/dt ÷ y_ss (its sign at the
    # sub-interval's ends) and of the ITAE; the state at the sub-interval's start and end
    ry, rv, ra, w0, w1, S, Sn = PV[0], PV[1], PV[2], PV[3], PV[4], PV[5], PV[6]
    z = S[:na]
    coef_e = work.coef_e  # the record's arrays bound once, not looked up per interval
    zeros = work.pieces[4]
    e0 = -1.0
    v0 = 0.0
    a0 = 0.0
    vsign = 0.0
    fig = events.figures_at_rest()
    itae = 0.0
    lobe = 0.0  # ∫ t·e since the last zero of e (÷ y_ss)
    have_zero = False
    env = 0.0
    sub = 0
    inv_rho = 1.0 / rho
    leak = math.exp(-sigma * h)
    k = -1
    while True:
        k += 1
        if k >= K:
            t_now = k * h
            rest = env * (t_now / sigma + 1.0 / (sigma * sigma))
            open_itae = have_zero and rest > 1e-7 * (itae + abs(lobe))
            if k >= 8 * K or not (env > TAIL or open_itae):
                break
        # a counter, not k % M, and no conditional array expression: both cost more
        # than the unrolled step itself
        sub += 1
        if sub == Ms:
            sub = 0
            if npad == PAD:
                e1, v1, a1 = step8(PTend, S, Sn, ry, rv, ra)
            else:
                e1, v1, a1 = stepn(PTend, S, Sn, ry, rv, ra)
        elif npad == PAD:
            e1, v1, a1 = step8(PTin, S, Sn, ry, rv, ra)
        else:
            e1, v1, a1 = stepn(PTin, S, Sn, ry, rv, ra)
        tk = k * h
        piece = h * ((tk + 0.5 * h) * dot(w0, S) + 0.5 * h * dot(w1, S))
        flags = candidates(e0, e1, v0, v1, a0, a1, vsign, band)
        nz = 0
        Je = 0
        if flags[0] or flags[1] or flags[2] or flags[3]:
            ends = (e0, e1, v0, v1, a0, a1)
            nz, Je, fig = interval_events(k, h, band, rtol, ends, vsign, flags, z, J, work, fig)
        fig = interval_tail(fig, e1, v1, band)
        # ∫ t·e over the sub-interval, a lobe closed at each zero of the error
        done = 0.0  # ∫ t·e from the sub-interval's start to its last zero so far
        for iz in range(nz):
            upto = h * t_integral(coef_e, Je, tk, h, zeros[iz])
            lobe += upto - done
            itae += abs(lobe)
            lobe = 0.0
            done = upto
            have_zero = True
        lobe += piece - done
        vsign = advance(S, Sn, v1, vsign)
        e0 = e1
        v0 = v1
        a0 = a1
        env = max(env * leak, abs(e1), abs(v1) * inv_rho)
    itae += abs(lobe)
    return k, fig, itae


@njit(cache=True)
def _one_sampled(loop, d0, xl0, yss, Ts, rho, r_cl, settings, of, oi):  # type: ignore[no-untyped-def]
    """Figures of one stable sampled-data design; see :func:`sampled_metrics`."""
    Ap, Bp, cy0, cv0, Ad, Bd, Cd, Dd, kfb = loop
    n = Ap.shape[0]
    m = Ad.shape[0]
    na = n + 1
    oi[I_STABLE] = 1
    of[F_YSS] = yss
    if yss == 0.0 or not math.isfinite(yss):
        return
    grid, Ms = _sampled_grid(yss, Ts, rho, r_cl, settings, of)
    if grid.K == 0:
        return
    h = grid.h
    # augmented plant, balanced (exact similarity by powers of two)
    Aa, sc, rows = _augmented(Ap, Bp, cy0, cv0)
    cy = rows[0].copy()
    cv = rows[1].copy()
    work = interval_work(na)
    Ahh, Phi, J, W0, W1 = _sub_series(Aa, h, yss, cy, cv, work)
    grid = Grid(grid.K, h, J, grid.band, grid.rtol, grid.sigma, grid.rho, yss)
    # Gram matrix of the ISE over one sample interval
    Q = np.empty((na, na))
    _ise_rows(Ahh, cy, Ms, 0.5 * h, Q)
    U, Tin, Tend = _transitions(Phi, cy, sc, Ad, Bd, Cd, Dd, kfb)
    npad = U.shape[0]
    # the vectors of the loop, padded with exact zeros
    PV = np.zeros((8, npad))
    for r in range(na):
        PV[0, r] = work.rows_e[0, r]
        PV[1, r] = work.rows_v[0, r]
        PV[2, r] = work.rows_v[1, r]
        PV[3, r] = W0[r]
        PV[4, r] = W1[r]
    Sn = PV[6]
    for r in range(n):
        Sn[r] = d0[r] * sc[r]
    for r in range(m):
        Sn[na + r] = xl0[r]
    matvec(U, Sn, PV[5])  # the first sample, at t = 0
    S0 = PV[5].copy()
    for j in range(5):
        work.zigzag[j] = 0.0
    k, fig, itae = _run_sampled(grid, Ms, Tin.T.copy(), Tend.T.copy(), PV, work)
    events.store_events(fig, work.zigzag, grid.rtol, k, h, of, oi)
    of[F_ITAE] = itae * abs(yss)
    of[F_ISE] = _ise_sum(Q, Tin, Tend, Ms, na, S0)


@njit(parallel=True, cache=True)
def sampled_metrics(loop, d0, xl0, yss, Ts, rho, r_cl, stable, settings, nthreads, out_f, out_i):  # type: ignore[no-untyped-def]
    """Exact step figures of N sampled-data designs (the slots of
    :func:`ehsd.compute.kernels.step_metrics`).

    ``loop = (Ap, Bp, cy, cv, Ad, Bd, Cd, Dd, kfb)`` (:data:`LOOP_ARRAYS`): ``Ap``
    (N, n, n), ``Bp``, ``cy``, ``cv`` (N, n) the continuous plant from the held command
    [V] to the piston's displacement and velocity; ``Ad`` (N, m, m), ``Bd``, ``Cd``
    (N, m), ``Dd`` (N,) the digital link (delay included) from the sampled error to the
    command; ``kfb`` (N,) the gauge.  ``d0`` (N, n) and ``xl0`` (N, m) are the initial
    deviations from the loop's fixed point (``−x_ss``), ``yss`` (N,) its displacement;
    ``Ts`` (N,) the sample time, ``rho`` (N,) the plant's spectral radius (sets the
    sub-step), ``r_cl`` (N,) the closed-loop transition matrix's spectral radius (sets
    the span ``decay_L/σ``, ``σ = −ln r_cl / T_s``), ``stable`` (N,) the verdict.
    ``settings = (band, rtol_abs, rtol_rel, decay_L, rho_h, k_min, k_max)`` as for
    :func:`~ehsd.compute.kernels.step_metrics`.
    """
    Ap, Bp, cy, cv, Ad, Bd, Cd, Dd, kfb = loop
    N = Ap.shape[0]
    T = min(N, 4 * nthreads)
    for t in prange(T):
        for i in range(t, N, T):
            for j in range(out_f.shape[1]):
                out_f[i, j] = np.nan
            for j in range(out_i.shape[1]):
                out_i[i, j] = 0
            if not stable[i]:
                continue
            one = (Ap[i], Bp[i], cy[i], cv[i], Ad[i], Bd[i], Cd[i], Dd[i], kfb[i])
            _one_sampled(
                one, d0[i], xl0[i], yss[i], Ts[i], rho[i], r_cl[i], settings, out_f[i], out_i[i]
            )


@njit(cache=True)
def _one_response(one, U, Ts, t, out_y, out_v, out_w):  # type: ignore[no-untyped-def]
    """The response of one loop (see :func:`sampled_response`)."""
    Ap, Bp, cy, cv, Ad, Bd, Cd, Dd, kfb = one
    n = Ap.shape[0]
    m = Ad.shape[0]
    na = n + 1
    K = t.size
    Aa, sc, rows = _augmented(Ap, Bp, cy, cv)
    WS = np.empty((5, na, na))
    Phi = np.empty((na, na))
    At = np.empty((na, na))  # A·s, the argument of each exponential
    expm_times(Aa, Ts, At, WS, Phi)
    E = np.empty((na, na))
    Ed = np.empty((na, na))
    z = np.zeros(na)
    zn = np.empty(na)
    zc = np.empty(na)  # the state at the previous output time, inside interval jk
    xl = np.zeros(m)
    xln = np.empty(m)
    ks = -1  # samples applied so far: z holds the state at t_ks
    jk = -1
    w = 0.0
    tau_prev = -1.0
    dt_prev = -1.0
    for j in range(K):
        kj = math.floor(t[j] / Ts + 1e-9)
        while ks < kj:
            if ks >= 0:
                matvec(Phi, z, zn)
                for r in range(na):
                    z[r] = zn[r]
            ks += 1
            ek = U - kfb * dot(rows[0], z)
            w = Dd * ek
            for r in range(m):
                w += Cd[r] * xl[r]
            for r in range(m):
                s = Bd[r] * ek
                for c in range(m):
                    s += Ad[r, c] * xl[c]
                xln[r] = s
            for r in range(m):
                xl[r] = xln[r]
            z[n] = w * sc[n]
        if kj != jk:
            # the first output time of a sample interval: from the sample instant
            tau = t[j] - kj * Ts
            if tau != tau_prev:
                expm_times(Aa, tau, At, WS, E)
                tau_prev = tau
            matvec(E, z, zc)
            jk = kj
        else:
            # the next one in the same interval: on from the previous (a uniform grid
            # needs one exponential; a step equal to 1e-10 relative counts as equal)
            dtj = t[j] - t[j - 1]
            if dtj > 0.0:
                if abs(dtj - dt_prev) > 1e-10 * dtj:
                    expm_times(Aa, dtj, At, WS, Ed)
                    dt_prev = dtj
                matvec(Ed, zc, zn)
                for r in range(na):
                    zc[r] = zn[r]
        out_y[j] = dot(rows[0], zc)
        out_v[j] = dot(rows[1], zc)
        out_w[j] = w


@njit(parallel=True, cache=True)
def sampled_response(loop, U, Ts, t, out_y, out_v, out_w):  # type: ignore[no-untyped-def]
    """Exact response from rest of N sampled-data loops to a step ``U`` (N,) [V], at the
    times ``t`` (K,) (sorted, >= 0): displacement, velocity and held command.

    ``loop`` as for :func:`sampled_metrics`, ``Ts`` (N,) the sample times.  The loop runs
    from sample to sample on absolute states (so an unstable design is simulated too);
    at a time ``t = t_k + τ`` the plant's state is ``[x; w] ← e^{\\bar A τ}[x_k; w_k]``
    for the first time of each sample interval and ``e^{\\bar A Δt}`` on from the
    previous time after it (a uniform grid needs two exponentials per distinct phase,
    not one per point).
    """
    Ap, Bp, cy, cv, Ad, Bd, Cd, Dd, kfb = loop
    for i in prange(Ap.shape[0]):
        one = (Ap[i], Bp[i], cy[i], cv[i], Ad[i], Bd[i], Cd[i], Dd[i], kfb[i])
        _one_response(one, U[i], Ts[i], t, out_y[i], out_v[i], out_w[i])
