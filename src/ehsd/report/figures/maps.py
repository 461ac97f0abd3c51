"""The map of a grid of designs: the transient character over a plane of two link
parameters, with contours of settling time and overshoot, the stability boundary and
marked designs (:func:`map_figure`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ehsd.compute.quality import CHARACTERS
from ehsd.errors import ParameterError
from ehsd.model.links import RealPD
from ehsd.model.records import Parameter
from ehsd.report.figures.labels import drop_colliding, make_room
from ehsd.report.figures.rendering import new_figure
from ehsd.report.text import parameter_label, short, unit_suffix

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["CHARACTER_COLOURS", "MapQuality", "fill_to_boundary", "map_figure"]

#: Fill colour of each transient character on maps (light, so contour lines stay legible).
CHARACTER_COLOURS: dict[str, str] = {
    "monotonic": "#a6dba0",
    "aperiodic": "#c6dbef",
    "oscillatory": "#fdd0a2",
    "unstable": "#e0e0e0",
    "unresolved": "#ffffff",
}

#: Colours of the marked designs, the first's first.
_MARK_COLOURS = ("#1a1a1a", "#2166ac", "#762a83", "#1b7837")


class MapQuality(Protocol):
    """What :func:`map_figure` reads of a grid's figures: a
    :class:`~ehsd.compute.quality.StepQuality`, or the few arrays of a sweep written a
    chunk at a time (:class:`ehsd.design.sweep.GridFigures`)."""

    @property
    def shape(self) -> tuple[int, ...]: ...

    @property
    def character(self) -> np.ndarray: ...

    @property
    def stable(self) -> np.ndarray: ...

    @property
    def settling_time(self) -> np.ndarray: ...

    @property
    def overshoot_percent(self) -> np.ndarray: ...


def _nice_levels(values: np.ndarray, steps: Sequence[float]) -> list[float]:
    """Round contour levels (``steps`` × powers of ten) inside the values' range."""
    finite = values[np.isfinite(values) & (values > 0)]
    if finite.size < 4:
        return []
    lo, hi = float(np.min(finite)), float(np.percentile(finite, 95))
    out = []
    for exponent in range(math.floor(math.log10(lo)) - 1, math.ceil(math.log10(hi)) + 1):
        for step in steps:
            level = step * 10.0**exponent
            if lo < level < hi:
                out.append(float(f"{level:.3g}"))
    return out


def _stable_top(
    y: np.ndarray, stable: np.ndarray, boundary: tuple[np.ndarray, np.ndarray] | None
) -> float:
    """Upper end of a map's y axis: the whole axis, or a quarter above its last stable row
    when every row above that is unstable (the study's T range is mostly unstable)."""
    rows = np.flatnonzero(np.any(stable, axis=0))
    if rows.size == 0 or rows[-1] >= y.size - 1:
        return float(y[-1])
    highest = float(y[rows[-1] + 1])
    if boundary is not None:
        b = np.asarray(boundary[1], dtype=float)
        if np.any(np.isfinite(b)):
            highest = max(highest, float(np.max(b[np.isfinite(b)])))
    top = float(y[0]) + 1.25 * (highest - float(y[0]))
    return top if top < 0.8 * float(y[-1]) + 0.2 * float(y[0]) else float(y[-1])


def fill_to_boundary(
    codes: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    stable: np.ndarray,
    boundary: tuple[np.ndarray, np.ndarray],
) -> np.ndarray:
    """The cells' colours up to the stability boundary: a cell is centred on its grid
    point, so the first unstable cell above a stable one reaches below the refined limit
    T*; that part is stable, and takes the colour of the stable cell beneath (the part
    above the limit is covered by the unstable fill).

    Parameters
    ----------
    codes
        Each cell's character (index in :data:`~ehsd.compute.quality.CHARACTERS`), shape
        (M, N).
    x, y
        The grid's axes, shapes (M,) and (N,).
    stable
        Whether each design is stable, shape (M, N).
    boundary
        ``(x_b, y_b)``: the refined limit ``y*`` at each ``x_b`` (NaN where none).

    Returns
    -------
    numpy.ndarray
        The codes to draw (a copy; ``codes`` itself where there is nothing to fill).
    """
    bx, by = (np.asarray(v, dtype=float) for v in boundary)
    ok = np.isfinite(bx) & np.isfinite(by)
    if y.size < 2 or np.count_nonzero(ok) < 1 or codes.shape != (x.size, y.size):
        return codes
    limit = np.interp(x, bx[ok], by[ok], left=np.nan, right=np.nan)
    out = codes.copy()
    lower = np.concatenate([[y[0]], 0.5 * (y[1:] + y[:-1])])  # each cell's lower edge
    for i in np.flatnonzero(np.isfinite(limit)):
        for j in range(1, y.size):
            if stable[i, j - 1] and not stable[i, j] and lower[j] < limit[i] <= y[j]:
                out[i, j] = out[i, j - 1]
    return out


