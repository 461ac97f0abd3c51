"""The linear structure fitted to logs: the paper's parameters as output error.

The model is ehsd's exact simulation of the closed loop (:func:`ehsd.compute.simulation.
forced_response`, exact for an input linear between samples) with the link and the
feedback that were in the loop during the test.  The free parameters are fitted in the
logarithm of their SI values (every one of them is positive, and a step in the logarithm
is a relative step, so parameters of any unit are scaled alike), with scipy's bounded
``least_squares`` (trust region reflective).  Not in the logarithm of their ratio to the
start: a search that starts at x = 0 is stopped by scipy's ``xtol`` test, which is
relative to |x|, before its first step when the trust region's first trial, of radius 1,
is rejected (seen on 9 of 100 synthetic logs).  The Jacobian is a
forward difference whose 1 + p simulations are one batched call of the compiled kernel.

The intervals are the Jacobian's (Wald): with the residual variance s² = RSS/(N − p), the
covariance of the log-parameters is s² (JᵀJ)⁻¹ and each 95 % interval is
θ̂ ± t₀.₉₇₅,N−p · σ_θ, mapped back through the exponential (so it is not symmetric about
the value).  Parameters the data cannot tell apart are named: a correlation above
:data:`MAX_CORRELATION`, a singular value of the scaled Jacobian below
:data:`SINGULAR` of the largest, or an interval wider than the value.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from ehsd.compute.simulation import forced_response
from ehsd.errors import ParameterError
from ehsd.identify.logs import Log
from ehsd.identify.validate import ResidualTest, fit_percent, residual_test
from ehsd.model.links import Link
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import FloatArray

__all__ = ["LINEAR", "MAX_CORRELATION", "SINGULAR", "LinearFit", "Wald", "fit_linear", "wald"]

#: The paper's nine parameters of the linear model.
LINEAR = ("k_eb", "T_cw", "k_Qi", "T_2a", "T_1a", "F", "T_c", "zeta_c", "k_fb")
#: A correlation of two estimates above this names them as not told apart by the data.
MAX_CORRELATION = 0.99
#: A singular value of the scaled Jacobian below this fraction of the largest marks the
#: directions the data do not determine.
SINGULAR = 1e-6
#: The relative step of the forward differences, in the logarithm of a parameter.
_STEP = 1e-6


@dataclass(frozen=True)
class LinearFit:
    """The result of :func:`fit_linear`.

    Attributes
    ----------
    names
        The free parameters, in the order of the arrays.
    values
        Their estimates (SI).
    low, high
        Their 95 % intervals (SI).
    covariance
        The covariance of the estimates of ``log(value)`` (p × p).
    correlation
        Their correlation matrix.
    fit_percent
        MATLAB's ``compare`` fit, 100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖), over all logs.
    sigma
        The residuals' standard deviation [m].
    offset
        The position's offset estimated with the parameters [m] (the log's ``y`` minus
        the model's response from rest).
    unidentifiable
        The parameters the data cannot tell apart (empty when all are determined).
    drive
        The starting drive with the estimates put in.
    experiments
        Each log's fit [%] (MATLAB's ``compare``), in the order given.
    residual_tests
        Each log's :func:`~ehsd.identify.validate.residual_test` (``resid``).
    verdict
        Whether the structure explains the data: the first log whose residuals fail,
        else that all pass.
    nfev
        Simulations the search made (each a batch of 1 + p designs for the Jacobian).
    """

    names: tuple[str, ...]
    values: FloatArray
    low: FloatArray
    high: FloatArray
    covariance: FloatArray
    correlation: FloatArray
    fit_percent: float
    sigma: float
    offset: float
    unidentifiable: tuple[str, ...]
    drive: DriveParameters
    experiments: tuple[float, ...]
    residual_tests: tuple[ResidualTest, ...]
    verdict: str
    nfev: int


def fit_linear(
    drive: DriveParameters,
    link: Link,
    logs: list[Log],
    free: tuple[str, ...] = LINEAR,
    *,
    bounds: float = 10.0,
) -> LinearFit:
    """Fit the free parameters of ``drive`` to the logs, the others held.

    Parameters
    ----------
    drive
        The starting drive (a single design): the parameters not in ``free`` are held at
        its values.
    link
        The correcting link that was in the loop during the tests.
    logs
        The tests, fitted jointly; each starts at rest (its first command is its zero).
    free
        The parameters to estimate, of :data:`LINEAR`.
    bounds
        Each free parameter is searched within ``[value / bounds, value * bounds]``.

    Returns
    -------
    LinearFit
        The estimates, their intervals and the fit.

    Raises
    ------
    ParameterError
        For an unknown or repeated free parameter, or a drive that is a batch.
    """
    unknown = [name for name in free if name not in LINEAR]
    if unknown or len(set(free)) != len(free) or not free:
        raise ParameterError("free", ", ".join(free), f"distinct names of {', '.join(LINEAR)}")
    if drive.size != 1:
        raise ParameterError("drive", f"a batch of {drive.size}", "a single drive")
    start = np.array([float(np.ravel(getattr(drive, name))[0]) for name in free])
    data = _Data.of(logs)

    def simulate(theta: FloatArray) -> FloatArray:
        """The responses (rows) of the designs whose log-parameters are the rows of theta."""
        batch = drive.replace(**{name: np.exp(theta[:, j]) for j, name in enumerate(free)})
        return np.concatenate(
            [forced_response(batch, link, t, u).y for t, u in zip(data.t, data.u, strict=True)],
            axis=-1,
        )

    p = len(free)

    def residual(x: FloatArray) -> FloatArray:
        y = simulate(x[None, :p])[0]
        return np.asarray(y + x[p] - data.y, dtype=np.float64)

    def jacobian(x: FloatArray) -> FloatArray:
        rows = np.repeat(x[None, :p], p + 1, axis=0)
        rows[1:] += _STEP * np.eye(p)
        y = simulate(rows)
        J = np.empty((data.y.size, p + 1))
        J[:, :p] = ((y[1:] - y[0]) / _STEP).T
        J[:, p] = 1.0
        return J

    # the search in log(value / 1 SI unit), not from 0 (see the module's description)
    x0 = np.concatenate([np.log(start), [float(np.mean(data.y[: max(1, data.y.size // 100)]))]])
    spread = float(np.std(data.y)) or 1.0
    box = (
        np.concatenate([np.log(start / bounds), [-np.inf]]),
        np.concatenate([np.log(start * bounds), [np.inf]]),
    )
    result = optimize.least_squares(
        residual, x0, jac=jacobian, bounds=box, method="trf",
        x_scale=np.concatenate([np.ones(p), [spread]]), xtol=1e-12, ftol=1e-12, gtol=1e-12,
        max_nfev=200,
    )  # fmt: skip
    return _result(drive, free, data, result)


@dataclass(frozen=True)
class _Data:
    """The logs' time axes from 0, inputs from their first sample, and the positions."""

    t: list[FloatArray]
    u: list[FloatArray]
    y: FloatArray

    @classmethod
    def of(cls, logs: list[Log]) -> _Data:
        if not logs:
            raise ParameterError("logs", "none", "at least one log")
        return cls(
            [log.t - log.t[0] for log in logs],
            [log.u - log.u[0] for log in logs],
            np.concatenate([log.y for log in logs]),
        )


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
    # the covariance by the SVD of J (a near-singular J is reported, its pseudo-inverse used)
    _, sv, vt = np.linalg.svd(J, full_matrices=False)
    keep = sv > SINGULAR * sv[0]
    inv = (vt[keep].T / sv[keep] ** 2) @ vt[keep]
    cov = s2 * inv[:p, :p]
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    q = float(stats.t.ppf(0.975, dof))
    theta = result.x[:p]
    values = np.exp(theta)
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


