r"""Where the linear study holds: the step's amplitude against the physical drive.

The linear model's figures do not depend on the step's height; the physical drive's do,
because the electronic block's current is limited and the spool has a stop.
:func:`amplitude_study` steps the nonlinear drive (:mod:`ehsd.compute.nonlinear`) from
a tiny step (1e-4 of the configured one) to the configured one, for the uncorrected drive
and for the configured link, and finds:

* the link's **linear range of ΔU**: the largest step whose current command stays within
  :math:`\pm I_{max}`, :math:`\Delta U_{lin} = I_{max}/\max_t|i_c(t)/\Delta U|` (for a real PD
  link the command's peak is its derivative kick :math:`k_{eb}(T/T_{in})\Delta U` at
  :math:`t = 0^+`, so :math:`\Delta U_{lin}\approx I_{max}T_{in}/(k_{eb}T)`; an ideal PD has
  none);
* the **largest step for which the linear figures hold** within a tolerance (10 %): the
  nonlinear settling time within 10 % of the linear one, its overshoot not above the
  linear one by more than 10 % of it (or 0.1 percentage point);
* the **speed-up on the physical drive** at each step, and at the configured one.

Pure core: no files, no printing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.compute.quality import plain_value, step_quality
from ehsd.compute.simulation import step_response
from ehsd.errors import ParameterError
from ehsd.model.links import Link, NoLink
from ehsd.model.parameters import DriveParameters
from ehsd.model.physical import PhysicalDrive, operating_point
from ehsd.model.records import FloatArray

if TYPE_CHECKING:
    from ehsd.compute.nonlinear import NonlinearFigures

__all__ = [
    "AMPLITUDE_TOLERANCE",
    "AmplitudeStudy",
    "amplitude_study",
    "linear_range",
    "step_volts",
]

#: How far the physical drive's figures may be from the linear ones for "the linear study
#: holds" [-].
AMPLITUDE_TOLERANCE = 0.10
#: The smallest step of the sweep, as a fraction of the configured one.
SMALLEST = 1e-4


def linear_range(physical: PhysicalDrive, link: Link) -> float:
    """The largest step ΔU [V] whose current command stays within ±I_max: the headroom
    left by the command at rest, I_max - |i_c(0)|, over the linear loop's peak command per
    volt (0 for an ideal derivative, whose command is an
    impulse).  Measured on the physical drive at a tiny step with the limit lifted."""
    from ehsd.compute.nonlinear import nonlinear_step  # its kernels: only when it runs

    real = link.take([0], (1,)).realise()
    if float(real.E[0]) != 0.0:
        return 0.0
    # the command at rest (a load or a leakage held by an open spool) leaves I_max - |i_c0|
    # for the step, whose command changes by ΔU times the loop's peak per volt
    probe = 1e-6
    f, _ = nonlinear_step(physical, link, probe, limit_current=False)
    per_volt = float(f.command_change) / probe
    rest_x = operating_point(physical).x[0]
    headroom = float(physical.I_max) - abs(float(physical.I_N) * float(rest_x))
    if headroom <= 0:
        return 0.0
    return headroom / per_volt if per_volt > 0 else math.inf


@dataclass(frozen=True, eq=False)
class AmplitudeStudy:
    """The configured link on the physical drive, over the step's amplitude.

    Attributes
    ----------
    steps
        Step heights ΔU [V], increasing, from 1e-4 of the configured step to it.
    configured
        The configured step [V].
    linear_baseline, linear_corrected
        Linear settling time [s] and overshoot [%] of the uncorrected drive and of the
        link (they do not depend on ΔU), as ``{"settling_time": .., "overshoot": ..}``.
    baseline, corrected
        Nonlinear figures at each step.
    range_baseline, range_corrected
        Linear range of ΔU [V] (:func:`linear_range`) of the uncorrected drive and of the link.
    holds_baseline, holds_corrected
        The largest step [V] for which the nonlinear figures are within
        :data:`AMPLITUDE_TOLERANCE` of the linear ones (the configured step if all are;
        0 if none).
    speedup
        Nonlinear settling time of the uncorrected drive over the link's, at each step.
    t, y
        The responses at the configured step on a common grid: ``y`` has the rows linear
        uncorrected, linear corrected, nonlinear uncorrected, nonlinear corrected [m].
    tolerance
        The tolerance used [-].
    """

    steps: FloatArray
    configured: float
    linear_baseline: dict[str, float]
    linear_corrected: dict[str, float]
    baseline: NonlinearFigures
    corrected: NonlinearFigures
    range_baseline: float
    range_corrected: float
    holds_baseline: float
    holds_corrected: float
    speedup: FloatArray
    t: FloatArray
    y: FloatArray
    tolerance: float

    @property
    def linear_speedup(self) -> float:
        """The linear study's speed-up (independent of ΔU)."""
        return self.linear_baseline["settling_time"] / self.linear_corrected["settling_time"]

    @property
    def physical_speedup(self) -> float:
        """The speed-up on the physical drive at the configured step."""
        return float(self.speedup[-1])

    def sentence(self) -> str:
        """The finding in one sentence."""
        ts_b = float(self.baseline.settling_time[-1])
        ts_c = float(self.corrected.settling_time[-1])
        lin = self.linear_speedup
        if self.range_corrected == 0.0:
            kick = "the link's ideal derivative saturates the current on any step"
        else:
            kick = (
                "the link keeps the current within I_max only up to "
                f"ΔU = {step_volts(self.range_corrected)}"
            )
        holds = (
            f"the linear figures hold within {100 * self.tolerance:g} % up to "
            f"ΔU = {step_volts(self.holds_corrected)}"
            if self.holds_corrected > 0
            else f"the linear figures do not hold within {100 * self.tolerance:g} % at any step"
        )
        if self.holds_corrected >= self.configured:
            return (
                f"On the physical drive the {lin:.2f}× of the linear study holds at the "
                f"configured {step_volts(self.configured)} step ({holds}; {kick})."
            )
        return (
            f"On the physical drive {kick} and {holds}: at the configured "
            f"{step_volts(self.configured)} step the drive settles in {ts_b:.3g} s without the "
            f"link and {ts_c:.3g} s with it, {self.physical_speedup:.2f}× instead of the linear "
            f"{lin:.2f}×."
        )

    def record(self) -> dict[str, Any]:
        """JSON-ready form (SI units, None for NaN)."""

        def figs(f: NonlinearFigures) -> dict[str, Any]:
            names = (
                "settling_time",
                "overshoot",
                "back_travel",
                "peak_current",
                "peak_command",
                "saturated_time",
                "peak_flow",
                "peak_velocity",
            )
            return {n: plain_value(np.asarray(getattr(f, n))) for n in names}

        return {
            "steps": plain_value(self.steps),
            "configured": self.configured,
            "tolerance": self.tolerance,
            "linear_baseline": {k: plain_value(v) for k, v in self.linear_baseline.items()},
            "linear_corrected": {k: plain_value(v) for k, v in self.linear_corrected.items()},
            "baseline": figs(self.baseline),
            "corrected": figs(self.corrected),
            "linear_range_baseline": plain_value(self.range_baseline),
            "linear_range_corrected": plain_value(self.range_corrected),
            "holds_baseline": self.holds_baseline,
            "holds_corrected": self.holds_corrected,
            "speedup": plain_value(self.speedup),
            "linear_speedup": plain_value(self.linear_speedup),
            "physical_speedup": plain_value(self.physical_speedup),
            "sentence": self.sentence(),
        }


