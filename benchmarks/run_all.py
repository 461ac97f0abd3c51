"""Run every benchmark and print one table: each figure, its target, the peer, met or not.

The figures (issue 13), each measured in this run, each section in a fresh interpreter
(``run_all.py --section NAME`` runs one and writes its record as JSON):

``step``
    ehsd's batched step figures per design on bench_step_metrics' 100 × 100 real-PD grid
    against python-control's ``step_response`` + ``step_info`` per design, with its
    agreement checks (target ≥ 1000×); and the FLOP bound: the rate [GFLOP/s] a bare numba
    recurrence x ← Φx (n × n mat-vec, one independent design per iteration of a parallel
    loop) reaches here, the bound ``intervals · 2n² / rate`` per design with the kernel's
    own mean ``StepQuality.intervals``, and the kernel's time over it (target ≤ 1.5).
``memory``
    Peak RSS of ``ehsd sweep ... --csv`` on a 1000 × 1000 (k, T) grid and of
    ``ehsd check-robust examples/drive.toml --samples 1000000``, each a process of its own,
    minus that of the same command on a tiny input (target ≤ 50 MB added).
``single``
    ``ehsd.step_quality(preset("paper"), RealPD(k=6, T=0.04))`` one design per call, best
    and median of many calls, idle and with two busy-loop processes running (target
    ≤ 0.2 ms); and bench_small_batch's serial against parallel kernel for N = 1 ... 64.
``study_map``
    On the study's map (the (k, T) grid of ``StudySettings``, the paper's drive): the
    largest number of sample intervals a design takes over the median (target ≤ 100),
    and the time of that design alone over the median design alone.
``commands``
    Whole-process wall times of the commands, warm (``ehsd warmup`` first), min and
    median of several runs, each in a fresh working directory, beside the process floor
    (``python -c "import numba"``, ``ehsd simulate --json``).
``sampled``, ``nonlinear``, ``serve``, ``startup``, ``symbolic``, ``tune``, ``identify``
    The headline figures of the other benchmarks, with the targets the documentation states
    (``identify``: the reference's cost extrapolated, ``bench_identify.py`` without
    ``--quick`` runs it).

Every number is measured in the run; ratios against a peer come from the same process.
The machine (CPU model, cores, OS, versions), the date and the load average before and
after are printed with the table.

Usage::

    python benchmarks/run_all.py [--quick] [--json] [--quiet] [--docs docs/benchmarks.md]
                                 [--only step,memory,...]

``--docs FILE`` rewrites only the text between ``<!-- run_all:begin -->`` and
``<!-- run_all:end -->`` in FILE (a temporary file, then renamed): the documentation's
benchmarks page, ``docs/benchmarks.md``, or any Markdown file with the two markers
(``--readme FILE`` is the same option under its former name).  Progress goes to
stderr.  Exit status: 0 when every agreement check passed (a missed target is reported,
not an error), 1 when an agreement check failed, 2 when a measurement could not run.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
BEGIN, END = "<!-- run_all:begin -->", "<!-- run_all:end -->"

Row = dict[str, Any]
#: A section's record: its rows for the table and its agreement checks.
Record = dict[str, Any]

_quiet = False


def progress(message: str) -> None:
    if not _quiet:
        print(f"[run_all] {message}", file=sys.stderr, flush=True)


def row(
    figure: str,
    measured: str,
    target: str = "",
    peer: str = "",
    ok: bool | None = None,
    **values: Any,
) -> Row:
    """One line of the table; ``values`` are the raw numbers behind it (for --json)."""
    return {
        "figure": figure,
        "measured": measured,
        "target": target,
        "peer": peer,
        "ok": ok,
        "values": values,
    }


def load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else []


def _us(seconds: float) -> str:
    return f"{seconds * 1e6:.1f} µs" if seconds < 1e-3 else f"{seconds * 1e3:.2f} ms"


def _s(seconds: float) -> str:
    return f"{seconds:.2f} s" if seconds >= 0.1 else f"{seconds * 1e3:.0f} ms"


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "EHSD_DEBUG"}
    src = str(ROOT / "src")
    env["PYTHONPATH"] = os.pathsep.join([src, *filter(None, [env.get("PYTHONPATH")])])
    return env


def _ehsd(*args: str) -> list[str]:
    return [sys.executable, "-m", "ehsd", *args]


# --------------------------------------------------------------------------- the sections


def section_step(quick: bool) -> Record:
    """Batched step figures against python-control, and the kernel against the FLOP bound."""
    import numba
    from bench_step_metrics import measure

    progress("step figures: ehsd batched and python-control per design")
    r = measure(grid=100, sample=100 if quick else 300, repeat=5 if quick else 7)
    times = r["batch_seconds"]
    n = r["designs"]
    rows = [
        row(
            f"step figures, batched ({n:,} designs), per design",
            f"{_us(min(times) / n)} (median {_us(statistics.median(times) / n)})",
            "≥ 1000× python-control",
            f"{r['ratio_batched']:.0f}× (python-control {_us(r['control_total'])},"
            f" {r['sample']} designs)",
            r["ratio_batched"] >= 1000,
            ehsd_s=r["ehsd_batched"],
            control_s=r["control_total"],
            ratio=r["ratio_batched"],
        )
    ]
    checks = [
        {
            "name": "step figures agree with python-control",
            "ok": bool(r["passed"]),
            "detail": (
                f"steady state {r['ok_steady_state']}/{r['sample']}, settling time"
                f" {r['ok_settling_time']}/{r['sample'] - r['unsettled']}, overshoot sign"
                f" {r['ok_overshoot_sign']}/{r['sample']}"
            )
            + ("; " + "; ".join(r["mismatches"][:3]) if r["mismatches"] else ""),
        }
    ]

    progress("FLOP bound: a bare numba recurrence x <- Phi x")
    order = r["order"]
    rate, loop = _recurrence_rate(order, designs=n, steps=max(1, round(r["mean_intervals"])))
    flops = r["mean_intervals"] * 2 * order**2
    bound = flops / rate
    kernel = min(times) / n
    rows.append(
        row(
            "kernel time / FLOP bound",
            f"{kernel / bound:.1f} (bound {_us(bound)}: {r['mean_intervals']:.0f} intervals"
            f" × 2·{order}² FLOP at {rate / 1e9:.1f} GFLOP/s: bare numba x ← Φx,"
            f" {loop}, {numba.get_num_threads()} threads)",
            "≤ 1.5",
            "",
            kernel / bound <= 1.5,
            ratio=kernel / bound,
            rate_flops=rate,
            mean_intervals=r["mean_intervals"],
            order=order,
            loop=loop,
        )
    )
    return {"rows": rows, "checks": checks, "raw": r}


def _recurrence_rate(order: int, designs: int, steps: int, repeat: int = 5) -> tuple[float, str]:
    """The best FLOP/s of ``x <- Phi x`` (2·n² FLOP a step) over ``designs`` independent
    designs, ``steps`` steps each, in a parallel numba loop, and the loop that reached it.

    Two plain layouts, each with and without ``fastmath`` (fused multiply-adds): one
    design per iteration (its Φ and x contiguous), and blocks of designs with the design
    index innermost (the multiply-adds of a block vectorise across designs)."""
    import numba
    import numpy as np

    n, block = order, 64

    def one_by_one(fastmath: bool) -> Callable[..., None]:
        @numba.njit(parallel=True, fastmath=fastmath, cache=False)
        def run(phi: np.ndarray, x0: np.ndarray, steps: int, out: np.ndarray) -> None:
            for d in numba.prange(phi.shape[0]):
                a = phi[d]
                x = x0[d].copy()
                y = np.empty(n)
                for _ in range(steps):
                    for i in range(n):  # n is a compile-time constant: unrolled
                        s = 0.0
                        for j in range(n):
                            s += a[i, j] * x[j]
                        y[i] = s
                    x, y = y, x
                out[d] = x[0]

        return run

    def blocked(fastmath: bool) -> Callable[..., None]:
        @numba.njit(parallel=True, fastmath=fastmath, cache=False)
        def run(phi: np.ndarray, x0: np.ndarray, steps: int, out: np.ndarray) -> None:
            total = phi.shape[2]
            for b in numba.prange((total + block - 1) // block):
                lo = b * block
                m = min(total, lo + block) - lo
                a = phi[:, :, lo : lo + m].copy()
                x = x0[:, lo : lo + m].copy()
                y = np.empty((n, m))
                for _ in range(steps):
                    for i in range(n):
                        for k in range(m):
                            y[i, k] = 0.0
                        for j in range(n):
                            for k in range(m):
                                y[i, k] += a[i, j, k] * x[j, k]
                    x, y = y, x
                for k in range(m):
                    out[lo + k] = x[0, k]

        return run

    rng = np.random.default_rng(0)
    # orthogonal Φ: |x| stays 1, no overflow and no subnormals however many steps
    phi = np.linalg.qr(rng.standard_normal((designs, n, n)))[0].copy()
    x0 = rng.standard_normal((designs, n))
    layouts = {
        "one design an iteration": (one_by_one, phi, x0),
        "blocks, designs innermost": (
            blocked,
            np.ascontiguousarray(phi.transpose(1, 2, 0)),
            np.ascontiguousarray(x0.T),
        ),
    }
    out = np.empty(designs)
    best_rate, best_label = 0.0, ""
    for name, (make, a, x) in layouts.items():
        for fastmath in (False, True):
            run = make(fastmath)
            run(a, x, 2, out)  # compile
            for _ in range(repeat):
                t0 = time.perf_counter()
                run(a, x, steps, out)
                rate = designs * steps * 2 * n * n / (time.perf_counter() - t0)
                if rate > best_rate:
                    best_rate, best_label = rate, name + (", fastmath" if fastmath else "")
            if not np.all(np.isfinite(out)):
                raise RuntimeError("the recurrence diverged")
    return best_rate, best_label


@contextlib.contextmanager
def _tmpdir() -> Iterator[Path]:
    with tempfile.TemporaryDirectory(prefix="ehsd-run-all-") as tmp:
        yield Path(tmp)


def _peak_rss(args: list[str], cwd: Path) -> tuple[float, float]:
    """Peak resident set [bytes] and wall time [s] of one process (its own rusage)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        args, cwd=cwd, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    assert proc.stderr is not None
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read().decode(errors="replace")
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(args[2:])} failed ({proc.returncode}): {err[-300:]}")
    return usage.ru_maxrss * 1024.0, wall  # kB on Linux


