"""The Pareto front of settling time against overshoot: the fastest design at each
allowed overshoot (the ε-constraint method over :class:`ehsd.design.problem.TuningProblem`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ehsd.compute.quality import REVERSAL_TOL, ReversalTol
from ehsd.design.bounds import search_space
from ehsd.design.constraints import PENALTY, Constraints
from ehsd.design.evolution import sobol
from ehsd.design.problem import TuningProblem
from ehsd.design.tune_result import TuneResult
from ehsd.errors import ParameterError
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import FloatArray

__all__ = ["PARETO_LEVELS", "ParetoFront", "pareto"]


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

    def fastest(c: Constraints) -> TuningProblem:
        """The nominal settling-time problem under the constraints ``c``."""
        return TuningProblem(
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
                best, best_f = problem.polish(carried, f, seed)
        if best_f < PENALTY:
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
        unit = sobol(len(space[0]), int(cloud), np.random.default_rng(seed))
        x = (problem.lo + unit * (problem.hi - problem.lo)).T
        _, viol, q, *_ = problem.evaluate(x)
        ts = np.asarray(q.settling_time, dtype=float).ravel()
        over = np.asarray(q.overshoot_percent, dtype=float).ravel()
        ok = viol.ravel() == 0
    return ParetoFront(lv, points, ts, over, ok, cons)
