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
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ehsd.compute.quality import REVERSAL_TOL, ReversalTol, StepQuality, plain_value, step_quality
from ehsd.compute.sampled import check_discretisation, check_sample_time, sampled_step_quality
from ehsd.design.threshold import first_exit
from ehsd.errors import ParameterError
from ehsd.model.links import Link
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import FloatArray

__all__ = ["METHOD_NAMES", "Sampling", "SamplingStudy", "sampling_study"]

#: Each discretisation in words.
METHOD_NAMES = {
    "tustin": "Tustin",
    "backward-euler": "backward Euler",
    "zoh": "zero-order-hold matched",
}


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
        if self.threshold == 0.0:
            return (
                f"The digital link ({how}) leaves {tol} of the continuous link's settling "
                f"time ({ts0:.4g} s) already at the shortest sample time, "
                f"T_s = {_ms(float(self.sample_times[0]))}."
            )
        where = f"T_s = {_ms(self.threshold)} = {_of_t_min(self.ratio)}"
        if not self.within_range:
            return f"{head} over the whole range, up to {where}."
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
        return f"{head} up to {where}; {past}."


def _ms(t: float) -> str:
    return f"{t * 1e3:.3g} ms" if t >= 1e-4 else f"{t * 1e6:.3g} µs"


def _of_t_min(ratio: float) -> str:
    return f"T_min/{1 / ratio:.2g}" if ratio < 1.0 else f"{ratio:.2g}·T_min"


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
        The figures on the grid, the continuous link's, and the largest sample time
        within the tolerance (bisection in log T_s between the grid points around the
        first exit, to a relative width of :data:`ehsd.design.threshold.BISECTION_RTOL`).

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
