"""The choice of correcting link: tune every kind under the same constraints, then rank.

The kinds are those of the registry (:data:`ehsd.LINK_TYPES`), each tuned as it would be
built (:meth:`ehsd.Link.tuning` with ``realisable=True``): ``none`` (the baseline),
``ideal-pd``, ``real-pd`` with a realisable inertia (T_in = T_min/10 by default),
``lead-lag`` (T_2 >= T_min/10), ``pid`` (filtered derivative, T_f = T_min/10), acceleration
feedback (with a series gain) and velocity feedback (with a series gain, for comparison:
it reacts to the steady speed, which costs a following error on a ramp).
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.compute.costs import COST_UNITS, LOAD_STEP, NOISE_BANDWIDTH, correction_costs
from ehsd.compute.frequency import margins
from ehsd.compute.metrics import DEFAULT_OBJECTIVE
from ehsd.compute.quality import (
    REVERSAL_TOL,
    ReversalTol,
    StepQuality,
    following_error,
    plain_value,
    step_quality,
)
from ehsd.compute.simulation import step_response
from ehsd.design.bounds import choice_space, drive_scale
from ehsd.design.constraints import Constraints, link_figures
from ehsd.design.criterion import Criterion, references
from ehsd.design.robust import Tolerances, sample_drives
from ehsd.design.tuning import TuneResult, tune
from ehsd.errors import ParameterError
from ehsd.model.links import LINK_TYPES, DriveScale, Link, NoLink
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import FloatArray

if TYPE_CHECKING:
    from ehsd.compute.cluster import Runner
    from ehsd.design.sampling import Sampling

__all__ = ["KINDS", "Candidate", "Choice", "choose"]

#: The kinds of correction compared, in the order of the table: every registered kind.
KINDS: tuple[str, ...] = tuple(LINK_TYPES)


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
        It meets the constraints (on every Monte Carlo drive when tuned robustly).
    value
        The objective at the optimum (tuned robustly: its worst case or quantile).
    following_error
        Steady following error of a ramp of ``ramp_rate`` [m].
    gain_margin_db, phase_margin_deg
        Stability margins of the loop.
    robust_worst
        Worst case of the objective over the Monte Carlo drives (``inf`` if one of them
        is unstable or does not settle; ``nan`` without tolerances).
    robust_violation
        Fraction of Monte Carlo drives that violate a constraint (``nan`` without tolerances).
    idealised
        The link has no inertia (an ideal PD): a real device has T_in > 0.
    tuning
        The tuning result (``None`` for ``none``).
    costs
        What the design costs (:class:`ehsd.compute.costs.Costs`, one design's record:
        the figures of source ``"cost"`` by name, SI, and the settings).
    saturates
        With a physical drive's rated current and flow: whether the linear design asks
        the valve for more on the step (``None`` without a physical drive).
    """

    kind: str
    link: Link
    quality: StepQuality
    feasible: bool
    value: float
    following_error: float
    gain_margin_db: float
    phase_margin_deg: float
    robust_worst: float
    robust_violation: float
    idealised: bool
    tuning: TuneResult | None
    costs: dict[str, Any] = field(default_factory=dict)
    saturates: bool | None = None

    def figure(self, name: str) -> Any:
        """A figure of the ranking's columns by its name (:data:`ehsd.METRIC`)."""
        if name in self.costs:
            return self.costs[name]
        other = {
            "gain_margin_db": self.gain_margin_db,
            "phase_margin_deg": self.phase_margin_deg,
            "ramp_following_error": self.following_error,
        }
        if name in other:
            return other[name]
        return self.quality.plain(name)

    def record(self) -> dict[str, Any]:
        """JSON form of the row."""
        return {
            "kind": self.kind,
            "link": self.link.describe(),
            "feasible": self.feasible,
            "objective": plain_value(self.value),
            "metrics": self.quality.record(),
            "ramp_following_error": plain_value(self.following_error),
            "gain_margin_db": plain_value(self.gain_margin_db),
            "phase_margin_deg": plain_value(self.phase_margin_deg),
            "robust_worst": plain_value(self.robust_worst),
            "robust_violation": plain_value(self.robust_violation),
            "idealised": self.idealised,
            "evaluations": self.tuning.evaluations if self.tuning is not None else 0,
            "costs": {k: plain_value(v) for k, v in self.costs.items()},
            "saturates": self.saturates,
        }


