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
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.compute.metrics import in_view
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

    from ehsd.design.choice import Choice
    from ehsd.design.robust import RobustCheck
    from ehsd.design.study import FrequencyStudy, InertiaStudy
    from ehsd.design.tuning import ParetoFront

__all__ = [
    "CHARACTER_COLOURS",
    "DPI",
    "FIGURE_FORMATS",
    "bode_figure",
    "choice_figure",
    "inertia_figure",
    "map_figure",
    "pareto_figure",
    "poles_figure",
    "render_figure",
    "render_formats",
    "robust_histograms_figure",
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
    return [cmap(x) for x in np.linspace(0.0, 0.85, n)] if n > 1 else [cmap(0.0)]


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

    Raises
    ------
    ParameterError
        If a curve has another length than ``t``.
    """
    t = np.asarray(t, dtype=float)
    fig = _new_figure(7.0, 4.6)
    ax = fig.subplots()
    colours = _colours(len(curves), colormap)
    drawn = 0
    for (label, y), colour in zip(curves, colours, strict=True):
        y = np.asarray(y, dtype=float)
        if y.shape != t.shape:
            raise ParameterError(f"curve {label!r}", f"shape {y.shape}", f"shape {t.shape}")
        if np.all(np.isnan(y)):
            continue
        ax.plot(t, y, label=label, linewidth=1.4, color=colour)
        drawn += 1
    for ts, colour in zip(settling or (), colours, strict=False):
        if ts is not None and math.isfinite(ts):
            ax.axvline(ts, color=colour, linestyle=":", linewidth=1.1)
    _draw_band(ax, _levels(steady_state, len(curves)), band)
    ax.set_xlim(0.0, float(t[-1]) if t.size else 1.0)
    ax.set_xlabel(r"time $t$ [s]")
    ax.set_ylabel(r"displacement $\Delta y$ [m]")
    ax.grid(True, linewidth=0.5, alpha=0.6)
    if drawn or ax.get_legend_handles_labels()[0]:
        ax.legend(loc="lower right", fontsize="small")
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


def map_figure(
    x: np.ndarray,
    y: np.ndarray,
    quality: StepQuality,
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
    if x.size >= 2 and y.size >= 2:
        ts = np.ma.masked_invalid(np.where(stable, quality.settling_time, np.nan).T)
        levels = _nice_levels(np.asarray(ts.filled(np.nan)), (1.0, 1.5, 2.0, 3.0, 5.0, 7.0))
        if levels:
            cs = ax.contour(x, y, ts, levels=levels, colors="0.15", linewidths=0.7)
            ax.clabel(cs, fmt=lambda v: f"{v:g} s", fontsize=7)
            handles.append(Line2D([], [], color="0.15", linewidth=0.7, label="settling time [s]"))
        ov = np.ma.masked_invalid(np.where(stable, quality.overshoot_percent, np.nan).T)
        levels = _nice_levels(np.asarray(ov.filled(np.nan)), (1.0, 2.0, 5.0))
        levels = [v for v in levels if v >= 0.1]
        if levels:
            cs = ax.contour(
                x, y, ov, levels=levels, colors="#b2182b", linewidths=0.8, linestyles="--"
            )
            ax.clabel(cs, fmt=lambda v: f"{v:g} %", fontsize=7)
            handles.append(
                Line2D(
                    [], [], color="#b2182b", linewidth=0.8, linestyle="--", label="overshoot [%]"
                )
            )
    if boundary is not None:
        bx, by = (np.asarray(v, dtype=float) for v in boundary)
        shown = np.where(np.isfinite(by), by, np.nan)
        if np.any(np.isfinite(shown)):
            (line,) = ax.plot(bx, shown, color="black", linewidth=2.0, label=boundary_label)
            handles.append(line)
    for (label, mx, my, marker), colour in zip(
        marks, ("#1a1a1a", "#2166ac", "#762a83", "#1b7837"), strict=False
    ):
        handles.append(
            ax.plot(
                [mx],
                [my],
                marker=marker,
                color=colour,
                markersize=14 if marker == "*" else 11,
                linestyle="none",
                markeredgecolor="white",
                markeredgewidth=1.0,
                label=label,
                zorder=5,
                clip_on=False,
            )[0]
        )
    ax.set_xlim(float(x[0]), float(x[-1]))
    top = _stable_top(y, stable, boundary)
    ax.set_ylim(float(y[0]), top)
    if top < float(y[-1]):
        # the rows cut off are all unstable: say so instead of drawing them
        ax.text(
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
    return fig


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
    t_in = np.asarray(study.t_in, dtype=float)
    ts = np.asarray(study.quality.settling_time, dtype=float)
    ov = np.asarray(study.quality.overshoot_percent, dtype=float)
    ts0 = float(study.reference.settling_time)
    ov0 = float(study.reference.overshoot_percent)
    t_min, tol = study.t_min, study.tolerance
    fig = _new_figure(7.0, 6.0)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    top.plot(t_in, ts, color="C0", linewidth=1.5, marker=".", markersize=4, label="real PD link")
    top.axhspan(ts0 * (1 - tol), ts0 * (1 + tol), color="0.85", alpha=0.6, linewidth=0)
    top.axhline(
        ts0,
        color="0.4",
        linestyle=":",
        linewidth=1.0,
        label=(
            f"ideal link (T_in = 0): {ts0:.3g} s, ±{100 * tol:g} % band"
            if math.isfinite(ts0)
            else "ideal link (T_in = 0): unstable"
        ),
    )
    bottom.plot(t_in, ov, color="C1", linewidth=1.5, marker=".", markersize=4)
    bottom.axhline(ov0, color="0.4", linestyle=":", linewidth=1.0)
    for ax in (top, bottom):
        ax.axvline(t_min, color="C3", linewidth=1.0)
        ax.axvline(0.1 * t_min, color="C3", linewidth=1.0, linestyle="--")
        if study.within_range and study.threshold > 0:
            ax.axvline(study.threshold, color="C2", linewidth=1.4)
        ax.grid(True, which="major", linewidth=0.4, alpha=0.5)
        ax.set_xscale("log")
    top.plot([], [], color="C3", linewidth=1.0, label=f"T_min = {t_min * 1e3:.3g} ms")
    top.plot([], [], color="C3", linewidth=1.0, linestyle="--", label="condition (3): 0.1·T_min")
    if study.within_range and study.threshold > 0:
        top.plot(
            [],
            [],
            color="C2",
            linewidth=1.4,
            label=f"threshold T_in = {study.threshold * 1e3:.3g} ms ({100 * tol:g} % change)",
        )
    unstable = ~np.asarray(study.quality.stable)
    if np.any(unstable):
        y0 = float(np.nanmin(ts)) if np.any(np.isfinite(ts)) else 0.0
        top.plot(
            t_in[unstable], np.full(int(unstable.sum()), y0), "x", color="C3", label="unstable"
        )
    top.set_ylabel(r"settling time $t_s$ [s]")
    bottom.set_ylabel(r"overshoot $\sigma$ [%]")
    bottom.set_xlabel(r"inertia of the link $T_{in}$ [s]")
    top.legend(loc="upper left", fontsize="small")
    top.set_xlim(float(t_in[0]), float(t_in[-1]))
    sec = top.secondary_xaxis("top", functions=(lambda v: v / t_min, lambda v: v * t_min))
    sec.set_xlabel(r"$T_{in}/T_{min}$ [-]")
    fig.suptitle(title if title is not None else "Inertia of the correcting link, condition (3)")
    return fig


def _at(omega: np.ndarray, values: np.ndarray, w: float) -> float:
    """``values`` interpolated at ``w`` in log ω."""
    return float(np.interp(math.log(w), np.log(omega), values))


def bode_figure(
    study: FrequencyStudy, labels: Sequence[str], *, title: str | None = None
) -> Figure:
    """Open-loop Bode diagram (|L| [dB], ∠L [deg] against ω [rad/s]) of several drives.

    Gain and phase margins are drawn as vertical bars at the phase and gain crossovers,
    the closed-loop −3 dB bandwidth as a dotted line.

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
                label=f"closed-loop −3 dB bandwidth {bw:.3g} rad/s",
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
    """Closed-loop poles in the complex plane (Re [1/s], Im [rad/s]), one marker per drive.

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
    markers = ("x", "o", "^", "s", "D")
    for i, label in enumerate(labels):
        p = rows[i][~np.isnan(rows[i].real)]
        ax.plot(
            p.real,
            p.imag,
            markers[i % len(markers)],
            color=f"C{i}",
            markersize=8,
            markerfacecolor="none" if markers[i % len(markers)] != "x" else None,
            markeredgewidth=1.6,
            linestyle="none",
            label=label,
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
    right = max(0.05 * reach, float(np.max(finite.real)) * 1.1 if finite.size else 0.0)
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


def robust_histograms_figure(check: RobustCheck, *, title: str | None = None) -> Figure:
    """Histograms of the figures of a design over Monte Carlo drives (one panel each).

    Draws settling time, rise time, overshoot, undershoot, velocity reversals and ITAE
    from :attr:`RobustCheck.histograms` (the stable drives), with the median as a dashed
    line; a figure that is undefined on every drive gets an empty panel saying so.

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
    >>> len(fig.axes), fig.axes[0].get_xlabel()
    (6, 'rise time $t_r$ [s]')
    """
    from ehsd.design.robust import PERCENTILES

    fig = _new_figure(10.0, 6.0)
    axes = fig.subplots(2, 3).ravel()
    median = PERCENTILES.index(50.0)
    for ax, (name, label) in zip(axes, _HISTOGRAM_PANELS.items(), strict=True):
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
        counts, edges = check.histograms[name]
        ax.stairs(counts, edges, fill=True, color="C0", alpha=0.6)
        ax.stairs(counts, edges, color="C0", linewidth=1.0)
        mid = check.percentiles.get(name, [math.nan] * len(PERCENTILES))[median]
        if math.isfinite(mid):
            ax.axvline(mid, color="C3", linestyle="--", linewidth=1.0, label=f"median {short(mid)}")
            ax.legend(loc="upper right", fontsize="small")
    stable = 100.0 * check.stable_fraction
    heading = title if title is not None else "Figures over the drives within tolerance"
    fig.suptitle(f"{heading}\n{check.samples} drives, {stable:.4g} % stable")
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
    if np.any(good):
        order = np.argsort(fov[good])
        x, y = fov[good][order], fts[good][order]
        ax.step(x, y, where="post", color="C3", lw=1.6, label="front (tuned at each level)")
        ax.plot(x, y, "o", color="C3", ms=5)
        base = float(front.points[0].baseline.settling_time) if front.points else math.nan
        for xi, yi in zip(x, y, strict=True):
            if math.isfinite(base) and yi > 0:
                ax.annotate(
                    f"{base / yi:.3g}×",
                    (xi, yi),
                    textcoords="offset points",
                    xytext=(4, 5),
                    fontsize="small",
                    color="C3",
                )
    top = float(np.nanmax(fts)) if np.any(np.isfinite(fts)) else 1.0
    ax.set_ylim(0.0, 2.5 * top)
    right = float(front.levels[-1]) if front.levels.size else 1.0
    ax.set_xlim(-0.02 * max(right, 1.0), 1.05 * max(right, 1.0))
    ax.set_xlabel(r"overshoot $\sigma$ [%]")
    ax.set_ylabel("settling time $t_s$ [s]")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.legend(loc="upper right", fontsize="small")
    heading = title if title is not None else "What each percent of overshoot buys"
    ax.set_title(f"{heading}\n{front.constraints.describe().split(', ', 1)[1]} (+1 above 0 %)")
    return fig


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
    """
    fig = _new_figure(7.5, 4.6)
    ax = fig.subplots()
    t, ys = choice.transients()
    drawn: list[tuple[str, np.ndarray, int]] = []  # kind, curve, how many lie on it
    for i, (cand, y) in enumerate(zip(choice.ranking, ys, strict=True)):
        if y is None:
            continue
        ts = float(cand.quality.settling_time)
        label = f"{cand.kind}: $t_s$ = {short(ts)} s" + ("" if cand.feasible else " (infeasible)")
        style: Any = "-" if cand.feasible else ":"
        # a transient on top of one already drawn (within 1 % of y_ss): dashed, each
        # with its own offset, so the curves beneath stay visible; the legend says so
        same = next((j for j, (_, other, _) in enumerate(drawn) if _close(y, other)), None)
        if same is not None:
            kind, other, count = drawn[same]
            drawn[same] = (kind, other, count + 1)
            style = (3.0 * count, (3.0, 3.0 * (count + 1)))
            label += f" (on {kind})"
        else:
            drawn.append((cand.kind, y, 1))
        ax.plot(
            t,
            y,
            linestyle=style,
            lw=2.2 if i == 0 else 1.4,
            color=f"C{i % 10}",
            label=label,
        )
    _draw_band(ax, [1.0], choice.band)
    ax.set_xlim(0.0, float(t[-1]))
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel("displacement $y / y_{ss}$ [-]")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.legend(loc="lower right", fontsize="small")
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
