r"""The physical sections of a configuration file, read into a :class:`PhysicalDrive`.

A file describes the drive either by the paper's nine linear parameters (``[drive]``) or
by what a hydraulic engineer has: the supply, the oil, the valve's datasheet, the
cylinder's drawing, the load, the gauge and the amplifier::

    [supply]                     [valve]                        [cylinder]
    p_s = "10 MPa"               Q_N = "10 L/min"               bore = "63 mm"
    [fluid]                      dp_N = "7 MPa"                 rod = "36 mm"
    beta_e = "1.2 GPa"           I_N = "10 mA"                  stroke = "0.3 m"
    [load]                       f_90 = "100 Hz"                V_dA = "0.1 L"
    m = "150 kg"                 ...                            ...

Each key of ``[supply] [fluid] [valve] [cylinder] [load] [gauge] [amplifier]`` is one
field of :class:`~ehsd.model.physical.PhysicalDrive`, in the section
:data:`~ehsd.model.physical.PHYSICAL_SECTIONS` names, with a unit (plain numbers are SI).
A datasheet's own quantities may stand for some fields (:data:`ALTERNATIVES`):

* ``valve.f_90``, the frequency of -90° phase of the valve's datasheet: for a
  second-order model it is the natural frequency, ``f_v = f_90``;
* ``valve.L`` and ``valve.R``, the coil's inductance and resistance: ``T_cw = L/R``;
* ``cylinder.bore`` and ``cylinder.rod``, the diameters (``rod = 0``: no rod), with
  ``cylinder.double_rod = true|false`` (default false):
  :math:`A_A=\pi\,bore^2/4` (:math:`\pi(bore^2-rod^2)/4` for a double rod) and
  :math:`A_B=\pi(bore^2-rod^2)/4`.

A frequency written as an angular frequency (``"785 rad/s"``) is divided by 2π (pint would
take a radian per second as one hertz).  ``[physical] preset = "paper"`` starts from
:func:`~ehsd.model.physical.physical_preset` and the sections change single values;
without a preset every field without a default must be given.

The table of these keys in the README is written from the declarations
(``python -m ehsd.config.physical README.md``), like ``ehsd.config.reference``'s.

Beside the drive's own ``load.F_L``, ``[load]`` may change the load force during a
response (:func:`read_load`, used by the nonlinear simulation): a step ::

    [load]
    step = "2 kN"                # added to F_L from step_time on
    step_time = "0.5 s"

or a table of times and forces, linear between its rows, 0 before the first, the last
force after it (a time written twice is a jump) ::

    [load]
    table = [["0 s", "0 N"], ["1 s", "2 kN"]]
"""

from __future__ import annotations

import dataclasses
import math
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ehsd.config.reader import Reader, did_you_mean
from ehsd.config.reference import replace_between, update_files
from ehsd.config.units import bare_number_hint, describe_unit
from ehsd.errors import ParameterError
from ehsd.model.physical import (
    PHYSICAL_KEYS,
    PHYSICAL_PRESETS,
    PHYSICAL_SECTIONS,
    PhysicalDrive,
    physical_preset,
)
from ehsd.model.records import Parameter

if TYPE_CHECKING:
    from ehsd.compute.nonlinear import LoadForce

__all__ = [
    "ALTERNATIVES",
    "BEGIN",
    "END",
    "LOAD_PROFILE_KEYS",
    "MAX_LOAD_ROWS",
    "PRESET_KEY",
    "SECTIONS",
    "Alternative",
    "PhysicalInput",
    "field_keys",
    "markdown_physical",
    "present",
    "read_load",
    "read_physical",
    "rounded",
    "update_readme",
]

#: The physical sections, in the order of a file, and ``[physical]`` (its preset).
SECTIONS: tuple[str, ...] = (*dict.fromkeys(PHYSICAL_SECTIONS.values()), "physical")
#: The key of the physical preset.
PRESET_KEY = "physical.preset"
#: The preset suggested when physical values are missing.
_SUGGESTED = next(iter(PHYSICAL_PRESETS))


@dataclass(frozen=True)
class Alternative:
    """A datasheet quantity that stands for fields of the physical drive.

    Attributes
    ----------
    section, name
        Where it is written (``valve``, ``f_90``).
    unit
        Its SI unit (``""`` for a switch, true or false).
    label
        What it is.
    replaces
        The fields it stands for.
    example
        How a datasheet writes it.
    allowed
        Its allowed values, as text.
    """

    section: str
    name: str
    unit: str
    label: str
    replaces: tuple[str, ...]
    example: str
    allowed: str = "> 0"

    @property
    def key(self) -> str:
        return f"{self.section}.{self.name}"


