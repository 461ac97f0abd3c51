"""``ehsd simulate``: the step response of one design and its transient quality."""

from __future__ import annotations

import contextlib
import io
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Annotated, Any

import numpy as np
import typer

import ehsd
from ehsd.cli import options as opt
from ehsd.cli.app import command
from ehsd.cli.limits import gain_limit_line, gain_limit_record, travel_warning
from ehsd.cli.output import console, note, print_json
from ehsd.compute.metrics import METRIC, in_view
from ehsd.compute.quality import MAX_INTERVALS
from ehsd.compute.reversal import Relative, ReversalTol, tolerance_text
from ehsd.config import requests
from ehsd.config.document import Config
from ehsd.errors import ConfigError, ParameterError
from ehsd.report.files import atomic_write, check_output_path
from ehsd.report.text import fmt, link_label

if TYPE_CHECKING:
    from ehsd.compute.nonlinear import NonlinearFigures, NonlinearResponse

__all__ = ["nonlinear_record", "simulate", "verdict"]

_RAMP_HELP = "Ramp rate [V/s]: also report the following error."
_NONLINEAR_HELP = (
    "Simulate the physical drive (current limit, spool stop, orifices, chambers, friction) "
    "beside the linear model; needs physical sections in CONFIG (without CONFIG: the "
    "physical preset paper)."
)
_T_END_HELP = (
    "With --nonlinear: the simulated span [s], e.g. '5 s' (default: the slew at Q_max/A and "
    "the loop's settling, after the last load change; 4 times that if the response has "
    "not settled)."
)
_PLOT_HELP = "Write the step response as .png or .svg."

_EXAMPLES = """Examples:

\b
  ehsd simulate                           # the paper's drive and link
  ehsd simulate --k 1 --T 0               # no derivative action: monotonic, slow
  ehsd simulate drive.toml --T "25 ms" --json
  ehsd simulate --band "5 %" --plot step.png
  ehsd simulate --ramp "10 V/s"           # adds the steady ramp following error
  ehsd simulate examples/paper-physical.toml --nonlinear --plot step.png
  ehsd simulate examples/paper-physical.toml --nonlinear --no-current-limit --step "2.7 mV"
  ehsd simulate --T-in "0.117 ms" --sample-time "200 us" --delay   # the link as a controller
"""

#: The physical drive ``simulate --nonlinear`` uses without a CONFIG (as ``ehsd derive``).
_PHYSICAL_PRESET = "paper"
#: Samples of the nonlinear response drawn by ``--plot`` (dense enough for a zoom on the
#: linear transient, which can be a hundred times faster).
_PLOT_SAMPLES = 20001
#: The verdict names an overshoot larger than the linear one by this [percentage points].
_OVERSHOOT_POINTS = 1.0
#: How much longer the default span becomes, once, when the response has not settled.
_LONGER = 4.0
#: A linear figure "holds" on the physical drive within this relative difference.
_HOLDS = 0.10
#: The current saturates "for the travel" (a rate-limited step) when it is beyond I_max
#: for this fraction of the settling time and the piston reaches this fraction of Q_max/A.
_RATE_LIMITED = (0.5, 0.8)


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
    record.update(gain_limit_record(config.drive, config.link))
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
    if "sampling" in record:
        from ehsd.design.sampling import Sampling

        s = record["sampling"]
        built = Sampling(s["sample_time"], s["discretisation"], s["delay"]).describe()
        out.print(
            f"the link as built: {built} (the figures and the poles in z: the sampled "
            "loop's; the poles in s: the continuous loop's)"
        )
    out.print(
        f"drive: {config.source}; D_EHSD = {fmt(drive['D_EHSD'])} 1/s, "
        f"k_yu = {fmt(drive['k_yu'])} m/V, T_min = {fmt(drive['T_min'])} s"
    )
    out.print(
        f"input: step ΔU = {fmt(config.step)} V; band ±{fmt(100 * config.band)} %, "
        f"reversal tolerance {tolerance_text(config.reversal_tol)}"
    )
    limit = gain_limit_line(config.drive, config.link)
    if "sampling" in record:
        limit += " (of the continuous loop; the sampled loop's poles are below)"
    out.print(limit)
    if not record["stable"] and "sampled_poles" in record:
        from ehsd.cli.digital import unstable_text

        for line in unstable_text(config, record):
            out.print(line)
    elif not record["stable"]:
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
    if "sampled_poles" in record:
        from ehsd.cli.digital import print_sampled_poles

        print_sampled_poles(out, record)
    continuous = all(re_ < 0 for re_, _ in record["poles"]) if "sampling" in record else None
    poles = Table(title="Closed-loop poles", title_justify="left")
    headers = ["#", "re [1/s]", "im [rad/s]", "ωn [rad/s]", "ζ"]
    marked = not (record["stable"] if continuous is None else continuous)
    for header in [*headers, ""] if marked else headers:
        poles.add_column(header, justify="right")
    for i, ((re_, im), wn, zeta) in enumerate(
        zip(record["poles"], record["natural_frequency"], record["damping"], strict=True), 1
    ):
        cells = [str(i), fmt(re_), fmt(im), fmt(wn), fmt(zeta, 4)]
        if marked:
            cells.append("unstable" if re_ >= 0 else "")
        poles.add_row(*cells)
    out.print(poles)


