r"""The hydromechanical corrections of the paper's list, beside the electronic links.

The paper names four ways to correct an EHSD with throttle regulation by the hydraulics
itself before it chooses an electronic link: a constant leakage between the cylinder's
cavities, a leakage that acts only in transients, an additional feedback through the
elasticity of the cylinder's support, and feedbacks of the derivatives of pressure; a damper
on the valve's spool is the fifth classic device.  Each is a kind here, with a proportional
series gain ``W_c = k`` (what a correction buys is a higher gain without the oscillation).

They act on the load pressure :math:`p_L`, so they need the cylinder's hydraulics behind
:math:`T_c` and :math:`\zeta_c` (:meth:`ehsd.DriveParameters.hydraulics`, Merritt's
symmetric cylinder without viscous friction):

.. math:: Q = F\dot y + C_h\dot p_L + K_{ce}p_L + Q_{corr},\qquad F p_L = m\ddot y + F_L,

with :math:`C_h = T_c^2F^2/m` and :math:`K_{ce} = 2\zeta_cT_cF^2/m`.  In the state space of
:mod:`ehsd.model.scheme` the load pressure is :math:`p_L = (m/(F T_c))\,v_d` exactly (the
state :math:`v_d = T_c\dot v` without load force), and in the step response
:math:`p_L = (m/F)s^2y`.

References: H. E. Merritt, *Hydraulic Control Systems* (Wiley, 1967), ch. 5–6 (the
cylinder's equations, the bypass leak, pressure feedback); the paper's section 2 (the list
of corrections).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ehsd.model.links.base import SERIES_GAIN, Coefficients, DriveScale, Link, TuningBounds
from ehsd.model.links.blocks import FeedbackBlock, first_order, zero_blocks
from ehsd.model.records import FloatArray, parameter

__all__ = [
    "BypassLeakage",
    "DynamicLeakage",
    "ElasticSupport",
    "PressureFeedback",
    "SpoolDamper",
]


class _Hydraulic(Link):
    """A correction with a proportional series gain ``W_c = k``."""

    nonlinear = False  # the nonlinear drive has no model of these devices yet
    hydraulic = True

    def effect(self, drive: Any) -> FloatArray:
        """The size of the correction against what the drive has without it (the added
        leakage over K_ce, the support's compliance over the oil's, the added damping
        ratio): below 1e-3 it does nothing."""
        raise NotImplementedError

    def inert(self, drive: Any) -> bool:
        return bool(np.all(np.asarray(self.effect(drive)) < 1e-3))

    def tuned_remark(self, drive: Any) -> str | None:
        if self.inert(drive):
            return (
                f"The {self.title} is tuned to nothing: under these constraints it does not "
                "pay on this drive (only its series gain k acts)."
            )
        return None

    @staticmethod
    def series(p: Any) -> tuple[Coefficients, Coefficients]:
        return [p.k], [1.0]


class _PressureDerivative(_Hydraulic):
    r"""A device whose law is the load pressure's derivative through a first-order lag,
    :math:`g\,\tau s/(\tau s + 1)\,p_L`, at :attr:`point`: with :math:`p_L = (m/F)s^2y`,
    :math:`N_f/D_f = g\tau(m/F)s^3/(\tau s + 1)`."""

    entry = "feedback"
    hydromechanical = True
    #: The names of its gain ``g`` and its time constant ``tau``.
    law: ClassVar[tuple[str, str]]

    @classmethod
    def feedback(cls, p: Any, d: Any) -> tuple[Coefficients, Coefficients] | None:
        gain, time = cls.law
        g, tau = getattr(p, gain), getattr(p, time)
        return [g * tau * d.m / d.F, 0.0, 0.0, 0.0], [tau, 1.0]

    def feedback_block(self, drive: dict[str, FloatArray] | None = None) -> FeedbackBlock:
        return _pressure_high_pass(self.flat(), *self.law, self.point)


def _hydraulics(scale: DriveScale) -> tuple[float, float, float]:
    """``K_ce``, ``C_h`` and ``m`` of the scale's drive (which has a mass)."""
    drive = scale.drive
    K_ce, C_h = drive.hydraulics()
    return float(K_ce), float(C_h), float(drive.m)


