"""Configuration files: one TOML document to a validated :class:`Config` of SI values.

This is the outer boundary where units are parsed (:func:`ehsd.config.units.to_si`) and where
every mistake in a file or a command-line flag becomes one :class:`~ehsd.errors.ConfigError`
line that names the file, the dotted key, the value as written and what is expected::

    config.toml: drive.T_cw = '-10 ms': expected a number > 0
    config.toml: drive.T_cv: unknown key; did you mean 'T_cw'?

A file has the sections ``[drive]``, ``[link]``, ``[input]`` and ``[quality]``, all
optional (the paper's drive, link, 27 V step and default quality tolerances fill in).
The sections ``[study]``, ``[criterion]``, ``[tolerances]`` and ``[tune]`` are kept
unread in :attr:`Config.raw` for the code that uses them.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import os
import re
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ehsd.compute.metrics import OBJECTIVES
from ehsd.config.units import describe_unit, to_si
from ehsd.design.criterion import Criterion
from ehsd.design.robust import Tolerances
from ehsd.design.study import StudySettings
from ehsd.errors import ConfigError, ParameterError, UnitError
from ehsd.model.links import LINK_TYPES, Link, make_link
from ehsd.model.parameters import DRIVE_UNITS, PRESETS, DriveParameters, preset
from ehsd.model.records import as_field

__all__ = [
    "Config",
    "config_from_dict",
    "criterion",
    "load_config",
    "margin_value",
    "override",
    "overshoot_percent",
    "study_settings",
    "tolerance_value",
    "tolerances",
    "tune_settings",
]

#: Sections this module reads.
_SECTIONS = ("drive", "link", "input", "quality")
#: Sections kept in ``Config.raw`` for later readers, not validated here.
_RESERVED = ("study", "criterion", "tolerances", "tune")
#: The preset a file without ``[drive]`` uses, and the one suggested when keys are missing.
_DEFAULT_PRESET = "paper"
#: The paper's correcting link (section 4): real PD with k = 6, T = 0.04 s, T_in = 0.
_DEFAULT_LINK: tuple[str, dict[str, float]] = ("real-pd", {"k": 6.0, "T": 0.04, "T_in": 0.0})
#: SI unit of every scalar option outside [drive] and [link], and its dotted key.
_OPTION_UNITS: dict[str, str] = {"step": "V", "ramp": "V/s", "band": "", "reversal_tol": ""}
_OPTION_KEYS: dict[str, str] = {
    "step": "input.step",
    "ramp": "input.ramp",
    "band": "quality.band",
    "reversal_tol": "quality.reversal_tol",
}


def _paper_drive() -> DriveParameters:
    return preset(_DEFAULT_PRESET)


def _paper_link() -> Link:
    kind, parameters = _DEFAULT_LINK
    return make_link(kind, **parameters)


def _scalar(key: str, value: object) -> float:
    """A finite scalar float, or ParameterError naming ``key``."""
    checked = as_field(key, value)  # type: ignore[arg-type]
    if np.ndim(checked) != 0:
        raise ParameterError(key, value, "a single number")
    return float(checked)


@dataclass(frozen=True, eq=False)
class Config:
    """A validated configuration: the drive, its correcting link, the input and tolerances.

    All numbers are SI floats.  Construction validates the scalar options, so a
    ``Config`` built by hand or by :func:`dataclasses.replace` is as checked as one read
    from a file.

    Parameters
    ----------
    drive
        The drive (default: the ``paper`` preset).
    link
        The correcting link (default: real PD, k = 6, T = 0.04 s, T_in = 0).
    step
        Height of the control-voltage step [V], > 0 (default 27 V, the paper's ΔU).
    ramp
        Rate of a ramp input for the following error [V/s], > 0, or None for no ramp.
    band
        Settling band as a fraction of the steady value [-], 0 < band < 1 (default 0.02).
    reversal_tol
        Tolerance for a reversal of the output's speed, as a fraction of the steady value
        [-], 0 < reversal_tol < 1 (default 0.001); with no tolerance, ever smaller
        wiggles of a decaying oscillation would count without end.
    source
        Where the configuration came from (a file name, ``"<dict>"``), for messages.
    raw
        The document as read, all sections, untouched; later readers take ``study``,
        ``criterion``, ``tolerances`` and ``tune`` from here.

    Raises
    ------
    ParameterError
        If an option is out of range; its key is dotted (``"quality.band"``).

    Examples
    --------
    >>> c = Config()
    >>> c.drive.k_eb, c.link.describe(), c.step, c.band
    (1.754, {'type': 'real-pd', 'k': 6.0, 'T': 0.04, 'T_in': 0.0}, 27.0, 0.02)
    """

    drive: DriveParameters = field(default_factory=_paper_drive)
    link: Link = field(default_factory=_paper_link)
    step: float = 27.0
    ramp: float | None = None
    band: float = 0.02
    reversal_tol: float = 0.001
    source: str = "built-in example (preset paper)"
    raw: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        step = _scalar("input.step", self.step)
        if not step > 0:
            raise ParameterError("input.step", self.step, "a voltage > 0, e.g. '27 V'")
        object.__setattr__(self, "step", step)
        if self.ramp is not None:
            ramp = _scalar("input.ramp", self.ramp)
            if not ramp > 0:
                raise ParameterError("input.ramp", self.ramp, "a rate > 0, e.g. '10 V/s'")
            object.__setattr__(self, "ramp", ramp)
        band = _scalar("quality.band", self.band)
        if not 0 < band < 1:
            raise ParameterError(
                "quality.band", self.band, "a fraction with 0 < band < 1, e.g. 0.02 or '2 %'"
            )
        object.__setattr__(self, "band", band)
        tol = _scalar("quality.reversal_tol", self.reversal_tol)
        if not 0 < tol < 1:
            raise ParameterError(
                "quality.reversal_tol",
                self.reversal_tol,
                "a fraction with 0 < reversal_tol < 1, e.g. 0.001 or '0.1 %'",
            )
        object.__setattr__(self, "reversal_tol", tol)


# --------------------------------------------------------------------------- messages


def _typo_distance(a: str, b: str) -> int:
    """Edits (insert, delete, substitute, swap neighbours) that turn ``a`` into ``b``."""
    prev2: list[int] = []
    prev = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        row = [i]
        for j, cb in enumerate(b, 1):
            cost = min(prev[j] + 1, row[j - 1] + 1, prev[j - 1] + (ca != cb))
            if i > 1 and j > 1 and ca == b[j - 2] and a[i - 2] == cb:
                cost = min(cost, prev2[j - 2] + 1)
            row.append(cost)
        prev2, prev = prev, row
    return prev[-1]


def _suggest(word: str, choices: Iterable[str]) -> list[str]:
    """The likely intended spellings of ``word`` among ``choices`` (case-insensitive).

    A choice spelled the same but for case; else the one or two choices that have
    ``word`` as a part (``"pd"`` -> ``ideal-pd``, ``real-pd``); else the one closest by
    typing edits (ties: same length first) among difflib's close matches.
    """
    by_lower = {c.lower(): c for c in choices}
    low = word.lower()
    if low in by_lower:
        return [by_lower[low]]
    parts = [c for c in by_lower if low in re.split(r"[-_.\s]", c)]
    if 0 < len(parts) <= 2:
        return [by_lower[c] for c in parts]
    close = difflib.get_close_matches(low, list(by_lower), n=3, cutoff=0.6)
    if close:
        best = min(close, key=lambda c: (_typo_distance(low, c), abs(len(c) - len(low))))
        return [by_lower[best]]
    return []


def _did_you_mean(word: str, choices: Iterable[str], *, fallback: bool = True) -> str:
    """``"; did you mean 'x'?"``, else ``"; expected one of a, b"`` (or ``""``)."""
    options = list(choices)
    found = _suggest(word, options)
    if found:
        return "; did you mean " + " or ".join(f"'{c}'" for c in found) + "?"
    return "; expected one of " + ", ".join(options) if fallback else ""


class _Reader:
    """Reads one document, raising ConfigError lines prefixed by its source."""

    def __init__(self, source: str) -> None:
        self.source = source

    def error(self, message: str) -> ConfigError:
        return ConfigError(f"{self.source}: {message}")

    def invalid(self, key: str, value: object, expected: str) -> ConfigError:
        return self.error(str(ParameterError(key, value, expected)))

    def quantity(self, key: str, value: object, unit: str) -> float:
        try:
            return to_si(key, value, unit)
        except UnitError as exc:
            raise self.error(str(exc)) from None

    def rethrow(
        self, exc: ParameterError, where: Mapping[str, tuple[str, object]], prefix: str = ""
    ) -> ConfigError:
        """``exc`` from a record, re-keyed to the dotted key and the value as written."""
        key, value = where.get(exc.key, (prefix + exc.key, exc.value))
        return self.invalid(key, value, exc.expected)

    def section(self, data: Mapping[str, Any], name: str) -> dict[str, Any] | None:
        value = data.get(name)
        if value is None:
            return None
        if not isinstance(value, Mapping):
            raise self.invalid(name, value, f"a table [{name}]")
        return dict(value)

    def check_keys(
        self, table: Mapping[str, Any], section: str, allowed: Iterable[str], what: str = ""
    ) -> None:
        options = list(allowed)
        for key in table:
            if key not in options:
                hint = _did_you_mean(str(key), options)
                raise self.error(f"{section}.{key}: unknown key{what}{hint}")

    # ---------------------------------------------------------------- sections

    def top_level(self, data: Mapping[str, Any]) -> None:
        homes: dict[str, str] = {k: "drive" for k in ("preset", *DRIVE_UNITS)}
        homes.update({"type": "link"})
        for cls in LINK_TYPES.values():
            homes.update({k: "link" for k in cls.UNITS})
        homes.update({k: key.split(".")[0] for k, key in _OPTION_KEYS.items()})
        for name, value in data.items():
            if name in _SECTIONS or name in _RESERVED:
                continue
            if name in homes and not isinstance(value, Mapping):
                raise self.error(f"{name}: unknown top-level key; put it under [{homes[name]}]")
            hint = _did_you_mean(str(name), (*_SECTIONS, *_RESERVED))
            raise self.error(f"{name}: unknown section{hint}")

    def drive(self, data: Mapping[str, Any]) -> DriveParameters:
        table = self.section(data, "drive")
        if table is None:
            return preset(_DEFAULT_PRESET)
        self.check_keys(table, "drive", ("preset", *DRIVE_UNITS))
        si = {
            name: self.quantity(f"drive.{name}", table[name], unit)
            for name, unit in DRIVE_UNITS.items()
            if name in table
        }
        where = {name: (f"drive.{name}", table[name]) for name in si}
        if "preset" in table:
            name = table["preset"]
            if not isinstance(name, str) or name not in PRESETS:
                expected = "one of " + ", ".join(sorted(PRESETS))
                if isinstance(name, str):
                    expected += _did_you_mean(name, PRESETS, fallback=False)
                raise self.invalid("drive.preset", name, expected)
            base = preset(name)
            try:
                return base.replace(**si)
            except ParameterError as exc:
                raise self.rethrow(exc, where, "drive.") from None
        for name, unit in DRIVE_UNITS.items():
            if name not in table:
                raise self.error(
                    f"drive.{name}: missing; expected {describe_unit(unit)} "
                    f'(or set preset = "{_DEFAULT_PRESET}")'
                )
        try:
            return DriveParameters(**si)
        except ParameterError as exc:
            raise self.rethrow(exc, where, "drive.") from None

    def link(self, data: Mapping[str, Any]) -> Link:
        table = self.section(data, "link")
        if table is None:
            return _paper_link()
        kinds = ", ".join(LINK_TYPES)
        if "type" not in table:
            raise self.error(f"link.type: missing; expected one of {kinds}")
        kind = table["type"]
        if not isinstance(kind, str) or kind not in LINK_TYPES:
            expected = f"one of {kinds}"
            if isinstance(kind, str):
                expected += _did_you_mean(kind, LINK_TYPES, fallback=False)
            raise self.invalid("link.type", kind, expected)
        units = LINK_TYPES[kind].UNITS
        if not units and (extra := [k for k in table if k != "type"]):
            raise self.error(f"link.{extra[0]}: unknown key; link type {kind} has no parameters")
        self.check_keys(table, "link", ("type", *units), what=f" for {kind}")
        si = {
            name: self.quantity(f"link.{name}", table[name], unit)
            for name, unit in units.items()
            if name in table
        }
        try:
            return make_link(kind, **si)
        except ParameterError as exc:
            name = exc.key.removeprefix("link.")
            if name in units and name not in table:
                raise self.error(
                    f"link.{name}: missing; expected {describe_unit(units[name])} for {kind}"
                ) from None
            raise self.rethrow(exc, {f"link.{n}": (f"link.{n}", table[n]) for n in si}) from None

    def options(
        self, data: Mapping[str, Any]
    ) -> tuple[dict[str, float], dict[str, tuple[str, object]]]:
        """SI values of [input] and [quality], and where each came from."""
        si: dict[str, float] = {}
        where: dict[str, tuple[str, object]] = {}
        for section in ("input", "quality"):
            table = self.section(data, section)
            if table is None:
                continue
            names = [k for k, dotted in _OPTION_KEYS.items() if dotted.startswith(section + ".")]
            self.check_keys(table, section, names)
            for name in names:
                if name in table:
                    dotted = _OPTION_KEYS[name]
                    si[name] = self.quantity(dotted, table[name], _OPTION_UNITS[name])
                    where[dotted] = (dotted, table[name])
        return si, where


# --------------------------------------------------------------------------- public API


def config_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> Config:
    """Validate a parsed configuration document and convert it to SI.

    Parameters
    ----------
    data
        The document as :func:`tomllib.loads` returns it: a table of sections.  Values
        are numbers (SI) or strings with units (``"10 ms"``).
    source
        Name used as the prefix of error messages (the file name).

    Returns
    -------
    Config
        The configuration; ``raw`` holds a deep copy of ``data``.

    Raises
    ------
    ConfigError
        One line, ``"{source}: {dotted key} ..."``, for the first problem found: an
        unknown section or key (with a suggestion), a missing parameter, a value of the
        wrong type or unit, a value out of range, an unknown link type or preset.

    Examples
    --------
    >>> c = config_from_dict({"drive": {"preset": "paper", "T_cw": "12 ms"},
    ...                       "link": {"type": "lead-lag", "k": 2, "T_1": "50 ms",
    ...                                "T_2": "5 ms"}})
    >>> c.drive.T_cw, c.link.describe()
    (0.012, {'type': 'lead-lag', 'k': 2.0, 'T_1': 0.05, 'T_2': 0.005})
    >>> config_from_dict({"drive": {"preset": "paper", "T_cv": "12 ms"}}, "my.toml")
    Traceback (most recent call last):
    ...
    ehsd.errors.ConfigError: my.toml: drive.T_cv: unknown key; did you mean 'T_cw'?
    """
    reader = _Reader(source)
    if not isinstance(data, Mapping):
        raise reader.error(f"expected a table of sections, got {type(data).__name__}")
    reader.top_level(data)
    drive = reader.drive(data)
    link = reader.link(data)
    options, where = reader.options(data)
    try:
        return Config(
            drive=drive, link=link, source=source, raw=copy.deepcopy(dict(data)), **options
        )
    except ParameterError as exc:
        raise reader.rethrow(exc, where) from None


def load_config(path: str | os.PathLike[str]) -> Config:
    """Read a TOML configuration file.

    Parameters
    ----------
    path
        The file; its name as given prefixes every error message.

    Returns
    -------
    Config
        The validated configuration in SI units (see :func:`config_from_dict`).

    Raises
    ------
    ConfigError
        ``"{path}: cannot read file (...)"``, ``"{path}: line N: invalid TOML (...)"``,
        or any error of :func:`config_from_dict`.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp) / "config.toml"
    ...     _ = path.write_text('[drive]\\npreset = "paper"\\nk_eb = "1754 mA/V"\\n'
    ...                         '[link]\\ntype = "real-pd"\\nk = 6\\nT = "40 ms"\\n')
    ...     config = load_config(path)
    >>> config.drive.k_eb, config.link.T, config.step
    (1.754, 0.04, 27.0)
    """
    source = os.fspath(path)
    try:
        blob = Path(path).read_bytes()
    except OSError as exc:
        raise ConfigError(f"{source}: cannot read file ({exc.strerror or exc})") from None
    try:
        text = blob.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = blob[: exc.start].count(b"\n") + 1
        raise ConfigError(
            f"{source}: line {line}: invalid TOML (not UTF-8: byte 0x{blob[exc.start]:02x})"
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: {_toml_problem(exc, text)}") from None
    return config_from_dict(data, source=source)


_TOML_AT = re.compile(r"\s*\(at line (\d+), column (\d+)\)\s*$")
_TOML_END = re.compile(r"\s*\(at end of document\)\s*$")


def _toml_problem(exc: tomllib.TOMLDecodeError, text: str) -> str:
    """``"line N: invalid TOML (reason at column C)"`` from tomllib's error."""
    message = str(exc).splitlines()[0] if str(exc) else "syntax error"
    lineno: int | None = getattr(exc, "lineno", None)  # Python >= 3.14
    colno: int | None = getattr(exc, "colno", None)
    reason = getattr(exc, "msg", None) if lineno is not None else None
    if reason is None:
        if m := _TOML_AT.search(message):
            lineno, colno = int(m.group(1)), int(m.group(2))
            reason = message[: m.start()]
        elif m := _TOML_END.search(message):
            lineno, colno = max(1, len(text.splitlines())), None
            reason = message[: m.start()] + " at end of file"
        else:
            reason = message
    where = f" at column {colno}" if colno is not None else ""
    prefix = f"line {lineno}: " if lineno is not None else ""
    return f"{prefix}invalid TOML ({reason}{where})"


