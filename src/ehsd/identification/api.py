"""``ehsd.identify``: the drive's linear model from its own measurements, with confidence.

One call reads the files (time-domain logs, fitted jointly, or one measured frequency
response: :mod:`ehsd.identification.logs`, :mod:`ehsd.identification.frequency`), fits the
free parameters with the link that was in the loop during the test (the configuration's),
and returns an :class:`Identification`: the values with their 95 % intervals, the
covariance and correlation, each experiment's fit and residual test, held-out logs'
fit, and the verdict.  :meth:`Identification.toml` is the drive configuration every
command reads, its intervals as ``[tolerances]``.

The default free parameters are those a position test of the closed loop determines:
u → y sees the loop's gain only as the product k_eb·k_Qi/F, so ``k_Qi`` stands for it and
``k_eb`` (the electronics) and ``F`` (the piston's area) stay as configured; with them the
two lags and the two second-order factors and ``k_fb`` (the static gain is 1/k_fb).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from importlib import metadata
from typing import Any

import numpy as np
import tomli_w

from ehsd.compute.frequency import closed_loop_response
from ehsd.config.document import Config, load_config
from ehsd.config.physical import SECTIONS as PHYSICAL_SECTIONS
from ehsd.config.units import to_si
from ehsd.errors import ParameterError
from ehsd.identification.frequency import (
    FrequencyFit,
    FrequencyResponse,
    fit_frequency,
    read_frf,
)
from ehsd.identification.linear import (
    DEFAULT_FREE,
    LINEAR,
    LinearFit,
    compare,
    delayed,
    fit_linear,
    response,
)
from ehsd.identification.logs import Log, LogError, read_log
from ehsd.identification.profile import Profile, profile_intervals
from ehsd.identification.search import MAX_CORRELATION
from ehsd.identification.validate import ResidualTest, residual_test
from ehsd.model.parameters import DRIVE_UNITS
from ehsd.model.records import FloatArray

__all__ = [
    "DEFAULT_FREE",
    "MAX_DELAY",
    "MAX_SATURATED",
    "PROFILE_ABOVE",
    "SATURATION",
    "Curve",
    "Experiment",
    "Identification",
    "identify",
    "is_frequency_file",
    "saturated",
]

#: A sample whose |i| reaches this fraction of the current limit is saturated.
SATURATION = 0.99
#: A log with more saturated samples than this share is refused.
MAX_SATURATED = 0.2
#: ``profile="auto"`` profiles the parameters whose Wald interval is wider than ± this.
PROFILE_ABOVE = 0.1
#: The largest delay ``delay="auto"`` tries [samples].
MAX_DELAY = 50
#: A tolerance written for ``check-robust`` is 3 σ of a normal scatter; at and above this
#: relative width the parameter is left out of ``[tolerances]`` (and said so).
_MAX_TOLERANCE = 1.0


@dataclass(frozen=True)
class Experiment:
    """One data file's comparison with the identified model.

    ``fit_percent`` is MATLAB's ``compare`` (NRMSE fit; of the complex response for a
    frequency response); ``verdict`` the residual test's (``resid``) in a few words,
    empty for a frequency response and a held-out log; ``held_out``: not fitted, only compared.
    """

    path: str
    kind: str
    samples: int
    fit_percent: float
    verdict: str
    held_out: bool = False


@dataclass(frozen=True)
class Curve:
    """What a data file and the identified model say, for the figures of the report.

    For a log: ``x`` the time from its start [s], ``measured`` and ``model`` the position
    [m] (the model with the offset estimated), ``command`` the command [V] and ``test``
    the residual test.  For a frequency response: ``x`` the frequency [Hz], ``measured``
    and ``model`` the complex response [m/V], ``coherence`` (or None).
    """

    path: str
    kind: str
    x: FloatArray
    measured: np.ndarray
    model: np.ndarray
    command: FloatArray | None = None
    test: ResidualTest | None = None
    coherence: FloatArray | None = None
    held_out: bool = False


@dataclass(frozen=True)
class Identification:
    """The result of :func:`identify`.

    Attributes
    ----------
    structure
        ``"linear"``: the paper's nine parameters.
    names, units
        The free parameters and their SI units.
    start, values, low, high
        The configured value, the estimate and its 95 % interval of each (SI).
    interval
        How the intervals were found (Wald: from the Jacobian).
    covariance, correlation
        Of the estimates of log(value): σ of a log is the relative standard error.
    sigma
        The residuals' standard deviation (m for logs; nepers/radians for a response).
    fit_percent
        The fit over all the fitted data.
    experiments
        Each file's :class:`Experiment`, the held-out ones last.
    unidentifiable
        The parameters the data cannot tell apart.
    correlated
        The pairs whose estimates correlate above 0.99, with their correlation.
    verdict
        Whether the structure explains the data (the residual tests of the logs).
    relabelled
        The valve's and the cylinder's second-order factors fit the data interchanged as
        well; the labelling nearest the configuration is given.
    starts, agreeing, nfev
        The searches made, how many reached the best cost, the batched simulations.
    config
        The configuration the fit started from, with the identified drive in place.
    warnings
        What the data made the fit leave out (saturated samples), one line each.
    curves
        Each file's measured and modelled response (:class:`Curve`), in the order of
        ``experiments``.
    delay, delay_profile, sample_time
        The command's delay [samples] (of the smallest residual, with ``delay="auto"``),
        the residual's standard deviation at each delay tried, and the logs' sample time
        [s] (0 for a frequency response).
    profile_low, profile_high
        The profile-likelihood 95 % intervals (NaN where not profiled; 0 or ∞ where a
        bound lies beyond the search box), or None.
    """

    structure: str
    names: tuple[str, ...]
    units: tuple[str, ...]
    start: FloatArray
    values: FloatArray
    low: FloatArray
    high: FloatArray
    interval: str
    covariance: FloatArray
    correlation: FloatArray
    sigma: float
    fit_percent: float
    experiments: tuple[Experiment, ...]
    unidentifiable: tuple[str, ...]
    correlated: tuple[tuple[str, str, float], ...]
    verdict: str
    relabelled: bool
    starts: int
    agreeing: int
    nfev: int
    config: Config
    warnings: tuple[str, ...] = ()
    curves: tuple[Curve, ...] = ()
    delay: int = 0
    delay_profile: tuple[tuple[int, float], ...] = ()
    sample_time: float = 0.0
    profile_low: FloatArray | None = None
    profile_high: FloatArray | None = None

    @property
    def relative_error(self) -> FloatArray:
        """Each estimate's relative standard error (σ of its logarithm)."""
        return np.sqrt(np.maximum(np.diag(self.covariance), 0.0))

    def _profiles(self) -> tuple[FloatArray, FloatArray]:
        nan = np.full(len(self.names), np.nan)
        if self.profile_low is None or self.profile_high is None:
            return nan, nan
        return self.profile_low, self.profile_high

    @property
    def profiled(self) -> tuple[str, ...]:
        """The parameters with a profile-likelihood interval."""
        low, _ = self._profiles()
        return tuple(n for n, v in zip(self.names, low, strict=True) if not math.isnan(v))

    def tolerances(self) -> dict[str, float]:
        """The ``[tolerances]`` of :meth:`toml`: 3 σ relative, for a normal scatter, of
        each determined free parameter whose width is below 1."""
        out = {}
        for name, rel in zip(self.names, self.relative_error, strict=True):
            if name not in self.unidentifiable and 3.0 * rel < _MAX_TOLERANCE:
                out[name] = float(3.0 * rel)
        return out

    def to_dict(self) -> dict[str, Any]:
        """The result as plain JSON-able values (SI)."""
        rows = zip(
            self.names, self.units, self.start, self.values, self.low, self.high, strict=True
        )
        return {
            "structure": self.structure,
            "interval": self.interval,
            "parameters": {
                name: {
                    "unit": unit,
                    "start": float(s),
                    "value": float(v),
                    "low": float(lo),
                    "high": float(hi),
                    "relative_error": float(e),
                }
                for (name, unit, s, v, lo, hi), e in zip(rows, self.relative_error, strict=True)
            },
            "profile": {
                name: [_finite(lo), _finite(hi)]
                for name, lo, hi in zip(self.names, *self._profiles(), strict=True)
                if not math.isnan(lo)
            },
            "correlation": self.correlation.tolist(),
            "sigma": self.sigma,
            "fit_percent": self.fit_percent,
            "experiments": [e.__dict__ for e in self.experiments],
            "unidentifiable": list(self.unidentifiable),
            "correlated": [list(pair) for pair in self.correlated],
            "verdict": self.verdict,
            "relabelled": self.relabelled,
            "starts": self.starts,
            "agreeing": self.agreeing,
            "simulations": self.nfev,
            "drive": {name: float(getattr(self.config.drive, name)) for name in LINEAR},
            "tolerances": self.tolerances(),
            "warnings": list(self.warnings),
            "delay_samples": self.delay,
            "delay_s": self.delay * self.sample_time,
            "delay_profile": [list(row) for row in self.delay_profile],
        }

    def toml(self) -> str:
        """The configuration with the identified ``[drive]`` (all nine parameters, every
        digit) and the intervals as ``[tolerances]``; the other sections as configured
        (the physical ones left out: the drive is now the identified linear model)."""
        try:  # the installed distribution's (ehsd.__version__ would be an import cycle)
            version = metadata.version("ehsd")
        except metadata.PackageNotFoundError:
            version = "(not installed)"
        raw = {
            key: value
            for key, value in self.config.raw.items()
            if key not in ("drive", "tolerances", *PHYSICAL_SECTIONS)
        }
        drive = {name: float(getattr(self.config.drive, name)) for name in LINEAR}
        if "link" not in raw:
            raw = {"link": self.config.link.describe(), **raw}
        tolerances: dict[str, Any] = {n: f"±{100 * w:.4g} %" for n, w in self.tolerances().items()}
        if tolerances:
            tolerances["distribution"] = "normal"
        document = {"drive": drive, **raw}
        if tolerances:
            document["tolerances"] = tolerances
        files = ", ".join(e.path for e in self.experiments if not e.held_out)
        lines = [
            f"# The drive identified by ehsd {version} (ehsd identify) from {files}",
            f"# fit {self.fit_percent:.2f} %; {self.verdict}",
            "# [drive]: the nine parameters in SI; [tolerances]: 3 sigma of each estimate,",
            "# a normal scatter (the estimates' correlations are not carried over).",
        ]
        if self.unidentifiable:
            lines.append(f"# not determined by the data: {', '.join(self.unidentifiable)}")
        left = [
            n for n in self.names if n not in self.tolerances() and n not in self.unidentifiable
        ]
        lines += [f"# {n}: its interval is wider than ±100 %, no tolerance written" for n in left]
        return "\n".join(lines) + "\n" + tomli_w.dumps(document)


