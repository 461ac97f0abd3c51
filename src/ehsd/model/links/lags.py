"""Links with a lag: the lead-lag link and the plain lag."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ehsd.model.links.base import Coefficients, DriveScale, Link, TuningBounds
from ehsd.model.links.blocks import LinkRealisation, first_order, zero_blocks
from ehsd.model.records import FloatArray, parameter

__all__ = ["NEGLIGIBLE", "Lag", "LeadLag", "negligible_time"]

#: A tuned time scale below this fraction of the drive's smallest time constant
#: T_min acts on no mode of the loop: the tuner has set it to zero in effect.  (Condition
#: (3) of the paper already calls an inertia of 0.1·T_min negligible; this is ten times
#: stricter.)
NEGLIGIBLE = 0.01


def negligible_time(value: Any, drive: Any) -> bool:
    """Whether a tuned time scale [s] is zero in effect on ``drive``: below
    :data:`NEGLIGIBLE` times the drive's smallest time constant T_min, for every design.

    The time scale of a gain is what it is compared with in the loop: a derivative time
    k_d/k_p, a velocity gain over the gauge's k_v/k_fb, √(k_a/k_fb) for an acceleration
    gain, a lead T_1 itself.

    Examples
    --------
    >>> from ehsd import preset
    >>> negligible_time(3e-9, preset("paper")), negligible_time(0.01, preset("paper"))
    (True, False)
    """
    return bool(np.all(np.asarray(value, dtype=float) < NEGLIGIBLE * np.asarray(drive.T_min)))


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
    k: float | FloatArray = parameter(
        unit="", label="gain", latex="k", positive=True, low=1e-6, high=1e6
    )
    T_1: float | FloatArray = parameter(
        unit="s", label="lead time constant", latex="T_{1}", low=1e-6, high=100.0
    )
    T_2: float | FloatArray = parameter(
        unit="s", label="lag time constant", latex="T_{2}", positive=True, low=1e-6, high=100.0
    )

    @staticmethod
    def series(p: Any) -> tuple[Coefficients, Coefficients]:
        return [p.k * p.T_1, p.k], [p.T_2, 1.0]

    def realise(self) -> LinkRealisation:
        p = self.flat()
        n = p["k"].size
        A, B, C = first_order(n, p["T_2"], 1.0 / p["T_2"], p["k"] * (1.0 - p["T_1"] / p["T_2"]))
        return LinkRealisation(A, B, C, p["k"] * p["T_1"] / p["T_2"], np.zeros(n))

    def tuned_remark(self, drive: Any) -> str | None:
        if negligible_time(self.T_1, drive):
            return (
                f"The lead-lag is tuned to T_1 → 0 (T_1 = {float(np.max(self.T_1)):.2g} s, "
                "below 1 % of the drive's smallest time constant): it is the pure lag "
                "k/(T_2·s + 1), without lead."
            )
        return None

    @classmethod
    def tuning(cls, scale: DriveScale, *, realisable: bool = False) -> TuningBounds:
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
    k: float | FloatArray = parameter(
        unit="", label="gain", latex="k", positive=True, low=1e-6, high=1e6
    )
    T: float | FloatArray = parameter(
        unit="s", label="lag time constant", latex="T", low=1e-6, high=100.0, default=0.0
    )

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
        A, B, C = first_order(n, p["T"], 1.0 / p["T"], p["k"])
        return LinkRealisation(A, B, C, np.zeros(n), np.zeros(n))

    def tuned_remark(self, drive: Any) -> str | None:
        if negligible_time(self.T, drive):
            return "The lag is tuned to T → 0, the proportional link: a lag only costs phase."
        return None

    @classmethod
    def tuning(cls, scale: DriveScale, *, realisable: bool = False) -> TuningBounds:
        return {"k": (1e-3, scale.k_max), "T": (0.0, scale.T_max)}, {}
