"""The excitation of an identification test: a signal a controller can play, sized to the
valve, with the intervals it is expected to give.

Three signals (the command u, held between samples):

- ``multisine`` (the default): equal amplitudes on the lines of one period's DFT grid
  within the band, Schroeder's phases φ_k = −π k(k − 1)/K (a low crest factor: M. R.
  Schroeder, "Synthesis of low-peak-factor signals and binary sequences with low
  autocorrelation", IEEE Trans. Inf. Theory 16, 1970), repeated for whole periods so that
  a periodic test has no leakage;
- ``chirp``: a logarithmic sweep over the band (scipy's ``chirp``);
- ``prbs``: a maximum-length binary sequence (scipy's ``max_len_seq``) clocked at
  2.5 × the band's upper frequency (its spectrum is flat within 1 dB up to about
  f_clock/4.4 and falls to zero at f_clock).

Each test starts at rest for :data:`REST` of its length (the drive settled, the command
zero), then plays its signal.

The default band reaches from a tenth of the closed loop's bandwidth (the static gain
and the slow lag) to 1.5 times the drive's fastest corner frequency (the valve's and
the cylinder's second-order factors, the winding's lag), capped at a quarter of the
sample rate.  The amplitude is the largest for which the linear model's valve current
stays within ``MARGIN`` of its limit, its flow within ``MARGIN`` of the largest flow and,
for a physical drive, the piston within a quarter of the stroke from where it starts.

The expected intervals are the Wald intervals a fit of the test would give (the inverse
of the Fisher information JᵀJ/σ² of the position, σ the position sensor's noise, the
offset estimated too): what :func:`~ehsd.identification.linear.fit_linear` reports, to
the noise's scatter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal, stats

from ehsd.compute.frequency import bandwidth
from ehsd.errors import ParameterError
from ehsd.identification.linear import DEFAULT_FREE, response, start_values
from ehsd.identification.search import forward_points
from ehsd.model.links import Link
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import FloatArray
from ehsd.model.scheme import closed_loop

__all__ = ["MARGIN", "REST", "SIGNALS", "ExperimentDesign", "default_band", "design_experiment"]

#: The signals :func:`design_experiment` makes.
SIGNALS = ("multisine", "chirp", "prbs")
#: The share of the test spent at rest before the signal starts.
REST = 0.05
#: The share of the valve's current and flow limits the test may use.
MARGIN = 0.8
_STEP = 1e-6


@dataclass(frozen=True)
class ExperimentDesign:
    """A designed test (:func:`design_experiment`).

    Attributes
    ----------
    kind, band
        The signal and its band [Hz].
    t, u
        The sample times from 0 [s] and the command [V], held between samples.
    amplitude
        The command's peak [V].
    peaks
        The linear model's peak current [A], flow [m³/s] and travel [m] for the test.
    limits
        What bounded the amplitude: the current [A], the flow [m³/s] and the travel [m]
        (inf where there is none), and ``bound``, the one that did.
    names, values, relative
        The free parameters, their configured values and the expected 95 % half-width
        of each, relative to the value.
    noise
        The position noise assumed [m].
    """

    kind: str
    band: tuple[float, float]
    t: FloatArray
    u: FloatArray
    amplitude: float
    peaks: dict[str, float]
    limits: dict[str, float]
    bound: str
    names: tuple[str, ...]
    values: FloatArray
    relative: FloatArray
    noise: float

    def csv(self) -> str:
        """The test as a CSV file a controller can play (``t [s],u [V]``), its design in
        the header's comments."""
        head = [
            f"# ehsd identify --design-experiment: {self.kind}, {self.band[0]:.4g}-"
            f"{self.band[1]:.4g} Hz, peak {self.amplitude:.4g} V (bound by the {self.bound}); "
            "the command is held between samples",
            "# expected 95 % intervals with a position noise of "
            f"{self.noise:.3g} m: "
            + ", ".join(
                f"{n} ±{100 * r:.3g} %" for n, r in zip(self.names, self.relative, strict=True)
            ),
            "t [s],u [V]",
        ]
        rows = [f"{a:.6f},{b:.6g}" for a, b in zip(self.t, self.u, strict=True)]
        return "\n".join(head + rows) + "\n"


def default_band(drive: DriveParameters, link: Link, rate: float) -> tuple[float, float]:
    """The default band [Hz] (see the module's description)."""
    wb = float(np.ravel(bandwidth(drive, link))[0])
    lags = [float(np.ravel(getattr(drive, n))[0]) for n in ("T_cw", "T_2a", "T_c")]
    high = 1.5 / (2 * math.pi * min(lags))
    low = 0.1 * wb / (2 * math.pi) if math.isfinite(wb) else 0.1
    return low, min(high, rate / 4)


