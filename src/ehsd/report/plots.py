r"""Figures of responses, studies and maps, for the command line and reports (matplotlib).

This is the one module that draws.  It is imported lazily by the outer layers only; the
core never imports it.  Figures are built on :class:`matplotlib.figure.Figure` with the
Agg canvas, not through ``pyplot``, so no global state or GUI backend is involved.  Every
axis names its quantity and unit; legends name the parameter values (:func:`link_label`).

Examples
--------
>>> import ehsd
>>> from ehsd.report.plots import step_figure
>>> from ehsd.report.text import link_label
>>> drive, link = ehsd.preset("paper"), ehsd.RealPD(k=6, T=0.04)
>>> r = ehsd.step_response(drive, link)
>>> fig = step_figure([(link_label(link), r)], steady_state=0.25)
>>> [ax.get_xlabel() for ax in fig.axes]
['time $t$ [s]']
>>> fig.axes[0].get_legend().get_texts()[0].get_text()
'real-pd k = 6, T = 0.04 s, T_in = 0 s'
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from ehsd.compute.metrics import METRIC, in_view
from ehsd.compute.quality import CHARACTERS, StepQuality
from ehsd.compute.simulation import Response
from ehsd.errors import ParameterError
from ehsd.model.links import RealPD
from ehsd.model.records import Parameter
from ehsd.report.files import atomic_write, check_output_path
from ehsd.report.text import parameter_label, short, unit_suffix

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ehsd.compute.nonlinear import NonlinearResponse
    from ehsd.compute.quality import StepQuality
    from ehsd.design.choice import Choice
    from ehsd.design.pareto import ParetoFront
    from ehsd.design.robust import RobustCheck
    from ehsd.design.sampling import SamplingStudy
    from ehsd.design.study import FrequencyStudy, InertiaStudy

__all__ = [
    "CHARACTER_COLOURS",
    "DPI",
    "FIGURE_FORMATS",
    "MapQuality",
    "bode_figure",
    "choice_figure",
    "inertia_figure",
    "map_figure",
    "nonlinear_figure",
    "pareto_figure",
    "poles_figure",
    "render_figure",
    "render_formats",
    "robust_histograms_figure",
    "sampling_figure",
    "save_figure",
    "step_figure",
    "transient_figure",
]

#: File name endings :func:`save_figure` writes, and matplotlib's format name of each.
FIGURE_FORMATS: dict[str, str] = {".png": "png", ".svg": "svg"}

#: Resolution of raster output [dots per inch].
DPI = 150

#: Fill colour of each transient character on maps (light, so contour lines stay legible).
CHARACTER_COLOURS: dict[str, str] = {
    "monotonic": "#a6dba0",
    "aperiodic": "#c6dbef",
    "oscillatory": "#fdd0a2",
    "unstable": "#e0e0e0",
    "unresolved": "#ffffff",
}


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


def _new_figure(width: float, height: float) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _single(label: str, response: Response) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.asarray(response.t, dtype=float)
    y = np.asarray(response.y, dtype=float)
    v = np.asarray(response.v, dtype=float)
    if y.ndim > 1 and y.size == t.size:
        y, v = y.reshape(t.size), v.reshape(t.size)
    if y.shape != t.shape:
        raise ParameterError(
            f"response {label!r}", f"a batch of shape {y.shape[:-1]}", "a single design"
        )
    return t, y, v


def _levels(steady_state: float | Sequence[float | None] | None, n: int) -> list[float]:
    """The distinct finite steady values to draw a band around."""
    if steady_state is None:
        return []
    values = [steady_state] * n if isinstance(steady_state, (int, float)) else list(steady_state)
    if len(values) != n:
        raise ParameterError("steady_state", f"{len(values)} values", f"one value or {n}")
    out: list[float] = []
    for value in values:
        if value is None or not math.isfinite(value):
            continue
        # steady states equal up to rounding share one band
        if not any(math.isclose(value, seen, rel_tol=1e-9, abs_tol=1e-15) for seen in out):
            out.append(float(value))
    return out


def _draw_band(ax: Axes, levels: Sequence[float], band: float) -> None:
    for i, y_ss in enumerate(levels):
        lo, hi = sorted((y_ss * (1 - band), y_ss * (1 + band)))
        band_label = f"±{100 * band:g} % band" if i == 0 else None
        ax.axhspan(lo, hi, color="0.85", alpha=0.5, linewidth=0, zorder=0)
        ax.axhline(lo, color="0.45", linestyle="--", linewidth=0.8, label=band_label)
        ax.axhline(hi, color="0.45", linestyle="--", linewidth=0.8)
        ax.axhline(y_ss, color="0.45", linestyle=":", linewidth=0.8)


def _colours(n: int, colormap: str | None) -> list[Any]:
    if colormap is None:
        return [f"C{i % 10}" for i in range(n)]
    from matplotlib import colormaps

    cmap = colormaps[colormap]
    # n = 0: a family none of whose members is drawn (all unstable)
    return [cmap(x) for x in np.linspace(0.0, 0.85, n)] if n > 1 else [cmap(0.0)] * n


def step_figure(
    responses: Sequence[tuple[str, Response]],
    *,
    title: str | None = None,
    steady_state: float | Sequence[float | None] | None = None,
    band: float = 0.02,
    velocity: bool = False,
) -> Figure:
    r"""Step responses, displacement :math:`\Delta y` [m] against time :math:`t` [s].

    Parameters
    ----------
    responses
        ``(label, response)`` per curve, each response of a single design (a family of
        curves is a list of several).  The label names the curve in the legend; see
        :func:`link_label`.
    title
        Figure title (default ``"Step response"``).
    steady_state
        The steady displacement :math:`y_{ss}` [m], common or one per curve (None or NaN
        for an unstable design); a dashed band :math:`y_{ss}(1 \pm \text{band})` is drawn
        around each distinct value.  No band if None.
    band
        Half-width of the settling band as a fraction of :math:`y_{ss}` (0.02 = 2 %).
    velocity
        Add a second panel with the piston velocity :math:`v` [m/s].

    Returns
    -------
    matplotlib.figure.Figure
        The figure, on an Agg canvas; write it with :func:`save_figure`.

    Raises
    ------
    ParameterError
        If there is no curve, a response holds a batch of designs, or ``steady_state`` has
        the wrong number of values.
    """
    if not responses:
        raise ParameterError("responses", "an empty list", "at least one (label, response)")
    curves = [(label, *_single(label, r)) for label, r in responses]
    levels = _levels(steady_state, len(curves))

    fig = _new_figure(7.0, 6.5 if velocity else 4.5)
    axes: list[Axes]
    if velocity:
        top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
        axes = [top, bottom]
    else:
        axes = [fig.subplots()]
    ax = axes[0]
    for label, t, y, _ in curves:
        ax.plot(t, y, label=label, linewidth=1.4)
    _draw_band(ax, levels, band)
    ax.set_ylabel(r"displacement $\Delta y$ [m]")
    ax.legend(loc="best", fontsize="small")
    if velocity:
        vax = axes[1]
        for label, t, _, v in curves:
            vax.plot(t, v, label=label, linewidth=1.2)
        vax.axhline(0.0, color="0.45", linewidth=0.6)
        vax.set_ylabel(r"velocity $v$ [m/s]")
    for a in axes:
        a.grid(True, linewidth=0.5, alpha=0.6)
        a.set_xlim(left=0.0, right=max(float(t[-1]) for _, t, _, _ in curves))
    axes[-1].set_xlabel(r"time $t$ [s]")
    fig.suptitle(title if title is not None else "Step response")
    return fig


def transient_figure(
    t: np.ndarray,
    curves: Sequence[tuple[str, np.ndarray]],
    *,
    title: str,
    steady_state: float | Sequence[float | None] | None = None,
    band: float = 0.02,
    colormap: str | None = None,
    note: str | None = None,
    settling: Sequence[float | None] | None = None,
    legend_title: str | None = None,
) -> Figure:
    r"""Transients on a common time grid: :math:`\Delta y` [m] against :math:`t` [s].

    Parameters
    ----------
    t
        Common sample times [s], shape (K,).
    curves
        ``(label, y)`` per curve, ``y`` of shape (K,) [m]; curves that are all NaN (unstable
        designs) are left out of the plot.
    title
        Figure title.
    steady_state, band
        As for :func:`step_figure` (one value per curve, or common).
    colormap
        Colour the curves along a matplotlib colormap (a family ordered by a parameter);
        default: the standard colour cycle.
    note
        A line of text in the corner (e.g. which members are not drawn).
    settling
        Settling time of each curve [s] (None: not marked), drawn as a dotted vertical
        line in the curve's colour.
    legend_title
        A heading of the legend: what the curves share (the link and its fixed
        parameters), so that each entry names only what differs.

    Raises
    ------
    ParameterError
        If a curve has another length than ``t``.
    """
    t = np.asarray(t, dtype=float)
    fig = _new_figure(7.0, 4.6)
    ax = fig.subplots()
    ys = []
    for label, y in curves:
        y = np.asarray(y, dtype=float)
        if y.shape != t.shape:
            raise ParameterError(f"curve {label!r}", f"shape {y.shape}", f"shape {t.shape}")
        ys.append(y)
    # the colours spread over the curves drawn, not over the members left out
    shown = [i for i, y in enumerate(ys) if not np.all(np.isnan(y))]
    colours: list[Any] = [None] * len(curves)
    for i, colour in zip(shown, _colours(len(shown), colormap), strict=True):
        colours[i] = colour
    drawn = len(shown)
    for i in shown:
        ax.plot(t, ys[i], label=curves[i][0], linewidth=1.4, color=colours[i])
    for ts, colour in zip(settling or (), colours, strict=False):
        if colour is not None and ts is not None and math.isfinite(ts):
            ax.axvline(ts, color=colour, linestyle=":", linewidth=1.1)
    _draw_band(ax, _levels(steady_state, len(curves)), band)
    ax.set_xlim(0.0, float(t[-1]) if t.size else 1.0)
    ax.set_xlabel(r"time $t$ [s]")
    ax.set_ylabel(r"displacement $\Delta y$ [m]")
    ax.grid(True, linewidth=0.5, alpha=0.6)
    if drawn or ax.get_legend_handles_labels()[0]:
        ax.legend(loc="lower right", fontsize="small", title=legend_title, title_fontsize="small")
    if note:
        ax.text(
            0.99,
            0.02 if not drawn else 0.98,
            note,
            transform=ax.transAxes,
            ha="right",
            va="bottom" if not drawn else "top",
            fontsize="small",
            color="0.3",
        )
    fig.suptitle(title)
    return fig


def nonlinear_figure(
    response: NonlinearResponse,
    linear: Response | None = None,
    *,
    I_max: float | None = None,
    band: float = 0.02,
    zoom: float | None = None,
    until: float | None = None,
    marks: Sequence[float] = (),
    title: str | None = None,
) -> Figure:
    r"""The nonlinear step response of one design over its linear one: displacement
    :math:`\Delta y` [m], coil current :math:`i` [A] with :math:`\pm I_{max}`, and the chamber
    pressures :math:`p_A, p_B` [MPa] (gauge) against time :math:`t` [s].

    Parameters
    ----------
    response
        The sampled nonlinear response of a single design
        (:func:`ehsd.compute.nonlinear.nonlinear_step` with ``samples > 0``).
    linear
        The linear model's response of the same design (any uniform grid), or None.
    I_max
        The current limit [A], drawn as dashed lines at :math:`\pm I_{max}` (None: not drawn,
        e.g. with the limit lifted).
    band
        Half-width of the settling band around the aim, fraction of Δy.
    zoom
        Also draw the first ``zoom`` seconds in a second column (the faster of two time
        scales); None: one column.
    until
        The end of the time axis of the whole response [s] (default: the last sample).
    marks
        Times of a change of the load force [s], drawn as dotted vertical lines.
    title
        Figure title (default ``"Nonlinear step response"``).

    Raises
    ------
    ParameterError
        If ``response`` holds several designs or no samples.

    Examples
    --------
    >>> from ehsd.compute.nonlinear import nonlinear_step
    >>> from ehsd.model.physical import physical_preset
    >>> import ehsd
    >>> _, r = nonlinear_step(physical_preset("paper"), ehsd.NoLink(), 2.7, samples=201)
    >>> fig = nonlinear_figure(r, I_max=1.0)
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['displacement $\\Delta y$ [m]', 'coil current $i$ [A]', 'chamber pressure [MPa]']
    """
    t = np.asarray(response.t, dtype=float)
    if response.states.shape[0] != 1 or t.size < 2:
        raise ParameterError(
            "response",
            f"{response.states.shape[0]} designs, {t.size} samples",
            "one design with samples",
        )
    dy = response.dy[0]
    aim = float(response.y_ss[0] - response.y0[0])
    current = response.state("i")[0]
    p_A, p_B = response.state("p_A")[0] / 1e6, response.state("p_B")[0] / 1e6
    end = float(t[-1]) if until is None or not 0 < until < t[-1] else float(until)
    spans: list[float] = [end]
    if zoom is not None and 0 < zoom < end:
        spans.append(float(zoom))
    fig = _new_figure(7.0 if len(spans) == 1 else 11.0, 7.5)
    grid = np.asarray(
        fig.subplots(3, len(spans), sharex="col", height_ratios=(2, 1, 1), squeeze=False)
    )
    for col, span in enumerate(spans):
        top, mid, bottom = grid[:, col]
        top.plot(t, dy, label="nonlinear (physical drive)", linewidth=1.4, color="C0")
        if linear is not None:
            tl, yl, _ = _single("linear", linear)
            top.plot(tl, yl, label="linear model", linewidth=1.2, color="C1", linestyle="--")
        _draw_band(top, [aim], band)
        mid.plot(t, current, color="C0", linewidth=1.2, label="coil current")
        if I_max is not None:
            for sign in (1.0, -1.0):
                mid.axhline(
                    sign * I_max,
                    color="C3",
                    linestyle="--",
                    linewidth=0.9,
                    label=r"$\pm I_{max}$" if sign > 0 else None,
                )
        bottom.plot(t, p_A, color="C2", linewidth=1.2, label="$p_A$")
        bottom.plot(t, p_B, color="C4", linewidth=1.2, label="$p_B$")
        for ax in (top, mid, bottom):
            for j, at in enumerate(sorted(set(marks))):
                ax.axvline(
                    at,
                    color="0.3",
                    linestyle=":",
                    linewidth=1.0,
                    label="load change" if ax is top and j == 0 else None,
                )
            ax.grid(True, linewidth=0.5, alpha=0.6)
            ax.set_xlim(0.0, span)
        bottom.set_xlabel(r"time $t$ [s]")
        if col == 0:
            top.set_ylabel(r"displacement $\Delta y$ [m]")
            mid.set_ylabel(r"coil current $i$ [A]")
            bottom.set_ylabel("chamber pressure [MPa]")
            top.legend(loc="lower right", fontsize="small")
            mid.legend(loc="best", fontsize="small")
            bottom.legend(loc="best", fontsize="small")
        if len(spans) > 1:
            top.set_title("the whole response" if col == 0 else f"the first {span:.3g} s")
        # the y range of what is in view (sharex keeps the columns' ranges apart)
        inside = t <= span
        for ax, values in ((mid, [current]), (bottom, [p_A, p_B])):
            shown = np.concatenate([v[inside] for v in values])
            if I_max is not None and ax is mid:
                shown = np.concatenate([shown, [I_max, -I_max]])
            lo, hi = float(np.min(shown)), float(np.max(shown))
            pad = 0.08 * (hi - lo) if hi > lo else max(abs(hi), 1e-9) * 0.1
            ax.set_ylim(lo - pad, hi + pad)
    fig.suptitle(title if title is not None else "Nonlinear step response")
    return fig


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


def _fill_to_boundary(
    codes: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    stable: np.ndarray,
    boundary: tuple[np.ndarray, np.ndarray],
) -> np.ndarray:
    """The cells' colours up to the stability boundary: a cell is centred on its grid
    point, so the first unstable cell above a stable one reaches below the refined limit
    T*; that part is stable, and takes the colour of the stable cell beneath (the part
    above the limit is covered by the unstable fill)."""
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
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if quality.shape != (x.size, y.size):
        raise ParameterError("map", f"figures of shape {quality.shape}", f"{(x.size, y.size)}")
    codes = np.vectorize(CHARACTERS.index, otypes=[float])(quality.character)
    if boundary is not None:
        codes = _fill_to_boundary(codes, x, y, np.asarray(quality.stable), boundary)
    fig = _new_figure(8.6, 5.6)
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
    obstacles: list[Any] = []
    if boundary is not None:
        bx, by = (np.asarray(v, dtype=float) for v in boundary)
        shown = np.where(np.isfinite(by), by, np.nan)
        if np.any(np.isfinite(shown)):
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
            (line,) = ax.plot(bx, shown, color="black", linewidth=2.0, label=boundary_label)
            handles.append(line)
            obstacles.append(line)
    x_lo, x_hi = float(x[0]), float(x[-1])
    y_lo, y_hi = float(y[0]), _stable_top(y, stable, boundary)
    # a marked design above the zoomed rows widens the zoom; one beyond the grid is drawn
    # at the grid's edge, pointing the way out, and its legend entry says so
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
    marked: list[Any] = []
    for i, ((label, mx, my, marker), colour) in enumerate(
        zip(shown_marks, ("#1a1a1a", "#2166ac", "#762a83", "#1b7837"), strict=False)
    ):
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
        _make_room(ax, marked)
    _drop_colliding(ax, labels, [*obstacles, *marked, *([note] if note else [])])
    return fig


def _renderer(fig: Figure) -> Any:
    """The figure's renderer after a layout pass (positions as they will be written)."""
    fig.draw_without_rendering()
    return fig.canvas.get_renderer()  # type: ignore[attr-defined]


