r"""The physical drive simulated: current limit, spool stop, orifices, chambers, friction.

The nonlinear model of the drive whose linearisation is :func:`ehsd.model.physical.derive`
(same parameters, same operating point), for the step of the control voltage that the
linear study idealises.  State ``z = (x_l, i, x, w, p_A, p_B, v, y, z_f)``:

* the correcting link ``x_l`` (its realisation, driven by the error
  :math:`e = e_0 + \Delta U - k_{fb}(y - y_0) - u_f`) and the additional feedback
  ``z_f`` (from the velocity or the acceleration), as in the linear scheme;
* the electronic block's current command :math:`i_c = k_{eb}\,w_c` limited to
  :math:`\pm I_{max}` ahead of the control winding, :math:`T_{cw}\dot i = \mathrm{sat}(i_c) - i`;
* the spool, normalised to its stroke at ``I_N``:
  :math:`T_{2a}^2\ddot x + T_{1a}\dot x + x = i/I_N` with ``w = T_2a dx/dt``, held at its
  stop :math:`|x| \le \hat x_{max}` (a limited integrator: it stays there while pushed
  outwards, its velocity set to 0);
* four lands, critical centre: for ``x >= 0`` :math:`q_A = K_vx\varphi(p_s-p_A)`,
  :math:`q_B=-K_vx\varphi(p_B-p_t)` (mirrored for ``x < 0``), :math:`K_v=Q_N/\sqrt{\Delta p_N/2}`,
  with the land law :math:`\varphi` of :func:`ehsd.model.physical.orifice` (laminar below
  ``dp_lam``) and the null leakage :math:`K_c(p_s+p_t-2p)` of each chamber;
* the chambers, :math:`V_A=V_{0A}+A_Ay`, :math:`V_B=V_{0B}+A_B(L-y)`:
  :math:`\frac{V_A}{\beta}\dot p_A=q_A-A_Av-C_{ip}(p_A-p_B)-C_{ep}p_A` and its twin; this is
  the mass balance of an oil whose density follows :math:`d\rho/\rho = dp/\beta_e`.  The
  absolute pressure cannot fall below 0: below 10 % of ``p_atm`` absolute the bulk
  modulus falls smoothly to (nearly) 0 (gas comes out of the oil), so the pressure
  stays physical; a response that enters that band is flagged as cavitating;
* the mass: :math:`m\dot v=A_Ap_A-A_Bp_B-bv-F_f(v)-F_L-\Delta F_L(t)+F_{stop}`, friction
  :math:`F_f=(F_c+(F_s-F_c)e^{-(v/v_s)^2})\tanh(v/v_{reg})` (regularised: smooth at rest,
  no stick–slip states), elastic, critically damped end stops of stiffness ``k_stop``.

The step starts from the operating point (:func:`ehsd.model.physical.operating_point`) at
``y_0 = (L - Δy)/2``, so that the travel is centred on mid-stroke, and aims at
:math:`y_{ss}=y_0+\Delta U/k_{fb}`.  An ideal derivative (a link with ``T_in = 0``) meets a
step with an impulse: the current limit leaves nothing of it; with the limit lifted it
becomes the jump of the winding's current that the linear model has.

The integrator is an adaptive, linearly implicit, L-stable Rosenbrock scheme (Rodas4,
with the model's analytic Jacobian), compiled and run in parallel over designs
(:mod:`ehsd.compute._nonlinear_kernel`): the stiff modes of the spool and of a link's
small inertia do not limit its steps.  An explicit Dormand–Prince 5(4) scheme beside it
(``method="dopri5"``) is the tests' cross-check.  The figures are followed inside both,
their events located on each step's Hermite interpolant.  :func:`reference_rhs` exposes
the same equations to scipy's ``solve_ivp`` (the tests' reference).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ehsd.compute import _nonlinear_figures as fig_slots
from ehsd.compute import _nonlinear_kernel as kern
from ehsd.compute import _nonlinear_model as model
from ehsd.errors import ParameterError
from ehsd.model.links import LINK_TYPES, Link
from ehsd.model.physical import PhysicalDrive, operating_point
from ehsd.model.records import FloatArray

__all__ = [
    "NONLINEAR_KINDS",
    "LoadForce",
    "NonlinearFigures",
    "NonlinearResponse",
    "nonlinear_step",
    "reference_rhs",
    "state_names",
]


#: The kinds the nonlinear model has (:attr:`ehsd.Link.nonlinear`), in the registry's order.
NONLINEAR_KINDS: tuple[str, ...] = tuple(
    k for k, c in LINK_TYPES.items() if c.nonlinear and c.entry != "drive"
)
NONLINEAR = ", ".join(NONLINEAR_KINDS)


@dataclass(frozen=True)
class LoadForce:
    """A change of the load force in time, on top of the operating point's ``F_L`` [N].

    A table of ``times`` [s] and ``forces`` [N]: 0 before the first time, linear between
    the points, the last value after; a repeated time is a step.

    Examples
    --------
    >>> LoadForce.step(2000.0, at=0.5).times, LoadForce.constant(100.0).forces
    ((0.5, 0.5), (100.0,))
    """

    times: tuple[float, ...] = ()
    forces: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        t, f = np.asarray(self.times, float), np.asarray(self.forces, float)
        if t.shape != f.shape or t.ndim != 1:
            raise ParameterError(
                "load.table", (self.times, self.forces), "times and forces of one length"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(f))):
            raise ParameterError("load.table", (self.times, self.forces), "finite times and forces")
        if t.size and (t[0] < 0 or np.any(np.diff(t) < 0)):
            raise ParameterError("load.table", self.times, "times >= 0 in increasing order")

    @classmethod
    def constant(cls, force: float) -> LoadForce:
        """A force added from t = 0 on."""
        return cls((0.0,), (float(force),))

    @classmethod
    def step(cls, force: float, at: float) -> LoadForce:
        """A force added from time ``at`` on."""
        return cls((float(at), float(at)), (0.0, float(force)))


def state_names(link_order: int, feedback_order: int = 0) -> tuple[str, ...]:
    """Names of the nonlinear model's states, in order."""
    return (
        *(f"link{j}" for j in range(link_order)),
        "i",
        "x",
        "w",
        "p_A",
        "p_B",
        "v",
        "y",
        *(f"fb{j}" for j in range(feedback_order)),
    )


