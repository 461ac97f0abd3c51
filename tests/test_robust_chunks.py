"""check_robust in chunks: the drives drawn a chunk at a time are sample_drives' drives,
and the check's result does not depend on the chunk size (the percentiles taken from the
figures kept on disk are those of the figures in memory)."""

from __future__ import annotations

import zlib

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
    # and the draw itself is numpy's: each parameter's values of a block of 8192 drives
    # from a generator seeded by (seed, crc32 of its name, the block's number)
    for name in sorted(tol.relative):
        ss = np.random.SeedSequence(9, spawn_key=(zlib.crc32(name.encode()), 0))
        rng = np.random.default_rng(ss)
        if distribution == "uniform":
            u = rng.uniform(-1.0, 1.0, 300)
        else:
            u = np.clip(rng.normal(0.0, 1.0 / 3.0, 300), -1.0, 1.0)
        ref = float(getattr(DRIVE, name)) * (1.0 + tol.relative[name] * u)
        assert np.array_equal(getattr(whole, name), ref), name


@pytest.mark.parametrize("distribution", ["uniform", "normal"])
def test_a_draw_is_the_start_of_a_larger_one_across_blocks(distribution: str) -> None:
    """Drives across block boundaries: any range of the draw is the same drives as in the
    whole draw (what a chunk on a worker draws), and the blocks after the first come
    from their own generators (block 1 is not block 0's continuation)."""
    tol = Tolerances({"T_c": 0.2, "k_Qi": 0.1}, distribution)
    n = 2 * robust.BLOCK + 123
    whole = sample_drives(DRIVE, tol, n, seed=4)
    small = sample_drives(DRIVE, tol, 1000, seed=4)
    assert np.array_equal(whole.T_c[:1000], small.T_c)
    for start, stop in [(0, 1), (8000, 8500), (robust.BLOCK, n), (5, n - 5)]:
        part = robust._drives_between(DRIVE, tol, 4, start, stop)
        assert np.array_equal(part.T_c, whole.T_c[start:stop])
        assert np.array_equal(part.k_Qi, whole.k_Qi[start:stop])
    rng = np.random.default_rng(np.random.SeedSequence(4, spawn_key=(zlib.crc32(b"T_c"), 1)))
    u = rng.uniform(-1, 1, 10) if distribution == "uniform" else None
    if u is not None:
        b1 = whole.T_c[robust.BLOCK : robust.BLOCK + 10]
        assert np.array_equal(b1, DRIVE.T_c * (1.0 + 0.2 * u))
    # adding a toleranced parameter leaves the others' draws as they were
    more = Tolerances({"T_c": 0.2, "k_Qi": 0.1, "zeta_c": 0.3}, distribution)
    assert np.array_equal(sample_drives(DRIVE, more, n, seed=4).T_c, whole.T_c)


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