def _make_room(ax: Axes, marks: Sequence[Any]) -> None:
    """Widen the axes' limits so each marker lies wholly inside them (a design at T = 0 or
    at the grid's edge is not cut in half)."""
    _renderer(ax.get_figure(root=True))  # type: ignore[arg-type]
    box = ax.get_window_extent()
    (x_lo, x_hi), (y_lo, y_hi) = ax.get_xlim(), ax.get_ylim()
    dpi = ax.get_figure(root=True).dpi  # type: ignore[union-attr]
    for mark in marks:
        radius = (mark.get_markersize() / 2 + mark.get_markeredgewidth()) * dpi / 72 + 2.0
        # the data width of the radius, with 25 % to spare for the widened range
        rx = 1.25 * radius / box.width * (x_hi - x_lo)
        ry = 1.25 * radius / box.height * (y_hi - y_lo)
        mx, my = float(mark.get_xdata()[0]), float(mark.get_ydata()[0])
        x_lo, x_hi = min(x_lo, mx - rx), max(x_hi, mx + rx)
        y_lo, y_hi = min(y_lo, my - ry), max(y_hi, my + ry)
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(y_lo, y_hi)


def _bbox_of(artist: Any, renderer: Any) -> Any:
    return artist.get_window_extent(renderer)


def _drop_colliding(ax: Axes, labels: Sequence[Any], obstacles: Sequence[Any]) -> None:
    """Remove the labels that would overlap another label, an obstacle (a line, a
    marker, a text) or the axes' edge, keeping the first of any two."""
    from matplotlib.lines import Line2D
    from matplotlib.path import Path as MplPath

    if not labels:
        return
    renderer = _renderer(ax.get_figure(root=True))  # type: ignore[arg-type]
    frame = ax.get_window_extent(renderer)
    paths, boxes = [], []
    for item in obstacles:
        if isinstance(item, Line2D) and item.get_linestyle() not in ("None", "none", ""):
            xy = item.get_transform().transform(np.column_stack(item.get_data()))
            xy = xy[np.all(np.isfinite(xy), axis=1)]
            if len(xy) > 1:
                paths.append(MplPath(xy))
        else:
            boxes.append(_bbox_of(item, renderer))
    kept: list[Any] = []
    for text in labels:
        box = _bbox_of(text, renderer).padded(2.0)
        inside = (
            frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1
        )
        if (
            not inside
            or any(box.overlaps(other) for other in (*kept, *boxes))
            or any(path.intersects_bbox(box, filled=False) for path in paths)
        ):
            text.remove()
        else:
            kept.append(box)


