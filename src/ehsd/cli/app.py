"""The ``ehsd`` command line: ``study`` (the main job), ``simulate``, ``tf``, ``sweep``,
``tune`` and ``check-robust``.

A thin layer over the public API: it parses the command line, calls :mod:`ehsd`, and
prints.  Numbers come from the API; this module only formats them.  Every mistake in a
configuration file, a flag or a value ends with one line on stderr and exit status 2::

    ehsd: error: config.toml: drive.T_cw = '-10 ms': expected a number > 0
    ehsd: error: No such option: --kk (did you mean --k?)

An unexpected failure prints ``ehsd: internal error: ...`` and exits with 1 (set
``EHSD_DEBUG=1`` for the traceback).  An unstable design is a result, not an error; a
tuning that meets no constraint is a result too, but exits with 3 after printing its best
point.

``--json`` writes only the JSON document to stdout (NaN and infinity become ``null``);
progress and notes go to stderr.  Output files (``--csv``, ``--plot``) are written
atomically: either the complete new file or the old one untouched; ``ehsd study`` builds
its whole report directory aside and swaps it into place the same way.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import math
import os
import re
import sys
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Annotated, Any

import numpy as np
import typer

import ehsd
from ehsd.compute import quality as _quality
from ehsd.compute.metrics import OBJECTIVES
from ehsd.report import files as _io
from ehsd.report import study as _report
from ehsd.report.files import atomic_write, check_output_path
from ehsd.report.text import link_label, parameters_text

__all__ = ["METRIC_UNITS", "app", "main"]

METRIC_UNITS = _quality.METRIC_UNITS

#: Largest ``num`` of one ``start:stop:num`` axis (the sweep limits the whole grid).
MAX_AXIS_POINTS = 1_000_000

#: Rows of a sweep printed as a table; longer grids are cut (use --csv or --json).
MAX_TABLE_ROWS = 1000

_HELP = """Model, simulate and analyse an electrohydraulic servo drive (EHSD) with throttle
regulation and its correcting link.

Without a CONFIG file the commands use the drive of the paper (preset 'paper') with the
real PD link k = 6, T = 0.04 s, T_in = 0 and a 27 V step.  Values may carry units:
--T "40 ms", --step "27 V", --band "5 %".
"""

_EXAMPLES_ROOT = """Examples:

\b
  ehsd study                              # the whole study, report in ./ehsd-study
  ehsd simulate
  ehsd simulate --k 1 --T 0 --json
  ehsd tf --symbolic
  ehsd sweep --k 1:6:6 --T 0,0.02,0.04 --csv grid.csv
  ehsd tune                               # fastest design without overshoot or reversal
  ehsd check-robust drive.toml --samples 10000
"""

_EXAMPLES_SIMULATE = """Examples:

\b
  ehsd simulate                           # the paper's drive and link
  ehsd simulate --k 1 --T 0               # no derivative action: monotonic, slow
  ehsd simulate drive.toml --T "25 ms" --json
  ehsd simulate --band "5 %" --plot step.png
  ehsd simulate --ramp "10 V/s"           # adds the steady ramp following error
"""

_EXAMPLES_TF = """Examples:

\b
  ehsd tf                                 # W(s) of eq. (4) with the paper's numbers
  ehsd tf --k 4 --T "20 ms" --json
  ehsd tf --symbolic                      # closed form in the drive's parameters
  ehsd tf --T-in "0.1 ms" --latex         # real PD with inertia, 7th order
"""

_EXAMPLES_SWEEP = """Examples:

\b
  ehsd sweep --k 1:6:6                    # k = 1, 2, ..., 6 (start:stop:num, inclusive)
  ehsd sweep --k 1,2,4,6 --T 0:40ms:5 --json
  ehsd sweep drive.toml --k 1:10:10 --T 0,0.02,0.04 --csv grid.csv
  ehsd sweep --k 1:6:60 --T 0:0.1:60 --plot map.png --quiet
"""

_EXAMPLES_STUDY = """Examples:

\b
  ehsd study                              # the paper's drive and link, into ./ehsd-study
  ehsd study drive.toml -o report --force # replace an earlier report in ./report
  ehsd study --T "30 ms" --json           # summary.json on stdout as well
  ehsd study --quiet                      # no progress, no paragraph
