"""check-robust on a Dask cluster: the same result bit for bit as in process, a worker
killed mid-run changes nothing, an interrupt leaves nothing behind, and the client's
memory stays bounded on a run whose figures are far larger than it.

The selection of the order statistics (a radix selection over the values' bits, run on
the workers) is checked against :func:`numpy.sort` / :func:`numpy.percentile` on values
made to defeat it: ties, negative values, zeros, one value, values that share all but
the last bits.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from reference_helpers import same_robust_check

import ehsd
from ehsd.compute.cluster import ClusterSpec, runner
from ehsd.design import robust_cluster as rc
from ehsd.design.robust import PERCENTILES, Tolerances, check_robust
from ehsd.design.robust_chunks import ChunkFigures as _ChunkFigures

# slow: each test starts or uses a local Dask cluster of worker processes
pytestmark = pytest.mark.slow

DRIVE = ehsd.preset("paper")
LINK = ehsd.RealPD(k=6.0, T=0.04)


@pytest.mark.parametrize(
    ("distribution", "samples", "constraints"),
    [
        ("uniform", 20_000, ehsd.Constraints(max_overshoot=0.05, max_reversals=1)),
        ("normal", 17_001, ehsd.Constraints()),  # not a whole number of blocks
        ("uniform", 600, ehsd.Constraints(min_phase_margin=80.0, min_gain_margin=6.0)),
    ],
)
def test_the_cluster_gives_the_in_process_check(
    dask_cluster: ClusterSpec, distribution: str, samples: int, constraints: ehsd.Constraints
) -> None:
    tol = Tolerances({"T_c": 0.3, "zeta_c": 0.5, "k_Qi": 0.1}, distribution)
    here = check_robust(DRIVE, LINK, tol, samples=samples, seed=3, constraints=constraints)
    seen: list[tuple[int, int]] = []
    with runner(dask_cluster) as where:
        there = check_robust(
            DRIVE,
            LINK,
            tol,
            samples=samples,
            seed=3,
            constraints=constraints,
            runner=where,
            progress=lambda done, total: seen.append((done, total)),
        )
    same_robust_check(here, there)
    assert seen[-1] == (samples, samples)
    assert len(seen) == -(-samples // 8192)  # a call per chunk, as they finish
    # not a vacuous comparison: the figures scatter and some drives violate
    assert here.percentiles["settling_time"][0] < here.percentiles["settling_time"][-1]


@pytest.mark.parametrize("size", [5000, 3 * 8192])
def test_chunks_that_are_not_the_blocks_of_the_draw(
    dask_cluster: ClusterSpec, size: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Chunks of 5000 drives (cut across the draw's blocks) or of three blocks: the same
    check as in process, whose chunks are single blocks."""
    from ehsd.design import robust

    tol = Tolerances({"T_c": 0.3, "zeta_c": 0.5}, "normal")
    here = check_robust(DRIVE, LINK, tol, samples=30_001, seed=2)
    monkeypatch.setattr(robust, "chunk_size", lambda *args, **kwargs: size)
    seen: list[tuple[int, int]] = []
    with runner(dask_cluster) as where:
        there = check_robust(
            DRIVE,
            LINK,
            tol,
            samples=30_001,
            seed=2,
            runner=where,
            progress=lambda done, total: seen.append((done, total)),
        )
    assert len(seen) == -(-30_001 // size)
    same_robust_check(here, there)


def test_an_unstable_share_and_a_figure_with_no_values(dask_cluster: ClusterSpec) -> None:
    """A design that is unstable on part of the box: the counts of the stable drives and
    the figures of only those, on the cluster as in process."""
    link = ehsd.RealPD(k=30.0, T=0.01)
    tol = Tolerances({"T_c": 0.5, "zeta_c": 0.9})
    here = check_robust(DRIVE, link, tol, samples=9000, seed=1)
    assert 0 < here.stable_fraction < 1
    with runner(dask_cluster) as where:
        same_robust_check(here, check_robust(DRIVE, link, tol, samples=9000, seed=1, runner=where))


# ------------------------------------------------------------ the selection itself


def _chunks_of(client: object, values: np.ndarray, parts: int) -> list[object]:
    pieces = np.array_split(values, parts)
    chunks = [
        _ChunkFigures(size=p.size, stable=p.size, violating={}, values={"x": p}) for p in pieces
    ]
    return client.scatter(chunks)  # type: ignore[attr-defined, no-any-return]


@pytest.mark.parametrize("gather", [0, 3, rc.GATHER])
@pytest.mark.parametrize(
    "values",
    [
        np.array([2.5]),
        np.array([0.0, 0.0, 0.0, 0.0, 1.0]),
        np.array([-3.0, 7.0, -1e-300, 5e-324, 1e300, -1e300, 2.0, 2.0, 0.0]),
        # all but the last bit the same: the selection must go down to the last digit
        1.0 + np.spacing(1.0) * (np.arange(50) % 7),
        np.random.default_rng(5).normal(0.0, 1.0, 5000),
        np.random.default_rng(6).integers(-5, 5, 3000).astype(float),
    ],
)
def test_order_statistics_are_those_of_the_sorted_values(
    dask_cluster: ClusterSpec, values: np.ndarray, gather: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(rc, "GATHER", gather)  # 0: every pass, down to the 64th bit
    ordered = np.sort(values)
    ranks = rc.percentile_ranks(values.size, PERCENTILES)
    with runner(dask_cluster) as where:
        client = where.client  # type: ignore[attr-defined]
        chunks = _chunks_of(client, values, min(4, values.size))
        got = rc.order_statistics(client, chunks, {"x": ranks})["x"]
    assert sorted(got) == ranks
    for r in ranks:
        assert got[r] == ordered[r] and np.signbit(got[r]) == np.signbit(ordered[r]), r
    pct = rc.percentiles_of_sorted(values.size, PERCENTILES, rc._lookup(got))
    assert np.array_equal(pct, np.percentile(values, PERCENTILES))


@settings(max_examples=300)
@given(
    st.lists(st.floats(allow_nan=False, allow_infinity=False, width=64), min_size=1, max_size=60),
    st.lists(st.floats(0.0, 100.0), min_size=1, max_size=12),
)
def test_percentiles_of_sorted_is_numpys_arithmetic(
    values: list[float], levels: list[float]
) -> None:
    """The interpolation between order statistics is numpy's, bit for bit (any levels)."""
    v = np.asarray(values) + 0.0
    s = np.sort(v)
    with np.errstate(over="ignore", invalid="ignore"):
        got = rc.percentiles_of_sorted(v.size, levels, lambda i: s[i])
        want = np.percentile(v, levels)
    assert np.array_equal(got, want, equal_nan=True)


def test_keys_order_as_the_values() -> None:
    v = np.array([-np.inf, -1e300, -1.0, -5e-324, 0.0, 5e-324, 1.0, 1e300, np.inf])
    k = rc._keys(v)
    assert np.all(np.diff(k.astype(object)) > 0)
    assert [rc._value(int(x)) for x in k] == list(v)


# ------------------------------------------------------------ failures and bounds


def test_a_worker_killed_mid_run_changes_nothing() -> None:
    """Kill one of two worker processes while the chunks run: its chunks (and the figures
    it held) are computed again elsewhere, and the check is the in-process one."""
    tol = Tolerances({"T_c": 0.3, "zeta_c": 0.5, "k_Qi": 0.1})
    samples = 6 * 8192
    here = check_robust(DRIVE, LINK, tol, samples=samples, seed=8)
    killed: list[int] = []
    with runner(ClusterSpec(workers=2)) as where:
        client = where.client  # type: ignore[attr-defined]
        pids = list(client.run(os.getpid).values())
        assert len(pids) == 2

        def kill_after_first_chunk(done: int, total: int) -> None:
            if not killed and done < total:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])

        there = check_robust(
            DRIVE, LINK, tol, samples=samples, seed=8, runner=where, progress=kill_after_first_chunk
        )
        # the nanny started a new worker in place of the killed one
        after = set(client.run(os.getpid).values())
    assert killed and killed[0] not in after
    same_robust_check(here, there)


