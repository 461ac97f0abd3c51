"""The optional sections of a configuration: ``[study]``, ``[tolerances]``, ``[tune]`` and
``[criterion]``, each read on demand by the code that uses it, each mistake one line.

The limits of ``[tune]`` (and of the command line's flags) are those of the table of
figures (:data:`ehsd.compute.metrics.LIMITS`): every figure with a limit is a key here.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from typing import Any

from ehsd.compute.metrics import LIMITS, OBJECTIVES, Metric
from ehsd.config.document import Config
from ehsd.config.limits import check_study_size
from ehsd.config.reader import Reader, did_you_mean
from ehsd.config.units import to_si
from ehsd.design.criterion import Criterion
from ehsd.design.ranges import study_ranges
from ehsd.design.robust import Tolerances
from ehsd.design.study import StudySettings
from ehsd.errors import ParameterError, UnitError, show
from ehsd.model.links import LINK_TYPES
from ehsd.model.parameters import DRIVE_UNITS
from ehsd.model.physical import PhysicalDrive

__all__ = [
    "compute_settings",
    "cost_settings",
    "criterion",
    "limit_value",
    "margin_value",
    "overshoot_percent",
    "study_settings",
    "tolerance_value",
    "tolerances",
    "tune_settings",
]


# --------------------------------------------------------------------------- [study]

#: Keys of ``[study]``: kind of value and the SI unit of its numbers.
_STUDY_KEYS: dict[str, tuple[str, str]] = {
    "k_family": ("list", ""),
    "T_family": ("list", "s"),
    "T_family_k": ("number", ""),
    "t_in_range": ("list", ""),
    "t_in_points": ("int", ""),
    "t_in_tolerance": ("number", ""),
    "sample_range": ("list", ""),
    "sample_points": ("int", ""),
    "map_k": ("axis", ""),
    "map_T": ("axis", "s"),
    "limit_rtol": ("number", ""),
    "samples": ("int", ""),
}


def study_settings(config: Config) -> StudySettings:
    """The ``[study]`` section of a configuration as validated :class:`StudySettings`.

    Every key is optional; the ranges not given follow from the drive
    (:func:`ehsd.design.ranges.study_ranges`: the paper's for the paper's drive, else
    from its stability limit and time constants; a value given is kept as given)::

        [study]
        k_family = [1, 2, 3, 4, 5, 6]           # Fig. 5, at T = 0
        T_family = ["10 ms", "20 ms", "40 ms"]  # Fig. 6, at T_family_k
        T_family_k = 6                          # default: the configured link's k
        t_in_range = [0.001, 10]                # multiples of T_min
        t_in_points = 41
        t_in_tolerance = "5 %"                  # also of the sampling study
        sample_range = [0.01, 2]                # the digital link's T_s, multiples of T_min
        sample_points = 25
        map_k = [0.5, 8, 200]                   # start, stop, points
        map_T = ["0 s", "0.6 s", 200]

    Parameters
    ----------
    config
        A loaded configuration; its ``raw["study"]`` table is read.

    Raises
    ------
    ConfigError
        One line naming the ``study.*`` key, the value as written and what is expected.

    Examples
    --------
    >>> from ehsd.config.document import config_from_dict
    >>> cfg = config_from_dict({"study": {"k_family": [1, 3], "map_T": ["0 s", "0.2 s", 50]}})
    >>> s = study_settings(cfg)
    >>> s.k_family, s.map_T
    ((1.0, 3.0), (0.0, 0.2, 50))
    """
    reader = Reader(config.source)
    table = reader.section(config.raw, "study") or {}
    reader.check_keys(table, "study", _STUDY_KEYS)
    values: dict[str, Any] = {}
    for name, raw in table.items():
        kind, unit = _STUDY_KEYS[name]
        key = f"study.{name}"
        if kind in ("list", "axis"):
            if not isinstance(raw, list):
                expected = "[start, stop, points]" if kind == "axis" else "a list of values"
                raise reader.invalid(key, raw, expected)
            if kind == "axis":
                if len(raw) != 3:
                    raise reader.invalid(key, raw, "[start, stop, points]")
                start = reader.quantity(key, raw[0], unit)
                stop = reader.quantity(key, raw[1], unit)
                points = raw[2]
                if isinstance(points, bool) or not isinstance(points, int):
                    raise reader.invalid(key, raw, "a whole number of points as the third item")
                values[name] = (start, stop, points)
            else:
                values[name] = tuple(reader.quantity(key, v, unit) for v in raw)
        elif kind == "int":
            if isinstance(raw, bool) or not isinstance(raw, int):
                raise reader.invalid(key, raw, "a whole number")
            values[name] = raw
        else:
            values[name] = reader.quantity(key, raw, unit)
    values.update(_drive_ranges(config, values))
    try:
        settings = StudySettings(**values)
    except ParameterError as exc:
        written = table.get(exc.key.removeprefix("study."), exc.value)
        raise reader.invalid(exc.key, written, exc.expected) from None
    curves = len(settings.k_family) + len(settings.T_family) + settings.t_in_points + 2
    map_points = settings.map_k[2] * settings.map_T[2]
    check_study_size(map_points, curves, settings.samples, f"{config.source}: [study]")
    return settings


#: The keys of ``[study]`` whose default follows from the drive.
_RANGE_KEYS = ("k_family", "T_family", "t_in_range", "sample_range", "map_k", "map_T")


def _drive_ranges(config: Config, given: Mapping[str, Any]) -> dict[str, Any]:
    """The ranges ``[study]`` does not give, from the drive (:func:`study_ranges`), and
    the report's sentence on them."""
    missing = [n for n in _RANGE_KEYS if n not in given]
    if not missing or config.drive.shape != ():
        return {"ranges": "Ranges: as given in [study]."} if not missing else {}
    r = study_ranges(config.drive)
    points = StudySettings.map_k[2], StudySettings.map_T[2]
    rule: dict[str, Any] = {
        "k_family": r.k_family,
        "T_family": r.T_family,
        "t_in_range": r.t_in_range,
        "sample_range": r.sample_range,
        "map_k": (*r.map_k, points[0]),
        "map_T": (*r.map_T, points[1]),
    }
    out = {n: rule[n] for n in missing}
    if "T_family_k" not in given and not hasattr(config.link, "k"):
        out["T_family_k"] = r.T_family_k
    set_here = [n for n in _RANGE_KEYS if n in given]
    kept = f" [study] sets {', '.join(set_here)}." if set_here else ""
    out["ranges"] = r.sentence() + kept
    return out


