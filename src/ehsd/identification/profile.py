"""Profile-likelihood intervals: where the Jacobian's (Wald) interval is not to be trusted.

The Wald interval of :mod:`ehsd.identification.search` assumes the model linear in its
parameters over the interval; when the interval is wide the assumption fails and the
interval can be too narrow, too wide or on the wrong side.  The profile interval does not
linearise: parameter j is held at a value v and the others (and the offsets) refitted,
which gives the profile RSS_j(v); the interval is where

    RSS_j(v) ≤ RSS · (1 + F₁,N−n(0.95) / (N − n)),

the F test of the one restriction (exact for a model linear in its parameters, where it
gives the Wald interval; Bates & Watts, *Nonlinear Regression Analysis and Its
Applications*, 1988, sec. 6.1).  Each bound is bracketed outward from the Wald bound
(doubling the step in the logarithm) and found by Brent's method to 1e-3 of the Wald
half-width (in the logarithm); a bound beyond the search box (a factor ``bounds`` from
the configured value) is reported as unbounded (0 or ∞).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from ehsd.identification.linear import LinearFit
from ehsd.model.records import FloatArray

__all__ = ["Profile", "profile_intervals"]

#: The bounds are found to this share of the Wald half-width (in the logarithm).
_XTOL = 1e-3


@dataclass(frozen=True)
class Profile:
    """The profile intervals of the names profiled (NaN for the others), and the fits
    each took."""

    low: FloatArray
    high: FloatArray
    fits: int


def profile_intervals(
    fit: LinearFit,
    refit: Callable[[str, float], LinearFit],
    names: tuple[str, ...],
    box: tuple[FloatArray, FloatArray],
) -> Profile:
    """The 95 % profile intervals of ``names`` (of ``fit.names``).

    Parameters
    ----------
    fit
        The fit of all its free parameters.
    refit
        The fit of the others with one parameter (by name) held at a value (SI).
    names
        The parameters to profile.
    box
        The search box of each of ``fit.names`` (SI): a bound beyond it is unbounded.
    """
    p = len(fit.names)
    threshold = fit.rss * (1.0 + float(stats.f.ppf(0.95, 1, fit.dof)) / fit.dof)
    low, high = np.full(p, np.nan), np.full(p, np.nan)
    count = [0]
    for name in names:
        j = fit.names.index(name)
        x_hat = math.log(float(fit.values[j]))

        def excess(x: float, name: str = name) -> float:
            count[0] += 1
            return refit(name, math.exp(x)).rss - threshold

        wald = (math.log(float(fit.low[j])), math.log(float(fit.high[j])))
        edges = (math.log(float(box[0][j])), math.log(float(box[1][j])))
        for side, (start, edge) in enumerate(zip(wald, edges, strict=True)):
            xtol = _XTOL * abs(start - x_hat) if math.isfinite(start) else _XTOL
            bound = _bound(excess, x_hat, start, edge, xtol)
            (low if side == 0 else high)[j] = (
                math.exp(bound) if bound is not None else (0.0 if side == 0 else math.inf)
            )
    return Profile(low, high, count[0])


def _bound(
    f: Callable[[float], float], inside: float, guess: float, edge: float, xtol: float
) -> float | None:
    """Where ``f`` (< 0 at ``inside``) crosses 0 between ``inside`` and ``edge``, searched
    from ``guess``, to ``xtol``; None when it stays below 0 up to the edge."""
    direction = 1.0 if edge > inside else -1.0
    guess = guess if math.isfinite(guess) else edge
    step = max(abs(guess - inside), xtol)
    near, x = inside, inside + direction * step
    while True:
        if direction * (x - edge) >= 0:
            x = edge
        value = f(x)
        if value > 0:
            return float(optimize.brentq(f, near, x, xtol=xtol))
        if x == edge:
            return None
        near, step = x, 2.0 * step
        x = inside + direction * step