def override(config: Config, **changes: object) -> Config:
    """A copy of ``config`` with options changed from the command line.

    Parameters
    ----------
    config
        The configuration to start from.
    **changes
        New values, SI numbers or strings with units, by option name: any parameter of
        the config's link type (``k``, ``T``, ``T_in`` for ``real-pd``), ``step``,
        ``ramp``, ``band``, ``reversal_tol``.  Dashes may replace underscores
        (``"T-in"``).  A value of None leaves that option unchanged, so unset CLI flags
        can be passed through.

    Returns
    -------
    Config
        The changed configuration (validated again); ``source`` and ``raw`` are kept.

    Raises
    ------
    ConfigError
        One line naming the flag as spelled on the command line (``--T-in``): a value of
        the wrong unit or out of range, or an option the link type does not have.

    Examples
    --------
    >>> c = override(Config(), k=4, T="25 ms", T_in=0, band="5 %")
    >>> c.link.describe(), c.band
    ({'type': 'real-pd', 'k': 4.0, 'T': 0.025, 'T_in': 0.0}, 0.05)
    >>> override(Config(), T_in="-1 ms")
    Traceback (most recent call last):
    ...
    ehsd.errors.ConfigError: --T-in = '-1 ms': expected a number >= 0
    """
    link = config.link
    kind, units = link.kind, link.UNITS
    link_si: dict[str, float] = {}
    option_si: dict[str, float] = {}
    flags: dict[str, tuple[str, object]] = {}
    for key, value in changes.items():
        if value is None:
            continue
        name = key.replace("-", "_")
        flag = "--" + name.replace("_", "-")
        if name in _OPTION_UNITS:
            option_si[name] = _flag_quantity(flag, value, _OPTION_UNITS[name])
            flags[_OPTION_KEYS[name]] = (flag, value)
        elif name in units:
            link_si[name] = _flag_quantity(flag, value, units[name])
            flags[f"link.{name}"] = (flag, value)
        elif any(name in cls.UNITS for cls in LINK_TYPES.values()):
            has = f"it has {', '.join(units)}" if units else "it has no parameters"
            raise ConfigError(f"{flag}: {kind} has no parameter '{name}' ({has})")
        else:
            known = [*units, *_OPTION_UNITS]
            spelled = ["--" + k.replace("_", "-") for k in known]
            hint = _did_you_mean(flag, spelled)
            raise ConfigError(f"{flag}: unknown option{hint}")
    try:
        if link_si:
            current: dict[str, Any] = {n: getattr(link, n) for n in units}
            link = make_link(kind, **{**current, **link_si})
        return dataclasses.replace(config, link=link, **option_si)  # type: ignore[arg-type]
    except ParameterError as exc:
        flag, value = flags.get(exc.key, (exc.key, exc.value))
        raise ConfigError(str(ParameterError(flag, value, exc.expected))) from None


