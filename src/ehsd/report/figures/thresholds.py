"""Figures of a time of the link against the transient: settling time and overshoot over
the link's inertia T_in (condition (3)) and over the digital link's sample time T_s, each
with its reference's band, its threshold, T_min and 0.1·T_min."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ehsd.report.figures.rendering import new_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ehsd.design.sampling import SamplingStudy
    from ehsd.design.study import InertiaStudy

__all__ = ["inertia_figure", "sampling_figure"]


def inertia_figure(study: InertiaStudy, *, title: str | None = None) -> Figure:
    """Settling time [s] and overshoot [%] against the link's inertia T_in [s] (log scale).

    The ideal link's settling time with its ±tolerance band, the threshold T_in, T_min and
    condition (3)'s bound 0.1·T_min are marked.

    Parameters
    ----------
    study
        The inertia study of :func:`ehsd.design.study.run_study`.
    title
        Figure title (default: the inertia of the correcting link, condition (3)).
    """
    heading = title if title is not None else "Inertia of the correcting link, condition (3)"
    return _threshold_figure(study.t_in, study, "T_in", "real PD link", heading)


def sampling_figure(study: SamplingStudy, *, title: str | None = None) -> Figure:
    """Settling time [s] and overshoot [%] of the digital link against its sample time
    T_s [s] (log scale): the twin of :func:`inertia_figure`, with the continuous link as
    the reference and the discretisation named in the legend.

    Parameters
    ----------
    study, title
        The sampling study of :func:`ehsd.design.study.run_study`, and the figure's title
        (default: the digital link, its sample time).
    """
    from ehsd.design.sampling import METHOD_NAMES

    how = METHOD_NAMES[study.method] + (", delay" if study.delay else ", held output")
    heading = title if title is not None else "The digital link: its sample time"
    return _threshold_figure(study.sample_times, study, "T_s", f"digital link ({how})", heading)


#: The texts of each time of the link: the reference's legend entry, the x axis, the
#: ratio's axis above and the bound 0.1·T_min's legend entry.
_TEXTS = {
    "T_in": (
        "ideal link (T_in = 0)",
        r"inertia of the link $T_{in}$ [s]",
        r"$T_{in}/T_{min}$ [-]",
        "condition (3): 0.1·T_min",
    ),
    "T_s": ("continuous link", r"sample time $T_s$ [s]", r"$T_s/T_{min}$ [-]", "0.1·T_min"),
}


def _threshold_figure(
    times: np.ndarray,
    study: InertiaStudy | SamplingStudy,
    symbol: str,
    curve: str,
    title: str,
) -> Figure:
    """Settling time and overshoot against a time of the link (log scale), with the
    reference's ±tolerance band, the threshold, T_min and 0.1·T_min marked."""
    x = np.asarray(times, dtype=float)
    quality, ref = study.quality, study.reference
    threshold = study.threshold if study.within_range else 0.0
    t_min, tol = study.t_min, study.tolerance
    reference, axis, ratio, bound = _TEXTS[symbol]
    ts = np.asarray(quality.settling_time, dtype=float)
    ov = np.asarray(quality.overshoot_percent, dtype=float)
    ts0 = float(ref.settling_time)
    ov0 = float(ref.overshoot_percent)
    fig = new_figure(7.0, 6.0)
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
