r"""The study's report: one directory written all at once, or not at all.

:func:`write_study` turns a :class:`~ehsd.design.study.StudyResult` into a directory::

    report.html     one self-contained page (figures embedded as PNG data URIs, CSS
                    inline, no script, nothing fetched from a network)
    figures/        every figure as PNG (150 dpi) and SVG
    data/           the transients, the inertia study, the map, Bode data and poles as CSV,
                    header lines with units
    summary.json    StudyResult.summary(), deterministic (identical input, identical bytes)

Everything is built in a temporary sibling directory (``DIR.tmp-XXXX``) and then swapped
into place; an existing directory is exchanged with the new one atomically where the
system can (Linux ``renameat2``), else renamed aside first.  An interrupted run leaves the
old directory or the new one, never a mix.

Every sentence of conclusion is computed from the numbers: each figure and each
qualitative word ("faster", "holds with margin", "unstable from ... on") is chosen by
comparing results, with a branch for every case.

This is an outer layer: it reads the core's results and writes files; the core never
imports it.
"""

from __future__ import annotations

import base64
import csv
import io
import json
import math
import os
import platform
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.compute import frequency as _frequency
from ehsd.compute import quality as _quality
from ehsd.compute.quality import METRIC_UNITS_ASCII, METRICS, StepQuality
from ehsd.errors import OutputError
from ehsd.model.links import Link, NoLink, RealPD
from ehsd.model.parameters import DriveParameters
from ehsd.model.transfer import transfer_function
from ehsd.report.files import atomic_write, check_output_directory, staging, swap_in
from ehsd.report.text import (
    design_name,
    escape,
    latex_html,
    link_label,
    parameters_text,
    pct,
    plain_number,
    sig,
    unit_html,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ehsd.design.study import Family, StudyResult

__all__ = [
    "DEFAULT_DIRECTORY",
    "FIGURES",
    "Conclusions",
    "check_study_directory",
    "conclusions",
    "metrics_csv",
    "report_html",
    "study_csv",
    "study_figures",
    "summary_json",
    "summary_paragraph",
    "write_study",
]

#: Where ``ehsd study`` writes without ``-o``.
DEFAULT_DIRECTORY = "ehsd-study"

#: The study's figures (file names without ending), in the report's order.
FIGURES = (
    "step_baseline_corrected",
    "family_k",
    "family_T",
    "inertia_T_in",
    "map_kT",
    "bode",
    "poles",
)

#: A phase margin [deg] and gain margin [dB] below these are commonly held too small.
_MIN_PM_DEG = 30.0
_MIN_GM_DB = 6.0

#: Condition (3) of the paper: T_in an order of magnitude below T_min.
_CONDITION_3 = 0.1

Progress = Callable[[str, int, int], None]


# --------------------------------------------------------------------------- numbers


_sig = sig
_plain_number = plain_number
_pct = pct


def _parameters_text(link: Link) -> str:
    return parameters_text(link, number=plain_number, skip_idle_inertia=True)


_design_name = design_name


def _cap(text: str) -> str:
    return text[:1].upper() + text[1:]


def _stable(q: StepQuality, index: int | tuple[int, ...] = ()) -> bool:
    return bool(np.asarray(q.stable)[index])


def _f(q: StepQuality, name: str, index: int | tuple[int, ...] = ()) -> float:
    return float(np.asarray(q.metric(name))[index])


def _character(q: StepQuality, index: int | tuple[int, ...] = ()) -> str:
    return str(np.asarray(q.character)[index])


def _character_words(q: StepQuality, index: int | tuple[int, ...] = ()) -> str:
    char = _character(q, index)
    n = int(np.asarray(q.velocity_reversals)[index])
    if char == "unstable":
        return "unstable"
    if n == 0:
        return f"{char}, without velocity reversal"
    return f"{char} with {n} velocity reversal{'s' if n != 1 else ''}"


def _pole_text(p: complex) -> str:
    if abs(p.imag) < 1e-9 * max(1.0, abs(p)):
        return _sig(p.real)
    sign = "+" if p.imag >= 0 else "−"
    return f"{_sig(p.real)} {sign} {_sig(abs(p.imag))}j"


def _pole_list(poles: np.ndarray) -> str:
    """Poles with conjugate pairs written once (``a ± bj``)."""
    p = [complex(v) for v in np.asarray(poles).ravel() if not math.isnan(complex(v).real)]
    out = []
    for v in p:
        if v.imag < 0 and any(abs(w - v.conjugate()) < 1e-9 * max(1.0, abs(v)) for w in p):
            continue
        if v.imag > 0 and any(abs(w - v.conjugate()) < 1e-9 * max(1.0, abs(v)) for w in p):
            out.append(f"{_sig(v.real)} ± {_sig(v.imag)}j")
        else:
            out.append(_pole_text(v))
    return ", ".join(out)


def _right_half(poles: np.ndarray) -> int:
    p = np.asarray(poles).ravel()
    return int(np.sum(~np.isnan(p.real) & (p.real >= 0)))


# --------------------------------------------------------------------------- conclusions


@dataclass(frozen=True)
class Conclusions:
    """One paragraph of conclusion per study, each computed from the numbers.

    Attributes
    ----------
    baseline, k_family, T_family, inertia, map, frequency
        The sentences of each study; the first sentence of each is its headline.
    """

    baseline: list[str]
    k_family: list[str]
    T_family: list[str]
    inertia: list[str]
    map: list[str]
    frequency: list[str]


def _baseline_sentences(r: StudyResult) -> list[str]:
    b, c = r.baseline, r.corrected
    name = _design_name(r.link)
    pole_rows = r.frequency.poles
    if not _stable(b):
        if _stable(c):
            return [
                f"The uncorrected drive is unstable ({_right_half(pole_rows[0])} closed-loop "
                f"poles in the right half-plane); {name} stabilises it: it settles in "
                f"{_sig(_f(c, 'settling_time'))} s with an overshoot of "
                f"{_pct(_f(c, 'overshoot_percent'))}."
            ]
        return [
            f"The uncorrected drive is unstable, and {name} does not stabilise it "
            f"({_right_half(pole_rows[1])} closed-loop poles in the right half-plane)."
        ]
    tb = _f(b, "settling_time")
    if not _stable(c):
        return [
            f"{_cap(name)} makes the drive unstable: {_right_half(pole_rows[1])} closed-loop "
            f"poles lie in the right half-plane ({_pole_list(pole_rows[1])} 1/s); the "
            f"uncorrected drive settles in {_sig(tb)} s."
        ]
    tc, s = _f(c, "settling_time"), r.speedup
    if isinstance(r.link, NoLink):
        over = _f(c, "overshoot_percent")
        return [
            f"Without a correcting link the drive settles in {_sig(tc)} s "
            + (f"and overshoots by {_pct(over)}" if over > 0 else "without overshoot")
            + f"; its transient is {_character_words(c)}.",
            "The studies below show what the real PD link would change.",
        ]
    if s >= 1.02:
        speed = (
            f"settles {_sig(s)} times faster than the uncorrected drive "
            f"({_sig(tc)} s instead of {_sig(tb)} s)"
        )
    elif s <= 1 / 1.02:
        speed = (
            f"settles {_sig(1 / s)} times slower than the uncorrected drive "
            f"({_sig(tc)} s instead of {_sig(tb)} s)"
        )
    else:
        speed = (
            f"settles about as fast as the uncorrected drive ({_sig(tc)} s against {_sig(tb)} s)"
        )
    ov = _f(c, "overshoot_percent")
    slower = s <= 1 / 1.02
    if ov > 0:
        tail = f"{'and' if slower else 'but'} overshoots by {_pct(ov)}, which machining forbids"
    else:
        tail = (
            f"{'but' if slower else 'and'} does not overshoot "
            f"({_character_words(c)}), as machining requires"
        )
    first = f"{_cap(name)} {speed} {tail}."
    second = (
        f"Its rise time (10 → 90 %) is {_sig(_f(c, 'rise_time'))} s against "
        f"{_sig(_f(b, 'rise_time'))} s; its transient is {_character_words(c)}, the uncorrected "
        f"one {_character_words(b)}."
    )
    return [first, second]


def _family_rows(f: Family) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    q = f.quality
    return (
        np.asarray(q.stable),
        np.asarray(q.settling_time, dtype=float),
        np.asarray(q.overshoot_percent, dtype=float),
        np.asarray(q.character),
    )


def _k_family_sentences(r: StudyResult) -> list[str]:
    f = r.k_family
    k = np.asarray(f.values, dtype=float)
    stable, ts, ov, char = _family_rows(f)
    fixed = f"T = {_plain_number(f.fixed['T'])} s"
    if f.fixed.get("T_in", 0.0):
        fixed += f", T_in = {_plain_number(f.fixed['T_in'])} s"
    if not np.any(stable):
        return [f"At {fixed} every member of the k family ({_list(k)}) is unstable."]
    out = []
    ks, tss, ovs = k[stable], ts[stable], ov[stable]
    order = np.argsort(ks)
    ks, tss, ovs = ks[order], tss[order], ovs[order]
    lo, hi = _plain_number(float(ks[0])), _plain_number(float(ks[-1]))
    verb = "shortens" if tss[-1] < tss[0] else "lengthens"
    settle = f"{verb} the settling time from {_sig(float(tss[0]))} s to {_sig(float(tss[-1]))} s"
    best = int(np.argmin(tss))
    if 0 < best < tss.size - 1:
        settle += (
            f" (shortest, {_sig(float(tss[best]))} s, at k = {_plain_number(float(ks[best]))})"
        )
    if np.all(ovs == 0):
        over = "no member overshoots"
    elif np.all(np.diff(ovs) >= 0):
        over = f"the overshoot rises from {_pct(float(ovs[0]))} to {_pct(float(ovs[-1]))}"
    else:
        top = int(np.argmax(ovs))
        over = (
            f"the overshoot varies between {_pct(float(ovs.min()))} and {_pct(float(ovs.max()))} "
            f"(largest at k = {_plain_number(float(ks[top]))})"
        )
    out.append(f"At {fixed}, raising k from {lo} to {hi} {settle}, and {over}.")
    chars = char[stable][order]
    mono = chars == "monotonic"
    if np.all(mono):
        out.append("Every stable member is monotonic.")
    elif not np.any(mono):
        out.append("No member is monotonic: each reverses its velocity at least once.")
    elif mono[0] and not np.any(mono[int(np.argmin(mono)) :]):
        last = int(np.argmin(mono)) - 1
        first_ov = np.flatnonzero(ovs > 0)
        tail = (
            f"; the first overshoot appears at k = {_plain_number(float(ks[first_ov[0]]))}"
            if first_ov.size
            else ""
        )
        out.append(
            f"The transient is monotonic only up to k = {_plain_number(float(ks[last]))}, the "
            f"fastest monotonic member settling in {_sig(float(tss[last]))} s{tail}."
        )
    else:
        out.append(f"Monotonic members: k = {_list(ks[mono])}.")
    if not np.all(stable):
        out.append(f"Unstable: k = {_list(k[~stable])}.")
    return out


def _list(values: np.ndarray, unit: str = "") -> str:
    return ", ".join(_plain_number(float(v)) for v in values) + unit


def _pd_prefix(r: StudyResult) -> str:
    """``"A"`` (of "At k = ...") for a PD link; naming the real PD link for another."""
    if r.link.pd_point() is not None:
        return "A"
    return "With the real PD link instead of the configured one, a"


def _T_range_sentence(r: StudyResult) -> str:
    f = r.T_family
    T = np.asarray(f.values, dtype=float)
    k = _plain_number(f.fixed["k"])
    lo, hi = float(T.min()), float(T.max())
    span = f"{_plain_number(lo)}…{_plain_number(hi)} s"
    limit = float(np.asarray(r.T_limit.limit))
    stable = np.asarray(f.quality.stable)
    n_bad, n = int(np.sum(~stable)), int(stable.size)
    if math.isnan(limit):
        return (
            f"{_pd_prefix(r)}t k = {k} the loop is unstable already at "
            f"T = {_plain_number(r.T_limit.start)} s: "
            f"no T of the family's range {span} stabilises it."
        )
    if math.isinf(limit):
        return (
            f"{_pd_prefix(r)}t k = {k} the loop is stable for every T searched (up to "
            f"{_plain_number(r.T_limit.stop)} s): the family's range {span} is stable throughout."
        )
    head = f"{_pd_prefix(r)}t k = {k} the loop is stable only for T < {_sig(limit, 4)} s"
    if limit <= lo:
        return (
            f"{head}: the whole family's range {span} lies beyond it "
            f"({n_bad} of {n} members unstable)."
        )
    if limit > hi:
        return f"{head}, above the family's range {span}, which is stable throughout."
    share = 100.0 * (hi - limit) / (hi - lo)
    return (
        f"{head}: the family's range {span} is unstable from {_sig(limit, 4)} s on "
        f"({share:.0f} % of it; {n_bad} of its {n} members)."
    )


def _T_family_sentences(r: StudyResult) -> list[str]:
    f = r.T_family
    T = np.asarray(f.values, dtype=float)
    stable, ts, ov, _ = _family_rows(f)
    out = [_T_range_sentence(r)]
    if np.any(stable):
        i = int(np.nanargmin(np.where(stable, ts, np.nan)))
        j = int(np.nanargmin(np.where(stable, ov, np.nan)))
        best = (
            f"Of the stable members T = {_plain_number(float(T[i]))} s settles fastest "
            f"({_sig(float(ts[i]))} s, overshoot {_pct(float(ov[i]))})"
        )
        if j != i:
            best += (
                f"; T = {_plain_number(float(T[j]))} s overshoots least "
                f"({_pct(float(ov[j]))}, settling {_sig(float(ts[j]))} s)"
            )
        out.append(best + ".")
    if not np.all(stable):
        n_rhp = [_right_half(f.poles[i]) for i in np.flatnonzero(~stable)]
        pairs = "two" if all(n == 2 for n in n_rhp) else "some"
        out.append(
            f"The unstable members (T = {_list(T[~stable], ' s')}) are listed below with their "
            f"poles; {pairs} of each member's poles lie in the right half-plane."
        )
    return out


def _inertia_sentences(r: StudyResult) -> list[str]:
    st = r.inertia
    tol = f"{100 * st.tolerance:g} %"
    ts0 = float(st.reference.settling_time)
    t_min_ms = _sig(st.t_min * 1e3)
    lo, hi = float(st.t_in[0]), float(st.t_in[-1])
    if not math.isfinite(ts0):
        return ["The ideal link (T_in = 0) is unstable: the inertia study has no reference."]
    if not st.within_range:
        return [
            f"Over the whole range studied (T_in up to {_sig(hi * 1e3)} ms = "
            f"{_sig(hi / st.t_min, 2)}·T_min) the settling time stays within {tol} of the "
            f"ideal link's ({_sig(ts0)} s): condition (3) is more than sufficient here."
        ]
    if st.threshold <= 0:
        return [
            f"Already the smallest T_in studied ({_sig(lo * 1e3)} ms = "
            f"{_sig(lo / st.t_min, 2)}·T_min) changes the settling time by more than {tol}: "
            "condition (3) is not sufficient for this design."
        ]
    ratio = st.ratio
    subject = (
        "The settling time"
        if r.link.pd_point() is not None
        else f"For the real PD link k = {_plain_number(r.T_family.fixed['k'])}, T = 0 s the "
        "settling time"
    )
    head = (
        f"{subject} stays within {tol} of the ideal link's ({_sig(ts0)} s) up to "
        f"T_in = {_sig(st.threshold * 1e3)} ms = {_sig(ratio, 2)}·T_min"
    )
    cond3 = "condition (3) (T_in an order of magnitude below T_min)"
    factor = _sig(ratio / _CONDITION_3, 2)
    if ratio >= 1:
        cond = f"{cond3} is conservative here"
        why = "Even T_in = T_min keeps the settling time within the tolerance"
    elif ratio >= 2 * _CONDITION_3:
        cond = f"{cond3} holds with margin"
        why = f"The threshold is {factor} times condition (3)'s bound 0.1·T_min"
    elif ratio >= _CONDITION_3:
        cond = f"{cond3} holds, but only just"
        why = f"The threshold is only {factor} times condition (3)'s bound 0.1·T_min"
    else:
        cond = f"{cond3} is not enough here"
        why = (
            f"T_in must stay below {_sig(ratio, 2)}·T_min, {_sig(_CONDITION_3 / ratio, 2)} "
            "times less than condition (3) allows"
        )
    out = [f"{head}: {cond}.", f"{why} (T_min = {t_min_ms} ms)."]
    beyond = np.flatnonzero(np.asarray(st.t_in) > st.threshold)
    if beyond.size:
        i = int(beyond[0])
        if not _stable(st.quality, i):
            out.append(
                f"Beyond it the loop soon loses stability (T_in = {_sig(st.t_in[i] * 1e3)} ms)."
            )
        else:
            ts = _f(st.quality, "settling_time", i)
            way = "shorter" if ts < ts0 else "longer"
            out.append(
                f"Beyond it the settling time gets {way} ({_sig(ts)} s at T_in = "
                f"{_sig(float(st.t_in[i]) * 1e3)} ms); at the top of the range, "
                f"T_in = {_sig(hi * 1e3)} ms, the transient is {_character_words(st.quality, -1)}."
            )
    return out


def _configured_on_map(r: StudyResult) -> tuple[float, float] | None:
    """The configured link as a point (k, T) of the map, if it is one."""
    point = r.link.pd_point()
    t_in_map = float(r.k_family.fixed.get("T_in", 0.0))
    if point is not None and point["T_in"] == t_in_map:
        return point["k"], point["T"]
    return None


def _map_sentences(r: StudyResult) -> list[str]:
    m = r.map
    q = m.quality
    chars = np.asarray(q.character)
    total = chars.size
    counts = {c: int(np.sum(chars == c)) for c in _quality.CHARACTERS}
    k_span = f"k = {_plain_number(float(m.k[0]))}…{_plain_number(float(m.k[-1]))}"
    T_span = f"T = {_plain_number(float(m.T[0]))}…{_plain_number(float(m.T[-1]))} s"
    shares = ", ".join(
        f"{100 * counts[c] / total:.0f} % {c}" for c in _quality.CHARACTERS if counts[c]
    )
    out = []
    fm = m.fastest_monotonic
    ts_b = _f(r.baseline, "settling_time") if _stable(r.baseline) else math.nan
    if fm is None:
        out.append(
            f"No design of the map ({k_span}, {T_span}) is monotonic without overshoot: within "
            "these ranges the real PD link cannot meet machining's no-overshoot requirement."
        )
    else:
        text = (
            f"The fastest monotonic design on the map is k = {_sig(fm['k'])}, "
            f"T = {_sig(fm['T'])} s: it settles in {_sig(fm['settling_time'])} s without "
            "overshoot"
        )
        if math.isfinite(ts_b):
            text += f", {_sig(ts_b / fm['settling_time'])} times faster than the uncorrected drive"
        out.append(text + ".")
        point = _configured_on_map(r)
        dk = (float(m.k[-1]) - float(m.k[0])) / max(m.k.size - 1, 1)
        dT = (float(m.T[-1]) - float(m.T[0])) / max(m.T.size - 1, 1)
        grid = f"it is the best grid point (steps Δk = {_sig(dk)}, ΔT = {_sig(dT * 1e3)} ms)"
        if point is not None and _stable(r.corrected):
            tc = _f(r.corrected, "settling_time")
            ov = _f(r.corrected, "overshoot_percent")
            ratio = fm["settling_time"] / tc
            if ratio > 1.005:
                cmp = f"{_sig(ratio)} times slower than"
            elif ratio < 1 / 1.005:
                cmp = f"{_sig(1 / ratio)} times faster than"
            else:
                cmp = "as fast as"
            over = f"overshoots by {_pct(ov)}" if ov > 0 else "does not overshoot either"
            out.append(f"It is {cmp} the configured design, which {over}; {grid}.")
        else:
            out.append(f"{_cap(grid)}.")
    out.append(f"Of the {m.k.size} × {m.T.size} designs of the map, {shares}.")
    limit = np.asarray(m.limit.limit, dtype=float)
    finite = np.isfinite(limit)
    if np.any(finite):
        kk = np.asarray(m.k)[finite]
        lim = limit[finite]
        if lim[-1] < lim[0] * (1 - 1e-3):
            trend = "falls"
        elif lim[-1] > lim[0] * (1 + 1e-3):
            trend = "rises"
        else:
            trend = "stays about level"
        where = (
            "" if np.all(finite) else f" (it exists for {int(finite.sum())} of the {finite.size} k)"
        )
        above = np.asarray(m.T)[None, :] > np.where(finite, limit, np.inf)[:, None]
        back = int(np.sum(above & np.asarray(q.stable)))
        beyond = (
            "above it every design of the map is unstable"
            if back == 0
            else f"above it {back} designs of the map are stable again"
        )
        out.append(
            f"The stability boundary T*(k) {trend} from {_sig(float(lim[0]), 4)} s at "
            f"k = {_plain_number(float(kk[0]))} to {_sig(float(lim[-1]), 4)} s at "
            f"k = {_plain_number(float(kk[-1]))}{where}: {beyond}."
        )
    elif np.all(np.isinf(limit)):
        out.append("The whole map is stable: no stability boundary in its T range.")
    else:
        out.append("The map is unstable already at its smallest T for every k.")
    return out


def _frequency_sentences(r: StudyResult) -> list[str]:
    fr = r.frequency
    rec = [fr.margins.record(i) for i in (0, 1)]
    bw = [float(v) for v in fr.bandwidth]

    def change(name: str, a: float | None, b: float | None, unit: str, up: str, down: str) -> str:
        if a is None or b is None:
            shown = [("none (no crossover)" if v is None else _sig(v) + unit) for v in (a, b)]
            return f"changes the {name} from {shown[0]} to {shown[1]}"
        verb = up if b > a else down
        return f"{verb} the {name} from {_sig(a)}{unit} to {_sig(b)}{unit}"

    parts = [
        change(
            "gain crossover",
            rec[0]["gain_crossover"],
            rec[1]["gain_crossover"],
            " rad/s",
            "raises",
            "lowers",
        ),
    ]
    if all(math.isfinite(v) for v in bw):
        verb = "widens" if bw[1] > bw[0] else "narrows"
        parts.append(
            f"{verb} the closed-loop −3 dB bandwidth from {_sig(bw[0])} to {_sig(bw[1])} rad/s "
            f"({_sig(bw[1] / bw[0])} times)"
        )
    first = f"The link {' and '.join(parts)}."
    pm = (rec[0]["phase_margin_deg"], rec[1]["phase_margin_deg"])
    gm = (rec[0]["gain_margin_db"], rec[1]["gain_margin_db"])
    second = (
        f"It {change('phase margin', *pm, '°', 'raises', 'lowers')} and "
        f"{change('gain margin', *gm, ' dB', 'raises', 'lowers')}"
    )
    small = []
    if pm[1] is not None and pm[1] < _MIN_PM_DEG:
        small.append(f"the phase margin is below the customary {_MIN_PM_DEG:g}°")
    if gm[1] is not None and gm[1] < _MIN_GM_DB:
        small.append(f"the gain margin is below the customary {_MIN_GM_DB:g} dB")
    if not rec[1]["stable"]:
        second += ": the corrected closed loop is unstable."
    elif small:
        second += ": " + " and ".join(small) + "."
    else:
        second += f": both stay above the customary {_MIN_GM_DB:g} dB and {_MIN_PM_DEG:g}°."
    out = [first, second]
    rows = [row[~np.isnan(row.real)] for row in fr.poles]
    if all(p.size for p in rows) and all(bool(np.all(p.real < 0)) for p in rows):
        decay = [float(-np.max(p.real)) for p in rows]
        slow = [_pole_list(p[p.real >= -d * 1.01]) for p, d in zip(rows, decay, strict=True)]
        zeta = [float(np.min(-p.real / np.abs(p))) for p in rows]
        verb = "faster" if decay[1] > decay[0] else "slower"
        out.append(
            f"The slowest closed-loop mode decays {verb} with the link, at {_sig(decay[1])} 1/s "
            f"instead of {_sig(decay[0])} 1/s (poles {slow[1]} against {slow[0]}); the least "
            f"damped poles have ζ = {_sig(zeta[1], 2)} with the link and ζ = {_sig(zeta[0], 2)} "
            "without it."
        )
    return out


def conclusions(result: StudyResult) -> Conclusions:
    """The sentences of conclusion of every study, computed from ``result``.

    Parameters
    ----------
    result
        The study.
    """
    return Conclusions(
        baseline=_baseline_sentences(result),
        k_family=_k_family_sentences(result),
        T_family=_T_family_sentences(result),
        inertia=_inertia_sentences(result),
        map=_map_sentences(result),
        frequency=_frequency_sentences(result),
    )


def summary_paragraph(result: StudyResult, report: str | os.PathLike[str] | None = None) -> str:
    """One paragraph: the speed-up, the stability limit, the fastest monotonic design, the
    T_in threshold and where the report is.

    Parameters
    ----------
    result
        The study.
    report
        The report's path, named in the last sentence (left out if None).
    """
    c = conclusions(result)
    sentences = [c.baseline[0], c.T_family[0], c.map[0], c.inertia[0]]
    if report is not None:
        sentences.append(f"Report: {os.fspath(report)}")
    return " ".join(sentences)


# --------------------------------------------------------------------------- data files


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (float, np.floating)):
        x = float(value)
        return repr(x + 0.0) if math.isfinite(x) else ""
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return str(value)


