"""The linear structure fitted to logs: the paper's parameters as output error.

The model is ehsd's exact simulation of the closed loop (:func:`ehsd.compute.simulation.
forced_response`) with the link and the feedback that were in the loop during the test,
the command held between its samples (``"zoh"``, a digital controller's output and the
default of MATLAB's ``iddata``) or linear between them (``"foh"``): :func:`response`.
The free parameters are fitted in the
logarithm of their SI values (every one of them is positive, and a step in the logarithm
is a relative step, so parameters of any unit are scaled alike), with scipy's bounded
``least_squares`` (trust region reflective).  Not in the logarithm of their ratio to the
start: a search that starts at x = 0 is stopped by scipy's ``xtol`` test, which is
relative to |x|, before its first step when the trust region's first trial, of radius 1,
is rejected (seen on 9 of 100 synthetic logs).  The Jacobian is a
forward difference whose 1 + p simulations are one batched call of the compiled kernel.

Several starts and the intervals: :mod:`ehsd.identification.search`.  The position's
offset is estimated with the parameters; a held-out log is compared with
:func:`compare`, its offset alone estimated (the mean of the difference).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ehsd.compute.simulation import forced_response
from ehsd.errors import ParameterError
from ehsd.identification.logs import Log
from ehsd.identification.search import Search, Wald, forward_points, search, wald
from ehsd.identification.validate import ResidualTest, fit_percent, residual_test
from ehsd.model.links import Link
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import FloatArray

__all__ = [
    "DEFAULT_FREE",
    "INTERSAMPLE",
    "LINEAR",
    "LinearFit",
    "compare",
    "delayed",
    "fit_linear",
    "interchanged",
    "response",
    "start_values",
]

#: The paper's nine parameters of the linear model.
LINEAR = ("k_eb", "T_cw", "k_Qi", "T_2a", "T_1a", "F", "T_c", "zeta_c", "k_fb")
#: What a position test of the closed loop determines: u → y sees the loop's gain only as
#: k_eb·k_Qi/F, so ``k_Qi`` stands for it, ``k_eb`` and ``F`` are held as configured.
DEFAULT_FREE = ("k_Qi", "T_cw", "T_2a", "T_1a", "T_c", "zeta_c", "k_fb")
#: How the command behaves between its samples: held, or linear (see :func:`response`).
INTERSAMPLE = ("zoh", "foh")
#: The relative step of the forward differences, in the logarithm of a parameter.
_STEP = 1e-6


@dataclass(frozen=True)
class LinearFit:
    """The result of :func:`fit_linear`.

    Attributes
    ----------
    names
        The free parameters, in the order of the arrays.
    wald
        Their estimates with the Jacobian's intervals
        (:class:`~ehsd.identification.search.Wald`); ``values``, ``low``, ``high``
        (SI), ``covariance`` and ``correlation`` (of the estimates of ``log(value)``),
        ``sigma`` and ``unidentifiable`` are its fields.
    fit_percent
        MATLAB's ``compare`` fit, 100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖), over all logs.
    offsets
        Each log's position offset, estimated with the parameters [m] (its ``y`` minus
        the model's response from rest).
    drive
        The starting drive with the estimates put in.
    experiments
        Each log's fit [%] (MATLAB's ``compare``), in the order given.
    residual_tests
        Each log's :func:`~ehsd.identification.validate.residual_test` (``resid``).
    verdict
        Whether the structure explains the data: the first log whose residuals fail,
        else that all pass.
    delay
        The command's delay the fit assumed [samples].
    relabelled
        The data fit the valve's and the cylinder's second-order factors interchanged
        equally, and the labelling nearest the configured drive is given
        (:func:`interchanged`).
    starts, agreeing
        The searches made (:func:`~ehsd.identification.search.search`) and how many of
        them reached the best cost.
    nfev
        Batched simulations made (a Jacobian's 1 + p designs are one).
    rss, dof
        The residual sum of squares [m²] and its degrees of freedom (the samples fitted
        less the parameters and offsets).
    """

    names: tuple[str, ...]
    wald: Wald
    fit_percent: float
    offsets: tuple[float, ...]
    drive: DriveParameters
    experiments: tuple[float, ...]
    residual_tests: tuple[ResidualTest, ...]
    verdict: str
    relabelled: bool
    delay: int
    starts: int
    agreeing: int
    nfev: int
    rss: float
    dof: int

    @property
    def values(self) -> FloatArray:
        """The estimates (SI)."""
        return self.wald.values

    @property
    def low(self) -> FloatArray:
        """The lower 95 % bounds (SI)."""
        return self.wald.low

    @property
    def high(self) -> FloatArray:
        """The upper 95 % bounds (SI)."""
        return self.wald.high

    @property
    def covariance(self) -> FloatArray:
        """The covariance of the estimates of ``log(value)``."""
        return self.wald.covariance

    @property
    def correlation(self) -> FloatArray:
        """Their correlation matrix."""
        return self.wald.correlation

    @property
    def sigma(self) -> float:
        """The residuals' standard deviation [m]."""
        return self.wald.sigma

    @property
    def unidentifiable(self) -> tuple[str, ...]:
        """The parameters the data cannot tell apart (empty when all are determined)."""
        return self.wald.weak


def start_values(drive: DriveParameters, free: tuple[str, ...]) -> FloatArray:
    """The values of the parameters ``free`` of a single drive, where a search starts.

    Raises
    ------
    ParameterError
        For an unknown or repeated name, no name, or a drive that is a batch.
    """
    unknown = [name for name in free if name not in LINEAR]
    if unknown or len(set(free)) != len(free) or not free:
        raise ParameterError("free", ", ".join(free), f"distinct names of {', '.join(LINEAR)}")
    if drive.size != 1:
        raise ParameterError("drive", f"a batch of {drive.size}", "a single drive")
    return np.array([float(np.ravel(getattr(drive, name))[0]) for name in free])


def fit_linear(
    drive: DriveParameters,
    link: Link,
    logs: list[Log],
    free: tuple[str, ...] = LINEAR,
    *,
    bounds: float = 10.0,
    starts: int = 4,
    intersample: str = "zoh",
    exclude: Sequence[np.ndarray | None] | None = None,
    delay: int = 0,
    around: DriveParameters | None = None,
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
        Each free parameter is searched within ``[value / bounds, value * bounds]`` of
        its value in ``around`` (default: in ``drive``).
    starts
        The searches, from the drive and from the best Sobol points of the box.
    intersample
        The command between its samples, of :data:`INTERSAMPLE` (:func:`response`).
    exclude
        Per log, the samples left out of the fit (True), or None for none: the simulation
        runs through them, their residuals are not counted.
    delay
        The samples the command takes to reach the loop (a controller's or a logger's dead
        time): the model's command is the log's, ``delay`` samples later (:func:`delayed`).
    around
        The drive the search box is centred on (a profile's refits keep the box of the
        fit they refit, whatever their start).

    Returns
    -------
    LinearFit
        The estimates, their intervals and the fit.

    Raises
    ------
    ParameterError
        For an unknown or repeated free parameter, or a drive that is a batch.
    """
    start = start_values(drive, free)
    if intersample not in INTERSAMPLE:
        raise ParameterError("intersample", intersample, f"one of {', '.join(INTERSAMPLE)}")
    centre = start if around is None else start_values(around, free)
    if isinstance(delay, bool) or not isinstance(delay, int) or delay < 0:
        raise ParameterError("delay", delay, "a whole number of samples, 0 or more")
    data = _Data.of(logs, exclude, delay)

    def simulate(theta: FloatArray) -> FloatArray:
        """The responses (rows) of the designs whose log-parameters are the rows of theta."""
        batch = drive.replace(**{name: np.exp(theta[:, j]) for j, name in enumerate(free)})
        return np.concatenate(
            [response(batch, link, t, u, intersample) for t, u in zip(data.t, data.u, strict=True)],
            axis=-1,
        )

    p, m = len(free), len(logs)
    keep, which = data.keep, data.which[data.keep]
    # each log's offset: the indicator of its samples
    indicator = (which[:, None] == np.arange(m)[None, :]).astype(np.float64)
    y_kept = data.y[keep]

    # an unstable trial design's residuals, held finite and small enough to square and sum
    big = 1e3 * (float(np.max(np.abs(y_kept))) + 1.0)

    def finite(a: FloatArray) -> FloatArray:
        return np.asarray(np.clip(np.nan_to_num(a, nan=big, posinf=big, neginf=-big), -big, big))

    def rows(x: FloatArray) -> FloatArray:
        """The residuals of the points that are the rows of x (log-parameters, offsets)."""
        with np.errstate(over="ignore", invalid="ignore"):
            return finite(simulate(x[:, :p])[:, keep] + x[:, p + which] - y_kept)

    def jacobian(x: FloatArray) -> FloatArray:
        with np.errstate(over="ignore", invalid="ignore"):
            y = finite(simulate(forward_points(x[:p], _STEP))[:, keep])
        return np.concatenate([((y[1:] - y[0]) / _STEP).T, indicator], axis=1)

    def offsets(trial: FloatArray) -> FloatArray:
        """The candidate starts with each log's offset that fits them best (the mean)."""
        with np.errstate(over="ignore", invalid="ignore"):
            miss = y_kept - simulate(trial[:, :p])[:, keep]
            trial[:, p:] = (miss @ indicator) / indicator.sum(axis=0)
        return trial

    # the search in log(value / 1 SI unit), not from 0 (see the module's description)
    first = [float(log.y[0]) for log in logs]
    x0 = np.concatenate([np.log(start), first])
    spread = float(np.std(data.y)) or 1.0
    box = (
        np.concatenate([np.log(centre / bounds), np.full(m, -np.inf)]),
        np.concatenate([np.log(centre * bounds), np.full(m, np.inf)]),
    )
    found = search(
        rows, x0, box, jacobian=jacobian, x_scale=np.concatenate([np.ones(p), np.full(m, spread)]),
        starts=starts, candidates=offsets, equivalent=interchanged(free),
    )  # fmt: skip
    return _result(drive, free, data, found, delay)


@dataclass(frozen=True)
class _Data:
    """The logs' time axes from 0, inputs from their first sample, the positions, and the
    samples fitted (``keep``: all but the excluded ones, over the logs joined)."""

    t: list[FloatArray]
    u: list[FloatArray]
    y: FloatArray
    keep: np.ndarray
    which: np.ndarray

    @classmethod
    def of(
        cls, logs: list[Log], exclude: Sequence[np.ndarray | None] | None, delay: int = 0
    ) -> _Data:
        if not logs:
            raise ParameterError("logs", "none", "at least one log")
        masks = list(exclude) if exclude is not None else [None] * len(logs)
        if len(masks) != len(logs):
            raise ParameterError("exclude", f"{len(masks)} masks", f"one per log ({len(logs)})")
        keep = np.concatenate(
            [
                np.ones(len(log), bool) if m is None else ~np.asarray(m, bool)
                for log, m in zip(logs, masks, strict=True)
            ]
        )
        which = np.repeat(np.arange(len(logs)), [len(log) for log in logs])
        return cls(
            [log.t - log.t[0] for log in logs],
            [delayed(log.u - log.u[0], delay) for log in logs],
            np.concatenate([log.y for log in logs]),
            keep,
            which,
        )


def _result(
    drive: DriveParameters,
    free: tuple[str, ...],
    data: _Data,
    found: Search,
    delay: int,
) -> LinearFit:
    """The estimates, the Jacobian's intervals and the fit of a finished search."""
    result = found.result
    w = wald(result, free)
    r = result.fun
    y = data.y[data.keep]
    cuts = np.cumsum([0] + [int(np.sum(data.which[data.keep] == k)) for k in range(len(data.u))])
    parts = [slice(int(a), int(b)) for a, b in itertools.pairwise(cuts)]
    inputs = [u[data.keep[data.which == k]] for k, u in enumerate(data.u)]
    experiments = tuple(fit_percent(y[k], y[k] - r[k]) for k in parts)
    tests = tuple(residual_test(r[k], u) for k, u in zip(parts, inputs, strict=True))
    failed = [i for i, test in enumerate(tests) if not (test.white and test.independent)]
    verdict = f"log {failed[0] + 1}: {tests[failed[0]].verdict}" if failed else tests[0].verdict
    return LinearFit(
        names=free,
        wald=w,
        fit_percent=fit_percent(y, y - r),
        offsets=tuple(float(v) for v in result.x[len(free) :]),
        drive=drive.replace(**{name: float(v) for name, v in zip(free, w.values, strict=True)}),
        experiments=experiments,
        residual_tests=tests,
        verdict=verdict,
        relabelled=found.relabelled,
        delay=delay,
        starts=found.starts,
        agreeing=found.agreeing,
        nfev=found.nfev,
        rss=float(r @ r),
        dof=max(r.size - result.x.size, 1),
    )


def delayed(u: FloatArray, delay: int) -> FloatArray:
    """The command ``u`` as it reaches the loop ``delay`` samples later (the first value
    held before it)."""
    if delay == 0:
        return u
    return np.concatenate([np.full(min(delay, u.size), u[0]), u[: max(u.size - delay, 0)]])


def compare(
    drive: DriveParameters, link: Link, log: Log, intersample: str = "zoh", delay: int = 0
) -> tuple[float, FloatArray]:
    """MATLAB's ``compare`` of a model with a log it was not fitted to: the fit [%] and
    the model's response, offset by the mean difference (the only thing estimated)."""
    t, u = log.t - log.t[0], delayed(log.u - log.u[0], delay)
    y_hat = np.asarray(response(drive, link, t, u, intersample), dtype=np.float64).ravel()
    y_hat = y_hat + float(np.mean(log.y - y_hat))
    return fit_percent(log.y, y_hat), y_hat


def response(
    drive: DriveParameters, link: Link, t: FloatArray, u: FloatArray, intersample: str = "zoh"
) -> FloatArray:
    """The position Δy at the samples ``t`` (uniform, from 0) of the response from rest to
    the command ``u``, exact for the command held between samples (``"zoh"``) or linear
    between them (``"foh"``).

    The held command's response is the velocity of the response to its integral: that
    integral is linear between the samples, which :func:`~ehsd.compute.simulation.
    forced_response` simulates exactly, and the piston's velocity is a state (y' = v).
    """
    if intersample == "foh":
        return np.asarray(forced_response(drive, link, t, u).y)
    h = float(t[1] - t[0])
    integral = np.concatenate([[0.0], np.cumsum(u[:-1]) * h])
    return np.asarray(forced_response(drive, link, t, integral).v)


def interchanged(free: tuple[str, ...]) -> Callable[[FloatArray], FloatArray | None]:
    """The other labelling of the two second-order factors of a point in the log-search.

    The amplifier's 1/(T_2a² s² + T_1a s + 1) and the cylinder's 1/(T_c² s² + 2ζ_c T_c s + 1)
    are factors of one product in u → y: T_2a ↔ T_c with T_1a ↔ 2ζ_c T_c gives the same
    response whenever the link feeds back the position alone.  None when the four are not
    all free (the fixed ones break the symmetry).
    """
    names = ("T_2a", "T_1a", "T_c", "zeta_c")
    if not set(names) <= set(free):
        return lambda x: None
    a, b, c, z = (free.index(name) for name in names)

    def other(x: FloatArray) -> FloatArray:
        y = np.array(x, dtype=np.float64)
        y[a], y[c] = x[c], x[a]
        y[b] = math.log(2.0) + x[z] + x[c]
        y[z] = x[b] - math.log(2.0) - x[a]
        return y

    return other
