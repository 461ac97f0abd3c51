"""``ehsd identify``: the drive's linear model from its own measurements (:func:`ehsd.identify`)."""

from __future__ import annotations

import sys
from pathlib import Path

from ehsd.cli.app import command
from ehsd.cli.identify_options import (
    BandOpt,
    ConfigOpt,
    CurrentLimitOpt,
    DataOpt,
    DelayOpt,
    DesignOpt,
    DurationOpt,
    FixOpt,
    FreeOpt,
    IntersampleOpt,
    NoiseOpt,
    OutputOpt,
    ProfileOpt,
    RateOpt,
    ReportOpt,
    ResampleOpt,
    SignalOpt,
    StartsOpt,
    ValidateOpt,
)
from ehsd.cli.options import ForceOpt, JsonOpt, QuietOpt
from ehsd.cli.output import note, print_json
from ehsd.config.units import to_si
from ehsd.errors import ConfigError
from ehsd.identification.api import PROFILE_ABOVE, Identification, identify
from ehsd.identification.linear import INTERSAMPLE, LINEAR
from ehsd.model.parameters import DRIVE_UNITS
from ehsd.report.files import atomic_write, check_output_directory, check_output_path
from ehsd.report.text import bound_text, fmt, link_label

__all__ = ["identification_text", "identify_command"]

_EXAMPLES = """Examples:

\b
  ehsd identify examples/identify/steps.csv --config examples/identify/rig.toml
  ehsd identify steps.csv --config rig.toml --validate step-down.csv -o identified.toml
  ehsd identify steps.csv --free T_c,zeta_c --fix F="91.5 cm^2" --json
  ehsd identify steps.csv -c rig.toml --delay auto   # the logger's dead time estimated
  ehsd identify bode.csv --config rig.toml     # a measured frequency response
  ehsd identify steps.csv -c rig.toml --validate down.csv --report id-report
  ehsd check-robust identified.toml            # the intervals as tolerances
  ehsd identify --design-experiment -c rig.toml -o test.csv   # the test to run first
"""


def _names(values: list[str] | None) -> tuple[str, ...] | None:
    """The --free names, repeated or comma-separated."""
    if not values:
        return None
    names = tuple(n.strip() for v in values for n in v.split(",") if n.strip())
    for name in names:
        if name not in LINEAR:
            raise ConfigError(f"--free {name}: expected names of {', '.join(LINEAR)}")
    return names


def _fixes(values: list[str] | None) -> dict[str, str]:
    """The --fix NAME=VALUE pairs."""
    out = {}
    for value in values or ():
        name, sep, text = value.partition("=")
        if not sep or name.strip() not in LINEAR or not text.strip():
            raise ConfigError(
                f"--fix {value!r}: expected NAME=VALUE with NAME of {', '.join(LINEAR)}, "
                "e.g. --fix F='91.5 cm^2'"
            )
        out[name.strip()] = text.strip()
    return out


def _delay_line(result: Identification) -> str:
    """The command's delay: as given, or estimated with the residuals around it."""
    d = result.delay
    head = f"  delay of the command: {d} samples ({fmt(d * result.sample_time * 1e3, 4)} ms)"
    if len(result.delay_profile) <= 1:
        return head + ", as given"
    sigma = dict(result.delay_profile)
    around = [f"{fmt(sigma[k] * 1e6, 3)} µm at {k}" for k in (d - 1, d + 1) if k in sigma]
    return f"{head}, estimated: residual {fmt(sigma[d] * 1e6, 3)} µm" + (
        f" against {' and '.join(around)}" if around else ""
    )