"""

app = typer.Typer(
    name="ehsd",
    help=_HELP,
    epilog=_EXAMPLES_ROOT,
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
    add_completion=False,
    no_args_is_help=False,
    invoke_without_command=True,
    context_settings={"help_option_names": ["-h", "--help"]},
)

# --------------------------------------------------------------------------- options

ConfigArg = Annotated[
    str | None,
    typer.Argument(
        metavar="CONFIG",
        help="TOML configuration file (default: the paper's drive and link).",
        show_default=False,
    ),
]
KOpt = Annotated[
    str | None, typer.Option("--k", metavar="K", help="Transfer coefficient k of the link [-].")
]
TOpt = Annotated[
    str | None,
    typer.Option("--T", metavar="T", help="Time constant T of the link [s], e.g. 0.04 or '40 ms'."),
]
TinOpt = Annotated[
    str | None,
    typer.Option("--T-in", metavar="T_IN", help="Inertia T_in of the real PD link [s]."),
]
StepOpt = Annotated[
    str | None, typer.Option("--step", metavar="U", help="Step of the control voltage [V].")
]
BandOpt = Annotated[
    str | None,
    typer.Option("--band", metavar="B", help="Settling band, fraction of y_ss (0.02 or '2 %')."),
]
ReversalOpt = Annotated[
    str | None,
    typer.Option(
        "--reversal-tol", metavar="R", help="Hysteresis of the velocity-reversal count [-]."
    ),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")]
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="No tables, notes or progress.")]


def _show_version(value: bool) -> None:
    if value:
        typer.echo(f"ehsd {ehsd.__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    ctx: typer.Context,
    version: Annotated[
        bool,
        typer.Option(
            "--version", is_eager=True, callback=_show_version, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    if ctx.invoked_subcommand is None:
        commands = ", ".join(getattr(ctx.command, "commands", {}))
        raise ehsd.ConfigError(f"missing command; expected one of {commands} (see 'ehsd --help')")


# --------------------------------------------------------------------------- helpers


def _configure(path: str | None, **flags: str | None) -> ehsd.Config:
    """The configuration file (or the defaults) with the command-line flags applied."""
    config = ehsd.Config() if path is None else ehsd.load_config(path)
    return ehsd.override(config, **flags)


def _json_ready(value: Any) -> Any:
    """Plain JSON values: NaN and infinity become None, -0.0 becomes 0.0."""
    if isinstance(value, Mapping):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_json_ready(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        x = float(value)
        return x + 0.0 if math.isfinite(x) else None
    if isinstance(value, str):
        return str(value)
    if value is None:
        return None
    raise TypeError(f"cannot write {type(value).__name__} as JSON")


def _print_json(value: Any) -> None:
    """One JSON object on stdout: a top-level key a line, each value compact."""
    plain = _json_ready(value)

    def dump(v: Any) -> str:
        return json.dumps(v, allow_nan=False, ensure_ascii=False)

    if isinstance(plain, dict) and plain:
        body = ",\n".join(f"  {dump(k)}: {dump(v)}" for k, v in plain.items())
        text = "{\n" + body + "\n}"
    else:
        text = dump(plain)
    sys.stdout.write(text + "\n")


def _console(stderr: bool = False) -> Any:
    from rich.console import Console

    file = sys.stderr if stderr else sys.stdout
    # a pipe or file has no width: let tables take what they need instead of 80 columns
    width = None if file.isatty() else 200
    return Console(file=file, width=width, markup=False, highlight=False, soft_wrap=True)


def _note(message: str, quiet: bool) -> None:
    if not quiet:
        sys.stderr.write(f"ehsd: {message}\n")


def _fmt(value: Any, digits: int = 6) -> str:
    """A figure for a table: None (NaN, inf) as a dash, -0.0 as 0."""
    if value is None:
        return "—"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        x = float(value)
        return f"{x + 0.0:.{digits}g}" if math.isfinite(x) else "—"
    return str(value)


def _link_text(link: ehsd.Link) -> str:
    return link_label(link)


def _parameters_text(link: ehsd.Link) -> str:
    return parameters_text(link)


# --------------------------------------------------------------------------- simulate


def _simulation_record(
    config: ehsd.Config, quality: ehsd.StepQuality, table: ehsd.PoleTable
) -> dict[str, Any]:
    record = quality.record()
    lam = np.asarray(table.poles).ravel()
    keep = ~np.isnan(lam.real)
    record["poles"] = [[float(p.real), float(p.imag)] for p in lam[keep]]
    record["natural_frequency"] = np.asarray(table.natural_frequency).ravel()[keep].tolist()
    record["damping"] = np.asarray(table.damping).ravel()[keep].tolist()
    record["link"] = config.link.describe()
    drive: dict[str, Any] = dict(config.drive.as_dict())
    drive.update(
        D_EHSD=float(config.drive.D_EHSD),
        k_yu=float(config.drive.k_yu),
        T_min=float(config.drive.T_min),
    )
    record["drive"] = drive
    record["step"] = config.step
    if config.ramp is not None:
        record["ramp"] = config.ramp
        error = ehsd.following_error(config.drive, config.link, rate=config.ramp)
        record["ramp_following_error"] = float(error)
    return record


_ROWS: tuple[tuple[str, str], ...] = (
    ("character", "character"),
    ("steady_state", "steady state Δy_ss"),
    ("rise_time", "rise time (10 → 90 %)"),
    ("settling_time", "settling time"),
    ("overshoot_percent", "overshoot"),
    ("undershoot_percent", "undershoot"),
    ("peak", "peak"),
    ("peak_time", "peak time"),
    ("velocity_reversals", "velocity reversals"),
    ("itae", "ITAE"),
    ("ise", "ISE"),
)


def _print_simulation(config: ehsd.Config, record: Mapping[str, Any]) -> None:
    from rich.table import Table

    console = _console()
    drive = record["drive"]
    console.print(f"link: {_link_text(config.link)}")
    console.print(
        f"drive: {config.source}; D_EHSD = {_fmt(drive['D_EHSD'])} 1/s, "
        f"k_yu = {_fmt(drive['k_yu'])} m/V, T_min = {_fmt(drive['T_min'])} s"
    )
    console.print(
        f"input: step ΔU = {_fmt(config.step)} V; band ±{_fmt(100 * config.band)} %, "
        f"reversal tolerance {_fmt(100 * config.reversal_tol)} %"
    )
    if not record["stable"]:
        unstable = sum(1 for re_, _ in record["poles"] if re_ >= 0)
        console.print(
            f"unstable: {unstable} closed-loop pole(s) in the right half-plane; "
            "no transient figures"
        )
    else:
        figures = Table(title="Step response", title_justify="left")
        figures.add_column("figure")
        figures.add_column("value", justify="right")
        figures.add_column("unit")
        for name, label in _ROWS:
            value = record[name]
            if name == "settling_time":
                label = f"{label} (±{_fmt(100 * config.band)} %)"
            shown = _fmt(value)
            resolved = record["character"] != "unresolved"
            if name == "peak_time" and value is None and resolved:
                shown = "— (no overshoot)"
            if name == "velocity_reversals" and not resolved:
                shown = "—"
            figures.add_row(label, shown, METRIC_UNITS[name])
        if "ramp_following_error" in record:
            figures.add_row(
                f"ramp following error ({_fmt(config.ramp)} V/s)",
                _fmt(record["ramp_following_error"]),
                "m",
            )
        console.print(figures)
        if record["character"] == "unresolved":
            re_all = [abs(re_) for re_, _ in record["poles"]]
            console.print(
                "unresolved: the figures are not computed: the slowest mode (decay "
                f"{_fmt(min(re_all), 4)} 1/s) is too slow next to the fastest "
                f"({_fmt(max(re_all), 4)} 1/s) for the internal grid "
                f"(over {_quality.MAX_INTERVALS} sample intervals)"
            )
    poles = Table(title="Closed-loop poles", title_justify="left")
    headers = ["#", "re [1/s]", "im [rad/s]", "ωn [rad/s]", "ζ"]
    for header in headers if record["stable"] else [*headers, ""]:
        poles.add_column(header, justify="right")
    for i, ((re_, im), wn, zeta) in enumerate(
        zip(record["poles"], record["natural_frequency"], record["damping"], strict=True), 1
    ):
        cells = [str(i), _fmt(re_), _fmt(im), _fmt(wn), _fmt(zeta, 4)]
        if not record["stable"]:
            cells.append("unstable" if re_ >= 0 else "")
        poles.add_row(*cells)
    console.print(poles)


@app.command(epilog=_EXAMPLES_SIMULATE)
def simulate(
    config: ConfigArg = None,
    k: KOpt = None,
    T: TOpt = None,
    T_in: TinOpt = None,
    step: StepOpt = None,
    band: BandOpt = None,
    reversal_tol: ReversalOpt = None,
    ramp: Annotated[
        str | None,
        typer.Option(
            "--ramp", metavar="RATE", help="Ramp rate [V/s]: also report the following error."
        ),
    ] = None,
    json_out: JsonOpt = False,
    plot: Annotated[
        str | None,
        typer.Option("--plot", metavar="FILE", help="Write the step response as .png or .svg."),
    ] = None,
    quiet: QuietOpt = False,
) -> None:
    """Simulate the step response of one design and report its transient quality.

    Prints the steady state, rise and settling time, overshoot, undershoot, peak,
    velocity reversals, ITAE and ISE of the exact step response, and the closed-loop
    poles with their natural frequency and damping.  An unstable design is reported with
    its poles (exit status 0).
    """
    if plot is not None:
        from ehsd.report.plots import FIGURE_FORMATS

        check_output_path(plot, what="--plot", suffixes=FIGURE_FORMATS)
    cfg = _configure(
        config, k=k, T=T, T_in=T_in, step=step, ramp=ramp, band=band, reversal_tol=reversal_tol
    )
    quality = ehsd.step_quality(
        cfg.drive, cfg.link, step=cfg.step, band=cfg.band, reversal_tol=cfg.reversal_tol
    )
    record = _simulation_record(cfg, quality, ehsd.poles(cfg.drive, cfg.link))
    if plot is not None:
        from ehsd.report.plots import save_figure, step_figure

        response = ehsd.step_response(cfg.drive, cfg.link, step=cfg.step)
        title = f"Step response, ΔU = {_fmt(cfg.step)} V"
        if not record["stable"]:
            title += " (unstable)"
        figure = step_figure(
            [(_link_text(cfg.link), response)],
            title=title,
            steady_state=record["steady_state"],
            band=cfg.band,
            velocity=True,
        )
        written = save_figure(figure, plot, what="--plot")
        _note(f"wrote {written}", quiet)
    if json_out:
        _print_json(record)
    elif not quiet:
        _print_simulation(cfg, record)


# --------------------------------------------------------------------------- tf


def _poly_text(coefficients: int, letter: str) -> str:
    terms = []
    for power in range(coefficients - 1, -1, -1):
        var = "" if power == 0 else ("·s" if power == 1 else f"·s^{power}")
        terms.append(f"{letter}{power}{var}")
    return " + ".join(terms)


@app.command(epilog=_EXAMPLES_TF)
def tf(
    config: ConfigArg = None,
    k: KOpt = None,
    T: TOpt = None,
    T_in: TinOpt = None,
    json_out: JsonOpt = False,
    symbolic: Annotated[
        bool, typer.Option("--symbolic", help="Print the closed form (plain text).")
    ] = False,
    latex: Annotated[bool, typer.Option("--latex", help="Print the closed form as LaTeX.")] = False,
) -> None:
    """Print the closed-loop transfer function W(s), eq. (4) of the paper.

    W(s) = Δy(s)/ΔU(s) = k_yu·b(s)/a(s) with the coefficients a_n .. a_0 and
    b_m .. b_0 for the configured drive and link (for the PD links a0 = k and
    a1 = T + 1/D_EHSD).  With --symbolic or --latex the coefficients are printed in
    closed form in terms of the drive's parameters instead.
    """
    if json_out and (symbolic or latex):
        raise ehsd.ConfigError("--json cannot be combined with --symbolic or --latex")
    cfg = _configure(config, k=k, T=T, T_in=T_in)
    if symbolic or latex:
        from ehsd.model.symbolic import symbolic_transfer_function

        idle = cfg.link.inertia
        inertia = idle is not None and float(getattr(cfg.link, idle)) > 0
        closed = symbolic_transfer_function(cfg.link.kind, inertia=inertia)
        blocks = []
        if symbolic:
            blocks.append(str(closed))
        if latex:
            blocks.append(closed.latex())
        sys.stdout.write("\n\n".join(blocks) + "\n")
        return
    w = ehsd.transfer_function(cfg.drive, cfg.link)
    if json_out:
        _print_json({**w.to_dict(), "link": cfg.link.describe()})
        return
    num = np.asarray(w.numerator, dtype=float).tolist()
    den = np.asarray(w.denominator, dtype=float).tolist()
    lines = [
        f"W(s) = Δy(s)/ΔU(s) = k_yu·({_poly_text(len(num), 'b')}) / ({_poly_text(len(den), 'a')})",
        f"link: {_link_text(cfg.link)}",
        f"D_EHSD = {_fmt(w.D_EHSD, 10)} 1/s",
        f"k_yu = {_fmt(w.k_yu, 10)} m/V",
    ]
    for letter, coefficients in (("a", den), ("b", num)):
        n = len(coefficients) - 1
        for i, c in enumerate(coefficients):
            lines.append(f"{letter}{n - i} = {_fmt(c, 10)}")
    sys.stdout.write("\n".join(lines) + "\n")


# --------------------------------------------------------------------------- sweep

_SPEC_HELP = "start:stop:num (inclusive, e.g. '1:6:6', '0:40ms:5') or a list ('1,2,4')"
_SPEC_FLAGS: tuple[tuple[str, str], ...] = (("k", "--k"), ("T", "--T"), ("T_in", "--T-in"))


def _spec_values(config: ehsd.Config, name: str, flag: str, spec: str) -> np.ndarray:
    """The SI values of one sweep axis, each checked as the link's parameter."""
    units = config.link.UNITS
    if name not in units:
        ehsd.override(config, **{name: spec})  # raises the ConfigError naming the flag
        raise ehsd.ConfigError(f"{flag}: {config.link.kind} has no parameter '{name}'")
    unit = units[name]
    text = spec.strip()

    def bad(why: str) -> ehsd.ConfigError:
        return ehsd.ConfigError(f"{flag} = {spec!r}: {why}; expected {_SPEC_HELP}")

    if ":" in text:
        parts = [p.strip() for p in text.split(":")]
        if len(parts) != 3:
            raise bad(f"{len(parts)} fields")
        start, stop = (ehsd.to_si(flag, p, unit) for p in parts[:2])
        if not re.fullmatch(r"\d+", parts[2]) or not 1 <= int(parts[2]) <= MAX_AXIS_POINTS:
            raise bad(f"num = {parts[2]!r} is not a whole number from 1 to {MAX_AXIS_POINTS}")
        values = np.linspace(start, stop, int(parts[2]))
        written = parts[:2]
    else:
        written = [p.strip() for p in text.split(",")]
        if not all(written):
            raise bad("empty value")
        values = np.array([ehsd.to_si(flag, p, unit) for p in written], dtype=float)
    # a linspace lies between its ends: checking the values as written checks them all
    for item in dict.fromkeys(written):
        ehsd.override(config, **{name: item})  # range check; the message names the flag
    return values


