"""Robustness of a design to the tolerances of the drive's parameters.

A drive is built from parts whose parameters scatter: the hydromechanical time constant,
the damping, the amplifier's gain.  :class:`Tolerances` states the scatter of each
parameter (relative, uniform or normal); :func:`sample_drives` draws Monte Carlo drives
from it (reproducibly); :func:`check_robust` gives the distribution of every figure of a
design over those drives — in chunks: the drives are drawn a chunk at a time (the same
draws as :func:`sample_drives`), the figures of the stable ones wait on disk, and the
percentiles are taken one figure at a time, so a check adds about 16 bytes a sample of
memory (one figure's values and numpy's sort of them) whatever the number of figures.
On a Dask cluster (``runner=``) the chunks are drawn, simulated and reduced on the
workers and the client holds only counts (:mod:`ehsd.design._robust_cluster`); the
result is the same bit for bit.
"""

from __future__ import annotations

import contextlib
import math
import tempfile
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import IO, Any

import numpy as np

from ehsd.compute.cluster import Runner, chunk_size
from ehsd.compute.frequency import margins
from ehsd.compute.metrics import LIMITS, in_view
from ehsd.compute.quality import REVERSAL_TOL, ReversalTol, StepQuality, plain_value, step_quality
from ehsd.design.constraints import Constraints, link_figures
from ehsd.errors import ParameterError
from ehsd.model.links import Link
from ehsd.model.parameters import DRIVE_UNITS, DriveParameters

__all__ = ["PERCENTILES", "RobustCheck", "Tolerances", "check_robust", "sample_drives"]

#: Percentiles reported by :func:`check_robust`.
PERCENTILES = (0.0, 1.0, 5.0, 25.0, 50.0, 75.0, 95.0, 99.0, 100.0)

#: Figures summarised by :func:`check_robust` (the step figures of the ``robust`` view).
_FIGURES = tuple(m.name for m in in_view("robust", "step"))

#: The frequency-domain figures that can be constrained: summarised when one of them is.
_MARGINS = tuple(m.name for m in LIMITS.values() if m.source == "frequency")

#: Samples per call of the core: bounds the memory of a check (a chunk's figures and the
#: kernel's workspace, about 2 kB a sample).
_CHUNK = 8192

#: Drives per block of the random draw (each block's values come from generators of its
#: own: :func:`_stream`); fixed, so that a seed gives the same drives on any machine and
#: whatever the chunks a check is split into.
BLOCK = 8192


@dataclass(frozen=True)
class Tolerances:
    """Relative scatter of drive parameters, e.g. ``{"T_c": 0.2, "zeta_c": 0.3}`` (±20 %,
    ±30 %).

    Parameters
    ----------
    relative
        Parameter name → half-width of the relative scatter (0.2 = ±20 %), < 1.
    distribution
        ``"uniform"`` (on ±width) or ``"normal"`` (width = 3 σ, truncated at ±width so no
        sample leaves the stated tolerance).
    """

    relative: dict[str, float]
    distribution: str = "uniform"

    def __post_init__(self) -> None:
        for name, width in self.relative.items():
            if name not in DRIVE_UNITS:
                raise ParameterError(
                    f"tolerances.{name}", width, f"a drive parameter ({', '.join(DRIVE_UNITS)})"
                )
            if not (isinstance(width, (int, float)) and math.isfinite(width) and 0 <= width < 1):
                raise ParameterError(
                    f"tolerances.{name}", width, "a fraction in [0, 1), e.g. ±20 %"
                )
        if self.distribution not in ("uniform", "normal"):
            raise ParameterError("tolerances.distribution", self.distribution, "uniform or normal")