@dataclass(frozen=True, eq=False)
class NonlinearFigures:
    """Figures of the nonlinear step responses of a batch (arrays of the batch's shape).

    Attributes
    ----------
    settling_time
        Last entry into the band around ``y_ss`` [s]; NaN if not settled by ``t_end``.
    overshoot
        Largest excursion beyond ``y_ss`` [% of Δy]; 0 below the integrator's resolution,
        ``10 rtol`` of Δy.
    back_travel
        Largest travel against the direction of the step after a forward motion [m]; 0
        below ``10 rtol`` of Δy.
    rise_time
        10 % to 90 % of Δy [s] (NaN if 90 % is not reached).
    peak_current, peak_command
        Largest coil current and largest current the block asked for [A].
    command_change
        Largest change of the command from the current that held the drive at rest [A].
    saturated_time
        Time the command spent beyond the current limit [s].
    peak_flow
        Largest flow through the valve into or out of a chamber [m^3/s].
    peak_velocity
        Largest piston speed [m/s].
    p_min, p_max
        Lowest and highest chamber pressure [Pa], gauge.
    cavitation
        A chamber's absolute pressure fell into the cavitation band.
    final_error
        ``y(t_end) - y_ss`` [m].
    steps
        Integration steps taken.
    failed
        The integrator stopped at its step limit before ``t_end``.
    t_end
        The simulated span [s].
    """

    settling_time: FloatArray
    overshoot: FloatArray
    back_travel: FloatArray
    rise_time: FloatArray
    peak_current: FloatArray
    peak_command: FloatArray
    command_change: FloatArray
    saturated_time: FloatArray
    peak_flow: FloatArray
    peak_velocity: FloatArray
    p_min: FloatArray
    p_max: FloatArray
    cavitation: np.ndarray
    final_error: FloatArray
    steps: np.ndarray
    failed: np.ndarray
    t_end: FloatArray

    def item(self, i: int = 0) -> dict[str, float | bool]:
        """One design's figures as plain numbers."""
        out: dict[str, float | bool] = {}
        for name in self.__dataclass_fields__:
            v = np.asarray(getattr(self, name)).ravel()[i]
            out[name] = bool(v) if v.dtype == bool else float(v)
        return out


