"""Robustness of a design to the tolerances of the drive's parameters.

A drive is built from parts whose parameters scatter: the hydromechanical time constant,
the damping, the amplifier's gain — or, on the physical drive, the moving mass, the
oil's bulk modulus, the valve's rated flow, the friction.  :class:`Tolerances` states the
scatter of each parameter (relative, uniform or normal); :func:`sample_drives` draws
Monte Carlo drives from it (reproducibly), linear (:class:`~ehsd.DriveParameters`) or
physical (:class:`~ehsd.model.physical.PhysicalDrive`); :func:`check_robust` gives the
distribution of every figure of a design over those drives — the linear model's step
figures, or the nonlinear drive's (:func:`ehsd.compute.nonlinear.nonlinear_step`:
:data:`NONLINEAR_FIGURES`, with the fractions of drives that cavitate or whose
integration fails) — in chunks: the drives are drawn a chunk at a time (the same
draws as :func:`sample_drives`), the figures of the stable ones wait on disk, and the
percentiles are taken one figure at a time, so a check adds about 16 bytes a sample of
memory (one figure's values and numpy's sort of them) whatever the number of figures.
On a Dask cluster (``runner=``) the chunks are drawn, simulated and reduced on the
workers and the client holds only counts (:mod:`ehsd.design.robust_cluster`); the
result is the same bit for bit.
"""

from __future__ import annotations

import contextlib
import math
import sys
import tempfile
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import IO, TYPE_CHECKING, Any, TypeVar

import numpy as np

from ehsd.compute.cluster import Runner, chunk_size
from ehsd.compute.frequency import margins
from ehsd.compute.metrics import LIMITS, in_view
from ehsd.compute.quality import REVERSAL_TOL, ReversalTol, StepQuality, plain_value, step_quality
from ehsd.design.constraints import Constraints, link_figures, nonlinear_shortfall
from ehsd.design.robust_chunks import ChunkFigures, histogram_range
from ehsd.errors import ParameterError
from ehsd.model.links import Link
from ehsd.model.parameters import DRIVE_UNITS, DriveParameters
from ehsd.model.physical import PhysicalDrive

if TYPE_CHECKING:
    from ehsd.compute.nonlinear import LoadForce, NonlinearFigures

__all__ = [
    "NONLINEAR_FIGURES",
    "PERCENTILES",
    "RobustCheck",
    "Shown",
    "Tolerances",
    "check_robust",
    "sample_drives",
]

#: A drive of either model: the linear one or the physical one.
Drive = TypeVar("Drive", DriveParameters, PhysicalDrive)

#: Percentiles reported by :func:`check_robust`.
PERCENTILES = (0.0, 1.0, 5.0, 25.0, 50.0, 75.0, 95.0, 99.0, 100.0)

#: Figures summarised by :func:`check_robust` (the step figures of the ``robust`` view).
_FIGURES = tuple(m.name for m in in_view("robust", "step"))

#: The frequency-domain figures that can be constrained: summarised when one of them is.
_MARGINS = tuple(m.name for m in LIMITS.values() if m.source == "frequency")


@dataclass(frozen=True)
class Shown:
    """How a figure of the nonlinear check is named and shown.

    Attributes
    ----------
    label
        What it is, as a noun phrase (``"back travel"``).
    symbol
        Its symbol in LaTeX, for axis labels.
    unit
        The unit it is shown in (``"µm"``); ``""``: none.
    scale
        The shown value per SI value (``1e6`` for µm): results stay in SI units.
    qualifier
        Said after the label in tables (``{band}``: the settling band in percent).

    Examples
    --------
    >>> b = NONLINEAR_FIGURES["back_travel"]
    >>> b.heading(), b.unit, b.scale * 2e-6
    ('back travel', 'µm', 2.0)
    """

    label: str
    symbol: str
    unit: str
    scale: float = 1.0
    qualifier: str = ""

    def heading(self, band: float = 0.02) -> str:
        """The label with its qualifier, as a table row: ``settling time (±2 %)``."""
        if not self.qualifier:
            return self.label
        return f"{self.label} ({self.qualifier.format(band=f'{100 * band:g}')})"


