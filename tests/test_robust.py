"""Monte Carlo robustness over the tolerances of the drive's parameters."""

from __future__ import annotations

import itertools
import tracemalloc

import numpy as np
import pytest
from scipy import stats

import ehsd
from ehsd.design.robust import PERCENTILES, Tolerances, check_robust, sample_drives

DRIVE = ehsd.preset("paper")
TOL = Tolerances({"T_c": 0.2, "zeta_c": 0.3, "k_Qi": 0.1})


def test_samples_stay_within_tolerance_and_are_reproducible() -> None:
    for dist in ("uniform", "normal"):
        tol = Tolerances(TOL.relative, distribution=dist)
        d = sample_drives(DRIVE, tol, 5000, seed=4)
        for name, width in tol.relative.items():
            rel = np.asarray(getattr(d, name)) / getattr(DRIVE, name) - 1
            assert np.all(np.abs(rel) <= width + 1e-15)
            assert np.std(rel) > width / 6
        assert np.array_equal(d.T_c, sample_drives(DRIVE, tol, 5000, seed=4).T_c)
    assert np.all(np.asarray(d.T_cw) == DRIVE.T_cw)  # untoleranced parameters stay


@pytest.mark.parametrize(
    ("distribution", "law"),
    [
        ("uniform", stats.uniform(loc=-1.0, scale=2.0)),  # on ±width
        ("normal", stats.norm(loc=0.0, scale=1.0 / 3.0)),  # width = 3σ (truncated there)
    ],
)
def test_the_sampler_draws_the_stated_distribution(
    distribution: str, law: stats.rv_continuous
) -> None:
    """Each toleranced parameter, relative to its nominal value and divided by its width,
    follows the stated law (Kolmogorov–Smirnov), centred on the nominal value, reaching
    the ends of the tolerance, and independently of the other parameters."""
    n = 20_000
    tol = Tolerances(TOL.relative, distribution=distribution)
    d = sample_drives(DRIVE, tol, n, seed=11)
    scaled = {
        name: (np.asarray(getattr(d, name)) / getattr(DRIVE, name) - 1) / width
        for name, width in tol.relative.items()
    }
    for name, x in scaled.items():
        assert stats.kstest(x, law.cdf).pvalue > 1e-3, name
        assert abs(np.mean(x)) < 4 * law.std() / np.sqrt(n), name
        assert np.max(np.abs(x)) > 0.99 and np.max(np.abs(x)) <= 1.0 + 1e-12, name
    names = list(scaled)
    for a, b in itertools.combinations(names, 2):
        assert abs(np.corrcoef(scaled[a], scaled[b])[0, 1]) < 0.04, (a, b)
    # the same seed draws the same drives whatever the order of the tolerances
    swapped = Tolerances(dict(reversed(list(tol.relative.items()))), distribution=distribution)
    assert np.array_equal(sample_drives(DRIVE, swapped, n, seed=11).T_c, d.T_c)


def test_violating_fractions_are_those_of_the_drives() -> None:
    """The violating fractions of the reversal and overshoot limits are those of the same
    drives simulated directly and checked here against the limits."""
    tol = ehsd.Tolerances({"T_c": 0.2, "zeta_c": 0.3})
    link = ehsd.RealPD(k=5.0, T=0.045)
    cons = ehsd.Constraints(max_overshoot=0.05, max_reversals=1)
    check = check_robust(DRIVE, link, tol, samples=400, seed=3, constraints=cons)
    q = ehsd.step_quality(sample_drives(DRIVE, tol, 400, seed=3), link)
    good = np.asarray(q.stable & q.settled)
    over = ~good | (np.asarray(q.overshoot_percent) > 0.05)
    back = ~good | (np.asarray(q.velocity_reversals) > 1)
    assert check.violations["max_overshoot"] == pytest.approx(float(np.mean(over)), abs=1e-12)
    assert check.violations["max_reversals"] == pytest.approx(float(np.mean(back)), abs=1e-12)
    assert 0 < check.violations["max_overshoot"] < 1


@pytest.mark.slow
def test_check_of_a_hundred_thousand_samples_in_bounded_memory() -> None:
    link = ehsd.RealPD(k=6.0, T=0.04)
    check_robust(DRIVE, link, TOL, samples=100)  # compile outside the measurement
    tracemalloc.start()
    r = check_robust(DRIVE, link, TOL, samples=100_000, seed=1)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert r.samples == 100_000
    assert peak < 400 * 2**20, f"peak {peak / 2**20:.0f} MiB"
    ts = r.percentiles["settling_time"]
    assert len(ts) == len(PERCENTILES) and ts == sorted(ts)
    # the paper's design overshoots on (nearly) every drive of the box
    assert r.violations["max_overshoot"] > 0.99
    assert r.stable_fraction == 1.0
    counts, edges = r.histograms["settling_time"]
    assert counts.sum() == 100_000 and edges.size == counts.size + 1


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"relative": {"T_x": 0.1}}, "tolerances.T_x"),
        ({"relative": {"T_c": 1.5}}, "tolerances.T_c"),
        ({"relative": {"T_c": 0.1}, "distribution": "beta"}, "tolerances.distribution"),
    ],
)
def test_bad_tolerances(kwargs: dict[str, object], key: str) -> None:
    with pytest.raises(ehsd.ParameterError) as info:
        Tolerances(**kwargs)  # type: ignore[arg-type]
    assert info.value.key == key


def test_margin_constraints_over_the_drives() -> None:
    """The margins' percentiles and violating fractions are those of the margins of the
    same drives computed directly."""
    tol = ehsd.Tolerances({"T_c": 0.2, "zeta_c": 0.3})
    link = ehsd.RealPD(k=5.3, T=0.0498)
    check = ehsd.check_robust(
        ehsd.preset("paper"),
        link,
        tol,
        samples=300,
        seed=5,
        constraints=ehsd.Constraints(min_phase_margin=80.0, min_gain_margin=6.0),
    )
    drives = ehsd.sample_drives(ehsd.preset("paper"), tol, 300, seed=5)
    m = ehsd.margins(drives, link)
    pm, gm = np.asarray(m.phase_margin_deg), np.asarray(m.gain_margin_db)
    assert check.violations["min_phase_margin"] == pytest.approx(np.mean(pm < 80.0), abs=1e-12)
    assert check.violations["min_gain_margin"] == pytest.approx(np.mean(gm < 6.0), abs=1e-12)
    assert 0 < check.violations["min_phase_margin"] < 1
    assert check.percentiles["phase_margin_deg"][-1] == pytest.approx(pm.max(), rel=1e-12)
    plain = ehsd.check_robust(ehsd.preset("paper"), link, tol, samples=300, seed=5)
    assert "min_phase_margin" not in plain.violations
    assert "phase_margin_deg" not in plain.percentiles