# --------------------------------------------------------------------------- nonlinear


def _reversal_length(tol: ReversalTol, travel: float) -> float:
    """The back travel allowed by the machining rule "no reversal" [m]."""
    return tol.of(travel) if isinstance(tol, Relative) else float(tol)


def nonlinear_record(
    config: Config,
    figures: NonlinearFigures,
    quality: ehsd.StepQuality,
    *,
    limit_current: bool,
) -> dict[str, Any]:
    """The figures of ``simulate --nonlinear`` as plain SI values: the nonlinear ones
    (:meth:`NonlinearFigures.item`), the linear ones of the same design
    (:meth:`StepQuality.record`), each with ``no_reversal``, the drive's limits and the
    verdict (:func:`verdict`)."""
    physical = config.physical
    assert physical is not None
    travel = config.step / float(physical.k_fb)
    allowed = _reversal_length(config.reversal_tol, travel)
    nonlinear: dict[str, Any] = dict(figures.item())
    nonlinear["no_reversal"] = bool(nonlinear["back_travel"] <= allowed)
    linear = quality.record()
    back = linear["max_back_travel"]
    linear["no_reversal"] = None if back is None else bool(back <= allowed)
    q_max = float(physical.Q_max)
    load = config.load
    record: dict[str, Any] = {
        "source": config.source,
        "link": config.link.describe(),
        "step": config.step,
        "travel": travel,
        "band": config.band,
        "reversal_tol": allowed,
        "limit_current": limit_current,
        "I_max": float(physical.I_max),
        "Q_max": q_max,
        "velocity_limit": q_max / float(physical.A_A),
        "F_L": float(physical.F_L),
        **_impulse(config, physical, limit_current),
        **gain_limit_record(config.drive, config.link),
        "load": None if load is None else {"times": load.times, "forces": load.forces},
        "linear": linear,
        "nonlinear": nonlinear,
    }
    record["verdict"] = verdict(record)
    return record


def _impulse(config: Config, physical: Any, limit_current: bool) -> dict[str, Any]:
    """The ideal derivative's impulse at the step: ``derivative_jump``, the jump of the
    winding's current the linear model has at t = 0 [A] (0 without an ideal derivative:
    a link with an inertia has none), and ``impulse_clipped``, whether the current limit
    left nothing of it."""
    E = float(np.asarray(config.link.realise().E).ravel()[0])
    jump = float(physical.k_eb) * E * config.step / float(physical.T_cw)
    return {"derivative_jump": jump, "impulse_clipped": bool(limit_current and E != 0)}