def _column(values: Any) -> list[str]:
    """The cells of one column: floats as ``repr`` (shortest exact), NaN/inf and None
    empty, booleans ``true``/``false``."""
    arr = np.asarray(values)
    if arr.dtype.kind == "f":
        flat = arr.ravel()
        finite = np.isfinite(flat).tolist()
        return [repr(v) if ok else "" for v, ok in zip((flat + 0.0).tolist(), finite, strict=True)]
    if arr.dtype.kind == "b":
        return ["true" if v else "false" for v in arr.ravel().tolist()]
    if arr.dtype.kind in "iu":
        return [str(v) for v in arr.ravel().tolist()]
    return [_cell(v) for v in arr.ravel().tolist()]


def _csv(header: Sequence[str], columns: Sequence[Any]) -> tuple[str, int]:
    """A CSV document: the header line, then one row per index of the columns."""
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(header)
    cells = [_column(c) for c in columns]
    rows = len(cells[0]) if cells else 0
    if any(len(c) != rows for c in cells):
        raise ValueError("CSV columns of different lengths")
    # the cells are numbers, names and booleans: nothing to quote
    buffer.writelines(",".join(row) + "\n" for row in zip(*cells, strict=True))
    return buffer.getvalue(), rows


def metrics_csv(axes: Mapping[str, tuple[Any, str]], quality: StepQuality) -> tuple[str, int]:
    """One CSV row per grid point: the axes' values, then every metric; units in the header.

    Parameters
    ----------
    axes
        Name → ``(values, SI unit)`` of each grid dimension, in the grid's order.
    quality
        The figures over the grid (shape: the axes' lengths).

    Returns
    -------
    text, rows
        The CSV document (header ``k [-],T [s],stable,character,steady_state [m],...``)
        and its number of data rows.  Cells of NaN, inf and of the figures an unstable
        design has not are empty.

    Examples
    --------
    >>> import ehsd
    >>> q = ehsd.step_quality(ehsd.preset("paper"), ehsd.RealPD(k=[1.0, 6.0], T=0.0))
    >>> text, rows = metrics_csv({"k": ([1.0, 6.0], "")}, q)
    >>> text.splitlines()[0].split(",")[:4], rows
    (['k [-]', 'stable', 'character', 'steady_state [m]'], 2)
    """
    header = [f"{n} [{unit or '-'}]" for n, (_, unit) in axes.items()]
    header += [f"{m} [{METRIC_UNITS_ASCII[m]}]" if METRIC_UNITS_ASCII[m] else m for m in METRICS]
    values = [np.asarray(v, dtype=float) for v, _ in axes.values()]
    columns: list[Any] = list(np.meshgrid(*values, indexing="ij")) if values else []
    stable = np.asarray(quality.stable)
    for m in METRICS:
        value = np.asarray(quality.metric(m))
        if m == "velocity_reversals":
            value = np.where(stable, value.astype(object), np.array(None))  # none if unstable
        columns.append(value)
    return _csv(header, columns)


