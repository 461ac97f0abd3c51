"""Tuning a correcting link under the constraints of machining (issue: `ehsd tune`).

The paper stops at "select the optimal values by a complex quality criterion, taking into
account that machining forbids overshoot and reversal of the piston's speed".  Here the
selection is an optimisation: minimise an objective of the exact step figures (settling
time by default) subject to hard constraints (overshoot, velocity reversals, stability
margins), over bounds of the link's parameters.

The global search is scipy's differential evolution (``best1bin``, ``vectorized=True``,
``updating="deferred"``, a scrambled Sobol' start), reproduced here bit for bit
(:func:`_evolution`): each generation's whole population is scored in one call of the
batched core, a command that tunes does not import scipy (half a second), and a
worst-case robust search scores on every drive only the trial points that can replace
their parent.  A local polish then refines the best point with batched pattern search (a
cloud of trial points per step, each scored exactly), keeping every constraint.
Everything is reproducible from ``seed``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.compute.frequency import margins
from ehsd.compute.metrics import DEFAULT_OBJECTIVE, OBJECTIVES
from ehsd.compute.quality import REVERSAL_TOL, ReversalTol, StepQuality, step_quality
from ehsd.design.bounds import Bounds, default_bounds, search_space
from ehsd.design.constraints import Constraints, link_figures
from ehsd.design.criterion import Criterion, references
from ehsd.design.robust import Tolerances, sample_drives
from ehsd.errors import ParameterError
from ehsd.model.links import LINK_TYPES, Link, NoLink, link_class, make_link
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import FloatArray

if TYPE_CHECKING:
    from ehsd.compute.cluster import Runner
    from ehsd.design.sampling import Sampling

__all__ = [
    "OBJECTIVES",
    "PARETO_LEVELS",
    "SPLIT_DESIGNS",
    "Constraints",
    "ParetoFront",
    "TuneResult",
    "default_bounds",
    "pareto",
    "tune",
]

#: Penalty added to infeasible designs (objectives are in seconds or m·s², far below it).
_PENALTY = 1e6


@dataclass(frozen=True, eq=False)
class TuneResult:
    """The best design found by :func:`tune`.

    Attributes
    ----------
    link
        The tuned link (SI parameters).
    quality, baseline
        Figures of the tuned and of the uncorrected drive.
    speedup
        Baseline settling time / tuned settling time.
    objective, value
        What was minimised and its value at the optimum (with tolerances: its quantile
        over the Monte Carlo drives; ``quality`` is the nominal drive's).
    feasible
        The design meets every constraint (else it is the least infeasible point).
    constraints, active
        The constraints and which of them are active at the optimum.
    margins
        Stability margins of the tuned design (:meth:`ehsd.Margins.record`).
    criterion
        The weights of the ``criterion`` objective (``None`` for the other objectives).
    references
        The criterion's references (t_s0 [s], ITAE_0 [m·s²]).
    bounds
        Search bounds per parameter (SI).
    evaluations, seconds
        Designs scored and wall time.
    robust
        ``None``, or what ``value`` is over when tuned robustly: ``samples``,
        ``quantile`` (1: the worst case), ``tolerances`` and ``distribution``.
    sampling
        ``None`` (a continuous link), or the digital realisation it was tuned as
        (:class:`ehsd.design.sampling.Sampling`): its step figures are the sampled loop's.
    """

    link: Link
    quality: StepQuality
    baseline: StepQuality
    speedup: float
    objective: str
    value: float
    feasible: bool
    constraints: Constraints
    active: dict[str, bool]
    margins: dict[str, Any]
    criterion: Criterion | None
    references: tuple[float, float]
    bounds: dict[str, tuple[float, float]]
    evaluations: int
    seconds: float
    robust: dict[str, Any] | None = None
    sampling: Sampling | None = None

    @property
    def idealised(self) -> bool:
        """The tuned link has no inertia (T_in = 0, or the ideal PD): an idealisation of
        a real device, which always has T_in > 0 (condition (3) of the paper)."""
        return self.link.idealised()

    def to_dict(self) -> dict[str, Any]:
        """JSON form: ``link``, ``metrics``, ``baseline``, ``speedup``, ``constraints``, …"""
        from ehsd.compute.quality import plain_value

        out: dict[str, Any] = {
            "link": self.link.describe(),
            "metrics": self.quality.record(),
            "baseline": self.baseline.record(),
            "speedup": plain_value(self.speedup),
            "objective": self.objective,
            "value": plain_value(self.value),
            "feasible": self.feasible,
            "constraints": {**self.constraints.to_dict(), "active": self.active},
            "margins": self.margins,
            "idealised": self.idealised,
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "evaluations": self.evaluations,
            "seconds": self.seconds,
            "robust": self.robust,
            "sampling": None if self.sampling is None else self.sampling.to_dict(),
        }
        if self.criterion is not None:
            out["criterion"] = {
                "weights": self.criterion.to_dict(),
                "formula": self.criterion.formula(),
                "settling_time_ref": self.references[0],
                "itae_ref": self.references[1],
            }
        return out


#: A parameter within this fraction of its range's width from an end sits at that end.
_AT_BOUND = 1e-4


def tune(
    drive: DriveParameters,
    link_type: str = "real-pd",
    *,
    objective: str = DEFAULT_OBJECTIVE,
    constraints: Constraints | None = None,
    criterion: Criterion | None = None,
    bounds: dict[str, tuple[float, float]] | None = None,
    fixed: dict[str, float] | None = None,
    seed: int = 0,
    popsize: int = 24,
    maxiter: int = 60,
    step: float = 27.0,
    band: float = 0.02,
    reversal_tol: ReversalTol = REVERSAL_TOL,
    robust: Tolerances | None = None,
    robust_samples: int = 256,
    robust_quantile: float = 1.0,
    robust_fraction: float = 1.0,
    sampling: Sampling | None = None,
    runner: Runner | None = None,
) -> TuneResult:
    """Best link parameters under hard constraints (global search, then local polish).

    Parameters
    ----------
    drive
        A single drive.
    link_type
        Config name of the link to tune.
    objective
        One of :data:`OBJECTIVES`; ``criterion`` is the weighted sum of
        :class:`ehsd.Criterion`.
    constraints
        Hard constraints (default: no overshoot, no reversal).
    criterion
        Weights of the ``criterion`` objective (default :class:`ehsd.Criterion`).
    bounds
        ``{parameter: (lo, hi)}`` of parameters to search [SI].
    fixed
        ``{parameter: value}`` of parameters to hold [SI] (e.g. ``{"T_in": 1e-4}``).  A
        parameter in neither takes the kind's default (:func:`ehsd.design.bounds.search_space`):
        searched over bounds scaled to the drive's stable region, or held at its default.
    seed
        Seed of the differential evolution (reproducible results).
    popsize, maxiter
        Population size multiplier and generations of the differential evolution.
    step, band, reversal_tol
        As for :func:`ehsd.step_quality`.
    robust
        Tolerances of the drive's parameters: optimise the ``robust_quantile`` of the
        objective over ``robust_samples`` Monte Carlo drives (drawn once from ``seed``)
        and require the constraints on ``robust_fraction`` of them.
    robust_samples, robust_quantile
        Monte Carlo drives, and the quantile of the objective minimised (1.0: the worst
        case).
    robust_fraction
        Fraction of the Monte Carlo drives on which the constraints must hold (1.0: on
        every one).
    sampling
        Tune the link as a digital controller (:class:`ehsd.design.sampling.Sampling`):
        every candidate's step figures are those of the sampled-data loop.  A series kind
        only; the margins stay those of the continuous link.
    runner
        Where the large evaluations run (:func:`ehsd.compute.cluster.runner`; default:
        in this process).  On a cluster, a population scored on at least
        :data:`SPLIT_DESIGNS` designs × drives is split into chunks of its designs, run
        on the workers and put back in order: a design's figures do not depend on the
        other designs of its batch, so the search takes the same steps and the result is
        the same, bit for bit, as in process (only :attr:`TuneResult.seconds` differs).

    Examples
    --------
    >>> from ehsd import preset
    >>> r = tune(preset("paper"))
    >>> r.feasible, str(r.quality.character), round(r.speedup, 1)
    (True, 'monotonic', 5.1)
    """
    if objective not in OBJECTIVES:
        raise ParameterError("objective", objective, f"one of {', '.join(OBJECTIVES)}")
    if not link_class(link_type).PARAMETERS:
        tunable = ", ".join(k for k, cls in LINK_TYPES.items() if cls.PARAMETERS)
        raise ParameterError("link.type", link_type, f"a link type with parameters ({tunable})")
    if criterion is not None and objective != "criterion":
        raise ParameterError("criterion", criterion, "objective = 'criterion' to use it")
    if not (0.0 < robust_quantile <= 1.0):
        raise ParameterError("robust_quantile", robust_quantile, "a fraction in (0, 1]")
    if not (0.0 < robust_fraction <= 1.0):
        raise ParameterError("robust_fraction", robust_fraction, "a fraction in (0, 1]")
    t0 = time.perf_counter()
    problem = _Problem(
        drive,
        link_type,
        objective=objective,
        constraints=constraints or Constraints(),
        criterion=(criterion or Criterion()) if objective == "criterion" else None,
        space=search_space(drive, link_type, bounds=bounds, fixed=fixed),
        opts={"step": step, "band": band, "reversal_tol": reversal_tol},
        robust=robust,
        robust_samples=robust_samples,
        robust_quantile=robust_quantile,
        robust_fraction=robust_fraction,
        seed=seed,
        sampling=sampling,
        runner=runner,
    )
    worst_case = robust_quantile == 1.0 and robust_fraction == 1.0
    if robust is not None and worst_case and robust_samples > _SCENARIOS:
        best, best_f = problem.robust_search(seed=seed, popsize=popsize, maxiter=maxiter)
    else:
        best, best_f, _ = problem.search(seed=seed, popsize=popsize, maxiter=maxiter)
    return problem.result(best, best_f, time.perf_counter() - t0)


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


def _sobol(d: int, n: int, rng: np.random.RandomState | np.random.Generator) -> np.ndarray:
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


def _evolution(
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
    ``score`` may return any larger value instead (a lower bound, :meth:`_Problem.score_trials`).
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
        pop = _sobol(d, n, rng)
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


#: Monte Carlo drives of the first active set of robust (worst-case) tuning.
_SCENARIOS = 16

#: Drives of the first screen of a worst-case search (:meth:`_Problem._screened`).
_SCREENED = 2

#: Points of the frequency grid that brackets the crossovers while tuning (the final
#: design's margins use the full default grid).
_TUNE_MARGIN_POINTS = 400


def _margin_figures(
    pm: np.ndarray | None, gm: np.ndarray | None, link: Link, q: StepQuality, cons: Constraints
) -> dict[str, Any]:
    """The margins and, where ``cons`` limits one, the link's own figures (its noise gain)
    as figures of the constraints (:meth:`Constraints.violation`)."""
    out: dict[str, Any] = {"phase_margin_deg": pm, "gain_margin_db": gm}
    if cons.needs_link_figures:
        out.update(link_figures(link, tuple(np.shape(q.stable))))
    return out


#: Designs × drives from which a population's evaluation is split into chunks of its
#: designs on a cluster (:class:`ehsd.compute.cluster.Runner`); smaller ones are scored
#: in process, where a round trip to the workers would cost more than it saves.  Either
#: way the figures are the same: the threshold decides where, never what.
SPLIT_DESIGNS = 4096

#: Designs × drives a chunk of a split evaluation scores at least (a task's overhead on
#: a worker is a few milliseconds, ~100 designs' step figures).
_CHUNK_DESIGNS = 1024


def _make_link(link_type: str, names: tuple[str, ...], fixed: dict[str, float], x: Any) -> Link:
    """The link at parameters ``x`` (n_params,) or a population (n_params, S)."""
    if x.ndim == 1:
        return make_link(link_type, **{n: float(v) for n, v in zip(names, x, strict=True)}, **fixed)
    return make_link(link_type, **{n: x[i][:, None] for i, n in enumerate(names)}, **fixed)


@dataclass(frozen=True, eq=False)
class _Scoring:
    """What scores a population on a set of drives (:meth:`evaluate`): a record that
    pickles, so that a chunk of a population can be scored on a cluster's worker
    (:func:`_score_chunk`) exactly as in process."""

    link_type: str
    names: tuple[str, ...]
    fixed: dict[str, float]
    drives: DriveParameters
    objective: str
    cons: Constraints
    step_cons: Constraints
    criterion: Criterion | None
    references: tuple[float, float]
    opts: dict[str, Any]
    search_opts: dict[str, Any]
    sampling: Sampling | None
    need_pm: bool
    need_gm: bool

    def quality(self, drives: DriveParameters, link: Link, *, search: bool) -> StepQuality:
        """The step figures of the candidates: of the sampled-data loop for a digital
        link, else exact continuous ones (``search``: with the span cut-off)."""
        if self.sampling is not None:
            return self.sampling.quality(drives, link, **self.opts)
        return step_quality(drives, link, **(self.search_opts if search else self.opts))

    def evaluate(
        self, x: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, StepQuality, np.ndarray | None, np.ndarray | None]:
        """Objective and violation (S, m) of a population x (n_params, S), the figures,
        and the margins where they were computed.  Row s depends on design s alone (and
        the drives), not on the other designs of the batch."""
        S = x.shape[1]
        link = _make_link(self.link_type, self.names, self.fixed, x)
        q = self.quality(self.drives, link, search=True)
        pm = gm = None
        if self.need_pm or self.need_gm:
            shape = tuple(np.shape(q.stable))
            # the margins cost ~20 designs' step figures: only for designs that pass the rest
            ok = np.asarray(q.stable & q.settled).ravel()
            ok &= np.asarray(self.step_cons.violation(q)).ravel() == 0
            pm = np.full(ok.size, np.nan)
            gm = np.full(ok.size, np.nan)
            idx = np.flatnonzero(ok)
            if idx.size:
                mg = margins(
                    self.drives.take(idx, shape),
                    link.take(idx, shape),
                    points=_TUNE_MARGIN_POINTS,
                )
                pm[idx] = np.asarray(mg.phase_margin_deg).ravel()
                gm[idx] = np.asarray(mg.gain_margin_db).ravel()
            pm, gm = pm.reshape(shape), gm.reshape(shape)
        if self.criterion is not None:
            ts_ref, itae_ref = self.references
            value = self.criterion.evaluate(q, pm if pm is not None else np.nan, ts_ref, itae_ref)
        else:
            value = np.asarray(q.metric(self.objective), dtype=float)
        value = np.nan_to_num(value, nan=_PENALTY).reshape(S, -1)
        viol = self.cons.violation(q, _margin_figures(pm, gm, link, q, self.cons)).reshape(S, -1)
        return value, viol, q, pm, gm


def _score_chunk(task: tuple[_Scoring, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Objective and violation (n, m) of a chunk x (n_params, n) of a population: a task
    of a split evaluation (:meth:`_Problem.values`), on a worker or in process."""
    scoring, x = task
    value, viol, *_ = scoring.evaluate(x)
    return value, viol


class _Problem:
    """One tuning problem: the objective and constraints of a population, scored in one
    batched call, and the search over the box."""

    def __init__(
        self,
        drive: DriveParameters,
        link_type: str,
        *,
        objective: str,
        constraints: Constraints,
        criterion: Criterion | None,
        space: tuple[Bounds, dict[str, float]],
        opts: dict[str, Any],
        robust: Tolerances | None,
        robust_samples: int,
        robust_quantile: float,
        seed: int,
        robust_fraction: float = 1.0,
        sampling: Sampling | None = None,
        runner: Runner | None = None,
    ) -> None:
        bounds, fixed = space  # complete and checked (search_space)
        self.runner = runner
        self.drive = drive
        self.link_type = link_type
        self.objective = objective
        self.cons = constraints
        self.criterion = criterion
        self.names = list(bounds)
        self.lo = np.array([bounds[n][0] for n in self.names])
        self.hi = np.array([bounds[n][1] for n in self.names])
        self.fixed = fixed
        self.robust = robust
        self.quantile = robust_quantile
        self.fraction = robust_fraction
        self.count = 0
        self.base = step_quality(drive, NoLink(), **opts)
        self.references = references(
            self.base, float(drive.D_EHSD), float(opts["step"]) / float(drive.k_fb)
        )
        # a candidate 50 times slower than the uncorrected drive cannot win: skip it
        base_ts = float(self.base.settling_time)
        span = 50.0 * base_ts if math.isfinite(base_ts) else 200.0 * self.references[0]
        self.opts = opts
        self.search_opts = {**opts, "max_span": span}
        # the Monte Carlo drives, drawn once: a population is scored on all of them at once
        self.drives = (
            sample_drives(drive, robust, robust_samples, seed=seed) if robust is not None else drive
        )
        self.m = robust_samples if robust is not None else 1
        self.all_drives, self.m_all = self.drives, self.m
        self.need_pm = constraints.min_phase_margin is not None or (
            criterion is not None and criterion.needs_margins
        )
        self.need_gm = constraints.min_gain_margin is not None
        self.step_cons = constraints.step_only()
        self.sampling = sampling
        if sampling is not None and link_class(link_type).entry != "series":
            raise ParameterError(
                "link.sample_time",
                sampling.sample_time,
                f"a series link to sample ({link_type} enters the scheme as "
                f"{link_class(link_type).entry!r}: its digital form is not modelled)",
            )

    @property
    def scoring(self) -> _Scoring:
        """The scoring of a population on the drives in use (:meth:`use`)."""
        return _Scoring(
            link_type=self.link_type,
            names=tuple(self.names),
            fixed=self.fixed,
            drives=self.drives,
            objective=self.objective,
            cons=self.cons,
            step_cons=self.step_cons,
            criterion=self.criterion,
            references=self.references,
            opts=self.opts,
            search_opts=self.search_opts,
            sampling=self.sampling,
            need_pm=self.need_pm,
            need_gm=self.need_gm,
        )

    def quality(self, drives: DriveParameters, link: Link, *, search: bool) -> StepQuality:
        """The step figures of the candidates (:meth:`_Scoring.quality`)."""
        return self.scoring.quality(drives, link, search=search)

    def use(self, indices: np.ndarray | None) -> None:
        """Score on the Monte Carlo drives at ``indices`` only (None: on all of them)."""
        if indices is None:
            self.drives, self.m = self.all_drives, self.m_all
        else:
            self.drives, self.m = self.all_drives.take(indices), int(indices.size)

    def robust_search(self, *, seed: int, popsize: int, maxiter: int) -> tuple[np.ndarray, float]:
        """The worst case over all drives, by active sets (scenario approach): optimise
        over a few drives, check the optimum on all, add the drives where it violates a
        constraint or does worst, repeat.  The optimum over a subset bounds the true
        one from below, so when the check finds nothing new it is the optimum over all
        drives; after 8 rounds without that, the plain search over all drives is run."""
        active = np.arange(min(_SCENARIOS, self.m_all))
        converged = False
        best = np.empty(0)
        init: np.ndarray | None = None
        rounds = maxiter
        for _ in range(8):
            self.use(active)
            best, best_f, population = self.search(
                seed=seed, popsize=popsize, maxiter=rounds, init=init
            )
            if best_f >= _PENALTY:
                break  # nothing feasible found on a subset: let the full search decide
            self.use(None)
            value, viol = self.values(best[:, None])
            val, v = value[0], viol[0]
            bad = np.flatnonzero(v > 0)
            if bad.size == 0 and float(val.max()) <= best_f * (1 + 1e-12):
                converged = True
                break
            new = set(bad[np.argsort(-v[bad])][:8].tolist()) | {int(np.argmax(val))}
            grown = np.union1d(active, np.array(sorted(new)))
            if grown.size == active.size:
                break
            active = grown
            # the next round starts from this one's population (the polished best in it)
            init = population.copy()
            init[0] = best
            rounds = max(10, maxiter // 3)
        self.use(None)
        if not converged:
            best, _, _ = self.search(seed=seed, popsize=popsize, maxiter=maxiter)
            return best, float(self.score(best[:, None])[0])
        # a last local polish on every drive (the subsets' optima were warm-started)
        return self._polish(best, float(self.score(best[:, None])[0]), seed)

    def link(self, x: np.ndarray) -> Link:
        """The link at parameters ``x`` (n_params,) or a population (n_params, S)."""
        return _make_link(self.link_type, tuple(self.names), self.fixed, x)

    def evaluate(
        self, x: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, StepQuality, np.ndarray | None, np.ndarray | None]:
        """Objective and violation (S, m) of a population x (n_params, S), the figures,
        and the margins where they were computed (in process: :meth:`values` is what the
        search scores with)."""
        self.count += x.shape[1] * self.m
        return self.scoring.evaluate(x)

    def values(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Objective and violation (S, m) of a population x (n_params, S), as
        :meth:`evaluate` gives them; on a cluster, a population of at least
        :data:`SPLIT_DESIGNS` designs × drives is scored in chunks of its designs on the
        workers, put back in the population's order (the same numbers: row s depends
        on design s alone)."""
        S, m = x.shape[1], self.m
        r = self.runner
        if r is None or r.in_process or S < 2 or S * m < SPLIT_DESIGNS:
            value, viol, *_ = self.evaluate(x)
            return value, viol
        self.count += S * m
        scoring = self.scoring
        # a few chunks per slot (the generation waits for its slowest chunk), each large
        # enough to pay for its round trip
        per = max(math.ceil(S / (2 * r.slots)), math.ceil(_CHUNK_DESIGNS / m))
        tasks = [(scoring, x[:, i : i + per]) for i in range(0, S, per)]
        parts = list(r.map(_score_chunk, tasks, name="ehsd-tune"))
        return (
            np.concatenate([p[0] for p in parts], axis=0),
            np.concatenate([p[1] for p in parts], axis=0),
        )

    def score(self, x: np.ndarray) -> np.ndarray:
        """Penalised objective of a population x (n_params, S): the quantile over the
        Monte Carlo drives where the constraints hold on the required fraction of them,
        else penalty + violation."""
        x = np.atleast_2d(x)
        value, viol = self.values(x)
        return self._penalised(value, viol)

    def _penalised(self, value: np.ndarray, viol: np.ndarray) -> np.ndarray:
        """:meth:`score` from the objective and violation (S, m) of a population."""
        if self.quantile >= 1.0:  # the quantile 1 of finite values: their largest, exactly
            worst = value.max(axis=1)
        else:
            worst = np.quantile(value, self.quantile, axis=1)
        if self.fraction >= 1.0:
            v = viol.max(axis=1)
        else:
            # the violation met or beaten on the required fraction of the drives: 0 when
            # at least that fraction meets every constraint
            v = np.quantile(viol, self.fraction, axis=1, method="inverted_cdf")
        out: np.ndarray = np.where(v == 0, worst, _PENALTY + np.minimum(v, _PENALTY))
        return out

    def _evolve(
        self,
        lo: np.ndarray,
        hi: np.ndarray,
        init: np.ndarray | None = None,
        *,
        embed: Callable[[np.ndarray], np.ndarray] | None = None,
        seed: int,
        popsize: int,
        maxiter: int,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The differential evolution over the box [lo, hi] (of the points ``embed`` maps
        into the problem's parameters; default: the parameters themselves).  Under the
        worst case a trial is scored on every drive only where the screen's lower bound
        lets it replace its parent (:meth:`_screened`): the same evolution."""
        full = embed if embed is not None else (lambda x: x)
        de = {"seed": seed, "popsize": popsize, "maxiter": maxiter}
        if not self._screening:
            return _evolution(lambda x, parent: self.score(full(x)), lo, hi, init=init, **de)
        screen = np.empty(0, dtype=int)

        def trials(x: np.ndarray, parent: np.ndarray | None) -> np.ndarray:
            nonlocal screen
            if parent is None:  # the first population: every drive, and the first screen
                value, viol = self.values(full(x))
                f = self._penalised(value, viol)
                j = int(np.argmin(f))
                screen = self._worst(value[j], viol[j])
                return f
            f, screen = self._screened(full(x), parent, screen, ties=True)
            return f

        return _evolution(trials, lo, hi, init=init, **de)

    def search(
        self, *, seed: int, popsize: int, maxiter: int, init: np.ndarray | None = None
    ) -> tuple[np.ndarray, float, np.ndarray]:
        """Differential evolution over the box, then a batched pattern-search polish;
        returns the best point, its score and the final population.

        When no feasible point is found, each lower face of the box (one parameter at its
        lower end) is searched in turn: a feasible region there has measure zero in the
        box (a PID's k_i = 0 when any integral action forces an overshoot, the loop being
        of type 2 then) and the evolution would never sample it.
        """
        lo, hi = self.lo, self.hi
        best, population = self._evolve(lo, hi, init, seed=seed, popsize=popsize, maxiter=maxiter)
        best_f = float(self.score(best[:, None])[0])
        if best_f >= _PENALTY and lo.size > 1:
            for i in range(lo.size):
                keep = np.arange(lo.size) != i

                def on_face(x: np.ndarray, i: int = i, keep: np.ndarray = keep) -> np.ndarray:
                    full = np.empty((lo.size, np.shape(x)[1] if np.ndim(x) == 2 else 1))
                    full[keep] = np.reshape(x, (keep.sum(), -1))
                    full[i] = lo[i]
                    return full

                sub, _ = self._evolve(
                    lo[keep], hi[keep], embed=on_face, seed=seed, popsize=popsize, maxiter=maxiter
                )
                point = np.empty(lo.size)
                point[keep], point[i] = sub, lo[i]
                f = float(self.score(point[:, None])[0])
                if f < best_f:
                    best, best_f = point, f
        best, best_f = self._polish(best, best_f, seed)
        return best, best_f, population

    def _polish(self, best: np.ndarray, best_f: float, seed: int) -> tuple[np.ndarray, float]:
        """Batched pattern search on the box from ``best``, improving moves only."""
        lo, hi = self.lo, self.hi
        rng = np.random.default_rng(seed)
        span = (hi - lo) * 0.02
        cloud_size = 64 if self.m <= 64 else 16  # a robust point costs m designs
        screen = self._screen(best) if self._screening and best_f < _PENALTY else None
        for _ in range(40):
            cloud = best[:, None] + span[:, None] * rng.uniform(-1.0, 1.0, (best.size, cloud_size))
            cloud = np.clip(cloud, lo[:, None], hi[:, None])
            if screen is None:
                f = self.score(cloud)
            else:
                f, screen = self._screened(cloud, np.array(best_f), screen, ties=False)
            j = int(np.argmin(f))
            if f[j] < best_f:
                best, best_f = cloud[:, j], float(f[j])
            else:
                span = span * 0.5
            if np.all(span < 1e-9 * np.maximum(np.abs(hi - lo), 1e-12)):
                break
        return best, best_f

    @property
    def _screening(self) -> bool:
        """Whether trial points are screened on a few drives (:meth:`_screened`).

        Under the worst case (quantile and fraction 1) a point's score over some of the
        drives is a lower bound of its score over all of them, so a point that cannot beat
        a feasible rival on the screen cannot beat it at all: only the others need every
        drive.  The evolution and the polish then take the same steps as without it."""
        return self.m > _SCREENED and self.quantile >= 1.0 and self.fraction >= 1.0

    @staticmethod
    def _worst(value: np.ndarray, viol: np.ndarray) -> np.ndarray:
        """The :data:`_SCREENED` drives where a point does worst (the most violated
        first, then the largest objective), from its row of :meth:`evaluate`."""
        order = np.lexsort((-value, -viol))
        return np.sort(order[:_SCREENED])

    def _screen(self, best: np.ndarray) -> np.ndarray:
        """The first screen of a polish from ``best``: the drives where it does worst."""
        value, viol = self.values(best[:, None])
        return self._worst(value[0], viol[0])

    def _screened(
        self, x: np.ndarray, rival: np.ndarray, screen: np.ndarray, *, ties: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """The scores of the points x (n_params, S), exact wherever a point may beat its
        rival's score (``rival``, one per point or one for all; with ``ties``, equal
        counts as beating it), else the screen's lower bound (which does not beat it);
        and the screen grown by the drive that decided against each point it let through.
        A rival that is infeasible (a penalty) is never screened against."""
        drives, m = self.drives, self.m
        self.drives, self.m = drives.take(screen), int(screen.size)
        try:
            f = self.score(x)
        finally:
            self.drives, self.m = drives, m
        rival = np.broadcast_to(rival, f.shape)
        sure = rival < _PENALTY
        hope = np.flatnonzero(((f <= rival) if ties else (f < rival)) | ~sure)
        if hope.size:
            value, viol = self.values(x[:, hope])
            f[hope] = self._penalised(value, viol)
            lost = (f[hope] > rival[hope]) if ties else (f[hope] >= rival[hope])
            missed = [
                int(np.argmax(viol[r])) if viol[r].max() > 0 else int(np.argmax(value[r]))
                for r in np.flatnonzero(lost & sure[hope])
            ]
            screen = np.union1d(screen, np.array(missed, dtype=int))
        return f, screen

    def binding(self, best: np.ndarray) -> dict[str, bool]:
        """Which constraints bind at the feasible point ``best``: a constraint is active
        when a small move of one parameter (±1e-3 and ±1e-5 of its range) that improves
        the objective violates it (so "no overshoot" is active only where a faster design
        next to the optimum would overshoot).  ``bound:NAME`` says that a parameter sits
        at an end of its search range (within :data:`_AT_BOUND` of its width)."""
        moves = [best]
        span = self.hi - self.lo
        for rel in (1e-3, 1e-5):
            for i in range(best.size):
                for sign in (-1.0, 1.0):
                    x = best.copy()
                    x[i] = min(max(x[i] + sign * rel * span[i], self.lo[i]), self.hi[i])
                    moves.append(x)
        X = np.array(moves).T
        value, _, q, pm, gm = self.evaluate(X)
        if self.cons.needs_margins:
            # every move's margins (evaluate computes them only where the rest holds)
            mg = margins(self.drives, self.link(X), points=_TUNE_MARGIN_POINTS)
            pm, gm = np.asarray(mg.phase_margin_deg), np.asarray(mg.gain_margin_db)
        score = np.quantile(value, self.quantile, axis=1)
        better = score < score[0]
        S = X.shape[1]
        out = {
            name: bool(np.any(v.reshape(S, -1).any(axis=1) & better))
            for name, v in self.cons.violated(
                q, _margin_figures(pm, gm, self.link(X), q, self.cons)
            ).items()
        }
        for n, x, a, b in zip(self.names, best, self.lo, self.hi, strict=True):
            near = _AT_BOUND * (b - a)  # the polish stops short of an end by about this
            out[f"bound:{n}"] = bool(x <= a + near or x >= b - near)
        return out

    def result(self, best: np.ndarray, best_f: float, seconds: float) -> TuneResult:
        """The TuneResult of the point ``best`` (re-simulated without the span cut-off)."""
        link = self.link(best)
        q = self.quality(self.drive, link, search=False)
        mg = margins(self.drive, link)
        pm_v = float(mg.phase_margin_deg)
        feasible = bool(best_f < _PENALTY)  # on the nominal drive, or on every sampled one
        ts, tb = float(q.settling_time), float(self.base.settling_time)
        if self.robust is not None and feasible:
            value = best_f
        elif self.criterion is not None:
            value = float(self.criterion.evaluate(q, pm_v, *self.references))
        else:
            value = float(q.metric(self.objective))
        return TuneResult(
            link=link,
            quality=q,
            baseline=self.base,
            speedup=tb / ts if (bool(q.stable) and ts > 0) else math.nan,
            objective=self.objective,
            value=value,
            feasible=feasible,
            constraints=self.cons,
            active=self.binding(best) if feasible else {},
            margins=mg.record(),
            criterion=self.criterion,
            references=self.references,
            bounds={
                n: (float(a), float(b))
                for n, a, b in zip(self.names, self.lo, self.hi, strict=True)
            },
            evaluations=self.count,
            seconds=seconds,
            robust=None
            if self.robust is None
            else {
                "samples": self.m_all,
                "quantile": self.quantile,
                "fraction": self.fraction,
                "tolerances": dict(self.robust.relative),
                "distribution": self.robust.distribution,
            },
            sampling=self.sampling,
        )


#: Allowed overshoot [%] at the points of the default Pareto front.
PARETO_LEVELS = (0.0, 0.5, 1.0, 2.0, 3.0, 5.0, 7.5, 10.0, 15.0, 20.0)


@dataclass(frozen=True, eq=False)
class ParetoFront:
    """What each percent of allowed overshoot buys: the fastest design at each level.

    Attributes
    ----------
    levels
        Allowed overshoot at each point [%].
    points
        The tuned design at each level (:class:`TuneResult`, same order).
    cloud_settling_time, cloud_overshoot, cloud_feasible
        A quasi-random (Sobol) sample of the search box: settling time [s], overshoot
        [%], and whether the design meets every other constraint (reversals: the limit
        of the levels above zero, one more than ``constraints.max_reversals``).
    constraints
        The constraints of the front apart from the overshoot (its axis).
    """

    levels: FloatArray
    points: list[TuneResult]
    cloud_settling_time: FloatArray
    cloud_overshoot: FloatArray
    cloud_feasible: np.ndarray
    constraints: Constraints

    @property
    def settling_time(self) -> FloatArray:
        """Settling time of the design at each level [s] (``nan`` where infeasible)."""
        out: FloatArray = np.array(
            [float(p.quality.settling_time) if p.feasible else math.nan for p in self.points]
        )
        return out

    @property
    def overshoot(self) -> FloatArray:
        """Overshoot of the design at each level [%] (``nan`` where infeasible)."""
        out: FloatArray = np.array(
            [float(p.quality.overshoot_percent) if p.feasible else math.nan for p in self.points]
        )
        return out

    def rows(self) -> list[dict[str, Any]]:
        """One record per level: the allowed and attained overshoot, the settling time,
        the speed-up, the reversals and the link's parameters."""
        from ehsd.compute.quality import plain_value

        out = []
        for level, p in zip(self.levels, self.points, strict=True):
            q = p.quality
            out.append(
                {
                    "max_overshoot": float(level),
                    "max_reversals": int(p.constraints.max_reversals),
                    "feasible": p.feasible,
                    "overshoot_percent": plain_value(q.overshoot_percent),
                    "settling_time": plain_value(q.settling_time),
                    "speedup": plain_value(p.speedup),
                    "velocity_reversals": plain_value(q.velocity_reversals),
                    "phase_margin_deg": p.margins["phase_margin_deg"],
                    "link": p.link.describe(),
                }
            )
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON form: the constraints, the baseline and the points."""
        return {
            "constraints": self.constraints.to_dict(),
            "baseline": self.points[0].baseline.record() if self.points else None,
            "points": self.rows(),
            "evaluations": sum(p.evaluations for p in self.points),
        }


def pareto(
    drive: DriveParameters,
    link_type: str = "real-pd",
    *,
    levels: tuple[float, ...] = PARETO_LEVELS,
    constraints: Constraints | None = None,
    bounds: dict[str, tuple[float, float]] | None = None,
    fixed: dict[str, float] | None = None,
    seed: int = 0,
    popsize: int = 24,
    maxiter: int = 60,
    step: float = 27.0,
    band: float = 0.02,
    reversal_tol: ReversalTol = REVERSAL_TOL,
    cloud: int = 4096,
    progress: Callable[[int, int], None] | None = None,
) -> ParetoFront:
    """Settling time against overshoot: the fastest design at each allowed overshoot.

    Each point is a :func:`tune` of the settling time with ``max_overshoot`` = the level
    (the ε-constraint method); each level also starts from the previous level's optimum,
    which its relaxed constraints admit, so the front never rises.  Every other constraint
    is kept; as an overshoot is itself one velocity reversal (the piston passes the target
    and comes back), levels above zero allow one reversal more than
    ``constraints.max_reversals`` and drop the limits of back travel and reverse speed.

    Parameters
    ----------
    drive, link_type, constraints, bounds, fixed, seed, popsize, maxiter
        As for :func:`tune` (``constraints.max_overshoot`` is replaced by each level).
    levels
        Allowed overshoot at the points of the front [%], increasing.
    step, band, reversal_tol
        As for :func:`ehsd.step_quality`.
    cloud
        Designs of the quasi-random sample of the box drawn behind the front (0: none).
    progress
        Called as ``progress(done, total)`` after each level.

    Examples
    --------
    >>> from ehsd import preset
    >>> f = pareto(preset("paper"), levels=(0.0, 5.0), cloud=0)
    >>> bool(f.settling_time[1] < f.settling_time[0])
    True
    """
    lv = np.asarray(levels, dtype=float)
    if lv.ndim != 1 or lv.size == 0 or not np.all(np.isfinite(lv)) or np.any(lv < 0):
        raise ParameterError("levels", list(levels), "overshoot percentages >= 0")
    if np.any(np.diff(lv) <= 0):
        raise ParameterError("levels", list(levels), "increasing overshoot percentages")
    if isinstance(cloud, bool) or int(cloud) != cloud or cloud < 0:
        raise ParameterError("cloud", cloud, "a whole number >= 0")
    cons = constraints or Constraints()
    space = search_space(drive, link_type, bounds=bounds, fixed=fixed)
    opts: dict[str, Any] = {"step": step, "band": band, "reversal_tol": reversal_tol}

    def fastest(c: Constraints) -> _Problem:
        """The nominal settling-time problem under the constraints ``c``."""
        return _Problem(
            drive,
            link_type,
            objective="settling_time",
            constraints=c,
            criterion=None,
            space=space,
            opts=opts,
            robust=None,
            robust_samples=1,
            robust_quantile=1.0,
            seed=seed,
        )

    points: list[TuneResult] = []
    carried: np.ndarray | None = None  # the last level's optimum: feasible at this one
    for i, level in enumerate(lv):
        t0 = time.perf_counter()
        extra = 1 if level > 0 else 0
        c = replace(cons, max_overshoot=float(level), max_reversals=cons.max_reversals + extra)
        if level > 0:
            # the return from an overshoot is itself back travel at a reverse speed
            c = replace(c, max_back_travel=None, max_reverse_speed=None)
        problem = fastest(c)
        best, best_f, _ = problem.search(seed=seed, popsize=popsize, maxiter=maxiter)
        if carried is not None:
            # every constraint is relaxed from the last level: its optimum is a candidate
            # here, so the front never rises where the evolution misses a region
            f = float(problem.score(carried[:, None])[0])
            if f < best_f:
                best, best_f = problem._polish(carried, f, seed)
        if best_f < _PENALTY:
            carried = best
        points.append(problem.result(best, best_f, time.perf_counter() - t0))
        if progress is not None:
            progress(i + 1, lv.size)
    ts = np.empty(0)
    over = np.empty(0)
    ok = np.zeros(0, dtype=bool)
    if cloud:
        loose = replace(cons, max_overshoot=1e6, max_reversals=cons.max_reversals + 1)
        problem = fastest(replace(loose, max_back_travel=None, max_reverse_speed=None))
        unit = _sobol(len(space[0]), int(cloud), np.random.default_rng(seed))
        x = (problem.lo + unit * (problem.hi - problem.lo)).T
        _, viol, q, *_ = problem.evaluate(x)
        ts = np.asarray(q.settling_time, dtype=float).ravel()
        over = np.asarray(q.overshoot_percent, dtype=float).ravel()
        ok = viol.ravel() == 0
    return ParetoFront(lv, points, ts, over, ok, cons)