def step_volts(u: float) -> str:
    """A voltage (a step's height) with an SI prefix: ``1.3 mV``, ``27 V``.

    >>> step_volts(1.3e-3), step_volts(27.0)
    ('1.3 mV', '27 V')
    """
    if u == 0 or not math.isfinite(u):
        return f"{u:g} V"
    for scale, prefix in ((1.0, ""), (1e-3, "m"), (1e-6, "µ"), (1e-9, "n")):
        if abs(u) >= scale:
            return f"{u / scale:.3g} {prefix}V"
    return f"{u:.3g} V"


def _holds(f: NonlinearFigures, linear: dict[str, float], tolerance: float) -> np.ndarray:
    ts = np.asarray(f.settling_time, dtype=float)
    os_ = np.asarray(f.overshoot, dtype=float)
    ts_lin, os_lin = linear["settling_time"], linear["overshoot"]
    with np.errstate(invalid="ignore"):
        ok = np.abs(ts / ts_lin - 1.0) <= tolerance
        ok &= os_ - os_lin <= max(tolerance * os_lin, 0.1)
    return np.asarray(ok & np.isfinite(ts))


def _largest_holding(
    physical: PhysicalDrive,
    link: Link,
    steps: FloatArray,
    ok: np.ndarray,
    linear: dict[str, float],
    tolerance: float,
    band: float,
) -> float:
    """The largest step that holds, with all smaller ones: refined between the last grid
    step that holds and the first that does not (bisection in log ΔU)."""
    from ehsd.compute.nonlinear import nonlinear_step

    if ok.all():
        return float(steps[-1])
    first = int(np.argmax(~ok))
    if first == 0:
        return 0.0
    a, b = math.log(steps[first - 1]), math.log(steps[first])
    for _ in range(12):
        mid = 0.5 * (a + b)
        f, _ = nonlinear_step(physical, link, math.exp(mid), band=band)
        if bool(_holds(f, linear, tolerance)[()]):
            a = mid
        else:
            b = mid
    return math.exp(a)