@dataclass(frozen=True, eq=False)
class Choice:
    """The ranking of the kinds of correction.

    Attributes
    ----------
    ranking
        Candidates, best first: feasible ones by objective, then the infeasible ones.
    objective, constraints, criterion
        What was minimised (with the criterion's weights) and the constraints.
    ramp_rate
        The ramp of the following-error column [V/s].
    baseline
        The uncorrected drive's figures.
    drive
        The nominal drive.
    step, band, reversal_tol
        As for :func:`ehsd.step_quality`.
    robust_samples, robust_tuned
        Monte Carlo drives of the robust columns (0 without tolerances), and whether
        each kind was tuned over them (else tuned on the nominal drive, then checked).
    seconds
        Wall time of the whole choice.
    skipped
        Kinds left out, with the reason (the hydromechanical corrections on a drive
        without a mass).
    rated
        The physical valve's rated current [A] and largest flow [m³/s] the costs were
        judged against, or ``None``.
    sampling
        The digital realisation the series kinds were tuned as, or ``None``.
    """

    ranking: list[Candidate]
    objective: str
    constraints: Constraints
    criterion: Criterion | None
    ramp_rate: float
    baseline: StepQuality
    drive: DriveParameters
    step: float
    band: float
    reversal_tol: ReversalTol
    robust_samples: int
    robust_tuned: bool
    seconds: float
    skipped: dict[str, str] = field(default_factory=dict)
    rated: tuple[float, float] | None = None
    sampling: Sampling | None = None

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
                f"No kind of correction meets the constraints ({self.constraints.describe()}) "
                "within its bounds; relax them or widen the bounds."
            )
        ts = float(best.quality.settling_time)
        params = ", ".join(
            f"{k} = {v:.4g}"
            + (" " + best.link.UNITS[k].replace("*", "·").replace("^2", "²")).rstrip()
            for k, v in best.link.parameters().items()
            if isinstance(v, float)
        )
        feasible = [c for c in self.ranking if c.feasible]
        faster = (
            (
                f"{base_ts / ts:.2f} times faster than the uncorrected drive"
                if base_ts >= ts
                else f"{ts / base_ts:.2f} times slower than the uncorrected drive"
            )
            if math.isfinite(base_ts)
            else "where the uncorrected drive does not settle"
        )
        if best.kind == "none":
            text = (
                "Recommended: no correction — no kind of correction does better under "
                f"these constraints. The uncorrected drive settles in {ts:.4g} s, with "
            )
        else:
            built = f", as a {self.sampling.describe()}" if self.sampling is not None else ""
            text = (
                f"Recommended: {best.kind} ({params}{built}). It settles in {ts:.4g} s, "
                f"{faster}, with "
            )
        text += (
            f"{float(best.quality.overshoot_percent):.3g} % overshoot and "
            f"{int(best.quality.velocity_reversals)} velocity reversals"
        )
        if math.isfinite(best.phase_margin_deg) or math.isfinite(best.gain_margin_db):
            text += (
                f" (phase margin {best.phase_margin_deg:.3g}°, "
                f"gain margin {best.gain_margin_db:.3g} dB)"
            )
        if len(feasible) > 1 and not best.costs:  # with costs: the runner-up's sentence
            second = feasible[1]
            ratio = float(second.quality.settling_time) / ts
            text += f"; the next best, {second.kind}, settles {ratio:.2f} times slower"
        text += "."
        text += self._costs_text()
        infeasible = [c.kind for c in self.ranking if not c.feasible]
        if infeasible:
            text += f" Not within the constraints: {', '.join(infeasible)}."
        inert = [c.kind for c in self.ranking if c.feasible and c.link.inert(self.drive)]
        if len(inert) > 1:
            text += (
                f" Tuned to nothing, only their series gain k acting: {', '.join(inert)}; under "
                "these constraints they do not pay on this drive."
            )
        for c in self.ranking:
            if len(inert) > 1 and c.kind in inert:
                continue
            remark = c.link.tuned_remark(self.drive) if c.feasible else None
            if remark:
                text += " " + remark
        if best.idealised:
            text += " It has no inertia (T_in = 0), an idealisation: a real device needs T_in > 0"
            real = next((c for c in self.ranking if c.kind == "real-pd" and c.feasible), None)
            if real is not None:
                ratio = float(real.quality.settling_time) / ts
                text += f"; the real PD with its inertia is {ratio:.4g} times as slow"
            text += "."
        vel = next((c for c in self.ranking if c.kind == "velocity-fb"), None)
        if vel is not None and best.kind != "velocity-fb" and math.isfinite(vel.following_error):
            text += (
                f" Velocity feedback follows a {self.ramp_rate:g} V/s ramp with "
                f"{vel.following_error * 1e3:.3g} mm of error against "
                f"{best.following_error * 1e3:.3g} mm for the recommendation."
            )
        for kind, why in self.skipped.items():
            text += f" Not compared: {kind} ({why})."
        if math.isfinite(best.robust_violation):
            worst = (
                f"its worst case {best.robust_worst:.4g}"
                if math.isfinite(best.robust_worst)
                else "some of them are unstable or do not settle"
            )
            text += (
                f" Over {self.robust_samples} drives within tolerance, "
                f"{best.robust_violation * 100:.3g} % violate a constraint ({worst})."
            )
        return text

    def _costs_text(self) -> str:
        """What the recommendation costs, and what decides against the runner-up."""
        best = self.best
        c1 = best.costs
        if not best.feasible or not c1:
            return ""
        base = next((c for c in self.ranking if c.kind == "none"), None)
        text = ""
        S1, i1, q1 = c1["static_stiffness"], c1["valve_peak_current"], c1["valve_peak_flow"]
        n1, g1 = c1["noise_current"], c1["noise_gain"]
        if math.isfinite(S1):
            text += f" It holds {_shown('static_stiffness', S1)} against a load force"
            S0 = base.costs.get("static_stiffness", math.nan) if base is not None else math.nan
            if math.isfinite(S0):
                text += f" ({S1 / S0:.2g} times the uncorrected drive's)"
            text += ", "
        elif math.isinf(S1):
            text += " It holds any constant load force (an integrator), "
        else:
            text += " It "
        text += (
            f"asks the valve for {_shown('valve_peak_current', i1)} and "
            f"{_shown('valve_peak_flow', q1)} on the {self.step:g} V step"
        )
        if best.saturates is not None and self.rated is not None:
            I_max, Q_max = self.rated
            text += (
                f" (the valve is rated {_shown('valve_peak_current', I_max)}, "
                f"{_shown('valve_peak_flow', Q_max)}: "
                + ("it saturates, see --nonlinear)" if best.saturates else "it does not saturate)")
            )
        eps0 = base.following_error if base is not None else math.nan
        if math.isfinite(best.following_error) and math.isfinite(eps0) and eps0 > 0:
            text += (
                f", follows a {self.ramp_rate:g} V/s ramp {best.following_error * 1e3:.3g} mm "
                f"behind ({best.following_error / eps0:.2g} times the uncorrected drive's lag)"
            )
        gain = "an unbounded" if math.isinf(g1) else f"a {g1:.3g}-fold"
        text += (
            f", and passes the gauge's fast noise with {gain} high-frequency gain "
            f"({_shown('noise_current', n1)} RMS of valve current per RMS of gauge noise to "
            f"{c1['noise_bandwidth']:g} Hz)."
        )
        if self.sampling is not None:
            text += " (The costs are of the continuous link.)"
        feasible = [c for c in self.ranking if c.feasible]
        if len(feasible) < 2:
            return text
        second = feasible[1]
        ts1 = float(best.quality.settling_time)
        ts2 = float(second.quality.settling_time)
        text += f" The runner-up, {second.kind}, {_against(best, second)}"
        worse = _worse(best, second)
        decider = max(worse, key=lambda k: worse[k]) if worse else None
        if decider is not None and worse[decider] > DECIDES:
            text += f": {decider} decides."
        else:
            text += f": within {100 * (DECIDES - 1):g} % in every one, the two are equivalent."
        cheaper = [
            k for k in ("the noise", "the valve current") if _ratio(second.costs, c1, k) < 1 / 1.5
        ]
        if ts2 / ts1 <= DECIDES and cheaper:
            text += (
                f" Within {100 * (DECIDES - 1):g} % of its settling time, {second.kind} costs "
                f"much less in {' and '.join(c.removeprefix('the ') for c in cheaper)}: "
                "prefer it where they matter."
            )
        # the paper's question: the hydraulic devices against the electronic link
        hydraulic = [
            c
            for c in feasible
            if c.link.hydraulic and not c.link.inert(self.drive) and c is not best
        ]
        if hydraulic and not best.link.hydraulic and hydraulic[0] is not second:
            h = hydraulic[0]
            text += (
                f" Of the hydromechanical corrections {h.kind} does best: it {_against(best, h)}."
            )
        return text

    def transients(self, points: int = 1201) -> tuple[FloatArray, list[FloatArray | None]]:
        """The best transient of each ranked kind on one time grid (1.6 times the
        slowest settling time): the times [s] and y/y_ss (``None`` where unstable)."""
        finite = [
            float(c.quality.settling_time)
            for c in self.ranking
            if bool(c.quality.stable) and math.isfinite(float(c.quality.settling_time))
        ]
        t = np.linspace(0.0, 1.6 * max(finite) if finite else 1.0, points)
        ys: list[FloatArray | None] = []
        for cand in self.ranking:
            if not bool(cand.quality.stable):
                ys.append(None)
                continue
            r = step_response(self.drive, cand.link, t=t, step=self.step)
            ys.append(np.asarray(r.y, dtype=float) / float(cand.quality.steady_state))
        return t, ys

    def to_dict(self) -> dict[str, Any]:
        """JSON form: the ranking, the baseline and the recommendation."""
        out: dict[str, Any] = {
            "objective": self.objective,
            "constraints": self.constraints.to_dict(),
            "ramp_rate": self.ramp_rate,
            "robust_samples": self.robust_samples,
            "robust_tuned": self.robust_tuned,
            "baseline": self.baseline.record(),
            "ranking": [c.record() for c in self.ranking],
            "recommendation": self.recommendation(),
            "seconds": self.seconds,
            "sampling": None if self.sampling is None else self.sampling.to_dict(),
            "skipped": self.skipped,
        }
        if self.criterion is not None:
            out["criterion"] = {
                "weights": self.criterion.to_dict(),
                "formula": self.criterion.formula(),
            }
        return out