def _flag_quantity(flag: str, value: object, unit: str) -> float:
    try:
        return to_si(flag, value, unit)
    except UnitError as exc:
        raise ConfigError(str(exc)) from None


# --------------------------------------------------------------------------- [study]

#: Keys of ``[study]``: kind of value and the SI unit of its numbers.
_STUDY_KEYS: dict[str, tuple[str, str]] = {
    "k_family": ("list", ""),
    "T_family": ("list", "s"),
    "T_family_k": ("number", ""),
    "t_in_range": ("list", ""),
    "t_in_points": ("int", ""),
    "t_in_tolerance": ("number", ""),
    "map_k": ("axis", ""),
    "map_T": ("axis", "s"),
    "limit_rtol": ("number", ""),
    "samples": ("int", ""),
}


def study_settings(config: Config) -> StudySettings:
    """The ``[study]`` section of a configuration as validated :class:`StudySettings`.

    Every key is optional (the paper's families and ranges by default)::

        [study]
        k_family = [1, 2, 3, 4, 5, 6]           # Fig. 5, at T = 0
        T_family = ["10 ms", "20 ms", "40 ms"]  # Fig. 6, at T_family_k
        T_family_k = 6                          # default: the configured link's k
        t_in_range = [0.001, 10]                # multiples of T_min
        t_in_points = 41
        t_in_tolerance = "5 %"
        map_k = [0.5, 8, 200]                   # start, stop, points
        map_T = ["0 s", "0.6 s", 200]

    Parameters
    ----------
    config
        A loaded configuration; its ``raw["study"]`` table is read.

    Raises
    ------
    ConfigError
        One line naming the dotted key, the value as written and what is expected.

    Examples
    --------
    >>> cfg = config_from_dict({"study": {"k_family": [1, 3], "map_T": ["0 s", "0.2 s", 50]}})
    >>> s = study_settings(cfg)
    >>> s.k_family, s.map_T
    ((1.0, 3.0), (0.0, 0.2, 50))
    """
    reader = _Reader(config.source)
    table = reader.section(config.raw, "study")
    if table is None:
        return StudySettings()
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
    try:
        return StudySettings(**values)
    except ParameterError as exc:
        written = table.get(exc.key.removeprefix("study."), exc.value)
        raise reader.invalid(exc.key, written, exc.expected) from None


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