def _finite(value: float) -> float | None:
    """A bound for JSON: None where it is unbounded (0 or ∞)."""
    return None if value == 0.0 or math.isinf(value) else float(value)


def is_frequency_file(path: str | os.PathLike[str]) -> bool:
    """Whether a data file is a frequency response (its first column is ``f``)."""
    try:
        with open(path, encoding="utf-8") as handle:
            for line in handle:
                if line.strip() and not line.lstrip().startswith("#"):
                    return line.split(",")[0].split("[")[0].strip() == "f"
    except (OSError, UnicodeDecodeError):
        return False  # the log reader says what is wrong with it
    return False


def _configuration(config: Config | str | os.PathLike[str] | None) -> Config:
    if config is None:
        return Config()
    if isinstance(config, Config):
        return config
    return load_config(config)


def _fixed(config: Config, fix: Mapping[str, object]) -> Config:
    """The configuration with the ``fix`` values (SI numbers or strings with units)."""
    changes = {}
    for name, value in fix.items():
        if name not in LINEAR:
            raise ParameterError(f"fix {name}", value, f"one of {', '.join(LINEAR)}")
        changes[name] = to_si(f"fix {name}", value, DRIVE_UNITS[name])
    if not changes:
        return config
    return replace(config, drive=config.drive.replace(**changes))


