"""Benchmark: ``ehsd.identify`` against a plain ``solve_ivp`` + ``least_squares`` loop.

The task: the linear structure's nine parameters (``ehsd.identification.linear.LINEAR``)
fitted to 10 s of a 1 kHz log of the paper's drive with the real PD link k = 6,
T = 0.04 s (random command steps of ±0.5 V every 0.25 s after 0.5 s at rest; the
position with 1 µm of white noise and a 1 µm encoder), from a start 30 % off in every
parameter.  One run:

The command is taken linear between samples (``intersample="foh"``) on both sides, as
``solve_ivp`` needs a continuous input.

(a) ehsd: ``ehsd.identify([log], config, free=LINEAR, intersample="foh", profile="none")``,
    the whole call (its default four starts, the Wald intervals, the residual tests; not the
    profile-likelihood intervals, which the reference does not compute either: with three
    of the nine gains undetermined, ``profile="auto"`` walks each of them to the edges of
    the search box, some 60 s more); the first call (compile or cache load) apart, then best
    of ``--repeat``.  The single-start fit is timed too.
(b) the reference, what a user without ehsd would write: the same closed loop as a state
    space (``ehsd.closed_loop``: the model is not what is timed), simulated by
    ``solve_ivp`` (LSODA, rtol 1e-8, atol 1e-12 m, the command interpolated linearly as
    ehsd's exact simulation takes it: 4e-11 m from it; the fastest of RK45, DOP853 and
    LSODA measured on this system, 2.4 s against 5.5 s and 3.2 s) and fitted by scipy's
    ``least_squares`` in the logarithms of the parameters with its default forward
    differences, one start, with an offset.  By default it runs to convergence; with
    ``--quick`` its cost is extrapolated: the time of a few of its simulations times the
    simulations ehsd's own single-start search needed (the same optimiser).
(c) a second reference, the stronger one for a linear model: ``scipy.signal.lsim`` (an
    exact discretisation, ``interp=True``) in place of ``solve_ivp``, the same
    ``least_squares``, timed per simulation and extrapolated the same way.
(d) prints both times, the ratios, how the estimates agree, and the machine with its
    load average.

Usage::

    PYTHONPATH=src python3 benchmarks/bench_identify.py [--repeat 3] [--quick] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from typing import Any
from unittest import mock

import numpy as np
from scipy import signal
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

import ehsd
from ehsd.identification.linear import LINEAR, fit_linear
from ehsd.identification.logs import Log

DRIVE = ehsd.preset("paper")
LINK = ehsd.RealPD(k=6, T=0.04)


def make_log(seconds: float = 10.0, seed: int = 0) -> Log:
    """The benchmark's log (see the module's description)."""
    rng = np.random.default_rng(seed)
    t = np.arange(round(seconds * 1000)) * 1e-3
    u = np.zeros_like(t)
    for k in range(500, t.size, 250):
        u[k:] = rng.uniform(-0.5, 0.5)
    y = ehsd.forced_response(DRIVE, LINK, t, u).y.ravel() + 1e-6 * rng.standard_normal(t.size)
    return Log("benchmark", t, {"u": u, "y": 1e-6 * np.round(y / 1e-6)})


def _start() -> ehsd.DriveParameters:
    return DRIVE.replace(**{n: 1.3 * float(getattr(DRIVE, n)) for n in LINEAR})


def _plain_simulate(theta: np.ndarray, t: np.ndarray, u: np.ndarray) -> np.ndarray:
    drive = DRIVE.replace(**{n: float(np.exp(v)) for n, v in zip(LINEAR, theta, strict=True)})
    ss = ehsd.closed_loop(drive, LINK)
    A, B, C = ss.A[0], ss.B[0], ss.C[0]

    def f(time_: float, x: np.ndarray) -> np.ndarray:
        return A @ x + B * np.interp(time_, t, u)

    sol = solve_ivp(
        f, (t[0], t[-1]), np.zeros(A.shape[0]), t_eval=t, method="LSODA", rtol=1e-8, atol=1e-12
    )
    return np.asarray(C @ sol.y)


def _lsim_simulate(theta: np.ndarray, t: np.ndarray, u: np.ndarray) -> np.ndarray:
    drive = DRIVE.replace(**{n: float(np.exp(v)) for n, v in zip(LINEAR, theta, strict=True)})
    ss = ehsd.closed_loop(drive, LINK)
    system = signal.StateSpace(ss.A[0], ss.B[0][:, None], ss.C[0][None, :], np.zeros((1, 1)))
    return np.asarray(signal.lsim(system, u, t, interp=True)[1])


def plain_fit(log: Log, max_nfev: int | None = None) -> tuple[np.ndarray, int]:
    """The reference loop; the estimates and its simulations."""
    count = [0]

    def residual(x: np.ndarray) -> np.ndarray:
        count[0] += 1
        return _plain_simulate(x[:-1], log.t, log.u) + x[-1] - log.y

    x0 = np.concatenate([np.log([float(getattr(_start(), n)) for n in LINEAR]), [0.0]])
    r = least_squares(residual, x0, method="trf", max_nfev=max_nfev)
    return np.exp(r.x[:-1]), count[0]


def _designs_simulated(log: Log) -> int:
    """The designs ehsd's single-start search simulates (a Jacobian's batch counts 1 + p):
    the simulations the plain loop makes on the same path."""
    from ehsd.identification import linear

    count = [0]
    inner = linear.forced_response

    def counted(drive: Any, *args: Any) -> Any:
        count[0] += int(drive.size)
        return inner(drive, *args)

    with mock.patch.object(linear, "forced_response", counted):
        fit_linear(_start(), LINK, [log], LINEAR, starts=1, intersample="foh")
    return count[0]


def _agreement(values: np.ndarray, result: ehsd.Identification) -> float:
    """The largest |log| ratio of the plain loop's estimates to ehsd's, over what the data
    determine: six parameters and the gain k_eb·k_Qi/F."""
    ours = dict(zip(result.names, result.values, strict=True))
    theirs = dict(zip(LINEAR, values, strict=True))
    ratios = [theirs[n] / ours[n] for n in ("T_cw", "T_2a", "T_1a", "T_c", "zeta_c", "k_fb")]
    gain = lambda d: d["k_eb"] * d["k_Qi"] / d["F"]  # noqa: E731
    ratios.append(gain(theirs) / gain(ours))
    return float(np.max(np.abs(np.log(ratios))))


def measure(repeat: int = 3, quick: bool = False) -> dict[str, Any]:
    """Run the benchmark; the record ``--json`` prints."""
    log = make_log()
    cfg = ehsd.Config(drive=_start(), link=LINK)
    t0 = time.perf_counter()
    ehsd.identify([log], cfg, free=LINEAR, intersample="foh", profile="none")
    first = time.perf_counter() - t0
    ours, single = [], []
    result = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = ehsd.identify([log], cfg, free=LINEAR, intersample="foh", profile="none")
        ours.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        fit_linear(_start(), LINK, [log], LINEAR, starts=1)
        single.append(time.perf_counter() - t0)
    assert result is not None
    designs = _designs_simulated(log)
    if quick:
        runs = 3
        x = np.log([float(getattr(_start(), n)) for n in LINEAR])
        t0 = time.perf_counter()
        for _ in range(runs):
            _plain_simulate(x, log.t, log.u)
        per = (time.perf_counter() - t0) / runs
        plain = per * designs
        agreement = None
        mode = f"extrapolated: {per * 1e3:.0f} ms a simulation × {designs}"
    else:
        t0 = time.perf_counter()
        values, count = plain_fit(log)
        plain = time.perf_counter() - t0
        mode = f"run to convergence, {count} simulations"
        agreement = _agreement(values, result)
    x = np.log([float(getattr(_start(), n)) for n in LINEAR])
    t0 = time.perf_counter()
    for _ in range(5):
        _lsim_simulate(x, log.t, log.u)
    lsim = (time.perf_counter() - t0) / 5 * designs
    load = os.getloadavg()
    return {
        "samples": len(log),
        "parameters": len(LINEAR),
        "first_call_s": first,
        "ehsd_s": {"min": min(ours), "median": statistics.median(ours)},
        "ehsd_single_start_s": {"min": min(single), "median": statistics.median(single)},
        "ehsd_starts": result.starts,
        "reference_s": plain,
        "reference": mode,
        "ratio": plain / min(ours),
        "ratio_single_start": plain / min(single),
        "lsim_s": lsim,
        "ratio_lsim": lsim / min(ours),
        "estimates_agree_log": agreement,
        "ehsd_designs_simulated": designs,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "load_average": load,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="extrapolate the reference's cost")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    r = measure(args.repeat, args.quick)
    if args.json:
        print(json.dumps(r, indent=2))
        return
    print(f"identify: {r['parameters']} parameters, {r['samples']} samples (10 s at 1 kHz)")
    print(f"  first call (compile or cache load): {r['first_call_s']:.2f} s")
    e, s = r["ehsd_s"], r["ehsd_single_start_s"]
    print(
        f"  ehsd.identify ({r['ehsd_starts']} starts): {e['min']:.2f} s min, "
        f"{e['median']:.2f} s median; one start {s['min']:.2f} s"
    )
    print(f"  solve_ivp + least_squares: {r['reference_s']:.1f} s ({r['reference']})")
    print(
        f"  ratio: {r['ratio']:.0f}× the whole call, {r['ratio_single_start']:.0f}× one start "
        "(target: ≤ 2 s, ≥ 20×)"
    )
    print(
        f"  scipy.signal.lsim + least_squares (extrapolated): {r['lsim_s']:.1f} s, "
        f"ratio {r['ratio_lsim']:.1f}×"
    )
    if r["estimates_agree_log"] is not None:
        print(f"  the estimates agree to {r['estimates_agree_log']:.2g} in log")
    load = r["load_average"]
    print(f"  machine: {r['machine']}; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


if __name__ == "__main__":
    main()