@contextlib.contextmanager
def _progress_bar(
    enabled: bool, label: str = "sweep"
) -> Iterator[Callable[[int, int], None] | None]:
    """A progress callback drawing a transient bar on stderr, or None if not enabled."""
    if not enabled:
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    with Progress(
        label,
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=_console(stderr=True),
        transient=True,
    ) as bar:
        task = bar.add_task(label, total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update


def _csv_text(result: ehsd.SweepResult, units: Mapping[str, str]) -> tuple[str, int]:
    """One row per grid point: axis values, then every metric; header with units."""
    axes = {name: (values, units[name]) for name, values in result.axes.items()}
    return _report.metrics_csv(axes, result.quality)


def _print_sweep(result: ehsd.SweepResult, units: Mapping[str, str]) -> None:
    from rich import box
    from rich.table import Table

    console = _console()
    fixed = ", ".join(
        f"{k} = {_fmt(v)}" + (f" {units[k]}" if units.get(k) else "")
        for k, v in result.fixed.items()
    )
    console.print(f"link: {result.link_type}" + (f" with {fixed}" if fixed else ""))
    columns = {
        "character": "character",
        "rise_time": "rise [s]",
        "settling_time": "settling [s]",
        "overshoot_percent": "overshoot [%]",
        "velocity_reversals": "reversals",
    }
    shown = tuple(columns)
    table = Table(box=box.SIMPLE_HEAD)
    for name in result.axes:
        table.add_column(f"{name} [{units[name] or '-'}]", justify="right")
    for header in columns.values():
        table.add_column(header, justify="right")
    grids = [g.ravel() for g in np.meshgrid(*result.axes.values(), indexing="ij")]
    metrics = [np.asarray(result.quality.metric(m)).ravel() for m in shown]
    stable = np.asarray(result.quality.stable).ravel()
    total = stable.size
    for i in range(min(total, MAX_TABLE_ROWS)):
        cells = [_fmt(g[i]) for g in grids]
        for name, column in zip(shown, metrics, strict=True):
            value = column[i]
            cells.append("—" if not stable[i] and name != "character" else _fmt(value))
        table.add_row(*cells)
    console.print(table)
    if total > MAX_TABLE_ROWS:
        console.print(f"... {total - MAX_TABLE_ROWS} more rows; use --csv FILE or --json for all")


@app.command(epilog=_EXAMPLES_SWEEP)
def sweep(
    config: ConfigArg = None,
    k: Annotated[
        str | None, typer.Option("--k", metavar="SPEC", help=f"Values of k [-]: {_SPEC_HELP}.")
    ] = None,
    T: Annotated[
        str | None, typer.Option("--T", metavar="SPEC", help="Values of T [s], as for --k.")
    ] = None,
    T_in: Annotated[
        str | None, typer.Option("--T-in", metavar="SPEC", help="Values of T_in [s], as for --k.")
    ] = None,
    step: StepOpt = None,
    band: BandOpt = None,
    reversal_tol: ReversalOpt = None,
    json_out: JsonOpt = False,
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
    quiet: QuietOpt = False,
) -> None:
    """Step quality over the grid of all combinations of link parameter values.

    Each of --k, --T, --T-in takes a SPEC, start:stop:num (num values from start to stop
    inclusive) or a comma list; each value may carry a unit ('40ms').  The link type is
    the configuration's; its parameters without a SPEC keep their configured values.
    With two SPECs, --plot draws the grid as a map (the figure of 'ehsd study'): the
    character of the transient, contours of settling time and overshoot, and the
    stability limit of the second parameter for each value of the first.
    """
    if json_out and csv_path is not None:
        raise ehsd.ConfigError("--json and --csv cannot be used together")
    specs = [
        (name, flag, spec)
        for (name, flag), spec in zip(_SPEC_FLAGS, (k, T, T_in), strict=True)
        if spec is not None
    ]
    if not specs:
        raise ehsd.ConfigError("nothing to sweep; give at least one of --k, --T, --T-in")
    if csv_path is not None:
        check_output_path(csv_path, what="--csv")
    if plot is not None:
        from ehsd.report.plots import FIGURE_FORMATS

        if len(specs) != 2:
            flags = ", ".join(flag for _, flag, _ in specs)
            raise ehsd.ConfigError(
                f"--plot draws a map of two swept parameters; got {len(specs)} ({flags}); "
                "give exactly two of --k, --T, --T-in"
            )
        check_output_path(plot, what="--plot", suffixes=FIGURE_FORMATS)
    cfg = _configure(config, step=step, band=band, reversal_tol=reversal_tol)
    axes = {name: _spec_values(cfg, name, flag, spec) for name, flag, spec in specs}
    if plot is not None:
        for (_, flag, spec), values in zip(specs, axes.values(), strict=True):
            if values.size < 2 or not np.all(np.diff(values) > 0):
                raise ehsd.ConfigError(
                    f"--plot: {flag} = {spec!r}: a map needs at least 2 increasing values"
                )
    fixed = {n: float(v) for n, v in cfg.link.parameters().items() if n not in axes}  # type: ignore[arg-type]
    with _progress_bar(not quiet and sys.stderr.isatty()) as progress:
        result = ehsd.sweep(
            cfg.drive,
            cfg.link.kind,
            axes,
            fixed=fixed,
            step=cfg.step,
            band=cfg.band,
            reversal_tol=cfg.reversal_tol,
            progress=progress,
        )
    units = cfg.link.UNITS
    if plot is not None:
        written = _sweep_map(cfg, result, plot)
        _note(f"wrote {written}", quiet)
    if json_out:
        _print_json(result.to_dict())
    elif csv_path is not None:
        text, rows = _csv_text(result, units)
        written = atomic_write(csv_path, text, what="--csv")
        _note(f"wrote {rows} rows to {written}", quiet)
    elif not quiet:
        _print_sweep(result, units)


def _sweep_map(cfg: ehsd.Config, result: ehsd.SweepResult, plot: str) -> Any:
    """The map figure of a 2-D sweep, written to ``plot``."""
    from ehsd.report.plots import map_figure, save_figure

    (x_name, x), (y_name, y) = result.axes.items()
    units = cfg.link.UNITS
    limit = ehsd.stability_limit(
        cfg.drive,
        result.link_type,
        y_name,
        {x_name: x, **result.fixed},
        start=float(y[0]),
        stop=float(y[-1]),
        rtol=1e-4,
    )
    marks = []
    configured = cfg.link.parameters()
    cx, cy = (float(configured[n]) for n in (x_name, y_name))  # type: ignore[arg-type]
    if x[0] <= cx <= x[-1] and y[0] <= cy <= y[-1]:
        marks.append(
            (f"configured: {x_name} = {_fmt(cx, 4)}, {y_name} = {_fmt(cy, 4)}", cx, cy, "*")
        )
    fixed = ", ".join(
        f"{n} = {_fmt(v, 4)}" + (f" {units[n]}" if units.get(n) else "")
        for n, v in result.fixed.items()
    )
    figure = map_figure(
        x,
        y,
        result.quality,
        x_param=cfg.link.PARAMETERS[x_name],
        y_param=cfg.link.PARAMETERS[y_name],
        boundary=(x, np.asarray(limit.limit, dtype=float)),
        boundary_label=f"stability limit {y_name}*({x_name})",
        marks=marks,
        title=f"{result.link_type} link over ({x_name}, {y_name})"
        + (f", {fixed}" if fixed else ""),
    )
    return save_figure(figure, plot, what="--plot")


# --------------------------------------------------------------------------- study


@contextlib.contextmanager
def _stage_bar(enabled: bool) -> Iterator[Callable[[str, float, int], None] | None]:
    """A progress callback ``(stage, done, total)`` drawing a transient bar on stderr."""
    if not enabled:
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(
        TextColumn("{task.description:<28}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=_console(stderr=True),
        transient=True,
    ) as bar:
        task = bar.add_task("study", total=None)

        def update(stage: str, done: float, total: int) -> None:
            bar.update(task, description=stage, completed=done, total=total)

        yield update


def _study_settings(config: ehsd.Config) -> ehsd.StudySettings:
    """The ``[study]`` section (the paper's defaults without one)."""
    from ehsd.config import loading as _config

    reader = getattr(_config, "study_settings", None)
    if reader is None:  # pragma: no cover - the config layer reads [study] since 0.1
        return ehsd.StudySettings()
    settings: ehsd.StudySettings = reader(config)
    return settings


@app.command(epilog=_EXAMPLES_STUDY)
def study(
    config: ConfigArg = None,
    output: Annotated[
        str,
        typer.Option(
            "--output",
            "-o",
            metavar="DIR",
            help="Directory of the report, created or replaced as a whole.",
        ),
    ] = _report.DEFAULT_DIRECTORY,
    force: Annotated[
        bool, typer.Option("--force", help="Replace DIR even if it is not empty.")
    ] = False,
    k: KOpt = None,
    T: TOpt = None,
    T_in: TinOpt = None,
    step: StepOpt = None,
    band: BandOpt = None,
    reversal_tol: ReversalOpt = None,
    json_out: Annotated[
        bool, typer.Option("--json", help="Print summary.json on stdout instead of the paragraph.")
    ] = False,
    quiet: QuietOpt = False,
) -> None:
    """The whole study of the correcting link, as the paper does it, and its report.

    Runs the uncorrected drive against the configured link (speed-up), the family over k
    at T = 0 (Fig. 5), the family over T (Fig. 6) with its stability limit T*, the
    inertia T_in against condition (3), the (k, T) map with the refined stability
    boundary and the fastest monotonic design, and the frequency domain (Bode, margins,
    bandwidth, poles).  Writes DIR/report.html (one self-contained page), DIR/figures
    (PNG and SVG), DIR/data (CSV) and DIR/summary.json, all at once: a failed run
    leaves DIR as it was.  The [study] section of CONFIG sets the families and ranges.
    """
    import time

    target = _report.check_study_directory(output, force=force)
    cfg = _configure(config, k=k, T=T, T_in=T_in, step=step, band=band, reversal_tol=reversal_tol)
    settings = _study_settings(cfg)
    timings: dict[str, float] = {}
    with _stage_bar(not quiet and sys.stderr.isatty()) as bar:
        current: list[Any] = [None, time.perf_counter()]

        def stage(name: str, done: int, total: int) -> None:
            now = time.perf_counter()
            if current[0] is not None:
                timings[current[0]] = now - current[1]
            current[:] = [name, now]
            if bar is not None:
                bar(name, done, total + 1)  # writing the report is one more stage

        result = ehsd.run_study(
            cfg.drive,
            cfg.link,
            step=cfg.step,
            band=cfg.band,
            reversal_tol=cfg.reversal_tol,
            settings=settings,
            progress=stage,
        )
        stage("report", 6, 6)
        timings.pop("report", None)

        def writing(name: str, done: int, total: int) -> None:
            if bar is not None:
                bar(f"report: {name}", 6 + done / total, 7)

        _report.write_study(result, target, force=force, timings=timings, progress=writing)
    report = target / "report.html"
    if json_out:
        sys.stdout.write(_report.summary_json(result))
    elif not quiet:
        paragraph = _report.summary_paragraph(result, report)
        if sys.stdout.isatty():
            import shutil
            import textwrap

            width = min(100, shutil.get_terminal_size().columns)
            paragraph = textwrap.fill(
                paragraph, width=width, break_long_words=False, break_on_hyphens=False
            )
        sys.stdout.write(paragraph + "\n")


# --------------------------------------------------------------------------- tune

_EXAMPLES_TUNE = """Examples:

\b
  ehsd tune                               # real PD: fastest with no overshoot, no reversal
  ehsd tune --max-overshoot 2 --max-reversals 5
  ehsd tune --T-in "0.1 ms" --json        # a real device's inertia, held fixed
  ehsd tune --k-range 1:10 --T-range 0:100ms --objective itae
  ehsd tune --link lead-lag --range k=1:20 --range T_1=0:0.2 --range T_2=1ms:20ms
  ehsd tune drive.toml --robust 256 --quantile 0.95   # over the [tolerances] drives
  ehsd tune drive.toml --robust 256 --fraction 0.99   # constraints on 99 % of them
  ehsd tune --min-phase-margin 60 --min-gain-margin "10 dB"
  ehsd tune drive.toml --objective criterion --max-overshoot 5 --max-reversals 2
  ehsd tune --pareto -o front --force      # settling time against allowed overshoot
"""

_EXAMPLES_CHECK_ROBUST = """Examples:

\b
  ehsd check-robust drive.toml            # the configured link under [tolerances]
  ehsd check-robust drive.toml --samples 100000 --k 5.3 --T "50 ms"
  ehsd check-robust drive.toml --max-overshoot 2 --json
  ehsd check-robust drive.toml --samples 2000 --min-phase-margin 60 --min-gain-margin 6
  ehsd check-robust drive.toml --plot robust.png --quiet
"""

#: Exit status of ``ehsd tune`` when no design meets the constraints.
EXIT_INFEASIBLE = 3

_RANGE_HELP = "LO:HI, values may carry units ('0:200ms')"

_OBJECTIVE_LABELS = {
    "settling_time": "settling time",
    "rise_time": "rise time",
    "itae": "ITAE",
    "criterion": "complex quality criterion",
}

MaxOvershootOpt = Annotated[
    str | None,
    typer.Option(
        "--max-overshoot",
        metavar="PERCENT",
        help="Largest overshoot allowed [%] (default 0: none, as machining asks).",
    ),
]
MaxReversalsOpt = Annotated[
    int | None,
    typer.Option(
        "--max-reversals",
        metavar="N",
        min=0,
        help="Largest number of velocity reversals allowed (default 0: monotonic).",
    ),
]
MinPhaseOpt = Annotated[
    str | None,
    typer.Option(
        "--min-phase-margin",
        metavar="DEG",
        help="Smallest phase margin allowed [deg] ('60', '60 deg'; default: none).",
    ),
]
MinGainOpt = Annotated[
    str | None,
    typer.Option(
        "--min-gain-margin",
        metavar="DB",
        help="Smallest gain margin allowed [dB] ('10', '10 dB'; default: none).",
    ),
]
ForceOpt = Annotated[bool, typer.Option("--force", help="Replace DIR even if it is not empty.")]
ObjectiveOpt = Annotated[
    str | None,
    typer.Option(
        "--objective",
        metavar="NAME",
        help="What to minimise: settling_time (default), rise_time, itae or criterion "
        "(the weighted sum of [criterion]).",
    ),
]
SeedOpt = Annotated[
    int | None,
    typer.Option(
        "--seed", metavar="S", min=0, help="Seed of the random draws (default: [tune] seed, 0)."
    ),
]


def _choice(flag: str, value: str, choices: Sequence[str]) -> str:
    """``value`` if it is one of ``choices``, else a ConfigError with a suggestion."""
    if value in choices:
        return value
    from ehsd.config.loading import _did_you_mean

    hint = _did_you_mean(value, choices, fallback=False)
    raise ehsd.ConfigError(f"{flag} = {value!r}: expected one of {', '.join(choices)}{hint}")


def _parse_range(flag: str, text: str, unit: str) -> tuple[float, float]:
    """``LO:HI`` (each with an optional unit) as SI floats, LO < HI."""
    parts = [p.strip() for p in text.split(":")]
    if len(parts) != 2 or not all(parts):
        raise ehsd.ConfigError(f"{flag} = {text!r}: expected {_RANGE_HELP}")
    ends = []
    for which, part in zip(("LO", "HI"), parts, strict=True):
        try:
            ends.append(ehsd.to_si(flag, part, unit))
        except ehsd.ParameterError as exc:
            raise ehsd.ConfigError(
                f"{flag} = {text!r}: {which} = {part!r}: expected {exc.expected}"
            ) from None
    lo, hi = ends
    if not lo < hi:
        raise ehsd.ConfigError(f"{flag} = {text!r}: expected LO < HI")
    return lo, hi


def _range_flags(
    kind: str, k_range: str | None, T_range: str | None, ranges: Sequence[str]
) -> dict[str, tuple[tuple[float, float], str, str]]:
    """Bounds from the command line: ``{name: ((lo, hi), flag, text)}``."""
    units = ehsd.LINK_TYPES[kind].UNITS
    given: list[tuple[str, str, str]] = []
    for name, flag, text in (("k", "--k-range", k_range), ("T", "--T-range", T_range)):
        if text is not None:
            given.append((name, flag, text))
    for item in ranges:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ehsd.ConfigError(f"--range = {item!r}: expected NAME=LO:HI, e.g. 'k=0.5:10'")
        given.append((name, f"--range {name}", text))
    out: dict[str, tuple[tuple[float, float], str, str]] = {}
    for name, flag, text in given:
        if name not in units:
            from ehsd.config.loading import _did_you_mean

            has = ", ".join(units) if units else "no parameters"
            hint = _did_you_mean(name, units, fallback=False)
            raise ehsd.ConfigError(f"{flag}: {kind} has no parameter '{name}' (it has {has}){hint}")
        if name in out:
            raise ehsd.ConfigError(f"{flag}: bounds of {name} given twice")
        out[name] = (_parse_range(flag, text, units[name]), flag, text)
    return out


def _inertia_flag(text: str) -> float:
    """``--T-in`` as seconds, a time >= 0."""
    value = ehsd.to_si("--T-in", text, "s")
    if not (math.isfinite(value) and value >= 0):
        raise ehsd.ConfigError(f"--T-in = {text!r}: expected a time >= 0, e.g. '0.1 ms'")
    return value


def _tune_problem(
    cfg: ehsd.Config,
    settings: Mapping[str, Any],
    kind: str,
    T_in: str | None,
    flag_bounds: Mapping[str, tuple[tuple[float, float], str, str]],
) -> tuple[dict[str, tuple[float, float]], dict[str, float]]:
    """The search bounds and the fixed parameters of the link: what the user gave
    (flags over ``[tune]``), completed by the library's defaults of the kind."""
    from ehsd.design.bounds import search_space

    units = ehsd.LINK_TYPES[kind].UNITS
    origin: dict[str, tuple[str, object]] = {}
    bounds: dict[str, tuple[float, float]] = {}
    for name, pair in settings.get("bounds", {}).items():
        if name in units:  # [tune.bounds] of another link type than --link: not ours
            bounds[name] = pair
            origin[f"bounds.{name}"] = (f"{cfg.source}: tune.bounds.{name}", list(pair))
    for name, (pair, flag, text) in flag_bounds.items():
        bounds[name] = pair
        origin[f"bounds.{name}"] = (flag, text)
    fixed: dict[str, float] = {}
    if "T_in" in units and "T_in" not in bounds:
        if T_in is not None:
            fixed["T_in"] = _inertia_flag(T_in)
            origin["fixed.T_in"] = ("--T-in", T_in)
        elif "T_in" in settings:
            fixed["T_in"] = settings["T_in"]
            origin["fixed.T_in"] = (f"{cfg.source}: tune.T_in", settings["T_in"])
        elif cfg.link.kind == kind:
            fixed["T_in"] = float(cfg.link.parameters()["T_in"])  # type: ignore[arg-type]
            origin["fixed.T_in"] = ("link.T_in", fixed["T_in"])
    elif T_in is not None:
        why = "it is tuned (it has a range)" if "T_in" in units else f"{kind} has no inertia"
        raise ehsd.ConfigError(f"--T-in: cannot hold T_in fixed: {why}")
    try:
        return search_space(cfg.drive, kind, bounds=bounds, fixed=fixed)
    except ehsd.ParameterError as exc:
        name = exc.key.partition(".")[2]
        where, written = origin.get(exc.key, (exc.key, exc.value))
        shown = repr(written) if isinstance(written, str) else str(written)
        raise ehsd.ConfigError(f"{where} = {shown}: {name} must be {exc.expected}") from None


def _objective(settings: Mapping[str, Any], objective: str | None) -> str:
    """The objective: the flag, else its [tune] key, else the settling time."""
    if objective is not None:
        return _choice("--objective", objective, OBJECTIVES)
    value: str = settings.get("objective", "settling_time")
    return value


def _constraints(
    settings: Mapping[str, Any],
    max_overshoot: str | None,
    max_reversals: int | None,
    min_phase_margin: str | None,
    min_gain_margin: str | None,
) -> ehsd.Constraints:
    """The hard constraints: each flag, else its [tune] key, else the default."""
    from ehsd.config import loading as _config

    overshoot = (
        _config.overshoot_percent("--max-overshoot", max_overshoot)
        if max_overshoot is not None
        else settings.get("max_overshoot", 0.0)
    )
    reversals = max_reversals if max_reversals is not None else settings.get("max_reversals", 0)
    margins: dict[str, float | None] = {}
    for name, flag, text, unit in (
        ("min_phase_margin", "--min-phase-margin", min_phase_margin, "deg"),
        ("min_gain_margin", "--min-gain-margin", min_gain_margin, "dB"),
    ):
        if text is not None:
            margins[name] = _config.margin_value(flag, text, unit)
        else:
            margins[name] = settings.get(name)
    return ehsd.Constraints(
        max_overshoot=overshoot,
        max_reversals=reversals,
        min_phase_margin=margins["min_phase_margin"],
        min_gain_margin=margins["min_gain_margin"],
    )


def _need_tolerances(cfg: ehsd.Config, what: str) -> ehsd.Tolerances:
    """The config's ``[tolerances]``, or a ConfigError saying that ``what`` needs them."""
    from ehsd.config.loading import tolerances

    found = tolerances(cfg)
    if found is None:
        where = "the built-in example has none" if not cfg.raw else f"{cfg.source} has none"
        raise ehsd.ConfigError(
            f"{what} needs the scatter of the drive's parameters from a [tolerances] section "
            f"({where}; add e.g. [tolerances] T_c = '±20 %')"
        )
    return found


@contextlib.contextmanager
def _spinner(enabled: bool, text: str) -> Iterator[None]:
    """A transient spinner on stderr while the block runs (nothing if not enabled)."""
    if not enabled:
        yield
        return
    with _console(stderr=True).status(text):
        yield


def _unit_text(unit: str) -> str:
    return unit if unit else "-"


def _infeasible_message(result: ehsd.TuneResult, robust: int | None) -> str:
    q = result.quality.record()
    cons = result.constraints
    wanted = cons.describe()
    if not q["stable"]:
        best = "the best point found is unstable"
    else:
        best = (
            f"the best point has overshoot {_fmt(q['overshoot_percent'], 4)} % and "
            f"{q['velocity_reversals']} reversal(s)"
        )
        if cons.min_phase_margin is not None:
            best += f", phase margin {_fmt(result.margins['phase_margin_deg'], 4)}°"
        if cons.min_gain_margin is not None:
            best += f", gain margin {_fmt(result.margins['gain_margin_db'], 4)} dB"
        if robust:
            best += " on the nominal drive"
    over = ""
    if robust:
        share = result.robust["fraction"] if result.robust else 1.0
        over = (
            f" on all {robust} drives within tolerance"
            if share >= 1
            else f" on {_fmt(100 * share)} % of {robust} drives within tolerance"
        )
    flags = "--max-overshoot / --max-reversals"
    if cons.needs_margins:
        flags += " / the margin limits"
    return (
        f"no design within the bounds meets {wanted}{over}; {best} "
        f"(widen the ranges or relax {flags})"
    )


_TUNE_ROWS: tuple[tuple[str, str], ...] = (
    ("character", "character"),
    ("rise_time", "rise time (10 → 90 %)"),
    ("settling_time", "settling time"),
    ("overshoot_percent", "overshoot"),
    ("undershoot_percent", "undershoot"),
    ("velocity_reversals", "velocity reversals"),
    ("itae", "ITAE"),
    ("ise", "ISE"),
)


def _print_tune(
    cfg: ehsd.Config,
    result: ehsd.TuneResult,
    fixed: Mapping[str, float],
    *,
    seed: int,
    robust: tuple[int, float] | None,
) -> None:
    from rich import box
    from rich.table import Table

    console = _console()
    link = result.link
    units = link.UNITS
    tuned = ", ".join(result.bounds)
    console.print(f"link: {link.kind} (tuned {tuned}); drive: {cfg.source}")
    label = _OBJECTIVE_LABELS.get(result.objective, result.objective)
    how = "minimised"
    if robust is not None:
        n, quantile = robust
        level = "worst case" if quantile >= 1 else f"{_fmt(100 * quantile)} % quantile"
        how = f"{level} over {n} drives within tolerance, minimised"
        share = result.robust["fraction"] if result.robust else 1.0
        if share < 1:
            how += f"; constraints on {_fmt(100 * share)} % of them"
    console.print(f"objective: {label}, {how}; value {_fmt(result.value)}")
    if result.criterion is None and "criterion" in cfg.raw:
        console.print("note: [criterion] applies only with --objective criterion")
    if result.criterion is not None:
        ts0, itae0 = result.references
        console.print(
            f"criterion: {result.criterion.formula()} "
            f"(ts0 = {_fmt(ts0, 4)} s, ITAE0 = {_fmt(itae0, 4)} m·s²)"
        )
    params = Table(title="Tuned parameters", title_justify="left", box=box.SIMPLE_HEAD)
    for header, justify in (("parameter", "left"), ("value", "right"), ("unit", "left")):
        params.add_column(header, justify=justify)  # type: ignore[arg-type]
    params.add_column("search range", justify="left")
    for name, unit in units.items():
        value = float(getattr(link, name))
        if name in result.bounds:
            lo, hi = result.bounds[name]
            span = f"{_fmt(lo, 4)} … {_fmt(hi, 4)}"
        else:
            span = "fixed"
        params.add_row(name, _fmt(value), _unit_text(unit), span)
    console.print(params)
    tuned_rec, base_rec = result.quality.record(), result.baseline.record()
    figures = Table(
        title="Step response: tuned vs uncorrected drive", title_justify="left", box=box.SIMPLE_HEAD
    )
    figures.add_column("figure")
    figures.add_column("tuned", justify="right")
    figures.add_column("uncorrected", justify="right")
    figures.add_column("unit")
    for name, row in _TUNE_ROWS:
        if name == "settling_time":
            row = f"{row} (±{_fmt(100 * cfg.band)} %)"
        cells = []
        for rec in (tuned_rec, base_rec):
            stable = bool(rec["stable"])
            cells.append(_fmt(rec[name]) if stable or name == "character" else "—")
        figures.add_row(row, *cells, METRIC_UNITS[name])
    console.print(figures)
    if math.isfinite(result.speedup):
        console.print(
            f"speed-up: {_fmt(result.speedup, 3)}× (settling time "
            f"{_fmt(base_rec['settling_time'], 4)} s → {_fmt(tuned_rec['settling_time'], 4)} s)"
        )
    mg = result.margins
    console.print(
        f"margins: phase {_fmt(mg['phase_margin_deg'], 4)}° at "
        f"{_fmt(mg['gain_crossover'], 4)} rad/s, gain {_fmt(mg['gain_margin_db'], 4)} dB at "
        f"{_fmt(mg['phase_crossover'], 4)} rad/s"
    )
    cons = result.constraints
    active = result.active
    parts = [
        f"overshoot ≤ {_fmt(cons.max_overshoot)} %"
        + (" (active)" if active.get("max_overshoot") else ""),
        f"velocity reversals ≤ {cons.max_reversals}"
        + (" (active)" if active.get("max_reversals") else ""),
    ]
    if cons.min_phase_margin is not None:
        parts.append(
            f"phase margin ≥ {_fmt(cons.min_phase_margin)}°"
            + (" (active)" if active.get("min_phase_margin") else "")
        )
    if cons.min_gain_margin is not None:
        parts.append(
            f"gain margin ≥ {_fmt(cons.min_gain_margin)} dB"
            + (" (active)" if active.get("min_gain_margin") else "")
        )
    state = "met" if result.feasible else "NOT met"
    console.print(f"constraints ({state}): {', '.join(parts)}")
    at_end = [k.removeprefix("bound:") for k, v in active.items() if k.startswith("bound:") and v]
    if at_end:
        console.print(
            f"at the end of its search range: {', '.join(at_end)} "
            "(the optimum may lie beyond: widen the range)"
        )
    if result.idealised:
        bound = 0.1 * float(cfg.drive.T_min)
        console.print(
            "note: T_in = 0 is the ideal PD link, an idealisation: real devices have "
            f"T_in > 0 (condition (3) of the paper asks T_in ≤ 0.1·T_min = {_fmt(bound, 3)} s); "
            "tune with --T-in to include it"
        )
    console.print(
        f"search: {result.evaluations} designs scored in {_fmt(result.seconds, 3)} s (seed {seed})"
    )


@app.command(epilog=_EXAMPLES_TUNE)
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
    max_overshoot: MaxOvershootOpt = None,
    max_reversals: MaxReversalsOpt = None,
    min_phase_margin: MinPhaseOpt = None,
    min_gain_margin: MinGainOpt = None,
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
        typer.Option("--T-range", metavar="LO:HI", help=f"Search range of T [s]: {_RANGE_HELP}."),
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
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Tune the correcting link: the fastest design that meets the constraints.

    Minimises the objective (settling time by default) of the exact step response over
    the link's parameters, with no overshoot and no velocity reversal by default (what
    machining asks), by a global search and a local polish.  For the real and ideal PD
    links k and T are searched over the drive's stable region unless --k-range /
    --T-range say otherwise, and T_in is held fixed; the other link types take the
    bounds of `ehsd choose` (scaled to the stable region, a PID's filter T_f held at
    T_min/10) unless --range NAME=LO:HI or [tune.bounds] say otherwise.  Prints the tuned
    parameters and their figures next to the uncorrected drive's, and the margins.
    When no design in the ranges meets the constraints, the best point found is
    printed and the exit status is 3.  The [tune] section of CONFIG sets defaults for
    these flags, [criterion] the weights of --objective criterion.  With --pareto the
    fastest design is tuned at each allowed overshoot and the front is written to DIR.
    """
    from ehsd.config import loading as _config
    from ehsd.report import tuning as _tuning_report

    if not pareto:
        for given, flag in ((levels, "--levels"), (output, "--output"), (force or None, "--force")):
            if given is not None:
                raise ehsd.ConfigError(f"{flag} applies only with --pareto")
    target = None
    if pareto:
        if robust is not None:
            raise ehsd.ConfigError("--pareto and --robust cannot be combined")
        if max_overshoot is not None:
            raise ehsd.ConfigError(
                f"--max-overshoot = {max_overshoot!r}: the Pareto front's axis is the "
                "overshoot; give its points with --levels"
            )
        target = _io.check_output_directory(
            output if output is not None else _tuning_report.PARETO_DIRECTORY,
            force=force,
            what="the Pareto front",
        )
    cfg = _configure(config, reversal_tol=reversal_tol)
    settings = _config.tune_settings(cfg)
    tunable = [k for k, cls in ehsd.LINK_TYPES.items() if cls.UNITS]
    kind = (
        _choice("--link", link, tunable)
        if link is not None
        else settings.get("link", cfg.link.kind)
    )
    if kind not in tunable:
        raise ehsd.ConfigError(
            f"link type {kind} has no parameters to tune; give --link {' or '.join(tunable[:2])}"
        )
    goal = _objective(settings, objective)
    weights = _config.criterion(cfg)
    if pareto and objective is not None and goal != "settling_time":
        raise ehsd.ConfigError(
            f"--objective = {goal!r}: the Pareto front is of the settling time (omit it)"
        )
    constraints = _constraints(
        settings, max_overshoot, max_reversals, min_phase_margin, min_gain_margin
    )
    chosen_seed = seed if seed is not None else settings.get("seed", 0)
    for name, share in (("--quantile", quantile), ("--fraction", fraction)):
        if not (math.isfinite(share) and 0 < share <= 1):
            raise ehsd.ConfigError(f"{name} = {share:g}: expected a fraction in (0, 1]")
    tolerances = None
    if robust is not None:
        tolerances = _need_tolerances(cfg, "--robust")
    elif quantile != 1.0:
        raise ehsd.ConfigError("--quantile applies only with --robust N")
    elif fraction != 1.0:
        raise ehsd.ConfigError("--fraction applies only with --robust N")
    flag_bounds = _range_flags(kind, k_range, T_range, ranges or [])
    bounds, fixed = _tune_problem(cfg, settings, kind, T_in, flag_bounds)
    if pareto:
        assert target is not None
        _tune_pareto(
            cfg, kind, constraints, bounds, fixed, chosen_seed, levels, target, quiet, json_out
        )
        return
    with _spinner(not quiet and sys.stderr.isatty(), "tuning…"):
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
            robust_samples=robust if robust is not None else 256,
            robust_quantile=quantile,
            robust_fraction=fraction,
        )
    if json_out:
        _print_json(result.to_dict())
    elif not quiet or not result.feasible:
        _print_tune(
            cfg,
            result,
            fixed,
            seed=chosen_seed,
            robust=(robust, quantile) if robust is not None else None,
        )
    if not result.feasible:
        _fail(_infeasible_message(result, robust), EXIT_INFEASIBLE)
        raise typer.Exit(EXIT_INFEASIBLE)


def _parse_levels(text: str) -> tuple[float, ...]:
    """``0,0.5,1,2`` (percent, optionally with %) as increasing floats."""
    from ehsd.config import loading as _config

    parts = [p.strip() for p in text.split(",")]
    if not all(parts):
        raise ehsd.ConfigError(f"--levels = {text!r}: expected percentages, e.g. '0,1,2,5'")
    values = []
    for part in parts:
        try:
            values.append(_config.overshoot_percent("--levels", part.rstrip("%").strip()))
        except ehsd.ParameterError:
            raise ehsd.ConfigError(
                f"--levels = {text!r}: {part!r} is not a percentage >= 0"
            ) from None
    if any(b <= a for a, b in itertools.pairwise(values)):
        raise ehsd.ConfigError(f"--levels = {text!r}: expected increasing percentages")
    return tuple(values)


def _tune_pareto(
    cfg: ehsd.Config,
    kind: str,
    constraints: ehsd.Constraints,
    bounds: dict[str, tuple[float, float]],
    fixed: dict[str, float],
    seed: int,
    levels: str | None,
    target: Any,
    quiet: bool,
    json_out: bool,
) -> None:

    from ehsd.report import tuning as _tuning_report

    points = _parse_levels(levels) if levels is not None else ehsd.PARETO_LEVELS
    with _progress_bar(not quiet and sys.stderr.isatty(), "Pareto front") as bar:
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
    path = _tuning_report.write_pareto(front, target, force=True)
    none_feasible = not any(p.feasible for p in front.points)
    if json_out:
        _print_json({**front.to_dict(), "directory": str(path)})
    elif not quiet or none_feasible:
        _print_pareto(cfg, kind, constraints, front, path)
    if none_feasible:
        _fail(
            f"no design within the bounds meets the constraints at any level "
            f"({constraints.describe().split(', ', 1)[1]}); the front is in {path} "
            "(widen the ranges or relax the constraints)",
            EXIT_INFEASIBLE,
        )
        raise typer.Exit(EXIT_INFEASIBLE)


def _print_pareto(
    cfg: ehsd.Config,
    kind: str,
    constraints: ehsd.Constraints,
    front: ehsd.ParetoFront,
    path: Any,
) -> None:
    from rich import box
    from rich.table import Table

    console = _console()
    console.print(
        f"link: {kind}; drive: {cfg.source}; {constraints.describe().split(', ', 1)[1]} "
        "(one more above 0 % overshoot: the overshoot itself)"
    )
    table = Table(
        title="Fastest design at each allowed overshoot", title_justify="left", box=box.SIMPLE_HEAD
    )
    for header in ("allowed [%]", "overshoot [%]", "settling time [s]", "speed-up", "reversals"):
        table.add_column(header, justify="right")
    table.add_column("parameters")
    for row in front.rows():
        params = _parameters_text(
            ehsd.make_link(kind, **{k: v for k, v in row["link"].items() if k != "type"})
        )
        if not row["feasible"]:
            table.add_row(_fmt(row["max_overshoot"]), "—", "infeasible", "—", "—", params)
            continue
        table.add_row(
            _fmt(row["max_overshoot"]),
            _fmt(row["overshoot_percent"], 4),
            _fmt(row["settling_time"], 4),
            _fmt(row["speedup"], 3) + "×",
            str(row["velocity_reversals"]),
            params,
        )
    console.print(table)
    console.print(f"wrote {path}/pareto.png, pareto.svg, pareto.csv, cloud.csv, pareto.json")


# --------------------------------------------------------------------------- check-robust

#: Figures of the percentile table, in order.
_ROBUST_ROWS: tuple[tuple[str, str], ...] = (
    ("rise_time", "rise time"),
    ("settling_time", "settling time"),
    ("overshoot_percent", "overshoot"),
    ("undershoot_percent", "undershoot"),
    ("velocity_reversals", "velocity reversals"),
    ("itae", "ITAE"),
    ("ise", "ISE"),
)


def _print_robust(
    cfg: ehsd.Config,
    check: ehsd.RobustCheck,
    tolerances: ehsd.Tolerances,
    constraints: ehsd.Constraints,
) -> None:
    from rich import box
    from rich.table import Table

    from ehsd.design.robust import PERCENTILES

    console = _console()
    console.print(f"link: {_link_text(cfg.link)}; drive: {cfg.source}")
    scatter = ", ".join(f"{n} ±{_fmt(100 * w, 4)} %" for n, w in tolerances.relative.items())
    console.print(f"tolerances ({tolerances.distribution}): {scatter}; {check.samples} drives")
    table = Table(
        title="Percentiles over the stable drives", title_justify="left", box=box.SIMPLE_HEAD
    )
    table.add_column("figure")
    table.add_column("unit")
    for level in PERCENTILES:
        table.add_column(f"p{level:g}", justify="right")
    for name, label in _ROBUST_ROWS:
        if name not in check.percentiles:
            continue
        if name == "settling_time":
            label = f"{label} (±{_fmt(100 * cfg.band)} %)"
        values = check.percentiles[name]
        table.add_row(label, METRIC_UNITS[name], *(_fmt(v, 4) for v in values))
    for name, label, unit in (
        ("phase_margin_deg", "phase margin", "°"),
        ("gain_margin_db", "gain margin", "dB"),
    ):
        if name in check.percentiles:
            table.add_row(label, unit, *(_fmt(v, 4) for v in check.percentiles[name]))
    console.print(table)
    v = check.violations
    console.print(f"stable: {_fmt(100 * check.stable_fraction, 4)} % of the drives")
    parts = [
        f"overshoot > {_fmt(constraints.max_overshoot)} %: {_fmt(100 * v['max_overshoot'], 4)} %",
        f"velocity reversals > {constraints.max_reversals}: {_fmt(100 * v['max_reversals'], 4)} %",
    ]
    if constraints.min_phase_margin is not None:
        parts.append(
            f"phase margin < {_fmt(constraints.min_phase_margin)}°: "
            f"{_fmt(100 * v['min_phase_margin'], 4)} %"
        )
    if constraints.min_gain_margin is not None:
        parts.append(
            f"gain margin < {_fmt(constraints.min_gain_margin)} dB: "
            f"{_fmt(100 * v['min_gain_margin'], 4)} %"
        )
    console.print(f"violating: {'; '.join(parts)} (unstable drives count as violating)")


@app.command("check-robust", epilog=_EXAMPLES_CHECK_ROBUST)
def check_robust(
    config: ConfigArg = None,
    samples: Annotated[
        int,
        typer.Option("--samples", metavar="N", min=1, help="Monte Carlo drives."),
    ] = 10_000,
    k: KOpt = None,
    T: TOpt = None,
    T_in: TinOpt = None,
    seed: SeedOpt = None,
    max_overshoot: MaxOvershootOpt = None,
    max_reversals: MaxReversalsOpt = None,
    min_phase_margin: MinPhaseOpt = None,
    min_gain_margin: MinGainOpt = None,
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
    quiet: QuietOpt = False,
) -> None:
    """Robustness of the configured design to the tolerances of the drive's parameters.

    Draws N drives within the [tolerances] of CONFIG (required; e.g. T_c = '±20 %'),
    simulates the configured link (with --k, --T, --T-in applied) on each, and prints
    the percentiles of every figure over the stable drives, the stable fraction and the
    fraction of drives violating each constraint (--max-overshoot, --max-reversals,
    --min-phase-margin, --min-gain-margin; defaults from [tune], else 0 and none; the
    margins cost about 20 times the step figures).  Memory stays bounded for any N.
    """
    from ehsd.config import loading as _config

    if plot is not None:
        from ehsd.report.plots import FIGURE_FORMATS

        check_output_path(plot, what="--plot", suffixes=FIGURE_FORMATS)
    cfg = _configure(config, k=k, T=T, T_in=T_in, step=step, band=band, reversal_tol=reversal_tol)
    tolerances = _need_tolerances(cfg, "check-robust")
    settings = _config.tune_settings(cfg)
    cons = _constraints(settings, max_overshoot, max_reversals, min_phase_margin, min_gain_margin)
    chosen_seed = seed if seed is not None else settings.get("seed", 0)
    with _progress_bar(not quiet and sys.stderr.isatty(), "drives") as progress:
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
        )
    if plot is not None:
        from ehsd.report.plots import robust_histograms_figure, save_figure

        figure = robust_histograms_figure(
            check, title=f"{_link_text(cfg.link)}, drives within tolerance"
        )
        written = save_figure(figure, plot, what="--plot")
        _note(f"wrote {written}", quiet)
    if json_out:
        _print_json({**check.to_dict(), "constraints": cons.to_dict()})
    elif not quiet:
        _print_robust(cfg, check, tolerances, cons)


# --------------------------------------------------------------------------- choose

_EXAMPLES_CHOOSE = """Examples:

\b
  ehsd choose                             # every kind on the built-in paper drive
  ehsd choose drive.toml -o choice --force --quiet
  ehsd choose --kinds real-pd,lead-lag,acceleration-fb --max-overshoot 1 --max-reversals 1
  ehsd choose drive.toml --samples 1000   # robust columns over the [tolerances]
  ehsd choose --objective criterion --min-phase-margin 60 --json
"""


def _parse_kinds(text: str) -> tuple[str, ...]:
    names = [p.strip() for p in text.split(",")]
    if not all(names):
        raise ehsd.ConfigError(f"--kinds = {text!r}: expected names separated by commas")
    for name in names:
        _choice("--kinds", name, ehsd.KINDS)
    if len(set(names)) != len(names):
        raise ehsd.ConfigError(f"--kinds = {text!r}: a kind is named twice")
    return tuple(names)


def _print_choice(cfg: ehsd.Config, choice: ehsd.Choice, path: Any) -> None:
    import shutil
    import textwrap

    from rich import box
    from rich.table import Table

    console = _console()
    label = _OBJECTIVE_LABELS.get(choice.objective, choice.objective)
    console.print(f"drive: {cfg.source}; objective: {label}; {choice.constraints.describe()}")
    if choice.criterion is not None:
        console.print(f"criterion: {choice.criterion.formula()}")
    table = Table(title="Ranking of the corrections", title_justify="left", box=box.SIMPLE_HEAD)
    headers = [
        "#",
        "kind",
        "parameters",
        "objective",
        "settling [s]",
        "overshoot [%]",
        "rev.",
        "ramp error [mm]",
        "PM [°]",
        "GM [dB]",
    ]
    robust = choice.robust_samples > 0
    if robust:
        headers += ["worst case", "violating [%]"]
    for h in headers:
        table.add_column(h, justify="left" if h in ("kind", "parameters") else "right")
    for i, c in enumerate(choice.ranking, start=1):
        rec = c.quality.record()
        params = _parameters_text(c.link)
        if c.idealised:
            params += " (ideal)"
        row = [
            str(i),
            c.kind + ("" if c.feasible else " ✗"),
            params or "—",
            _fmt(c.value, 4),
            _fmt(rec["settling_time"], 4),
            _fmt(rec["overshoot_percent"], 3),
            str(rec["velocity_reversals"]) if rec["stable"] else "—",
            _fmt(c.following_error * 1e3, 3),
            _fmt(c.phase_margin_deg, 3),
            _fmt(c.gain_margin_db, 3),
        ]
        if robust:
            row += [_fmt(c.robust_worst, 4), _fmt(100 * c.robust_violation, 3)]
        table.add_row(*row)
    console.print(table)
    if any(not c.feasible for c in choice.ranking):
        console.print("✗: does not meet the constraints within its bounds")
    text = choice.recommendation()
    if sys.stdout.isatty():
        width = min(100, shutil.get_terminal_size().columns)
        text = textwrap.fill(text, width=width, break_long_words=False)
    sys.stdout.write(text + "\n")
    console.print(f"wrote {path}/report.html, transients.png/.svg/.csv, ranking.csv, choice.json")


@app.command(epilog=_EXAMPLES_CHOOSE)
def choose(
    config: ConfigArg = None,
    kinds: Annotated[
        str | None,
        typer.Option(
            "--kinds",
            metavar="K,K,…",
            help=f"Kinds compared (default all: {','.join(ehsd.KINDS)}).",
        ),
    ] = None,
    objective: ObjectiveOpt = None,
    max_overshoot: MaxOvershootOpt = None,
    max_reversals: MaxReversalsOpt = None,
    min_phase_margin: MinPhaseOpt = None,
    min_gain_margin: MinGainOpt = None,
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
    ramp_rate: Annotated[
        str,
        typer.Option(
            "--ramp-rate",
            metavar="RATE",
            help="Ramp of the following-error column [V/s] (default 1).",
        ),
    ] = "1",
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
    ] = "ehsd-choice",
    force: ForceOpt = False,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Choose the correcting link: tune every kind of correction, then rank them.

    Each kind (the uncorrected drive, ideal PD, real PD with a realisable inertia, lead-lag,
    PID, acceleration feedback and velocity feedback) is tuned under the same objective
    and constraints as `ehsd tune` (defaults from [tune] and [criterion]), over bounds
    scaled to the drive's stable region.  Prints the ranking with every figure, the
    stability margins and the steady following error of a ramp, and a recommendation
    computed from the numbers.  With [tolerances] in CONFIG each tuned design is also
    checked over N drives (worst case, violating fraction); --robust tunes over them.
    Writes DIR/report.html, DIR/transients.png/.svg/.csv (the best transient of each
    kind), DIR/ranking.csv and DIR/choice.json at once.  When no kind meets the
    constraints the files are still written and the exit status is 3.
    """
    from ehsd.config import loading as _config
    from ehsd.report import tuning as _tuning_report

    target = _io.check_output_directory(output, force=force, what="the choice")
    cfg = _configure(config, reversal_tol=reversal_tol)
    settings = _config.tune_settings(cfg)
    chosen = _parse_kinds(kinds) if kinds is not None else ehsd.KINDS
    goal = _objective(settings, objective)
    constraints = _constraints(
        settings, max_overshoot, max_reversals, min_phase_margin, min_gain_margin
    )
    # the real PD's inertia: --T-in, else [tune] T_in (when [tune] is of a real PD), else
    # T_min/10 (in choose)
    t_in = _inertia_flag(T_in) if T_in is not None else settings.get("T_in")
    rate = ehsd.to_si("--ramp-rate", ramp_rate, "V/s")
    if not (math.isfinite(rate) and rate > 0):
        raise ehsd.ConfigError(f"--ramp-rate = {ramp_rate!r}: expected a rate > 0, e.g. '1 V/s'")
    tolerances = _config.tolerances(cfg)
    if tolerances is None and (samples is not None or robust):
        _need_tolerances(cfg, "--robust" if robust else "--samples")
    chosen_seed = seed if seed is not None else settings.get("seed", 0)
    with _stage_bar(not quiet and sys.stderr.isatty()) as bar:

        def stage(kind: str, done: int, total: int) -> None:
            if bar is not None:
                bar(f"tuning {kind}", done, total + 1)

        result = ehsd.choose(
            cfg.drive,
            kinds=chosen,
            objective=goal,
            constraints=constraints,
            criterion=_config.criterion(cfg) if goal == "criterion" else None,
            tolerances=tolerances,
            robust_samples=samples if samples is not None else 256,
            robust_tune=robust,
            T_in=t_in,
            ramp_rate=rate,
            seed=chosen_seed,
            step=cfg.step,
            band=cfg.band,
            reversal_tol=cfg.reversal_tol,
            progress=stage,
        )
        if bar is not None:
            bar("writing", len(chosen), len(chosen) + 1)
        path = _tuning_report.write_choice(result, target, force=True)
    if json_out:
        _print_json({**result.to_dict(), "directory": str(path)})
    elif not quiet or not result.best.feasible:
        _print_choice(cfg, result, path)
    if not result.best.feasible:
        _fail(
            f"no kind of correction meets {constraints.describe()} within its bounds; "
            f"the ranking is in {path} (relax the constraints)",
            EXIT_INFEASIBLE,
        )
        raise typer.Exit(EXIT_INFEASIBLE)


# --------------------------------------------------------------------------- entry point

#: Suggestion tails of typer's messages: "... Did you mean 'x'?", "... (Possible options: a, b)".
_SUGGESTION = re.compile(
    r"\.?\s*(?:Did you mean (?P<mean>.+?)\?|\(Possible options: (?P<options>.+)\))$"
)


def _one_line(message: str) -> str:
    return " ".join(message.split())


def _option_names(exc: typer.TyperException) -> list[str]:
    """The options of the command a usage error belongs to (none if unknown)."""
    command = getattr(getattr(exc, "ctx", None), "command", None)
    names: list[str] = []
    for param in getattr(command, "params", ()):
        names += [
            o
            for o in (*getattr(param, "opts", ()), *getattr(param, "secondary_opts", ()))
            if o.startswith("-")
        ]
    return names


def _usage_message(exc: typer.TyperException) -> str:
    """Typer's message on one line, its suggestion as ``(did you mean --k?)``."""
    message = _one_line(exc.format_message())
    wrong = getattr(exc, "option_name", None)
    same = [o for o in _option_names(exc) if isinstance(wrong, str) and o.lower() == wrong.lower()]
    match = _SUGGESTION.search(message)
    if match or same:
        head = message[: match.start()] if match else message
        if same:
            options = " or ".join(same)
        else:
            assert match is not None
            options = match.group("mean") or " or ".join(match.group("options").split(", "))
        message = f"{head.rstrip('.')} (did you mean {options}?)"
    return message


_INVALID = re.compile(r"^Invalid value for '(?P<flag>--?[\w-]+)'(?: / '[^']*')?: (?P<why>.+)$")


def _with_value(message: str, args: Sequence[str]) -> str:
    """``Invalid value for '--samples': Input should be ...`` as ``--samples = '0':
    expected ...``, the value taken from the command line (typer's message omits it)."""
    match = _INVALID.match(message)
    if match is None:
        return message
    flag, why = match.group("flag"), match.group("why")
    value = None
    for i, token in enumerate(args):
        if token == flag and i + 1 < len(args):
            value = args[i + 1]
        elif token.startswith(flag + "="):
            value = token[len(flag) + 1 :]
    if value is None:
        return message
    why = re.sub(r"^Input should be ", "", why)
    if why.startswith(("greater", "less")):
        why = "a value " + why
    return f"{flag} = {value!r}: expected {why[0].lower() + why[1:]}"


def _fail(message: str, status: int, *, internal: bool = False) -> int:
    if os.environ.get("EHSD_DEBUG") == "1":
        traceback.print_exc()
    kind = "internal error" if internal else "error"
    sys.stderr.write(f"ehsd: {kind}: {_one_line(message)}\n")
    return status


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``ehsd`` with ``argv`` (default ``sys.argv[1:]``).

    Returns the exit status: 0 on success (an unstable design included), 2 for a wrong
    configuration, flag or value, 3 when ``ehsd tune`` finds no feasible design, 1 for
    an internal error.
    """
    args = sys.argv[1:] if argv is None else list(argv)
    command = typer.main.get_command(app)
    try:
        status = command.main(args=args, prog_name="ehsd", standalone_mode=False)
    except typer.TyperException as exc:  # typer's usage errors: unknown option, ...
        return _fail(_with_value(_usage_message(exc), args), 2)
    except typer.Abort:
        return _fail("aborted", 130)
    except ehsd.EhsdError as exc:
        return _fail(str(exc), 2)
    except BrokenPipeError:
        # the reader went away (``ehsd ... | head``): not an error worth a message
        # (point stdout at devnull so the flush at exit does not fail again)
        with contextlib.suppress(OSError, ValueError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except Exception as exc:
        return _fail(f"{type(exc).__name__}: {exc}", 1, internal=True)
    return status if isinstance(status, int) else 0
