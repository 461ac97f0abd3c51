"""Errors of the command line as one line each, and :func:`run`, the body of the entry point.

Every mistake in a configuration file, a flag or a value ends with one line on stderr and
exit status 2 (typer's own usage errors are rewritten to name the flag and the value)::

    ehsd: error: config.toml: drive.T_cw = '-10 ms': expected a number > 0
    ehsd: error: No such option: --kk (did you mean --k?)

An unexpected failure prints ``ehsd: internal error: ...`` and exits with 1 (set
``EHSD_DEBUG=1`` for the traceback).  A tuning or choice that meets no constraint is a
result, but exits with 3 after printing its best point.  Ctrl-C is reported by the entry
point, :func:`ehsd.cli.main`.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import traceback
from collections.abc import Sequence

import typer

from ehsd.errors import EhsdError

__all__ = ["EXIT_INFEASIBLE", "EXIT_USAGE", "fail", "run"]

#: Exit status of a wrong configuration, flag or value.
EXIT_USAGE = 2
#: Exit status of ``ehsd tune`` / ``ehsd choose`` when no design meets the constraints.
EXIT_INFEASIBLE = 3

#: Suggestion tails of typer's messages: "... Did you mean 'x'?", "... (Possible options: a, b)".
_SUGGESTION = re.compile(
    r"\.?\s*(?:Did you mean (?P<mean>.+?)\?|\(Possible options: (?P<options>.+)\))$"
)
_INVALID = re.compile(r"^Invalid value for '(?P<flag>--?[\w-]+)'(?: / '[^']*')?: (?P<why>.+)$")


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


def fail(message: str, status: int, *, internal: bool = False) -> int:
    """Write the one-line error and return ``status``."""
    if os.environ.get("EHSD_DEBUG") == "1":
        traceback.print_exc()
    kind = "internal error" if internal else "error"
    sys.stderr.write(f"ehsd: {kind}: {_one_line(message)}\n")
    return status


def run(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``ehsd`` with ``argv`` (default ``sys.argv[1:]``): the body of
    :func:`ehsd.cli.main`, which also reports Ctrl-C.

    Returns the exit status: 0 on success (an unstable design included), 2 for a wrong
    configuration, flag or value, 3 when ``ehsd tune`` or ``ehsd choose`` finds no
    feasible design, 1 for an internal error.
    """
    from ehsd.cli.app import app

    args = sys.argv[1:] if argv is None else list(argv)
    command = typer.main.get_command(app)
    try:
        status = command.main(args=args, prog_name="ehsd", standalone_mode=False)
    except typer.TyperException as exc:  # typer's usage errors: unknown option, ...
        return fail(_with_value(_usage_message(exc), args), EXIT_USAGE)
    except typer.Abort:
        return fail("aborted", 130)
    except EhsdError as exc:
        return fail(str(exc), EXIT_USAGE)
    except BrokenPipeError:
        # the reader went away (``ehsd ... | head``): not an error worth a message
        # (point stdout at devnull so the flush at exit does not fail again)
        with contextlib.suppress(OSError, ValueError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except Exception as exc:
        return fail(f"{type(exc).__name__}: {exc}", 1, internal=True)
    return status if isinstance(status, int) else 0
