"""Figures of the frequency domain: the open loop's Bode diagram with its margins and the
closed-loop bandwidth, and the closed-loop poles in the complex plane."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ehsd.report.figures.rendering import new_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ehsd.design.study import FrequencyStudy

__all__ = ["bode_figure", "poles_figure"]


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
    fig = new_figure(7.6, 7.0)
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
    fig = new_figure(7.0, 5.2)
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
