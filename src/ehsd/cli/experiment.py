"""``ehsd identify --design-experiment``: the test signal sized to the valve, with the
intervals it is expected to give (:func:`ehsd.identification.experiment.design_experiment`)."""

from __future__ import annotations

import math
import sys
from typing import Any

from ehsd.cli.output import note, print_json
from ehsd.config.document import Config, load_config
from ehsd.config.units import to_si
from ehsd.errors import ConfigError
from ehsd.identification.experiment import SIGNALS, ExperimentDesign, design_experiment
from ehsd.identification.linear import DEFAULT_FREE
from ehsd.model.parameters import DRIVE_UNITS
from ehsd.report.files import atomic_write, check_output_path
from ehsd.report.text import fmt, link_label

__all__ = ["ExperimentFlags", "design_command"]

#: A typical servo valve's current limit [A], when nothing says the valve's.
_TYPICAL_I_MAX = 1.0


class ExperimentFlags:
    """The flags of the design, as written (strings with units)."""

    def __init__(
        self,
        signal: str,
        duration: str,
        rate: str,
        band: str | None,
        noise: str,
        current_limit: str | None,
    ) -> None:
        if signal not in SIGNALS:
            raise ConfigError(f"--signal {signal!r}: expected one of {', '.join(SIGNALS)}")
        self.signal = signal
        self.duration = to_si("--duration", duration, "s")
        self.rate = to_si("--rate", rate, "Hz")
        self.noise = to_si("--noise", noise, "m")
        self.current_limit = (
            None if current_limit is None else to_si("--current-limit", current_limit, "A")
        )
        self.band = None if band is None else _band(band)


def _band(text: str) -> tuple[float, float]:
    """``LOW:HIGH`` with a unit at the end or on each (``"0.5:150 Hz"``)."""
    low, sep, high = text.partition(":")
    if not sep:
        raise ConfigError(f"--band {text!r}: expected LOW:HIGH, e.g. --band '0.5:150 Hz'")
    unit = high.strip().split()[-1] if len(high.split()) > 1 else ""
    if unit and len(low.split()) == 1:
        low = f"{low} {unit}"
    return to_si("--band", low, "Hz"), to_si("--band", high, "Hz")


def _limits(cfg: Config, flags: ExperimentFlags) -> tuple[float, float | None, float, str]:
    """The current, flow and travel limits and where the current's comes from."""
    if cfg.physical is not None:
        p = cfg.physical
        current = flags.current_limit or float(p.I_max)
        origin = "--current-limit" if flags.current_limit else "the physical drive's I_max"
        return current, float(p.Q_max), 0.25 * float(p.stroke), origin
    if flags.current_limit is not None:
        return flags.current_limit, None, math.inf, "--current-limit"
    return _TYPICAL_I_MAX, None, math.inf, "a typical servo valve's; give --current-limit"


def design_text(design: ExperimentDesign, cfg: Config, origin: str, samples: int) -> str:
    """What the design prints."""
    d = design
    lines = [
        f"test signal: {d.kind}, {fmt(d.band[0], 4)}–{fmt(d.band[1], 4)} Hz, "
        f"{samples} samples at {fmt(1 / float(d.t[1] - d.t[0]), 6)} Hz; peak command "
        f"{fmt(d.amplitude, 4)} V",
        f"link in the loop during the test: {link_label(cfg.link)}",
        f"sized by the valve's {d.bound}: peak current {fmt(d.peaks['current'], 4)} A of "
        f"{fmt(d.limits['current'], 4)} A ({origin}), flow {fmt(d.peaks['flow'] * 6e4, 4)} of "
        f"{fmt(d.limits['flow'] * 6e4, 4)} L/min, travel {fmt(d.peaks['travel'] * 1e3, 4)} mm",
        f"expected 95 % intervals, with {fmt(d.noise * 1e6, 3)} µm of position noise:",
    ]
    for name, value, rel in zip(d.names, d.values, d.relative, strict=True):
        unit = DRIVE_UNITS[name]
        lines.append(f"  {name:<7} {fmt(value, 5):>11} {unit or '-':<10} ±{fmt(100 * rel, 3)} %")
    return "\n".join(lines) + "\n"


def _record(design: ExperimentDesign, origin: str) -> dict[str, Any]:
    d = design
    return {
        "signal": d.kind,
        "band_hz": list(d.band),
        "samples": int(d.t.size),
        "sample_rate_hz": 1 / float(d.t[1] - d.t[0]),
        "amplitude_v": d.amplitude,
        "peaks": d.peaks,
        "limits": {k: (v if math.isfinite(v) else None) for k, v in d.limits.items()},
        "bound_by": d.bound,
        "current_limit_from": origin,
        "noise_m": d.noise,
        "expected_relative_95": dict(zip(d.names, map(float, d.relative), strict=True)),
    }


def design_command(
    config: str | None,
    flags: ExperimentFlags,
    free: tuple[str, ...] | None,
    output: str | None,
    json_out: bool,
    quiet: bool,
) -> None:
    """Design the test, print it, write its CSV to ``output``."""
    if output is None:
        raise ConfigError("--design-experiment writes the test signal: give -o FILE.csv")
    check_output_path(output, what="--output")
    cfg = Config() if config is None else load_config(config)
    current, flow, travel, origin = _limits(cfg, flags)
    design = design_experiment(
        cfg.drive, cfg.link, kind=flags.signal, duration=flags.duration, rate=flags.rate,
        band=flags.band, noise=flags.noise, current_limit=current, flow_limit=flow,
        travel_limit=travel, free=DEFAULT_FREE if free is None else free,
    )  # fmt: skip
    if json_out:
        print_json(_record(design, origin))
    elif not quiet:
        sys.stdout.write(design_text(design, cfg, origin, design.t.size))
    written = atomic_write(output, design.csv(), what="--output")
    note(f"wrote {written}", quiet)
