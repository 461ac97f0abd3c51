r"""The physical drive's record: datasheet and drawing values (SI units, gauge pressures).

:class:`PhysicalDrive` declares each physical parameter once (unit, label, symbol, range);
:data:`PHYSICAL_SECTIONS` and :data:`PHYSICAL_KEYS` name the config section and key of
each.  The linear model they give is :func:`ehsd.model.derivation.derive`; the facade
:mod:`ehsd.model.physical` gathers the public names of all of them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ehsd.errors import ParameterError
from ehsd.model.records import BatchRecord, FloatArray, parameter

__all__ = ["PHYSICAL_KEYS", "PHYSICAL_SECTIONS", "PhysicalDrive"]


@dataclass(frozen=True, eq=False, kw_only=True)
class PhysicalDrive(BatchRecord):
    r"""The physical drive, as on datasheets and drawings (SI units, gauge pressures).

    Every field may be a scalar or an array (a batch of drives).  The config sections
    they come from are :data:`PHYSICAL_SECTIONS`.

    Parameters
    ----------
    p_s, p_t
        Supply and tank pressure [Pa], gauge; ``p_s > p_t``.
    p_atm
        Ambient (atmospheric) pressure [Pa]: absolute zero is gauge ``-p_atm``, the
        cavitation limit of the chambers.
    beta_e
        Effective bulk modulus of the oil (with hoses and air) [Pa].
    rho
        Density of the oil at the operating point [kg/m^3] (its change with pressure,
        :math:`\rho=\rho_0e^{(p-p_0)/\beta_e}`, is what the chambers' equations conserve).
    Q_N, dp_N, I_N
        Rated flow [m^3/s] at the rated valve pressure drop [Pa] (both lands, e.g.
        7 MPa) and the rated current [A].
    I_max
        Largest current the electronic block delivers [A] (the current limit).
    x_max
        Spool stop, as a fraction of the spool's stroke at ``I_N`` [-] (1: the rated flow
        is the largest).
    f_v, zeta_v
        Natural frequency [Hz] and damping [-] of the valve's second-order model (for a
        second-order model the natural frequency is the datasheet's -90° frequency).
    K_c
        Flow-pressure coefficient of the valve at null [m^3/(s*Pa)]: the laminar leakage
        of its lands (null leakage ``K_c (p_s - p_t)``).
    dp_lam
        Pressure drop across a land below which its flow turns laminar [Pa]: the orifice
        law :math:`\sqrt{\Delta p}` is replaced there by a cubic with the same value and
        slope at ``dp_lam`` (:func:`orifice`), so the model stays solvable at
        :math:`\Delta p = 0`.
    T_cw
        Time constant of the control winding's current [s]: ``L/R`` of the coil, or the
        current amplifier's time constant.
    A_A, A_B
        Effective areas of the piston side (A, the chamber that fills when the piston
        extends, ``y`` grows) and of the rod side (B) [m^2]; equal for a double-rod
        cylinder.
    stroke
        Stroke of the cylinder [m]; the piston's position ``y`` runs from 0 to it.
    V_dA, V_dB
        Dead volumes of the chambers with their lines [m^3] (the volume at ``y = 0`` for
        A, at ``y = stroke`` for B).
    C_ip, C_ep
        Internal (across the piston) and external (each chamber to ambient) leakage
        coefficients [m^3/(s*Pa)].
    m
        Moving mass (piston, rod, table, workpiece, the oil's share) [kg].
    b
        Viscous friction coefficient [N*s/m].
    F_c, F_s
        Coulomb friction and static (breakaway) friction [N], ``F_s >= F_c``; with
        ``F_s > F_c`` the friction falls from ``F_s`` to ``F_c`` with speed (Stribeck).
    v_s
        Stribeck velocity [m/s].
    v_reg
        Regularisation velocity of the friction law [m/s]: friction is
        :math:`(F_c+(F_s-F_c)e^{-(v/v_s)^2})\tanh(v/v_{reg})`, so it is smooth at rest.
    F_L
        Load force against the extension, at the operating point [N] (a load that
        changes in time is an input of the simulation).
    k_stop
        Stiffness of the end stops [N/m] (the piston meets an elastic stop, critically
        damped, at ``y = 0`` and ``y = stroke``).
    k_fb
        Transfer coefficient of the feedback gauge [V/m].
    k_eb
        Transfer coefficient of the electronic block [A/V].

    Examples
    --------
    >>> from ehsd.model.physical_presets import physical_preset
    >>> p = physical_preset("paper")
    >>> round(float(p.p_s) / 1e6, 1), round(float(p.A_A), 5)
    (16.0, 0.00915)
    """

    p_s: float | FloatArray = parameter(
        unit="Pa", label="supply pressure", latex="p_s", positive=True, low=1e4, high=1e9
    )
    p_t: float | FloatArray = parameter(
        unit="Pa", label="tank pressure", latex="p_t", high=1e8, default=0.0
    )
    p_atm: float | FloatArray = parameter(
        unit="Pa",
        label="ambient pressure",
        latex="p_{atm}",
        positive=True,
        low=1e3,
        high=1e6,
        default=101325.0,
    )
    beta_e: float | FloatArray = parameter(
        unit="Pa",
        label="effective bulk modulus",
        latex=r"\beta_e",
        positive=True,
        low=1e6,
        high=1e11,
    )
    rho: float | FloatArray = parameter(
        unit="kg/m^3",
        label="density of the oil",
        latex=r"\rho",
        positive=True,
        low=100.0,
        high=1e5,
        default=870.0,
    )
    Q_N: float | FloatArray = parameter(
        unit="m^3/s",
        label="rated flow of the valve",
        latex="Q_N",
        positive=True,
        low=1e-9,
        high=10.0,
    )
    dp_N: float | FloatArray = parameter(
        unit="Pa",
        label="rated pressure drop of the valve",
        latex=r"\Delta p_N",
        positive=True,
        low=1e3,
        high=1e9,
    )
    I_N: float | FloatArray = parameter(
        unit="A", label="rated current of the valve", latex="I_N", positive=True, low=1e-6, high=1e3
    )
    I_max: float | FloatArray = parameter(
        unit="A",
        label="current limit of the electronic block",
        latex=r"I_{max}",
        positive=True,
        low=1e-6,
        high=1e4,
    )
    x_max: float | FloatArray = parameter(
        unit="",
        label="spool stop (fraction of the rated stroke)",
        latex=r"\hat x_{max}",
        positive=True,
        low=0.01,
        high=100.0,
        default=1.0,
    )
    f_v: float | FloatArray = parameter(
        unit="Hz",
        label="natural frequency of the valve",
        latex="f_v",
        positive=True,
        low=1e-2,
        high=1e5,
    )
    zeta_v: float | FloatArray = parameter(
        unit="", label="damping of the valve", latex=r"\zeta_v", positive=True, low=1e-3, high=100.0
    )
    K_c: float | FloatArray = parameter(
        unit="m^3/(s*Pa)",
        label="flow-pressure coefficient of the valve at null",
        latex="K_c",
        high=1e-3,
        default=0.0,
    )
    dp_lam: float | FloatArray = parameter(
        unit="Pa",
        label="laminar transition pressure of a land",
        latex=r"\Delta p_{lam}",
        positive=True,
        low=1.0,
        high=1e8,
        default=5e4,
    )
    T_cw: float | FloatArray = parameter(
        unit="s",
        label="time constant of the control winding",
        latex="T_{cw}",
        positive=True,
        low=1e-5,
        high=100.0,
    )
    A_A: float | FloatArray = parameter(
        unit="m^2", label="piston-side area", latex="A_A", positive=True, low=1e-6, high=10.0
    )
    A_B: float | FloatArray = parameter(
        unit="m^2", label="rod-side area", latex="A_B", positive=True, low=1e-6, high=10.0
    )
    stroke: float | FloatArray = parameter(
        unit="m", label="stroke of the cylinder", latex="L", positive=True, low=1e-4, high=100.0
    )
    V_dA: float | FloatArray = parameter(
        unit="m^3",
        label="dead volume of chamber A",
        latex="V_{0A}",
        positive=True,
        low=1e-9,
        high=10.0,
    )
    V_dB: float | FloatArray = parameter(
        unit="m^3",
        label="dead volume of chamber B",
        latex="V_{0B}",
        positive=True,
        low=1e-9,
        high=10.0,
    )
    C_ip: float | FloatArray = parameter(
        unit="m^3/(s*Pa)",
        label="internal leakage coefficient",
        latex="C_{ip}",
        high=1e-3,
        default=0.0,
    )
    C_ep: float | FloatArray = parameter(
        unit="m^3/(s*Pa)",
        label="external leakage coefficient",
        latex="C_{ep}",
        high=1e-3,
        default=0.0,
    )
    m: float | FloatArray = parameter(
        unit="kg", label="moving mass", latex="m", positive=True, low=1e-3, high=1e7
    )
    b: float | FloatArray = parameter(
        unit="N*s/m", label="viscous friction coefficient", latex="b", high=1e9, default=0.0
    )
    F_c: float | FloatArray = parameter(
        unit="N", label="Coulomb friction", latex="F_c", high=1e8, default=0.0
    )
    F_s: float | FloatArray = parameter(
        unit="N", label="static friction", latex="F_s", high=1e8, default=0.0
    )
    v_s: float | FloatArray = parameter(
        unit="m/s",
        label="Stribeck velocity",
        latex="v_s",
        positive=True,
        low=1e-7,
        high=10.0,
        default=1e-3,
    )
    v_reg: float | FloatArray = parameter(
        unit="m/s",
        label="regularisation velocity of friction",
        latex="v_{reg}",
        positive=True,
        low=1e-8,
        high=1.0,
        default=1e-4,
    )
    F_L: float | FloatArray = parameter(
        unit="N", label="load force", latex="F_L", high=1e8, default=0.0
    )
    k_stop: float | FloatArray = parameter(
        unit="N/m",
        label="stiffness of the end stops",
        latex="k_{stop}",
        positive=True,
        low=1e3,
        high=1e12,
        default=1e9,
    )
    k_fb: float | FloatArray = parameter(
        unit="V/m",
        label="transfer coefficient of the feedback gauge",
        latex="k_{fb}",
        positive=True,
        low=1e-3,
        high=1e6,
    )
    k_eb: float | FloatArray = parameter(
        unit="A/V",
        label="transfer coefficient of the electronic block",
        latex="k_{eb}",
        positive=True,
        low=1e-6,
        high=1e4,
    )

    def __post_init__(self) -> None:
        self._validate()
        self._check_physics()

    def _check_physics(self) -> None:
        """The relations between parameters that a drive must satisfy."""

        def refuse(name: str, bad: ArrayLike, values: ArrayLike, expected: str) -> None:
            bad = np.asarray(bad)
            if np.any(bad):
                v = np.broadcast_to(np.asarray(values, dtype=float), bad.shape)
                first = float(v[bad].flat[0]) if bad.ndim else float(v)
                raise ParameterError(PHYSICAL_KEYS[name], first, expected)

        refuse("p_t", self.p_t >= self.p_s, self.p_t, "a tank pressure below the supply pressure")
        refuse("F_s", self.F_s < self.F_c, self.F_s, "a static friction >= the Coulomb friction")
        # the load must leave pressure to move it: |p_L| < p_s - p_t at the operating point
        p_L = np.where(self.F_L >= 0, self.F_L / self.A_A, self.F_L / self.A_B)
        refuse(
            "F_L",
            np.abs(p_L) >= 0.95 * (self.p_s - self.p_t),
            self.F_L,
            "a load force the supply can hold (|F_L|/A below 95 % of p_s - p_t)",
        )

    # ------------------------------------------------------------------ derived values

    @property
    def omega_v(self) -> float | FloatArray:
        """Natural frequency of the valve [rad/s]."""
        return 2.0 * math.pi * self.f_v

    @property
    def K_v(self) -> float | FloatArray:
        r"""Coefficient of one land's orifice law [m^3/(s*Pa^0.5)] at the rated opening:
        :math:`Q = K_v\hat x\sqrt{\Delta p}` with the rated drop :math:`\Delta p_N/2` per
        land (the datasheet's drop is across both lands)."""
        return self.Q_N / np.sqrt(self.dp_N / 2.0)

    @property
    def Q_max(self) -> float | FloatArray:
        r"""Largest flow at the current limit, at rest:
        :math:`(Q_NI_{max}/I_N)\sqrt{(p_s-p_t-p_L)/\Delta p_N}` [m^3/s] (capped by the
        spool stop)."""
        opening = np.minimum(self.I_max / self.I_N, self.x_max)
        return self.Q_N * opening * np.sqrt((self.p_s - self.p_t - self.p_L) / self.dp_N)

    @property
    def p_L(self) -> float | FloatArray:
        """Load pressure at the operating point, ``F_L / A_A`` [Pa]."""
        return self.F_L / self.A_A

    @property
    def symmetric(self) -> bool | np.ndarray:
        """Whether the cylinder is symmetric (equal areas and dead volumes)."""
        return np.isclose(self.A_A, self.A_B, rtol=1e-12) & np.isclose(
            self.V_dA, self.V_dB, rtol=1e-12
        )

    def replace(self, **changes: ArrayLike) -> PhysicalDrive:
        """A copy with some parameters changed (validated again)."""
        unknown = set(changes) - set(self.UNITS)
        if unknown:
            name = sorted(unknown)[0]
            raise ParameterError(name, changes[name], f"one of {', '.join(self.UNITS)}")
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]


#: The config section of every physical parameter.
PHYSICAL_SECTIONS: dict[str, str] = {
    **dict.fromkeys(("p_s", "p_t", "p_atm"), "supply"),
    **dict.fromkeys(("beta_e", "rho"), "fluid"),
    **dict.fromkeys(
        ("Q_N", "dp_N", "I_N", "I_max", "x_max", "f_v", "zeta_v", "K_c", "dp_lam", "T_cw"),
        "valve",
    ),
    **dict.fromkeys(("A_A", "A_B", "stroke", "V_dA", "V_dB", "C_ip", "C_ep", "k_stop"), "cylinder"),
    **dict.fromkeys(("m", "b", "F_c", "F_s", "v_s", "v_reg", "F_L"), "load"),
    "k_fb": "gauge",
    "k_eb": "amplifier",
}
#: The dotted config key of every physical parameter (``"valve.Q_N"``).
PHYSICAL_KEYS: dict[str, str] = {n: f"{s}.{n}" for n, s in PHYSICAL_SECTIONS.items()}
assert set(PHYSICAL_SECTIONS) == set(PhysicalDrive.UNITS)
