"""Tuning a correcting link under the constraints of machining (issue: `ehsd tune`).

The paper stops at "select the optimal values by a complex quality criterion, taking into
account that machining forbids overshoot and reversal of the piston's speed".  Here the
selection is an optimisation: minimise an objective of the exact step figures (settling
time by default) subject to hard constraints (overshoot, velocity reversals, stability
margins), over bounds of the link's parameters.

The global search is scipy's differential evolution (``best1bin``, ``vectorized=True``,
``updating="deferred"``, a scrambled Sobol' start), reproduced bit for bit
(:func:`ehsd.design.evolution.evolve`) over the batched scoring of
:class:`ehsd.design.problem.TuningProblem`.  A local polish then refines the best point
with batched pattern search (a cloud of trial points per step, each scored exactly),
keeping every constraint.  Everything is reproducible from ``seed``.  The Pareto front of
settling time against overshoot is :mod:`ehsd.design.pareto`.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from ehsd.compute.metrics import DEFAULT_OBJECTIVE, OBJECTIVES
from ehsd.compute.quality import REVERSAL_TOL, ReversalTol
from ehsd.design.bounds import default_bounds, search_space
from ehsd.design.constraints import Constraints
from ehsd.design.criterion import Criterion
from ehsd.design.problem import SCENARIOS, SPLIT_DESIGNS, TuningProblem
from ehsd.design.robust import Tolerances
from ehsd.design.tune_result import TuneResult
from ehsd.errors import ParameterError
from ehsd.model.links import LINK_TYPES, link_class
from ehsd.model.parameters import DriveParameters

if TYPE_CHECKING:
    from ehsd.compute.cluster import Runner
    from ehsd.design.sampling import Sampling

__all__ = [
    "OBJECTIVES",
    "SPLIT_DESIGNS",
    "Constraints",
    "TuneResult",
    "default_bounds",
    "tune",
]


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
    problem = TuningProblem(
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
    if robust is not None and worst_case and robust_samples > SCENARIOS:
        best, best_f = problem.robust_search(seed=seed, popsize=popsize, maxiter=maxiter)
    else:
        best, best_f, _ = problem.search(seed=seed, popsize=popsize, maxiter=maxiter)
    return problem.result(best, best_f, time.perf_counter() - t0)
