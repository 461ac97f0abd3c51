"""Configuration files: one TOML document to a validated :class:`Config` of SI values.

This is the outer boundary where units are parsed (:func:`ehsd.config.units.to_si`) and where
every mistake in a file or a command-line flag becomes one :class:`~ehsd.errors.ConfigError`
line that names the file, the dotted key, the value as written and what is expected::

    config.toml: drive.T_cw = '-10 ms': expected a number > 0
    config.toml: drive.T_cv: unknown key; did you mean 'T_cw'?

A file has the sections ``[drive]``, ``[link]``, ``[input]`` and ``[quality]``, all
optional (the paper's drive, link, 27 V step and default quality tolerances fill in).
Instead of ``[drive]`` the drive may be described physically, by ``[supply]``,
``[fluid]``, ``[valve]``, ``[cylinder]``, ``[load]``, ``[gauge]`` and ``[amplifier]`` (or
``[physical] preset = "paper"``; :mod:`ehsd.config.physical`): the drive is then the
linear model derived from them (:func:`ehsd.model.physical.derive`), and a ``[drive]``
key beside them is an error that names both.
The sections ``[study]``, ``[criterion]``, ``[tolerances]`` and ``[tune]`` are kept
unread in :attr:`Config.raw` for the code that uses them.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import os
import re
import stat
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.compute.reversal import (
    REVERSAL_TOL,
    STEP_RANGE,
    Relative,
    ReversalTol,
    check_reversal_tol,
)
from ehsd.config import physical as _physical
from ehsd.config.reader import Reader, did_you_mean, out_of_range_hint
from ehsd.config.units import describe_unit, to_si
from ehsd.errors import ConfigError, ParameterError, UnitError
from ehsd.model.links import LINK_TYPES, Link, make_link
from ehsd.model.parameters import DRIVE_UNITS, PRESETS, DriveParameters, preset
from ehsd.model.physical import (
    PHYSICAL_KEYS,
    Derivation,
    PhysicalDrive,
    derive,
    physical_preset,
)
from ehsd.model.records import BatchRecord, as_field

if TYPE_CHECKING:
    from ehsd.compute.nonlinear import LoadForce
    from ehsd.design.sampling import Sampling

__all__ = [
    "MAX_CONFIG_BYTES",
    "Config",
    "config_from_dict",
    "did_you_mean",
    "load_config",
    "override",
]

#: Sections this module reads.
_SECTIONS = ("drive", "link", "input", "quality")
#: Sections kept in ``Config.raw`` for later readers, not validated here.
_RESERVED = ("study", "criterion", "tolerances", "tune", "costs", "compute")
#: The preset a file without ``[drive]`` uses, and the one suggested when keys are missing.
_DEFAULT_PRESET = "paper"
#: The paper's correcting link (section 4): real PD with k = 6, T = 0.04 s, T_in = 0.
_DEFAULT_LINK: tuple[str, dict[str, float]] = ("real-pd", {"k": 6.0, "T": 0.04, "T_in": 0.0})
#: SI unit of every scalar option outside [drive] and [link], and its dotted key.
_OPTION_UNITS: dict[str, str] = {"step": "V", "ramp": "V/s", "band": "", "reversal_tol": "m"}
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


#: What the reversal tolerance may be written as.
_TOL_EXPECTED = "a length with its unit, e.g. '1 um', or a fraction of y_ss in %, e.g. '0.1 %'"


def reversal_tolerance(key: str, value: object) -> ReversalTol:
    """The reversal tolerance as written in a file or a flag: a length with its unit
    (``"1 um"`` → 1e-6 m) or a percentage of |y_ss| (``"0.1 %"`` → ``Relative(0.001)``).

    A bare number is refused: the tolerance used to be a fraction, and ``0.001`` read as
    a length would be a millimetre.

    Raises
    ------
    UnitError
        Naming ``key`` and the value, if it is neither.

    Examples
    --------
    >>> reversal_tolerance("quality.reversal_tol", "1 um"), reversal_tolerance("x", "0.1 %")
    (1e-06, Relative(fraction=0.001))
    """
    text = value.strip() if isinstance(value, str) else None
    if text is None or re.fullmatch(r"[-+]?[0-9.]+(?:[eE][-+]?[0-9]+)?", text):
        raise UnitError(key, value, _TOL_EXPECTED)
    if text.endswith("%"):
        return Relative(to_si(key, text, ""))
    return to_si(key, text, "m")


#: ``[link] injection`` of the kinds that have one: the point's name to the kind.
_INJECTION: dict[str, dict[str, str]] = {
    "acceleration-fb": {"input": "acceleration-fb", "current": "acceleration-fb-current"},
}

#: The keys of ``[link]`` that make the link digital (:class:`ehsd.design.sampling.Sampling`).
SAMPLING_KEYS = ("sample_time", "discretisation", "delay")

#: The drive parameters a ``[drive]`` table without a preset must give (the mass ``m`` may
#: be left out: only the hydromechanical corrections need it).
_REQUIRED_DRIVE = tuple(
    f.name for f in dataclasses.fields(DriveParameters) if f.default is dataclasses.MISSING
)


def _in_range(record: type[BatchRecord], si: Mapping[str, float]) -> None:
    """Each value of ``si`` within its parameter's physical range, as written: a positive
    value below the range where 0 is allowed is refused here (a record takes it as 0)."""
    for name, value in si.items():
        spec = record.PARAMETERS.get(name)
        if spec is not None:
            spec.check(record.KEY_PREFIX + name, value, strict=True)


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
        The drive (default: the ``paper`` preset, or with ``physical`` the drive derived
        from it).
    link
        The correcting link (default: real PD, k = 6, T = 0.04 s, T_in = 0).
    step
        Height of the control-voltage step [V], > 0 (default 27 V, the paper's ΔU).
    ramp
        Rate of a ramp input for the following error [V/s], > 0, or None for no ramp.
    band
        Settling band as a fraction of the steady value [-], 0 < band < 1 (default 0.02).
    reversal_tol
        Hysteresis of the velocity-reversal count: a length [m] in [1 nm, 1 m) (default
        1e-6, 1 µm) or a :class:`~ehsd.compute.quality.Relative` fraction of |y_ss|;
        with no tolerance, ever smaller
        wiggles of a decaying oscillation would count without end.
    source
        Where the configuration came from (a file name, ``"<dict>"``), for messages.
    raw
        The document as read, all sections, untouched; later readers take ``study``,
        ``criterion``, ``tolerances`` and ``tune`` from here.
    notes
        What a user should know about how the configuration was read, one line each (an
        empty file: the paper's drive is used; the derivation's warnings); the command
        line prints them on stderr.
    physical
        The physical drive the file describes, or None (a file of linear parameters).
        Without a ``drive`` given, ``drive`` is derived from it.
    load
        A change of the load force during the nonlinear response (``[load] step`` and
        ``step_time``, or ``table``; :func:`ehsd.config.physical.read_load`), on top of
        the physical drive's ``F_L``, or None.  Needs ``physical``.
    sampling
        The link as a digital controller (``[link] sample_time``, ``discretisation``,
        ``delay``; :class:`ehsd.design.sampling.Sampling`), or None: continuous.

    Raises
    ------
    ParameterError
        If an option is out of range; its key is dotted (``"quality.band"``).

    Examples
    --------
    >>> c = Config()
    >>> c.drive.k_eb, c.link.describe(), c.step, c.band
    (1.754, {'type': 'real-pd', 'k': 6.0, 'T': 0.04, 'T_in': 0.0}, 27.0, 0.02)
    >>> from ehsd.model.physical import physical_preset
    >>> round(float(Config(physical=physical_preset("paper")).drive.T_c), 9)
    0.00262
    """

    drive: DriveParameters = None  # type: ignore[assignment]  # set in __post_init__
    link: Link = field(default_factory=_paper_link)
    step: float = 27.0
    ramp: float | None = None
    band: float = 0.02
    reversal_tol: ReversalTol = REVERSAL_TOL
    source: str = "built-in example (preset paper)"
    raw: dict[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    physical: PhysicalDrive | None = None
    load: LoadForce | None = None
    sampling: Sampling | None = None

    def __post_init__(self) -> None:
        if self.load is not None and self.physical is None:
            raise ParameterError("load", self.load, "a physical drive for it to act on")
        if self.drive is None:
            drive = _paper_drive() if self.physical is None else derive(self.physical).drive
            object.__setattr__(self, "drive", drive)
        step = _scalar("input.step", self.step)
        low, high = STEP_RANGE
        if not low <= step <= high:
            raise ParameterError(
                "input.step", self.step, f"a voltage from {low:g} to {high:g} V, e.g. '27 V'"
            )
        object.__setattr__(self, "step", step)
        if self.ramp is not None:
            ramp = _scalar("input.ramp", self.ramp)
            if not low <= ramp <= high:
                raise ParameterError(
                    "input.ramp", self.ramp, f"a rate from {low:g} to {high:g} V/s, e.g. '10 V/s'"
                )
            object.__setattr__(self, "ramp", ramp)
        band = _scalar("quality.band", self.band)
        if not 0 < band < 1:
            raise ParameterError(
                "quality.band", self.band, "a fraction with 0 < band < 1, e.g. 0.02 or '2 %'"
            )
        object.__setattr__(self, "band", band)
        try:
            check_reversal_tol(self.reversal_tol)
        except ParameterError as exc:
            raise ParameterError("quality.reversal_tol", exc.value, exc.expected) from None

    @property
    def mass_assumed(self) -> bool:
        """The drive's moving mass comes from its preset, not from the file or a physical
        drive (the paper gives none: the preset's is an assumption)."""
        if self.physical is not None or not float(self.drive.m) > 0:
            return False
        table = self.raw.get("drive")
        return not (isinstance(table, Mapping) and "m" in table)


@functools.cache
def _derived_inputs() -> dict[str, tuple[str, ...]]:
    """The physical fields each linear parameter is derived from (the same for every
    drive: those of the built-in one)."""
    derivation = derive(physical_preset(_DEFAULT_PRESET))
    return {row.name: row.inputs for row in derivation.parameters}


class DocumentReader(Reader):
    """Reads the sections of one document into records (:func:`config_from_dict`)."""

    def top_level(self, data: Mapping[str, Any]) -> None:
        homes: dict[str, str] = {k: "drive" for k in ("preset", *DRIVE_UNITS)}
        homes.update({"type": "link"})
        for cls in LINK_TYPES.values():
            homes.update({k: "link" for k in cls.UNITS})
        homes.update({k: key.split(".")[0] for k, key in _OPTION_KEYS.items()})
        for k, key in (
            *PHYSICAL_KEYS.items(),
            *((a.name, a.key) for a in _physical.ALTERNATIVES.values()),
            *((name, f"load.{name}") for name in _physical.LOAD_PROFILE_KEYS),
        ):
            homes.setdefault(k, key.split(".")[0])
        for name, value in data.items():
            if name in _SECTIONS or name in _RESERVED or name in _physical.SECTIONS:
                continue
            if name in homes and not isinstance(value, Mapping):
                raise self.error(f"{name}: unknown top-level key; put it under [{homes[name]}]")
            hint = did_you_mean(
                str(name), (*_SECTIONS, *_RESERVED, *_physical.SECTIONS), fallback=False
            )
            if not hint:  # the list of the sections a file of linear parameters has
                hint = did_you_mean(str(name), (*_SECTIONS, *_RESERVED))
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
                    expected += did_you_mean(name, PRESETS, fallback=False)
                raise self.invalid("drive.preset", name, expected)
            base = preset(name)
            try:
                _in_range(DriveParameters, si)
                return base.replace(**si)
            except ParameterError as exc:
                raise self.rethrow(exc, where, "drive.", DriveParameters.PARAMETERS) from None
        for name, unit in DRIVE_UNITS.items():
            if name not in table and name in _REQUIRED_DRIVE:
                raise self.error(
                    f"drive.{name}: missing; expected {describe_unit(unit)} "
                    f'(or set preset = "{_DEFAULT_PRESET}")'
                )
        try:
            _in_range(DriveParameters, si)
            return DriveParameters(**si)
        except ParameterError as exc:
            raise self.rethrow(exc, where, "drive.", DriveParameters.PARAMETERS) from None

    def physical(self, data: Mapping[str, Any]) -> tuple[PhysicalDrive, Derivation] | None:
        """The physical drive and its derivation, or None if the file has no physical
        section; a ``[drive]`` key beside them is refused, naming both."""
        found = _physical.read_physical(self, data)
        if found is None:
            return None
        table = self.section(data, "drive") or {}
        self.check_keys(table, "drive", ("preset", *DRIVE_UNITS))
        physical, given = found.drive, found.given
        if "preset" in table:
            first = next(iter(given.values()), _physical.PRESET_KEY)
            raise self.error(
                f"drive.preset and {first}: the drive is derived from the physical sections; "
                "remove one"
            )
        try:
            derivation = derive(physical)
        except ParameterError as exc:  # a derived value outside the linear model's range
            name = exc.key.removeprefix("drive.")
            inputs = _derived_inputs().get(name, ())
            sources = ", ".join(dict.fromkeys(given.get(n, PHYSICAL_KEYS[n]) for n in inputs))
            expected = f"{exc.expected} (it comes from {sources})" if sources else exc.expected
            value = exc.value
            if isinstance(value, float):  # computed: shown to the digits that matter
                spec = DriveParameters.PARAMETERS.get(name)
                value = _physical.rounded(value, (spec.low, spec.high) if spec else None)
            raise self.invalid(f"the derived drive.{name}", value, expected) from None
        except (np.linalg.LinAlgError, ArithmeticError) as exc:  # no operating point found
            raise self.error(
                f"the physical drive cannot be linearised at its operating point ({exc}); "
                "check that its leakages, friction and volumes are in proportion"
            ) from None
        for row in derivation.parameters:
            if row.name in table:
                # a key the file writes, before the preset that gives the rest
                written = [given[n] for n in row.inputs if n in given]
                source = next((k for k in written if k != _physical.PRESET_KEY), None)
                source = source or next(iter(written), _physical.PRESET_KEY)
                raise self.error(
                    f"drive.{row.name} and {source}: {row.name} is derived from the physical "
                    "sections; remove one"
                )
        return physical, derivation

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
                expected += did_you_mean(kind, LINK_TYPES, fallback=False)
            raise self.invalid("link.type", kind, expected)
        if "injection" in table:
            # the acceleration feedback's injection point: its two kinds
            point = table["injection"]
            choices = _INJECTION.get(kind)
            if choices is None:
                with_point = ", ".join(sorted(_INJECTION))
                raise self.error(
                    f"link.injection: unknown key for {kind}; only {with_point} has an "
                    "injection point"
                )
            if point not in choices:
                raise self.invalid("link.injection", point, " or ".join(map(repr, choices)))
            kind = choices[point]
            table = {k: v for k, v in table.items() if k != "injection"}
        units = LINK_TYPES[kind].UNITS
        extra = [k for k in table if k != "type" and k not in SAMPLING_KEYS]
        if not units and extra:
            raise self.error(f"link.{extra[0]}: unknown key; link type {kind} has no parameters")
        self.check_keys(table, "link", ("type", *units, *SAMPLING_KEYS), what=f" for {kind}")
        si = {
            name: self.quantity(f"link.{name}", table[name], unit)
            for name, unit in units.items()
            if name in table
        }
        try:
            _in_range(LINK_TYPES[kind], si)
            return make_link(kind, **si)
        except ParameterError as exc:
            name = exc.key.removeprefix("link.")
            if name in units and name not in table:
                raise self.error(
                    f"link.{name}: missing; expected {describe_unit(units[name])} for {kind}"
                ) from None
            written = {f"link.{n}": (f"link.{n}", table[n]) for n in si}
            raise self.rethrow(exc, written, specs=LINK_TYPES[kind].PARAMETERS) from None

    def sampling(self, data: Mapping[str, Any]) -> Sampling | None:
        """The digital realisation of ``[link]`` (``sample_time``, ``discretisation``,
        ``delay``), or None."""
        table = self.section(data, "link") or {}
        given = [k for k in SAMPLING_KEYS if k in table]
        if not given:
            return None
        if "sample_time" not in table:
            raise self.error(
                f"link.{given[0]}: needs link.sample_time (a digital link's sample time, "
                "e.g. '100 us')"
            )
        from ehsd.design.sampling import Sampling  # the sampled kernels: only when asked

        ts = self.quantity("link.sample_time", table["sample_time"], "s")
        method = table.get("discretisation", "tustin")
        delay = table.get("delay", False)
        try:
            return Sampling(ts, method, delay)
        except ParameterError as exc:
            raise self.rethrow(
                exc,
                {f"link.{k}": (f"link.{k}", table[k]) for k in given},
            ) from None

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
                    if name == "reversal_tol":
                        try:
                            si[name] = reversal_tolerance(dotted, table[name])  # type: ignore[assignment]
                        except UnitError as exc:
                            raise self.error(str(exc)) from None
                    else:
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
    reader = DocumentReader(source)
    if not isinstance(data, Mapping):
        raise reader.error(f"expected a table of sections, got {type(data).__name__}")
    reader.top_level(data)
    derived = reader.physical(data)
    physical: PhysicalDrive | None = None
    notes: tuple[str, ...] = ()
    if derived is None:
        drive = reader.drive(data)
    else:
        physical, derivation = derived
        drive = derivation.drive
        notes = tuple(f"{source}: {line}" for line in derivation.warnings)
    load = None if physical is None else _physical.read_load(reader, data)
    link = reader.link(data)
    sampling = reader.sampling(data)
    options, where = reader.options(data)
    try:
        return Config(
            drive=drive,
            link=link,
            source=source,
            raw=copy.deepcopy(dict(data)),
            notes=notes,
            physical=physical,
            load=load,
            sampling=sampling,
            **options,  # step, ramp, band, reversal_tol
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
        ``"{path}: cannot read file (...)"`` (also for a file that is not a regular file
        or is larger than :data:`MAX_CONFIG_BYTES`, refused before it is read),
        ``"{path}: line N: invalid TOML (...)"`` (also nested too deeply for the parser),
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
    blob = _read_limited(source)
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
    except RecursionError:
        raise ConfigError(f"{source}: invalid TOML (nested too deeply)") from None
    except ValueError:  # an integer of more digits than Python converts (4300)
        raise ConfigError(f"{source}: invalid TOML (a number too long to read)") from None
    config = config_from_dict(data, source=source)
    if not data:
        note = f"{source} is empty: the paper's drive and link are used (preset {_DEFAULT_PRESET})"
        return dataclasses.replace(config, notes=(note,))
    return config


#: Largest configuration file read [bytes]; a drive's file is a few hundred bytes.
MAX_CONFIG_BYTES = 1_000_000


def _read_limited(source: str) -> bytes:
    """The bytes of the regular file ``source``, refused before reading when it is no
    regular file (a directory, ``/dev/zero``, a pipe) or larger than
    :data:`MAX_CONFIG_BYTES`."""
    try:
        info = os.stat(source)  # before opening: opening a pipe would wait for a writer
        if not stat.S_ISREG(info.st_mode):
            what = "it is a directory" if stat.S_ISDIR(info.st_mode) else "not a regular file"
            raise ConfigError(f"{source}: cannot read file ({what})")
        with open(source, "rb") as f:
            info = os.fstat(f.fileno())
            if info.st_size > MAX_CONFIG_BYTES:
                raise ConfigError(
                    f"{source}: cannot read file ({info.st_size} bytes; a configuration "
                    f"file has at most {MAX_CONFIG_BYTES} bytes)"
                )
            blob = f.read(MAX_CONFIG_BYTES + 1)  # a file that grew since fstat
    except OSError as exc:
        raise ConfigError(f"{source}: cannot read file ({exc.strerror or exc})") from None
    if len(blob) > MAX_CONFIG_BYTES:
        raise ConfigError(
            f"{source}: cannot read file (a configuration file has at most "
            f"{MAX_CONFIG_BYTES} bytes)"
        )
    return blob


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
        if name == "reversal_tol" and not isinstance(value, (float, Relative)):
            try:
                option_si[name] = reversal_tolerance(flag, value)  # type: ignore[assignment]
            except UnitError as exc:
                raise ConfigError(str(exc)) from None
            flags[_OPTION_KEYS[name]] = (flag, value)
        elif name in _OPTION_UNITS:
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
            hint = did_you_mean(flag, spelled)
            raise ConfigError(f"{flag}: unknown option{hint}")
    try:
        if link_si:
            _in_range(type(link), link_si)
            current: dict[str, Any] = {n: getattr(link, n) for n in units}
            link = make_link(kind, **{**current, **link_si})
        return dataclasses.replace(config, link=link, **option_si)  # type: ignore[arg-type]
    except ParameterError as exc:
        flag, value = flags.get(exc.key, (exc.key, exc.value))
        hint = out_of_range_hint(exc, value, type(link).PARAMETERS if link_si else None)
        raise ConfigError(str(ParameterError(flag, value, exc.expected + hint))) from None


def _flag_quantity(flag: str, value: object, unit: str) -> float:
    try:
        return to_si(flag, value, unit)
    except UnitError as exc:
        raise ConfigError(str(exc)) from None
