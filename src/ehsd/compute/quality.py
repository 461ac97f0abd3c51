r"""Transient quality of the step response: the figures of :data:`ehsd.compute.metrics.METRIC`
whose source is the step, computed for a whole batch of designs.

All figures are computed on the exact solution, not on a sample grid: the response is
propagated exactly between samples (``e^{A h}``), and every event time (a level crossing,
an extremum, the last exit from the band, a zero of the error) is a root of the exact
solution between two samples.  A figure therefore changes by far less than 1e-6
(relative) when the internal grid is refined.  What each figure is, its unit and its
definition stand in its record (:mod:`ehsd.compute.metrics`); this module computes them
(with the compiled kernel of :mod:`ehsd.compute.kernels`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np

from ehsd.compute.kernels import slots, step_metrics, step_metrics_serial
from ehsd.compute.metrics import METRIC
from ehsd.compute.reversal import (
    REVERSAL_TOL,
    STEP_RANGE,
    Relative,
    ReversalTol,
    check_reversal_tol,
    tolerance_setting,
    tolerance_text,
)
from ehsd.compute.simulation import CHUNK
from ehsd.errors import ParameterError
from ehsd.model.links import Link
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import FloatArray, batch_shape
from ehsd.model.scheme import closed_loop, structure_groups
from ehsd.model.transfer import loop_polynomials, poles

__all__ = [
    "CHARACTERS",
    "METRICS",
    "METRIC_UNITS",
    "METRIC_UNITS_ASCII",
    "REVERSAL_TOL",
    "Relative",
    "ReversalTol",
    "StepQuality",
    "check_reversal_tol",
    "check_step_settings",
    "following_error",
    "plain_value",
    "quality_from_slots",
    "step_quality",
    "tolerance_setting",
    "tolerance_text",
]

#: Names of the transient characters, indexed by ``min(reversals, 2)``; last: unstable.
CHARACTERS = ("monotonic", "aperiodic", "oscillatory", "unstable", "unresolved")

#: Metric names of the step response in output order (``character`` and ``stable``
#: included): the step figures of :data:`ehsd.compute.metrics.METRIC`.
METRICS: tuple[str, ...] = tuple(m.name for m in METRIC.values() if m.source == "step")

#: SI unit of each step metric as printed in tables (``""`` if none).
METRIC_UNITS: dict[str, str] = {n: METRIC[n].display_unit for n in METRICS}

#: The units of :data:`METRIC_UNITS` in ASCII (pint syntax; ``-`` for a count), for CSV
#: headers.
METRIC_UNITS_ASCII: dict[str, str] = {
    n: ("-" if METRIC[n].kind == "count" else METRIC[n].unit) for n in METRICS
}


#: The nominal span in units of the slowest time constant 1/σ*; the kernel steps on
#: past it until no event above 1e-10·|y_ss| can follow (:data:`ehsd.compute.kernels.TAIL`),
#: so the span, and every figure, is the same whatever the band and the reversal tolerance.
DECAY_SPAN = 12.0

#: Sample step target ``h·ρ`` (ρ, the bound of the spectral radius, exceeds it by at most
#: 40 %): at least π samples per period of the fastest mode.  A velocity that dips through
#: zero and back between two samples is caught from the acceleration at the samples.
RHO_H = 2.0
MIN_INTERVALS = 64
MAX_INTERVALS = 1 << 22


@dataclass(frozen=True, eq=False)
class StepQuality:
    """Step-response figures of a batch of designs (arrays of the batch's shape).

    See the module documentation for each definition; units are SI.

    Attributes
    ----------
    stable
        All closed-loop poles in the open left half-plane (bool).
    steady_state
        ``y_ss`` [m].
    rise_time, settling_time
        10–90 % rise time and settling time [s].
    overshoot_percent, undershoot_percent
        [%] of ``|y_ss|``.
    peak, peak_time
        Largest displacement in the step's direction [m] and its time [s] (``inf`` when
        the response approaches ``y_ss`` without overshoot).
    velocity_reversals
        Turning points counted with hysteresis ``reversal_tol`` (-1 where unstable or
        unresolved).
    max_back_travel
        Largest retreat of the piston [m] (overshoot and its return included).
    max_reverse_speed
        Largest speed against the step's direction [m/s].
    itae
        ∫ t|y − y_ss| dt [m·s²].
    ise
        ∫ (y − y_ss)² dt [m²·s].
    settled
        The response entered the band for good within the simulated span ``t_end``.
        False also where the figures were not computed: the span exceeds ``max_span``,
        or a mode is so slow next to the fastest that the internal grid would need more
        than :data:`MAX_INTERVALS` intervals (times ``refine``; then only ``steady_state``
        is given).
    t_end
        Simulated span [s]: ``12/σ*`` (σ* the slowest decay rate), extended until no
        event above 1e-10·|y_ss| can follow.
    intervals
        Sample intervals of the internal grid (for diagnostics).
    band, reversal_tol, step
        The settings the figures were computed with (``reversal_tol``: a length [m] or
        a :class:`Relative` fraction of |y_ss|).
    """

    stable: np.ndarray
    steady_state: FloatArray
    rise_time: FloatArray
    settling_time: FloatArray
    overshoot_percent: FloatArray
    undershoot_percent: FloatArray
    peak: FloatArray
    peak_time: FloatArray
    velocity_reversals: np.ndarray
    max_back_travel: FloatArray
    max_reverse_speed: FloatArray
    itae: FloatArray
    ise: FloatArray
    settled: np.ndarray
    t_end: FloatArray
    intervals: np.ndarray
    band: float
    reversal_tol: ReversalTol
    step: float
    _character: np.ndarray = field(repr=False)

    @property
    def character(self) -> np.ndarray:
        """``monotonic``, ``aperiodic``, ``oscillatory``, ``unstable`` or ``unresolved``
        per design (see :data:`CHARACTERS`)."""
        names: np.ndarray = np.asarray(CHARACTERS, dtype=object)[self._character]
        return names

    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape."""
        return tuple(self.stable.shape)

    def metric(self, name: str) -> np.ndarray:
        """One metric by name (one of :data:`METRICS`)."""
        if name not in METRICS:
            raise ParameterError("metric", name, f"one of {', '.join(METRICS)}")
        return np.asarray(getattr(self, name))

    def plain(self, name: str) -> Any:
        """One metric as nested lists of plain values: NaN/inf and the reversal count of
        an unstable design become ``None`` (JSON ``null``)."""
        value = self.metric(name)
        if name == "velocity_reversals":
            value = np.where(self.stable, value, np.nan)
        return plain_value(value)

    def record(self, index: int | tuple[int, ...] = ()) -> dict[str, Any]:
        """Figures of one design as plain Python values (see :meth:`plain`)."""
        out: dict[str, Any] = {}
        for name in METRICS:
            value = self.metric(name)[index]
            if name == "velocity_reversals" and not self.stable[index]:
                value = np.nan
            out[name] = plain_value(value)
        out["band"] = self.band
        tol = self.reversal_tol
        yss = float(self.steady_state[index])
        out["reversal_tol"] = tol.of(yss) if isinstance(tol, Relative) else tol
        return out


