"""``ehsd check-robust``: the configured design over the drives within tolerance."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import Annotated

import typer

import ehsd
from ehsd.cli.app import command
from ehsd.cli.options import (
    BandOpt,
    JsonOpt,
    KOpt,
    QuietOpt,
    ReversalOpt,
    SchedulerOpt,
    SeedOpt,
    StepOpt,
    TinOpt,
    TOpt,
    WorkersOpt,
    cluster_spec,
    configure,
    with_limits,
)
from ehsd.cli.output import console, note, print_json, progress_bar
from ehsd.compute.cluster import runner
from ehsd.compute.metrics import LIMITS, METRIC
from ehsd.config import requests
from ehsd.config.sections import tune_settings
from ehsd.design.robust import PERCENTILES
from ehsd.report.files import check_output_path
from ehsd.report.text import fmt, link_label

__all__ = ["check_robust"]

#: CONFIG of check-robust: required, since the paper's drive has no tolerances.
RequiredConfigArg = Annotated[
    str,
    typer.Argument(
        metavar="CONFIG",
        help="TOML configuration file with the drive's [tolerances] (required: the paper "
        "gives none), e.g. T_c = '±20 %'.",
        show_default=False,
    ),
]

_EXAMPLES = """Examples:

\b
  ehsd check-robust drive.toml            # the configured link under [tolerances]
  ehsd check-robust drive.toml --samples 100000 --k 5.3 --T "50 ms"
  ehsd check-robust drive.toml --max-overshoot 2 --json
  ehsd check-robust drive.toml --samples 2000 --min-phase-margin 60 --min-gain-margin 6
  ehsd check-robust drive.toml --plot robust.png --quiet
  ehsd check-robust drive.toml --samples 10000000 --workers 2     # a local Dask cluster
  ehsd check-robust drive.toml --samples 10000000 --scheduler tcp://10.0.0.5:8786
"""


def _print(
    cfg: ehsd.Config,
    check: ehsd.RobustCheck,
    tolerances: ehsd.Tolerances,
    constraints: ehsd.Constraints,
) -> None:
    from rich import box
    from rich.table import Table

    out = console()
    out.print(f"link: {link_label(cfg.link)}; drive: {cfg.source}")
    scatter = ", ".join(f"{n} ±{fmt(100 * w, 4)} %" for n, w in tolerances.relative.items())
    out.print(f"tolerances ({tolerances.distribution}): {scatter}; {check.samples} drives")
    table = Table(
        title="Percentiles over the stable drives", title_justify="left", box=box.SIMPLE_HEAD
    )
    table.add_column("figure")
    table.add_column("unit")
    for level in PERCENTILES:
        table.add_column(f"p{level:g}", justify="right")
    for name, values in check.percentiles.items():
        m = METRIC[name]
        table.add_row(m.heading(cfg.band), m.display_unit, *(fmt(v, 4) for v in values))
    out.print(table)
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


@command("check-robust", epilog=_EXAMPLES)
@with_limits
def check_robust(
    config: RequiredConfigArg,
    samples: Annotated[
        int,
        typer.Option("--samples", metavar="N", min=1, help="Monte Carlo drives."),
    ] = 10_000,
    k: KOpt = None,
    T: TOpt = None,
    T_in: TinOpt = None,
    seed: SeedOpt = None,
    limits: Mapping[str, str | None] | None = None,
    step: StepOpt = None,
    band: BandOpt = None,
    reversal_tol: ReversalOpt = None,
    json_out: JsonOpt = False,
    plot: Annotated[
        str | None,
        typer.Option(
            "--plot", metavar="FILE", help="Write histograms of the figures as .png or .svg."
        ),
    ] = None,
    scheduler: SchedulerOpt = None,
    workers: WorkersOpt = None,
    quiet: QuietOpt = False,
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
    """
    from ehsd.report.plots import FIGURE_FORMATS

    requests.check_samples("--samples", samples)
    if plot is not None:
        check_output_path(plot, what="--plot", suffixes=FIGURE_FORMATS)
    cfg = configure(config, k=k, T=T, T_in=T_in, step=step, band=band, reversal_tol=reversal_tol)
    tolerances = requests.need_tolerances(cfg, "check-robust")
    settings = tune_settings(cfg)
    cons = requests.constraints(settings, dict(limits or {}))
    chosen_seed = seed if seed is not None else settings.get("seed", 0)
    spec = cluster_spec(cfg, scheduler, workers)
    if spec is not None:
        note(f"running on {spec.describe()}", quiet)
    with (
        runner(spec, quiet=quiet) as where,
        progress_bar(not quiet and sys.stderr.isatty(), "drives") as progress,
    ):
        check = ehsd.check_robust(
            cfg.drive,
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
        )
    if plot is not None:
        from ehsd.report.plots import robust_histograms_figure, save_figure

        figure = robust_histograms_figure(
            check, title=f"{link_label(cfg.link)}, drives within tolerance"
        )
        written = save_figure(figure, plot, what="--plot")
        note(f"wrote {written}", quiet)
    if json_out:
        print_json({**check.to_dict(), "constraints": cons.to_dict()})
    elif not quiet:
        _print(cfg, check, tolerances, cons)
