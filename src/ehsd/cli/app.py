"""The ``ehsd`` application: its commands, one module each, loaded when they run.

``study`` (the main job), ``simulate``, ``tf``, ``sweep``, ``tune``, ``check-robust``,
``choose``, ``derive`` (the linear model of a physical drive), ``identify`` (the model
from the drive's logs) and ``warmup``.  A thin
layer over the public API: each command parses its flags, asks :mod:`ehsd.config` for
the request and the library for the result, and prints it; no bound, default or
objective is decided here.

The command line starts at once: :data:`COMMANDS` names each command's module and its
one-line summary, so ``ehsd --help`` lists them without importing any, and a command's
module (with numba, scipy or matplotlib behind it) is imported only when that command
runs or shows its help.  A command module registers its function with :func:`command`.
"""

from __future__ import annotations

import difflib
import functools
import importlib
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Annotated, Any, TypeVar

import typer
from typer.core import TyperGroup

from ehsd import __version__
from ehsd.cli.interrupt import Interrupted
from ehsd.errors import ConfigError

__all__ = ["COMMANDS", "COMPILE_NOTE", "CommandEntry", "app", "command"]


@dataclass(frozen=True)
class CommandEntry:
    """A command of ``ehsd``: the module of :mod:`ehsd.cli` that defines it, and the line
    ``ehsd --help`` shows for it."""

    module: str
    summary: str


#: The commands, in the order of ``ehsd --help``.
COMMANDS: Mapping[str, CommandEntry] = {
    "simulate": CommandEntry("simulate", "Step response of one design and its quality."),
    "tf": CommandEntry("tf", "Closed-loop transfer function W(s), eq. (4) of the paper."),
    "sweep": CommandEntry("sweep", "Step quality over a grid of link parameters."),
    "study": CommandEntry("study", "The whole study of the correcting link, and its report."),
    "tune": CommandEntry("tune", "The fastest link that meets the constraints."),
    "check-robust": CommandEntry("robust", "The design over the drives within tolerance."),
    "choose": CommandEntry("choose", "Tune every kind of correction, then rank them."),
    "derive": CommandEntry("derive", "The linear model derived from the physical drive."),
    "identify": CommandEntry("identify", "The drive's model from its own measurements."),
    "warmup": CommandEntry("warmup", "Compile the numerical kernels now (once per install)."),
    "serve": CommandEntry("serve", "The interactive tuner in the browser (a local server)."),
}

#: What a command says on a terminal when its first run compiles the kernels.
COMPILE_NOTE = "compiling the numerical kernels once (about a minute; 'ehsd warmup' does it ahead)"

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
  ehsd derive examples/feed-drive.toml    # the linear model of a physical drive
  ehsd identify examples/identify/steps.csv -c examples/identify/rig.toml
  ehsd warmup                             # after installing: compile once, up front
"""

#: The settings of the application and of each command's own app.
_SETTINGS: dict[str, Any] = {
    "rich_markup_mode": None,
    "pretty_exceptions_enable": False,
    "add_completion": False,
}

#: The app of each command whose module is imported, by command name.
_APPS: dict[str, typer.Typer] = {}

F = TypeVar("F", bound=Callable[..., Any])


def _compile_note(quiet: bool) -> Any:
    """Say so on stderr (a terminal, unless quiet) when the block starts compiling."""
    from ehsd.compute import jit

    def say() -> None:
        if jit.CACHE_DIR:
            line = f"{COMPILE_NOTE}; cached in {jit.CACHE_DIR}"
        else:
            line = f"{COMPILE_NOTE}; nowhere is writable to cache them: set NUMBA_CACHE_DIR"
        sys.stderr.write(f"ehsd: {line}…\n")
        sys.stderr.flush()

    enabled = not quiet and sys.stderr.isatty()
    return jit.on_compile(say if enabled else lambda: None)


def command(name: str, *, notice: bool = True, **settings: Any) -> Callable[[F], F]:
    """Register the decorated function as the command ``name`` of :data:`COMMANDS`.

    ``settings`` go to :meth:`typer.Typer.command` (``epilog``, ...).  The command runs
    with the note of :data:`COMPILE_NOTE` (unless ``notice`` is false or it runs with
    ``--quiet``), and a Ctrl-C inside it becomes :class:`~ehsd.cli.interrupt.Interrupted`, which
    the entry point reports in one line.
    """
    entry = COMMANDS[name]

    def register(function: F) -> F:
        @functools.wraps(function)
        def run(*args: Any, **kwargs: Any) -> Any:
            try:
                with _compile_note(not notice or bool(kwargs.get("quiet"))):
                    return function(*args, **kwargs)
            except KeyboardInterrupt as exc:  # raised in the command, not by the signal
                raise Interrupted from exc

        sub = typer.Typer(**_SETTINGS)
        sub.command(name, short_help=entry.summary, **settings)(run)
        _APPS[name] = sub
        return function

    return register


class _Commands(TyperGroup):
    """The commands of :data:`COMMANDS`, each module imported when it is needed."""

    def list_commands(self, ctx: Any) -> list[str]:
        return list(COMMANDS)

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        if cmd_name in self.commands:
            return self.commands[cmd_name]
        entry = COMMANDS.get(cmd_name)
        if entry is None:
            return None
        try:
            importlib.import_module(f"ehsd.cli.{entry.module}")
        except KeyboardInterrupt as exc:  # typer would end it silently
            raise Interrupted from exc
        found = typer.main.get_command(_APPS[cmd_name])
        found.name = cmd_name
        self.commands[cmd_name] = found
        return found

    def resolve_command(self, ctx: Any, args: list[str]) -> Any:
        try:
            return super().resolve_command(ctx, args)
        except typer.TyperException as exc:  # "No such command": suggest any of COMMANDS,
            message = str(getattr(exc, "message", ""))  # typer knows the loaded ones only
            matches = difflib.get_close_matches(args[0], list(COMMANDS)) if args else []
            if matches and "Did you mean" not in message:
                suggestions = ", ".join(f"{m!r}" for m in matches)
                exc.message = f"{message.rstrip('.')}. Did you mean {suggestions}?"
            raise

    def format_commands(self, ctx: Any, formatter: Any) -> None:
        # the summaries of COMMANDS: listing the commands imports none of them
        with formatter.section("Commands"):
            formatter.write_dl([(name, entry.summary) for name, entry in COMMANDS.items()])


app = typer.Typer(
    name="ehsd",
    cls=_Commands,
    help=_HELP,
    epilog=_EXAMPLES,
    no_args_is_help=False,
    invoke_without_command=True,
    context_settings={"help_option_names": ["-h", "--help"]},
    **_SETTINGS,
)


def _show_version(value: bool) -> None:
    if value:
        typer.echo(f"ehsd {__version__}")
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
        commands = ", ".join(COMMANDS)
        raise ConfigError(f"missing command; expected one of {commands} (see 'ehsd --help')")