def _change(before: float, after: float) -> str:
    """``(+3.1 %)`` or ``(103×)``: how much ``after`` differs from ``before``."""
    ratio = after / before
    if ratio >= 2.0 or ratio <= 0.5:
        return f"({fmt(ratio, 3)}×)"
    return f"({100 * (ratio - 1):+.2g} %)"


def verdict(record: Mapping[str, Any]) -> str:
    """One sentence: what the physical drive's limits do to the linear figures.

    ``record`` is :func:`nonlinear_record`'s.  The sentence names the saturation of the
    current (and the rate limit ``Q_max/A`` when the step is slewed at it), the settling
    time linear against nonlinear, the ideal derivative's impulse clipped by a current
    limit it otherwise stays within (a link without inertia, ``impulse_clipped``), an
    overshoot larger by more than a percentage point
    than the linear one (an integral action wound up in the saturation), "no reversal"
    holding on one model only, and a chamber that cavitates.
    """
    lin, nl = record["linear"], record["nonlinear"]
    ts_l, ts_n = lin["settling_time"], nl["settling_time"]
    settled = ts_n is not None and math.isfinite(ts_n)
    linear_ok = lin["stable"] and ts_l is not None and math.isfinite(ts_l)
    clauses: list[str] = []
    if nl["failed"]:
        clauses.append(
            f"the integrator stopped at its step limit ({int(nl['steps'])} steps) before "
            f"t_end = {fmt(nl['t_end'], 3)} s: the figures cover the part simulated"
        )
    i_max, asked = record["I_max"], nl["peak_command"]
    v_lim = record["velocity_limit"]
    if record["limit_current"] and nl["saturated_time"] > 0:
        fraction, reach = _RATE_LIMITED
        slewed = (
            settled
            and nl["saturated_time"] >= fraction * ts_n
            and nl["peak_velocity"] >= reach * v_lim
        )
        head = f"the current saturates for {fmt(nl['saturated_time'], 3)} s"
        if slewed:
            head += (
                f": the step is rate-limited near Q_max/A = {fmt(1e3 * v_lim, 3)} mm/s "
                f"(peak velocity {fmt(1e3 * nl['peak_velocity'], 3)} mm/s)"
            )
        else:
            head += f" (the block asks for up to {fmt(asked, 3)} A, I_max = {fmt(i_max, 3)} A)"
        clauses.append(head)
    elif record["limit_current"] and record.get("impulse_clipped"):
        clauses.append(
            f"the current limit clips the ideal derivative's impulse at the step to nothing "
            f"(an impulse of current no valve gives; the linear model's jump of the winding's "
            f"current to {fmt(abs(record['derivative_jump']), 3)} A at t = 0 is lost), the rest "
            f"stays within ±I_max = {fmt(i_max, 3)} A (peak {fmt(nl['peak_current'], 3)} A): "
            "a real PD's T_in > 0 spreads the impulse (--T-in)"
        )
    elif record["limit_current"]:
        clauses.append(
            f"the current stays within ±I_max = {fmt(i_max, 3)} A "
            f"(peak {fmt(nl['peak_current'], 3)} A)"
        )
    else:
        clauses.append(
            f"without the current limit the block asks for up to {fmt(asked, 3)} A "
            f"(I_max = {fmt(i_max, 3)} A)"
        )
    if not lin["stable"]:
        clauses.append("the linear model is unstable")
    if not settled:
        clauses.append(
            f"the nonlinear response does not settle within t_end = {fmt(nl['t_end'], 3)} s "
            f"(final error {fmt(nl['final_error'], 3)} m)"
        )
    elif not linear_ok:
        clauses.append(f"the physical drive settles in {fmt(ts_n, 3)} s")
    else:
        holds = abs(ts_n / ts_l - 1) <= _HOLDS
        if holds:
            clauses.append(
                f"the linear settling time holds: {fmt(ts_l, 3)} s linear, "
                f"{fmt(ts_n, 3)} s nonlinear {_change(ts_l, ts_n)}"
            )
        else:
            clauses.append(
                f"the linear settling time {fmt(ts_l, 3)} s becomes {fmt(ts_n, 3)} s "
                f"{_change(ts_l, ts_n)}"
            )
    over_l, over_n = lin["overshoot_percent"], nl["overshoot"]
    if linear_ok and over_l is not None and over_n is not None:
        if over_n - over_l > _OVERSHOOT_POINTS:
            clauses.append(f"the overshoot {fmt(over_l, 3)} % becomes {fmt(over_n, 3)} %")
    if lin["no_reversal"] is not None and lin["no_reversal"] != nl["no_reversal"]:
        tol = tolerance_text(record["reversal_tol"])
        back = tolerance_text(nl["back_travel"])
        if lin["no_reversal"]:
            clauses.append(
                f"no reversal holds on the linear model but not on the physical drive "
                f"(back travel {back} > {tol})"
            )
        else:
            clauses.append(
                f"no reversal fails on the linear model but holds on the physical drive "
                f"(back travel {back} ≤ {tol})"
            )
    if nl["cavitation"]:
        clauses.append(f"a chamber cavitates (lowest pressure {fmt(nl['p_min'] / 1e6, 3)} MPa)")
    return "; ".join(clauses)