def tolerances(config: Config) -> Tolerances | None:
    """The ``[tolerances]`` section of a configuration, or None without one.

    Keys are drive parameters with their relative scatter, and an optional
    ``distribution``::

        [tolerances]
        T_c = "±20 %"            # also "+-20 %", "20 %" or 0.2
        zeta_c = "±30 %"
        k_eb = 0.1
        distribution = "normal"  # or "uniform" (the default); normal: width = 3 σ

    Parameters
    ----------
    config
        A loaded configuration; its ``raw["tolerances"]`` table is read.

    Raises
    ------
    ConfigError
        One line naming the dotted key, the value as written and what is expected; an
        unknown key with a suggestion; an empty section.

    Examples
    --------
    >>> cfg = config_from_dict({"tolerances": {"T_c": "±20 %", "zeta_c": 0.3}})
    >>> tolerances(cfg)
    Tolerances(relative={'T_c': 0.2, 'zeta_c': 0.3}, distribution='uniform')
    >>> tolerances(config_from_dict({"tolerances": {"T_c": "±200 %"}}, "my.toml"))
    Traceback (most recent call last):
    ...
    ehsd.errors.ConfigError: my.toml: tolerances.T_c = '±200 %': expected a relative \
tolerance in [0, 1), e.g. '±20 %' or 0.2
    """
    reader = _Reader(config.source)
    table = reader.section(config.raw, "tolerances")
    if table is None:
        return None
    reader.check_keys(table, "tolerances", (*DRIVE_UNITS, "distribution"))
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
        raise reader.error(
            "tolerances: no parameter given; expected drive parameters with their scatter, "
            "e.g. T_c = '±20 %'"
        )
    try:
        return Tolerances(relative=relative, distribution=str(distribution))
    except ParameterError as exc:
        name = exc.key.removeprefix("tolerances.")
        raise reader.invalid(exc.key, table.get(name, exc.value), exc.expected) from None


