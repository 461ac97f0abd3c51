"""The nonlinear drive against independent references (issue 10, section 2).

* its Jacobian at the operating point (finite differences of the compiled right-hand
  side) against the derived linear model: the analytic chamber linearisation of
  :func:`ehsd.model.physical.linear_cylinder`, and the closed loop of the paper's
  structure built from the derived nine parameters (:mod:`ehsd.model.scheme`);
* a small step against the exact linear response and figures of :mod:`ehsd.compute`;
* a saturated step against the closed-form plateau velocity Q_max/A;
* the mass balance of each chamber, with flows recomputed by the numpy valve law of
  :mod:`ehsd.model.physical` (not the compiled one);
* the batched integrator against scipy's ``solve_ivp`` (Radau, tight tolerances).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import simpson, solve_ivp

from ehsd.compute.nonlinear import LoadForce, nonlinear_step, reference_rhs
from ehsd.compute.quality import step_quality
from ehsd.compute.simulation import step_response
from ehsd.model.links import PID, AccelerationFeedback, LeadLag, NoLink, RealPD, VelocityFeedback
from ehsd.model.physical import derive, linear_cylinder, operating_point, physical_preset
from ehsd.model.scheme import closed_loop
from ehsd.model.valve_cylinder import _valve_flows

PAPER = physical_preset("paper")
#: A drive that is not the paper's: asymmetric cylinder off its symmetric point, valve and
#: cylinder leakage, a load force (the operating point then has an open spool).
OTHER = PAPER.replace(
    A_B=0.6 * 9.15e-3, V_dB=1.5e-4, K_c=2e-12, C_ep=1e-13, F_L=2.0e4, b=3e4, C_ip=4e-11
)

LINKS = [
    NoLink(),
    RealPD(k=6.0, T=0.04, T_in=0.0),
    RealPD(k=5.3, T=0.05, T_in=2.62e-4),
    LeadLag(k=2.0, T_1=0.05, T_2=0.005),
    PID(k_p=1.5, k_i=0.5, k_d=0.01, T_f=1e-3),
    VelocityFeedback(k=1.0, k_v=2.0, T_v=0.005),
    AccelerationFeedback(k=1.0, k_a=0.01, T_a=0.005),
]


def _order(link):
    return link.take([0], (1,)).realise().A.shape[-1]


def _jacobian(f, z0, scale):
    n = z0.size
    J = np.empty((n, n))
    for j in range(n):
        h = 1e-6 * scale[j]
        zp, zm = z0.copy(), z0.copy()
        zp[j] += h
        zm[j] -= h
        J[:, j] = (f(0.0, zp) - f(0.0, zm)) / (2 * h)
    return J


def _state_scales(z0, physical):
    s = np.abs(z0).copy()
    s[s == 0] = 1.0
    return s


@pytest.mark.parametrize("drive", [PAPER, OTHER], ids=["paper", "asymmetric-loaded"])
def test_chamber_jacobian_equals_the_analytic_linearisation(drive):
    """Central differences of the compiled model's chambers and mass = linear_cylinder."""
    f, z0, _ = reference_rhs(drive, NoLink(), 1e-9, limit_current=False)
    op = operating_point(drive, z0[6:7])
    M, g = linear_cylinder(drive, op)
    J = _jacobian(f, z0, _state_scales(z0, drive))
    # states of the nonlinear model without a link: i, x, w, p_A, p_B, v, y
    sub = J[np.ix_([3, 4, 5, 6], [3, 4, 5, 6])]
    assert np.allclose(sub, M[0], rtol=1e-6, atol=1e-6 * np.max(np.abs(M[0]), axis=1)[:, None])
    assert np.allclose(J[[3, 4, 5, 6], 1], g[0], rtol=1e-6)


def _frequency_response(A, B, C, w, B_rate=None):
    """C (jwI - A)^-1 (B + jw B_rate): B_rate is the input's derivative's column."""
    n = A.shape[0]
    Bd = np.zeros(n) if B_rate is None else B_rate
    return np.array([C @ np.linalg.solve(1j * x * np.eye(n) - A, B + 1j * x * Bd) for x in w])


