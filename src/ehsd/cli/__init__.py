"""The ``ehsd`` command line: one module per command on one typer app (:mod:`ehsd.cli.app`).

A thin layer over the public API: a command parses its flags, asks :mod:`ehsd.config`
for the request, the library for the result, and prints it (:mod:`ehsd.cli.output`);
errors become one line and an exit status (:mod:`ehsd.cli.messages`), Ctrl-C the one
line of :mod:`ehsd.cli.interrupt`.

The entry point :func:`main` (the ``ehsd`` script) imports nothing but the standard
library before it takes over Ctrl-C, so that an interrupt at any moment, while the
commands are still being imported too, ends with exit status 130 and the one line
``ehsd: interrupted``, never a traceback.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Sequence
from types import FrameType

from ehsd.cli.interrupt import EXIT_INTERRUPTED, Interrupted

__all__ = ["EXIT_INTERRUPTED", "Interrupted", "main"]


def _interrupt(signum: int, frame: FrameType | None) -> None:
    raise Interrupted


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``ehsd`` with ``argv`` (default ``sys.argv[1:]``).

    Returns the exit status: 0 on success (an unstable design included), 2 for a wrong
    configuration, flag or value, 3 when ``ehsd tune`` or ``ehsd choose`` finds no
    feasible design, 1 for an internal error and 130 after Ctrl-C.
    """
    installed = True
    try:
        previous = signal.signal(signal.SIGINT, _interrupt)
    except ValueError:  # not the main thread: Ctrl-C stays Python's KeyboardInterrupt
        installed = False
    try:
        from ehsd.cli.messages import run

        return run(argv)
    except (Interrupted, KeyboardInterrupt):
        if installed:  # a second Ctrl-C cannot cut the line
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        sys.stderr.write("ehsd: interrupted\n")
        sys.stderr.flush()
        return EXIT_INTERRUPTED
    finally:
        if installed:
            signal.signal(signal.SIGINT, signal.SIG_DFL if previous is None else previous)
