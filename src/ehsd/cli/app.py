"""The ``ehsd`` application: its commands, one module each, on one typer app.

``study`` (the main job), ``simulate``, ``tf``, ``sweep``, ``tune``, ``check-robust`` and
``choose``.  A thin layer over the public API: each command parses its flags, asks
:mod:`ehsd.config` for the request and the library for the result, and prints it; no
bound, default or objective is decided here.
"""

from __future__ import annotations

from typing import Annotated

import typer

import ehsd
from ehsd.errors import ConfigError

__all__ = ["app"]

_HELP = """Model, simulate and analyse an electrohydraulic servo drive (EHSD) with throttle
regulation and its correcting link.

Without a CONFIG file the commands use the drive of the paper (preset 'paper') with the
real PD link k = 6, T = 0.04 s, T_in = 0 and a 27 V step.  Values may carry units:
--T "40 ms", --step "27 V", --band "5 %".
"""

_EXAMPLES = """Examples:

\b
  ehsd study                              # the whole study, report in ./ehsd-study
  ehsd simulate
  ehsd simulate --k 1 --T 0 --json
  ehsd tf --symbolic
  ehsd sweep --k 1:6:6 --T 0,0.02,0.04 --csv grid.csv
  ehsd tune                               # fastest design without overshoot or reversal
  ehsd check-robust drive.toml --samples 10000
  ehsd choose                             # every kind of correction, ranked
"""

app = typer.Typer(
    name="ehsd",
    help=_HELP,
    epilog=_EXAMPLES,
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
    add_completion=False,
    no_args_is_help=False,
    invoke_without_command=True,
    context_settings={"help_option_names": ["-h", "--help"]},
)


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
        raise ConfigError(f"missing command; expected one of {commands} (see 'ehsd --help')")