def choose(
    drive: DriveParameters,
    *,
    kinds: tuple[str, ...] = KINDS,
    objective: str = DEFAULT_OBJECTIVE,
    constraints: Constraints | None = None,
    criterion: Criterion | None = None,
    tolerances: Tolerances | None = None,
    robust_samples: int = 256,
    robust_tune: bool = False,
    T_in: float | None = None,
    ramp_rate: float = 1.0,
    seed: int = 0,
    step: float = 27.0,
    band: float = 0.02,
    reversal_tol: ReversalTol = REVERSAL_TOL,
    load_step: float = LOAD_STEP,
    noise_bandwidth: float = NOISE_BANDWIDTH,
    rated: tuple[float, float] | None = None,
    sampling: Sampling | None = None,
    progress: Callable[[str, int, int], None] | None = None,
    runner: Runner | None = None,
) -> Choice:
    """Tune each kind of correction under the same objective and constraints, then rank.

    Parameters
    ----------
    drive
        A single drive.
    kinds
        The kinds compared (:data:`KINDS`).
    objective, constraints, criterion
        As for :func:`ehsd.tune`.
    tolerances
        When given, each tuned design is checked over ``robust_samples`` drives (its
        worst case and violation fraction); with ``robust_tune`` it is tuned over them.
    robust_samples
        Monte Carlo drives per candidate.
    robust_tune
        Tune each kind robustly (worst case over the drives; slower).
    T_in
        Inertia of the real PD link [s] (default T_min/10, condition (3) of the paper).
    ramp_rate
        Ramp of the following-error column [V/s].
    seed
        Seed of every tuning and draw.
    step, band, reversal_tol
        As for :func:`ehsd.step_quality`.
    load_step, noise_bandwidth
        Of the costs (:func:`ehsd.compute.costs.correction_costs`).
    rated
        The valve's rated current [A] and largest flow [m³/s] (a physical drive's): each
        design's :attr:`Candidate.saturates` says whether the step asks for more.
    sampling
        Tune and rank the series kinds as digital controllers
        (:class:`ehsd.design.sampling.Sampling`); the kinds that are no series link are
        left out (their sampled form is not modelled), the uncorrected drive stays
        continuous.
    progress
        Called as ``progress(kind, done, total)`` before each kind (on a cluster: at the
        start, then as each kind finishes, naming the first kind still running).
    runner
        Where the kinds are tuned (:func:`ehsd.compute.cluster.runner`; default: in this
        process).  On a cluster each kind is one task on a worker: every kind is tuned
        as in process (the same seed, the same steps), so the ranking and every number
        are the same, bit for bit (only the seconds differ).

    Notes
    -----
    A hydromechanical kind (:attr:`ehsd.Link.hydromechanical`) on a drive without a mass
    (``drive.m = 0``) is left out, with the reason in :attr:`Choice.skipped`.

    Examples
    --------
    >>> from ehsd import preset
    >>> c = choose(preset("paper"), kinds=("none", "real-pd"))
    >>> c.best.kind, c.best.feasible
    ('real-pd', True)
    """
    t0 = time.perf_counter()
    unknown = [k for k in kinds if k not in KINDS]
    if unknown or not kinds:
        raise ParameterError("kinds", list(kinds), f"kinds among {', '.join(KINDS)}")
    if robust_tune and tolerances is None:
        raise ParameterError("robust_tune", robust_tune, "tolerances to tune over")
    if criterion is not None and objective != "criterion":
        raise ParameterError("criterion", criterion, "objective = 'criterion' to use it")
    cons = constraints or Constraints()
    crit = (criterion or Criterion()) if objective == "criterion" else None
    opts: dict[str, Any] = {"step": step, "band": band, "reversal_tol": reversal_tol}
    base = step_quality(drive, NoLink(), **opts)
    refs = references(base, float(drive.D_EHSD), step / float(drive.k_fb))
    drives = (
        sample_drives(drive, tolerances, robust_samples, seed=seed)
        if tolerances is not None
        else None
    )
    scale = drive_scale(drive)
    skipped = _skipped(kinds, drive, sampling)
    kinds = tuple(k for k in kinds if k not in skipped)
    setting = _Setting(
        drive=drive,
        objective=objective,
        cons=cons,
        crit=crit,
        tolerances=tolerances,
        robust_samples=robust_samples,
        robust_tune=robust_tune,
        T_in=T_in,
        ramp_rate=ramp_rate,
        seed=seed,
        opts=opts,
        load_step=load_step,
        noise_bandwidth=noise_bandwidth,
        rated=rated,
        sampling=sampling,
        base=base,
        refs=refs,
        drives=drives,
        scale=scale,
    )
    rows = _candidates(setting, kinds, progress, runner)
    ranking = sorted(
        rows, key=lambda c: (not c.feasible, c.value if math.isfinite(c.value) else math.inf)
    )
    return Choice(
        ranking=ranking,
        objective=objective,
        constraints=cons,
        criterion=crit,
        ramp_rate=float(ramp_rate),
        baseline=base,
        drive=drive,
        step=float(step),
        band=float(band),
        reversal_tol=reversal_tol,
        robust_samples=robust_samples if tolerances is not None else 0,
        robust_tuned=robust_tune,
        seconds=time.perf_counter() - t0,
        skipped=skipped,
        rated=rated,
        sampling=sampling,
    )


