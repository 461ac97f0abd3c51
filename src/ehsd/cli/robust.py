"""``ehsd check-robust``: the configured design over the drives within tolerance."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import Annotated, Any

import typer

import ehsd
from ehsd.cli import options as opt
from ehsd.cli.app import command
from ehsd.cli.output import console, note, print_json, progress_bar
from ehsd.compute.cluster import runner
from ehsd.compute.metrics import LIMITS, METRIC
from ehsd.compute.reversal import tolerance_text
from ehsd.config import requests
from ehsd.config.document import Config
from ehsd.config.sections import tolerances as read_tolerances
from ehsd.config.sections import tune_settings
from ehsd.design.robust import NONLINEAR_FIGURES, PERCENTILES
from ehsd.errors import ConfigError
from ehsd.model.physical import PhysicalDrive
from ehsd.report.files import check_output_path
from ehsd.report.text import fmt, link_label

__all__ = ["check_robust"]

#: CONFIG of check-robust: required, since the paper's drive has no tolerances.
RequiredConfigArg = Annotated[
    str,
    typer.Argument(
        metavar="CONFIG",
        help="TOML configuration file with the drive's [tolerances] (required: the paper "
        "gives none), e.g. T_c = '±20 %'; with --nonlinear its physical sections and their "
        "tolerances, e.g. m = '±10 %'.",
        show_default=False,
    ),
]

_NONLINEAR_HELP = (
    "Check the design on the physical drive (current limit, spool stop, orifices, chambers, "
    "friction), its [tolerances] naming the physical parameters (m, beta_e, Q_N, b, ...); "
    "needs the physical sections in CONFIG."
)
_T_END_HELP = (
    "With --nonlinear: the simulated span [s], e.g. '20 s' (default: each drive's slew at "
    "Q_max/A and its loop's settling)."
)
_PLOT_HELP = "Write histograms of the figures as .png or .svg."

_EXAMPLES = """Examples:

\b
  ehsd check-robust drive.toml            # the configured link under [tolerances]
  ehsd check-robust drive.toml --samples 100000 --k 5.3 --T "50 ms"
  ehsd check-robust drive.toml --max-overshoot 2 --json
  ehsd check-robust drive.toml --samples 2000 --min-phase-margin 60 --min-gain-margin 6
  ehsd check-robust drive.toml --plot robust.png --quiet
  ehsd check-robust drive.toml --samples 10000000 --workers 2     # a local Dask cluster
  ehsd check-robust drive.toml --samples 10000000 --scheduler tcp://10.0.0.5:8786
  ehsd check-robust examples/paper-physical-tolerances.toml --nonlinear --samples 2000
  ehsd check-robust examples/paper-physical-tolerances.toml --nonlinear --samples 100000 \\
      --workers 2 --plot robust.png
