"""``ehsd sweep`` and the study's (k, T) map on a Dask cluster (the session's local cluster
of 2 worker processes): the same output, byte for byte, as in this process.

The chunks are made small (``SWEEP_CHUNK``) so that a grid spans several of them, the last
one short; the workers format each chunk's CSV rows and keep its map figures, the client
writes them in the grid's order.  Without dask, or with no scheduler at the address, the
flags end in one line and exit status 2.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import assert_usage_error, run

import ehsd
from ehsd.cli import EXIT_INTERRUPTED
from ehsd.cli import sweep as cli_sweep
from ehsd.compute import cluster as compute_cluster
from ehsd.compute.cluster import ClusterSpec, chunk_size, runner
from ehsd.design import sweep as design_sweep
from ehsd.design.study import StudySettings, run_study
from ehsd.design.sweep import GridPart, sweep_parts
from ehsd.report.data import metrics_csv

# slow: each test starts or uses a local Dask cluster of worker processes
pytestmark = pytest.mark.slow

SRC = Path(ehsd.__file__).resolve().parent.parent

#: 35 designs: chunks of 4 on the cluster (9 of them, the last of 3).
GRID = ("--k", "1:6:7", "--T", "0:0.2:5")
AXES = {"k": np.linspace(1.0, 6.0, 7), "T": np.linspace(0.0, 0.2, 5)}
CHUNK = 4

SMALL_STUDY = """[study]
k_family = [1, 3, 6]
T_family = [0.01, 0.04, 0.2]
t_in_points = 9
sample_points = 5
map_k = [1, 6, 13]
map_T = [0, 0.2, 11]
samples = 301
"""


@pytest.fixture
def files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("EHSD_DEBUG", raising=False)
    monkeypatch.setattr(design_sweep, "SWEEP_CHUNK", CHUNK)
    return tmp_path


def _address(spec: ClusterSpec) -> str:
    assert spec.scheduler is not None
    return spec.scheduler


def _equal_figures(a: ehsd.StepQuality, b: ehsd.StepQuality) -> None:
    """Every array of two sets of figures equal element for element (NaN where NaN)."""
    assert a.shape == b.shape
    for name, value in vars(a).items():
        if isinstance(value, np.ndarray):
            other = getattr(b, name)
            assert value.dtype == other.dtype, name
            assert np.array_equal(value, other, equal_nan=value.dtype.kind == "f"), name
        else:
            assert value == getattr(b, name), name


def test_the_grid_is_cut_into_several_chunks_the_last_one_short(dask_cluster: ClusterSpec) -> None:
    with runner(dask_cluster) as r:
        chunk = chunk_size(35, design_sweep.DESIGN_BYTES, r, block=CHUNK, base=CHUNK)
        assert not r.in_process and r.slots == 2
    assert chunk == CHUNK and 35 % chunk != 0  # what the tests below rely on


def test_the_csv_is_the_same_bytes_on_the_cluster(
    capsys: pytest.CaptureFixture[str], files: Path, dask_cluster: ClusterSpec
) -> None:
    status, out, err = run(capsys, "sweep", *GRID, "--csv", "here.csv")
    assert status == 0 and out == "", err
    status, out, err = run(
        capsys, "sweep", *GRID, "--csv", "there.csv", "--scheduler", _address(dask_cluster)
    )
    assert status == 0 and out == "", err
    assert "wrote 35 rows to there.csv" in err
    here = (files / "here.csv").read_bytes()
    whole = ehsd.sweep(ehsd.preset("paper"), "real-pd", AXES, {"T_in": 0.0})
    units = {"k": (AXES["k"], ""), "T": (AXES["T"], "s")}
    assert here == metrics_csv(units, whole.quality)[0].encode()  # the grid in one batch
    assert (files / "there.csv").read_bytes() == here
    assert sorted(p.name for p in files.iterdir()) == ["here.csv", "there.csv"]


def test_three_axes_on_a_local_cluster_give_the_same_csv(
    capsys: pytest.CaptureFixture[str], files: Path
) -> None:
    grid = ("--k", "1,3,6", "--T", "0,0.04,0.1", "--T-in", "0,1e-4,3e-4")  # 27 designs
    assert run(capsys, "sweep", *grid, "--csv", "here.csv")[0] == 0
    status, _, err = run(capsys, "sweep", *grid, "--csv", "there.csv", "--workers", "2")
    assert status == 0, err
    assert (files / "there.csv").read_bytes() == (files / "here.csv").read_bytes()


def test_the_map_and_its_summary_are_the_same_on_the_cluster(
    capsys: pytest.CaptureFixture[str], files: Path, dask_cluster: ClusterSpec
) -> None:
    status, here, err = run(capsys, "sweep", *GRID, "--plot", "here.svg")
    assert status == 0, err
    address = _address(dask_cluster)
    status, there, err = run(capsys, "sweep", *GRID, "--plot", "there.svg", "--scheduler", address)
    assert status == 0, err
    assert "35 designs (k 1..6, T 0..0.2 s):" in " ".join(here.split())
    assert there.replace("there.svg", "here.svg") == here
    assert (files / "there.svg").read_bytes() == (files / "here.svg").read_bytes()


def test_the_table_and_the_json_are_the_same_on_the_cluster(
    capsys: pytest.CaptureFixture[str], files: Path, dask_cluster: ClusterSpec
) -> None:
    address = _address(dask_cluster)
    for extra in ((), ("--json",)):
        status, here, err = run(capsys, "sweep", *GRID, *extra)
        assert status == 0, err
        status, there, err = run(capsys, "sweep", *GRID, *extra, "--scheduler", address)
        assert status == 0, err
        assert there == here
        if not extra:  # the table: a row for every design
            rows = [line for line in here.splitlines() if line.strip()[:1].isdigit()]
            assert len(rows) == 35
    assert len(json.loads(here)["metrics"]["settling_time"]) == 7


def test_the_parts_and_the_whole_sweep_are_the_same_figures(
    dask_cluster: ClusterSpec, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(design_sweep, "SWEEP_CHUNK", CHUNK)  # the gathered sweep: 9 chunks
    drive = ehsd.preset("paper")
    whole = ehsd.sweep(drive, "real-pd", AXES, {"T_in": 0.0})
    local = list(sweep_parts(drive, "real-pd", AXES, {"T_in": 0.0}, reduce=GridPart.of, chunk=6))
    with runner(dask_cluster) as r:
        done: list[tuple[int, int]] = []
        parts = list(
            sweep_parts(
                drive,
                "real-pd",
                AXES,
                {"T_in": 0.0},
                reduce=GridPart.of,
                runner=r,
                chunk=6,
                progress=lambda n, total: done.append((n, total)),
            )
        )
        gathered = ehsd.sweep(drive, "real-pd", AXES, {"T_in": 0.0}, runner=r)
    assert [(p.start, p.stop) for p in parts] == [(i, min(i + 6, 35)) for i in range(0, 35, 6)]
    # designs done so far, a tick a chunk as the chunks finish (in any order: the short
    # last chunk may finish before another)
    counts = [n for n, _ in done]
    assert {t for _, t in done} == {35} and counts == sorted(counts) and counts[-1] == 35
    steps = np.diff([0, *counts])
    assert sorted(steps) == sorted(min(i + 6, 35) - i for i in range(0, 35, 6))
    for mine, theirs in zip(local, parts, strict=True):
        for name in ("stable", "settling_time", "overshoot_percent", "codes"):
            a, b = getattr(mine, name), getattr(theirs, name)
            assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    _equal_figures(gathered.quality, whole.quality)
    assert gathered.to_dict() == whole.to_dict()


def test_a_drive_parameter_axis_is_the_same_on_the_cluster(dask_cluster: ClusterSpec) -> None:
    axes = {"T_c": [2e-3, 2.62e-3, 3e-3], "k": [2.0, 4.0, 6.0], "T": [0.0, 0.05]}
    whole = ehsd.sweep(ehsd.preset("paper"), "real-pd", axes, {"T_in": 0.0})
    with runner(dask_cluster) as r:
        mapped = [
            sweep_parts(
                ehsd.preset("paper"),
                "real-pd",
                axes,
                {"T_in": 0.0},
                reduce=GridPart.of,
                runner=r,
                chunk=chunk,
            )
            for chunk in (4, 18)
        ]
        by_4, by_18 = (list(parts) for parts in mapped)
    for parts in (by_4, by_18):
        codes = np.concatenate([p.codes for p in parts])
        assert np.array_equal(codes, GridPart.of(_as_chunk(whole)).codes.ravel())
    assert [p.stop for p in by_4] == [4, 8, 12, 16, 18]


def _as_chunk(result: ehsd.SweepResult) -> design_sweep.SweepChunk:
    """The whole grid of a sweep as one chunk."""
    size = result.quality.stable.size
    return design_sweep.SweepChunk(0, size, {}, result.quality)


def test_the_study_map_is_the_same_on_the_cluster(
    dask_cluster: ClusterSpec, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(design_sweep, "SWEEP_CHUNK", 16)  # 13 x 11 = 143 designs: 9 chunks
    settings = StudySettings(
        k_family=(1.0, 6.0), map_k=(0.5, 8.0, 13), map_T=(0.0, 0.6, 11), t_in_points=5
    )
    drive, link = ehsd.preset("paper"), ehsd.RealPD(k=6.0, T=0.04, T_in=1e-4)
    here = run_study(drive, link, settings=settings)
    with runner(dask_cluster) as r:
        there = run_study(drive, link, settings=settings, runner=r)
    assert np.array_equal(there.map.k, here.map.k) and np.array_equal(there.map.T, here.map.T)
    _equal_figures(there.map.quality, here.map.quality)
    assert there.map.quality.shape == (13, 11)
    assert there.map.fastest_monotonic == here.map.fastest_monotonic is not None
    assert there.summary() == here.summary()


def test_ehsd_study_writes_the_same_summary_and_map_on_the_cluster(
    capsys: pytest.CaptureFixture[str], files: Path, dask_cluster: ClusterSpec
) -> None:
    (files / "small.toml").write_text(SMALL_STUDY, encoding="utf-8")
    status, here, err = run(capsys, "study", "small.toml", "-o", "here", "--json", "--quiet")
    assert status == 0, err
    address = _address(dask_cluster)
    status, there, err = run(
        capsys, "study", "small.toml", "-o", "there", "--json", "--quiet", "--scheduler", address
    )
    assert status == 0, err
    assert json.loads(there) == json.loads(here)
    for name in ("map_kT.csv", "summary.json"):
        found = sorted((files / "there").rglob(name))
        assert len(found) == 1, name
        mine = files / "here" / found[0].relative_to(files / "there")
        assert found[0].read_bytes() == mine.read_bytes(), name


def test_ctrl_c_on_the_cluster_leaves_the_old_csv(
    capsys: pytest.CaptureFixture[str],
    files: Path,
    dask_cluster: ClusterSpec,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    (files / "g.csv").write_text("old\n", encoding="utf-8")
    real = design_sweep.sweep_parts

    def interrupted(*args: Any, **kwargs: Any) -> Iterator[Any]:
        for i, part in enumerate(real(*args, **kwargs)):
            if i == 3:  # three chunks written to the temporary file
                raise KeyboardInterrupt
            yield part

    monkeypatch.setattr(cli_sweep, "sweep_parts", interrupted)
    address = _address(dask_cluster)
    status, out, err = run(capsys, "sweep", *GRID, "--csv", "g.csv", "--scheduler", address)
    assert status == EXIT_INTERRUPTED and out == "", err
    assert (files / "g.csv").read_text(encoding="utf-8") == "old\n"
    assert sorted(p.name for p in files.iterdir()) == ["g.csv"]  # no temporary file left
    monkeypatch.setattr(cli_sweep, "sweep_parts", real)  # and the cluster still serves
    status, _, err = run(capsys, "sweep", *GRID, "--csv", "g.csv", "--scheduler", address)
    assert status == 0 and (files / "g.csv").read_text(encoding="utf-8").count("\n") == 36


def _python(code: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``python -c code`` in a fresh interpreter that imports ehsd from this checkout."""
    env = {k: v for k, v in os.environ.items() if k != "EHSD_DEBUG"}
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), *filter(None, [env.get("PYTHONPATH")])])
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        env=env,
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


