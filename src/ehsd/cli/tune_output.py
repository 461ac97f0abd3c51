"""What ``ehsd tune`` prints: the tuned design beside the uncorrected drive, its costs,
margins and constraints, the nonlinear tuning's figures and the Pareto front's table."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import ehsd
from ehsd.cli.limits import gain_limit_line, gain_limit_record, valve_excess, valve_note
from ehsd.cli.output import console
from ehsd.compute.metrics import LIMITS, OBJECTIVE_LABELS, in_view
from ehsd.config.sections import cost_settings
from ehsd.report.text import fmt, parameters_text, table_number

if TYPE_CHECKING:
    from ehsd.design.physical_tuning import NonlinearTuneResult

__all__ = [
    "constraints_text",
    "discretisation_limits",
    "infeasible_text",
    "parameters_table",
    "print_nonlinear_tuning",
    "print_pareto",
    "print_tuning",
    "record_costs",
    "tuning_record",
]


def constraints_text(result: ehsd.TuneResult) -> str:
    """``overshoot ≤ 0 % (active), velocity reversals ≤ 0 (active)``."""
    parts = []
    for key, value in result.constraints.limits().items():
        metric = LIMITS[key]
        assert metric.limit is not None
        text = f"{metric.label} {metric.limit.sign} {metric.limit.text(value)}"
        parts.append(text + (" (active)" if result.active.get(key) else ""))
    return ", ".join(parts)


def infeasible_text(result: ehsd.TuneResult, robust: int | None) -> str:
    q = result.quality.record()
    cons = result.constraints
    if not q["stable"]:
        best = "the best point found is unstable"
    else:
        figures = {**q, **result.margins}
        attained = []
        for key in cons.limits():
            metric = LIMITS[key]
            assert metric.limit is not None
            value = figures.get(metric.name)
            shown = fmt(value) if metric.limit.integer else fmt(value, 4)
            attained.append(f"{metric.label} {shown}{metric.limit.suffix}")
        best = "the best point has " + ", ".join(attained)
        if robust:
            best += " on the nominal drive"
    over = ""
    if robust:
        share = result.robust["fraction"] if result.robust else 1.0
        over = (
            f" on all {robust} drives within tolerance"
            if share >= 1
            else f" on {fmt(100 * share)} % of {robust} drives within tolerance"
        )
    flags = " / ".join(
        metric.limit.flag for key in cons.limits() if (metric := LIMITS[key]).limit is not None
    )
    return (
        f"no design within the bounds meets {cons.describe()}{over}; {best} "
        f"(widen the ranges or relax {flags})"
    )


def parameters_table(link: ehsd.Link, bounds: Mapping[str, tuple[float, float]]) -> Any:
    """The tuned parameters with their units and search ranges, as a rich table."""
    from rich import box
    from rich.table import Table

    params = Table(title="Tuned parameters", title_justify="left", box=box.SIMPLE_HEAD)
    for header, justify in (("parameter", "left"), ("value", "right"), ("unit", "left")):
        params.add_column(header, justify=justify)  # type: ignore[arg-type]
    params.add_column("search range", justify="left")
    for name, unit in link.UNITS.items():
        value = float(getattr(link, name))
        if name in bounds:
            lo, hi = bounds[name]
            span = f"{fmt(lo, 4)} … {fmt(hi, 4)}"
        else:
            span = "fixed"
        params.add_row(name, fmt(value), unit or "-", span)
    return params


def record_costs(
    cfg: ehsd.Config, result: ehsd.TuneResult
) -> tuple[dict[str, Any], dict[str, Any]] | None:
    """What the tuned and the uncorrected design cost (:mod:`ehsd.compute.costs`), or
    None where the tuned design is unstable."""
    from ehsd.compute.costs import correction_costs

    if not bool(result.quality.stable):
        return None
    opts: dict[str, Any] = {"step": cfg.step, "band": cfg.band, **cost_settings(cfg)}
    return (
        correction_costs(cfg.drive, result.link, **opts).record(),
        correction_costs(cfg.drive, ehsd.NoLink(), **opts).record(),
    )


def tuning_record(cfg: ehsd.Config, result: ehsd.TuneResult) -> dict[str, Any]:
    """What ``ehsd tune --json`` prints: the result, the gain limit and what the tuned and
    the uncorrected design cost (None where the tuned design is unstable)."""
    from ehsd.compute.quality import plain_value

    costs = record_costs(cfg, result)
    return {
        **result.to_dict(),
        **gain_limit_record(cfg.drive, result.link),
        "costs": None
        if costs is None
        else {
            "tuned": {k: plain_value(v) for k, v in costs[0].items()},
            "uncorrected": {k: plain_value(v) for k, v in costs[1].items()},
            "valve": {
                "tuned": valve_excess(cfg, costs[0]),
                "uncorrected": valve_excess(cfg, costs[1]),
            },
        },
    }


def print_tuning(
    cfg: ehsd.Config,
    result: ehsd.TuneResult,
    *,
    seed: int,
    robust: tuple[int, float] | None,
) -> None:
    """Print the tuned design beside the uncorrected drive: its parameters, step figures,
    costs, margins, constraints and where the search ended (``robust``: the drives and the
    quantile of a robust tuning)."""
    from rich import box
    from rich.table import Table

    out = console()
    link = result.link
    out.print(f"link: {link.kind} (tuned {', '.join(result.bounds)}); drive: {cfg.source}")
    if result.sampling is not None:
        out.print(
            f"the link as built: {result.sampling.describe()}; the figures are the sampled "
            "loop's, the margins the continuous link's"
        )
        inertia = type(link).inertia
        if result.sampling.method == "tustin" and inertia and float(getattr(link, inertia)) == 0:
            out.print(
                f"note: with {inertia} = 0 Tustin puts the derivative's pole at z = -1, on the "
                "unit circle (the loop rings at the Nyquist frequency): give the link an "
                f"inertia (--T-in) or --discretisation backward-euler"
            )
    label = OBJECTIVE_LABELS.get(result.objective, result.objective)
    how = "minimised"
    if robust is not None:
        n, quantile = robust
        level = "worst case" if quantile >= 1 else f"{fmt(100 * quantile)} % quantile"
        how = f"{level} over {n} drives within tolerance, minimised"
        share = result.robust["fraction"] if result.robust else 1.0
        if share < 1:
            how += f"; constraints on {fmt(100 * share)} % of them"
    out.print(f"objective: {label}, {how}; value {fmt(result.value)}")
    if result.criterion is None and "criterion" in cfg.raw:
        out.print("note: [criterion] applies only with --objective criterion")
    if result.criterion is not None:
        ts0, itae0 = result.references
        out.print(
            f"criterion: {result.criterion.formula()} "
            f"(ts0 = {fmt(ts0, 4)} s, ITAE0 = {fmt(itae0, 4)} m·s²)"
        )
    out.print(parameters_table(link, result.bounds))
    tuned_rec, base_rec = result.quality.record(), result.baseline.record()
    figures = Table(
        title="Step response: tuned vs uncorrected drive", title_justify="left", box=box.SIMPLE_HEAD
    )
    figures.add_column("figure")
    figures.add_column("tuned", justify="right")
    figures.add_column("uncorrected", justify="right")
    figures.add_column("unit")
    for m in in_view("tune", "step"):
        cells = []
        for rec in (tuned_rec, base_rec):
            stable = bool(rec["stable"])
            cells.append(fmt(rec[m.name]) if stable or m.kind == "name" else "—")
        figures.add_row(m.heading(cfg.band), *cells, m.display_unit)
    out.print(figures)
    if math.isfinite(result.speedup):
        s = result.speedup
        ratio = f"speed-up: {fmt(s, 3)}×" if s >= 1 else f"slow-down: {fmt(1 / s, 3)}× slower"
        out.print(
            f"{ratio} (settling time "
            f"{fmt(base_rec['settling_time'], 4)} s → {fmt(tuned_rec['settling_time'], 4)} s)"
        )
    costs = record_costs(cfg, result)
    if costs is not None:
        from ehsd.compute.costs import COST_UNITS

        tuned_c, base_c = costs
        excess = [valve_excess(cfg, c) for c in (tuned_c, base_c)]
        marks = {
            "valve_peak_current": ("current_exceeds", "I_max"),
            "valve_peak_flow": ("flow_exceeds", "Q_max"),
        }
        cost = Table(title="What it costs", title_justify="left", box=box.SIMPLE_HEAD)
        for head, justify in (("figure", "left"), ("tuned", "right"), ("uncorrected", "right")):
            cost.add_column(head, justify=justify)  # type: ignore[arg-type]
        cost.add_column("unit")
        for m in in_view("rank", "cost"):  # the costs the ranking shows, in its order
            unit, factor = COST_UNITS[m.name]
            name = m.name
            cells = []
            for c, over in zip((tuned_c, base_c), excess, strict=True):
                cell = table_number(c[name] * factor, 3)
                if name in marks and over[marks[name][0]]:
                    cell += f" (> {marks[name][1]})"
                cells.append(cell)
            cost.add_row(m.label, *cells, unit or "-")
        out.print(cost)
        if (line := valve_note(cfg, excess[0], tuned_c)) is not None:
            out.print(line)
    mg = result.margins
    out.print(
        f"margins: phase {fmt(mg['phase_margin_deg'], 4)}° at "
        f"{fmt(mg['gain_crossover'], 4)} rad/s, gain {fmt(mg['gain_margin_db'], 4)} dB at "
        f"{fmt(mg['phase_crossover'], 4)} rad/s"
    )
    out.print(gain_limit_line(cfg.drive, link))
    state = "met" if result.feasible else "NOT met"
    out.print(f"constraints ({state}): {constraints_text(result)}")
    active = result.active
    at_end = [k.removeprefix("bound:") for k, v in active.items() if k.startswith("bound:") and v]
    # a range that ends at 0 for a parameter that cannot be negative ends at physics
    # (the tuner says which parameters sit at an end; this is the lower one, at 0)
    physical = [
        n
        for n in at_end
        if result.bounds[n][0] == 0.0 and 2 * float(getattr(link, n)) < result.bounds[n][1]
    ]
    # at 0 because every value > 0 leaves the sampled loop unstable: the discretisation's limit
    limited = discretisation_limits(cfg, result, physical)
    if at_zero := [n for n in physical if n not in limited]:
        out.print(
            f"at its physical limit: {', '.join(f'{n} = 0' for n in at_zero)} "
            "(it cannot be negative: the optimum asks for none of it)"
        )
    if widen := [n for n in at_end if n not in physical]:
        out.print(
            f"at the end of its search range: {', '.join(widen)} "
            "(the optimum may lie beyond: widen the range)"
        )
    if result.idealised:
        bound = 0.1 * float(cfg.drive.T_min)
        out.print(
            "note: T_in = 0 is the ideal PD link, an idealisation: real devices have "
            f"T_in > 0 (condition (3) of the paper asks T_in ≤ 0.1·T_min = {fmt(bound, 3)} s); "
            "tune with --T-in to include it"
        )
    out.print(
        f"search: {result.evaluations} designs scored in {fmt(result.seconds, 3)} s (seed {seed})"
    )


def discretisation_limits(cfg: ehsd.Config, result: ehsd.TuneResult, names: list[str]) -> list[str]:
    """Those of ``names`` (at 0, the bottom of their range) that no value > 0 can take on the
    sampled loop, each said in a line (:func:`ehsd.cli.digital.discretisation_limited`)."""
    if result.sampling is None or not names:
        return []
    from ehsd.cli.digital import discretisation_limited, discretisation_text

    link, sampling = result.link, result.sampling
    limited = discretisation_limited(cfg.drive, link, sampling, names, result.bounds)
    if limited:
        console().print(discretisation_text(link, sampling, limited, result.bounds))
    return limited


def print_nonlinear_tuning(cfg: ehsd.Config, result: NonlinearTuneResult, seed: int) -> None:
    """Print the tuning on the physical drive: its nonlinear figures beside the uncorrected
    drive's and at the small step, the speed-up and the small-signal margins."""
    from rich import box
    from rich.table import Table

    out = console()
    link = result.link
    out.print(
        f"link: {link.kind} (tuned {', '.join(result.bounds)}) on the physical drive; "
        f"drive: {cfg.source}"
    )
    out.print(
        "objective: settling time of the nonlinear response at the configured step "
        f"({fmt(result.step, 4)} V), minimised; constraints also at {fmt(result.small_step, 4)} V"
    )
    out.print(parameters_table(link, result.bounds))
    table = Table(
        title="Nonlinear step response: tuned vs uncorrected drive",
        title_justify="left",
        box=box.SIMPLE_HEAD,
    )
    for header, justify in (
        ("figure", "left"),
        ("tuned", "right"),
        ("uncorrected", "right"),
        ("tuned, small step", "right"),
        ("unit", "left"),
    ):
        table.add_column(header, justify=justify)  # type: ignore[arg-type]
    rows = (
        ("settling time", "settling_time", 1.0, "s"),
        ("overshoot", "overshoot", 1.0, "%"),
        ("back travel", "back_travel", 1e6, "µm"),
        ("peak current asked for", "peak_command", 1.0, "A"),
        ("time beyond I_max", "saturated_time", 1.0, "s"),
        ("peak velocity", "peak_velocity", 1e3, "mm/s"),
    )
    figs = (result.figures.item(), result.baseline.item(), result.small.item())
    for label, key, scale, unit in rows:
        table.add_row(label, *(fmt(float(f[key]) * scale, 4) for f in figs), unit)
    out.print(table)
    phys, lin = result.speedup, result.linear_speedup
    out.print(
        f"on the physical drive the link buys {phys:.2f}× at the configured step "
        f"(the linear model promises {lin:.2f}× for the same design)"
    )
    if not result.baseline_feasible:
        b = result.baseline_small.item()
        out.print(
            "the uncorrected drive does not meet the step constraints itself "
            f"(at the small step: overshoot {fmt(float(b['overshoot']), 3)} %, back travel "
            f"{fmt(1e6 * float(b['back_travel']), 3)} µm): the link is what makes it meet them"
        )
    mg = result.margins
    out.print(
        f"small-signal margins: phase {fmt(mg['phase_margin_deg'], 4)}°, "
        f"gain {fmt(mg['gain_margin_db'], 4)} dB"
    )
    out.print(gain_limit_line(cfg.drive, link) + " (of the linear model)")
    state = "met" if result.feasible else "NOT met"
    out.print(f"constraints ({state}) at both steps: {result.constraints.describe()}")
    out.print(
        f"search: {result.evaluations} nonlinear responses in {fmt(result.seconds, 3)} s "
        f"(seed {seed})"
    )


