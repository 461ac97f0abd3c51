"""``ehsd choose``: tune every kind of correction under the same constraints, then rank."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any

import typer

import ehsd
from ehsd.cli.app import command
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
from ehsd.cli.output import console, note, paragraph, print_json, stage_bar
from ehsd.compute.cluster import runner
from ehsd.compute.metrics import OBJECTIVE_LABELS
from ehsd.config import requests
from ehsd.config.sections import cost_settings, criterion, tolerances, tune_settings
from ehsd.errors import ConfigError
from ehsd.model.links import LINK_TYPES  # the kinds of ehsd.KINDS, in their order
from ehsd.report.files import check_output_directory
from ehsd.report.text import fmt, parameters_text
from ehsd.report.tuning import CHOICE_DIRECTORY, write_choice

__all__ = ["choose"]

_EXAMPLES = """Examples:

\b
  ehsd choose                             # every kind on the built-in paper drive
  ehsd choose drive.toml -o choice --force --quiet
  ehsd choose --kinds real-pd,lead-lag,acceleration-fb --max-overshoot 1 --max-reversals 1
  ehsd choose drive.toml --samples 1000   # robust columns over the [tolerances]
  ehsd choose --objective criterion --min-phase-margin 60 --json
  ehsd choose examples/paper-physical.toml --nonlinear   # ranked on the physical drive
  ehsd choose --sample-time "100 us" --max-noise-gain 50  # digital links, quiet ones
