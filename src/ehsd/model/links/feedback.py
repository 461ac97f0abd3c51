"""Corrections by an additional feedback from the piston's motion into the electronic block.

Both carry a proportional series gain ``W_c = k``: the feedback lets the gain rise without
the oscillation it would bring.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ehsd.model.links.base import SERIES_GAIN, Coefficients, DriveScale, Link, TuningBounds
from ehsd.model.links.blocks import FeedbackBlock, first_order, zero_blocks
from ehsd.model.links.lags import negligible_time
from ehsd.model.records import FloatArray, parameter

__all__ = ["AccelerationFeedback", "AccelerationFeedbackCurrent", "VelocityFeedback"]


class _FeedbackLink(Link):
    """A correction by additional feedback, with a proportional series gain ``W_c = k``."""

    entry = "feedback"

    @staticmethod
    def series(p: Any) -> tuple[Coefficients, Coefficients]:
        return [p.k], [1.0]


@dataclass(frozen=True, eq=False)
class AccelerationFeedback(_FeedbackLink):
    r"""Negative feedback of the piston's acceleration, through a real differentiating
    link, into the electronic block's input: :math:`u_f = k_a s^2/(T_a s + 1)\,y`.

    The paper names it the one additional feedback that lowers the oscillation without
    reacting to the steady speed (it vanishes at constant velocity).

    Parameters
    ----------
    k_a
        Gain [V·s²/m], >= 0.
    T_a
        Time constant of the real differentiating link [s], > 0.
    k
        Proportional series gain [-], > 0 (1: the drive as it is).

    Examples
    --------
    >>> from ehsd import preset
    >>> AccelerationFeedback(k_a=0.5, T_a=0.002).feedback_polynomials(preset("paper"))
    (array([0.5, 0. , 0. ]), array([0.002, 1.   ]))
    """

    kind = "acceleration-fb"
    title = "acceleration feedback"
    formula = "u_f = k_a·s²/(T_a·s + 1)·y, W_c = k"
    k_a: float | FloatArray = parameter(
        unit="V*s^2/m", label="acceleration feedback gain", latex="k_{a}", low=1e-9, high=1e9
    )
    T_a: float | FloatArray = parameter(
        unit="s",
        label="differentiator time constant",
        latex="T_{a}",
        positive=True,
        low=1e-6,
        high=100.0,
    )
    k: float | FloatArray = parameter(**SERIES_GAIN)

    @staticmethod
    def feedback(p: Any, d: Any) -> tuple[Coefficients, Coefficients] | None:
        return [p.k_a, 0.0, 0.0], [p.T_a, 1.0]

    def inert(self, drive: Any) -> bool:
        # zero in effect: its time scale √(k_a/k_fb) is negligible on the drive
        k_a = np.asarray(self.k_a, dtype=float)
        return bool(negligible_time(np.sqrt(np.maximum(k_a, 0.0) / np.asarray(drive.k_fb)), drive))

    def tuned_remark(self, drive: Any) -> str | None:
        k_a = np.asarray(self.k_a, dtype=float)
        if self.inert(drive):
            value = (
                "k_a = 0" if np.all(k_a == 0.0) else f"k_a = {float(np.max(k_a)):.2g} V·s²/m ≈ 0"
            )
            return (
                f"The {self.title} is tuned to zero ({value}): under these "
                "constraints it does not pay on this drive."
            )
        return None

    def feedback_block(self, drive: dict[str, FloatArray] | None = None) -> FeedbackBlock:
        p = self.flat()
        n = p["k_a"].size
        A, B, C = first_order(n, p["T_a"], p["k_a"] / p["T_a"], 1.0)
        return FeedbackBlock("acceleration", A, B, C, np.zeros(n), self.point)

    @classmethod
    def tuning(cls, scale: DriveScale, *, realisable: bool = False) -> TuningBounds:
        bounds = {
            "k": (0.1, 2 * scale.k_max),
            "k_a": (0.0, scale.k_fb * scale.T_max**2),
            "T_a": (scale.T_min, 1.0),
        }
        return bounds, {}


@dataclass(frozen=True, eq=False)
class AccelerationFeedbackCurrent(AccelerationFeedback):
    r"""The acceleration feedback of :class:`AccelerationFeedback` injected after the
    control winding, as with a current amplifier: the amplifier sees
    :math:`i - k_{eb}\,u_f`, :math:`u_f = k_a s^2/(T_a s + 1)\,y` [V], so the
    feedback does not pass the winding's lag :math:`1/(T_{cw}s+1)` (nor the series gain).

    Parameters
    ----------
    k_a, T_a, k
        As for :class:`AccelerationFeedback`.
    """

    kind = "acceleration-fb-current"
    title = "acceleration feedback after the winding"
    formula = "i_a = i - k_eb·k_a·s²/(T_a·s + 1)·y, W_c = k"
    point = "current"
    nonlinear = False  # the nonlinear drive injects feedback at the electronic block only


@dataclass(frozen=True, eq=False)
class VelocityFeedback(_FeedbackLink):
    r"""Negative feedback of the piston's velocity into the electronic block's input,
    :math:`u_f = k_v s/(T_v s + 1)\,y` (``T_v = 0``: an ideal velocity gauge).

    For comparison: it reacts to the steady speed, so a ramp is followed with an error
    that grows with :math:`k_v` (see :func:`ehsd.following_error`).

    Parameters
    ----------
    k_v
        Gain [V·s/m], >= 0.
    T_v
        Filter time constant [s], >= 0.
    k
        Proportional series gain [-], > 0 (1: the drive as it is).

    Examples
    --------
    >>> from ehsd import preset
    >>> VelocityFeedback(k_v=2.0).feedback_polynomials(preset("paper"))
    (array([2., 0.]), array([0., 1.]))
    """

    kind = "velocity-fb"
    title = "velocity feedback"
    formula = "u_f = k_v·s/(T_v·s + 1)·y, W_c = k"
    inertia = "T_v"
    k_v: float | FloatArray = parameter(
        unit="V*s/m", label="velocity feedback gain", latex="k_{v}", low=1e-9, high=1e9
    )
    T_v: float | FloatArray = parameter(
        unit="s",
        label="gauge filter time constant",
        latex="T_{v}",
        low=1e-6,
        high=100.0,
        default=0.0,
    )
    k: float | FloatArray = parameter(**SERIES_GAIN)

    @staticmethod
    def feedback(p: Any, d: Any) -> tuple[Coefficients, Coefficients] | None:
        return [p.k_v, 0.0], [p.T_v, 1.0]

    def inert(self, drive: Any) -> bool:
        # zero in effect: its time scale k_v/k_fb is negligible on the drive
        k_v = np.asarray(self.k_v, dtype=float)
        return bool(negligible_time(k_v / np.asarray(drive.k_fb), drive))

    def tuned_remark(self, drive: Any) -> str | None:
        k_v = np.asarray(self.k_v, dtype=float)
        if self.inert(drive):
            value = "k_v = 0" if np.all(k_v == 0.0) else f"k_v = {float(np.max(k_v)):.2g} V·s/m ≈ 0"
            return (
                f"The velocity feedback is tuned to zero ({value}): only its series gain k "
                "acts, the proportional link; under these constraints it does not pay on "
                "this drive."
            )
        return None

    def structure(self) -> FloatArray:
        return np.broadcast_to(np.asarray(self.T_v) > 0, self.shape).astype(float)

    def feedback_block(self, drive: dict[str, FloatArray] | None = None) -> FeedbackBlock:
        p = self.flat()
        n = p["k_v"].size
        if np.all(p["T_v"] == 0):
            return FeedbackBlock("velocity", *zero_blocks(n, 0), p["k_v"].copy())
        self.one_structure()
        A, B, C = first_order(n, p["T_v"], p["k_v"] / p["T_v"], 1.0)
        return FeedbackBlock("velocity", A, B, C, np.zeros(n))

    @classmethod
    def tuning(cls, scale: DriveScale, *, realisable: bool = False) -> TuningBounds:
        return {"k": (0.1, 2 * scale.k_max), "k_v": (0.0, scale.k_fb * scale.T_max)}, {"T_v": 0.0}
