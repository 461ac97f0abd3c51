"""Output directories of the choice of correcting link (``ehsd choose``) and of the
Pareto front (``ehsd tune --pareto``): figures, data and, for the choice, one page.

An outer layer: it reads the core's results and writes files, each directory at once
(:func:`ehsd.report.files.write_directory`), so a failed run leaves the old directory as
it was.  The data files come from :mod:`ehsd.report.data`, the page from
``templates/choice.html.j2``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from ehsd.compute.metrics import METRIC, OBJECTIVE_LABELS, in_view
from ehsd.report.data import choice_csv, json_text, pareto_csv
from ehsd.report.files import check_output_directory, write_directory
from ehsd.report.html import Table, data_uri, render
from ehsd.report.text import pretty_unit, table_number, unit_suffix

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ehsd.design.choice import Choice
    from ehsd.design.pareto import ParetoFront

__all__ = [
    "CHOICE_DIRECTORY",
    "PARETO_DIRECTORY",
    "choice_html",
    "write_choice",
    "write_pareto",
]

#: Default output directories.
CHOICE_DIRECTORY = "ehsd-choice"
PARETO_DIRECTORY = "ehsd-pareto"


def _unit(unit: str) -> str:
    """A link parameter's unit after its value, as a reader writes it (``V·s²/m``)."""
    return unit_suffix(pretty_unit(unit)) if unit else ""


def _ranking_table(choice: Choice) -> Table:
    robust = choice.robust_samples > 0
    figures = tuple(m for m in in_view("rank") if m.source != "cost")
    header = ["rank", "kind", "parameters", "objective"]
    header += [f"{m.label} [{m.display_unit or '-'}]" for m in figures]
    if robust:
        header += ["worst case", "violating [%]"]
    rows, classes = [], []
    for i, c in enumerate(choice.ranking, start=1):
        q = c.quality.record()
        params = ", ".join(
            # a line breaks between the parameters, never inside one
            f"{k} = {table_number(v)}{_unit(c.link.UNITS[k])}".replace(" ", "\u00a0")
            for k, v in c.link.describe().items()
            if k != "type"
        )
        if c.idealised:
            params += " (ideal: T_in\u00a0=\u00a00)"
        row = [str(i), c.kind, params or "—", table_number(c.value)]
        for m in figures:
            value = c.figure(m.name)
            if m.kind == "count":
                row.append(str(value) if q["stable"] else "—")
            else:
                row.append(table_number(value, m.digits))
        if robust:
            row += [table_number(c.robust_worst), table_number(100 * c.robust_violation, 3)]
        rows.append(row)
        classes.append("" if c.feasible else "unstable")
    numeric = [True, False, False] + [True] * (len(header) - 3)
    return Table(header, rows, numeric, classes)


def _costs_table(choice: Choice) -> Table:
    """What each ranked design costs, in the units an engineer reads (N/µm, µm, ms, A,
    L/min, mA/µm)."""
    from ehsd.compute.costs import COST_UNITS

    figures = tuple(m for m in in_view("rank") if m.source == "cost")
    rated = choice.rated is not None
    header = ["rank", "kind"]
    header += [f"{m.label} [{COST_UNITS[m.name][0] or '-'}]" for m in figures]
    if rated:
        header.append("saturates the valve")
    rows, classes = [], []
    for i, c in enumerate(choice.ranking, start=1):
        row = [str(i), c.kind]
        for m in figures:
            value = c.costs.get(m.name)
            row.append("—" if value is None else table_number(value * COST_UNITS[m.name][1], 3))
        if rated:
            row.append({True: "yes", False: "no", None: "—"}[c.saturates])
        rows.append(row)
        classes.append("" if c.feasible else "unstable")
    numeric = [True, False] + [True] * len(figures) + ([False] if rated else [])
    return Table(header, rows, numeric, classes)


def _cost_facts(choice: Choice, mass_assumed: bool | None) -> str:
    """How the costs were measured, and the physical values they rest on."""
    from ehsd.compute.costs import COST_UNITS
    from ehsd.model.parameters import PRESETS

    first = next((c.costs for c in choice.ranking if c.costs), None)
    if first is None:
        return ""
    d = choice.drive
    text = (
        f"Costs: the load response to a {first['load_step'] / 1e3:g} kN step of the load "
        f"force (recovery: within {100 * choice.band:g} % of its peak from its final "
        f"deflection); the valve's peak current and flow on the {choice.step:g} V step of "
        "the linear model; the RMS valve current per RMS gauge noise, white to "
        f"{first['noise_bandwidth']:g} Hz; the noise gain is the link's high-frequency gain "
        "|W_c(j∞)|."
    )
    if float(d.m) > 0:
        K_ce, C_h = d.hydraulics()
        if mass_assumed is None:  # not told: the paper preset's drive is its assumption
            mass_assumed = d.as_dict() == PRESETS["paper"].as_dict()
        assumed = (
            " (assumed: the paper gives no mass; the physical preset's, which reproduces "
            "T_c; set drive.m)"
            if mass_assumed
            else " (drive.m)"
        )
        text += (
            f" The load figures and the hydromechanical corrections rest on the moving mass "
            f"m = {float(d.m):.4g} kg{assumed} and Merritt's cylinder without viscous "
            f"friction, all of ζ_c taken as leakage: K_ce = 2ζ_cT_cF²/m = {float(K_ce):.3g} "
            f"m³/(s·Pa), C_h = T_c²F²/m = {float(C_h):.3g} m³/Pa (a friction that damps "
            "would make the drive stiffer: the stiffness is a lower bound)."
        )
    else:
        text += (
            " The drive has no mass (drive.m): no load figures, and the hydromechanical "
            "corrections are not compared."
        )
    if choice.rated is not None:
        text += (
            f" The physical valve is rated {choice.rated[0]:.3g} A and "
            f"{choice.rated[1] * COST_UNITS['valve_peak_flow'][1]:.3g} "
            f"{COST_UNITS['valve_peak_flow'][0]}."
        )
    return text