def _k_bounds(scale: DriveScale) -> tuple[float, float]:
    # a damping correction lets the gain rise well past the uncorrected PD's limit
    return 0.1, 10.0 * scale.k_max


@dataclass(frozen=True, eq=False)
class BypassLeakage(_Hydraulic):
    r"""A constant laminar leak between the cylinder's cavities,
    :math:`Q_b = C_b\,p_L`: it adds to :math:`K_{ce}`, so

    .. math:: \zeta_c' = \zeta_c + \frac{C_b\,m}{2T_cF^2},\qquad T_c' = T_c.

    It damps without any device, and costs static stiffness: against a load force the
    leak must be fed, :math:`S = F^2 D_{EHSD}\,k/(K_{ce} + C_b)` ("constant leakage
    reduces the following accuracy").

    Parameters
    ----------
    C_b
        Leakage coefficient [m³/(s·Pa)], >= 0.
    k
        Proportional series gain [-], > 0.
    """

    kind = "bypass-leakage"
    title = "bypass leakage"
    formula = "Q_b = C_b·p_L, W_c = k"
    entry = "drive"
    hydromechanical = True
    C_b: float | FloatArray = parameter(
        unit="m^3/(s*Pa)", label="bypass leakage coefficient", latex="C_{b}", low=1e-16, high=1e-6
    )
    k: float | FloatArray = parameter(**SERIES_GAIN)

    @staticmethod
    def drive_change(d: Any, p: Any) -> dict[str, Any]:
        return {"zeta_c": d.zeta_c + p.C_b * d.m / (2 * d.T_c * d.F**2)}

    def effect(self, drive: Any) -> FloatArray:
        return np.asarray(self.C_b / drive.hydraulics()[0])

    @classmethod
    def tuning(cls, scale: DriveScale, *, realisable: bool = False) -> TuningBounds:
        K_ce, _, _ = _hydraulics(scale)
        return {"k": _k_bounds(scale), "C_b": (0.0, 10.0 * K_ce)}, {}


@dataclass(frozen=True, eq=False)
class DynamicLeakage(_PressureDerivative):
    r"""A leak that acts only in transients (the device the paper recommends among the
    hydraulic ones): the flow :math:`Q_d = K_d\,T_d s/(T_d s + 1)\,p_L` passes between
    the cavities while :math:`p_L` changes and stops in the steady state.

    With :math:`p_L = (m/F)s^2y` it is a feedback from the displacement into the
    cylinder's flow, :math:`N_f/D_f = K_d T_d (m/F) s^3/(T_d s + 1)` [m³/(s·m)]; it leaves
    the static stiffness as it is.

    Parameters
    ----------
    K_d
        Leakage coefficient of the transient leak [m³/(s·Pa)], >= 0.
    T_d
        Time constant of the leak's high-pass (the accumulator behind its orifice) [s], > 0.
    k
        Proportional series gain [-], > 0.
    """

    kind = "dynamic-leakage"
    title = "dynamic leakage"
    formula = "Q_d = K_d·T_d·s/(T_d·s + 1)·p_L, W_c = k"
    point = "flow"
    law = ("K_d", "T_d")
    K_d: float | FloatArray = parameter(
        unit="m^3/(s*Pa)",
        label="dynamic leakage coefficient",
        latex="K_{d}",
        low=1e-16,
        high=1e-6,
    )
    T_d: float | FloatArray = parameter(
        unit="s",
        label="time constant of the dynamic leak",
        latex="T_{d}",
        positive=True,
        low=1e-6,
        high=100.0,
    )
    k: float | FloatArray = parameter(**SERIES_GAIN)

    def effect(self, drive: Any) -> FloatArray:
        return np.asarray(self.K_d / drive.hydraulics()[0])

    @classmethod
    def tuning(cls, scale: DriveScale, *, realisable: bool = False) -> TuningBounds:
        K_ce, _, _ = _hydraulics(scale)
        return {"k": _k_bounds(scale), "K_d": (0.0, 20.0 * K_ce), "T_d": (scale.T_min, 0.1)}, {}


