"""The events of the step figures between two samples, and the running figures they make.

The stepping loops (:mod:`ehsd.compute.kernels.step`, :mod:`ehsd.compute._sampled_kernel`)
evaluate the error, the velocity and its slope at every sample; where the values at an
interval's ends flag something (:func:`candidates`), the events of the interval are the
roots of its Taylor series (:mod:`ehsd.compute.kernels.series`), found by safeguarded
Newton iteration (:func:`interval_events`): level crossings, extrema, band exits, zero
crossings of the error, minima of the velocity.  Extrema are bracketed by sign changes
of the velocity at the samples, and, where the velocity keeps its sign but its slope
changes sign, by the sign of the velocity at its own extremum (a dip through zero and
back between two samples).

The running figures ``fig`` are a tuple ``(t10, t90, ts, pending, mx, mx_t, mn, top,
back, vlow, extrema)`` (:func:`figures_at_rest`); :func:`store_events` writes them to the
slots ``F_*``/``I_*`` of a design's output (:mod:`~ehsd.compute.kernels.slots`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ehsd.compute.jit import njit  # numba's njit, cached where the installation can write
from ehsd.compute.kernels.linalg import Array, matvec
from ehsd.compute.kernels.series import coefficients, horner, root
from ehsd.compute.kernels.slots import (
    F_BACK,
    F_MAX,
    F_MAX_T,
    F_MIN,
    F_REVERSE,
    F_RISE,
    F_SETTLING,
    F_T10,
    F_T90,
    F_T_END,
    I_EXTREMA,
    I_INTERVALS,
    I_REVERSALS,
    I_SETTLED,
)

__all__ = [
    "EXTREMA",
    "TAIL",
    "Figures",
    "IntervalWork",
    "advance",
    "candidates",
    "figures_at_rest",
    "interval_events",
    "interval_tail",
    "store_events",
    "zigzag",
]

#: Resolution of the figures, relative to |y_ss|: past the nominal span the response is
#: followed until the envelope of the error (and of the velocity times 1/ρ) is below it,
#: so no event larger than TAIL·|y_ss| (0.025 nm on the paper's drive) can follow.
TAIL = 1e-10

#: The running figures of the event loop: ``(t10, t90, ts, pending, mx, mx_t, mn, top,
#: back, vlow, extrema)`` (see :func:`figures_at_rest`).
Figures = tuple[float, float, float, bool, float, float, float, float, float, float, int]

#: Index of the count of extrema in the running figures ``fig``.
EXTREMA = 10


class IntervalWork(NamedTuple):
    """The arrays the events of an interval read and write: one set per design (or per
    thread), ``n`` the order of the stepped state."""

    #: (n, n) e^{A h/2}: the state at the interval's midpoint from the one at its start.
    phi_half: NDArray[np.float64]
    #: (JMAX + 1, n) the Taylor rows of the error ÷ y_ss, c_y (A h/2)^j / j!.
    rows_e: NDArray[np.float64]
    #: (JMAX + 1, n) the Taylor rows of the velocity ÷ y_ss.
    rows_v: NDArray[np.float64]
    #: (n,) the state at the interval's midpoint.
    d_mid: NDArray[np.float64]
    #: (JMAX + 1,) the error's series on the interval, in σ = 2θ − 1.
    coef_e: NDArray[np.float64]
    #: (JMAX + 1,) the velocity's series.
    coef_v: NDArray[np.float64]
    #: (JMAX + 1,) the series of the velocity's slope (the derivative of ``coef_v``).
    coef_dv: NDArray[np.float64]
    #: (5, 3) the pieces the turns cut the interval into: their ends in σ (rows 0, 1),
    #: the error there (2, 3); row 4 the zeros of the error found.
    pieces: NDArray[np.float64]
    #: (5,) the reversal count's state (:func:`zigzag`).
    zigzag: NDArray[np.float64]


@njit(cache=True)
def zigzag(yv: float, rtol: float, st: Array) -> None:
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


@njit(cache=True, inline="always")
def figures_at_rest() -> Figures:
    """The running figures of the event loop before the step: ``(t10, t90, ts, pending,
    mx, mx_t, mn, top, back, vlow, extrema)``, ``pending`` whether the response is
    outside the band, ``mx``/``mn`` the largest and smallest y/y_ss at the extrema and
    ``mx_t`` the time of the largest, ``top`` the largest error e = y/y_ss − 1 reached
    so far (at rest −1), ``back`` the largest retreat from it, ``vlow`` the lowest
    velocity ÷ y_ss (< 0 against the step)."""
    nan = np.nan
    return (nan, nan, nan, True, 0.0, nan, 0.0, -1.0, 0.0, 0.0, 0)


@njit(cache=True, inline="always")
def candidates(
    e0: float, e1: float, v0: float, v1: float, a0: float, a1: float, vsign: float, band: float
) -> tuple[bool, bool, bool, bool]:
    """What the values at the ends of an interval say it may hold: ``(turn, dip, low,
    crossing)``.

    ``e``, ``v`` and ``a`` are the normalised error, velocity and velocity slope at the
    interval's start (0) and end (1), ``vsign`` the sign of the last non-zero velocity.
    ``turn``: the velocity changes sign.  ``dip``: it has an extremum inside the interval
    but the same sign at its ends, so it may dip through zero and back (two turns of the
    piston between samples).  ``low``: a minimum of the velocity that may lie against the
    step.  ``crossing``: the error crosses a level (10 %, 90 %, zero) or enters the band.
    None of them (the common case): the interval needs no series, and only
    :func:`interval_tail` moves the figures.  Scalars only, inlined: a few comparisons.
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
def advance(d: Array, d_next: Array, v1: float, vsign: float) -> float:
    """The end of an interval becomes the next one's start: ``d_next`` is copied into
    ``d``; returns the sign of the last non-zero velocity (``v1`` the end's)."""
    if v1 != 0.0:
        vsign = 1.0 if v1 > 0.0 else -1.0
    for r in range(d.size):
        d[r] = d_next[r]
    return vsign


