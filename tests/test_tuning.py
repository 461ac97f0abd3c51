"""Tuning under machining constraints (no overshoot, no velocity reversal).

Reference: a dense grid search over the same bounds and constraints (the optimiser must
beat every grid point), and re-simulation on a 20× finer internal grid.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import meets

import ehsd
from ehsd.design.constraints import Constraints
from ehsd.design.tuning import default_bounds, tune

DRIVE = ehsd.preset("paper")


@pytest.fixture(scope="module")
def tuned() -> ehsd.design.tuning.TuneResult:
    return tune(DRIVE, seed=3)


def _grid_best(
    drive: ehsd.DriveParameters, bounds: dict[str, tuple[float, float]], n: int
) -> float:
    k = np.linspace(*bounds["k"], n)
    T = np.linspace(*bounds["T"], n)
    # designs 50 times slower than the uncorrected drive are skipped, as the tuner does
    # (the row k = 1e-3 would otherwise cost most of the time; it cannot hold the best)
    base = float(ehsd.step_quality(drive, ehsd.NoLink()).settling_time)
    q = ehsd.step_quality(drive, ehsd.RealPD(k=k[:, None], T=T[None, :]), max_span=50 * base)
    ok = meets(q)
    return float(np.min(np.where(ok, q.settling_time, np.inf)))


@pytest.mark.slow
def test_tuned_design_beats_a_dense_grid(tuned: ehsd.design.tuning.TuneResult) -> None:
    assert tuned.feasible
    assert float(tuned.quality.overshoot_percent) == 0
    assert int(tuned.quality.velocity_reversals) == 0
    best_grid = _grid_best(DRIVE, tuned.bounds, 300)
    assert float(tuned.quality.settling_time) <= best_grid


def test_tuned_design_meets_constraints_on_a_finer_grid(
    tuned: ehsd.design.tuning.TuneResult,
) -> None:
    fine = ehsd.step_quality(DRIVE, tuned.link, refine=20)
    assert float(fine.overshoot_percent) == 0
    assert int(fine.velocity_reversals) == 0
    assert float(fine.settling_time) == pytest.approx(float(tuned.quality.settling_time), rel=1e-6)


def test_faster_than_the_papers_design_brought_within_the_constraints(
    tuned: ehsd.design.tuning.TuneResult,
) -> None:
    """The paper's k = 6, T = 0.04 s overshoots (1.1 %); holding T = 0.04 s, the largest
    k that meets the constraints settles slower than the tuned design."""
    k = np.linspace(0.5, 6.0, 2000)
    q = ehsd.step_quality(DRIVE, ehsd.RealPD(k=k, T=0.04))
    ok = q.stable & (q.overshoot_percent <= 0) & (q.velocity_reversals <= 0)
    assert ok.any()
    paper_within = float(np.min(q.settling_time[ok]))
    assert float(tuned.quality.settling_time) < paper_within


def test_reproducible_with_seed() -> None:
    a = tune(DRIVE, seed=11, maxiter=15)
    b = tune(DRIVE, seed=11, maxiter=15)
    assert a.link.describe() == b.link.describe()


def test_allowing_overshoot_buys_speed(tuned: ehsd.design.tuning.TuneResult) -> None:
    loose = tune(DRIVE, constraints=Constraints(max_overshoot=2.0, max_reversals=5), seed=3)
    assert loose.feasible
    assert float(loose.quality.settling_time) < float(tuned.quality.settling_time)


@pytest.mark.slow
def test_the_reversal_limit_binds_once_overshoot_is_allowed() -> None:
    """With 10 % of overshoot allowed and no velocity reversal, the reversal limit binds:
    the optimum overshoots less than the reversal tolerance (0.1 % of y_ss) and no point of
    a grid that meets the same limits, checked independently, is faster; allowing one
    reversal buys speed (the overshoot then stops at the 2 % band)."""
    none_back = tune(DRIVE, constraints=Constraints(max_overshoot=10.0, max_reversals=0), seed=3)
    assert none_back.feasible and none_back.active["max_reversals"]
    assert bool(meets(none_back.quality, max_overshoot=10.0, max_reversals=0))
    assert 0.0 < float(none_back.quality.overshoot_percent) <= 0.1
    k = np.linspace(*none_back.bounds["k"], 200)[:, None]
    T = np.linspace(*none_back.bounds["T"], 200)[None, :]
    q = ehsd.step_quality(DRIVE, ehsd.RealPD(k=k, T=T), max_span=20.0)
    ok = meets(q, max_overshoot=10.0, max_reversals=0)
    assert float(none_back.quality.settling_time) <= float(np.min(q.settling_time[ok]))
    one_back = tune(DRIVE, constraints=Constraints(max_overshoot=10.0, max_reversals=1), seed=3)
    assert bool(meets(one_back.quality, max_overshoot=10.0, max_reversals=1))
    assert float(one_back.quality.settling_time) < float(none_back.quality.settling_time)


def test_default_bounds_cover_the_stable_region() -> None:
    b = default_bounds(DRIVE, "real-pd")
    assert b["k"][1] == pytest.approx(27.18, rel=1e-3)  # k* at T = 0
    assert 0.15 < b["T"][1] < 0.2


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [({"objective": "speed"}, "objective"), ({"link_type": "none"}, "link.type")],
)
def test_bad_arguments(kwargs: dict[str, str], key: str) -> None:
    with pytest.raises(ehsd.ParameterError) as info:
        tune(DRIVE, **kwargs)  # type: ignore[arg-type]
    assert info.value.key == key


@pytest.mark.slow
def test_robust_tuning_meets_the_constraints_on_every_sample() -> None:
    """With T_c ±20 %, zeta_c ±30 %, k_Qi ±10 % (uniform): the robust design meets the
    constraints on all its Monte Carlo drives, the nominal optimum does not."""
    from ehsd.design.robust import Tolerances, check_robust

    tol = Tolerances({"T_c": 0.2, "zeta_c": 0.3, "k_Qi": 0.1})
    robust = tune(DRIVE, robust=tol, robust_samples=64, seed=2, maxiter=30)
    assert robust.feasible
    on_samples = check_robust(DRIVE, robust.link, tol, samples=64, seed=2)
    assert on_samples.violations == {"unstable": 0.0, "max_overshoot": 0.0, "max_reversals": 0.0}
    assert robust.value == pytest.approx(on_samples.percentiles["settling_time"][-1], rel=1e-9)
    nominal = tune(DRIVE, seed=2)
    nominal_check = check_robust(DRIVE, nominal.link, tol, samples=64, seed=2)
    assert nominal_check.violations["max_overshoot"] > 0.1


# ---------------------------------------------------------------- the complex criterion


def test_criterion_is_its_documented_formula() -> None:
    """J = w_t ts/ts0 + w_o σ + w_r n + w_i ITAE/ITAE0 + w_φ max(0, φmin − φ), by hand."""
    from ehsd.design.criterion import references

    c = ehsd.Criterion(settling_time=1.5, overshoot=0.2, reversals=0.3, itae=0.7, phase_margin=0.05)
    k = np.array([3.0, 6.0, 8.0])
    link = ehsd.RealPD(k=k, T=0.04)
    q = ehsd.step_quality(DRIVE, link)
    m = ehsd.margins(DRIVE, link)
    base = ehsd.step_quality(DRIVE, ehsd.NoLink())
    ts0, itae0 = references(base, DRIVE.D_EHSD, 27.0 / DRIVE.k_fb)
    assert (ts0, itae0) == (float(base.settling_time), float(base.itae))
    pm = np.asarray(m.phase_margin_deg)
    by_hand = (
        1.5 * q.settling_time / ts0
        + 0.2 * q.overshoot_percent
        + 0.3 * q.velocity_reversals
        + 0.7 * q.itae / itae0
        + 0.05 * np.maximum(0.0, 45.0 - pm)
    )
    np.testing.assert_allclose(c.evaluate(q, pm, ts0, itae0), by_hand, rtol=1e-15)
    assert c.formula() == (
        "J = 1.5·ts/ts0 + 0.2·overshoot/% + 0.3·reversals + 0.7·ITAE/ITAE0 + "
        "0.05·max(0, 45° − PM)/°"
    )


def test_criterion_references_without_a_settling_baseline() -> None:
    from ehsd.design.criterion import references

    unstable = ehsd.step_quality(DRIVE, ehsd.RealPD(k=40.0, T=0.0))
    assert not bool(unstable.stable)
    assert references(unstable, 10.0, 0.25) == (0.4, 0.25 / 100.0)


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"overshoot": -1.0}, "criterion.overshoot"),
        ({"itae": math.inf}, "criterion.itae"),
        ({"min_phase_margin": 180.0}, "criterion.min_phase_margin"),
        (
            {"settling_time": 0, "overshoot": 0, "reversals": 0, "itae": 0, "phase_margin": 0},
            "criterion",
        ),
    ],
)
def test_criterion_rejects_bad_weights(kwargs: dict[str, float], key: str) -> None:
    with pytest.raises(ehsd.ParameterError) as info:
        ehsd.Criterion(**kwargs)
    assert info.value.key == key


@pytest.mark.slow
def test_criterion_tuning_beats_a_grid_of_the_criterion() -> None:
    """With overshoot and reversals allowed, the criterion optimum is no worse than any
    point of a 120×120 grid scored by the same criterion (margins included)."""
    from ehsd.design.criterion import references

    cons = Constraints(max_overshoot=5.0, max_reversals=3)
    crit = ehsd.Criterion(
        overshoot=0.2, reversals=0.05, itae=0.5, phase_margin=0.05, min_phase_margin=75.0
    )
    r = tune(DRIVE, objective="criterion", criterion=crit, constraints=cons, seed=1)
    assert r.feasible and r.criterion == crit
    k = np.linspace(*r.bounds["k"], 120)[:, None]
    T = np.linspace(*r.bounds["T"], 120)[None, :]
    link = ehsd.RealPD(k=k, T=T)
    q = ehsd.step_quality(DRIVE, link)
    pm = np.asarray(ehsd.margins(DRIVE, link).phase_margin_deg)
    j = crit.evaluate(q, pm, *references(r.baseline, DRIVE.D_EHSD, 27.0 / DRIVE.k_fb))
    ok = meets(q, max_overshoot=5.0, max_reversals=3)
    assert r.value <= float(np.min(np.where(ok, j, np.inf))) * (1 + 1e-9)
    # the overshoot it accepts is within the constraint, and the weights moved the optimum
    # away from the plain settling-time optimum under the same constraints
    assert float(r.quality.overshoot_percent) <= 5.0
    plain = tune(DRIVE, constraints=cons, seed=1)
    assert r.link.describe() != plain.link.describe()
    assert float(plain.quality.settling_time) <= float(r.quality.settling_time)
    d = r.to_dict()
    assert d["criterion"]["formula"] == crit.formula()
    # the reference is the uncorrected drive's settling time, by definition
    base = ehsd.step_quality(DRIVE, ehsd.NoLink())
    assert d["criterion"]["settling_time_ref"] == float(base.settling_time)


def test_criterion_needs_its_objective() -> None:
    with pytest.raises(ehsd.ParameterError) as info:
        tune(DRIVE, criterion=ehsd.Criterion())
    assert info.value.key == "criterion"


# ---------------------------------------------------------------- margin constraints


@pytest.mark.slow
@pytest.mark.parametrize(
    ("cons", "field", "limit"),
    [
        (Constraints(min_phase_margin=85.0), "phase_margin_deg", 85.0),
        (Constraints(min_gain_margin=12.0), "gain_margin_db", 12.0),
    ],
)
def test_margin_constraints_hold_and_cost_speed(
    tuned: ehsd.design.tuning.TuneResult, cons: Constraints, field: str, limit: float
) -> None:
    """The unconstrained optimum has PM 80.3°, GM 9.0 dB: asking for more is active,
    holds on the final (2000-point) margins, and no 80×80 grid point meeting it is faster."""
    r = tune(DRIVE, constraints=cons, seed=3)
    assert r.feasible
    assert r.margins[field] >= limit - 1e-6
    assert r.margins[field] == pytest.approx(limit, abs=0.05)  # active
    assert next(v for k, v in r.active.items() if k.startswith("min_")) is True
    assert float(r.quality.settling_time) > float(tuned.quality.settling_time)
    k = np.linspace(*r.bounds["k"], 80)[:, None]
    T = np.linspace(*r.bounds["T"], 80)[None, :]
    link = ehsd.RealPD(k=k, T=T)
    q = ehsd.step_quality(DRIVE, link)
    m = ehsd.margins(DRIVE, link)
    limits = {
        "min_phase_margin": cons.min_phase_margin,
        "phase_margin_deg": m.phase_margin_deg,
        "min_gain_margin": cons.min_gain_margin,
        "gain_margin_db": m.gain_margin_db,
    }
    ok = meets(q, **limits)  # type: ignore[arg-type]
    assert float(r.quality.settling_time) <= float(np.min(q.settling_time[ok]))


def test_margin_constraints_need_margins() -> None:
    q = ehsd.step_quality(DRIVE, ehsd.RealPD(k=5.0, T=0.04))
    with pytest.raises(ehsd.ParameterError):
        Constraints(min_phase_margin=45.0).violation(q)  # the margins are not given
    for kwargs in ({"min_phase_margin": 180.0}, {"min_gain_margin": -1.0}):
        with pytest.raises(ehsd.ParameterError):
            Constraints(**kwargs)  # type: ignore[arg-type]


# ---------------------------------------------------------------- boundary optima


@pytest.mark.slow
def test_pid_finds_that_integral_action_forces_an_overshoot() -> None:
    """The cylinder integrates: with k_i > 0 the loop is of type 2 and its step response
    must overshoot, so under "no overshoot" the optimum lies on the face k_i = 0 (which
    the evolution alone never samples); it is then the real PD with T_in = T_f."""
    r = tune(DRIVE, "pid")  # the PID's defaults: its filter held at T_min/10
    assert r.feasible
    assert float(r.link.parameters()["k_i"]) == 0.0  # type: ignore[arg-type]
    assert float(r.link.parameters()["T_f"]) == pytest.approx(0.1 * float(DRIVE.T_min))  # type: ignore[arg-type]
    pd = tune(DRIVE, "real-pd", fixed={"T_in": float(r.link.parameters()["T_f"])})  # type: ignore[arg-type]
    assert float(r.quality.settling_time) == pytest.approx(
        float(pd.quality.settling_time), rel=1e-3
    )
    # any integral action overshoots
    q = ehsd.step_quality(DRIVE, r.link.__class__(**{**r.link.parameters(), "k_i": 0.5}))
    assert float(q.overshoot_percent) > 0


# ---------------------------------------------------------------- the Pareto front


@pytest.fixture(scope="module")
def front() -> ehsd.ParetoFront:
    return ehsd.pareto(DRIVE, levels=(0.0, 0.5, 1.0, 2.0, 5.0), seed=3, cloud=2048)


@pytest.mark.slow
def test_pareto_front_is_monotone_and_within_its_levels(
    front: ehsd.ParetoFront, tuned: ehsd.design.tuning.TuneResult
) -> None:
    ts = front.settling_time
    assert np.all(np.isfinite(ts))
    assert np.all(np.diff(ts) <= 1e-9 * ts[:-1])  # allowing more never costs
    assert np.all(front.overshoot <= front.levels + 1e-9)
    assert ts[0] == pytest.approx(float(tuned.quality.settling_time), rel=1e-6)
    # with only the overshoot's own reversal allowed at the 1 µm hysteresis, a larger
    # overshoot rings back by more than 1 µm: the front flattens at ~0.25 %, 19 % faster
    assert ts[-1] < 0.9 * ts[0]
    rows = front.rows()
    assert [r["max_reversals"] for r in rows] == [0, 1, 1, 1, 1]


def test_pareto_front_beats_its_sampled_cloud(front: ehsd.ParetoFront) -> None:
    """No sampled design meeting the other constraints lies below the front."""
    ok = front.cloud_feasible & np.isfinite(front.cloud_settling_time)
    assert ok.sum() > 20
    for level, ts in zip(front.levels, front.settling_time, strict=True):
        within = ok & (front.cloud_overshoot <= level)
        if level == 0:
            within &= front.cloud_overshoot == 0
        if within.any():
            assert ts <= float(np.min(front.cloud_settling_time[within])) * (1 + 1e-9)


def test_pareto_rejects_bad_levels() -> None:
    for levels in ((), (1.0, 0.5), (-1.0,)):
        with pytest.raises(ehsd.ParameterError) as info:
            ehsd.pareto(DRIVE, levels=levels, cloud=0)
        assert info.value.key == "levels"


@pytest.mark.slow
def test_active_set_worst_case_equals_the_full_search() -> None:
    """Robust tuning optimises the worst case over growing active sets of drives, checks
    the optimum on every drive and polishes it there; it is as good as the search that
    scores every drive for every candidate (quantile 1 − 1e-9 takes that path), to the
    evolution's own convergence (seen: ±5e-4)."""
    from ehsd.design.robust import Tolerances

    tol = Tolerances({"T_c": 0.2, "zeta_c": 0.3, "k_Qi": 0.1})
    fast = tune(DRIVE, robust=tol, robust_samples=64, seed=4)
    full = tune(DRIVE, robust=tol, robust_samples=64, seed=4, robust_quantile=1 - 1e-9)
    assert fast.feasible and full.feasible
    assert fast.value == pytest.approx(full.value, rel=1e-3)
    drives = ehsd.sample_drives(DRIVE, tol, 64, seed=4)
    q = ehsd.step_quality(drives, fast.link)
    assert fast.value == pytest.approx(float(np.max(q.settling_time)), rel=1e-12)
    assert bool(np.all(meets(q)))


