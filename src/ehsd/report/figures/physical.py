r"""Figures of the physical drive: where the linear study holds (matplotlib).

Two figures of :class:`~ehsd.design.saturation.AmplitudeStudy`, drawn like the others of
:mod:`ehsd.report.figures` (Agg canvas, no ``pyplot``, every axis with its quantity and
unit):

* :func:`amplitude_figure`: settling time and overshoot against the step's height ΔU (log
  scale), the linear model's figures as horizontal lines (they do not depend on ΔU), the
  physical drive's as curves, for the uncorrected drive and the link, with each one's
  linear range of ΔU (current command within :math:`\pm I_{max}`) and the largest step for
  which the linear figures hold;
* :func:`amplitude_responses_figure`: the four responses at the configured step (linear
  and physical, uncorrected and corrected) over the physical drive's whole span and on a
  log time axis, where the linear model's tens of milliseconds and the rate-limited
  seconds are both readable.

An outer layer, like :mod:`ehsd.report.figures`: the core never imports it.

Examples
--------
>>> import ehsd
>>> from ehsd.design.saturation import amplitude_study
>>> from ehsd.model.physical import derive, physical_preset
>>> physical = physical_preset("paper")
>>> study = amplitude_study(physical, derive(physical).drive, ehsd.RealPD(k=6, T=0.04),
...                         points=5)
>>> fig = amplitude_figure(study, labels=("none", "real-pd k = 6, T = 0.04 s"))
>>> [ax.get_xscale() for ax in fig.axes[:2]]
['log', 'log']
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.errors import ParameterError
from ehsd.report.conclusions import volts
from ehsd.report.figures.rendering import new_figure
from ehsd.report.figures.responses import draw_band
from ehsd.report.text import sig

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ehsd.compute.nonlinear import NonlinearFigures
    from ehsd.design.saturation import AmplitudeStudy

__all__ = ["amplitude_figure", "amplitude_responses_figure"]

#: Colour of the uncorrected drive and of the link, as in the study's other figures.
_COLOURS = ("C0", "C1")
#: Markers of the physical drive's sweep: hollow circles (uncorrected) around filled
#: squares (the link), so that coinciding points show both.
_MARKERS = (("o", 6.5, "none"), ("s", 3.5, None))


def _mark_step(
    axes: Sequence[Axes],
    value: float,
    lower: float,
    *,
    colour: str,
    linestyle: str,
    text: str,
    none: str,
) -> None:
    """A step height ΔU as a vertical line on every panel, named in the legend; a value
    of 0 (none) or below the view only in the legend."""
    if value > 0 and value >= lower:
        for ax in axes:
            ax.axvline(value, color=colour, linestyle=linestyle, linewidth=1.3)
        label = f"{text} {volts(value)}"
    elif value > 0:
        label = f"{text} {volts(value)} (left of the view)"
    else:
        label = none
    axes[0].plot([], [], color=colour, linestyle=linestyle, linewidth=1.3, label=label)


def _check_labels(labels: Sequence[str]) -> None:
    """Refuse legend names other than two: the uncorrected drive's and the link's."""
    if len(labels) != 2:
        raise ParameterError("labels", f"{len(labels)} names", "two: uncorrected and link")


def amplitude_figure(
    study: AmplitudeStudy,
    *,
    labels: Sequence[str],
    k_yu: float | None = None,
    title: str | None = None,
) -> Figure:
    r"""Settling time [s] and overshoot [%] against the step's height ΔU [V] (log scale).

    Parameters
    ----------
    study
        The amplitude study (:func:`ehsd.design.saturation.amplitude_study`).
    labels
        Names of the uncorrected drive and of the link in the legend.
    k_yu
        Transfer coefficient by the control signal [m/V]: a second x axis gives the
        commanded displacement :math:`\Delta y = k_{yu}\Delta U` [mm] (none if None).
    title
        Figure title.

    Raises
    ------
    ParameterError
        If ``labels`` does not name two drives.
    """
    _check_labels(labels)
    du = np.abs(np.asarray(study.steps, dtype=float))
    tol = study.tolerance
    fig = new_figure(7.0, 7.6)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    runs: tuple[tuple[dict[str, float], NonlinearFigures], ...] = (
        (study.linear_baseline, study.baseline),
        (study.linear_corrected, study.corrected),
    )
    for (linear, nonlinear), name, colour, (marker, size, face) in zip(
        runs, labels, _COLOURS, _MARKERS, strict=True
    ):
        ts_lin = linear["settling_time"]
        top.axhspan(ts_lin * (1 - tol), ts_lin * (1 + tol), color=colour, alpha=0.13, lw=0)
        top.axhline(
            ts_lin,
            color=colour,
            linestyle="--",
            linewidth=1.1,
            label=f"{name}, linear model: t_s = {sig(ts_lin)} s (±{100 * tol:g} % shaded)",
        )
        bottom.axhline(linear["overshoot"], color=colour, linestyle="--", linewidth=1.1)
        style: dict[str, Any] = {
            "color": colour,
            "marker": marker,
            "markersize": size,
            "markerfacecolor": face if face is not None else colour,
            "linewidth": 1.5,
        }
        top.plot(du, nonlinear.settling_time, label=f"{name}, physical drive", **style)
        bottom.plot(du, nonlinear.overshoot, **style)
    # an eighth of a decade to spare at each end: the end points' markers are not cut
    lower = float(du[0]) / 1.33
    top.set_xlim(lower, float(du[-1]) * 1.33)
    top.set_xscale("log")
    top.set_yscale("log")
    marks = (
        (study.range_baseline, study.holds_baseline, labels[0], _COLOURS[0]),
        (study.range_corrected, study.holds_corrected, labels[1], _COLOURS[1]),
    )
    for linear_range, holds, name, colour in marks:
        _mark_step(
            (top, bottom),
            linear_range,
            lower,
            colour=colour,
            linestyle=":",
            text=f"{name}: current within ±I_max up to",
            none=f"{name}: current beyond ±I_max at every step",
        )
        _mark_step(
            (top, bottom),
            holds,
            lower,
            colour=colour,
            linestyle="-.",
            text=f"{name}: linear figures hold ({100 * tol:g} %) up to",
            none=f"{name}: linear figures hold ({100 * tol:g} %) at no step",
        )
    for ax in (top, bottom):
        ax.grid(True, which="major", linewidth=0.4, alpha=0.5)
    top.set_ylabel(r"settling time $t_s$ [s]")
    bottom.set_ylabel(r"overshoot $\sigma$ [%]")
    bottom.set_xlabel(r"step of the control voltage $\Delta U$ [V]")
    if k_yu is not None and k_yu > 0:
        scale = 1e3 * k_yu
        sec = top.secondary_xaxis("top", functions=(lambda u: u * scale, lambda y: y / scale))
        sec.set_xlabel(r"commanded displacement $\Delta y = k_{yu}\Delta U$ [mm]")
    fig.legend(
        *top.get_legend_handles_labels(),
        loc="outside lower center",
        ncols=1,
        fontsize="small",
    )
    fig.suptitle(
        title
        if title is not None
        else "Where the linear study holds: settling time and overshoot against ΔU"
    )
    return fig


def amplitude_responses_figure(
    study: AmplitudeStudy,
    *,
    labels: Sequence[str],
    steady_state: float,
    band: float = 0.02,
    linear: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    title: str | None = None,
) -> Figure:
    r"""The four responses at the configured step: :math:`\Delta y` [m] against
    :math:`t` [s], over the whole span and on a log time axis.

    Parameters
    ----------
    study
        The amplitude study (:func:`ehsd.design.saturation.amplitude_study`).
    labels
        The legend's two names: the uncorrected drive's, then the link's.
    steady_state
        The commanded displacement :math:`y_{ss}` [m], with the settling band around it.
    band
        Half-width of the settling band as a fraction of :math:`y_{ss}`.
    linear
        ``(t, y_uncorrected, y_corrected)``: the linear responses at the same step on a
        finer grid from 0 (the study's), used where they are finer than ``study.t`` (the
        first part of the log time axis).
    title
        Figure title.

    Raises
    ------
    ParameterError
        If ``labels`` holds another number of names than two.
    """
    _check_labels(labels)
    t = np.asarray(study.t, dtype=float)
    y = np.asarray(study.y, dtype=float)
    lin_t = [t, t]
    lin_y = [y[0], y[1]]
    if linear is not None:
        t_fine = np.asarray(linear[0], dtype=float)
        later = t > t_fine[-1]
        joined = np.concatenate([t_fine, t[later]])
        lin_t = [joined, joined]
        lin_y = [
            np.concatenate([np.asarray(linear[1 + i], dtype=float), y[i][later]]) for i in (0, 1)
        ]
    ts = (
        study.linear_baseline["settling_time"],
        study.linear_corrected["settling_time"],
        float(np.asarray(study.baseline.settling_time)[-1]),
        float(np.asarray(study.corrected.settling_time)[-1]),
    )
    # the link's physical response may lie on the uncorrected one: drawn thin on top of
    # a wide, pale uncorrected curve, both stay visible
    same = bool(np.max(np.abs(y[3] - y[2])) <= 1e-3 * abs(steady_state))
    curves = (
        (f"{labels[0]}, linear model", lin_t[0], lin_y[0], _COLOURS[0], "--", 1.4, 1.0),
        (f"{labels[1]}, linear model", lin_t[1], lin_y[1], _COLOURS[1], "--", 1.4, 1.0),
        (f"{labels[0]}, physical drive", t, y[2], _COLOURS[0], "-", 4.0, 0.45),
        (
            f"{labels[1]}, physical drive" + (" (on the uncorrected curve)" if same else ""),
            t,
            y[3],
            _COLOURS[1],
            "-",
            1.4,
            1.0,
        ),
    )
    fig = new_figure(7.0, 8.0)
    full, logt = fig.subplots(2, 1)
    for i, (label, tt, yy, colour, ls, lw, alpha) in enumerate(curves):
        shown = f"{label}: t_s = {sig(ts[i])} s" if math.isfinite(ts[i]) else label
        full.plot(tt, yy, color=colour, linestyle=ls, linewidth=lw, alpha=alpha, label=shown)
        positive = tt > 0
        logt.plot(tt[positive], yy[positive], color=colour, linestyle=ls, linewidth=lw, alpha=alpha)
        if math.isfinite(ts[i]) and ts[i] > 0:
            for ax in (full, logt):
                ax.axvline(ts[i], color=colour, linestyle=":", linewidth=1.0)
    full.plot([], [], color="0.3", linestyle=":", linewidth=1.0, label="settling (dotted)")
    for ax in (full, logt):
        draw_band(ax, [steady_state], band)
        ax.set_ylabel(r"displacement $\Delta y$ [m]")
        ax.grid(True, which="major", linewidth=0.4, alpha=0.5)
    full.set_xlim(0.0, float(t[-1]))
    full.set_xlabel(r"time $t$ [s]")
    full.set_title("whole span", fontsize="medium")
    # from a twentieth of the fastest settling time: before it no curve has left zero
    first = min(float(tt[tt > 0][0]) for _, tt, *_ in curves)
    fastest = min((v for v in ts if math.isfinite(v) and v > 0), default=first)
    logt.set_xscale("log")
    logt.set_xlim(max(first, 0.05 * fastest), float(t[-1]))
    logt.set_xlabel(r"time $t$ [s] (log scale)")
    logt.set_title("log time: both time scales", fontsize="medium")
    fig.legend(
        *full.get_legend_handles_labels(), loc="outside lower center", ncols=1, fontsize="small"
    )
    fig.suptitle(
        title
        if title is not None
        else f"Step response at ΔU = {volts(study.configured)}: linear model and physical drive"
    )
    return fig
