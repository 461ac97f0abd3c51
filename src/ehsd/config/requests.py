"""What a user asks on the command line, as the arguments of the library's calls.

A flag overrides its key in the configuration file, which overrides the library's
default; nothing here decides a bound, a default or an objective — those come from the
library (:func:`ehsd.design.bounds.search_space`, :data:`ehsd.compute.metrics.LIMITS`), so
the command line and the API give the same result for the same request.  Every mistake is
one :class:`~ehsd.errors.ConfigError` line naming the flag (or the file's key), the value
as written and what is expected.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.compute.metrics import DEFAULT_OBJECTIVE, LIMITS, OBJECTIVES
from ehsd.config.document import Config, did_you_mean, override
from ehsd.config.limits import MEMORY_BUDGET, check_samples, check_sweep_size
from ehsd.config.sections import limit_value, overshoot_percent, tolerances
from ehsd.config.units import to_si
from ehsd.design.bounds import search_space
from ehsd.design.constraints import Constraints
from ehsd.design.robust import Tolerances
from ehsd.errors import ConfigError, ParameterError
from ehsd.model.links import LINK_TYPES
from ehsd.model.physical import PhysicalDrive

if TYPE_CHECKING:
    from ehsd.design.sampling import Sampling

__all__ = [
    "MAX_AXIS_POINTS",
    "MEMORY_BUDGET",
    "RANGE_HELP",
    "SPEC_HELP",
    "axis_values",
    "check_samples",
    "check_sweep_size",
    "choice",
    "constraints",
    "inertia",
    "kinds",
    "levels",
    "need_physical",
    "need_tolerances",
    "objective",
    "range_flags",
    "search",
]

#: Largest ``num`` of one ``start:stop:num`` axis (the sweep limits the whole grid).
MAX_AXIS_POINTS = 1_000_000

#: What a range flag takes, for help texts and errors.
RANGE_HELP = "LO:HI, values may carry units ('0:200ms')"
#: What a sweep axis takes, for help texts and errors.
SPEC_HELP = "start:stop:num (inclusive, e.g. '1:6:6', '0:40ms:5') or a list ('1,2,4')"


def choice(flag: str, value: str, choices: Sequence[str]) -> str:
    """``value`` if it is one of ``choices``, else an error with a suggestion.

    Examples
    --------
    >>> choice("--link", "lead-lag", ["real-pd", "lead-lag"])
    'lead-lag'
    """
    if value in choices:
        return value
    hint = did_you_mean(value, choices, fallback=False)
    raise ConfigError(f"{flag} = {value!r}: expected one of {', '.join(choices)}{hint}")


def objective(settings: Mapping[str, Any], flag: str | None) -> str:
    """The objective: the flag, else the ``[tune]`` key, else the library's default."""
    if flag is not None:
        return choice("--objective", flag, OBJECTIVES)
    value: str = settings.get("objective", DEFAULT_OBJECTIVE)
    return value


def constraints(settings: Mapping[str, Any], flags: Mapping[str, str | None]) -> Constraints:
    """The hard constraints: each limit's flag, else its ``[tune]`` key, else the default.

    Parameters
    ----------
    settings
        The validated ``[tune]`` section.
    flags
        The limits' flags as written, by limit key (``None``: not given).
    """
    limits: dict[str, float | None] = {}
    for key, metric in LIMITS.items():
        text = flags.get(key)
        if text is not None:
            assert metric.limit is not None
            try:
                limits[key] = limit_value(metric.limit.flag, text, metric)
            except ParameterError as exc:
                raise ConfigError(str(exc)) from None
        else:
            limits[key] = settings.get(key)
    return Constraints.from_limits(limits)


def need_tolerances(config: Config, what: str) -> Tolerances:
    """The configuration's ``[tolerances]``, or an error saying that ``what`` needs them."""
    found = tolerances(config)
    if found is None:
        where = "the built-in example has none" if not config.raw else f"{config.source} has none"
        raise ConfigError(
            f"{what} needs the scatter of the drive's parameters from a [tolerances] section "
            f"({where}; add e.g. [tolerances] T_c = '±20 %')"
        )
    return found


def need_physical(config: Config, what: str = "--nonlinear") -> PhysicalDrive:
    """The configuration's physical drive, or an error saying that ``what`` needs one."""
    if config.physical is None:
        raise ConfigError(
            f"{what} needs a physical drive: {config.source} has no physical sections; add "
            "[supply], [fluid], [valve], [cylinder], [load], [gauge] and [amplifier], or "
            '[physical] preset = "paper" (see examples/paper-physical.toml)'
        )
    return config.physical


