"""The study of the correcting link: what the paper did by hand in Simulink, as one call.

:func:`run_study` computes, for a drive and its configured correcting link:

1. the baseline (uncorrected, W_c = 1) against the corrected drive, and the speed-up;
2. the family over k at T = 0 (the paper's Fig. 5);
3. the family over T at a fixed k (Fig. 6), with the stability limit T* at that k;
4. the inertia of the link against condition (3): the largest T_in that changes the settling
   time by less than a tolerance, and its ratio to T_min;
5. the map over the (k, T) plane: character, settling time, overshoot, the refined
   stability boundary and the fastest monotonic design;
6. the frequency domain: margins, crossovers, bandwidth, Bode data and poles;
7. with a physical drive, where the linear study holds: the step's amplitude against the
   nonlinear drive (:func:`ehsd.design.saturation.amplitude_study`).

Pure core: no files, no printing, no matplotlib.  The families and the map are of the
paper's real PD link (with the configured T_in when the link is a real PD, else 0).  The
map's grid, the study's largest batch, can be computed on a Dask cluster (``runner``); the
rest of the study runs in this process.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ehsd.compute.cluster import Runner
from ehsd.compute.costs import correction_costs
from ehsd.compute.frequency import Margins, bandwidth, bode_data, margins
from ehsd.compute.quality import (
    CHARACTERS,
    REVERSAL_TOL,
    ReversalTol,
    StepQuality,
    plain_value,
    step_quality,
    tolerance_setting,
)
from ehsd.compute.simulation import default_time, step_response
from ehsd.compute.stability import StabilityLimit, stability_limit
from ehsd.design.sampling import Sampling, SamplingStudy, sampling_study
from ehsd.design.saturation import AmplitudeStudy, amplitude_study
from ehsd.design.sweep import sweep
from ehsd.design.threshold import first_exit
from ehsd.errors import ParameterError
from ehsd.model.links import Link, NoLink, RealPD, make_link
from ehsd.model.parameters import DriveParameters
from ehsd.model.physical import PhysicalDrive
from ehsd.model.records import FloatArray
from ehsd.model.transfer import poles

__all__ = [
    "MAX_MAP_POINTS",
    "Family",
    "FrequencyStudy",
    "InertiaStudy",
    "StabilityMap",
    "StudyResult",
    "StudySettings",
    "run_study",
]

#: Largest (k, T) map accepted: its figures take ~120 bytes a point.
MAX_MAP_POINTS = 4_000_000

Progress = Callable[[str, int, int], None]


def _floats(name: str, values: Any, *, nonnegative: bool = True) -> tuple[float, ...]:
    try:
        arr = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise ParameterError(name, values, "a list of numbers") from None
    if arr.size == 0:
        raise ParameterError(name, "[]", "a non-empty list of values")
    if not np.all(np.isfinite(arr)) or (nonnegative and np.any(arr < 0)):
        raise ParameterError(name, arr.tolist(), "finite values >= 0")
    return tuple(float(v) for v in arr)


@dataclass(frozen=True)
class StudySettings:
    """What the study computes; every field validated on construction (SI units).

    Parameters
    ----------
    k_family
        k values of the family at T = 0 (Fig. 5) [-].
    T_family
        T values of the family at fixed k (Fig. 6) [s].
    T_family_k
        The fixed k of that family; ``None``: the configured link's k (6 if it has none).
    t_in_range
        T_in range of the inertia study, as multiples of T_min (lo, hi), log-spaced.
    t_in_points
        Points of the inertia study.
    t_in_tolerance
        Relative change of the settling time that T_in may cause (0.05 = 5 %); also the
        tolerance of the sampling study's sample time.
    sample_range
        Sample-time range of the sampling study (the digital link), as multiples of
        T_min (lo, hi), log-spaced.
    sample_points
        Points of the sampling study.
    map_k, map_T
        ``(start, stop, points)`` of the map's axes [-], [s].
    limit_rtol
        Relative precision of the stability limits.
    samples
        Samples of each drawn transient.
    ranges
        How the ranges were chosen, a sentence for the report
        (:meth:`ehsd.design.ranges.StudyRanges.sentence`); empty: not said.
    """

    k_family: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    T_family: tuple[float, ...] = (0.01, 0.02, 0.04, 0.06, 0.1, 0.2, 0.4, 0.6)
    T_family_k: float | None = None
    t_in_range: tuple[float, float] = (1e-3, 10.0)
    t_in_points: int = 41
    t_in_tolerance: float = 0.05
    sample_range: tuple[float, float] = (0.01, 2.0)
    sample_points: int = 25
    map_k: tuple[float, float, int] = (0.5, 8.0, 200)
    map_T: tuple[float, float, int] = (0.0, 0.6, 200)
    limit_rtol: float = 1e-4
    samples: int = 1201
    ranges: str = field(default="", compare=False)  # a note: not what is computed

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "k_family", _floats("study.k_family", self.k_family))
        if 0.0 in self.k_family:  # W_c = 0: no loop gain, a drive that never moves
            raise ParameterError(
                "study.k_family",
                list(self.k_family),
                "values > 0 (the family is at T = 0: k = 0 leaves the loop without gain)",
            )
        set_(self, "T_family", _floats("study.T_family", self.T_family))
        if self.T_family_k is not None:
            k = _floats("study.T_family_k", [self.T_family_k])[0]
            set_(self, "T_family_k", k)
        rng = _floats("study.t_in_range", self.t_in_range)
        lo, hi = (*rng, math.nan, math.nan)[:2]
        if len(rng) != 2 or not 0 < lo < hi:
            raise ParameterError(
                "study.t_in_range", list(self.t_in_range), "[lo, hi] with 0 < lo < hi"
            )
        set_(self, "t_in_range", (lo, hi))
        rng = _floats("study.sample_range", self.sample_range)
        lo, hi = (*rng, math.nan, math.nan)[:2]
        if len(rng) != 2 or not 0 < lo < hi:
            raise ParameterError(
                "study.sample_range", list(self.sample_range), "[lo, hi] with 0 < lo < hi"
            )
        set_(self, "sample_range", (lo, hi))
        for name in ("t_in_points", "sample_points", "samples"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 2:
                raise ParameterError(f"study.{name}", v, "a whole number >= 2")
        if not (0 < self.t_in_tolerance < 1):
            raise ParameterError(
                "study.t_in_tolerance", self.t_in_tolerance, "a fraction in (0, 1)"
            )
        if not (0 < self.limit_rtol < 0.1):
            raise ParameterError("study.limit_rtol", self.limit_rtol, "a fraction in (0, 0.1)")
        for name in ("map_k", "map_T"):
            axis = getattr(self, name)
            if len(axis) != 3:
                raise ParameterError(f"study.{name}", list(axis), "[start, stop, points]")
            start, stop = _floats(f"study.{name}", axis[:2])
            points = axis[2]
            if not stop > start:
                raise ParameterError(
                    f"study.{name}", list(axis), "start < stop (a range that grows)"
                )
            if isinstance(points, bool) or int(points) != points or points < 2:
                raise ParameterError(f"study.{name}", list(axis), "a whole number of points >= 2")
            set_(self, name, (start, stop, int(points)))
        total = self.map_k[2] * self.map_T[2]
        if total > MAX_MAP_POINTS:
            raise ParameterError(
                "study.map",
                f"{self.map_k[2]} x {self.map_T[2]} points",
                f"at most {MAX_MAP_POINTS} points (memory)",
            )


@dataclass(frozen=True, eq=False)
class Family:
    """A family of designs varying one parameter of the real PD link.

    Attributes
    ----------
    parameter
        ``"k"`` or ``"T"``.
    values
        The parameter's values [SI].
    fixed
        The link's other parameters [SI].
    quality
        Figures of every member (shape ``values.shape``).
    t, y
        Common time grid [s] and displacements [m] (NaN rows for unstable members).
    poles
        Closed-loop poles of every member (rows).
    """

    parameter: str
    values: FloatArray
    fixed: dict[str, float]
    quality: StepQuality
    t: FloatArray
    y: FloatArray
    poles: np.ndarray

    def members(self) -> list[dict[str, Any]]:
        """Per member: the parameter value, its figures, and the poles if unstable."""
        out = []
        for i, v in enumerate(self.values):
            rec = {self.parameter: float(v), **self.quality.record(i)}
            if not rec["stable"]:
                rec["poles"] = [[float(p.real), float(p.imag)] for p in self.poles[i]]
            out.append(rec)
        return out


@dataclass(frozen=True, eq=False)
class InertiaStudy:
    """Settling time and overshoot against the inertia T_in of the real PD link.

    Attributes
    ----------
    t_in
        The T_in values [s] (log-spaced multiples of ``t_min``).
    quality
        Figures at each T_in.
    reference
        Figures of the ideal link (T_in = 0).
    threshold
        Largest T_in up to which the settling time stays within ``tolerance`` of the
        reference [s] (the top of the range if it never leaves it).
    within_range
        False when the settling time never leaves the tolerance over the range.
    t_min, tolerance
        The drive's smallest time constant [s]; the allowed relative change.
    """

    t_in: FloatArray
    quality: StepQuality
    reference: StepQuality
    threshold: float
    within_range: bool
    t_min: float
    tolerance: float

    @property
    def ratio(self) -> float:
        """``threshold / t_min`` (condition (3) asks for about 0.1 or less)."""
        return self.threshold / self.t_min


@dataclass(frozen=True, eq=False)
class StabilityMap:
    """Figures over the (k, T) plane of the real PD link, with the refined boundary.

    Attributes
    ----------
    k, T
        Axes [-], [s].
    quality
        Figures over the grid, shape ``(k.size, T.size)``.
    limit
        Per k: the stability limit T*(k) in the map's T range (inf: stable throughout;
        nan: unstable at the smallest T), refined by bisection.
    fastest_monotonic
        The grid point with the shortest settling time among monotonic designs without
        any overshoot (``{"k", "T", "settling_time"}``), or ``None``.
    """

    k: FloatArray
    T: FloatArray
    quality: StepQuality
    limit: StabilityLimit
    fastest_monotonic: dict[str, float] | None


@dataclass(frozen=True, eq=False)
class FrequencyStudy:
    """Open-loop margins, closed-loop bandwidth, Bode data and poles of the baseline
    (index 0) and the corrected drive (index 1).

    Attributes
    ----------
    margins
        Gain/phase margins and crossovers, shape (2,).
    bandwidth
        Closed-loop −3 dB bandwidth [rad/s], shape (2,).
    omega, magnitude_db, phase_deg
        Open-loop Bode data on a common grid, shapes (W,) and (2, W).
    poles
        Closed-loop poles, one row per drive (NaN-padded).
    """

    margins: Margins
    bandwidth: FloatArray
    omega: FloatArray
    magnitude_db: FloatArray
    phase_deg: FloatArray
    poles: np.ndarray


@dataclass(frozen=True, eq=False)
class StudyResult:
    """Everything :func:`run_study` computed; :meth:`summary` is its JSON form.

    Attributes
    ----------
    drive, link
        The drive and its configured correcting link.
    step, band, reversal_tol
        Input step [V] and the settings of the figures.
    settings
        The study's settings.
    baseline, corrected
        Figures of the uncorrected drive and of the configured link.
    t, y_baseline, y_corrected
        Their transients on a common grid [s], [m].
    speedup
        Baseline settling time / corrected settling time.
    k_family, T_family
        The families of Fig. 5 and Fig. 6.
    T_limit
        Stability limit of T at the T family's k.
    inertia
        The inertia study.
    map
        The (k, T) map.
    frequency
        The frequency-domain study.
    amplitude
        With a physical drive, the step's amplitude on the nonlinear drive (else None).
    sampling
        The digital link against its sample time (the twin of ``inertia``), or None
        where the link is no series link.
    costs
        What the uncorrected and the corrected drive cost (two records of
        :meth:`ehsd.compute.costs.Costs.record`; NaN where a design is unstable).
    """

    drive: DriveParameters
    link: Link
    step: float
    band: float
    reversal_tol: ReversalTol
    settings: StudySettings
    baseline: StepQuality
    corrected: StepQuality
    t: FloatArray
    y_baseline: FloatArray
    y_corrected: FloatArray
    speedup: float
    k_family: Family
    T_family: Family
    T_limit: StabilityLimit
    inertia: InertiaStudy
    map: StabilityMap
    frequency: FrequencyStudy
    amplitude: AmplitudeStudy | None = None
    sampling: SamplingStudy | None = None
    costs: tuple[dict[str, Any], dict[str, Any]] | None = None

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary (plain floats, ``None`` for inf/nan), deterministic."""

        def family(f: Family) -> dict[str, Any]:
            return {
                "parameter": f.parameter,
                "values": [float(v) for v in f.values],
                "fixed": f.fixed,
                "members": f.members(),
            }

        m = self.map
        fr = self.frequency
        return {
            "drive": {**self.drive.as_dict(), "D_EHSD": float(self.drive.D_EHSD)},
            "link": self.link.describe(),
            "step": self.step,
            "band": self.band,
            "reversal_tol": tolerance_setting(self.reversal_tol),
            "baseline": self.baseline.record(),
            "corrected": self.corrected.record(),
            "speedup": plain_value(self.speedup),
            "families": {"k": family(self.k_family), "T": family(self.T_family)},
            "stability_limit_T": plain_value(float(self.T_limit.limit)),
            "stability_limit": self.T_limit.record(),
            "t_in_threshold": float(self.inertia.threshold),
            "t_in_threshold_within_range": self.inertia.within_range,
            "t_min": float(self.inertia.t_min),
            "t_in_ratio": float(self.inertia.ratio),
            "t_in_tolerance": self.inertia.tolerance,
            "map": {
                "k": [m.k[0].item(), m.k[-1].item(), int(m.k.size)],
                "T": [m.T[0].item(), m.T[-1].item(), int(m.T.size)],
                "counts": {c: int(np.sum(m.quality.character == c)) for c in CHARACTERS},
                "fastest_monotonic": m.fastest_monotonic,
            },
            "frequency": {
                name: {**fr.margins.record(i), "bandwidth": plain_value(float(fr.bandwidth[i]))}
                for i, name in enumerate(("baseline", "corrected"))
            },
            "amplitude": None if self.amplitude is None else self.amplitude.record(),
            "sampling": None if self.sampling is None else self.sampling.to_dict(),
            "costs": None
            if self.costs is None
            else {
                name: {k: plain_value(v) for k, v in record.items()}
                for name, record in zip(("baseline", "corrected"), self.costs, strict=True)
            },
        }


