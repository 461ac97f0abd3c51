"""The largest value of a link's time up to which a design stays within a tolerance.

The inertia study (condition (3) of the paper: the real PD link's T_in) and its twin, the
sampling study (the digital link's T_s), ask the same question: along a log-spaced grid of
a time, where does the settling time first leave its tolerance around the ideal link's?
:func:`first_exit` finds the first grid point outside and refines the exit by bisection in
the logarithm of the time between it and the point before.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["BISECTION_RTOL", "first_exit"]

#: The bisection stops when the bracket ``[a, b]`` of the exit has ``ln(b/a)`` below this.
BISECTION_RTOL = 1e-4


def first_exit(
    grid: np.ndarray,
    ok: np.ndarray,
    inside: Callable[[float], bool],
    *,
    rtol: float = BISECTION_RTOL,
) -> tuple[float, bool]:
    """The first exit along ``grid`` from where ``ok`` holds, refined by bisection.

    Parameters
    ----------
    grid
        The times, ascending and > 0 [s].
    ok
        Whether each grid point is inside (the same shape as ``grid``).
    inside
        Whether a design at a time between two grid points is inside.
    rtol
        The bracket's relative width where the bisection stops.

    Returns
    -------
    threshold, within_range
        The largest time up to which every point is inside, and whether the exit lies in
        the grid: ``(grid[-1], False)`` if no point leaves, ``(0.0, True)`` if the first
        one is already outside.

    Examples
    --------
    >>> grid = np.geomspace(1e-3, 1.0, 4)
    >>> t, within = first_exit(grid, grid < 0.05, lambda x: x < 0.05)
    >>> round(t, 4), within
    (0.05, True)
    """
    ok = np.asarray(ok, dtype=bool)
    if ok.all():
        return float(grid[-1]), False
    first = int(np.argmax(~ok))
    if first == 0:
        return 0.0, True
    a, b = math.log(grid[first - 1]), math.log(grid[first])
    while b - a > rtol:
        mid = 0.5 * (a + b)
        if inside(math.exp(mid)):
            a = mid
        else:
            b = mid
    return math.exp(a), True
