"""Benchmark: the serial step-figure kernel against the parallel one on small batches.

``ehsd.compute.quality.step_quality`` runs batches of fewer than ``SERIAL_BELOW``
designs in the calling thread (``kernels.step_metrics_serial``) and larger ones on numba's
thread pool (``kernels.step_metrics``).  This script times both for N = 1, 2, 4, ..., 64
real PD designs of the paper's drive (k in [1, 6], T in [0, 0.1] s), forcing the choice
through the module constant (``10**9``: always serial, ``0``: always parallel), best and
median of ``--repeat`` calls, on an idle machine and with ``--busy`` busy-loop processes
running (on a busy machine the pool's spinning threads wait for a core), and prints from
which N the parallel kernel wins: where ``SERIAL_BELOW`` belongs.

Usage::

    python benchmarks/bench_small_batch.py [--repeat 200] [--busy 2] [--json]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Iterator
from typing import Any

import numba
import numpy as np

import ehsd
from ehsd.compute import quality

SIZES = (1, 2, 4, 8, 16, 32, 64)
MODES = {"serial": 10**9, "parallel": 0}  # values of quality.SERIAL_BELOW


@contextlib.contextmanager
def busy(processes: int) -> Iterator[list[int]]:
    """``processes`` busy-loop interpreters running for the duration; their pids."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(processes)]
    try:
        time.sleep(0.3 if procs else 0.0)  # let the scheduler see them
        yield [p.pid for p in procs]
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            p.wait()


def _links(n: int) -> ehsd.RealPD:
    k = np.linspace(1.0, 6.0, n) if n > 1 else np.array([6.0])
    T = np.linspace(0.0, 0.1, n) if n > 1 else np.array([0.04])
    return ehsd.RealPD(k=k, T=T)


def _time(drive: ehsd.DriveParameters, link: ehsd.RealPD, repeat: int) -> list[float]:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        quality.step_quality(drive, link)
        times.append(time.perf_counter() - t0)
    return times


def measure(repeat: int = 200, busy_processes: int = 2) -> dict[str, Any]:
    """Best and median call times [s] of each kernel for each N, idle and busy, and the
    smallest N from which the parallel kernel's median is below the serial one's (None if
    it never is)."""
    drive = ehsd.preset("paper")
    saved = quality.SERIAL_BELOW
    out: dict[str, Any] = {
        "repeat": repeat,
        "busy_processes": busy_processes,
        "threads": numba.get_num_threads(),
        "cpu_count": os.cpu_count(),
        "serial_below": saved,
    }
    try:
        for mode in MODES.values():  # compile or load both kernels, untimed
            quality.SERIAL_BELOW = mode
            quality.step_quality(drive, _links(2))
        for load, procs in (("idle", 0), ("busy", busy_processes)):
            rows = []
            with busy(procs):
                out[f"load_average_{load}"] = os.getloadavg()
                for n in SIZES:
                    link = _links(n)
                    row: dict[str, Any] = {"n": n}
                    # alternate the kernels so that both see the same state of the machine
                    runs: dict[str, list[float]] = {m: [] for m in MODES}
                    for _ in range(4):
                        for name, mode in MODES.items():
                            quality.SERIAL_BELOW = mode
                            runs[name] += _time(drive, link, max(1, repeat // 4))
                    for name in MODES:
                        row[name] = {
                            "min": min(runs[name]),
                            "median": statistics.median(runs[name]),
                        }
                    rows.append(row)
            out[load] = rows
            wins = [r["n"] for r in rows if r["parallel"]["median"] < r["serial"]["median"]]
            # the smallest N from which parallel wins at every larger N measured
            first = None
            for r in reversed(rows):
                if r["parallel"]["median"] < r["serial"]["median"]:
                    first = r["n"]
                else:
                    break
            out[f"parallel_wins_from_{load}"] = first
            out[f"parallel_wins_at_{load}"] = wins
    finally:
        quality.SERIAL_BELOW = saved
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=200, help="calls per kernel and N")
    parser.add_argument("--busy", type=int, default=2, help="busy-loop processes (default 2)")
    parser.add_argument("--json", action="store_true", help="print a JSON record instead")
    args = parser.parse_args()
    if args.repeat < 4 or args.busy < 0:
        parser.error("--repeat must be >= 4, --busy >= 0")
    r = measure(args.repeat, args.busy)
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    print("ehsd small-batch benchmark: serial against parallel step-figure kernel")
    print(
        f"  machine : os.cpu_count() = {r['cpu_count']}, numba threads = {r['threads']};"
        f" SERIAL_BELOW = {r['serial_below']}; {args.repeat} calls per kernel and N"
    )
    for load in ("idle", "busy"):
        la = ", ".join(f"{x:.2f}" for x in r[f"load_average_{load}"])
        extra = f" ({args.busy} busy-loop processes)" if load == "busy" else ""
        print(f"\n  {load}{extra}, load average {la}; per call, median (best) [ms]")
        print(f"  {'N':>4} {'serial':>18} {'parallel':>18}  faster")
        for row in r[load]:
            s, p = row["serial"], row["parallel"]
            faster = "parallel" if p["median"] < s["median"] else "serial"
            print(
                f"  {row['n']:>4} {s['median'] * 1e3:>9.3f} ({s['min'] * 1e3:6.3f})"
                f" {p['median'] * 1e3:>9.3f} ({p['min'] * 1e3:6.3f})  {faster}"
            )
        first = r[f"parallel_wins_from_{load}"]
        print(
            "  the parallel kernel wins from N = " + str(first)
            if first is not None
            else "  the parallel kernel never wins up to N = 64"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
