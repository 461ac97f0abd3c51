"""Figures of the design tools: the best transient of each kind of correction
(:func:`choice_figure`), the Pareto front of settling time against overshoot
(:func:`pareto_figure`) and the histograms of a robustness check
(:func:`robust_histograms_figure`)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.compute.metrics import METRIC, in_view
from ehsd.report.figures.labels import place_labels
from ehsd.report.figures.rendering import new_figure
from ehsd.report.figures.responses import draw_band
from ehsd.report.text import short, unit_suffix

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ehsd.design.choice import Choice
    from ehsd.design.pareto import ParetoFront
    from ehsd.design.robust import RobustCheck

__all__ = ["choice_figure", "pareto_figure", "robust_histograms_figure"]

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
        The Monte Carlo drives' figures, as :func:`ehsd.check_robust` returns them.
    title
        The first line of the figure's title (default: the figures over the drives within
        tolerance); the second gives the number of drives and the share that counts.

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
    fig = new_figure(3.4 * cols, 3.0 * rows + 0.6)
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
        The front and its cloud of sampled designs (:func:`ehsd.pareto`).
    title
        The heading above the constraints (default: what each percent of overshoot buys).

    Examples
    --------
    >>> import ehsd
    >>> f = ehsd.pareto(ehsd.preset("paper"), levels=(0.0, 2.0), cloud=64)
    >>> fig = pareto_figure(f)
    >>> fig.axes[0].get_ylabel()
    'settling time $t_s$ [s]'
    """
    fig = new_figure(7.0, 4.6)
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
        place_labels(ax, texts, [*([line] if line is not None else []), legend], colour="C3")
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
        Every kind's best design and its transient, ranked (:func:`ehsd.choose`).
    title
        The heading above the constraints (default: the best transient of each kind of
        correction).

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
    fig = new_figure(10.0, 4.8)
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
    draw_band(ax, [1.0], choice.band)
    ax.set_xlim(0.0, float(t[-1]))
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel("displacement $y / y_{ss}$ [-]")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    # beside the axes: with a dozen kinds a legend inside hides the rising curves
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small", frameon=False)
    heading = title if title is not None else "Best transient of each kind of correction"
    ax.set_title(f"{heading}\n{choice.constraints.describe()}")
    return fig
