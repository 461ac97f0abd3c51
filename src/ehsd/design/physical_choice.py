"""The choice of the correcting link on the physical drive (``ehsd choose --nonlinear``).

Every kind of correction is tuned by :func:`ehsd.design.physical_tuning.tune_nonlinear`
(the nonlinear settling time at the configured step, the machining constraints at that
step and at a small one, the small-signal margins) over its realisable search space (the
real PD link with T_in = T_min/10: a device as it would be built), then ranked: kinds
that meet the constraints first, by settling time.  The uncorrected drive is judged by
the same rules.  Pure core.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ehsd.compute.frequency import margins
from ehsd.compute.nonlinear import NONLINEAR, NONLINEAR_KINDS, NonlinearFigures
from ehsd.compute.quality import REVERSAL_TOL, ReversalTol, plain_value, step_quality
from ehsd.design.bounds import choice_space, drive_scale
from ehsd.design.constraints import Constraints
from ehsd.design.physical_tuning import NonlinearTuneResult, tune_nonlinear
from ehsd.errors import ParameterError
from ehsd.model.links import Link, NoLink
from ehsd.model.physical import PhysicalDrive, derive

__all__ = ["FLAT", "NonlinearCandidate", "NonlinearChoice", "choose_nonlinear"]

#: Settling times within this fraction of the best are a tie (the ranking is flat) [-].
FLAT = 0.01


@dataclass(frozen=True, eq=False)
class NonlinearCandidate:
    """One kind tuned on the physical drive.

    Attributes
    ----------
    kind, link
        The kind and its tuned link.
    figures, small
        Nonlinear figures at the configured and at the small step.
    feasible
        It meets every constraint at both steps (and the margins).
    settling_time
        Nonlinear settling time at the configured step [s].
    linear_settling_time
        The same design's linear settling time [s].
    phase_margin_deg, gain_margin_db
        Small-signal margins.
    tuning
        The tuning result (None for ``none``).
    """

    kind: str
    link: Link
    figures: NonlinearFigures
    small: NonlinearFigures
    feasible: bool
    settling_time: float
    linear_settling_time: float
    phase_margin_deg: float
    gain_margin_db: float
    tuning: NonlinearTuneResult | None

    def record(self) -> dict[str, Any]:
        """JSON form."""
        return {
            "kind": self.kind,
            "link": self.link.describe(),
            "feasible": self.feasible,
            "nonlinear": {k: plain_value(v) for k, v in self.figures.item().items()},
            "small_step": {k: plain_value(v) for k, v in self.small.item().items()},
            "settling_time": plain_value(self.settling_time),
            "linear_settling_time": plain_value(self.linear_settling_time),
            "phase_margin_deg": plain_value(self.phase_margin_deg),
            "gain_margin_db": plain_value(self.gain_margin_db),
            "evaluations": self.tuning.evaluations if self.tuning is not None else 0,
        }


@dataclass(frozen=True, eq=False)
class NonlinearChoice:
    """The ranking of the kinds on the physical drive (best first)."""

    ranking: list[NonlinearCandidate]
    constraints: Constraints
    step: float
    small_step: float
    seconds: float

    @property
    def best(self) -> NonlinearCandidate:
        """The recommended kind."""
        return self.ranking[0]

    @property
    def uncorrected(self) -> NonlinearCandidate | None:
        """The uncorrected drive's row, if it was compared."""
        return next((c for c in self.ranking if c.kind == "none"), None)

    def recommendation(self) -> str:
        """One paragraph from the numbers."""
        best = self.best
        if not best.feasible:
            return (
                "No kind of correction meets the constraints "
                f"({self.constraints.describe()}) on the physical drive at both steps."
            )
        base = self.uncorrected
        text = (
            f"On the physical drive the best correction is {best.kind} "
            f"(settling in {best.settling_time:.4g} s at {self.step:.4g} V"
        )
        if base is not None and best.kind != "none" and math.isfinite(base.settling_time):
            text += f", {base.settling_time / best.settling_time:.2f}× the uncorrected drive's"
        text += ")."
        feasible = [c.settling_time for c in self.ranking if c.feasible]
        if len(feasible) > 1 and max(feasible) <= (1 + FLAT) * min(feasible):
            text += (
                f" Every kind that meets the constraints settles within {100 * FLAT:g} % of it: "
                "at this step the drive is rate-limited by its valve (the current "
                "saturates), so the correction does not change the settling; it does on "
                "smaller steps (ehsd study shows where)."
            )
            return text
        runner = next((c for c in self.ranking[1:] if c.feasible), None)
        if runner is not None:
            text += (
                f" The runner-up is {runner.kind} ({runner.settling_time:.4g} s); "
                f"its peak current command is {float(runner.figures.peak_command):.3g} A "
                f"against {float(best.figures.peak_command):.3g} A."
            )
        if base is not None and not base.feasible and best.kind != "none":
            text += " The uncorrected drive does not meet the constraints itself."
        return text

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {
            "nonlinear": True,
            "step": self.step,
            "small_step": self.small_step,
            "constraints": self.constraints.to_dict(),
            "ranking": [c.record() for c in self.ranking],
            "recommendation": self.recommendation(),
            "seconds": self.seconds,
        }


