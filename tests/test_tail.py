"""The tail of a slow oscillatory mode near the stability boundary, stepped over in closed
form (``kernels._tail_jump``), against the same kernel stepping every interval.

A span given as ``t_final`` switches the jumps off (the grid is the user's), so the
reference is the brute-force run over the same span: millions of intervals for the
slowest designs of the study's map, where the automatic run takes a few thousand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ehsd
from ehsd.compute.kernels import tail as kernels
from ehsd.model.scheme import closed_loop

DRIVE = ehsd.preset("paper")

#: Designs of the study's 200 x 200 map next to the boundary T*(k) (k on the map's axis,
#: T its 51st or 50th value): envelopes decaying for 10 s to 700 s, 6000 to 3·10⁵
#: velocity reversals above 1 µm, 5·10⁴ to 2.6·10⁶ intervals stepped one by one.
K_AXIS = np.linspace(0.5, 8.0, 200)
T_AXIS = np.linspace(0.0, 0.6, 200)
SLOW = [
    (K_AXIS[i], T_AXIS[j])
    for i, j in ((52, 50), (50, 50), (43, 50), (34, 50), (169, 49), (157, 49))
]


@pytest.fixture(scope="module")
def pairs() -> list[tuple[ehsd.StepQuality, ehsd.StepQuality]]:
    out = []
    for k, T in SLOW:
        link = ehsd.RealPD(k=k, T=T)
        fast = ehsd.step_quality(DRIVE, link)
        brute = ehsd.step_quality(DRIVE, link, t_final=float(fast.t_end))
        out.append((fast, brute))
    return out


def test_the_jumps_ran(pairs: list[tuple[ehsd.StepQuality, ehsd.StepQuality]]) -> None:
    """Else the comparisons below would compare the brute force with itself."""
    for fast, brute in pairs:
        assert int(fast.intervals) * 5 < int(brute.intervals)


def test_the_figures_are_the_brute_forces(
    pairs: list[tuple[ehsd.StepQuality, ehsd.StepQuality]],
) -> None:
    for fast, brute in pairs:
        assert int(fast.velocity_reversals) == int(brute.velocity_reversals)
        assert int(fast.velocity_reversals) > 100  # the count runs through the jumps
        # before the tail: the same figures, up to the rounding of the brute force's grid
        for name in ("overshoot_percent", "peak", "peak_time", "rise_time", "max_back_travel"):
            assert float(fast.metric(name)) == pytest.approx(float(brute.metric(name)), rel=1e-11)
        assert float(fast.max_reverse_speed) == pytest.approx(
            float(brute.max_reverse_speed), rel=1e-11
        )
        assert float(fast.settling_time) == pytest.approx(float(brute.settling_time), rel=1e-10)
        # the brute force sums ~10⁶ lobes one by one: it is the less exact of the two
        assert float(fast.itae) == pytest.approx(float(brute.itae), rel=1e-8)


def test_the_slowest_design_against_its_modes() -> None:
    """Independent of the kernel: y(t) from the eigen-decomposition of the closed loop.
    The last exit from the 2 % band of the slowest design lies 700 s after the step, at
    the time where the envelope of its slow pair crosses the band."""
    link = ehsd.RealPD(k=K_AXIS[52], T=T_AXIS[50])
    q = ehsd.step_quality(DRIVE, link)
    ss = closed_loop(DRIVE, link)
    A = ss.A.reshape(ss.A.shape[-2:])
    b = (ss.B * 27.0).reshape(-1)
    c = ss.row("y").reshape(-1)
    lam, V = np.linalg.eig(A)
    xss = -np.linalg.solve(A, b)
    coef = np.linalg.solve(V, -xss)
    yss = c @ xss

    def e(t: np.ndarray) -> np.ndarray:
        return ((c @ V) * coef * np.exp(np.outer(t, lam))).sum(axis=1).real / yss

    ts = float(q.settling_time)
    assert ts > 100.0
    period = 2 * math.pi / abs(lam[np.argmax(lam.real)].imag)
    around = np.linspace(ts - 2 * period, ts + 2 * period, 40001)
    outside = np.abs(e(around)) > 0.02
    last_out = around[np.nonzero(outside)[0].max()]
    assert 0.0 <= ts - last_out <= around[1] - around[0]


@settings(max_examples=200, deadline=None)
@given(r=st.floats(1e-9, 1 - 1e-12), M=st.integers(0, 5000))
def test_geometric_sums_against_the_direct_sum(r: float, M: int) -> None:
    S0, S1 = kernels._geometric_sums(r, M)
    j = np.arange(M, dtype=float)
    w = r**j
    assert S0 == pytest.approx(w.sum(), rel=1e-12, abs=1e-300)
    assert S1 == pytest.approx((j * w).sum(), rel=1e-11, abs=1e-300)


#: PID links with a small integral gain (a slow real mode: the integrator's), from a random
#: draw over the tuner's bounds, 10⁷ to 2·10⁵ intervals stepped one by one; and a real PD
#: with k = 0.05 (a slow real mode that is the response itself: its 90 % level and its
#: entry into the band come after the other modes have died out).
REAL_SLOW = [
    ehsd.PID(k_p=4.919361337248084, k_i=0.01051982997593802, k_d=0.11214314114702902, T_f=1.17e-4),
    ehsd.PID(k_p=0.7531578384546189, k_i=0.004807395777043309, k_d=0.1113847515051957, T_f=1.17e-4),
    ehsd.PID(k_p=9.634665141758035, k_i=0.19598340638326328, k_d=0.06600742888680682, T_f=1.17e-4),
    ehsd.PID(k_p=8.313298343023293, k_i=0.7780825041699102, k_d=0.13926228552270697, T_f=1.17e-4),
    ehsd.RealPD(k=0.05, T=0.0),
]


@pytest.mark.parametrize("link", REAL_SLOW, ids=lambda lk: lk.kind)
def test_a_slow_real_mode_ends_the_run_where_it_is_alone(link: ehsd.Link) -> None:
    fast = ehsd.step_quality(DRIVE, link)
    brute = ehsd.step_quality(DRIVE, link, t_final=float(fast.t_end))
    assert int(fast.intervals) * 5 < int(brute.intervals)
    assert int(fast.velocity_reversals) == int(brute.velocity_reversals)
    # the brute force's grid is another (its span is given): its roots and sums of lobes
    # round differently, within the grid independence test_properties holds to 1e-6
    names = ("overshoot_percent", "peak", "peak_time", "max_back_travel", "max_reverse_speed")
    for name in (*names, "rise_time", "settling_time", "itae"):
        assert float(fast.metric(name)) == pytest.approx(float(brute.metric(name)), rel=1e-9)


#: A lag and a lead-lag whose slow pair is the response itself: the first zero after the
#: other modes have died out follows the overshoot's peak, so a jump taken there would
#: skip the trough that sets the largest back travel (a review found the back travel
#: 0.51-0.68 of the true one on a thousand such designs; the jumps now wait for a whole
#: period of the pair alone).
PAIR_IS_RESPONSE = [
    ehsd.Lag(k=5.413780693706481, T=0.09930613805907217),
    ehsd.LeadLag(k=4.443703511788442, T_1=0.00975427846123096, T_2=0.23189218369806533),
]


@pytest.mark.parametrize("link", PAIR_IS_RESPONSE, ids=lambda lk: lk.kind)
def test_a_jump_after_the_peak_keeps_the_trough(link: ehsd.Link) -> None:
    fast = ehsd.step_quality(DRIVE, link)
    # over three times the span: the ITAE of a brute force stopped at the same span lacks
    # up to 2e-9 of its tail, which the jumps sum to infinity
    brute = ehsd.step_quality(DRIVE, link, t_final=3 * float(fast.t_end))
    assert int(fast.intervals) * 3 < int(brute.intervals)
    assert int(fast.velocity_reversals) == int(brute.velocity_reversals)
    names = ("overshoot_percent", "undershoot_percent", "peak", "peak_time", "rise_time")
    for name in (*names, "settling_time", "max_back_travel", "max_reverse_speed", "itae"):
        assert float(fast.metric(name)) == pytest.approx(float(brute.metric(name)), rel=1e-9)


def test_the_back_travel_of_a_lag_against_its_modes() -> None:
    """Independent of the kernel: the largest retreat from the running maximum of y(t)
    sampled densely from the eigen-decomposition of the closed loop."""
    link = PAIR_IS_RESPONSE[0]
    q = ehsd.step_quality(DRIVE, link)
    ss = closed_loop(DRIVE, link)
    A = ss.A.reshape(ss.A.shape[-2:])
    b = (ss.B * 27.0).reshape(-1)
    c = ss.row("y").reshape(-1)
    lam, V = np.linalg.eig(A)
    coef = np.linalg.solve(V, np.linalg.solve(A, b))  # x(0) - x_ss = A^-1 b
    t = np.linspace(0.0, 3.0, 600_001)
    x_ss = -np.linalg.solve(A, b)
    y = c @ x_ss + ((c @ V) * coef * np.exp(np.outer(t, lam))).sum(axis=1).real
    back = float((np.maximum.accumulate(y) - y).max())
    assert float(q.max_back_travel) == pytest.approx(back, rel=1e-6)