def section_memory(quick: bool) -> Record:
    """Peak RSS added by many designs through the sweep and the Monte Carlo check."""
    side = 300 if quick else 1000
    samples = 100_000 if quick else 1_000_000
    drive_toml = str(ROOT / "examples" / "drive.toml")
    cases = [
        (
            f"sweep, {side}×{side} = {side * side:,} designs → CSV",
            ["sweep", "--k", f"1:6:{side}", "--T", f"0:0.1:{side}", "--csv", "grid.csv", "-q"],
            ["sweep", "--k", "1:6:2", "--T", "0:0.1:2", "--csv", "grid.csv", "-q"],
        ),
        (
            f"check-robust, {samples:,} drives",
            ["check-robust", drive_toml, "--samples", str(samples), "--quiet"],
            ["check-robust", drive_toml, "--samples", "10", "--quiet"],
        ),
    ]
    rows = []
    for label, big, tiny in cases:
        with _tmpdir() as tmp:
            progress(f"memory: {label} (and a tiny one)")
            small_rss, _ = _peak_rss(_ehsd(*tiny), tmp)
            big_rss, wall = _peak_rss(_ehsd(*big), tmp)
        added = (big_rss - small_rss) / 1e6
        rows.append(
            row(
                f"peak RSS added: {label}",
                f"{added:.0f} MB (peak {big_rss / 1e6:.0f} MB, tiny input {small_rss / 1e6:.0f}"
                f" MB; {wall:.1f} s)",
                "≤ 50 MB",
                "",
                added <= 50,
                added_mb=added,
                peak_mb=big_rss / 1e6,
                tiny_mb=small_rss / 1e6,
                seconds=wall,
            )
        )
    return {"rows": rows, "checks": []}


