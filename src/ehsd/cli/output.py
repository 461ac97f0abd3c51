"""What the command line prints: tables on a console, one JSON object, notes, progress.

Results go to stdout (a table, a paragraph, or with ``--json`` one JSON object whose NaN
and infinity are ``null``); notes, progress and errors go to stderr, and progress only to a
terminal.
"""

from __future__ import annotations

import contextlib
import json
import math
import shutil
import sys
import textwrap
from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np

__all__ = [
    "console",
    "json_ready",
    "note",
    "paragraph",
    "print_json",
    "progress_bar",
    "spinner",
    "stage_bar",
]


def json_ready(value: Any) -> Any:
    """Plain JSON values: NaN and infinity become None, -0.0 becomes 0.0.

    Examples
    --------
    >>> json_ready({"a": [float("nan"), -0.0, np.int64(3)], "b": (True, "x")})
    {'a': [None, 0.0, 3], 'b': [True, 'x']}
    """
    if isinstance(value, Mapping):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return [json_ready(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        x = float(value)
        return x + 0.0 if math.isfinite(x) else None
    if isinstance(value, str):
        return str(value)
    if value is None:
        return None
    raise TypeError(f"cannot write {type(value).__name__} as JSON")


def print_json(value: Any) -> None:
    """One JSON object on stdout: a top-level key a line, each value compact."""
    plain = json_ready(value)

    def dump(v: Any) -> str:
        return json.dumps(v, allow_nan=False, ensure_ascii=False)

    if isinstance(plain, dict) and plain:
        body = ",\n".join(f"  {dump(k)}: {dump(v)}" for k, v in plain.items())
        text = "{\n" + body + "\n}"
    else:
        text = dump(plain)
    sys.stdout.write(text + "\n")


def console(stderr: bool = False) -> Any:
    """A rich console on stdout (or stderr); a pipe gets tables as wide as they need."""
    from rich.console import Console

    file = sys.stderr if stderr else sys.stdout
    # a pipe or file has no width: let tables take what they need instead of 80 columns
    width = None if file.isatty() else 200
    return Console(file=file, width=width, markup=False, highlight=False, soft_wrap=True)


def note(message: str, quiet: bool) -> None:
    """``ehsd: message`` on stderr, unless quiet."""
    if not quiet:
        sys.stderr.write(f"ehsd: {message}\n")


def paragraph(text: str) -> None:
    """A paragraph on stdout, wrapped to the terminal (one line into a pipe)."""
    if sys.stdout.isatty():
        width = min(100, shutil.get_terminal_size().columns)
        text = textwrap.fill(text, width=width, break_long_words=False, break_on_hyphens=False)
    sys.stdout.write(text + "\n")


@contextlib.contextmanager
def _bar(first: Any, last: Any, label: str) -> Iterator[tuple[Any, Any]]:
    """A transient rich bar on stderr between the columns ``first`` and ``last`` (with the
    bar and the count), and its one task, which shows ``label``."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress

    with Progress(
        first,
        BarColumn(),
        MofNCompleteColumn(),
        last,
        console=console(stderr=True),
        transient=True,
    ) as bar:
        yield bar, bar.add_task(label, total=None)


@contextlib.contextmanager
def progress_bar(
    enabled: bool, label: str = "sweep"
) -> Iterator[Callable[[int, int], None] | None]:
    """A progress callback ``(done, total)`` drawing a transient bar on stderr, or None."""
    if not enabled:
        yield None
        return
    from rich.progress import TimeRemainingColumn

    with _bar(label, TimeRemainingColumn(), label) as (bar, task):

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update


@contextlib.contextmanager
def stage_bar(
    enabled: bool, label: str = "starting"
) -> Iterator[Callable[[str, float, int], None] | None]:
    """A progress callback ``(stage, done, total)`` drawing a transient bar on stderr,
    which shows ``label`` until the first stage."""
    if not enabled:
        yield None
        return
    from rich.progress import TextColumn, TimeElapsedColumn

    with _bar(TextColumn("{task.description:<28}"), TimeElapsedColumn(), label) as (bar, task):

        def update(stage: str, done: float, total: int) -> None:
            bar.update(task, description=stage, completed=done, total=total)

        yield update


@contextlib.contextmanager
def spinner(enabled: bool, text: str) -> Iterator[None]:
    """A transient spinner on stderr while the block runs (nothing if not enabled)."""
    if not enabled:
        yield
        return
    with console(stderr=True).status(text):
        yield
