# mypy: disable-error-code="untyped-decorator,no-any-return"
"""The batched integrator of the nonlinear drive, compiled: one driver, two methods.

The equations are documented in :mod:`ehsd.compute.nonlinear`; their compiled form is
:mod:`ehsd.compute._nonlinear_model`.  :func:`integrate_batch` runs designs in parallel,
each by :func:`integrate_one`: an adaptive step loop around the step of the chosen method
(:mod:`ehsd.compute._nonlinear_methods`: the explicit Dormand–Prince 5(4) or the
linearly implicit, L-stable Rodas4), that keeps the spool at its stop, does not step
across a breakpoint of the load, and follows every figure of the response on the fly
(:mod:`ehsd.compute._nonlinear_figures`).  :func:`integrate` and
:func:`integrate_rosenbrock` are the batch with one method each.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ehsd.compute._nonlinear_figures import TR_N, track_end, track_start, track_step
from ehsd.compute._nonlinear_methods import (
    DOPRI5,
    ERROR_EXPONENT,
    ROSENBROCK,
    Work,
    dopri5_step,
    rodas4_step,
)
from ehsd.compute._nonlinear_model import P_T2A, P_TCW, P_XMAX, Design, rhs_of
from ehsd.compute.jit import UNCOUNTED, njit

__all__ = ["integrate", "integrate_batch", "integrate_one", "integrate_rosenbrock"]


@njit(cache=True, inline="always")
def _project_stop(z: np.ndarray, ix: int, iw: int, xm: float) -> bool:
    """Hold the spool at its stop after a step that passed it (its velocity outwards set to
    0); True if it moved the state."""
    if z[ix] > xm:
        z[ix] = xm
        z[iw] = min(z[iw], 0.0)
        return True
    if z[ix] < -xm:
        z[ix] = -xm
        z[iw] = max(z[iw], 0.0)
        return True
    return False


@njit(cache=True, inline="always")
def _next_stop(t: float, t_end: float, lt: np.ndarray, jb: int) -> tuple[float, int]:
    """The time no step may cross (the next breakpoint of the load, else ``t_end``) and the
    index of that breakpoint."""
    while jb < lt.size and lt[jb] <= t:
        jb += 1
    if jb < lt.size and lt[jb] < t_end:
        return lt[jb], jb
    return t_end, jb


@njit(cache=True)
def integrate_one(
    method: int,
    d: Design,
    z0: np.ndarray,
    scale: np.ndarray,
    y_ss: float,
    band: float,
    t_end: float,
    rtol: float,
    out_t: np.ndarray,
    out_z: np.ndarray,
    store: bool,
    fig: np.ndarray,
    max_steps: int,
) -> None:
    """The response of the design ``d`` from ``z0`` over ``[0, t_end]`` by the method of
    code ``method``: its figures into ``fig``, with ``store`` its samples at ``out_t`` into
    ``out_z``; ``fig[F_FAIL]`` is set when ``max_steps`` steps did not reach ``t_end``.
    Allocates the state and the :class:`~ehsd.compute._nonlinear_methods.Work` and runs
    :func:`_steps`."""
    n = z0.size
    K = np.empty((7, n))
    w = Work(
        K, K[0], K[6], np.empty((6, n)), np.empty((n, n)), np.empty((n, n)),
        np.zeros(n, dtype=np.int64), np.empty(n), np.empty(n), np.empty(n), np.empty(n),
        np.empty(5), np.empty(5), np.empty(5), np.empty(TR_N),
    )  # fmt: skip
    z = z0.copy()
    _steps(method, d, z, scale, y_ss, band, t_end, rtol, out_t, out_z, store, fig, max_steps, w)


@njit(cache=True, **UNCOUNTED)
def _steps(
    method: int,
    d: Design,
    z: np.ndarray,
    scale: np.ndarray,
    y_ss: float,
    band: float,
    t_end: float,
    rtol: float,
    out_t: np.ndarray,
    out_z: np.ndarray,
    store: bool,
    fig: np.ndarray,
    max_steps: int,
    w: Work,
) -> None:
    """The step loop of :func:`integrate_one` from the state ``z`` (advanced in place):
    an adaptive step of the method, the spool held at its stop, no step across a
    breakpoint of the load, the figures followed.  Compiled without reference counting
    (:data:`~ehsd.compute.jit.UNCOUNTED`): the arrays are the caller's."""
    n = z.size
    m = d.LA.shape[0]
    ix, iw = m + 1, m + 2
    P, lt = d.P, d.lt
    f0, f1, znew, aux1, tr = w.f0, w.f1, w.znew, w.aux1, w.tr
    rhs_of(0.0, z, d, False, f0, w.aux)
    track_start(tr, z, w.aux, P, m, y_ss, band, out_t, out_z, store)
    # an initial step from the scales: a fraction of the fastest time constant
    tau = min(P[P_T2A], P[P_TCW])
    h = min(tau * 0.05, t_end)
    expo = ERROR_EXPONENT[method]
    t = 0.0
    jb = 0
    steps = 0
    fail = 0.0
    need_jac = True
    while t < t_end:
        if steps >= max_steps:
            fail = 1.0
            break
        # do not step across a breakpoint of the load
        t_stop, jb = _next_stop(t, t_end, lt, jb)
        hh = min(h, t_stop - t)
        last = hh >= t_stop - t
        if method == ROSENBROCK:
            err = rodas4_step(t, hh, t_stop, z, d, scale, rtol, need_jac, w)
            need_jac = False
        else:
            err = dopri5_step(t, hh, z, d, scale, rtol, w)
        steps += 1
        if not err <= 1.0 and hh > 1e-14 * max(t_end, 1.0):
            h = hh * (max(0.2, 0.9 * err**-expo) if math.isfinite(err) else 0.2)
            continue
        # accepted: the spool's stop is a constraint on the state
        moved = _project_stop(znew, ix, iw, P[P_XMAX])
        t1 = t + hh if not last else t_stop
        # the derivative at the new point, unless Dormand–Prince's last stage serves (not
        # after the stop or a load step: its value after it)
        if method != DOPRI5 or moved or (last and t_stop < t_end):
            rhs_of(t1, znew, d, False, f1, aux1)
        track_step(tr, t, hh, t1, z, f0, znew, f1, aux1, P, m, y_ss, band, out_t, out_z, store)
        t = t1
        for j in range(n):
            z[j] = znew[j]
            f0[j] = f1[j]
        need_jac = True
        fac = 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err**-expo))
        h = hh * fac if not last else max(h, hh)
    track_end(tr, z, P, m, y_ss, steps, fail, out_t, out_z, store, fig)


