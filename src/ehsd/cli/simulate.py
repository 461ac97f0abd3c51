"""``ehsd simulate``: the step response of one design and its transient quality."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any

import numpy as np
import typer

import ehsd
from ehsd.cli.app import command
from ehsd.cli.options import (
    BandOpt,
    ConfigArg,
    JsonOpt,
    KOpt,
    QuietOpt,
    ReversalOpt,
    StepOpt,
    TinOpt,
    TOpt,
    configure,
)
from ehsd.cli.output import console, note, print_json
from ehsd.compute.metrics import METRIC, in_view
from ehsd.compute.quality import MAX_INTERVALS
from ehsd.compute.reversal import tolerance_text
from ehsd.report.files import check_output_path
from ehsd.report.text import fmt, link_label

__all__ = ["simulate"]

_EXAMPLES = """Examples:

\b
  ehsd simulate                           # the paper's drive and link
  ehsd simulate --k 1 --T 0               # no derivative action: monotonic, slow
  ehsd simulate drive.toml --T "25 ms" --json
  ehsd simulate --band "5 %" --plot step.png
  ehsd simulate --ramp "10 V/s"           # adds the steady ramp following error
"""


def _record(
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


def _print(config: ehsd.Config, record: Mapping[str, Any]) -> None:
    from rich.table import Table

    out = console()
    drive = record["drive"]
    out.print(f"link: {link_label(config.link)}")
    out.print(
        f"drive: {config.source}; D_EHSD = {fmt(drive['D_EHSD'])} 1/s, "
        f"k_yu = {fmt(drive['k_yu'])} m/V, T_min = {fmt(drive['T_min'])} s"
    )
    out.print(
        f"input: step ΔU = {fmt(config.step)} V; band ±{fmt(100 * config.band)} %, "
        f"reversal tolerance {tolerance_text(config.reversal_tol)}"
    )
    if not record["stable"]:
        unstable = sum(1 for re_, _ in record["poles"] if re_ >= 0)
        out.print(
            f"unstable: {unstable} closed-loop pole(s) in the right half-plane; "
            "no transient figures"
        )
    else:
        figures = Table(title="Step response", title_justify="left")
        figures.add_column("figure")
        figures.add_column("value", justify="right")
        figures.add_column("unit")
        resolved = record["character"] != "unresolved"
        for m in in_view("simulate", "step"):
            value = record[m.name]
            shown = fmt(value)
            if m.name == "peak_time" and value is None and resolved:
                shown = "— (no overshoot)"
            if m.kind == "count" and not resolved:
                shown = "—"
            figures.add_row(m.heading(config.band), shown, m.display_unit)
        if "ramp_following_error" in record:
            m = METRIC["ramp_following_error"]
            figures.add_row(
                f"{m.label} ({fmt(config.ramp)} V/s)",
                fmt(record["ramp_following_error"]),
                m.display_unit,
            )
        out.print(figures)
        if record["character"] == "unresolved":
            re_all = [abs(re_) for re_, _ in record["poles"]]
            out.print(
                "unresolved: the figures are not computed: the slowest mode (decay "
                f"{fmt(min(re_all), 4)} 1/s) is too slow next to the fastest "
                f"({fmt(max(re_all), 4)} 1/s) for the internal grid "
                f"(over {MAX_INTERVALS} sample intervals)"
            )
    poles = Table(title="Closed-loop poles", title_justify="left")
    headers = ["#", "re [1/s]", "im [rad/s]", "ωn [rad/s]", "ζ"]
    for header in headers if record["stable"] else [*headers, ""]:
        poles.add_column(header, justify="right")
    for i, ((re_, im), wn, zeta) in enumerate(
        zip(record["poles"], record["natural_frequency"], record["damping"], strict=True), 1
    ):
        cells = [str(i), fmt(re_), fmt(im), fmt(wn), fmt(zeta, 4)]
        if not record["stable"]:
            cells.append("unstable" if re_ >= 0 else "")
        poles.add_row(*cells)
    out.print(poles)


@command("simulate", epilog=_EXAMPLES)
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
    from ehsd.report.plots import FIGURE_FORMATS

    if plot is not None:
        check_output_path(plot, what="--plot", suffixes=FIGURE_FORMATS)
    cfg = configure(
        config, k=k, T=T, T_in=T_in, step=step, ramp=ramp, band=band, reversal_tol=reversal_tol
    )
    quality = ehsd.step_quality(
        cfg.drive, cfg.link, step=cfg.step, band=cfg.band, reversal_tol=cfg.reversal_tol
    )
    record = _record(cfg, quality, ehsd.poles(cfg.drive, cfg.link))
    if plot is not None:
        from ehsd.report.plots import save_figure, step_figure

        response = ehsd.step_response(cfg.drive, cfg.link, step=cfg.step)
        title = f"Step response, ΔU = {fmt(cfg.step)} V"
        if not record["stable"]:
            title += " (unstable)"
        figure = step_figure(
            [(link_label(cfg.link), response)],
            title=title,
            steady_state=record["steady_state"],
            band=cfg.band,
            velocity=True,
        )
        written = save_figure(figure, plot, what="--plot")
        note(f"wrote {written}", quiet)
    if json_out:
        print_json(record)
    elif not quiet:
        _print(cfg, record)
