"""The limits a new user should see beside the figures: the largest stable gain next to
the rule of thumb (``derive``, ``simulate``, ``tune``), and what the linear model asks of
the valve against what a real valve gives (``tune``'s costs, ``simulate``'s travel)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import ehsd
from ehsd.config.document import Config
from ehsd.report.text import fmt, gain_limit_text

__all__ = [
    "gain_limit_line",
    "gain_limit_record",
    "travel_warning",
    "valve_excess",
    "valve_limits",
    "valve_note",
]


def gain_limit_line(drive: ehsd.DriveParameters, link: ehsd.Link) -> str:
    """The largest stable gain of ``link`` on ``drive`` beside the rule of thumb, one line
    (:func:`ehsd.compute.stability.gain_limit`)."""
    from ehsd.compute.stability import gain_limit  # the kernels: only when it is used

    return gain_limit_text(gain_limit(drive, link))


def gain_limit_record(drive: ehsd.DriveParameters, link: ehsd.Link) -> dict[str, Any]:
    """The same for JSON: ``largest_stable_k``, ``rule_of_thumb_k``, ``rule_of_thumb``
    (:meth:`ehsd.compute.stability.GainLimit.record`)."""
    from ehsd.compute.stability import gain_limit

    return gain_limit(drive, link).record()


def valve_limits(cfg: Config) -> tuple[float, float, str]:
    """The largest current and flow the valve gives [A], [m³/s], and where they come
    from: the physical sections' ``I_max`` and ``Q_max``, else a typical servo valve's
    :data:`~ehsd.compute.costs.TYPICAL_I_MAX` with the flow ``k_Qi·I_max`` it gives."""
    from ehsd.compute.costs import TYPICAL_I_MAX

    if cfg.physical is not None:
        return float(cfg.physical.I_max), float(cfg.physical.Q_max), "configured"
    return TYPICAL_I_MAX, TYPICAL_I_MAX * float(cfg.drive.k_Qi), "typical"


def valve_excess(cfg: Config, costs: Mapping[str, Any]) -> dict[str, Any]:
    """Which of the linear peak current and flow of ``costs`` (a
    :meth:`~ehsd.compute.costs.Costs.record`) exceed what the valve gives
    (:func:`valve_limits`), for JSON: ``I_max``, ``Q_max``, ``limits_from``
    (``"configured"`` or ``"typical"``), ``current_exceeds``, ``flow_exceeds``."""
    i_max, q_max, origin = valve_limits(cfg)
    current, flow = costs["valve_peak_current"], costs["valve_peak_flow"]
    return {
        "I_max": i_max,
        "Q_max": q_max,
        "limits_from": origin,
        "current_exceeds": bool(math.isfinite(current) and current > i_max),
        "flow_exceeds": bool(math.isfinite(flow) and flow > q_max),
    }


def valve_note(cfg: Config, excess: Mapping[str, Any], peaks: Mapping[str, Any]) -> str | None:
    """One line under the costs when a linear peak asks more than the valve gives: the
    peaks, the limits and where they come from, and ``--nonlinear``; None otherwise."""
    asked = []
    if excess["current_exceeds"]:
        asked.append(f"{fmt(peaks['valve_peak_current'], 3)} A")
    if excess["flow_exceeds"]:
        asked.append(f"{fmt(60e3 * peaks['valve_peak_flow'], 3)} L/min")
    if not asked:
        return None
    limits = f"I_max = {fmt(excess['I_max'], 3)} A, Q_max = {fmt(60e3 * excess['Q_max'], 3)} L/min"
    if excess["limits_from"] == "configured":
        where = f"{limits} (the physical sections of {cfg.source})"
        then = "--nonlinear gives the figures within them"
    else:
        where = (
            f"{limits} (a typical servo valve's {fmt(excess['I_max'], 3)} A and the flow "
            "k_Qi·I_max: the config has no physical sections)"
        )
        then = (
            "describe the valve physically (examples/paper-physical.toml) for --nonlinear, "
            "the figures within its limits"
        )
    return (
        f"note: the linear model asks the valve for {' and '.join(asked)}; a real valve "
        f"gives {where}: it saturates and the step takes longer; {then}"
    )


def travel_warning(cfg: Config, record: Mapping[str, Any]) -> str | None:
    """A warning when the linear step travels beyond the stroke of a physical drive (its
    steady state, or its peak), None otherwise (or without a stroke)."""
    if cfg.physical is None or not record.get("stable"):
        return None
    stroke = float(cfg.physical.stroke)
    travel = abs(float(cfg.step) / float(cfg.drive.k_fb))
    peak = record.get("peak")
    peak = abs(peak) if isinstance(peak, float) and math.isfinite(peak) else travel
    where = f"the stroke {fmt(stroke, 4)} m (cylinder.stroke of {cfg.source})"
    if travel > _FITS * stroke:
        beyond = f"the travel Δy = ΔU/k_fb = {fmt(travel, 4)} m does not fit {where}"
        tail = " (--nonlinear refuses the step)"
    elif peak > (stroke + travel) / 2:  # from a start that centres the travel
        beyond = (
            f"the peak {fmt(peak, 4)} m of the travel {fmt(travel, 4)} m, centred on mid-stroke, "
            f"leaves {where}"
        )
        tail = " (--nonlinear has them)"
    else:
        return None
    return f"warning: {beyond}: the linear model has no end stops{tail}"


#: The share of the stroke a travel may use (as ``ehsd.compute.nonlinear`` asks).
_FITS = 0.98