def _read(
    data: Sequence[str | os.PathLike[str] | Log | FrequencyResponse], resample: bool
) -> list[Any]:
    out: list[Any] = []
    for item in data:
        if isinstance(item, (Log, FrequencyResponse)):
            out.append(item)
        elif is_frequency_file(item):
            out.append(read_frf(item))
        else:
            out.append(read_log(item, resample=resample))
    return out


def identify(
    data: Sequence[str | os.PathLike[str] | Log | FrequencyResponse] | str | os.PathLike[str],
    config: Config | str | os.PathLike[str] | None = None,
    *,
    free: Sequence[str] | None = None,
    fix: Mapping[str, object] | None = None,
    validate: Sequence[str | os.PathLike[str] | Log] = (),
    starts: int = 4,
    bounds: float = 10.0,
    resample: bool = False,
    intersample: str = "zoh",
    current_limit: float | None = None,
    delay: int | str = 0,
    profile: str | Sequence[str] = "auto",
) -> Identification:
    """Identify the drive's linear model from logs of a test or a frequency response.

    Parameters
    ----------
    data
        Logs (CSV files or :class:`~ehsd.identification.logs.Log`), fitted jointly, or one
        frequency response (a file whose first column is ``f``).
    config
        The drive the fit starts from and the link that was in the loop during the
        test (a :class:`~ehsd.config.document.Config` or a file; default: the paper's).
    free
        The parameters to estimate (default :data:`DEFAULT_FREE`); the others are held.
    fix
        Values to hold instead of the configured ones, by name (``{"F": "91.5 cm^2"}``).
    validate
        Logs not fitted, only compared with the identified model (fit % of each).
    starts
        Searches from several starts (:func:`ehsd.identification.search.search`).
    bounds
        Each free parameter is searched within a factor ``bounds`` of its start.
    resample
        Interpolate logs sampled unevenly onto a uniform grid (else an error).
    intersample
        The command between its samples: ``"zoh"`` held (a digital controller's output,
        as MATLAB's ``iddata`` assumes) or ``"foh"`` linear (an analogue command logged).
    current_limit
        The valve's current limit [A] (default: the physical sections' ``I_max``, else
        none): a log's samples at it are left out of the fit, with a warning
        (:func:`saturated`).
    delay
        The samples the command takes to reach the loop (a controller's or a logger's dead
        time), or ``"auto"``: estimated as the delay of the smallest residual.
    profile
        The parameters given profile-likelihood intervals as well
        (:mod:`ehsd.identification.profile`): ``"auto"`` those whose Wald interval is
        wider than ±:data:`PROFILE_ABOVE` or that the data cannot tell apart, ``"all"``,
        ``"none"``, or names (logs only).

    Examples
    --------
    >>> import ehsd
    >>> result = ehsd.identify("examples/identify/steps.csv")  # doctest: +SKIP
    """
    if isinstance(data, (str, os.PathLike)):
        data = [data]
    if not data:
        raise ParameterError("data", "none", "at least one log or frequency response")
    names = tuple(DEFAULT_FREE if free is None else free)
    cfg = _fixed(_configuration(config), fix or {})
    held = set(fix or ()) & set(names)
    if held:
        raise ParameterError("free", ", ".join(sorted(held)), "parameters not also fixed")
    items = _read(data, resample)
    responses = [item for item in items if isinstance(item, FrequencyResponse)]
    held_out = _read(validate, resample)
    if responses and (len(items) > 1 or held_out):
        raise ParameterError(
            "data", ", ".join(_name(i) for i in items), "one frequency response alone, or logs"
        )
    if any(isinstance(item, FrequencyResponse) for item in held_out):
        raise ParameterError("validate", ", ".join(map(_name, held_out)), "time-domain logs")
    start = np.array([float(getattr(cfg.drive, n)) for n in names])
    if responses:
        return _from_frequency(cfg, names, start, responses[0], starts, bounds)
    if current_limit is None and cfg.physical is not None:
        current_limit = float(cfg.physical.I_max)
    if delay != "auto" and (isinstance(delay, bool) or not isinstance(delay, int) or delay < 0):
        raise ParameterError("delay", delay, "a whole number of samples, 0 or more, or 'auto'")
    if delay != 0 and len({round(log.sample_time, 12) for log in items + held_out}) > 1:
        raise ParameterError("delay", delay, "logs of one sample time (a delay in samples)")
    if isinstance(profile, str) and profile not in ("auto", "all", "none"):
        raise ParameterError("profile", profile, "auto, all, none or names of the free ones")
    if not isinstance(profile, str) and not set(profile) <= set(names):
        raise ParameterError("profile", ", ".join(profile), f"names of {', '.join(names)}")
    options = _Options(starts, bounds, intersample, current_limit, delay, profile)
    return _from_logs(cfg, names, start, items, held_out, options)


