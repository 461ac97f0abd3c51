"""Hard constraints on a design: the figures of :data:`ehsd.compute.metrics.METRIC` that
have a :class:`~ehsd.compute.metrics.Limit`, each with its allowed largest or smallest value.

Machining forbids overshoot and a reversal of the piston's speed: those are the defaults
(``max_overshoot = 0``, ``max_reversals = 0``).  The stability margins can be required
too.  Every method iterates over the limits of the table of figures, so a figure that
gains a limit is a constraint of the tuner, the robustness check and the choice.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ehsd.compute.metrics import LIMITS
from ehsd.compute.quality import Relative, ReversalTol, StepQuality
from ehsd.errors import ParameterError
from ehsd.model.records import FloatArray

if TYPE_CHECKING:
    from ehsd.compute.nonlinear import NonlinearFigures

__all__ = [
    "LINK_FIGURES",
    "PENALTY",
    "Constraints",
    "Figures",
    "link_figures",
    "nonlinear_shortfall",
    "penalised",
]

#: Figures that are not of the step response (the margins), by metric name, per design.
Figures = Mapping[str, ArrayLike | None]

#: The constrained figures of the link alone, by metric name (what :func:`link_figures`
#: gives).
LINK_FIGURES = ("noise_gain",)


def link_figures(link: Any, shape: tuple[int, ...]) -> dict[str, FloatArray]:
    """The constrained figures that depend on the link alone (its noise gain), broadcast
    to ``shape`` (the step figures' shape), for :meth:`Constraints.violation`."""
    from ehsd.compute.costs import noise_gain

    gain = np.asarray(noise_gain(link), dtype=float)
    return {
        "noise_gain": np.broadcast_to(
            gain.reshape(gain.shape + (1,) * (len(shape) - gain.ndim)), shape
        )
    }


@dataclass(frozen=True)
class Constraints:
    """Hard constraints on a tuned design (one field per limit of the table of figures).

    Parameters
    ----------
    max_overshoot
        Largest overshoot allowed [%] (0: none, as machining asks).
    max_reversals
        Largest number of velocity reversals (0: a monotonic transient).
    min_phase_margin
        Smallest phase margin allowed [deg] (``None``: no constraint).
    max_back_travel
        Largest back travel of the piston allowed [m] (``None``: no constraint; with
        ``max_reversals = 0`` it is at most the reversal tolerance anyway).
    max_reverse_speed
        Largest speed against the step allowed [m/s] (``None``: no constraint).
    min_gain_margin
        Smallest gain margin allowed [dB] (``None``: no constraint).
    max_noise_gain
        Largest high-frequency gain of the link allowed [-]
        (:func:`ehsd.compute.costs.high_frequency_gain`; ``None``: no constraint).

    Examples
    --------
    >>> Constraints(max_overshoot=1.0, min_phase_margin=60).describe()
    'overshoot ≤ 1 %, velocity reversals ≤ 0, phase margin ≥ 60°'
    """

    max_overshoot: float = 0.0
    max_reversals: int = 0
    max_back_travel: float | None = None
    max_reverse_speed: float | None = None
    min_phase_margin: float | None = None
    min_gain_margin: float | None = None
    max_noise_gain: float | None = None

    def __post_init__(self) -> None:
        for key, metric in LIMITS.items():
            assert metric.limit is not None
            object.__setattr__(self, key, metric.limit.check(getattr(self, key)))

    @classmethod
    def from_limits(cls, limits: Mapping[str, float | None]) -> Constraints:
        """The constraints with the given limits (``None``: the default of that limit).

        Raises
        ------
        ParameterError
            For a key that is no limit, or a value out of its range.
        """
        for key in limits:
            if key not in LIMITS:
                raise ParameterError(key, limits[key], f"one of {', '.join(LIMITS)}")
        return cls(**{k: v for k, v in limits.items() if v is not None})  # type: ignore[arg-type]

    def limits(self) -> dict[str, float]:
        """The limits that are set, by key."""
        return {k: v for k in LIMITS if (v := getattr(self, k)) is not None}

    @property
    def needs_link_figures(self) -> bool:
        """A figure of the link alone (:data:`LINK_FIGURES`) is constrained: the figures of
        :func:`link_figures` must be computed."""
        return any(LIMITS[k].name in LINK_FIGURES for k in self.limits())

    @property
    def needs_margins(self) -> bool:
        """A figure of the frequency domain is constrained (it must be computed)."""
        return any(LIMITS[k].source == "frequency" for k in self.limits())

    def step_only(self) -> Constraints:
        """The constraints on the step response's figures alone."""
        unset = {k: None for k in self.limits() if LIMITS[k].source != "step"}
        return replace(self, **unset)  # type: ignore[arg-type]

    def shortfalls(self, q: StepQuality, figures: Figures | None = None) -> dict[str, np.ndarray]:
        """Per constraint, by how much each design misses it (0 where it is met).

        Figures of the step response come from ``q`` (undefined ones, of an unstable
        design, count as met: stability is judged apart); the others from ``figures``,
        where ``nan`` (not computed) stays ``nan`` and a constrained figure not given is
        left out.
        """
        other = figures or {}
        out: dict[str, np.ndarray] = {}
        with np.errstate(invalid="ignore"):
            for key, bound in self.limits().items():
                metric = LIMITS[key]
                assert metric.limit is not None
                if metric.source == "step":
                    value = np.nan_to_num(np.asarray(q.metric(metric.name), dtype=float))
                elif other.get(metric.name) is not None:
                    value = np.asarray(other[metric.name], dtype=float)
                else:
                    continue
                short = value - bound if metric.limit.sense == "max" else bound - value
                out[key] = np.where(np.isnan(short), np.nan, np.maximum(0.0, short))
        return out

    def violation(self, q: StepQuality, figures: Figures | None = None) -> FloatArray:
        """0 where a design meets every constraint, else a positive measure of how far
        (``inf`` where it is unstable or does not settle).  ``figures`` must hold every
        constrained figure that is not of the step response; ``nan`` there counts as
        violated."""
        other = figures or {}
        for key in self.limits():
            name = LIMITS[key].name
            if LIMITS[key].source != "step" and other.get(name) is None:
                raise ParameterError(name, None, f"the {LIMITS[key].label} of the designs")
        stable = np.asarray(q.stable) & np.asarray(q.settled)
        travel = np.abs(np.asarray(q.steady_state, dtype=float))
        parts = []
        for key, part in self.shortfalls(q, figures).items():
            if LIMITS[key].unit in ("m", "m/s"):
                # a length (a speed: per second) as a percentage of the step's travel,
                # commensurate with the overshoot's
                with np.errstate(invalid="ignore", divide="ignore"):
                    part = 100.0 * part / travel
            parts.append(part)
        v = sum((np.nan_to_num(part, nan=1e3) for part in parts), np.zeros(np.shape(stable)))
        out: FloatArray = np.where(stable, v, np.inf)
        return out

    def violated(self, q: StepQuality, figures: Figures | None = None) -> dict[str, np.ndarray]:
        """Per constraint, where the designs violate it (stable designs only; a figure that
        was not computed, ``nan``, is not counted)."""
        stable = np.asarray(q.stable) & np.asarray(q.settled)
        with np.errstate(invalid="ignore"):
            return {
                name: stable & (short > 0) for name, short in self.shortfalls(q, figures).items()
            }

    def to_dict(self) -> dict[str, Any]:
        """The limits as plain values (``None``: not constrained)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def describe(self, *, without: Iterable[str] = ()) -> str:
        """The constraints as one line of text (leaving out the limits ``without``)."""
        parts = []
        for key, value in self.limits().items():
            if key in without:
                continue
            metric = LIMITS[key]
            assert metric.limit is not None
            parts.append(f"{metric.label} {metric.limit.sign} {metric.limit.text(value)}")
        return ", ".join(parts)


#: Penalty the tuners add to an infeasible design's score (objectives are in seconds or
#: m·s², far below it): see :func:`penalised`.
PENALTY = 1e6


def penalised(value: np.ndarray, viol: np.ndarray) -> np.ndarray:
    """The tuners' score of designs: the objective ``value`` where the constraints hold
    (``viol == 0``), else :data:`PENALTY` plus the violation (itself capped at
    :data:`PENALTY`), so that any feasible design beats every infeasible one and the less
    infeasible of two beats the other."""
    out: np.ndarray = np.where(viol == 0, value, PENALTY + np.minimum(viol, PENALTY))
    return out


def nonlinear_shortfall(
    f: NonlinearFigures, cons: Constraints, tol: ReversalTol, travel: float
) -> np.ndarray:
    """Violation of the step constraints per design on the nonlinear figures ``f``, in %
    of the travel [m] (``inf``: not settled, or the integration failed).

    The one definition of how the limits apply to the nonlinear response (the overshoot;
    "no reversal" as back travel beyond ``tol``; the back travel), shared by the
    nonlinear tuner and the nonlinear robustness check.  A limit on the reverse speed is
    not measured there.
    """
    over = np.asarray(f.overshoot, dtype=float)
    back = np.asarray(f.back_travel, dtype=float)
    v = np.maximum(0.0, over - cons.max_overshoot)
    limit = math.inf
    if cons.max_reversals == 0:
        limit = tol.of(travel) if isinstance(tol, Relative) else float(tol)
    if cons.max_back_travel is not None:
        limit = min(limit, cons.max_back_travel)
    if math.isfinite(limit):
        v = v + 100.0 * np.maximum(0.0, back - limit) / travel
    settled = np.isfinite(np.asarray(f.settling_time)) & ~np.asarray(f.failed)
    out: np.ndarray = np.where(settled, v, np.inf)
    return out