#: The datasheet alternatives, by key.
ALTERNATIVES: dict[str, Alternative] = {
    a.key: a
    for a in (
        Alternative(
            "valve",
            "f_90",
            "Hz",
            "frequency of -90° phase of the valve (= f_v)",
            ("f_v",),
            "100 Hz",
        ),
        Alternative("valve", "L", "H", "inductance of the coil (T_cw = L/R)", ("T_cw",), "0.44 H"),
        Alternative("valve", "R", "ohm", "resistance of the coil", ("T_cw",), "220 ohm"),
        Alternative("cylinder", "bore", "m", "bore (piston diameter)", ("A_A", "A_B"), "63 mm"),
        Alternative(
            "cylinder", "rod", "m", "rod diameter", ("A_A", "A_B"), "36 mm", "0 ≤ rod < bore"
        ),
        Alternative(
            "cylinder",
            "double_rod",
            "",
            "a rod on both sides, A_A = A_B (with bore and rod)",
            (),
            "false",
            "true, false (default false)",
        ),
    )
}

#: How a datasheet or drawing writes each field (the README's table).
_EXAMPLES: dict[str, str] = {
    "p_s": "16 MPa",
    "p_t": "0.2 MPa",
    "p_atm": "1.013 bar",
    "beta_e": "1.4 GPa",
    "rho": "870 kg/m^3",
    "Q_N": "20 L/min",
    "dp_N": "70 bar",
    "I_N": "10 mA",
    "I_max": "10 mA",
    "x_max": "1.0",
    "f_v": "125 Hz",
    "zeta_v": "0.7",
    "K_c": "0.01 L/(min*bar)",
    "dp_lam": "0.5 bar",
    "T_cw": "2 ms",
    "A_A": "91.5 cm^2",
    "A_B": "91.5 cm^2",
    "stroke": "0.5 m",
    "V_dA": "0.2 L",
    "V_dB": "0.2 L",
    "C_ip": "0.005 L/(min*bar)",
    "C_ep": "0",
    "m": "150 kg",
    "b": "5000 N*s/m",
    "F_c": "200 N",
    "F_s": "250 N",
    "v_s": "5 mm/s",
    "v_reg": "0.1 mm/s",
    "F_L": "1 kN",
    "k_stop": "1e9 N/m",
    "k_fb": "33.3 V/m",
    "k_eb": "100 mA/V",
}
assert set(_EXAMPLES) == set(PhysicalDrive.UNITS)


@dataclass(frozen=True)
class PhysicalInput:
    """The physical drive of a file, and which key of the file gave each field.

    Attributes
    ----------
    drive
        The physical drive (SI).
    given
        For every field that the file sets, the key as written that set it
        (``"valve.Q_N"``, ``"valve.f_90"`` for ``f_v``, ``"cylinder.bore"`` for ``A_A``), or
        :data:`PRESET_KEY` for a field taken from the preset; fields left at their default
        are absent.
    preset
        The physical preset the file starts from, or None.
    """

    drive: PhysicalDrive
    given: dict[str, str]
    preset: str | None


def present(data: Mapping[str, Any]) -> list[str]:
    """The physical sections (and ``physical``) of the document ``data``, in file order."""
    return [name for name in data if name in SECTIONS]


def _positive(reader: Reader, key: str, value: object, unit: str, *, zero: bool = False) -> float:
    x = reader.quantity(key, value, unit)
    if not (x >= 0 if zero else x > 0):
        raise reader.invalid(key, value, "a number >= 0" if zero else "a number > 0")
    return x


#: A unit written with radians: an angular frequency.
_RADIANS = re.compile(r"\brad(ian)?s?\b")


def _frequency(reader: Reader, key: str, value: object) -> float:
    """A frequency in Hz; an angular one (``"785 rad/s"``) divided by 2π."""
    if isinstance(value, str) and _RADIANS.search(value):
        return reader.quantity(key, value, "rad/s") / (2.0 * math.pi)
    return reader.quantity(key, value, "Hz")