def section_single(quick: bool) -> Record:
    """One design per call, idle and busy; the small-batch kernels."""
    from bench_small_batch import busy
    from bench_small_batch import measure as small_batch

    import ehsd

    drive, link = ehsd.preset("paper"), ehsd.RealPD(k=6, T=0.04)
    calls = 300 if quick else 1000
    ehsd.step_quality(drive, link)
    rows = []
    for label, procs in (("idle", 0), ("busy: 2 busy-loop processes", 2)):
        progress(f"one design per call, {label}")
        with busy(procs):
            la = load()
            times = []
            for _ in range(calls):
                t0 = time.perf_counter()
                ehsd.step_quality(drive, link)
                times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        rows.append(
            row(
                f"one design per call ({label})",
                f"best {_us(min(times))}, median {_us(med)} ({calls} calls, load {la[0]:.2f})",
                "≤ 0.2 ms (median)",
                "",
                med <= 2e-4,
                best_s=min(times),
                median_s=med,
                load=la,
            )
        )
    progress("small batches: serial against parallel kernel")
    sb = small_batch(repeat=40 if quick else 200, busy_processes=2)
    for key in ("idle", "busy"):
        first = sb[f"parallel_wins_from_{key}"]
        n1 = sb[key][0]
        rows.append(
            row(
                f"small batches ({key}): parallel kernel wins from",
                (f"N = {first}" if first is not None else "never up to N = 64")
                + f" (N = 1: serial {_us(n1['serial']['median'])},"
                f" parallel {_us(n1['parallel']['median'])}; SERIAL_BELOW ="
                f" {sb['serial_below']})",
                "",
                "",
                None,
                parallel_wins_from=first,
            )
        )
    return {"rows": rows, "checks": [], "raw": {"small_batch": sb}}


