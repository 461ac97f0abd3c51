"""Quantities with units at the configuration boundary, converted once to SI floats.

Everything numeric inside ehsd is an SI float; a configuration file or a command-line
flag may write a quantity with any unit pint knows (``"1754 mA/V"``, ``"10 ms"``,
``"91.5 cm^2"``, ``"2 %"``).  :func:`to_si` parses such a value, checks its dimension
against the parameter's SI unit and returns the magnitude in that unit.  Plain numbers
(and bare number strings) are taken as already SI.

The pint registry is created on first use and parsed units are cached, so a value that
needs no unit (a float) never loads pint, and repeated units are parsed once.
"""

from __future__ import annotations

import decimal
import functools
import math
import numbers
import re
import threading
from typing import Any

from ehsd.errors import UnitError

__all__ = ["bare_number_hint", "describe_unit", "to_si", "written_unit"]

#: A number at the start of a quantity string; the rest of the string is the unit.
_NUMBER = re.compile(
    r"\s*([+-]?(?:(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?|(?:nan|inf(?:inity)?)(?![a-z])))",
    re.IGNORECASE,
)

#: A written example for each SI unit ehsd uses (the paper's values), shown in errors.
_EXAMPLES: dict[str, str] = {
    "A/V": "1.754 A/V",
    "s": "10 ms",
    "m^3/(s*A)": "5.16e-4 m^3/(s*A)",
    "m^2": "91.5 cm^2",
    "V/m": "108 V/m",
    "": "0.25",
    "V": "27 V",
    "V/s": "10 V/s",
    "1/s": "10 1/s",
}

#: Names for the dimensions a user is likely to write by mistake, by a unit of each.
_DIMENSION_NAMES: tuple[tuple[str, str], ...] = (
    ("s", "a time"),
    ("m", "a length"),
    ("m^2", "an area"),
    ("m^3", "a volume"),
    ("kg", "a mass"),
    ("A", "a current"),
    ("V", "a voltage"),
    ("ohm", "a resistance"),
    ("A/V", "a conductance"),
    ("V/m", "a voltage per length"),
    ("V/s", "a voltage rate"),
    ("1/s", "a frequency"),
    ("m/s", "a velocity"),
    ("m/s^2", "an acceleration"),
    ("m^3/s", "a volumetric flow rate"),
    ("m^3/(s*A)", "a flow rate per current"),
    ("N", "a force"),
    ("Pa", "a pressure"),
    ("J", "an energy"),
    ("W", "a power"),
    ("C", "a charge"),
    ("K", "a temperature"),
)

#: The units a bare number out of range was likely meant in, by SI unit, most likely first
#: (:func:`bare_number_hint`): a datasheet's units.
_MEANT: dict[str, tuple[str, ...]] = {
    "Pa": ("MPa", "bar", "kPa", "GPa"),
    "m^2": ("cm^2", "mm^2"),
    "m^3": ("L", "cm^3"),
    "m": ("mm", "cm"),
    "s": ("ms", "us"),
    "m^3/s": ("L/min",),
    "m^3/(s*Pa)": ("L/(min*bar)",),
    "m^3/(s*A)": ("L/(min*A)", "cm^3/(s*mA)"),
    "A": ("mA",),
    "A/V": ("mA/V",),
    "V/m": ("V/mm",),
    "N": ("kN",),
    "N/m": ("N/um", "N/mm"),
    "m/s": ("mm/s",),
    "kg": ("t", "g"),
    "Hz": ("kHz",),
}


_LOCK = threading.Lock()
_REGISTRY: Any = None


def _registry() -> Any:
    """The one pint registry of ehsd, created on first use."""
    global _REGISTRY
    if _REGISTRY is None:
        with _LOCK:
            if _REGISTRY is None:
                import pint

                try:
                    # pint's own cache of the parsed definitions (the user's cache
                    # directory): 0.14 s -> 0.02 s a command
                    _REGISTRY = pint.UnitRegistry(cache_folder=":auto:")
                except Exception:  # no cache where it would go: parse the definitions
                    _REGISTRY = pint.UnitRegistry()
    return _REGISTRY


@functools.lru_cache(maxsize=512)
def _unit(text: str) -> Any:
    """Parsed pint unit of ``text`` (cached); raises pint's errors unchanged."""
    return _registry().parse_units(text)


@functools.lru_cache(maxsize=512)
def _scale(source: str, target: str) -> decimal.Decimal | None:
    """Exact decimal factor from unit ``source`` to ``target``; None for offset units.

    pint's float factors carry rounding noise (``cm^3/mA`` -> 0.0010000000000000002);
    rounded to 15 significant digits they are the exact decimal factors of the unit
    definitions, so ``"91.5 cm^2"`` becomes the same float as ``9.15e-3``.
    """
    ureg = _registry()
    src, dst = _unit(source), _unit(target)
    if ureg.Quantity(0.0, src).to(dst).magnitude != 0.0:
        return None
    factor = float(ureg.Quantity(1.0, src).to(dst).magnitude)
    return decimal.Decimal(f"{factor:.15g}")


@functools.lru_cache(maxsize=1)
def _dimension_names() -> dict[Any, str]:
    return {_unit(u).dimensionality: name for u, name in _DIMENSION_NAMES}


def describe_unit(unit: str) -> str:
    """What a value in SI unit ``unit`` looks like, for error messages.

    Examples
    --------
    >>> describe_unit("A/V")
    'a quantity in A/V'
    >>> describe_unit("")
    'a dimensionless number'
    """
    return f"a quantity in {unit}" if unit else "a dimensionless number"


def _example(unit: str) -> str:
    if not unit:
        return "e.g. '0.25' or '25 %'"
    return f"e.g. '{_EXAMPLES.get(unit, f'1 {unit}')}'"