def _summary(test: ResidualTest) -> str:
    """The residual test in a few words: how many lags fall outside the 99 % bands."""
    auto = "white" if test.white else "correlated"
    cross = "independent of u" if test.independent else "correlated with u"
    return (
        f"residuals {auto} ({test.auto_outside} of {test.lags.size - 1} lags outside 99 %), "
        f"{cross} ({test.cross_outside} of {test.cross_lags.size})"
    )


def saturated(log: Log, current_limit: float | None) -> tuple[np.ndarray | None, str | None]:
    """The samples of ``log`` at the valve's current limit (|i| ≥ 99 % of it) and the
    warning that says how many are left out of the fit; (None, None) without an ``i``
    column, a limit, or a saturated sample.

    Raises
    ------
    LogError
        When more than :data:`MAX_SATURATED` of the samples are saturated: the linear
        structure cannot describe such a test.
    """
    i = log.columns.get("i")
    if i is None or current_limit is None:
        return None, None
    mask = np.abs(i) >= SATURATION * current_limit
    count = int(mask.sum())
    if count == 0:
        return None, None
    share = count / mask.size
    first = int(np.argmax(mask))
    if share > MAX_SATURATED:
        raise LogError(
            log.path, "column 'i'", f"{100 * share:.0f} % of the samples are at the current "
            f"limit {current_limit:g} A (from t = {log.t[first]:g} s): expected a test within "
            "the valve's limit (a smaller command)"
        )  # fmt: skip
    return mask, (
        f"{log.path}: {count} samples at the current limit {current_limit:g} A (from t = "
        f"{log.t[first]:g} s) left out of the fit; the response just after them still "
        "carries the saturation: a smaller command avoids it"
    )


