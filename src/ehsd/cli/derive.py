"""``ehsd derive``: the paper's nine linear parameters from the physical drive."""

from __future__ import annotations

import contextlib
import io
import math
import sys
from typing import Annotated, Any

import typer

from ehsd import __version__
from ehsd.cli.app import command
from ehsd.cli.limits import gain_limit_line, gain_limit_record
from ehsd.cli.options import JsonOpt, OutputFileOpt, QuietOpt
from ehsd.cli.output import note, print_json
from ehsd.config.document import Config, load_config
from ehsd.config.physical import field_keys
from ehsd.errors import ConfigError
from ehsd.model.physical import PHYSICAL_KEYS, Derivation, derive, physical_preset
from ehsd.report.files import atomic_write, check_output_path
from ehsd.report.text import fmt

__all__ = ["derive_command", "drive_toml"]

_EXAMPLES = """Examples:

\b
  ehsd derive                             # the physical preset paper: the paper's drive
  ehsd derive examples/feed-drive.toml
  ehsd derive examples/feed-drive.toml --json
  ehsd derive examples/feed-drive.toml --toml -o feed-linear.toml
"""

#: The built-in physical drive ``ehsd derive`` uses without a CONFIG.
_PRESET = "paper"


def _configuration(
    path: str | None, quiet: bool
) -> tuple[Config, Derivation, dict[str, tuple[str, ...]]]:
    """The configuration, its derivation and the keys each physical field comes from; its
    notes (but the derivation's warnings, which the output lists) on stderr."""
    if path is None:
        drive = physical_preset(_PRESET)
        config = Config(physical=drive, source=f"physical preset {_PRESET}")
        return config, derive(drive), {name: (key,) for name, key in PHYSICAL_KEYS.items()}
    config = load_config(path)
    if config.physical is None:
        raise ConfigError(
            f"{path} has no physical sections; describe the drive by [supply], [fluid], "
            f'[valve], [cylinder], [load], [gauge] and [amplifier], or [physical] preset = "'
            f'{_PRESET}" (see examples/paper-physical.toml)'
        )
    derivation = derive(config.physical)
    derived = {f"{config.source}: {line}" for line in derivation.warnings}
    for line in config.notes:
        if line not in derived:
            note(f"note: {line}", quiet)
    return config, derivation, field_keys(config.raw, config.source)


def _record(config: Config, derivation: Derivation) -> dict[str, Any]:
    p = derivation.physical
    record: dict[str, Any] = {"source": config.source}
    record.update(derivation.as_dict())
    rule = 2.0 * derivation.zeta_h * derivation.omega_h
    record.update(gain_limit_record(derivation.drive, config.link))
    record.update(
        D_EHSD=float(derivation.drive.D_EHSD),
        rule_of_thumb=rule,
        physical=p.as_dict(),
        physical_units=dict(p.UNITS),
    )
    return record


def drive_toml(derivation: Derivation, source: str) -> str:
    """The ``[drive]`` section of the derived linear model: all nine parameters, SI, with
    every digit of the float (loaded, it gives the same :class:`DriveParameters`).

    Parameters
    ----------
    derivation
        The derivation (:func:`ehsd.model.physical.derive`).
    source
        Where the physical drive came from, for the header comment.
    """
    lines = [
        f"# The linear model of {source}, derived by ehsd {__version__} (ehsd derive --toml):",
        "# the paper's nine parameters in SI units, every digit kept.",
    ]
    lines += [f"# warning: {w}" for w in derivation.warnings]
    lines.append("[drive]")
    for row in derivation.parameters:
        value = repr(float(row.value))
        lines.append(f'{row.name} = "{value} {row.unit}"' if row.unit else f"{row.name} = {value}")
    return "\n".join(lines) + "\n"


