"""check_robust in chunks: the drives drawn a chunk at a time are sample_drives' drives,
and the check's result does not depend on the chunk size (the percentiles taken from the
figures kept on disk are those of the figures in memory)."""

from __future__ import annotations

import numpy as np
import pytest

import ehsd
from ehsd.design import robust
from ehsd.design.robust import Tolerances, _drive_chunks, check_robust, sample_drives

DRIVE = ehsd.preset("paper")


@pytest.mark.parametrize("distribution", ["uniform", "normal"])
@pytest.mark.parametrize("chunk", [1, 7, 64, 1000])
def test_the_chunks_are_the_drives_of_one_draw(distribution: str, chunk: int) -> None:
    tol = Tolerances({"T_c": 0.2, "zeta_c": 0.3, "k_Qi": 0.1}, distribution)
    whole = sample_drives(DRIVE, tol, 300, seed=9)
    parts = list(_drive_chunks(DRIVE, tol, 300, 9, chunk))
    assert len(parts) == -(-300 // chunk)
    for name in tol.relative:
        joined = np.concatenate([np.atleast_1d(getattr(p, name)) for p in parts])
        assert np.array_equal(joined, getattr(whole, name)), name
    # and the draw itself is numpy's: each parameter the next 300 values of one generator
    rng = np.random.default_rng(9)
    for name in sorted(tol.relative):
        if distribution == "uniform":
            u = rng.uniform(-1.0, 1.0, 300)
        else:
            u = np.clip(rng.normal(0.0, 1.0 / 3.0, 300), -1.0, 1.0)
        ref = float(getattr(DRIVE, name)) * (1.0 + tol.relative[name] * u)
        assert np.array_equal(getattr(whole, name), ref), name


def test_the_check_does_not_depend_on_the_chunk(monkeypatch: pytest.MonkeyPatch) -> None:
    tol = Tolerances({"T_c": 0.3, "zeta_c": 0.5})
    link = ehsd.RealPD(k=6.0, T=0.04)
    whole = check_robust(DRIVE, link, tol, samples=200, seed=3)
    monkeypatch.setattr(robust, "_CHUNK", 7)
    chunked = check_robust(DRIVE, link, tol, samples=200, seed=3)
    assert chunked.to_dict() == whole.to_dict()
    for name, (counts, edges) in whole.histograms.items():
        assert np.array_equal(chunked.histograms[name][0], counts)
        assert np.array_equal(chunked.histograms[name][1], edges)


def test_the_percentiles_are_numpys_over_the_stable_drives() -> None:
    """Against the figures of the same drives computed in one call, in memory."""
    tol = Tolerances({"T_c": 0.3, "zeta_c": 0.5})
    link = ehsd.RealPD(k=6.0, T=0.04)
    check = check_robust(DRIVE, link, tol, samples=300, seed=5)
    q = ehsd.step_quality(sample_drives(DRIVE, tol, 300, seed=5), link)
    ok = np.asarray(q.stable) & np.asarray(q.settled)
    for name in ("settling_time", "overshoot_percent", "itae"):
        v = np.asarray(q.metric(name), float)[ok]
        v = v[np.isfinite(v)]
        assert check.percentiles[name] == [float(x) for x in np.percentile(v, robust.PERCENTILES)]
    assert check.stable_fraction == float(np.asarray(q.stable).mean())
