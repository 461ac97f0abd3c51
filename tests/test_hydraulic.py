"""The hydromechanical corrections (issue 11) and what a correction costs.

Reference tier.  Every transfer function is checked against a hand derivation from
Merritt's equations of the symmetric cylinder (H. E. Merritt, *Hydraulic Control Systems*,
1967, ch. 5–6), written here independently of the blocks and polynomials of ehsd:

    F p_L = m s² y + F_L                             (the load, no viscous friction)
    Q = F s y_r + (C_h s + K_ce) p_L + Q_corr         (continuity; y_r = y without a support)
    i_a = Q (T_2a² s² + T_1a s + 1)/k_Qi              (the valve)
    e = i (T_cw s + 1)/(k_eb W_c)                     (the winding)
    U = e + k_fb (y_m + n) + u_f                      (the electronic block)

with C_h = T_c² F²/m, K_ce = 2 ζ_c T_c F²/m.  Given the displacement y (and F_L, n) the
chain is solved backwards for U: W(s) = y/U.  The static static_stiffness has a closed form for
each kind: S = F² D_EHSD k/K_ce for a proportional loop, K_ce + C_b with a bypass leak,
1/S = 1/S_0 + 1/k_s on an elastic support, the same S_0 for the corrections that vanish in
the steady state.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from scipy import integrate

import ehsd
from ehsd.compute.costs import correction_costs, high_frequency_gain, loop_io, static_stiffness
from ehsd.compute.frequency import closed_loop_response
from ehsd.model.links import (
    AccelerationFeedback,
    AccelerationFeedbackCurrent,
    BypassLeakage,
    DynamicLeakage,
    ElasticSupport,
    Link,
    PressureFeedback,
    SpoolDamper,
)
from ehsd.model.symbolic import symbolic_transfer_function

DRIVE = ehsd.preset("paper")
S = np.array([0.5j, 4.0 + 11.0j, 60j, -15.0 + 380j, 1200j, 25.0])

LINKS: list[Link] = [
    BypassLeakage(C_b=1.2e-10, k=2.5),
    DynamicLeakage(K_d=6e-10, T_d=0.008, k=3.0),
    ElasticSupport(k_s=2e8, k=2.0),
    SpoolDamper(zeta_d=0.6, mu_d=0.3, k=1.5),
    PressureFeedback(k_p=2e-7, T_p=0.004, k=2.0),
    AccelerationFeedbackCurrent(k_a=0.02, T_a=0.003, k=2.0),
    AccelerationFeedback(k_a=0.02, T_a=0.003, k=2.0),
    ehsd.RealPD(k=6.0, T=0.04, T_in=1e-4),
    ehsd.IdealPD(k=6.0, T=0.04),
    ehsd.NoLink(),
]


def _c(link: Link, name: str, default: float = 0.0) -> float:
    return float(getattr(link, name)) if name in type(link).PARAMETERS else default


def hand(link: Link, s: complex, *, y: float, F_L: float = 0.0, n: float = 0.0) -> dict[str, Any]:
    """The electronic block's input U that holds the displacement ``y`` (with the load
    force ``F_L`` and the gauge noise ``n``), and the current and flow on the way."""
    d = DRIVE
    m, F = d.m, d.F
    C_h = d.T_c**2 * F**2 / m
    K_ce = 2 * d.zeta_c * d.T_c * F**2 / m
    T_2a, T_1a = d.T_2a, d.T_1a
    kind = link.kind
    p = (m * s**2 * y + F_L) / F
    y_r = y
    Q_corr = 0.0
    u_f = 0.0
    if kind == "bypass-leakage":
        Q_corr = _c(link, "C_b") * p
    elif kind == "dynamic-leakage":
        T_d = _c(link, "T_d")
        Q_corr = _c(link, "K_d") * T_d * s / (T_d * s + 1) * p
    elif kind == "elastic-support":
        y_r = y + F * p / _c(link, "k_s")  # the body yields back by F p/k_s
    elif kind == "spool-damper":
        T_2a = T_2a * math.sqrt(1 + _c(link, "mu_d"))
        T_1a = T_1a + 2 * _c(link, "zeta_d") * T_2a
    elif kind == "pressure-feedback":
        T_p = _c(link, "T_p")
        u_f = _c(link, "k_p") * T_p * s / (T_p * s + 1) * p
    Q = F * s * y_r + (C_h * s + K_ce) * p + Q_corr
    i_a = Q * (T_2a**2 * s**2 + T_1a * s + 1) / d.k_Qi
    i = i_a
    if kind.startswith("acceleration-fb"):
        # the acceleration s²y - F_L/m... of the piston: m s² y = F p - F_L
        acc = s**2 * y
        fb = _c(link, "k_a") * acc / (_c(link, "T_a") * s + 1)
        if kind == "acceleration-fb-current":
            i = i_a + d.k_eb * fb
        else:
            u_f = fb
    if kind in ("real-pd", "ideal-pd"):
        W_c = (_c(link, "T") * s + _c(link, "k")) / (_c(link, "T_in") * s + 1)
    else:
        W_c = _c(link, "k", 1.0)
    e = i * (d.T_cw * s + 1) / (d.k_eb * W_c)
    y_m = y_r  # the gauge sits on the cylinder's body
    U = e + d.k_fb * (y_m + n) + u_f
    return {"U": U, "current": i_a, "flow": Q}


def hand_W(link: Link, s: complex) -> complex:
    return 1.0 / hand(link, s, y=1.0)["U"]


def _blocks(link: Link, inp: str, out: str, s: np.ndarray) -> np.ndarray:
    A, b, c, d = loop_io(DRIVE, link).system(inp, out)
    n = A.shape[-1]
    return np.array([c[0] @ np.linalg.solve(si * np.eye(n) - A[0], b[0]) + d[0] for si in s])


@pytest.mark.parametrize("link", LINKS, ids=lambda lk: lk.kind)
def test_transfer_function_equals_the_hand_derivation(link: Link) -> None:
    expected = np.array([hand_W(link, si) for si in S])
    blocks = _blocks(link, "U", "y", S)
    np.testing.assert_allclose(blocks, expected, rtol=1e-9)
    np.testing.assert_allclose(ehsd.transfer_function(DRIVE, link)(S), expected, rtol=1e-9)
    w = np.abs(S.imag[S.real == 0])
    np.testing.assert_allclose(
        closed_loop_response(DRIVE, link, w), expected[S.real == 0], rtol=1e-9
    )
    inertia = type(link).inertia is not None and float(getattr(link, type(link).inertia)) > 0
    tf = symbolic_transfer_function(link.kind, inertia=inertia)
    num, den = tf.substitute({**DRIVE.as_dict(), **link.parameters()})  # type: ignore[arg-type]
    np.testing.assert_allclose(np.polyval(num, S) / np.polyval(den, S), expected, rtol=1e-9)


@pytest.mark.parametrize("link", LINKS, ids=lambda lk: lk.kind)
def test_current_flow_load_and_noise_paths_equal_the_hand_derivation(link: Link) -> None:
    for si in S[:5]:
        # the control voltage: y = W U, and the current and flow on the way
        h = hand(link, si, y=1.0)
        for out in ("current", "flow"):
            got = _blocks(link, "U", out, np.array([si]))[0]
            assert got == pytest.approx(h[out] / h["U"], rel=1e-9), out
        # the load force: U = α y + β F_L = 0
        alpha = h["U"]
        beta = hand(link, si, y=0.0, F_L=1.0)["U"]
        y_load = -beta / alpha
        assert _blocks(link, "F_L", "y", np.array([si]))[0] == pytest.approx(y_load, rel=1e-9)
        # the gauge's noise: U = α y + k_fb n = 0; the current follows y
        y_n = -DRIVE.k_fb / alpha
        i_n = hand(link, si, y=y_n)["current"]
        assert _blocks(link, "noise", "current", np.array([si]))[0] == pytest.approx(i_n, rel=1e-9)


def _S0(k: float) -> float:
    K_ce = 2 * DRIVE.zeta_c * DRIVE.T_c * DRIVE.F**2 / DRIVE.m
    return DRIVE.F**2 * DRIVE.D_EHSD * k / K_ce


def test_static_stiffness_closed_forms() -> None:
    K_ce = 2 * DRIVE.zeta_c * DRIVE.T_c * DRIVE.F**2 / DRIVE.m
    F2D = DRIVE.F**2 * DRIVE.D_EHSD
    cases = {
        "none": (ehsd.NoLink(), F2D / K_ce),
        "real-pd": (ehsd.RealPD(k=6.0, T=0.04), 6 * F2D / K_ce),
        "bypass": (BypassLeakage(C_b=1.2e-10, k=2.5), 2.5 * F2D / (K_ce + 1.2e-10)),
        "support": (ElasticSupport(k_s=2e8, k=2.0), 1 / (1 / _S0(2.0) + 1 / 2e8)),
        "dynamic": (DynamicLeakage(K_d=6e-10, T_d=0.008, k=3.0), _S0(3.0)),
        "pressure": (PressureFeedback(k_p=2e-7, T_p=0.004, k=2.0), _S0(2.0)),
        "damper": (SpoolDamper(zeta_d=0.6, k=1.5), _S0(1.5)),
        "acc-current": (AccelerationFeedbackCurrent(k_a=0.02, T_a=0.003, k=2.0), _S0(2.0)),
    }
    for name, (link, expected) in cases.items():
        assert float(static_stiffness(DRIVE, link)) == pytest.approx(expected, rel=1e-9), name
    # the paper's drive with k = 6: D k m/(2 ζ_c T_c), from the paper's numbers and m
    S6 = 6 * (1.754 * 5.16e-4 * 108 / 9.15e-3) * 690.0 / (2 * 0.25 * 2.62e-3)
    assert float(static_stiffness(DRIVE, ehsd.RealPD(k=6.0, T=0.04))) == pytest.approx(S6)
    # an integrator in the link holds any force
    pid = ehsd.PID(k_p=2.0, k_i=5.0, k_d=0.0)
    assert float(static_stiffness(DRIVE, pid)) == math.inf


def test_the_load_step_recovers_to_the_static_deflection() -> None:
    for link in LINKS:
        c = correction_costs(DRIVE, link, load_step=500.0)
        S0 = float(static_stiffness(DRIVE, link))
        assert float(c.load_final_deflection) == pytest.approx(500.0 / S0, rel=1e-12)
        assert float(c.load_peak_deflection) >= float(c.load_final_deflection) * (1 - 1e-3)
        assert 0 < float(c.load_recovery_time) < 2.0
        # linear: twice the force, twice the deflection, the same recovery
        c2 = correction_costs(DRIVE, link, load_step=1000.0)
        twice = 2 * float(c.load_peak_deflection)
        assert float(c2.load_peak_deflection) == pytest.approx(twice, rel=1e-9)
        assert float(c2.load_recovery_time) == pytest.approx(float(c.load_recovery_time), rel=1e-9)


def test_load_step_response_against_a_partial_fraction_solution() -> None:
    # independent: the deflection from the residues of the hand transfer function
    link = DynamicLeakage(K_d=6e-10, T_d=0.008, k=3.0)
    io = loop_io(DRIVE, link)
    A, b, c, d = io.system("F_L", "y")
    lam, V = np.linalg.eig(A[0])
    w = np.linalg.solve(V, b[0])
    res = (c[0] @ V) * w
    t = np.linspace(0, 0.4, 4001)
    y = np.real((res / lam) @ (np.exp(np.outer(lam, t)) - 1)) + d[0]
    deflection = -1000.0 * y
    costs = correction_costs(DRIVE, link, load_step=1000.0)
    assert float(costs.load_peak_deflection) == pytest.approx(deflection.max(), rel=1e-5)


def test_peak_current_and_flow_against_a_dense_modal_solution() -> None:
    # independent of the kernel: the response from the eigenvectors on 300 001 points
    link = ehsd.RealPD(k=6.0, T=0.04, T_in=1.17e-4)
    c = correction_costs(DRIVE, link)
    io = loop_io(DRIVE, link)
    for name, out in (("valve_peak_current", "current"), ("valve_peak_flow", "flow")):
        dense = float(np.max(np.abs(_sampled(io, out)))) * 27.0
        assert float(getattr(c, name)) == pytest.approx(dense, rel=1e-6), name
    # the real PD on the 27 V step asks the valve for about 220 A (the paper's drive
    # saturates long before: the physical preset's valve is rated 1 A)
    assert 150.0 < float(c.valve_peak_current) < 300.0


def _sampled(io: Any, out: str) -> np.ndarray:
    A, b, c, d = io.system("U", out)
    lam, V = np.linalg.eig(A[0])
    w = np.linalg.solve(V, b[0])
    res = (c[0] @ V) * w
    t = np.linspace(0, 0.3, 300001)
    return np.real((res / lam) @ (np.exp(np.outer(lam, t)) - 1)) + d[0]


@pytest.mark.parametrize("link", [ehsd.NoLink(), ehsd.RealPD(k=6.0, T=0.04, T_in=1.17e-4)])
def test_noise_current_against_quadrature_of_the_hand_function(link: Link) -> None:
    B = 500.0

    def power(f: float) -> float:
        s = 2j * np.pi * f
        alpha = hand(link, s, y=1.0)["U"]
        return abs(hand(link, s, y=-DRIVE.k_fb / alpha)["current"]) ** 2

    value, _ = integrate.quad(power, 0.0, B, limit=400, epsabs=0, epsrel=1e-10)
    expected = math.sqrt(value / B)
    got = float(correction_costs(DRIVE, link, noise_bandwidth=B).noise_current)
    assert got == pytest.approx(expected, rel=1e-5)


def test_high_frequency_gain_closed_forms() -> None:
    assert float(high_frequency_gain(ehsd.RealPD(k=6, T=0.04, T_in=1.17e-4))) == pytest.approx(
        0.04 / 1.17e-4, rel=1e-14
    )
    assert float(high_frequency_gain(ehsd.IdealPD(k=6, T=0.04))) == math.inf
    assert float(high_frequency_gain(ehsd.LeadLag(k=2, T_1=0.05, T_2=0.005))) == pytest.approx(20.0)
    assert float(high_frequency_gain(ehsd.PID(k_p=2.0, k_i=1.0, k_d=0.1, T_f=0.01))) == (
        pytest.approx(2.0 + 0.1 / 0.01)
    )
    assert float(high_frequency_gain(BypassLeakage(C_b=1e-10, k=3.0))) == 3.0
    # a lag has no gain at high frequency; its noise gain is its static gain k
    from ehsd.compute.costs import noise_gain

    lag = ehsd.Lag(k=2.14, T=2.9e-6)
    assert float(high_frequency_gain(lag)) == 0.0 and float(noise_gain(lag)) == 2.14
    assert float(noise_gain(ehsd.RealPD(k=6, T=0.04, T_in=1e-4))) == pytest.approx(400.0)
    assert float(noise_gain(ehsd.PID(k_p=2.0, k_i=1.0, k_d=0.1, T_f=0.01))) == pytest.approx(12.0)
    batch = high_frequency_gain(ehsd.RealPD(k=6, T=np.array([0.01, 0.04]), T_in=1e-4))
    np.testing.assert_allclose(batch, [100.0, 400.0])


def test_corrections_that_vanish_in_the_steady_state_keep_the_ramp_error() -> None:
    # no viscous friction: at a steady speed p_L = 0, so no hydraulic correction reacts;
    # the ramp error is V/(D k) for every proportional loop
    rate = 10.0
    V = DRIVE.k_yu * rate
    for link in LINKS[:6]:
        k = float(link.k)  # type: ignore[attr-defined]
        eps = float(ehsd.following_error(DRIVE, link, rate=rate))
        assert eps == pytest.approx(V / (DRIVE.D_EHSD * k), rel=1e-9), link.kind


def test_the_bypass_leak_damps_and_the_support_softens() -> None:
    base = ehsd.NoLink()
    leak = BypassLeakage(C_b=3e-10)
    assert float(ehsd.poles(DRIVE, leak).damping.min()) > float(
        ehsd.poles(DRIVE, base).damping.min()
    )
    K_ce, C_h = DRIVE.hydraulics()
    changed = leak.drive_for(DRIVE)
    assert changed.zeta_c == pytest.approx(DRIVE.zeta_c * (1 + 3e-10 / K_ce), rel=1e-12)
    support = ElasticSupport(k_s=1e8).drive_for(DRIVE)
    # the support's compliance F²/k_s adds to the oil's C_h: T_c² ∝ C_h
    assert support.T_c**2 == pytest.approx(DRIVE.T_c**2 * (1 + DRIVE.F**2 / 1e8 / C_h), rel=1e-12)


def test_a_drive_without_mass_names_the_missing_value() -> None:
    light = DRIVE.replace(m=0.0)
    needs_mass = (
        BypassLeakage(C_b=1e-10),
        ElasticSupport(k_s=1e8),
        PressureFeedback(k_p=1e-7, T_p=0.01),
    )
    for link in needs_mass:
        with pytest.raises(ehsd.ParameterError, match=r"drive\.m = 0"):
            ehsd.step_quality(light, link)
    # the spool damper and the electronic links need no mass
    assert bool(ehsd.step_quality(light, SpoolDamper(zeta_d=0.5)).stable)
    c = correction_costs(light, ehsd.RealPD(k=2.0, T=0.01))
    assert math.isnan(float(c.static_stiffness)) and float(c.valve_peak_current) > 0
    for name in ("load_peak_deflection", "load_final_deflection", "load_recovery_time"):
        assert math.isnan(float(getattr(c, name))), name


def test_costs_in_a_batch_equal_one_by_one() -> None:
    batch = BypassLeakage(C_b=np.array([0.0, 1e-10, 3e-10]), k=np.array([1.0, 2.0, 3.0]))
    c = correction_costs(DRIVE, batch)
    for j in range(3):
        one = correction_costs(DRIVE, BypassLeakage(C_b=float(batch.C_b[j]), k=float(batch.k[j])))
        names = ("static_stiffness", "load_peak_deflection", "valve_peak_current", "noise_current")
        for name in names:
            assert float(getattr(c, name)[j]) == pytest.approx(float(getattr(one, name)), rel=1e-12)


def test_bad_cost_arguments() -> None:
    for key, kwargs in (
        ("load_step", {"load_step": 0.0}),
        ("noise_bandwidth", {"noise_bandwidth": math.nan}),
        ("band", {"band": 1.5}),
    ):
        with pytest.raises(ehsd.ParameterError, match=key):
            correction_costs(DRIVE, ehsd.NoLink(), **kwargs)  # type: ignore[arg-type]


def test_the_acceleration_feedbacks_injection_point_is_a_config_option() -> None:
    from ehsd.config.document import config_from_dict

    table = {"type": "acceleration-fb", "k_a": 0.02, "T_a": "3 ms", "k": 2}
    for point, cls in (("input", AccelerationFeedback), ("current", AccelerationFeedbackCurrent)):
        link = config_from_dict({"link": {**table, "injection": point}}).link
        assert type(link) is cls and link.point == point
    assert type(config_from_dict({"link": table}).link) is AccelerationFeedback
    # after the winding the feedback skips T_cw: another loop, the same static stiffness
    a, b = (
        AccelerationFeedback(k_a=0.02, T_a=0.003, k=2.0),
        AccelerationFeedbackCurrent(k_a=0.02, T_a=0.003, k=2.0),
    )
    assert abs(hand_W(a, 60j) - hand_W(b, 60j)) > 1e-3 * abs(hand_W(a, 60j))
    assert float(static_stiffness(DRIVE, a)) == pytest.approx(float(static_stiffness(DRIVE, b)))
    for bad, needle in (
        ({**table, "injection": "flow"}, "link.injection = 'flow': expected 'input' or 'current'"),
        ({"type": "real-pd", "k": 1, "T": 0, "injection": "current"}, "only acceleration-fb"),
    ):
        with pytest.raises(ehsd.ConfigError, match=needle):
            config_from_dict({"link": bad})
