"""Benchmark: ``ehsd serve``'s answer to one slider move, and the server under load.

1. 500 ``POST /api/design`` requests in a row, each a new k of the real PD link (a slider
   being dragged), on loopback: the server's compute time (the answer's ``ms``) and the
   round trip, p50 and p99, against what a python-control user computes for the same
   change (``step_response`` + ``step_info`` + ``stability_margins`` + ``bode``) in the
   same run, and the ratio.
2. A load test: 20 clients (pages) posting designs back to back for 10 s: requests,
   failures (any status but 200; an older request of the same page superseded, 409, does
   not occur here since each client waits for its answer) and p50/p99 of the round trip.

Run: ``python benchmarks/bench_serve.py [--requests 500] [--clients 20] [--seconds 10]``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from typing import Any

import numpy as np

import ehsd


@contextlib.contextmanager
def running() -> Iterator[str]:
    """``ehsd serve`` in its own process (the clients' threads do not share its GIL)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen(
        [sys.executable, "-m", "ehsd", "serve", "--port", str(port), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,  # Ctrl-C's "interrupted" at the end
        text=True,
    )
    try:
        assert proc.stdout is not None
        proc.stdout.readline()
        base = f"http://127.0.0.1:{port}"
        for _ in range(300):
            try:
                urllib.request.urlopen(base + "/api/setup", timeout=5).read()
                break
            except OSError:
                time.sleep(0.1)
        yield base
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=20)


def post(
    base: str, path: str, body: dict[str, object], client: str
) -> tuple[int, float, dict[str, object]]:
    data = json.dumps(body).encode()
    req = urllib.request.Request(
        base + path,
        data=data,
        headers={"Content-Type": "application/json", "X-Ehsd-Client": client},
    )
    t0 = time.perf_counter()
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            answer = json.loads(r.read())
            status = r.status
    except urllib.error.HTTPError as e:
        answer, status = {}, e.code
    return status, time.perf_counter() - t0, answer


def design(k: float) -> dict[str, object]:
    return {"link": {"type": "real-pd", "k": k, "T": 0.04, "T_in": 1.17e-4}}


def python_control(ks: np.ndarray) -> float:
    """Seconds per design for a python-control user's figures of one slider move."""
    import control as ct

    d = ehsd.preset("paper")
    times = []
    for k in ks:
        t0 = time.perf_counter()
        sys_ = ehsd.to_control(d, ehsd.RealPD(k=float(k), T=0.04, T_in=1.17e-4))
        r = ct.step_response(27.0 * sys_)
        ct.step_info(r.outputs, r.time, SettlingTimeThreshold=0.02)
        open_loop = sys_ / (1 - sys_ * d.k_fb)  # the loop broken at the gauge, as drawn
        ct.stability_margins(open_loop)
        ct.frequency_response(open_loop, np.logspace(-1, 5, 400))
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def measure(requests: int = 500, clients: int = 20, seconds: float = 10.0) -> dict[str, Any]:
    """Run the benchmark: the server's and the round-trip times of the slider moves [ms]
    (p50, p99), python-control's time for the same figures [ms], and the load test."""
    load = os.getloadavg()
    with running() as base:
        post(base, "/api/design", design(5.0), "warm")  # the caches and the kernels
        ks = np.linspace(1.0, 6.0, requests)
        server, trip = [], []
        for k in ks:
            status, dt, answer = post(base, "/api/design", design(float(k)), "slider")
            if status != 200:
                raise RuntimeError(f"request failed: {status}")
            server.append(answer["ms"])
            trip.append(1e3 * dt)
        peer = 1e3 * python_control(ks[:: max(1, requests // 30)])

        lat: list[float] = []
        fails = [0]
        stop = time.monotonic() + seconds
        lock = threading.Lock()

        def client(i: int) -> None:
            rng = np.random.default_rng(i)
            while time.monotonic() < stop:
                status, dt, _ = post(base, "/api/design", design(float(rng.uniform(1, 6))), f"c{i}")
                with lock:
                    lat.append(1e3 * dt)
                    if status != 200:
                        fails[0] += 1

        threads = [threading.Thread(target=client, args=(i,)) for i in range(clients)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    pct = {
        name: {"p50": float(np.percentile(v, 50)), "p99": float(np.percentile(v, 99))}
        for name, v in (("server", server), ("trip", trip), ("load", lat))
    }
    return {
        "requests": requests,
        "clients": clients,
        "seconds": seconds,
        "load_average": load,
        "server_ms": pct["server"],
        "trip_ms": pct["trip"],
        "python_control_ms": peer,
        "ratio": peer / pct["server"]["p50"],
        "load_requests": len(lat),
        "load_failed": fails[0],
        "load_trip_ms": pct["load"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requests", type=int, default=500)
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=10.0)
    args = ap.parse_args()
    try:
        r = measure(args.requests, args.clients, args.seconds)
    except RuntimeError as e:
        raise SystemExit(str(e)) from None
    print("ehsd serve benchmark")
    print(
        f"  machine : {platform.machine()} ({platform.platform()}), os.cpu_count() = "
        f"{os.cpu_count()}, load average {', '.join(f'{x:.2f}' for x in r['load_average'])}"
    )
    print(f"\n  {args.requests} slider moves (POST /api/design), one after another")
    for name, key in (("server time", "server_ms"), ("round trip", "trip_ms")):
        print(f"    {name:12s} p50 {r[key]['p50']:7.1f} ms   p99 {r[key]['p99']:7.1f} ms")
    print(
        "    python-control, the same figures of one move:"
        f" {r['python_control_ms']:7.1f} ms (median)"
    )
    print(f"    ratio python-control / ehsd server p50: {r['ratio']:.1f}x")
    print(f"\n  load: {args.clients} clients for {args.seconds:g} s")
    print(
        f"    {r['load_requests']} requests, {r['load_failed']} failed; round trip p50 "
        f"{r['load_trip_ms']['p50']:.0f} ms, p99 {r['load_trip_ms']['p99']:.0f} ms "
        f"(target: p99 < 1000 ms, none failed)"
    )
    if r["load_failed"]:
        raise SystemExit("failed requests under load")


if __name__ == "__main__":
    main()
