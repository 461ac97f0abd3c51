"""Benchmark: ehsd's batched digital-link figures against python-control, per design.

The task: the step figures of the paper's drive (``preset("paper")``, ΔU = 27 V) with a
digital real PD link (Tustin, output held, sampled at ``--Ts``, T_in = 0.117 ms) for a
``grid × grid`` batch (k in [1, 6], T in [0, 0.06] s).

(a) ehsd: ``sampled_step_quality(drive, link, sample_time=Ts)`` for the whole grid in one
    call; the first call (compile or cache load) is apart, then best of ``--repeat``.
    Every figure is exact, between the samples included.
(b) python-control doing the same, one design at a time, on a random ``--sample`` of the
    grid: ``sample_system`` of the continuous plant (ZOH) and of the link (Tustin),
    ``feedback``, ``step_response`` and ``step_info`` (its figures are those of the
    samples: python-control sees nothing between them).  The plant is built from
    transfer-function blocks once, outside the timing.  Its cost per design is
    extrapolated to the grid.
(c) checks on the sample: the steady state to 1e-9, python-control's settling time (the
    sample after the last one outside the band) at most one sample after ehsd's exact one
    and not before the last sample outside it, its peak (a sample) not above ehsd's exact
    one.
(d) prints the per-design times, the ratio, and the machine with its load average.

Usage::

    PYTHONPATH=src python3 benchmarks/bench_sampled.py [--grid 50] [--sample 100] [--Ts 1e-4]

Exit code 0 when the checks pass, 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from typing import Any

import control as ct
import numba
import numpy as np

import ehsd
from ehsd.compute.sampled import sampled_step_quality

STEP = 27.0  # V, section 4 of the paper
T_IN = 1.17e-4  # s, T_min/10: condition (3)


def _plant(p: dict[str, float]) -> ct.StateSpace:
    """The drive from the held command to y, from python-control's tf blocks of Fig. 3."""
    winding = ct.tf([1.0], [p["T_cw"], 1.0])
    amplifier = ct.tf([p["k_Qi"]], [p["T_2a"] ** 2, p["T_1a"], 1.0])
    F, T_c, zeta_c = p["F"], p["T_c"], p["zeta_c"]
    cylinder = ct.tf([1.0], [F * T_c**2, F * 2 * zeta_c * T_c, F, 0.0])
    return ct.ss(p["k_eb"] * winding * amplifier * cylinder)