#: Figures summarised by :func:`check_robust` on the physical drive: fields of
#: :class:`ehsd.compute.nonlinear.NonlinearFigures` (SI values; the overshoot in % of
#: the travel), and how they are shown.
NONLINEAR_FIGURES: dict[str, Shown] = {
    "settling_time": Shown("settling time", "t_s", "s", qualifier="±{band} %"),
    "rise_time": Shown("rise time", "t_r", "s", qualifier="10 → 90 %"),
    "overshoot": Shown("overshoot", r"\sigma", "%"),
    "back_travel": Shown("back travel", r"\Delta y_{back}", "µm", 1e6),
    "peak_current": Shown("peak current", "i_{max}", "A"),
    "peak_command": Shown("peak current asked", "i_{c,max}", "A"),
    "saturated_time": Shown("time beyond I_max", "t_{sat}", "s"),
    "peak_flow": Shown("peak flow", "Q_{max}", "L/min", 6e4),
    "peak_velocity": Shown("peak velocity", "v_{max}", "mm/s", 1e3),
    "p_min": Shown("lowest chamber pressure", "p_{min}", "MPa", 1e-6),
    "p_max": Shown("highest chamber pressure", "p_{max}", "MPa", 1e-6),
}

#: What is counted on the physical drive besides the constraints: a chamber's pressure in
#: the cavitation band, an integration stopped at its step limit (fractions of all drives).
_EVENTS = ("cavitation", "failed")

#: The limits the nonlinear figures measure (the overshoot, the back travel; "no
#: reversal" is the back travel within the reversal tolerance).
_NONLINEAR_LIMITS = ("max_overshoot", "max_reversals", "max_back_travel")

#: Samples per call of the core: bounds the memory of a check (a chunk's figures and the
#: kernel's workspace, about 2 kB a sample).
_CHUNK = 8192

#: Drives per call of the nonlinear core in process at most (a simulated drive costs about
#: a millisecond: the progress is reported this often).
_NONLINEAR_CHUNK = 1024

#: On a cluster the nonlinear check's chunks are whole multiples of this many drives
#: (not of :data:`BLOCK`: a chunk costs about a millisecond a drive, so a check of a few
#: thousand drives is spread over the workers too).
_NONLINEAR_GRAIN = 256

#: Drives per block of the random draw (each block's values come from generators of its
#: own: :func:`_stream`); fixed, so that a seed gives the same drives on any machine and
#: whatever the chunks a check is split into.
BLOCK = 8192


@dataclass(frozen=True)
class Tolerances:
    """Relative scatter of drive parameters, e.g. ``{"T_c": 0.2, "zeta_c": 0.3}`` (±20 %,
    ±30 %), or of the physical drive's, e.g. ``{"m": 0.1, "beta_e": 0.2}``.

    Parameters
    ----------
    relative
        Parameter name → half-width of the relative scatter (0.2 = ±20 %), < 1.  The
        names are fields of :class:`~ehsd.DriveParameters` or of
        :class:`~ehsd.model.physical.PhysicalDrive` (``k_eb``, ``k_fb``, ``T_cw`` and
        ``m`` are both); the drive a check is given must have them all.
    distribution
        ``"uniform"`` (on ±width) or ``"normal"`` (width = 3 σ, truncated at ±width so no
        sample leaves the stated tolerance).
    """

    relative: dict[str, float]
    distribution: str = "uniform"

    def __post_init__(self) -> None:
        for name, width in self.relative.items():
            if name not in DRIVE_UNITS and name not in PhysicalDrive.UNITS:
                raise ParameterError(
                    f"tolerances.{name}",
                    width,
                    f"a drive parameter ({', '.join(DRIVE_UNITS)}) or a physical drive's "
                    f"({', '.join(PhysicalDrive.UNITS)})",
                )
            if not (isinstance(width, (int, float)) and math.isfinite(width) and 0 <= width < 1):
                raise ParameterError(
                    f"tolerances.{name}", width, "a fraction in [0, 1), e.g. ±20 %"
                )
        if self.distribution not in ("uniform", "normal"):
            raise ParameterError("tolerances.distribution", self.distribution, "uniform or normal")

    def check_for(self, drive: DriveParameters | PhysicalDrive) -> None:
        """Refuse a name that is not a parameter of ``drive``'s model.

        Raises
        ------
        ParameterError
            Keyed ``tolerances.<name>``, naming the model the parameter belongs to.

        Examples
        --------
        >>> from ehsd import preset
        >>> Tolerances({"beta_e": 0.2}).check_for(preset("paper"))
        Traceback (most recent call last):
        ...
        ehsd.errors.ParameterError: tolerances.beta_e = 0.2: expected a parameter of the \
linear drive (k_eb, T_cw, k_Qi, T_2a, T_1a, F, T_c, zeta_c, k_fb, m); beta_e is the \
physical drive's: check the design on the physical drive
        """
        physical = isinstance(drive, PhysicalDrive)
        own = PhysicalDrive.UNITS if physical else DRIVE_UNITS
        for name, width in self.relative.items():
            if name in own:
                continue
            if physical:
                expected = (
                    f"a parameter of the physical drive ({', '.join(PhysicalDrive.UNITS)}); "
                    f"{name} is the linear model's, derived from them"
                )
            else:
                expected = (
                    f"a parameter of the linear drive ({', '.join(DRIVE_UNITS)}); {name} is "
                    "the physical drive's: check the design on the physical drive"
                )
            raise ParameterError(f"tolerances.{name}", width, expected)