def choice_html(choice: Choice, png: bytes, *, mass_assumed: bool | None = None) -> str:
    """One self-contained page: the recommendation, the ranking and the overlay figure."""
    objective = OBJECTIVE_LABELS.get(choice.objective, choice.objective)
    if choice.criterion is not None:
        objective += f": {choice.criterion.formula()}"
    robust = (
        f"Robust columns: {choice.robust_samples} drives within the [tolerances], "
        + (
            "each kind tuned over them (worst case)."
            if choice.robust_tuned
            else "each tuned design checked on them."
        )
        if choice.robust_samples
        else "No [tolerances] given: no robust columns."
    )
    base = choice.baseline.record()
    ramp = METRIC["ramp_following_error"].label
    facts = (
        f"Objective: {objective}. Constraints: {choice.constraints.describe()}. "
        f"Uncorrected drive: settling time {table_number(base['settling_time'])} s. "
        f"The {ramp}: the steady lag on a {choice.ramp_rate:g} V/s ramp. {robust}"
    )
    return render(
        "choice.html.j2",
        title="ehsd choice of correcting link",
        recommendation=choice.recommendation(),
        facts=facts,
        ranking=_ranking_table(choice),
        costs=_costs_table(choice),
        cost_facts=_cost_facts(choice, mass_assumed),
        figure=data_uri(png),
        seconds=f"{choice.seconds:.3g}",
    )


def _write_figure_directory(
    directory: str | os.PathLike[str],
    *,
    force: bool,
    what: str,
    draw: Callable[[], Figure],
    files: Callable[[dict[str, bytes]], dict[str, bytes | str]],
) -> Path:
    """Check ``directory``, draw its figure as PNG and SVG and write it with the other
    ``files`` (made from the figure's bytes) as the directory, at once."""
    from ehsd.report.figures.rendering import render_formats

    target = check_output_directory(directory, force=force, what=what)
    blobs = render_formats(draw(), ("png", "svg"))
    return write_directory(target, files(blobs), what=what)


def write_choice(
    choice: Choice,
    directory: str | os.PathLike[str] = CHOICE_DIRECTORY,
    *,
    force: bool = False,
    mass_assumed: bool | None = None,
) -> Path:
    """Write ``report.html``, ``ranking.csv``, ``transients.{png,svg,csv}`` and
    ``choice.json`` as the directory, at once.  ``mass_assumed`` says whether the
    drive's mass is an assumption (a preset's) rather than given (:attr:`ehsd.Config.mass_assumed`;
    None: where the drive is the paper preset's).

    Raises
    ------
    OutputError
        If the directory cannot be used or written (the old one is then left as it was).
    """
    from ehsd.report.figures.design import choice_figure

    def files(blobs: dict[str, bytes]) -> dict[str, bytes | str]:
        return {
            "transients.png": blobs["png"],
            "transients.svg": blobs["svg"],
            **choice_csv(choice),
            "choice.json": json_text(choice.to_dict()),
            "report.html": choice_html(choice, blobs["png"], mass_assumed=mass_assumed),
        }

    return _write_figure_directory(
        directory, force=force, what="the choice", draw=lambda: choice_figure(choice), files=files
    )


def write_pareto(
    front: ParetoFront, directory: str | os.PathLike[str] = PARETO_DIRECTORY, *, force: bool = False
) -> Path:
    """Write ``pareto.{png,svg,csv,json}`` and ``cloud.csv`` as the directory, at once
    (an unusable or unwritable directory: :class:`~ehsd.errors.OutputError`, the old one
    left as it was)."""
    from ehsd.report.figures.design import pareto_figure

    def files(blobs: dict[str, bytes]) -> dict[str, bytes | str]:
        return {
            "pareto.png": blobs["png"],
            "pareto.svg": blobs["svg"],
            **pareto_csv(front),
            "pareto.json": json_text(front.to_dict()),
        }

    return _write_figure_directory(
        directory,
        force=force,
        what="the Pareto front",
        draw=lambda: pareto_figure(front),
        files=files,
    )
