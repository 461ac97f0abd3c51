"""Benchmark: ehsd's differential evolution against scipy's, on the tuning problems.

:func:`ehsd.design.evolution.evolve` reproduces scipy's ``differential_evolution``
(``best1bin``, ``mutation=(0.5, 1)``, ``recombination=0.7``, ``updating="deferred"``,
``vectorized=True``, a scrambled Sobol' start) draw for draw.  This measures what the
hand-written copy costs or saves against calling scipy itself, with the batched
evaluation kept for both: scipy's ``vectorized=True`` passes the population as an array
(d, S), fed to the same :meth:`ehsd.design.problem.TuningProblem.score` that ours calls.

The problems are those ``ehsd.tune`` solves on the paper's drive (``preset("paper")``),
with the default objective (the settling time) and constraints (no overshoot, no
reversal), tune's popsize (24) and maxiter (60), over each kind's default search space:
the real PD, a lead-lag and a PID.  For each problem and seed, each side runs
``--repeat`` times (interleaved, each side first half of the time, so both see the same
state of a shared machine); the
evolution alone is timed (no polish: the same for both).  Both must reach the same
optimum (the same objective value within the evolution's tolerance; here the same
point, bit for bit); the run stops otherwise.  Printed: per problem the min and median
time of each side over seeds × repeats and the ratio scipy / ehsd, the evolution's own
bookkeeping (the same runs with a free objective), the cost of ``import scipy.optimize``
in a fresh interpreter (which a tuning command without it does not pay), and the
machine with its load average.

Usage::

    python benchmarks/bench_evolution.py [--seeds 0 1 2] [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import time
import warnings
from collections.abc import Callable
from datetime import UTC, datetime

import numpy as np

import ehsd
from ehsd.design.bounds import search_space
from ehsd.design.constraints import Constraints
from ehsd.design.evolution import evolve
from ehsd.design.problem import TuningProblem

#: The kinds tuned, as ``ehsd.tune`` names them.
KINDS = ("real-pd", "lead-lag", "pid")
#: ``ehsd.tune``'s defaults.
POPSIZE, MAXITER, TOL = 24, 60, 1e-8


def _problem(kind: str) -> TuningProblem:
    """The problem ``ehsd.tune(preset("paper"), kind)`` solves (nominal, default
    objective and constraints)."""
    drive = ehsd.preset("paper")
    return TuningProblem(
        drive,
        kind,
        objective="settling_time",
        constraints=Constraints(),
        criterion=None,
        space=search_space(drive, kind),
        opts={"step": 27.0, "band": 0.02, "reversal_tol": ehsd.REVERSAL_TOL},
        robust=None,
        robust_samples=1,
        robust_quantile=1.0,
        seed=0,
    )


Score = Callable[[np.ndarray], np.ndarray]


def _ours(score: Score, lo: np.ndarray, hi: np.ndarray, seed: int) -> tuple[np.ndarray, float]:
    x, _ = evolve(
        lambda x, parent: score(x), lo, hi, seed=seed, popsize=POPSIZE, maxiter=MAXITER, tol=TOL
    )
    return x, float(score(x[:, None])[0])


def _scipy(score: Score, lo: np.ndarray, hi: np.ndarray, seed: int) -> tuple[np.ndarray, float]:
    from scipy.optimize import differential_evolution

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # seed= (a RandomState, as ours) over rng=
        r = differential_evolution(
            score,
            list(zip(lo, hi, strict=True)),
            strategy="best1bin",
            mutation=(0.5, 1.0),
            recombination=0.7,
            tol=TOL,
            seed=seed,
            popsize=POPSIZE,
            maxiter=MAXITER,
            init="sobol",
            vectorized=True,
            updating="deferred",
            polish=False,
        )
    return np.asarray(r.x), float(r.fun)


def _timed(
    run: Callable[[Score, np.ndarray, np.ndarray, int], tuple[np.ndarray, float]],
    score: Score,
    lo: np.ndarray,
    hi: np.ndarray,
    seed: int,
) -> tuple[float, np.ndarray, float]:
    t0 = time.perf_counter()
    x, f = run(score, lo, hi, seed)
    return time.perf_counter() - t0, x, f


def _import_cost() -> float:
    """Seconds of ``import scipy.optimize`` in a fresh interpreter (numpy imported)."""
    code = (
        "import time, numpy; t = time.perf_counter(); import scipy.optimize; "
        "print(time.perf_counter() - t)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout)


def _row(name: str, ours: list[float], theirs: list[float]) -> str:
    lo_o, lo_s = min(ours), min(theirs)
    md_o, md_s = statistics.median(ours), statistics.median(theirs)
    return (
        f"  {name:<10} ehsd min {lo_o:8.4f} s  median {md_o:8.4f} s | scipy min {lo_s:8.4f} s"
        f"  median {md_s:8.4f} s | ratio scipy/ehsd min {lo_s / lo_o:5.3f}"
        f"  median {md_s / md_o:5.3f}"
    )


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print the figures."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--kinds", nargs="+", default=list(KINDS))
    args = parser.parse_args(argv)
    load0 = os.getloadavg()
    print(
        f"bench_evolution: {datetime.now(UTC):%Y-%m-%d %H:%M} UTC, "
        f"{platform.processor() or platform.machine()} ({platform.platform()}), "
        f"os.cpu_count() = {os.cpu_count()}, python {platform.python_version()}"
    )
    print(f"  load average at start: {' '.join(f'{x:.2f}' for x in load0)}")
    print(f"  import scipy.optimize (fresh interpreter): {_import_cost():.3f} s")
    _scipy(lambda x: (x**2).sum(0), np.zeros(1), np.ones(1), 0)  # scipy imported, warm
    for kind in args.kinds:
        problem = _problem(kind)
        lo, hi = problem.lo, problem.hi
        problem.score(((lo + hi) / 2)[:, None])  # kernels compiled or loaded
        ours: list[float] = []
        theirs: list[float] = []
        free_o: list[float] = []
        free_s: list[float] = []
        centre, width = (lo + hi) / 2, hi - lo

        def free(x: np.ndarray, c: np.ndarray = centre, w: np.ndarray = width) -> np.ndarray:
            out: np.ndarray = (((x - c[:, None]) / w[:, None]) ** 2).sum(0)
            return out

        for seed in args.seeds:
            for r in range(args.repeat):
                if (seed + r) % 2:  # each side first half of the time
                    t_s, x_s, f_s = _timed(_scipy, problem.score, lo, hi, seed)
                    t_o, x_o, f_o = _timed(_ours, problem.score, lo, hi, seed)
                else:
                    t_o, x_o, f_o = _timed(_ours, problem.score, lo, hi, seed)
                    t_s, x_s, f_s = _timed(_scipy, problem.score, lo, hi, seed)
                if not abs(f_o - f_s) <= TOL * abs(f_s):
                    print(f"  {kind} seed {seed}: optima differ ({f_o!r} against {f_s!r})")
                    return 1
                same = "the same point" if np.array_equal(x_o, x_s) else "another point"
                ours.append(t_o)
                theirs.append(t_s)
                free_o.append(_timed(_ours, free, lo, hi, seed)[0])
                free_s.append(_timed(_scipy, free, lo, hi, seed)[0])
            print(
                f"  {kind} seed {seed}: optimum {f_o:.6g} s ({same}), "
                f"ehsd {t_o:.3f} s, scipy {t_s:.3f} s"
            )
        print(_row(kind, ours, theirs))
        print(_row("  (free)", free_o, free_s))
    print(f"  load average at end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
