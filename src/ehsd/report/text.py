r"""How ehsd writes numbers, units, parameters and links, everywhere it shows them.

One definition of each spelling, for the command line, the figures and the reports: a
number to a given precision, a unit as text or HTML, a link with its parameters, the axis
label of a parameter (from its :class:`ehsd.model.records.Parameter`), a LaTeX symbol as
HTML.
"""

from __future__ import annotations

import html
import math
import re
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.model.links import Link
from ehsd.model.records import Parameter

if TYPE_CHECKING:
    from ehsd.compute.stability import GainLimit

__all__ = [
    "bound_text",
    "cap",
    "design_name",
    "escape",
    "fmt",
    "latex_html",
    "link_label",
    "parameter_label",
    "parameters_text",
    "pct",
    "plain_number",
    "pretty_unit",
    "short",
    "sig",
    "table_number",
    "times_text",
    "unit_html",
    "unit_suffix",
]


# --------------------------------------------------------------------------- numbers


def sig(x: float, digits: int = 3) -> str:
    """``x`` with ``digits`` significant digits, trailing zeros kept (0.300), no '-0',
    a true minus sign.

    Examples
    --------
    >>> sig(0.3), sig(-2.5e-5, 2), sig(float("inf"))
    ('0.300', '−2.5e−05', '∞')
    """
    if not math.isfinite(x):
        return "∞" if x > 0 else ("−∞" if x < 0 else "—")
    if x == 0:
        return "0"
    text = f"{x + 0.0:#.{digits}g}"
    if "e" not in text:
        text = text.rstrip(".")
    return text.replace("-", "−")


def plain_number(x: float) -> str:
    """A parameter value as written by a user: 6, 0.04, 1.754 (up to 6 digits).

    Examples
    --------
    >>> plain_number(6.0), plain_number(0.04), plain_number(-1e-4)
    ('6', '0.04', '−0.0001')
    """
    return f"{x + 0.0:.6g}".replace("-", "−")


def short(x: float) -> str:
    """A value in a legend: 4 significant digits (``5.302``, ``0.000117``)."""
    return f"{x + 0.0:.4g}"


def times_text(speedup: float, than: str, *, digits: int = 3) -> str:
    """A speed ratio in words: ``speedup`` > 1 is "faster", below 1 "slower" (never
    "0.617 times faster"), within 0.5 % "about as fast as".

    Parameters
    ----------
    speedup
        How many times faster: the other's settling time over this one's.
    than
        What it is compared with (``"the uncorrected drive"``).
    digits
        Significant digits.

    Examples
    --------
    >>> times_text(2.5, "the drive"), times_text(0.617, "the drive")
    ('2.50 times faster than the drive', '1.62 times slower than the drive')
    """
    if not math.isfinite(speedup) or speedup <= 0:
        return f"not comparable with {than}"
    if abs(speedup - 1.0) < 0.005:
        return f"about as fast as {than}"
    if speedup > 1:
        return f"{sig(speedup, digits)} times faster than {than}"
    return f"{sig(1.0 / speedup, digits)} times slower than {than}"


def pct(x: float) -> str:
    """A percentage in a sentence: ``1.12 %``."""
    return f"{sig(x)} %"


def table_number(x: Any, digits: int = 4) -> str:
    """A number of a report's table: ``digits`` significant, NaN/None as a dash, ``∞``."""
    if x is None:
        return "—"
    v = float(x)
    return sig(v, digits) if math.isfinite(v) else ("∞" if v > 0 else "—")


def bound_text(value: float) -> str:
    """A profile-likelihood bound to 4 digits (it is found to 0.1 %), or ``unbounded`` for
    one beyond the search box (0 or ∞).

    Examples
    --------
    >>> bound_text(0.00137850326), bound_text(float("inf")), bound_text(0.0)
    ('0.001379', 'unbounded', 'unbounded')
    """
    return "unbounded" if value == 0.0 or math.isinf(value) else fmt(value, 4)


def fmt(value: Any, digits: int = 6) -> str:
    """A figure of a terminal table: None (NaN, inf) as a dash, -0.0 as 0, yes/no.

    Examples
    --------
    >>> fmt(0.0426401874), fmt(None), fmt(True), fmt(3)
    ('0.0426402', '—', 'yes', '3')
    """
    if value is None:
        return "—"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        x = float(value)
        return f"{x + 0.0:.{digits}g}" if math.isfinite(x) else "—"
    return str(value)


def cap(text: str) -> str:
    """``text`` with its first letter upper case (the rest kept)."""
    return text[:1].upper() + text[1:]


# --------------------------------------------------------------------------- units


def unit_suffix(unit: str) -> str:
    """The unit after a value, with its space (``" s"``; ``""`` if dimensionless).

    Examples
    --------
    >>> "0.04" + unit_suffix("s"), "6" + unit_suffix("")
    ('0.04 s', '6')
    """
    return f" {unit}" if unit else ""


def pretty_unit(unit: str) -> str:
    """A pint unit as a reader writes it: ``m*s^2`` → ``m·s²`` (``"-"`` if none).

    Examples
    --------
    >>> pretty_unit("m^3/(s*A)"), pretty_unit("")
    ('m³/(s·A)', '-')
    """
    if not unit:
        return "-"
    return unit.replace("^3", "³").replace("^2", "²").replace("*", "·")


def escape(text: object) -> str:
    """``text`` for HTML (quotes too)."""
    return html.escape(str(text), quote=True)