def sample_drives(drive: Drive, tolerances: Tolerances, samples: int, *, seed: int = 0) -> Drive:
    """``samples`` drives scattered around ``drive`` within the tolerances (a batch).

    Parameters
    ----------
    drive
        The nominal drive (single): linear, or physical.  On a physical drive a static
        friction ``F_s`` drawn below the drawn Coulomb friction ``F_c`` is taken equal to
        it (a drive has ``F_s >= F_c``; the two scatter independently).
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
    >>> from ehsd.model.physical import physical_preset
    >>> p = sample_drives(physical_preset("paper"), Tolerances({"m": 0.1}), 1000, seed=1)
    >>> bool(abs(p.m / 690.031 - 1).max() <= 0.1)
    True
    """
    _check_draw(drive, samples)
    tolerances.check_for(drive)
    (part,) = _drive_chunks(drive, tolerances, samples, seed, samples)
    return part


def _check_draw(drive: DriveParameters | PhysicalDrive, samples: int) -> None:
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ParameterError("samples", samples, "a whole number >= 1")
    if drive.shape != ():
        raise ParameterError("drive", f"a batch of shape {drive.shape}", "a single drive")


def _drive_chunks(
    drive: Drive, tolerances: Tolerances, samples: int, seed: int, chunk: int
) -> Iterator[Drive]:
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
    drive: Drive, tolerances: Tolerances, seed: int, start: int, stop: int
) -> Drive:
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
    if isinstance(drive, PhysicalDrive) and ("F_c" in changes or "F_s" in changes):
        # F_s >= F_c: a static friction drawn below the Coulomb friction drawn is that
        changes["F_s"] = np.maximum(changes.get("F_s", drive.F_s), changes.get("F_c", drive.F_c))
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
        Fraction of the drives whose figures count: with a stable loop (linear model);
        on the physical drive, whose response settled within the simulated span without
        the integrator stopping at its step limit (what a step can tell of stability).
    percentiles
        Figure name → values at :data:`PERCENTILES` over those drives (SI units).
    violations
        Constraint name → fraction of drives that violate it; ``unstable`` (linear) or
        ``unsettled`` (nonlinear): the fraction of the others, which count as violating
        every constraint.
    histograms
        Figure name → ``(counts, bin_edges)`` over the drives that count.
    model
        ``"linear"`` or ``"nonlinear"`` (the physical drive simulated).
    events
        On the physical drive: ``cavitation`` and ``failed``, the fractions of all drives
        on which a chamber's pressure entered the cavitation band and on which the
        integrator stopped at its step limit; empty for the linear model.
    """

    samples: int
    stable_fraction: float
    percentiles: dict[str, list[float]]
    violations: dict[str, float]
    histograms: dict[str, tuple[np.ndarray, np.ndarray]]
    model: str = "linear"
    events: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON form (``null`` for undefined values; ``events`` on the physical drive)."""
        out = {
            "model": self.model,
            "samples": self.samples,
            "stable_fraction": self.stable_fraction,
            "percentile_levels": list(PERCENTILES),
            "percentiles": {k: plain_value(np.asarray(v)) for k, v in self.percentiles.items()},
            "violations": self.violations,
        }
        if self.model == "nonlinear":
            out["events"] = self.events
        return out


