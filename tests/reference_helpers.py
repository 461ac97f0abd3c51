"""Independent references shared by the tests and the benchmarks.

:func:`reference_reversals` is a brute-force transcription of the documented velocity
reversal count (module :mod:`ehsd.compute.quality`), applied to samples of a response;
:func:`same_robust_check` asserts that two robustness checks are equal bit for bit.  The
benchmarks import this module with the ``tests`` directory on ``sys.path``.
"""

from __future__ import annotations

import numpy as np

import ehsd


def reference_reversals(y: np.ndarray, tol: float) -> int:
    """The documented reversal count on the samples of y/y_ss: turning points with
    hysteresis ``tol``, the limit 1 closing the count.

    Parameters
    ----------
    y
        Samples of the response divided by its steady state.
    tol
        The hysteresis, in units of the steady state.

    Returns
    -------
    int
        The number of velocity reversals.
    """
    direction, extreme, lo, hi, count = 0, y[0], y[0], y[0], 0
    for v in y[1:]:
        if direction == 0:
            lo, hi = min(lo, v), max(hi, v)
            if v - lo > tol:
                direction, extreme = 1, v
            elif hi - v > tol:
                direction, extreme = -1, v
        elif direction > 0:
            if v >= extreme:
                extreme = v
            elif extreme - v > tol:
                count, direction, extreme = count + 1, -1, v
        elif v <= extreme:
            extreme = v
        elif v - extreme > tol:
            count, direction, extreme = count + 1, 1, v
    if (direction > 0 and extreme - 1 > tol) or (direction < 0 and 1 - extreme > tol):
        count += 1
    return count


def same_robust_check(a: ehsd.RobustCheck, b: ehsd.RobustCheck) -> None:
    """Assert two :class:`ehsd.RobustCheck` equal bit for bit: the JSON form, every
    percentile, every histogram."""
    assert a.to_dict() == b.to_dict()
    assert a.percentiles.keys() == b.percentiles.keys()
    for name, values in a.percentiles.items():
        assert np.array_equal(values, b.percentiles[name], equal_nan=True), name
    assert a.histograms.keys() == b.histograms.keys()
    for name, (counts, edges) in a.histograms.items():
        assert np.array_equal(counts, b.histograms[name][0]), name
        assert np.array_equal(edges, b.histograms[name][1]), name