def rounded(x: float, outside: tuple[float, float] | None = None) -> float:
    """A value computed from what the user wrote, as a message shows it: 4 significant
    digits (its last digits depend on the order of the arithmetic, and of the libraries'
    versions), more only where 4 would put a value refused for its range inside it.

    Parameters
    ----------
    x
        The computed value.
    outside
        The range ``(low, high)`` that refused ``x``; the value shown stays outside it.

    Examples
    --------
    >>> rounded(3.154039102047968e-06), rounded(9.99996e-06, outside=(1e-05, 100.0))
    (3.154e-06, 9.99996e-06)
    """
    for digits in range(4, 18):
        shown = float(f"{x:.{digits}g}")
        if outside is None or not outside[0] <= shown <= outside[1]:
            return shown
    return x


def _conflict(reader: Reader, a: str, b: str, why: str) -> Exception:
    return reader.error(f"{a} and {b}: {why}; remove one")


def _missing(reader: Reader, name: str) -> Exception:
    key = PHYSICAL_KEYS[name]
    expected = describe_unit(PhysicalDrive.UNITS[name])
    alternatives = [a.key for a in ALTERNATIVES.values() if name in a.replaces and a.unit]
    if alternatives:
        expected += ", or " + " and ".join(alternatives)
    return reader.error(
        f'{key}: missing; expected {expected} (or set [physical] preset = "{_SUGGESTED}")'
    )


def read_physical(reader: Reader, data: Mapping[str, Any]) -> PhysicalInput | None:
    """The physical drive of the document ``data``, or None if it has no physical section.

    Parameters
    ----------
    reader
        The document's reader (its source prefixes every message).
    data
        The document, a table of sections.

    Returns
    -------
    PhysicalInput or None
        The drive and where each of its values came from.

    Raises
    ------
    ConfigError
        One line naming the key and the value as written: an unknown key (with a
        suggestion), a missing value, a field given twice (``valve.f_v`` and
        ``valve.f_90``), a wrong unit or sign, a value out of range, a drive that breaks a
        relation (``p_t >= p_s``, a load force the supply cannot hold).
    """
    if not present(data):
        return None
    tables: dict[str, dict[str, Any]] = {}
    for section in SECTIONS:
        table = reader.section(data, section)
        if table is not None:
            tables[section] = table
    preset_name = _preset(reader, tables.get("physical", {}))
    for section in SECTIONS[:-1]:
        fields = [n for n, s in PHYSICAL_SECTIONS.items() if s == section]
        extra = [a.name for a in ALTERNATIVES.values() if a.section == section]
        if section == "load":
            extra += LOAD_PROFILE_KEYS
        reader.check_keys(tables.get(section, {}), section, (*fields, *extra))
    valve, cylinder = tables.get("valve", {}), tables.get("cylinder", {})
    _conflicts(reader, valve, cylinder)
    written: dict[str, tuple[str, object]] = {}  # field -> (key, value as written)
    si: dict[str, float] = {}
    for name, section in PHYSICAL_SECTIONS.items():
        table = tables.get(section, {})
        if name in table:
            key, value = PHYSICAL_KEYS[name], table[name]
            unit = PhysicalDrive.UNITS[name]
            if unit == "Hz":
                si[name] = _frequency(reader, key, value)
            else:
                si[name] = reader.quantity(key, value, unit)
            written[name] = (key, value)
    given = {name: key for name, (key, _) in written.items()}
    # where the message of a value out of range points: the key and the value as written,
    # or for a value computed from others their formula and the value
    where: dict[str, tuple[str, object]] = dict(written)
    if "f_90" in valve:
        si["f_v"] = _frequency(reader, "valve.f_90", valve["f_90"])
        where["f_v"] = ("valve.f_90", valve["f_90"])
        given["f_v"] = "valve.f_90"
    if "L" in valve:
        L = _positive(reader, "valve.L", valve["L"], "H")
        R = _positive(reader, "valve.R", valve["R"], "ohm")
        si["T_cw"] = L / R
        where["T_cw"] = ("valve.L/valve.R", rounded(L / R))
        given["T_cw"] = "valve.L"
    _areas(reader, cylinder, si, where, given)
    if preset_name is not None:
        base = physical_preset(preset_name)
        for name in PhysicalDrive.UNITS:
            given.setdefault(name, PRESET_KEY)
    else:
        for name in PhysicalDrive.UNITS:
            if name not in si and _required(name):
                raise _missing(reader, name)
        base = None
    try:
        for name, value in si.items():
            PhysicalDrive.PARAMETERS[name].check(name, value, strict=True)
        drive = base.replace(**si) if base is not None else PhysicalDrive(**si)
    except ParameterError as exc:
        raise _rethrow(reader, exc, where) from None
    return PhysicalInput(drive=drive, given=given, preset=preset_name)