def amplitude_study(
    physical: PhysicalDrive,
    drive: DriveParameters,
    link: Link,
    *,
    step: float = 27.0,
    band: float = 0.02,
    points: int = 17,
    tolerance: float = AMPLITUDE_TOLERANCE,
    samples: int = 2001,
) -> AmplitudeStudy:
    """The uncorrected drive and ``link`` on the physical drive, from a tiny step to ``step``.

    Parameters
    ----------
    physical
        The physical drive (one).
    drive
        Its derived linear model (:func:`ehsd.model.physical.derive`), for the linear
        figures.
    link
        The configured correcting link (one).
    step, band
        The configured step [V] and the settling band [-].
    points
        Steps in the sweep (geometric from ``1e-4·step`` to ``step``).
    tolerance
        How far the figures may be for "the linear study holds" [-].
    samples
        Samples of the responses at the configured step.
    """
    from ehsd.compute.nonlinear import nonlinear_step

    if physical.size != 1 or link.shape != ():
        raise ParameterError("design", "a batch", "a single physical drive and link")
    if points < 2:
        raise ParameterError("points", points, "at least 2 steps")
    sign = 1.0 if step > 0 else -1.0
    steps = sign * np.geomspace(SMALLEST * abs(step), abs(step), points)

    def linear(lk: Link) -> dict[str, float]:
        q = step_quality(drive, lk, step=step, band=band)
        return {
            "settling_time": float(q.settling_time),
            "overshoot": float(q.overshoot_percent),
        }

    lin_b, lin_c = linear(NoLink()), linear(link)
    base, _ = nonlinear_step(physical, NoLink(), steps, band=band)
    corr, _ = nonlinear_step(physical, link, steps, band=band)
    ok_b = _holds(base, lin_b, tolerance)
    ok_c = _holds(corr, lin_c, tolerance)
    holds_b = _largest_holding(physical, NoLink(), steps, ok_b, lin_b, tolerance, band)
    holds_c = _largest_holding(physical, link, steps, ok_c, lin_c, tolerance, band)
    with np.errstate(invalid="ignore", divide="ignore"):
        speedup = np.asarray(base.settling_time) / np.asarray(corr.settling_time)
    # the four responses at the configured step, on one grid
    fb, rb = nonlinear_step(physical, NoLink(), step, band=band, samples=samples)
    span = float(fb.t_end)
    _, rc = nonlinear_step(physical, link, step, band=band, samples=samples, t_end=span)
    assert rb is not None and rc is not None
    t = rb.t
    y = np.stack(
        [
            np.asarray(step_response(drive, NoLink(), step=step, t=t).y).ravel(),
            np.asarray(step_response(drive, link, step=step, t=t).y).ravel(),
            rb.dy[0],
            rc.dy[0],
        ]
    )
    return AmplitudeStudy(
        steps=steps,
        configured=float(step),
        linear_baseline=lin_b,
        linear_corrected=lin_c,
        baseline=base,
        corrected=corr,
        range_baseline=linear_range(physical, NoLink()),
        range_corrected=linear_range(physical, link),
        holds_baseline=holds_b,
        holds_corrected=holds_c,
        speedup=speedup,
        t=t,
        y=y,
        tolerance=tolerance,
    )
