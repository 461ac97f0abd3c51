r"""The physical drive: datasheet and drawing values, and the linear model they give.

A :class:`PhysicalDrive` holds what a hydraulic engineer has: the supply, the oil, the
servo valve's datasheet, the cylinder's drawing, the moving mass and its friction, the
gauge and the amplifier (SI units; pressures are gauge pressures, as on datasheets).
:func:`derive` turns it into the nine parameters of the paper's linear model
(:class:`~ehsd.model.parameters.DriveParameters`) at the operating point (at rest,
mid-stroke, the load force balanced), with the textbook value of each beside it.

The relations (H. E. Merritt, *Hydraulic Control Systems*, Wiley 1967, ch. 5 and 6;
M. Jelali, A. Kroll, *Hydraulic Servo-systems*, Springer 2003, ch. 3) at the operating
point:

* valve flow gain, per ampere: :math:`k_{Qi}=(Q_N/I_N)\sqrt{(p_s-p_t-p_L)/\Delta p_N}`;
* hydraulic natural frequency :math:`\omega_h^2=\beta_e(A_A^2/V_A+A_B^2/V_B)/m`
  (:math:`4\beta_eA^2/(V_tm)` for a symmetric cylinder at mid-stroke), :math:`T_c=1/\omega_h`;
* damping :math:`\zeta_h=(K_{ce}/A)\sqrt{\beta_em/V_t}+(b/(4A))\sqrt{V_t/(\beta_em)}`,
  :math:`K_{ce}=K_c+C_{tp}`, :math:`C_{tp}=C_{ip}+C_{ep}/2`;
* :math:`T_{2a}=1/\omega_v`, :math:`T_{1a}=2\zeta_v/\omega_v`; :math:`T_{cw}=L/R`;
  :math:`F=A`; :math:`D_{EHSD}=k_{eb}k_{Qi}k_{fb}/F`.

The last two are Merritt's approximations.  With both viscous friction ``b`` and leakage
``K_ce`` the load-pressure model

.. math:: Q_L = A\dot y + K_{ce}p_L + \frac{V_t}{4\beta_e}\dot p_L,\qquad
          m\ddot y = A p_L - b\dot y

gives exactly :math:`y = \frac{Q_L/A}{\kappa}\,\frac{1}{s(T_c^2s^2+2\zeta_cT_cs+1)}` with
:math:`\kappa = 1+bK_{ce}/A^2`, :math:`T_c^2 = mV_t/(4\beta_eA^2\kappa)` and
:math:`2\zeta_cT_c=(mK_{ce}+bV_t/(4\beta_e))/(A^2\kappa)`.  :func:`derive` does not use
these formulas: it linearises the chamber model itself (both pressures, the valve's four
lands, the leakages: :func:`linear_cylinder`, the Jacobian of the nonlinear model of
:mod:`ehsd.compute.nonlinear`) and folds the result into the paper's structure by its
static gain and its pair of hydraulic poles.  For a symmetric cylinder at mid-stroke the
fold is exact (the mean-pressure mode is cancelled by a zero) and equals the formulas
above; otherwise :attr:`Derivation.fold_error` says how far the folded third-order model
is from the full one.

Coulomb and Stribeck friction have no linearisation at rest (the paper's model has none);
the linear model leaves them out, the nonlinear one keeps them.

Examples
--------
>>> from ehsd.model.physical import derive, physical_preset
>>> d = derive(physical_preset("paper"))
>>> round(float(d.drive.k_Qi), 7), round(float(d.drive.T_c), 7), round(float(d.drive.zeta_c), 4)
(0.000516, 0.00262, 0.25)
"""

from __future__ import annotations

from ehsd.model.derivation import Derivation, DerivedParameter, derive
from ehsd.model.physical_drive import PHYSICAL_KEYS, PHYSICAL_SECTIONS, PhysicalDrive
from ehsd.model.physical_presets import PHYSICAL_PRESETS, physical_preset
from ehsd.model.valve_cylinder import (
    OperatingPoint,
    linear_cylinder,
    operating_point,
    orifice,
    orifice_slope,
)

__all__ = [
    "PHYSICAL_KEYS",
    "PHYSICAL_PRESETS",
    "PHYSICAL_SECTIONS",
    "Derivation",
    "DerivedParameter",
    "OperatingPoint",
    "PhysicalDrive",
    "derive",
    "linear_cylinder",
    "operating_point",
    "orifice",
    "orifice_slope",
    "physical_preset",
]