def _skipped(
    kinds: tuple[str, ...], drive: DriveParameters, sampling: Sampling | None
) -> dict[str, str]:
    """The kinds a choice leaves out, with the reason: a hydromechanical kind on a drive
    without a mass, and under ``sampling`` a kind that is no series link."""
    skipped = {
        k: "the drive's moving mass drive.m is not given"
        for k in kinds
        if LINK_TYPES[k].hydromechanical and float(np.min(drive.m)) <= 0
    }
    if sampling is not None:
        skipped.update(
            {
                k: f"a digital link is a series link; the sampled {LINK_TYPES[k].entry} "
                "kinds are not modelled"
                for k in kinds
                if LINK_TYPES[k].entry != "series" and k not in skipped
            }
        )
    return skipped


def _candidates(
    setting: _Setting,
    kinds: tuple[str, ...],
    progress: Callable[[str, int, int], None] | None,
    runner: Runner | None,
) -> list[Candidate]:
    """Each kind tuned and judged (:func:`_candidate`), in process or one task a kind on
    ``runner``'s cluster, in the order of ``kinds``."""
    rows: list[Candidate] = []
    if runner is None or runner.in_process:
        for i, kind in enumerate(kinds):
            if progress is not None:
                progress(kind, i, len(kinds))
            rows.append(_candidate(setting, kind))
        return rows
    # one task a kind: the kinds' tunings are independent, and each is as it would be in
    # process (the same seed, the same steps), so the ranking is the same
    finished: set[int] = set()

    def done(i: int) -> None:
        finished.add(i)
        if progress is not None:
            running = next((k for j, k in enumerate(kinds) if j not in finished), kinds[-1])
            progress(running, len(finished), len(kinds))

    if progress is not None and kinds:
        progress(kinds[0], 0, len(kinds))
    return list(
        runner.map(functools.partial(_candidate, setting), kinds, done=done, name="ehsd-choose")
    )