def check_robust(
    drive: DriveParameters | PhysicalDrive,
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
    limit_current: bool = True,
    load: LoadForce | None = None,
    t_end: float | None = None,
) -> RobustCheck:
    """Distribution of every figure of ``link`` over ``samples`` drives within tolerance.

    The model follows the drive: a :class:`~ehsd.DriveParameters` is checked on the
    linear model (:func:`ehsd.step_quality`: the figures of the ``robust`` view), a
    :class:`~ehsd.model.physical.PhysicalDrive` on the nonlinear drive
    (:func:`ehsd.compute.nonlinear.nonlinear_step`: the figures of
    :data:`NONLINEAR_FIGURES`, and the fractions that cavitate or fail in
    :attr:`RobustCheck.events`).

    Parameters
    ----------
    drive
        The nominal drive: linear, or physical.
    link
        The design to check (single).
    tolerances
        The scatter of the drive's parameters (names of ``drive``'s model).
    samples, seed
        Monte Carlo drives and the seed of their draw.
    constraints
        The constraints whose violation is counted (default: no overshoot, no reversal);
        with a margin constrained, the margins' percentiles are reported too
        (``phase_margin_deg``, ``gain_margin_db``; about 20 times the cost of the step
        figures).  On the physical drive the constraints are those its figures measure,
        as :func:`ehsd.tune_nonlinear` applies them: the overshoot, "no reversal" (the
        back travel within ``reversal_tol``, ``max_reversals = 0``) and the back travel;
        a drive that does not settle (or fails) violates every one.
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
    limit_current, load, t_end
        The physical drive's simulation (:func:`ehsd.compute.nonlinear.nonlinear_step`):
        the current limit (False: lifted), a change of the load force during the step,
        the simulated span [s] (default: each drive's own, from its slew and its loop).

    Raises
    ------
    ParameterError
        For a batch, a tolerance of a parameter the drive's model does not have, a
        constraint the nonlinear figures do not measure, the physical drive's options
        with a linear drive.

    Examples
    --------
    >>> from ehsd import preset, RealPD
    >>> r = check_robust(preset("paper"), RealPD(k=6, T=0.04), Tolerances({"T_c": 0.2}),
    ...                  samples=200)
    >>> r.stable_fraction, r.violations["max_overshoot"] > 0.9
    (1.0, True)

    On the physical drive (about a millisecond a drive):

    >>> from ehsd.model.physical import physical_preset
    >>> r = check_robust(physical_preset("paper"), RealPD(k=6.95, T=0.0674),
    ...                  Tolerances({"m": 0.1, "b": 0.5}), samples=50)
    >>> r.model, r.stable_fraction, r.events["cavitation"]
    ('nonlinear', 1.0, 0.0)
    """
    if link.shape != ():
        raise ParameterError("link", f"a batch of shape {link.shape}", "a single design")
    _check_draw(drive, samples)
    tolerances.check_for(drive)
    cons = constraints or Constraints()
    nonlinear = isinstance(drive, PhysicalDrive)
    if isinstance(drive, PhysicalDrive):
        _check_nonlinear_limits(cons)
        names: tuple[str, ...] = tuple(NONLINEAR_FIGURES)
        from ehsd.compute.nonlinear import nonlinear_step

        # the nominal drive first: a link the model lacks, a step beyond the stroke, a
        # bad span fail here, not in every chunk
        nonlinear_step(
            drive, link, step, band=band, t_end=t_end, limit_current=limit_current, load=load
        )
    else:
        for key, given in (("limit_current", limit_current), ("load", load), ("t_end", t_end)):
            if given is not (True if key == "limit_current" else None):
                raise ParameterError(
                    key, given, "its default with a linear drive (an option of the physical drive)"
                )
        names = (*_FIGURES, *(_MARGINS if cons.needs_margins else ()))
    job = _Job(
        drive,
        link,
        tolerances,
        seed,
        samples,
        cons,
        step,
        band,
        reversal_tol,
        names,
        limit_current=limit_current,
        load=load,
        t_end=t_end,
    )
    if runner is None or runner.in_process:
        chunk = min(_CHUNK, _NONLINEAR_CHUNK) if nonlinear else _CHUNK
        stable_count, counted, pct, hist = _reduce_here(job, chunk, bins, progress)
    else:
        from ehsd.design.robust_cluster import reduce_on_cluster

        grain = _NONLINEAR_GRAIN if nonlinear else BLOCK
        size = chunk_size(samples, _SAMPLE_BYTES + 8 * len(names), runner, block=grain)
        stable_count, counted, pct, hist = reduce_on_cluster(
            runner, job, size, bins, PERCENTILES, progress
        )
    # the fractions as the mean of a boolean array gives them (the count over the size)
    stable = stable_count / samples
    events = {k: float(counted.pop(k) / samples) for k in job.events}
    return RobustCheck(
        samples=samples,
        stable_fraction=float(stable),
        percentiles=pct,
        violations={
            "unsettled" if nonlinear else "unstable": float(1.0 - stable),
            **{k: float(c / samples) for k, c in counted.items()},
        },
        histograms=hist,
        model="nonlinear" if nonlinear else "linear",
        events=events,
    )