def section_study_map(quick: bool) -> Record:
    """The costliest design of the study's map against the median one."""
    import numpy as np

    import ehsd
    from ehsd.design.study import StudySettings

    s = StudySettings()
    drive = ehsd.preset("paper")
    k = np.linspace(*s.map_k[:2], s.map_k[2])
    T = np.linspace(*s.map_T[:2], s.map_T[2])
    progress(f"study map: {k.size}×{T.size} designs")
    q = ehsd.step_quality(drive, ehsd.RealPD(k=k[:, None], T=T[None, :]))
    iv = np.asarray(q.intervals, dtype=float)
    simulated = iv > 0  # unstable designs are not simulated
    med = float(np.median(iv[simulated]))
    flat = np.where(simulated, iv, np.nan).ravel()
    worst = int(np.nanargmax(flat))
    median_at = int(np.nanargmin(np.abs(flat - med)))

    def alone(index: int) -> tuple[float, int]:
        """Best time of the design in a batch of one, and the number of calls: up to
        20 (100), at least 3, within about 3 s (10 s)."""
        i, j = np.unravel_index(index, q.shape)
        one = ehsd.RealPD(k=float(k[i]), T=float(T[j]))
        ehsd.step_quality(drive, one)
        times: list[float] = []
        most, budget = (20, 3.0) if quick else (100, 10.0)
        while len(times) < most and (len(times) < 3 or sum(times) < budget):
            t0 = time.perf_counter()
            ehsd.step_quality(drive, one)
            times.append(time.perf_counter() - t0)
        return min(times), len(times)

    (t_worst, n_worst), (t_median, n_median) = alone(worst), alone(median_at)
    i, j = np.unravel_index(worst, q.shape)
    ratio = float(np.nanmax(flat)) / med
    rows = [
        row(
            f"study map ({k.size}×{T.size}): max/median sample intervals",
            f"{ratio:.0f} ({np.nanmax(flat):,.0f} at k = {k[i]:.3g}, T = {T[j]:.3g} s;"
            f" median {med:,.0f})",
            "≤ 100",
            "",
            ratio <= 100,
            ratio=ratio,
            max_intervals=float(np.nanmax(flat)),
            median_intervals=med,
        ),
        row(
            "study map: worst design alone / median design alone",
            f"{t_worst / t_median:.0f} ({_us(t_worst)} against {_us(t_median)}, best of"
            f" {n_worst} and {n_median} calls)",
            "",
            "",
            None,
            worst_s=t_worst,
            median_s=t_median,
        ),
    ]
    return {"rows": rows, "checks": []}


