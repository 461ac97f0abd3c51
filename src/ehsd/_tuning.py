"""Tuning a correcting link under the constraints of machining (issue: `ehsd tune`).

The paper stops at "select the optimal values by a complex quality criterion, taking into
account that machining forbids overshoot and reversal of the piston's speed".  Here the
selection is an optimisation: minimise an objective of the exact step figures (settling
time by default) subject to hard constraints (overshoot, velocity reversals, stability
margins), over bounds of the link's parameters.

The global search is scipy's differential evolution with ``vectorized=True``: each
generation's whole population is scored in one call of the batched core.  A local
polish then refines the best point with batched pattern search (a cloud of trial points
per step, each scored exactly), keeping every constraint.  Everything is reproducible
from ``seed``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import differential_evolution

from ._batch import FloatArray
from ._errors import ParameterError
from ._links import LINK_TYPES, Link, NoLink, make_link
from ._parameters import DriveParameters
from ._quality import StepQuality, step_quality
from ._robust import Tolerances, sample_drives
from ._stability import stability_limit

__all__ = ["OBJECTIVES", "Constraints", "TuneResult", "default_bounds", "tune"]

#: Objectives that :func:`tune` minimises.
OBJECTIVES = ("settling_time", "rise_time", "itae")

#: Penalty added to infeasible designs (objectives are in seconds or m·s², far below it).
_PENALTY = 1e6


@dataclass(frozen=True)
class Constraints:
    """Hard constraints on a tuned design.

    Parameters
    ----------
    max_overshoot
        Largest overshoot allowed [%] (0: none, as machining asks).
    max_reversals
        Largest number of velocity reversals (0: a monotonic transient).
    """

    max_overshoot: float = 0.0
    max_reversals: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_overshoot) and self.max_overshoot >= 0):
            raise ParameterError("max_overshoot", self.max_overshoot, "a percentage >= 0")
        if isinstance(self.max_reversals, bool) or int(self.max_reversals) != self.max_reversals:
            raise ParameterError("max_reversals", self.max_reversals, "a whole number >= 0")
        if self.max_reversals < 0:
            raise ParameterError("max_reversals", self.max_reversals, "a whole number >= 0")

    def violation(self, q: StepQuality) -> FloatArray:
        """0 where a design meets every constraint, else a positive measure of how far
        (``inf`` where it is unstable or does not settle)."""
        stable = np.asarray(q.stable) & np.asarray(q.settled)
        with np.errstate(invalid="ignore"):
            over = np.maximum(0.0, np.nan_to_num(q.overshoot_percent) - self.max_overshoot)
            rev = np.maximum(0, np.asarray(q.velocity_reversals) - self.max_reversals)
        v: FloatArray = np.where(stable, over + rev, np.inf)
        return v

    def active(self, q: StepQuality, rtol: float = 1e-3) -> dict[str, bool]:
        """Which constraints a (single) design sits on."""
        return {
            "max_overshoot": bool(float(q.overshoot_percent) >= self.max_overshoot - rtol),
            "max_reversals": bool(int(q.velocity_reversals) >= self.max_reversals),
        }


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
    bounds
        Search bounds per parameter (SI).
    evaluations, seconds
        Designs scored and wall time.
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
    bounds: dict[str, tuple[float, float]]
    evaluations: int
    seconds: float

    def to_dict(self) -> dict[str, Any]:
        """JSON form: ``link``, ``metrics``, ``baseline``, ``speedup``, ``constraints``, …"""
        from ._quality import _plain

        return {
            "link": self.link.describe(),
            "metrics": self.quality.record(),
            "baseline": self.baseline.record(),
            "speedup": _plain(self.speedup),
            "objective": self.objective,
            "value": _plain(self.value),
            "feasible": self.feasible,
            "constraints": {
                "max_overshoot": self.constraints.max_overshoot,
                "max_reversals": self.constraints.max_reversals,
                "active": self.active,
            },
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "evaluations": self.evaluations,
            "seconds": self.seconds,
        }


def default_bounds(drive: DriveParameters, link_type: str) -> dict[str, tuple[float, float]]:
    """Search bounds that cover the stable region of the drive for the link's gain and
    time constant: k up to its stability limit at T = 0, T up to the largest limit T*(k).

    Parameters
    ----------
    drive
        A single drive.
    link_type
        ``"real-pd"`` or ``"ideal-pd"`` (the paper's links).
    """
    if link_type not in ("real-pd", "ideal-pd"):
        raise ParameterError("link.type", link_type, "real-pd or ideal-pd (give bounds)")
    k_lim = stability_limit(drive, link_type, "k", {"T": 0.0}, start=1e-3, stop=1e3)
    k_hi = float(k_lim.limit) if np.isfinite(k_lim.limit) else 1e3
    ks = np.linspace(0.05 * k_hi, 0.95 * k_hi, 24)
    t_lim = stability_limit(drive, link_type, "T", {"k": ks}, stop=10.0)
    finite = np.asarray(t_lim.limit)[np.isfinite(t_lim.limit)]
    t_hi = float(finite.max()) if finite.size else 1.0
    return {"k": (1e-3, k_hi), "T": (0.0, 1.05 * t_hi)}


def tune(
    drive: DriveParameters,
    link_type: str = "real-pd",
    *,
    objective: str = "settling_time",
    constraints: Constraints | None = None,
    bounds: dict[str, tuple[float, float]] | None = None,
    fixed: dict[str, float] | None = None,
    seed: int = 0,
    popsize: int = 24,
    maxiter: int = 60,
    step: float = 27.0,
    band: float = 0.02,
    reversal_tol: float = 1e-3,
    robust: Tolerances | None = None,
    robust_samples: int = 256,
    robust_quantile: float = 1.0,
) -> TuneResult:
    """Best link parameters under hard constraints (global search, then local polish).

    Parameters
    ----------
    drive
        A single drive.
    link_type
        Config name of the link to tune.
    objective
        One of :data:`OBJECTIVES`.
    constraints
        Hard constraints (default: no overshoot, no reversal).
    bounds
        ``{parameter: (lo, hi)}`` for the tuned parameters (default
        :func:`default_bounds`).
    fixed
        Link parameters held fixed (e.g. ``{"T_in": 1e-4}``).
    seed
        Seed of the differential evolution (reproducible results).
    popsize, maxiter
        Population size multiplier and generations of the differential evolution.
    step, band, reversal_tol
        As for :func:`ehsd.step_quality`.
    robust
        Tolerances of the drive's parameters: optimise the ``robust_quantile`` of the
        objective over ``robust_samples`` Monte Carlo drives (drawn once from ``seed``)
        and require the constraints on every one of them.
    robust_samples, robust_quantile
        Monte Carlo drives, and the quantile of the objective minimised (1.0: the worst
        case).

    Examples
    --------
    >>> from ehsd import preset
    >>> r = tune(preset("paper"))
    >>> r.feasible, str(r.quality.character), round(r.speedup, 1)
    (True, 'monotonic', 5.2)
    """
    if objective not in OBJECTIVES:
        raise ParameterError("objective", objective, f"one of {', '.join(OBJECTIVES)}")
    if link_type not in LINK_TYPES or link_type == "none":
        raise ParameterError("link.type", link_type, "a link type with parameters")
    cons = constraints or Constraints()
    fix = dict(fixed or {})
    bnds = dict(bounds or default_bounds(drive, link_type))
    names = list(bnds)
    for name, (b_lo, b_hi) in bnds.items():
        if not (math.isfinite(b_lo) and math.isfinite(b_hi) and b_lo < b_hi):
            raise ParameterError(f"bounds.{name}", [b_lo, b_hi], "lo < hi, both finite")
    lo = np.array([bnds[n][0] for n in names])
    hi = np.array([bnds[n][1] for n in names])
    opts: dict[str, Any] = {"step": step, "band": band, "reversal_tol": reversal_tol}
    count = [0]
    t0 = time.perf_counter()
    base = step_quality(drive, NoLink(), **opts)
    # a candidate 50 times slower than the uncorrected drive cannot win: skip simulating it
    opts["max_span"] = 50.0 * float(base.settling_time) if bool(base.stable) else None
    if not (0.0 < robust_quantile <= 1.0):
        raise ParameterError("robust_quantile", robust_quantile, "a fraction in (0, 1]")
    # the Monte Carlo drives, drawn once: a population is scored on all of them at once
    drives = (
        sample_drives(drive, robust, robust_samples, seed=seed) if robust is not None else drive
    )
    m = robust_samples if robust is not None else 1

    def score(x: np.ndarray) -> np.ndarray:
        # x: (n_params, S) — a whole population, scored in one batched call
        x = np.atleast_2d(x)
        S = x.shape[1]
        params = {n: x[i][:, None] for i, n in enumerate(names)}  # (S, 1) x drives (m,)
        q = step_quality(drives, make_link(link_type, **params, **fix), **opts)
        count[0] += S * m
        value = np.nan_to_num(np.asarray(q.metric(objective), dtype=float), nan=_PENALTY)
        viol = cons.violation(q).reshape(S, -1)
        value = value.reshape(S, -1)
        worst = np.quantile(value, robust_quantile, axis=1)
        v = viol.max(axis=1)
        out: np.ndarray = np.where(v == 0, worst, _PENALTY + np.minimum(v, _PENALTY))
        return out

    res = differential_evolution(
        score,
        list(zip(lo, hi, strict=True)),
        vectorized=True,
        updating="deferred",
        seed=seed,
        popsize=popsize,
        maxiter=maxiter,
        tol=1e-8,
        polish=False,
        init="sobol",
    )
    best = np.asarray(res.x, dtype=float)
    best_f = float(score(best[:, None])[0])
    # local polish: batched pattern search on the box, feasible moves only
    rng = np.random.default_rng(seed)
    span = (hi - lo) * 0.02
    cloud_size = 64 if robust is None else 16  # a robust point costs robust_samples designs
    for _ in range(40):
        cloud = best[:, None] + span[:, None] * rng.uniform(-1.0, 1.0, (best.size, cloud_size))
        cloud = np.clip(cloud, lo[:, None], hi[:, None])
        f = score(cloud)
        j = int(np.argmin(f))
        if f[j] < best_f:
            best, best_f = cloud[:, j], float(f[j])
        else:
            span = span * 0.5
        if np.all(span < 1e-9 * np.maximum(np.abs(hi - lo), 1e-12)):
            break
    link = make_link(link_type, **{n: float(v) for n, v in zip(names, best, strict=True)}, **fix)
    q = step_quality(drive, link, **{**opts, "max_span": None})
    feasible = bool(best_f < _PENALTY)  # on the nominal drive, or on every sampled one
    ts, tb = float(q.settling_time), float(base.settling_time)
    return TuneResult(
        link=link,
        quality=q,
        baseline=base,
        speedup=tb / ts if (bool(q.stable) and ts > 0) else math.nan,
        objective=objective,
        value=best_f if (robust is not None and feasible) else float(q.metric(objective)),
        feasible=feasible,
        constraints=cons,
        active=cons.active(q) if bool(q.stable) else {},
        bounds={n: (float(a), float(b)) for n, a, b in zip(names, lo, hi, strict=True)},
        evaluations=count[0],
        seconds=time.perf_counter() - t0,
    )
