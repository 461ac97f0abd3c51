"""Benchmark: check-robust in process and on a 2-worker local Dask cluster.

The issue's case: the robustness of a design at 10⁷ Monte Carlo drives on the linear
model, and 10⁵ on the nonlinear (physical) drive.  Each run is a fresh subprocess (the
client), so its peak memory is its own: the high-water mark ``VmHWM`` of the client, and
of each worker (read on the workers with ``Client.run`` before the cluster closes).  The time is the
check's call alone, after a warm-up check of a few hundred drives in the same process
(the kernels loaded from numba's cache, the workers started).  Both runs must give the
same result bit for bit (the JSON form, the percentiles and the histograms are
compared).

On this 2-core machine a 2-worker cluster can at best halve the time of a check that
runs on one core in process: the in-process check runs its kernel on numba's threads
(two here) too, so the ratio measures what the chunked cluster run costs against the
in-process one on the same cores, not a speed-up from more machines.

Usage::

    python benchmarks/bench_distributed.py            # 10⁷ linear, 10⁵ nonlinear
    python benchmarks/bench_distributed.py --quick    # 10⁶ linear, 10⁴ nonlinear
    python benchmarks/bench_distributed.py --linear 2000000 --nonlinear 0 --json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parent / "examples"

#: The client of one run: prints one JSON line (time, memory, the result's digest).
_CLIENT = r"""
import hashlib, json, os, resource, sys, time
import numpy as np
import ehsd
from ehsd.compute.cluster import ClusterSpec, runner

kind, mode, samples = sys.argv[1], sys.argv[2], int(sys.argv[3])

def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize()

def peak():
    # the high-water mark of this process's own memory (ru_maxrss would start from the
    # RSS of the process that started it: a worker's from its nanny's, the client's)
    with open("/proc/self/status") as f:
        return int(next(x for x in f if x.startswith("VmHWM:")).split()[1]) * 1024

def case():
    if kind == "linear":
        tol = ehsd.Tolerances({"T_c": 0.2, "zeta_c": 0.3, "k_Qi": 0.1})
        return ehsd.check_robust, (ehsd.preset("paper"), ehsd.RealPD(k=6.0, T=0.04), tol), {}
    from bench_distributed import nonlinear_case
    return nonlinear_case()

def digest(r):
    h = hashlib.sha256(json.dumps(r.to_dict(), sort_keys=True).encode())
    for name in sorted(r.histograms):
        counts, edges = r.histograms[name]
        h.update(name.encode()); h.update(counts.tobytes()); h.update(edges.tobytes())
    return h.hexdigest()

if __name__ == "__main__":
    check, args, kwargs = case()
    spec = ClusterSpec(workers=2) if mode == "cluster" else None
    with runner(spec) as where:
        check(*args, samples=300, seed=1, runner=where, **kwargs)  # warm-up
        before = rss()
        t0 = time.perf_counter()
        result = check(*args, samples=samples, seed=1, runner=where, **kwargs)
        seconds = time.perf_counter() - t0
        top = peak()
        workers = []
        if not where.in_process:
            workers = sorted(where.client.run(peak).values())
    print(json.dumps({
        "seconds": seconds, "client_peak": top, "client_added": top - before,
        "worker_peaks": workers, "digest": digest(result),
        "stable_fraction": result.stable_fraction,
    }))
"""


def nonlinear_case() -> tuple[Any, tuple[Any, ...], dict[str, Any]]:
    """The nonlinear check: the example's physical drive and tolerances, its link."""
    import ehsd
    from ehsd.config.document import load_config
    from ehsd.config.sections import tolerances

    cfg = load_config(str(EXAMPLES / "paper-physical-tolerances.toml"))
    tol = tolerances(cfg, physical=True)
    assert cfg.physical is not None and tol is not None
    return ehsd.check_robust, (cfg.physical, cfg.link, tol), {"step": cfg.step}


def run(kind: str, mode: str, samples: int) -> dict[str, Any]:
    """One client in a fresh process; its JSON line."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]),
    }
    done = subprocess.run(
        [sys.executable, "-c", _CLIENT, kind, mode, str(samples)],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    if done.returncode != 0:
        raise SystemExit(f"{kind} {mode} failed:\n{done.stderr[-3000:]}")
    out: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    return out


def _mb(n: float, sign: bool = False) -> str:
    return f"{n / 2**20:+.0f} MB" if sign else f"{n / 2**20:.0f} MB"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--linear", type=int, default=None, help="linear samples (default 10^7)")
    p.add_argument("--nonlinear", type=int, default=None, help="nonlinear samples (10^5)")
    p.add_argument("--quick", action="store_true", help="10^6 linear, 10^4 nonlinear")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    a = p.parse_args()
    cases = {
        "linear": a.linear if a.linear is not None else (10**6 if a.quick else 10**7),
        "nonlinear": a.nonlinear if a.nonlinear is not None else (10**4 if a.quick else 10**5),
    }
    load = os.getloadavg()
    report: dict[str, Any] = {"load_before": load, "cases": {}}
    for kind, samples in cases.items():
        if samples <= 0:
            continue
        here = run(kind, "here", samples)
        there = run(kind, "cluster", samples)
        report["cases"][kind] = {
            "samples": samples,
            "in_process": here,
            "cluster_2_workers": there,
            "identical": here["digest"] == there["digest"],
            "ratio": here["seconds"] / there["seconds"],
        }
        if not a.json:
            print(f"check-robust, {kind}, {samples:.0e} samples:")
            print(
                f"  in process : {here['seconds']:8.1f} s, client peak {_mb(here['client_peak'])}"
                f" ({_mb(here['client_added'], True)} during the check)"
            )
            print(
                f"  2 workers  : {there['seconds']:8.1f} s, client peak "
                f"{_mb(there['client_peak'])} ({_mb(there['client_added'], True)}), workers' peaks "
                + ", ".join(_mb(w) for w in there["worker_peaks"])
            )
            print(
                f"  in process / cluster: {here['seconds'] / there['seconds']:.2f}; identical "
                f"results: {here['digest'] == there['digest']}"
            )
    report["load_after"] = os.getloadavg()
    if a.json:
        print(json.dumps(report, indent=2))
    else:
        print(
            "load average before {:.2f} {:.2f} {:.2f}, after {:.2f} {:.2f} {:.2f}".format(
                *report["load_before"], *report["load_after"]
            )
        )
    if not all(c["identical"] for c in report["cases"].values()):
        raise SystemExit("the cluster's result differs from the in-process one")


if __name__ == "__main__":
    main()