def _transients_csv(t: np.ndarray, names: Sequence[str], ys: Sequence[np.ndarray]) -> str:
    header = ["t [s]", *(f"y {n} [m]" for n in names)]
    return _csv(header, [np.asarray(t).tolist(), *(np.asarray(y).tolist() for y in ys)])[0]


def _family_name(parameter: str, value: float) -> str:
    return f"{parameter}={_plain_number(value)}"


def study_csv(result: StudyResult) -> dict[str, str]:
    """The data files of the study by name (``"map_kT.csv"``), as CSV text.

    Parameters
    ----------
    result
        The study.
    """
    r = result
    out: dict[str, str] = {}
    out["step_baseline_corrected.csv"] = _transients_csv(
        r.t, ["baseline", "corrected"], [r.y_baseline, r.y_corrected]
    )
    for f in (r.k_family, r.T_family):
        names = [_family_name(f.parameter, float(v)) for v in f.values]
        out[f"family_{f.parameter}.csv"] = _transients_csv(f.t, names, list(f.y))
    out["inertia_T_in.csv"] = metrics_csv({"T_in": (r.inertia.t_in, "s")}, r.inertia.quality)[0]
    out["map_kT.csv"] = metrics_csv({"k": (r.map.k, ""), "T": (r.map.T, "s")}, r.map.quality)[0]
    fr = r.frequency
    header = ["omega [rad/s]"]
    columns: list[Any] = [np.asarray(fr.omega).tolist()]
    for i, name in enumerate(("baseline", "corrected")):
        header += [f"magnitude {name} [dB]", f"phase {name} [deg]"]
        columns += [np.asarray(fr.magnitude_db[i]).tolist(), np.asarray(fr.phase_deg[i]).tolist()]
    out["bode.csv"] = _csv(header, columns)[0]
    rows: list[list[Any]] = [[], [], [], [], []]
    for i, name in enumerate(("baseline", "corrected")):
        for p in fr.poles[i]:
            if math.isnan(p.real):
                continue
            wn = abs(p)
            for col, v in zip(
                rows, (name, p.real, p.imag, wn, -p.real / wn if wn else math.nan), strict=True
            ):
                col.append(v)
    out["poles.csv"] = _csv(
        ["drive", "re [1/s]", "im [rad/s]", "natural_frequency [rad/s]", "damping [-]"], rows
    )[0]
    return out