@dataclass(frozen=True, eq=False)
class ElasticSupport(_Hydraulic):
    r"""The cylinder's body on a support of stiffness :math:`k_s`; the gauge on the body
    measures the piston against it, so the body's deflection :math:`F p_L/k_s` enters the
    measured position: an additional feedback of the load pressure "using the elasticity of
    the support".

    The deflection also adds the compliance :math:`F^2/k_s` to the oil's :math:`C_h`:

    .. math:: T_c'^2 = T_c^2 + m/k_s,\qquad \zeta_c' = \zeta_c T_c/T_c',\qquad
              u_f = k_{fb}\frac{F}{k_s}p_L = k_{fb}\frac{m}{k_s}s^2y,

    and the support yields under a load force: :math:`1/S = 1/S_0 + 1/k_s`.

    Parameters
    ----------
    k_s
        Stiffness of the support [N/m], > 0.
    k
        Proportional series gain [-], > 0.
    """

    kind = "elastic-support"
    title = "elastic support"
    formula = "y_m = y + F·p_L/k_s, W_c = k"
    entry = "feedback"
    hydromechanical = True
    k_s: float | FloatArray = parameter(
        unit="N/m",
        label="stiffness of the cylinder's support",
        latex="k_{s}",
        positive=True,
        low=1e2,
        high=1e12,
    )
    k: float | FloatArray = parameter(**SERIES_GAIN)

    @staticmethod
    def drive_change(d: Any, p: Any) -> dict[str, Any]:
        T_c = (d.T_c**2 + d.m / p.k_s) ** 0.5
        return {"T_c": T_c, "zeta_c": d.zeta_c * d.T_c / T_c}

    @staticmethod
    def feedback(p: Any, d: Any) -> tuple[Coefficients, Coefficients] | None:
        return [d.k_fb * d.m / p.k_s, 0.0, 0.0], [1.0]

    def feedback_block(self, drive: dict[str, FloatArray] | None = None) -> FeedbackBlock:
        if drive is None:
            raise ValueError("the elastic support's feedback needs the drive (k_fb, F)")
        k_s = self.flat()["k_s"]
        n = max(k_s.size, drive["F"].size)
        gain = np.broadcast_to(drive["k_fb"] * drive["F"] / k_s, (n,)).copy()
        return FeedbackBlock("pressure", *zero_blocks(n, 0), gain, "input")

    def effect(self, drive: Any) -> FloatArray:
        # the support's compliance F²/k_s over the oil's C_h
        return np.asarray(drive.F**2 / self.k_s / drive.hydraulics()[1])

    @classmethod
    def tuning(cls, scale: DriveScale, *, realisable: bool = False) -> TuningBounds:
        drive = scale.drive
        stiff = float(drive.m / drive.T_c**2)  # a support that doubles T_c²
        return {"k": _k_bounds(scale), "k_s": (0.05 * stiff, 100.0 * stiff)}, {}


