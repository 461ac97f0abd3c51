r"""Tuning on the physical drive: the machining constraints on the nonlinear response.

:func:`tune_nonlinear` is :func:`ehsd.tune` with the figures of the nonlinear drive
(:mod:`ehsd.compute.nonlinear`): the objective is the nonlinear settling time at the
configured step (ties, as on a rate-limited step where the link cannot change it, broken
by the settling time at the small step), and the constraints (no overshoot, no back travel
beyond the reversal tolerance, the margins) must hold on the nonlinear response at the
configured step *and* at a small step (where the drive is linear but for its current
limit, which a derivative kick reaches first). The margins are those of the derived linear
model (the loop's small-signal margins). The search is the same: differential evolution
scored a whole population per batched call, then a batched pattern-search polish.

Pure core: no files, no printing.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ehsd.compute.costs import noise_gain
from ehsd.compute.frequency import margins
from ehsd.compute.nonlinear import NONLINEAR_KINDS, NonlinearFigures, nonlinear_step
from ehsd.compute.quality import REVERSAL_TOL, ReversalTol
from ehsd.compute.stability import hurwitz_stable
from ehsd.design.bounds import search_space
from ehsd.design.constraints import PENALTY, Constraints, nonlinear_shortfall, penalised
from ehsd.design.evolution import evolve
from ehsd.errors import ParameterError
from ehsd.model.links import Link, NoLink, link_class, make_link
from ehsd.model.parameters import DriveParameters
from ehsd.model.physical import PhysicalDrive, derive

__all__ = [
    "DEFAULT_PHASE_MARGIN",
    "SMALL_STEP",
    "TIE_BREAK",
    "NonlinearTuneResult",
    "tune_nonlinear",
]

#: The small step on which the constraints must hold too, as a fraction of the configured.
SMALL_STEP = 1e-2
#: Phase margin of the small-signal loop required unless another is given [deg].
DEFAULT_PHASE_MARGIN = 30.0
#: Gain margin of the small-signal loop required unless another is given [dB].
DEFAULT_GAIN_MARGIN = 6.0
#: Integration steps a candidate may take, in multiples of the uncorrected drive's: more
#: means a link mode far faster than the drive (condition (3) taken to the extreme).
STEP_BUDGET = 20
#: Weight of the small step's settling time in the objective (a tie-break only).
TIE_BREAK = 1e-3


@dataclass(frozen=True, eq=False)
class NonlinearTuneResult:
    """The best link on the physical drive.

    Attributes
    ----------
    link
        The tuned link.
    figures, small
        Its nonlinear figures at the configured step and at the small step.
    baseline, baseline_small
        The uncorrected drive's nonlinear figures at the configured and the small step.
    baseline_feasible
        The uncorrected drive meets the step constraints at both steps.
    speedup
        Baseline nonlinear settling time over the tuned one (what the link buys on the
        physical drive).
    linear_speedup
        The same design's speed-up in the linear model.
    feasible
        Every constraint holds at both steps, and the derived linear loop is stable.
    constraints
        The constraints.
    margins
        Small-signal margins of the tuned design (:meth:`ehsd.Margins.record`).
    bounds
        The search bounds.
    step, small_step
        The two steps [V].
    evaluations, seconds
        Nonlinear responses computed and wall time.
    """

    link: Link
    figures: NonlinearFigures
    small: NonlinearFigures
    baseline: NonlinearFigures
    baseline_small: NonlinearFigures
    baseline_feasible: bool
    speedup: float
    linear_speedup: float
    feasible: bool
    constraints: Constraints
    margins: dict[str, Any]
    bounds: dict[str, tuple[float, float]]
    step: float
    small_step: float
    evaluations: int
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        """JSON form (SI units)."""
        from ehsd.compute.quality import plain_value

        return {
            "link": self.link.describe(),
            "nonlinear": {k: plain_value(v) for k, v in self.figures.item().items()},
            "small_step": {k: plain_value(v) for k, v in self.small.item().items()},
            "baseline": {k: plain_value(v) for k, v in self.baseline.item().items()},
            "baseline_small_step": {
                k: plain_value(v) for k, v in self.baseline_small.item().items()
            },
            "baseline_feasible": self.baseline_feasible,
            "speedup": plain_value(self.speedup),
            "linear_speedup": plain_value(self.linear_speedup),
            "feasible": self.feasible,
            "constraints": self.constraints.to_dict(),
            "margins": self.margins,
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "step": self.step,
            "small_step_V": self.small_step,
            "evaluations": self.evaluations,
            "seconds": self.seconds,
        }


def tune_nonlinear(
    physical: PhysicalDrive,
    link_type: str = "real-pd",
    *,
    constraints: Constraints | None = None,
    bounds: dict[str, tuple[float, float]] | None = None,
    fixed: dict[str, float] | None = None,
    seed: int = 0,
    popsize: int = 10,
    maxiter: int = 25,
    step: float = 27.0,
    band: float = 0.02,
    reversal_tol: ReversalTol = REVERSAL_TOL,
    small_step: float | None = None,
) -> NonlinearTuneResult:
    """The fastest link on the physical drive under the machining constraints.

    Parameters
    ----------
    physical
        One physical drive.
    link_type
        The kind of correction to tune (series kinds and the additional feedbacks).
    constraints
        Default: no overshoot and no back travel beyond ``reversal_tol``; margins of the
        small-signal loop of :data:`DEFAULT_PHASE_MARGIN` and :data:`DEFAULT_GAIN_MARGIN`
        unless given (friction can hide a loop at the edge of stability).  A limit on
        the speed against the step (``max_reverse_speed``) is not measured on the
        nonlinear response and is refused; the margins are the linear model's.
    bounds, fixed
        As for :func:`ehsd.tune` (the default search space is that of the derived
        linear model).
    seed, popsize, maxiter
        Of the differential evolution.
    step, band, reversal_tol
        The configured step [V], the settling band and the reversal tolerance.
    small_step
        The second step the constraints must hold at [V] (default ``1e-2·step``).

    Raises
    ------
    ParameterError
        For a kind with no parameters, a kind that changes the drive's blocks, or a
        constraint the nonlinear figures do not measure.
    """
    t0 = time.perf_counter()
    cons = _nonlinear_constraints(constraints or Constraints(), link_type)
    drive = derive(physical).drive
    box, held = search_space(drive, link_type, bounds=bounds, fixed=fixed)
    names = list(box)
    lo = np.array([box[n][0] for n in names])
    hi = np.array([box[n][1] for n in names])
    small = SMALL_STEP * step if small_step is None else float(small_step)
    base, _ = nonlinear_step(physical, NoLink(), step, band=band)
    base_small, _ = nonlinear_step(physical, NoLink(), small, band=band)
    problem = _NonlinearProblem(
        physical,
        drive,
        link_type,
        names,
        held,
        cons,
        step,
        small,
        band,
        reversal_tol,
        base,
        base_small,
    )
    # scipy's differential evolution, as ehsd.tune runs it (at a looser tolerance)
    best, _ = evolve(
        lambda x, parent: problem.score(x),
        lo,
        hi,
        seed=seed,
        popsize=popsize,
        maxiter=maxiter,
        tol=1e-6,
    )
    best, best_f = _polish(problem.score, best, lo, hi, seed)
    link = problem.link(best)
    figs, _ = nonlinear_step(physical, link, step, band=band)
    small_figs, _ = nonlinear_step(physical, link, small, band=band)
    from ehsd.compute.quality import step_quality

    q_lin = step_quality(drive, link, step=step, band=band, reversal_tol=reversal_tol)
    q_base = step_quality(drive, NoLink(), step=step, band=band, reversal_tol=reversal_tol)
    ts = float(figs.settling_time)
    return NonlinearTuneResult(
        link=link,
        figures=figs,
        small=small_figs,
        baseline=base,
        baseline_small=base_small,
        baseline_feasible=bool(problem.shortfall(base, base_small) == 0),
        speedup=float(base.settling_time) / ts if ts > 0 else math.nan,
        linear_speedup=float(q_base.settling_time) / float(q_lin.settling_time),
        feasible=best_f < PENALTY,
        constraints=cons,
        margins=margins(drive, link).record(),
        bounds={n: (float(a), float(b)) for n, a, b in zip(names, lo, hi, strict=True)},
        step=float(step),
        small_step=small,
        evaluations=problem.count,
        seconds=time.perf_counter() - t0,
    )


def _nonlinear_constraints(cons: Constraints, link_type: str) -> Constraints:
    """The constraints of :func:`tune_nonlinear` (the default margins added), once the
    constraints and the kind are checked."""
    # friction damps what the small-signal loop does not: without margins the search finds
    # loops at the edge of stability whose responses look clean
    if cons.min_phase_margin is None:
        cons = replace(cons, min_phase_margin=DEFAULT_PHASE_MARGIN)
    if cons.min_gain_margin is None:
        cons = replace(cons, min_gain_margin=DEFAULT_GAIN_MARGIN)
    if cons.max_reverse_speed is not None:
        raise ParameterError(
            "max_reverse_speed", cons.max_reverse_speed, "no limit with --nonlinear (not measured)"
        )
    cls = link_class(link_type)
    if not cls.PARAMETERS:
        raise ParameterError("link.type", link_type, "a link type with parameters")
    if link_type not in NONLINEAR_KINDS:
        raise ParameterError(
            "link.type", link_type, f"a kind of the nonlinear model ({', '.join(NONLINEAR_KINDS)})"
        )
    return cons


class _NonlinearProblem:
    """The score of a population (n_params, S) on the physical drive: the nonlinear
    settling time (the small step's breaking ties), penalised by the violation of the
    constraints at both steps, of the small-signal loop's stability and margins."""

    def __init__(
        self,
        physical: PhysicalDrive,
        drive: DriveParameters,
        link_type: str,
        names: list[str],
        held: dict[str, float],
        cons: Constraints,
        step: float,
        small: float,
        band: float,
        reversal_tol: ReversalTol,
        base: NonlinearFigures,
        base_small: NonlinearFigures,
    ) -> None:
        self.physical, self.drive, self.link_type = physical, drive, link_type
        self.names, self.held, self.cons = names, held, cons
        self.step, self.small, self.band, self.reversal_tol = step, small, band, reversal_tol
        self.travel = abs(step) / float(drive.k_fb)
        self.travel_small = abs(small) / float(drive.k_fb)
        # a design that needs far more integration steps than the uncorrected drive has a
        # link mode far faster than the drive (a time constant near 0): it is not scored
        self.budget = STEP_BUDGET * max(int(base.steps), 1000)
        # a candidate slower than 3× the uncorrected drive cannot win: stop it there
        ts_base = float(base.settling_time)
        self.span = 3.0 * ts_base if math.isfinite(ts_base) else None
        ts_small = float(base_small.settling_time)
        self.span_small = 3.0 * ts_small if math.isfinite(ts_small) else None
        self.count = 0

    def link(self, x: np.ndarray) -> Link:
        """The link at parameters ``x`` (n_params,) or a population (n_params, S)."""
        names, held = self.names, self.held
        if x.ndim == 1:
            return make_link(
                self.link_type, **{n: float(v) for n, v in zip(names, x, strict=True)}, **held
            )
        return make_link(self.link_type, **{n: x[i] for i, n in enumerate(names)}, **held)

    def shortfall(self, f: NonlinearFigures, g: NonlinearFigures) -> np.ndarray:
        """The step constraints' violation on the figures ``f`` at the configured step and
        ``g`` at the small one."""
        cons, tol = self.cons, self.reversal_tol
        viol = nonlinear_shortfall(f, cons, tol, self.travel)
        out: np.ndarray = viol + nonlinear_shortfall(g, cons, tol, self.travel_small)
        return out

    def evaluate(
        self, x: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, NonlinearFigures, NonlinearFigures]:
        """Objective and violation (S,) of a population x (n_params, S), and its figures
        at both steps."""
        cons, drive = self.cons, self.drive
        link = self.link(x)
        f, _ = nonlinear_step(
            self.physical, link, self.step, band=self.band, t_end=self.span, max_steps=self.budget
        )
        g, _ = nonlinear_step(
            self.physical,
            link,
            self.small,
            band=self.band,
            t_end=self.span_small,
            max_steps=self.budget,
        )
        self.count += 2 * x.shape[1]
        viol = self.shortfall(f, g)
        # the small-signal loop must be stable: friction may hide an unstable linear loop
        # in these responses, but not in the next one with another load or wear
        stable = np.broadcast_to(hurwitz_stable(drive, link), viol.shape)
        viol = np.where(stable, viol, np.inf)
        if cons.max_noise_gain is not None:  # the link's own figure: as for the linear tuner
            gain = np.broadcast_to(noise_gain(link), viol.shape)
            viol = viol + np.maximum(0.0, gain - cons.max_noise_gain)
        if cons.min_phase_margin is not None or cons.min_gain_margin is not None:
            self._add_margins(viol, link, x.shape[1])
        # on a rate-limited step the settling time is nearly flat in the link's
        # parameters: ties are broken by the small step's settling time
        ts = np.asarray(f.settling_time, dtype=float) + TIE_BREAK * np.asarray(
            g.settling_time, dtype=float
        )
        value = np.nan_to_num(ts, nan=PENALTY)
        return value, viol, f, g

    def _add_margins(self, viol: np.ndarray, link: Link, size: int) -> None:
        """Add the margins' shortfall to ``viol`` where the rest holds (in place)."""
        cons = self.cons
        ok = np.flatnonzero(viol == 0)
        if not ok.size:
            return
        mg = margins(self.drive, link.take(ok, (size,)))
        if cons.min_phase_margin is not None:
            pm = np.asarray(mg.phase_margin_deg, dtype=float)
            viol[ok] += np.nan_to_num(np.maximum(0.0, cons.min_phase_margin - pm), nan=1e3)
        if cons.min_gain_margin is not None:
            gm = np.asarray(mg.gain_margin_db, dtype=float)
            viol[ok] += np.nan_to_num(np.maximum(0.0, cons.min_gain_margin - gm), nan=1e3)

    def score(self, x: np.ndarray) -> np.ndarray:
        """The penalised objective of a population x (n_params, S)."""
        x = np.atleast_2d(x)
        value, viol, _, _ = self.evaluate(x)
        return penalised(value, viol)


def _polish(
    score: Callable[[np.ndarray], np.ndarray],
    best: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    seed: int,
) -> tuple[np.ndarray, float]:
    """Batched pattern search on the box from ``best``, improving moves only."""
    best_f = float(score(best[:, None])[0])
    rng = np.random.default_rng(seed)
    width = (hi - lo) * 0.02
    for _ in range(20):
        cloud = best[:, None] + width[:, None] * rng.uniform(-1.0, 1.0, (best.size, 24))
        cloud = np.clip(cloud, lo[:, None], hi[:, None])
        f = score(cloud)
        j = int(np.argmin(f))
        if f[j] < best_f:
            best, best_f = cloud[:, j], float(f[j])
        else:
            width = width * 0.5
        if np.all(width < 1e-7 * np.maximum(hi - lo, 1e-12)):
            break
    return best, best_f
