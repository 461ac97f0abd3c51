"""A measured frequency response of the drive, read and fitted by the linear structure.

A frequency-response file is a CSV file like a log (:func:`~ehsd.identification.logs.
read_table`): ``f [Hz], mag [dB], phase [deg]`` and optionally ``coherence``, as a
frequency-response analyser or a valve's test bench writes it.  The magnitude is
20 log₁₀ |Y/U| of the position over the command, re 1 m/V; the phase may be in ``deg``
or ``rad``.  Frequencies must be positive and strictly increasing, coherences in (0, 1].

:func:`fit_frequency` fits the free parameters to it in the natural logarithm of the
magnitude and in the phase (both in nepers and radians, so one unit of each weighs the
same), each point weighted by √(γ²/(1 − γ²)) when the coherence γ² is given (the inverse
of the standard deviation of an H1 estimate's log-magnitude and phase, Bendat & Piersol,
*Random Data*, 4th ed., 2010, sec. 9.2, up to the number of averages, which cancels);
the model is ehsd's closed-loop response :func:`~ehsd.compute.frequency.
closed_loop_response`, its Jacobian a batched forward difference as in
:func:`~ehsd.identification.linear.fit_linear`, whose intervals it shares.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ehsd.compute.frequency import closed_loop_response
from ehsd.identification.linear import interchanged, start_values
from ehsd.identification.logs import LogError, read_table
from ehsd.identification.search import Wald, forward_points, search, wald
from ehsd.model.links import Link
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import FloatArray

__all__ = ["FREQUENCY_COLUMNS", "FrequencyFit", "FrequencyResponse", "fit_frequency", "read_frf"]

#: The columns of a frequency-response file, with their SI units (the magnitude in dB).
FREQUENCY_COLUMNS = {"f": "Hz", "mag": "dB", "phase": "rad", "coherence": ""}
#: The largest coherence used in a weight (a coherence of 1 would weigh infinitely).
_MAX_COHERENCE = 0.9999
_STEP = 1e-6


@dataclass(frozen=True)
class FrequencyResponse:
    """A measured frequency response: ``f`` [Hz], ``H`` = Y/U [m/V] (complex) and the
    coherence (None when the file has none)."""

    path: str
    f: FloatArray
    H: np.ndarray
    coherence: FloatArray | None


def read_frf(path: str | os.PathLike[str]) -> FrequencyResponse:
    """Read a frequency-response file (see the module's description).

    Raises
    ------
    LogError
        For a defect of the table (as :func:`~ehsd.identification.logs.read_log`), frequencies
        not positive or not increasing, or a coherence outside (0, 1].
    """
    table = read_table(path, FREQUENCY_COLUMNS, ("f", "mag", "phase"))
    col = {name: table.data[:, j] for j, name in enumerate(table.names)}
    f = col["f"]
    lines = [k + 1 for k in range(table.head + 1, len(table.lines)) if table.lines[k].strip()]
    lines = [n for n in lines if not table.lines[n - 1].lstrip().startswith("#")]

    def refuse(bad: np.ndarray, what: str, expected: str, values: FloatArray) -> None:
        """The one-line error of the first bad row, if any."""
        rows = np.flatnonzero(bad)
        if rows.size:
            k = int(rows[0])
            message = f"{what.format(values[k])}: expected {expected}"
            raise LogError(table.path, f"line {lines[k]}", message)

    increasing = np.concatenate([[True], np.diff(f) > 0])
    refuse((f <= 0) | ~increasing, "f = {:.6g} Hz", "positive frequencies, strictly increasing", f)
    coherence = col.get("coherence")
    if coherence is not None:
        out = (coherence <= 0) | (coherence > 1)
        refuse(out, "coherence {:.6g}", "a value in (0, 1]", coherence)
    H = 10.0 ** (col["mag"] / 20.0) * np.exp(1j * col["phase"])
    return FrequencyResponse(str(table.path), f, H, coherence)


@dataclass(frozen=True)
class FrequencyFit:
    """The result of :func:`fit_frequency`: the estimates with their Wald intervals
    (:class:`~ehsd.identification.search.Wald`), the drive with them put in, and the fit of the
    complex response [%] (100 (1 − ‖H − Ĥ‖/‖H − H̄‖))."""

    names: tuple[str, ...]
    wald: Wald
    drive: DriveParameters
    fit_percent: float
    relabelled: bool
    starts: int
    agreeing: int
    nfev: int


def fit_frequency(
    drive: DriveParameters,
    link: Link,
    measured: FrequencyResponse,
    free: tuple[str, ...],
    *,
    bounds: float = 10.0,
    starts: int = 4,
) -> FrequencyFit:
    """Fit the free parameters of ``drive`` to a measured frequency response, the link
    that was in the loop held (see the module's description).

    Raises
    ------
    ParameterError
        For an unknown or repeated free parameter, or a drive that is a batch.
    """
    start = start_values(drive, free)
    omega = 2.0 * math.pi * measured.f
    if measured.coherence is None:
        weight = np.ones(omega.size)
    else:
        g = np.minimum(measured.coherence, _MAX_COHERENCE)
        weight = np.sqrt(g / (1.0 - g))
    log_mag = np.log(np.abs(measured.H))
    phase = np.angle(measured.H)

    def residuals(theta: FloatArray) -> FloatArray:
        """Rows: the weighted residuals of the designs whose log-parameters are theta's."""
        batch = drive.replace(**{name: np.exp(theta[:, j]) for j, name in enumerate(free)})
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            W = np.asarray(closed_loop_response(batch, link, omega)).reshape(theta.shape[0], -1)
            d_phase = np.angle(W * np.exp(-1j * phase))  # wrapped into (−π, π]
            magnitude = np.log(np.abs(W)) - log_mag
        return np.concatenate([weight * magnitude, weight * d_phase], axis=1)

    def jacobian(x: FloatArray) -> FloatArray:
        r = residuals(forward_points(x, _STEP))
        return np.asarray(((r[1:] - r[0]) / _STEP).T)

    box = (np.log(start / bounds), np.log(start * bounds))
    found = search(
        residuals, np.log(start), box, jacobian=jacobian, starts=starts,
        equivalent=interchanged(free),
    )  # fmt: skip
    w = wald(found.result, free)
    fitted = drive.replace(**{name: float(v) for name, v in zip(free, w.values, strict=True)})
    H_hat = np.asarray(closed_loop_response(fitted, link, omega)).ravel()
    H = measured.H
    fit = 100.0 * (1.0 - np.linalg.norm(H - H_hat) / np.linalg.norm(H - H.mean()))
    return FrequencyFit(
        free, w, fitted, float(fit), found.relabelled, found.starts, found.agreeing, found.nfev
    )
