"""The state-space blocks of a link's realisation (its series part, its feedback).

A series link realises as :class:`LinkRealisation`, an additional feedback as
:class:`FeedbackBlock`, each for a flat batch of designs of one structure;
:func:`zero_blocks` and :func:`first_order` give the arrays to fill in.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ehsd.model.records import FloatArray

__all__ = ["FeedbackBlock", "LinkRealisation", "first_order", "zero_blocks"]


class LinkRealisation(NamedTuple):
    """State-space realisation of a flat batch of links with one structure.

    Shapes: ``A`` (N, m, m), ``B`` (N, m), ``C`` (N, m), ``D`` (N,), ``E`` (N,).
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    E: FloatArray


class FeedbackBlock(NamedTuple):
    """Additional feedback from a measured signal of the drive into the loop:
    ``z' = A z + B s``, ``u_f = C z + D s`` with ``s`` the named signal (``"velocity"``
    [m/s], ``"acceleration"`` [m/s²] or ``"pressure"``, the load pressure p_L [Pa]),
    joining the loop at ``point`` (:data:`ehsd.model.links.base.Point`).

    Shapes: ``A`` (N, m, m), ``B`` (N, m), ``C`` (N, m), ``D`` (N,).
    """

    signal: str
    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    point: str = "input"


def zero_blocks(n: int, m: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Zero ``A`` (n, m, m), ``B`` (n, m), ``C`` (n, m) of a realisation, to fill in."""
    return np.zeros((n, m, m)), np.zeros((n, m)), np.zeros((n, m))


def first_order(
    n: int, tau: FloatArray, b: FloatArray | float, c: FloatArray | float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""The blocks of one first-order state for a flat batch of ``n`` designs:
    :math:`z' = -z/\tau + b\,u`, output :math:`c\,z` (``A``, ``B``, ``C`` of
    :func:`zero_blocks` with one state)."""
    A, B, C = zero_blocks(n, 1)
    A[:, 0, 0] = -1.0 / tau
    B[:, 0] = b
    C[:, 0] = c
    return A, B, C