_CONFIG = """
[tolerances]
T_c = "±20 %"
zeta_c = "±30 %"
k_Qi = "±10 %"
"""

_CLIENT = r"""
import contextlib, io, json, resource, sys
from ehsd.cli import main
def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize()
def hwm():
    # the peak of this process's own memory (ru_maxrss would start from the RSS of
    # the process that started it, kept across the exec: pytest's, GB at the end of a run)
    with open("/proc/self/status") as f:
        line = next(x for x in f if x.startswith("VmHWM:"))
    return int(line.split()[1]) * 1024
config, samples, scheduler = sys.argv[1:4]
def check(n):
    return main(["check-robust", config, "--samples", n, "--scheduler", scheduler, "--json",
                 "--quiet"])
# a first check of a few drives: what a client loads once (modules, the connection's
# machinery, the kernels the configuration's checks call) is not the check's memory
with contextlib.redirect_stdout(io.StringIO()):
    assert check("100") == 0
before = rss()
code = check(samples)
peak = hwm()
print(json.dumps({"before": before, "peak": peak, "code": code}), file=sys.stderr)
"""


def test_the_client_memory_is_bounded_on_a_large_check(
    tmp_path: Path, dask_cluster: ClusterSpec
) -> None:
    """3·10⁵ drives on 2 workers: their figures (9 a drive, 22 MB) stay on the workers.
    The client (this test's subprocess, connected to the session's scheduler, measured
    from after a first check of 100 drives) adds no more than on a check of one chunk,
    within 4 MB, and less than 16 MB in all."""
    cfg = tmp_path / "drive.toml"
    cfg.write_text(_CONFIG)
    assert dask_cluster.scheduler is not None
    added = {}
    for samples in (8192, 300_000):
        done = subprocess.run(
            [sys.executable, "-c", _CLIENT, str(cfg), str(samples), dask_cluster.scheduler],
            capture_output=True,
            text=True,
            timeout=600,
        )
        measured = json.loads(done.stderr.strip().splitlines()[-1])
        assert measured["code"] == 0, done.stderr
        result = json.loads(done.stdout)
        assert result["samples"] == samples and result["stable_fraction"] == 1.0
        added[samples] = measured["peak"] - measured["before"]
    figures = 300_000 * 9 * 8
    growth = added[300_000] - added[8192]
    assert growth < 4 * 2**20 < figures / 5, f"the client grew by {growth / 2**20:.1f} MiB"
    assert added[300_000] < 16 * 2**20, f"client added {added[300_000] / 2**20:.1f} MiB"


