"""The uncorrected drive: no correcting link."""

from __future__ import annotations

from dataclasses import dataclass

from ehsd.model.links.base import Link

__all__ = ["NoLink"]


@dataclass(frozen=True, eq=False)
class NoLink(Link):
    r"""No correction, :math:`W_c(s) = 1` (the uncorrected drive).

    Examples
    --------
    >>> NoLink().polynomials()
    (array([1.]), array([1.]))
    """

    kind = "none"
    title = "no correcting link"
    formula = "W_c = 1"