def _check_nonlinear_limits(cons: Constraints) -> None:
    """Refuse a limit the nonlinear figures do not measure."""
    for key, value in cons.limits().items():
        if key == "max_reversals" and value != 0:
            raise ParameterError(
                key,
                value,
                "0 on the physical drive (its back travel is measured, not its reversals: "
                "limit that with max_back_travel)",
            )
        if key not in _NONLINEAR_LIMITS:
            raise ParameterError(
                key,
                value,
                "no limit on the physical drive (its nonlinear figures do not measure it; "
                "the linear check does)",
            )


#: Memory of a sample in a chunk of the check [bytes]: its drive, the kernel's workspace
#: and its figures (the sizes of :func:`ehsd.compute.cluster.chunk_size`).
_SAMPLE_BYTES = 2048


@dataclass(frozen=True)
class _Job:
    """What every chunk of a check needs (sent to each worker with its chunk)."""

    drive: DriveParameters | PhysicalDrive
    link: Link
    tolerances: Tolerances
    seed: int
    samples: int
    constraints: Constraints
    step: float
    band: float
    reversal_tol: ReversalTol
    names: tuple[str, ...]
    limit_current: bool = True
    load: LoadForce | None = None
    t_end: float | None = None

    @property
    def events(self) -> tuple[str, ...]:
        """What is counted besides the constraints (:data:`_EVENTS` on the physical drive)."""
        return _EVENTS if isinstance(self.drive, PhysicalDrive) else ()

    @property
    def counts(self) -> tuple[str, ...]:
        """The keys of :attr:`ChunkFigures.violating`: the constraints, then the events."""
        return (*self.constraints.limits(), *self.events)

    def figures(self, start: int, stop: int) -> ChunkFigures:
        """The figures of drives ``start`` to ``stop - 1`` of the draw (a chunk of the
        check, in process or on a worker: :class:`ehsd.design.robust_chunks.ChunkedCheck`)."""
        return _chunk_figures(self, start, stop)


def _chunk_figures(job: _Job, start: int, stop: int) -> ChunkFigures:
    """The figures of drives ``start`` to ``stop - 1`` of ``job``'s draw."""
    shape = (stop - start,)
    if isinstance(job.drive, PhysicalDrive):
        physical = _drives_between(job.drive, job.tolerances, job.seed, start, stop)
        return _nonlinear_chunk(job, physical, shape)
    part = _drives_between(job.drive, job.tolerances, job.seed, start, stop)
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
    return ChunkFigures(stop - start, stable, violating, values)


def _nonlinear_chunk(job: _Job, part: PhysicalDrive, shape: tuple[int, ...]) -> ChunkFigures:
    """The nonlinear figures of a chunk of physical drives (``part``, of ``shape``)."""
    from ehsd.compute.nonlinear import nonlinear_step

    f, _ = nonlinear_step(
        part,
        job.link,
        job.step,
        band=job.band,
        t_end=job.t_end,
        limit_current=job.limit_current,
        load=job.load,
    )
    f = _figures_at(f, shape)
    settled = np.isfinite(np.asarray(f.settling_time)) & ~np.asarray(f.failed)
    values = {}
    for name in job.names:
        v = np.asarray(getattr(f, name), float)[settled]
        # + 0.0: a -0.0 is a 0.0 (the order of the two would be the sort's choice)
        values[name] = v[np.isfinite(v)] + 0.0
    violating = {}
    # the travel of each drive (its gauge may scatter): "no reversal" is a length of it
    travel = np.broadcast_to(abs(job.step) / np.asarray(part.k_fb, float), shape)
    with np.errstate(invalid="ignore"):
        for key in job.constraints.limits():
            short = _alone_shortfall(f, _alone(job.constraints, key), job.reversal_tol, travel)
            violating[key] = int(np.count_nonzero(~settled | ~(short <= 0)))
    violating["cavitation"] = int(np.count_nonzero(f.cavitation))
    violating["failed"] = int(np.count_nonzero(f.failed))
    return ChunkFigures(shape[0], int(np.count_nonzero(settled)), violating, values)


