"""The paper's proportional-differentiating links: ideal, eq. (1), and real, eq. (2)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ehsd.model.links.base import Coefficients, DriveScale, Link, TuningBounds
from ehsd.model.links.blocks import LinkRealisation, first_order, zero_blocks
from ehsd.model.records import FloatArray, parameter

__all__ = ["IdealPD", "RealPD"]


def _pd_bounds(scale: DriveScale) -> dict[str, tuple[float, float]]:
    """k up to its stability limit at T = 0, T up to the largest limit T*(k)."""
    return {"k": (1e-3, scale.k_max), "T": (0.0, scale.T_max)}


@dataclass(frozen=True, eq=False)
class IdealPD(Link):
    r"""Ideal proportional-differentiating link, eq. (1): :math:`W_c(s) = T s + k`.

    Parameters
    ----------
    k
        Transfer coefficient [-], >= 0.
    T
        Time constant [s], >= 0.

    Examples
    --------
    >>> IdealPD(k=6, T=0.04).polynomials()[0]
    array([0.04, 6.  ])
    """

    kind = "ideal-pd"
    title = "ideal PD link"
    formula = "W_c = T·s + k"
    k: float | FloatArray = parameter(unit="", label="coefficient", latex="k", low=1e-6, high=1e6)
    T: float | FloatArray = parameter(
        unit="s", label="time constant", latex="T", low=1e-6, high=100.0, default=0.0
    )

    @staticmethod
    def series(p: Any) -> tuple[Coefficients, Coefficients]:
        return [p.T, p.k], [1.0]

    def realise(self) -> LinkRealisation:
        p = self.flat()
        n = p["k"].size
        return LinkRealisation(*zero_blocks(n, 0), p["k"], p["T"])

    def idealised(self) -> bool:
        return True

    def pd_point(self) -> dict[str, float] | None:
        return {"k": float(self.k), "T": float(self.T), "T_in": 0.0}

    @classmethod
    def tuning(cls, scale: DriveScale, *, realisable: bool = False) -> TuningBounds:
        return _pd_bounds(scale), {}


@dataclass(frozen=True, eq=False)
class RealPD(Link):
    r"""Real proportional-differentiating link, eq. (2): :math:`W_c = (Ts+k)/(T_{in}s+1)`.

    With ``T_in = 0`` it is the ideal PD link of eq. (1).

    Parameters
    ----------
    k
        Transfer coefficient [-], >= 0.
    T
        Time constant [s], >= 0.
    T_in
        Time constant of the link's inertia [s], >= 0.

    Examples
    --------
    >>> num, den = RealPD(k=6, T=0.04, T_in=1e-4).polynomials()
    >>> num, den
    (array([0.04, 6.  ]), array([1.e-04, 1.e+00]))
    """

    kind = "real-pd"
    title = "real PD link"
    formula = "W_c = (T·s + k)/(T_in·s + 1)"
    inertia = "T_in"
    k: float | FloatArray = parameter(unit="", label="coefficient", latex="k", low=1e-6, high=1e6)
    T: float | FloatArray = parameter(
        unit="s", label="time constant", latex="T", low=1e-6, high=100.0, default=0.0
    )
    T_in: float | FloatArray = parameter(
        unit="s", label="inertia", latex="T_{in}", low=1e-6, high=100.0, default=0.0
    )

    @staticmethod
    def series(p: Any) -> tuple[Coefficients, Coefficients]:
        return [p.T, p.k], [p.T_in, 1.0]

    def structure(self) -> FloatArray:
        return np.broadcast_to(np.asarray(self.T_in) > 0, self.shape).astype(float)

    def realise(self) -> LinkRealisation:
        p = self.flat()
        n = p["k"].size
        if np.all(p["T_in"] == 0):
            return LinkRealisation(*zero_blocks(n, 0), p["k"], p["T"])
        self.one_structure()
        A, B, C = first_order(n, p["T_in"], 1.0 / p["T_in"], p["k"] - p["T"] / p["T_in"])
        return LinkRealisation(A, B, C, p["T"] / p["T_in"], np.zeros(n))

    def idealised(self) -> bool:
        return bool(np.all(np.asarray(self.T_in) == 0.0))

    def pd_point(self) -> dict[str, float] | None:
        return {"k": float(self.k), "T": float(self.T), "T_in": float(self.T_in)}

    @classmethod
    def tuning(cls, scale: DriveScale, *, realisable: bool = False) -> TuningBounds:
        # realisable: the inertia of condition (3), an order of magnitude below T_min
        return _pd_bounds(scale), {"T_in": scale.T_min / 10 if realisable else 0.0}