@dataclass(frozen=True, eq=False)
class NonlinearResponse:
    """Sampled states of a batch of nonlinear responses.

    Attributes
    ----------
    t
        Sample times [s], shape (K,).
    states
        Shape ``(N, K, n)``: the states named by ``names`` (SI units).
    names
        State names (:func:`state_names`).
    y0, y_ss
        Start and aim of the piston's position [m], shape (N,).
    """

    t: FloatArray
    states: FloatArray
    names: tuple[str, ...]
    y0: FloatArray
    y_ss: FloatArray

    def state(self, name: str) -> FloatArray:
        """One state, shape (N, K)."""
        return self.states[:, :, self.names.index(name)]

    @property
    def dy(self) -> FloatArray:
        """Piston displacement from the start, Δy [m], shape (N, K)."""
        return self.state("y") - self.y0[:, None]


@dataclass(frozen=True)
class _Prepared:
    P: FloatArray
    LA: FloatArray
    LB: FloatArray
    LC: FloatArray
    LD: FloatArray
    FA: FloatArray
    FB: FloatArray
    FC: FloatArray
    FD: FloatArray
    fsig: int
    z0: FloatArray
    scale: FloatArray
    y_ss: FloatArray
    t_end: FloatArray


#: The parameter slots that the flat drive's values fill as they are, ``slot:value``.
_AS_IS = (
    "PS:p_s PT:p_t PATM:p_atm BETA:beta_e DPLAM:dp_lam KC:K_c IN:I_N IMAX:I_max XMAX:x_max"
    " TCW:T_cw AA:A_A AB:A_B L:stroke VDA:V_dA VDB:V_dB CIP:C_ip CEP:C_ep KSTOP:k_stop M:m"
    " B:b FC:F_c VS:v_s VREG:v_reg FL:F_L KFB:k_fb KEB:k_eb"
)


def _params(p: dict[str, FloatArray]) -> FloatArray:
    """The kernel's parameter rows from a flat physical drive."""
    n = p["p_s"].size
    P = np.zeros((n, model.N_P))
    for item in _AS_IS.split():
        slot, name = item.split(":")
        P[:, getattr(model, f"P_{slot}")] = p[name]
    P[:, model.P_KV] = p["Q_N"] / np.sqrt(p["dp_N"] / 2.0)
    P[:, model.P_T2A] = 1.0 / (2 * math.pi * p["f_v"])
    P[:, model.P_T1A] = 2.0 * p["zeta_v"] * P[:, model.P_T2A]
    P[:, model.P_FS] = np.maximum(p["F_s"], p["F_c"])
    return P


