"""The step figures of a batch of continuous designs: the drivers of the stepping loop.

The step response on the grid is exact: ``d_{k+1} = Φ d_k`` with ``d = x − x_ss`` and
``Φ = e^{A h}``; between samples the events are roots of the interval's Taylor series
(:mod:`ehsd.compute.kernels.events`).  Every design runs start to finish in one compiled
call, in parallel over designs (:func:`step_metrics`), with one set of work arrays per
thread (:class:`StepWork`); there is no Python loop per design or per time step.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import prange
from numpy.typing import NDArray

from ehsd.compute.jit import UNCOUNTED, njit
from ehsd.compute.kernels.events import (
    EXTREMA,
    TAIL,
    IntervalWork,
    advance,
    candidates,
    figures_at_rest,
    interval_events,
    interval_tail,
    store_events,
)
from ehsd.compute.kernels.linalg import (
    PAD,
    balance,
    dot,
    expm_into,
    lu_solve,
    matmul,
    matvec,
    norm1,
    step6,
    step8,
    stepn,
)
from ehsd.compute.kernels.poly import (
    ise,
    poly_decay_rate,
    poly_hurwitz,
    poly_rho_bound,
    poly_step_radius,
)
from ehsd.compute.kernels.series import (
    JMAX,
    coefficients,
    horner,
    rows_table,
    t_integral,
    taylor_order,
)
from ehsd.compute.kernels.slots import F_ISE, F_ITAE, F_RHO, F_SIGMA, F_T_END, F_YSS, I_STABLE
from ehsd.compute.kernels.tail import (
    JUMP_SPAN,
    REAL_CHECK,
    expm_times,
    mode_alone,
    real_tail,
    slow_mode,
    tail_jump,
)
from ehsd.compute.reversal import MIN_RTOL

__all__ = ["Grid", "StepWork", "interval_work", "step_metrics", "step_metrics_serial"]

Array = NDArray[np.float64]


class Grid(NamedTuple):
    """The grid of one design's stepping loop, and the scalars its events need."""

    #: The nominal number of intervals.
    K: int
    #: The interval [s].
    h: float
    #: The degree of the Taylor series between samples.
    J: int
    #: The settling band ÷ |y_ss|.
    band: float
    #: The reversal count's hysteresis ÷ |y_ss|.
    rtol: float
    #: σ*, the slowest decay rate [1/s].
    sigma: float
    #: ρ, the bound of the spectral radius [1/s].
    rho: float
    #: The steady state of the displacement [m].
    yss: float


class StepWork(NamedTuple):
    """The work arrays of one thread of :func:`step_metrics`, for designs of order ``n``;
    ``npad`` is the order of the stepping loop (:data:`~.linalg.PAD` at the least, but 6
    unpadded)."""

    #: (n, n) the design's A, balanced.
    a: Array
    #: (n,) its input column B (the step's), balanced.
    b: Array
    #: (2, n) its output rows of the displacement y and the velocity v, balanced.
    rows: Array
    #: (n,) the steady state x_ss.
    x_ss: Array
    #: (n, n) the matrix :func:`~.linalg.lu_solve` factors in place.
    lu: Array
    #: (n, 1) the right-hand side that :func:`~.linalg.lu_solve` overwrites with the solution.
    rhs: Array
    #: (n, n) A·h/2.
    a_half: Array
    #: (n, n) Φ = e^{A h}, the step over one interval.
    phi: Array
    #: (5, n, n) the scratch of :func:`~.linalg.expm_into`.
    expm: Array
    #: (n, n) A·s, the argument of :func:`~.tail.expm_times`.
    scaled: Array
    #: (n, n) e^{A P} over one period of the slow mode (:func:`~.tail.slow_mode`).
    phi_period: Array
    #: (n, n) e^{A m P} over the m periods a tail jump skips.
    phi_jump: Array
    #: (2, n) c_y A⁻¹ and c_y A⁻²: the rows of the ITAE's antiderivative.
    itae_rows: Array
    #: (n,) scratch.
    tmp: Array
    #: (npad, npad) Φᵀ, padded with exact zeros.
    step_t: Array
    #: (npad,) the state deviation d = x − x_ss at the interval's start.
    d: Array
    #: (npad,) at its end.
    d_next: Array
    #: (npad,) the error's row ÷ y_ss.
    row_e: Array
    #: (npad,) the velocity's row ÷ y_ss.
    row_v: Array
    #: (npad,) h/2·dv/dt ÷ y_ss: the slope of the velocity's series at θ = 0.
    row_a: Array
    #: The arrays of the events between two samples.
    interval: IntervalWork