def choose_nonlinear(
    physical: PhysicalDrive,
    *,
    kinds: tuple[str, ...] = NONLINEAR_KINDS,
    constraints: Constraints | None = None,
    T_in: float | None = None,
    seed: int = 0,
    step: float = 27.0,
    band: float = 0.02,
    reversal_tol: ReversalTol = REVERSAL_TOL,
    popsize: int = 8,
    maxiter: int = 15,
    progress: Callable[[str, int, int], None] | None = None,
) -> NonlinearChoice:
    """Tune every kind on the physical drive, then rank them (see the module).

    Parameters
    ----------
    physical
        One physical drive.
    kinds
        The kinds compared (:data:`ehsd.compute.nonlinear.NONLINEAR_KINDS`: the series kinds
        and the additional feedbacks into the electronic block).
    constraints, seed, step, band, reversal_tol
        As for :func:`ehsd.design.physical_tuning.tune_nonlinear`.
    T_in
        Inertia of the real PD link [s] (default T_min/10, condition (3) of the paper).
    popsize, maxiter
        Of each kind's differential evolution.
    progress
        Called as ``progress(kind, done, total)`` before each kind.
    """
    t0 = time.perf_counter()
    unknown = [k for k in kinds if k not in NONLINEAR_KINDS]
    if unknown or not kinds:
        raise ParameterError(
            "kinds", ",".join(unknown or kinds), f"kinds of the nonlinear model among {NONLINEAR}"
        )
    drive = derive(physical).drive
    scale = drive_scale(drive)
    opts: dict[str, Any] = {"step": step, "band": band, "reversal_tol": reversal_tol}
    rows: list[NonlinearCandidate] = []
    small_step = math.nan
    reference: NonlinearTuneResult | None = None
    for i, kind in enumerate(kinds):
        if progress is not None:
            progress(kind, i, len(kinds))
        if kind == "none":
            continue
        bounds, fixed = choice_space(drive, kind, scale, T_in)
        r = tune_nonlinear(
            physical,
            kind,
            constraints=constraints,
            bounds=bounds,
            fixed=fixed,
            seed=seed,
            popsize=popsize,
            maxiter=maxiter,
            **opts,
        )
        reference = r
        small_step = r.small_step
        rows.append(_candidate(kind, r.link, r.figures, r.small, r.feasible, drive, opts, r))
    if "none" in kinds:
        if reference is None:  # only the uncorrected drive: its figures by the same rules
            reference = tune_nonlinear(
                physical, "real-pd", constraints=constraints, popsize=2, maxiter=1, **opts
            )
            small_step = reference.small_step
        rows.append(
            _candidate(
                "none",
                NoLink(),
                reference.baseline,
                reference.baseline_small,
                reference.baseline_feasible and _margins_ok(drive, NoLink(), reference),
                drive,
                opts,
                None,
            )
        )
    ranking = sorted(
        rows,
        key=lambda c: (
            not c.feasible,
            c.settling_time if math.isfinite(c.settling_time) else math.inf,
        ),
    )
    cons = reference.constraints if reference is not None else (constraints or Constraints())
    return NonlinearChoice(ranking, cons, float(step), float(small_step), time.perf_counter() - t0)


def _margins_ok(drive: Any, link: Link, reference: NonlinearTuneResult) -> bool:
    cons = reference.constraints
    mg = margins(drive, link)
    pm, gm = float(mg.phase_margin_deg), float(mg.gain_margin_db)
    ok = True
    if cons.min_phase_margin is not None:
        ok &= pm >= cons.min_phase_margin
    if cons.min_gain_margin is not None:
        ok &= gm >= cons.min_gain_margin
    return bool(ok)


def _candidate(
    kind: str,
    link: Link,
    figures: NonlinearFigures,
    small: NonlinearFigures,
    feasible: bool,
    drive: Any,
    opts: dict[str, Any],
    tuning: NonlinearTuneResult | None,
) -> NonlinearCandidate:
    q = step_quality(drive, link, **opts)
    mg = margins(drive, link)
    return NonlinearCandidate(
        kind=kind,
        link=link,
        figures=figures,
        small=small,
        feasible=feasible,
        settling_time=float(figures.settling_time),
        linear_settling_time=float(q.settling_time),
        phase_margin_deg=float(mg.phase_margin_deg),
        gain_margin_db=float(mg.gain_margin_db),
        tuning=tuning,
    )
