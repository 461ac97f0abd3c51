"""Benchmark: ehsd's batched step metrics against python-control, per design.

One run:

(a) warms up ehsd's compiled kernels (not timed), then times ``ehsd.step_quality`` on a
    ``grid × grid`` batch of real-PD links (k in [1, 6], T in [0, 0.1] s) on the paper's
    drive, best of ``--repeat``;
(b) times python-control's ``r = control.step_response(27*sys)`` followed by
    ``control.step_info(r.outputs, r.time, yfinal=...)`` (the metrics of that same
    simulation: python-control's cheapest path to a response and its figures) per design
    on a random ``--sample`` of the same grid (``sys`` is a ``control.ss`` from
    ``ehsd.to_control``, built before timing); as separate columns, ehsd called one design
    at a time, and building the system the way a python-control user would (``ct.tf``
    blocks of Fig. 3 and ``ct.feedback``);
(c) checks that the two agree on the sample: steady state, settling time within
    python-control's grid step (its SettlingTime is the first sample after the last one
    outside the 2 % band, so it lies in [t_s, t_s + dt]), and the sign of the overshoot
    (ehsd's exact overshoot may be positive but below what python-control's samples see);
(d) prints the per-design times, the ratio, and the machine.

Usage::

    PYTHONPATH=src python3 benchmarks/bench_step_metrics.py [--grid 100] [--sample 200] [--seed 0]

Exit code 0 when the checks pass, 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import control as ct
import numba
import numpy as np

import ehsd
from ehsd.model.scheme import closed_loop

# the tests' independent reference of the reversal count (tests/reference_helpers.py)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from reference_helpers import reference_reversals

STEP = 27.0  # V, section 4 of the paper


def _user_built_system(p: dict[str, float], k: float, T: float) -> ct.TransferFunction:
    """The closed loop of Fig. 3 built from transfer-function blocks, as a python-control
    user would write it."""
    link = ct.tf([T, k], [1.0])
    winding = ct.tf([1.0], [p["T_cw"], 1.0])
    amplifier = ct.tf([p["k_Qi"]], [p["T_2a"] ** 2, p["T_1a"], 1.0])
    F, T_c, zeta_c = p["F"], p["T_c"], p["zeta_c"]
    cylinder = ct.tf([1.0], [F * T_c**2, F * 2 * zeta_c * T_c, F, 0.0])
    forward = p["k_eb"] * link * winding * amplifier * cylinder
    return ct.feedback(forward, p["k_fb"])


def measure(grid: int = 100, sample: int = 200, seed: int = 0, repeat: int = 7) -> dict[str, Any]:
    """Run the benchmark; every figure the report prints, in one dict (times in seconds).

    ``passed`` tells whether the agreement checks passed; ``mean_intervals`` is the mean
    number of sample intervals per design of the batched run (``StepQuality.intervals``)
    and ``order`` the closed loop's order, for ``run_all.py``'s FLOP bound.
    """
    if grid < 2 or sample < 1 or repeat < 1:
        raise ValueError("grid must be >= 2, sample and repeat >= 1")
    drive = ehsd.preset("paper")
    k_axis = np.linspace(1.0, 6.0, grid)
    T_axis = np.linspace(0.0, 0.1, grid)
    link = ehsd.RealPD(k=k_axis[:, None], T=T_axis[None, :])
    n_designs = grid * grid

    # (a) ehsd, batched; the first call compiles (or loads) the kernels and is not timed
    ehsd.step_quality(drive, ehsd.RealPD(k=[1.0, 6.0], T=[0.0, 0.04]))
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        q = ehsd.step_quality(drive, link)
        times.append(time.perf_counter() - t0)
    t_ehsd = min(times) / n_designs

    # (b) python-control on a random sample of the stable designs of the same grid
    rng = np.random.default_rng(seed)
    stable_flat = np.flatnonzero(q.stable.ravel())
    pick = rng.choice(stable_flat, size=min(sample, stable_flat.size), replace=False)
    ij = [np.unravel_index(int(f), q.shape) for f in pick]
    designs = [(float(k_axis[i]), float(T_axis[j])) for i, j in ij]
    systems = [ct.ss(ehsd.to_control(drive, ehsd.RealPD(k=k, T=T))) for k, T in designs]
    t_resp = t_info = t_build = t_single = 0.0
    infos = []
    grids = []
    pc_reversals = []
    for sys_ in systems:
        y_final = STEP * float(np.real(sys_.dcgain()))
        t0 = time.perf_counter()
        resp = ct.step_response(STEP * sys_)
        t1 = time.perf_counter()
        info = ct.step_info(resp.outputs, resp.time, yfinal=y_final)
        t2 = time.perf_counter()
        t_resp += t1 - t0
        t_info += t2 - t1
        infos.append(info)
        grids.append(float(resp.time[1] - resp.time[0]))
        y = np.asarray(resp.outputs) / info["SteadyStateValue"]
        pc_reversals.append(reference_reversals(y, q.reversal_tol / abs(y_final)))  # 1 µm of y_ss
    params = drive.as_dict()
    for k, T in designs:
        t0 = time.perf_counter()
        _user_built_system(params, k, T)  # type: ignore[arg-type]
        t_build += time.perf_counter() - t0
    # in a loop of its own, apart from python-control's calls
    for k, T in designs:
        one = ehsd.RealPD(k=k, T=T)
        t0 = time.perf_counter()
        ehsd.step_quality(drive, one)
        t_single += time.perf_counter() - t0
    m = len(systems)
    t_resp, t_info, t_build, t_single = t_resp / m, t_info / m, t_build / m, t_single / m

    # (c) agreement on the sample
    ok_ss = ok_ts = ok_os = ok_char = 0
    unsettled = 0
    mismatches: list[str] = []
    for (i, j), info, dt, rev in zip(ij, infos, grids, pc_reversals, strict=True):
        y_ss = float(q.steady_state[i, j])
        ts = float(q.settling_time[i, j])
        os_ = float(q.overshoot_percent[i, j])
        tag = f"k={k_axis[i]:.4f}, T={T_axis[j]:.4f}"
        if abs(info["SteadyStateValue"] / y_ss - 1) <= 1e-9:
            ok_ss += 1
        else:
            mismatches.append(f"{tag}: steady state {info['SteadyStateValue']} vs {y_ss}")
        ts_pc = info["SettlingTime"]
        if not np.isfinite(ts_pc):
            unsettled += 1  # python-control's automatic span ends before the response settles
        elif -1e-12 <= ts_pc - ts <= dt * (1 + 1e-9):
            ok_ts += 1
        else:
            mismatches.append(f"{tag}: settling {ts_pc:.6g} vs {ts:.6g} (dt {dt:.3g})")
        # a sampled maximum lies below the exact one by O((omega dt)^2): ehsd may see a
        # tiny overshoot the samples miss; the reverse would be an error
        if (info["Overshoot"] > 0) == (os_ > 0) or (info["Overshoot"] == 0 and os_ < 0.1):
            ok_os += 1
        else:
            mismatches.append(f"{tag}: overshoot {info['Overshoot']:.4g} % vs {os_:.4g} %")
        if min(rev, 2) == min(int(q.velocity_reversals[i, j]), 2):
            ok_char += 1

    return {
        "grid": grid,
        "seed": seed,
        "repeat": repeat,
        "designs": n_designs,
        "batch_seconds": times,
        "ehsd_batched": t_ehsd,
        "ehsd_single": t_single,
        "control_step_response": t_resp,
        "control_step_info": t_info,
        "control_build": t_build,
        "control_total": t_resp + t_info,
        "ratio_batched": (t_resp + t_info) / t_ehsd,
        "ratio_single": (t_resp + t_info) / t_single,
        "sample": m,
        "median_dt": float(np.median(grids)),
        "ok_steady_state": ok_ss,
        "ok_settling_time": ok_ts,
        "ok_overshoot_sign": ok_os,
        "ok_character": ok_char,
        "unsettled": unsettled,
        "mismatches": mismatches,
        "passed": not mismatches,
        "mean_intervals": float(np.mean(q.intervals)),  # all designs: the batch's work
        "order": int(closed_loop(drive, ehsd.RealPD(k=6.0, T=0.04)).A.shape[-1]),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grid", type=int, default=100, help="points per axis (default 100)")
    parser.add_argument(
        "--sample", type=int, default=200, help="designs timed with python-control (default 200)"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the sample (default 0)")
    parser.add_argument("--repeat", type=int, default=7, help="ehsd timings, best of (default 7)")
    args = parser.parse_args(argv)
    if args.grid < 2 or args.sample < 1 or args.repeat < 1:
        parser.error("--grid must be >= 2, --sample and --repeat >= 1")
    r = measure(args.grid, args.sample, args.seed, args.repeat)
    m, times = r["sample"], r["batch_seconds"]

    # (d) report
    print("ehsd step-metrics benchmark")
    print(
        f"  machine     : {platform.processor() or platform.machine()} ({platform.platform()}),"
        f" os.cpu_count() = {os.cpu_count()}, numba threads = {numba.get_num_threads()}"
    )
    print(
        f"  versions    : python {platform.python_version()}, numpy {np.__version__},"
        f" numba {numba.__version__}, control {ct.__version__}, ehsd {ehsd.__version__}"
    )
    print(
        f"  designs     : ehsd {args.grid}x{args.grid} = {r['designs']} (k in [1, 6], T in"
        f" [0, 0.1] s, paper drive); python-control sample {m} (seed {args.seed})"
    )
    print(
        f"  ehsd batch  : {min(times):.4f} s total, best of {args.repeat}"
        f" ({', '.join(f'{t:.4f}' for t in times)})"
    )
    print()
    print("  per design                                    time")
    print(f"  ehsd step_quality, batched                 {r['ehsd_batched'] * 1e6:10.1f} us")
    print(f"  ehsd step_quality, one design per call     {r['ehsd_single'] * 1e6:10.1f} us")
    print(
        f"  control.step_response(27*sys)              {r['control_step_response'] * 1e6:10.1f} us"
    )
    print(f"  control.step_info(samples of that response){r['control_step_info'] * 1e6:10.1f} us")
    print(f"  control step_response + step_info          {r['control_total'] * 1e6:10.1f} us")
    print(
        f"  (building sys with ct.tf + ct.feedback     {r['control_build'] * 1e6:10.1f} us,"
        " not in ratio)"
    )
    print()
    print(f"  ratio (step_response + step_info) / ehsd batched : {r['ratio_batched']:8.0f}x")
    print(f"  ratio (step_response + step_info) / ehsd single  : {r['ratio_single']:8.1f}x")
    print()
    print(
        f"  agreement on {m} designs (python-control's grid: median dt"
        f" {r['median_dt'] * 1e3:.3f} ms):"
    )
    print(f"    steady state (rel 1e-9)                  {r['ok_steady_state']}/{m}")
    print(
        f"    settling time in [t_s, t_s + dt]         {r['ok_settling_time']}/{m - r['unsettled']}"
        f"  ({r['unsettled']} not settled within python-control's span)"
    )
    print(f"    overshoot sign                           {r['ok_overshoot_sign']}/{m}")
    print(
        f"    character from python-control's samples  {r['ok_character']}/{m}  (informational:"
        " coarse samples can miss small turns)"
    )
    mismatches = r["mismatches"]
    for line in mismatches[:10]:
        print("    MISMATCH", line)
    passed = r["passed"]
    print("  checks:", "passed" if passed else f"FAILED ({len(mismatches)} mismatches)")
    return 0 if passed else 1


if __name__ == "__main__":
    sys.exit(main())