def inertia_figure(study: InertiaStudy, *, title: str | None = None) -> Figure:
    """Settling time [s] and overshoot [%] against the link's inertia T_in [s] (log scale).

    The ideal link's settling time with its ±tolerance band, the threshold T_in, T_min and
    condition (3)'s bound 0.1·T_min are marked.

    Parameters
    ----------
    study
        The inertia study of :func:`ehsd.design.study.run_study`.
    title
        Figure title.
    """
    return _threshold_figure(
        np.asarray(study.t_in, dtype=float),
        study.quality,
        study.reference,
        threshold=study.threshold if study.within_range else 0.0,
        t_min=study.t_min,
        tol=study.tolerance,
        curve="real PD link",
        reference="ideal link (T_in = 0)",
        symbol="T_in",
        axis=r"inertia of the link $T_{in}$ [s]",
        ratio=r"$T_{in}/T_{min}$ [-]",
        bound="condition (3): 0.1·T_min",
        title=title if title is not None else "Inertia of the correcting link, condition (3)",
    )


def sampling_figure(study: SamplingStudy, *, title: str | None = None) -> Figure:
    """Settling time [s] and overshoot [%] of the digital link against its sample time
    T_s [s] (log scale): the twin of :func:`inertia_figure`.

    Parameters
    ----------
    study
        The sampling study of :func:`ehsd.design.study.run_study`.
    title
        Figure title.
    """
    from ehsd.design.sampling import METHOD_NAMES

    how = METHOD_NAMES[study.method] + (", delay" if study.delay else ", held output")
    return _threshold_figure(
        np.asarray(study.sample_times, dtype=float),
        study.quality,
        study.reference,
        threshold=study.threshold if study.within_range else 0.0,
        t_min=study.t_min,
        tol=study.tolerance,
        curve=f"digital link ({how})",
        reference="continuous link",
        symbol="T_s",
        axis=r"sample time $T_s$ [s]",
        ratio=r"$T_s/T_{min}$ [-]",
        bound="0.1·T_min",
        title=title if title is not None else "The digital link: its sample time",
    )