# --------------------------------------------------------------------------- [tolerances]

#: Signs a tolerance may be written with: "±20 %", "+-20 %", "+/-20 %".
_PLUS_MINUS = re.compile(r"^\s*(?:±|\+-|\+/-)\s*")
_TOLERANCE_EXPECTED = "a relative tolerance in [0, 1), e.g. '±20 %' or 0.2"


def tolerance_value(key: str, value: object) -> float:
    """A relative tolerance as written (``"±20 %"``, ``"+-20 %"``, ``"20 %"``, ``0.2``).

    Parameters
    ----------
    key
        How the user named it (``"tolerances.T_c"``), for the message.
    value
        The value as written.

    Returns
    -------
    float
        The half-width of the relative scatter, 0 <= width < 1 (``0.2`` for ±20 %).

    Raises
    ------
    ParameterError
        Naming ``key`` and the value as written.

    Examples
    --------
    >>> tolerance_value("T_c", "±20 %"), tolerance_value("T_c", "+-5%"), tolerance_value("T_c", 0.3)
    (0.2, 0.05, 0.3)
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ParameterError(key, value, _TOLERANCE_EXPECTED)
    text = _PLUS_MINUS.sub("", value) if isinstance(value, str) else value
    try:
        width = to_si(key, text, "")
    except UnitError:
        raise ParameterError(key, value, _TOLERANCE_EXPECTED) from None
    if not (math.isfinite(width) and 0 <= width < 1):
        raise ParameterError(key, value, _TOLERANCE_EXPECTED)
    return width


def tolerances(config: Config, *, physical: bool = False) -> Tolerances | None:
    """The ``[tolerances]`` section of a configuration, or None without one.

    Keys are drive parameters with their relative scatter, and an optional
    ``distribution``::

        [tolerances]
        T_c = "±20 %"            # also "+-20 %", "20 %" or 0.2
        zeta_c = "±30 %"
        k_eb = 0.1
        distribution = "normal"  # or "uniform" (the default); normal: width = 3 σ

    or, for the physical drive (``check-robust --nonlinear``), the names of its
    parameters (:class:`~ehsd.model.physical.PhysicalDrive`)::

        [tolerances]
        m = "±10 %"
        beta_e = "±20 %"
        Q_N = "±10 %"
        b = "±50 %"

    Parameters
    ----------
    config
        A loaded configuration; its ``raw["tolerances"]`` table is read.
    physical
        The scatter of the physical drive's parameters (False: the linear drive's).
        ``k_eb``, ``k_fb``, ``T_cw`` and ``m`` are parameters of both.

    Raises
    ------
    ConfigError
        One line naming the ``tolerances.*`` key, the value as written and what is expected; an
        unknown key with a suggestion; a parameter of the other model, saying which
        check scatters it; an empty section.

    Examples
    --------
    >>> from ehsd.config.document import config_from_dict
    >>> cfg = config_from_dict({"tolerances": {"T_c": "±20 %", "zeta_c": 0.3}})
    >>> tolerances(cfg)
    Tolerances(relative={'T_c': 0.2, 'zeta_c': 0.3}, distribution='uniform')
    >>> tolerances(config_from_dict({"tolerances": {"T_c": "±200 %"}}, "my.toml"))
    Traceback (most recent call last):
    ...
    ehsd.errors.ConfigError: my.toml: tolerances.T_c = '±200 %': expected a relative \
