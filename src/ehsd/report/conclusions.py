r"""The study's conclusions: every sentence computed from the numbers.

Each figure and each qualitative word ("faster", "holds with margin", "unstable from ...
on") is chosen by comparing results, with a branch for every case; nothing is written
that the numbers do not say.  The sentences are plain text: the HTML page, the terminal's
paragraph and the tests read them alike.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ehsd.compute.quality import CHARACTERS, StepQuality
from ehsd.model.links import NoLink
from ehsd.report.text import cap, design_name, pct, plain_number, sig, times_text

if TYPE_CHECKING:
    from ehsd.design.saturation import AmplitudeStudy
    from ehsd.design.study import Family, StudyResult

__all__ = [
    "Conclusions",
    "character",
    "conclusions",
    "configured_point",
    "figure",
    "is_stable",
    "pole_list",
    "pole_text",
    "right_half",
    "summary_paragraph",
    "values_text",
    "volts",
]

#: A phase margin [deg] and gain margin [dB] below these are commonly held too small.
_MIN_PM_DEG = 30.0
_MIN_GM_DB = 6.0

#: Condition (3) of the paper: T_in an order of magnitude below T_min.
_CONDITION_3 = 0.1


def is_stable(q: StepQuality, index: int | tuple[int, ...] = ()) -> bool:
    return bool(np.asarray(q.stable)[index])


def figure(q: StepQuality, name: str, index: int | tuple[int, ...] = ()) -> float:
    return float(np.asarray(q.metric(name))[index])


def character(q: StepQuality, index: int | tuple[int, ...] = ()) -> str:
    return str(np.asarray(q.character)[index])


def _character_words(q: StepQuality, index: int | tuple[int, ...] = ()) -> str:
    char = character(q, index)
    n = int(np.asarray(q.velocity_reversals)[index])
    if char == "unstable":
        return "unstable"
    if n == 0:
        return f"{char}, without velocity reversal"
    return f"{char} with {n} velocity reversal{'s' if n != 1 else ''}"


def pole_text(p: complex) -> str:
    if abs(p.imag) < 1e-9 * max(1.0, abs(p)):
        return sig(p.real)
    sign = "+" if p.imag >= 0 else "−"
    return f"{sig(p.real)} {sign} {sig(abs(p.imag))}j"


def pole_list(poles: np.ndarray) -> str:
    """Poles with conjugate pairs written once (``a ± bj``)."""
    p = [complex(v) for v in np.asarray(poles).ravel() if not math.isnan(complex(v).real)]
    out = []
    for v in p:
        if v.imag < 0 and any(abs(w - v.conjugate()) < 1e-9 * max(1.0, abs(v)) for w in p):
            continue
        if v.imag > 0 and any(abs(w - v.conjugate()) < 1e-9 * max(1.0, abs(v)) for w in p):
            out.append(f"{sig(v.real)} ± {sig(v.imag)}j")
        else:
            out.append(pole_text(v))
    return ", ".join(out)


def right_half(poles: np.ndarray) -> int:
    p = np.asarray(poles).ravel()
    return int(np.sum(~np.isnan(p.real) & (p.real >= 0)))


@dataclass(frozen=True)
class Conclusions:
    """One paragraph of conclusion per study, each computed from the numbers.

    Attributes
    ----------
    baseline, k_family, T_family, inertia, map, frequency
        The sentences of each study; the first sentence of each is its headline.
    physical
        With a physical drive, where the linear study holds on it (its headline is
        :meth:`~ehsd.design.saturation.AmplitudeStudy.sentence`); empty without one.
    """

    baseline: list[str]
    k_family: list[str]
    T_family: list[str]
    inertia: list[str]
    map: list[str]
    frequency: list[str]
    physical: list[str] = field(default_factory=list)


def _baseline_sentences(r: StudyResult) -> list[str]:
    b, c = r.baseline, r.corrected
    name = design_name(r.link)
    pole_rows = r.frequency.poles
    if not is_stable(b):
        if is_stable(c):
            return [
                f"The uncorrected drive is unstable ({right_half(pole_rows[0])} closed-loop "
                f"poles in the right half-plane); {name} stabilises it: it settles in "
                f"{sig(figure(c, 'settling_time'))} s with an overshoot of "
                f"{pct(figure(c, 'overshoot_percent'))}."
            ]
        return [
            f"The uncorrected drive is unstable, and {name} does not stabilise it "
            f"({right_half(pole_rows[1])} closed-loop poles in the right half-plane)."
        ]
    tb = figure(b, "settling_time")
    if not is_stable(c):
        return [
            f"{cap(name)} makes the drive unstable: {right_half(pole_rows[1])} closed-loop "
            f"poles lie in the right half-plane ({pole_list(pole_rows[1])} 1/s); the "
            f"uncorrected drive settles in {sig(tb)} s."
        ]
    tc, s = figure(c, "settling_time"), r.speedup
    if isinstance(r.link, NoLink):
        over = figure(c, "overshoot_percent")
        return [
            f"Without a correcting link the drive settles in {sig(tc)} s "
            + (f"and overshoots by {pct(over)}" if over > 0 else "without overshoot")
            + f"; its transient is {_character_words(c)}.",
            "The studies below show what the real PD link would change.",
        ]
    if s >= 1.02:
        speed = (
            f"settles {sig(s)} times faster than the uncorrected drive "
            f"({sig(tc)} s instead of {sig(tb)} s)"
        )
    elif s <= 1 / 1.02:
        speed = (
            f"settles {sig(1 / s)} times slower than the uncorrected drive "
            f"({sig(tc)} s instead of {sig(tb)} s)"
        )
    else:
        speed = f"settles about as fast as the uncorrected drive ({sig(tc)} s against {sig(tb)} s)"
    ov = figure(c, "overshoot_percent")
    slower = s <= 1 / 1.02
    if ov > 0:
        tail = f"{'and' if slower else 'but'} overshoots by {pct(ov)}, which machining forbids"
    else:
        tail = (
            f"{'but' if slower else 'and'} does not overshoot "
            f"({_character_words(c)}), as machining requires"
        )
    first = f"{cap(name)} {speed} {tail}."
    second = (
        f"Its rise time (10 → 90 %) is {sig(figure(c, 'rise_time'))} s against "
        f"{sig(figure(b, 'rise_time'))} s; its transient is {_character_words(c)}, the uncorrected "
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
    fixed = f"T = {plain_number(f.fixed['T'])} s"
    if f.fixed.get("T_in", 0.0):
        fixed += f", T_in = {plain_number(f.fixed['T_in'])} s"
    if not np.any(stable):
        return [f"At {fixed} every member of the k family ({values_text(k)}) is unstable."]
    out = []
    ks, tss, ovs = k[stable], ts[stable], ov[stable]
    order = np.argsort(ks)
    ks, tss, ovs = ks[order], tss[order], ovs[order]
    lo, hi = plain_number(float(ks[0])), plain_number(float(ks[-1]))
    verb = "shortens" if tss[-1] < tss[0] else "lengthens"
    settle = f"{verb} the settling time from {sig(float(tss[0]))} s to {sig(float(tss[-1]))} s"
    best = int(np.argmin(tss))
    if 0 < best < tss.size - 1:
        settle += f" (shortest, {sig(float(tss[best]))} s, at k = {plain_number(float(ks[best]))})"
    if np.all(ovs == 0):
        over = "no member overshoots"
    elif np.all(np.diff(ovs) >= 0):
        over = f"the overshoot rises from {pct(float(ovs[0]))} to {pct(float(ovs[-1]))}"
    else:
        top = int(np.argmax(ovs))
        over = (
            f"the overshoot varies between {pct(float(ovs.min()))} and {pct(float(ovs.max()))} "
            f"(largest at k = {plain_number(float(ks[top]))})"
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
            f"; the first overshoot appears at k = {plain_number(float(ks[first_ov[0]]))}"
            if first_ov.size
            else ""
        )
        out.append(
            f"The transient is monotonic only up to k = {plain_number(float(ks[last]))}, the "
            f"fastest monotonic member settling in {sig(float(tss[last]))} s{tail}."
        )
    else:
        out.append(f"Monotonic members: k = {values_text(ks[mono])}.")
    if not np.all(stable):
        out.append(f"Unstable: k = {values_text(k[~stable])}.")
    return out


def values_text(values: np.ndarray, unit: str = "") -> str:
    return ", ".join(plain_number(float(v)) for v in values) + unit


def _pd_prefix(r: StudyResult) -> str:
    """``"A"`` (of "At k = ...") for a PD link; naming the real PD link for another."""
    if r.link.pd_point() is not None:
        return "A"
    return "With the real PD link instead of the configured one, a"


def _T_range_sentence(r: StudyResult) -> str:
    f = r.T_family
    T = np.asarray(f.values, dtype=float)
    k = plain_number(f.fixed["k"])
    lo, hi = float(T.min()), float(T.max())
    span = f"{plain_number(lo)}…{plain_number(hi)} s"
    limit = float(np.asarray(r.T_limit.limit))
    stable = np.asarray(f.quality.stable)
    n_bad, n = int(np.sum(~stable)), int(stable.size)
    if math.isnan(limit):
        return (
            f"{_pd_prefix(r)}t k = {k} the loop is unstable already at "
            f"T = {plain_number(r.T_limit.start)} s: "
            f"no T of the family's range {span} stabilises it."
        )
    if math.isinf(limit):
        return (
            f"{_pd_prefix(r)}t k = {k} the loop is stable for every T searched (up to "
            f"{plain_number(r.T_limit.stop)} s): the family's range {span} is stable throughout."
        )
    head = f"{_pd_prefix(r)}t k = {k} the loop is stable only for T < {sig(limit, 4)} s"
    if limit <= lo:
        return (
            f"{head}: the whole family's range {span} lies beyond it "
            f"({n_bad} of {n} members unstable)."
        )
    if limit > hi:
        return f"{head}, above the family's range {span}, which is stable throughout."
    share = 100.0 * (hi - limit) / (hi - lo)
    return (
        f"{head}: the family's range {span} is unstable from {sig(limit, 4)} s on "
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
            f"Of the stable members T = {plain_number(float(T[i]))} s settles fastest "
            f"({sig(float(ts[i]))} s, overshoot {pct(float(ov[i]))})"
        )
        if j != i:
            best += (
                f"; T = {plain_number(float(T[j]))} s overshoots least "
                f"({pct(float(ov[j]))}, settling {sig(float(ts[j]))} s)"
            )
        out.append(best + ".")
    if not np.all(stable):
        n_rhp = [right_half(f.poles[i]) for i in np.flatnonzero(~stable)]
        pairs = "two" if all(n == 2 for n in n_rhp) else "some"
        out.append(
            f"The unstable members (T = {values_text(T[~stable], ' s')}) are listed with their "
            f"poles in the table of unstable members; {pairs} of each member's poles lie in the "
            "right half-plane."
        )
    return out


def _inertia_sentences(r: StudyResult) -> list[str]:
    st = r.inertia
    tol = f"{100 * st.tolerance:g} %"
    ts0 = float(st.reference.settling_time)
    t_min_ms = sig(st.t_min * 1e3)
    lo, hi = float(st.t_in[0]), float(st.t_in[-1])
    if not math.isfinite(ts0):
        return ["The ideal link (T_in = 0) is unstable: the inertia study has no reference."]
    if not st.within_range:
        return [
            f"Over the whole range studied (T_in up to {sig(hi * 1e3)} ms = "
            f"{sig(hi / st.t_min, 2)}·T_min) the settling time stays within {tol} of the "
            f"ideal link's ({sig(ts0)} s): condition (3) is more than sufficient here."
        ]
    if st.threshold <= 0:
        return [
            f"Already the smallest T_in studied ({sig(lo * 1e3)} ms = "
            f"{sig(lo / st.t_min, 2)}·T_min) changes the settling time by more than {tol}: "
            "condition (3) is not sufficient for this design."
        ]
    ratio = st.ratio
    subject = (
        "The settling time"
        if r.link.pd_point() is not None
        else f"For the real PD link k = {plain_number(r.T_family.fixed['k'])}, T = 0 s the "
        "settling time"
    )
    head = (
        f"{subject} stays within {tol} of the ideal link's ({sig(ts0)} s) up to "
        f"T_in = {sig(st.threshold * 1e3)} ms = {sig(ratio, 2)}·T_min"
    )
    cond3 = "condition (3) (T_in an order of magnitude below T_min)"
    factor = sig(ratio / _CONDITION_3, 2)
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
            f"T_in must stay below {sig(ratio, 2)}·T_min, {sig(_CONDITION_3 / ratio, 2)} "
            "times less than condition (3) allows"
        )
    out = [f"{head}: {cond}.", f"{why} (T_min = {t_min_ms} ms)."]
    beyond = np.flatnonzero(np.asarray(st.t_in) > st.threshold)
    if beyond.size:
        i = int(beyond[0])
        if not is_stable(st.quality, i):
            out.append(
                f"Beyond it the loop soon loses stability (T_in = {sig(st.t_in[i] * 1e3)} ms)."
            )
        else:
            ts = figure(st.quality, "settling_time", i)
            way = "shorter" if ts < ts0 else "longer"
            out.append(
                f"Beyond it the settling time gets {way} ({sig(ts)} s at T_in = "
                f"{sig(float(st.t_in[i]) * 1e3)} ms); at the top of the range, "
                f"T_in = {sig(hi * 1e3)} ms, the transient is {_character_words(st.quality, -1)}."
            )
    return out


def configured_point(r: StudyResult) -> tuple[float, float] | None:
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
    counts = {c: int(np.sum(chars == c)) for c in CHARACTERS}
    k_span = f"k = {plain_number(float(m.k[0]))}…{plain_number(float(m.k[-1]))}"
    T_span = f"T = {plain_number(float(m.T[0]))}…{plain_number(float(m.T[-1]))} s"
    shares = ", ".join(f"{100 * counts[c] / total:.0f} % {c}" for c in CHARACTERS if counts[c])
    out = []
    fm = m.fastest_monotonic
    ts_b = figure(r.baseline, "settling_time") if is_stable(r.baseline) else math.nan
    if fm is None:
        out.append(
            f"No design of the map ({k_span}, {T_span}) is monotonic without overshoot: within "
            "these ranges the real PD link cannot meet machining's no-overshoot requirement."
        )
    else:
        text = (
            f"The fastest monotonic design on the map is k = {sig(fm['k'])}, "
            f"T = {sig(fm['T'])} s: it settles in {sig(fm['settling_time'])} s without "
            "overshoot"
        )
        if math.isfinite(ts_b):
            text += ", " + times_text(ts_b / fm["settling_time"], "the uncorrected drive")
        out.append(text + ".")
        point = configured_point(r)
        dk = (float(m.k[-1]) - float(m.k[0])) / max(m.k.size - 1, 1)
        dT = (float(m.T[-1]) - float(m.T[0])) / max(m.T.size - 1, 1)
        grid = f"it is the best grid point (steps Δk = {sig(dk)}, ΔT = {sig(dT * 1e3)} ms)"
        if point is not None and is_stable(r.corrected):
            tc = figure(r.corrected, "settling_time")
            ov = figure(r.corrected, "overshoot_percent")
            ratio = fm["settling_time"] / tc
            if ratio > 1.005:
                cmp = f"{sig(ratio)} times slower than"
            elif ratio < 1 / 1.005:
                cmp = f"{sig(1 / ratio)} times faster than"
            else:
                cmp = "as fast as"
            over = f"overshoots by {pct(ov)}" if ov > 0 else "does not overshoot either"
            out.append(f"It is {cmp} the configured design, which {over}; {grid}.")
        else:
            out.append(f"{cap(grid)}.")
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
            f"The stability boundary T*(k) {trend} from {sig(float(lim[0]), 4)} s at "
            f"k = {plain_number(float(kk[0]))} to {sig(float(lim[-1]), 4)} s at "
            f"k = {plain_number(float(kk[-1]))}{where}: {beyond}."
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
            shown = [("none (no crossover)" if v is None else sig(v) + unit) for v in (a, b)]
            return f"changes the {name} from {shown[0]} to {shown[1]}"
        verb = up if b > a else down
        return f"{verb} the {name} from {sig(a)}{unit} to {sig(b)}{unit}"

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
            f"{verb} the closed-loop bandwidth (−3.01 dB) from {sig(bw[0])} to {sig(bw[1])} rad/s "
            f"({sig(bw[1] / bw[0])} times)"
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
        slow = [pole_list(p[p.real >= -d * 1.01]) for p, d in zip(rows, decay, strict=True)]
        zeta = [float(np.min(-p.real / np.abs(p))) for p in rows]
        verb = "faster" if decay[1] > decay[0] else "slower"
        out.append(
            f"The slowest closed-loop mode decays {verb} with the link, at {sig(decay[1])} 1/s "
            f"instead of {sig(decay[0])} 1/s (poles {slow[1]} against {slow[0]}); the least "
            f"damped poles have ζ = {sig(zeta[1], 2)} with the link and ζ = {sig(zeta[0], 2)} "
            "without it."
        )
    return out


def volts(u: float) -> str:
    """A step height with an SI prefix, as the amplitude study's sentence writes it:
    ``1.3 mV``, ``27 V`` (one definition: :mod:`ehsd.design.saturation`'s)."""
    from ehsd.design.saturation import step_volts

    return step_volts(u)


def _share(u: float, of: float) -> str:
    """``u`` as a share of the configured step: ``2.1 %``, ``0.0049 %``."""
    return f"{sig(100 * abs(u / of), 2)} % of the configured step"


def _uncorrected_range_sentence(a: AmplitudeStudy) -> str:
    """The uncorrected drive: how far its current and its figures stay linear."""
    tol = f"{100 * a.tolerance:g} %"
    if a.range_baseline >= abs(a.configured):
        current = "its current stays within ±I_max at every step, the configured one included"
    elif a.range_baseline > 0:
        current = (
            f"its current stays within ±I_max up to ΔU = {volts(a.range_baseline)} "
            f"({_share(a.range_baseline, a.configured)})"
        )
    else:
        current = "its current reaches I_max on any step"
    if a.holds_baseline >= abs(a.configured):
        holds = f"the linear figures hold within {tol} at every step"
    elif a.holds_baseline > 0:
        holds = (
            f"the linear figures hold within {tol} up to ΔU = {volts(a.holds_baseline)} "
            f"({_share(a.holds_baseline, a.configured)})"
        )
    else:
        ts = float(np.asarray(a.baseline.settling_time)[0])
        holds = (
            f"the linear figures hold within {tol} at no step: already at the smallest, "
            f"ΔU = {volts(float(a.steps[0]))}, it settles in {sig(ts)} s against the linear "
            f"{sig(a.linear_baseline['settling_time'])} s"
        )
    return f"Without the link {current}, and {holds}."


def _beyond_sentence(a: AmplitudeStudy) -> str | None:
    """What the link buys on the steps beyond its linear range."""
    du = np.abs(np.asarray(a.steps, dtype=float))
    beyond = np.flatnonzero(du > a.range_corrected)
    if beyond.size == 0:
        return None
    sp = np.asarray(a.speedup, dtype=float)[beyond]
    if not np.all(np.isfinite(sp)):
        return None
    first, last = float(sp[0]), float(sp[-1])
    than = "the uncorrected drive"
    where = "the smallest step" if beyond[0] == 0 else "the first step beyond it"
    text = (
        f"Beyond the link's linear range it settles {times_text(first, than)} at {where}, "
        f"ΔU = {volts(float(du[beyond[0]]))}, and {times_text(last, than)} at the configured "
        f"{volts(abs(a.configured))}, where the linear model promises "
        f"{sig(a.linear_speedup)} times at any step"
    )
    half = 0.5 * a.linear_speedup
    keeps = sp >= half
    if half > 1 and keeps[0] and not keeps.all():
        upto = float(du[beyond[int(np.argmin(keeps)) - 1]])
        text += f"; it keeps at least half of that ({sig(half)} times) up to ΔU = {volts(upto)}"
    return text + "."


def _saturation_sentence(a: AmplitudeStudy) -> str:
    """The current limit at the configured step."""
    sat_b = float(np.asarray(a.baseline.saturated_time)[-1])
    sat_c = float(np.asarray(a.corrected.saturated_time)[-1])
    ts_b = float(np.asarray(a.baseline.settling_time)[-1])
    ts_c = float(np.asarray(a.corrected.settling_time)[-1])
    v = max(
        float(np.asarray(a.baseline.peak_velocity)[-1]),
        float(np.asarray(a.corrected.peak_velocity)[-1]),
    )
    at = f"At the configured {volts(abs(a.configured))} step"
    if sat_b == 0 and sat_c == 0:
        return f"{at} the current command stays within ±I_max, with or without the link."
    text = (
        f"{at} the current command is beyond ±I_max for {sig(sat_b)} s without the link "
        f"and for {sig(sat_c)} s with it (settling times {sig(ts_b)} s and {sig(ts_c)} s), "
        f"and the piston moves at up to {sig(1e3 * v)} mm/s"
    )
    if sat_b >= 0.5 * ts_b and sat_c >= 0.5 * ts_c:
        text += (
            ": the step is rate-limited by the valve's flow at the current limit, with or "
            "without the link"
        )
    return text + "."


def _overshoot_sentence(a: AmplitudeStudy) -> str:
    """The link's overshoot at the configured step, physical against linear."""
    ov = float(np.asarray(a.corrected.overshoot)[-1])
    ov_lin = a.linear_corrected["overshoot"]
    at = f"at the configured {volts(abs(a.configured))} step"
    if ov > 0:
        text = f"On the physical drive the link overshoots by {pct(ov)} {at}"
    else:
        text = f"On the physical drive the link does not overshoot {at}"
    lin = f"the linear model's {pct(ov_lin)}" if ov_lin > 0 else "none in the linear model"
    return f"{text} ({lin})."


def _physical_sentences(r: StudyResult) -> list[str]:
    a = r.amplitude
    if a is None:
        return []
    out = [a.sentence(), _uncorrected_range_sentence(a)]
    beyond = _beyond_sentence(a)
    if beyond is not None:
        out.append(beyond)
    out += [_saturation_sentence(a), _overshoot_sentence(a)]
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
        physical=_physical_sentences(result),
    )


def summary_paragraph(result: StudyResult, report: str | os.PathLike[str] | None = None) -> str:
    """One paragraph: the speed-up, the stability limit, the fastest monotonic design, the
    T_in threshold, with a physical drive where the linear study holds on it
    (:meth:`~ehsd.design.saturation.AmplitudeStudy.sentence`), and where the report is.

    Parameters
    ----------
    result
        The study.
    report
        The report's path, named in the last sentence (left out if None).
    """
    c = conclusions(result)
    sentences = [c.baseline[0], c.T_family[0], c.map[0], c.inertia[0], *c.physical[:1]]
    if report is not None:
        sentences.append(f"Report: {os.fspath(report)}")
    return " ".join(sentences)