def _print_nonlinear(config: Config, record: Mapping[str, Any]) -> None:
    from rich.table import Table

    out = console()
    lin, nl = record["linear"], record["nonlinear"]
    drive = config.drive
    out.print(f"link: {link_label(config.link)}")
    out.print(
        f"drive: {config.source} (physical); linear model D_EHSD = {fmt(drive.D_EHSD)} 1/s, "
        f"T_min = {fmt(drive.T_min)} s"
    )
    limit = f"±{fmt(record['I_max'])} A" if record["limit_current"] else "lifted"
    out.print(
        f"input: step ΔU = {fmt(config.step)} V (Δy = {fmt(record['travel'])} m); band "
        f"±{fmt(100 * config.band)} %, reversal tolerance {tolerance_text(config.reversal_tol)}"
        f"; current limit {limit}"
    )
    out.print(f"load: F_L = {fmt(record['F_L'])} N{_load_text(record['load'])}")
    out.print(gain_limit_line(drive, config.link) + " (of the linear model)")

    figures = Table(title="Step response, linear and nonlinear", title_justify="left")
    figures.add_column("figure")
    figures.add_column("linear", justify="right")
    figures.add_column("nonlinear", justify="right")
    figures.add_column("unit")
    stable = lin["stable"]
    rows = (
        ("settling_time", "settling_time"),
        ("rise_time", "rise_time"),
        ("overshoot_percent", "overshoot"),
        ("max_back_travel", "back_travel"),
    )
    for lin_name, nl_name in rows:
        m = METRIC[lin_name]
        shown = fmt(lin[lin_name]) if stable else "unstable"
        figures.add_row(m.heading(config.band), shown, fmt(nl[nl_name]), m.display_unit)
    tol = tolerance_text(config.reversal_tol)
    figures.add_row(
        f"no reversal (back travel ≤ {tol})", fmt(lin["no_reversal"]), fmt(nl["no_reversal"]), ""
    )
    out.print(figures)

    limits = Table(title="The physical drive's limits (nonlinear)", title_justify="left")
    limits.add_column("figure")
    limits.add_column("value", justify="right")
    limits.add_column("unit")
    limits.add_row("peak current", fmt(nl["peak_current"]), "A")
    limits.add_row("peak current asked by the block", fmt(nl["peak_command"]), "A")
    limits.add_row("time the command is beyond I_max", fmt(nl["saturated_time"]), "s")
    if record["derivative_jump"] != 0:
        fate = "clipped to nothing" if record["impulse_clipped"] else "a jump of the current"
        limits.add_row("the ideal derivative's impulse at the step", fate, "")
    limits.add_row("peak flow", fmt(60e3 * nl["peak_flow"]), "L/min")
    limits.add_row("peak velocity", fmt(1e3 * nl["peak_velocity"]), "mm/s")
    limits.add_row("velocity limit Q_max/A_A", fmt(1e3 * record["velocity_limit"]), "mm/s")
    limits.add_row("lowest chamber pressure (gauge)", fmt(nl["p_min"] / 1e6), "MPa")
    limits.add_row("highest chamber pressure (gauge)", fmt(nl["p_max"] / 1e6), "MPa")
    limits.add_row("cavitation", fmt(nl["cavitation"]), "")
    limits.add_row("final error y(t_end) - y_ss", fmt(nl["final_error"]), "m")
    limits.add_row("simulated span t_end", fmt(nl["t_end"]), "s")
    out.print(limits)
    out.print(f"verdict: {record['verdict']}")


