"""Parameter studies: the step quality over the grid of all combinations of axes.

Each axis is one parameter of the correcting link (or of the drive); the grid is
evaluated as one batch by :func:`ehsd.step_quality` (compiled, chunked, parallel).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ehsd.compute.quality import (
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

__all__ = ["SweepResult", "sweep"]

#: Largest grid accepted in one call (the result arrays, not the work, bound memory).
MAX_POINTS = 50_000_000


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

    Examples
    --------
    >>> from ehsd import preset
    >>> r = sweep(preset("paper"), "real-pd", {"k": [1, 6], "T": [0.0, 0.04]})
    >>> r.quality.shape, r.quality.character.tolist()
    ((2, 2), [['monotonic', 'oscillatory'], ['oscillatory', 'oscillatory']])
    """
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
    q = step_quality(d, link, step=step, band=band, reversal_tol=reversal_tol, progress=progress)
    # broadcast figures to the full grid (an axis that is a no-op still gets its dimension)
    if q.shape != shape:
        raise ParameterError("axes", list(values), "parameters that each change the design")
    return SweepResult(values, link_type, {k: float(v) for k, v in fixed.items()}, q)