def print_pareto(
    cfg: ehsd.Config, kind: str, others: str, front: ehsd.ParetoFront, path: Path
) -> None:
    """Print the fastest design at each allowed overshoot of ``front`` (written to
    ``path``); ``others`` describes the constraints besides the overshoot."""
    from rich import box
    from rich.table import Table

    out = console()
    out.print(
        f"link: {kind}; drive: {cfg.source}; {others} "
        "(one more above 0 % overshoot: the overshoot itself)"
    )
    table = Table(
        title="Fastest design at each allowed overshoot", title_justify="left", box=box.SIMPLE_HEAD
    )
    for header in ("allowed [%]", "overshoot [%]", "settling time [s]", "speed-up", "reversals"):
        table.add_column(header, justify="right")
    table.add_column("parameters")
    for row, point in zip(front.rows(), front.points, strict=True):
        params = parameters_text(point.link)
        if not row["feasible"]:
            table.add_row(fmt(row["max_overshoot"]), "—", "infeasible", "—", "—", params)
            continue
        table.add_row(
            fmt(row["max_overshoot"]),
            fmt(row["overshoot_percent"], 4),
            fmt(row["settling_time"], 4),
            fmt(row["speedup"], 3) + "×",
            str(row["velocity_reversals"]),
            params,
        )
    out.print(table)
    out.print(f"wrote {path}/pareto.png, pareto.svg, pareto.csv, cloud.csv, pareto.json")
