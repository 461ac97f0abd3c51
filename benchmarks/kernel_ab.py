"""The kernels of two trees timed in one process, call by call, to compare their speed.

Separate processes on a shared machine differ by more than a restructuring of the kernels
may cost (the same command varied by ±40 % on a busy 2-core host), so this loads the
other tree's package under the name ``ehsd_other`` (a copy with its imports renamed,
compiled once into its own cache) beside this interpreter's ``ehsd``, checks that both
give the same figures, and times them alternately: A B, B A, ... .  It prints each
side's min and median and the ratio other ÷ this as min over min and as the median of
the pairs (a drift of the machine's speed cancels in a pair).  Run it against the same
tree first: that ratio is the noise.

Usage (``ehsd`` is the tree on ``PYTHONPATH``, or the installed one)::

    PYTHONPATH=<this tree>/src python benchmarks/kernel_ab.py OTHER_TREE
        [--case step|sampled|rosenbrock|dopri5] [--rounds 20] [--work DIR]

``OTHER_TREE`` is a checkout (its ``src/ehsd`` is copied); ``--work`` keeps the copy and
its compiled kernels between runs (default: a fresh temporary directory, so the other
tree compiles every time, 1–3 minutes).  ``NUMBA_NUM_THREADS`` applies to both.
"""

from __future__ import annotations

import argparse
import importlib
import re
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

OTHER = "ehsd_other"


def _copy(tree: Path, work: Path) -> None:
    """``tree/src/ehsd`` as ``work/ehsd_other``, every import of ``ehsd`` renamed."""
    target = work / OTHER
    if target.exists():
        return
    shutil.copytree(tree / "src" / "ehsd", target, ignore=shutil.ignore_patterns("__pycache__"))
    for path in target.rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        text = re.sub(r"\behsd\.", f"{OTHER}.", text)
        text = re.sub(r"\bfrom ehsd import\b", f"from {OTHER} import", text)
        text = re.sub(r"^import ehsd$", f"import {OTHER} as ehsd", text, flags=re.M)
        path.write_text(text, encoding="utf-8")


def _case(package: ModuleType, case: str) -> Callable[[], Any]:
    """The call to time on ``package``."""
    name = package.__name__
    k = np.linspace(0.5, 12.0, 100)
    T = np.linspace(0.0, 0.08, 100)
    if case in ("step", "sampled"):
        drive = package.preset("paper")
        grid = package.RealPD(k=k[:, None], T=T[None, :])
        if case == "step":
            return lambda: package.step_quality(drive, grid)
        sampled = importlib.import_module(f"{name}.compute.sampled")
        return lambda: sampled.sampled_step_quality(
            drive, grid, sample_time=1e-3, method="tustin", delay=False
        )
    nonlinear = importlib.import_module(f"{name}.compute.nonlinear")
    links = importlib.import_module(f"{name}.model.links")
    physical = importlib.import_module(f"{name}.model.physical").physical_preset("paper")
    kk, TT = np.meshgrid(np.linspace(1.0, 8.0, 40), np.linspace(0.0, 0.06, 25), indexing="ij")
    link = links.RealPD(k=kk.ravel(), T=TT.ravel(), T_in=0.0)
    return lambda: nonlinear.nonlinear_step(physical, link, 27.0, method=case)


def _figure(result: Any) -> np.ndarray:
    """The settling times of a result (a figures record, or a pair whose first is one)."""
    record = result[0] if isinstance(result, tuple) else result
    return np.asarray(record.settling_time, dtype=float)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("tree", type=Path, help="the other checkout")
    parser.add_argument(
        "--case", choices=("step", "sampled", "rosenbrock", "dopri5"), default="step"
    )
    parser.add_argument("--rounds", type=int, default=20)
    parser.add_argument("--work", type=Path, default=None)
    args = parser.parse_args(argv)
    work = args.work or Path(tempfile.mkdtemp(prefix="ehsd-ab-"))
    work.mkdir(parents=True, exist_ok=True)
    _copy(args.tree.resolve(), work)
    sys.path.insert(0, str(work))
    import ehsd

    other = importlib.import_module(OTHER)
    calls = {}
    for side, package in (("this", ehsd), ("other", other)):
        call = _case(package, args.case)
        calls[side] = (call, _figure(call()))  # the first call compiles or loads
    if not np.array_equal(calls["this"][1], calls["other"][1], equal_nan=True):
        print("the two trees give different settling times", file=sys.stderr)
        return 1
    times: dict[str, list[float]] = {"this": [], "other": []}
    for i in range(args.rounds):
        for side in ("this", "other") if i % 2 == 0 else ("other", "this"):
            start = time.perf_counter()
            calls[side][0]()
            times[side].append(time.perf_counter() - start)
    a, b = times["this"], times["other"]
    pairs = [y / x for x, y in zip(a, b, strict=True)]
    print(
        f"{args.case}: this min {min(a):.3f} s, median {statistics.median(a):.3f} s | "
        f"other min {min(b):.3f} s, median {statistics.median(b):.3f} s | other / this: "
        f"min over min {min(b) / min(a):.3f}, median of the pairs {statistics.median(pairs):.3f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
