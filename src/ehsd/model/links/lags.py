"""Links with a lag: the lead-lag link and the plain lag."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ehsd.model.links.base import Coefficients, DriveScale, Link, LinkRealisation, zero_blocks
from ehsd.model.records import FloatArray, parameter

__all__ = ["Lag", "LeadLag"]


@dataclass(frozen=True, eq=False)
class LeadLag(Link):
    r"""Lead-lag link :math:`W_c(s) = k (T_1 s + 1)/(T_2 s + 1)`.

    Parameters
    ----------
    k
        Gain [-], > 0.
    T_1
        Lead time constant [s], >= 0.
    T_2
        Lag time constant [s], > 0.

    Examples
    --------
    >>> LeadLag(k=2, T_1=0.05, T_2=0.005).polynomials()
    (array([0.1, 2. ]), array([0.005, 1.   ]))
    """

    kind = "lead-lag"
    title = "lead-lag link"
    formula = "W_c = k·(T_1·s + 1)/(T_2·s + 1)"
    k: float | FloatArray = parameter(unit="", label="gain", latex="k", positive=True)
    T_1: float | FloatArray = parameter(unit="s", label="lead time constant", latex="T_{1}")
    T_2: float | FloatArray = parameter(
        unit="s", label="lag time constant", latex="T_{2}", positive=True
    )

    @staticmethod
    def series(p: Any) -> tuple[Coefficients, Coefficients]:
        return [p.k * p.T_1, p.k], [p.T_2, 1.0]

    def realise(self) -> LinkRealisation:
        p = self.flat()
        n = p["k"].size
        A, B, C = zero_blocks(n, 1)
        A[:, 0, 0] = -1.0 / p["T_2"]
        B[:, 0] = 1.0 / p["T_2"]
        C[:, 0] = p["k"] * (1.0 - p["T_1"] / p["T_2"])
        return LinkRealisation(A, B, C, p["k"] * p["T_1"] / p["T_2"], np.zeros(n))

    @classmethod
    def tuning(
        cls, scale: DriveScale, *, realisable: bool = False
    ) -> tuple[dict[str, tuple[float, float]], dict[str, float]]:
        # the lag no shorter than condition (3)'s inertia: a lead-lag is a real device
        bounds = {
            "k": (1e-3, scale.k_max),
            "T_1": (0.0, scale.T_max),
            "T_2": (scale.T_min / 10, scale.T_max),
        }
        return bounds, {}


@dataclass(frozen=True, eq=False)
class Lag(Link):
    r"""Plain lag (first-order inertial link) :math:`W_c(s) = k/(T s + 1)`.

    A gain with a lag: it adds phase lag where a PD link adds lead, so it is the
    correction to compare against; with ``T = 0`` it is the proportional gain ``k``.

    Parameters
    ----------
    k
        Gain [-], > 0.
    T
        Time constant of the lag [s], >= 0.

    Examples
    --------
    >>> Lag(k=2, T=0.01).polynomials()
    (array([2.]), array([0.01, 1.  ]))
    """

    kind = "lag"
    title = "lag link"
    formula = "W_c = k/(T·s + 1)"
    k: float | FloatArray = parameter(unit="", label="gain", latex="k", positive=True)
    T: float | FloatArray = parameter(unit="s", label="lag time constant", latex="T", default=0.0)

    @staticmethod
    def series(p: Any) -> tuple[Coefficients, Coefficients]:
        return [p.k], [p.T, 1.0]

    def structure(self) -> FloatArray:
        return np.broadcast_to(np.asarray(self.T) > 0, self.shape).astype(float)

    def realise(self) -> LinkRealisation:
        p = self.flat()
        n = p["k"].size
        if np.all(p["T"] == 0):
            return LinkRealisation(*zero_blocks(n, 0), p["k"].copy(), np.zeros(n))
        self.one_structure()
        A, B, C = zero_blocks(n, 1)
        A[:, 0, 0] = -1.0 / p["T"]
        B[:, 0] = 1.0 / p["T"]
        C[:, 0] = p["k"]
        return LinkRealisation(A, B, C, np.zeros(n), np.zeros(n))

    def tuned_remark(self, drive: Any) -> str | None:
        if np.all(np.asarray(self.T) < 0.01 * np.asarray(drive.T_min)):
            return "The lag is tuned to T → 0, the proportional link: a lag only costs phase."
        return None

    @classmethod
    def tuning(
        cls, scale: DriveScale, *, realisable: bool = False
    ) -> tuple[dict[str, tuple[float, float]], dict[str, float]]:
        return {"k": (1e-3, scale.k_max), "T": (0.0, scale.T_max)}, {}
