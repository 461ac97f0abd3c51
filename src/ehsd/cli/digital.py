"""What the command line says about the digital link: the sampled loop's own verdict.

With ``--sample-time`` the figures of ``simulate`` and ``tune`` are those of the
sampled-data loop (:mod:`ehsd.compute.sampled`), whose stability is decided by the poles
of its transition matrix in z, not by the continuous loop's in s.  This module gives
``simulate`` those poles and, for an unstable loop, the count outside the unit circle,
why (the Tustin pole at z = −1 of an ideal derivative) and what to do (a sample time
below the largest stable one, :func:`ehsd.design.sampling.stability_limit`); and
``tune`` the parameters that sit at 0 because every positive value leaves the sampled
loop unstable (a limit of the discretisation, not of the physics).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.report.text import fmt

if TYPE_CHECKING:
    from ehsd.config.document import Config
    from ehsd.design.sampling import Sampling
    from ehsd.model.links import Link
    from ehsd.model.parameters import DriveParameters

__all__ = [
    "discretisation_limited",
    "discretisation_text",
    "nyquist_note",
    "print_sampled_poles",
    "rings_at_nyquist",
    "sampled_record",
    "unstable_text",
]

#: Trial values of a parameter left at 0 by the tuner for :func:`discretisation_limited`:
#: this many, log-spaced from the smallest value the model resolves (the parameter's
#: ``low``, below which a record takes it as 0) to the top of its search range.
_TRIALS = 25


def rings_at_nyquist(link: Link, sampling: Sampling) -> bool:
    """Tustin of an improper link (the ideal PD, a derivative without inertia): its
    differentiator's pole sits at z = −1, on the unit circle."""
    return sampling.method == "tustin" and bool(np.any(np.asarray(link.realise().E) != 0.0))


def nyquist_note(link: Link, drive: DriveParameters) -> str:
    """Why the ideal derivative by Tustin does not settle, and what to do, in one clause."""
    inertia = type(link).inertia
    bound = fmt(0.1 * float(drive.T_min), 3)
    what = (
        "the ideal PD (T_in = 0)" if inertia in (None, "T_in") else f"{link.kind} ({inertia} = 0)"
    )
    fix = (
        f"--T-in, condition (3): T_in ≤ 0.1·T_min = {bound} s"
        if inertia in (None, "T_in")
        else f"{inertia} > 0"
    )
    return (
        f"{what} discretised by Tustin has a pole at z = −1 (its differentiator's), on the "
        f"unit circle: the loop rings at the Nyquist frequency; give the link an inertia "
        f"({fix}) or --discretisation backward-euler"
    )


def sampled_record(cfg: Config, sampling: Sampling) -> dict[str, Any]:
    """The sampled loop's poles for ``simulate``'s record: ``sampled_poles`` ([re, im] in
    z), ``sampled_spectral_radius``, ``sampled_unstable_poles`` (|z| ≥ 1 − MARGINAL), and
    for an unstable loop ``stable_up_to``, the largest stable sample time [s] (0 if none,
    None if stable beyond the scan) and ``rings_at_nyquist``."""
    from ehsd.compute.sampled import MARGINAL
    from ehsd.design.sampling import stability_limit

    opts: dict[str, Any] = {"method": sampling.method, "delay": sampling.delay}
    loop = sampling.loop(cfg.drive, cfg.link)
    z = loop.poles[0]
    z = z[np.lexsort((z.imag, -np.abs(z)))]
    out: dict[str, Any] = {
        "sampled_poles": [[float(p.real), float(p.imag)] for p in z],
        "sampled_spectral_radius": float(loop.spectral_radius[0]),
        "sampled_unstable_poles": int(np.sum(~(np.abs(z) < 1.0 - MARGINAL))),
    }
    if not bool(loop.stable[0]):
        limit, inside = stability_limit(cfg.drive, cfg.link, **opts)
        out["stable_up_to"] = limit if inside else None
        out["rings_at_nyquist"] = rings_at_nyquist(cfg.link, sampling)
    return out


