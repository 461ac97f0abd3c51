"""Room for what a figure marks: markers kept wholly inside the axes, and labels placed
where they cross no line, marker, legend or other label (else left out).

Positions are those of a layout pass (:func:`layout_renderer`), in display coordinates,
as they will be written.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["LABEL_SPOTS", "drop_colliding", "layout_renderer", "make_room", "place_labels"]


def layout_renderer(fig: Figure) -> Any:
    """The figure's renderer after a layout pass (positions as they will be written).

    Parameters
    ----------
    fig
        The figure, on the Agg canvas.
    """
    fig.draw_without_rendering()
    return fig.canvas.get_renderer()  # type: ignore[attr-defined]


def make_room(ax: Axes, marks: Sequence[Any]) -> None:
    """Widen the axes' limits so each marker lies wholly inside them (a design at T = 0 or
    at the grid's edge is not cut in half).

    Parameters
    ----------
    ax
        The axes.
    marks
        The markers (one-point :class:`~matplotlib.lines.Line2D`).
    """
    layout_renderer(ax.get_figure(root=True))  # type: ignore[arg-type]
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


def drop_colliding(ax: Axes, labels: Sequence[Any], obstacles: Sequence[Any]) -> None:
    """Remove the labels that would overlap another label, an obstacle (a line, a
    marker, a text) or the axes' edge, keeping the first of any two.

    Parameters
    ----------
    ax
        The axes.
    labels
        The texts, in order of precedence.
    obstacles
        What a label may not touch: lines (by their path) and other artists (by their
        extent).
    """
    from matplotlib.lines import Line2D
    from matplotlib.path import Path as MplPath

    if not labels:
        return
    renderer = layout_renderer(ax.get_figure(root=True))  # type: ignore[arg-type]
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


#: Where :func:`place_labels` tries a label, in points from its point, and how it is
#: anchored: below-left first (a falling front leaves that quadrant free), then around.
LABEL_SPOTS = (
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


def place_labels(
    ax: Axes,
    texts: Sequence[tuple[float, float, str]],
    obstacles: Sequence[Any],
    *,
    colour: str,
) -> None:
    """Label points without crossing a line, a marker, the legend or another label: each
    label goes to the first of :data:`LABEL_SPOTS` that is free (else the first).

    Parameters
    ----------
    ax
        The axes.
    texts
        ``(x, y, text)`` per label, in data coordinates.
    obstacles
        Lines (by their path) and other artists (the legend: by their extent).
    colour
        The labels' colour.
    """
    from matplotlib.lines import Line2D
    from matplotlib.path import Path as MplPath
    from matplotlib.transforms import Bbox

    renderer = layout_renderer(ax.get_figure(root=True))  # type: ignore[arg-type]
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
        for dx, dy, ha, va in LABEL_SPOTS:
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