@pytest.mark.parametrize("link", LINKS, ids=lambda link: link.kind)
def test_closed_loop_jacobian_equals_the_derived_linear_model(link):
    """The nonlinear loop linearised numerically has the transfer function ΔU → y of the
    paper's structure with the derived parameters, to 1e-6."""
    mid = float(PAPER.stroke) / 2
    f, z0, _ = reference_rhs(PAPER, link, 1e-9, limit_current=False, y_start=mid)
    J = _jacobian(f, z0, _state_scales(z0, PAPER))
    fp, _, _ = reference_rhs(PAPER, link, 1e-3, limit_current=False, y_start=mid)
    fm, _, _ = reference_rhs(PAPER, link, -1e-3, limit_current=False, y_start=mid)
    B = (fp(0.0, z0) - fm(0.0, z0)) / 2e-3
    n = z0.size
    C = np.zeros(n)
    C[_order(link) + 6] = 1.0  # y
    # an ideal derivative E acts on dΔU/dt: the winding's current jumps by k_eb E ΔU/T_cw
    Bd = np.zeros(n)
    Bd[_order(link)] = (
        float(PAPER.k_eb) * float(link.take([0], (1,)).realise().E[0]) / float(PAPER.T_cw)
    )
    lin = closed_loop(derive(PAPER).drive, link)
    w = np.logspace(0, 4, 25)
    got = _frequency_response(J, B, C, w, Bd)
    want = _frequency_response(lin.A[0], lin.B[0], lin.C[0], w) + lin.D[0]
    assert np.max(np.abs(got - want) / np.abs(want)) < 1e-6


@pytest.mark.parametrize(
    ("link", "limit"),
    [(NoLink(), True)] + [(link, False) for link in LINKS[1:]],
    ids=lambda v: getattr(v, "kind", str(v)),
)
def test_small_step_gives_the_linear_figures(link, limit):
    """1e-4 of the paper's 27 V: settling time within 0.5 %, response within 1e-3 RMS."""
    step = 27e-4
    fig, resp = nonlinear_step(PAPER, link, step, limit_current=limit, samples=4001, rtol=1e-9)
    drive = derive(PAPER).drive
    lin = step_response(drive, link, step=step, t=resp.t)
    y_lin = np.asarray(lin.y).ravel()
    rms = np.sqrt(np.mean((resp.dy[0] - y_lin) ** 2) / np.mean(y_lin**2))
    assert rms < 1e-3
    t_lin = float(step_quality(drive, link, step=step).settling_time)
    assert abs(float(fig.settling_time) - t_lin) <= 5e-3 * t_lin


def test_large_step_is_rate_limited_at_q_max_over_a():
    """Without leakage and friction the plateau is Q_max/A, Q_max = (Q_N I_max/I_N)·
    sqrt((p_s - p_t)/dp_N), to 1 %; the current saturates for most of the travel."""
    drive = PAPER.replace(b=0.0, C_ip=0.0, K_c=0.0)
    fig, resp = nonlinear_step(drive, NoLink(), 27.0, samples=2001)
    q_max = float(drive.Q_N * drive.I_max / drive.I_N * math.sqrt(drive.p_s / drive.dp_N))
    v = resp.state("v")[0]
    mid = (resp.dy[0] > 0.25 * 0.3) & (resp.dy[0] < 0.25 * 0.7)
    assert np.all(np.abs(v[mid] / (q_max / float(drive.A_A)) - 1) < 0.01)
    assert float(fig.peak_current) == pytest.approx(float(drive.I_max), rel=1e-9)
    assert float(fig.saturated_time) > 0.8 * float(fig.settling_time)


def test_plateau_with_leakage_and_friction_is_the_closed_form_balance():
    """With viscous friction b and piston leakage C_ip the plateau solves
    A v + C_ip p_L = K_v sqrt((p_s - p_L)/2), p_L = b v / A (symmetric cylinder)."""
    _, resp = nonlinear_step(PAPER, NoLink(), 27.0, samples=2001)
    A, b, C = float(PAPER.A_A), float(PAPER.b), float(PAPER.C_ip)
    K = float(PAPER.K_v)
    v = 0.05
    for _ in range(100):  # fixed point of the balance
        p_L = b * v / A
        v = (K * math.sqrt((float(PAPER.p_s) - p_L) / 2) - C * p_L) / A
    vel = resp.state("v")[0]
    mid = (resp.dy[0] > 0.25 * 0.3) & (resp.dy[0] < 0.25 * 0.7)
    assert np.all(np.abs(vel[mid] / v - 1) < 0.01)