tolerance in [0, 1), e.g. '±20 %' or 0.2
    >>> tolerances(config_from_dict({"tolerances": {"m": "±10 %", "beta_e": "±20 %"}}, "my.toml"))
    Traceback (most recent call last):
    ...
    ehsd.errors.ConfigError: my.toml: tolerances.beta_e = '±20 %': a parameter of the \
physical drive, which the linear model does not have; check-robust --nonlinear scatters it
    >>> tolerances(config_from_dict({"tolerances": {"m": "±10 %"}}), physical=True)
    Tolerances(relative={'m': 0.1}, distribution='uniform')
    """
    reader = Reader(config.source)
    table = reader.section(config.raw, "tolerances")
    if table is None:
        return None
    own = PhysicalDrive.UNITS if physical else DRIVE_UNITS
    other = DRIVE_UNITS if physical else PhysicalDrive.UNITS
    reader.check_keys(
        table, "tolerances", (*own, *(n for n in other if n not in own), "distribution")
    )
    for name, raw in table.items():
        if name in own or name == "distribution":
            continue
        if physical:
            why = (
                "a parameter of the linear model, which --nonlinear derives from the physical "
                "drive; scatter the physical drive's parameters instead (e.g. m, beta_e, Q_N, b)"
            )
        else:
            why = (
                "a parameter of the physical drive, which the linear model does not have; "
                "check-robust --nonlinear scatters it"
            )
        raise reader.error(f"tolerances.{name} = {show(raw)}: {why}")
    distribution = table.get("distribution", "uniform")
    if distribution not in ("uniform", "normal"):
        raise reader.invalid("tolerances.distribution", distribution, "'uniform' or 'normal'")
    relative: dict[str, float] = {}
    for name, raw in table.items():
        if name == "distribution":
            continue
        try:
            relative[name] = tolerance_value(f"tolerances.{name}", raw)
        except ParameterError as exc:
            raise reader.error(str(exc)) from None
    if not relative:
        example = "m = '±10 %'" if physical else "T_c = '±20 %'"
        raise reader.error(
            "tolerances: no parameter given; expected drive parameters with their scatter, "
            f"e.g. {example}"
        )
    try:
        return Tolerances(relative=relative, distribution=str(distribution))
    except ParameterError as exc:
        name = exc.key.removeprefix("tolerances.")
        raise reader.invalid(exc.key, table.get(name, exc.value), exc.expected) from None


# --------------------------------------------------------------------------- [tune]

#: Keys of ``[tune]`` besides the ``bounds`` table.
_TUNE_KEYS = ("link", "objective", *LIMITS, "seed", "T_in", "bounds")

_MARGIN_RE = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([^\s\d].*)?$")
_MARGIN_UNITS = {"deg": ("deg", "°", "degree", "degrees"), "dB": ("dB", "db")}


def margin_value(key: str, value: object, unit: str) -> float:
    """A stability margin as written: a bare number, or one with its unit (``"45 deg"``,
    ``"45°"``; ``"6 dB"``).  ``unit`` is ``"deg"`` or ``"dB"``.

    Raises
    ------
    ParameterError
        Naming ``key`` and the value as written, if it is not a number >= 0 in ``unit``.

    Examples
    --------
    >>> margin_value("min_phase_margin", "45°", "deg"), margin_value("g", "6 dB", "dB")
    (45.0, 6.0)
    """
    example = "'45 deg' or 45" if unit == "deg" else "'6 dB' or 6"
    expected = f"a margin >= 0 in {unit}, e.g. {example}"
    if unit == "deg":
        expected = f"a margin in [0, 180) deg, e.g. {example}"
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ParameterError(key, value, expected)
    if isinstance(value, str):
        m = _MARGIN_RE.match(value)
        if m is None or (m.group(2) is not None and m.group(2).strip() not in _MARGIN_UNITS[unit]):
            raise ParameterError(key, value, expected)
        number = float(m.group(1))
    else:
        number = float(value)
    if not (math.isfinite(number) and number >= 0 and (unit != "deg" or number < 180)):
        raise ParameterError(key, value, expected)
    return number + 0.0


def overshoot_percent(key: str, value: object) -> float:
    """A largest overshoot [%] as written: ``"2 %"``, ``"2%"`` or a bare number of percent.

    Raises
    ------
    ParameterError
        Naming ``key`` and the value as written, if it is not a percentage >= 0.

    Examples
    --------
    >>> overshoot_percent("max_overshoot", "2 %"), overshoot_percent("max_overshoot", 0)
    (2.0, 0.0)
    """
    expected = "a percentage >= 0, e.g. '0 %' or 2"
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ParameterError(key, value, expected)
    try:
        if isinstance(value, str) and "%" in value:
            percent = 100.0 * to_si(key, value, "")
        else:
            percent = to_si(key, value, "")
    except UnitError:
        raise ParameterError(key, value, expected) from None
    if not (math.isfinite(percent) and percent >= 0):
        raise ParameterError(key, value, expected)
    return percent + 0.0


def limit_value(key: str, value: object, metric: Metric) -> float | int:
    """A limit of a figure as written in ``[tune]`` or on the command line, in the figure's
    unit: a percentage (``"2 %"``, ``2``), degrees (``"45 deg"``, ``"45°"``, ``45``),
    decibels (``"6 dB"``, ``6``) or a whole number (a count).

    Parameters
    ----------
    key
        How the user named it (``"tune.max_overshoot"``, ``"--max-overshoot"``).
    value
        The value as written.
    metric
        The figure the limit is of (a record of :data:`ehsd.compute.metrics.LIMITS`).

    Raises
    ------
    ParameterError
        Naming ``key`` and the value as written, if it is not a valid limit.

    Examples
    --------
    >>> limit_value("--max-reversals", "3", LIMITS["max_reversals"])
    3
    >>> limit_value("--min-phase-margin", "60°", LIMITS["min_phase_margin"])
    60.0
    """
    limit = metric.limit
    assert limit is not None
    if limit.integer:
        if isinstance(value, str) and re.fullmatch(r"\s*\d+\s*", value):
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int) or value < limit.low:
            raise ParameterError(key, value, limit.expected)
        number: float = value
    elif metric.unit == "%":
        number = overshoot_percent(key, value)
    elif metric.unit in _MARGIN_UNITS:
        number = margin_value(key, value, metric.unit)
    else:
        number = to_si(key, value, metric.unit)
    try:
        checked = limit.check(number)
    except ParameterError:
        raise ParameterError(key, value, limit.expected) from None
    assert checked is not None
    return checked


def tune_settings(config: Config) -> dict[str, Any]:
    """The ``[tune]`` section of a configuration, validated, in SI (empty without one).

    Every key is optional; the command line overrides each::

        [tune]
        link = "real-pd"              # default: the configured link's type
        objective = "settling_time"   # or rise_time, itae, criterion
        max_overshoot = "0 %"         # percent (a bare number is percent too)
        max_reversals = 0
        min_phase_margin = "45 deg"   # optional; a bare number is degrees
        min_gain_margin = "6 dB"      # optional; a bare number is decibels
        seed = 0
        T_in = "0.1 ms"               # the real PD link's inertia, held fixed
        [tune.bounds]                 # in the units of each link parameter
        k = [0.5, 10]
        T = ["0 ms", "200 ms"]

    Parameters
    ----------
    config
        A loaded configuration; its ``raw["tune"]`` table is read.

    Returns
    -------
    dict
        Only the keys given: ``link`` (str), ``objective`` (str), ``max_overshoot``
        (float, %), ``max_reversals`` (int), ``min_phase_margin`` (float, deg),
        ``min_gain_margin`` (float, dB), ``seed`` (int), ``T_in`` (float, s),
        ``bounds`` (``{name: (lo, hi)}``, SI).

    Raises
    ------
    ConfigError
        One line naming the ``tune.*`` key, the value as written and what is expected.

    Examples
    --------
    >>> from ehsd.config.document import config_from_dict
    >>> cfg = config_from_dict({"tune": {"max_overshoot": "2 %",
    ...                                  "bounds": {"T": ["0 ms", "200 ms"]}}})
    >>> tune_settings(cfg)
    {'max_overshoot': 2.0, 'bounds': {'T': (0.0, 0.2)}}
    """
    reader = Reader(config.source)
    table = reader.section(config.raw, "tune")
    if table is None:
        return {}
    reader.check_keys(table, "tune", _TUNE_KEYS)
    out: dict[str, Any] = {}
    kind = config.link.kind
    if "link" in table:
        kind = table["link"]
        choices = [k for k, cls in LINK_TYPES.items() if cls.UNITS]
        if not isinstance(kind, str) or kind not in choices:
            expected = "one of " + ", ".join(choices)
            if isinstance(kind, str):
                expected += did_you_mean(kind, choices, fallback=False)
            raise reader.invalid("tune.link", kind, expected)
        out["link"] = kind
    if "objective" in table:
        objective = table["objective"]
        if not isinstance(objective, str) or objective not in OBJECTIVES:
            expected = "one of " + ", ".join(OBJECTIVES)
            if isinstance(objective, str):
                expected += did_you_mean(objective, OBJECTIVES, fallback=False)
            raise reader.invalid("tune.objective", objective, expected)
        out["objective"] = objective
    for key, metric in LIMITS.items():
        if key in table:
            try:
                out[key] = limit_value(f"tune.{key}", table[key], metric)
            except ParameterError as exc:
                raise reader.error(str(exc)) from None
    if "seed" in table:
        value = table["seed"]
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise reader.invalid("tune.seed", value, "a whole number >= 0")
        out["seed"] = value
    units = LINK_TYPES[kind].UNITS
    if "T_in" in table:
        if "T_in" not in units:
            raise reader.error(f"tune.T_in: link type {kind} has no inertia T_in")
        t_in = reader.quantity("tune.T_in", table["T_in"], "s")
        if not t_in >= 0:
            raise reader.invalid("tune.T_in", table["T_in"], "a time >= 0, e.g. '0.1 ms'")
        out["T_in"] = t_in
    if "bounds" in table:
        bounds = table["bounds"]
        if not isinstance(bounds, Mapping):
            raise reader.invalid("tune.bounds", bounds, "a table [tune.bounds], e.g. k = [0.5, 10]")
        reader.check_keys(bounds, "tune.bounds", units, what=f" for {kind}")
        out["bounds"] = {}
        for name, pair in bounds.items():
            key = f"tune.bounds.{name}"
            if not isinstance(pair, list) or len(pair) != 2:
                raise reader.invalid(key, pair, "[lo, hi]")
            lo, hi = (reader.quantity(key, v, units[name]) for v in pair)
            if not lo < hi:
                raise reader.invalid(key, pair, "[lo, hi] with lo < hi")
            out["bounds"][name] = (lo, hi)
    return out


# --------------------------------------------------------------------------- [criterion]


def criterion(config: Config) -> Criterion | None:
    """The ``[criterion]`` section of a configuration (the weights of the complex quality
    criterion, :class:`ehsd.Criterion`), or None without one.

    Every key is optional (the defaults of :class:`ehsd.Criterion`)::

        [criterion]
        settling_time = 1.0       # weight of t_s / t_s0 (the uncorrected drive's)
        overshoot = 0.1           # per percent of overshoot
        reversals = 0.1           # per velocity reversal
        itae = 1.0                # weight of ITAE / ITAE_0
        phase_margin = 0.02       # per degree of phase margin below min_phase_margin
        min_phase_margin = "45 deg"

    Parameters
    ----------
    config
        A loaded configuration; its ``raw["criterion"]`` table is read.

    Raises
    ------
    ConfigError
        One line naming the ``criterion.*`` key, the value as written and what is expected.

    Examples
    --------
    >>> from ehsd.config.document import config_from_dict
    >>> criterion(config_from_dict({"criterion": {"overshoot": 0.5}})).overshoot
    0.5
    """
    reader = Reader(config.source)
    table = reader.section(config.raw, "criterion")
    if table is None:
        return None
    names = [f.name for f in dataclasses.fields(Criterion)]
    reader.check_keys(table, "criterion", names)
    values: dict[str, float] = {}
    for name, value in table.items():
        key = f"criterion.{name}"
        if name == "min_phase_margin":
            try:
                values[name] = margin_value(key, value, "deg")
            except ParameterError as exc:
                raise reader.error(str(exc)) from None
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise reader.invalid(key, value, "a weight: a number >= 0")
        if not (math.isfinite(value) and value >= 0):
            raise reader.invalid(key, value, "a weight: a number >= 0")
        values[name] = float(value)
    try:
        return Criterion(**values)
    except ParameterError as exc:
        shown = table if exc.key == "criterion" else exc.value
        raise reader.invalid(exc.key, shown, exc.expected) from None


# --------------------------------------------------------------------------- [costs]


def cost_settings(config: Config) -> dict[str, float]:
    """The ``[costs]`` section: how the costs of a correction are measured
    (:func:`ehsd.compute.costs.correction_costs`), as keyword arguments.

    Both keys are optional::

        [costs]
        load_step = "1 kN"          # the step of the load force of the load response
        noise_bandwidth = "1 kHz"   # the gauge's white noise is white up to here

    Raises
    ------
    ConfigError
        One line naming the ``costs.*`` key, the value as written and what is expected.

    Examples
    --------
    >>> from ehsd.config.document import config_from_dict
    >>> cost_settings(config_from_dict({"costs": {"load_step": "5 kN"}}))
    {'load_step': 5000.0}
    """
    reader = Reader(config.source)
    table = reader.section(config.raw, "costs")
    if table is None:
        return {}
    units = {"load_step": "N", "noise_bandwidth": "Hz"}
    reader.check_keys(table, "costs", units)
    out: dict[str, float] = {}
    for name, raw in table.items():
        value = reader.quantity(f"costs.{name}", raw, units[name])
        if not (math.isfinite(value) and value > 0):
            example = "'1 kN'" if name == "load_step" else "'1 kHz'"
            raise reader.invalid(f"costs.{name}", raw, f"a value > 0, e.g. {example}")
        out[name] = value
    return out


_COMPUTE_KEYS = ("scheduler", "workers")


def compute_settings(config: Config) -> dict[str, Any]:
    """The ``[compute]`` section: where the large runs go (empty without one).

    ::

        [compute]
        scheduler = "tcp://10.0.0.5:8786"   # a running dask.distributed scheduler
        workers = 2                          # or: a local cluster of 2 worker processes

    Returns
    -------
    dict
        Only the keys given: ``scheduler`` (str), ``workers`` (int).

    Raises
    ------
    ConfigError
        One line naming the ``compute.*`` key, the value and what is expected.

    Examples
    --------
    >>> from ehsd.config.document import config_from_dict
    >>> compute_settings(config_from_dict({"compute": {"workers": 2}}))
    {'workers': 2}
    """
    from ehsd.compute.cluster import MAX_WORKERS, WORKERS_EXPECTED

    reader = Reader(config.source)
    table = reader.section(config.raw, "compute")
    if table is None:
        return {}
    reader.check_keys(table, "compute", _COMPUTE_KEYS)
    out: dict[str, Any] = {}
    if "scheduler" in table:
        address = table["scheduler"]
        if not isinstance(address, str) or not address.strip() or any(c.isspace() for c in address):
            raise reader.invalid(
                "compute.scheduler", address, "a scheduler address, e.g. 'tcp://10.0.0.5:8786'"
            )
        out["scheduler"] = address
    if "workers" in table:
        n = table["workers"]
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_WORKERS:
            raise reader.invalid("compute.workers", n, WORKERS_EXPECTED)
        out["workers"] = n
    if len(out) == 2:
        raise reader.error(
            "compute.scheduler and compute.workers: give one (a running scheduler, or a local "
            "cluster of that many workers)"
        )
    return out
