r"""Built-in physical drives (:data:`PHYSICAL_PRESETS`, :func:`physical_preset`)."""

from __future__ import annotations

import math

from ehsd.errors import look_up
from ehsd.model.physical_drive import PhysicalDrive

__all__ = ["PHYSICAL_PRESETS", "physical_preset"]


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
    return look_up(PHYSICAL_PRESETS, name, "physical preset")