def _name(item: Any) -> str:
    return str(getattr(item, "path", item))


@dataclass(frozen=True)
class _Options:
    """How :func:`identify` fits logs."""

    starts: int
    bounds: float
    intersample: str
    current_limit: float | None
    delay: int | str
    profile: str | Sequence[str] = "none"


def _fit_logs(
    cfg: Config, names: tuple[str, ...], logs: list[Log], masks: list[Any], options: _Options
) -> tuple[LinearFit, tuple[tuple[int, float], ...]]:
    """The fit at the given delay, or (``"auto"``) at the delay of the smallest residual:
    from 0 up, each delay's fit started from the last one's, until the residual has grown
    twice in a row or :data:`MAX_DELAY` is reached, then that delay's search from the
    configured drive as for a given one; with the profile (delay, σ)."""

    def at(delay: int, drive: Any, starts: int) -> LinearFit:
        return fit_linear(
            drive, cfg.link, logs, names, bounds=options.bounds, starts=starts,
            intersample=options.intersample, exclude=masks, delay=delay,
        )  # fmt: skip

    if options.delay != "auto":
        fit = at(int(options.delay), cfg.drive, options.starts)
        return fit, ((fit.delay, fit.sigma),)
    fits = [at(0, cfg.drive, options.starts)]
    rising = 0
    while rising < 2 and len(fits) <= MAX_DELAY:
        fits.append(at(len(fits), fits[-1].drive, 1))
        rising = rising + 1 if fits[-1].sigma > fits[-2].sigma else 0
    best = min(fits, key=lambda f: f.sigma)
    # the chosen delay's own search from the configured drive, its starts and its labelling
    final = at(best.delay, cfg.drive, options.starts)
    return final, tuple((f.delay, f.sigma if f is not best else final.sigma) for f in fits)


def _from_logs(
    cfg: Config,
    names: tuple[str, ...],
    start: FloatArray,
    logs: list[Log],
    held_out: list[Log],
    options: _Options,
) -> Identification:
    checks = [saturated(log, options.current_limit) for log in logs]
    warnings = tuple(w for _, w in checks if w is not None)
    fit, profile = _fit_logs(cfg, names, logs, [m for m, _ in checks], options)
    intersample, delay = options.intersample, fit.delay
    experiments = [
        Experiment(log.path, "log", len(log), fit_pc, _summary(test))
        for log, fit_pc, test in zip(logs, fit.experiments, fit.residual_tests, strict=True)
    ]
    curves = []
    for log, offset, test in zip(logs, fit.offsets, fit.residual_tests, strict=True):
        t, u = log.t - log.t[0], delayed(log.u - log.u[0], delay)
        y_hat = np.ravel(response(fit.drive, cfg.link, t, u, intersample)) + offset
        curves.append(Curve(log.path, "log", t, log.y, y_hat, log.u, test))
    for log in held_out:
        fit_pc, y_hat = compare(fit.drive, cfg.link, log, intersample, delay)
        test = residual_test(log.y - y_hat, log.u - log.u[0])
        experiments.append(
            Experiment(log.path, "log", len(log), fit_pc, _summary(test), held_out=True)
        )
        t = log.t - log.t[0]
        curves.append(Curve(log.path, "log", t, log.y, y_hat, log.u, test, held_out=True))
    result = _identification(
        cfg, names, start, fit, tuple(experiments), fit.verdict, warnings,
        tuple(curves),
    )  # fmt: skip
    profiled = _profiles(cfg, names, start, logs, [m for m, _ in checks], options, fit)
    return replace(
        result, delay=delay, delay_profile=profile, sample_time=logs[0].sample_time,
        profile_low=profiled.low, profile_high=profiled.high,
    )  # fmt: skip


