"""Parameters of the drive's linear model (Fig. 2 of the reference paper) and presets.

Reference: V. Sokolov, O. Krol, O. Stepanova, "Choice of Correcting Link for
Electrohydraulic Servo Drive of Technological Equipment" (the paper), section 4.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ehsd.errors import ParameterError, look_up
from ehsd.model.records import BatchRecord, FloatArray, parameter

__all__ = ["DRIVE_UNITS", "PRESETS", "DriveParameters", "preset"]


@dataclass(frozen=True, eq=False)
class DriveParameters(BatchRecord):
    r"""Linear model of the electrohydraulic servo drive, structural scheme of Fig. 2.

    The control signal passes the electronic block :math:`k_{eb}`, the control winding
    :math:`1/(T_{cw}s+1)`, the electrohydraulic amplifier
    :math:`k_{Qi}/(T_{2a}^2s^2+T_{1a}s+1)` and the hydraulic cylinder
    :math:`1/(F s (T_c^2s^2+2\zeta_cT_cs+1))`; the feedback gauge :math:`k_{fb}` closes the
    loop.  Every field may be a scalar or an array (a batch of drives).

    Parameters
    ----------
    k_eb
        Transfer coefficient of the electronic block [A/V].
    T_cw
        Time constant of the control winding [s].
    k_Qi
        Flow-rate gain of the electrohydraulic amplifier [m^3/(s*A)].
    T_2a, T_1a
        Time constants of the electrohydraulic amplifier [s].
    F
        Effective area of the hydraulic cylinder [m^2].
    T_c
        Hydromechanical time constant of the cylinder [s].
    zeta_c
        Relative damping coefficient of the cylinder [-].
    k_fb
        Transfer coefficient of the feedback gauge [V/m].
    m
        Moving mass of the piston and the load [kg]; 0: not given.  The linear model does
        not need it (the cylinder is :math:`T_c`, :math:`\zeta_c`); the hydromechanical
        corrections and the costs against a load force do (see :meth:`hydraulics`).

    Examples
    --------
    >>> d = preset("paper")
    >>> round(d.D_EHSD, 3)
    10.683
    >>> d.k_yu
    0.009259259259259259
    """

    k_eb: float | FloatArray = parameter(
        unit="A/V",
        label="transfer coefficient of the electronic block",
        latex="k_{eb}",
        positive=True,
        low=1e-6,
        high=1e4,  # the paper's 1754 read as A/V (unstable, the reference tests) fits
    )
    T_cw: float | FloatArray = parameter(
        unit="s",
        label="time constant of the control winding",
        latex="T_{cw}",
        positive=True,
        low=1e-5,
        high=100.0,
    )
    k_Qi: float | FloatArray = parameter(
        unit="m^3/(s*A)",
        label="flow-rate gain of the electrohydraulic amplifier",
        latex="k_{Qi}",
        positive=True,
        low=1e-9,
        high=10.0,
    )
    T_2a: float | FloatArray = parameter(
        unit="s",
        label="time constant of the electrohydraulic amplifier",
        latex="T_{2a}",
        positive=True,
        low=1e-5,
        high=100.0,
    )
    T_1a: float | FloatArray = parameter(
        unit="s",
        label="time constant of the electrohydraulic amplifier",
        latex="T_{1a}",
        positive=True,
        low=1e-5,
        high=100.0,
    )
    F: float | FloatArray = parameter(
        unit="m^2",
        label="effective area of the hydraulic cylinder",
        latex="F",
        positive=True,
        low=1e-6,
        high=10.0,
    )
    T_c: float | FloatArray = parameter(
        unit="s",
        label="hydromechanical time constant of the cylinder",
        latex="T_{c}",
        positive=True,
        low=1e-5,
        high=100.0,
    )
    zeta_c: float | FloatArray = parameter(
        unit="",
        label="relative damping coefficient of the cylinder",
        latex=r"\zeta_{c}",
        positive=True,
        low=1e-3,
        high=10.0,
    )
    k_fb: float | FloatArray = parameter(
        unit="V/m",
        label="transfer coefficient of the feedback gauge",
        latex="k_{fb}",
        positive=True,
        low=1e-3,
        high=1e6,
    )
    m: float | FloatArray = parameter(
        unit="kg",
        label="moving mass of the piston and the load",
        latex="m",
        low=1e-3,
        high=1e7,
        default=0.0,
    )

    def __post_init__(self) -> None:
        self._validate()

    def hydraulics(self) -> tuple[float | FloatArray, float | FloatArray]:
        r"""The cylinder's flow-pressure coefficient and compliance behind :math:`T_c`,
        :math:`\zeta_c`: ``(K_ce, C_h)``.

        The cylinder of the linear model is Merritt's symmetric cylinder without viscous
        friction, :math:`Q = F\dot y + C_h\dot p_L + K_{ce}p_L`,
        :math:`F p_L = m\ddot y + F_L`, whose transfer function is
        :math:`1/(F s (T_c^2s^2 + 2\zeta_cT_cs + 1))` with

        .. math:: C_h = T_c^2F^2/m,\qquad K_{ce} = 2\zeta_cT_cF^2/m.

        All of the cylinder's damping is taken as leakage (a friction that damps would
        leave the static stiffness higher: the stiffness computed from it is a lower
        bound).

        Returns
        -------
        K_ce
            Flow-pressure coefficient [m^3/(s*Pa)].
        C_h
            Hydraulic compliance :math:`V_t/(4\beta_e)` [m^3/Pa].

        Raises
        ------
        ParameterError
            If the mass ``m`` is not given (0).

        Examples
        --------
        >>> K_ce, C_h = preset("paper").hydraulics()
        >>> f"{K_ce:.3e} m^3/(s*Pa), {C_h:.3e} m^3/Pa"
        '1.590e-10 m^3/(s*Pa), 8.329e-13 m^3/Pa'
        """
        m = np.asarray(self.m)
        if np.any(m <= 0):
            raise ParameterError(
                "drive.m", 0.0, "the moving mass [kg] (hydromechanical model): give drive.m"
            )
        c_h = self.T_c**2 * self.F**2 / self.m
        k_ce = 2.0 * self.zeta_c * self.T_c * self.F**2 / self.m
        return k_ce, c_h

    @property
    def D_EHSD(self) -> float | FloatArray:
        """Open-loop gain (quality factor) :math:`D = k_{eb}k_{Qi}k_{fb}/F` [1/s]."""
        return self.k_eb * self.k_Qi * self.k_fb / self.F

    @property
    def k_yu(self) -> float | FloatArray:
        """Transfer coefficient by the control signal, :math:`1/k_{fb}` [m/V]."""
        return 1.0 / self.k_fb

    @property
    def T_min(self) -> float | FloatArray:
        """Smallest time constant of the drive's links, min(T_cw, T_2a, T_1a, T_c) [s].

        Condition (3) of the paper asks the correcting link's inertia T_in to stay well
        below this value.
        """
        m = np.minimum(np.minimum(self.T_cw, self.T_2a), np.minimum(self.T_1a, self.T_c))
        return float(m) if np.ndim(m) == 0 else m

    def replace(self, **changes: ArrayLike) -> DriveParameters:
        """A copy with some parameters changed (validated again)."""
        unknown = set(changes) - set(DRIVE_UNITS)
        if unknown:
            name = sorted(unknown)[0]
            raise ParameterError(name, changes[name], f"one of {', '.join(DRIVE_UNITS)}")
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]


#: SI unit of every drive parameter, as pint understands it.
DRIVE_UNITS: dict[str, str] = DriveParameters.UNITS

#: The drive of section 4 of the paper.  The paper prints ``k_eb = 1754 Ω⁻¹``; taken as
#: 1754 A/V the closed loop is unstable at every link setting the paper shows (the tests
#: prove it), while 1754 mA/V = 1.754 A/V (D_EHSD ≈ 10.68 1/s) reproduces its transients.
#: The paper gives no mass: m = 690 kg is assumed, the mass with which the physical preset
#: (16 MPa, 0.2 L dead volumes, β_e = 1.4 GPa) reproduces T_c = 2.62 ms
#: (:func:`ehsd.model.physical.physical_preset`).
_PAPER = DriveParameters(
    k_eb=1.754,
    T_cw=0.01,
    k_Qi=5.16e-4,
    T_2a=1.27e-3,
    T_1a=1.17e-3,
    F=9.15e-3,
    T_c=2.62e-3,
    zeta_c=0.25,
    k_fb=108.0,
    m=690.0,
)

#: Built-in drives by name.
PRESETS: dict[str, DriveParameters] = {"paper": _PAPER}


def preset(name: str) -> DriveParameters:
    """The built-in drive ``name`` (``"paper"``: section 4, with k_eb = 1.754 A/V).

    Raises
    ------
    ParameterError
        If no preset has that name.
    """
    return look_up(PRESETS, name, "preset")
