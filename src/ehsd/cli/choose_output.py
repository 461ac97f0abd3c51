"""What ``ehsd choose`` prints and writes: the ranking of the corrections, what each
costs, and on the physical drive the ranking's table and its files."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import ehsd
from ehsd.cli.output import console, paragraph
from ehsd.compute.metrics import OBJECTIVE_LABELS
from ehsd.report.text import fmt, parameters_text

if TYPE_CHECKING:
    from ehsd.design.physical_choice import NonlinearChoice

__all__ = [
    "costs_table",
    "parameters_cell",
    "print_choice",
    "print_nonlinear_choice",
    "ranking_table",
    "write_nonlinear_choice",
]

#: The columns of the ranking on a terminal; a header's line break is where a narrow
#: terminal may wrap it.
_HEADERS = (
    "#",
    "kind",
    "parameters",
    "objective",
    "settling\n[s]",
    "overshoot\n[%]",
    "rev.",
    "ramp error\n[mm]",
    "PM\n[°]",
    "GM\n[dB]",
)
_ROBUST_HEADERS = ("worst\ncase", "violating\n[%]")


def ranking_table(choice: ehsd.Choice, *, parameters: bool) -> Any:
    """The ranking as a rich table, with or without the column of the parameters."""
    from rich import box
    from rich.table import Table

    table = Table(
        title="Ranking of the corrections",
        title_justify="left",
        box=box.SIMPLE_HEAD,
        collapse_padding=True,
        pad_edge=False,
    )
    robust = choice.robust_samples > 0
    for h in (*_HEADERS, *(_ROBUST_HEADERS if robust else ())):
        if h == "parameters" and not parameters:
            continue
        if h in ("kind", "parameters"):
            table.add_column(h, justify="left", no_wrap=h == "kind")
        else:
            table.add_column(h, justify="right", overflow="fold")
    for i, c in enumerate(choice.ranking, start=1):
        rec = c.quality.record()
        row = [str(i), c.kind + ("" if c.feasible else " ✗")]
        if parameters:
            row.append(parameters_cell(c))
        row += [
            fmt(c.value, 4),
            fmt(rec["settling_time"], 4),
            fmt(rec["overshoot_percent"], 3),
            str(rec["velocity_reversals"]) if rec["stable"] else "—",
            fmt(c.following_error * 1e3, 3),
            fmt(c.phase_margin_deg, 3),
            fmt(c.gain_margin_db, 3),
        ]
        if robust:
            row += [fmt(c.robust_worst, 4), fmt(100 * c.robust_violation, 3)]
        table.add_row(*row)
    return table


def costs_table(choice: ehsd.Choice) -> Any:
    """What each ranked design costs, as a rich table (display units)."""
    from rich import box
    from rich.table import Table

    from ehsd.compute.costs import COST_UNITS
    from ehsd.report.text import table_number

    first = choice.ranking[0].costs
    load = f"{fmt(first.get('load_step', 0.0) / 1e3, 3)} kN" if first else "a"
    table = Table(
        title=f"What each correction costs (load step {load}, noise white to "
        f"{fmt(first.get('noise_bandwidth', 0.0), 4)} Hz)",
        title_justify="left",
        box=box.SIMPLE_HEAD,
        collapse_padding=True,
        pad_edge=False,
    )
    columns = (
        ("static_stiffness", "stiffness"),
        ("load_peak_deflection", "load peak"),
        ("load_recovery_time", "recovery"),
        ("valve_peak_current", "peak current"),
        ("valve_peak_flow", "peak flow"),
        ("noise_current", "noise current"),
        ("noise_gain", "noise gain"),
    )
    table.add_column("#", justify="right")
    table.add_column("kind", justify="left", no_wrap=True)
    for name, head in columns:
        unit = COST_UNITS[name][0]
        table.add_column(f"{head}\n[{unit or '-'}]", justify="right", overflow="fold")
    rated = choice.rated is not None
    if rated:
        table.add_column("saturates", justify="left")
    for i, c in enumerate(choice.ranking, start=1):
        row = [str(i), c.kind]
        for name, _ in columns:
            value = c.costs.get(name, float("nan"))
            row.append(table_number(value * COST_UNITS[name][1], 3))  # ∞ stays ∞
        if rated:
            row.append({True: "yes", False: "no", None: "—"}[c.saturates])
        table.add_row(*row)
    return table


def parameters_cell(candidate: ehsd.Candidate) -> str:
    """The tuned parameters of ``candidate`` as text, ``(ideal)`` after an idealised one."""
    text = parameters_text(candidate.link) or "—"
    return text + (" (ideal)" if candidate.idealised else "")


def print_choice(cfg: ehsd.Config, choice: ehsd.Choice, path: Path) -> None:
    """Print the ranking (its parameters listed below it where the table would not fit the
    terminal), what each correction costs and the recommendation of ``choice``."""
    from rich.measure import Measurement

    out = console()
    label = OBJECTIVE_LABELS.get(choice.objective, choice.objective)
    paragraph(f"drive: {cfg.source}; objective: {label}; {choice.constraints.describe()}")
    if choice.criterion is not None:
        paragraph(f"criterion: {choice.criterion.formula()}")
    table = ranking_table(choice, parameters=True)
    # the parameters in their column if the table fits the terminal, else listed below it
    unwrapped = out.options.update_width(10_000)
    fits = Measurement.get(out, unwrapped, table).maximum <= out.width
    out.print(table if fits else ranking_table(choice, parameters=False))
    if not fits:
        for i, c in enumerate(choice.ranking, start=1):
            paragraph(f"{i} {c.kind}: {parameters_cell(c)}")
    if any(not c.feasible for c in choice.ranking):
        out.print("✗: does not meet the constraints within its bounds")
    out.print(costs_table(choice))
    for kind, why in choice.skipped.items():
        paragraph(f"not compared: {kind} ({why})")
    paragraph(choice.recommendation())
    paragraph(f"wrote {path}/report.html, transients.png/.svg/.csv, ranking.csv, choice.json")


def write_nonlinear_choice(result: NonlinearChoice, target: Path) -> Path:
    """Write ``choice.json`` and ``ranking.csv`` of the choice on the physical drive into
    ``target`` (created or replaced as a whole); returns the directory."""
    from ehsd.report.data import csv_text, json_text
    from ehsd.report.files import write_directory

    rows = result.ranking
    header = (
        "rank",
        "kind",
        "feasible",
        "settling_time_s",
        "linear_settling_time_s",
        "overshoot_percent",
        "back_travel_m",
        "peak_command_A",
        "saturated_time_s",
        "phase_margin_deg",
        "gain_margin_db",
        "parameters",
    )
    columns = [
        list(range(1, len(rows) + 1)),
        [c.kind for c in rows],
        [c.feasible for c in rows],
        [c.settling_time for c in rows],
        [c.linear_settling_time for c in rows],
        [float(c.figures.overshoot) for c in rows],
        [float(c.figures.back_travel) for c in rows],
        [float(c.figures.peak_command) for c in rows],
        [float(c.figures.saturated_time) for c in rows],
        [c.phase_margin_deg for c in rows],
        [c.gain_margin_db for c in rows],
        [parameters_text(c.link) for c in rows],
    ]
    ranking_csv, _ = csv_text(header, columns)
    return write_directory(
        target,
        {"choice.json": json_text(result.to_dict()), "ranking.csv": ranking_csv},
        what="the choice",
    )


def print_nonlinear_choice(cfg: ehsd.Config, result: NonlinearChoice, path: Path) -> None:
    """Print the ranking of the kinds on the physical drive (written to ``path``) and the
    recommendation."""
    from rich import box
    from rich.table import Table

    out = console()
    out.print(
        f"drive: {cfg.source} (physical); step {fmt(result.step, 4)} V, constraints also "
        f"at {fmt(result.small_step, 4)} V: {result.constraints.describe()}"
    )
    table = Table(
        title="Kinds of correction on the physical drive",
        title_justify="left",
        box=box.SIMPLE_HEAD,
    )
    for h in (
        "#",
        "kind",
        "parameters",
        "settling\n[s]",
        "linear\n[s]",
        "peak command\n[A]",
        "beyond I_max\n[s]",
        "PM\n[°]",
        "GM\n[dB]",
        "meets",
    ):
        table.add_column(h)
    for i, c in enumerate(result.ranking, 1):
        table.add_row(
            str(i),
            c.kind,
            parameters_text(c.link),
            fmt(c.settling_time, 4),
            fmt(c.linear_settling_time, 4),
            fmt(float(c.figures.peak_command), 3),
            fmt(float(c.figures.saturated_time), 3),
            fmt(c.phase_margin_deg, 3),
            fmt(c.gain_margin_db, 3),
            "yes" if c.feasible else "no",
        )
    out.print(table)
    paragraph(result.recommendation())
    out.print(f"wrote {path}/choice.json, ranking.csv ({fmt(result.seconds, 3)} s)")
