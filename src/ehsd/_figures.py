r"""Figures of responses, for the command line and reports (matplotlib, Agg canvas).

This is the one module that draws.  It is imported lazily by the outer layers only; the
core never imports it.  Figures are built on :class:`matplotlib.figure.Figure` with the
Agg canvas, not through ``pyplot``, so no global state or GUI backend is involved.

Examples
--------
>>> import ehsd
>>> from ehsd._figures import step_figure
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
from typing import TYPE_CHECKING

import numpy as np

from ._errors import ParameterError
from ._io import atomic_write, check_output_path
from ._links import Link
from ._simulation import Response

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["FIGURE_FORMATS", "link_label", "save_figure", "step_figure"]

#: File name endings :func:`save_figure` writes, and matplotlib's format name of each.
FIGURE_FORMATS: dict[str, str] = {".png": "png", ".svg": "svg"}

#: Resolution of raster output [dots per inch].
DPI = 150

_UNIT_TEXT = {"": "", "s": " s", "1/s": " 1/s"}


def _number(x: float) -> str:
    return f"{x + 0.0:.4g}"


def link_label(link: Link) -> str:
    """The link's type and parameters with units, as a legend entry.

    Examples
    --------
    >>> from ehsd import IdealPD, NoLink
    >>> link_label(IdealPD(k=6, T=0.04)), link_label(NoLink())
    ('ideal-pd k = 6, T = 0.04 s', 'none')
    """
    parts = []
    for name, unit in link.UNITS.items():
        value = getattr(link, name)
        shown = _number(float(value)) if np.ndim(value) == 0 else str(np.asarray(value).tolist())
        parts.append(f"{name} = {shown}{_UNIT_TEXT.get(unit, ' ' + unit)}")
    return f"{link.kind} {', '.join(parts)}" if parts else link.kind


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
        if value is not None and math.isfinite(value) and value not in out:
            out.append(float(value))
    return out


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
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not responses:
        raise ParameterError("responses", "an empty list", "at least one (label, response)")
    curves = [(label, *_single(label, r)) for label, r in responses]
    levels = _levels(steady_state, len(curves))

    fig = Figure(figsize=(7.0, 6.5 if velocity else 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes: list[Axes]
    if velocity:
        top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
        axes = [top, bottom]
    else:
        axes = [fig.subplots()]
    ax = axes[0]
    for label, t, y, _ in curves:
        ax.plot(t, y, label=label, linewidth=1.4)
    for i, y_ss in enumerate(levels):
        lo, hi = sorted((y_ss * (1 - band), y_ss * (1 + band)))
        band_label = f"±{100 * band:g} % band" if i == 0 else None
        ax.axhspan(lo, hi, color="0.85", alpha=0.5, linewidth=0, zorder=0)
        ax.axhline(lo, color="0.45", linestyle="--", linewidth=0.8, label=band_label)
        ax.axhline(hi, color="0.45", linestyle="--", linewidth=0.8)
        ax.axhline(y_ss, color="0.45", linestyle=":", linewidth=0.8)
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
    fmt = FIGURE_FORMATS[p.suffix.lower()]
    buffer = io.BytesIO()
    metadata = {"Date": None} if fmt == "svg" else None
    fig.savefig(buffer, format=fmt, dpi=DPI, metadata=metadata)
    return atomic_write(p, buffer.getvalue(), what=what)