#: The timed commands: label, arguments after ``ehsd`` (``{out}``: a fresh directory,
#: ``{drive}``: examples/drive.toml), target [s].
COMMANDS: tuple[tuple[str, tuple[str, ...], float | None], ...] = (
    ('python -c "import numba"', (), None),
    ("ehsd simulate --json", ("simulate", "--json"), None),
    ("ehsd study --force --quiet -o DIR", ("study", "--force", "--quiet", "-o", "{out}"), 3.0),
    ("ehsd tune --quiet", ("tune", "--quiet"), 0.5),
    ("ehsd tune --link pid --quiet", ("tune", "--link", "pid", "--quiet"), 1.0),
    (
        "ehsd tune examples/drive.toml --robust 256 --quiet",
        ("tune", "{drive}", "--robust", "256", "--quiet"),
        2.0,
    ),
    ("ehsd choose --quiet", ("choose", "--quiet"), 3.0),
    (
        "ehsd check-robust examples/drive.toml --samples 100000 --quiet",
        ("check-robust", "{drive}", "--samples", "100000", "--quiet"),
        2.0,
    ),
)


def section_commands(quick: bool) -> Record:
    """Whole-process wall times of the commands, warm."""
    progress("commands: ehsd warmup")
    subprocess.run(_ehsd("warmup", "--quiet"), env=_env(), check=True, capture_output=True)
    # up to 3 (5) runs; a slow command stops after 2 (3) once it has taken 20 s (60 s)
    runs, least, budget = (3, 2, 20.0) if quick else (5, 3, 60.0)
    rows = []
    drive = str(ROOT / "examples" / "drive.toml")
    for label, args, target in COMMANDS:
        progress(f"commands: {label} (up to {runs} runs)")
        times: list[float] = []
        la = load()
        while len(times) < runs and (len(times) < least or sum(times) < budget):
            with _tmpdir() as tmp:
                argv = (
                    [sys.executable, "-c", "import numba"]
                    if not args
                    else _ehsd(*(a.format(out=tmp / "out", drive=drive) for a in args))
                )
                t0 = time.perf_counter()
                done = subprocess.run(argv, cwd=tmp, env=_env(), capture_output=True)
                times.append(time.perf_counter() - t0)
            if done.returncode not in (0, 3):  # 3: tune found no feasible design
                err = done.stderr.decode(errors="replace")[-300:]
                raise RuntimeError(f"{label} failed ({done.returncode}): {err}")
        best, med = min(times), statistics.median(times)
        rows.append(
            row(
                ("process floor: " if target is None else "warm: ") + f"`{label}`",
                f"min {_s(best)}, median {_s(med)} ({len(times)} runs, load {la[0]:.2f})",
                "" if target is None else f"≤ {target:g} s (min)",
                "",
                None if target is None else best <= target,
                min_s=best,
                median_s=med,
                runs=times,
            )
        )
    return {"rows": rows, "checks": []}


def section_sampled(quick: bool) -> Record:
    from bench_sampled import measure

    progress("digital link: sampled_step_quality against python-control")
    r = measure(grid=30 if quick else 50, sample=30 if quick else 100, repeat=3)
    return {
        "rows": [
            row(
                f"digital link, batched ({r['designs']:,} designs), per design",
                f"{_us(r['ehsd_batched'])} ({r['mean_intervals']:.0f} steps a design)",
                "",
                f"{r['ratio_batched']:.0f}× (python-control {_us(r['control'])})",
                None,
                ratio=r["ratio_batched"],
                ehsd_s=r["ehsd_batched"],
                control_s=r["control"],
            )
        ],
        "checks": [
            {
                "name": "digital-link figures agree with python-control",
                "ok": bool(r["passed"]),
                "detail": "; ".join(r["mismatches"][:3]),
            }
        ],
    }