@njit(cache=True)
def interval_work(n):  # type: ignore[no-untyped-def]
    """New work arrays for the events of the intervals of a state of order ``n``."""
    return IntervalWork(
        np.empty((n, n)),
        np.empty((JMAX + 1, n)),
        np.empty((JMAX + 1, n)),
        np.empty(n),
        np.empty(JMAX + 1),
        np.empty(JMAX + 1),
        np.empty(JMAX + 1),
        np.empty((5, 3)),
        np.empty(5),
    )


@njit(cache=True)
def _step_work(n):  # type: ignore[no-untyped-def]
    """New :class:`StepWork` for designs of order ``n``."""
    npad = n if n == 6 else max(n, PAD)  # the paper's order runs unpadded
    return StepWork(
        np.empty((n, n)),
        np.empty(n),
        np.empty((2, n)),
        np.empty(n),
        np.empty((n, n)),
        np.empty((n, 1)),
        np.empty((n, n)),
        np.empty((n, n)),
        np.empty((5, n, n)),
        np.empty((n, n)),
        np.empty((n, n)),
        np.empty((n, n)),
        np.empty((2, n)),
        np.empty(n),
        np.empty((npad, npad)),
        np.empty(npad),
        np.empty(npad),
        np.empty(npad),
        np.empty(npad),
        np.empty(npad),
        interval_work(n),
    )


@njit(cache=True, **UNCOUNTED)
def _steady_state(A0, b0, cy0, cv0, ws):  # type: ignore[no-untyped-def]
    """Balance the design into ``ws`` and solve its steady state ``ws.x_ss``; returns
    y_ss (NaN when A is singular)."""
    n = A0.shape[0]
    for r in range(n):
        ws.b[r] = b0[r]
        ws.rows[0, r] = cy0[r]
        ws.rows[1, r] = cv0[r]
        for c in range(n):
            ws.a[r, c] = A0[r, c]
    balance(ws.a, ws.b, ws.rows)
    for r in range(n):
        for c in range(n):
            ws.lu[r, c] = ws.a[r, c]
        ws.rhs[r, 0] = -ws.b[r]
    if not lu_solve(ws.lu, ws.rhs):
        return np.nan
    for r in range(n):
        ws.x_ss[r] = ws.rhs[r, 0]
    return dot(ws.rows[0], ws.x_ss)


@njit(cache=True, **UNCOUNTED)
def _itae_rows(ws, n):  # type: ignore[no-untyped-def]
    """ws.itae_rows = (c_y A⁻¹, c_y A⁻²), by two solves with Aᵀ."""
    for r in range(n):
        for c in range(n):
            ws.lu[r, c] = ws.a[c, r]
        ws.rhs[r, 0] = ws.rows[0, r]
    lu_solve(ws.lu, ws.rhs)
    for r in range(n):
        ws.itae_rows[0, r] = ws.rhs[r, 0]
        for c in range(n):
            ws.lu[r, c] = ws.a[c, r]
    lu_solve(ws.lu, ws.rhs)
    for r in range(n):
        ws.itae_rows[1, r] = ws.rhs[r, 0]