def _contours(
    ax: Axes, x: np.ndarray, y: np.ndarray, quality: MapQuality, stable: np.ndarray
) -> tuple[list[Any], list[Any]]:
    """Contour lines of the stable designs' settling time [s] and overshoot [%]: their
    legend entries and their labels (in a light box, so a label dropped later leaves no
    gap in the line)."""
    from matplotlib.lines import Line2D

    handles: list[Any] = []
    labels: list[Any] = []
    if x.size >= 2 and y.size >= 2:
        ts = np.ma.masked_invalid(np.where(stable, quality.settling_time, np.nan).T)
        levels = _nice_levels(np.asarray(ts.filled(np.nan)), (1.0, 1.5, 2.0, 3.0, 5.0, 7.0))
        if levels:
            cs = ax.contour(x, y, ts, levels=levels, colors="0.15", linewidths=0.7)
            labels += ax.clabel(cs, fmt=lambda v: f"{v:g} s", fontsize=7, inline=False)
            handles.append(Line2D([], [], color="0.15", linewidth=0.7, label="settling time [s]"))
        ov = np.ma.masked_invalid(np.where(stable, quality.overshoot_percent, np.nan).T)
        levels = _nice_levels(np.asarray(ov.filled(np.nan)), (1.0, 2.0, 5.0))
        levels = [v for v in levels if v >= 0.1]
        if levels:
            cs = ax.contour(
                x, y, ov, levels=levels, colors="#b2182b", linewidths=0.8, linestyles="--"
            )
            labels += ax.clabel(cs, fmt=lambda v: f"{v:g} %", fontsize=7, inline=False)
            handles.append(
                Line2D(
                    [], [], color="#b2182b", linewidth=0.8, linestyle="--", label="overshoot [%]"
                )
            )
    for text in labels:
        # a light box instead of a gap in the line: a label dropped below leaves no hole
        text.set_bbox({"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.7})
    return handles, labels


def _boundary_line(
    ax: Axes,
    y: np.ndarray,
    boundary: tuple[np.ndarray, np.ndarray],
    label: str,
    marks: Sequence[tuple[str, float, float, str]],
) -> Any:
    """The stability boundary as a line over the unstable region's fill (the line, or
    None where the limit is nowhere in the range)."""
    bx, by = (np.asarray(v, dtype=float) for v in boundary)
    shown = np.where(np.isfinite(by), by, np.nan)
    if not np.any(np.isfinite(shown)):
        return None
    # the grid's cells are centred on their points: the ones just below the limit
    # reach above it; the region above the line is drawn as what it is, unstable
    ax.fill_between(
        bx,
        shown,
        float(max(y[-1], *(m[2] for m in marks))) + abs(float(y[-1] - y[0])),
        where=np.isfinite(shown),
        color=CHARACTER_COLOURS["unstable"],
        linewidth=0,
        zorder=1.5,
    )
    (line,) = ax.plot(bx, shown, color="black", linewidth=2.0, label=label)
    return line


def _at_edge(
    marks: Sequence[tuple[str, float, float, str]], x: np.ndarray, y: np.ndarray, y_hi: float
) -> tuple[list[tuple[str, float, float, str]], float]:
    """The marks as drawn, and the top of the view: a marked design above the zoomed rows
    widens the zoom; one beyond the grid is drawn at the grid's edge, pointing the way
    out, and its legend entry says so."""
    y_lo = float(y[0])
    shown_marks = []
    for label, mx, my, marker in marks:
        if y_hi < my <= float(y[-1]):
            y_hi = min(float(y[-1]), y_lo + 1.15 * (my - y_lo))
        cx = min(max(mx, float(x[0])), float(x[-1]))
        cy = min(max(my, float(y[0])), float(y[-1]))
        if (cx, cy) != (mx, my):
            marker = "^" if my > cy else "v" if my < cy else ">" if mx > cx else "<"
            label += " (off the map, drawn at its edge)"
        shown_marks.append((label, cx, cy, marker))
    return shown_marks, y_hi


def _draw_marks(
    ax: Axes, marks: Sequence[tuple[str, float, float, str]]
) -> tuple[list[Any], list[Any]]:
    """The marked designs on the map, and their legend entries at a common size."""
    from matplotlib.lines import Line2D

    marked: list[Any] = []
    handles: list[Any] = []
    for i, ((label, mx, my, marker), colour) in enumerate(zip(marks, _MARK_COLOURS, strict=False)):
        # the first mark is filled, the others are outlines drawn above it: a mark on
        # the same design as another leaves the other visible
        (mark,) = ax.plot(
            [mx],
            [my],
            marker=marker,
            color=colour,
            markersize=14 if marker == "*" else 11 if i == 0 else 13,
            linestyle="none",
            markerfacecolor=colour if i == 0 else "none",
            markeredgecolor="white" if i == 0 else colour,
            markeredgewidth=1.0 if i == 0 else 2.2,
            label=label,
            zorder=5 + i,
            clip_on=False,
        )
        marked.append(mark)
        # the legend's entry at a common size (an outline drawn larger on the map)
        handles.append(
            Line2D(
                [],
                [],
                marker=marker,
                color=colour,
                markersize=12 if marker == "*" else 9,
                linestyle="none",
                markerfacecolor=colour if i == 0 else "none",
                markeredgecolor="white" if i == 0 else colour,
                markeredgewidth=1.0 if i == 0 else 1.8,
                label=label,
            )
        )
    return marked, handles


def map_figure(
    x: np.ndarray,
    y: np.ndarray,
    quality: MapQuality,
    *,
    x_param: Parameter = RealPD.PARAMETERS["k"],
    y_param: Parameter = RealPD.PARAMETERS["T"],
    boundary: tuple[np.ndarray, np.ndarray] | None = None,
    boundary_label: str = "stability boundary",
    marks: Sequence[tuple[str, float, float, str]] = (),
    title: str | None = None,
) -> Figure:
    """A map of the transient character over a plane of two link parameters.

    Regions are coloured by character (:data:`CHARACTER_COLOURS`; a raster image, also in
    SVG output), with contour lines of the settling time [s] and of the overshoot [%],
    the stability boundary as a curve, and marked designs.

    Parameters
    ----------
    x, y
        The axes' values (SI), shapes (M,) and (N,), increasing.
    quality
        Figures over the grid, shape (M, N).
    x_param, y_param
        The two parameters (their names, units and symbols label the axes).
    boundary
        ``(x_b, y_b)``: the stability limit ``y*`` at each ``x_b`` (NaN or inf where there
        is none in the range); drawn as a line.
    boundary_label
        Its legend entry.
    marks
        ``(label, x, y, marker)`` per marked design (matplotlib marker code).
    title
        Figure title.

    Raises
    ------
    ParameterError
        If the figures' shape is not ``(x.size, y.size)``.
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if quality.shape != (x.size, y.size):
        raise ParameterError("map", f"figures of shape {quality.shape}", f"{(x.size, y.size)}")
    codes = np.vectorize(CHARACTERS.index, otypes=[float])(quality.character)
    if boundary is not None:
        codes = fill_to_boundary(codes, x, y, np.asarray(quality.stable), boundary)
    fig = new_figure(8.6, 5.6)
    ax = fig.subplots()
    cmap = ListedColormap([CHARACTER_COLOURS[c] for c in CHARACTERS])
    mesh = ax.pcolormesh(
        x, y, codes.T, shading="nearest", cmap=cmap, vmin=-0.5, vmax=len(CHARACTERS) - 0.5
    )
    mesh.set_rasterized(True)
    present = set(np.asarray(quality.character).ravel().tolist())
    handles: list[Any] = [
        Patch(facecolor=CHARACTER_COLOURS[c], edgecolor="0.6", label=c)
        for c in CHARACTERS
        if c != "unresolved" or c in present
    ]
    stable = np.asarray(quality.stable)
    contours, labels = _contours(ax, x, y, quality, stable)
    handles += contours
    obstacles: list[Any] = []
    if boundary is not None:
        line = _boundary_line(ax, y, boundary, boundary_label, marks)
        if line is not None:
            handles.append(line)
            obstacles.append(line)
    x_lo, x_hi = float(x[0]), float(x[-1])
    y_lo = float(y[0])
    shown_marks, y_hi = _at_edge(marks, x, y, _stable_top(y, stable, boundary))
    marked, entries = _draw_marks(ax, shown_marks)
    handles += entries
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(y_lo, y_hi)
    note = None
    if y_hi < float(y[-1]):
        # the rows cut off are all unstable: say so instead of drawing them
        note = ax.text(
            0.5,
            0.98,
            f"all unstable above, up to {y_param.name} = {short(float(y[-1]))}"
            f"{unit_suffix(y_param.unit)}",
            transform=ax.transAxes,
            ha="center",
            va="top",
            fontsize="small",
            color="0.25",
        )
    ax.set_xlabel(parameter_label(x_param))
    ax.set_ylabel(parameter_label(y_param))
    fig.legend(handles=handles, loc="outside lower center", ncols=3, fontsize="small")
    fig.suptitle(
        title
        if title is not None
        else f"Character of the transient over ({x_param.name}, {y_param.name})"
    )
    if marked:
        make_room(ax, marked)
    drop_colliding(ax, labels, [*obstacles, *marked, *([note] if note else [])])
    return fig