def unstable_text(cfg: Config, record: Mapping[str, Any]) -> list[str]:
    """The lines ``simulate`` prints for an unstable sampled loop."""
    n = record["sampled_unstable_poles"]
    continuous = all(re_ < 0 for re_, _ in record["poles"])
    lines = [
        f"unstable: the sampled loop has {n} pole(s) on or outside the unit circle "
        f"(|z| ≥ 1; largest |z| = {fmt(record['sampled_spectral_radius'], 12)}); no transient "
        f"figures (the continuous loop is {'stable' if continuous else 'unstable too'})"
    ]
    if record.get("rings_at_nyquist"):
        lines.append(f"why: {nyquist_note(cfg.link, cfg.drive)}")
    elif continuous:
        limit = record.get("stable_up_to")
        if limit is None:
            lines.append("what to do: sample faster (--sample-time)")
        elif limit > 0:
            lines.append(
                f"what to do: the sampled loop is stable for every T_s up to {fmt(limit, 4)} s: "
                "shorten --sample-time"
            )
        else:
            lines.append(
                "what to do: the sampled loop is unstable at every sample time down to "
                "T_min/100: change the discretisation (--discretisation) or the link"
            )
    return lines


def print_sampled_poles(out: Any, record: Mapping[str, Any]) -> None:
    """The sampled loop's poles in z, largest |z| first, those on or outside the unit
    circle marked."""
    from rich.table import Table

    from ehsd.compute.sampled import MARGINAL

    table = Table(title="Sampled loop's poles (z)", title_justify="left")
    for header in ("#", "re", "im", "|z|", ""):
        table.add_column(header, justify="right")
    for i, (re_, im) in enumerate(record["sampled_poles"], 1):
        r = abs(complex(re_, im))
        mark = "" if r < 1.0 - MARGINAL else ("outside" if r > 1.0 + MARGINAL else "on the circle")
        table.add_row(str(i), fmt(re_), fmt(im), fmt(r, 12), mark)
    out.print(table)


def discretisation_limited(
    drive: DriveParameters,
    link: Link,
    sampling: Sampling,
    names: list[str],
    bounds: Mapping[str, tuple[float, float]],
) -> list[str]:
    """Those of ``names`` (parameters the tuner left at 0) for which every positive value
    tried up to the top of the search range leaves the sampled loop unstable: their limit
    is the discretisation's, not the physics' (the ideal PD by Tustin: any T > 0 puts the
    differentiator's pole at z = −1)."""
    from ehsd.model.links import make_link

    values = {n: float(v) for n, v in link.parameters().items()}  # type: ignore[arg-type]
    limited = []
    for name in names:
        hi = bounds[name][1]
        lo = min(max(type(link).PARAMETERS[name].low, 1e-6 * hi), hi)
        params: dict[str, Any] = {**values, name: np.geomspace(lo, hi, _TRIALS)}
        trial = make_link(link.kind, **params)
        if not sampling.loop(drive, trial).stable.any():
            limited.append(name)
    return limited


def discretisation_text(
    link: Link, sampling: Sampling, names: list[str], bounds: Mapping[str, tuple[float, float]]
) -> str:
    """``tune``'s line for the parameters :func:`discretisation_limited` found."""
    from ehsd.design.sampling import METHOD_NAMES

    at = ", ".join(f"{n} = 0" for n in names)
    units = {n: type(link).PARAMETERS[n].unit for n in names}
    tried = ", ".join(
        f"{n} > 0 tried, up to {fmt(bounds[n][1], 4)}{' ' + units[n] if units[n] else ''},"
        for n in names
    )
    text = (
        f"at the limit of the discretisation, not a physical one: {at} (every {tried} leaves "
        f"the {METHOD_NAMES[sampling.method]} sampled loop unstable"
    )
    inertia = type(link).inertia
    if sampling.method == "tustin" and inertia and float(getattr(link, inertia)) == 0.0:
        flag = "--T-in" if inertia == "T_in" else f"{inertia} > 0"
        text += (
            f": with {inertia} = 0 Tustin's derivative has its pole at z = −1; an inertia "
            f"({flag}) or --discretisation backward-euler frees it"
        )
    return text + ")"