def sampling(
    cfg: Config, sample_time: str | None, discretisation: str | None, delay: bool | None
) -> Sampling | None:
    """The digital realisation asked for: ``--sample-time`` (with ``--discretisation`` and
    ``--delay``) over the config's ``[link]`` keys; None for a continuous link."""
    given = cfg.sampling
    if sample_time is None and given is None:
        for flag, value in (("--discretisation", discretisation), ("--delay", delay)):
            if value is not None:
                raise ConfigError(
                    f"{flag} needs a sample time (--sample-time or [link] sample_time)"
                )
        return None
    from ehsd.design.sampling import Sampling

    ts = given.sample_time if given is not None else 0.0
    if sample_time is not None:
        ts = to_si("--sample-time", sample_time, "s")
    method = discretisation or (given.method if given is not None else "tustin")
    late = delay if delay is not None else (given.delay if given is not None else False)
    flags = {"link.sample_time": "--sample-time", "link.discretisation": "--discretisation"}
    try:
        return Sampling(ts, method, late)
    except ParameterError as exc:
        flag = flags.get(exc.key, exc.key)
        raise ConfigError(f"{flag} = {exc.value!r}: expected {exc.expected}") from None


def inertia(text: str) -> float:
    """``--T-in`` as seconds, a time >= 0."""
    value = to_si("--T-in", text, "s")
    if not (math.isfinite(value) and value >= 0):
        raise ConfigError(f"--T-in = {text!r}: expected a time >= 0, e.g. '0.1 ms'")
    return value


def _parse_range(flag: str, text: str, unit: str) -> tuple[float, float]:
    """``LO:HI`` (each with an optional unit) as SI floats, LO < HI."""
    parts = [p.strip() for p in text.split(":")]
    if len(parts) != 2 or not all(parts):
        raise ConfigError(f"{flag} = {text!r}: expected {RANGE_HELP}")
    ends = []
    for which, part in zip(("LO", "HI"), parts, strict=True):
        try:
            ends.append(to_si(flag, part, unit))
        except ParameterError as exc:
            raise ConfigError(
                f"{flag} = {text!r}: {which} = {part!r}: expected {exc.expected}"
            ) from None
    lo, hi = ends
    if not lo < hi:
        raise ConfigError(f"{flag} = {text!r}: expected LO < HI")
    return lo, hi


def range_flags(
    kind: str, k_range: str | None, T_range: str | None, ranges: Sequence[str]
) -> dict[str, tuple[tuple[float, float], str, str]]:
    """Bounds from the command line: ``{name: ((lo, hi), flag, text)}``."""
    units = LINK_TYPES[kind].UNITS
    given: list[tuple[str, str, str]] = []
    for name, flag, text in (("k", "--k-range", k_range), ("T", "--T-range", T_range)):
        if text is not None:
            given.append((name, flag, text))
    for item in ranges:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ConfigError(f"--range = {item!r}: expected NAME=LO:HI, e.g. 'k=0.5:10'")
        given.append((name, f"--range {name}", text))
    out: dict[str, tuple[tuple[float, float], str, str]] = {}
    for name, flag, text in given:
        if name not in units:
            has = ", ".join(units) if units else "no parameters"
            hint = did_you_mean(name, units, fallback=False)
            raise ConfigError(f"{flag}: {kind} has no parameter '{name}' (it has {has}){hint}")
        if name in out:
            raise ConfigError(f"{flag}: bounds of {name} given twice")
        out[name] = (_parse_range(flag, text, units[name]), flag, text)
    return out


