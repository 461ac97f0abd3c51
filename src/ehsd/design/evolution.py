"""Differential evolution, as scipy runs it, over a batched objective.

:func:`evolve` is scipy's ``differential_evolution`` (``best1bin``, ``vectorized=True``,
``updating="deferred"``, a scrambled Sobol' start: :func:`sobol`) reproduced step for step
and draw for draw: each generation's whole population is scored in one call of the
caller's batched objective, a command that tunes does not import scipy (half a second),
and the objective is told each trial's rival (its parent's score), so that a worst-case
robust search scores on every drive only the trial points that can replace their parent.

Kept over calling scipy (``benchmarks/bench_evolution.py``, 2026-12-25 07:00 UTC, a
2-core AMD EPYC VM, load average 1.2-1.4, Python 3.11.7, scipy 1.17.1): on the paper's
drive with tune's defaults (popsize 24, maxiter 60, the default objective and
constraints), three seeds × two runs each, both reach the same point bit for bit, and
the time of scipy's ``differential_evolution(..., vectorized=True)`` over this one's,
both scoring through the same batched evaluation, is 1.04 (min) / 1.01 (median) for the
real PD, 1.15 / 1.12 for a lead-lag, 1.01 / 0.94 for a PID (no feasible PID there: both
end on the same penalty); the bookkeeping alone (a free objective) 1.29 / 1.28,
1.23 / 1.25, 1.24 / 1.27; and ``import scipy.optimize`` costs 0.63 s in a fresh
interpreter.  The evaluation dominates: scipy does not win, and ours saves its import
and a fifth of the bookkeeping, and tells the objective each trial's rival.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["evolve", "sobol"]

#: Bits of the Sobol' sequence of the evolution's start (scipy's default).
_SOBOL_BITS = 30

#: The primitive polynomials and initial direction numbers of the first dimensions of
#: Joe and Kuo's Sobol' sequence (``new-joe-kuo-6.21201``, as ``scipy.stats.qmc.Sobol``
#: ships them; further dimensions are read from scipy's table).
_SOBOL_POLY = (1, 3, 7, 11, 13, 19, 25, 37)
_SOBOL_VINIT = (
    (1,),
    (1,),
    (1, 3),
    (1, 3, 1),
    (1, 1, 1),
    (1, 1, 3, 3),
    (1, 3, 5, 13),
    (1, 1, 5, 5, 17),
)


def _sobol_directions(d: int) -> np.ndarray:
    """The direction numbers (d, bits) of the first ``d`` dimensions, scaled to the bits."""
    poly: tuple[int, ...]
    vinit: tuple[tuple[int, ...], ...]
    if d <= len(_SOBOL_POLY):
        poly = _SOBOL_POLY[:d]
        vinit = _SOBOL_VINIT[:d]
    else:  # scipy's table of all 21201 dimensions, read without importing scipy
        import importlib.util
        from pathlib import Path

        spec = importlib.util.find_spec("scipy")
        assert spec is not None and spec.origin is not None
        with np.load(Path(spec.origin).parent / "stats" / "_sobol_direction_numbers.npz") as z:
            poly = tuple(int(p) for p in z["poly"][:d])
            vinit = tuple(tuple(int(v) for v in row) for row in z["vinit"][:d])
    bits = _SOBOL_BITS
    v = np.zeros((d, bits), dtype=np.uint64)
    v[0, :] = 1
    for k in range(1, d):
        p = poly[k]
        m = p.bit_length() - 1
        v[k, :m] = vinit[k][:m]
        for j in range(m, bits):
            new = int(v[k, j - m])
            for i in range(m):
                if (p >> (m - 1 - i)) & 1:
                    new ^= int(v[k, j - i - 1]) << (i + 1)
            v[k, j] = new
    return v << np.arange(bits - 1, -1, -1, dtype=np.uint64)


def sobol(d: int, n: int, rng: np.random.RandomState | np.random.Generator) -> np.ndarray:
    """The first ``n`` points (n, d) of the scrambled Sobol' sequence (linear matrix
    scrambling and a digital shift), drawn from ``rng`` as ``scipy.stats.qmc.Sobol(d,
    seed=rng).random(n)`` draws them (``qmc.Sobol(d, seed=s)``: ``rng =
    np.random.default_rng(s)``)."""
    bits = _SOBOL_BITS

    def random_bits(shape: tuple[int, ...]) -> np.ndarray:
        if isinstance(rng, np.random.Generator):
            return rng.integers(2, size=shape, dtype=np.uint32).astype(np.uint64)
        return rng.randint(2, size=shape, dtype=np.uint32).astype(np.uint64)

    v = _sobol_directions(d)
    shift = random_bits((d, bits)) @ (np.uint64(1) << np.arange(bits, dtype=np.uint64))
    ltm = np.tril(random_bits((d, bits, bits)))
    ltm[:, np.arange(bits), np.arange(bits)] = 1
    # row p of each matrix as a number (its first column the most significant bit)
    rows = ltm @ (np.uint64(1) << np.arange(bits - 1, -1, -1, dtype=np.uint64))
    scrambled = np.zeros((d, bits), dtype=np.uint64)
    for p in range(bits):
        # bit (bits - 1 - p) of each scrambled number: the parity of (row p) & v
        both = rows[:, p, None] & v
        parity = np.zeros_like(both)
        for b in range(bits):
            parity ^= (both >> np.uint64(b)) & np.uint64(1)
        scrambled |= parity << np.uint64(bits - 1 - p)
    out = np.empty((n, d))
    quasi = shift.copy()
    scale = 1.0 / 2**bits
    out[0] = quasi.astype(np.float64) * scale
    for i in range(n - 1):
        low = (~i & (i + 1)).bit_length() - 1  # the lowest zero bit of i
        quasi ^= scrambled[:, low]
        out[i + 1] = quasi.astype(np.float64) * scale
    return out


def evolve(
    score: Callable[[np.ndarray, np.ndarray | None], np.ndarray],
    lo: np.ndarray,
    hi: np.ndarray,
    *,
    seed: int,
    popsize: int,
    maxiter: int,
    init: np.ndarray | None = None,
    tol: float = 1e-8,
) -> tuple[np.ndarray, np.ndarray]:
    """scipy's ``differential_evolution(func, bounds, strategy="best1bin", mutation=(0.5,
    1), recombination=0.7, tol=tol, seed=seed, popsize=popsize, maxiter=maxiter,
    init="sobol" or init, vectorized=True, updating="deferred", polish=False)``, step for
    step and draw for draw (the same points, scores and result); returns the best point
    and the final population (S, n_params).

    ``score(x, parent)`` scores the points x (n_params, S); ``parent`` is None for the
    first population, else the scores of the points each trial competes with: a trial
    replaces its parent where its score is not larger, so where it is certainly larger
    ``score`` may return any larger value instead (a lower bound: the screening of
    :class:`ehsd.design.problem.TuningProblem`).
    """
    rng = np.random.RandomState(seed)
    limits = np.array(list(zip(lo, hi, strict=True)), dtype=float).T
    mid = 0.5 * (limits[0] + limits[1])
    width = np.fabs(limits[0] - limits[1])
    with np.errstate(divide="ignore"):
        inverse = 1 / width
    inverse[~np.isfinite(inverse)] = 0
    d = limits.shape[1]
    n = max(5, popsize * max(1, d - int(np.count_nonzero(limits[0] == limits[1]))))
    if init is None:
        n = int(2 ** np.ceil(np.log2(n)))
        pop = sobol(d, n, rng)
    else:
        pop = np.clip((np.asarray(init, dtype=np.float64) - mid) * inverse + 0.5, 0, 1)
        n = pop.shape[0]
    index = np.arange(n)

    def scaled(unit: np.ndarray) -> np.ndarray:
        out: np.ndarray = mid + (unit - 0.5) * width
        return out

    def promote() -> None:
        best = int(np.argmin(energies))
        energies[[0, best]] = energies[[best, 0]]
        pop[[0, best], :] = pop[[best, 0], :]

    energies = np.asarray(score(scaled(pop).T, None), dtype=float).reshape(n)
    promote()
    for _ in range(maxiter):
        scale = rng.uniform(0.5, 1.0)  # dithered mutation
        picks = np.empty((n, 2), dtype=index.dtype)
        for c in range(n):
            rng.shuffle(index)
            head = index[:6]
            picks[c] = head[head != c][:2]
        mutant = pop[0] + scale * (pop[picks[:, 0]] - pop[picks[:, 1]])
        fill = rng.randint(d, size=n, dtype="int64")
        cross = rng.uniform(size=(n, d)) < 0.7
        cross[np.arange(n), fill] = True
        trial = np.where(cross, mutant, pop)
        out_of_box = (trial > 1) | (trial < 0)
        if count := int(np.count_nonzero(out_of_box)):
            trial[out_of_box] = rng.uniform(size=count)
        trial_energies = np.asarray(score(scaled(trial).T, energies), dtype=float).reshape(n)
        better = trial_energies <= energies
        pop = np.where(better[:, None], trial, pop)
        energies = np.where(better, trial_energies, energies)
        promote()
        if not np.any(np.isinf(energies)) and np.std(energies) <= tol * np.abs(np.mean(energies)):
            break
    return scaled(pop[0]), scaled(pop)