def _threshold_figure(
    x: np.ndarray,
    quality: StepQuality,
    ref: StepQuality,
    *,
    threshold: float,
    t_min: float,
    tol: float,
    curve: str,
    reference: str,
    symbol: str,
    axis: str,
    ratio: str,
    bound: str,
    title: str,
) -> Figure:
    """Settling time and overshoot against a time of the link (log scale), with the
    reference's ±tolerance band, the threshold, T_min and 0.1·T_min marked."""
    ts = np.asarray(quality.settling_time, dtype=float)
    ov = np.asarray(quality.overshoot_percent, dtype=float)
    ts0 = float(ref.settling_time)
    ov0 = float(ref.overshoot_percent)
    fig = _new_figure(7.0, 6.0)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    top.plot(x, ts, color="C0", linewidth=1.5, marker=".", markersize=4, label=curve)
    top.axhspan(ts0 * (1 - tol), ts0 * (1 + tol), color="0.85", alpha=0.6, linewidth=0)
    top.axhline(
        ts0,
        color="0.4",
        linestyle=":",
        linewidth=1.0,
        label=(
            f"{reference}: {ts0:.3g} s, ±{100 * tol:g} % band"
            if math.isfinite(ts0)
            else f"{reference}: unstable"
        ),
    )
    bottom.plot(x, ov, color="C1", linewidth=1.5, marker=".", markersize=4)
    bottom.axhline(ov0, color="0.4", linestyle=":", linewidth=1.0)
    for ax in (top, bottom):
        ax.axvline(t_min, color="C3", linewidth=1.0)
        ax.axvline(0.1 * t_min, color="C3", linewidth=1.0, linestyle="--")
        if threshold > 0:
            ax.axvline(threshold, color="C2", linewidth=1.4)
        ax.grid(True, which="major", linewidth=0.4, alpha=0.5)
        ax.set_xscale("log")
    top.plot([], [], color="C3", linewidth=1.0, label=f"T_min = {t_min * 1e3:.3g} ms")
    top.plot([], [], color="C3", linewidth=1.0, linestyle="--", label=bound)
    if threshold > 0:
        top.plot(
            [],
            [],
            color="C2",
            linewidth=1.4,
            label=f"threshold {symbol} = {threshold * 1e3:.3g} ms ({100 * tol:g} % change)",
        )
    unstable = ~np.asarray(quality.stable)
    if np.any(unstable):
        y0 = float(np.nanmin(ts)) if np.any(np.isfinite(ts)) else 0.0
        top.plot(x[unstable], np.full(int(unstable.sum()), y0), "x", color="C3", label="unstable")
    top.set_ylabel(r"settling time $t_s$ [s]")
    bottom.set_ylabel(r"overshoot $\sigma$ [%]")
    bottom.set_xlabel(axis)
    top.legend(loc="upper left", fontsize="small")
    # an eighth of a decade to spare at each end: the end points' markers are not cut
    top.set_xlim(float(x[0]) / 1.33, float(x[-1]) * 1.33)
    sec = top.secondary_xaxis("top", functions=(lambda v: v / t_min, lambda v: v * t_min))
    sec.set_xlabel(ratio)
    fig.suptitle(title)
    return fig


