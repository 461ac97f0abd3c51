"""The result of :func:`ehsd.tune`: the best design found, its figures and what it was
tuned under."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ehsd.compute.quality import StepQuality
from ehsd.design.constraints import Constraints
from ehsd.design.criterion import Criterion
from ehsd.model.links import Link

if TYPE_CHECKING:
    from ehsd.design.sampling import Sampling

__all__ = ["TuneResult"]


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
