"""Property tests (hypothesis) of the step-quality figures: invariants over random designs.

Designs are drawn around the paper's drive (every parameter within a factor 2 of section 4
of Sokolov, Krol, Stepanova, "Choice of Correcting Link for Electrohydraulic Servo Drive of
Technological Equipment") with a real PD link (k in [1, 6], T in [0, 0.08] s, sometimes an
inertia T_in).  The properties:

* the steady state is ΔU/k_fb (ΔU·k_yu) for every stable design;
* the figures do not depend on the internal grid (``refine=2`` and ``4``);
* a batch gives bitwise the same figures as the designs one by one;
* a negative step mirrors the displacement and keeps every time and percentage;
* sign and order relations between the figures, and the character follows the reversals;
* unstable designs give ``stable = False`` and NaN figures, without raising.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import PAPER, drives, pd_links, stable_designs
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import ehsd
from ehsd import RealPD

SETTINGS = settings(
    max_examples=60,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.filter_too_much],
)

FIGURES = (
    "rise_time",
    "settling_time",
    "overshoot_percent",
    "peak",
    "peak_time",
    "itae",
    "ise",
)
#: Figures in units of time, a percentage or ITAE/ISE (unchanged by the sign of the step).
EVEN = (
    "rise_time",
    "settling_time",
    "overshoot_percent",
    "undershoot_percent",
    "peak_time",
    "itae",
    "ise",
)

steps = st.one_of(st.floats(0.1, 100.0), st.floats(-100.0, -0.1))


def _rel(a: float, b: float) -> float:
    if a == b:  # also inf == inf
        return 0.0
    return abs(a - b) / max(abs(b), 1e-300)


@SETTINGS
@given(stable_designs(), steps)
def test_steady_state_is_step_over_k_fb(
    design: tuple[ehsd.DriveParameters, RealPD], step: float
) -> None:
    drive, link = design
    q = ehsd.step_quality(drive, link, step=step)
    assert bool(q.stable)
    # y_ss = -C A^-1 B ΔU by an LU solve: with an inertia T_in = 1 µs the loop is stiff
    # (poles from -7 to -1e6 1/s) and the solve loses ~1e-11 (relative)
    assert float(q.steady_state) == pytest.approx(step / drive.k_fb, rel=1e-9)


@settings(SETTINGS, max_examples=40)
@given(stable_designs())
def test_figures_do_not_depend_on_the_grid(design: tuple[ehsd.DriveParameters, RealPD]) -> None:
    drive, link = design
    base = ehsd.step_quality(drive, link)
    for refine in (2, 4):
        fine = ehsd.step_quality(drive, link, refine=refine)
        assert int(fine.intervals) > int(base.intervals)
        for name in FIGURES:
            a, b = float(fine.metric(name)), float(base.metric(name))
            assert math.isfinite(a) == math.isfinite(b), name
            assert _rel(a, b) <= 1e-6, (name, refine, a, b)
        assert int(fine.velocity_reversals) == int(base.velocity_reversals)
        assert str(fine.character) == str(base.character)


@SETTINGS
@given(st.lists(st.tuples(drives(), pd_links(T=(0.0, 0.2))), min_size=2, max_size=6))
def test_batch_equals_single_designs_bitwise(
    designs: list[tuple[ehsd.DriveParameters, RealPD]],
) -> None:
    drive = ehsd.DriveParameters(
        **{k: np.array([d.as_dict()[k] for d, _ in designs]) for k in PAPER}
    )
    link = RealPD(
        k=np.array([lk.k for _, lk in designs]),
        T=np.array([lk.T for _, lk in designs]),
        T_in=np.array([lk.T_in for _, lk in designs]),
    )
    batch = ehsd.step_quality(drive, link)
    for i, (d, lk) in enumerate(designs):
        one = ehsd.step_quality(d, lk)
        for name in ehsd.METRICS:
            a, b = np.asarray(batch.metric(name)[i]), np.asarray(one.metric(name))
            if a.dtype.kind == "f":
                assert a.tobytes() == b.tobytes() or (np.isnan(a) and np.isnan(b)), name
            else:
                assert a == b, name


@SETTINGS
@given(stable_designs(), st.floats(0.1, 100.0))
def test_negative_step_mirrors_the_response(
    design: tuple[ehsd.DriveParameters, RealPD], step: float
) -> None:
    drive, link = design
    up = ehsd.step_quality(drive, link, step=step)
    down = ehsd.step_quality(drive, link, step=-step)
    assert float(down.steady_state) < 0
    assert float(down.steady_state) == pytest.approx(-float(up.steady_state), rel=1e-14)
    assert float(down.peak) == pytest.approx(-float(up.peak), rel=1e-12)
    for name in EVEN:
        assert _rel(float(down.metric(name)), float(up.metric(name))) <= 1e-12, name
    assert int(down.velocity_reversals) == int(up.velocity_reversals)
    assert str(down.character) == str(up.character)


@settings(SETTINGS, max_examples=50)
@given(stable_designs())
def test_relations_between_figures(design: tuple[ehsd.DriveParameters, RealPD]) -> None:
    drive, link = design
    q = ehsd.step_quality(drive, link)
    y_ss = float(q.steady_state)
    os_, us = float(q.overshoot_percent), float(q.undershoot_percent)
    assert os_ >= 0 and us >= 0
    assert float(q.rise_time) > 0
    assert float(q.settling_time) > float(q.rise_time)
    assert float(q.itae) > 0 and float(q.ise) > 0
    n = int(q.velocity_reversals)
    assert n >= 0
    assert str(q.character) == ehsd.CHARACTERS[min(n, 2)]
    # a swing beyond the reversal tolerance must be counted
    tol = 100 * q.record()["reversal_tol"] / abs(y_ss)  # the hysteresis in % of y_ss
    if os_ > tol or us > tol:
        assert n >= 1
    # no reversal: the piston never moves back by more than the tolerance
    back = float(q.max_back_travel)
    assert (n == 0) == (back <= q.record()["reversal_tol"])
    # (the overshoot in % carries the rounding of max(y/y_ss) - 1: ~1e-16 of y_ss)
    assert back >= max(os_, us) / 100 * abs(y_ss) - 1e-14 * abs(y_ss)
    if os_ > 0:
        assert float(q.peak) == pytest.approx(y_ss * (1 + os_ / 100), rel=1e-12)
        assert 0 < float(q.peak_time) < float(q.t_end)
    else:
        assert float(q.peak) == y_ss and float(q.peak_time) == math.inf
        # without overshoot the response has reached 90 % before it settles: the end of
        # the rise (t90) precedes the settling time; t90 from exact samples of the response
        t = np.linspace(0.0, float(q.t_end), 4001)
        y = ehsd.step_response(drive, link, t=t).y / y_ss
        i90 = int(np.argmax(y >= 0.9))
        assert y[i90] >= 0.9
        assert float(q.settling_time) >= t[i90 - 1]


@SETTINGS
@given(
    st.one_of(
        # the paper's drive with T beyond the stability boundary (T ≈ 0.15 s at k = 6)
        st.tuples(st.just(ehsd.preset("paper")), pd_links(T=(0.2, 0.6))),
        # the literal k_eb = 1754 A/V (D_EHSD ≈ 10^4 1/s)
        st.tuples(
            st.floats(500.0, 5000.0).map(lambda k_eb: ehsd.preset("paper").replace(k_eb=k_eb)),
            pd_links(),
        ),
    )
)
def test_unstable_designs_give_nan_figures(design: tuple[ehsd.DriveParameters, RealPD]) -> None:
    drive, link = design
    assert not bool(ehsd.poles(drive, link).stable)
    q = ehsd.step_quality(drive, link)
    assert not bool(q.stable)
    assert str(q.character) == "unstable"
    assert int(q.velocity_reversals) == -1
    for name in (*FIGURES, "steady_state", "undershoot_percent"):
        assert math.isnan(float(q.metric(name))), name
    rec = q.record()
    assert rec["stable"] is False and rec["settling_time"] is None
    assert math.isnan(float(ehsd.following_error(drive, link)))


@SETTINGS
@given(drives(), pd_links(T=(0.0, 0.2)))
def test_stability_verdicts_agree(drive: ehsd.DriveParameters, link: RealPD) -> None:
    """Routh–Hurwitz (step_quality) and the eigenvalues (poles) give the same verdict."""
    lam = ehsd.poles(drive, link).poles
    margin = np.max(lam.real / np.abs(lam))
    # too close to the boundary for either test to be decisive: hypothesis draws another
    assume(abs(margin) >= 1e-6)
    assert bool(ehsd.step_quality(drive, link).stable) == bool(margin < 0)


def test_grid_independence_on_lightly_damped_drives() -> None:
    """Refining the internal grid three times changes no figure by more than 1e-6 and no
    reversal count, on 1500 random drives with cylinder damping down to 0.03 (fast, lightly
    damped modes whose velocity can dip through zero and back between two samples)."""
    rng = np.random.default_rng(1)
    n = 1500
    p = ehsd.preset("paper").as_dict()

    def spread() -> np.ndarray:
        return rng.uniform(0.5, 2.0, n)

    drive = ehsd.DriveParameters(
        **{name: float(value) * spread() for name, value in p.items() if name != "zeta_c"},
        zeta_c=rng.uniform(0.03, 0.6, n),
    )
    t_in = np.where(rng.random(n) < 0.3, rng.uniform(1e-5, 2e-3, n), 0.0)
    link = ehsd.RealPD(k=rng.uniform(0.5, 8.0, n), T=rng.uniform(0.0, 0.1, n), T_in=t_in)
    coarse = ehsd.step_quality(drive, link)
    fine = ehsd.step_quality(drive, link, refine=3)
    ok = coarse.stable
    assert ok.sum() > 1000
    np.testing.assert_array_equal(coarse.velocity_reversals, fine.velocity_reversals)
    for name in ("rise_time", "settling_time", "peak", "itae", "ise", "peak_time"):
        a, b = coarse.metric(name)[ok], fine.metric(name)[ok]
        finite = np.isfinite(b)
        np.testing.assert_array_equal(np.isfinite(a), finite)
        np.testing.assert_allclose(a[finite], b[finite], rtol=1e-6, err_msg=name)
    np.testing.assert_allclose(
        coarse.overshoot_percent[ok], fine.overshoot_percent[ok], rtol=1e-6, atol=1e-9
    )


def test_fast_real_modes_are_sampled_coarsely_but_exactly() -> None:
    """A lone fast real pole (a link's inertia T_in, a lead-lag's T_2, a PID's filter T_f)
    is sampled FAST_REAL times more coarsely than an oscillatory mode of its size.  The
    figures still agree to 1e-6 with a grid 8 times finer (finer than the plain ρ-grid),
    and the coarse grid really is coarser."""
    rng = np.random.default_rng(7)
    n = 600
    paper = ehsd.preset("paper")
    t_min = float(paper.T_min)
    drive = ehsd.DriveParameters(
        **{name: float(v) * rng.uniform(0.6, 1.6, n) for name, v in paper.as_dict().items()}
    )
    fast = t_min * np.exp(rng.uniform(math.log(1 / 300), math.log(1 / 3), n))
    links: list[ehsd.Link] = [
        ehsd.RealPD(k=rng.uniform(0.5, 7.0, n), T=rng.uniform(0.0, 0.08, n), T_in=fast),
        ehsd.LeadLag(k=rng.uniform(0.5, 7.0, n), T_1=rng.uniform(0.0, 0.08, n), T_2=fast),
        ehsd.PID(
            k_p=rng.uniform(0.5, 5.0, n),
            k_i=rng.uniform(0.0, 20.0, n),
            k_d=rng.uniform(0.0, 0.05, n),
            T_f=fast,
        ),
    ]
    for link in links:
        coarse = ehsd.step_quality(drive, link)
        fine = ehsd.step_quality(drive, link, refine=8)
        # (a few PIDs with k_i -> 0 and T_f = T_min/300 need more than MAX_INTERVALS on
        # the fine grid: not computed there, settled = False)
        ok = coarse.stable & coarse.settled & fine.settled
        assert ok.sum() > n // 3, type(link).__name__
        assert np.median(fine.intervals[ok] / coarse.intervals[ok]) > 7.0
        np.testing.assert_array_equal(coarse.velocity_reversals[ok], fine.velocity_reversals[ok])
        for name in ("rise_time", "settling_time", "peak", "itae", "ise", "peak_time"):
            a, b = coarse.metric(name)[ok], fine.metric(name)[ok]
            finite = np.isfinite(b)
            np.testing.assert_array_equal(np.isfinite(a), finite)
            np.testing.assert_allclose(
                a[finite], b[finite], rtol=1e-6, err_msg=f"{type(link).__name__} {name}"
            )
        np.testing.assert_allclose(
            coarse.overshoot_percent[ok], fine.overshoot_percent[ok], rtol=1e-6, atol=1e-9
        )


def test_step_radius_of_a_lone_fast_real_root() -> None:
    """(s + 1e4)(s² + 2s + 100)(s + 3): the step is set by |−1e4|/FAST_REAL, not by 1e4;
    with the fast root complex (a pair of modulus 1e4) the safe bound stays."""
    from ehsd.compute.kernels import FAST_REAL, poly_rho_bound, poly_step_radius

    slow = np.polymul([1.0, 2.0, 100.0], [1.0, 3.0])
    p = np.polymul([1.0, 1e4], slow)
    r = poly_step_radius(p, poly_rho_bound(p))
    assert r == pytest.approx(1e4 / FAST_REAL, rel=1e-9)
    q = np.polymul([1.0, 2e3, 1e8], slow)  # roots -1e3 ± 9950j, modulus 1e4
    assert poly_step_radius(q, poly_rho_bound(q)) == poly_rho_bound(q)
    # two fast real roots, both deflated
    w = np.polymul(np.polymul([1.0, 1e4], [1.0, 5e3]), slow)
    assert poly_step_radius(w, poly_rho_bound(w)) == pytest.approx(1e4 / FAST_REAL, rel=1e-9)


def test_a_mode_too_slow_for_the_grid_is_unresolved_not_garbage() -> None:
    """A PID with k_i = 1e-3 has a mode of time constant ~5400 s beside one at 8547 1/s:
    the grid would need tens of millions of intervals.  Such a design is ``unresolved``
    (stable, steady state only), never figures from a grid too coarse (which gave an
    overshoot of 104 % and an undershoot of 96 000 % before)."""
    drive = ehsd.preset("paper")
    link = ehsd.PID(k_p=5.449, k_i=1e-3, k_d=0.0495, T_f=1.17e-4)
    q = ehsd.step_quality(drive, link)
    assert bool(q.stable) and not bool(q.settled)
    assert str(q.character) == "unresolved"
    assert int(q.velocity_reversals) == -1
    assert float(q.steady_state) == pytest.approx(0.25, rel=1e-9)
    for name in ("rise_time", "settling_time", "overshoot_percent", "peak", "peak_time", "itae"):
        assert math.isnan(float(q.metric(name))), name
    # with k_i = 0.5 the slow mode is fast enough: figures as usual
    assert str(ehsd.step_quality(drive, ehsd.PID(5.449, 0.5, 0.0495, 1.17e-4)).character) != (
        "unresolved"
    )
    # over tolerances, an unresolved drive counts as violating
    tol = ehsd.Tolerances({"T_c": 0.1})
    check = ehsd.check_robust(drive, link, tol, samples=8)
    assert check.stable_fraction == 1.0
    assert check.violations["max_overshoot"] == 1.0
    assert check.violations["max_reversals"] == 1.0