def _load_text(load: Mapping[str, Any] | None) -> str:
    """The load change as the input line shows it (nothing without one)."""
    if load is None:
        return "; no load change"
    times, forces = load["times"], load["forces"]
    if len(times) == 2 and times[0] == times[1] and forces[0] == 0:
        return f", {fmt(forces[1])} N added at {fmt(times[0])} s (not in the linear model)"
    return (
        f", a table of {len(times)} rows from {fmt(times[0])} s to {fmt(times[-1])} s "
        f"(up to {fmt(max(forces, key=abs))} N; not in the linear model)"
    )


def _physical_config(path: str | None, cfg: Config) -> Config:
    """The configuration with a physical drive: without CONFIG the physical preset (the
    paper's drive described physically, as ``ehsd derive``), else CONFIG's own."""
    from ehsd.model.physical import physical_preset

    if path is None:
        physical = physical_preset(_PHYSICAL_PRESET)
        return Config(
            physical=physical,
            link=cfg.link,
            step=cfg.step,
            band=cfg.band,
            reversal_tol=cfg.reversal_tol,
            source=f"physical preset {_PHYSICAL_PRESET}",
        )
    requests.need_physical(cfg)
    return cfg


def _run_nonlinear(
    cfg: Config, *, t_end: float | None, limit_current: bool, samples: int, step_flag: str | None
) -> tuple[NonlinearFigures, NonlinearResponse | None]:
    """The nonlinear step of the configured design; a step that does not fit the stroke
    is one line naming where the step was written."""
    from ehsd.compute.nonlinear import nonlinear_step

    assert cfg.physical is not None

    def run(span: float | None, n: int) -> tuple[NonlinearFigures, NonlinearResponse | None]:
        try:
            return nonlinear_step(
                cfg.physical,  # type: ignore[arg-type]
                cfg.link,
                cfg.step,
                band=cfg.band,
                t_end=span,
                limit_current=limit_current,
                load=cfg.load,
                samples=n,
            )
        except ParameterError as exc:
            if exc.key != "input.step":
                raise
            if step_flag is not None:
                raise ConfigError(str(ParameterError("--step", step_flag, exc.expected))) from None
            written = _written_step(cfg)
            raise ConfigError(
                f"{cfg.source}: {ParameterError('input.step', written, exc.expected)}"
            ) from None

    if t_end is not None:
        return run(t_end, samples)
    figures, response = run(None, 0)
    span = float(np.asarray(figures.t_end).ravel()[0])
    if cfg.load is not None and cfg.load.times:
        # the default span follows the step; a load change later is seen, and recovered
        span += max(cfg.load.times)
        figures, response = run(span, 0)
    if not np.isfinite(figures.settling_time).all() and not figures.failed.any():
        # the default span is the slew and the loop's small-signal settling; an integral
        # action wound up in the saturation takes longer: give it that time, once
        span *= _LONGER
        figures, response = run(span, 0)
    return run(span, samples) if samples else (figures, response)


def _written_step(cfg: Config) -> object:
    """The step as the configuration writes it (its SI value if it does not)."""
    table = cfg.raw.get("input")
    if isinstance(table, Mapping) and "step" in table:
        return table["step"]
    return cfg.step


