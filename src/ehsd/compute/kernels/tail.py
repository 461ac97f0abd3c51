"""The tail of a slow response: where only its slowest mode is left, the figures in
closed form.

Near the stability boundary one mode decays far more slowly than the others, and the
grid of :mod:`ehsd.compute.kernels.step` would step through thousands of its periods.
Once the other modes have died out (checked on the state: :func:`mode_alone`), a slow
oscillatory pair is stepped over whole periods at a time (:func:`tail_jump`), and a slow
real mode, which keeps the error's sign, ends the run in closed form
(:func:`real_tail`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ehsd.compute.jit import njit  # numba's njit, cached where the installation can write
from ehsd.compute.kernels.events import TAIL, Figures
from ehsd.compute.kernels.linalg import Array, expm_into, matvec
from ehsd.compute.kernels.poly import normalised

__all__ = [
    "JUMP_SPAN",
    "REAL_CHECK",
    "SlowMode",
    "expm_times",
    "mode_alone",
    "real_tail",
    "slow_mode",
    "tail_jump",
]

#: Designs whose nominal grid is at least this many times its least number of intervals
#: (2048 intervals at the default resolution: a slow mode near the stability boundary) look
#: for the tail in which only that mode is left (:func:`slow_pair`), and there step over
#: whole periods of it in closed form instead of one interval at a time.  Relative to the
#: least number, so that a refined grid (``refine``) jumps where the default one does.
JUMP_SPAN = 32.0


@njit(cache=True)
def slow_pair(A: Array, p: Array) -> tuple[float, float, float]:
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
    c, w0 = normalised(p)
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
def _geometric_sums(r: float, M: int) -> tuple[float, float]:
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


#: Intervals between the checks whether a slow real mode is alone (see :func:`real_tail`).
REAL_CHECK = 64


@njit(cache=True)
def real_tail(fig: Figures, t_b: float, e_b: float, band: float, sig1: float) -> Figures:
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
def tail_jump(kt, h, K, band, rtol, sigma, mode, E, pending, env, Fprev, itae, tz, vz, zz, fig):  # type: ignore[no-untyped-def]
    """How many whole periods of the slow pair to step over, where nothing but it is
    left (checked by the caller) and no figure can change on the way, and the counters
    after them.

    The caller has stepped a whole period of the pair alone (its extrema and velocity
    minima are in the figures; the later ones are smaller and change none of them) and is
    at the end ``(kt + 1)·h`` of an interval that holds a zero of the error
    at ``tz``, where the velocity is ``vz`` [m/s]; ``E`` is the size of the last extremum
    of e = y/y_ss − 1, ``mode`` the pair (:class:`SlowMode`: its period P, its decay rate
    σ1 and |λ|²):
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
    sig1 = mode.decay
    P = mode.period
    L2 = mode.modulus2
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
def expm_times(A: Array, s: float, AS: Array, W: Array, out: Array) -> None:
    """out = e^{A·s}; AS (n, n) and W (5, n, n) are workspaces."""
    n = A.shape[0]
    for r in range(n):
        for c in range(n):
            AS[r, c] = A[r, c] * s
    expm_into(AS, W, out)


@njit(cache=True)
def mode_alone(
    Phi: Array, d: Array, tmp: Array, q: float, ry: Array, rv: Array, rho: float, size: float
) -> bool:
    """Whether the state ``d`` is one slow mode's alone: ``Φ d = q d`` for the propagator
    ``Φ`` over a span the mode decays by ``q``, on the error (row ``ry``) and the velocity
    ÷ ρ (row ``rv``), to 1e-9 of q·``size`` (the rest of Φ d − q d is what the other modes
    still hold)."""
    n = Phi.shape[0]
    matvec(Phi, d, tmp)
    fe = 0.0
    fv = 0.0
    for r in range(n):
        res = tmp[r] - q * d[r]
        fe += ry[r] * res
        fv += rv[r] * res
    tol = q * (1e-9 * size + 1e-3 * TAIL)
    return abs(fe) <= tol and abs(fv) / rho <= tol


class SlowMode(NamedTuple):
    """The slowest mode of a design, where it is alone at the end of the response."""

    #: A slow oscillatory pair (its periods are jumped over: :func:`tail_jump`).
    oscillatory: bool
    #: A slow real mode (the run ends in closed form: :func:`real_tail`).
    real: bool
    #: σ1, its decay rate [1/s].
    decay: float
    #: The pair's period P [s]; for a real mode the span between the checks whether it is
    #: alone (:data:`REAL_CHECK` intervals).
    period: float
    #: |λ1|² of the pair [1/s²].
    modulus2: float
    #: e^(−σ1 P): its decay over one period.
    factor: float
    #: When the other modes are down by e^-20 of their start [s].
    t_pure: float


@njit(cache=True)
def slow_mode(
    look: bool, A: Array, p: Array, h: float, scaled: Array, W: Array, out: Array
) -> SlowMode:
    """The slow mode of the design ``A`` (characteristic polynomial ``p``) where ``look``
    (a long span: see :data:`JUMP_SPAN`) and it is at least three times slower than the
    others, with ``out`` = e^{A P} over its period (``scaled`` and ``W`` workspaces of
    :func:`expm_times`); else a :class:`SlowMode` with neither flag set."""
    tail = False
    tail_real = False
    sig1 = 0.0
    P = 0.0
    L2 = 0.0
    q = 1.0
    t_pure = 0.0
    if look:
        sig1, w1, sig2 = slow_pair(A, p)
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
            expm_times(A, P, scaled, W, out)
    return SlowMode(tail, tail_real, sig1, P, L2, q, t_pure)
