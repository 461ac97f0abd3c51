"""The choice of the kind of correction (issue 4): every kind tuned under the same
constraints, ranked, with the following error velocity feedback costs."""

from __future__ import annotations

import math

import pytest

import ehsd

DRIVE = ehsd.preset("paper")


@pytest.mark.slow
def test_ranking_and_recommendation() -> None:
    kinds = ("none", "ideal-pd", "acceleration-fb", "velocity-fb")
    choice = ehsd.choose(DRIVE, kinds=kinds, ramp_rate=10.0)
    assert {c.kind for c in choice.ranking} == set(kinds)
    feasible = [c for c in choice.ranking if c.feasible]
    # feasible first, by settling time
    values = [c.value for c in feasible]
    assert values == sorted(values)
    assert choice.ranking[: len(feasible)] == feasible
    for c in feasible:
        assert float(c.quality.overshoot_percent) == 0
        assert int(c.quality.velocity_reversals) == 0
    best = choice.best
    assert best.kind == "ideal-pd"
    assert float(best.quality.settling_time) < float(choice.baseline.settling_time) / 4
    vel = next(c for c in choice.ranking if c.kind == "velocity-fb")
    # velocity feedback reacts to the steady speed: its ramp error has the extra term
    # V k_v/k_fb beside V/(D k) (tests/test_feedback.py derives it)
    V = DRIVE.k_yu * 10.0
    link = vel.link
    assert isinstance(link, ehsd.VelocityFeedback)
    expected = V * (float(link.k_v) / DRIVE.k_fb + 1.0 / (DRIVE.D_EHSD * float(link.k)))
    assert math.isclose(vel.following_error, expected, rel_tol=1e-10)
    assert vel.following_error > best.following_error
    text = choice.recommendation()
    assert text.startswith("Recommended: ideal-pd")
    assert "Velocity feedback follows a 10 V/s ramp" in text
    d = choice.to_dict()
    assert d["ranking"][0]["kind"] == "ideal-pd"
    assert math.isnan(best.robust_violation)


@pytest.mark.slow
def test_robust_choice_and_criterion() -> None:
    """Tuned over the drives (robust_tune), the chosen design meets the constraints on
    every one of them; its worst case is the largest objective over them."""
    tol = ehsd.Tolerances({"T_c": 0.2, "zeta_c": 0.3, "k_Qi": 0.1})
    c = ehsd.choose(
        DRIVE, kinds=("none", "real-pd"), tolerances=tol, robust_samples=32, robust_tune=True
    )
    best = c.best
    assert best.kind == "real-pd" and best.feasible
    assert best.robust_violation == 0.0
    drives = ehsd.sample_drives(DRIVE, tol, 32, seed=0)
    q = ehsd.step_quality(drives, best.link)
    assert math.isclose(best.robust_worst, float(q.settling_time.max()), rel_tol=1e-12)
    assert math.isclose(best.value, best.robust_worst, rel_tol=1e-12)
    assert "Over 32 drives within tolerance, 0 % violate a constraint" in c.recommendation()
    # the complex criterion ranks by J; the baseline's J is its own ts/ts0 + ITAE/ITAE0 = 2
    crit = ehsd.Criterion(overshoot=0.1, reversals=0.1, itae=1.0, phase_margin=0.0)
    j = ehsd.choose(DRIVE, kinds=("none", "ideal-pd"), objective="criterion", criterion=crit)
    none = next(r for r in j.ranking if r.kind == "none")
    assert math.isclose(none.value, 2.0, rel_tol=1e-12)
    assert j.best.kind == "ideal-pd" and j.best.value < 1.0
    assert j.to_dict()["criterion"]["formula"] == crit.formula()


@pytest.mark.slow
def test_robust_choice_judges_the_baseline_over_the_drives_too() -> None:
    """With wide tolerances the uncorrected drive violates "no reversal" on some drives:
    tuned robustly, the kinds are all judged on every drive, the baseline too."""
    wide = ehsd.Tolerances({"zeta_c": 0.9, "T_c": 0.5, "k_Qi": 0.5})
    c = ehsd.choose(
        DRIVE, kinds=("none", "real-pd"), tolerances=wide, robust_samples=256, robust_tune=True
    )
    none = next(r for r in c.ranking if r.kind == "none")
    assert none.robust_violation > 0
    assert not none.feasible
    assert none.value == none.robust_worst
    assert c.best.kind == "real-pd" and c.best.feasible and c.best.robust_violation == 0
    # a recommended baseline reads as such
    only = ehsd.choose(DRIVE, kinds=("none",))
    assert only.recommendation().startswith("Recommended: no correction")
