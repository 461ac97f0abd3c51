"""Exact, batched simulation of the closed loop: step, ramp and sampled inputs.

Every response is computed on the block realisation (:mod:`ehsd.model.scheme`) with the
matrix exponential: exact at the samples for steps and ramps (first-order hold), and for
an arbitrary sampled input exact for its linear interpolation.  Designs are processed in
chunks by a compiled kernel, in parallel, with no Python loop per design or time step.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ehsd.compute.kernels import grid_response, poly_decay_rate, poly_hurwitz, poly_rho_bound
from ehsd.compute.pool import threads
from ehsd.errors import ParameterError
from ehsd.model.links import Link
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import FloatArray
from ehsd.model.scheme import StateSpace, closed_loop, structure_groups
from ehsd.model.transfer import closed_loop_polynomials

__all__ = [
    "CHUNK",
    "Response",
    "default_time",
    "design_spans",
    "forced_response",
    "ramp_response",
    "step_response",
]

#: Designs per compiled call: bounds the memory of a batch to a few MB per chunk.
CHUNK = 8192

Progress = Callable[[int, int], None]


def default_time(
    drive: DriveParameters, link: Link, *, decay: float = 10.0, samples: int = 1001
) -> FloatArray:
    """A common time grid for a batch: ``decay`` time constants of its slowest stable pole.

    The span is ``decay / min σ*`` over the stable designs (σ* = −max Re λ); if no design
    is stable, the span of the fastest-growing pole's ``1/|Re λ|`` times ``decay`` is used.
    """
    spans = design_spans(drive, link, decay=decay)
    return np.linspace(0.0, float(np.max(spans)), samples)


def design_spans(drive: DriveParameters, link: Link, *, decay: float = 10.0) -> FloatArray:
    """Each design's span (flat): ``decay / σ*`` for a stable design; for an unstable one
    the span of the batch's fastest-growing pole's ``1/|Re λ|`` times ``decay``."""
    _, den = closed_loop_polynomials(drive, link)
    den = den.reshape(-1, den.shape[-1])
    spans = np.full(den.shape[0], np.nan)
    for j, p in enumerate(den):
        if poly_hurwitz(p):
            spans[j] = decay / poly_decay_rate(p, poly_rho_bound(p))
    if np.isnan(spans).any():
        lam = np.concatenate([np.roots(p[np.flatnonzero(p)[0] :]) for p in den])
        growth = lam.real[lam.real >= 0].max(initial=0.0)
        fallback = decay / max(growth, 1e-3)
        stable = spans[~np.isnan(spans)]
        spans[np.isnan(spans)] = stable.max() if stable.size else fallback
    return spans


@dataclass(frozen=True, eq=False)
class Response:
    """Sampled response of a batch of designs.

    Attributes
    ----------
    t
        Sample times [s], shape (K,).
    u
        Input voltage ΔU [V], shape ``batch_shape + (K,)`` (broadcast).
    y
        Piston displacement Δy [m], shape ``batch_shape + (K,)``.
    v
        Piston velocity [m/s], same shape as ``y``.
    """

    t: FloatArray
    u: FloatArray
    y: FloatArray
    v: FloatArray


def _close_to(dt: FloatArray, h: float) -> bool:
    """``np.allclose(dt, h, rtol=1e-9, atol=0)``, at once where ``h`` is finite (then so is
    every ``dt``, whose mean it is, and the test is ``|dt - h| <= 1e-9 |h|``)."""
    if math.isfinite(h):
        return bool((np.abs(dt - h) <= 1e-9 * abs(h)).all())
    return bool(np.allclose(dt, h, rtol=1e-9, atol=0))


def _uniform_step(t: FloatArray) -> float:
    if t.ndim != 1 or t.size < 2:
        raise ParameterError("t", f"an array of shape {t.shape}", "at least 2 sample times")
    dt = np.diff(t)
    h = float(dt.mean())
    if not (np.isfinite(t).all() and h > 0 and _close_to(dt, h)):
        raise ParameterError("t", "non-uniform or decreasing times", "uniformly spaced times")
    if t[0] != 0.0:
        raise ParameterError("t", float(t[0]), "a grid that starts at t = 0 (the design at rest)")
    return h


def _simulate(
    ss: StateSpace, t: FloatArray, u: FloatArray, progress: Progress | None, done: int, total: int
) -> tuple[FloatArray, FloatArray]:
    h = _uniform_step(t)
    N = ss.A.shape[0]
    C = np.zeros((N, 2, ss.order))  # the output rows: y and v
    C[:, 0, ss.states.index("y")] = 1.0
    C[:, 1, ss.states.index("v")] = 1.0
    A, B = ss.A, ss.B
    y = np.empty((N, t.size))
    v = np.empty((N, t.size))
    for start in range(0, N, CHUNK):
        sl = slice(start, min(start + CHUNK, N))
        n = sl.stop - sl.start
        out = np.empty((n, 2, t.size))
        uu = np.ascontiguousarray(np.broadcast_to(u[sl] if u.shape[0] > 1 else u, (n, t.size)))
        with threads(n):  # one design runs in the calling thread
            grid_response(
                np.ascontiguousarray(A[sl]),
                np.ascontiguousarray(B[sl]),
                np.ascontiguousarray(C[sl]),
                np.full(n, h),
                uu,
                out,
            )
        y[sl] = out[:, 0]
        v[sl] = out[:, 1]
        if progress is not None:
            progress(done + sl.stop, total)
    return y, v


def forced_response(
    drive: DriveParameters,
    link: Link,
    t: ArrayLike,
    u: ArrayLike,
    *,
    progress: Progress | None = None,
) -> Response:
    """Response from rest to a sampled input voltage ``u(t)`` (linear between samples).

    Parameters
    ----------
    drive, link
        The designs (broadcast together).
    t
        Uniform sample times starting at 0 [s], shape (K,).
    u
        Input ΔU [V] at the samples: shape (K,) for all designs, or
        ``batch_shape + (K,)``.
    progress
        Called as ``progress(done, total)`` after each chunk of designs.

    Examples
    --------
    >>> import numpy as np
    >>> from ehsd import preset, RealPD
    >>> t = np.linspace(0, 1, 501)
    >>> r = forced_response(preset("paper"), RealPD(k=6, T=0.04), t, 27 * np.ones_like(t))
    >>> round(float(r.y[-1]), 6)
    0.25
    """
    t = np.asarray(t, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    shape, groups = structure_groups(drive, link)
    size = math.prod(shape)
    if u.shape[-1] != t.size:
        raise ParameterError("u", f"{u.shape[-1]} samples", f"{t.size} samples, as many as t")
    if not np.isfinite(u).all():
        raise ParameterError("u", "non-finite samples", "finite input voltages")
    uf = u.reshape(1, t.size) if u.ndim == 1 else np.broadcast_to(u, (*shape, t.size))
    uf = uf.reshape(-1, t.size)
    y = np.empty((size, t.size))
    v = np.empty((size, t.size))
    done = 0
    for idx, d, lk in groups:
        ss = closed_loop(d, lk)
        ug = uf if uf.shape[0] == 1 else uf[idx]
        y[idx], v[idx] = _simulate(ss, t, ug, progress, done, size)
        done += idx.size
    u_out = np.broadcast_to(u, (*shape, t.size)) if u.ndim > 1 else u
    return Response(t, u_out, y.reshape(*shape, t.size), v.reshape(*shape, t.size))


def step_response(
    drive: DriveParameters,
    link: Link,
    *,
    step: float = 27.0,
    t: ArrayLike | None = None,
    progress: Progress | None = None,
) -> Response:
    """Exact response from rest to a step ``ΔU = step`` [V] (27 V: Δy = 0.25 m on the paper
    drive).

    Parameters
    ----------
    drive, link
        The designs (broadcast together).
    step
        Step of the control voltage [V].
    t
        Uniform sample times from 0 [s]; without it, :func:`default_time` chooses a grid
        from the slowest pole.
    progress
        Called as ``progress(done, total)`` after each chunk of designs.

    Examples
    --------
    >>> from ehsd import preset, NoLink
    >>> r = step_response(preset("paper"), NoLink())
    >>> round(float(r.y[-1]), 4)
    0.25
    """
    tt = default_time(drive, link) if t is None else np.asarray(t, dtype=np.float64)
    return forced_response(drive, link, tt, np.full(tt.size, float(step)), progress=progress)


def ramp_response(
    drive: DriveParameters,
    link: Link,
    *,
    rate: float,
    t: ArrayLike | None = None,
    progress: Progress | None = None,
) -> Response:
    """Exact response from rest to a ramp ``ΔU = rate·t``.

    Parameters
    ----------
    drive, link
        The designs, broadcast together as for :func:`forced_response`.
    rate
        Rate of the control voltage [V/s].
    t
        Uniform sample times from 0 [s] (default: :func:`default_time`).
    progress
        Called as ``progress(done, total)`` after each chunk of designs.
    """
    tt = default_time(drive, link) if t is None else np.asarray(t, dtype=np.float64)
    return forced_response(drive, link, tt, float(rate) * tt, progress=progress)
