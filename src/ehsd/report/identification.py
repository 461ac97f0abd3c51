"""The report of an identification (``ehsd identify --report DIR``): what a test engineer
files.

``report.html`` (self-contained: the figures embedded as PNG) with the parameter table
and its intervals, each file's fit and residual test, the warnings, and the figures:
for each log the measured and simulated positions with the residual below them, and the
residuals' autocorrelation and cross-correlation with the command against their 99 %
bands (MATLAB's ``compare`` and ``resid``); for a frequency response, the Bode diagram
of the measurement and the model, with the coherence.  Beside it each figure as PNG and
SVG, each file's curves as CSV (``data/``), ``identification.json`` and
``identified.toml``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ehsd.identification.api import Curve, Identification
from ehsd.model.parameters import DRIVE_UNITS
from ehsd.report.data import csv_text, json_text
from ehsd.report.figures.rendering import new_figure, render_formats
from ehsd.report.files import write_directory
from ehsd.report.html import Table, code, data_uri, render
from ehsd.report.text import bound_text, fmt, link_label

__all__ = ["identification_files", "write_identification_report"]


def _time_figure(curve: Curve) -> Any:
    """Measured and simulated position, and the residual, against time."""
    fig = new_figure(7.0, 4.2)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(2.2, 1))
    y0 = float(curve.measured[0])
    top.plot(curve.x, 1e3 * (curve.measured - y0), color="0.55", lw=1.2, label="measured")
    top.plot(curve.x, 1e3 * (curve.model - y0), color="C0", lw=1.0, label="model")
    top.set_ylabel("Δy [mm]")
    top.legend(loc="best", frameon=False)
    top.grid(alpha=0.3)
    bottom.plot(curve.x, 1e6 * (curve.measured - curve.model), color="C3", lw=0.6)
    bottom.set_ylabel("residual [µm]")
    bottom.set_xlabel("t [s]")
    bottom.grid(alpha=0.3)
    return fig


def _residual_figure(curve: Curve) -> Any:
    """The residuals' autocorrelation and cross-correlation with the command, with their
    99 % bands."""
    test = curve.test
    assert test is not None
    fig = new_figure(7.0, 2.8)
    left, right = fig.subplots(1, 2)
    for ax, lags, values, band, title in (
        (left, test.lags, test.auto, test.auto_band, "autocorrelation of the residuals"),
        (right, test.cross_lags, test.cross, test.cross_band, "cross-correlation with u"),
    ):
        ax.axhspan(-band, band, color="C0", alpha=0.15, lw=0, label="99 % band")
        ax.vlines(lags, 0, values, color="C0", lw=1.2)
        ax.plot(lags, values, "o", color="C0", ms=3)
        ax.axhline(0, color="0.3", lw=0.6)
        ax.set_xlabel("lag [samples]")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
    left.set_ylim(min(-0.2, 1.2 * float(np.min(test.auto[1:]))), 1.05)
    left.legend(loc="upper right", frameon=False, fontsize=8)
    return fig


def _bode_figure(curve: Curve) -> Any:
    """The measured response (points) and the model (line), with the coherence."""
    fig = new_figure(7.0, 5.0)
    rows = 3 if curve.coherence is not None else 2
    axes = fig.subplots(rows, 1, sharex=True, height_ratios=(2, 2, 1)[:rows])
    f, H, W = curve.x, curve.measured, curve.model
    axes[0].semilogx(f, 20 * np.log10(np.abs(H)), "o", ms=3, color="0.45", label="measured")
    axes[0].semilogx(f, 20 * np.log10(np.abs(W)), color="C0", label="model")
    axes[0].set_ylabel("|Y/U| [dB re 1 m/V]")
    axes[0].legend(loc="lower left", frameon=False)
    phase = np.degrees(np.unwrap(np.angle(H)))
    model_phase = np.degrees(np.unwrap(np.angle(W)))
    axes[1].semilogx(f, phase, "o", ms=3, color="0.45")
    axes[1].semilogx(f, model_phase, color="C0")
    axes[1].set_ylabel("phase [deg]")
    if curve.coherence is not None:
        axes[2].semilogx(f, curve.coherence, color="C2")
        axes[2].set_ylim(0, 1.05)
        axes[2].set_ylabel("coherence")
    axes[-1].set_xlabel("f [Hz]")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
    return fig


def _name(index: int, curve: Curve) -> str:
    return f"{index + 1}-{Path(curve.path).stem}"


def _tables(result: Identification) -> tuple[Table, Table]:
    rows = []
    profiled = result.profiled
    for name, start, value, low, high in zip(
        result.names, result.start, result.values, result.low, result.high, strict=True
    ):
        flag = "not determined" if name in result.unidentifiable else ""
        j = result.names.index(name)
        profile = "–"
        if name in profiled:
            lo, hi = float(result.profile_low[j]), float(result.profile_high[j])  # type: ignore[index]
            profile = f"{bound_text(lo)} … {bound_text(hi)}"
        rows.append([
            code(name), fmt(start), fmt(value, 5), f"{fmt(low, 5)} … {fmt(high, 5)}",
            fmt(50.0 * (high - low) / value, 2), profile, DRIVE_UNITS[name] or "–", flag,
        ])  # fmt: skip
    parameters = Table(
        [
            "parameter",
            "configured",
            "estimate",
            "95 % interval (Wald)",
            "± %",
            "95 % interval (profile)",
            "unit",
            "",
        ],
        rows,
        numeric=[False, True, True, True, True, True, False, False],
        classes=["unstable" if r[-1] else "" for r in rows],
    )
    experiments = Table(
        ["file", "", "samples", "fit [%]", "residuals"],
        [
            [
                e.path,
                "held out" if e.held_out else "fitted",
                str(e.samples),
                f"{e.fit_percent:.3f}",
                e.verdict or "–",
            ]
            for e in result.experiments
        ],
        numeric=[False, False, True, True, False],
    )
    return parameters, experiments


def identification_files(result: Identification, title: str) -> dict[str, bytes | str]:
    """Every file of the report, by its path in the directory."""
    files: dict[str, bytes | str] = {}
    figures: list[dict[str, Any]] = []
    for index, curve in enumerate(result.curves):
        name = _name(index, curve)
        if curve.kind == "log":
            made = [(f"{name}-compare", _time_figure(curve), "measured and simulated position")]
            made.append((f"{name}-resid", _residual_figure(curve), "residual test"))
            header = ["t_s", "u_V", "y_m", "y_model_m", "residual_m"]
            columns = [curve.x, curve.command, curve.measured, curve.model,
                       curve.measured - curve.model]  # fmt: skip
        else:
            made = [(f"{name}-bode", _bode_figure(curve), "Bode diagram, measured and model")]
            header = ["f_Hz", "mag_dB", "phase_deg", "model_mag_dB", "model_phase_deg"]
            columns = [
                curve.x, 20 * np.log10(np.abs(curve.measured)),
                np.degrees(np.angle(curve.measured)), 20 * np.log10(np.abs(curve.model)),
                np.degrees(np.angle(curve.model)),
            ]  # fmt: skip
        files[f"data/{name}.csv"] = csv_text(header, columns)[0]
        for fig_name, fig, what in made:
            rendered = render_formats(fig)
            files[f"figures/{fig_name}.png"] = rendered["png"]
            files[f"figures/{fig_name}.svg"] = rendered["svg"]
            held = " (held out)" if curve.held_out else ""
            figures.append({
                "name": fig_name, "uri": data_uri(rendered["png"]), "number": len(figures) + 1,
                "caption": f"{curve.path}{held}: {what}", "data": f"data/{name}.csv",
            })  # fmt: skip
    parameters, experiments = _tables(result)
    files["report.html"] = render(
        "identify.html.j2", title=title, result=result, parameters=parameters,
        experiments=experiments, figures=figures, link=link_label(result.config.link),
    )  # fmt: skip
    files["identification.json"] = json_text(result.to_dict())
    files["identified.toml"] = result.toml()
    return files


def write_identification_report(result: Identification, target: Path) -> Path:
    """Write the report into ``target`` (created or replaced as a whole)."""
    files = identification_files(result, "Identification of the drive")
    return write_directory(target, files, what="the identification report")