def test_ctrl_c_cancels_and_writes_nothing(tmp_path: Path) -> None:
    """SIGINT to the process group of ``check-robust --workers 2 --plot`` (what Ctrl-C
    on a terminal does: the workers get it too): exit 130 with the one line, no
    traceback or log of the workers, no plot (nor a temporary file of it), and no worker
    process left running."""
    cfg = tmp_path / "drive.toml"
    cfg.write_text(_CONFIG)
    plot = tmp_path / "robust.png"
    proc = subprocess.Popen(
        [
            *(sys.executable, "-m", "ehsd", "check-robust", str(cfg), "--samples", "3000000"),
            *("--workers", "2", "--plot", str(plot)),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        # the cluster has started once the client no longer ignores SIGINT (it does while
        # its workers start, which takes long on a loaded machine: a Ctrl-C then is lost)
        deadline = time.monotonic() + 300
        children: set[int] = set()
        while time.monotonic() < deadline and (len(children) < 2 or _ignores_sigint(proc.pid)):
            time.sleep(0.5)
            children = _descendants(proc.pid)
        assert len(children) >= 2 and not _ignores_sigint(proc.pid), "the cluster did not start"
        time.sleep(4.0)  # the chunks are running
        os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole group
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    lines = [x for x in err.strip().splitlines() if x != "ehsd: running on 2 local workers"]
    assert lines == ["ehsd: interrupted"], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drive.toml"]
    time.sleep(1.0)
    alive = [pid for pid in children if _alive(pid)]
    assert not alive, f"worker processes left: {alive}"


def _ignores_sigint(pid: int) -> bool:
    """The process ``pid`` ignores SIGINT (its ``SigIgn`` mask in /proc)."""
    with open(f"/proc/{pid}/status") as status:
        mask = next(line for line in status if line.startswith("SigIgn:")).split()[1]
    return bool(int(mask, 16) & (1 << (signal.SIGINT - 1)))


def _descendants(pid: int) -> set[int]:
    out = subprocess.run(["ps", "-e", "-o", "pid=,ppid="], capture_output=True, text=True)
    parent = {int(a): int(b) for a, b in (line.split() for line in out.stdout.splitlines())}
    found: set[int] = set()
    frontier = {pid}
    while frontier:
        frontier = {c for c, p in parent.items() if p in frontier} - found
        found |= frontier
    return found


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_threads_do_not_share_a_runner_by_accident(dask_cluster: ClusterSpec) -> None:
    """Two checks at once on one cluster (two threads of a client): each its own result."""
    tol = Tolerances({"T_c": 0.3})
    want = {s: check_robust(DRIVE, LINK, tol, samples=3000, seed=s) for s in (1, 2)}
    got: dict[int, ehsd.RobustCheck] = {}
    with runner(dask_cluster) as where:

        def run(seed: int) -> None:
            got[seed] = check_robust(DRIVE, LINK, tol, samples=3000, seed=seed, runner=where)

        threads = [threading.Thread(target=run, args=(s,)) for s in (1, 2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    for s in (1, 2):
        same_robust_check(want[s], got[s])


# ------------------------------------------------------------ flags and settings


def _cli(
    args: list[str], *, prelude: str = "", everything: bool = False
) -> subprocess.CompletedProcess[str]:
    """``ehsd ARGS`` in a fresh interpreter; its last stderr line names the modules of
    dask and distributed it loaded (the first 3, or ``everything``)."""
    shown = "" if everything else "[:3]"
    code = (
        "import sys\n" + prelude + "\nfrom ehsd.cli import main\n"
        "status = main(sys.argv[1:])\n"
        "loaded = sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed'))\n"
        f"print('DASK:' + ','.join(loaded{shown}), file=sys.stderr)\n"
        "sys.exit(status)\n"
    )
    return subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=300
    )


def test_in_process_the_check_imports_no_dask(tmp_path: Path) -> None:
    """No module of dask.distributed, and of dask only those pint imports by itself when
    dask is installed (its support of dask arrays), none of ehsd's doing."""
    cfg = tmp_path / "drive.toml"
    cfg.write_text(_CONFIG)
    done = _cli(["check-robust", str(cfg), "--samples", "300", "--json"], everything=True)
    assert done.returncode == 0, done.stderr
    loaded = set(done.stderr.strip().splitlines()[-1].removeprefix("DASK:").split(","))
    by_pint = _cli(["--version"], prelude="import pint", everything=True)
    pints = set(by_pint.stderr.strip().splitlines()[-1].removeprefix("DASK:").split(","))
    assert not {m for m in loaded if m.startswith("distributed")}, loaded
    assert loaded <= pints, sorted(loaded - pints)
    assert json.loads(done.stdout)["samples"] == 300


def test_the_compute_section_runs_the_check_on_a_cluster(
    tmp_path: Path, dask_cluster: ClusterSpec
) -> None:
    """``[compute] scheduler`` does what ``--scheduler`` does: the same JSON as in process."""
    cfg = tmp_path / "drive.toml"
    cfg.write_text(_CONFIG + f'\n[compute]\nscheduler = "{dask_cluster.scheduler}"\n')
    plain = tmp_path / "plain.toml"
    plain.write_text(_CONFIG)
    there = _cli(["check-robust", str(cfg), "--samples", "9000", "--json"], everything=True)
    here = _cli(["check-robust", str(plain), "--samples", "9000", "--json"])
    assert there.returncode == 0 and here.returncode == 0, there.stderr + here.stderr
    assert "running on scheduler tcp://" in there.stderr
    assert "distributed" in there.stderr.strip().splitlines()[-1]
    assert json.loads(there.stdout) == json.loads(here.stdout)


@pytest.mark.parametrize(
    ("extra", "flags", "needle"),
    [
        ("[compute]\nworkers = 0\n", [], "compute.workers = 0: expected a whole number"),
        ('[compute]\nworkers = "two"\n', [], "compute.workers = 'two'"),
        ('[compute]\nscheduler = ""\n', [], "compute.scheduler = '': expected a scheduler"),
        ("[compute]\nthreads = 2\n", [], "compute.threads"),
        ('[compute]\nworkers = 2\nscheduler = "tcp://a:1"\n', [], "give one"),
        ("", ["--workers", "2", "--scheduler", "tcp://a:1"], "cannot be combined"),
        ("", ["--workers", "0"], "--workers"),
    ],
)
def test_bad_cluster_settings_are_one_line_and_status_2(
    tmp_path: Path, extra: str, flags: list[str], needle: str
) -> None:
    cfg = tmp_path / "drive.toml"
    cfg.write_text(_CONFIG + "\n" + extra)
    done = _cli(["check-robust", str(cfg), "--samples", "100", *flags])
    assert done.returncode == 2, done.stderr
    lines = [x for x in done.stderr.strip().splitlines() if not x.startswith("DASK:")]
    assert len(lines) == 1 and needle in lines[0], done.stderr
    assert "Traceback" not in done.stderr


def test_without_dask_the_flag_says_how_to_install_it(tmp_path: Path) -> None:
    cfg = tmp_path / "drive.toml"
    cfg.write_text(_CONFIG)
    done = _cli(
        ["check-robust", str(cfg), "--workers", "2"],
        prelude="sys.modules['distributed'] = None  # as if it were not installed",
    )
    assert done.returncode == 2, done.stderr
    lines = [x for x in done.stderr.strip().splitlines() if not x.startswith("DASK:")]
    assert lines == [
        "ehsd: error: --workers runs on a Dask cluster, and dask.distributed is not "
        "installed (pip install 'ehsd[distributed]')"
    ]