@dataclass(frozen=True, eq=False)
class _Setting:
    """What every kind of a choice is tuned and judged under: a record that pickles, so
    that a kind can be tuned on a cluster's worker (:func:`_candidate`)."""

    drive: DriveParameters
    objective: str
    cons: Constraints
    crit: Criterion | None
    tolerances: Tolerances | None
    robust_samples: int
    robust_tune: bool
    T_in: float | None
    ramp_rate: float
    seed: int
    opts: dict[str, Any]
    load_step: float
    noise_bandwidth: float
    rated: tuple[float, float] | None
    sampling: Sampling | None
    base: StepQuality
    refs: tuple[float, float]
    drives: DriveParameters | None
    scale: DriveScale


def _candidate(setting: _Setting, kind: str) -> Candidate:
    """One kind tuned and judged (a row of the ranking): a function of ``setting`` and
    ``kind`` alone, in process or on a worker."""
    drive, objective, cons, crit = setting.drive, setting.objective, setting.cons, setting.crit
    tolerances, robust_samples, robust_tune = (
        setting.tolerances,
        setting.robust_samples,
        setting.robust_tune,
    )
    T_in, ramp_rate, seed, opts = setting.T_in, setting.ramp_rate, setting.seed, setting.opts
    step, band = opts["step"], opts["band"]
    load_step, noise_bandwidth, rated = setting.load_step, setting.noise_bandwidth, setting.rated
    sampling, base, refs, drives, scale = (
        setting.sampling,
        setting.base,
        setting.refs,
        setting.drives,
        setting.scale,
    )
    result: TuneResult | None
    worst = violation = math.nan
    if kind == "none":
        link: Link = NoLink()
        q = base
        result = None
        m = margins(drive, link)
        pm, gm = float(m.phase_margin_deg), float(m.gain_margin_db)
        value = float(_objective(q, objective, crit, pm, refs))
        figures: dict[str, Any] = {"phase_margin_deg": pm, "gain_margin_db": gm}
        figures.update(link_figures(link, ()))
        feasible = bool(cons.violation(q, figures) == 0)
        if drives is not None:
            worst, violation = _over_drives(
                drives, link, objective, cons, crit, refs, opts, sampling
            )
            if robust_tune:
                # judged as the tuned kinds are: its worst case over every drive
                value, feasible = worst, violation == 0.0
    else:
        bounds, fixed = choice_space(drive, kind, scale, T_in)
        result = tune(
            drive,
            kind,
            objective=objective,
            constraints=cons,
            criterion=crit,
            bounds=bounds,
            fixed=fixed,
            seed=seed,
            robust=tolerances if robust_tune else None,
            robust_samples=robust_samples,
            sampling=sampling,
            **opts,
        )
        link, q, value, feasible = result.link, result.quality, result.value, result.feasible
        m = margins(drive, link)
        pm, gm = float(m.phase_margin_deg), float(m.gain_margin_db)
        if drives is not None:
            worst, violation = _over_drives(
                drives, link, objective, cons, crit, refs, opts, sampling
            )
    cost = correction_costs(
        drive,
        link,
        step=step,
        band=band,
        load_step=load_step,
        noise_bandwidth=noise_bandwidth,
    ).record()
    saturates = (
        bool(cost["valve_peak_current"] > rated[0] or cost["valve_peak_flow"] > rated[1])
        if rated is not None and bool(q.stable)
        else None
    )
    return Candidate(
        kind=kind,
        link=link,
        quality=q,
        feasible=feasible,
        value=value,
        following_error=float(following_error(drive, link, rate=ramp_rate)),
        gain_margin_db=gm,
        phase_margin_deg=pm,
        robust_worst=worst,
        robust_violation=violation,
        idealised=link.idealised(),
        tuning=result,
        costs=cost,
        saturates=saturates,
    )


