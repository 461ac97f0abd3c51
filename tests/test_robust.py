"""Monte Carlo robustness over the tolerances of the drive's parameters."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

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
