"""How much a request may ask: every size a user chooses is checked before any work.

A command's peak memory stays under :data:`MEMORY_BUDGET` whatever its size: a grid, a
number of Monte Carlo drives or a study's map that would not fit is refused up front with
one line giving the estimated memory and time and how much fits (exit status 2).  The
estimates are the measured peaks of the commands, rounded up.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from ehsd.errors import ConfigError

__all__ = ["MEMORY_BUDGET", "check_samples", "check_study_size", "check_sweep_size"]

#: Peak memory a command may use [bytes]; a request that would need more is refused before
#: any work, with its estimate (:func:`check_sweep_size`, :func:`check_samples`).
MEMORY_BUDGET = 1_000_000_000

# Measured peaks (``ru_maxrss`` of ``ehsd sweep`` / ``ehsd check-robust`` on the paper's
# drive, 2026-12-16): the process itself takes about 0.22 GB; the step figures of a grid
# 0.5 kB per design, 1.6 kB with its table written as CSV or JSON; a Monte Carlo drive of
# check-robust 0.15 kB.  The estimates below round these up.  Since then the CSV of a
# sweep and check-robust run chunk by chunk: 10⁶ designs of a CSV sweep add 20 MB, 10⁶
# drives of check-robust 21 MB (one figure's values and numpy's sort of them at the end).
_BASE_BYTES = 250e6
_FIGURE_BYTES = 600.0
_ROW_BYTES = 2000.0
_SAMPLE_BYTES = 32.0
#: Drives of a robust tuning are scored for a whole population at once (24 members per
#: parameter, up to 3 parameters).
_POPULATION = 72
#: Time per design's step figures on one core [s] (the estimate in the message).
_SECONDS_PER_DESIGN = 35e-6


def _size_error(what: str, count: int, per: float, seconds: float, unit: str) -> ConfigError:
    need = _BASE_BYTES + count * per
    fits = max(0, int((MEMORY_BUDGET - _BASE_BYTES) / per))
    return ConfigError(
        f"{what}: about {need / 1e9:.3g} GB of memory and {_duration(seconds)}; at most "
        f"{fits} {unit} fit in {MEMORY_BUDGET / 1e9:g} GB: split the request"
    )


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.3g} h"


def check_sweep_size(axes: Mapping[str, np.ndarray], flags: Sequence[str], *, rows: bool) -> int:
    """The number of designs of a sweep, or an error before any work when its result
    would not fit in :data:`MEMORY_BUDGET`.

    Parameters
    ----------
    axes
        The values of each swept parameter.
    flags
        The flags that gave them (``--k``, ``--T``), in the same order, for the message.
    rows
        The whole table is written (``--csv``, ``--json``): about three times the memory.

    Raises
    ------
    ConfigError
        ``"--k × --T = 7000 × 7000 = 49000000 designs: about 98 GB of memory and 20 h;
        at most 375000 designs fit in 1 GB: split the request"``.

    Examples
    --------
    >>> check_sweep_size({"k": np.ones(100), "T": np.ones(50)}, ["--k", "--T"], rows=True)
    5000
    """
    sizes = [int(np.size(v)) for v in axes.values()]
    count = math.prod(sizes)
    per = _ROW_BYTES if rows else _FIGURE_BYTES
    if _BASE_BYTES + count * per <= MEMORY_BUDGET:
        return count
    what = (
        f"{' × '.join(flags)} = {' × '.join(map(str, sizes))} = {count} designs"
        if len(sizes) > 1
        else f"{flags[0]}: {count} designs"
    )
    raise _size_error(what, count, per, count * _SECONDS_PER_DESIGN, "designs")


def check_samples(flag: str, samples: int, *, tuning: bool = False, margins: bool = False) -> int:
    """``samples`` Monte Carlo drives, or an error before any work when they would not
    fit in :data:`MEMORY_BUDGET`.

    Parameters
    ----------
    flag
        The flag that gave the number (``--samples``, ``--robust``).
    samples
        The number of drives.
    tuning
        The drives are tuned over (``tune --robust``, ``choose --robust``): a whole
        population of designs is scored on every drive at once.
    margins
        The stability margins are computed too (about 20 times the time).

    Raises
    ------
    ConfigError
        ``"--samples = 100000000: about 3.45 GB of memory and 58 min; at most 23437500
        drives fit in 1 GB: split the request"``.

    Examples
    --------
    >>> check_samples("--samples", 100_000)
    100000
    """
    per = _POPULATION * _FIGURE_BYTES if tuning else _SAMPLE_BYTES
    seconds = samples * _SECONDS_PER_DESIGN * (20 if margins else 1)
    if tuning:
        seconds *= 1000  # generations of the evolution and the polish
    if _BASE_BYTES + samples * per <= MEMORY_BUDGET:
        return samples
    raise _size_error(f"{flag} = {samples}", samples, per, seconds, "drives")


#: Samples of every response curve of the study kept in memory at once (families, the
#: inertia study, the baseline): a few arrays of 8 bytes per sample.
_CURVE_BYTES = 64.0


def check_study_size(map_points: int, curves: int, samples: int, key: str = "study") -> None:
    """The study's map (``map_points`` designs) and response curves (``curves`` of
    ``samples`` samples) within :data:`MEMORY_BUDGET`, or an error naming ``key``.

    Examples
    --------
    >>> check_study_size(200 * 200, 20, 1201)
    """
    need = _BASE_BYTES + map_points * _FIGURE_BYTES + curves * samples * _CURVE_BYTES
    if need <= MEMORY_BUDGET:
        return
    seconds = (map_points + curves) * _SECONDS_PER_DESIGN
    raise ConfigError(
        f"{key}: a map of {map_points} designs and {curves} curves of {samples} samples: "
        f"about {need / 1e9:.3g} GB of memory and {_duration(seconds)}, over the "
        f"{MEMORY_BUDGET / 1e9:g} GB allowed: make map_k, map_T, the families or samples "
        "smaller"
    )