def _conflicts(reader: Reader, valve: Mapping[str, Any], cylinder: Mapping[str, Any]) -> None:
    """A field and the datasheet quantity that stands for it, both given; half a pair."""
    if "f_90" in valve and "f_v" in valve:
        raise _conflict(reader, "valve.f_v", "valve.f_90", "f_90 is f_v for a second-order valve")
    coil = [k for k in ("L", "R") if k in valve]
    if coil and "T_cw" in valve:
        raise _conflict(reader, "valve.T_cw", f"valve.{coil[0]}", "T_cw is L/R of the coil")
    if len(coil) == 1:
        other = "R" if coil[0] == "L" else "L"
        unit = ALTERNATIVES[f"valve.{other}"].unit
        raise reader.error(
            f"valve.{other}: missing; expected {describe_unit(unit)} "
            "(T_cw = L/R needs valve.L and valve.R)"
        )
    diameters = [k for k in ("bore", "rod") if k in cylinder]
    areas = [k for k in ("A_A", "A_B") if k in cylinder]
    if diameters and areas:
        raise _conflict(
            reader,
            f"cylinder.{areas[0]}",
            f"cylinder.{diameters[0]}",
            "A_A and A_B follow from bore and rod",
        )
    if "double_rod" in cylinder and not diameters:
        raise reader.error("cylinder.double_rod: applies only with cylinder.bore and cylinder.rod")
    if diameters == ["bore"]:
        raise reader.error(
            "cylinder.rod: missing; expected a quantity in m (the rod's diameter, 0 for none, "
            "with cylinder.bore)"
        )
    if diameters == ["rod"]:
        raise reader.error(
            "cylinder.bore: missing; expected a quantity in m (the piston's diameter, "
            "with cylinder.rod)"
        )


def _default_of(name: str) -> Any:
    """The field's default [SI], or ``dataclasses.MISSING`` for a required one."""
    return next(f.default for f in dataclasses.fields(PhysicalDrive) if f.name == name)


def field_keys(data: Mapping[str, Any], source: str = "<dict>") -> dict[str, tuple[str, ...]]:
    """For every field of the physical drive, the keys of the document ``data`` it comes
    from, as written: ``("valve.f_90",)`` for ``f_v``, ``("valve.L", "valve.R")`` for
    ``T_cw``, the field's own key when it is written, the preset's or its default.

    Examples
    --------
    >>> keys = field_keys({"physical": {"preset": "paper"}, "valve": {"f_90": "100 Hz"}})
    >>> keys["f_v"], keys["zeta_v"]
    (('valve.f_90',), ('valve.zeta_v',))
    """
    found = read_physical(Reader(source), data)
    given = {} if found is None else found.given
    out: dict[str, tuple[str, ...]] = {}
    for name, own in PHYSICAL_KEYS.items():
        key = given.get(name, PRESET_KEY)
        out[name] = _PAIRS.get(key, (own if key == PRESET_KEY else key,))
    return out


#: A key that stands for its pair.
_PAIRS = {"valve.L": ("valve.L", "valve.R"), "cylinder.bore": ("cylinder.bore", "cylinder.rod")}


def _required(name: str) -> bool:
    return _default_of(name) is dataclasses.MISSING


def _preset(reader: Reader, table: Mapping[str, Any]) -> str | None:
    reader.check_keys(table, "physical", ("preset",))
    if "preset" not in table:
        return None
    name = table["preset"]
    if not isinstance(name, str) or name not in PHYSICAL_PRESETS:
        expected = "one of " + ", ".join(sorted(PHYSICAL_PRESETS))
        if isinstance(name, str):
            expected += did_you_mean(name, PHYSICAL_PRESETS, fallback=False)
        raise reader.invalid(PRESET_KEY, name, expected)
    return name


