"""``ehsd sweep``: the step quality over the grid of all combinations of link parameters."""

from __future__ import annotations

import contextlib
import functools
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import numpy as np
import typer

import ehsd
from ehsd.cli import options as opt
from ehsd.cli.app import command
from ehsd.cli.output import console, note, paragraph, print_json, progress_bar
from ehsd.compute.cluster import runner
from ehsd.compute.metrics import in_view
from ehsd.config import requests
from ehsd.design.sweep import GridFigures, GridPart, SweepChunk, sweep_parts
from ehsd.errors import ConfigError
from ehsd.report.data import metrics_csv_header, metrics_csv_rows
from ehsd.report.files import atomic_writer, check_output_path
from ehsd.report.text import fmt, unit_suffix

if TYPE_CHECKING:
    from ehsd.report.figures import MapQuality

__all__ = ["MAX_TABLE_ROWS", "sweep"]

#: Rows of a sweep printed as a table; longer grids are cut (use --csv or --json).
MAX_TABLE_ROWS = 1000

_SPEC_FLAGS: tuple[tuple[str, str], ...] = (("k", "--k"), ("T", "--T"), ("T_in", "--T-in"))

_EXAMPLES = """Examples:

\b
  ehsd sweep --k 1:6:6                    # k = 1, 2, ..., 6 (start:stop:num, inclusive)
  ehsd sweep --k 1,2,4,6 --T 0:40ms:5 --json
  ehsd sweep drive.toml --k 1:10:10 --T 0,0.02,0.04 --csv grid.csv
  ehsd sweep --k 1:6:60 --T 0:0.1:60 --plot map.png --quiet
  ehsd sweep --k 1:10:1000 --T 0:0.2:1000 --csv grid.csv --workers 4
"""


@dataclass(frozen=True, eq=False)
class _Part:
    """What the command keeps of a chunk, made where the chunk was computed (a worker):
    its CSV rows, the figures of the map, and the chunk itself for the table."""

    rows: str | None
    figures: GridPart | None
    chunk: SweepChunk | None


def _reduce(csv: bool, figures: bool, table: bool, part: SweepChunk) -> _Part:
    """The :class:`_Part` of a chunk (a module-level function: it runs on the workers)."""
    return _Part(
        metrics_csv_rows(list(part.values.values()), part.quality)[0] if csv else None,
        GridPart.of(part) if figures else None,
        part if table else None,
    )


def _header(link_type: str, fixed: dict[str, float], units: dict[str, str]) -> str:
    shown = ", ".join(f"{k} = {fmt(v)}{unit_suffix(units.get(k, ''))}" for k, v in fixed.items())
    return f"link: {link_type}" + (f" with {shown}" if shown else "")


def _print(
    link_type: str,
    fixed: dict[str, float],
    units: dict[str, str],
    parts: list[SweepChunk],
    total: int,
) -> None:
    """The table of the grid's first :data:`MAX_TABLE_ROWS` designs (``parts``, the chunks
    that hold them) and how many more there are."""
    from rich import box
    from rich.table import Table

    out = console()
    out.print(_header(link_type, fixed, units))
    shown = in_view("sweep", "step")
    table = Table(box=box.SIMPLE_HEAD)
    names = list(parts[0].values) if parts else []
    for name in names:
        table.add_column(f"{name} [{units[name] or '-'}]", justify="right")
    for m in shown:
        table.add_column(m.label + (f" [{m.display_unit}]" if m.unit else ""), justify="right")
    rows = 0
    for part in parts:
        columns = [np.asarray(part.quality.metric(m.name)) for m in shown]
        stable = np.asarray(part.quality.stable)
        for i in range(min(stable.size, MAX_TABLE_ROWS - rows)):
            cells = [fmt(part.values[name][i]) for name in names]
            for m, column in zip(shown, columns, strict=True):
                cells.append("—" if not stable[i] and m.kind != "name" else fmt(column[i]))
            table.add_row(*cells)
            rows += 1
    out.print(table)
    if total > MAX_TABLE_ROWS:
        out.print(f"... {total - MAX_TABLE_ROWS} more rows; use --csv FILE or --json for all")