@njit(parallel=True, cache=True)
def integrate_batch(
    method: int,
    P: np.ndarray,
    LA: np.ndarray,
    LB: np.ndarray,
    LC: np.ndarray,
    LD: np.ndarray,
    FA: np.ndarray,
    FB: np.ndarray,
    FC: np.ndarray,
    FD: np.ndarray,
    fsig: int,
    z0: np.ndarray,
    scale: np.ndarray,
    y_ss: np.ndarray,
    band: float,
    t_end: np.ndarray,
    rtol: float,
    lt: np.ndarray,
    lf: np.ndarray,
    out_t: np.ndarray,
    out_z: np.ndarray,
    figs: np.ndarray,
    max_steps: int,
) -> None:
    """Integrate N designs by the method of code ``method``; ``out_z`` (N, K, n) is filled
    when it has N rows (else it has 0 rows and only the figures ``figs`` (N, N_F) are
    computed)."""
    N = P.shape[0]
    store = out_z.shape[0] == N and out_t.size > 0
    for d in prange(N):
        oz = out_z[d] if store else out_z[0]
        design = Design(
            P[d], LA[d], LB[d], LC[d], LD[d], FA[d], FB[d], FC[d], FD[d], fsig, lt, lf
        )  # fmt: skip
        integrate_one(
            method, design, z0[d], scale[d], y_ss[d], band, t_end[d], rtol, out_t, oz, store,
            figs[d], max_steps,
        )  # fmt: skip


@njit(cache=True)
def integrate(*args: object) -> None:
    """:func:`integrate_batch` with the explicit Dormand–Prince 5(4) scheme (its arguments
    after the method's code)."""
    integrate_batch(DOPRI5, *args)


@njit(cache=True)
def integrate_rosenbrock(*args: object) -> None:
    """:func:`integrate_batch` with the linearly implicit Rodas4 scheme (L-stable: its step
    follows the accuracy, not the spool's fast mode); its arguments after the method's
    code."""
    integrate_batch(ROSENBROCK, *args)
