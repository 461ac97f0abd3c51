"""How many of numba's threads a call of the parallel kernels runs on."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numba

__all__ = ["threads"]


@contextlib.contextmanager
def threads(designs: int) -> Iterator[int]:
    """Run the compiled calls inside on at most one thread per design: waking a second
    thread for a single design costs more than the design (measured 1.3 ms on one
    thread, 12 ms on two of a loaded 2-core machine).

    Parameters
    ----------
    designs : int
        The number of designs of the calls.

    Yields
    ------
    int
        The number of threads the calls run on (numba's count is restored after).
    """
    old = numba.get_num_threads()
    use = max(1, min(old, designs))
    numba.set_num_threads(use)
    try:
        yield use
    finally:
        numba.set_num_threads(old)