def _areas(
    reader: Reader,
    cylinder: Mapping[str, Any],
    si: dict[str, float],
    where: dict[str, tuple[str, object]],
    given: dict[str, str],
) -> None:
    """A_A and A_B from the bore and rod diameters, if the cylinder gives them."""
    if "bore" not in cylinder:
        return
    bore = _positive(reader, "cylinder.bore", cylinder["bore"], "m")
    rod = _positive(reader, "cylinder.rod", cylinder["rod"], "m", zero=True)
    if not rod < bore:
        raise reader.invalid(
            "cylinder.rod", cylinder["rod"], f"a rod diameter below the bore ({bore:g} m)"
        )
    double = cylinder.get("double_rod", False)
    if not isinstance(double, bool):
        raise reader.invalid("cylinder.double_rod", double, "true or false")
    annulus = math.pi * (bore**2 - rod**2) / 4.0
    piston = annulus if double else math.pi * bore**2 / 4.0
    si["A_A"], si["A_B"] = piston, annulus
    where["A_B"] = ("π·(cylinder.bore² - cylinder.rod²)/4", rounded(annulus))
    where["A_A"] = where["A_B"] if double else ("π·cylinder.bore²/4", rounded(piston))
    given["A_A"] = given["A_B"] = "cylinder.bore"


def _rethrow(
    reader: Reader, exc: ParameterError, where: Mapping[str, tuple[str, object]]
) -> Exception:
    """``exc`` of :class:`PhysicalDrive` (keyed by the field, or by its dotted key for a
    relation) re-keyed to the key and the value as written."""
    name = exc.key.split(".")[-1]
    if name in where:
        key, value = where[name]
    else:
        key, value = PHYSICAL_KEYS.get(name, exc.key), exc.value
    hint = ""
    spec = PhysicalDrive.PARAMETERS.get(name)
    alternative = ALTERNATIVES.get(key)
    as_written = key == PHYSICAL_KEYS.get(name) or (  # not computed from other keys
        alternative is not None and spec is not None and alternative.unit == spec.unit
    )
    if spec is not None and as_written:
        hint = bare_number_hint(value, spec.unit, spec.low, spec.high)
    return reader.invalid(key, value, exc.expected + hint)


# --------------------------------------------------------------------------- the load

#: The keys of ``[load]`` that change the load force during a response (:func:`read_load`).
LOAD_PROFILE_KEYS: tuple[str, ...] = ("step", "step_time", "table")
#: Most rows of ``load.table`` (the integrator looks the force up at every stage).
MAX_LOAD_ROWS = 1000
#: Largest load change [N]: the range of the drive's own load force.
_MAX_FORCE = PhysicalDrive.PARAMETERS["F_L"].high
_TABLE_EXAMPLE = '[["0 s", "0 N"], ["1 s", "2 kN"]]'


def _load_time(reader: Reader, key: str, value: object) -> float:
    t = reader.quantity(key, value, "s")
    if not t >= 0:
        raise reader.invalid(key, value, "a time >= 0, e.g. '0.5 s'")
    return t


def _load_force(reader: Reader, key: str, value: object) -> float:
    f = reader.quantity(key, value, "N")
    if not abs(f) <= _MAX_FORCE:
        raise reader.invalid(key, value, f"a force within ±{_MAX_FORCE:g} N, e.g. '2 kN'")
    return f


def read_load(reader: Reader, data: Mapping[str, Any]) -> LoadForce | None:
    """The change of the load force during a response that ``[load]`` of ``data``
    describes, or None: ``step`` (a force [N], added at ``step_time`` [s]) or ``table``
    (rows ``[time, force]``, times increasing, a time written twice a jump).

    Raises
    ------
    ConfigError
        One line naming the key and the value as written: a wrong unit or sign, half a
        step, a step beside a table, a row that is no pair or goes back in time.

    Examples
    --------
    >>> from ehsd.config.reader import Reader
    >>> read_load(Reader("f.toml"), {"load": {"step": "2 kN", "step_time": "0.5 s"}})
    LoadForce(times=(0.5, 0.5), forces=(0.0, 2000.0))
    >>> read_load(Reader("f.toml"), {"load": {"table": [["0 s", 0], ["1 s", "2 kN"]]}})
    LoadForce(times=(0.0, 1.0), forces=(0.0, 2000.0))
    >>> read_load(Reader("f.toml"), {"load": {"m": "10 kg"}}) is None
    True
    """
    table = reader.section(data, "load") or {}
    if not any(k in table for k in LOAD_PROFILE_KEYS):
        return None
    from ehsd.compute.nonlinear import LoadForce  # numba behind it: only when it is used

    if "table" in table:
        step = next((k for k in ("step", "step_time") if k in table), None)
        if step is not None:
            raise _conflict(
                reader, f"load.{step}", "load.table", "a load change is a step or a table"
            )
        return LoadForce(*_load_rows(reader, table["table"]))
    if "step" not in table:
        raise reader.error(
            "load.step: missing; expected a quantity in N (the change of the load force "
            "at load.step_time)"
        )
    if "step_time" not in table:
        raise reader.error(
            "load.step_time: missing; expected a quantity in s (when load.step acts)"
        )
    force = _load_force(reader, "load.step", table["step"])
    return LoadForce.step(force, at=_load_time(reader, "load.step_time", table["step_time"]))