# --------------------------------------------------------------------------- [tune]

#: Keys of ``[tune]`` besides the ``bounds`` table.
_TUNE_KEYS = (
    "link",
    "objective",
    "max_overshoot",
    "max_reversals",
    "min_phase_margin",
    "min_gain_margin",
    "seed",
    "T_in",
    "bounds",
)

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
        One line naming the dotted key, the value as written and what is expected.

    Examples
    --------
    >>> cfg = config_from_dict({"tune": {"max_overshoot": "2 %",
    ...                                  "bounds": {"T": ["0 ms", "200 ms"]}}})
    >>> tune_settings(cfg)
    {'max_overshoot': 2.0, 'bounds': {'T': (0.0, 0.2)}}
    """
    reader = _Reader(config.source)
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
                expected += _did_you_mean(kind, choices, fallback=False)
            raise reader.invalid("tune.link", kind, expected)
        out["link"] = kind
    if "objective" in table:
        objective = table["objective"]
        if not isinstance(objective, str) or objective not in OBJECTIVES:
            expected = "one of " + ", ".join(OBJECTIVES)
            if isinstance(objective, str):
                expected += _did_you_mean(objective, OBJECTIVES, fallback=False)
            raise reader.invalid("tune.objective", objective, expected)
        out["objective"] = objective
    if "max_overshoot" in table:
        try:
            out["max_overshoot"] = overshoot_percent("tune.max_overshoot", table["max_overshoot"])
        except ParameterError as exc:
            raise reader.error(str(exc)) from None
    for name, unit in (("min_phase_margin", "deg"), ("min_gain_margin", "dB")):
        if name in table:
            try:
                out[name] = margin_value(f"tune.{name}", table[name], unit)
            except ParameterError as exc:
                raise reader.error(str(exc)) from None
    for name in ("max_reversals", "seed"):
        if name in table:
            value = table[name]
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise reader.invalid(f"tune.{name}", value, "a whole number >= 0")
            out[name] = value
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
        One line naming the dotted key, the value as written and what is expected.

    Examples
    --------
    >>> criterion(config_from_dict({"criterion": {"overshoot": 0.5}})).overshoot
    0.5
    """
    reader = _Reader(config.source)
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
