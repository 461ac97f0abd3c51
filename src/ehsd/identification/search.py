"""The search both fits share: bounded least squares from several starts, and the
Jacobian's (Wald) intervals of its result.

Several starts: besides the configured drive, ``SOBOL`` points of a scrambled Sobol
sequence (scipy's :class:`~scipy.stats.qmc.Sobol`, seeded: the same data give the same
fit) over the search box are scored in one batched simulation; the best of them start
searches of their own, and the search with the smallest cost wins.  How many of the
searches ended at that cost (within a relative 1e-6) is reported: a minimum that one start
of several reaches is a warning sign.

The intervals: with the residual variance s² = RSS/(N − n) (n the parameters searched,
nuisance ones such as an offset included), the covariance of the log-parameters is
s² (JᵀJ)⁻¹ and each 95 % interval is θ̂ ± t₀.₉₇₅,N−n · σ_θ, mapped back through the
exponential (so it is not symmetric about the value).  Parameters the data cannot tell
apart are named: a correlation above :data:`MAX_CORRELATION`, a singular value of the
Jacobian (its columns scaled to unit length) below :data:`SINGULAR` of the largest, or an
interval wider than the value.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from ehsd.model.records import FloatArray

__all__ = [
    "MAX_CORRELATION",
    "SINGULAR",
    "SOBOL",
    "Search",
    "Wald",
    "forward_points",
    "search",
    "wald",
]

#: A correlation of two estimates above this names them as not told apart by the data.
MAX_CORRELATION = 0.99
#: A singular value of the scaled Jacobian below this fraction of the largest marks the
#: directions the data do not determine.
SINGULAR = 1e-6
#: The candidate starts scored in one batch (a power of two, as Sobol's balance wants).
SOBOL = 64
#: Two searches whose costs differ by less than this (relative) reached the same minimum.
_SAME = 1e-6


@dataclass(frozen=True)
class Search:
    """The best of the searches: scipy's result, the searches made and how many of them
    reached its cost, and the simulations made in all."""

    result: optimize.OptimizeResult
    starts: int
    agreeing: int
    nfev: int
    relabelled: bool = False


def search(
    rows: Callable[[FloatArray], FloatArray],
    x0: FloatArray,
    box: tuple[FloatArray, FloatArray],
    *,
    jacobian: Callable[[FloatArray], FloatArray],
    x_scale: FloatArray | float = 1.0,
    starts: int = 4,
    candidates: Callable[[FloatArray], FloatArray] | None = None,
    equivalent: Callable[[FloatArray], FloatArray | None] | None = None,
) -> Search:
    """Minimise ‖r(x)‖² within ``box`` from ``x0`` and from ``starts − 1`` more starts.

    Parameters
    ----------
    rows
        The residuals (rows) of the points that are the rows of its argument, in one batch.
    x0
        The configured start.
    box
        The lower and upper bounds (infinite ones for unbounded nuisance parameters).
    jacobian
        The Jacobian of the residual at a point.
    x_scale
        scipy's ``x_scale``.
    starts
        The searches (1: the configured start only).
    candidates
        Completes the Sobol points of the finite part of the box to whole points (the
        nuisance parameters set as the data want them); None: the box is finite.
    equivalent
        Another labelling of a point's parameters that may fit the data equally (None where
        there is none).  When it does fit equally (its cost within a relative 1e-9 and
        1e-12 of the start's) and is
        nearer the configured start, the result is that point's: data that cannot tell two
        labellings apart leave the one the configuration implies.
    """
    if starts < 1:
        raise ValueError(f"starts = {starts}: expected at least 1")
    points = [np.asarray(x0, dtype=np.float64)]
    evaluations = 0
    if starts > 1:
        lo, hi = box
        finite = np.isfinite(lo) & np.isfinite(hi)
        sobol = stats.qmc.Sobol(int(finite.sum()), scramble=True, seed=0).random(SOBOL)
        trial = np.repeat(points[0][None, :], SOBOL, axis=0)
        trial[:, finite] = lo[finite] + sobol * (hi[finite] - lo[finite])
        if candidates is not None:
            trial = candidates(trial)
        with np.errstate(over="ignore", invalid="ignore"):
            cost = np.sum(rows(trial) ** 2, axis=1)
        evaluations += 1
        order = [k for k in np.argsort(cost) if np.isfinite(cost[k])]
        points += [trial[k] for k in order[: starts - 1]]

    def residual(x: FloatArray) -> FloatArray:
        return np.asarray(rows(x[None, :])[0], dtype=np.float64)

    def solve(point: FloatArray) -> optimize.OptimizeResult:
        return optimize.least_squares(
            residual, np.clip(point, box[0], box[1]), jac=jacobian, bounds=box, method="trf",
            x_scale=x_scale, xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200,
        )  # fmt: skip

    results = [solve(point) for point in points]
    costs = np.array([r.cost for r in results])
    best = int(np.argmin(costs))
    # costs equal to rounding: relative to the best, and to the start's (a noiseless fit
    # ends at a cost of rounding errors, which differ between equivalent points)
    floor = 1e-12 * 0.5 * float(np.sum(residual(points[0]) ** 2))
    agreeing = int(np.sum(costs <= costs[best] * (1.0 + _SAME) + floor))
    evaluations += sum(int(r.nfev) + int(r.njev) for r in results)
    result = results[best]
    other = None if equivalent is None else equivalent(result.x)
    relabelled = False
    if other is not None and _nearer(other, result.x, points[0], box):
        cost = 0.5 * float(np.sum(residual(other) ** 2))
        if cost <= result.cost * (1.0 + 1e-9) + floor:
            result = solve(other)
            evaluations += int(result.nfev) + int(result.njev)
            relabelled = True
    return Search(result, len(points), agreeing, evaluations, relabelled)


def _nearer(
    a: FloatArray, b: FloatArray, x0: FloatArray, box: tuple[FloatArray, FloatArray]
) -> bool:
    """``a`` is nearer ``x0`` than ``b`` in the finite part of the box (the log-parameters)."""
    finite = np.isfinite(box[0]) & np.isfinite(box[1])
    inside = bool(np.all((box[0] <= a) & (a <= box[1])))
    return inside and float(np.sum((a - x0)[finite] ** 2)) < float(np.sum((b - x0)[finite] ** 2))


def forward_points(x: FloatArray, step: float) -> FloatArray:
    """The rows whose simulations give a forward-difference Jacobian at ``x``: ``x``
    itself, then ``x`` with each coordinate in turn increased by ``step``."""
    points = np.repeat(np.asarray(x, dtype=np.float64)[None, :], x.size + 1, axis=0)
    points[1:] += step * np.eye(x.size)
    return points


@dataclass(frozen=True)
class Wald:
    """The Jacobian's (Wald) intervals of a least-squares fit in the logarithms of the
    first p parameters (see the module's description)."""

    values: FloatArray
    low: FloatArray
    high: FloatArray
    covariance: FloatArray
    correlation: FloatArray
    sigma: float
    weak: tuple[str, ...]


def wald(result: optimize.OptimizeResult, free: tuple[str, ...]) -> Wald:
    """The estimates of the log-parameters ``free`` (the first ``len(free)`` of
    ``result.x``), their 95 % intervals and the names the data cannot tell apart."""
    p = len(free)
    r = result.fun
    J = result.jac
    dof = max(r.size - J.shape[1], 1)
    s2 = float(r @ r) / dof
    # the covariance by the SVD of J with its columns scaled to unit length, so that the
    # test of its singular values does not depend on the units of the nuisance parameters
    # (an offset in metres); a near-singular J is reported, its pseudo-inverse used
    norms = np.linalg.norm(J, axis=0)
    norms[norms == 0] = 1.0
    _, sv, vt = np.linalg.svd(J / norms, full_matrices=False)
    keep = sv > SINGULAR * sv[0]
    inv = ((vt[keep].T / sv[keep] ** 2) @ vt[keep]) / np.outer(norms, norms)
    cov = s2 * inv[:p, :p]
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    q = float(stats.t.ppf(0.975, dof))
    theta = result.x[:p]
    values = np.exp(theta)
    with np.errstate(over="ignore"):  # an interval without bound: the data do not bound it
        low, high = np.exp(theta - q * sd), np.exp(theta + q * sd)
    weak = set()
    for i in range(p):
        for j in range(i + 1, p):
            if abs(corr[i, j]) > MAX_CORRELATION:
                weak |= {free[i], free[j]}
        if high[i] - low[i] > values[i]:
            weak.add(free[i])
    for direction in vt[~keep]:
        weak |= {free[j] for j in range(p) if abs(direction[j]) > 0.1}
    names = tuple(name for name in free if name in weak)
    return Wald(values, low, high, cov, corr, math.sqrt(s2), names)