def measure(
    grid: int = 50, sample: int = 100, Ts: float = 1e-4, seed: int = 0, repeat: int = 3
) -> dict[str, Any]:
    """Run the benchmark; every figure the report prints, in one dict (times in seconds,
    ``passed``: the agreement checks)."""
    if grid < 2 or sample < 1 or repeat < 1 or not Ts > 0:
        raise ValueError("grid must be >= 2, sample and repeat >= 1, Ts > 0")
    drive = ehsd.preset("paper")
    ts = Ts
    k_axis = np.linspace(1.0, 6.0, grid)
    T_axis = np.linspace(0.0, 0.06, grid)
    link = ehsd.RealPD(k=k_axis[:, None], T=T_axis[None, :], T_in=T_IN)
    n_designs = grid * grid

    # (a) ehsd, batched; the first call compiles (or loads) the kernels and is not timed
    sampled_step_quality(drive, ehsd.RealPD(k=[1.0, 6.0], T=[0.0, 0.04], T_in=T_IN), sample_time=ts)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        q = sampled_step_quality(drive, link, sample_time=ts)
        times.append(time.perf_counter() - t0)
    t_ehsd = min(times) / n_designs

    # (b) python-control on a random sample of the stable designs
    rng = np.random.default_rng(seed)
    stable_flat = np.flatnonzero(q.stable.ravel())
    pick = rng.choice(stable_flat, size=min(sample, stable_flat.size), replace=False)
    ij = [np.unravel_index(int(f), q.shape) for f in pick]
    params = {k: float(v) for k, v in drive.as_dict().items()}  # type: ignore[arg-type]
    plant = _plant(params)
    k_fb = params["k_fb"]
    infos = []
    t_pc = 0.0
    for i, j in ij:
        k, T = float(k_axis[i]), float(T_axis[j])
        t0 = time.perf_counter()
        pd = ct.sample_system(plant, ts, "zoh")
        wd = ct.sample_system(ct.tf([T, k], [T_IN, 1.0]), ts, "tustin")
        cl = ct.feedback(pd * wd, k_fb)
        resp = ct.step_response(STEP * cl)
        info = ct.step_info(resp.outputs, resp.time, yfinal=STEP / k_fb)
        t_pc += time.perf_counter() - t0
        infos.append((info, np.asarray(resp.outputs), np.asarray(resp.time)))
    m = len(ij)
    t_pc /= m
    # ehsd one design per call, apart from python-control
    t_single = 0.0
    for i, j in ij:
        one = ehsd.RealPD(k=float(k_axis[i]), T=float(T_axis[j]), T_in=T_IN)
        t0 = time.perf_counter()
        sampled_step_quality(drive, one, sample_time=ts)
        t_single += time.perf_counter() - t0
    t_single /= m

    # (c) agreement on the sample
    ok_ss = ok_ts = ok_pk = unsettled = 0
    mismatches: list[str] = []
    for (i, j), (info, y, t) in zip(ij, infos, strict=True):
        tag = f"k={k_axis[i]:.4f}, T={T_axis[j]:.4f}"
        y_ss = float(q.steady_state[i, j])
        if abs(info["SteadyStateValue"] / y_ss - 1) <= 1e-9:
            ok_ss += 1
        else:
            mismatches.append(f"{tag}: steady state {info['SteadyStateValue']} vs {y_ss}")
        tsq = float(q.settling_time[i, j])
        out = np.flatnonzero(np.abs(y / y_ss - 1) > q.band)
        if not np.isfinite(info["SettlingTime"]) or out.size == 0 or out[-1] == y.size - 1:
            unsettled += 1  # python-control's automatic span ends before it settles
        elif t[out[-1]] <= tsq * (1 + 1e-12) and info["SettlingTime"] - tsq <= ts * (1 + 1e-9):
            ok_ts += 1
        else:
            mismatches.append(f"{tag}: settling {info['SettlingTime']:.6g} vs {tsq:.6g}")
        if (
            info["Peak"] <= float(q.peak[i, j]) * (1 + 1e-12)
            or float(q.overshoot_percent[i, j]) == 0
        ):
            ok_pk += 1
        else:
            mismatches.append(f"{tag}: peak {info['Peak']:.6g} vs {float(q.peak[i, j]):.6g}")

    return {
        "grid": grid,
        "seed": seed,
        "repeat": repeat,
        "Ts": ts,
        "designs": n_designs,
        "batch_seconds": times,
        "ehsd_batched": t_ehsd,
        "ehsd_single": t_single,
        "control": t_pc,
        "ratio_batched": t_pc / t_ehsd,
        "ratio_single": t_pc / t_single,
        "mean_intervals": float(np.mean(q.intervals)),
        "sample": m,
        "ok_steady_state": ok_ss,
        "ok_settling_time": ok_ts,
        "ok_peak": ok_pk,
        "unsettled": unsettled,
        "mismatches": mismatches,
        "passed": not mismatches,
        "load_average": os.getloadavg(),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grid", type=int, default=50, help="points per axis (default 50)")
    parser.add_argument(
        "--sample", type=int, default=100, help="designs timed with python-control (default 100)"
    )
    parser.add_argument("--Ts", type=float, default=1e-4, help="sample time [s] (default 1e-4)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the sample (default 0)")
    parser.add_argument("--repeat", type=int, default=3, help="ehsd timings, best of (default 3)")
    args = parser.parse_args(argv)
    if args.grid < 2 or args.sample < 1 or args.repeat < 1 or not args.Ts > 0:
        parser.error("--grid must be >= 2, --sample and --repeat >= 1, --Ts > 0")

    r = measure(args.grid, args.sample, args.Ts, args.seed, args.repeat)
    ts, n_designs, times, m = args.Ts, r["designs"], r["batch_seconds"], r["sample"]
    t_ehsd, t_single, t_pc = r["ehsd_batched"], r["ehsd_single"], r["control"]
    ok_ss, ok_ts, ok_pk, unsettled = (
        r["ok_steady_state"],
        r["ok_settling_time"],
        r["ok_peak"],
        r["unsettled"],
    )
    mismatches = r["mismatches"]

    # (d) report
    print("ehsd digital-link (sampled-data) benchmark")
    print(
        f"  machine     : {platform.processor() or platform.machine()} ({platform.platform()}),"
        f" os.cpu_count() = {os.cpu_count()}, numba threads = {numba.get_num_threads()},"
        f" load average {', '.join(f'{x:.2f}' for x in r['load_average'])}"
    )
    print(
        f"  versions    : python {platform.python_version()}, numpy {np.__version__},"
        f" numba {numba.__version__}, control {ct.__version__}, ehsd {ehsd.__version__}"
    )
    print(
        f"  designs     : ehsd {args.grid}x{args.grid} = {n_designs} (k in [1, 6], T in"
        f" [0, 0.06] s, T_in = {T_IN * 1e3:g} ms, Tustin, T_s = {ts * 1e3:g} ms, paper drive);"
        f" python-control sample {m} (seed {args.seed})"
    )
    print(
        f"  ehsd batch  : {min(times):.4f} s total, best of {args.repeat}"
        f" ({', '.join(f'{t:.4f}' for t in times)}); mean internal steps a design"
        f" {r['mean_intervals']:.0f}"
    )
    print()
    print("  per design                                          time")
    print(f"  ehsd sampled_step_quality, batched           {t_ehsd * 1e6:10.1f} us")
    print(f"  ehsd sampled_step_quality, one design a call {t_single * 1e6:10.1f} us")
    print("  control sample_system x2 + feedback")
    print(f"          + step_response + step_info          {t_pc * 1e6:10.1f} us")
    print()
    print(f"  ratio python-control / ehsd batched : {t_pc / t_ehsd:8.1f}x")
    print(f"  ratio python-control / ehsd single  : {t_pc / t_single:8.1f}x")
    print()
    print(f"  agreement on {m} designs:")
    print(f"    steady state (rel 1e-9)                         {ok_ss}/{m}")
    print(
        f"    settling time: exact within its last sample     {ok_ts}/{m - unsettled}"
        f"  ({unsettled} not settled within python-control's span)"
    )
    print(f"    peak of the samples <= exact peak               {ok_pk}/{m}")
    for line in mismatches[:10]:
        print("    MISMATCH", line)
    passed = not mismatches
    print("  checks:", "passed" if passed else f"FAILED ({len(mismatches)} mismatches)")
    return 0 if passed else 1


if __name__ == "__main__":
    sys.exit(main())