def _prepare(
    physical: PhysicalDrive,
    link: Link,
    step: FloatArray,
    *,
    limit_current: bool,
    t_end: float | None,
    rtol: float,
    y_start: float | None = None,
) -> _Prepared:
    """Kernel inputs for a flat batch of one link structure."""
    n = step.size
    p = {k: np.broadcast_to(v, (n,)).copy() for k, v in physical.flat().items()}
    phys = PhysicalDrive(**p)
    flat = link.take(np.arange(n), (n,)) if link.size != n or link.shape != (n,) else link
    real = flat.realise()
    m = real.A.shape[-1]
    LA = np.broadcast_to(real.A, (n, m, m)).copy()
    LB = np.broadcast_to(real.B, (n, m)).copy()
    LC = np.broadcast_to(real.C, (n, m)).copy()
    LD = np.broadcast_to(real.D, (n,)).copy()
    LE = np.broadcast_to(real.E, (n,)).copy()
    fb = flat.feedback_block()
    if fb is None:
        mf, fsig = 0, 0
        FA, FB, FC, FD = np.zeros((n, 0, 0)), np.zeros((n, 0)), np.zeros((n, 0)), np.zeros(n)
    else:
        mf = fb.A.shape[-1]
        fsig = 1 if fb.signal == "velocity" else 2
        FA = np.broadcast_to(fb.A, (n, mf, mf)).copy()
        FB = np.broadcast_to(fb.B, (n, mf)).copy()
        FC = np.broadcast_to(fb.C, (n, mf)).copy()
        FD = np.broadcast_to(fb.D, (n,)).copy()
    dy = step / p["k_fb"]
    if np.any(np.abs(dy) > 0.98 * p["stroke"]):
        bad = int(np.flatnonzero(np.abs(dy) > 0.98 * p["stroke"])[0])
        raise ParameterError(
            "input.step",
            float(step[bad]),
            f"a step whose travel ΔU/k_fb = {dy[bad]:.4g} m fits in the stroke "
            f"{p['stroke'][bad]:.4g} m",
        )
    y0 = (p["stroke"] - dy) / 2.0 if y_start is None else np.full(n, float(y_start))
    if np.any((y0 + dy < 0) | (y0 + dy > p["stroke"]) | (y0 < 0) | (y0 > p["stroke"])):
        raise ParameterError(
            "y_start",
            float(y0[0]),
            f"a start from which the travel {dy[0]:.4g} m stays in the stroke",
        )
    op = operating_point(phys, y0)
    P = _params(p)
    # the link at rest: A x + B e0 = 0 and C x + D e0 = i0/k_eb
    u0 = p["I_N"] * op.x / p["k_eb"]
    xl0 = np.zeros((n, m))
    e0 = np.zeros(n)
    for j in range(n):
        M = np.zeros((m + 1, m + 1))
        M[:m, :m] = LA[j]
        M[:m, m] = LB[j]
        M[m, :m] = LC[j]
        M[m, m] = LD[j]
        rhs = np.zeros(m + 1)
        rhs[m] = u0[j]
        if abs(u0[j]) > 0:
            sol = np.linalg.lstsq(M, rhs, rcond=None)[0]
            xl0[j], e0[j] = sol[:m], sol[m]
    P[:, model.P_E0] = e0
    P[:, model.P_Y0] = y0
    P[:, model.P_DU] = step
    P[:, model.P_LIMIT] = 1.0 if limit_current else 0.0
    P[:, model.P_E] = LE
    nz = m + 7 + mf
    z0 = np.zeros((n, nz))
    z0[:, :m] = xl0
    i0 = p["I_N"] * op.x
    z0[:, m] = i0
    if not limit_current:  # the ideal derivative's impulse becomes a jump of the current
        z0[:, m] += p["k_eb"] * LE * step / p["T_cw"]
    z0[:, m + 1] = op.x
    z0[:, m + 3] = op.p_A
    z0[:, m + 4] = op.p_B
    z0[:, m + 6] = y0
    # error scales of the states: the small-signal sizes of this step
    v_max = phys.Q_max / p["A_A"]
    s_i = np.minimum(p["k_eb"] * np.abs(step), p["I_max"] if limit_current else np.inf)
    s_i = np.maximum(s_i, 1e-9 * p["I_N"])
    s_v = np.minimum(
        v_max,
        np.abs(dy) * p["k_eb"] * phys.K_v * np.sqrt(p["p_s"] / 2) * p["k_fb"] / p["I_N"] / p["A_A"],
    )
    s_v = np.maximum(s_v, 1e-12)
    V_t = p["V_dA"] + p["V_dB"] + p["A_A"] * y0 + p["A_B"] * (p["stroke"] - y0)
    omega = np.sqrt(4 * p["beta_e"] * p["A_A"] ** 2 / (V_t * p["m"]))
    s_p = np.minimum(p["p_s"], p["m"] * s_v * omega / p["A_A"] + 1e-6 * p["p_s"] * 0)
    s_p = np.maximum(s_p, 1e-3)
    scale = np.zeros((n, nz))
    scale[:, :m] = (np.abs(step) + np.abs(e0))[:, None]
    scale[:, m] = s_i
    scale[:, m + 1] = s_i / p["I_N"]
    scale[:, m + 2] = s_i / p["I_N"]
    scale[:, m + 3] = s_p
    scale[:, m + 4] = s_p
    scale[:, m + 5] = s_v
    scale[:, m + 6] = np.maximum(np.abs(dy), 1e-12)
    scale[:, m + 7 :] = np.abs(step)[:, None] + 1e-12
    scale *= rtol
    if t_end is None:
        # the slew at the rate limit, then the small-signal settling of the loop
        D = (
            p["k_eb"]
            * phys.K_v
            * np.sqrt((p["p_s"] - p["p_t"]) / 2)
            * p["k_fb"]
            / (p["I_N"] * p["A_A"])
        )
        opening = np.minimum(p["I_max"] / p["I_N"], p["x_max"]) if limit_current else p["x_max"]
        v_slew = phys.K_v * opening * np.sqrt((p["p_s"] - p["p_t"]) / 2) / p["A_A"]
        te = 2.5 * np.abs(dy) / v_slew + 25.0 / D
    else:
        te = np.full(n, float(t_end))
    return _Prepared(P, LA, LB, LC, LD, FA, FB, FC, FD, fsig, z0, scale, y0 + dy, te)