@pytest.mark.parametrize("drive", [PAPER, OTHER], ids=["paper", "asymmetric-loaded"])
def test_mass_balance_of_each_chamber(drive):
    """∫ ρ(p) Q_net dt = ρ(p) V at the end minus at the start, ρ = ρ0 exp(p/β_e): the
    oil the valve delivered is the chamber's volume change plus what it compressed."""
    fig, resp = nonlinear_step(drive, NoLink(), 3.0, samples=40001, t_end=0.6, rtol=1e-11)
    assert not bool(fig.cavitation)
    t = resp.t
    x, pA, pB, y = (resp.state(n)[0] for n in ("x", "p_A", "p_B", "y"))
    qA, qB = _valve_flows(drive, x, pA, pB)
    leak = float(drive.C_ip) * (pA - pB)
    netA = qA - leak - float(drive.C_ep) * pA
    netB = qB + leak - float(drive.C_ep) * pB
    beta = float(drive.beta_e)
    VA = float(drive.V_dA) + float(drive.A_A) * y
    VB = float(drive.V_dB) + float(drive.A_B) * (float(drive.stroke) - y)
    for net, p, V in ((netA, pA, VA), (netB, pB, VB)):
        rho = np.exp((p - p[0]) / beta)
        delivered = simpson(rho * net, x=t)
        stored = rho[-1] * V[-1] - V[0]
        assert delivered == pytest.approx(stored, rel=1e-6)


def test_batched_integrator_agrees_with_solve_ivp():
    """A step that saturates the current (the spool stays off its stop): y(t) of the
    compiled Dormand–Prince batch equals LSODA at tight tolerances to 1e-6 of Δy."""
    drive = PAPER.replace(x_max=1.5)
    link = RealPD(k=5.0, T=0.03, T_in=1e-3)
    step = 2.0
    f, z0, y_ss = reference_rhs(drive, link, step)
    t = np.linspace(0.0, 0.4, 401)
    atol = 1e-14 * np.maximum(np.abs(z0), 1e-3)
    ref = solve_ivp(f, (0.0, 0.4), z0, method="LSODA", t_eval=t, rtol=1e-11, atol=atol)
    assert ref.success
    fig, resp = nonlinear_step(drive, link, step, t_end=0.4, samples=401, rtol=1e-10)
    dy = y_ss - z0[7]
    y_nl = resp.state("y")[0]
    assert np.max(np.abs(y_nl - ref.y[7])) < 1e-6 * abs(dy)
    assert float(fig.peak_command) > float(drive.I_max)  # it did saturate
    assert np.max(np.abs(resp.state("x")[0])) < 1.5  # and missed the stop


def test_spool_stays_within_its_stop_and_a_load_step_has_the_static_deflection():
    """The spool never passes x_max; a load step at rest deflects the piston by the
    closed-form static error: the leakage C_ip ΔF/A must flow through the valve, which
    needs the spool at x = C_ip p_L / (K_v sqrt((p_s - p_L)/2)), i.e. an error voltage
    x I_N / k_eb, i.e. Δy = -x I_N / (k_eb k_fb)."""
    dF = 2e4
    _, resp = nonlinear_step(PAPER, NoLink(), 27.0, samples=4001, load=LoadForce.step(dF, at=8.0))
    assert np.max(np.abs(resp.state("x")[0])) <= float(PAPER.x_max) * (1 + 1e-12)
    y = resp.dy[0]
    before = y[np.searchsorted(resp.t, 8.0) - 1]
    p_L = dF / float(PAPER.A_A)
    x = float(PAPER.C_ip) * p_L / (float(PAPER.K_v) * math.sqrt((float(PAPER.p_s) - p_L) / 2))
    want = -x * float(PAPER.I_N) / (float(PAPER.k_eb) * float(PAPER.k_fb))
    assert y[-1] - before == pytest.approx(want, rel=1e-3)
    assert np.min(y[resp.t > 8.0]) - before < want  # it first dips further (dynamic)


def test_land_law_is_the_root_law_above_the_laminar_band_and_c1_at_its_edge():
    """Compiled and numpy land laws agree; at ±dp_lam the cubic has the root's value
    sqrt(dp_lam) and slope 1/(2 sqrt(dp_lam)); it is odd and increasing."""
    from ehsd.compute._nonlinear_model import orifice as compiled
    from ehsd.model.physical import orifice, orifice_slope

    lam = 5e4
    dp = np.linspace(-3 * lam, 3 * lam, 601)
    mine = np.array([compiled(float(x), lam) for x in dp])
    assert np.allclose(mine, orifice(dp, lam), rtol=1e-14, atol=0)
    out = np.abs(dp) >= lam
    assert np.allclose(mine[out], np.sign(dp[out]) * np.sqrt(np.abs(dp[out])), rtol=1e-14)
    eps = 1e-6
    for edge in (lam, -lam):
        below = compiled(edge * (1 - eps), lam)
        slope = (compiled(edge, lam) - below) / (edge * eps)
        assert slope == pytest.approx(0.5 / math.sqrt(lam), rel=1e-3)
        assert orifice_slope(edge * (1 - 1e-12), lam) == pytest.approx(0.5 / math.sqrt(lam))
    assert np.all(np.diff(mine) > 0)
    assert np.allclose(mine, -mine[::-1], rtol=1e-14, atol=0)