@njit(cache=True, **UNCOUNTED)
def _prepare_series(ws, n, h, yss):  # type: ignore[no-untyped-def]
    """The propagators over h/2 and h, the Taylor rows of the error and the velocity and
    the padded copies of the stepping loop (pad entries exactly zero), from rest;
    returns the series' degree J."""
    # the series between samples are taken about the interval's midpoint: in the
    # variable σ = 2θ − 1 ∈ [−1, 1] their terms fall like ‖A h/2‖^j / j!
    work = ws.interval
    for r in range(n):
        for c in range(n):
            ws.a_half[r, c] = ws.a[r, c] * (0.5 * h)
    expm_into(ws.a_half, ws.expm, work.phi_half)
    matmul(work.phi_half, work.phi_half, ws.phi)
    J = min(taylor_order(norm1(ws.a_half)), JMAX)
    # Taylor rows of the normalised error and velocity: R[j] = c (A h/2)^j / j! / y_ss
    rows_table(ws.rows[0], ws.a_half, J, 1.0 / yss, work.rows_e)
    rows_table(ws.rows[1], ws.a_half, J, 1.0 / yss, work.rows_v)
    npad = ws.step_t.shape[0]
    for r in range(npad):
        ws.d[r] = 0.0
        ws.row_e[r] = 0.0
        ws.row_v[r] = 0.0
        ws.row_a[r] = 0.0
        for c in range(npad):
            ws.step_t[r, c] = 0.0
    for r in range(n):
        ws.d[r] = -ws.x_ss[r]
        ws.row_e[r] = work.rows_e[0, r]
        ws.row_v[r] = work.rows_v[0, r]
        ws.row_a[r] = work.rows_v[1, r]  # h·dv/dt: the slope of the velocity series at θ = 0
        for c in range(n):
            ws.step_t[c, r] = ws.phi[r, c]
    for j in range(5):
        work.zigzag[j] = 0.0  # zigzag state: direction, extreme, min, max, count
    return J


@njit(cache=True, inline="always")
def _jump(ws, n, grid, mode, nz, kt, e_ext, env, Fprev, itae, fig):  # type: ignore[no-untyped-def]
    """Where only the slow pair is left (Φ_P d = q d), step over whole periods of it
    (:func:`~.tail.tail_jump`) and land the state ``ws.d_next`` there.  A whole period of
    the pair alone has been stepped, so its extrema and velocity minima are in the
    figures (top, back, mn, vlow) and every later one is smaller: the jumps only have to
    count them.  Returns ``(m, t_stop, Fprev, itae, env, fig, kt, (e1, v1, a1))``, ``m``
    as there; the values at the interval's end are those of the landed state."""
    K, h, J, band, rtol, sigma, rho, yss = grid
    work = ws.interval
    no = (0.0, 0.0, 0.0)
    E = abs(e_ext)
    if math.isnan(fig[0]) or math.isnan(fig[1]):
        return 0, 0.0, Fprev, itae, env, fig, kt, no
    if not mode_alone(
        ws.phi_period, ws.d_next[:n], ws.tmp, mode.factor, ws.row_e, ws.row_v, rho, E
    ):
        return 0, 0.0, Fprev, itae, env, fig, kt, no
    # the velocity at the (last) zero, from its series
    Jw = coefficients(work.rows_v, work.d_mid, J, work.coef_v)
    vz, _g = horner(work.coef_v, Jw, work.pieces[4, nz - 1])
    tz = (kt + 0.5 * (work.pieces[4, nz - 1] + 1.0)) * h
    m, t_stop, Fprev, itae, env, fig = tail_jump(
        kt,
        h,
        K,
        band,
        rtol,
        sigma,
        mode,
        E,
        fig[3],
        env,
        Fprev,
        itae,
        tz,
        vz * yss,
        work.zigzag,
        fig,
    )
    if m <= 0:
        return m, t_stop, Fprev, itae, env, fig, kt, no
    # land: the state m periods on, exactly (the other modes decay as they do), and the
    # values at the interval's end from it
    expm_times(ws.a, m * mode.period, ws.scaled, ws.expm, ws.phi_jump)
    matvec(ws.phi_jump, ws.d_next[:n], ws.tmp)
    e1 = 0.0
    v1 = 0.0
    a1 = 0.0
    for r in range(n):
        ws.d_next[r] = ws.tmp[r]
        e1 += ws.row_e[r] * ws.tmp[r]
        v1 += ws.row_v[r] * ws.tmp[r]
        a1 += ws.row_a[r] * ws.tmp[r]
    kt += m * mode.period / h
    return m, t_stop, Fprev, itae, env, fig, kt, (e1, v1, a1)


