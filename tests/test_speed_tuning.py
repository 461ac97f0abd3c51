"""The tuner's own differential evolution and its screened worst case are the same search.

:func:`ehsd.design.evolution.evolve` reproduces scipy's ``differential_evolution``
(``best1bin``, deferred, vectorised, a scrambled Sobol' start) so that tuning does not
import scipy; these tests hold it to scipy's points bit for bit.  The worst-case robust
search scores a trial on every drive only where a few drives' lower bound lets it win
(:meth:`ehsd.design.problem.TuningProblem._screened`): the tests hold it to the unscreened
search's result.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.optimize import differential_evolution
from scipy.stats import qmc

from ehsd import preset
from ehsd.design import problem as tuning
from ehsd.design.evolution import evolve as _evolution
from ehsd.design.evolution import sobol as _sobol
from ehsd.design.robust import Tolerances
from ehsd.design.tuning import tune


@pytest.mark.parametrize("d", [1, 2, 3, 5, 9])
@pytest.mark.parametrize("seed", [0, 7])
def test_sobol_is_scipys(d: int, seed: int) -> None:
    for n in (32, 128, 100):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # scipy warns on n = 100, not a power of 2
            ours = np.random.RandomState(seed)
            theirs = np.random.RandomState(seed)
            expected = qmc.Sobol(d, seed=theirs).random(n)
            assert np.array_equal(_sobol(d, n, ours), expected)
            assert ours.randint(1 << 30) == theirs.randint(1 << 30)  # the same draws used
            generated = qmc.Sobol(d, seed=seed).random(n)  # an int seed: default_rng
            assert np.array_equal(_sobol(d, n, np.random.default_rng(seed)), generated)


_PROBLEMS = [
    ("bowl", 1, 0, 60, False),
    ("bowl", 2, 3, 60, False),
    ("waves", 3, 5, 30, False),
    ("penalty", 2, 0, 40, False),
    ("steps", 2, 1, 60, False),
    ("waves", 2, 2, 20, True),
]


@pytest.mark.parametrize(("kind", "d", "seed", "maxiter", "start"), _PROBLEMS)
def test_evolution_is_scipys(kind: str, d: int, seed: int, maxiter: int, start: bool) -> None:
    rng = np.random.default_rng(seed)
    lo = rng.uniform(-2.0, 0.0, d)
    hi = lo + rng.uniform(0.1, 3.0, d)
    c = rng.uniform(-1.0, 1.0, d)

    def f(x: np.ndarray) -> np.ndarray:
        if kind == "bowl":
            out: np.ndarray = ((x - c[:, None]) ** 2).sum(0)
        elif kind == "waves":
            out = np.abs(np.sin(5 * x)).sum(0) + 0.1 * (x**2).sum(0)
        elif kind == "penalty":  # a penalised region, as the tuner's infeasible designs
            out = np.where(x[0] > c[0], 1e6 + x[0], (x**2).sum(0))
        else:  # plateaus: the population converges before maxiter
            out = np.floor(3 * x).sum(0) * 1.0
        return out

    init = lo + rng.random((12, d)) * (hi - lo) if start else None
    expected = differential_evolution(
        f,
        list(zip(lo, hi, strict=True)),
        vectorized=True,
        updating="deferred",
        tol=1e-8,
        polish=False,
        init="sobol" if init is None else init,
        seed=seed,
        popsize=8,
        maxiter=maxiter,
    )
    x, population = _evolution(
        lambda x, parent: f(x), lo, hi, seed=seed, popsize=8, maxiter=maxiter, init=init
    )
    assert np.array_equal(x, expected.x)
    assert np.array_equal(population, expected.population)


@pytest.mark.slow
def test_screened_worst_case_is_the_same_search(monkeypatch: pytest.MonkeyPatch) -> None:
    drive = preset("paper")
    tolerances = Tolerances({"T_c": 0.2, "zeta_c": 0.3})
    opts = {"robust": tolerances, "robust_samples": 24, "popsize": 6, "maxiter": 12}
    screened = tune(drive, "real-pd", **opts)  # type: ignore[arg-type]
    monkeypatch.setattr(tuning.TuningProblem, "_screening", property(lambda self: False))
    plain = tune(drive, "real-pd", **opts)  # type: ignore[arg-type]
    assert screened.link.describe() == plain.link.describe()
    assert screened.value == plain.value
    assert screened.feasible == plain.feasible
    assert screened.evaluations < plain.evaluations