def _text(config: Config, derivation: Derivation, keys: dict[str, tuple[str, ...]]) -> str:
    p = derivation.physical
    op = derivation.operating_point
    f = {k: float(v) for k, v in p.as_dict().items()}  # type: ignore[arg-type]
    lines = [
        f"physical drive: {config.source}",
        f"operating point: at rest mid-stroke, y = {fmt(float(op.y[0]))} m; spool x = "
        f"{fmt(float(op.x[0]), 4)} of the rated stroke; p_A = {fmt(float(op.p_A[0]) / 1e6, 5)} "
        f"MPa, p_B = {fmt(float(op.p_B[0]) / 1e6, 5)} MPa",
        "",
        "The linear model (the paper's Fig. 2), each parameter with its formula and its inputs:",
    ]
    width = max(len(row.name) for row in derivation.parameters)
    for row in derivation.parameters:
        unit = f" {row.unit}" if row.unit else ""
        head = f"  {row.name:<{width}} = {fmt(row.value)}{unit}"
        if row.textbook is not None:
            ratio = row.value / row.textbook
            head += f"   (Merritt {fmt(row.textbook)}{unit}, ratio {fmt(ratio, 5)})"
        lines.append(head)
        lines.append(f"  {'':<{width}}   {row.formula}")
        sources: list[str] = []
        for name in row.inputs:
            sources += [k for k in keys[name] if k not in sources]
        lines.append(f"  {'':<{width}}   from {', '.join(sources)}")
    rule = 2.0 * derivation.zeta_h * derivation.omega_h
    D = float(derivation.drive.D_EHSD)
    verdict = "below it" if D <= rule else "ABOVE it: the uncorrected loop is poorly damped"
    Q_max = float(p.Q_max)
    lines += [
        "",
        f"hydraulic natural frequency omega_h = {fmt(derivation.omega_h)} rad/s "
        f"({fmt(derivation.omega_h / (2 * math.pi), 5)} Hz), damping zeta_h = "
        f"{fmt(derivation.zeta_h, 5)} (Merritt's formulas)",
        f"static factor kappa = 1 + b·K_ce/A² = {fmt(derivation.kappa, 8)}: the exact "
        "linearisation gives k_Qi/kappa, T_c and zeta_c over sqrt(kappa) (symmetric cylinder)",
        f"D_EHSD = k_eb·k_Qi·k_fb/F = {fmt(D)} 1/s; rule of thumb 2·zeta_h·omega_h = "
        f"{fmt(rule)} 1/s: {verdict}",
        gain_limit_line(derivation.drive, config.link),
        f"largest flow Q_max = {fmt(Q_max * 60e3, 5)} L/min ({fmt(Q_max)} m^3/s) at I_max = "
        f"{fmt(f['I_max'])} A; velocity limit Q_max/A_A = {fmt(Q_max / f['A_A'] * 1e3, 5)} mm/s",
        f"fold error {derivation.fold_error:.2g} (the folded third-order block against the "
        "full linearised cylinder, largest relative difference over frequency)",
    ]
    lines += [f"warning: {w}" for w in derivation.warnings] or ["warnings: none"]
    return "\n".join(lines) + "\n"


@command("derive", epilog=_EXAMPLES)
def derive_command(
    config: Annotated[
        str | None,
        typer.Argument(
            metavar="CONFIG",
            help="TOML file with the physical sections (default: the physical preset paper).",
            show_default=False,
        ),
    ] = None,
    json_out: JsonOpt = False,
    toml_out: Annotated[
        bool, typer.Option("--toml", help="Print the derived [drive] section as TOML.")
    ] = False,
    output: OutputFileOpt = None,
    quiet: QuietOpt = False,
) -> None:
    """Derive the paper's nine linear parameters from the physical drive.

    Prints each parameter with its value, unit, formula, the textbook (Merritt) value
    where the exact linearisation differs from it, and the keys of CONFIG it comes from;
    then the hydraulic natural frequency and damping, the static factor kappa, D_EHSD
    against the rule of thumb 2·zeta_h·omega_h, the largest flow and velocity, the fold
    error and the warnings.  With --toml the [drive] section that gives the same linear
    model; with --json one JSON object.  Every other command uses this derived model
    when CONFIG has physical sections.
    """
    if json_out and toml_out:
        raise ConfigError("--json and --toml cannot be combined")
    if output is not None:
        check_output_path(output, what="--output")
    cfg, derivation, keys = _configuration(config, quiet)
    if json_out:
        buffer = io.StringIO()
        with contextlib.redirect_stdout(buffer):
            print_json(_record(cfg, derivation))
        text = buffer.getvalue()
    elif toml_out:
        text = drive_toml(derivation, cfg.source)
    elif quiet and output is None:
        return
    else:
        text = _text(cfg, derivation, keys)
    if output is None:
        sys.stdout.write(text)
        return
    written = atomic_write(output, text, what="--output")
    for line in derivation.warnings:
        note(f"note: {cfg.source}: {line}", quiet)
    note(f"wrote {written}", quiet)