def summary_json(result: StudyResult) -> str:
    """``result.summary()`` as JSON text: the summary's key order, indent 2, no NaN.

    Identical input gives identical text (nothing in it depends on the time or the run).

    Parameters
    ----------
    result
        The study.
    """
    return json.dumps(result.summary(), indent=2, allow_nan=False, ensure_ascii=False) + "\n"


# --------------------------------------------------------------------------- figures


def _member_link(f: Family, value: float) -> RealPD:
    return RealPD(**{f.parameter: value, **f.fixed})


def study_figures(result: StudyResult) -> dict[str, Figure]:
    """Every figure of the study, by name (:data:`FIGURES`), as matplotlib figures.

    Parameters
    ----------
    result
        The study.
    """
    from ehsd.report import plots as fg

    r = result
    band = r.band
    figures: dict[str, Figure] = {}
    corrected = link_label(r.link)
    stable_c = _stable(r.corrected)
    ts = [_f(q, "settling_time") if _stable(q) else None for q in (r.baseline, r.corrected)]
    shown = [f", t_s = {_sig(v)} s (dotted)" if v is not None else "" for v in ts]
    figures["step_baseline_corrected"] = fg.transient_figure(
        r.t,
        [("none (uncorrected)" + shown[0], r.y_baseline), (corrected + shown[1], r.y_corrected)],
        settling=ts,
        title=f"Step response, ΔU = {_plain_number(r.step)} V: uncorrected and corrected drive",
        steady_state=[_f(r.baseline, "steady_state"), _f(r.corrected, "steady_state")],
        band=band,
        note=None if stable_c else f"{corrected}: unstable, not drawn",
    )
    for f, fig_title in (
        (r.k_family, "Family over k (Fig. 5 of the paper)"),
        (r.T_family, "Family over T (Fig. 6 of the paper)"),
    ):
        stable = np.asarray(f.quality.stable)
        curves = [(link_label(_member_link(f, float(v))), f.y[i]) for i, v in enumerate(f.values)]
        unstable = [float(v) for v, ok in zip(f.values, stable, strict=True) if not ok]
        note = None
        if unstable:
            unit = " s" if f.parameter == "T" else ""
            note = f"unstable, not drawn: {f.parameter} = " + ", ".join(
                _plain_number(v) + unit for v in unstable
            )
        figures[f"family_{f.parameter}"] = fg.transient_figure(
            f.t,
            curves,
            title=fig_title,
            steady_state=[
                None if not ok else y
                for ok, y in zip(
                    stable, np.asarray(f.quality.steady_state, dtype=float).tolist(), strict=True
                )
            ],
            band=band,
            colormap="viridis",
            note=note,
        )
    figures["inertia_T_in"] = fg.inertia_figure(
        r.inertia,
        title=(
            "Inertia of the link against condition (3): "
            f"k = {_plain_number(float(getattr(r.link, 'k', 6.0)))}"
            if r.link.pd_point() is not None
            else "Inertia of the link against condition (3)"
        ),
    )
    m = r.map
    marks = []
    point = _configured_on_map(r)
    if point is not None:
        marks.append(
            (
                f"configured: k = {_plain_number(point[0])}, T = {_plain_number(point[1])} s",
                *point,
                "*",
            )
        )
    if m.fastest_monotonic is not None:
        fm = m.fastest_monotonic
        marks.append(
            (
                f"fastest monotonic: k = {_sig(fm['k'])}, T = {_sig(fm['T'])} s "
                f"({_sig(fm['settling_time'])} s)",
                fm["k"],
                fm["T"],
                "D",
            )
        )
    t_in = float(r.k_family.fixed.get("T_in", 0.0))
    figures["map_kT"] = fg.map_figure(
        m.k,
        m.T,
        m.quality,
        boundary=(m.k, np.asarray(m.limit.limit, dtype=float)),
        boundary_label="stability boundary T*(k)",
        marks=marks,
        title=f"Real PD link over (k, T), T_in = {_plain_number(t_in)} s",
    )
    labels = ["none (uncorrected)", corrected]
    figures["bode"] = fg.bode_figure(r.frequency, labels)
    figures["poles"] = fg.poles_figure(r.frequency.poles, labels)
    return figures