def _nonlinear_plot(
    cfg: Config,
    response: NonlinearResponse,
    record: Mapping[str, Any],
    path: str,
    quiet: bool,
) -> None:
    from ehsd.report.figures import nonlinear_figure, save_figure

    assert cfg.physical is not None
    linear = ehsd.step_response(cfg.drive, cfg.link, step=cfg.step, t=response.t)
    lin, nl = record["linear"], record["nonlinear"]
    settling = [t for t in (lin["settling_time"], nl["settling_time"]) if t is not None]
    zoom = None
    if len(settling) == 2 and max(settling) > 5 * min(settling):
        zoom = 3 * min(settling)  # the faster transient, drawn beside the whole span
    # the whole response until it has settled (and the load has changed), with room
    ends = [1.5 * max(settling)] if settling and nl["settling_time"] is not None else []
    if ends and cfg.load is not None and cfg.load.times:
        ends.append(1.2 * max(cfg.load.times))
    limit = "" if record["limit_current"] else ", current limit lifted"
    figure = nonlinear_figure(
        response,
        linear,
        I_max=float(cfg.physical.I_max) if record["limit_current"] else None,
        band=cfg.band,
        zoom=zoom,
        until=max(ends) if ends else None,
        marks=() if cfg.load is None else cfg.load.times,
        title=f"Step response of the physical drive, ΔU = {fmt(cfg.step)} V{limit}\n"
        f"{link_label(cfg.link)}",
    )
    written = save_figure(figure, path, what="--plot")
    note(f"wrote {written}", quiet)


def _simulate_nonlinear(
    path: str | None,
    cfg: Config,
    *,
    t_end: str | None,
    no_current_limit: bool,
    step_flag: str | None,
    plot: str | None,
    json_out: bool,
    quiet: bool,
    output: str | None,
) -> None:
    cfg = _physical_config(path, cfg)
    span = opt.time_flag("--t-end", t_end)
    limit_current = not no_current_limit
    figures, response = _run_nonlinear(
        cfg,
        t_end=span,
        limit_current=limit_current,
        samples=_PLOT_SAMPLES if plot is not None else 0,
        step_flag=step_flag,
    )
    quality = ehsd.step_quality(
        cfg.drive, cfg.link, step=cfg.step, band=cfg.band, reversal_tol=cfg.reversal_tol
    )
    record = nonlinear_record(cfg, figures, quality, limit_current=limit_current)
    simulated = record["nonlinear"]["t_end"]
    if cfg.load is not None and cfg.load.times and max(cfg.load.times) >= simulated:
        note(
            f"note: the load changes until {fmt(max(cfg.load.times))} s, beyond the simulated "
            f"span {fmt(simulated)} s (--t-end)",
            quiet,
        )
    if plot is not None:
        assert response is not None
        _nonlinear_plot(cfg, response, record, plot, quiet)
    _emit(
        output,
        quiet,
        json_out,
        lambda: print_json(record) if json_out else _print_nonlinear(cfg, record),
    )


def _emit(output: str | None, quiet: bool, json_out: bool, write: Any) -> None:
    """Call ``write()`` to print the results on stdout (JSON even when quiet, tables not),
    or into the file ``output``."""
    if output is None:
        if json_out or not quiet:
            write()
        return
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        write()
    written = atomic_write(output, buffer.getvalue(), what="--output")
    note(f"wrote {written}", quiet)