@njit(cache=True, **UNCOUNTED)
def _run(ws, n, grid, mode):  # type: ignore[no-untyped-def]
    """The stepping loop of one design from rest (``ws`` prepared by
    :func:`_prepare_series`): the events of every interval, the ITAE's lobes, the tail
    (:class:`~.tail.SlowMode`).  Returns ``(k, kt, fig, itae, Fprev, have_r12,
    t_stop)``: the intervals run and the time reached ÷ h, the figures, the ITAE so far
    and its antiderivative at the last zero (if any: ``have_r12``), and the end of a
    span finished in closed form (else negative)."""
    K, h, J, band, rtol, sigma, rho, yss = grid
    work = ws.interval
    npad = ws.step_t.shape[0]
    PT, d8, dn8, ry8, rv8, ra8 = ws.step_t, ws.d, ws.d_next, ws.row_e, ws.row_v, ws.row_a
    d = d8[:n]
    # the arrays of the ITAE's lobes bound once: a look-up in the records per interval
    # (or a helper taking them) costs a third of the stepping loop's time (measured)
    r1 = ws.itae_rows[0]
    r2 = ws.itae_rows[1]
    x_ss = ws.x_ss
    coef_e = work.coef_e
    zeros = work.pieces[4]
    e0 = -1.0
    v0 = 0.0
    a0 = 0.0
    vsign = 0.0
    fig = figures_at_rest()
    have_r12 = False
    Fprev = 0.0  # ITAE antiderivative F(t) = C(tA^-1 - A^-2)d(t) at the last zero of e
    itae = 0.0
    # peak-hold of |e|/|y_ss| leaking at the slowest decay rate: an envelope of the error
    env = 0.0
    leak = math.exp(-sigma * h)
    e_ext = 0.0  # the last extremum of e
    t_stop = -1.0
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
            e1, v1, a1 = step6(PT, d8, dn8, ry8, rv8, ra8)
        elif npad == PAD:
            e1, v1, a1 = step8(PT, d8, dn8, ry8, rv8, ra8)
        else:
            e1, v1, a1 = stepn(PT, d8, dn8, ry8, rv8, ra8)
        flags = candidates(e0, e1, v0, v1, a0, a1, vsign, band)
        nz = 0
        Je = 0
        if flags[0] or flags[1] or flags[2] or flags[3]:
            extrema_before = fig[EXTREMA]
            ends = (e0, e1, v0, v1, a0, a1)
            nz, Je, fig = interval_events(kt, h, band, rtol, ends, vsign, flags, d, J, work, fig)
            if fig[EXTREMA] > extrema_before:
                e_ext = work.pieces[3, fig[EXTREMA] - extrema_before - 1]
        fig = interval_tail(fig, e1, v1, band)
        for iz in range(nz):
            # a lobe of the ITAE closed at each zero: F(t) = C(tA⁻¹ − A⁻²)d(t), |ΔF| added
            if not have_r12:
                # rows C A^-1 and C A^-2 of the ITAE antiderivative, once
                _itae_rows(ws, n)
                have_r12 = True
                Fprev = dot(r2, x_ss)  # F(0) = -C A^-2 d0 with d0 = -x_ss
            tk = kt * h
            Fz = tk * dot(r1, d) - dot(r2, d) + yss * h * t_integral(coef_e, Je, tk, h, zeros[iz])
            itae += abs(Fz - Fprev)
            Fprev = Fz
        t_b = (kt + 1.0) * h
        if mode.real and k % REAL_CHECK == 0 and t_b >= mode.t_pure and e1 != 0.0:
            if e1 * v1 < 0.0 and mode_alone(
                ws.phi_period, dn8[:n], ws.tmp, mode.factor, ry8, rv8, rho, abs(e1)
            ):
                fig = real_tail(fig, t_b, e1, band, mode.decay)
                t_stop = max(K * h, t_b + (math.log(env / TAIL) / sigma if env > TAIL else 0.0))
                break
        if mode.oscillatory and nz > 0 and t_b >= mode.t_pure + mode.period and e_ext != 0.0:
            m, t_jump, Fprev, itae, env, fig, kt, landed = _jump(
                ws, n, grid, mode, nz, kt, e_ext, env, Fprev, itae, fig
            )
            if m < 0:
                t_stop = t_jump
                break
            if m > 0:
                e1, v1, a1 = landed
        vsign = advance(d8, dn8, v1, vsign)
        e0 = e1
        v0 = v1
        a0 = a1
        env = max(env * leak, abs(e1), abs(v1) / rho)
    return k, kt, fig, itae, Fprev, have_r12, t_stop