def _summary(
    link_type: str,
    fixed: dict[str, float],
    units: dict[str, str],
    axes: dict[str, np.ndarray],
    figures: GridFigures,
) -> None:
    """A few lines about the grid: its size and how many designs have each character (the
    short form printed with ``--plot``, whose map shows the rest)."""
    from ehsd.compute.quality import CHARACTERS

    paragraph(_header(link_type, fixed, units))
    ranges = ", ".join(
        f"{name} {fmt(float(v[0]))}..{fmt(float(v[-1]))}{unit_suffix(units.get(name, ''))}"
        for name, v in axes.items()
    )
    counts = ", ".join(
        f"{n} {name}"
        for code, name in enumerate(CHARACTERS)
        if (n := int(np.count_nonzero(figures.codes == code)))
    )
    paragraph(
        f"{figures.codes.size} designs ({ranges}): {counts}; use --csv FILE or --json for all"
    )


def _map(
    cfg: ehsd.Config,
    axes: dict[str, np.ndarray],
    fixed_values: dict[str, float],
    figures: MapQuality,
    plot: str,
) -> Any:
    """The map figure of a 2-D sweep, written to ``plot``."""
    from ehsd.report.figures import map_figure, save_figure

    (x_name, x), (y_name, y) = axes.items()
    units = cfg.link.UNITS
    limit = ehsd.stability_limit(
        cfg.drive,
        cfg.link.kind,
        y_name,
        {x_name: x, **fixed_values},
        start=float(y[0]),
        stop=float(y[-1]),
        rtol=1e-4,
    )
    marks = []
    configured = cfg.link.parameters()
    cx, cy = (float(configured[n]) for n in (x_name, y_name))  # type: ignore[arg-type]
    if x[0] <= cx <= x[-1] and y[0] <= cy <= y[-1]:
        where = (
            f"{x_name} = {fmt(cx, 4)}{unit_suffix(units[x_name])}, "
            f"{y_name} = {fmt(cy, 4)}{unit_suffix(units[y_name])}"
        )
        marks.append((f"configured: {where}", cx, cy, "*"))
    fixed = ", ".join(f"{n} = {fmt(v, 4)}{unit_suffix(units[n])}" for n, v in fixed_values.items())
    figure = map_figure(
        x,
        y,
        figures,
        x_param=cfg.link.PARAMETERS[x_name],
        y_param=cfg.link.PARAMETERS[y_name],
        boundary=(x, np.asarray(limit.limit, dtype=float)),
        boundary_label=f"stability limit {y_name}*({x_name})",
        marks=marks,
        title=f"{cfg.link.kind} link over ({x_name}, {y_name})" + (f", {fixed}" if fixed else ""),
    )
    return save_figure(figure, plot, what="--plot")