def search(
    config: Config,
    settings: Mapping[str, Any],
    kind: str,
    T_in: str | None,
    flag_bounds: Mapping[str, tuple[tuple[float, float], str, str]],
    *,
    realisable: bool = False,
) -> tuple[dict[str, tuple[float, float]], dict[str, float]]:
    """The search bounds and the held parameters of the link: what the user gave (flags
    over ``[tune]``, the inertia held at ``--T-in``, ``[tune] T_in`` or the configured
    link's), completed by the library's defaults of the kind.

    Raises
    ------
    ConfigError
        Naming where the offending bound or value was written.
    """
    units = LINK_TYPES[kind].UNITS
    origin: dict[str, tuple[str, object]] = {}
    bounds: dict[str, tuple[float, float]] = {}
    for name, pair in settings.get("bounds", {}).items():
        if name in units:  # [tune.bounds] of another link type than --link: not ours
            bounds[name] = pair
            origin[f"bounds.{name}"] = (f"{config.source}: tune.bounds.{name}", list(pair))
    for name, (pair, flag, text) in flag_bounds.items():
        bounds[name] = pair
        origin[f"bounds.{name}"] = (flag, text)
    fixed: dict[str, float] = {}
    if "T_in" in units and "T_in" not in bounds:
        if T_in is not None:
            fixed["T_in"] = inertia(T_in)
            origin["fixed.T_in"] = ("--T-in", T_in)
        elif "T_in" in settings:
            fixed["T_in"] = settings["T_in"]
            origin["fixed.T_in"] = (f"{config.source}: tune.T_in", settings["T_in"])
        elif config.link.kind == kind:
            fixed["T_in"] = float(config.link.parameters()["T_in"])  # type: ignore[arg-type]
            origin["fixed.T_in"] = ("link.T_in", fixed["T_in"])
    elif T_in is not None:
        why = "it is tuned (it has a range)" if "T_in" in units else f"{kind} has no inertia"
        raise ConfigError(f"--T-in: cannot hold T_in fixed: {why}")
    try:
        return search_space(config.drive, kind, bounds=bounds, fixed=fixed, realisable=realisable)
    except ParameterError as exc:
        name = exc.key.partition(".")[2]
        where, written = origin.get(exc.key, (exc.key, exc.value))
        shown = repr(written) if isinstance(written, str) else str(written)
        raise ConfigError(f"{where} = {shown}: {name} must be {exc.expected}") from None


def levels(text: str) -> tuple[float, ...]:
    """``0,0.5,1,2`` (percent, optionally with %) as increasing floats."""
    parts = [p.strip() for p in text.split(",")]
    if not all(parts):
        raise ConfigError(f"--levels = {text!r}: expected percentages, e.g. '0,1,2,5'")
    values = []
    for part in parts:
        try:
            values.append(overshoot_percent("--levels", part.rstrip("%").strip()))
        except ParameterError:
            raise ConfigError(f"--levels = {text!r}: {part!r} is not a percentage >= 0") from None
    if any(b <= a for a, b in itertools.pairwise(values)):
        raise ConfigError(f"--levels = {text!r}: expected increasing percentages")
    return tuple(values)


def kinds(text: str) -> tuple[str, ...]:
    """``real-pd,lead-lag`` as kinds of the registry, each once."""
    names = [p.strip() for p in text.split(",")]
    if not all(names):
        raise ConfigError(f"--kinds = {text!r}: expected names separated by commas")
    for name in names:
        choice("--kinds", name, list(LINK_TYPES))
    if len(set(names)) != len(names):
        raise ConfigError(f"--kinds = {text!r}: a kind is named twice")
    return tuple(names)


def axis_values(config: Config, name: str, flag: str, spec: str) -> np.ndarray:
    """The SI values of one sweep axis (``start:stop:num`` or a list), each checked as the
    link's parameter."""
    units = config.link.UNITS
    if name not in units:
        override(config, **{name: spec})  # raises the ConfigError naming the flag
        raise ConfigError(f"{flag}: {config.link.kind} has no parameter '{name}'")
    unit = units[name]
    text = spec.strip()

    def bad(why: str) -> ConfigError:
        return ConfigError(f"{flag} = {spec!r}: {why}; expected {SPEC_HELP}")

    if ":" in text:
        parts = [p.strip() for p in text.split(":")]
        if len(parts) != 3:
            raise bad(f"{len(parts)} fields")
        start, stop = (to_si(flag, p, unit) for p in parts[:2])
        if not re.fullmatch(r"\d+", parts[2]) or not 1 <= int(parts[2]) <= MAX_AXIS_POINTS:
            raise bad(f"num = {parts[2]!r} is not a whole number from 1 to {MAX_AXIS_POINTS}")
        values = np.linspace(start, stop, int(parts[2]))
        written = parts[:2]
    else:
        written = [p.strip() for p in text.split(",")]
        if not all(written):
            raise bad("empty value")
        values = np.array([to_si(flag, p, unit) for p in written], dtype=float)
    # the ends as written first: the message then shows the value the user wrote
    for item in dict.fromkeys(written):
        override(config, **{name: item})  # range check; the message names the flag
    try:  # a linspace from 0 may hold values below a range that allows 0
        config.link.PARAMETERS[name].check(flag, values, strict=True)
    except ParameterError as exc:
        raise ConfigError(
            f"{flag} = {spec!r}: it holds {name} = {exc.value:g}; expected {exc.expected}"
        ) from None
    return values