@njit(cache=True)
def _grid(p, yss, t_final, n_int, settings, of):  # type: ignore[no-untyped-def]
    """The grid of a stable design with the characteristic polynomial ``p`` (see
    :func:`step_metrics`); ``K = 0`` where the design gets no figures beyond y_ss, which
    are then stored in ``of``."""
    band, rtol_abs, rtol_rel, decay_L, rho_h, k_min, k_max, max_span = settings
    # the hysteresis of the reversal count in units of |y_ss|: a length, or a fraction
    rtol = rtol_abs / abs(yss) if rtol_abs > 0.0 else rtol_rel
    rtol = max(rtol, MIN_RTOL)
    rho = poly_rho_bound(p)
    sigma = poly_decay_rate(p, rho)
    rho_s = poly_step_radius(p, rho)
    t_end = t_final if t_final > 0.0 else decay_L / sigma
    need = math.ceil(t_end * rho_s / rho_h) if n_int <= 0 else n_int
    K = 0
    if t_final <= 0.0 and (t_end > max_span or need > k_max):
        # too slow to matter (a tuner's outlier), or a mode so slow next to the fastest
        # that the grid would exceed k_max intervals (a PID's integrator with k_i -> 0):
        # stable, but no figures beyond y_ss rather than figures from too coarse a grid
        of[F_YSS] = yss
        of[F_T_END] = t_end
        of[F_SIGMA] = sigma
        of[F_RHO] = rho
    else:
        K = int(max(need, k_min)) if n_int <= 0 else n_int
    # a slow mode's tail is looked for on a long automatic grid (see JUMP_SPAN)
    look = t_final <= 0.0 and n_int <= 0 and t_end * rho_s >= JUMP_SPAN * rho_h * k_min
    h = t_end / K if K > 0 else 0.0
    return Grid(K, h, 0, band, rtol, sigma, rho, yss), look


@njit(cache=True)
def _one_design(design, settings, of, oi, ws):  # type: ignore[no-untyped-def]
    """Figures of one design (see :func:`step_metrics`): ``design = (A, b, cy, cv, den,
    errp, yscale, t_final, n_int)`` of it, ``ws`` the calling thread's work arrays."""
    A0, b0, cy0, cv0, p, e, yscale, t_final, n_int = design
    n = A0.shape[0]
    if not poly_hurwitz(p):
        return
    yss = _steady_state(A0, b0, cy0, cv0, ws)
    if yss == 0.0 or not math.isfinite(yss):
        return
    oi[I_STABLE] = 1
    grid, look = _grid(p, yss, t_final, n_int, settings, of)
    if grid.K == 0:
        return
    J = _prepare_series(ws, n, grid.h, yss)
    grid = Grid(grid.K, grid.h, J, grid.band, grid.rtol, grid.sigma, grid.rho, yss)
    mode = slow_mode(look, ws.a, p, grid.h, ws.scaled, ws.expm, ws.phi_period)
    k, kt, fig, itae, Fprev, have_r12, t_stop = _run(ws, n, grid, mode)
    store_events(fig, ws.interval.zigzag, grid.rtol, k, grid.h, of, oi)
    of[F_T_END] = t_stop if t_stop >= 0.0 else kt * grid.h
    if have_r12:
        itae += abs(Fprev)  # F(∞) = 0
    else:
        # no zero of the error: ∫ t|e| = |F(∞) − F(0)| = |C A^-2 x_ss|
        _itae_rows(ws, n)
        itae = abs(dot(ws.itae_rows[1], ws.x_ss))
    of[F_YSS] = yss
    of[F_ITAE] = itae
    of[F_ISE] = ise(p, e) * yscale * yscale
    of[F_SIGMA] = grid.sigma
    of[F_RHO] = grid.rho


