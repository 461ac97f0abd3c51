"""``ehsd tune``: the fastest link that meets the constraints of machining, and with
``--pareto`` the front of settling time against allowed overshoot."""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

import ehsd
from ehsd.cli.app import command
from ehsd.cli.limits import gain_limit_line, gain_limit_record, valve_excess, valve_note
from ehsd.cli.messages import EXIT_INFEASIBLE, fail
from ehsd.cli.options import (
    ConfigArg,
    DelayOpt,
    DiscretisationOpt,
    ForceOpt,
    JsonOpt,
    ObjectiveOpt,
    QuietOpt,
    ReversalOpt,
    SampleTimeOpt,
    SchedulerOpt,
    SeedOpt,
    WorkersOpt,
    cluster_spec,
    configure,
    with_limits,
)
from ehsd.cli.output import console, print_json, progress_bar, spinner
from ehsd.compute.cluster import runner
from ehsd.compute.metrics import DEFAULT_OBJECTIVE, LIMITS, OBJECTIVE_LABELS, in_view
from ehsd.config import requests
from ehsd.config.sections import cost_settings, criterion, tune_settings
from ehsd.errors import ConfigError
from ehsd.report.text import fmt, parameters_text, table_number

if TYPE_CHECKING:
    from ehsd.design.physical_tuning import NonlinearTuneResult

__all__ = ["tune"]

_EXAMPLES = """Examples:

\b
  ehsd tune                               # real PD: fastest with no overshoot, no reversal
  ehsd tune --max-overshoot 2 --max-reversals 5
  ehsd tune --T-in "0.1 ms" --json        # a real device's inertia, held fixed
  ehsd tune --k-range 1:10 --T-range 0:100ms --objective itae
  ehsd tune --link lead-lag --range k=1:20 --range T_1=0:0.2 --range T_2=1ms:20ms
  ehsd tune drive.toml --robust 256 --quantile 0.95   # over the [tolerances] drives
  ehsd tune drive.toml --robust 256 --fraction 0.99   # constraints on 99 % of them
  ehsd tune drive.toml --robust 4096 --quantile 0.95 --workers 4   # on 4 local workers
  ehsd tune --min-phase-margin 60 --min-gain-margin "10 dB"
  ehsd tune drive.toml --objective criterion --max-overshoot 5 --max-reversals 2
  ehsd tune --pareto -o front --force      # settling time against allowed overshoot
  ehsd tune examples/paper-physical.toml --nonlinear   # on the physical (nonlinear) drive
"""


def constraints_text(result: ehsd.TuneResult) -> str:
    """``overshoot ≤ 0 % (active), velocity reversals ≤ 0 (active)``."""
    parts = []
    for key, value in result.constraints.limits().items():
        metric = LIMITS[key]
        assert metric.limit is not None
        text = f"{metric.label} {metric.limit.sign} {metric.limit.text(value)}"
        parts.append(text + (" (active)" if result.active.get(key) else ""))
    return ", ".join(parts)


def _infeasible(result: ehsd.TuneResult, robust: int | None) -> str:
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


def _parameters_table(link: ehsd.Link, bounds: Mapping[str, tuple[float, float]]) -> Any:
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


def _print(
    cfg: ehsd.Config,
    result: ehsd.TuneResult,
    *,
    seed: int,
    robust: tuple[int, float] | None,
) -> None:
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
    out.print(_parameters_table(link, result.bounds))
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
    limited = _discretisation_limits(cfg, result, physical)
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


def _discretisation_limits(
    cfg: ehsd.Config, result: ehsd.TuneResult, names: list[str]
) -> list[str]:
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


def _print_nonlinear(cfg: ehsd.Config, result: NonlinearTuneResult, seed: int) -> None:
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
    out.print(_parameters_table(link, result.bounds))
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