# --------------------------------------------------------------------------- HTML

_CSS = """
:root { color-scheme: light; }
body { font: 15px/1.5 "Segoe UI", "Helvetica Neue", Arial, sans-serif; color: #1d1d1f;
  max-width: 62rem; margin: 2rem auto; padding: 0 1.2rem; background: #fff; }
h1 { font-size: 1.7rem; margin-bottom: 0.2rem; }
h2 { font-size: 1.3rem; margin-top: 2.4rem; border-bottom: 1px solid #ccc; padding-bottom: 0.2rem; }
h3 { font-size: 1.05rem; margin-top: 1.4rem; }
p.lead { color: #444; margin-top: 0; }
p.conclusion { background: #f3f6fa; border-left: 4px solid #2166ac; padding: 0.6rem 0.9rem; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.92rem; }
th, td { border: 1px solid #c8c8c8; padding: 0.25rem 0.55rem; vertical-align: top; }
th { background: #f0f0f0; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
tr.unstable td { color: #9b1c1c; }
figure { margin: 1rem 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #e2e2e2; }
figcaption { font-size: 0.88rem; color: #555; }
pre { background: #f7f7f7; border: 1px solid #e2e2e2; padding: 0.6rem; overflow-x: auto;
  font-size: 0.82rem; white-space: pre-wrap; }
code, .math { font-family: "DejaVu Sans Mono", Menlo, Consolas, monospace; font-size: 0.88em; }
.math { font-family: "STIX Two Text", "Cambria Math", "Times New Roman", serif; font-size: 1.05em; }
dl dt { font-weight: 600; margin-top: 0.6rem; }
dl dd { margin-left: 1.4rem; }
nav ul { columns: 2; font-size: 0.92rem; list-style: none; padding-left: 0.4rem; }
a { color: #1f4e8c; }
@media print {
  body { max-width: none; margin: 0; font-size: 11pt; }
  nav { display: none; }
  h2 { break-before: auto; break-after: avoid; }
  figure, table, p.conclusion { break-inside: avoid; }
  a { color: inherit; text-decoration: none; }
}
"""


def _e(text: object) -> str:
    return escape(text)


_unit_html = unit_html


_TEX = (
    (r"\int_0^\infty", "∫₀^∞"),
    (r"\max_t", "max_t "),
    (r"\min_t", "min_t "),
    (r"\max", "max"),
    (r"\min", "min"),
    (r"\le", "≤"),
    (r"\text{band}", "band"),
    (r"\,", " "),
    (r"\omega", "ω"),
    (r"\angle", "∠"),
    (r"\sqrt2", "√2"),
    (r"\log_{10}", "log₁₀"),
    (r"\pmod{360°}", "(mod 360°)"),
    ("^{-1}", "⁻¹"),
    ("^{-2}", "⁻²"),
    ("^2", "²"),
)


def _tex_text(tex: str) -> str:
    """The few LaTeX forms of the metric definitions as readable text."""
    for src, dst in _TEX:
        tex = tex.replace(src, dst)
    tex = re.sub(r"\^\{([^{}]*)\}", r"^(\1)", tex)
    tex = re.sub(r"_\{([^{}]*)\}", r"_\1", tex)
    tex = re.sub(r"\\([A-Za-z]+)", r"\1", tex)
    return tex.replace("{", "").replace("}", "")


def _rst_html(text: str) -> str:
    """Inline reST of a docstring (````code````, ``:math:`...```) as HTML."""
    out = []
    for piece in re.split(r"(``[^`]+``|:math:`[^`]+`)", text):
        if piece.startswith("``"):
            out.append(f"<code>{_e(piece[2:-2])}</code>")
        elif piece.startswith(":math:"):
            out.append(f'<span class="math">{_e(_tex_text(piece[7:-1]))}</span>')
        else:
            out.append(_e(piece))
    return "".join(out)


def _docstring_definitions(doc: str) -> list[tuple[list[str], str]]:
    """The ````name````/indented-text definition list of a module docstring."""
    lines = (doc or "").splitlines()
    out: list[tuple[list[str], str]] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if re.fullmatch(r"``[^`]+``(, ``[^`]+``)*", line.strip()) and not line.startswith(" "):
            names = re.findall(r"``([^`]+)``", line)
            body = []
            i += 1
            while i < len(lines) and lines[i].startswith("    "):
                body.append(lines[i].strip())
                i += 1
            if body:
                out.append((names, " ".join(body)))
        else:
            i += 1
    return out


_STUDY_DEFINITIONS = (
    (
        "speedup",
        "Settling time of the uncorrected drive (W_c = 1) divided by the settling "
        "time of the drive with the configured link; > 1: the link makes the drive faster.",
    ),
    (
        "stability_limit_T",
        "T* at the T family's k: the loop is stable for T in [0, T*) and "
        "unstable just above; found on the Routh–Hurwitz verdict of the closed-loop "
        "characteristic polynomial by bisection to the relative precision limit_rtol.",
    ),
    (
        "t_in_threshold",
        "The largest inertia T_in of the real PD link up to which the settling "
        "time stays within t_in_tolerance (default 5 %) of the ideal link's (T_in = 0), found "
        "by bisection in log T_in after the first exit on a log-spaced grid.",
    ),
    (
        "t_min",
        "The drive's smallest time constant min(T_cw, T_2a, T_1a, T_c) [s]; condition "
        "(3) of the paper asks T_in to be about an order of magnitude smaller.",
    ),
    (
        "fastest_monotonic",
        "The map's grid point with the shortest settling time among the "
        "monotonic designs (no velocity reversal).",
    ),
    (
        "T*(k)",
        "The stability boundary of the map: for each k the first loss of stability as T "
        "grows, refined by bisection (not the grid's resolution).",
    ),
)