def plain_value(value: Any) -> Any:
    """A figure as a plain Python value for JSON: arrays as nested lists, NaN and
    infinity as ``None``."""
    if isinstance(value, np.ndarray):
        if value.ndim == 0:
            return plain_value(value[()])
        return [plain_value(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, str):
        return str(value)
    v = float(value)
    return v if math.isfinite(v) else None


def check_step_settings(step: float, band: float | None = None) -> None:
    """Check the settings of a step's figures.

    Parameters
    ----------
    step
        Step of the control voltage ΔU [V]: of a size within :data:`STEP_RANGE`.
    band
        Settling band as a fraction of ``|y_ss|``, in (0, 1); ``None`` for a response
        without figures (nothing to check).

    Raises
    ------
    ParameterError
        Keyed ``band`` or ``step``, with the value.
    """
    if band is not None and not (
        isinstance(band, (int, float)) and math.isfinite(band) and 0.0 < band < 1.0
    ):
        raise ParameterError("band", band, "a fraction in (0, 1)")
    if not (math.isfinite(step) and STEP_RANGE[0] <= abs(step) <= STEP_RANGE[1]):
        low, high = STEP_RANGE
        raise ParameterError("step", step, f"a voltage of size {low:g} to {high:g} V")


def _where(condition: np.ndarray) -> Callable[[np.ndarray, float], np.ndarray]:
    """``np.where(condition, value, other)`` as a function of ``(value, other)``: the
    value itself where the condition holds for every design (the common case: one stable
    design)."""
    if condition.all():
        return lambda value, other: value
    return lambda value, other: np.where(condition, value, other)


def quality_from_slots(
    f: FloatArray,
    iv: np.ndarray,
    shape: tuple[int, ...],
    band: float,
    reversal_tol: ReversalTol,
    step: float,
) -> StepQuality:
    """The step figures of a flat batch from the slots its kernel filled.

    Parameters
    ----------
    f, iv
        The float (N, :data:`ehsd.compute.kernels.slots.N_FLOAT`) and integer
        (N, :data:`ehsd.compute.kernels.slots.N_INT`) slots of
        :func:`ehsd.compute.kernels.step_metrics` (or of the sampled-data kernel, which
        fills the same ones), N the batch's size.
    shape
        The batch's shape.
    band, reversal_tol, step
        The settings the slots were computed with (checked already; stored in the
        result).

    Returns
    -------
    StepQuality
        The figures; an unresolved design (stable, no interval run) has ``steady_state``
        only, an unstable one NaN figures and ``velocity_reversals`` = -1.
    """
    tol_abs, _ = check_reversal_tol(reversal_tol)
    stable = iv[:, slots.I_STABLE] == 1
    yss = f[:, slots.F_YSS]
    mx, mn = f[:, slots.F_MAX], f[:, slots.F_MIN]
    attained = mx >= 1.0
    # stable designs without figures ran no interval
    resolved = stable & (iv[:, slots.I_INTERVALS] > 0)
    on_stable, on_resolved = _where(stable), _where(resolved)
    peak = on_resolved(_where(attained)(mx, 1.0) * yss, np.nan)
    peak_time = on_resolved(_where(attained)(f[:, slots.F_MAX_T], np.inf), np.nan)
    rev = on_resolved(iv[:, slots.I_REVERSALS], -1)
    travel = np.abs(yss)
    back = on_resolved(f[:, slots.F_BACK] * travel, np.nan)
    reverse = on_resolved(f[:, slots.F_REVERSE] * travel, np.nan)
    char = on_stable(on_resolved(np.minimum(iv[:, slots.I_REVERSALS], 2), 4), 3)

    def r(a: np.ndarray) -> np.ndarray:
        return a.reshape(shape)

    return StepQuality(
        stable=r(stable),
        steady_state=r(yss),
        rise_time=r(f[:, slots.F_RISE]),
        settling_time=r(f[:, slots.F_SETTLING]),
        overshoot_percent=r(on_stable(100.0 * np.maximum(0.0, mx - 1.0), np.nan)),
        undershoot_percent=r(on_stable(100.0 * np.maximum(0.0, -mn) + 0.0, np.nan)),
        peak=r(peak),
        peak_time=r(peak_time),
        velocity_reversals=r(rev),
        max_back_travel=r(back),
        max_reverse_speed=r(reverse),
        itae=r(f[:, slots.F_ITAE]),
        ise=r(f[:, slots.F_ISE]),
        settled=r(iv[:, slots.I_SETTLED] == 1),
        t_end=r(f[:, slots.F_T_END]),
        intervals=r(iv[:, slots.I_INTERVALS]),
        band=float(band),
        reversal_tol=reversal_tol if isinstance(reversal_tol, Relative) else tol_abs,
        step=float(step),
        _character=r(char),
    )


#: Batches smaller than this run in the calling thread (:func:`kernels.step_metrics_serial`):
#: waking the thread pool costs more than a second core saves on so few designs
#: (``benchmarks/bench_small_batch.py``, with the pool's threads asleep between kernels:
#: the parallel kernel won from 16 designs on a quiet machine, from 32 on a busy one).
SERIAL_BELOW = 16


def step_quality(
    drive: DriveParameters,
    link: Link,
    *,
    step: float = 27.0,
    band: float = 0.02,
    reversal_tol: ReversalTol = REVERSAL_TOL,
    t_final: float | None = None,
    intervals: int | None = None,
    refine: int = 1,
    max_span: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> StepQuality:
    """Exact step-response figures of every design of the batch.

    Parameters
    ----------
    drive, link
        The designs; their shapes broadcast together.
    step
        Step of the control voltage ΔU [V].
    band
        Settling band as a fraction of ``|y_ss|`` (0.02 = 2 %).
    reversal_tol
        Hysteresis of the velocity-reversal count: a length [m] (default 1 µm) or a
        :class:`Relative` fraction of ``|y_ss|``.  It defines the count (and the
        character) and nothing else: every other figure is the same whatever it is.
    t_final, intervals
        Override the automatic internal grid (span and number of sample intervals).
        The figures do not depend on them as long as the span covers the transient.
    refine
        Multiply the automatic number of sample intervals (a check of grid independence).
    max_span
        Designs whose transient lasts longer than this [s] (an automatic span of
        ``12/σ*`` beyond it) are not simulated: stable, with ``steady_state`` only and
        ``settled = False`` (a tuner's way to skip hopeless, near-marginal candidates).
    progress
        Called as ``progress(done, total)`` after each chunk of designs.

    Examples
    --------
    >>> from ehsd import preset, RealPD
    >>> q = step_quality(preset("paper"), RealPD(k=6, T=0.04))
    >>> str(q.character), round(float(q.settling_time), 4), round(float(q.overshoot_percent), 2)
    ('oscillatory', 0.0426, 1.12)
    """
    # a zero reversal tolerance would count ever smaller wiggles of a decaying oscillation
    tol_abs, tol_rel = check_reversal_tol(reversal_tol)
    check_step_settings(step, band)
    if refine < 1 or int(refine) != refine:
        raise ParameterError("refine", refine, "a whole number >= 1")
    shape, groups = structure_groups(drive, link)
    size = math.prod(shape)
    whole = len(groups) == 1 and 0 < size <= CHUNK  # one kernel call fills all, in order
    if not whole:
        f = np.full((size, slots.N_FLOAT), np.nan)
        iv = np.zeros((size, slots.N_INT), dtype=np.int64)
    tf = 0.0 if t_final is None else float(t_final)
    ni = 0 if intervals is None else int(intervals) * refine
    settings = (
        float(band),
        tol_abs,
        tol_rel,
        DECAY_SPAN,
        RHO_H / refine,
        MIN_INTERVALS * refine,
        MAX_INTERVALS * refine,
        math.inf if max_span is None else float(max_span),
    )
    done = 0
    for idx, d, lk in groups:
        _, den, err = loop_polynomials(d, lk)
        gshape = batch_shape(d.shape, lk.shape)
        k_yu = 1.0 / lk.drive_for(d).flat(gshape)["k_fb"]
        for start in range(0, idx.size, CHUNK):
            sl = slice(start, min(start + CHUNK, idx.size))
            n = sl.stop - sl.start
            if n == idx.size:
                ss = closed_loop(d, lk)  # the whole group in one chunk: no copies
                c_den, c_err, c_k_yu = den, err, k_yu
            else:
                sub = np.arange(sl.start, sl.stop)
                ss = closed_loop(d.take(sub, gshape), lk.take(sub, gshape))
                c_den, c_err, c_k_yu = den[sl], err[sl], k_yu[sl]
            of = np.empty((n, slots.N_FLOAT))
            oi = np.empty((n, slots.N_INT), dtype=np.int64)
            kernel = step_metrics_serial if n < SERIAL_BELOW else step_metrics
            designs = (
                ss.A,
                ss.B * step,
                ss.row("y"),
                ss.row("v"),
                np.ascontiguousarray(c_den),
                np.ascontiguousarray(c_err),
                c_k_yu * step,
                np.full(n, tf),
                np.full(n, ni, dtype=np.int64),
            )
            threads = 1 if kernel is step_metrics_serial else numba.get_num_threads()
            kernel(designs, settings, threads, of, oi)
            if whole:
                f, iv = of, oi
            else:
                f[idx[sl]] = of
                iv[idx[sl]] = oi
            done += n
            if progress is not None:
                progress(done, size)
    return quality_from_slots(f, iv, shape, band, reversal_tol, step)


def following_error(drive: DriveParameters, link: Link, *, rate: float = 1.0) -> FloatArray:
    r"""Steady following error of a ramp ``ΔU = rate·t`` [m], for stable designs.

    With :math:`G(s) = C(sI - A)^{-1}B` and :math:`G(0) = k_{yu}`, the displacement lags the
    commanded :math:`k_{yu}\,ΔU(t)` by :math:`ε = \text{rate}\cdot C A^{-2} B` (for a PD link
    :math:`ε = V/(D_{EHSD}\,k)` with the steady velocity :math:`V = k_{yu}\,\text{rate}`).
    NaN for unstable designs; ``inf`` where the loop has no integrator.

    Parameters
    ----------
    drive, link
        The designs (broadcast together).
    rate
        Rate of the input voltage [V/s].
    """
    if not (math.isfinite(rate) and STEP_RANGE[0] <= abs(rate) <= STEP_RANGE[1]):
        low, high = STEP_RANGE
        raise ParameterError("rate", rate, f"a rate of size {low:g} to {high:g} V/s")
    shape, groups = structure_groups(drive, link)
    size = int(np.prod(shape, dtype=np.int64))
    out = np.full(size, np.nan)
    stable = np.asarray(poles(drive, link).stable).ravel()
    for idx, d, lk in groups:
        ss = closed_loop(d, lk)
        # an unstable loop's A may be singular (k = T = 0: the cylinder's integrator left
        # open): its error is NaN, so it is solved with the identity in its place
        ok = stable[idx]
        A = np.where(ok[:, None, None], ss.A, np.eye(ss.A.shape[-1]))
        x1 = np.linalg.solve(A, ss.B[..., None])
        x2 = np.linalg.solve(A, x1)[..., 0]
        g0 = -np.einsum("ni,ni->n", ss.C, x1[..., 0])
        eps = float(rate) * np.einsum("ni,ni->n", ss.C, x2)
        gshape = np.broadcast_shapes(d.shape, lk.shape)
        k_yu = 1.0 / lk.drive_for(d).flat(gshape)["k_fb"]
        eps = np.where(np.isclose(g0, k_yu, rtol=1e-9), eps, np.inf)
        out[idx] = eps
    out[~stable] = np.nan
    return out.reshape(shape) if shape else np.float64(out[0])  # type: ignore[return-value]
