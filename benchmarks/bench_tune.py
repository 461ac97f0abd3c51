"""Benchmark: ``ehsd.tune`` against the same search done design by design (scipy + control).

The task: the fastest real PD link (k, T) of the paper's drive with no overshoot and no
velocity reversal.  One run:

(a) ehsd: ``ehsd.tune(ehsd.preset("paper"), "real-pd", constraints=ehsd.Constraints(
    max_overshoot=0, max_reversals=0), seed=SEED)``; the first call (numba compile or
    cache load) is timed and reported apart, then the call is timed best of ``--repeat``.
    The wall time of the whole call is the figure compared (it includes
    ``default_bounds`` and the final design's margins, which the reference does without).
(b) the reference, what a user without ehsd's batched core would write: an objective of
    ONE design (k, T) — eq. (4) from the drive's parameters with numpy, a python-control
    ``StateSpace`` (``scipy.signal.tf2ss``, the cheapest construction measured), its poles
    (``np.linalg.eigvals``; unstable -> penalty), ``control.step_response`` on a uniform
    grid to ``8/sigma`` (sigma: decay rate of the slowest pole) with at least 20 samples
    per period of the fastest pole and at least 200 samples (about python-control's own
    automatic grid: 318 samples at ehsd's optimum, 343 for ``control.step_response(sys)``
    without ``T``), ``control.step_info(..., SettlingTimeThreshold=0.02)`` for the
    settling time and overshoot, and the velocity
    reversals of the samples (turns of ``np.diff(y)`` with hysteresis 1 µm = ``4e-6·|y_final|``,
    ehsd's ``reversal_tol``).  Penalties as ehsd's: infeasible -> 1e6 + violation,
    unstable or not settled -> 2e6, and ehsd's rule for hopeless designs (a transient
    span ``12/sigma`` longer than 50 times the uncorrected drive's settling time: not
    simulated, not settled).  It is searched by the same procedure as ``tune``: scipy's
    ``differential_evolution`` NOT vectorized (one call per design) with tune's popsize,
    maxiter, seed, bounds (``ehsd.default_bounds``), ``init="sobol"``, ``tol=1e-8``,
    ``updating="deferred"``, no polish, then tune's pattern-search polish (40 rounds of
    64 trial points), one design per call.
(c) cost of the reference.  Default: MEASURED on ``--budget`` designs drawn at random from
    the designs ehsd's own run scored (recorded from the same tune call), so they have the
    same mix of unstable, slow and near-optimal designs.  The rounds are interleaved
    (one ehsd.tune call, then one pass of the reference over the sample, ``--repeat``
    times) so that both sides see the same state of a shared machine, and both are taken
    best of ``--repeat``.  The reference's per-design cost is then EXTRAPOLATED to ehsd's
    evaluation count (the DE's own bookkeeping is not counted, in the reference's
    favour).  With ``--full`` the complete reference search is run and timed (ehsd timed
    again just before and after it), and its optimum printed next to ehsd's (about a
    minute here, several on a loaded machine).
(d) prints the times, the ratio for the same search, the machine (with its load average:
    timings on a shared machine vary), and, informational, how the two objectives agree on
    the measured designs (the samples miss overshoots of a few 1e-3 % that ehsd's exact
    figures see: the sampled objective is the more lenient one).

Usage::

    PYTHONPATH=src python3 benchmarks/bench_tune.py [--budget 600] [--repeat 3] [--seed 0]
                                                   [--full] [--json]
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import json
import math
import os
import platform
import sys
import time
import warnings
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any
from unittest import mock

import control as ct
import numba
import numpy as np
import scipy
import scipy.signal
from scipy.optimize import differential_evolution

import ehsd

# the tests' independent reference of the reversal count (tests/reference_helpers.py)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from reference_helpers import reference_reversals

STEP = 27.0  # V, section 4 of the paper (tune's default step)
BAND = 0.02  # settling band (tune's default)
REVERSAL_TOL = 1e-6 / 0.25  # hysteresis of a reversal: ehsd's 1 µm, fraction of |y_final|
PENALTY = 1e6  # as ehsd's tuner: infeasible 1e6 + violation, unstable/unsettled 2e6
HORIZON = 8.0  # the reference simulates to HORIZON / sigma (e^-8 = 3e-4 of the slowest mode)
SAMPLES_PER_PERIOD = 20  # of the fastest pole, |lambda|max
MIN_SAMPLES = 200
EHSD_SPAN = 12.0  # ehsd's nominal span is 12/sigma ...
SPAN_FACTOR = 50.0  # ... and tune skips designs whose span exceeds 50 x the baseline's t_s
# differential_evolution settings that tune fixes in its body (not parameters of tune)
DE_FIXED: dict[str, Any] = {"tol": 1e-8, "polish": False, "init": "sobol"}
POLISH_ROUNDS, POLISH_CLOUD, POLISH_SPAN = 40, 64, 0.02  # tune's pattern search
STAGES = ("build", "poles", "step_response", "step_info", "reversals")


def count_reversals(y: np.ndarray, tol: float) -> int:
    """Velocity reversals of samples ``y`` (normalised by the final value): turns of
    ``np.diff(y)`` counted with hysteresis ``tol``, and a last turn towards the final value
    (ehsd's definition, as in bench_step_metrics.py).  Only the local extrema are visited
    in Python: between two of them the samples are monotonic."""
    d = np.diff(y)
    nz = np.flatnonzero(d)
    if nz.size == 0:
        return 0
    s = np.sign(d[nz])
    turns = nz[1:][s[1:] != s[:-1]]  # first sample index after each local extremum
    points = np.concatenate([y[:1], y[turns], y[-1:]])
    return reference_reversals(points, tol)


class Reference:
    """The per-design objective of the reference search (scipy + python-control)."""

    def __init__(self, drive: ehsd.DriveParameters, constraints: ehsd.Constraints) -> None:
        p = drive.as_dict()
        # P(s) = (T_cw s + 1)(T_2a^2 s^2 + T_1a s + 1)(T_c^2 s^2 + 2 zeta_c T_c s + 1)
        P = np.polymul(
            np.polymul([p["T_cw"], 1.0], [p["T_2a"] ** 2, p["T_1a"], 1.0]),
            [p["T_c"] ** 2, 2.0 * p["zeta_c"] * p["T_c"], 1.0],
        )
        self.sP_over_D = np.polymul(P / float(drive.D_EHSD), [1.0, 0.0])
        self.k_yu = float(drive.k_yu)
        self.cons = constraints
        self.seconds = dict.fromkeys(STAGES, 0.0)
        self.outcomes: Counter[str] = Counter()
        self.calls = 0
        self.max_span = math.inf
        base = self.figures(1.0, 0.0)  # the uncorrected drive, W_c = 1
        if base["status"] == "ok":
            self.max_span = SPAN_FACTOR * float(base["settling_time"])

    def polynomials(self, k: float, T: float) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (4): k_yu (T s + k) / (T s + k + s P(s) / D_EHSD)."""
        num = np.array([T, k])
        return self.k_yu * num, np.polyadd(num, self.sP_over_D)

    def figures(self, k: float, T: float) -> dict[str, Any]:
        """Status, settling time [s], overshoot [%] and reversals of one design."""
        t0 = time.perf_counter()
        num, den = self.polynomials(k, T)
        sys_ = ct.ss(*scipy.signal.tf2ss(num, den))
        t1 = time.perf_counter()
        lam = np.linalg.eigvals(np.asarray(sys_.A))
        sigma = -float(np.max(lam.real))
        t2 = time.perf_counter()
        self.seconds["build"] += t1 - t0
        self.seconds["poles"] += t2 - t1
        if not sigma > 0:
            return {"status": "unstable"}
        if EHSD_SPAN / sigma > self.max_span:
            return {"status": "skipped"}
        t_end = HORIZON / sigma
        dt = min(t_end / MIN_SAMPLES, 2 * math.pi / (SAMPLES_PER_PERIOD * np.max(np.abs(lam))))
        t = np.linspace(0.0, t_end, math.ceil(t_end / dt) + 1)
        resp = ct.step_response(sys_, T=t)
        t3 = time.perf_counter()
        y = STEP * np.asarray(resp.outputs, dtype=float)
        y_final = STEP * float(num[-1] / den[-1])
        info = ct.step_info(y, resp.time, yfinal=y_final, SettlingTimeThreshold=BAND)
        t4 = time.perf_counter()
        reversals = count_reversals(y / y_final, REVERSAL_TOL)
        t5 = time.perf_counter()
        self.seconds["step_response"] += t3 - t2
        self.seconds["step_info"] += t4 - t3
        self.seconds["reversals"] += t5 - t4
        ts = float(info["SettlingTime"])
        return {
            "status": "ok" if math.isfinite(ts) else "unsettled",
            "settling_time": ts,
            "overshoot": float(info["Overshoot"]),
            "reversals": reversals,
            "samples": t.size,
        }

    def __call__(self, x: np.ndarray) -> float:
        """The objective, one design ``x = (k, T)``: as ehsd's tuner scores it."""
        self.calls += 1
        f = self.figures(float(x[0]), float(x[1]))
        if f["status"] != "ok":
            self.outcomes[f["status"]] += 1
            return 2 * PENALTY
        v = max(0.0, f["overshoot"] - self.cons.max_overshoot) + max(
            0, f["reversals"] - self.cons.max_reversals
        )
        self.outcomes["feasible" if v == 0 else "infeasible"] += 1
        return float(f["settling_time"]) if v == 0 else PENALTY + min(v, PENALTY)


def reference_search(
    ref: Reference, bounds: dict[str, tuple[float, float]], seed: int, popsize: int, maxiter: int
) -> tuple[np.ndarray, float]:
    """tune's search, one design per objective call: DE (not vectorized), then polish."""
    lo = np.array([bounds[n][0] for n in ("k", "T")])
    hi = np.array([bounds[n][1] for n in ("k", "T")])
    res = differential_evolution(
        ref,
        list(zip(lo, hi, strict=True)),
        updating="deferred",
        seed=seed,
        popsize=popsize,
        maxiter=maxiter,
        **DE_FIXED,
    )
    best = np.asarray(res.x, dtype=float)
    best_f = ref(best)
    rng = np.random.default_rng(seed)
    span = (hi - lo) * POLISH_SPAN
    for _ in range(POLISH_ROUNDS):
        cloud = best[:, None] + span[:, None] * rng.uniform(-1.0, 1.0, (2, POLISH_CLOUD))
        cloud = np.clip(cloud, lo[:, None], hi[:, None])
        f = np.array([ref(c) for c in cloud.T])
        j = int(np.argmin(f))
        if f[j] < best_f:
            best, best_f = cloud[:, j], float(f[j])
        else:
            span = span * 0.5
        if np.all(span < 1e-9 * np.maximum(np.abs(hi - lo), 1e-12)):
            break
    return best, best_f


def recorded_designs(run: Callable[[], ehsd.TuneResult]) -> np.ndarray | None:
    """(k, T) of every design ehsd's tuner scores, in order (None if it cannot be seen)."""
    try:
        module = importlib.import_module("ehsd.design.tuning")
        original = module.step_quality
    except (ImportError, AttributeError):
        return None
    seen: list[np.ndarray] = []

    def spy(drive: ehsd.DriveParameters, link: ehsd.Link, **kw: Any) -> ehsd.StepQuality:
        if isinstance(link, ehsd.RealPD):
            k, T = np.broadcast_arrays(np.asarray(link.k, float), np.asarray(link.T, float))
            seen.append(np.stack([k.ravel(), T.ravel()], axis=1))
        q: ehsd.StepQuality = original(drive, link, **kw)
        return q

    with mock.patch.object(module, "step_quality", spy):
        result = run()
    if not seen:
        return None
    designs = np.concatenate(seen)
    if designs.shape[0] < result.evaluations:
        return None
    return designs[: result.evaluations]  # the last call is the final nominal check


def machine() -> dict[str, Any]:
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    return {
        "processor": platform.processor() or platform.machine(),
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "numba_threads": numba.get_num_threads(),
        "load_average": [round(x, 2) for x in load],
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "scipy": scipy.__version__,
        "control": ct.__version__,
        "ehsd": ehsd.__version__,
    }


def measure(
    budget: int = 600, repeat: int = 3, seed: int | None = None, full: bool = False
) -> dict[str, Any]:
    """Run the benchmark; the record ``--json`` prints (``seed`` None: tune's default).

    Raises RuntimeError when the reference does not model the same drive as ehsd or
    ``ehsd.tune`` is not reproducible from its seed.
    """
    defaults = {
        n: p.default
        for n, p in inspect.signature(ehsd.tune).parameters.items()
        if p.default is not inspect.Parameter.empty
    }
    if seed is None:
        seed = int(defaults.get("seed", 0))
    if budget < 1 or repeat < 1:
        raise ValueError("budget and repeat must be >= 1")
    popsize, maxiter = int(defaults.get("popsize", 24)), int(defaults.get("maxiter", 60))

    # tf2ss warns when T -> 0 makes the numerator's leading coefficient vanish: harmless
    warnings.filterwarnings("ignore", category=scipy.signal.BadCoefficients)
    drive = ehsd.preset("paper")
    cons = ehsd.Constraints(max_overshoot=0, max_reversals=0)

    def run() -> ehsd.TuneResult:
        return ehsd.tune(drive, "real-pd", constraints=cons, seed=seed)

    # (a) ehsd's first call compiles (or loads) the kernels: timed apart, not counted
    t0 = time.perf_counter()
    r = run()
    t_first = time.perf_counter() - t0
    n_eval = r.evaluations
    found = r.link.describe()
    k_best, T_best = float(found["k"]), float(found["T"])

    # (b) the reference objective, checked to model the same drive as ehsd
    ref = Reference(drive, cons)
    tf = ehsd.transfer_function(drive, ehsd.RealPD(k=k_best, T=T_best))
    num, den = ref.polynomials(k_best, T_best)
    if not (
        np.allclose(num, tf.k_yu * tf.numerator, rtol=1e-12, atol=0)
        and np.allclose(den, tf.denominator, rtol=1e-12, atol=0)
    ):
        raise RuntimeError("the reference's eq. (4) differs from ehsd.transfer_function")
    bounds = ehsd.default_bounds(drive, "real-pd")
    at_ehsd = ref.figures(k_best, T_best)

    # (c) the reference's cost per design, on designs of ehsd's own search
    designs = recorded_designs(run)
    rng = np.random.default_rng(seed)
    if designs is not None:
        source = "random sample of the designs ehsd's run scored (same tune call, recorded)"
        pick = rng.choice(designs.shape[0], size=min(budget, designs.shape[0]), replace=False)
        sample = designs[pick]
    else:  # ehsd's internals changed: the first designs of the reference DE instead
        source = "first designs of the reference DE (maxiter limited; ehsd's not recordable)"
        limited: list[np.ndarray] = []

        def first(x: np.ndarray) -> float:
            limited.append(np.array(x, dtype=float))
            return ref(x)

        differential_evolution(
            first,
            [bounds["k"], bounds["T"]],
            updating="deferred",
            seed=seed,
            popsize=popsize,
            maxiter=max(0, math.ceil(budget / (2 * popsize)) - 1),
            **DE_FIXED,
        )
        sample = np.array(limited[:budget])
    m = sample.shape[0]
    ref(sample[0])  # python-control's first call

    # (d) timed rounds, interleaved so that both sides see the same state of the machine:
    # one ehsd.tune call, then one pass of the reference objective over the sample
    times, inner, passes = [], [], []
    values = np.empty(m)
    stage_us: dict[str, float] = {}
    outcomes: dict[str, int] = {}
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = run()
        times.append(time.perf_counter() - t0)
        inner.append(r.seconds)
        if r.evaluations != n_eval:
            raise RuntimeError("ehsd.tune is not reproducible from its seed")
        ref.seconds = dict.fromkeys(STAGES, 0.0)
        ref.outcomes.clear()
        t0 = time.perf_counter()
        for i, x in enumerate(sample):
            values[i] = ref(x)
        passes.append(time.perf_counter() - t0)
        if passes[-1] == min(passes):
            stage_us = {s: ref.seconds[s] / m * 1e6 for s in STAGES}
            outcomes = dict(ref.outcomes)
    t_ehsd = min(times)
    per_eval_ref = min(passes) / m
    # agreement of the two objectives on the sample (informational)
    q = ehsd.step_quality(drive, ehsd.RealPD(k=sample[:, 0], T=sample[:, 1]), step=STEP, band=BAND)
    viol = cons.violation(q)
    ehsd_class = np.where(np.isfinite(viol), np.where(viol == 0, "feasible", "infeasible"), "x")
    ref_class = np.where(
        values < PENALTY, "feasible", np.where(values < 2 * PENALTY, "infeasible", "x")
    )
    agree = int(np.sum(ehsd_class == ref_class))
    # the exact overshoot may be positive but too small for the samples to see it
    missed = (ehsd_class == "infeasible") & (ref_class == "feasible")
    missed_os = np.nan_to_num(np.asarray(q.overshoot_percent, dtype=float)[missed])
    missed_rev = np.asarray(q.velocity_reversals)[missed]
    both = (ehsd_class == "feasible") & (ref_class == "feasible")
    dts = np.abs(values[both] - np.asarray(q.settling_time, dtype=float)[both])
    agreement = {
        "same_class": agree,
        "designs": m,
        "ehsd_infeasible_reference_feasible": int(missed.sum()),
        "their_max_exact_overshoot_percent": float(missed_os.max()) if missed.any() else 0.0,
        "their_max_exact_reversals": int(missed_rev.max()) if missed.any() else 0,
        "other_differences": m - agree - int(missed.sum()),
        "both_feasible": int(both.sum()),
        "settling_time_abs_diff_median": float(np.median(dts)) if dts.size else math.nan,
        "settling_time_abs_diff_max": float(dts.max()) if dts.size else math.nan,
    }

    t_ref_extrapolated = n_eval * per_eval_ref
    ratio = t_ref_extrapolated / t_ehsd

    full_record: dict[str, Any] | None = None
    if full:
        ref_full = Reference(drive, cons)
        around = []
        t0 = time.perf_counter()
        run()
        around.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        best, best_f = reference_search(ref_full, bounds, seed, popsize, maxiter)
        t_full = time.perf_counter() - t0
        t0 = time.perf_counter()
        run()
        around.append(time.perf_counter() - t0)
        fig = ref_full.figures(float(best[0]), float(best[1]))
        exact = ehsd.step_quality(drive, ehsd.RealPD(k=float(best[0]), T=float(best[1])))
        full_record = {
            "seconds": t_full,
            "evaluations": ref_full.calls,
            "us_per_evaluation": t_full / ref_full.calls * 1e6,
            "k": float(best[0]),
            "T": float(best[1]),
            "objective": best_f,
            "feasible": best_f < PENALTY,
            "settling_time_sampled": fig.get("settling_time"),
            "exact": {
                "settling_time": float(exact.settling_time),
                "overshoot_percent": float(exact.overshoot_percent),
                "velocity_reversals": int(exact.velocity_reversals),
                "character": str(exact.character),
                "feasible": bool(cons.violation(exact) == 0),
            },
            "ehsd_seconds_around": around,
            "ratio_measured": t_full / min(around),
        }

    record: dict[str, Any] = {
        "machine": machine(),
        "search": {
            "drive": "paper",
            "link": "real-pd",
            "constraints": {"max_overshoot": 0, "max_reversals": 0},
            "bounds": {k: list(v) for k, v in bounds.items()},
            "seed": seed,
            "popsize": popsize,
            "maxiter": maxiter,
            **{k: v for k, v in DE_FIXED.items()},
        },
        "ehsd": {
            "first_call_seconds": t_first,
            "seconds": t_ehsd,
            "seconds_all": times,
            "result_seconds": min(inner),
            "evaluations": n_eval,
            "us_per_evaluation": t_ehsd / n_eval * 1e6,
            "k": k_best,
            "T": T_best,
            "settling_time": float(r.quality.settling_time),
            "overshoot_percent": float(r.quality.overshoot_percent),
            "velocity_reversals": int(r.quality.velocity_reversals),
            "character": str(r.quality.character),
            "feasible": r.feasible,
        },
        "reference": {
            "measured_designs": m,
            "measured_seconds": min(passes),
            "measured_seconds_all": passes,
            "source": source,
            "us_per_evaluation": per_eval_ref * 1e6,
            "us_per_stage": stage_us,
            "outcomes": outcomes,
            "extrapolated_seconds": t_ref_extrapolated,
            "at_ehsd_optimum": at_ehsd,
            "agreement": agreement,
            "full": full_record,
        },
        "ratio": ratio,
    }
    return record


def main(argv: list[str] | None = None) -> int:
    defaults = {
        n: p.default
        for n, p in inspect.signature(ehsd.tune).parameters.items()
        if p.default is not inspect.Parameter.empty
    }
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument(
        "--budget",
        type=int,
        default=600,
        help="designs timed with the reference objective, per round (default 600)",
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=3,
        help="timed rounds (one ehsd.tune call + one reference pass each), best of (default 3)",
    )
    parser.add_argument(
        "--seed", type=int, default=int(defaults.get("seed", 0)), help="seed (tune's default)"
    )
    parser.add_argument(
        "--full", action="store_true", help="also run the complete reference search (minutes)"
    )
    parser.add_argument("--json", action="store_true", help="print a JSON record instead")
    args = parser.parse_args(argv)
    if args.budget < 1 or args.repeat < 1:
        parser.error("--budget and --repeat must be >= 1")
    try:
        record = measure(args.budget, args.repeat, args.seed, args.full)
    except RuntimeError as err:
        print(f"bench_tune: {err}")
        return 1
    if args.json:
        print(json.dumps(record, indent=2, default=float))
        return 0

    s, e, ref = record["search"], record["ehsd"], record["reference"]
    popsize, maxiter, bounds = s["popsize"], s["maxiter"], s["bounds"]
    t_first, t_ehsd, times = e["first_call_seconds"], e["seconds"], e["seconds_all"]
    k_best, T_best, n_eval = e["k"], e["T"], e["evaluations"]
    at_ehsd, m, source, passes = (
        ref["at_ehsd_optimum"],
        ref["measured_designs"],
        ref["source"],
        ref["measured_seconds_all"],
    )
    stage_us, outcomes, agreement = ref["us_per_stage"], ref["outcomes"], ref["agreement"]
    per_eval_ref, t_ref_extrapolated = ref["us_per_evaluation"] / 1e6, ref["extrapolated_seconds"]
    agree, ratio, full = agreement["same_class"], record["ratio"], ref["full"]
    mc = record["machine"]
    print("ehsd tune benchmark: fastest real PD, no overshoot, no reversal (paper drive)")
    print(
        f"  machine     : {mc['processor']} ({mc['platform']}), os.cpu_count() ="
        f" {mc['cpu_count']}, numba threads = {mc['numba_threads']}, load average"
        f" {' '.join(f'{x:.2f}' for x in mc['load_average'])}"
    )
    print(
        f"  versions    : python {mc['python']}, numpy {mc['numpy']}, numba {mc['numba']},"
        f" scipy {mc['scipy']}, control {mc['control']}, ehsd {mc['ehsd']}"
    )
    print(
        f"  search      : DE popsize {popsize}, maxiter {maxiter}, seed {args.seed},"
        f" init sobol, tol 1e-8, + polish; bounds k in [{bounds['k'][0]:.3g},"
        f" {bounds['k'][1]:.4g}], T in [{bounds['T'][0]:.3g}, {bounds['T'][1]:.4g}] s"
    )
    print()
    print(
        f"  ehsd.tune   : first call {t_first:.3f} s (compile/cache load, not counted);"
        f" best of {args.repeat}: {t_ehsd:.3f} s ({', '.join(f'{t:.3f}' for t in times)});"
        f" TuneResult.seconds {e['result_seconds']:.3f} s"
    )
    print(
        f"  ehsd found  : k = {k_best:.4f}, T = {T_best:.5f} s, settling time"
        f" {e['settling_time']:.5f} s, overshoot"
        f" {e['overshoot_percent']:.3g} %, reversals"
        f" {e['velocity_reversals']}, {e['character']},"
        f" feasible {e['feasible']}, {n_eval} evaluations"
    )
    if at_ehsd["status"] == "ok":
        print(
            f"  reference objective at ehsd's optimum: settling {at_ehsd['settling_time']:.5f}"
            f" s (sampled, {at_ehsd['samples']} samples), overshoot"
            f" {at_ehsd['overshoot']:.3g} %, reversals {at_ehsd['reversals']}"
        )
    print()
    print(f"  reference, per design (MEASURED on {m} designs: {source};")
    print(
        f"    best of {args.repeat} passes interleaved with the ehsd runs; per design:"
        f" {', '.join(f'{t / m * 1e3:.3f}' for t in passes)} ms)"
    )
    for s in STAGES:
        print(f"    {s:<40s}{stage_us[s]:10.1f} us")
    print(f"    {'objective call, total':<40s}{per_eval_ref * 1e6:10.1f} us")
    ag = agreement
    print("    outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())))
    print(
        f"    same class as ehsd's exact figures (feasible / infeasible / unstable or unsettled):"
        f" {agree}/{m}; {ag['ehsd_infeasible_reference_feasible']} infeasible for ehsd but"
        f" not on the samples (exact overshoot <="
        f" {ag['their_max_exact_overshoot_percent']:.2g} %, reversals <="
        f" {ag['their_max_exact_reversals']}), {ag['other_differences']} other"
    )
    print(
        f"    settling time, reference (sampled) - ehsd (exact), {ag['both_feasible']} designs"
        f" feasible for both: median |diff| {ag['settling_time_abs_diff_median'] * 1e3:.3f} ms,"
        f" max {ag['settling_time_abs_diff_max'] * 1e3:.3f} ms"
    )
    print()
    print("  same search (ehsd's evaluation count)              total        per eval")
    print(
        f"  ehsd.tune, MEASURED                          {t_ehsd:10.3f} s"
        f" {t_ehsd / n_eval * 1e6:10.1f} us"
    )
    print(
        f"  reference, EXTRAPOLATED ({n_eval} x {per_eval_ref * 1e3:.3f} ms)"
        f"   {t_ref_extrapolated:10.1f} s {per_eval_ref * 1e6:10.1f} us"
    )
    print(f"  ratio (reference / ehsd)                     {ratio:10.0f}x")
    if full is not None:
        ex = full["exact"]
        print()
        print(
            f"  reference, full search MEASURED: {full['seconds']:.1f} s, {full['evaluations']}"
            f" evaluations ({full['us_per_evaluation']:.0f} us each, DE bookkeeping included);"
            f" ehsd just before/after: {full['ehsd_seconds_around'][0]:.3f}/"
            f"{full['ehsd_seconds_around'][1]:.3f} s;"
            f" ratio {full['ratio_measured']:.0f}x"
        )
        print(
            f"  reference found: k = {full['k']:.4f}, T = {full['T']:.5f} s, settling"
            f" {full['settling_time_sampled']:.5f} s (sampled), feasible {full['feasible']};"
            f" exactly (ehsd): settling {ex['settling_time']:.5f} s, overshoot"
            f" {ex['overshoot_percent']:.3g} %, reversals {ex['velocity_reversals']},"
            f" {ex['character']}, feasible {ex['feasible']}"
        )
    else:
        print("  (the reference's total is extrapolated; --full runs and times it)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