def _at(omega: np.ndarray, values: np.ndarray, w: float) -> float:
    """``values`` interpolated at ``w`` in log ω."""
    return float(np.interp(math.log(w), np.log(omega), values))


def bode_figure(
    study: FrequencyStudy, labels: Sequence[str], *, title: str | None = None
) -> Figure:
    """Open-loop Bode diagram (|L| [dB], ∠L [deg] against ω [rad/s]) of several drives.

    Gain and phase margins are drawn as vertical bars at the phase and gain crossovers,
    the closed-loop half-power (−3.01 dB) bandwidth as a dotted line.

    Parameters
    ----------
    study
        Frequency study: margins, bandwidth and Bode data, one row per drive.
    labels
        Legend entry of each drive.
    title
        Figure title.
    """
    omega = np.asarray(study.omega, dtype=float)
    fig = _new_figure(7.6, 7.0)
    mag_ax, ph_ax = fig.subplots(2, 1, sharex=True)
    m = study.margins
    for i, label in enumerate(labels):
        colour = f"C{i}"
        mag = np.asarray(study.magnitude_db[i], dtype=float)
        ph = np.asarray(study.phase_deg[i], dtype=float)
        mag_ax.plot(omega, mag, color=colour, linewidth=1.5, label=label)
        ph_ax.plot(omega, ph, color=colour, linewidth=1.5, label=label)
        gm, wpc = float(np.asarray(m.gain_margin_db)[i]), float(np.asarray(m.phase_crossover)[i])
        pm, wgc = float(np.asarray(m.phase_margin_deg)[i]), float(np.asarray(m.gain_crossover)[i])
        if math.isfinite(wpc) and math.isfinite(gm):
            at = _at(omega, mag, wpc)
            mag_ax.plot(
                [wpc, wpc],
                [at, 0.0],
                color=colour,
                linewidth=2.5,
                alpha=0.7,
                label=f"GM = {gm:.3g} dB at ω_pc = {wpc:.3g} rad/s",
            )
            ph_ax.plot([wpc], [_at(omega, ph, wpc)], "s", color=colour, markersize=5)
        if math.isfinite(wgc) and math.isfinite(pm):
            at = _at(omega, ph, wgc)
            ph_ax.plot(
                [wgc, wgc],
                [at - pm, at],
                color=colour,
                linewidth=2.5,
                alpha=0.7,
                label=f"PM = {pm:.3g}° at ω_gc = {wgc:.3g} rad/s",
            )
            mag_ax.plot([wgc], [0.0], "o", color=colour, markersize=5)
        bw = float(study.bandwidth[i])
        if math.isfinite(bw):
            mag_ax.axvline(
                bw,
                color=colour,
                linestyle=":",
                linewidth=1.2,
                label=f"closed-loop bandwidth (−3.01 dB) {bw:.3g} rad/s",
            )
    mag_ax.axhline(0.0, color="0.3", linewidth=0.8)
    low = float(np.nanmin(study.phase_deg))
    for level in np.arange(-180.0, low - 360.0, -360.0):
        ph_ax.axhline(level, color="0.3", linewidth=0.8, linestyle="--")
    lo_db = max(float(np.nanmin(study.magnitude_db)), -120.0)
    mag_ax.set_ylim(lo_db - 5.0, float(np.nanmax(study.magnitude_db)) + 10.0)
    for ax in (mag_ax, ph_ax):
        ax.set_xscale("log")
        ax.grid(True, which="major", linewidth=0.4, alpha=0.5)
        ax.legend(loc="lower left", fontsize="x-small")
    mag_ax.set_ylabel(r"magnitude $|L(j\omega)|$ [dB]")
    ph_ax.set_ylabel(r"phase $\angle L(j\omega)$ [deg]")
    ph_ax.set_xlabel(r"angular frequency $\omega$ [rad/s]")
    ph_ax.set_xlim(float(omega[0]), float(omega[-1]))
    fig.suptitle(title if title is not None else "Open loop: Bode diagram and stability margins")
    return fig


