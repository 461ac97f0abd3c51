"""Robust tuning and the choice on a Dask cluster (issue 14): the same result, bit for bit,
as in process for the same seed.

``tune`` splits its large evaluations (designs × drives) into chunks of designs on the
workers; the threshold is lowered here so that a small case goes through that path.
``choose`` tunes each kind as a task on a worker.  The cluster is the session's local
cluster of 2 worker processes (``dask_cluster`` in conftest.py).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import pytest
from conftest import assert_usage_error, run, run_json, write_files

from ehsd import preset
from ehsd.compute.cluster import ClusterSpec, Runner, runner
from ehsd.design import problem as tuning
from ehsd.design.choice import choose
from ehsd.design.robust import Tolerances
from ehsd.design.tuning import TuneResult, tune

# slow: each test starts or uses a local Dask cluster of worker processes
pytestmark = pytest.mark.slow

pytest.importorskip("distributed")

T = TypeVar("T")
R = TypeVar("R")

DRIVE = preset("paper")
TOL = Tolerances(relative={"T_c": 0.2, "zeta_c": 0.3, "k_Qi": 0.1})


class Counting(Runner):
    """A runner that passes every map to ``inner`` and counts the chunks it runs."""

    def __init__(self, inner: Runner) -> None:
        self.inner = inner
        self.slots, self.window = inner.slots, inner.window
        self.chunk_bytes, self.in_process = inner.chunk_bytes, inner.in_process
        self.chunks = 0
        self.maps = 0

    def map(
        self,
        fn: Callable[[T], R],
        items: Iterable[T],
        *,
        done: Callable[[int], None] | None = None,
        name: str = "ehsd",
    ) -> Iterator[R]:
        self.maps += 1
        for result in self.inner.map(fn, items, done=done, name=name):
            self.chunks += 1
            yield result


def _same(a: TuneResult, b: TuneResult) -> None:
    """Every figure of the two results equal (the wall time aside)."""
    assert a.link.parameters() == b.link.parameters()
    assert a.value == b.value
    assert a.evaluations == b.evaluations
    da, db = a.to_dict(), b.to_dict()
    da.pop("seconds"), db.pop("seconds")
    # json keeps every float exactly (its shortest repr) and compares NaN as text
    assert json.dumps(da, sort_keys=True) == json.dumps(db, sort_keys=True)


@pytest.fixture
def split_small(monkeypatch: pytest.MonkeyPatch) -> None:
    """Split every evaluation of two designs or more, in chunks as small as allowed."""
    monkeypatch.setattr(tuning, "SPLIT_DESIGNS", 1)
    monkeypatch.setattr(tuning, "_CHUNK_DESIGNS", 1)


@pytest.mark.parametrize(
    "case",
    [
        # quantile < 1: every generation scored on every drive, no screening
        {"robust_samples": 24, "robust_quantile": 0.9, "popsize": 6, "maxiter": 6},
        # the worst case over more drives than the first active set: active sets and
        # the screened evolution and polish (the screen depends on the whole batch)
        {"robust_samples": 40, "popsize": 6, "maxiter": 6},
    ],
    ids=["quantile", "worst-case"],
)
def test_robust_tune_on_a_cluster_is_the_same_as_in_process(
    dask_cluster: ClusterSpec, split_small: None, case: dict[str, Any]
) -> None:
    local = tune(DRIVE, robust=TOL, seed=3, **case)
    with runner(dask_cluster) as r:
        counting = Counting(r)
        remote = tune(DRIVE, robust=TOL, seed=3, runner=counting, **case)
    assert counting.maps > 0 and counting.chunks > counting.maps  # split, on the workers
    _same(local, remote)


def test_small_evaluations_stay_in_process(dask_cluster: ClusterSpec) -> None:
    """At the default threshold a small robust case never goes to the workers."""
    case: dict[str, Any] = {"robust_samples": 8, "popsize": 4, "maxiter": 3}
    with runner(dask_cluster) as r:
        counting = Counting(r)
        remote = tune(DRIVE, robust=TOL, seed=1, runner=counting, **case)
    assert counting.maps == 0
    _same(tune(DRIVE, robust=TOL, seed=1, **case), remote)


def test_choose_on_a_cluster_is_the_same_as_in_process(dask_cluster: ClusterSpec) -> None:
    kinds = ("none", "real-pd", "lead-lag")
    opts: dict[str, Any] = {"tolerances": TOL, "robust_samples": 16, "robust_tune": True}
    stages: list[tuple[str, int, int]] = []
    local = choose(DRIVE, kinds=kinds, **opts)
    with runner(dask_cluster) as r:
        counting = Counting(r)
        remote = choose(
            DRIVE,
            kinds=kinds,
            runner=counting,
            progress=lambda k, d, n: stages.append((k, d, n)),
            **opts,
        )
    assert counting.chunks == len(kinds)  # one task a kind
    assert [c.kind for c in remote.ranking] == [c.kind for c in local.ranking]
    for a, b in zip(local.ranking, remote.ranking, strict=True):
        assert json.dumps(a.record(), sort_keys=True) == json.dumps(b.record(), sort_keys=True)
        if a.tuning is not None:
            assert b.tuning is not None
            _same(a.tuning, b.tuning)
    da, db = local.to_dict(), remote.to_dict()
    da.pop("seconds"), db.pop("seconds")
    assert json.dumps(da, sort_keys=True) == json.dumps(db, sort_keys=True)
    # progress: the start, then one call a finished kind, up to all of them
    assert stages[0][1] == 0 and [d for _, d, _ in stages] == list(range(len(kinds) + 1))


FILES = {"tol.toml": '[tolerances]\nT_c = "±20 %"\nzeta_c = "+-30 %"\nk_Qi = 0.1\n'}


@pytest.fixture
def files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    return write_files(tmp_path, monkeypatch, FILES)


def test_cli_tune_robust_with_a_scheduler(
    capsys: pytest.CaptureFixture[str], files: Path, dask_cluster: ClusterSpec, split_small: None
) -> None:
    args = ("tune", "tol.toml", "--robust", "24", "--quantile", "0.9")
    local = run_json(capsys, *args)
    assert dask_cluster.scheduler is not None
    remote = run_json(capsys, *args, "--scheduler", dask_cluster.scheduler)
    local.pop("seconds"), remote.pop("seconds")
    assert json.dumps(remote, sort_keys=True) == json.dumps(local, sort_keys=True)


def test_cli_choose_with_a_scheduler(
    capsys: pytest.CaptureFixture[str], files: Path, dask_cluster: ClusterSpec
) -> None:
    args = ("choose", "tol.toml", "--kinds", "none,real-pd", "--samples", "16", "--robust")
    local = run_json(capsys, *args, "-o", "a")
    assert dask_cluster.scheduler is not None
    remote = run_json(capsys, *args, "-o", "b", "--scheduler", dask_cluster.scheduler)
    for d in (local, remote):
        d.pop("seconds"), d.pop("directory")
    assert json.dumps(remote, sort_keys=True) == json.dumps(local, sort_keys=True)
    assert (files / "b" / "choice.json").is_file()


def test_cli_cluster_flags_need_robust_tuning(
    capsys: pytest.CaptureFixture[str], files: Path
) -> None:
    """A nominal tune runs in process: the flags are refused there (one line, exit 2)."""
    status, out, err = run(capsys, "tune", "--workers", "2")
    assert_usage_error(status, out, err, "--workers", "only with --robust")
    status, out, err = run(capsys, "tune", "--scheduler", "tcp://127.0.0.1:1")
    assert_usage_error(status, out, err, "--scheduler", "only with --robust")
    status, out, err = run(capsys, "choose", "--nonlinear", "--workers", "2")
    assert_usage_error(status, out, err, "--nonlinear", "--workers")