@pytest.mark.slow
def test_active_constraints_are_the_binding_ones(tuned: ehsd.design.tuning.TuneResult) -> None:
    """Active = a small improving move violates it.  At the paper optimum no overshoot
    binds; inside a box that holds the gain below the monotonic limit only the bounds
    do; with a phase margin asked beyond the optimum's, the margin binds."""
    assert tuned.active["max_overshoot"] is True
    assert tuned.active["bound:k"] is False and tuned.active["bound:T"] is False
    boxed = tune(DRIVE, bounds={"k": (0.5, 1.0), "T": (0.0, 0.01)}, seed=3)
    assert boxed.active["bound:k"] is True
    assert boxed.active["max_overshoot"] is False and boxed.active["max_reversals"] is False
    pm = tune(DRIVE, constraints=Constraints(min_phase_margin=85.0), seed=3)
    assert pm.active["min_phase_margin"] is True


@pytest.mark.slow
def test_pareto_front_never_rises_on_a_lead_lag_drive() -> None:
    """A lightly damped drive with a lead-lag link: each level starts from the last
    level's optimum (its relaxed constraints admit it), so allowing more overshoot never
    returns a slower design (before: 2 % → 0.0264 s, 3 % → 0.0610 s)."""
    d = ehsd.preset("paper").as_dict()
    d.update(zeta_c=0.26057, T_c=2.5009e-3, k_Qi=4.735e-4)
    drive = ehsd.DriveParameters(**d)
    bounds = {"k": (0.001, 30.6), "T_1": (0.0, 0.1848), "T_2": (1.17e-4, 0.1848)}
    f = ehsd.pareto(drive, "lead-lag", bounds=bounds, levels=(0, 1, 2, 3, 5, 10), cloud=0)
    ts = f.settling_time
    assert np.all(np.isfinite(ts))
    assert np.all(np.diff(ts) <= 0), ts
    assert np.all(f.overshoot <= f.levels + 1e-9)


@pytest.mark.slow
def test_constraints_on_a_chosen_fraction_of_the_drives() -> None:
    """robust_fraction = 0.9: the constraints hold on at least 90 % of the drives (not
    necessarily all), and the design may be faster than the one for every drive."""
    from ehsd.design.robust import Tolerances

    tol = Tolerances({"T_c": 0.2, "zeta_c": 0.3, "k_Qi": 0.1})
    every = tune(DRIVE, robust=tol, robust_samples=64, seed=6, maxiter=40)
    most = tune(
        DRIVE,
        robust=tol,
        robust_samples=64,
        seed=6,
        maxiter=40,
        robust_fraction=0.9,
        robust_quantile=0.9,
    )
    assert every.feasible and most.feasible
    q = ehsd.step_quality(ehsd.sample_drives(DRIVE, tol, 64, seed=6), most.link)
    share = float(np.mean(meets(q)))
    assert 0.9 <= share < 1.0
    assert most.value <= every.value
    assert most.robust is not None and most.robust["fraction"] == 0.9
    with pytest.raises(ehsd.ParameterError):
        tune(DRIVE, robust=tol, robust_fraction=0.0)
