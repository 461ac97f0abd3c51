"""``ehsd study``: the whole study of the correcting link, as the paper does it, and its
report (the main job)."""

from __future__ import annotations

import contextlib
import sys
import time
from collections.abc import Mapping
from typing import Annotated, Any

import typer

import ehsd
from ehsd.cli import options as opt
from ehsd.cli.app import command
from ehsd.cli.output import paragraph, stage_bar
from ehsd.compute.cluster import runner
from ehsd.config.sections import study_settings
from ehsd.report import study as report

__all__ = ["study"]

_EXAMPLES = """Examples:

\b
  ehsd study                              # the paper's drive and link, into ./ehsd-study
  ehsd study drive.toml -o report --force # replace an earlier report in ./report
  ehsd study --T "30 ms" --json           # summary.json on stdout as well
  ehsd study --quiet                      # no progress, no paragraph
  ehsd study --workers 2                  # the (k, T) map on a local Dask cluster
"""


@command("study", epilog=_EXAMPLES)
@opt.with_design
@opt.with_cluster
def study(
    config: opt.ConfigArg = None,
    output: Annotated[
        str,
        typer.Option(
            "--output",
            "-o",
            metavar="DIR",
            help="Directory of the report, created or replaced as a whole.",
        ),
    ] = report.DEFAULT_DIRECTORY,
    force: opt.ForceOpt = False,
    design: Mapping[str, str | None] | None = None,
    json_out: Annotated[
        bool, typer.Option("--json", help="Print summary.json on stdout instead of the paragraph.")
    ] = False,
    quiet: Annotated[
        bool, typer.Option("--quiet", "-q", help="No progress, no paragraph.")
    ] = False,
    cluster: Mapping[str, Any] | None = None,
) -> None:
    """The whole study of the correcting link, as the paper does it, and its report.

    Runs the uncorrected drive against the configured link (speed-up), the family over k
    at T = 0 (Fig. 5), the family over T (Fig. 6) with its stability limit T*, the
    inertia T_in against condition (3), the (k, T) map with the refined stability
    boundary and the fastest monotonic design, and the frequency domain (Bode, margins,
    bandwidth, poles).  Writes DIR/report.html (one self-contained page), DIR/figures
    (PNG and SVG), DIR/data (CSV) and DIR/summary.json, all at once: a failed run
    leaves DIR as it was.  The [study] section of CONFIG sets the families and ranges.
    With --scheduler or --workers the (k, T) map is computed on a Dask cluster (the same
    figures); the rest of the study runs in this process.
    """
    target = report.check_study_directory(output, force=force)
    cfg = opt.configure(config, **(design or {}))
    settings = study_settings(cfg)
    spec = opt.cluster_spec(cfg, **(cluster or {}))
    timings: dict[str, float] = {}
    with stage_bar(not quiet and sys.stderr.isatty(), "study") as bar:
        current: list[Any] = [None, time.perf_counter()]

        def stage(name: str, done: int, total: int) -> None:
            now = time.perf_counter()
            if current[0] is not None:
                timings[current[0]] = now - current[1]
            current[:] = [name, now]
            if bar is not None:
                bar(name, done, total + 1)  # writing the report is one more stage

        # the cluster only for the study, closed before the report forks its helpers;
        # without one no runner at all: the map as one batch, and no import of dask
        with contextlib.ExitStack() as stack:
            on = None if spec is None else stack.enter_context(runner(spec, quiet=quiet))
            result = ehsd.run_study(
                cfg.drive,
                cfg.link,
                step=cfg.step,
                band=cfg.band,
                reversal_tol=cfg.reversal_tol,
                settings=settings,
                progress=stage,
                physical=cfg.physical,
                sampling=cfg.sampling,
                runner=on,
            )
        stages = 8 if cfg.physical is not None else 7
        stage("report", stages, stages)
        timings.pop("report", None)

        def writing(name: str, done: int, total: int) -> None:
            if bar is not None:
                bar(f"report: {name}", stages + done / total, stages + 1)

        report.write_study(result, target, force=force, timings=timings, progress=writing)
    if json_out:
        sys.stdout.write(report.summary_json(result))
    elif not quiet:
        paragraph(report.summary_paragraph(result, target / "report.html"))