#: A runner-up worse than the recommendation by more than this factor in some figure has
#: that figure decide against it; within it, the two are equivalent.
DECIDES = 1.05

#: The figures the runner-up is weighed on: (its name in the sentence, the cost's name).
_WEIGHED = (
    ("the stiffness", "static_stiffness"),
    ("the noise", "noise_current"),
    ("the valve current", "valve_peak_current"),
)


def _shown(name: str, value: float) -> str:
    """A cost in its display unit (:data:`ehsd.compute.costs.COST_UNITS`): ``28.5 N/µm``."""
    unit, factor = COST_UNITS[name]
    return f"{value * factor:.3g} {unit}".rstrip()


def _ratio(other: dict[str, Any], best: dict[str, Any], what: str) -> float:
    """How much more of a cost ``other`` has than ``best`` (> 1: it costs more); for the
    stiffness, where more is better, the best's over the other's.  NaN where it is not
    defined (no mass, 0/0); an infinite stiffness (an integrator) beats any finite one."""
    name = dict(_WEIGHED)[what]
    a, b = float(other.get(name, math.nan)), float(best.get(name, math.nan))
    if what == "the stiffness":
        a, b = b, a
    if math.isinf(a) and math.isinf(b):
        return 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        r = float(np.float64(a) / np.float64(b))
    return r if not math.isnan(r) else math.nan


