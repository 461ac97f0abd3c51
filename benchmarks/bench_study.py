"""Benchmark: the whole `ehsd study` on the paper's example, end to end.

Times, in one process, the study's core (`ehsd.run_study`) and the writing of the report
directory (figures as PNG and SVG, CSVs, summary.json, report.html), best of ``--repeat``
after one warm-up run (the compiled kernels and matplotlib's first use are not counted),
and prints the machine.  The issue's target: under 10 s on a 2-core machine.

Usage::

    PYTHONPATH=src python3 benchmarks/bench_study.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

import ehsd
from ehsd.report.study import write_study


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="timed runs (default 3)")
    args = parser.parse_args()
    drive, link = ehsd.preset("paper"), ehsd.RealPD(k=6.0, T=0.04)
    cores, reports = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeat + 1):
            t0 = time.perf_counter()
            result = ehsd.run_study(drive, link)
            t1 = time.perf_counter()
            write_study(result, Path(tmp) / f"run{i}", force=True)
            t2 = time.perf_counter()
            if i:  # the first run warms up the kernels and matplotlib
                cores.append(t1 - t0)
                reports.append(t2 - t1)
    total = [c + r for c, r in zip(cores, reports, strict=True)]
    print("ehsd study benchmark (paper example, default [study] settings)")
    print(
        f"  machine  : {platform.processor() or platform.machine()}, os.cpu_count() ="
        f" {os.cpu_count()}, numba threads = {numba.get_num_threads()},"
        f" numpy {np.__version__}, numba {numba.__version__}"
    )
    print(f"  core     : {min(cores):.2f} s (run_study, best of {args.repeat})")
    print(f"  report   : {min(reports):.2f} s (figures, CSVs, summary.json, report.html)")
    print(f"  total    : {min(total):.2f} s   (target < 10 s)")
    return 0 if min(total) < 10.0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
