"""Tuning under machining constraints (no overshoot, no velocity reversal).

Reference: a dense grid search over the same bounds and constraints (the optimiser must
beat every grid point), and re-simulation on a 20× finer internal grid.
"""

from __future__ import annotations

import numpy as np
import pytest

import ehsd
from ehsd._tuning import Constraints, default_bounds, tune

DRIVE = ehsd.preset("paper")


@pytest.fixture(scope="module")
def tuned() -> ehsd._tuning.TuneResult:
    return tune(DRIVE, seed=3)


def _grid_best(
    drive: ehsd.DriveParameters, bounds: dict[str, tuple[float, float]], n: int
) -> float:
    k = np.linspace(*bounds["k"], n)
    T = np.linspace(*bounds["T"], n)
    q = ehsd.step_quality(drive, ehsd.RealPD(k=k[:, None], T=T[None, :]))
    ok = q.stable & (q.overshoot_percent <= 0) & (q.velocity_reversals <= 0)
    return float(np.min(np.where(ok, q.settling_time, np.inf)))


def test_tuned_design_beats_a_dense_grid(tuned: ehsd._tuning.TuneResult) -> None:
    assert tuned.feasible
    assert float(tuned.quality.overshoot_percent) == 0
    assert int(tuned.quality.velocity_reversals) == 0
    best_grid = _grid_best(DRIVE, tuned.bounds, 300)
    assert float(tuned.quality.settling_time) <= best_grid


def test_tuned_design_meets_constraints_on_a_finer_grid(tuned: ehsd._tuning.TuneResult) -> None:
    fine = ehsd.step_quality(DRIVE, tuned.link, refine=20)
    assert float(fine.overshoot_percent) == 0
    assert int(fine.velocity_reversals) == 0
    assert float(fine.settling_time) == pytest.approx(float(tuned.quality.settling_time), rel=1e-6)


def test_faster_than_the_papers_design_brought_within_the_constraints(
    tuned: ehsd._tuning.TuneResult,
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


def test_allowing_overshoot_buys_speed(tuned: ehsd._tuning.TuneResult) -> None:
    loose = tune(DRIVE, constraints=Constraints(max_overshoot=2.0, max_reversals=5), seed=3)
    assert loose.feasible
    assert float(loose.quality.settling_time) < float(tuned.quality.settling_time)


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


def test_robust_tuning_meets_the_constraints_on_every_sample() -> None:
    """With T_c ±20 %, zeta_c ±30 %, k_Qi ±10 % (uniform): the robust design meets the
    constraints on all its Monte Carlo drives, the nominal optimum does not."""
    from ehsd._robust import Tolerances, check_robust

    tol = Tolerances({"T_c": 0.2, "zeta_c": 0.3, "k_Qi": 0.1})
    robust = tune(DRIVE, robust=tol, robust_samples=64, seed=2, maxiter=30)
    assert robust.feasible
    on_samples = check_robust(DRIVE, robust.link, tol, samples=64, seed=2)
    assert on_samples.violations == {"unstable": 0.0, "max_overshoot": 0.0, "max_reversals": 0.0}
    assert robust.value == pytest.approx(on_samples.percentiles["settling_time"][-1], rel=1e-9)
    nominal = tune(DRIVE, seed=2)
    nominal_check = check_robust(DRIVE, nominal.link, tol, samples=64, seed=2)
    assert nominal_check.violations["max_overshoot"] > 0.1