def poles_figure(poles: np.ndarray, labels: Sequence[str], *, title: str | None = None) -> Figure:
    """Closed-loop poles in the complex plane (Re [1/s], Im [rad/s]), drawn as "x" (the
    symbol of poles), one colour and size per drive.

    Parameters
    ----------
    poles
        One row of poles per drive (NaN-padded).
    labels
        Legend entry of each drive.
    title
        Figure title.
    """
    rows = np.atleast_2d(np.asarray(poles, dtype=complex))
    fig = _new_figure(7.0, 5.2)
    ax = fig.subplots()
    for i, label in enumerate(labels):
        # a pole is an "x" (an "o" is a zero): the drives differ by colour and size, the
        # later ones smaller and on top, so a pole that two drives share shows both
        p = rows[i][~np.isnan(rows[i].real)]
        ax.plot(
            p.real,
            p.imag,
            "x",
            color=f"C{i}",
            markersize=max(11.0 - 3.5 * i, 5.0),
            markeredgewidth=2.0 if i == 0 else 1.5,
            linestyle="none",
            label=label,
            zorder=3 + i,
        )
    finite = rows[~np.isnan(rows.real)]
    reach = float(np.max(np.abs(finite))) if finite.size else 1.0
    zeta = 0.7
    angle = math.acos(zeta)
    ray = np.array([0.0, reach * 1.1])
    ax.plot(
        -ray * math.cos(angle),
        ray * math.sin(angle),
        color="0.5",
        linestyle=":",
        linewidth=1.0,
        label=f"damping ζ = {zeta:g}",
    )
    ax.plot(-ray * math.cos(angle), -ray * math.sin(angle), color="0.5", linestyle=":", lw=1.0)
    ax.axvline(0.0, color="0.2", linewidth=0.9)
    ax.axhline(0.0, color="0.2", linewidth=0.6)
    # room for the marker of the rightmost pole (an unstable one too)
    right = max(0.05 * reach, float(np.max(finite.real)) + 0.05 * reach if finite.size else 0.0)
    ax.set_xlim(-1.05 * float(np.max(-finite.real, initial=reach)), right)
    ax.set_xlabel(r"real part Re $\lambda$ [1/s]")
    ax.set_ylabel(r"imaginary part Im $\lambda$ [rad/s]")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.legend(loc="upper left", fontsize="small")
    fig.suptitle(title if title is not None else "Closed-loop poles")
    return fig


#: Panels of :func:`robust_histograms_figure`: the figures of the ``histogram`` view.
_HISTOGRAM_PANELS: dict[str, str] = {
    m.name: m.label + (f" ${m.symbol}$" if m.symbol else "") + f" [{m.display_unit or '-'}]"
    for m in in_view("histogram")
}


def _histogram_panels(check: RobustCheck) -> list[tuple[str, str, float, str]]:
    """The panels of :func:`robust_histograms_figure`: (figure, axis label, shown value
    per SI value, shown unit) — the ``histogram`` view for the linear model, the figures
    of :data:`ehsd.design.robust.NONLINEAR_FIGURES` (in µm, L/min, mm/s, MPa) for the
    nonlinear one."""
    if check.model != "nonlinear":
        return [
            (name, label, 1.0, METRIC[name].display_unit)
            for name, label in _HISTOGRAM_PANELS.items()
        ]
    from ehsd.design.robust import NONLINEAR_FIGURES

    return [
        (name, f"{f.label} ${f.symbol}$ [{f.unit or '-'}]", f.scale, f.unit)
        for name, f in NONLINEAR_FIGURES.items()
    ]


def robust_histograms_figure(check: RobustCheck, *, title: str | None = None) -> Figure:
    """Histograms of the figures of a design over Monte Carlo drives (one panel each).

    Draws the figures of the ``histogram`` view (:data:`ehsd.compute.metrics.METRIC`),
    or on the physical drive those of :data:`ehsd.design.robust.NONLINEAR_FIGURES` in
    their shown units (µm, L/min, mm/s, MPa), from :attr:`RobustCheck.histograms` (the
    drives that count: stable, or settled), with the median and its unit as a dashed
    line; a figure with every drive in one bin (0 on all of them) is one visible bar
    with its value written out, a figure that is undefined on every drive an empty panel
    saying so.

    Parameters
    ----------
    check
        The result of :func:`ehsd.check_robust`.
    title
        Figure title.

    Examples
    --------
    >>> import ehsd
    >>> check = ehsd.check_robust(ehsd.preset("paper"), ehsd.RealPD(k=6, T=0.04),
    ...                           ehsd.Tolerances({"T_c": 0.2}), samples=100)
    >>> fig = robust_histograms_figure(check)
    >>> len(fig.axes) == len(_HISTOGRAM_PANELS), fig.axes[0].get_xlabel()
    (True, 'rise time $t_r$ [s]')
    """
    from ehsd.design.robust import PERCENTILES

    panels = _histogram_panels(check)
    cols = 3 if len(panels) <= 6 else 4
    rows = max(1, math.ceil(len(panels) / cols))
    fig = _new_figure(3.4 * cols, 3.0 * rows + 0.6)
    grid = fig.subplots(rows, cols, squeeze=False).ravel()
    for spare in grid[len(panels) :]:
        spare.remove()
    median = PERCENTILES.index(50.0)
    for ax, (name, label, scale, shown) in zip(grid, panels, strict=False):
        ax.set_xlabel(label)
        ax.set_ylabel("drives")
        ax.grid(True, linewidth=0.4, alpha=0.5)
        if name not in check.histograms:
            ax.text(
                0.5,
                0.5,
                "undefined on every drive",
                ha="center",
                va="center",
                transform=ax.transAxes,
                color="0.4",
            )
            continue
        counts, edges = (np.asarray(v, dtype=float) for v in check.histograms[name])
        edges = scale * edges
        unit = unit_suffix(shown)
        mid = scale * check.percentiles.get(name, [math.nan] * len(PERCENTILES))[median]
        filled = np.flatnonzero(counts)
        if filled.size == 1:
            # every drive in one bin (a figure that is 0 on all drives): a bar a reader
            # can see, and the value written out
            centre = 0.5 * (edges[filled[0]] + edges[filled[0] + 1])
            value = mid if math.isfinite(mid) else centre
            width = (edges[-1] - edges[0]) / 12
            ax.bar([value], [counts[filled[0]]], width=width, color="C0", alpha=0.6)
            # the bar at a quarter of the panel, its value right of it, inside the axes
            ax.set_xlim(value - 3 * width, value + 9 * width)
            ax.text(
                0.97,
                0.9,
                f"all {int(counts[filled[0]])} drives: {short(value)}{unit}",
                ha="right",
                va="top",
                transform=ax.transAxes,
                fontsize="small",
                color="0.25",
            )
            continue
        ax.stairs(counts, edges, fill=True, color="C0", alpha=0.6)
        ax.stairs(counts, edges, color="C0", linewidth=1.0)
        # small values (an overshoot of 1e-4 %) as a mantissa and a power of ten, so the
        # tick labels do not run into each other
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 4))
        ax.set_ylim(0.0, 1.3 * float(counts.max()))  # room above the bars for the legend
        if math.isfinite(mid):
            ax.axvline(
                mid, color="C3", linestyle="--", linewidth=1.0, label=f"median {short(mid)}{unit}"
            )
            ax.legend(loc="upper right", fontsize="small")
    stable = 100.0 * check.stable_fraction
    heading = title if title is not None else "Figures over the drives within tolerance"
    counted = "settled" if check.model == "nonlinear" else "stable"
    fig.suptitle(f"{heading}\n{check.samples} drives, {stable:.4g} % {counted}")
    return fig


