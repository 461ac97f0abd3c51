"""The figure base: a new figure on the Agg canvas, and its bytes as PNG or SVG.

Every figure of :mod:`ehsd.report.figures` starts as :func:`new_figure` (a
:class:`matplotlib.figure.Figure` with the Agg canvas and the constrained layout, not
through ``pyplot``, so no global state or GUI backend is involved) and ends as
:func:`render_formats` (reproducible bytes: no date, fixed SVG ids) or :func:`save_figure`
(a file written atomically).
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ehsd.errors import ParameterError
from ehsd.report.files import atomic_write, check_output_path

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["DPI", "FIGURE_FORMATS", "new_figure", "render_figure", "render_formats", "save_figure"]

#: File name endings :func:`save_figure` writes, and matplotlib's format name of each.
FIGURE_FORMATS: dict[str, str] = {".png": "png", ".svg": "svg"}

#: Resolution of raster output [dots per inch].
DPI = 150


def new_figure(width: float, height: float) -> Figure:
    """An empty figure of ``width`` × ``height`` inches on the Agg canvas, with the
    constrained layout.

    Parameters
    ----------
    width, height
        The figure's size [in].
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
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