"""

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


def _ranking(choice: ehsd.Choice, *, parameters: bool) -> Any:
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
            row.append(_parameters(c))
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


def _costs(choice: ehsd.Choice) -> Any:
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


def _parameters(candidate: ehsd.Candidate) -> str:
    text = parameters_text(candidate.link) or "—"
    return text + (" (ideal)" if candidate.idealised else "")


def _print(cfg: ehsd.Config, choice: ehsd.Choice, path: Path) -> None:
    from rich.measure import Measurement

    out = console()
    label = OBJECTIVE_LABELS.get(choice.objective, choice.objective)
    paragraph(f"drive: {cfg.source}; objective: {label}; {choice.constraints.describe()}")
    if choice.criterion is not None:
        paragraph(f"criterion: {choice.criterion.formula()}")
    table = _ranking(choice, parameters=True)
    # the parameters in their column if the table fits the terminal, else listed below it
    unwrapped = out.options.update_width(10_000)
    fits = Measurement.get(out, unwrapped, table).maximum <= out.width
    out.print(table if fits else _ranking(choice, parameters=False))
    if not fits:
        for i, c in enumerate(choice.ranking, start=1):
            paragraph(f"{i} {c.kind}: {_parameters(c)}")
    if any(not c.feasible for c in choice.ranking):
        out.print("✗: does not meet the constraints within its bounds")
    out.print(_costs(choice))
    for kind, why in choice.skipped.items():
        paragraph(f"not compared: {kind} ({why})")
    paragraph(choice.recommendation())
    paragraph(f"wrote {path}/report.html, transients.png/.svg/.csv, ranking.csv, choice.json")


@command("choose", epilog=_EXAMPLES)
@with_limits
def choose(
    config: ConfigArg = None,
    kinds: Annotated[
        str | None,
        typer.Option(
            "--kinds",
            metavar="K,K,…",
            help=f"Kinds compared (default all: {','.join(LINK_TYPES)}).",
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
            help="Inertia of the real PD link [s] (default T_min/10, condition (3)).",
        ),
    ] = None,
    samples: Annotated[
        int | None,
        typer.Option(
            "--samples",
            metavar="N",
            min=1,
            help="Monte Carlo drives of the robust columns (needs [tolerances]; default 256).",
        ),
    ] = None,
    robust: Annotated[
        bool,
        typer.Option("--robust", help="Tune each kind over the drives (worst case; slower)."),
    ] = False,
    ramp: Annotated[
        str | None,
        typer.Option(
            "--ramp",
            metavar="RATE",
            help="Ramp of the following-error column [V/s] (default: [input] ramp, else 1).",
        ),
    ] = None,
    ramp_rate: Annotated[
        str | None, typer.Option("--ramp-rate", metavar="RATE", hidden=True)
    ] = None,
    seed: SeedOpt = None,
    output: Annotated[
        str,
        typer.Option(
            "--output",
            "-o",
            metavar="DIR",
            help="Directory of report.html, the figure and the data, created or replaced "
            "as a whole.",
        ),
    ] = CHOICE_DIRECTORY,
    force: ForceOpt = False,
    nonlinear: Annotated[
        bool,
        typer.Option(
            "--nonlinear",
            help="Tune and rank on the physical drive's nonlinear response (needs physical "
            "sections); writes DIR/choice.json and DIR/ranking.csv.",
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
    """Choose the correcting link: tune every kind of correction, then rank them.

    Each registered kind (the uncorrected drive, ideal PD, real PD with a realisable
    inertia, lead-lag, lag, PID, acceleration feedback and velocity feedback) is tuned
    under the same objective and constraints as `ehsd tune` (defaults from [tune] and
    [criterion]), over its default bounds scaled to the drive's stable region, as it
    would be built — the same as ehsd.choose() in Python.  Prints the ranking with every
    figure, the stability margins and the steady following error of a ramp, and a
    recommendation computed from the numbers.  With [tolerances] in CONFIG each tuned
    design is also checked over N drives (worst case, violating fraction); --robust tunes
    over them.  Writes DIR/report.html, DIR/transients.png/.svg/.csv (the best transient
    of each kind), DIR/ranking.csv and DIR/choice.json at once.  When no kind meets the
    constraints the files are still written and the exit status is 3.  With --nonlinear
    each kind is tuned as `ehsd tune --nonlinear` does (the nonlinear settling time at the
    step, the constraints there and at 1e-2 of it, small-signal margins of 30° and 6 dB
    unless given) and ranked by its settling time on the physical drive.  With --scheduler
    ADDR or --workers N (or [compute]) each kind is tuned as a task on a Dask cluster, with
    the same ranking and numbers as in process (not with --nonlinear).
    """
    requests.check_samples("--samples", samples or 0, tuning=robust)
    target = check_output_directory(output, force=force, what="the choice")
    if ramp_rate is not None and ramp is not None:  # --ramp-rate: the name before --ramp
        raise ConfigError("--ramp-rate is the old name of --ramp; give only --ramp")
    cfg = configure(
        config, reversal_tol=reversal_tol, ramp=ramp if ramp_rate is None else ramp_rate
    )
    if ramp_rate is not None:
        note("--ramp-rate is deprecated; it is now --ramp, as in 'ehsd simulate'", quiet)
    settings = tune_settings(cfg)
    chosen = requests.kinds(kinds) if kinds is not None else ehsd.KINDS
    goal = requests.objective(settings, objective)
    constraints = requests.constraints(settings, dict(limits or {}))
    weights = criterion(cfg)  # checked even when another objective leaves it unused
    # the real PD's inertia: --T-in, else [tune] T_in (when [tune] is of a real PD), else
    # the kind's realisable default (T_min/10)
    t_in = requests.inertia(T_in) if T_in is not None else settings.get("T_in")
    scatter = tolerances(cfg)
    if scatter is None and (samples is not None or robust):
        requests.need_tolerances(cfg, "--robust" if robust else "--samples")
    chosen_seed = seed if seed is not None else settings.get("seed", 0)
    digital = requests.sampling(cfg, sample_time, discretisation, delay)
    if digital is not None and nonlinear:
        raise ConfigError("--sample-time and --nonlinear cannot be combined")
    if nonlinear:
        for given, flag in (
            (samples, "--samples"),
            (robust or None, "--robust"),
            (scheduler, "--scheduler"),
            (workers, "--workers"),
        ):
            if given is not None:
                raise ConfigError(f"--nonlinear and {flag} cannot be combined")
        if objective is not None and goal != "settling_time":
            raise ConfigError(
                f"--objective = {goal!r}: --nonlinear minimises the settling time (omit it)"
            )
        from ehsd.compute.nonlinear import NONLINEAR_KINDS

        if kinds is None:  # every kind the nonlinear model has
            chosen = NONLINEAR_KINDS
        _choose_nonlinear(cfg, chosen, constraints, t_in, chosen_seed, target, quiet, json_out)
        return
    extra: dict[str, Any] = {"robust_samples": samples} if samples is not None else {}
    extra.update(cost_settings(cfg))  # load_step, noise_bandwidth
    spec = cluster_spec(cfg, scheduler, workers)
    start = "choose" if spec is None else f"choose on {spec.describe()}"
    with stage_bar(not quiet and sys.stderr.isatty(), start) as bar:

        def stage(kind: str, done: int, total: int) -> None:
            if bar is not None:
                bar(f"tuning {kind}", done, total + 1)

        with runner(spec, quiet=quiet) as place:
            result = ehsd.choose(
                cfg.drive,
                kinds=chosen,
                objective=goal,
                constraints=constraints,
                criterion=weights if goal == "criterion" else None,
                tolerances=scatter,
                robust_tune=robust,
                T_in=t_in,
                ramp_rate=1.0 if cfg.ramp is None else cfg.ramp,
                seed=chosen_seed,
                step=cfg.step,
                band=cfg.band,
                reversal_tol=cfg.reversal_tol,
                progress=stage,
                rated=(
                    (float(cfg.physical.I_max), float(cfg.physical.Q_max))
                    if cfg.physical is not None
                    else None
                ),
                sampling=digital,
                runner=place,
                **extra,
            )
        if bar is not None:
            bar("writing", len(chosen), len(chosen) + 1)
        path = write_choice(result, target, force=True, mass_assumed=cfg.mass_assumed)
    if json_out:
        print_json({**result.to_dict(), "directory": str(path)})
    elif not quiet or not result.best.feasible:
        _print(cfg, result, path)
    if not result.best.feasible:
        fail(
            f"no kind of correction meets {constraints.describe()} within its bounds; "
            f"the ranking is in {path} (relax the constraints)",
            EXIT_INFEASIBLE,
        )
        raise typer.Exit(EXIT_INFEASIBLE)


def _choose_nonlinear(
    cfg: ehsd.Config,
    kinds: tuple[str, ...],
    constraints: ehsd.Constraints,
    t_in: float | None,
    seed: int,
    target: Path,
    quiet: bool,
    json_out: bool,
) -> None:
    from rich import box
    from rich.table import Table

    from ehsd.design.physical_choice import choose_nonlinear
    from ehsd.report.data import csv_text, json_text
    from ehsd.report.files import write_directory

    physical = requests.need_physical(cfg)
    with stage_bar(not quiet and sys.stderr.isatty(), "choose") as bar:

        def stage(kind: str, done: int, total: int) -> None:
            if bar is not None:
                bar(f"tuning {kind} on the physical drive", done, total + 1)

        result = choose_nonlinear(
            physical,
            kinds=kinds,
            constraints=constraints,
            T_in=t_in,
            seed=seed,
            step=cfg.step,
            band=cfg.band,
            reversal_tol=cfg.reversal_tol,
            progress=stage,
        )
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
        path = write_directory(
            target,
            {"choice.json": json_text(result.to_dict()), "ranking.csv": ranking_csv},
            what="the choice",
        )
    if json_out:
        print_json({**result.to_dict(), "directory": str(path)})
    elif not quiet or not result.best.feasible:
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
        for i, c in enumerate(rows, 1):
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
    if not result.best.feasible:
        fail(
            f"no kind of correction meets {result.constraints.describe()} on the physical "
            f"drive; the ranking is in {path} (relax the constraints)",
            EXIT_INFEASIBLE,
        )
        raise typer.Exit(EXIT_INFEASIBLE)
