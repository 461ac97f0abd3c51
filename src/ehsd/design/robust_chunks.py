"""A chunk of the Monte Carlo check of :func:`ehsd.check_robust`: what the reductions in
process (:mod:`ehsd.design.robust`) and on a cluster (:mod:`ehsd.design.robust_cluster`)
share.

A check is cut into chunks of drives; each chunk gives its :class:`ChunkFigures` (counts,
and each figure's values), computed by the check's :meth:`ChunkedCheck.figures` wherever
it runs, and the reductions put the chunks together into the same counts, percentiles
and histograms (:func:`histogram_range`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

__all__ = ["ChunkFigures", "ChunkedCheck", "histogram_range"]


@dataclass(frozen=True, eq=False)
class ChunkFigures:
    """One chunk's share of a check: its counts (the drives that count, the violations of
    each constraint and the events: :attr:`ChunkedCheck.counts`), and each figure's
    finite values over the drives that count, in the order of the drives."""

    size: int
    stable: int
    violating: dict[str, int]
    values: dict[str, np.ndarray]


class ChunkedCheck(Protocol):
    """A check cut into chunks of drives: what a reduction needs of it."""

    @property
    def samples(self) -> int:
        """The drives of the check."""

    @property
    def names(self) -> tuple[str, ...]:
        """The figures summarised."""

    @property
    def counts(self) -> tuple[str, ...]:
        """The keys of :attr:`ChunkFigures.violating`."""

    def figures(self, start: int, stop: int) -> ChunkFigures:
        """The figures of drives ``start`` to ``stop - 1`` of the check's draw."""


def histogram_range(least: float, greatest: float, bins: int) -> tuple[float, float]:
    """The range of a figure's histogram: its least and greatest value, or, when they are
    too close for ``bins`` bins of float64 width (values a few ulps apart, as a peak
    current held at its limit), the least alone (one bin around it, as
    :func:`numpy.histogram` makes for equal values).

    >>> histogram_range(1.0, 2.0, 40), histogram_range(1.0, 1.0 + 2**-52, 40)
    ((1.0, 2.0), (1.0, 1.0))
    """
    edges = np.linspace(least, greatest, bins + 1)
    if np.any(edges[:-1] >= edges[1:]):
        return least, least
    return least, greatest