def _figures_at(
    f: NonlinearFigures, shape: tuple[int, ...], index: np.ndarray | None = None
) -> NonlinearFigures:
    """``f`` broadcast to ``shape`` (a chunk without scatter simulates its one drive),
    or the designs ``index`` of it."""
    from ehsd.compute.nonlinear import NonlinearFigures

    def at(name: str) -> np.ndarray:
        v = np.broadcast_to(np.asarray(getattr(f, name)), shape)
        return v if index is None else v[index]

    return NonlinearFigures(**{name: at(name) for name in NonlinearFigures.__dataclass_fields__})


#: An overshoot limit that no overshoot reaches: the constraint left out of a sum.
_UNBOUNDED = sys.float_info.max


def _alone(cons: Constraints, key: str) -> Constraints:
    """The constraints with ``key``'s limit alone, for the nonlinear tuner's shortfall
    (:func:`ehsd.design.constraints.nonlinear_shortfall`, which sums the limits it measures:
    the one definition of how they apply to the nonlinear figures)."""
    if key == "max_overshoot":  # max_reversals = 1: no reversal limit
        return Constraints(max_overshoot=cons.max_overshoot, max_reversals=1)
    if key == "max_reversals":
        return Constraints(max_overshoot=_UNBOUNDED, max_reversals=0)
    return Constraints(
        max_overshoot=_UNBOUNDED, max_reversals=1, max_back_travel=cons.max_back_travel
    )


def _alone_shortfall(
    f: NonlinearFigures, cons: Constraints, tol: ReversalTol, travel: np.ndarray
) -> np.ndarray:
    """The nonlinear tuner's shortfall of each drive, at each drive's own travel."""
    lengths = np.unique(travel)
    if lengths.size == 1:
        return nonlinear_shortfall(f, cons, tol, float(lengths[0]))
    out = np.empty(travel.shape)
    for length in lengths:  # a scattered gauge: every travel apart
        index = np.flatnonzero(travel == length)
        out[index] = nonlinear_shortfall(
            _figures_at(f, travel.shape, index), cons, tol, float(length)
        )
    return out


def _reduce_here(
    job: _Job, chunk: int, bins: int, progress: Callable[[int, int], None] | None
) -> tuple[int, dict[str, int], dict[str, list[float]], dict[str, tuple[np.ndarray, np.ndarray]]]:
    """The check in this process: chunk by chunk, each figure's values waiting on disk."""
    stable_count = 0
    violating = dict.fromkeys(job.counts, 0)
    with contextlib.ExitStack() as stack:
        # each figure's finite values over the stable drives, in order, on disk
        files = {n: stack.enter_context(tempfile.TemporaryFile()) for n in job.names}
        for start in range(0, job.samples, chunk):
            stop = min(start + chunk, job.samples)
            part = job.figures(start, stop)
            stable_count += part.stable
            for key, count in part.violating.items():
                violating[key] += count
            for name, v in part.values.items():
                v.tofile(files[name])
            del part
            if progress is not None:
                progress(stop, job.samples)
        pct: dict[str, list[float]] = {}
        hist: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for name in job.names:
            v = _read_all(files[name])
            if v.size:
                pct[name] = [float(x) for x in np.percentile(v, PERCENTILES)]
                hist[name] = np.histogram(
                    v, bins=bins, range=histogram_range(float(v.min()), float(v.max()), bins)
                )
            else:
                pct[name] = [math.nan] * len(PERCENTILES)
            del v
    return stable_count, violating, pct, hist


def _read_all(file: IO[bytes]) -> np.ndarray:
    """The float64 values written to ``file``, in order."""
    file.flush()
    file.seek(0)
    return np.fromfile(file, dtype=np.float64)
