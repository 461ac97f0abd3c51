"""Parameter studies: the step quality over the grid of all combinations of axes.

Each axis is one parameter of the correcting link (or of the drive).  :func:`sweep`
evaluates the grid as one batch by :func:`ehsd.step_quality` (compiled, chunked,
parallel) and returns every figure; :func:`sweep_chunks` yields the same figures a chunk
of designs at a time (the grid in C order), so that a caller writing them out holds one
chunk, not the grid: memory bounded whatever the grid's size.

:func:`sweep_parts` runs the chunks on a :class:`~ehsd.compute.cluster.Runner` (in this
process, or on the workers of a Dask cluster) and gives, in the grid's order, what a
caller's ``reduce`` makes of each chunk where it was computed (its CSV rows, the few
figures a map draws), so that only that travels back.  A design's figures depend on the
design alone, never on the chunk it falls in, so the parts are the same however the grid
is cut.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from ehsd.compute.cluster import InProcess, Runner, chunk_size
from ehsd.compute.quality import (
    CHARACTERS,
    METRICS,
    REVERSAL_TOL,
    ReversalTol,
    StepQuality,
    step_quality,
    tolerance_setting,
)
from ehsd.errors import ParameterError
from ehsd.model.links import LINK_TYPES, Link, make_link
from ehsd.model.parameters import DRIVE_UNITS, DriveParameters
from ehsd.model.records import FloatArray

__all__ = [
    "GridFigures",
    "GridPart",
    "SweepChunk",
    "SweepResult",
    "sweep",
    "sweep_chunks",
    "sweep_parts",
]

R = TypeVar("R")

#: Largest grid accepted in one call (the result arrays, not the work, bound memory).
MAX_POINTS = 50_000_000

#: Designs per chunk of :func:`sweep_chunks`: one compiled call of the step figures
#: (:data:`ehsd.compute.simulation.CHUNK`); a chunk's figures and its CSV rows take a few MB.
SWEEP_CHUNK = 8192

#: Memory a design of a chunk takes where the chunk is computed [bytes]: its figures
#: (~130 B), the kernel's workspace and its CSV row while it is formatted (the strings of
#: its cells); sizes the chunks of :func:`sweep_parts` on a cluster.
DESIGN_BYTES = 2048


@dataclass(frozen=True, eq=False)
class SweepResult:
    """Quality figures over a grid: ``quality`` arrays have shape ``(len(ax) for ax in axes)``.

    Attributes
    ----------
    axes
        Parameter name → grid values (SI), in grid-dimension order.
    link_type
        Config name of the swept link.
    fixed
        Link parameters held fixed (SI).
    quality
        The figures of every grid point.
    """

    axes: dict[str, FloatArray]
    link_type: str
    fixed: dict[str, float]
    quality: StepQuality

    def to_dict(self) -> dict[str, Any]:
        """``{"axes": {...}, "metrics": {name: nested lists}}`` with ``null`` for NaN/inf."""
        metrics = {name: self.quality.plain(name) for name in METRICS}
        return {
            "link": {"type": self.link_type, **self.fixed},
            "axes": {k: v.tolist() for k, v in self.axes.items()},
            "band": self.quality.band,
            "reversal_tol": tolerance_setting(self.quality.reversal_tol),
            "step": self.quality.step,
            "metrics": metrics,
        }


def sweep(
    drive: DriveParameters,
    link_type: str,
    axes: Mapping[str, ArrayLike],
    fixed: Mapping[str, float] | None = None,
    *,
    step: float = 27.0,
    band: float = 0.02,
    reversal_tol: ReversalTol = REVERSAL_TOL,
    progress: Callable[[int, int], None] | None = None,
    runner: Runner | None = None,
) -> SweepResult:
    """Step quality at every combination of the ``axes`` values.

    Parameters
    ----------
    drive
        A single drive.
    link_type
        Config name of the link (``"real-pd"``, ...).
    axes
        Parameter name → 1-D values; link parameters, or drive parameters (``"T_c"``).
    fixed
        Values of the link parameters that are not swept (others take their defaults).
    step, band, reversal_tol
        As for :func:`ehsd.step_quality`.
    progress
        Called as ``progress(done, total)`` after each chunk of designs.
    runner
        Where the grid is computed, a chunk of designs at a time (a Dask cluster's
        :class:`~ehsd.compute.cluster.DaskRunner`); the figures are the same bit for bit.
        ``None`` (the default): in this process, as one batch.

    Examples
    --------
    >>> from ehsd import preset
    >>> r = sweep(preset("paper"), "real-pd", {"k": [1, 6], "T": [0.0, 0.04]})
    >>> r.quality.shape, r.quality.character.tolist()
    ((2, 2), [['monotonic', 'oscillatory'], ['oscillatory', 'oscillatory']])
    """
    grid = _Grid.of(drive, link_type, axes, fixed)
    if runner is None:
        q = step_quality(
            grid.drive,
            grid.link,
            step=step,
            band=band,
            reversal_tol=reversal_tol,
            progress=progress,
        )
    else:
        settings = _Settings(step, band, reversal_tol)
        parts = _parts(grid, settings, _quality, runner, None, grid.size, progress)
        q = _joined(list(parts), grid.shape)
    return SweepResult(grid.values, link_type, grid.fixed_values(), q)


@dataclass(frozen=True, eq=False)
class SweepChunk:
    """The figures of one chunk of a sweep's grid (designs ``start`` to ``stop - 1`` of the
    grid in C order, the last axis fastest).

    Attributes
    ----------
    start, stop
        Flat indices of the chunk's first design and one past its last.
    values
        Parameter name → the value of each design of the chunk (SI), shape ``(n,)``.
    quality
        The figures of the chunk's designs, shape ``(n,)``.
    """

    start: int
    stop: int
    values: dict[str, FloatArray]
    quality: StepQuality


def sweep_chunks(
    drive: DriveParameters,
    link_type: str,
    axes: Mapping[str, ArrayLike],
    fixed: Mapping[str, float] | None = None,
    *,
    step: float = 27.0,
    band: float = 0.02,
    reversal_tol: ReversalTol = REVERSAL_TOL,
    chunk: int | None = None,
    stop: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Iterator[SweepChunk]:
    """The figures of :func:`sweep`, a chunk of designs at a time.

    The grid's designs are taken in C order (the last axis varies fastest, as the rows of
    ``SweepResult``'s arrays raveled); each chunk is computed when the iterator reaches it,
    so memory holds one chunk.  The figures are those :func:`sweep` gives, design by design.

    Parameters
    ----------
    drive, link_type, axes, fixed, step, band, reversal_tol
        As for :func:`sweep` (checked before the first chunk is computed).
    chunk
        Designs per chunk (>= 1); default :data:`SWEEP_CHUNK`.
    stop
        Compute only the first ``stop`` designs of the grid (``None``: all of them).
    progress
        Called as ``progress(done, total)`` after each compiled batch, ``total`` the
        designs asked for.

    Examples
    --------
    >>> from ehsd import preset
    >>> parts = list(sweep_chunks(preset("paper"), "real-pd", {"k": [1, 6], "T": [0, 0.04]},
    ...                           chunk=3))
    >>> [(c.start, c.stop) for c in parts], parts[1].values
    ([(0, 3), (3, 4)], {'k': array([6.]), 'T': array([0.04])})
    >>> parts[0].quality.character.tolist()
    ['monotonic', 'oscillatory', 'oscillatory']
    """
    chunk = SWEEP_CHUNK if chunk is None else chunk
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise ParameterError("chunk", chunk, "a whole number >= 1")
    grid = _Grid.of(drive, link_type, axes, fixed)
    total = _total(grid, stop)
    return _chunks(grid, total, chunk, _Settings(step, band, reversal_tol), progress)


def _chunks(
    grid: _Grid,
    total: int,
    chunk: int,
    settings: _Settings,
    progress: Callable[[int, int], None] | None,
) -> Iterator[SweepChunk]:
    for start in range(0, total, chunk):
        end = min(start + chunk, total)

        def report(done: int, _: int, offset: int = start) -> None:
            if progress is not None:
                progress(offset + done, total)

        yield grid.chunk(start, end, settings, report)


def sweep_parts(
    drive: DriveParameters,
    link_type: str,
    axes: Mapping[str, ArrayLike],
    fixed: Mapping[str, float] | None = None,
    *,
    reduce: Callable[[SweepChunk], R],
    runner: Runner | None = None,
    step: float = 27.0,
    band: float = 0.02,
    reversal_tol: ReversalTol = REVERSAL_TOL,
    chunk: int | None = None,
    stop: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Iterator[R]:
    """``reduce(part)`` of each chunk of :func:`sweep_chunks`, computed where the chunk is,
    in the grid's order.

    On a Dask cluster each chunk is computed and reduced on a worker, and only what
    ``reduce`` returns (a chunk's CSV rows, the few figures a map keeps) comes back; the
    chunks in flight are bounded (:meth:`ehsd.compute.cluster.Runner.map`), so the
    caller's memory is too.  The results are those of the chunks computed one after the
    other in this process, whatever the cut: a design's figures depend on it alone.

    Parameters
    ----------
    drive, link_type, axes, fixed, step, band, reversal_tol, stop
        As for :func:`sweep_chunks` (checked before the first chunk is computed).
    reduce
        What to keep of a chunk; picklable for a cluster (a module-level function, or a
        :func:`functools.partial` of one) and a function of the chunk alone.
    runner
        Where the chunks run (default: one after the other in this process).
    chunk
        Designs per chunk; default: :data:`SWEEP_CHUNK` in process, on a cluster whole
        multiples of it sized by the workers' memory
        (:func:`ehsd.compute.cluster.chunk_size`).
    progress
        Called as ``progress(done, total)`` when a chunk has been computed (on a cluster
        in the order they finish), ``done`` the designs computed so far.

    Examples
    --------
    >>> from ehsd import preset
    >>> parts = sweep_parts(preset("paper"), "real-pd", {"k": [1, 6], "T": [0, 0.04]},
    ...                     reduce=GridPart.of, chunk=3)
    >>> [(p.start, p.stop, p.codes.tolist()) for p in parts]
    [(0, 3, [0, 2, 2]), (3, 4, [2])]
    """
    if chunk is not None and (isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1):
        raise ParameterError("chunk", chunk, "a whole number >= 1")
    grid = _Grid.of(drive, link_type, axes, fixed)
    settings = _Settings(step, band, reversal_tol)
    return _parts(
        grid, settings, reduce, runner or InProcess(), chunk, _total(grid, stop), progress
    )


def _parts(
    grid: _Grid,
    settings: _Settings,
    reduce: Callable[[SweepChunk], R],
    runner: Runner,
    chunk: int | None,
    total: int,
    progress: Callable[[int, int], None] | None,
) -> Iterator[R]:
    if chunk is None:
        chunk = chunk_size(total, DESIGN_BYTES, runner, block=SWEEP_CHUNK, base=SWEEP_CHUNK)
    spans = [(start, min(start + chunk, total)) for start in range(0, total, chunk)]
    computed = [0]

    def done(i: int) -> None:
        computed[0] += spans[i][1] - spans[i][0]
        if progress is not None:
            progress(computed[0], total)

    work = functools.partial(_part, grid, settings, reduce)
    return runner.map(work, spans, done=done, name="ehsd-sweep")


def _part(
    grid: _Grid, settings: _Settings, reduce: Callable[[SweepChunk], R], span: tuple[int, int]
) -> R:
    """One chunk of the grid computed and reduced: what a worker runs."""
    return reduce(grid.chunk(*span, settings))


def _quality(part: SweepChunk) -> StepQuality:
    return part.quality


def _total(grid: _Grid, stop: int | None) -> int:
    return grid.size if stop is None else max(0, min(int(stop), grid.size))


def _joined(parts: list[StepQuality], shape: tuple[int, ...]) -> StepQuality:
    """The figures of consecutive chunks of a grid (C order) as one batch of ``shape``."""
    first = parts[0]
    names = [
        f.name for f in dataclasses.fields(first) if isinstance(getattr(first, f.name), np.ndarray)
    ]
    arrays: dict[str, Any] = {
        name: np.concatenate([np.asarray(getattr(q, name)).reshape(-1) for q in parts]).reshape(
            shape
        )
        for name in names
    }
    return dataclasses.replace(first, **arrays)


@dataclass(frozen=True)
class _Settings:
    """The settings of a sweep's figures (as for :func:`ehsd.step_quality`)."""

    step: float
    band: float
    reversal_tol: ReversalTol


@dataclass(frozen=True, eq=False)
class GridPart:
    """The figures a map of a sweep keeps of one chunk (:class:`GridFigures`, 18 bytes a
    design): what comes back of a chunk computed on a worker for ``--plot``.

    Attributes
    ----------
    start, stop
        Flat indices of the chunk's first design and one past its last.
    stable, settling_time, overshoot_percent, codes
        As for :class:`GridFigures`, shape ``(stop - start,)``.
    """

    start: int
    stop: int
    stable: np.ndarray
    settling_time: FloatArray
    overshoot_percent: FloatArray
    codes: np.ndarray

    @classmethod
    def of(cls, part: SweepChunk) -> GridPart:
        """The kept figures of a chunk."""
        q = part.quality
        names = np.asarray(q.character)
        codes = np.full(names.shape, CHARACTERS.index("unresolved"), dtype=np.int8)
        for code, name in enumerate(CHARACTERS):
            codes[names == name] = code
        return cls(
            part.start,
            part.stop,
            np.asarray(q.stable, dtype=bool),
            np.asarray(q.settling_time, dtype=np.float64),
            np.asarray(q.overshoot_percent, dtype=np.float64),
            codes,
        )


@dataclass(frozen=True, eq=False)
class GridFigures:
    """The figures a map of a sweep draws, over its whole grid: the character, stability,
    settling time and overshoot (18 bytes a design; the rest of the figures is not kept).

    Filled a chunk at a time (:meth:`fill`) from :func:`sweep_chunks`; it has the
    attributes of :class:`~ehsd.compute.quality.StepQuality` that a map reads.

    Attributes
    ----------
    stable
        Per design (bool), shape of the grid.
    settling_time, overshoot_percent
        [s], [%], shape of the grid.
    codes
        Index of each design's character in :data:`~ehsd.compute.quality.CHARACTERS`.
    """

    stable: np.ndarray
    settling_time: FloatArray
    overshoot_percent: FloatArray
    codes: np.ndarray

    @classmethod
    def empty(cls, shape: tuple[int, ...]) -> GridFigures:
        """Figures of a grid of ``shape``, to be filled (NaN, unstable, unresolved)."""
        return cls(
            np.zeros(shape, dtype=bool),
            np.full(shape, np.nan),
            np.full(shape, np.nan),
            np.full(shape, CHARACTERS.index("unresolved"), dtype=np.int8),
        )

    def fill(self, part: SweepChunk | GridPart) -> None:
        """Take the figures of one chunk (or what a map keeps of it)."""
        kept = part if isinstance(part, GridPart) else GridPart.of(part)
        sl = slice(kept.start, kept.stop)
        self.stable.reshape(-1)[sl] = kept.stable
        self.settling_time.reshape(-1)[sl] = kept.settling_time
        self.overshoot_percent.reshape(-1)[sl] = kept.overshoot_percent
        self.codes.reshape(-1)[sl] = kept.codes

    @property
    def shape(self) -> tuple[int, ...]:
        """The grid's shape."""
        return tuple(self.stable.shape)

    @property
    def character(self) -> np.ndarray:
        """The name of each design's character (object array, shape of the grid)."""
        names: np.ndarray = np.asarray(CHARACTERS, dtype=object)[self.codes]
        return names


@dataclass(frozen=True, eq=False)
class _Grid:
    """A sweep's request, checked: the axes, the fixed parameters, the drive."""

    base: DriveParameters  # the single drive
    drive: DriveParameters  # the whole grid's drive and link (parameters broadcast, not copied)
    link: Link
    link_type: str
    values: dict[str, FloatArray]
    fixed: dict[str, Any]
    shape: tuple[int, ...]

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))

    def chunk(
        self,
        start: int,
        stop: int,
        settings: _Settings,
        progress: Callable[[int, int], None] | None = None,
    ) -> SweepChunk:
        """The figures of designs ``start`` to ``stop - 1`` of the grid (C order)."""
        index = np.unravel_index(np.arange(start, stop), self.shape)
        values = {name: arr[i] for (name, arr), i in zip(self.values.items(), index, strict=True)}
        link_params: dict[str, Any] = dict(self.fixed)
        drive_params: dict[str, Any] = {}
        for name, v in values.items():
            (drive_params if name in DRIVE_UNITS else link_params)[name] = v
        link = make_link(self.link_type, **link_params)
        d = self.base.replace(**drive_params) if drive_params else self.base
        q = step_quality(
            d,
            link,
            step=settings.step,
            band=settings.band,
            reversal_tol=settings.reversal_tol,
            progress=progress,
        )
        return SweepChunk(start, stop, values, q)

    def fixed_values(self) -> dict[str, float]:
        return {k: float(v) for k, v in self.fixed.items()}

    @classmethod
    def of(
        cls,
        drive: DriveParameters,
        link_type: str,
        axes: Mapping[str, ArrayLike],
        fixed: Mapping[str, float] | None,
    ) -> _Grid:
        if link_type not in LINK_TYPES:
            raise ParameterError("link.type", link_type, f"one of {', '.join(LINK_TYPES)}")
        if not axes:
            raise ParameterError("axes", "none", "at least one parameter to sweep")
        fixed = dict(fixed or {})
        values: dict[str, FloatArray] = {}
        for name, v in axes.items():
            arr = np.asarray(v, dtype=np.float64)
            if arr.ndim != 1 or arr.size == 0:
                raise ParameterError(name, f"an array of shape {arr.shape}", "a non-empty 1-D list")
            values[name] = arr
        shape = tuple(a.size for a in values.values())
        if int(np.prod(shape, dtype=np.int64)) > MAX_POINTS:
            raise ParameterError(
                "grid", "×".join(map(str, shape)), f"at most {MAX_POINTS} points in one sweep"
            )
        link_params: dict[str, Any] = dict(fixed)
        drive_params: dict[str, Any] = {}
        nd = len(shape)
        for dim, (name, arr) in enumerate(values.items()):
            grid = arr.reshape([arr.size if j == dim else 1 for j in range(nd)])
            if name in DRIVE_UNITS:
                drive_params[name] = grid
            else:
                link_params[name] = grid
        if drive.shape != ():
            raise ParameterError("drive", f"a batch of shape {drive.shape}", "a single drive")
        link: Link = make_link(link_type, **link_params)
        d = drive.replace(**drive_params) if drive_params else drive
        # an axis that is a no-op would not get its dimension in the figures
        if np.broadcast_shapes(d.shape, link.shape) != shape:
            raise ParameterError("axes", list(values), "parameters that each change the design")
        return cls(drive, d, link, link_type, values, fixed, shape)
