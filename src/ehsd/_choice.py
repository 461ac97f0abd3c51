"""The choice of correcting link: tune every kind under the same constraints, then rank.

Kinds (the paper's candidates and the two additional feedbacks it discusses):
``none`` (the baseline), ``ideal-pd``, ``real-pd`` with a realisable inertia (T_in = T_min/10
by default), ``lead-lag``, ``pid`` (filtered derivative, T_f = T_min/10), acceleration
feedback (with a series gain) and velocity feedback (with a series gain, for comparison:
it reacts to the steady speed, which costs a following error on a ramp).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._errors import ParameterError
from ._frequency import margins
from ._links import Link, NoLink
from ._parameters import DriveParameters
from ._quality import StepQuality, _plain, following_error, step_quality
from ._robust import Tolerances, check_robust
from ._tuning import Constraints, TuneResult, default_bounds, tune

__all__ = ["KINDS", "Candidate", "Choice", "choose", "kind_bounds"]

#: The kinds of correction compared, in the order of the table.
KINDS = (
    "none",
    "ideal-pd",
    "real-pd",
    "lead-lag",
    "pid",
    "acceleration-fb",
    "velocity-fb",
)


def kind_bounds(
    drive: DriveParameters, kind: str
) -> tuple[str, dict[str, tuple[float, float]], dict[str, float]]:
    """Link type, search bounds and fixed parameters of one kind of correction.

    The bounds scale with the drive: the gain up to its stability limit k* at T = 0,
    time constants up to the largest stability limit T*(k) (see
    :func:`ehsd.default_bounds`).

    Parameters
    ----------
    drive
        A single drive.
    kind
        One of :data:`KINDS` (not ``none``).
    """
    pd = default_bounds(drive, "real-pd")
    k_hi, t_hi = pd["k"][1], pd["T"][1]
    t_min = float(drive.T_min)
    if kind == "ideal-pd":
        return "ideal-pd", default_bounds(drive, "ideal-pd"), {}
    if kind == "real-pd":
        return "real-pd", pd, {"T_in": t_min / 10}
    if kind == "lead-lag":
        return "lead-lag", {"k": (1e-3, k_hi), "T_1": (0.0, t_hi), "T_2": (t_min / 10, t_hi)}, {}
    if kind == "pid":
        bounds = {"k_p": (0.0, k_hi), "k_i": (0.0, 10.0 * float(drive.D_EHSD)), "k_d": (0.0, t_hi)}
        return "pid", bounds, {"T_f": t_min / 10}
    if kind == "acceleration-fb":
        k_fb = float(drive.k_fb)
        bounds = {"k": (0.1, 2 * k_hi), "k_a": (0.0, k_fb * t_hi**2), "T_a": (t_min, 1.0)}
        return "acceleration-fb", bounds, {}
    if kind == "velocity-fb":
        return "velocity-fb", {"k": (0.1, 2 * k_hi), "k_v": (0.0, float(drive.k_fb) * t_hi)}, {}
    raise ParameterError("kind", kind, f"one of {', '.join(KINDS[1:])}")


@dataclass(frozen=True, eq=False)
class Candidate:
    """One kind of correction, tuned.

    Attributes
    ----------
    kind
        Its name (:data:`KINDS`).
    link
        The tuned link.
    quality
        Its step figures on the nominal drive.
    feasible
        It meets the constraints (on every Monte Carlo drive when tolerances were given).
    value
        The objective at the optimum (with tolerances: its worst case).
    following_error
        Steady following error of a ramp of ``ramp_rate`` [m].
    gain_margin_db, phase_margin_deg
        Stability margins of the loop.
    robust_violation
        Fraction of Monte Carlo drives that violate a constraint (``nan`` without tolerances).
    tuning
        The tuning result (``None`` for ``none``).
    """

    kind: str
    link: Link
    quality: StepQuality
    feasible: bool
    value: float
    following_error: float
    gain_margin_db: float
    phase_margin_deg: float
    robust_violation: float
    tuning: TuneResult | None

    def record(self) -> dict[str, Any]:
        """JSON form of the row."""
        return {
            "kind": self.kind,
            "link": self.link.describe(),
            "feasible": self.feasible,
            "objective": _plain(self.value),
            "metrics": self.quality.record(),
            "ramp_following_error": _plain(self.following_error),
            "gain_margin_db": _plain(self.gain_margin_db),
            "phase_margin_deg": _plain(self.phase_margin_deg),
            "robust_violation": _plain(self.robust_violation),
        }


@dataclass(frozen=True, eq=False)
class Choice:
    """The ranking of the kinds of correction.

    Attributes
    ----------
    ranking
        Candidates, best first: feasible ones by objective, then the infeasible ones.
    objective, constraints
        What was minimised and the constraints.
    ramp_rate
        The ramp of the following-error column [V/s].
    baseline
        The uncorrected drive's figures.
    """

    ranking: list[Candidate]
    objective: str
    constraints: Constraints
    ramp_rate: float
    baseline: StepQuality

    @property
    def best(self) -> Candidate:
        """The recommended kind."""
        return self.ranking[0]

    def recommendation(self) -> str:
        """One paragraph, computed from the numbers."""
        best = self.best
        base_ts = float(self.baseline.settling_time)
        if not best.feasible:
            return (
                "No kind of correction meets the constraints (overshoot <= "
                f"{self.constraints.max_overshoot:g} %, reversals <= "
                f"{self.constraints.max_reversals}) within its bounds; relax them or widen "
                "the bounds."
            )
        ts = float(best.quality.settling_time)
        params = ", ".join(
            f"{k} = {v:.4g}" for k, v in best.link.parameters().items() if isinstance(v, float)
        )
        feasible = [c for c in self.ranking if c.feasible]
        text = (
            f"Recommended: {best.kind} ({params}). It settles in {ts:.4g} s, "
            f"{base_ts / ts:.2f} times faster than the uncorrected drive, with "
            f"{float(best.quality.overshoot_percent):.3g} % overshoot and "
            f"{int(best.quality.velocity_reversals)} velocity reversals"
        )
        if len(feasible) > 1:
            second = feasible[1]
            ratio = float(second.quality.settling_time) / ts
            text += f"; the next best, {second.kind}, is {ratio:.2f} times slower"
        text += "."
        vel = next((c for c in self.ranking if c.kind == "velocity-fb"), None)
        if vel is not None and best.kind != "velocity-fb" and math.isfinite(vel.following_error):
            text += (
                f" Velocity feedback follows a {self.ramp_rate:g} V/s ramp with "
                f"{vel.following_error * 1e3:.3g} mm of error against "
                f"{best.following_error * 1e3:.3g} mm for the recommendation."
            )
        if math.isfinite(best.robust_violation):
            text += (
                f" Over the tolerances, {best.robust_violation * 100:.3g} % of the drives "
                "violate a constraint."
            )
        return text

    def to_dict(self) -> dict[str, Any]:
        """JSON form: the ranking, the baseline and the recommendation."""
        return {
            "objective": self.objective,
            "constraints": {
                "max_overshoot": self.constraints.max_overshoot,
                "max_reversals": self.constraints.max_reversals,
            },
            "ramp_rate": self.ramp_rate,
            "baseline": self.baseline.record(),
            "ranking": [c.record() for c in self.ranking],
            "recommendation": self.recommendation(),
        }


def choose(
    drive: DriveParameters,
    *,
    kinds: tuple[str, ...] = KINDS,
    objective: str = "settling_time",
    constraints: Constraints | None = None,
    tolerances: Tolerances | None = None,
    robust_samples: int = 256,
    ramp_rate: float = 1.0,
    seed: int = 0,
    step: float = 27.0,
    band: float = 0.02,
    reversal_tol: float = 1e-3,
) -> Choice:
    """Tune each kind of correction under the same objective and constraints, then rank.

    Parameters
    ----------
    drive
        A single drive.
    kinds
        The kinds compared (:data:`KINDS`).
    objective, constraints
        As for :func:`ehsd.tune`.
    tolerances
        When given, each kind is tuned robustly over ``robust_samples`` drives and its
        violation fraction is reported.
    robust_samples
        Monte Carlo drives per candidate.
    ramp_rate
        Ramp of the following-error column [V/s].
    seed
        Seed of every tuning and draw.
    step, band, reversal_tol
        As for :func:`ehsd.step_quality`.

    Examples
    --------
    >>> from ehsd import preset
    >>> c = choose(preset("paper"), kinds=("none", "real-pd"))
    >>> c.best.kind, c.best.feasible
    ('real-pd', True)
    """
    cons = constraints or Constraints()
    opts: dict[str, Any] = {"step": step, "band": band, "reversal_tol": reversal_tol}
    base = step_quality(drive, NoLink(), **opts)
    rows: list[Candidate] = []
    for kind in kinds:
        result: TuneResult | None
        if kind == "none":
            link: Link = NoLink()
            q = base
            result = None
            value = float(q.metric(objective))
            feasible = bool(cons.violation(q) == 0)
        else:
            link_type, bounds, fixed = kind_bounds(drive, kind)
            result = tune(
                drive,
                link_type,
                objective=objective,
                constraints=cons,
                bounds=bounds,
                fixed=fixed,
                seed=seed,
                robust=tolerances,
                robust_samples=robust_samples,
                **opts,
            )
            link, q, value, feasible = result.link, result.quality, result.value, result.feasible
        violation = math.nan
        if tolerances is not None and bool(q.stable):
            check = check_robust(
                drive,
                link,
                tolerances,
                samples=robust_samples,
                seed=seed,
                max_overshoot=cons.max_overshoot,
                max_reversals=cons.max_reversals,
                **opts,
            )
            violation = max(check.violations.values())
        m = margins(drive, link)
        rows.append(
            Candidate(
                kind=kind,
                link=link,
                quality=q,
                feasible=feasible,
                value=value,
                following_error=float(following_error(drive, link, rate=ramp_rate)),
                gain_margin_db=float(np.asarray(m.gain_margin_db)),
                phase_margin_deg=float(np.asarray(m.phase_margin_deg)),
                robust_violation=violation,
                tuning=result,
            )
        )
    ranking = sorted(
        rows, key=lambda c: (not c.feasible, c.value if math.isfinite(c.value) else math.inf)
    )
    return Choice(ranking, objective, cons, float(ramp_rate), base)