def _signal(kind: str, t: FloatArray, band: tuple[float, float], period: int) -> FloatArray:
    """The unit-peak signal (before sizing)."""
    f1, f2 = band
    rate = 1.0 / float(t[1] - t[0])
    if kind == "multisine":
        lines = np.arange(1, period // 2) * rate / period
        k = np.flatnonzero((lines >= f1) & (lines <= f2))
        if k.size == 0:
            raise ParameterError("band", f"{f1:g}-{f2:g} Hz", "a band holding a line of the period")
        K = k.size
        phases = -math.pi * np.arange(1, K + 1) * np.arange(K) / K
        n = np.arange(t.size)
        u = np.sum(np.cos(2 * math.pi * np.outer(n % period, lines[k] / rate) + phases), axis=1)
    elif kind == "chirp":
        u = signal.chirp(t, f0=f1, t1=float(t[-1]), f1=f2, method="logarithmic")
    else:
        clock = 2.5 * f2
        hold = max(1, round(rate / clock))
        bits = math.ceil(math.log2(t.size / hold + 1))
        seq = signal.max_len_seq(max(bits, 4))[0] * 2.0 - 1.0
        u = np.resize(np.repeat(seq, hold), t.size)
    return np.asarray(u / np.max(np.abs(u)), dtype=np.float64)


def _peaks(drive: DriveParameters, link: Link, t: FloatArray, u: FloatArray) -> dict[str, float]:
    """The linear model's peak current, flow and travel for the command (scipy's exact
    ZOH simulation of the closed loop's states: one design, so no batch is needed)."""
    ss = closed_loop(drive, link)
    A, B = ss.A[0], ss.B[0][:, None]
    C = np.zeros((3, ss.order))
    C[0, ss.states.index("i")] = 1.0
    C[1, ss.states.index("q")] = float(np.ravel(drive.F)[0])  # q = Q/F
    C[2, ss.states.index("y")] = 1.0
    h = float(t[1] - t[0])
    discrete = signal.cont2discrete((A, B, C, np.zeros((3, 1))), h, method="zoh")
    _, out, _ = signal.dlsim((*discrete[:4], h), u, t)
    top = np.max(np.abs(out), axis=0)
    return {"current": float(top[0]), "flow": float(top[1]), "travel": float(top[2])}


def design_experiment(
    drive: DriveParameters,
    link: Link,
    *,
    kind: str = "multisine",
    duration: float = 10.0,
    rate: float = 1000.0,
    band: tuple[float, float] | None = None,
    noise: float = 1e-6,
    current_limit: float = 1.0,
    flow_limit: float | None = None,
    travel_limit: float = math.inf,
    free: tuple[str, ...] = DEFAULT_FREE,
    periods: int = 5,
) -> ExperimentDesign:
    """Design a test of ``drive`` in the loop with ``link`` (see the module's description).

    Parameters
    ----------
    drive, link
        The configured (nominal) drive and the link in the loop during the test.
    kind
        One of :data:`SIGNALS`.
    duration, rate
        The test's length [s] and sample rate [Hz].
    band
        The band [Hz] (default :func:`default_band`).
    noise
        The position sensor's noise [m] (standard deviation), for the expected intervals.
    current_limit, flow_limit, travel_limit
        The valve's current limit [A], its largest flow [m³/s] (default k_Qi times the
        current limit) and the largest travel of the piston [m].
    free
        The parameters the test is to determine.
    periods
        The multisine's periods in the test.
    """
    if kind not in SIGNALS:
        raise ParameterError("signal", kind, f"one of {', '.join(SIGNALS)}")
    for key, value in (("duration", duration), ("rate", rate), ("noise", noise)):
        if not (math.isfinite(value) and value > 0):
            raise ParameterError(key, value, "a positive number")
    samples = round(duration * rate)
    if samples < 100:
        raise ParameterError("duration", duration, f"at least {100 / rate:g} s at {rate:g} Hz")
    t = np.arange(samples) / rate
    f1, f2 = default_band(drive, link, rate) if band is None else band
    if not (0 < f1 < f2 <= rate / 2):
        raise ParameterError("band", f"{f1:g}-{f2:g} Hz", f"0 < low < high <= {rate / 2:g} Hz")
    # the test starts at rest (a log's first command is its zero), then the signal
    rest = max(10, round(REST * samples))
    body = _signal(kind, t[: samples - rest], (f1, f2), max((samples - rest) // max(periods, 1), 8))
    unit = np.concatenate([np.zeros(rest), body])
    per_volt = _peaks(drive, link, t, unit)
    flow = current_limit * float(np.ravel(drive.k_Qi)[0]) if flow_limit is None else flow_limit
    limits = {"current": current_limit, "flow": flow, "travel": travel_limit}
    scale = {key: MARGIN * limits[key] / per_volt[key] for key in limits if per_volt[key] > 0}
    bound = min(scale, key=lambda key: scale[key])
    amplitude = scale[bound]
    u = unit * amplitude
    peaks = {key: value * amplitude for key, value in per_volt.items()}
    values, relative = _expected(drive, link, t, u, free, noise)
    return ExperimentDesign(
        kind, (f1, f2), t, u, amplitude, peaks, limits, bound, free, values, relative, noise
    )


def _expected(
    drive: DriveParameters,
    link: Link,
    t: FloatArray,
    u: FloatArray,
    free: tuple[str, ...],
    noise: float,
) -> tuple[FloatArray, FloatArray]:
    """The configured values and the expected relative 95 % half-widths."""
    x = np.log(start_values(drive, free))
    p = len(free)
    points = forward_points(x, _STEP)
    batch = drive.replace(**{n: np.exp(points[:, j]) for j, n in enumerate(free)})
    y = response(batch, link, t, u)
    J = np.concatenate([((y[1:] - y[0]) / _STEP).T, np.ones((t.size, 1))], axis=1)
    information = J.T @ J / noise**2
    covariance = np.linalg.pinv(information)[:p, :p]
    q = float(stats.t.ppf(0.975, t.size - p - 1))
    sd = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    return np.exp(x), np.sinh(q * sd)  # half the interval exp(x ± q·sd) over the value