def nonlinear_step(
    physical: PhysicalDrive,
    link: Link,
    step: ArrayLike,
    *,
    band: float = 0.02,
    t_end: float | None = None,
    limit_current: bool = True,
    load: LoadForce | None = None,
    rtol: float = 1e-7,
    samples: int = 0,
    max_steps: int = 2_000_000,
    y_start: float | None = None,
    method: str = "rosenbrock",
) -> tuple[NonlinearFigures, NonlinearResponse | None]:
    r"""Step responses of the nonlinear drive for a batch of designs.

    Parameters
    ----------
    physical
        The physical drive (a scalar record or a batch).
    link
        The correcting link (a batch of one structure, broadcast with ``physical`` and
        ``step``); series links and the additional feedbacks.
    step
        Height of the control-voltage step ΔU [V] (scalar or per design).
    band
        Settling band, fraction of Δy [-].
    t_end
        Simulated span [s]; default: 2.5 times the slew at the rate limit
        :math:`Q_{max}/A_A` plus 25 time constants :math:`1/D_{EHSD}` of the loop.
    limit_current
        Apply the current limit ``I_max`` (False: the linear study's unlimited block).
    load
        A change of the load force during the response (default none).
    rtol
        Relative tolerance of the integrator (absolute tolerances follow the small-signal
        size of each state for this step).
    samples
        Number of output samples on ``[0, t_end]`` (0: figures only).
    max_steps
        Integration steps allowed per design.
    y_start
        Position the step starts from [m] (default: the travel centred on mid-stroke).
    method
        ``"rosenbrock"`` (default: the linearly implicit, L-stable Rodas4 with the analytic
        Jacobian of the model, whose steps the stiff spool and link modes do not limit) or
        ``"dopri5"`` (explicit Dormand–Prince 5(4), held to about 3.4 ms steps by the
        spool's mode: the cross-check of the tests).

    Returns
    -------
    (NonlinearFigures, NonlinearResponse or None)
        The figures (arrays of the broadcast shape) and, with ``samples > 0``, the
        sampled states (flat over the batch).
    """
    if link.entry == "drive" or not link.nonlinear:
        raise ParameterError("link", link.kind, f"a kind of the nonlinear model ({NONLINEAR})")
    if method not in ("dopri5", "rosenbrock"):
        raise ParameterError("method", method, '"dopri5" or "rosenbrock"')
    solver = kern.integrate if method == "dopri5" else kern.integrate_rosenbrock
    step_arr = np.asarray(step, dtype=float)
    shape = np.broadcast_shapes(physical.shape, link.shape, step_arr.shape)
    n = int(np.prod(shape, dtype=np.int64))
    if not np.all(np.isfinite(step_arr)) or np.any(step_arr == 0):
        raise ParameterError("input.step", float(step_arr.ravel()[0]), "a finite voltage != 0")
    flat_phys = physical.take(np.arange(n), shape) if physical.shape != (n,) else physical
    flat_link = link.take(np.arange(n), shape)
    flat_step = np.broadcast_to(step_arr, shape).ravel().copy()
    load = LoadForce() if load is None else load
    lt = np.asarray(load.times, float)
    lf = np.asarray(load.forces, float)
    codes = np.broadcast_to(flat_link.structure(), (n,))
    figs = np.full((n, fig_slots.N_F), np.nan)
    te_all = np.zeros(n)
    y0_all = np.zeros(n)
    yss_all = np.zeros(n)
    out_states = None
    names: tuple[str, ...] = ()
    if samples > 0 and np.unique(codes).size > 1:
        raise ParameterError("link", "several structures", "one structure for sampled output")
    for code in np.unique(codes):
        idx = np.flatnonzero(codes == code)
        prep = _prepare(
            flat_phys.take(idx, (n,)),
            flat_link.take(idx, (n,)),
            flat_step[idx],
            limit_current=limit_current,
            t_end=t_end,
            rtol=rtol,
            y_start=y_start,
        )
        f, te, out_t, out_z = _integrate(solver, prep, band, rtol, lt, lf, samples, max_steps)
        figs[idx] = f
        te_all[idx] = te
        y0_all[idx] = prep.P[:, model.P_Y0]
        yss_all[idx] = prep.y_ss
        if samples > 0:
            out_states = (out_t, out_z)
            names = state_names(prep.LA.shape[1], prep.FA.shape[1])
    figures = _figures(figs, shape, rtol, te_all, y0_all, yss_all)
    response = None
    if out_states is not None:
        response = NonlinearResponse(out_states[0], out_states[1], names, y0_all, yss_all)
    return figures, response


