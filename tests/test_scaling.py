"""Large batches run in bounded memory: the work is chunked, only the figures grow with N."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

import ehsd


@pytest.mark.slow
def test_hundred_thousand_designs_in_bounded_memory() -> None:
    n = 100_000
    rng = np.random.default_rng(7)
    link = ehsd.RealPD(k=rng.uniform(1.0, 6.0, n), T=rng.uniform(0.0, 0.08, n))
    drive = ehsd.preset("paper")
    ehsd.step_quality(drive, ehsd.RealPD(k=6.0, T=0.04))  # compile outside the measurement
    tracemalloc.start()
    q = ehsd.step_quality(drive, link)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert q.shape == (n,)
    assert np.all(q.stable)
    assert np.allclose(q.steady_state, 27.0 / 108.0, rtol=1e-12)
    # inputs and figures are ~200 B per design; chunks of work add a bounded amount
    assert peak < 400 * n + 64 * 2**20, f"peak {peak / 2**20:.0f} MiB"