@njit(cache=True, inline="always")
def interval_tail(fig: Figures, e1: float, v1: float, band: float) -> Figures:
    """What every interval moves in the running figures (after :func:`interval_events`
    where it ran, which leaves these two as they are): the lowest velocity takes the end
    value, and an end outside the band leaves the response unsettled."""
    t10, t90, ts, pending, mx, mx_t, mn, top, back, vlow, next_ = fig
    vlow = min(vlow, v1)
    if abs(e1) > band:
        pending = True
    return (t10, t90, ts, pending, mx, mx_t, mn, top, back, vlow, next_)


@njit(cache=True, inline="always")
def _velocity_series(
    phi_half: Array, rows_v: Array, d_mid: Array, coef_v: Array, coef_dv: Array, d: Array, J: int
) -> int:
    """The velocity's series on the interval from the state ``d`` at its start (the
    midpoint's state in ``d_mid``, the series in ``coef_v``, its derivative in
    ``coef_dv``; the arrays of :class:`IntervalWork`); returns the series' degree."""
    matvec(phi_half, d, d_mid)
    Jw: int = coefficients(rows_v, d_mid, J, coef_v)
    for j in range(Jw):
        coef_dv[j] = (j + 1) * coef_v[j + 1]
    return Jw


@njit(cache=True, inline="always")
def _set_piece(pieces: Array, j: int, ta: float, tb: float, ea: float, eb: float) -> None:
    """Piece ``j`` of the interval: from σ = ``ta`` to ``tb``, the error ``ea`` to ``eb``."""
    pieces[0, j] = ta
    pieces[1, j] = tb
    pieces[2, j] = ea
    pieces[3, j] = eb


@njit(cache=True, inline="always")
def _cut_at_turns(ends, vsign, turn, dip, Jw, tha, va, Je, J, rows_v, d_mid, ce, cw, pieces):  # type: ignore[no-untyped-def]
    """Cut the interval [σ = −1, 1] into pieces at the turns of the piston (a sign change
    of the velocity; with ``dip``, two of them, one on each side of the velocity's
    extremum at σ = ``tha``, where it is ``va``): their ends and errors in ``pieces``
    (the arrays of :class:`IntervalWork`).  Returns the number of pieces (1 to 3)."""
    e0, e1, v0, v1, _a0, _a1 = ends
    npieces = 1
    _set_piece(pieces, 0, -1.0, 1.0, e0, e1)
    if turn:
        Jw = coefficients(rows_v, d_mid, J, cw)
        the = root(cw, Jw, 0.0, -1.0, 1.0, v0 if v0 != 0.0 else vsign, v1)
        ee, _g = horner(ce, Je, the)
        npieces = 2
        _set_piece(pieces, 0, -1.0, the, e0, ee)
        _set_piece(pieces, 1, the, 1.0, ee, e1)
    elif dip:
        # two sign changes of the velocity: a turn on each side of θa
        r1_ = root(cw, Jw, 0.0, -1.0, tha, v0, va)
        r2_ = root(cw, Jw, 0.0, tha, 1.0, va, v1)
        e_r1, _g = horner(ce, Je, r1_)
        e_r2, _g = horner(ce, Je, r2_)
        npieces = 3
        _set_piece(pieces, 0, -1.0, r1_, e0, e_r1)
        _set_piece(pieces, 1, r1_, r2_, e_r1, e_r2)
        _set_piece(pieces, 2, r2_, 1.0, e_r2, e1)
    return npieces


