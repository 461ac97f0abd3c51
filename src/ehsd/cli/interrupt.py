"""Ctrl-C on the command line: the exception a command raises for it and the exit status.

Standard library only, so that the entry point (:func:`ehsd.cli.main`) can take over
Ctrl-C before any command module is imported, and :mod:`ehsd.cli.app` can raise
:class:`Interrupted` without importing the package that starts it.
"""

from __future__ import annotations

__all__ = ["EXIT_INTERRUPTED", "Interrupted"]

#: Exit status after Ctrl-C (128 + SIGINT, as a shell reports it).
EXIT_INTERRUPTED = 130


class Interrupted(BaseException):
    """Ctrl-C during a command: it ends with one line and :data:`EXIT_INTERRUPTED`.

    A :class:`BaseException` like :class:`KeyboardInterrupt`, so no ``except Exception``
    swallows it, but not a KeyboardInterrupt, which typer would end without a word.
    """