def _worse(best: Candidate, other: Candidate) -> dict[str, float]:
    """By how much ``other`` is worse than ``best`` in each weighed figure (its speed
    first); the figures where the ratio is not defined are left out."""
    out = {"its speed": float(other.quality.settling_time) / float(best.quality.settling_time)}
    for what, _ in _WEIGHED:
        r = _ratio(other.costs, best.costs, what)
        if not math.isnan(r):
            out[what] = r
    return out


def _against(best: Candidate, other: Candidate) -> str:
    """``settles 1.78 times slower, holds 0.89 times the stiffness, ...``: ``other``
    against ``best``, each figure that is defined."""
    r = _worse(best, other)
    parts = [f"settles {r['its speed']:.3g} times slower"]
    S = _ratio(other.costs, best.costs, "the stiffness")
    if math.isinf(other.costs.get("static_stiffness", math.nan)) and S == 0.0:
        parts.append("holds any constant force (an integrator)")
    elif math.isinf(best.costs.get("static_stiffness", math.nan)) and math.isinf(S):
        parts.append(f"holds {_shown('static_stiffness', other.costs['static_stiffness'])}")
    elif "the stiffness" in r:
        parts.append(f"holds {1 / S:.2g} times the stiffness")
    if "the noise" in r:
        parts.append(f"draws {r['the noise']:.2g} times the noise current")
    if "the valve current" in r:
        parts.append(f"{r['the valve current']:.2g} times the peak current")
    return ", ".join(parts[:-1]) + " and " + parts[-1] if len(parts) > 1 else parts[0]


def _objective(
    q: StepQuality,
    objective: str,
    crit: Criterion | None,
    pm: FloatArray | float,
    refs: tuple[float, float],
) -> Any:
    if crit is not None:
        return crit.evaluate(q, pm, *refs)
    return np.asarray(q.metric(objective), dtype=float)


def _over_drives(
    drives: DriveParameters,
    link: Link,
    objective: str,
    cons: Constraints,
    crit: Criterion | None,
    refs: tuple[float, float],
    opts: dict[str, Any],
    sampling: Sampling | None = None,
) -> tuple[float, float]:
    """Worst case of the objective and the violating fraction over the drives."""
    digital = sampling is not None and link.entry == "series" and link.kind != "none"
    q = sampling.quality(drives, link, **opts) if digital else step_quality(drives, link, **opts)  # type: ignore[union-attr]
    pm = gm = None
    if cons.needs_margins or (crit is not None and crit.needs_margins):
        mg = margins(drives, link)
        pm, gm = np.asarray(mg.phase_margin_deg), np.asarray(mg.gain_margin_db)
    value = np.asarray(_objective(q, objective, crit, pm if pm is not None else np.nan, refs))
    settled = np.asarray(q.stable) & np.asarray(q.settled)
    worst = float(np.max(value)) if bool(np.all(settled)) else math.inf
    figures = {
        "phase_margin_deg": pm,
        "gain_margin_db": gm,
        **link_figures(link, tuple(np.shape(q.stable))),
    }
    violation = float(np.mean(cons.violation(q, figures) > 0))
    return worst, violation