def section_nonlinear(quick: bool) -> Record:
    from bench_nonlinear import measure

    progress("nonlinear drive: nonlinear_step against solve_ivp")
    r = measure(budget=10 if quick else 40, repeat=2 if quick else 3)
    per = r["ehsd_ms_per_design"]
    return {
        "rows": [
            row(
                f"nonlinear step, batched ({r['designs']:,} designs), per design",
                f"{per:.3f} ms ({r['median_steps']:.0f} steps median)",
                "≥ 50× solve_ivp, ≤ 2 ms",
                f"{r['ratio']:.0f}× (LSODA {r['solve_ivp_ms_per_design']['min']:.1f} ms,"
                f" {r['reference_designs']} designs)",
                r["ratio"] >= 50 and per <= 2,
                ratio=r["ratio"],
                ms_per_design=per,
            )
        ],
        "checks": [],
    }


def section_serve(quick: bool) -> Record:
    from bench_serve import measure

    progress("serve: slider moves and a load test")
    r = measure(
        requests=100 if quick else 500,
        clients=10 if quick else 20,
        seconds=3.0 if quick else 10.0,
    )
    p99 = r["server_ms"]["p99"]
    lp99 = r["load_trip_ms"]["p99"]
    return {
        "rows": [
            row(
                f"serve: slider move, server time ({r['requests']} moves)",
                f"p50 {r['server_ms']['p50']:.1f} ms, p99 {p99:.1f} ms",
                "p99 ≤ 100 ms",
                f"{r['ratio']:.1f}× (python-control {r['python_control_ms']:.1f} ms)",
                p99 <= 100,
                p99_ms=p99,
                ratio=r["ratio"],
            ),
            row(
                f"serve: {r['clients']} clients for {r['seconds']:g} s",
                f"{r['load_requests']} requests, {r['load_failed']} failed, round trip p99"
                f" {lp99:.0f} ms",
                "p99 < 1 s, none failed",
                "",
                lp99 < 1000 and r["load_failed"] == 0,
                p99_ms=lp99,
                failed=r["load_failed"],
            ),
        ],
        "checks": [],
    }


def section_startup(quick: bool) -> Record:
    from bench_startup import measure

    cold = 0 if quick else 1
    progress(f"start-up: fresh interpreters, warm (and {cold} cold)")
    r = measure(repeat=2 if quick else 5, cold=cold)
    rows = []
    for label, times in r["warm"].items():
        if label.startswith("python"):
            continue
        cold_t = r["cold"][label]
        rows.append(
            row(
                f"start-up: `{label}`",
                f"min {_s(min(times))}, median {_s(statistics.median(times))}"
                + (f"; cold {_s(min(cold_t))}" if cold_t else ""),
                "",
                f"`import numpy` {_s(min(r['warm'][next(iter(r['warm']))]))}",
                None,
                warm_s=times,
                cold_s=cold_t,
            )
        )
    return {"rows": rows, "checks": []}


def section_symbolic(quick: bool) -> Record:
    from bench_symbolic import measure

    progress("symbolic: closed forms cold, every kind")
    r = measure(repeat=1 if quick else 3)
    kinds = r["kinds"]
    slow = max(kinds, key=lambda k: k["ehsd"])
    ratios = [k["by_hand"] / k["ehsd"] for k in kinds]
    bad = [k["kind"] for k in kinds if not k["agree"]]
    return {
        "rows": [
            row(
                f"closed form W(s), cold ({len(kinds)} kinds)",
                f"{min(k['ehsd'] for k in kinds) * 1e3:.0f}–{slow['ehsd'] * 1e3:.0f} ms a kind"
                f" (slowest {slow['kind']})",
                "≤ 2 s a kind",
                f"{min(ratios):.1f}–{max(ratios):.1f}× (sympy by hand)",
                slow["ehsd"] <= 2.0,
                seconds={k["kind"]: k["ehsd"] for k in kinds},
            )
        ],
        "checks": [
            {
                "name": "closed forms agree with sympy by hand",
                "ok": not bad,
                "detail": ", ".join(bad),
            }
        ],
    }