@njit(cache=True)
def _designs_of(t, T, designs, settings, out_f, out_i):  # type: ignore[no-untyped-def]
    """The designs ``t, t + T, t + 2T, ...`` of :func:`step_metrics`, in one thread, with
    that thread's work arrays."""
    A, b, cy, cv, den, errp, yscale, t_final, n_int = designs
    ws = _step_work(A.shape[1])
    for i in range(t, A.shape[0], T):
        for j in range(out_f.shape[1]):
            out_f[i, j] = np.nan
        for j in range(out_i.shape[1]):
            out_i[i, j] = 0
        design = (A[i], b[i], cy[i], cv[i], den[i], errp[i], yscale[i], t_final[i], n_int[i])
        _one_design(design, settings, out_f[i], out_i[i], ws)


@njit(parallel=True, cache=True)
def step_metrics(designs, settings, nthreads, out_f, out_i):  # type: ignore[no-untyped-def]
    """Exact step metrics of N designs; see :mod:`ehsd.compute.quality` for the definitions.

    ``designs = (A, b, cy, cv, den, errp, yscale, t_final, n_int)``: the closed loops
    ``A`` (N, n, n), ``b``, ``cy``, ``cv`` (N, n) (the step's input column and the rows of
    the displacement and velocity), ``den`` (N, m) the characteristic polynomial,
    ``errp`` (N, m - 1) the numerator of the step error ``(W(s) - W(0))/s =
    -k_yu·err/den``, ``yscale`` (N,) ``k_yu·ΔU`` (used for the ISE), ``t_final`` (N,) a
    given span (0: automatic) and ``n_int`` (N,) a given number of intervals (0:
    automatic).  ``settings = (band, rtol_abs, rtol_rel, decay_L, rho_h, k_min, k_max,
    max_span)``: the hysteresis of the reversal count is the length ``rtol_abs`` [m] if
    it is positive, else the fraction ``rtol_rel`` of |y_ss| (at least
    :data:`~ehsd.compute.reversal.MIN_RTOL`); the span is ``decay_L/σ*``, extended until
    no event above :data:`~.events.TAIL` can follow, on at least ``k_min`` intervals of
    at most ``rho_h/ρ``; designs whose span exceeds ``max_span`` [s] or that would need
    more than ``k_max`` intervals get only y_ss (``settled`` = 0).

    ``out_f`` (N, 15) receives, per design: y_ss, rise_time, t10, t90, settling_time,
    max(y/y_ss), its time, min(y/y_ss), itae, ise, t_end, σ*, ρ, the largest back travel
    ÷ |y_ss| and the largest speed against the step ÷ |y_ss| (the slots ``F_*``);
    ``out_i`` (N, 5): stable, reversals, settled, intervals, extrema (``I_*``).
    """
    N = designs[0].shape[0]
    # designs differ widely in cost (the span grows near the stability boundary):
    # interleave them over the threads instead of giving each thread one contiguous block
    T = min(N, 4 * nthreads)
    for t in prange(T):
        _designs_of(t, T, designs, settings, out_f, out_i)


@njit(cache=True)
def step_metrics_serial(designs, settings, nthreads, out_f, out_i):  # type: ignore[no-untyped-def]
    """:func:`step_metrics` in the calling thread: for a batch too small to pay for waking
    the thread pool (whose idle threads spin, and on a busy machine wait for a core).
    ``nthreads`` is ignored."""
    _designs_of(0, 1, designs, settings, out_f, out_i)
