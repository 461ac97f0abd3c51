"""Benchmark: ehsd's batched nonlinear step against scipy's ``solve_ivp`` design by design.

The task: the nonlinear step responses of the paper's physical drive
(``physical_preset("paper")``, the 27 V step, current limit 1 A) for a grid of real PD
links (k, T) — 40 × 25 = 1000 designs by default, T_in held at its config default 0 (the
ideal PD) or at ``--T-in``.

(a) ehsd: ``nonlinear_step(physical, RealPD(k=K, T=T, T_in=...), 27.0)``: one compiled,
    parallel call for the whole grid (the default linearly implicit Rodas4, or with
    ``--method dopri5`` the explicit Dormand–Prince 5(4); rtol 1e-7, every figure followed on the
    fly); the first call (compile or cache load) is apart, then best of ``--repeat``.
(b) the reference, what a user would write without ehsd: the same equations
    (``reference_rhs``, the compiled right-hand side called from Python: the reference is
    not handicapped by a Python right-hand side) integrated by ``solve_ivp`` (LSODA,
    rtol 1e-7, atol 1e-7 of each state's scale) one design at a time, on ``--budget``
    designs drawn from the grid, to the same span, with the settling time of the sampled
    y (1e-3 s grid, the last sample outside the band).  Its cost per design is
    extrapolated to the grid.
(c) prints the time per design, the ratio, the agreement of the settling times, and the
    machine with its load average.

Usage::

    PYTHONPATH=src python3 benchmarks/bench_nonlinear.py [--budget 40] [--repeat 3]
                                                        [--T-in 0] [--json]
                                                        [--method dopri5|rosenbrock]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from ehsd.compute.nonlinear import nonlinear_step, reference_rhs
from ehsd.model.links import RealPD
from ehsd.model.physical import physical_preset


def _reference(physical, link, step: float, t_end: float, band: float) -> float:
    f, z0, y_ss = reference_rhs(physical, link, step)
    n = z0.size
    y_index = n - 1 - 0  # no feedback states for a real PD: y is the last state
    scale = np.maximum(np.abs(z0), 1e-3)
    sol = solve_ivp(
        f, (0.0, t_end), z0, method="LSODA", rtol=1e-7, atol=1e-7 * scale, dense_output=True
    )
    t = np.arange(0.0, t_end, 1e-3)
    y = sol.sol(t)[y_index]
    dy = y_ss - z0[y_index]
    out = np.flatnonzero(np.abs(y - y_ss) > band * abs(dy))
    return float(t[out[-1] + 1]) if out.size and out[-1] + 1 < t.size else float("nan")


def measure(
    budget: int = 40, repeat: int = 3, T_in: float = 0.0, method: str = "rosenbrock"
) -> dict[str, Any]:
    """Run the benchmark; the record ``--json`` prints (times as its keys say)."""
    physical = physical_preset("paper")
    k, T = np.meshgrid(np.linspace(1.0, 8.0, 40), np.linspace(0.0, 0.06, 25), indexing="ij")
    grid = RealPD(k=k.ravel(), T=T.ravel(), T_in=T_in)
    n = k.size
    step = 27.0
    t0 = time.perf_counter()
    nonlinear_step(physical, grid.take([0], (n,)), step, method=method)
    first = time.perf_counter() - t0
    ours = []
    refs = []
    rng = np.random.default_rng(0)
    pick = rng.choice(n, size=min(budget, n), replace=False)
    figs = None
    agree = []
    for _ in range(repeat):  # interleaved: both see the same state of the machine
        t0 = time.perf_counter()
        figs, _ = nonlinear_step(physical, grid, step, method=method)
        ours.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        agree = []
        for i in pick:
            link = grid.take([int(i)], (n,)).item(0)
            ts = _reference(physical, link, step, float(figs.t_end[i]), 0.02)
            agree.append((ts, float(figs.settling_time[i])))
        refs.append((time.perf_counter() - t0) / pick.size)
    assert figs is not None
    per_design = min(ours) / n
    ref_per = min(refs)
    ratio = ref_per / per_design
    diffs = [abs(a - b) / b for a, b in agree if np.isfinite(a) and np.isfinite(b)]
    load = os.getloadavg()
    result = {
        "designs": n,
        "T_in": T_in,
        "method": method,
        "first_call_s": first,
        "ehsd_s": {"min": min(ours), "median": statistics.median(ours)},
        "ehsd_ms_per_design": 1e3 * per_design,
        "solve_ivp_ms_per_design": {"min": 1e3 * ref_per, "median": 1e3 * statistics.median(refs)},
        "ratio": ratio,
        "median_steps": float(np.median(figs.steps)),
        "settling_time_rel_diff_max": max(diffs) if diffs else None,
        "reference_designs": int(pick.size),
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "load_average": load,
    }
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=40, help="designs run by the reference")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--T-in", type=float, default=0.0, dest="T_in")
    ap.add_argument("--method", default="rosenbrock", choices=("dopri5", "rosenbrock"))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    result = measure(args.budget, args.repeat, args.T_in, args.method)
    if args.json:
        print(json.dumps(result, indent=2))
        return
    r = result
    ours, ref = r["ehsd_s"], r["solve_ivp_ms_per_design"]
    print(
        f"nonlinear step, paper's physical drive, 27 V, {r['designs']} real PD designs "
        f"(T_in = {args.T_in}, {args.method})"
    )
    print(f"  first call (compile or cache load): {r['first_call_s']:.2f} s")
    print(
        f"  ehsd batch: {ours['min']:.3f} s min, {ours['median']:.3f} s median "
        f"= {r['ehsd_ms_per_design']:.3f} ms per design ({r['median_steps']:.0f} steps median)"
    )
    print(
        f"  solve_ivp (LSODA) one by one on {r['reference_designs']} designs: "
        f"{ref['min']:.1f} ms per design (median {ref['median']:.1f} ms)"
    )
    print(f"  ratio: {r['ratio']:.0f}× (target >= 50×, <= 2 ms per design)")
    if r["settling_time_rel_diff_max"] is not None:
        print(
            f"  settling times agree to {r['settling_time_rel_diff_max']:.2g} relative"
            " (reference on a 1 ms grid)"
        )
    load = r["load_average"]
    print(f"  machine: {r['machine']}; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


if __name__ == "__main__":
    main()
