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

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ehsd.errors import ParameterError
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import BatchRecord, FloatArray, parameter

__all__ = [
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

_MPA = 1e6
_LPM = 1e-3 / 60.0  # 1 L/min in m^3/s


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


# --------------------------------------------------------------------------- valve law


def orifice(dp: FloatArray | float, dp_lam: FloatArray | float) -> FloatArray | float:
    r"""The land's pressure law :math:`\varphi(\Delta p)` [Pa^0.5], odd in ``dp``.

    :math:`\operatorname{sign}(\Delta p)\sqrt{|\Delta p|}` (turbulent) for
    :math:`|\Delta p|\ge\Delta p_{lam}`; below it the cubic
    :math:`\sqrt{\Delta p_{lam}}\,(5u-u^3)/4`, :math:`u=\Delta p/\Delta p_{lam}`, which has
    the same value and slope at :math:`|u|=1`, is monotonic, and is linear (laminar) at 0.

    Examples
    --------
    >>> orifice(4.0, 1.0), orifice(1.0, 1.0), orifice(0.0, 1.0)
    (2.0, 1.0, 0.0)
    """
    dp = np.asarray(dp, dtype=float)
    u = dp / dp_lam
    lam = np.sqrt(dp_lam) * (5.0 * u - u**3) / 4.0
    out = np.where(np.abs(u) >= 1.0, np.sign(dp) * np.sqrt(np.abs(dp)), lam)
    return float(out) if out.ndim == 0 else out


def orifice_slope(dp: FloatArray | float, dp_lam: FloatArray | float) -> FloatArray | float:
    r""":math:`d\varphi/d\Delta p` [Pa^-0.5] of :func:`orifice`."""
    dp = np.asarray(dp, dtype=float)
    u = dp / dp_lam
    lam = (5.0 - 3.0 * u**2) / (4.0 * np.sqrt(dp_lam))
    out = np.where(np.abs(u) >= 1.0, 0.5 / np.sqrt(np.maximum(np.abs(dp), 1e-300)), lam)
    return float(out) if out.ndim == 0 else out


def _valve_flows(
    p: PhysicalDrive, x: FloatArray, pA: FloatArray, pB: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Flows into chambers A and B [m^3/s] through the valve (four lands and null leakage)."""
    K = p.K_v
    pos = x >= 0
    qA = np.where(pos, K * x * orifice(p.p_s - pA, p.dp_lam), K * x * orifice(pA - p.p_t, p.dp_lam))
    qB = np.where(
        pos, -K * x * orifice(pB - p.p_t, p.dp_lam), -K * x * orifice(p.p_s - pB, p.dp_lam)
    )
    qA = qA + p.K_c * (p.p_s + p.p_t - 2.0 * pA)
    qB = qB + p.K_c * (p.p_s + p.p_t - 2.0 * pB)
    return qA, qB


# --------------------------------------------------------------------------- operating point


@dataclass(frozen=True)
class OperatingPoint:
    """The drive at rest with the load balanced, mid-stroke (flat arrays, one per drive).

    Attributes
    ----------
    x
        Spool position, fraction of the rated stroke [-] (0 without load and leakage).
    p_A, p_B
        Chamber pressures [Pa], gauge.
    y
        Piston position [m] (mid-stroke).
    """

    x: FloatArray
    p_A: FloatArray
    p_B: FloatArray
    y: FloatArray


def operating_point(p: PhysicalDrive, y: ArrayLike | None = None) -> OperatingPoint:
    r"""Spool position and chamber pressures that hold the piston at rest at ``y``.

    Solves, by Newton's method, the flows into both chambers equal to their leakages and
    :math:`A_Ap_A-A_Bp_B=F_L`.  Without any leakage the spool closes (``x = 0``) and the
    mean pressure is undetermined; it is taken as the limit of a vanishing symmetric null
    leakage (for a symmetric cylinder :math:`p_A+p_B=p_s+p_t`).

    Parameters
    ----------
    p
        The drive (a batch of any shape; the result is flat).
    y
        Piston position [m] (default: mid-stroke).
    """
    d = p.flat()
    n = d["p_s"].size
    yy = np.broadcast_to(d["stroke"] / 2.0 if y is None else np.asarray(y, float), (n,)).copy()
    flat = PhysicalDrive(**d)
    # a vanishing null leakage fixes the mean pressure where the drive has none
    g_min = 1e-9 * flat.K_v / np.sqrt(d["p_s"] - d["p_t"])
    reg = dataclasses.replace(flat, K_c=np.maximum(d["K_c"], g_min))
    A_A, A_B = d["A_A"], d["A_B"]
    # start: the leak-free balance with p_A + p_B = p_s + p_t shifted by the load
    s = d["p_s"] + d["p_t"]
    pA = (d["F_L"] + A_B * s) / (A_A + A_B)
    pB = s - pA
    x = np.zeros(n)

    def residual(x: FloatArray, pA: FloatArray, pB: FloatArray) -> FloatArray:
        qA, qB = _valve_flows(reg, x, pA, pB)
        r1 = qA - d["C_ip"] * (pA - pB) - d["C_ep"] * pA
        r2 = qB + d["C_ip"] * (pA - pB) - d["C_ep"] * pB
        r3 = (A_A * pA - A_B * pB - d["F_L"]) * (reg.K_v * np.sqrt(d["p_s"]) / A_A / d["p_s"])
        return np.stack([r1, r2, r3], axis=-1)

    scale = np.stack([np.ones(n) * 1e-3, d["p_s"], d["p_s"]], axis=-1)
    for _ in range(60):
        r = residual(x, pA, pB)
        J = np.empty((n, 3, 3))
        for j in range(3):
            h = scale[:, j] * 1e-7
            dz = [np.zeros(n)] * 3
            dz[j] = h
            J[:, :, j] = (residual(x + dz[0], pA + dz[1], pB + dz[2]) - r) / h[:, None]
        step = np.linalg.solve(J, -r[..., None])[..., 0]
        x, pA, pB = x + step[:, 0], pA + step[:, 1], pB + step[:, 2]
        if np.all(np.abs(step) <= 1e-14 * scale + 1e-300):
            break
    return OperatingPoint(x=x, p_A=pA, p_B=pB, y=yy)


# --------------------------------------------------------------------------- linearisation


def linear_cylinder(
    p: PhysicalDrive, op: OperatingPoint | None = None
) -> tuple[FloatArray, FloatArray]:
    r"""The valve and cylinder linearised at the operating point, exactly.

    States ``(p_A, p_B, v, y)``, input the spool position :math:`\hat x` (fraction of the
    rated stroke):

    .. math::
        \tfrac{V_A}{\beta_e}\dot p_A &= q_A(\hat x,p_A) - A_Av - C_{ip}(p_A-p_B) - C_{ep}p_A \\
        \tfrac{V_B}{\beta_e}\dot p_B &= q_B(\hat x,p_B) + A_Bv + C_{ip}(p_A-p_B) - C_{ep}p_B \\
        m\dot v &= A_Ap_A - A_Bp_B - bv - F_L,\qquad \dot y = v

    with the valve's partial derivatives taken on the side of the spool's motion for a
    positive step (``x >= 0``).  Returns ``(M, g)``: ``M`` (N, 4, 4) and ``g`` (N, 4),
    ``d/dt δz = M δz + g δx̂``.
    """
    op = operating_point(p) if op is None else op
    d = p.flat()
    n = d["p_s"].size
    K = d["Q_N"] / np.sqrt(d["dp_N"] / 2.0)
    x, pA, pB = op.x, op.p_A, op.p_B
    lam = d["dp_lam"]
    pos = x >= 0
    # dq/dx and dq/dp of both chambers' valve flows
    gA = np.where(pos, K * orifice(d["p_s"] - pA, lam), K * orifice(pA - d["p_t"], lam))
    gB = np.where(pos, -K * orifice(pB - d["p_t"], lam), -K * orifice(d["p_s"] - pB, lam))
    cA = np.where(
        pos, -K * x * orifice_slope(d["p_s"] - pA, lam), K * x * orifice_slope(pA - d["p_t"], lam)
    )
    cB = np.where(
        pos, -K * x * orifice_slope(pB - d["p_t"], lam), K * x * orifice_slope(d["p_s"] - pB, lam)
    )
    cA = cA - 2.0 * d["K_c"]
    cB = cB - 2.0 * d["K_c"]
    V_A = d["V_dA"] + d["A_A"] * op.y
    V_B = d["V_dB"] + d["A_B"] * (d["stroke"] - op.y)
    kA, kB = d["beta_e"] / V_A, d["beta_e"] / V_B
    M = np.zeros((n, 4, 4))
    g = np.zeros((n, 4))
    M[:, 0, 0] = kA * (cA - d["C_ip"] - d["C_ep"])
    M[:, 0, 1] = kA * d["C_ip"]
    M[:, 0, 2] = -kA * d["A_A"]
    M[:, 1, 0] = kB * d["C_ip"]
    M[:, 1, 1] = kB * (cB - d["C_ip"] - d["C_ep"])
    M[:, 1, 2] = kB * d["A_B"]
    M[:, 2, 0] = d["A_A"] / d["m"]
    M[:, 2, 1] = -d["A_B"] / d["m"]
    M[:, 2, 2] = -d["b"] / d["m"]
    M[:, 3, 2] = 1.0
    g[:, 0] = kA * gA
    g[:, 1] = kB * gB
    return M, g


# --------------------------------------------------------------------------- derivation


@dataclass(frozen=True)
class DerivedParameter:
    """One linear parameter as derived: its value, the textbook value, and where from.

    Attributes
    ----------
    name, unit
        The linear model's parameter and its SI unit.
    value
        The value the model uses (the exact linearisation) [SI].
    textbook
        The value of the textbook formula (Merritt), or None where it is the same formula.
    formula
        The relation, as text.
    inputs
        The physical parameters it comes from.
    """

    name: str
    unit: str
    value: float
    textbook: float | None
    formula: str
    inputs: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class Derivation:
    """The linear model derived from a physical drive (one drive; see :func:`derive`).

    Attributes
    ----------
    physical
        The physical drive.
    drive
        The paper's nine parameters at the operating point (exact linearisation, folded).
    parameters
        Each of the nine with its formula, textbook value and inputs, in the order of
        :class:`DriveParameters`.
    operating_point
        Spool, pressures and position at rest.
    kappa
        Static factor :math:`1/\\kappa` of the cylinder's block, :math:`\\kappa=1+bK_{ce}/A^2`
        (exact for the symmetric cylinder) [-].
    omega_h, zeta_h
        Hydraulic natural frequency [rad/s] and damping [-], textbook formulas.
    fold_error
        Largest relative difference between the full linearised cylinder (both chamber
        pressures) and the folded third-order block, over frequency [-] (about 1e-15 for a
        symmetric cylinder at mid-stroke: the fold is exact).
    warnings
        What an engineer should know, one line each.
    """

    physical: PhysicalDrive
    drive: DriveParameters
    parameters: tuple[DerivedParameter, ...]
    operating_point: OperatingPoint
    kappa: float
    omega_h: float
    zeta_h: float
    fold_error: float
    warnings: tuple[str, ...] = field(default=())

    def as_dict(self) -> dict[str, object]:
        """Plain data for JSON."""
        return {
            "drive": self.drive.as_dict(),
            "parameters": [dataclasses.asdict(q) for q in self.parameters],
            "operating_point": {
                "x": float(self.operating_point.x[0]),
                "p_A": float(self.operating_point.p_A[0]),
                "p_B": float(self.operating_point.p_B[0]),
                "y": float(self.operating_point.y[0]),
            },
            "kappa": self.kappa,
            "omega_h": self.omega_h,
            "zeta_h": self.zeta_h,
            "fold_error": self.fold_error,
            "Q_max": float(self.physical.Q_max),
            "v_max": float(self.physical.Q_max / self.physical.A_A),
            "warnings": list(self.warnings),
        }


def _fold(M: FloatArray, g: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Static velocity gain and the hydraulic pole pair of the linear cylinder.

    The transfer function from the spool to the velocity of ``(p_A, p_B, v)`` is
    ``N(s)/det(sI - M)`` with ``N`` of degree <= 1; its zero cancels (exactly for a
    symmetric cylinder at mid-stroke) the mean-pressure pole, which is dropped with it.
    Returns ``(G0, T_c, zeta_c, error)`` per drive: ``v/x̂`` at s = 0 [m/s] of the reduced
    block, its pole pair as time constant and damping, and the largest relative difference
    of the folded second-order block from the full one on a frequency grid.
    """
    n = M.shape[0]
    M3, g3 = M[:, :3, :3], g[:, :3]
    poles = np.linalg.eigvals(M3)
    G0 = np.empty(n)
    Tc = np.empty(n)
    zc = np.empty(n)
    err = np.empty(n)
    for i in range(n):

        def full(s: complex, i: int = i) -> complex:
            return complex(np.linalg.solve(s * np.eye(3) - M3[i], g3[i].astype(complex))[2])

        lam = poles[i]
        w0 = float(np.max(np.abs(lam)))
        den = np.poly(lam)
        s1, s2 = 0.5j * w0, 1.5j * w0
        N1, N2 = full(s1) * np.polyval(den, s1), full(s2) * np.polyval(den, s2)
        n1 = (N2 - N1) / (s2 - s1)
        n0 = N1 - n1 * s1
        if abs(n1) * w0 > 1e-9 * abs(n0):
            zero = -n0 / n1
            drop = int(np.argmin(np.abs(lam - zero)))
            pair = np.delete(lam, drop)
            # N(s) = n1 (s - z) over (s - lam_drop): the static gain of the full block when
            # the pole is not at 0 (then z/lam_drop = 1 up to the cancellation's error)
            ratio = zero / lam[drop] if abs(lam[drop]) > 1e-9 * w0 else 1.0
            G0[i] = float(np.real(n1 * ratio / (pair[0] * pair[1])))
        else:  # no zero: keep the pair, drop the fastest real pole (an approximation)
            real = np.flatnonzero(np.abs(lam.imag) <= 1e-9 * np.abs(lam))
            drop = int(real[np.argmax(np.abs(lam[real]))]) if real.size else 0
            pair = np.delete(lam, drop)
            G0[i] = float(np.real(n0 / np.prod(-lam)))
        prod = float(np.real(pair[0] * pair[1]))
        total = float(-np.real(pair[0] + pair[1]))
        Tc[i] = 1.0 / math.sqrt(prod)
        zc[i] = total * Tc[i] / 2.0
        freqs = w0 * np.logspace(-4, 2, 241)
        f = np.array([full(1j * w) for w in freqs])
        fold = G0[i] / ((1j * freqs * Tc[i]) ** 2 + 2 * zc[i] * Tc[i] * 1j * freqs + 1)
        err[i] = float(np.max(np.abs(f - fold) / np.maximum(np.abs(f), 1e-300)))
    return G0, Tc, zc, err


def derive(p: PhysicalDrive) -> Derivation:
    """The paper's nine linear parameters of one physical drive, with their derivation.

    The spool, the winding, the gauge and the amplifier map directly; the valve's flow
    gain and the cylinder's block come from the exact linearisation of the chambers
    (:func:`linear_cylinder`), folded into :math:`k_{Qi}/(F s (T_c^2 s^2 + 2\\zeta_c T_c s + 1))`
    with ``F = A_A``: the static gain gives ``k_Qi``, the hydraulic pole pair ``T_c`` and
    ``zeta_c``.

    Raises
    ------
    ParameterError
        If ``p`` is a batch of more than one drive, or the derived values leave the linear
        model's ranges.
    """
    if p.size != 1:
        raise ParameterError("physical drive", p.shape, "one drive (derive each of a batch)")
    p = p.item(0)
    op = operating_point(p)
    M, g = linear_cylinder(p, op)
    G0, Tc, zc, err = _fold(M, g)
    f = {k: float(v[0]) for k, v in p.flat().items()}
    A = f["A_A"]
    k_Qi = float(G0[0]) * A / f["I_N"]
    T_2a = 1.0 / (2.0 * math.pi * f["f_v"])
    T_1a = 2.0 * f["zeta_v"] * T_2a
    V_A = f["V_dA"] + f["A_A"] * float(op.y[0])
    V_B = f["V_dB"] + f["A_B"] * (f["stroke"] - float(op.y[0]))
    V_t = V_A + V_B
    beta, m, b = f["beta_e"], f["m"], f["b"]
    omega_h = math.sqrt(beta * (f["A_A"] ** 2 / V_A + f["A_B"] ** 2 / V_B) / m)
    K_ce = f["K_c"] + f["C_ip"] + f["C_ep"] / 2.0
    zeta_h = (K_ce / A) * math.sqrt(beta * m / V_t) + (b / (4 * A)) * math.sqrt(V_t / (beta * m))
    kappa = 1.0 + b * K_ce / A**2
    p_L = f["F_L"] / A
    k_Qi_tb = f["Q_N"] / f["I_N"] * math.sqrt((f["p_s"] - f["p_t"] - p_L) / f["dp_N"])
    values = {
        "k_eb": f["k_eb"],
        "T_cw": f["T_cw"],
        "k_Qi": k_Qi,
        "T_2a": T_2a,
        "T_1a": T_1a,
        "F": A,
        "T_c": float(Tc[0]),
        "zeta_c": float(zc[0]),
        "k_fb": f["k_fb"],
        "m": m,
    }
    drive = DriveParameters(**values)
    rows = (
        DerivedParameter("k_eb", "A/V", f["k_eb"], None, "k_eb (amplifier)", ("k_eb",)),
        DerivedParameter("T_cw", "s", f["T_cw"], None, "L/R of the coil, or T_cw", ("T_cw",)),
        DerivedParameter(
            "k_Qi",
            "m^3/(s*A)",
            k_Qi,
            k_Qi_tb,
            "(Q_N/I_N)·sqrt((p_s - p_t - p_L)/dp_N) / kappa, kappa = 1 + b·K_ce/A²",
            ("Q_N", "I_N", "dp_N", "p_s", "p_t", "F_L", "b", "K_c", "C_ip", "C_ep"),
        ),
        DerivedParameter("T_2a", "s", T_2a, None, "1/omega_v = 1/(2π f_v)", ("f_v",)),
        DerivedParameter("T_1a", "s", T_1a, None, "2 zeta_v/omega_v", ("f_v", "zeta_v")),
        DerivedParameter("F", "m^2", A, None, "A_A (effective area)", ("A_A",)),
        DerivedParameter(
            "T_c",
            "s",
            float(Tc[0]),
            1.0 / omega_h,
            "1/omega_h/sqrt(kappa), omega_h² = beta_e (A_A²/V_A + A_B²/V_B)/m",
            ("beta_e", "A_A", "A_B", "V_dA", "V_dB", "stroke", "m", "b", "K_c", "C_ip", "C_ep"),
        ),
        DerivedParameter(
            "zeta_c",
            "",
            float(zc[0]),
            zeta_h,
            "zeta_h/sqrt(kappa), "
            "zeta_h = (K_ce/A) sqrt(beta_e m/V_t) + (b/4A) sqrt(V_t/(beta_e m))",
            ("K_c", "C_ip", "C_ep", "b", "beta_e", "m", "A_A", "V_dA", "V_dB", "stroke"),
        ),
        DerivedParameter("k_fb", "V/m", f["k_fb"], None, "k_fb (gauge)", ("k_fb",)),
        DerivedParameter("m", "kg", m, None, "m (moving mass)", ("m",)),
    )
    warnings = []
    D = drive.D_EHSD
    if D > 2.0 * zeta_h * omega_h:
        warnings.append(
            f"D_EHSD = {D:.4g} 1/s exceeds the rule of thumb 2 zeta_h omega_h = "
            f"{2 * zeta_h * omega_h:.4g} 1/s: the uncorrected loop is poorly damped or unstable"
        )
    if f["F_c"] > 0 or f["F_s"] > 0:
        warnings.append(
            "Coulomb/static friction has no linearisation at rest: the linear model leaves it "
            "out, the nonlinear one (simulate --nonlinear) keeps it"
        )
    if float(err[0]) > 1e-6:
        warnings.append(
            f"the cylinder's block is folded into the paper's third order with a relative "
            f"error up to {float(err[0]):.2g} (asymmetric cylinder or off-centre operating point)"
        )
    return Derivation(
        physical=p,
        drive=drive,
        parameters=rows,
        operating_point=op,
        kappa=kappa,
        omega_h=omega_h,
        zeta_h=zeta_h,
        fold_error=float(err[0]),
        warnings=tuple(warnings),
    )


# --------------------------------------------------------------------------- presets


def _paper_physical() -> PhysicalDrive:
    r"""A physical drive whose derivation gives the paper's nine parameters.

    The paper gives the linear parameters only; these physical values are chosen
    (illustrative, not the paper's) so that :func:`derive` returns them:

    * supply 16 MPa, tank 0; a valve rated at 7 MPa (both lands) and 1 A, with its
      natural frequency and damping from T_2a = 1.27 ms, T_1a = 1.17 ms, a 10 ms coil;
      the current limit at the rated current (I_max = 1 A), the spool stop at it;
    * a double-rod cylinder with F = 9.15e-3 m² (108 mm bore with a 0 rod: equal areas),
      a 0.5 m stroke (the 0.25 m step fits, centred), 0.2 L of lines per chamber;
    * beta_e = 1.4 GPa, and the paper's zeta_c = 0.25 shared equally (in Merritt's
      formula) between leakage across the piston (a laminar bypass, C_ip) and viscous
      friction b; the moving mass then follows from T_c = 2.62 ms, and the rated flow from
      k_Qi = 5.16e-4 m³/(s·A) with the static factor kappa = 16/15.
    """
    A = 9.15e-3
    stroke = 0.5
    V_d = 2e-4
    beta = 1.4e9
    V_t = A * stroke + 2 * V_d
    zeta_tb = math.sqrt(1.0 / 15.0)  # zeta_tb / sqrt(1 + zeta_tb²) = 0.25 when shared equally
    kappa = 1.0 + zeta_tb**2
    omega_tb = 1.0 / (2.62e-3 * math.sqrt(kappa))
    m = 4 * beta * A**2 / (V_t * omega_tb**2)
    C_ip = (zeta_tb / 2) * A / math.sqrt(beta * m / V_t)
    b = (zeta_tb / 2) * 4 * A / math.sqrt(V_t / (beta * m))
    p_s, dp_N = 16e6, 7e6
    Q_N = 5.16e-4 * kappa / math.sqrt(p_s / dp_N)
    T_2a, T_1a = 1.27e-3, 1.17e-3
    return PhysicalDrive(
        p_s=p_s,
        p_t=0.0,
        beta_e=beta,
        Q_N=Q_N,
        dp_N=dp_N,
        I_N=1.0,
        I_max=1.0,
        x_max=1.0,
        f_v=1.0 / (2 * math.pi * T_2a),
        zeta_v=T_1a / (2 * T_2a),
        T_cw=0.01,
        A_A=A,
        A_B=A,
        stroke=stroke,
        V_dA=V_d,
        V_dB=V_d,
        C_ip=C_ip,
        m=m,
        b=b,
        k_fb=108.0,
        k_eb=1.754,
    )


#: Built-in physical drives by name.
PHYSICAL_PRESETS: dict[str, PhysicalDrive] = {"paper": _paper_physical()}


def physical_preset(name: str) -> PhysicalDrive:
    """The built-in physical drive ``name`` (``"paper"``: derives the paper's drive).

    Raises
    ------
    ParameterError
        If no physical preset has that name.
    """
    try:
        return PHYSICAL_PRESETS[name]
    except KeyError:
        expected = f"one of {', '.join(sorted(PHYSICAL_PRESETS))}"
        raise ParameterError("physical preset", name, expected) from None