def sample_drives(
    drive: DriveParameters, tolerances: Tolerances, samples: int, *, seed: int = 0
) -> DriveParameters:
    """``samples`` drives scattered around ``drive`` within the tolerances (a batch).

    Parameters
    ----------
    drive
        The nominal drive (single).
    tolerances
        The scatter of each parameter.
    samples
        Number of drives.
    seed
        Seed of the draw (the same seed gives the same drives on any machine; a smaller
        draw is the start of a larger one; a parameter's values do not depend on which
        other parameters are toleranced).  The drives are drawn in blocks of
        :data:`BLOCK`, each parameter's values of a block from a generator of its own
        seeded by ``(seed, crc32 of the name, block number)``
        (:class:`numpy.random.SeedSequence`), so that a chunk of a check draws its own
        drives wherever it runs.

    Examples
    --------
    >>> from ehsd import preset
    >>> d = sample_drives(preset("paper"), Tolerances({"T_c": 0.2}), 1000, seed=1)
    >>> bool(abs(d.T_c / 2.62e-3 - 1).max() <= 0.2)
    True
    """
    _check_draw(drive, samples)
    (part,) = _drive_chunks(drive, tolerances, samples, seed, samples)
    return part


def _check_draw(drive: DriveParameters, samples: int) -> None:
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ParameterError("samples", samples, "a whole number >= 1")
    if drive.shape != ():
        raise ParameterError("drive", f"a batch of shape {drive.shape}", "a single drive")


def _drive_chunks(
    drive: DriveParameters, tolerances: Tolerances, samples: int, seed: int, chunk: int
) -> Iterator[DriveParameters]:
    """The drives of :func:`sample_drives` ``chunk`` at a time, drawn as they are needed."""
    for start in range(0, samples, chunk):
        yield _drives_between(drive, tolerances, seed, start, min(start + chunk, samples))


def _stream(seed: int, name: str, block: int) -> np.random.Generator:
    """The generator of parameter ``name``'s values in block ``block`` of the draw.

    A block of :data:`BLOCK` drives takes each parameter's values from a generator of its
    own, seeded by the seed, the parameter's name and the block's number
    (:class:`numpy.random.SeedSequence`'s spawn key): so any range of drives is drawn
    without the ones before it (a chunk on a cluster's worker draws its own drives), a
    parameter's values do not depend on which others are toleranced, and a smaller
    draw is the start of a larger one.
    """
    key = (zlib.crc32(name.encode()), block)
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=key)))


