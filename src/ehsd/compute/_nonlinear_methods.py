# mypy: disable-error-code="untyped-decorator,no-any-return"
"""The two one-step methods of the nonlinear drive's integrator, compiled.

:func:`dopri5_step` is an explicit Dormand–Prince 5(4) step, :func:`rodas4_step` one of
the linearly implicit, L-stable Rodas4 (with the model's analytic Jacobian), whose step
the spool's fast mode does not limit.  Each takes a step of size ``hh`` from ``(t, z)``,
writes the new state into ``znew`` and returns the error norm (scaled: the step is
accepted at <= 1).  The driver (:mod:`ehsd.compute._nonlinear_kernel`) picks one by its
code (:data:`DOPRI5`, :data:`ROSENBROCK`); :data:`ERROR_EXPONENT` is the exponent of its
step-size control, 1 / (order of the embedded solution + 1).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ehsd.compute._nonlinear_model import Design, jacobian_of, load, rhs_of
from ehsd.compute.jit import njit
from ehsd.compute.kernels.linalg import lu_apply, lu_factor

__all__ = ["DOPRI5", "ERROR_EXPONENT", "ROSENBROCK", "Work", "dopri5_step", "rodas4_step"]

#: The method codes of the driver.
DOPRI5, ROSENBROCK = 0, 1
#: The exponent of the step-size control, by method code.
ERROR_EXPONENT = np.array([0.2, 0.25])


class Work(NamedTuple):
    """The work arrays of one design's step loop and of its method's step, for a state of
    size n (allocated by :func:`~ehsd.compute._nonlinear_kernel.integrate_one`: the loop
    allocates nothing)."""

    #: (7, n) Dormand–Prince's stages.
    K: np.ndarray
    #: (n,) the derivative at the step's start (``K[0]``), both methods.
    f0: np.ndarray
    #: (n,) the derivative at the step's end (``K[6]``: first same as last).
    f1: np.ndarray
    #: (6, n) Rodas4's stages.
    U: np.ndarray
    #: (n, n) Rodas4's Jacobian, kept over a rejected step.
    J: np.ndarray
    #: (n, n) Rodas4's step matrix I/(h γ) − J, factored in place.
    G: np.ndarray
    #: (n,) its row swaps.
    piv: np.ndarray
    #: (n,) the load's rate df/dt over the step (Rodas4).
    ft: np.ndarray
    #: (n,) a stage's derivative (Rodas4), the Jacobian's scratch.
    ftmp: np.ndarray
    #: (n,) a stage's state.
    zt: np.ndarray
    #: (n,) the state after the step.
    znew: np.ndarray
    #: (5,) the model's signals at the step's start, at its end, and in a stage.
    aux: np.ndarray
    aux1: np.ndarray
    auxj: np.ndarray
    #: (TR_N,) the figures followed on the fly (:mod:`~ehsd.compute._nonlinear_figures`).
    tr: np.ndarray


# Dormand–Prince 5(4) tableau
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_A = np.array(
    [
        [0, 0, 0, 0, 0, 0],
        [1 / 5, 0, 0, 0, 0, 0],
        [3 / 40, 9 / 40, 0, 0, 0, 0],
        [44 / 45, -56 / 15, 32 / 9, 0, 0, 0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0],
        [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
    ]
)
_E = np.array([71 / 57600, 0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])


@njit(cache=True, inline="always")
def dopri5_step(
    t: float, hh: float, z: np.ndarray, d: Design, scale: np.ndarray, rtol: float, w: Work
) -> float:
    """A Dormand–Prince 5(4) step of the design ``d`` from ``(t, z)`` with ``w.K[0]`` =
    f(t, z): the stages into ``w.K`` (``K[6]``, the derivative at the new state
    ``w.znew``, first same as last), ``w.aux1`` the signals of the last stage; ``w.zt``
    is scratch.  Returns the error norm."""
    K, zt, znew = w.K, w.zt, w.znew
    n = z.size
    for s in range(1, 7):
        for j in range(n):
            acc = z[j]
            for r in range(s):
                acc += hh * _A[s, r] * K[r, j]
            zt[j] = acc
        if s == 6:
            for j in range(n):
                znew[j] = zt[j]
        rhs_of(t + _C[s] * hh, zt, d, True, K[s], w.aux1)
    err = 0.0
    for j in range(n):
        e = 0.0
        for r in range(7):
            e += _E[r] * K[r, j]
        sc = scale[j] + rtol * max(abs(z[j]), abs(znew[j]))
        q = hh * e / sc
        err += q * q
    return math.sqrt(err / n)


# ------------------------------------------------------------------ Rosenbrock (Rodas4)
# Rodas4 (Hairer & Wanner, Solving ODEs II, 2nd ed., Springer 1996, sec. IV.7): a
# stiffly accurate, L-stable Rosenbrock method of order 4 with 6 stages and an embedded
# order-3 solution.  Coefficients in the transformed form of KPP's Rosenbrock integrator
# (A. Sandu, the Kinetic PreProcessor; e.g. lanl/palm_lanl,
# trunk/UTIL/chemistry/gasphase_preproc/kpp4palm/templates/rosenbrock_vec.f90, ``Rodas4``):
#   (I/(h g) - J) U_i = f(t + alpha_i h, z + sum_j a_ij U_j) + sum_j c_ij/h U_j
#                       + h gamma_i df/dt,
#   z_new = z + sum_i m_i U_i,   error = sum_i e_i U_i (= U_6).
_RG = 0.25
_RALPHA = np.array([0.0, 0.386, 0.210, 0.630, 1.0, 1.0])
_RGAMMA = np.array([0.25, -0.1043, 0.1035, -0.3620000000000023e-01, 0.0, 0.0])
_RA = np.zeros((6, 6))
_RA[1, 0] = 0.1544000000000000e01
_RA[2, 0] = 0.9466785280815826e00
_RA[2, 1] = 0.2557011698983284e00
_RA[3, 0] = 0.3314825187068521e01
_RA[3, 1] = 0.2896124015972201e01
_RA[3, 2] = 0.9986419139977817e00
_RA[4, 0] = 0.1221224509226641e01
_RA[4, 1] = 0.6019134481288629e01
_RA[4, 2] = 0.1253708332932087e02
_RA[4, 3] = -0.6878860361058950e00
_RA[5, :4] = _RA[4, :4]
_RA[5, 4] = 1.0
_RC = np.zeros((6, 6))
_RC[1, 0] = -0.5668800000000000e01
_RC[2, 0] = -0.2430093356833875e01
_RC[2, 1] = -0.2063599157091915e00
_RC[3, 0] = -0.1073529058151375e00
_RC[3, 1] = -0.9594562251023355e01
_RC[3, 2] = -0.2047028614809616e02
_RC[4, 0] = 0.7496443313967647e01
_RC[4, 1] = -0.1024680431464352e02
_RC[4, 2] = -0.3399990352819905e02
_RC[4, 3] = 0.1170890893206160e02
_RC[5, 0] = 0.8083246795921522e01
_RC[5, 1] = -0.7981132988064893e01
_RC[5, 2] = -0.3152159432874371e02
_RC[5, 3] = 0.1631930543123136e02
_RC[5, 4] = -0.6058818238834054e01
_RM = np.array([_RA[4, 0], _RA[4, 1], _RA[4, 2], _RA[4, 3], 1.0, 1.0])


@njit(cache=True)
def rodas4_step(
    t: float,
    hh: float,
    t_stop: float,
    z: np.ndarray,
    d: Design,
    scale: np.ndarray,
    rtol: float,
    need_jac: bool,
    w: Work,
) -> float:
    """A Rodas4 step of the design ``d`` from ``(t, z)`` with ``w.f0`` = f(t, z), inside
    the load's piece that ends at ``t_stop``, to ``w.znew``: the Jacobian ``w.J`` at the
    step's start when ``need_jac`` (else the one kept over a rejection), the stages into
    ``w.U``; ``G``, ``piv``, ``ft``, ``ftmp``, ``zt`` and ``auxj`` of ``w`` are scratch.
    Returns the error norm (inf if the step's matrix is singular)."""
    f0, J, G, piv, U, ft, ftmp, zt = w.f0, w.J, w.G, w.piv, w.U, w.ft, w.ftmp, w.zt
    n = z.size
    if need_jac:  # at the step's start (kept over rejections)
        jacobian_of(z, d, load(t, d.lt, d.lf, False), J, zt, ftmp)
    # the load's rate (piecewise linear in time: exact by a difference inside the piece)
    for j in range(n):
        ft[j] = 0.0
    if d.lt.size > 0:
        dt = 0.5 * (t_stop - t)
        rhs_of(t + dt, z, d, True, ftmp, w.auxj)
        for j in range(n):
            ft[j] = (ftmp[j] - f0[j]) / dt
    gi = 1.0 / (hh * _RG)
    for r in range(n):
        for c in range(n):
            G[r, c] = -J[r, c]
        G[r, r] += gi
    if not lu_factor(G, piv):
        return np.inf
    for s in range(6):
        if s == 0:
            for j in range(n):
                ftmp[j] = f0[j]
        else:
            for j in range(n):
                a = z[j]
                for r in range(s):
                    a += _RA[s, r] * U[r, j]
                zt[j] = a
            rhs_of(t + _RALPHA[s] * hh, zt, d, True, ftmp, w.auxj)
        for j in range(n):
            b = ftmp[j] + hh * _RGAMMA[s] * ft[j]
            for r in range(s):
                b += _RC[s, r] / hh * U[r, j]
            U[s, j] = b
        lu_apply(G, piv, U[s])
    err = 0.0
    for j in range(n):
        a = z[j]
        for r in range(6):
            a += _RM[r] * U[r, j]
        w.znew[j] = a
        sc = scale[j] + rtol * max(abs(z[j]), abs(a))
        q = U[5, j] / sc
        err += q * q
    return math.sqrt(err / n)