def test_without_a_cluster_the_sweep_imports_no_dask(tmp_path: Path) -> None:
    code = """
        import contextlib, io, sys
        from ehsd.cli import main
        with contextlib.redirect_stdout(io.StringIO()):
            print(main(["sweep", "--k", "1:6:3", "--T", "0,0.04", "--csv", "g.csv", "--quiet"]))
            print(main(["sweep", "--k", "1:6:3", "--T", "0,0.04"]))
            print(main(["sweep", "--k", "1:6:3", "--json"]))
        print(sorted(m for m in sys.modules if m.split(".")[0] in ("dask", "distributed")))
    """
    proc = _python(code, tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[-1] == "[]", proc.stdout
    assert (tmp_path / "g.csv").read_text(encoding="utf-8").count("\n") == 7


def test_no_dask_installed_is_one_line_and_status_2(tmp_path: Path) -> None:
    code = """
        import sys
        sys.modules["distributed"] = None  # as if dask.distributed were not installed
        from ehsd.cli import main
        for args in (["sweep", "--k", "1:6:3", "--workers", "2"],
                     ["study", "-o", "out", "--scheduler", "tcp://127.0.0.1:8786"]):
            print(main(args))
    """
    proc = _python(code, tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["2", "2"]
    lines = proc.stderr.splitlines()
    assert len(lines) == 2 and all(line.startswith("ehsd: error: ") for line in lines), lines
    assert "--workers runs on a Dask cluster, and dask.distributed is not installed" in lines[0]
    assert "--scheduler" in lines[1] and "pip install 'ehsd[distributed]'" in lines[1]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", ["sweep", "study"])
def test_no_scheduler_at_the_address_is_one_line_and_status_2(
    capsys: pytest.CaptureFixture[str],
    files: Path,
    monkeypatch: pytest.MonkeyPatch,
    command: str,
) -> None:
    # the client waits CONNECT_TIMEOUT (20 s) for an answer; a refused port never gives one
    monkeypatch.setattr(compute_cluster, "CONNECT_TIMEOUT", 2.0)
    args = [*GRID, "--csv", "g.csv"] if command == "sweep" else ["-o", "out"]
    began = time.perf_counter()
    status, out, err = run(capsys, command, *args, "--scheduler", "tcp://127.0.0.1:1")
    assert time.perf_counter() - began < 15
    assert_usage_error(status, out, err, "--scheduler = 'tcp://127.0.0.1:1'", "no Dask scheduler")
    assert sorted(p.name for p in files.iterdir()) == []


def test_a_worker_killed_mid_sweep_changes_nothing() -> None:
    """One of two workers killed once the first chunk is done: the chunks it ran or held
    are run again, and every part (codes, figures) is the in-process one."""
    import signal

    drive = ehsd.preset("paper")
    axes = {"k": np.linspace(1.0, 6.0, 40), "T": np.linspace(0.0, 0.1, 40)}
    here = list(sweep_parts(drive, "real-pd", axes, {"T_in": 0.0}, reduce=GridPart.of, chunk=100))
    killed: list[int] = []
    with runner(ClusterSpec(workers=2)) as r:
        pids = sorted(r.client.run(os.getpid).values())  # type: ignore[attr-defined]

        def kill_once(done: int, total: int) -> None:
            if not killed:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])

        there = list(
            sweep_parts(
                drive,
                "real-pd",
                axes,
                {"T_in": 0.0},
                reduce=GridPart.of,
                runner=r,
                chunk=100,
                progress=kill_once,
            )
        )
    assert killed and len(there) == len(here) == 16
    for mine, theirs in zip(here, there, strict=True):
        assert (mine.start, mine.stop) == (theirs.start, theirs.stop)
        for name in ("stable", "settling_time", "overshoot_percent", "codes"):
            a, b = getattr(mine, name), getattr(theirs, name)
            assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