def unit_html(unit: str) -> str:
    """A unit for an HTML table (``–`` if dimensionless)."""
    return "–" if not unit else escape(pretty_unit(unit))


_GREEK = {r"\zeta": "ζ", r"\omega": "ω", r"\sigma": "σ", r"\varphi": "φ", r"\lambda": "λ"}


def latex_html(latex: str) -> str:
    r"""A parameter's LaTeX symbol as HTML: ``k_{eb}`` → ``k<sub>eb</sub>``.

    Examples
    --------
    >>> latex_html("T_{in}"), latex_html(r"\zeta_{c}")
    ('T<sub>in</sub>', 'ζ<sub>c</sub>')
    """
    text = latex
    for tex, char in _GREEK.items():
        text = text.replace(tex, char)
    out = re.sub(r"_\{([^{}]*)\}", lambda m: f"\0{m.group(1)}\1", text)
    out = re.sub(r"_(\w)", lambda m: f"\0{m.group(1)}\1", out)
    return escape(out).replace("\0", "<sub>").replace("\1", "</sub>")


# --------------------------------------------------------------------------- links


def parameters_text(link: Link, *, number: Any = short, skip_idle_inertia: bool = False) -> str:
    """The link's parameters with units, without its type (``""`` for none).

    Parameters
    ----------
    link
        The link (a single design; a batch prints its lists).
    number
        How a value is written (:func:`short`, 4 digits, by default).
    skip_idle_inertia
        Leave out the link's inertia (:attr:`ehsd.Link.inertia`) where it is 0.

    Examples
    --------
    >>> from ehsd import RealPD
    >>> parameters_text(RealPD(k=5.302, T=0.04981, T_in=1.17e-4))
    'k = 5.302, T = 0.04981 s, T_in = 0.000117 s'
    >>> parameters_text(RealPD(k=6, T=0.04), number=plain_number, skip_idle_inertia=True)
    'k = 6, T = 0.04 s'
    """
    parts = []
    for name, unit in link.UNITS.items():
        value = getattr(link, name)
        if skip_idle_inertia and name == link.inertia and np.all(np.asarray(value) == 0.0):
            continue
        shown = number(float(value)) if np.ndim(value) == 0 else str(np.asarray(value).tolist())
        parts.append(f"{name} = {shown}{unit_suffix(unit)}")
    return ", ".join(parts)


def link_label(link: Link) -> str:
    """The link's kind and parameters with units, as a legend entry.

    Examples
    --------
    >>> from ehsd import IdealPD, NoLink
    >>> link_label(IdealPD(k=6, T=0.04)), link_label(NoLink())
    ('ideal-pd k = 6, T = 0.04 s', 'none')
    """
    parts = parameters_text(link)
    return f"{link.kind} {parts}" if parts else link.kind


def design_name(link: Link) -> str:
    """The design in a sentence: ``"the real PD link k = 6, T = 0.04 s"`` (an idle inertia
    left out).

    Examples
    --------
    >>> from ehsd import NoLink, RealPD
    >>> design_name(RealPD(k=6, T=0.04)), design_name(NoLink())
    ('the real PD link k = 6, T = 0.04 s', 'the drive with no correcting link')
    """
    params = parameters_text(link, number=plain_number, skip_idle_inertia=True)
    return f"the {link.title} {params}" if params else f"the drive with {link.title}"


def parameter_label(spec: Parameter) -> str:
    """Axis label of a parameter: what it is, its symbol and unit (``[-]`` if none).

    Examples
    --------
    >>> from ehsd import RealPD
    >>> parameter_label(RealPD.PARAMETERS["T_in"])
    'inertia $T_{in}$ [s]'
    """
    return f"{spec.label} ${spec.latex}$ [{spec.unit or '-'}]"


def gain_limit_text(limit: GainLimit) -> str:
    """The largest stable gain beside the rule of thumb, one line.

    Examples
    --------
    >>> from ehsd import preset, RealPD
    >>> from ehsd.compute.stability import gain_limit
    >>> print(gain_limit_text(gain_limit(preset("paper"), RealPD(k=6, T=0))))
    stability limit: stable for k < 27.18 (T = 0 s, T_in = 0 s held; exact: Routh–Hurwitz \
with the valve and the coil); rule of thumb K_v = k·D_EHSD < 2·ζ_h·ω_h = 190.8 1/s: k < 17.86
    """
    from ehsd.model.links import LINK_TYPES

    name = limit.parameter
    kind = str(limit.link["type"])
    units = LINK_TYPES[kind].UNITS
    held = [
        f"{n} = {short(float(v))}{unit_suffix(units.get(n, ''))}"  # type: ignore[arg-type]
        for n, v in limit.link.items()
        if n != "type"
    ]
    if limit.proportional:
        inner = "a proportional link W_c = k, the uncorrected drive at k = 1; "
    else:
        inner = f"{', '.join(held)} held; " if held else ""
    if math.isnan(limit.largest):
        head = f"unstable already at {name} = {short(1e-6)}"
    elif math.isinf(limit.largest):
        head = f"stable for every {name} up to {short(1e6)}"
    else:
        head = f"stable for {name} < {short(limit.largest)}"
    rule = (
        f"rule of thumb K_v = k·D_EHSD < 2·ζ_h·ω_h = {short(limit.rule_K_v)} 1/s: "
        f"k < {short(limit.rule)}"
    )
    return (
        f"stability limit: {head} ({inner}exact: Routh–Hurwitz with the valve and the coil); "
        + rule
    )
