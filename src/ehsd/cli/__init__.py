"""The ``ehsd`` command line: one module per command on one typer app (:mod:`ehsd.cli.app`).

A thin layer over the public API: a command parses its flags, asks :mod:`ehsd.config`
for the request, the library for the result, and prints it (:mod:`ehsd.cli.output`);
errors become one line and an exit status (:mod:`ehsd.cli.messages`).
"""

from __future__ import annotations

# isort: off
# importing a command registers it; the order is that of 'ehsd --help'
from ehsd.cli.app import app
from ehsd.cli import simulate, tf, sweep, study, tune, robust, choose  # noqa: F401
from ehsd.cli.messages import main

# isort: on

__all__ = ["app", "main"]