def _pareto(
    cfg: ehsd.Config,
    kind: str,
    constraints: ehsd.Constraints,
    space: tuple[dict[str, tuple[float, float]], dict[str, float]],
    seed: int,
    levels: str | None,
    target: Path,
    quiet: bool,
    json_out: bool,
) -> None:
    points = requests.levels(levels) if levels is not None else ehsd.PARETO_LEVELS
    bounds, fixed = space
    with progress_bar(not quiet and sys.stderr.isatty(), "Pareto front") as bar:
        front = ehsd.pareto(
            cfg.drive,
            kind,
            levels=points,
            constraints=constraints,
            bounds=bounds,
            fixed=fixed,
            seed=seed,
            step=cfg.step,
            band=cfg.band,
            reversal_tol=cfg.reversal_tol,
            progress=bar,
        )
    from ehsd.report.tuning import write_pareto

    path = write_pareto(front, target, force=True)
    others = constraints.describe(without=("max_overshoot",))
    none_feasible = not any(p.feasible for p in front.points)
    if json_out:
        print_json({**front.to_dict(), "directory": str(path)})
    elif not quiet or none_feasible:
        _print_pareto(cfg, kind, others, front, path)
    if none_feasible:
        fail(
            f"no design within the bounds meets the constraints at any level ({others}); "
            f"the front is in {path} (widen the ranges or relax the constraints)",
            EXIT_INFEASIBLE,
        )
        raise typer.Exit(EXIT_INFEASIBLE)


def _print_pareto(
    cfg: ehsd.Config, kind: str, others: str, front: ehsd.ParetoFront, path: Path
) -> None:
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


