"""The units the tuner shows its drive in, and the quantities a user types into it.

The page works in SI, as the core does; it shows each value of the drive in an engineering
unit instead: the unit the configuration file wrote it in (``p_s = "16 MPa"`` is shown in
MPa), else the customary one of its SI unit (:data:`ENGINEERING`: MPa, L/min, cm³, ...).
A value typed with a unit (``"21 MPa"``, ``"40 L/min"``) is read by ehsd's own parser
(:func:`ehsd.config.units.to_si`), so the page accepts what a configuration file accepts.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

from ehsd.config.document import Config
from ehsd.config.units import to_si, written_unit
from ehsd.errors import ParameterError
from ehsd.model.links import LINK_TYPES
from ehsd.model.parameters import DriveParameters
from ehsd.model.physical import PHYSICAL_SECTIONS, PhysicalDrive

__all__ = ["ENGINEERING", "display_units", "quantity"]

#: The unit a value of each SI unit is shown in when the configuration wrote none.
ENGINEERING: dict[str, str] = {
    "Pa": "MPa",
    "m^3/s": "L/min",
    "m^3": "cm^3",
    "m^2": "cm^2",
    "m^3/(s*Pa)": "L/(min*bar)",
    "s": "ms",
    "m": "mm",
    "m/s": "mm/s",
}

#: A unit written with radians (an angular frequency: the configuration divides it by 2π,
#: pint would take it as hertz; the page does not take it).
_RADIANS = re.compile(r"\brad(ian)?s?\b")


class QuantityError(ParameterError):
    """A typed quantity that cannot be read (the key, the text and what is expected)."""


def _shown(key: str, si: str, written: object) -> dict[str, Any]:
    """The unit a value in ``si`` is shown in, and its size in ``si`` (1 MPa = 1e6 Pa)."""
    for unit in (written_unit(written), ENGINEERING.get(si)):
        if unit is None or _RADIANS.search(unit):
            continue
        try:
            return {"unit": unit, "factor": to_si(key, f"1 {unit}", si)}
        except ParameterError:  # not a unit of this dimension: the next candidate
            continue
    return {"unit": si, "factor": 1.0}


def display_units(config: Config) -> dict[str, dict[str, dict[str, Any]]]:
    """The unit each drive value of ``config`` is shown in, and its factor to SI.

    Examples
    --------
    >>> from ehsd.model.physical import physical_preset
    >>> shown = display_units(Config(physical=physical_preset("paper")))
    >>> shown["physical"]["p_s"], shown["physical"]["V_dA"]
    ({'unit': 'MPa', 'factor': 1000000.0}, {'unit': 'cm^3', 'factor': 1e-06})
    """
    raw = config.raw
    table = raw.get("drive")
    drive_raw: Mapping[str, Any] = table if isinstance(table, Mapping) else {}
    out: dict[str, dict[str, dict[str, Any]]] = {
        "drive": {
            name: _shown(f"drive.{name}", spec.unit, drive_raw.get(name))
            for name, spec in DriveParameters.PARAMETERS.items()
        }
    }
    if config.physical is not None:
        shown = {}
        for name, spec in PhysicalDrive.PARAMETERS.items():
            section = raw.get(PHYSICAL_SECTIONS[name])
            written = section.get(name) if isinstance(section, Mapping) else None
            shown[name] = _shown(f"{PHYSICAL_SECTIONS[name]}.{name}", spec.unit, written)
        out["physical"] = shown
    return out


def _unit_of(key: str, kind: object) -> str:
    """The SI unit of the field ``key`` (``physical.p_s``, ``drive.T_c``, ``link.T``)."""
    group, _, name = key.partition(".")
    if group == "physical" and name in PhysicalDrive.PARAMETERS:
        return PhysicalDrive.PARAMETERS[name].unit
    if group == "drive" and name in DriveParameters.PARAMETERS:
        return DriveParameters.PARAMETERS[name].unit
    if group == "link":
        if not isinstance(kind, str) or kind not in LINK_TYPES:
            raise QuantityError("kind", kind, f"one of {', '.join(LINK_TYPES)}")
        if name in LINK_TYPES[kind].PARAMETERS:
            return LINK_TYPES[kind].PARAMETERS[name].unit
    raise QuantityError("key", key, "physical.<name>, drive.<name> or link.<name> of a parameter")


def quantity(body: Mapping[str, Any]) -> dict[str, Any]:
    """The SI value of a typed quantity: ``{"key": "physical.p_s", "value": "21 MPa"}``
    (``"kind"`` names the link's kind for a ``link.<name>``).

    Examples
    --------
    >>> quantity({"key": "physical.Q_N", "value": "40 L/min"})["value"]
    0.000666666666666668
    """
    key = body.get("key")
    if not isinstance(key, str):
        raise QuantityError("key", key, "the name of a parameter, e.g. 'physical.p_s'")
    unit = _unit_of(key, body.get("kind"))
    value = body.get("value")
    if isinstance(value, str) and unit == "Hz" and _RADIANS.search(value):
        raise QuantityError(key, value, "a frequency in Hz, e.g. '125 Hz'")
    return {"key": key, "value": to_si(key, value, unit), "unit": unit}