def _table(
    header: Sequence[str],
    rows: Sequence[Sequence[str]],
    *,
    numeric: Sequence[bool] = (),
    classes: Sequence[str] = (),
) -> str:
    """An HTML table; cells are HTML already."""
    num = list(numeric) + [False] * (len(header) - len(numeric))
    head = "".join(f"<th>{h}</th>" for h in header)
    body = []
    for i, row in enumerate(rows):
        cls = f' class="{classes[i]}"' if i < len(classes) and classes[i] else ""
        cells = "".join(
            f'<td class="num">{c}</td>' if num[j] else f"<td>{c}</td>" for j, c in enumerate(row)
        )
        body.append(f"<tr{cls}>{cells}</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _n(x: Any, digits: int = 4) -> str:
    """A table number: NaN/None as a dash."""
    if x is None:
        return "—"
    v = float(x)
    return _sig(v, digits) if math.isfinite(v) else ("∞" if v > 0 else "—")


def _figure_html(name: str, png: bytes, caption: str, number: int) -> str:
    data = base64.b64encode(png).decode("ascii")
    links = (
        f'<a href="figures/{name}.svg">SVG</a> · <a href="figures/{name}.png">PNG</a> · '
        f'<a href="data/{name}.csv">data (CSV)</a>'
    )
    return (
        f'<figure id="fig-{name}"><img src="data:image/png;base64,{data}" '
        f'alt="{_e(caption)}"><figcaption>Figure {number}. {_e(caption)} ({links})'
        "</figcaption></figure>"
    )


def _paragraph(sentences: Sequence[str]) -> str:
    return f'<p class="conclusion">{_e(" ".join(sentences))}</p>'


_QUALITY_COLUMNS = (
    ("character", "character", None),
    ("rise_time", "rise time [s]", 4),
    ("settling_time", "settling time [s]", 4),
    ("overshoot_percent", "overshoot [%]", 3),
    ("velocity_reversals", "velocity reversals", None),
    ("itae", "ITAE [m·s²]", 3),
)


def _quality_cells(q: StepQuality, index: int | tuple[int, ...] = ()) -> list[str]:
    cells = []
    stable = _stable(q, index)
    for name, _, digits in _QUALITY_COLUMNS:
        if name == "character":
            cells.append(_e(_character(q, index)))
        elif name == "velocity_reversals":
            cells.append(str(int(np.asarray(q.velocity_reversals)[index])) if stable else "—")
        else:
            cells.append(_n(_f(q, name, index), digits or 4))
    return cells


def _drive_section(r: StudyResult) -> str:
    d: DriveParameters = r.drive
    rows = [
        [
            latex_html(spec.latex),
            f"<code>{_e(n)}</code>",
            _e(_cap(spec.label)),
            _e(_plain_number(float(getattr(d, n)))),
            _unit_html(spec.unit),
        ]
        for n, spec in DriveParameters.PARAMETERS.items()
    ]
    derived = [
        ("D<sub>EHSD</sub>", "D_EHSD", "open-loop gain k_eb·k_Qi·k_fb/F", float(d.D_EHSD), "1/s"),
        (
            "k<sub>yu</sub>",
            "k_yu",
            "transfer coefficient by the control signal, 1/k_fb",
            float(d.k_yu),
            "m/V",
        ),
        (
            "T<sub>min</sub>",
            "T_min",
            "smallest time constant min(T_cw, T_2a, T_1a, T_c)",
            float(d.T_min),
            "s",
        ),
    ]
    rows += [
        [s, f"<code>{n}</code>", _e(t), _e(_plain_number(v)), _unit_html(u)]
        for s, n, t, v, u in derived
    ]
    table = _table(
        ["symbol", "name", "meaning", "value", "unit"], rows, numeric=[False, False, False, True]
    )
    link = r.link
    link_rows = [
        [f"<code>{_e(n)}</code>", _e(_plain_number(float(getattr(link, n)))), _unit_html(u)]
        for n, u in link.UNITS.items()
    ]
    link_table = (
        _table(["parameter", "value", "unit"], link_rows, numeric=[False, True])
        if link_rows
        else ""
    )
    y_step = float(d.k_yu) * r.step
    inputs = _table(
        ["input and settings", "value", "unit"],
        [
            ["step of the control voltage ΔU", _e(_plain_number(r.step)), "V"],
            ["commanded displacement Δy = k_yu·ΔU", _e(_plain_number(y_step)), "m"],
            ["settling band (± fraction of y_ss)", _e(_plain_number(100 * r.band)), "%"],
            ["velocity-reversal hysteresis", _e(_plain_number(100 * r.reversal_tol)), "% of y_ss"],
        ],
        numeric=[False, True],
    )
    return (
        '<h2 id="drive">1. The drive and its correcting link</h2>'
        f'<p class="lead">Structural scheme of Fig. 2–3 of the paper: electronic block → '
        "control winding → electrohydraulic amplifier → hydraulic cylinder, closed by the "
        "position feedback gauge; the correcting link W<sub>c</sub>(s) precedes the "
        "electronic block.</p>"
        f"{table}<h3>Correcting link: {_e(link.title)} "
        f"(<code>{_e(link.kind)}</code>)</h3>{link_table}{inputs}"
    )


def _poly_html(coefficients: Sequence[float], letter: str) -> str:
    n = len(coefficients) - 1
    terms = []
    for i in range(n + 1):
        p = n - i
        s = "" if p == 0 else ("·s" if p == 1 else f"·s<sup>{p}</sup>")
        terms.append(f"{letter}<sub>{p}</sub>{s}")
    return " + ".join(terms)


def _tf_section(r: StudyResult) -> str:
    from ehsd.model.symbolic import symbolic_transfer_function

    w = transfer_function(r.drive, r.link)
    num = np.asarray(w.numerator, dtype=float).ravel().tolist()
    den = np.asarray(w.denominator, dtype=float).ravel().tolist()
    import sympy

    idle = r.link.inertia
    inertia = idle is not None and float(getattr(r.link, idle)) > 0
    closed = symbolic_transfer_function(r.link.kind, inertia=inertia)
    symbols = closed.coefficients()
    rows = []
    for letter, coeffs in (("a", den), ("b", num)):
        n = len(coeffs) - 1
        for i, c in enumerate(coeffs):
            expr = symbols.get(f"{letter}{n - i}")
            shown = "" if expr is None else f"<code>{_e(sympy.sstr(expr))}</code>"
            rows.append([f"{letter}<sub>{n - i}</sub>", _e(f"{c + 0.0:.10g}"), shown])
    formula = (
        f"W(s) = Δy(s)/ΔU(s) = k<sub>yu</sub>·({_poly_html(num, 'b')}) / ({_poly_html(den, 'a')})"
    )
    return (
        '<h2 id="tf">2. Transfer function, eq. (4)</h2>'
        f"<p>{formula}, with k<sub>yu</sub> = {_e(f'{float(w.k_yu):.10g}')} m/V and "
        f"D<sub>EHSD</sub> = {_e(f'{float(w.D_EHSD):.10g}')} 1/s. The coefficients for "
        f"{_e(_design_name(r.link))} (highest power first; for a PD link "
        "a<sub>0</sub> = k and a<sub>1</sub> = T + 1/D<sub>EHSD</sub>):</p>"
        + _table(["coefficient", "value", "in symbols"], rows, numeric=[False, True])
        + "<h3>In symbols</h3>"
        f"<pre>{_e(str(closed))}</pre>"
        f"<details><summary>LaTeX source</summary><pre>{_e(closed.latex())}</pre></details>"
    )


def _family_table(f: Family) -> str:
    unit = " [s]" if f.parameter == "T" else " [-]"
    rows, classes = [], []
    for i, v in enumerate(f.values):
        rows.append([_e(_plain_number(float(v))), *_quality_cells(f.quality, i)])
        classes.append("" if _stable(f.quality, i) else "unstable")
    header = [f"{f.parameter}{unit}", *(h for _, h, _ in _QUALITY_COLUMNS)]
    return _table(
        header, rows, numeric=[True, False, True, True, True, True, True], classes=classes
    )


def _unstable_table(f: Family) -> str:
    stable = np.asarray(f.quality.stable)
    if np.all(stable):
        return ""
    rows = []
    for i in np.flatnonzero(~stable):
        p = f.poles[i]
        rows.append(
            [
                _e(_plain_number(float(f.values[i]))),
                str(_right_half(p)),
                _e(_pole_list(p)),
            ]
        )
    return "<h3>Unstable members and their closed-loop poles [1/s]</h3>" + _table(
        [f"{f.parameter} [s]" if f.parameter == "T" else f.parameter, "poles with Re ≥ 0", "poles"],
        rows,
        numeric=[True, True],
    )


def _inertia_table(r: StudyResult) -> str:
    st = r.inertia
    ts0 = float(st.reference.settling_time)
    n = st.t_in.size
    step = max(1, math.ceil(n / 12))
    idx = sorted(set(range(0, n, step)) | {n - 1})
    rows = []
    for i in idx:
        ts = _f(st.quality, "settling_time", i)
        change = 100 * (ts / ts0 - 1) if math.isfinite(ts) and ts0 > 0 else math.nan
        rows.append(
            [
                _e(_sig(float(st.t_in[i]) * 1e3, 3)),
                _e(_sig(float(st.t_in[i]) / st.t_min, 3)),
                _n(ts),
                _n(change, 3),
                _n(_f(st.quality, "overshoot_percent", i), 3),
                _e(_character(st.quality, i)),
            ]
        )
    note = (
        f"<p>Every {step}th of the {n} points (all in <code>data/inertia_T_in.csv</code>).</p>"
        if step > 1
        else ""
    )
    return note + _table(
        [
            "T_in [ms]",
            "T_in/T_min [-]",
            "settling time [s]",
            "change [%]",
            "overshoot [%]",
            "character",
        ],
        rows,
        numeric=[True, True, True, True, True],
    )


def _map_table(r: StudyResult) -> str:
    m = r.map
    chars = np.asarray(m.quality.character)
    total = chars.size
    rows = [
        [_e(c), str(int(np.sum(chars == c))), _e(f"{100 * np.sum(chars == c) / total:.1f}")]
        for c in _quality.CHARACTERS
    ]
    table = _table(["character", "designs", "share [%]"], rows, numeric=[False, True, True])
    fm = m.fastest_monotonic
    rows2 = []
    point = _configured_on_map(r)
    if point is not None:
        rows2.append(
            [
                "configured design",
                _e(_sig(point[0])),
                _e(_sig(point[1])),
                _n(_f(r.corrected, "settling_time")),
                _n(_f(r.corrected, "overshoot_percent"), 3),
                _e(_character(r.corrected)),
            ]
        )
    if fm is not None:
        rows2.append(
            [
                "fastest monotonic (grid)",
                _e(_sig(fm["k"])),
                _e(_sig(fm["T"])),
                _n(fm["settling_time"]),
                "0",
                "monotonic",
            ]
        )
    designs = (
        _table(
            ["design", "k [-]", "T [s]", "settling time [s]", "overshoot [%]", "character"],
            rows2,
            numeric=[False, True, True, True, True],
        )
        if rows2
        else ""
    )
    return table + designs


def _frequency_tables(r: StudyResult) -> tuple[str, str]:
    fr = r.frequency
    rec = [fr.margins.record(i) for i in (0, 1)]
    rows = [
        ["gain margin GM [dB]", *(_n(x["gain_margin_db"]) for x in rec)],
        ["phase crossover ω_pc [rad/s]", *(_n(x["phase_crossover"]) for x in rec)],
        ["phase margin PM [deg]", *(_n(x["phase_margin_deg"]) for x in rec)],
        ["gain crossover ω_gc [rad/s]", *(_n(x["gain_crossover"]) for x in rec)],
        ["closed-loop −3 dB bandwidth [rad/s]", *(_n(v) for v in fr.bandwidth)],
        ["closed loop stable", *("yes" if x["stable"] else "no" for x in rec)],
    ]
    margins = _table(["", "uncorrected", "corrected"], rows, numeric=[False, True, True])
    prow = []
    for i, name in enumerate(("uncorrected", "corrected")):
        for p in fr.poles[i]:
            if math.isnan(p.real):
                continue
            wn = abs(p)
            prow.append(
                [name, _e(_pole_text(complex(p))), _n(wn), _n(-p.real / wn if wn else math.nan, 3)]
            )
    poles = _table(
        ["drive", "pole λ [1/s]", "ωn [rad/s]", "ζ [-]"], prow, numeric=[False, True, True, True]
    )
    return margins, poles


def _definitions_section() -> str:
    items = []
    for doc in (_quality.__doc__ or "", _frequency.__doc__ or ""):
        for names, body in _docstring_definitions(doc):
            dt = ", ".join(f"<code>{_e(n)}</code>" for n in names)
            items.append(f"<dt>{dt}</dt><dd>{_rst_html(body)}</dd>")
    for name, body in _STUDY_DEFINITIONS:
        items.append(f"<dt><code>{_e(name)}</code></dt><dd>{_e(body)}</dd>")
    return (
        '<h2 id="definitions">9. Definitions of the figures</h2>'
        "<p>Every figure is computed on the exact solution (matrix exponential between "
        "samples; every event time a root of the exact solution), not on a sample grid; "
        "with ỹ = y/y<sub>ss</sub>:</p>"
        f"<dl>{''.join(items)}</dl>"
    )


def _run_section(timings: Mapping[str, float] | None, files: Sequence[str]) -> str:
    import matplotlib
    import numba
    import scipy

    from ehsd import __version__

    versions = [
        ["ehsd", _e(__version__)],
        ["Python", _e(platform.python_version())],
        ["numpy", _e(np.__version__)],
        ["scipy", _e(scipy.__version__)],
        ["numba", _e(numba.__version__)],
        ["matplotlib", _e(matplotlib.__version__)],
        ["machine", _e(f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}")],
        ["generated", _e(time.strftime("%Y-%m-%d %H:%M:%S %Z"))],
    ]
    out = '<h2 id="run">10. About this run</h2>' + _table(["", ""], versions)
    if timings:
        rows = [[_e(k), _e(f"{v:.2f}")] for k, v in timings.items()]
        rows.append(["<b>total</b>", _e(f"{sum(timings.values()):.2f}")])
        out += _table(["stage", "time [s]"], rows, numeric=[False, True])
    listing = "".join(f'<li><a href="{_e(f)}">{_e(f)}</a></li>' for f in files)
    return out + f"<p>Files of this report:</p><ul>{listing}</ul>"


def report_html(
    result: StudyResult,
    pngs: Mapping[str, bytes],
    *,
    timings: Mapping[str, float] | None = None,
    files: Sequence[str] = (),
) -> str:
    """The report page: self-contained HTML with the figures as PNG data URIs.

    Parameters
    ----------
    result
        The study.
    pngs
        PNG bytes of every figure of :data:`FIGURES`.
    timings
        Seconds per stage, shown in the last section (never in ``summary.json``).
    files
        The report's other files (relative paths), listed with links.
    """
    r = result
    c = conclusions(r)
    name = _design_name(r.link)
    fnum = iter(range(1, len(FIGURES) + 1))

    def fig(key: str, caption: str) -> str:
        return _figure_html(key, pngs[key], caption, next(fnum))

    base_rows = [
        ["uncorrected (W_c = 1)", *_quality_cells(r.baseline)],
        [_e(_parameters_text(r.link) or r.link.kind), *_quality_cells(r.corrected)],
    ]
    base_table = _table(
        ["drive", *(h for _, h, _ in _QUALITY_COLUMNS)],
        base_rows,
        numeric=[False, False, True, True, True, True, True],
        classes=["", "" if _stable(r.corrected) else "unstable"],
    )
    speed = (
        f"<p>Speed-up (settling time uncorrected / corrected): <b>{_e(_sig(r.speedup))}</b></p>"
        if math.isfinite(r.speedup)
        else ""
    )
    kf, Tf = r.k_family, r.T_family
    T_k = _plain_number(Tf.fixed["k"])
    limit = float(np.asarray(r.T_limit.limit))
    margins, poles = _frequency_tables(r)
    t_in_fixed = _plain_number(float(kf.fixed.get("T_in", 0.0)))
    nav = "".join(
        f'<li><a href="#{a}">{_e(t)}</a></li>'
        for a, t in (
            ("summary", "Summary"),
            ("drive", "1. The drive and its correcting link"),
            ("tf", "2. Transfer function, eq. (4)"),
            ("baseline", "3. Uncorrected against corrected"),
            ("family-k", "4. Family over k"),
            ("family-T", "5. Family over T and the stability limit"),
            ("inertia", "6. Inertia of the link, condition (3)"),
            ("map", "7. The (k, T) map"),
            ("frequency", "8. Frequency domain"),
            ("definitions", "9. Definitions of the figures"),
            ("run", "10. About this run"),
        )
    )
    summary_items = "".join(
        f"<li>{_e(s)}</li>"
        for s in (
            c.baseline[0],
            c.k_family[0],
            c.T_family[0],
            c.inertia[0],
            c.map[0],
            c.frequency[0],
        )
    )
    body = [
        "<header><h1>Study of the correcting link of an electrohydraulic servo drive</h1>",
        f'<p class="lead">{_e(_cap(name))}; step ΔU = {_e(_plain_number(r.step))} V; settling '
        f"band ±{_e(_plain_number(100 * r.band))} %. Method after V. Sokolov, O. Krol, "
        "O. Stepanova, <i>Choice of Correcting Link for Electrohydraulic Servo Drive of "
        "Technological Equipment</i>; computed by ehsd.</p></header>",
        f"<nav><ul>{nav}</ul></nav>",
        f'<h2 id="summary">Summary</h2><ul>{summary_items}</ul>',
        _drive_section(r),
        _tf_section(r),
        '<h2 id="baseline">3. Uncorrected against corrected drive</h2>',
        fig(
            "step_baseline_corrected",
            f"Step response of the uncorrected drive and of {name}, ΔU = "
            f"{_plain_number(r.step)} V, with the ±{_plain_number(100 * r.band)} % band.",
        ),
        base_table,
        speed,
        _paragraph(c.baseline),
        '<h2 id="family-k">4. Family over k at T = 0 (Fig. 5)</h2>',
        fig(
            "family_k",
            f"Step responses of the real PD link for k = {_list(kf.values)} at "
            f"T = 0, T_in = {t_in_fixed} s.",
        ),
        _family_table(kf),
        _paragraph(c.k_family),
        f'<h2 id="family-T">5. Family over T at k = {_e(T_k)} (Fig. 6) and the stability '
        "limit</h2>",
        fig(
            "family_T",
            f"Step responses of the real PD link for T = {_list(Tf.values, ' s')} "
            f"at k = {T_k}, T_in = {t_in_fixed} s (unstable members not drawn).",
        ),
        f"<p>Stability limit at k = {_e(T_k)}: <b>T* = {_e(_n(limit, 6))} s</b> (stable at "
        f"{_e(_n(r.T_limit.record()['stable_at'], 6))} s, unstable at "
        f"{_e(_n(r.T_limit.record()['unstable_at'], 6))} s).</p>",
        _family_table(Tf),
        _unstable_table(Tf),
        _paragraph(c.T_family),
        '<h2 id="inertia">6. Inertia of the link against condition (3)</h2>',
        "<p>Condition (3) of the paper asks the inertia T<sub>in</sub> of the real PD link "
        "(2) to be an order of magnitude below the drive's smallest time constant "
        "T<sub>min</sub>; here its effect on the settling time is measured.</p>",
        fig(
            "inertia_T_in",
            "Settling time and overshoot against the link's inertia "
            "T_in (log scale), with the ideal link's band, T_min and 0.1·T_min.",
        ),
        f"<p>T<sub>min</sub> = {_e(_sig(r.inertia.t_min * 1e3))} ms; threshold "
        f"T<sub>in</sub> = <b>{_e(_sig(r.inertia.threshold * 1e3))} ms</b> = "
        f"{_e(_sig(r.inertia.ratio, 3))}·T<sub>min</sub> "
        f"(tolerance {_e(f'{100 * r.inertia.tolerance:g}')} %).</p>",
        _inertia_table(r),
        _paragraph(c.inertia),
        '<h2 id="map">7. The (k, T) map</h2>',
        fig(
            "map_kT",
            "Character of the transient over the (k, T) plane, with the refined "
            "stability boundary T*(k), contours of settling time and overshoot, the "
            "configured and the fastest monotonic design.",
        ),
        _map_table(r),
        _paragraph(c.map),
        '<h2 id="frequency">8. Frequency domain</h2>',
        fig(
            "bode",
            "Open-loop Bode diagram of the uncorrected and the corrected drive with "
            "gain and phase margins, crossover frequencies and closed-loop bandwidth.",
        ),
        margins,
        fig("poles", "Closed-loop poles of the uncorrected and the corrected drive."),
        poles,
        _paragraph(c.frequency),
        _definitions_section(),
        _run_section(timings, files),
    ]
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>ehsd study: {_e(name)}</title><style>{_CSS}</style></head><body>"
        + "\n".join(b for b in body if b)
        + "</body></html>\n"
    )


# --------------------------------------------------------------------------- the directory


def check_study_directory(directory: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Check before any work that the study may be written to ``directory``
    (:func:`ehsd.report.files.check_output_directory`)."""
    return check_output_directory(directory, force=force, what="the study")


def write_study(
    result: StudyResult,
    directory: str | os.PathLike[str] = DEFAULT_DIRECTORY,
    *,
    force: bool = False,
    timings: Mapping[str, float] | None = None,
    progress: Progress | None = None,
) -> Path:
    """Write the study's directory: ``report.html``, ``figures/``, ``data/``, ``summary.json``.

    All files are built in a temporary sibling directory, which then takes the place of
    ``directory`` in one step: a failure at any point leaves the old directory (or none)
    and no temporary files.

    Parameters
    ----------
    result
        The study (:func:`ehsd.design.study.run_study`).
    directory
        Where to write; created if missing.
    force
        Replace a non-empty ``directory``.
    timings
        Seconds per computing stage, shown in the report (not in ``summary.json``).
    progress
        Called as ``progress(step, done, total)`` before each file group.

    Returns
    -------
    Path
        The directory.

    Raises
    ------
    OutputError
        If ``directory`` cannot be used (see :func:`check_study_directory`) or a file
        cannot be written.
    """
    from ehsd.report import plots as _figures

    target = check_study_directory(directory, force=force)
    steps = [*(f"figure {n}" for n in FIGURES), "data", "report", "summary"]
    done = iter(range(len(steps)))

    def tick(step: str) -> None:
        if progress is not None:
            progress(step, next(done), len(steps))

    spent: dict[str, float] = dict(timings or {})
    with staging(target) as tmp:
        (tmp / "figures").mkdir()
        (tmp / "data").mkdir()
        start = time.perf_counter()
        figures = study_figures(result)
        pngs: dict[str, bytes] = {}
        for name in FIGURES:
            tick(f"figure {name}")
            blobs = _figures.render_formats(figures[name], ("png", "svg"))
            pngs[name] = blobs["png"]
            for fmt, blob in blobs.items():
                atomic_write(tmp / "figures" / f"{name}.{fmt}", blob)
        spent["figures"] = time.perf_counter() - start
        tick("data")
        start = time.perf_counter()
        data = study_csv(result)
        for name, text in data.items():
            atomic_write(tmp / "data" / name, text)
        spent["data"] = time.perf_counter() - start
        tick("report")
        start = time.perf_counter()
        files = [f"figures/{n}.{ext}" for n in FIGURES for ext in ("png", "svg")]
        files += [f"data/{n}" for n in data] + ["summary.json"]
        page = report_html(result, pngs, timings=spent, files=files)
        atomic_write(tmp / "report.html", page)
        tick("summary")
        atomic_write(tmp / "summary.json", summary_json(result))
        try:
            swap_in(tmp, target)
        except OSError as exc:
            raise OutputError(
                f"-o {target}: cannot put the study in place ({exc.strerror or exc})"
            ) from None
    return target