@command("tune", epilog=_EXAMPLES)
@with_limits
def tune(
    config: ConfigArg = None,
    link: Annotated[
        str | None,
        typer.Option(
            "--link",
            metavar="TYPE",
            help="Link type to tune (default: [tune] link, else the configured link's type).",
        ),
    ] = None,
    objective: ObjectiveOpt = None,
    limits: Mapping[str, str | None] | None = None,
    reversal_tol: ReversalOpt = None,
    T_in: Annotated[
        str | None,
        typer.Option(
            "--T-in",
            metavar="T_IN",
            help="Inertia T_in of the real PD link [s], held fixed (default: the configured).",
        ),
    ] = None,
    k_range: Annotated[
        str | None,
        typer.Option("--k-range", metavar="LO:HI", help="Search range of k [-]."),
    ] = None,
    T_range: Annotated[
        str | None,
        typer.Option(
            "--T-range", metavar="LO:HI", help=f"Search range of T [s]: {requests.RANGE_HELP}."
        ),
    ] = None,
    ranges: Annotated[
        list[str] | None,
        typer.Option(
            "--range",
            metavar="NAME=LO:HI",
            help="Search range of any link parameter, in its unit (repeatable).",
        ),
    ] = None,
    seed: SeedOpt = None,
    robust: Annotated[
        int | None,
        typer.Option(
            "--robust",
            metavar="N",
            min=1,
            help="Tune over N Monte Carlo drives of the config's [tolerances].",
        ),
    ] = None,
    quantile: Annotated[
        float,
        typer.Option(
            "--quantile",
            metavar="Q",
            help="With --robust: quantile of the objective minimised (1: worst case).",
        ),
    ] = 1.0,
    fraction: Annotated[
        float,
        typer.Option(
            "--fraction",
            metavar="F",
            help="With --robust: fraction of the drives on which the constraints must hold "
            "(1: every one).",
        ),
    ] = 1.0,
    pareto: Annotated[
        bool,
        typer.Option(
            "--pareto",
            help="The front of settling time against allowed overshoot, written to DIR.",
        ),
    ] = False,
    levels: Annotated[
        str | None,
        typer.Option(
            "--levels",
            metavar="P,P,…",
            help="With --pareto: allowed overshoot of each point [%] "
            "(default 0,0.5,1,2,3,5,7.5,10,15,20).",
        ),
    ] = None,
    output: Annotated[
        str | None,
        typer.Option(
            "--output",
            "-o",
            metavar="DIR",
            help="With --pareto: directory of pareto.png/.svg/.csv/.json "
            "(default ehsd-pareto), created or replaced as a whole.",
        ),
    ] = None,
    force: ForceOpt = False,
    nonlinear: Annotated[
        bool,
        typer.Option(
            "--nonlinear",
            help="Tune on the physical drive's nonlinear response (needs physical sections): "
            "its settling time at the step, the constraints at the step and at 1e-2 of it.",
        ),
    ] = False,
    sample_time: SampleTimeOpt = None,
    discretisation: DiscretisationOpt = None,
    delay: DelayOpt = None,
    scheduler: SchedulerOpt = None,
    workers: WorkersOpt = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Tune the correcting link: the fastest design that meets the constraints.

    Minimises the objective (settling time by default) of the exact step response over
    the link's parameters, with no overshoot and no velocity reversal by default (what
    machining asks), by a global search and a local polish.  Every parameter without a
    range (--k-range, --T-range, --range NAME=LO:HI or [tune.bounds]) takes its kind's
    default: searched over bounds scaled to the drive's stable region, or held (the real
    PD link's T_in at --T-in or the configured value, a PID's filter T_f at T_min/10) —
    the same search as ehsd.tune() in Python.  Prints the tuned parameters and their
    figures next to the uncorrected drive's, and the margins.  When no design in the
    ranges meets the constraints, the best point found is printed and the exit status
    is 3.  The [tune] section of CONFIG sets defaults for these flags, [criterion] the
    weights of --objective criterion.  With --pareto the fastest design is tuned at each
    allowed overshoot and the front is written to DIR.  With --nonlinear (a config with
    physical sections) the objective is the nonlinear settling time at the configured step
    and the constraints hold on the nonlinear response there and at a small step.  With
    --sample-time (or [link] sample_time) the link is tuned as a digital controller: every
    candidate's figures are those of the sampled-data loop (a series kind).  With --robust,
    --scheduler ADDR or --workers N (or [compute]) score the large populations on a Dask
    cluster, with the same result as in process; without --robust the flags are refused
    and [compute] is not used (a nominal population is too small to pay for a cluster).
    """
    requests.check_samples("--robust", robust or 0, tuning=True)
    if robust is None:
        for given, flag in ((scheduler, "--scheduler"), (workers, "--workers")):
            if given is not None:
                raise ConfigError(f"{flag} applies only with --robust N")
    if nonlinear:
        for given, flag in (
            (pareto or None, "--pareto"),
            (robust, "--robust"),
            (objective if objective not in (None, DEFAULT_OBJECTIVE) else None, "--objective"),
        ):
            if given is not None:
                raise ConfigError(f"--nonlinear and {flag} cannot be combined")
    flags = dict(limits or {})
    if not pareto:
        for given, flag in ((levels, "--levels"), (output, "--output"), (force or None, "--force")):
            if given is not None:
                raise ConfigError(f"{flag} applies only with --pareto")
    target = None
    if pareto:
        if robust is not None:
            raise ConfigError("--pareto and --robust cannot be combined")
        if flags.get("max_overshoot") is not None:
            raise ConfigError(
                f"--max-overshoot = {flags['max_overshoot']!r}: the Pareto front's axis is the "
                "overshoot; give its points with --levels"
            )
        from ehsd.report.files import check_output_directory
        from ehsd.report.tuning import PARETO_DIRECTORY  # the front's writer: only with it

        target = check_output_directory(
            output if output is not None else PARETO_DIRECTORY,
            force=force,
            what="the Pareto front",
        )
    cfg = configure(config, reversal_tol=reversal_tol)
    settings = tune_settings(cfg)
    tunable = [k for k, cls in ehsd.LINK_TYPES.items() if cls.UNITS]
    kind = (
        requests.choice("--link", link, tunable)
        if link is not None
        else settings.get("link", cfg.link.kind)
    )
    if kind not in tunable:
        raise ConfigError(
            f"link type {kind} has no parameters to tune; give --link {' or '.join(tunable[:2])}"
        )
    goal = requests.objective(settings, objective)
    if pareto and objective is not None and goal != DEFAULT_OBJECTIVE:
        raise ConfigError(
            f"--objective = {goal!r}: the Pareto front is of the settling time (omit it)"
        )
    constraints = requests.constraints(settings, flags)
    weights = criterion(cfg)  # checked even when another objective leaves it unused
    chosen_seed = seed if seed is not None else settings.get("seed", 0)
    for name, share in (("--quantile", quantile), ("--fraction", fraction)):
        if not (math.isfinite(share) and 0 < share <= 1):
            raise ConfigError(f"{name} = {share:g}: expected a fraction in (0, 1]")
    tolerances = None
    if robust is not None:
        tolerances = requests.need_tolerances(cfg, "--robust")
    elif quantile != 1.0:
        raise ConfigError("--quantile applies only with --robust N")
    elif fraction != 1.0:
        raise ConfigError("--fraction applies only with --robust N")
    flag_bounds = requests.range_flags(kind, k_range, T_range, ranges or [])
    space = requests.search(cfg, settings, kind, T_in, flag_bounds)
    digital = requests.sampling(cfg, sample_time, discretisation, delay)
    if digital is not None and (nonlinear or pareto):
        raise ConfigError(
            f"--sample-time and {'--nonlinear' if nonlinear else '--pareto'} cannot be combined"
        )
    if pareto:
        assert target is not None
        _pareto(cfg, kind, constraints, space, chosen_seed, levels, target, quiet, json_out)
        return
    bounds, fixed = space
    if nonlinear:
        _tune_nonlinear(cfg, kind, constraints, bounds, fixed, chosen_seed, quiet, json_out)
        return
    extra: dict[str, Any] = {"robust_samples": robust} if robust is not None else {}
    spec = cluster_spec(cfg, scheduler, workers) if robust is not None else None
    where = "" if spec is None else f" on {spec.describe()}"
    with (
        runner(spec, quiet=quiet) as place,
        spinner(not quiet and sys.stderr.isatty(), f"tuning{where}…"),
    ):
        result = ehsd.tune(
            cfg.drive,
            kind,
            objective=goal,
            constraints=constraints,
            criterion=weights if goal == "criterion" else None,
            bounds=bounds,
            fixed=fixed,
            seed=chosen_seed,
            step=cfg.step,
            band=cfg.band,
            reversal_tol=cfg.reversal_tol,
            robust=tolerances,
            robust_quantile=quantile,
            robust_fraction=fraction,
            sampling=digital,
            runner=place,
            **extra,
        )
    if json_out:
        from ehsd.compute.quality import plain_value

        costs = record_costs(cfg, result)
        print_json(
            {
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
        )
    elif not quiet or not result.feasible:
        _print(
            cfg,
            result,
            seed=chosen_seed,
            robust=(robust, quantile) if robust is not None else None,
        )
    if not result.feasible:
        fail(_infeasible(result, robust), EXIT_INFEASIBLE)
        raise typer.Exit(EXIT_INFEASIBLE)


def _tune_nonlinear(
    cfg: ehsd.Config,
    kind: str,
    constraints: ehsd.Constraints,
    bounds: dict[str, tuple[float, float]],
    fixed: dict[str, float],
    seed: int,
    quiet: bool,
    json_out: bool,
) -> None:
    from ehsd.design.physical_tuning import tune_nonlinear

    physical = requests.need_physical(cfg)
    with spinner(not quiet and sys.stderr.isatty(), "tuning on the physical drive…"):
        result = tune_nonlinear(
            physical,
            kind,
            constraints=constraints,
            bounds=bounds,
            fixed=fixed,
            seed=seed,
            step=cfg.step,
            band=cfg.band,
            reversal_tol=cfg.reversal_tol,
        )
    if json_out:
        print_json({**result.to_dict(), **gain_limit_record(cfg.drive, result.link)})
    elif not quiet or not result.feasible:
        _print_nonlinear(cfg, result, seed)
    if not result.feasible:
        fail(
            f"no design within the bounds meets {constraints.describe()} on the physical "
            "drive at both steps (widen the ranges or relax the constraints)",
            EXIT_INFEASIBLE,
        )
        raise typer.Exit(EXIT_INFEASIBLE)