def _drives_between(
    drive: DriveParameters, tolerances: Tolerances, seed: int, start: int, stop: int
) -> DriveParameters:
    """Drives ``start`` to ``stop - 1`` of the draw (a batch)."""
    uniform = tolerances.distribution == "uniform"
    changes: dict[str, Any] = {}
    for name in sorted(tolerances.relative):
        parts = []
        for block in range(start // BLOCK, (stop - 1) // BLOCK + 1):
            first = block * BLOCK
            rng = _stream(seed, name, block)
            n = min(stop, first + BLOCK) - first  # the block's values up to `stop`
            if uniform:
                u = rng.uniform(-1.0, 1.0, n)
            else:
                u = np.clip(rng.normal(0.0, 1.0 / 3.0, n), -1.0, 1.0)
            parts.append(u[max(start - first, 0) :])
        u = parts[0] if len(parts) == 1 else np.concatenate(parts)
        changes[name] = float(getattr(drive, name)) * (1.0 + tolerances.relative[name] * u)
    if not changes:
        return drive
    try:
        return drive.replace(**changes)
    except ParameterError as exc:  # the scatter leaves the parameter's physical range
        where = f"a drive within the tolerance of {exc.key}: {exc.key}"
        raise ParameterError(where, exc.value, f"{exc.expected}; narrow the tolerance") from None


@dataclass(frozen=True, eq=False)
class RobustCheck:
    """Distribution of a design's figures over Monte Carlo drives.

    Attributes
    ----------
    samples
        Number of drives.
    stable_fraction
        Fraction of the drives with a stable loop.
    percentiles
        Figure name → values at :data:`PERCENTILES` over the stable drives.
    violations
        Constraint name → fraction of drives that violate it (unstable drives count as
        violating every constraint).
    histograms
        Figure name → ``(counts, bin_edges)`` over the stable drives.
    """

    samples: int
    stable_fraction: float
    percentiles: dict[str, list[float]]
    violations: dict[str, float]
    histograms: dict[str, tuple[np.ndarray, np.ndarray]]

    def to_dict(self) -> dict[str, Any]:
        """JSON form (``null`` for undefined values)."""
        return {
            "samples": self.samples,
            "stable_fraction": self.stable_fraction,
            "percentile_levels": list(PERCENTILES),
            "percentiles": {k: plain_value(np.asarray(v)) for k, v in self.percentiles.items()},
            "violations": self.violations,
        }


def check_robust(
    drive: DriveParameters,
    link: Link,
    tolerances: Tolerances,
    *,
    samples: int = 10_000,
    seed: int = 0,
    constraints: Constraints | None = None,
    step: float = 27.0,
    band: float = 0.02,
    reversal_tol: ReversalTol = REVERSAL_TOL,
    bins: int = 40,
    progress: Callable[[int, int], None] | None = None,
    runner: Runner | None = None,
) -> RobustCheck:
    """Distribution of every figure of ``link`` over ``samples`` drives within tolerance.

    Parameters
    ----------
    drive
        The nominal drive.
    link
        The design to check (single).
    tolerances
        The scatter of the drive's parameters.
    samples, seed
        Monte Carlo drives and the seed of their draw.
    constraints
        The constraints whose violation is counted (default: no overshoot, no reversal);
        with a margin constrained, the margins' percentiles are reported too
        (``phase_margin_deg``, ``gain_margin_db``; about 20 times the cost of the step
        figures).
    step, band, reversal_tol
        As for :func:`ehsd.step_quality`.
    bins
        Bins of the histograms.
    progress
        Called as ``progress(done, total)`` after each chunk of samples.
    runner
        Where the chunks run (:func:`ehsd.compute.cluster.runner`): in this process by
        default, or on a Dask cluster — each chunk of drives drawn, simulated and reduced
        (counts, histogram counts, the values near each percentile) on the workers, with
        the same result bit for bit.

    Examples
    --------
    >>> from ehsd import preset, RealPD
    >>> r = check_robust(preset("paper"), RealPD(k=6, T=0.04), Tolerances({"T_c": 0.2}),
    ...                  samples=200)
    >>> r.stable_fraction, r.violations["max_overshoot"] > 0.9
    (1.0, True)
    """
    if link.shape != ():
        raise ParameterError("link", f"a batch of shape {link.shape}", "a single design")
    _check_draw(drive, samples)
    cons = constraints or Constraints()
    names = (*_FIGURES, *(_MARGINS if cons.needs_margins else ()))
    job = _Job(drive, link, tolerances, seed, samples, cons, step, band, reversal_tol, names)
    if runner is None or runner.in_process:
        stable_count, violating, pct, hist = _reduce_here(job, bins, progress)
    else:
        from ehsd.design._robust_cluster import reduce_on_cluster

        size = chunk_size(samples, _SAMPLE_BYTES + 8 * len(names), runner, block=BLOCK)
        stable_count, violating, pct, hist = reduce_on_cluster(
            runner, job, size, bins, PERCENTILES, progress
        )
    # the fractions as the mean of a boolean array gives them (the count over the size)
    stable = stable_count / samples
    return RobustCheck(
        samples=samples,
        stable_fraction=float(stable),
        percentiles=pct,
        violations={
            "unstable": float(1.0 - stable),
            **{k: float(c / samples) for k, c in violating.items()},
        },
        histograms=hist,
    )


#: Memory of a sample in a chunk of the check [bytes]: its drive, the kernel's workspace
#: and its figures (the sizes of :func:`ehsd.compute.cluster.chunk_size`).
_SAMPLE_BYTES = 2048


@dataclass(frozen=True)
class _Job:
    """What every chunk of a check needs (sent to each worker with its chunk)."""

    drive: DriveParameters
    link: Link
    tolerances: Tolerances
    seed: int
    samples: int
    constraints: Constraints
    step: float
    band: float
    reversal_tol: ReversalTol
    names: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class _ChunkFigures:
    """One chunk's share of a check: its counts, and each figure's finite values over
    its stable drives, in the order of the drives."""

    size: int
    stable: int
    violating: dict[str, int]
    values: dict[str, np.ndarray]


def _chunk_figures(job: _Job, start: int, stop: int) -> _ChunkFigures:
    """The figures of drives ``start`` to ``stop - 1`` of ``job``'s draw."""
    part = _drives_between(job.drive, job.tolerances, job.seed, start, stop)
    shape = (stop - start,)
    q: StepQuality = step_quality(
        part, job.link, step=job.step, band=job.band, reversal_tol=job.reversal_tol
    )
    stable = int(np.count_nonzero(np.broadcast_to(np.asarray(q.stable), shape)))
    # an unresolved design (stable, figures not computed) counts as violating
    st = np.broadcast_to(np.asarray(q.stable) & np.asarray(q.settled), shape)
    figures: dict[str, np.ndarray] = dict(link_figures(job.link, shape))
    if job.constraints.needs_margins:
        m = margins(part, job.link)
        figures.update(
            {n: np.broadcast_to(np.asarray(getattr(m, n), float), shape) for n in _MARGINS}
        )
    values = {}
    for name in job.names:
        v = figures[name] if name in figures else q.metric(name)
        v = np.broadcast_to(np.asarray(v, float), shape)[st]
        # + 0.0: a -0.0 is a 0.0 (the order of the two would be the sort's choice)
        values[name] = v[np.isfinite(v)] + 0.0
    violating = {}
    with np.errstate(invalid="ignore"):
        for key, short in job.constraints.shortfalls(q, figures).items():
            # a figure that could not be computed (nan) counts as violating
            bad = ~st | ~(np.broadcast_to(short, shape) <= 0)
            violating[key] = int(np.count_nonzero(bad))
    return _ChunkFigures(stop - start, stable, violating, values)


def _reduce_here(
    job: _Job, bins: int, progress: Callable[[int, int], None] | None
) -> tuple[int, dict[str, int], dict[str, list[float]], dict[str, tuple[np.ndarray, np.ndarray]]]:
    """The check in this process: chunk by chunk, each figure's values waiting on disk."""
    stable_count = 0
    violating = dict.fromkeys(job.constraints.limits(), 0)
    with contextlib.ExitStack() as stack:
        # each figure's finite values over the stable drives, in order, on disk
        files = {n: stack.enter_context(tempfile.TemporaryFile()) for n in job.names}
        for start in range(0, job.samples, _CHUNK):
            stop = min(start + _CHUNK, job.samples)
            chunk = _chunk_figures(job, start, stop)
            stable_count += chunk.stable
            for key, count in chunk.violating.items():
                violating[key] += count
            for name, v in chunk.values.items():
                v.tofile(files[name])
            del chunk
            if progress is not None:
                progress(stop, job.samples)
        pct: dict[str, list[float]] = {}
        hist: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for name in job.names:
            v = _read_all(files[name])
            if v.size:
                pct[name] = [float(x) for x in np.percentile(v, PERCENTILES)]
                hist[name] = np.histogram(v, bins=bins)
            else:
                pct[name] = [math.nan] * len(PERCENTILES)
            del v
    return stable_count, violating, pct, hist


def _read_all(file: IO[bytes]) -> np.ndarray:
    """The float64 values written to ``file``, in order."""
    file.flush()
    file.seek(0)
    return np.fromfile(file, dtype=np.float64)