def identification_text(result: Identification) -> str:
    """The fit report: the parameters with their intervals, each file's fit, the verdict."""
    cfg = result.config
    fitted = [e for e in result.experiments if not e.held_out]
    samples = sum(e.samples for e in fitted)
    what = "log" if fitted[0].kind == "log" else fitted[0].kind
    lines = [
        f"identified: the {result.structure} structure (the paper's nine parameters), "
        f"{len(result.names)} free, from {len(fitted)} {what}{'s' if len(fitted) > 1 else ''} "
        f"({samples} samples)",
        f"link in the loop during the test: {link_label(cfg.link)}",
        f"search: {result.starts} starts, {result.agreeing} reached the best cost; "
        f"{result.nfev} batched simulations",
        "",
        f"  {'parameter':<9} {'start':>11} {'estimate':>12}   {'95 % interval':<34}"
        f"{'± %':>7}  unit",
    ]
    rows = zip(result.names, result.start, result.values, result.low, result.high, strict=True)
    for name, start, value, low, high in rows:
        half = 50.0 * (high - low) / value
        interval = f"[{fmt(low, 5)}, {fmt(high, 5)}]"
        flag = "  not determined" if name in result.unidentifiable else ""
        lines.append(
            f"  {name:<9} {fmt(start):>11} {fmt(value, 5):>12}   {interval:<34}"
            f"{half:>7.2g}  {DRIVE_UNITS[name] or '-'}{flag}"
        )
    lines.append(f"  intervals: {result.interval}; ± %: half the interval over the estimate")
    if result.profiled:
        lines.append(
            "  profile-likelihood 95 % intervals (no linearisation; where the Wald interval "
            f"is wider than ±{100 * PROFILE_ABOVE:g} % or the data cannot tell it apart):"
        )
        for name in result.profiled:
            j = result.names.index(name)
            low, high = float(result.profile_low[j]), float(result.profile_high[j])  # type: ignore[index]
            text = f"[{bound_text(low)}, {bound_text(high)}]"
            lines.append(f"    {name:<7} {text}")
    held = [n for n in LINEAR if n not in result.names]
    if held:
        shown = ", ".join(
            f"{n} = {fmt(float(getattr(cfg.drive, n)))} {DRIVE_UNITS[n]}".rstrip() for n in held
        )
        lines.append(f"  held: {shown}")
    if result.delay or len(result.delay_profile) > 1:
        lines.append(_delay_line(result))
    lines += ["", "fit (NRMSE, MATLAB's compare) and residuals (resid):"]
    width = max(len(e.path) for e in result.experiments)
    for e in result.experiments:
        remark = f"held out: {e.verdict}" if e.held_out else e.verdict
        lines.append(f"  {e.path:<{width}}  {e.fit_percent:7.3f} %   {remark}")
    unit = "m" if fitted[0].kind == "log" else "(log-magnitude and phase)"
    lines += ["", f"residual standard deviation: {fmt(result.sigma, 4)} {unit}"]
    lines.append(f"verdict: {result.verdict}")
    if result.relabelled:
        lines.append(
            "note: the valve's and the cylinder's second-order factors fit these data "
            "interchanged as well; the labelling nearest the configured drive is given"
        )
    if result.agreeing < result.starts:
        lines.append(
            f"note: {result.starts - result.agreeing} of {result.starts} starts ended in "
            "other minima (a worse cost): check the estimates against what the drive can be"
        )
    lines += [f"warning: {line}" for line in result.warnings]
    for a, b, r in result.correlated:
        lines.append(
            f"warning: {a} and {b} are correlated by {r:+.4f}: the data cannot tell them apart"
        )
    if result.unidentifiable:
        lines.append(
            f"warning: not determined by the data: {', '.join(result.unidentifiable)} "
            "(fix them with --fix, or test with an excitation that moves them)"
        )
    return "\n".join(lines) + "\n"


@command("identify", epilog=_EXAMPLES)
def identify_command(
    data: DataOpt = None,
    config: ConfigOpt = None,
    free: FreeOpt = None,
    fix: FixOpt = None,
    validate: ValidateOpt = None,
    starts: StartsOpt = 4,
    intersample: IntersampleOpt = "zoh",
    delay: DelayOpt = "0",
    profile: ProfileOpt = "auto",
    current_limit: CurrentLimitOpt = None,
    resample: ResampleOpt = False,
    output: OutputOpt = None,
    design: DesignOpt = False,
    signal: SignalOpt = "multisine",
    duration: DurationOpt = "10 s",
    rate: RateOpt = "1 kHz",
    band: BandOpt = None,
    noise: NoiseOpt = "1 um",
    report: ReportOpt = None,
    force: ForceOpt = False,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Identify the drive's linear model from its own measurements.

    Fits the free parameters of the paper's linear model as output error (the exact
    simulation of the closed loop with the configured link) to the logs, or to a
    measured frequency response in log-magnitude and phase; prints each estimate with
    its 95 % interval, each file's fit in % and the residuals' whiteness and
    independence from the input against their 99 % bands, and says whether the
    structure explains the data.  With -o the identified configuration, which every
    command reads; its [tolerances] are 3 sigma of the estimates.

    With --design-experiment it writes the test instead: a multisine (chirp or PRBS)
    over the band that determines the parameters, sized so that the linear model's valve
    current and flow stay within 80 % of their limits, and prints the 95 % intervals a
    fit of that test is expected to give.
    """
    if design:
        from ehsd.cli.experiment import ExperimentFlags, design_command

        if data:
            raise ConfigError("--design-experiment takes no LOG: it writes the test to -o")
        flags = ExperimentFlags(signal, duration, rate, band, noise, current_limit)
        design_command(config, flags, _names(free), output, json_out, quiet)
        return
    if not data:
        raise ConfigError("missing LOG: give the test's logs (or --design-experiment)")
    if intersample not in INTERSAMPLE:
        raise ConfigError(
            f"--intersample {intersample!r}: expected one of {', '.join(INTERSAMPLE)}"
        )
    if output is not None:
        check_output_path(output, what="--output")
    if report is not None:
        check_output_directory(report, force=force, what="the identification report")
    if sys.stderr.isatty():  # progress on a terminal
        files = f"{len(data)} file{'s' if len(data) > 1 else ''}"
        note(f"fitting {files} from {starts} starts…", quiet or json_out)
    limit = None if current_limit is None else to_si("--current-limit", current_limit, "A")
    if delay != "auto" and not delay.isdigit():
        raise ConfigError(f"--delay {delay!r}: expected a whole number of samples or auto")
    result = identify(
        data, config, free=_names(free), fix=_fixes(fix), validate=validate or (),
        starts=starts, resample=resample, intersample=intersample, current_limit=limit,
        delay=delay if delay == "auto" else int(delay),
        profile=profile if profile in ("auto", "all", "none") else _names([profile]) or (),
    )  # fmt: skip
    if json_out:
        print_json(result.to_dict())
    elif not quiet:
        sys.stdout.write(identification_text(result))
    if output is not None:
        written = atomic_write(output, result.toml(), what="--output")
        note(f"wrote {written}", quiet)
    if report is not None:
        from ehsd.report.identification import write_identification_report

        folder = write_identification_report(result, Path(report))
        note(f"wrote {folder}/report.html", quiet)