def _result(
    drive: DriveParameters,
    free: tuple[str, ...],
    data: _Data,
    result: optimize.OptimizeResult,
) -> LinearFit:
    """The estimates, the Jacobian's intervals and the fit of a finished search."""
    w = wald(result, free)
    r = result.fun
    y = data.y
    cuts = np.cumsum([0] + [u.size for u in data.u])
    parts = [slice(int(a), int(b)) for a, b in itertools.pairwise(cuts)]
    experiments = tuple(fit_percent(y[k], y[k] - r[k]) for k in parts)
    tests = tuple(residual_test(r[k], u) for k, u in zip(parts, data.u, strict=True))
    failed = [i for i, test in enumerate(tests) if not (test.white and test.independent)]
    verdict = f"log {failed[0] + 1}: {tests[failed[0]].verdict}" if failed else tests[0].verdict
    return LinearFit(
        names=free,
        values=w.values,
        low=w.low,
        high=w.high,
        covariance=w.covariance,
        correlation=w.correlation,
        fit_percent=fit_percent(y, y - r),
        sigma=w.sigma,
        offset=float(result.x[len(free)]),
        unidentifiable=w.weak,
        drive=drive.replace(**{name: float(v) for name, v in zip(free, w.values, strict=True)}),
        experiments=experiments,
        residual_tests=tests,
        verdict=verdict,
        nfev=int(result.nfev),
    )