def _family(
    drive: DriveParameters,
    parameter: str,
    values: tuple[float, ...],
    fixed: dict[str, float],
    step: float,
    band: float,
    reversal_tol: ReversalTol,
    samples: int,
) -> Family:
    vals = np.asarray(values, dtype=float)
    params: dict[str, Any] = {parameter: vals, **fixed}
    try:
        link = RealPD(**params)
    except ParameterError as exc:  # a member no real PD link can have: say which key
        raise ParameterError(f"study.{parameter}_family", list(values), exc.expected) from None
    q = step_quality(drive, link, step=step, band=band, reversal_tol=reversal_tol)
    stable = np.asarray(q.stable)
    pt = poles(drive, link).poles
    if np.any(stable):
        ok = RealPD(**{parameter: vals[stable], **fixed})
        t = default_time(drive, ok, decay=8.0, samples=samples)
        y = np.full((vals.size, t.size), np.nan)
        y[stable] = step_response(drive, ok, step=step, t=t).y
    else:
        t = np.linspace(0.0, 1.0, samples)
        y = np.full((vals.size, t.size), np.nan)
    return Family(parameter, vals, dict(fixed), q, t, y, pt)


def _inertia(
    drive: DriveParameters,
    link: RealPD,
    settings: StudySettings,
    step: float,
    band: float,
    reversal_tol: ReversalTol,
) -> InertiaStudy:
    t_min = float(drive.T_min)
    lo, hi = settings.t_in_range
    t_in = np.geomspace(lo * t_min, hi * t_min, settings.t_in_points)
    low, high = RealPD.PARAMETERS["T_in"].low, RealPD.PARAMETERS["T_in"].high
    if not (low <= t_in[0] and t_in[-1] <= high):
        raise ParameterError(
            "study.t_in_range",
            [lo, hi],
            f"multiples of T_min = {t_min:.4g} s that give T_in from {low:g} to {high:g} s",
        )
    k, T = float(link.k), float(link.T)
    opts: dict[str, Any] = {"step": step, "band": band, "reversal_tol": reversal_tol}
    q = step_quality(drive, RealPD(k=k, T=T, T_in=t_in), **opts)
    ref = step_quality(drive, RealPD(k=k, T=T, T_in=0.0), **opts)
    ts0 = float(ref.settling_time)
    tol = settings.t_in_tolerance

    def within(ts: np.ndarray, stable: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            res: np.ndarray = stable & (np.abs(ts / ts0 - 1.0) < tol)
        return res

    def inside(x: float) -> bool:
        qm = step_quality(drive, RealPD(k=k, T=T, T_in=x), **opts)
        return bool(within(np.asarray(qm.settling_time), np.asarray(qm.stable)))

    ok = within(np.asarray(q.settling_time), np.asarray(q.stable))
    threshold, inside_range = first_exit(t_in, ok, inside)
    return InertiaStudy(t_in, q, ref, threshold, inside_range, t_min, tol)


def run_study(
    drive: DriveParameters,
    link: Link,
    *,
    step: float = 27.0,
    band: float = 0.02,
    reversal_tol: ReversalTol = REVERSAL_TOL,
    settings: StudySettings | None = None,
    progress: Progress | None = None,
    physical: PhysicalDrive | None = None,
    sampling: Sampling | None = None,
    runner: Runner | None = None,
) -> StudyResult:
    """Compute the whole study for one drive and its correcting link.

    Parameters
    ----------
    drive
        A single drive.
    link
        Its configured correcting link (any type).
    step, band, reversal_tol
        As for :func:`ehsd.step_quality`.
    settings
        What to compute (default: the paper's families and ranges).
    progress
        Called as ``progress(stage, done, total)`` before each stage (six, seven with a
        physical drive).
    physical
        The physical drive ``drive`` is derived from: adds the amplitude study (where the
        linear study holds on the nonlinear drive).
    sampling
        The digital realisation of the link (its discretisation and delay; the study
        sweeps the sample time).  Without it: Tustin, no delay.  The sampling study is of
        the link as built: a series link, with an inertia left at 0 set to T_min/10
        (condition (3)), since a digital derivative needs one (Tustin's pole at z = -1).
    runner
        Where the map's grid is computed, a chunk of designs at a time (the workers of a
        Dask cluster: :class:`~ehsd.compute.cluster.DaskRunner`); the figures are the same
        bit for bit.  ``None`` (the default): in this process, as one batch.

    Examples
    --------
    >>> from ehsd import preset, RealPD
    >>> small = StudySettings(map_k=(1.0, 6.0, 12), map_T=(0.0, 0.2, 12), t_in_points=9)
    >>> r = run_study(preset("paper"), RealPD(k=6, T=0.04), settings=small)
    >>> round(r.speedup, 2), round(float(r.T_limit.limit), 3)
    (7.64, 0.148)
    """
    if drive.shape != () or link.shape != ():
        raise ParameterError("design", "a batch", "a single drive and link")
    s = settings or StudySettings()
    opts: dict[str, Any] = {"step": step, "band": band, "reversal_tol": reversal_tol}
    stages: tuple[str, ...] = (
        "baseline",
        "k family",
        "T family",
        "inertia",
        "sampling",
        "map",
        "frequency",
    )
    if physical is not None:
        stages = (*stages, "physical drive")

    def tick(i: int) -> None:
        if progress is not None:
            progress(stages[i], i, len(stages))

    point = link.pd_point()  # the configured link on the real PD link's map, if it is a PD
    t_in_link = point["T_in"] if point is not None else 0.0
    k_link = float(getattr(link, "k", 6.0)) if s.T_family_k is None else float(s.T_family_k)

    tick(0)
    base_q = step_quality(drive, NoLink(), **opts)
    corr_q = step_quality(drive, link, **opts)
    t = default_time(drive, NoLink(), decay=8.0, samples=s.samples)
    y_base = step_response(drive, NoLink(), step=step, t=t).y
    y_corr = (
        step_response(drive, link, step=step, t=t).y
        if bool(corr_q.stable)
        else np.full(t.size, np.nan)
    )
    ts_b, ts_c = float(base_q.settling_time), float(corr_q.settling_time)
    speedup = ts_b / ts_c if (bool(corr_q.stable) and ts_c > 0) else math.nan
    costs = (
        correction_costs(drive, NoLink(), step=step, band=band).record(),
        correction_costs(drive, link, step=step, band=band).record(),
    )

    tick(1)
    k_family = _family(
        drive, "k", s.k_family, {"T": 0.0, "T_in": t_in_link}, **opts, samples=s.samples
    )
    tick(2)
    T_family = _family(
        drive, "T", s.T_family, {"k": k_link, "T_in": t_in_link}, **opts, samples=s.samples
    )
    T_stop = max(max(s.T_family), s.map_T[1]) * 2.0
    T_limit = stability_limit(
        drive,
        "real-pd",
        "T",
        {"k": k_link, "T_in": t_in_link},
        stop=T_stop,
        rtol=s.limit_rtol,
    )

    tick(3)
    pd = RealPD(**point) if point is not None else RealPD(k=k_link, T=0.0)
    inertia = _inertia(drive, pd, s, step, band, reversal_tol)

    tick(4)
    digital = _sampling(drive, link, s, sampling, step, band, reversal_tol)

    tick(5)
    smap = _stability_map(drive, s, t_in_link, opts, runner)

    tick(6)
    freq = _frequency_study(drive, link)
    amplitude = None
    if physical is not None:
        tick(7)
        amplitude = amplitude_study(physical, drive, link, step=step, band=band)
    return StudyResult(
        drive,
        link,
        float(step),
        float(band),
        reversal_tol,
        s,
        base_q,
        corr_q,
        t,
        y_base,
        y_corr,
        speedup,
        k_family,
        T_family,
        T_limit,
        inertia,
        smap,
        freq,
        amplitude,
        digital,
        costs,
    )


def _stability_map(
    drive: DriveParameters,
    s: StudySettings,
    t_in_link: float,
    opts: dict[str, Any],
    runner: Runner | None,
) -> StabilityMap:
    """The real PD link's map of ``s``'s grid (k, T) at the inertia ``t_in_link``: its
    figures (a sweep on ``runner`` when given), the stability boundary and the fastest
    monotonic design."""
    k_axis = np.linspace(*s.map_k[:2], s.map_k[2])
    T_axis = np.linspace(*s.map_T[:2], s.map_T[2])
    if runner is None:
        grid = RealPD(k=k_axis[:, None], T=T_axis[None, :], T_in=t_in_link)
        mq = step_quality(drive, grid, **opts)
    else:  # the same grid as a sweep, its chunks on the runner
        axes = {"k": k_axis, "T": T_axis}
        mq = sweep(drive, "real-pd", axes, {"T_in": t_in_link}, **opts, runner=runner).quality
    boundary = stability_limit(
        drive,
        "real-pd",
        "T",
        {"k": k_axis, "T_in": t_in_link},
        start=s.map_T[0],
        stop=s.map_T[1],
        rtol=s.limit_rtol,
    )
    # machining forbids overshoot outright: a "monotonic" design whose overshoot stays
    # below the reversal tolerance is not a candidate
    mono = np.asarray(mq.character == "monotonic") & (np.asarray(mq.overshoot_percent) == 0)
    fastest = None
    if np.any(mono):
        ts = np.where(mono, mq.settling_time, np.inf)
        i, j = np.unravel_index(int(np.argmin(ts)), ts.shape)
        fastest = {"k": float(k_axis[i]), "T": float(T_axis[j]), "settling_time": float(ts[i, j])}
    return StabilityMap(k_axis, T_axis, mq, boundary, fastest)


def _frequency_study(drive: DriveParameters, link: Link) -> FrequencyStudy:
    """Margins, bandwidth, Bode data and poles of the uncorrected and the corrected drive."""
    both = [NoLink(), link]
    marg = _stack_margins([margins(drive, lk) for lk in both])
    bw = np.array([float(bandwidth(drive, lk)) for lk in both])
    omega, mag0, ph0 = bode_data(drive, NoLink())
    _, mag1, ph1 = bode_data(drive, link, omega)
    pts = [poles(drive, lk).poles for lk in both]
    width = max(p.size for p in pts)
    pole_rows = np.full((2, width), np.nan + 0j)
    for row, p in enumerate(pts):
        pole_rows[row, : p.size] = p
    return FrequencyStudy(
        marg, bw, np.asarray(omega), np.stack([mag0, mag1]), np.stack([ph0, ph1]), pole_rows
    )


def _sampling(
    drive: DriveParameters,
    link: Link,
    s: StudySettings,
    sampling: Sampling | None,
    step: float,
    band: float,
    reversal_tol: ReversalTol,
) -> SamplingStudy | None:
    """The digital link as built against its sample time (None for a link that is no
    series link, or none at all)."""
    if link.entry != "series" or not link.PARAMETERS:
        return None
    t_min = float(drive.T_min)
    inertia = type(link).inertia
    point = link.pd_point()
    built = link
    if point is not None:  # the paper's link (an ideal PD too) with a realisable inertia
        built = RealPD(k=point["k"], T=point["T"], T_in=point["T_in"] or t_min / 10.0)
    elif inertia is not None and float(getattr(link, inertia)) == 0.0:
        values = {n: float(v) for n, v in link.parameters().items()}  # type: ignore[arg-type]
        built = make_link(link.kind, **{**values, inertia: t_min / 10.0})
    lo, hi = s.sample_range
    return sampling_study(
        drive,
        built,
        np.geomspace(lo * t_min, hi * t_min, s.sample_points),
        method=sampling.method if sampling is not None else "tustin",
        delay=sampling.delay if sampling is not None else False,
        step=step,
        band=band,
        reversal_tol=reversal_tol,
        tolerance=s.t_in_tolerance,
    )


def _stack_margins(items: list[Margins]) -> Margins:
    """Margins of single designs side by side, as one batch."""
    return Margins(
        **{n: np.stack([np.asarray(getattr(m, n)) for m in items]) for n in Margins.FIELDS}
    )