def pareto_figure(front: ParetoFront, *, title: str | None = None) -> Figure:
    """Settling time against overshoot: the front of :func:`ehsd.pareto` over the sampled
    designs of the search box.

    The front is drawn as a staircase through the tuned design at each allowed
    overshoot, each point labelled with its speed-up over the uncorrected drive; grey dots
    are the sampled designs that meet every constraint but the overshoot, light ones the
    others that settle.

    Parameters
    ----------
    front
        The result of :func:`ehsd.pareto`.
    title
        Figure title.

    Examples
    --------
    >>> import ehsd
    >>> f = ehsd.pareto(ehsd.preset("paper"), levels=(0.0, 2.0), cloud=64)
    >>> fig = pareto_figure(f)
    >>> fig.axes[0].get_ylabel()
    'settling time $t_s$ [s]'
    """
    fig = _new_figure(7.0, 4.6)
    ax = fig.subplots()
    ts, over, ok = front.cloud_settling_time, front.cloud_overshoot, front.cloud_feasible
    shown = np.isfinite(ts) & np.isfinite(over)
    if np.any(shown & ~ok):
        ax.scatter(
            over[shown & ~ok], ts[shown & ~ok], s=6, color="0.85", label="sampled designs", lw=0
        )
    if np.any(shown & ok):
        ax.scatter(
            over[shown & ok],
            ts[shown & ok],
            s=8,
            color="0.45",
            lw=0,
            label="sampled, meet the other constraints",
        )
    fts, fov = front.settling_time, front.overshoot
    good = np.isfinite(fts) & np.isfinite(fov)
    top = float(np.nanmax(fts)) if np.any(np.isfinite(fts)) else 1.0
    ax.set_ylim(0.0, 2.5 * top)
    right = float(front.levels[-1]) if front.levels.size else 1.0
    ax.set_xlim(-0.02 * max(right, 1.0), 1.05 * max(right, 1.0))
    ax.set_xlabel(r"overshoot $\sigma$ [%]")
    ax.set_ylabel("settling time $t_s$ [s]")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    texts: list[tuple[float, float, str]] = []
    line = None
    if np.any(good):
        order = np.argsort(fov[good], kind="stable")
        x, y = fov[good][order], fts[good][order]
        levels = np.asarray(front.levels, dtype=float)[good][order]
        (line,) = ax.step(
            x, y, where="post", color="C3", lw=1.6, label="front (tuned at each level)"
        )
        ax.plot(x, y, "o", color="C3", ms=5)
        base = float(front.points[0].baseline.settling_time) if front.points else math.nan
        # levels whose optima a reader cannot tell apart (the same speed-up, within
        # 0.5 % of the axes) share one label, which names the levels
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        start = 0
        while start < x.size:
            stop = start + 1
            while (
                stop < x.size
                and abs(x[stop] - x[start]) <= 0.005 * (x1 - x0)
                and abs(y[stop] - y[start]) <= 0.005 * (y1 - y0)
                and f"{base / y[stop]:.3g}" == f"{base / y[start]:.3g}"
            ):
                stop += 1
            if math.isfinite(base) and y[start] > 0:
                text = f"{base / y[start]:.3g}×"
                if stop - start > 1:
                    text += f" (allowed {levels[start]:g}–{levels[stop - 1]:g} %)"
                texts.append((float(x[start]), float(y[start]), text))
            start = stop
    legend = ax.legend(loc="upper right", fontsize="small")
    heading = title if title is not None else "What each percent of overshoot buys"
    ax.set_title(f"{heading}\n{front.constraints.describe().split(', ', 1)[1]} (+1 above 0 %)")
    if texts:
        _place_labels(ax, texts, [*([line] if line is not None else []), legend], colour="C3")
    return fig


#: Where :func:`_place_labels` tries a label, in points from its point, and how it is
#: anchored: below-left first (a falling front leaves that quadrant free), then around.
_LABEL_SPOTS = (
    (-5, -5, "right", "top"),
    (5, -5, "left", "top"),
    (-5, 5, "right", "bottom"),
    (-7, 0, "right", "center"),
    (0, -8, "center", "top"),
    (5, 5, "left", "bottom"),
    (7, 0, "left", "center"),
    (0, 8, "center", "bottom"),
    (-5, -16, "right", "top"),
    (5, -16, "left", "top"),
    (-5, 16, "right", "bottom"),
    (5, 16, "left", "bottom"),
)


