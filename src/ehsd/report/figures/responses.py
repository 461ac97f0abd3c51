r"""Figures of responses over time: step responses, families of transients on a common
grid, and the physical drive's nonlinear step response over its linear one.

Every axis names its quantity and unit; legends name the parameter values
(:func:`ehsd.report.text.link_label`).  :func:`draw_band` (the settling band around a
steady value) is shared with the other figures that draw a transient.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.compute.simulation import Response
from ehsd.errors import ParameterError
from ehsd.report.figures.rendering import new_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ehsd.compute.nonlinear import NonlinearResponse

__all__ = ["draw_band", "nonlinear_figure", "step_figure", "transient_figure"]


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


def draw_band(ax: Axes, levels: Sequence[float], band: float) -> None:
    r"""The settling band :math:`y_{ss}(1 \pm \text{band})` around each of ``levels``:
    shaded, its edges dashed (the first named in the legend), the level itself dotted.

    Parameters
    ----------
    ax
        The axes to draw on.
    levels
        The steady values [m] (or normalised ones).
    band
        Half-width of the band as a fraction of each level (0.02 = 2 %).
    """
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

    fig = new_figure(7.0, 6.5 if velocity else 4.5)
    axes: list[Axes]
    if velocity:
        top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
        axes = [top, bottom]
    else:
        axes = [fig.subplots()]
    ax = axes[0]
    for label, t, y, _ in curves:
        ax.plot(t, y, label=label, linewidth=1.4)
    draw_band(ax, levels, band)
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
    fig = new_figure(7.0, 4.6)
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
    draw_band(ax, _levels(steady_state, len(curves)), band)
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
    fig = new_figure(7.0 if len(spans) == 1 else 11.0, 7.5)
    grid = np.asarray(
        fig.subplots(3, len(spans), sharex="col", height_ratios=(2, 1, 1), squeeze=False)
    )
    for col, span in enumerate(spans):
        top, mid, bottom = grid[:, col]
        top.plot(t, dy, label="nonlinear (physical drive)", linewidth=1.4, color="C0")
        if linear is not None:
            tl, yl, _ = _single("linear", linear)
            top.plot(tl, yl, label="linear model", linewidth=1.2, color="C1", linestyle="--")
        draw_band(top, [aim], band)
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