def section_tune(quick: bool) -> Record:
    from bench_tune import measure

    progress("tune: ehsd.tune against scipy's DE design by design")
    r = measure(budget=150 if quick else 600, repeat=2 if quick else 3)
    e = r["ehsd"]
    return {
        "rows": [
            row(
                f"tune, real PD ({e['evaluations']:,} designs), whole call",
                f"{_s(e['seconds'])} ({e['us_per_evaluation']:.0f} µs a design)",
                "≤ 2 s",
                f"{r['ratio']:.0f}× (scipy DE + python-control, extrapolated from"
                f" {r['reference']['measured_designs']} designs)",
                e["seconds"] <= 2.0,
                seconds=e["seconds"],
                ratio=r["ratio"],
            )
        ],
        "checks": [],
    }


def section_identify(quick: bool) -> Record:
    from bench_identify import measure

    progress("identify: ehsd.identify against solve_ivp + least_squares")
    r = measure(repeat=2 if quick else 3, quick=True)
    seconds = r["ehsd_s"]["min"]
    return {
        "rows": [
            row(
                f"identify, {r['parameters']} parameters, 10 s at 1 kHz, whole call"
                f" ({r['ehsd_starts']} starts)",
                f"{_s(seconds)} (one start {_s(r['ehsd_single_start_s']['min'])})",
                "≤ 2 s, ≥ 20×",
                f"{r['ratio']:.0f}× (solve_ivp LSODA + least_squares, one start, {r['reference']})",
                seconds <= 2.0 and r["ratio"] >= 20,
                seconds=seconds,
                ratio=r["ratio"],
            )
        ],
        "checks": [],
    }


SECTIONS: dict[str, Callable[[bool], Record]] = {
    "step": section_step,
    "memory": section_memory,
    "single": section_single,
    "study_map": section_study_map,
    "commands": section_commands,
    "sampled": section_sampled,
    "nonlinear": section_nonlinear,
    "serve": section_serve,
    "startup": section_startup,
    "symbolic": section_symbolic,
    "tune": section_tune,
    "identify": section_identify,
}


# --------------------------------------------------------------------------- the run


def machine() -> dict[str, Any]:
    import control
    import numba
    import numpy

    cpu = platform.processor() or platform.machine()
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "numba_threads": numba.get_num_threads(),
        "os": platform.platform(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "control": control.__version__,
    }


