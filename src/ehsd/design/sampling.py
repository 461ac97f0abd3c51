r"""How slowly the digital link may sample: the twin of the paper's condition (3).

Condition (3) asks the real PD link's inertia :math:`T_{in}` to stay an order of magnitude
below the drive's smallest time constant :math:`T_{min}`; the study of
:mod:`ehsd.design.study` finds the largest :math:`T_{in}` that changes the settling time by
less than 5 %.  A link built as a digital controller has a second such time: its sample
time :math:`T_s` (the hold delays the command by :math:`T_s/2` on average, the
computation by a further :math:`T_s` when it takes a sample).  :func:`sampling_study`
computes the settling time and overshoot against :math:`T_s`
(:func:`ehsd.compute.sampled.sampled_step_quality`) and the largest :math:`T_s` up to
which the settling time stays within the tolerance of the continuous link's, refined by
bisection between the grid points.

Beside it, :func:`stability_limit` gives the largest :math:`T_s` up to which the sampled
loop is stable at all (every eigenvalue of its transition matrix inside the unit circle,
:func:`ehsd.compute.sampled.sampled_loop`): a scan of the spectral radius along a
log-spaced grid, the crossing refined by bisection to :data:`STABILITY_RTOL`.  The two
limits can lie far apart: the paper's real PD (:math:`T_{in} = 0.117` ms) keeps its
settling within 5 % up to 0.42 ms with Tustin, and its loop stable up to 18.6 ms.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ehsd.compute.quality import REVERSAL_TOL, ReversalTol, StepQuality, plain_value, step_quality
from ehsd.compute.sampled import (
    SampledLoop,
    check_discretisation,
    check_sample_time,
    sampled_loop,
    sampled_step_quality,
)
from ehsd.design.threshold import first_exit
from ehsd.errors import ParameterError
from ehsd.model.links import Link
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import FloatArray

__all__ = [
    "METHOD_NAMES",
    "STABILITY_POINTS",
    "STABILITY_RTOL",
    "STABILITY_SPAN",
    "Sampling",
    "SamplingStudy",
    "sampling_study",
    "stability_limit",
]

#: Each discretisation in words.
METHOD_NAMES = {
    "tustin": "Tustin",
    "backward-euler": "backward Euler",
    "zoh": "zero-order-hold matched",
}

#: The stability scan of :func:`stability_limit` covers ``(lo, hi)`` as multiples of
#: T_min: from the sampling study's shortest sample time to far beyond the drive's own
#: time constants (a loop sampled a thousand times slower than T_min is no servo drive).
STABILITY_SPAN = (1e-2, 1e3)

#: Points per decade of the stability scan: an unstable window narrower than one grid
#: step (2.3 % of T_s) could pass unseen between two stable points.
STABILITY_POINTS = 100

#: The bisection of the stability limit stops when its bracket ``[a, b]`` has ``ln(b/a)``
#: below this.
STABILITY_RTOL = 1e-9


@dataclass(frozen=True)
class Sampling:
    """The link as it is built: a digital controller.

    The error is sampled every :attr:`sample_time`, the link's law discretised by
    :attr:`method`, its output held (zero-order hold); with :attr:`delay` the output
    computed from a sample is applied one sample later (the computation's time).

    Parameters
    ----------
    sample_time
        :math:`T_s` [s], > 0.
    method
        ``"tustin"``, ``"backward-euler"`` or ``"zoh"`` (:data:`METHOD_NAMES`).
    delay
        One sample of computation delay.

    Examples
    --------
    >>> Sampling(1e-4).describe()
    'digital: T_s = 0.1 ms, Tustin, held output'
    """

    sample_time: float
    method: str = "tustin"
    delay: bool = False

    def __post_init__(self) -> None:
        ts = check_sample_time(self.sample_time)
        if ts.ndim != 0:
            raise ParameterError("link.sample_time", self.sample_time, "one sample time [s]")
        object.__setattr__(self, "sample_time", float(ts))
        check_discretisation(self.method)
        if not isinstance(self.delay, bool):
            raise ParameterError("link.delay", self.delay, "true or false")

    def quality(
        self,
        drive: DriveParameters,
        link: Link,
        *,
        step: float = 27.0,
        band: float = 0.02,
        reversal_tol: ReversalTol = REVERSAL_TOL,
    ) -> StepQuality:
        """The step figures of the designs as digital links
        (:func:`ehsd.compute.sampled.sampled_step_quality`)."""
        return sampled_step_quality(
            drive,
            link,
            sample_time=self.sample_time,
            method=self.method,
            delay=self.delay,
            step=step,
            band=band,
            reversal_tol=reversal_tol,
        )

    def loop(self, drive: DriveParameters, link: Link) -> SampledLoop:
        """The sampled loop of the designs at the samples: its transition matrix, poles
        in z and verdict (:func:`ehsd.compute.sampled.sampled_loop`)."""
        return sampled_loop(
            drive, link, sample_time=self.sample_time, method=self.method, delay=self.delay
        )

    def describe(self) -> str:
        """In words: ``digital: T_s = 0.1 ms, Tustin, held output``."""
        text = f"digital: T_s = {_ms(self.sample_time)}, {METHOD_NAMES[self.method]}, held output"
        return text + (", one sample of computation delay" if self.delay else "")

    def to_dict(self) -> dict[str, Any]:
        """``{sample_time, discretisation, delay}`` (the ``[link]`` keys), SI."""
        return {
            "sample_time": self.sample_time,
            "discretisation": self.method,
            "delay": self.delay,
        }


@dataclass(frozen=True, eq=False)
class SamplingStudy:
    """Settling time and overshoot of the digital link against its sample time.

    Attributes
    ----------
    sample_times
        The sample times of the grid [s], ascending.
    quality
        The figures at each sample time (:class:`ehsd.StepQuality`, shape of the grid).
    reference
        The figures of the continuous link.
    threshold
        The largest sample time up to which the settling time stays within
        ``tolerance`` of the continuous link's [s]: the first exit along the grid, refined
        by bisection between the two grid points around it; the top of the grid if it
        never leaves (``within_range`` False), 0 if the smallest sample time is already
        outside.
    within_range
        The settling time leaves the tolerance inside the grid.
    t_min
        The drive's smallest time constant [s].
    tolerance
        The allowed relative change of the settling time (0.05 = 5 %).
    method, delay
        The discretisation and the computation delay.
    link
        The design studied.
    stable_limit
        The largest sample time up to which the sampled loop is stable at every one [s]
        (:func:`stability_limit`, over a scan reaching far beyond the grid); NaN where
        not computed.
    stable_within_range
        The loop loses stability inside that scan.
    """

    sample_times: FloatArray
    quality: StepQuality
    reference: StepQuality
    threshold: float
    within_range: bool
    t_min: float
    tolerance: float
    method: str
    delay: bool
    link: Link | None = None
    stable_limit: float = math.nan
    stable_within_range: bool = False

    @property
    def settling_time(self) -> FloatArray:
        """Settling time at each sample time [s] (NaN where unstable)."""
        return np.asarray(self.quality.settling_time)

    @property
    def overshoot_percent(self) -> FloatArray:
        """Overshoot at each sample time [%]."""
        return np.asarray(self.quality.overshoot_percent)

    @property
    def continuous_settling_time(self) -> float:
        """The continuous link's settling time [s]."""
        return float(self.reference.settling_time)

    @property
    def continuous_overshoot_percent(self) -> float:
        """The continuous link's overshoot [%]."""
        return float(self.reference.overshoot_percent)

    @property
    def ratio(self) -> float:
        """``threshold / t_min``."""
        return self.threshold / self.t_min

    def to_dict(self) -> dict[str, Any]:
        """The study as plain values for JSON (NaN and infinity as ``None``)."""
        return {
            "link": None if self.link is None else self.link.describe(),
            "method": self.method,
            "delay": self.delay,
            "tolerance": self.tolerance,
            "t_min": self.t_min,
            "sample_times": plain_value(self.sample_times),
            "stable": plain_value(np.asarray(self.quality.stable)),
            "settling_time": plain_value(self.settling_time),
            "overshoot_percent": plain_value(self.overshoot_percent),
            "continuous": {
                "settling_time": plain_value(self.continuous_settling_time),
                "overshoot_percent": plain_value(self.continuous_overshoot_percent),
            },
            "threshold": self.threshold,
            "threshold_over_t_min": self.ratio,
            "within_range": self.within_range,
            "stable_limit": plain_value(self.stable_limit),
            "stable_limit_over_t_min": plain_value(self.stable_limit / self.t_min),
            "stable_within_range": self.stable_within_range,
            "sentence": self.sentence(),
        }

    def sentence(self) -> str:
        """The finding in words (every number from the results)."""
        how = METHOD_NAMES[self.method] + (
            ", one sample of computation delay" if self.delay else ", held output"
        )
        tol = f"{100 * self.tolerance:g} %"
        ts0 = self.continuous_settling_time
        if not math.isfinite(ts0):
            return (
                f"The continuous link does not settle, so the digital link ({how}) has no "
                "settling time to keep."
            )
        head = (
            f"The digital link ({how}) stays within {tol} of the continuous link's "
            f"settling time ({ts0:.4g} s)"
        )
        tail = self._stability_sentence() + self._zoh_sentence()
        if self.threshold == 0.0:
            return (
                f"The digital link ({how}) leaves {tol} of the continuous link's settling "
                f"time ({ts0:.4g} s) already at the shortest sample time, "
                f"T_s = {_ms(float(self.sample_times[0]))}.{tail}"
            )
        where = f"T_s = {_ms(self.threshold)} = {_of_t_min(self.ratio)}"
        if not self.within_range:
            return f"{head} over the whole range, up to {where}.{tail}"
        # the figures just past the threshold, from the grid point that left the band
        j = int(np.searchsorted(self.sample_times, self.threshold, side="right"))
        j = min(j, self.sample_times.size - 1)
        ts = float(self.settling_time[j])
        if not bool(np.asarray(self.quality.stable)[j]):
            past = f"at T_s = {_ms(float(self.sample_times[j]))} the loop is unstable"
        else:
            past = (
                f"at T_s = {_ms(float(self.sample_times[j]))} it settles in {ts:.4g} s "
                f"({100 * (ts / ts0 - 1):+.1f} %) with {float(self.overshoot_percent[j]):.3g} % "
                f"overshoot (continuous: {self.continuous_overshoot_percent:.3g} %)"
            )
        return f"{head} up to {where}; {past}.{tail}"

    def _stability_sentence(self) -> str:
        """Up to which sample time the sampled loop is stable at all ('' if unknown)."""
        limit = self.stable_limit
        if not math.isfinite(limit):
            return ""
        if limit == 0.0:
            return " Its sampled loop is not stable even at the shortest sample time scanned."
        where = f"T_s = {_ms(limit)} = {_of_t_min(limit / self.t_min)}"
        if not self.stable_within_range:
            return f" Its sampled loop stays stable over the whole scan, up to {where}."
        return (
            f" Its sampled loop stays stable up to {where} (the largest stable sample "
            "time: beyond it a pole leaves the unit circle)."
        )

    def _zoh_sentence(self) -> str:
        """Why the zero-order-hold-matched link needs T_s well below its inertia."""
        name = None if self.link is None else type(self.link).inertia
        if self.method != "zoh" or self.link is None or name is None:
            return ""
        t_in = float(np.asarray(getattr(self.link, name)).ravel()[0])
        feed = float(np.asarray(self.link.realise().D).ravel()[0])
        if not t_in > 0.0:
            return ""
        return (
            " The zero-order-hold-matched (step-invariant) link holds the error into the "
            f"link: the lag inside it, which cancels most of its feed-through ({feed:.3g}), "
            "sees the error T_s/2 late on average, so its derivative action errs by about "
            f"T_s/(2·{name}) of itself: it is usable only for T_s well below its inertia "
            f"{name} = {_ms(t_in)}."
        )


def _ms(t: float) -> str:
    return f"{t * 1e3:.3g} ms" if t >= 1e-4 else f"{t * 1e6:.3g} µs"


def _of_t_min(ratio: float) -> str:
    return f"T_min/{1 / ratio:.2g}" if ratio < 1.0 else f"{ratio:.2g}·T_min"


def stability_limit(
    drive: DriveParameters,
    link: Link,
    *,
    method: str = "tustin",
    delay: bool = False,
    span: tuple[float, float] = STABILITY_SPAN,
    rtol: float = STABILITY_RTOL,
) -> tuple[float, bool]:
    r"""The largest sample time up to which the sampled loop is stable at every one [s].

    The spectral radius of the loop's transition matrix
    (:func:`ehsd.compute.sampled.sampled_loop`) is scanned along a log-spaced grid over
    ``span`` · T_min (:data:`STABILITY_POINTS` per decade); the first grid point where
    the loop is not stable (a pole at :math:`|z| \ge 1 - ` :data:`MARGINAL
    <ehsd.compute.sampled.MARGINAL>`) and the point before bracket the limit, which is
    refined by bisection in :math:`\ln T_s` to ``rtol``.

    Parameters
    ----------
    drive, link
        One design (a series link).
    method, delay
        As for :func:`ehsd.compute.sampled.sampled_step_quality`.
    span
        The scanned range as multiples of the drive's T_min (lo, hi), 0 < lo < hi.
    rtol
        The bisection's relative precision in T_s.

    Returns
    -------
    limit, within_range
        The limit [s] and whether the loop loses stability inside the scan:
        ``(hi·T_min, False)`` if it is stable over the whole scan, ``(0.0, True)`` if it is
        not stable already at ``lo·T_min`` (the ideal PD by Tustin, or a continuous loop
        that is unstable itself).

    Examples
    --------
    >>> from ehsd import preset, RealPD
    >>> limit, inside = stability_limit(preset("paper"), RealPD(k=6, T=0.04, T_in=1.17e-4))
    >>> round(limit * 1e3, 1), inside
    (18.6, True)
    """
    method = check_discretisation(method)
    lo, hi = span
    if not (0.0 < lo < hi and math.isfinite(hi)):
        raise ParameterError("span", span, "(lo, hi) with 0 < lo < hi, multiples of T_min")
    if np.broadcast_shapes(drive.shape, link.shape) not in ((), (1,)):
        raise ParameterError("design", "a batch", "a single design")
    t_min = float(np.min(link.drive_for(drive).T_min))
    decades = math.log10(hi / lo)
    grid = np.geomspace(lo * t_min, hi * t_min, max(2, math.ceil(decades * STABILITY_POINTS) + 1))
    opts: dict[str, Any] = {"method": method, "delay": bool(delay)}
    stable = sampled_loop(drive, link, sample_time=grid, **opts).stable

    def inside(x: float) -> bool:
        return bool(sampled_loop(drive, link, sample_time=x, **opts).stable[0])

    return first_exit(grid, stable, inside, rtol=rtol)


def sampling_study(
    drive: DriveParameters,
    link: Link,
    sample_times: ArrayLike,
    *,
    method: str = "tustin",
    delay: bool = False,
    step: float = 27.0,
    band: float = 0.02,
    reversal_tol: ReversalTol = REVERSAL_TOL,
    tolerance: float = 0.05,
) -> SamplingStudy:
    """Settling time and overshoot of one digital design against its sample time.

    Parameters
    ----------
    drive, link
        One design (a series link).
    sample_times
        The grid of sample times [s], > 0 (sorted here; at least 2).
    method, delay
        As for :func:`ehsd.compute.sampled.sampled_step_quality`.
    step, band, reversal_tol
        As for :func:`ehsd.step_quality`.
    tolerance
        Allowed relative change of the settling time, in (0, 1) (0.05 = 5 %).

    Returns
    -------
    SamplingStudy
        The figures on the grid, the continuous link's, the largest sample time
        within the tolerance (bisection in log T_s between the grid points around the
        first exit, to a relative width of :data:`ehsd.design.threshold.BISECTION_RTOL`),
        and the largest stable one (:func:`stability_limit`, its scan reaching at least
        :data:`STABILITY_SPAN` · T_min).

    Examples
    --------
    >>> import numpy as np
    >>> from ehsd import preset, RealPD
    >>> s = sampling_study(preset("paper"), RealPD(k=6, T=0.04, T_in=1.17e-4),
    ...                    np.geomspace(1e-5, 2e-3, 8))
    >>> round(s.threshold * 1e3, 2), round(s.ratio, 2)
    (0.42, 0.36)
    """
    method = check_discretisation(method)
    ts = np.unique(check_sample_time(sample_times).ravel())
    if ts.size < 2:
        raise ParameterError("sample_times", ts.tolist(), "at least 2 distinct sample times")
    if not (isinstance(tolerance, (int, float)) and 0.0 < tolerance < 1.0):
        raise ParameterError("tolerance", tolerance, "a fraction in (0, 1), e.g. 0.05")
    shape = np.broadcast_shapes(drive.shape, link.shape)
    if shape not in ((), (1,)):
        raise ParameterError("design", f"a batch of shape {shape}", "a single design")
    opts: dict[str, Any] = {"step": step, "band": band, "reversal_tol": reversal_tol}
    sampled: dict[str, Any] = {"method": method, "delay": bool(delay), **opts}
    ref = step_quality(drive, link, **opts)
    q = sampled_step_quality(drive, link, sample_time=ts, **sampled)
    t_min = float(np.min(link.drive_for(drive).T_min))
    ts0 = float(np.asarray(ref.settling_time).ravel()[0])

    def within(s: StepQuality) -> np.ndarray:
        st = np.asarray(s.settling_time).ravel()
        with np.errstate(invalid="ignore"):
            ok: np.ndarray = np.asarray(s.stable).ravel() & (np.abs(st / ts0 - 1.0) < tolerance)
        return ok

    span = (
        min(STABILITY_SPAN[0], float(ts[0]) / t_min),
        max(STABILITY_SPAN[1], float(ts[-1]) / t_min),
    )
    limit, limit_inside = stability_limit(drive, link, method=method, delay=bool(delay), span=span)

    def study(threshold: float, inside: bool) -> SamplingStudy:
        return SamplingStudy(
            ts,
            _flat(q, ts.size),
            _flat(ref, 1),
            threshold,
            inside,
            t_min,
            float(tolerance),
            method,
            bool(delay),
            link,
            limit,
            limit_inside,
        )

    if not math.isfinite(ts0):
        return study(0.0, False)

    def inside(x: float) -> bool:
        return bool(within(sampled_step_quality(drive, link, sample_time=x, **sampled))[0])

    return study(*first_exit(ts, within(q), inside))


def _flat(q: StepQuality, size: int) -> StepQuality:
    """``q`` with its arrays reshaped to ``(size,)``, or to ``()`` for one design."""
    shape = (size,) if size > 1 else ()
    changes: dict[str, Any] = {
        f.name: np.asarray(getattr(q, f.name)).reshape(shape)
        for f in dataclasses.fields(q)
        if isinstance(getattr(q, f.name), np.ndarray)
    }
    return dataclasses.replace(q, **changes)