def _integrate(
    solver: Callable[..., None],
    prep: _Prepared,
    band: float,
    rtol: float,
    lt: FloatArray,
    lf: FloatArray,
    samples: int,
    max_steps: int,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Run the kernel on one structure's prepared batch: its figures' rows, spans, and
    the sample times and samples (none without ``samples``)."""
    k, nz = prep.z0.shape
    if samples > 0:
        span = float(np.max(prep.t_end))
        te = np.full(k, span)
        out_t = np.linspace(0.0, span, samples)
        out_z = np.zeros((k, samples, nz))
    else:
        te = prep.t_end
        out_t = np.zeros(0)
        out_z = np.zeros((1, 0, nz))
    f = np.full((k, fig_slots.N_F), np.nan)
    solver(
        prep.P,
        prep.LA,
        prep.LB,
        prep.LC,
        prep.LD,
        prep.FA,
        prep.FB,
        prep.FC,
        prep.FD,
        prep.fsig,
        prep.z0,
        prep.scale,
        prep.y_ss,
        float(band),
        te,
        float(rtol),
        lt,
        lf,
        out_t,
        out_z,
        f,
        int(max_steps),
    )
    return f, te, out_t, out_z


def _figures(
    figs: FloatArray,
    shape: tuple[int, ...],
    rtol: float,
    te_all: FloatArray,
    y0_all: FloatArray,
    yss_all: FloatArray,
) -> NonlinearFigures:
    """The kernel's figure rows of the batch as :class:`NonlinearFigures` of ``shape``."""

    def col(j: int) -> FloatArray:
        return figs[:, j].reshape(shape)

    t90, t10 = col(fig_slots.F_T90), col(fig_slots.F_T10)
    # below the integrator's resolution (10 rtol of the travel) an excursion is not one
    travel = np.abs(yss_all - y0_all).reshape(shape)
    over = col(fig_slots.F_OVER)
    over = np.where(over <= 1e3 * rtol, 0.0, over)
    back = col(fig_slots.F_BACK)
    back = np.where(back <= 10.0 * rtol * travel, 0.0, back)
    return NonlinearFigures(
        settling_time=col(fig_slots.F_TS),
        overshoot=over,
        back_travel=back,
        rise_time=np.where((t90 >= 0) & (t10 >= 0), t90 - t10, np.nan),
        peak_current=col(fig_slots.F_IPEAK),
        peak_command=col(fig_slots.F_ICMD),
        command_change=col(fig_slots.F_DCMD),
        saturated_time=col(fig_slots.F_TSAT),
        peak_flow=col(fig_slots.F_QPEAK),
        peak_velocity=col(fig_slots.F_VPEAK),
        p_min=col(fig_slots.F_PMIN),
        p_max=col(fig_slots.F_PMAX),
        cavitation=col(fig_slots.F_CAV) > 0,
        final_error=col(fig_slots.F_YEND) - yss_all.reshape(shape),
        steps=col(fig_slots.F_STEPS).astype(np.int64),
        failed=col(fig_slots.F_FAIL) > 0,
        t_end=te_all.reshape(shape),
    )


def reference_rhs(
    physical: PhysicalDrive,
    link: Link,
    step: float,
    *,
    limit_current: bool = True,
    load: LoadForce | None = None,
    y_start: float | None = None,
) -> tuple[Callable[[float, FloatArray], FloatArray], FloatArray, float]:
    """The same equations for one design as ``f(t, z)`` for :func:`scipy.integrate.solve_ivp`.

    Returns ``(f, z0, y_ss)``.  The spool's stop is not a smooth right-hand side: compare
    with responses that do not reach it.
    """
    prep = _prepare(
        physical.take([0], (1,)) if physical.size == 1 else physical,
        link.take([0], (1,)),
        np.array([float(step)]),
        limit_current=limit_current,
        t_end=1.0,
        rtol=1e-8,
        y_start=y_start,
    )
    load = LoadForce() if load is None else load
    lt = np.asarray(load.times, float)
    lf = np.asarray(load.forces, float)
    aux = np.zeros(5)
    args = (
        prep.P[0],
        prep.LA[0],
        prep.LB[0],
        prep.LC[0],
        float(prep.LD[0]),
        prep.FA[0],
        prep.FB[0],
        prep.FC[0],
        float(prep.FD[0]),
        prep.fsig,
    )

    def f(t: float, z: FloatArray) -> FloatArray:
        dz = np.zeros(z.size)
        model.rhs(float(t), np.ascontiguousarray(z, dtype=float), *args, lt, lf, False, dz, aux)
        return dz

    return f, prep.z0[0].copy(), float(prep.y_ss[0])