def run_section(name: str, quick: bool, quiet: bool) -> Record:
    """One section in a fresh interpreter; its record (or the error it ended with)."""
    with _tmpdir() as tmp:
        out = tmp / "record.json"
        args = [sys.executable, str(Path(__file__).resolve()), "--section", name]
        args += ["--out", str(out)] + (["--quick"] if quick else []) + (["--quiet"] * quiet)
        t0 = time.perf_counter()
        done = subprocess.run(
            args,
            cwd=ROOT,
            env=_env(),
            stdout=subprocess.PIPE if quiet else sys.stderr,
            stderr=subprocess.PIPE if quiet else None,
            timeout=3600,
        )
        seconds = time.perf_counter() - t0
        if done.returncode == 0 and out.exists():
            record: Record = json.loads(out.read_text())
            record["seconds"] = seconds
            return record
        tail = (done.stderr or b"").decode(errors="replace").strip().splitlines()[-3:]
        if out.exists():  # the section's own error message
            tail = [json.loads(out.read_text()).get("error", "")]
        message = " ".join(tail) or f"exit status {done.returncode}"
        return {"rows": [], "checks": [], "error": message, "seconds": seconds}


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def render(result: dict[str, Any]) -> str:
    """The table as Markdown (the benchmarks page's block and the terminal's output alike)."""
    m = result["machine"]
    lines = [
        f"Generated by `python benchmarks/run_all.py{' --quick' if result['quick'] else ''}`"
        f" on {result['date']} (whole run {result['seconds'] / 60:.1f} min): {m['cpu']},"
        f" {m['cores']} cores (numba {m['numba_threads']} threads), {m['os']}; Python"
        f" {m['python']}, numpy {m['numpy']}, numba {m['numba']}, python-control"
        f" {m['control']}; load average {', '.join(f'{x:.2f}' for x in result['load_before'])}"
        f" before, {', '.join(f'{x:.2f}' for x in result['load_after'])} after"
        " (1, 5, 15 min).",
        "",
        "| figure | measured | target | against the peer | met |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, rec in result["sections"].items():
        if rec.get("error"):
            lines.append(f"| {name} | not measured: {_cell(rec['error'][:200])} | | | |")
        for r in rec["rows"]:
            met = {True: "yes", False: "**no**", None: ""}[r["ok"]]
            lines.append(
                f"| {_cell(r['figure'])} | {_cell(r['measured'])} | {_cell(r['target'])} |"
                f" {_cell(r['peer'])} | {met} |"
            )
    checks = [c for rec in result["sections"].values() for c in rec["checks"]]
    if checks:
        lines.append("")
        lines.append(
            "Agreement checks: "
            + "; ".join(
                f"{c['name']}: {'passed' if c['ok'] else 'FAILED'}"
                + (f" ({c['detail']})" if c["detail"] else "")
                for c in checks
            )
            + "."
        )
    return "\n".join(lines) + "\n"


def write_block(path: Path, block: str) -> None:
    """Replace the text between the markers, atomically (temporary file, then rename)."""
    text = path.read_text(encoding="utf-8")
    start, stop = text.find(BEGIN), text.find(END)
    if start < 0 or stop < start:
        raise SystemExit(f"run_all: {path} has no {BEGIN} ... {END} block")
    new = text[: start + len(BEGIN)] + "\n" + block + text[stop:]
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(new)
        os.chmod(tmp, path.stat().st_mode & 0o777)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def main(argv: list[str] | None = None) -> int:
    global _quiet
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes (a few minutes)")
    parser.add_argument("--json", action="store_true", help="print one JSON record instead")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    parser.add_argument(
        "--docs",
        "--readme",
        dest="docs",
        type=Path,
        help="rewrite the table's block in this Markdown file (docs/benchmarks.md)",
    )
    parser.add_argument("--only", help="comma list of sections: " + ", ".join(SECTIONS))
    parser.add_argument("--section", choices=tuple(SECTIONS), help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    _quiet = args.quiet

    if args.section:  # a child: one section, its record to --out
        sys.path.insert(0, str(HERE))
        try:
            record = SECTIONS[args.section](args.quick)
        except Exception as e:  # reported in the table, the other sections still run
            record = {"rows": [], "checks": [], "error": f"{type(e).__name__}: {e}"}
            if args.out:
                args.out.write_text(json.dumps(record))
            raise
        if args.out:
            args.out.write_text(json.dumps(record, default=float))
        else:
            print(json.dumps(record, indent=2, default=float))
        return 0

    names = list(SECTIONS) if not args.only else [n.strip() for n in args.only.split(",")]
    unknown = [n for n in names if n not in SECTIONS]
    if unknown:
        parser.error(f"unknown section(s) {', '.join(unknown)}; known: {', '.join(SECTIONS)}")
    if args.docs is not None and BEGIN not in args.docs.read_text(encoding="utf-8"):
        parser.error(f"{args.docs} has no {BEGIN} marker")
    t0 = time.perf_counter()
    result: dict[str, Any] = {
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "quick": args.quick,
        "machine": machine(),
        "load_before": load(),
        "sections": {},
    }
    for name in names:
        progress(f"section {name}")
        rec = run_section(name, args.quick, args.quiet)
        result["sections"][name] = rec
        if rec.get("error"):
            progress(f"section {name} failed: {rec['error']}")
        progress(f"section {name}: {rec['seconds']:.0f} s")
    result["load_after"] = load()
    result["seconds"] = time.perf_counter() - t0
    result["children_max_rss_mb"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1e3
    table = render(result)
    if args.json:
        print(json.dumps(result, indent=2, default=float))
    else:
        print(table, end="")
    if args.docs is not None:
        write_block(args.docs, table)
        progress(f"wrote the table into {args.docs}")
    sections = result["sections"].values()
    if any(not c["ok"] for rec in sections for c in rec["checks"]):
        return 1
    return 2 if any(rec.get("error") for rec in sections) else 0


if __name__ == "__main__":
    sys.exit(main())
