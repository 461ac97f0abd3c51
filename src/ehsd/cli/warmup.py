"""``ehsd warmup``: compile the numerical kernels now, once per installation."""

from __future__ import annotations

import sys
import time

from ehsd.cli.app import command
from ehsd.cli.options import JsonOpt, QuietOpt
from ehsd.cli.output import paragraph, print_json, stage_bar

__all__ = ["warmup"]

_EXAMPLES = """Examples:

\b
  ehsd warmup                             # after 'pip install': compile once, up front
  ehsd warmup --json                      # where the cache is, and how long it took
"""


@command("warmup", notice=False, epilog=_EXAMPLES)
def warmup(json_out: JsonOpt = False, quiet: QuietOpt = False) -> None:
    """Compile the numerical kernels now, so that no later command waits for them.

    The kernels are compiled on their first use and cached on disk; a first run that
    compiles takes about a minute (it says so on a terminal).  Run this once after
    installing (CI does) to pay that up front.  The cache is the package's __pycache__
    when it is writable, else NUMBA_CACHE_DIR if set, else ~/.cache/ehsd/numba
    ($XDG_CACHE_HOME), else a private temporary directory; with none writable the
    kernels compile in every run.  Kernels already in the cache load in a moment.
    """
    from ehsd.compute import jit
    from ehsd.compute.warmup import compile_all

    compiled: list[bool] = []
    start = time.perf_counter()
    with stage_bar(not quiet and sys.stderr.isatty(), "warmup") as bar:
        with jit.on_compile(lambda: compiled.append(True)):
            stages = compile_all(bar)
    seconds = time.perf_counter() - start
    where = jit.CACHE_DIR
    if json_out:
        print_json(
            {
                "compiled": bool(compiled),
                "seconds": seconds,
                "stages": stages,
                "cache_dir": where,
                "cache_source": jit.CACHE_SOURCE,
                "kernels": sorted(jit.dispatchers()),
            }
        )
    elif not quiet:
        done = "compiled" if compiled else "loaded from the cache"
        cache = (
            f"cached in {where} ({jit.CACHE_SOURCE})"
            if where
            else "not cached: no writable directory (set NUMBA_CACHE_DIR)"
        )
        paragraph(f"numerical kernels {done} in {seconds:.1f} s; {cache}")