def _finite(key: str, shown: object, x: float) -> float:
    if not math.isfinite(x):
        raise UnitError(key, shown, "a finite number")
    return x


def to_si(key: str, value: object, unit: str) -> float:
    """The value of parameter ``key`` as a float in its SI unit ``unit``.

    Parameters
    ----------
    key
        Name of the parameter as the user wrote it (``"drive.k_eb"``, ``"--T-in"``);
        used in error messages only.
    value
        A number (taken as already SI), a bare number string (``"0.25"``, also SI), or a
        number followed by a unit pint knows (``"1754 mA/V"``, ``"10 ms"``,
        ``"91.5 cm^2"``, ``"2 %"``).
    unit
        SI unit of the parameter as pint understands it (``"A/V"``, ``"s"``,
        ``"m^3/(s*A)"``); ``""`` for a dimensionless parameter.

    Returns
    -------
    float
        The magnitude in ``unit``, finite.

    Raises
    ------
    UnitError
        If the value is not a number or a quantity string, has an unknown unit or a unit
        of another dimension, or is not finite.  The message names ``key``, the value as
        given and what was expected.

    Examples
    --------
    >>> to_si("k_eb", "1754 mA/V", "A/V")
    1.754
    >>> to_si("F", "91.5 cm^2", "m^2")
    0.00915
    >>> to_si("band", "2 %", "")
    0.02
    >>> to_si("T", 0.04, "s")
    0.04
    >>> to_si("k_eb", "1754 mA", "A/V")
    Traceback (most recent call last):
    ...
    ehsd.errors.UnitError: k_eb = '1754 mA': expected a quantity in A/V (got a current, [current])
    """
    if isinstance(value, bool):
        raise UnitError(key, value, "a number, not a boolean")
    if isinstance(value, numbers.Real):
        try:
            return _finite(key, value, float(value))
        except OverflowError:
            raise UnitError(key, value, "a finite number") from None
    if not isinstance(value, str):
        raise UnitError(key, value, f"a number or a string such as '{_EXAMPLES.get(unit, '1')}'")

    match = _NUMBER.match(value)
    if match is None:
        raise UnitError(key, value, f"a number followed by a unit, {_example(unit)}")
    number = match.group(1)
    written = value[match.end() :].strip()
    magnitude = float(number)
    _finite(key, value, magnitude)
    if not written:
        return magnitude

    try:
        source = _unit(written)
    except Exception as exc:  # pint raises many types for a malformed unit expression
        names = getattr(exc, "unit_names", None)
        why = (
            f"unknown unit '{names[0]}'"
            if isinstance(names, tuple) and names
            else f"cannot parse unit '{written}'"
        )
        raise UnitError(key, value, f"{describe_unit(unit)}, {_example(unit)} ({why})") from None
    target = _unit(unit)
    if source.dimensionality != target.dimensionality:
        got = source.dimensionality
        if not got:  # pint reports a dimensionless unit with an empty container
            what = "a dimensionless number"
        elif got in _dimension_names():
            what = f"{_dimension_names()[got]}, {got}"
        else:
            what = str(got)
        raise UnitError(key, value, f"{describe_unit(unit)} (got {what})")

    scale = _scale(written, unit)
    if scale is None:
        ureg = _registry()
        result = float(ureg.Quantity(magnitude, source).to(target).magnitude)
    else:
        with decimal.localcontext() as ctx:
            ctx.prec = 60
            result = float(decimal.Decimal(number) * scale)
    return _finite(key, value, result)


def written_unit(value: object) -> str | None:
    """The unit of a quantity as a configuration file wrote it, or None (a bare number).

    Examples
    --------
    >>> written_unit("16 MPa"), written_unit("0.5"), written_unit(3.0)
    ('MPa', None, None)
    """
    if not isinstance(value, str):
        return None
    match = _NUMBER.match(value)
    unit = value[match.end() :].strip() if match else ""
    return unit or None


def _bare(value: object) -> float | None:
    """The number a bare value (a number, or a string that is only a number) gives, else
    None."""
    if isinstance(value, bool):
        return None
    if isinstance(value, numbers.Real):
        return float(value)
    if isinstance(value, str):
        match = _NUMBER.fullmatch(value.strip())
        if match is not None:
            return float(match.group(1))
    return None


def bare_number_hint(value: object, unit: str, low: float, high: float) -> str:
    """What to add to the message of a value refused as out of its range ``[low, high]``
    (SI unit ``unit``) when it was written as a bare number: that a bare number is SI, and
    the form with the unit it was likely meant in (the first of a datasheet's units that
    brings it into range).  ``""`` for a value with a unit, a dimensionless parameter or a
    value within the range (refused for another reason).

    Examples
    --------
    >>> bare_number_hint(21, "Pa", 1e4, 1e9)
    ' (a bare number is SI, in Pa; with a unit: "21 MPa" or "21 bar")'
    >>> bare_number_hint("21 MPa", "Pa", 1e4, 1e9), bare_number_hint(0.5, "", 1.0, 2.0)
    ('', '')
    """
    x = _bare(value)
    if x is None or not unit or not (math.isfinite(x) and x > 0) or low <= x <= high:
        return ""
    written = value.strip() if isinstance(value, str) else f"{x:g}"
    fits: list[str] = []
    for meant in _MEANT.get(unit, ()):
        si = to_si("", f"{written} {meant}", unit)
        if low <= si <= high:
            fits.append(f'"{written} {meant}"')
        if len(fits) == 2:
            break
    tail = f"; with a unit: {' or '.join(fits)}" if fits else ""
    return f" (a bare number is SI, in {unit}{tail})"