@njit(cache=True, inline="always")
def _piece_events(
    k: float,
    h: float,
    band: float,
    rtol: float,
    npieces: int,
    Je: int,
    ce: Array,
    pieces: Array,
    zz: Array,
    fig: Figures,
) -> tuple[int, Figures]:
    """The events of each piece of the interval (see :func:`_cut_at_turns`): the 10 % and
    90 % crossings, the zeros of the error (into ``pieces[4]``), the band's exits and
    entries, and between two pieces an extremum of the displacement (``ce`` the error's
    series, ``zz`` the reversal count's state).  Returns ``(nz, fig)``, nz the number of
    zeros."""
    t10, t90, ts, pending, mx, mx_t, mn, top, back, vlow, next_ = fig
    nz = 0
    for pc in range(npieces):
        ta = pieces[0, pc]
        tb = pieces[1, pc]
        ea = pieces[2, pc]
        eb = pieces[3, pc]
        if math.isnan(t10) and ea < -0.9 <= eb:
            t10 = (k + 0.5 * (root(ce, Je, -0.9, ta, tb, ea, eb) + 1.0)) * h
        if math.isnan(t90) and ea < -0.1 <= eb:
            t90 = (k + 0.5 * (root(ce, Je, -0.1, ta, tb, ea, eb) + 1.0)) * h
        if (ea < 0.0 and eb >= 0.0) or (ea > 0.0 and eb <= 0.0):
            pieces[4, nz] = root(ce, Je, 0.0, ta, tb, ea, eb)
            nz += 1
        if abs(eb) > band:
            pending = True
        elif abs(ea) > band:
            lvl = band if ea > 0.0 else -band
            ts = (k + 0.5 * (root(ce, Je, lvl, ta, tb, ea, eb) + 1.0)) * h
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
            zigzag(yv, rtol, zz)
    return nz, (t10, t90, ts, pending, mx, mx_t, mn, top, back, vlow, next_)


@njit(cache=True, inline="always")
def interval_events(k, h, band, rtol, ends, vsign, flags, d, J, work, fig):  # type: ignore[no-untyped-def]
    """The events of the interval [t_k, t_k + h], shared by the continuous kernel and the
    sampled one, each refined to a root of the interval's Taylor series: the 10 % and
    90 % crossings, the extrema and turns of the piston (a dip of the velocity through
    zero and back included), the last entry into the band, the lowest velocity, and the
    zeros of the error.

    Called only where :func:`candidates` flags something (``flags = (turn, dip, low,
    crossing)`` are its verdicts; a call per interval would cost more than the
    interval's step).  ``ends = (e0, e1, v0, v1, a0, a1)`` and ``vsign`` as there; ``k``
    the interval's start ÷ ``h``, ``rtol`` the reversal count's hysteresis ÷ |y_ss|;
    ``d`` the state at t_k; ``work`` the series' rows of degree ``J`` and the
    workspaces (:class:`IntervalWork`); ``fig`` the running figures
    (:func:`figures_at_rest`).

    Returns ``(nz, Je, fig)``: the zeros of the error at σ = ``work.pieces[4, :nz]``
    (σ = 2θ − 1 on the interval), in order, roots of the series ``work.coef_e[:Je + 1]``
    (each kernel adds its own ITAE there), and the figures.
    """
    _e0, _e1, _v0, _v1, a0, a1 = ends
    turn, dip, low, crossing = flags
    # the record's arrays bound once: a look-up per use in the hot loop costs (measured)
    phi_half, rows_e, rows_v, d_mid, coef_e, coef_v, coef_dv, pieces, zz = work
    vlow = fig[9]
    Jw = 0
    tha = 0.0
    va = 0.0
    have_mid = False
    if dip:
        # the velocity at its own extremum σa decides (the series of v, then of v')
        Jw = _velocity_series(phi_half, rows_v, d_mid, coef_v, coef_dv, d, J)
        have_mid = True
        tha = root(coef_dv, max(Jw - 1, 0), 0.0, -1.0, 1.0, a0, a1)
        va, _g = horner(coef_v, Jw, tha)
        dip = va * vsign < 0.0
    if low:
        # its exact value (found above when the velocity dips from the step's direction)
        if have_mid:
            vlow = min(vlow, va)
        else:
            Jw = _velocity_series(phi_half, rows_v, d_mid, coef_v, coef_dv, d, J)
            have_mid = True
            if Jw >= 1:
                thm = root(coef_dv, Jw - 1, 0.0, -1.0, 1.0, a0, a1)
                vm, _g = horner(coef_v, Jw, thm)
                vlow = min(vlow, vm)
    t10, t90, ts, pending, mx, mx_t, mn, top, back, _vlow, next_ = fig
    fig = (t10, t90, ts, pending, mx, mx_t, mn, top, back, vlow, next_)
    if not (turn or dip or crossing):
        return 0, 0, fig
    if not have_mid:
        matvec(phi_half, d, d_mid)
    Je = coefficients(rows_e, d_mid, J, coef_e)
    npieces = _cut_at_turns(
        ends, vsign, turn, dip, Jw, tha, va, Je, J, rows_v, d_mid, coef_e, coef_v, pieces
    )
    nz, fig = _piece_events(k, h, band, rtol, npieces, Je, coef_e, pieces, zz, fig)
    return nz, Je, fig


@njit(cache=True)
def store_events(
    fig: Figures, zz: Array, rtol: float, k: int, h: float, of: Array, oi: NDArray[np.int64]
) -> None:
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