@command("sweep", epilog=_EXAMPLES)
@opt.with_cluster
def sweep(
    config: opt.ConfigArg = None,
    k: Annotated[
        str | None,
        typer.Option("--k", metavar="SPEC", help=f"Values of k [-]: {requests.SPEC_HELP}."),
    ] = None,
    T: Annotated[
        str | None, typer.Option("--T", metavar="SPEC", help="Values of T [s], as for --k.")
    ] = None,
    T_in: Annotated[
        str | None, typer.Option("--T-in", metavar="SPEC", help="Values of T_in [s], as for --k.")
    ] = None,
    step: opt.StepOpt = None,
    band: opt.BandOpt = None,
    reversal_tol: opt.ReversalOpt = None,
    json_out: opt.JsonOpt = False,
    csv_path: Annotated[
        str | None,
        typer.Option("--csv", metavar="FILE", help="Write one row per grid point to FILE."),
    ] = None,
    plot: Annotated[
        str | None,
        typer.Option(
            "--plot",
            metavar="FILE",
            help="Write the map of a 2-D sweep (character, contours, stability boundary) "
            "as .png or .svg.",
        ),
    ] = None,
    quiet: opt.QuietOpt = False,
    cluster: Mapping[str, Any] | None = None,
) -> None:
    """Step quality over the grid of all combinations of link parameter values.

    Each of --k, --T, --T-in takes a SPEC, start:stop:num (num values from start to stop
    inclusive) or a comma list; each value may carry a unit ('40ms').  The link type is
    the configuration's; its parameters without a SPEC keep their configured values.
    With two SPECs, --plot draws the grid as a map (the figure of 'ehsd study'): the
    character of the transient, contours of settling time and overshoot, and the
    stability limit of the second parameter for each value of the first; the terminal
    then gets a summary of the grid instead of its table (--csv or --json for all).
    With --scheduler or --workers the grid's chunks are computed on a Dask cluster, and
    each one's CSV rows and map figures made there; the output is the same, byte for byte.
    """
    from ehsd.report.figures import FIGURE_FORMATS

    if json_out and csv_path is not None:
        raise ConfigError("--json and --csv cannot be used together")
    specs = [
        (name, flag, spec)
        for (name, flag), spec in zip(_SPEC_FLAGS, (k, T, T_in), strict=True)
        if spec is not None
    ]
    if not specs:
        raise ConfigError("nothing to sweep; give at least one of --k, --T, --T-in")
    if csv_path is not None:
        check_output_path(csv_path, what="--csv")
    if plot is not None:
        if len(specs) != 2:
            flags = ", ".join(flag for _, flag, _ in specs)
            raise ConfigError(
                f"--plot draws a map of two swept parameters; got {len(specs)} ({flags}); "
                "give exactly two of --k, --T, --T-in"
            )
        check_output_path(plot, what="--plot", suffixes=FIGURE_FORMATS)
    cfg = opt.configure(config, step=step, band=band, reversal_tol=reversal_tol)
    on_cluster = opt.cluster_spec(cfg, **(cluster or {}))
    axes = {name: requests.axis_values(cfg, name, flag, spec) for name, flag, spec in specs}
    # only --json holds the whole table; --csv writes it a chunk at a time
    requests.check_sweep_size(axes, [f for _, f, _ in specs], rows=json_out)
    if plot is not None:
        for (_, flag, spec), values in zip(specs, axes.values(), strict=True):
            if values.size < 2 or not np.all(np.diff(values) > 0):
                raise ConfigError(
                    f"--plot: {flag} = {spec!r}: a map needs at least 2 increasing values"
                )
    fixed = {n: float(v) for n, v in cfg.link.parameters().items() if n not in axes}  # type: ignore[arg-type]
    units = dict(cfg.link.UNITS)
    settings: dict[str, Any] = {
        "fixed": fixed,
        "step": cfg.step,
        "band": cfg.band,
        "reversal_tol": cfg.reversal_tol,
    }
    if json_out:  # the whole grid in one document
        with (
            runner(on_cluster, quiet=quiet) as run,
            progress_bar(not quiet and sys.stderr.isatty()) as progress,
        ):
            on = None if on_cluster is None else run  # in process: one batch, as without a cluster
            result = ehsd.sweep(
                cfg.drive, cfg.link.kind, axes, **settings, progress=progress, runner=on
            )
        if plot is not None:
            note(f"wrote {_map(cfg, axes, result.fixed, result.quality, plot)}", quiet)
        print_json(result.to_dict())
        return
    # otherwise a chunk at a time: its rows written, what the map needs kept, then dropped
    total = math.prod(v.size for v in axes.values())
    figures = GridFigures.empty(tuple(v.size for v in axes.values())) if plot else None
    table = csv_path is None and plot is None and not quiet
    stop = min(total, MAX_TABLE_ROWS) if table else None  # the table shows no more
    kept: list[SweepChunk] = []
    reduce = functools.partial(_reduce, csv_path is not None, figures is not None, table)
    with contextlib.ExitStack() as stack:
        # the cluster first: the output's temporary file is removed before it shuts down
        run = stack.enter_context(runner(on_cluster, quiet=quiet))
        write = None
        if csv_path is not None:
            write = stack.enter_context(atomic_writer(csv_path, what="--csv"))
            write(metrics_csv_header({name: units[name] for name in axes}))
        progress = stack.enter_context(progress_bar(not quiet and sys.stderr.isatty()))
        parts = sweep_parts(
            cfg.drive,
            cfg.link.kind,
            axes,
            **settings,
            reduce=reduce,
            runner=run,
            stop=stop,
            progress=progress,
        )
        for part in parts:  # in the grid's order, whichever chunk finished first
            if write is not None and part.rows is not None:
                write(part.rows)
            if figures is not None and part.figures is not None:
                figures.fill(part.figures)
            if part.chunk is not None:
                kept.append(part.chunk)
        if figures is not None and plot is not None:  # before the CSV is put in place
            note(f"wrote {_map(cfg, axes, fixed, figures, plot)}", quiet)
    if csv_path is not None:
        note(f"wrote {total} rows to {Path(csv_path)}", quiet)
    elif not quiet and figures is not None:
        _summary(cfg.link.kind, fixed, units, axes, figures)
    elif table:
        _print(cfg.link.kind, fixed, units, kept, total)