"""


def _print(
    cfg: ehsd.Config,
    check: ehsd.RobustCheck,
    tolerances: ehsd.Tolerances,
    constraints: ehsd.Constraints,
) -> None:
    out = console()
    out.print(f"link: {link_label(cfg.link)}; drive: {cfg.source}")
    rows = [
        (METRIC[n].heading(cfg.band), METRIC[n].display_unit, values)
        for n, values in check.percentiles.items()
    ]
    _print_percentiles(check, tolerances, "stable", rows)
    v = check.violations
    out.print(f"stable: {fmt(100 * check.stable_fraction, 4)} % of the drives")
    parts = []
    for key, value in constraints.limits().items():
        metric = LIMITS[key]
        assert metric.limit is not None
        parts.append(
            f"{metric.label} {metric.limit.broken} {metric.limit.text(value)}: "
            f"{fmt(100 * v[key], 4)} %"
        )
    out.print(f"violating: {'; '.join(parts)} (unstable drives count as violating)")


def _print_percentiles(
    check: ehsd.RobustCheck,
    tolerances: ehsd.Tolerances,
    over: str,
    rows: list[tuple[str, str, list[float]]],
) -> None:
    """The tolerances' line and the table of percentiles (heading, unit, values) over the
    ``over`` drives."""
    from rich import box
    from rich.table import Table

    out = console()
    scatter = ", ".join(f"{n} ±{fmt(100 * w, 4)} %" for n, w in tolerances.relative.items())
    out.print(f"tolerances ({tolerances.distribution}): {scatter}; {check.samples} drives")
    table = Table(
        title=f"Percentiles over the {over} drives", title_justify="left", box=box.SIMPLE_HEAD
    )
    table.add_column("figure")
    table.add_column("unit")
    for level in PERCENTILES:
        table.add_column(f"p{level:g}", justify="right")
    for heading, unit, values in rows:
        table.add_row(heading, unit, *(fmt(v, 4) for v in values))
    out.print(table)


def _print_nonlinear(
    cfg: Config,
    check: ehsd.RobustCheck,
    tolerances: ehsd.Tolerances,
    constraints: ehsd.Constraints,
    *,
    limit_current: bool,
) -> None:

    physical = cfg.physical
    assert physical is not None
    out = console()
    out.print(f"link: {link_label(cfg.link)}; drive: {cfg.source} (physical, nonlinear model)")
    limit = f"±{fmt(float(physical.I_max))} A" if limit_current else "lifted"
    out.print(
        f"input: step ΔU = {fmt(cfg.step)} V (Δy = {fmt(cfg.step / float(physical.k_fb))} m); "
        f"band ±{fmt(100 * cfg.band)} %; current limit {limit}"
    )
    rows = []
    for name, values in check.percentiles.items():
        shown = NONLINEAR_FIGURES[name]
        rows.append((shown.heading(cfg.band), shown.unit, [shown.scale * v for v in values]))
    _print_percentiles(check, tolerances, "settled", rows)
    events = check.events
    out.print(
        f"settled: {fmt(100 * check.stable_fraction, 4)} % of the drives; a chamber "
        f"cavitated on {fmt(100 * events['cavitation'], 4)} %, the integration failed on "
        f"{fmt(100 * events['failed'], 4)} %"
    )
    v = check.violations
    parts = []
    for key, value in constraints.limits().items():
        metric = LIMITS[key]
        assert metric.limit is not None
        if key == "max_reversals":  # the rule as the nonlinear figures measure it
            text = f"no reversal (back travel > {tolerance_text(cfg.reversal_tol)})"
        else:
            text = f"{metric.label} {metric.limit.broken} {metric.limit.text(value)}"
        parts.append(f"{text}: {fmt(100 * v[key], 4)} %")
    out.print(f"violating: {'; '.join(parts)} (unsettled drives count as violating)")


def _physical_tolerances(cfg: Config) -> ehsd.Tolerances:
    """The [tolerances] of the physical drive, or an error saying --nonlinear needs them."""
    found = read_tolerances(cfg, physical=True)
    if found is None:
        raise ConfigError(
            "check-robust --nonlinear needs the scatter of the physical drive's parameters "
            f"from a [tolerances] section ({cfg.source} has none; add e.g. [tolerances] "
            "m = '±10 %', see examples/paper-physical-tolerances.toml)"
        )
    return found


@command("check-robust", epilog=_EXAMPLES)
@opt.with_limits
@opt.with_cluster
def check_robust(
    config: RequiredConfigArg,
    samples: Annotated[
        int,
        typer.Option("--samples", metavar="N", min=1, help="Monte Carlo drives."),
    ] = 10_000,
    k: opt.KOpt = None,
    T: opt.TOpt = None,
    T_in: opt.TinOpt = None,
    seed: opt.SeedOpt = None,
    limits: Mapping[str, str | None] | None = None,
    step: opt.StepOpt = None,
    band: opt.BandOpt = None,
    reversal_tol: opt.ReversalOpt = None,
    nonlinear: Annotated[bool, typer.Option("--nonlinear", help=_NONLINEAR_HELP)] = False,
    no_current_limit: opt.NoCurrentLimitOpt = False,
    t_end: Annotated[str | None, typer.Option("--t-end", metavar="TIME", help=_T_END_HELP)] = None,
    json_out: opt.JsonOpt = False,
    plot: Annotated[str | None, typer.Option("--plot", metavar="FILE", help=_PLOT_HELP)] = None,
    cluster: Mapping[str, Any] | None = None,
    quiet: opt.QuietOpt = False,
) -> None:
    """Robustness of the configured design to the tolerances of the drive's parameters.

    Draws N drives within the [tolerances] of CONFIG (e.g. T_c = '±20 %'),
    simulates the configured link (with --k, --T, --T-in applied) on each, and prints
    the percentiles of every figure over the stable drives, the stable fraction and the
    fraction of drives violating each constraint (the constraint flags; defaults from
    [tune], else no overshoot, no reversal and no margin; the margins cost about 20 times
    the step figures).  Memory stays bounded for any N.  With --scheduler or --workers
    (or [compute]) the drives are drawn, simulated and reduced on a Dask cluster, with
    the same result bit for bit.

    With --nonlinear the design is checked on the physical drive of CONFIG (its physical
    sections, as simulate --nonlinear): N physical drives within the [tolerances] of
    its parameters (m, beta_e, Q_N, b, F_c, ...), each simulated
    (ehsd.compute.nonlinear.nonlinear_step, about a millisecond a drive); the
    percentiles of the settling and rise time, overshoot, back travel, peak current and
    command, time beyond I_max, peak flow and piston speed and the chamber pressures
    over the settled drives; the fractions that do not settle, cavitate or fail; and
    those violating the overshoot and "no reversal" (the back travel within the
    reversal tolerance) as tune --nonlinear applies them.
    """
    from ehsd.report.figures import FIGURE_FORMATS

    requests.check_samples("--samples", samples)
    opt.only_with_nonlinear(nonlinear, no_current_limit, t_end)
    if plot is not None:
        check_output_path(plot, what="--plot", suffixes=FIGURE_FORMATS)
    span = opt.time_flag("--t-end", t_end)
    cfg = opt.configure(
        config, k=k, T=T, T_in=T_in, step=step, band=band, reversal_tol=reversal_tol
    )
    drive: ehsd.DriveParameters | PhysicalDrive = cfg.drive
    if nonlinear:
        drive = requests.need_physical(cfg, "check-robust --nonlinear")
        tolerances = _physical_tolerances(cfg)
    else:
        tolerances = requests.need_tolerances(cfg, "check-robust")
    settings = tune_settings(cfg)
    cons = requests.constraints(settings, dict(limits or {}))
    chosen_seed = seed if seed is not None else settings.get("seed", 0)
    spec = opt.cluster_spec(cfg, **(cluster or {}))
    if spec is not None:
        note(f"running on {spec.describe()}", quiet)
    with (
        runner(spec, quiet=quiet) as where,
        progress_bar(not quiet and sys.stderr.isatty(), "drives") as progress,
    ):
        check = ehsd.check_robust(
            drive,
            cfg.link,
            tolerances,
            samples=samples,
            seed=chosen_seed,
            constraints=cons,
            step=cfg.step,
            band=cfg.band,
            reversal_tol=cfg.reversal_tol,
            progress=progress,
            runner=where,
            limit_current=not no_current_limit,
            load=cfg.load if nonlinear else None,
            t_end=span,
        )
    if plot is not None:
        from ehsd.report.figures import robust_histograms_figure, save_figure

        what = "physical drives" if nonlinear else "drives"
        figure = robust_histograms_figure(
            check, title=f"{link_label(cfg.link)}, {what} within tolerance"
        )
        written = save_figure(figure, plot, what="--plot")
        note(f"wrote {written}", quiet)
    if json_out:
        print_json({**check.to_dict(), "constraints": cons.to_dict()})
    elif not quiet and nonlinear:
        _print_nonlinear(cfg, check, tolerances, cons, limit_current=not no_current_limit)
    elif not quiet:
        _print(cfg, check, tolerances, cons)