def _place_labels(
    ax: Axes,
    texts: Sequence[tuple[float, float, str]],
    obstacles: Sequence[Any],
    *,
    colour: str,
) -> None:
    """Label points without crossing a line, a marker, the legend or another label: each
    label goes to the first of :data:`_LABEL_SPOTS` that is free (else the first)."""
    from matplotlib.lines import Line2D
    from matplotlib.path import Path as MplPath
    from matplotlib.transforms import Bbox

    renderer = _renderer(ax.get_figure(root=True))  # type: ignore[arg-type]
    frame = ax.get_window_extent(renderer)
    paths, boxes = [], []
    for item in obstacles:
        if isinstance(item, Line2D):
            xy = item.get_transform().transform(np.asarray(item.get_xydata(), dtype=float))
            paths.append(MplPath(xy))
        else:
            boxes.append(item.get_window_extent(renderer))
    dpi = ax.get_figure(root=True).dpi  # type: ignore[union-attr]
    points = ax.transData.transform([(px, py) for px, py, _ in texts])
    marker = 5 * dpi / 72  # the front's markers, 5 pt across
    for cx, cy in points:
        boxes.append(Bbox.from_extents(cx - marker, cy - marker, cx + marker, cy + marker))
    for px, py, text in texts:
        chosen = None
        for dx, dy, ha, va in _LABEL_SPOTS:
            label = ax.annotate(
                text,
                (px, py),
                textcoords="offset points",
                xytext=(dx, dy),
                ha=ha,
                va=va,
                fontsize="small",
                color=colour,
                # legible over the sampled designs' dots
                bbox={"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8},
            )
            box = label.get_window_extent(renderer).padded(1.0)
            inside = (
                frame.x0 <= box.x0
                and box.x1 <= frame.x1
                and frame.y0 <= box.y0
                and box.y1 <= frame.y1
            )
            free = (
                inside
                and not any(box.overlaps(b) for b in boxes)
                and not any(p.intersects_bbox(box, filled=False) for p in paths)
            )
            if free or chosen is None:
                if chosen is not None:
                    chosen[0].remove()
                chosen = (label, box)
            else:
                label.remove()
            if free:
                break
        if chosen is not None:
            boxes.append(chosen[1])


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    """Two normalised transients a reader could not tell apart on a plot."""
    return bool(np.nanmax(np.abs(np.asarray(a) - np.asarray(b))) < 1e-2)


def choice_figure(choice: Choice, *, title: str | None = None) -> Figure:
    """The best transient of each kind of correction, overlaid (displacement against
    time, normalised by its steady state), with the settling band.

    Parameters
    ----------
    choice
        The result of :func:`ehsd.choose`.
    title
        Figure title.

    Examples
    --------
    >>> import ehsd
    >>> c = ehsd.choose(ehsd.preset("paper"), kinds=("none", "real-pd"))
    >>> fig = choice_figure(c)
    >>> [t.get_text().split(":")[0] for t in fig.axes[0].get_legend().get_texts()]
    ['real-pd', 'none', '±2 % band']

    Kinds whose best transients coincide share one curve and one entry
    (``"ideal-pd = pid = real-pd: ..."``).
    """
    fig = _new_figure(10.0, 4.8)
    ax = fig.subplots()
    t, ys = choice.transients()
    # transients a reader could not tell apart (within 1 % of y_ss) and equally feasible
    # are one curve with one entry, "ideal-pd = pid = real-pd", in the colour of the best
    groups: list[tuple[int, np.ndarray, list[Any]]] = []  # rank, curve, candidates
    for i, (cand, y) in enumerate(zip(choice.ranking, ys, strict=True)):
        if y is None:
            continue
        same = next(
            (g for g in groups if g[2][0].feasible == cand.feasible and _close(y, g[1])),
            None,
        )
        if same is None:
            groups.append((i, y, [cand]))
        else:
            same[2].append(cand)
    for i, y, cands in groups:
        times = [short(float(c.quality.settling_time)) for c in cands]
        shown = times[0] if len(set(times)) == 1 else f"{times[0]}–{max(times, key=float)}"
        names = [c.kind for c in cands]
        # two kinds a line: a long list of equal transients stays beside the axes
        label = " =\n".join(" = ".join(names[j : j + 2]) for j in range(0, len(names), 2))
        label += f": $t_s$ = {shown} s"
        if not cands[0].feasible:
            label += " (infeasible)"
        ax.plot(
            t,
            y,
            linestyle="-" if cands[0].feasible else ":",
            lw=2.2 if i == 0 else 1.4,
            color=f"C{i % 10}",
            label=label,
        )
    _draw_band(ax, [1.0], choice.band)
    ax.set_xlim(0.0, float(t[-1]))
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel("displacement $y / y_{ss}$ [-]")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    # beside the axes: with a dozen kinds a legend inside hides the rising curves
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small", frameon=False)
    heading = title if title is not None else "Best transient of each kind of correction"
    ax.set_title(f"{heading}\n{choice.constraints.describe()}")
    return fig


def render_figure(fig: Figure, fmt: str) -> bytes:
    """The figure as ``"png"`` (:data:`DPI`) or ``"svg"`` bytes, reproducibly (no date,
    fixed SVG ids).

    Parameters
    ----------
    fig
        The figure.
    fmt
        ``"png"`` or ``"svg"``.

    Raises
    ------
    ParameterError
        If ``fmt`` is another format.
    """
    return render_formats(fig, (fmt,))[fmt]


def render_formats(fig: Figure, formats: Sequence[str] = ("png", "svg")) -> dict[str, bytes]:
    """The figure in several formats; the layout is computed once, for the first.

    Parameters
    ----------
    fig
        The figure.
    formats
        Format names (``"png"``, ``"svg"``).

    Raises
    ------
    ParameterError
        If a format is not one of :data:`FIGURE_FORMATS`.
    """
    from matplotlib import rc_context

    for fmt in formats:
        if fmt not in FIGURE_FORMATS.values():
            raise ParameterError("format", fmt, " or ".join(FIGURE_FORMATS.values()))
    out: dict[str, bytes] = {}
    engine = fig.get_layout_engine()
    try:
        for fmt in formats:
            buffer = io.BytesIO()
            metadata = {"Date": None} if fmt == "svg" else None
            with rc_context({"svg.hashsalt": "ehsd"}):
                fig.savefig(buffer, format=fmt, dpi=DPI, metadata=metadata)
            out[fmt] = buffer.getvalue()
            # the positions found by the layout engine stay; do not search them again
            fig.set_layout_engine("none")
    finally:
        fig.set_layout_engine(engine)
    return out


def save_figure(fig: Figure, path: str | os.PathLike[str], *, what: str = "") -> Path:
    """Write ``fig`` atomically as PNG or SVG, chosen by the file name's ending.

    Parameters
    ----------
    fig
        The figure.
    path
        ``*.png`` (raster, :data:`DPI` dots per inch) or ``*.svg``.
    what
        How the user named the file (``"--plot"``), as the prefix of messages.

    Raises
    ------
    EhsdError
        If the ending is neither ``.png`` nor ``.svg``, the directory does not exist or
        the file cannot be written; an existing file is then left untouched.
    """
    p = check_output_path(path, what=what, suffixes=FIGURE_FORMATS)
    blob = render_figure(fig, FIGURE_FORMATS[p.suffix.lower()])
    return atomic_write(p, blob, what=what)
