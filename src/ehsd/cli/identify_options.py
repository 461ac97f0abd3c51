"""The options of ``ehsd identify`` (:mod:`ehsd.cli.identify`), one alias each."""

from __future__ import annotations

from typing import Annotated

import typer

from ehsd.identification.linear import DEFAULT_FREE

__all__ = [
    "BandOpt",
    "ConfigOpt",
    "CurrentLimitOpt",
    "DataOpt",
    "DelayOpt",
    "DesignOpt",
    "DurationOpt",
    "FixOpt",
    "FreeOpt",
    "IntersampleOpt",
    "NoiseOpt",
    "OutputOpt",
    "ProfileOpt",
    "RateOpt",
    "ReportOpt",
    "ResampleOpt",
    "SignalOpt",
    "StartsOpt",
    "ValidateOpt",
]

DataOpt = Annotated[
    list[str] | None,
    typer.Argument(
        metavar="LOG...",
        help="CSV logs of a test (t, u, y; optional i, v, p_a, p_b, F_load; units in "
        "brackets), fitted jointly, or one frequency response (f [Hz], mag [dB], phase "
        "[deg], optional coherence).",
        show_default=False,
    ),
]
ConfigOpt = Annotated[
    str | None,
    typer.Option(
        "--config",
        "-c",
        metavar="CONFIG",
        help="The nominal drive the fit starts from and the link that was in the loop "
        "(default: the paper's drive and link).",
    ),
]
FreeOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--free",
        metavar="NAME[,NAME]",
        help=f"The parameters to estimate (default: {','.join(DEFAULT_FREE)}).",
    ),
]
FixOpt = Annotated[
    list[str] | None,
    typer.Option("--fix", metavar="NAME=VALUE", help="Hold a parameter at VALUE (with units)."),
]
ValidateOpt = Annotated[
    list[str] | None,
    typer.Option("--validate", metavar="LOG", help="A log compared with the model, not fitted."),
]
StartsOpt = Annotated[
    int, typer.Option("--starts", min=1, max=64, help="Searches from several starts.")
]
IntersampleOpt = Annotated[
    str,
    typer.Option(
        "--intersample",
        metavar="zoh|foh",
        help="The command between samples: held (a digital controller's) or linear.",
    ),
]
DelayOpt = Annotated[
    str,
    typer.Option(
        "--delay",
        metavar="N|auto",
        help="The command's dead time in samples, or auto: estimated.",
    ),
]
ProfileOpt = Annotated[
    str,
    typer.Option(
        "--profile",
        metavar="auto|all|none|NAME[,NAME]",
        help="Profile-likelihood intervals too: auto where the Wald interval is wider "
        "than ±10 % or the data cannot tell the parameter apart.",
    ),
]
CurrentLimitOpt = Annotated[
    str | None,
    typer.Option(
        "--current-limit",
        metavar="CURRENT",
        help="The valve's current limit (default: the physical drive's I_max): samples "
        "at it are left out of the fit.",
    ),
]
ResampleOpt = Annotated[
    bool, typer.Option("--resample", help="Interpolate unevenly sampled logs onto a grid.")
]
OutputOpt = Annotated[
    str | None,
    typer.Option(
        "--output",
        "-o",
        metavar="FILE",
        help="Write the identified drive's configuration, its intervals as [tolerances].",
    ),
]
DesignOpt = Annotated[
    bool,
    typer.Option(
        "--design-experiment",
        help="Write a test signal (-o FILE.csv) sized to the valve, with the intervals "
        "it is expected to give, instead of fitting logs.",
    ),
]
SignalOpt = Annotated[
    str, typer.Option("--signal", metavar="multisine|chirp|prbs", help="The test signal.")
]
DurationOpt = Annotated[str, typer.Option("--duration", help="The test's length.")]
RateOpt = Annotated[str, typer.Option("--rate", help="The sample rate.")]
BandOpt = Annotated[
    str | None,
    typer.Option("--band", metavar="LOW:HIGH", help="The band (default: from the drive)."),
]
NoiseOpt = Annotated[
    str, typer.Option("--noise", help="The position sensor's noise (standard deviation).")
]
ReportOpt = Annotated[
    str | None,
    typer.Option(
        "--report",
        metavar="DIR",
        help="Write the report (HTML, figures, data) into DIR.",
    ),
]