def _profiles(
    cfg: Config,
    names: tuple[str, ...],
    start: FloatArray,
    logs: list[Log],
    masks: list[Any],
    options: _Options,
    fit: LinearFit,
) -> Profile:
    """The profile intervals the options ask for (see :func:`identify`)."""
    if options.profile == "none":
        chosen: tuple[str, ...] = ()
    elif options.profile == "all":
        chosen = names
    elif options.profile == "auto":
        wide = 0.5 * (fit.high - fit.low) / fit.values > PROFILE_ABOVE
        chosen = tuple(n for n, w in zip(names, wide, strict=True) if w or n in fit.unidentifiable)
    else:
        chosen = tuple(options.profile)
    if not chosen:
        nan = np.full(len(names), np.nan)
        return Profile(nan, nan.copy(), 0)

    def refit(name: str, value: float) -> LinearFit:
        others = tuple(n for n in names if n != name)
        return fit_linear(
            fit.drive.replace(**{name: value}), cfg.link, logs, others, bounds=options.bounds,
            starts=1, intersample=options.intersample, exclude=masks, delay=fit.delay,
            around=cfg.drive,
        )  # fmt: skip

    box = (start / options.bounds, start * options.bounds)
    return profile_intervals(fit, refit, chosen, box)


def _from_frequency(
    cfg: Config,
    names: tuple[str, ...],
    start: FloatArray,
    measured: FrequencyResponse,
    starts: int,
    bounds: float,
) -> Identification:
    fit = fit_frequency(cfg.drive, cfg.link, measured, names, bounds=bounds, starts=starts)
    experiment = Experiment(
        measured.path, "frequency response", measured.f.size, fit.fit_percent, ""
    )
    verdict = "a frequency response: no residual test (fit % of the complex response)"
    model = np.ravel(closed_loop_response(fit.drive, cfg.link, 2 * np.pi * measured.f))
    curve = Curve(
        measured.path, "frequency response", measured.f, measured.H, model,
        coherence=measured.coherence,
    )  # fmt: skip
    return _identification(cfg, names, start, fit, (experiment,), verdict, (), (curve,))


def _identification(
    cfg: Config,
    names: tuple[str, ...],
    start: FloatArray,
    fit: LinearFit | FrequencyFit,
    experiments: tuple[Experiment, ...],
    verdict: str,
    warnings: tuple[str, ...] = (),
    curves: tuple[Curve, ...] = (),
) -> Identification:
    """The record of a finished fit (``fit.wald``: its estimates and intervals)."""
    w = fit.wald
    corr = w.correlation
    correlated = tuple(
        (names[i], names[j], float(corr[i, j]))
        for i in range(len(names))
        for j in range(i + 1, len(names))
        if abs(corr[i, j]) > MAX_CORRELATION
    )
    return Identification(
        structure="linear",
        names=names,
        units=tuple(DRIVE_UNITS[n] for n in names),
        start=start,
        values=w.values,
        low=w.low,
        high=w.high,
        interval="Wald (from the Jacobian, t quantile with N − n degrees of freedom)",
        covariance=w.covariance,
        correlation=corr,
        sigma=w.sigma,
        fit_percent=fit.fit_percent,
        experiments=experiments,
        unidentifiable=w.weak,
        correlated=correlated,
        verdict=verdict,
        relabelled=fit.relabelled,
        starts=fit.starts,
        agreeing=fit.agreeing,
        nfev=fit.nfev,
        config=replace(cfg, drive=fit.drive),
        warnings=warnings,
        curves=curves,
    )