def _load_rows(reader: Reader, rows: object) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The times and forces of ``load.table``, checked row by row."""
    if not isinstance(rows, list) or not rows:
        raise reader.invalid(
            "load.table", rows, f"a list of [time, force] rows, e.g. {_TABLE_EXAMPLE}"
        )
    if len(rows) > MAX_LOAD_ROWS:
        raise reader.invalid("load.table", f"{len(rows)} rows", f"at most {MAX_LOAD_ROWS} rows")
    times: list[float] = []
    forces: list[float] = []
    for n, row in enumerate(rows, 1):
        key = f"load.table row {n}"
        if not isinstance(row, list) or len(row) != 2:
            raise reader.invalid(key, row, 'a pair [time, force], e.g. ["1 s", "2 kN"]')
        t = _load_time(reader, f"{key} time", row[0])
        if times and t < times[-1]:
            raise reader.invalid(
                f"{key} time", row[0], f"a time >= the one of row {n - 1} ({times[-1]:g} s)"
            )
        if len(times) >= 2 and t == times[-1] == times[-2]:
            raise reader.invalid(f"{key} time", row[0], "at most two rows at one time (a jump)")
        times.append(t)
        forces.append(_load_force(reader, f"{key} force", row[1]))
    return tuple(times), tuple(forces)


# --------------------------------------------------------------------------- the table

#: The markers of the generated table in a Markdown file.
BEGIN = "<!-- physical: generated by python -m ehsd.config.physical README.md -->"
END = "<!-- /physical -->"


def _range(spec: Parameter) -> str:
    text = f"{spec.low:g} … {spec.high:g}"
    if spec.positive:
        return text
    return f"0 … {spec.high:g}" if spec.low == 0 else f"0 or {text}"


def _default(name: str) -> str:
    if _required(name):
        return "required"
    unit = PhysicalDrive.UNITS[name]
    return f"{_default_of(name):g}" + (f" {unit}" if unit else "")


def _toml_text(example: str) -> str:
    """A value as a file writes it: a bare number unquoted, a quantity as a string."""
    try:
        float(example)
    except ValueError:
        return f'"{example}"'
    return example


def markdown_physical() -> str:
    """The keys of the physical sections as a Markdown table: every field of
    :class:`PhysicalDrive` with its SI unit, range, default and a datasheet example, then
    the datasheet alternatives.

    Examples
    --------
    >>> lines = markdown_physical().splitlines()
    >>> lines[0]
    '| key | what it is | SI unit | allowed values | default | e.g. |'
    >>> lines[2]
    '| `supply.p_s` | supply pressure | Pa | 10000 … 1e+09 | required | `"16 MPa"` |'
    """
    rows = [
        "| key | what it is | SI unit | allowed values | default | e.g. |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, spec in PhysicalDrive.PARAMETERS.items():
        rows.append(
            f"| `{PHYSICAL_KEYS[name]}` | {spec.label} | {spec.unit or '—'} | {_range(spec)} "
            f"| {_default(name)} | `{_toml_text(_EXAMPLES[name])}` |"
        )
    for a in ALTERNATIVES.values():
        instead = ", ".join(f"`{PHYSICAL_KEYS[n]}`" for n in a.replaces)
        label = f"{a.label}; instead of {instead}" if instead else a.label
        example = f'"{a.example}"' if a.unit else a.example
        rows.append(f"| `{a.key}` | {label} | {a.unit or '—'} | {a.allowed} | — | `{example}` |")
    presets = ", ".join(f'"{n}"' for n in PHYSICAL_PRESETS)
    rows.append(
        f"| `{PRESET_KEY}` | start from a built-in physical drive | — | {presets} | none | "
        f'`"{_SUGGESTED}"` |'
    )
    return "\n".join(rows) + "\n"


def update_readme(path: str | Path) -> bool:
    """Rewrite the table between :data:`BEGIN` and :data:`END` in ``path``; True if it
    changed."""
    return replace_between(path, BEGIN, END, markdown_physical())


if __name__ == "__main__":  # pragma: no cover - a maintainer's tool
    update_files(update_readme, sys.argv[1:])