@command("simulate", epilog=_EXAMPLES)
@opt.with_design
@opt.with_sampling
def simulate(
    config: opt.ConfigArg = None,
    design: Mapping[str, str | None] | None = None,
    ramp: Annotated[str | None, typer.Option("--ramp", metavar="RATE", help=_RAMP_HELP)] = None,
    nonlinear: Annotated[bool, typer.Option("--nonlinear", help=_NONLINEAR_HELP)] = False,
    no_current_limit: opt.NoCurrentLimitOpt = False,
    t_end: Annotated[str | None, typer.Option("--t-end", metavar="TIME", help=_T_END_HELP)] = None,
    json_out: opt.JsonOpt = False,
    plot: Annotated[str | None, typer.Option("--plot", metavar="FILE", help=_PLOT_HELP)] = None,
    output: opt.OutputFileOpt = None,
    sampling: Mapping[str, Any] | None = None,
    quiet: opt.QuietOpt = False,
) -> None:
    """Simulate the step response of one design and report its transient quality.

    Prints the steady state, rise and settling time, overshoot, undershoot, peak,
    velocity reversals, ITAE and ISE of the exact step response, and the closed-loop
    poles with their natural frequency and damping.  An unstable design is reported with
    its poles (exit status 0).

    With --nonlinear the physical drive of CONFIG is simulated (the current limit, the
    spool's stop, the orifices, both chambers, friction and end stops;
    ehsd.compute.nonlinear.nonlinear_step): its settling and rise time, overshoot and
    back travel beside the linear model's, the peak current and how long the command
    was beyond I_max, the peak flow and velocity, the chamber pressures, cavitation,
    the final error, and a verdict.  [load] step and step_time, or table, change the
    load force during the response (not in the linear model).

    With --sample-time (or [link] sample_time) the link is a digital controller: the
    error sampled every T_s, the link's law discretised (--discretisation), its output
    held, optionally one sample of computation delay (--delay); the figures are those of
    the exactly simulated sampled-data loop, its verdict and poles in z those of its
    transition matrix (followed by the continuous loop's poles in s).
    """
    from ehsd.report.figures import FIGURE_FORMATS

    opt.only_with_nonlinear(nonlinear, no_current_limit, t_end)
    if nonlinear and ramp is not None:
        raise ConfigError("--ramp applies only without --nonlinear (a linear figure)")
    if plot is not None:
        check_output_path(plot, what="--plot", suffixes=FIGURE_FORMATS)
    if output is not None:
        check_output_path(output, what="--output")
    given = dict(design or {})  # checked in this order: the first wrong flag is reported
    given = {
        **{name: given.pop(name, None) for name in ("k", "T", "T_in", "step")},
        "ramp": ramp,
        **given,
    }
    cfg = opt.configure(config, **given)
    digital = requests.sampling(cfg, **(sampling or {}))
    if digital is not None and nonlinear:
        raise ConfigError("--sample-time and --nonlinear cannot be combined")
    if nonlinear:
        _simulate_nonlinear(
            config,
            cfg,
            t_end=t_end,
            no_current_limit=no_current_limit,
            step_flag=given["step"],
            plot=plot,
            json_out=json_out,
            quiet=quiet,
            output=output,
        )
        return
    opts: dict[str, Any] = {"step": cfg.step, "band": cfg.band, "reversal_tol": cfg.reversal_tol}
    quality = (
        ehsd.step_quality(cfg.drive, cfg.link, **opts)
        if digital is None
        else digital.quality(cfg.drive, cfg.link, **opts)
    )
    record = _record(cfg, quality, ehsd.poles(cfg.drive, cfg.link))
    if digital is not None:
        from ehsd.cli.digital import sampled_record

        record["sampling"] = digital.to_dict()
        record.update(sampled_record(cfg, digital))
    if plot is not None:
        from ehsd.report.figures import save_figure, step_figure

        response = ehsd.step_response(cfg.drive, cfg.link, step=cfg.step)
        if digital is not None:
            from ehsd.compute.sampled import sampled_step_response
            from ehsd.compute.simulation import Response

            sampled = sampled_step_response(
                cfg.drive,
                cfg.link,
                response.t,
                sample_time=digital.sample_time,
                method=digital.method,
                delay=digital.delay,
                step=cfg.step,
            )
            response = Response(response.t, response.u, sampled.y, sampled.v)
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
    if (warning := travel_warning(cfg, record)) is not None:
        note(warning, quiet)
    _emit(output, quiet, json_out, lambda: print_json(record) if json_out else _print(cfg, record))
