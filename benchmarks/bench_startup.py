"""Benchmark: how long the command line takes to answer, cold and warm.

Times, as a user sees it (a fresh interpreter each run, wall clock), ``ehsd --help``,
``ehsd simulate --json`` and ``ehsd tf --json`` against ``python -c "import numpy"`` in
the same run:

* **warm**: the kernels' cache already holds the compiled code (one untimed run fills a
  cache directory of this benchmark first);
* **cold**: a fresh, empty cache directory for every run, so the compile of the kernels
  that a command calls is included (the first run after an install without
  ``ehsd warmup``).

Each is repeated; the minimum and the median are printed, with the load average before
and after (the machine may be shared: compare with the ``import numpy`` line).  The
package's own cache is never touched (``NUMBA_CACHE_DIR`` points at the benchmark's).

Usage::

    PYTHONPATH=src python3 benchmarks/bench_startup.py [--repeat 5] [--cold 2]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

SRC = Path(__file__).resolve().parents[1] / "src"

#: What is timed: a label and the arguments after ``python``.
CASES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ('python -c "import numpy"', ("-c", "import numpy")),
    ("ehsd --help", ("-m", "ehsd", "--help")),
    ("ehsd simulate --json", ("-m", "ehsd", "simulate", "--json")),
    ("ehsd tf --json", ("-m", "ehsd", "tf", "--json")),
)


def _env(cache: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "EHSD_DEBUG"}
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), *filter(None, [env.get("PYTHONPATH")])])
    env["NUMBA_CACHE_DIR"] = str(cache)
    return env


def _time(args: tuple[str, ...], cache: Path) -> float:
    """Wall time of ``python *args`` [s] (it must succeed)."""
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, *args], env=_env(cache), check=True, capture_output=True, timeout=900
    )
    return time.perf_counter() - start


def _line(label: str, times: list[float]) -> str:
    if not times:
        return f"  {label:<28} (skipped)"
    return (
        f"  {label:<28} min {min(times):7.3f} s   median {statistics.median(times):7.3f} s"
        f"   ({len(times)} runs)"
    )


def _load() -> str:
    if not hasattr(os, "getloadavg"):
        return "n/a"
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def measure(repeat: int = 5, cold: int = 2) -> dict[str, Any]:
    """Run the benchmark: the wall times [s] of every case, warm and cold, by label, and the
    load average before and after."""
    before = _load()
    with tempfile.TemporaryDirectory(prefix="ehsd-bench-") as tmp:
        warm_cache = Path(tmp) / "warm"
        for _, case in CASES:  # fill the warm cache, untimed
            _time(case, warm_cache)
        warm = {label: [_time(case, warm_cache) for _ in range(repeat)] for label, case in CASES}
        colds: dict[str, list[float]] = {label: [] for label, _ in CASES}
        for i in range(cold):
            for n, (label, case) in enumerate(CASES):
                colds[label].append(_time(case, Path(tmp) / f"cold-{i}-{n}"))
    return {"warm": warm, "cold": colds, "load_before": before, "load_after": _load()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="warm runs of each (default 5)")
    parser.add_argument(
        "--cold", type=int, default=2, help="cold runs of each, a compile each (default 2)"
    )
    args = parser.parse_args()
    print("ehsd start-up benchmark (fresh interpreter per run, wall clock)")
    print(
        f"  machine  : {platform.processor() or platform.machine()}, os.cpu_count() ="
        f" {os.cpu_count()}, Python {platform.python_version()}"
    )
    r = measure(args.repeat, args.cold)
    print(f"  load average before (1, 5, 15 min): {r['load_before']}")
    print("warm (the kernels in the cache):")
    for label, _ in CASES:
        print(_line(label, r["warm"][label]))
    print("cold (an empty cache: the compile of the kernels a command calls included):")
    for label, _ in CASES:
        print(_line(label, r["cold"][label]))
    print(f"  load average after (1, 5, 15 min): {r['load_after']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