@dataclass(frozen=True, eq=False)
class SpoolDamper(_Hydraulic):
    r"""A damper on the valve's spool.  The spool is a mass on its centring springs,
    :math:`T_{2a}^2 s^2 + T_{1a}s + 1`; the damper's moving parts add the fraction
    :math:`\mu_d` of the spool's mass and its dashpot the damping ratio :math:`\zeta_d`:

    .. math:: T_{2a}' = T_{2a}\sqrt{1 + \mu_d},\qquad T_{1a}' = T_{1a} + 2\zeta_dT_{2a}'.

    It damps the valve (not the cylinder) at the cost of the valve's bandwidth: both raise
    the valve's lag.

    Parameters
    ----------
    zeta_d
        Damping ratio the dashpot adds [-], >= 0.
    mu_d
        Mass of the damper's moving parts over the spool's [-], >= 0 (held at 0.1 when
        tuned).
    k
        Proportional series gain [-], > 0.
    """

    kind = "spool-damper"
    title = "spool damper"
    formula = "T_1a' = T_1a + 2·zeta_d·T_2a', T_2a' = T_2a·sqrt(1 + mu_d), W_c = k"
    entry = "drive"
    zeta_d: float | FloatArray = parameter(
        unit="", label="damping ratio added to the spool", latex=r"\zeta_{d}", low=1e-9, high=100.0
    )
    mu_d: float | FloatArray = parameter(
        unit="",
        label="mass ratio of the damper",
        latex=r"\mu_{d}",
        low=1e-9,
        high=10.0,
        default=0.1,
    )
    k: float | FloatArray = parameter(**SERIES_GAIN)

    @staticmethod
    def drive_change(d: Any, p: Any) -> dict[str, Any]:
        T_2a = d.T_2a * (1 + p.mu_d) ** 0.5
        return {"T_2a": T_2a, "T_1a": d.T_1a + 2 * p.zeta_d * T_2a}

    def effect(self, drive: Any) -> FloatArray:
        # its moving parts slow the valve even without damping
        return np.asarray(self.zeta_d + self.mu_d)

    @classmethod
    def tuning(cls, scale: DriveScale, *, realisable: bool = False) -> TuningBounds:
        return {"k": _k_bounds(scale), "zeta_d": (0.0, 3.0)}, {"mu_d": 0.1}


@dataclass(frozen=True, eq=False)
class PressureFeedback(_PressureDerivative):
    r"""Feedback of the derivative of the load pressure into the electronic block's input,
    :math:`u_f = k_p\,T_p s/(T_p s + 1)\,p_L` (a pressure transducer and a real
    differentiating link): it damps the hydraulic resonance and vanishes in the steady
    state, so it leaves the stiffness and the steady speed as they are.

    With :math:`p_L = (m/F)s^2y`: :math:`N_f/D_f = k_pT_p(m/F)s^3/(T_p s + 1)` [V/m].

    Parameters
    ----------
    k_p
        Gain [V/Pa], >= 0.
    T_p
        Time constant of the differentiating link [s], > 0.
    k
        Proportional series gain [-], > 0.
    """

    kind = "pressure-feedback"
    title = "pressure-derivative feedback"
    formula = "u_f = k_p·T_p·s/(T_p·s + 1)·p_L, W_c = k"
    law = ("k_p", "T_p")
    k_p: float | FloatArray = parameter(
        unit="V/Pa", label="pressure feedback gain", latex="k_{p}", low=1e-12, high=1e-2
    )
    T_p: float | FloatArray = parameter(
        unit="s",
        label="time constant of the differentiating link",
        latex="T_{p}",
        positive=True,
        low=1e-6,
        high=100.0,
    )
    k: float | FloatArray = parameter(**SERIES_GAIN)

    def effect(self, drive: Any) -> FloatArray:
        # the flow k·k_eb·k_Qi·k_p·p_L it commands, over the cylinder's own leak K_ce·p_L
        return np.asarray(self.k * drive.k_eb * drive.k_Qi * self.k_p / drive.hydraulics()[0])

    @classmethod
    def tuning(cls, scale: DriveScale, *, realisable: bool = False) -> TuningBounds:
        K_ce, _, _ = _hydraulics(scale)
        drive = scale.drive
        # the gain whose flow k_eb·k_Qi·k_p·p_L matches 20 K_ce·p_L
        k_p = 20.0 * K_ce / float(drive.k_eb * drive.k_Qi)
        return {"k": _k_bounds(scale), "k_p": (0.0, k_p), "T_p": (scale.T_min, 0.1)}, {}


def _pressure_high_pass(
    p: dict[str, FloatArray], gain: str, time: str, point: str
) -> FeedbackBlock:
    r"""``g·τs/(τs + 1)·p_L`` as ``z' = (p_L - z)/τ``, ``u_f = g (p_L - z)``."""
    n = max(p[gain].size, p[time].size)
    g = np.broadcast_to(p[gain], (n,))
    tau = np.broadcast_to(p[time], (n,))
    A, B, C = first_order(n, tau, 1.0 / tau, -g)
    return FeedbackBlock("pressure", A, B, C, g.copy(), point)
