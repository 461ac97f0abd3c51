r"""The servo valve and the cylinder at rest: the land law, the operating point, the linearisation.

:func:`orifice` is the law of one land (turbulent, laminar near zero drop);
:func:`operating_point` the spool and chamber pressures that hold the piston at rest;
:func:`linear_cylinder` the exact linearisation of the chambers there, which
:func:`ehsd.model.derivation.derive` folds into the paper's linear model.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ehsd.model.physical_drive import PhysicalDrive
from ehsd.model.records import FloatArray

__all__ = ["OperatingPoint", "linear_cylinder", "operating_point", "orifice", "orifice_slope"]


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
