r"""The paper's nine linear parameters derived from a physical drive, with their formulas.

:func:`derive` linearises the valve and the cylinder at rest
(:func:`ehsd.model.valve_cylinder.linear_cylinder`), folds the chambers' block into the
paper's third order by its static gain and its hydraulic pole pair, and returns a
:class:`Derivation`: the :class:`~ehsd.model.parameters.DriveParameters`, each parameter's
textbook value and inputs (:class:`DerivedParameter`), and the warnings.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ehsd.errors import ParameterError
from ehsd.model.parameters import DriveParameters
from ehsd.model.physical_drive import PhysicalDrive
from ehsd.model.records import FloatArray
from ehsd.model.valve_cylinder import OperatingPoint, linear_cylinder, operating_point

__all__ = ["Derivation", "DerivedParameter", "derive"]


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
