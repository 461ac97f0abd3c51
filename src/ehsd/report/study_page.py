r"""The study's page: what ``report.html`` shows of a
:class:`~ehsd.design.study.StudyResult`, gathered for the template
``templates/study.html.j2``.

The sections and their numbers, the tables (the drive and its link, eq. (4) in numbers and
in symbols, the families, the inertia and sample-time studies, the map, the frequency
domain, the physical drive, the run), the figures' captions; the sentences come from
:mod:`ehsd.report.conclusions`, the figures' PNG bytes from the caller
(:mod:`ehsd.report.study`).  The page is self-contained: figures as PNG data URIs, CSS
inline, no script.
"""

from __future__ import annotations

import math
import os
import platform
import time
from collections.abc import Mapping, Sequence
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.compute.metrics import METRIC, in_view
from ehsd.compute.quality import CHARACTERS, StepQuality
from ehsd.compute.reversal import Relative, ReversalTol
from ehsd.model.links import Link
from ehsd.model.parameters import DriveParameters
from ehsd.model.transfer import transfer_function
from ehsd.report.conclusions import (
    character,
    conclusions,
    configured_point,
    figure,
    is_stable,
    pole_list,
    pole_text,
    right_half,
    values_text,
    volts,
)
from ehsd.report.definitions import html_text
from ehsd.report.figures.study import figure_names
from ehsd.report.html import Markup, Table, code, data_uri, render
from ehsd.report.text import (
    cap,
    design_name,
    latex_html,
    parameters_text,
    plain_number,
    sig,
    table_number,
    unit_html,
)

if TYPE_CHECKING:
    from ehsd.design.saturation import AmplitudeStudy
    from ehsd.design.study import Family, StudyResult

__all__ = ["equation_section", "page_html", "report_html"]

#: The sections of the page: anchor and title, without the number (given by the order).
_SECTIONS = (
    ("drive", "The drive and its correcting link"),
    ("tf", "Transfer function, eq. (4)"),
    ("baseline", "Uncorrected against corrected"),
    ("family-k", "Family over k"),
    ("family-T", "Family over T and the stability limit"),
    ("inertia", "Inertia of the link, condition (3)"),
    ("sampling", "The digital link: its sample time"),
    ("map", "The (k, T) map"),
    ("frequency", "Frequency domain"),
    ("physical", "The physical drive: where the linear study holds"),
    ("definitions", "Definitions of the figures"),
    ("run", "About this run"),
)

#: How each kind of correction enters the scheme, in the drive section's sentence.
_ENTRY_TEXT = {
    "series": "follows the electronic block, in series in the servo valve's control circuit "
    "ahead of the control winding (Fig. 3)",
    "feedback": "is a gain in series, and an additional feedback from the piston's motion "
    "joins the gauge at the electronic block's input",
    "drive": "changes parameters of the drive's own blocks",
}


def _sections(result: StudyResult) -> tuple[dict[str, int], list[tuple[str, str]]]:
    """The page's sections: each one's number, and the list of contents (anchor, numbered
    title); the physical drive's only with one."""
    shown = [
        (anchor, title)
        for anchor, title in _SECTIONS
        if (anchor != "physical" or result.amplitude is not None)
        and (anchor != "sampling" or result.sampling is not None)
    ]
    numbers = {anchor: i for i, (anchor, _) in enumerate(shown, start=1)}
    contents = [("summary", "Summary")]
    contents += [(anchor, f"{numbers[anchor]}. {title}") for anchor, title in shown]
    return numbers, contents


# --------------------------------------------------------------------------- figures


#: The study's table columns: the figures of its view, with their headings.
_QUALITY_COLUMNS = tuple(
    (m.name, m.label + (f" [{m.display_unit}]" if m.unit else ""), m.digits)
    for m in in_view("study", "step")
)
_QUALITY_NUMERIC = [METRIC[n].kind not in ("name",) for n, _, _ in _QUALITY_COLUMNS]


def _quality_cells(q: StepQuality, index: int | tuple[int, ...] = ()) -> list[str]:
    cells = []
    stable = is_stable(q, index)
    for name, _, digits in _QUALITY_COLUMNS:
        kind = METRIC[name].kind
        if kind == "name":
            cells.append(str(np.asarray(q.metric(name))[index]))
        elif kind == "count":
            cells.append(str(int(np.asarray(q.metric(name))[index])) if stable else "—")
        else:
            cells.append(table_number(figure(q, name, index), digits))
    return cells


def _drive_tables(r: StudyResult) -> tuple[Table, Table | None, Table]:
    d: DriveParameters = r.drive
    rows: list[list[Any]] = [
        [
            Markup(latex_html(spec.latex)),
            code(n),
            cap(spec.label),
            plain_number(float(getattr(d, n))),
            Markup(unit_html(spec.unit)),
        ]
        for n, spec in DriveParameters.PARAMETERS.items()
    ]
    derived = [
        ("D_{EHSD}", "D_EHSD", "open-loop gain k_eb·k_Qi·k_fb/F", float(d.D_EHSD), "1/s"),
        (
            "k_{yu}",
            "k_yu",
            "transfer coefficient by the control signal, 1/k_fb",
            float(d.k_yu),
            "m/V",
        ),
        (
            "T_{min}",
            "T_min",
            "smallest time constant min(T_cw, T_2a, T_1a, T_c)",
            float(d.T_min),
            "s",
        ),
    ]
    rows += [
        [Markup(latex_html(s)), code(n), cap(t), plain_number(v), Markup(unit_html(u))]
        for s, n, t, v, u in derived
    ]
    drive = Table(["symbol", "name", "meaning", "value", "unit"], rows, [False, False, False, True])
    link = r.link
    link_rows = [
        [
            code(n),
            cap(spec.label),
            plain_number(float(getattr(link, n))),
            Markup(unit_html(spec.unit)),
        ]
        for n, spec in link.PARAMETERS.items()
    ]
    link_table = (
        Table(["parameter", "meaning", "value", "unit"], link_rows, [False, False, True])
        if link_rows
        else None
    )
    y_step = float(d.k_yu) * r.step
    inputs = Table(
        ["input and settings", "value", "unit"],
        [
            ["step of the control voltage ΔU", plain_number(r.step), "V"],
            ["commanded displacement Δy = k_yu·ΔU", plain_number(y_step), "m"],
            ["settling band (± fraction of y_ss)", plain_number(100 * r.band), "%"],
            _hysteresis_row(r.reversal_tol),
        ],
        [False, True],
    )
    return drive, link_table, inputs


def _hysteresis_row(tol: ReversalTol) -> list[str]:
    """The reversal tolerance as a row: a length, or a percentage of y_ss."""
    if isinstance(tol, Relative):
        return ["velocity-reversal hysteresis", plain_number(100 * tol.fraction), "% of y_ss"]
    return ["velocity-reversal hysteresis (back travel)", plain_number(1e6 * tol), "µm"]


def _poly_html(coefficients: Sequence[float], letter: str) -> Markup:
    n = len(coefficients) - 1
    terms = []
    for i in range(n + 1):
        p = n - i
        s = "" if p == 0 else ("·s" if p == 1 else f"·s<sup>{p}</sup>")
        terms.append(f"{letter}<sub>{p}</sub>{s}")
    return Markup(" + ".join(terms))


def _symbols(link: Link) -> tuple[dict[str, str], str, str]:
    """Eq. (4) of ``link``'s kind in symbols: each coefficient's expression (``"a3"`` →
    sympy's text), the whole W(s) as text and as LaTeX (sympy: about 0.9 s with its
    import, done while the helpers draw)."""
    import sympy

    from ehsd.model.symbolic import symbolic_transfer_function

    idle = link.inertia
    inertia = idle is not None and float(getattr(link, idle)) > 0
    closed = symbolic_transfer_function(link.kind, inertia=inertia)
    symbols = {name: sympy.sstr(expr) for name, expr in closed.coefficients().items()}
    return symbols, str(closed), closed.latex()


def equation_section(r: StudyResult) -> SimpleNamespace:
    """The section of eq. (4): its coefficients in numbers and in symbols (:func:`_symbols`).

    Parameters
    ----------
    r
        The study.
    """
    w = transfer_function(r.drive, r.link)
    num = np.asarray(w.numerator, dtype=float).ravel().tolist()
    den = np.asarray(w.denominator, dtype=float).ravel().tolist()
    symbols, text, latex = _symbols(r.link)
    rows = []
    for letter, coeffs in (("a", den), ("b", num)):
        n = len(coeffs) - 1
        for i, c in enumerate(coeffs):
            expr = symbols.get(f"{letter}{n - i}")
            shown = "" if expr is None else code(expr)
            rows.append([Markup(f"{letter}<sub>{n - i}</sub>"), f"{c + 0.0:.10g}", shown])
    formula = Markup("W(s) = Δy(s)/ΔU(s) = k<sub>yu</sub>·({}) / ({})").format(
        _poly_html(num, "b"), _poly_html(den, "a")
    )
    return SimpleNamespace(
        formula=formula,
        k_yu=f"{float(w.k_yu):.10g}",
        D=f"{float(w.D_EHSD):.10g}",
        design=design_name(r.link),
        table=Table(["coefficient", "value", "in symbols"], rows, [False, True]),
        text=text,
        latex=latex,
    )


def _family_table(f: Family) -> Table:
    unit = " [s]" if f.parameter == "T" else " [-]"
    rows, classes = [], []
    for i, v in enumerate(f.values):
        rows.append([plain_number(float(v)), *_quality_cells(f.quality, i)])
        classes.append("" if is_stable(f.quality, i) else "unstable")
    header = [f"{f.parameter}{unit}", *(h for _, h, _ in _QUALITY_COLUMNS)]
    return Table(header, rows, [True, *_QUALITY_NUMERIC], classes)


def _unstable_table(f: Family) -> Table | None:
    stable = np.asarray(f.quality.stable)
    if np.all(stable):
        return None
    rows = []
    for i in np.flatnonzero(~stable):
        p = f.poles[i]
        rows.append([plain_number(float(f.values[i])), str(right_half(p)), pole_list(p)])
    head = f"{f.parameter} [s]" if f.parameter == "T" else f.parameter
    return Table([head, "poles with Re ≥ 0", "poles"], rows, [True, True])


def _threshold_table(
    x: np.ndarray, quality: Any, reference: Any, t_min: float, symbol: str
) -> tuple[Table, int, int]:
    """The table of a threshold study (the inertia's, the sample time's): at most about a
    dozen of its points, the last always; with how many points were skipped and of how
    many."""
    ts0 = float(reference.settling_time)
    n = x.size
    every = max(1, math.ceil(n / 12))
    idx = sorted(set(range(0, n, every)) | {n - 1})
    rows = []
    for i in idx:
        ts = figure(quality, "settling_time", i)
        change = 100 * (ts / ts0 - 1) if math.isfinite(ts) and ts0 > 0 else math.nan
        rows.append(
            [
                sig(float(x[i]) * 1e3, 3),
                sig(float(x[i]) / t_min, 3),
                table_number(ts),
                table_number(change, 3),
                table_number(figure(quality, "overshoot_percent", i), 3),
                character(quality, i),
            ]
        )
    header = [
        f"{symbol} [ms]",
        f"{symbol}/T_min [-]",
        "settling time [s]",
        "change [%]",
        "overshoot [%]",
        "character",
    ]
    return Table(header, rows, [True, True, True, True, True]), every, n


def _inertia(r: StudyResult) -> SimpleNamespace:
    st = r.inertia
    table, every, n = _threshold_table(st.t_in, st.quality, st.reference, st.t_min, "T_in")
    return SimpleNamespace(
        t_min_ms=sig(st.t_min * 1e3),
        threshold_ms=sig(st.threshold * 1e3),
        ratio=sig(st.ratio, 3),
        tolerance=f"{100 * st.tolerance:g}",
        every=every,
        points=n,
        table=table,
    )


def _costs_table(r: StudyResult) -> Table | None:
    """What the uncorrected and the corrected drive cost, in an engineer's units."""
    from ehsd.compute.costs import COST_UNITS

    if r.costs is None:
        return None
    base, corrected = r.costs
    rows = []
    for m in in_view("rank", "cost"):  # the costs the ranking shows, in its order
        name = m.name
        unit, factor = COST_UNITS[name]
        rows.append(
            [
                f"{m.label} [{unit or '-'}]",
                table_number(base[name] * factor, 3),
                table_number(corrected[name] * factor, 3),
            ]
        )
    return Table(["what it costs", "uncorrected", "corrected"], rows, [False, True, True])


def _sampling(r: StudyResult) -> SimpleNamespace | None:
    st = r.sampling
    if st is None:
        return None
    table, every, n = _threshold_table(st.sample_times, st.quality, st.reference, st.t_min, "T_s")
    link = parameters_text(st.link, number=plain_number) if st.link is not None else ""
    return SimpleNamespace(
        link=link,
        sentence=st.sentence(),
        every=every,
        points=n,
        table=table,
    )


def _map_tables(r: StudyResult) -> tuple[Table, Table | None]:
    m = r.map
    chars = np.asarray(m.quality.character)
    total = chars.size
    rows = [
        [c, str(int(np.sum(chars == c))), f"{100 * np.sum(chars == c) / total:.1f}"]
        for c in CHARACTERS
    ]
    counts = Table(["character", "designs", "share [%]"], rows, [False, True, True])
    fm = m.fastest_monotonic
    rows2 = []
    point = configured_point(r)
    if point is not None:
        rows2.append(
            [
                "configured design",
                sig(point[0]),
                sig(point[1]),
                table_number(figure(r.corrected, "settling_time")),
                table_number(figure(r.corrected, "overshoot_percent"), 3),
                character(r.corrected),
            ]
        )
    if fm is not None:
        rows2.append(
            [
                "fastest monotonic (grid)",
                sig(fm["k"]),
                sig(fm["T"]),
                table_number(fm["settling_time"]),
                "0",
                "monotonic",
            ]
        )
    header = ["design", "k [-]", "T [s]", "settling time [s]", "overshoot [%]", "character"]
    designs = Table(header, rows2, [False, True, True, True, True]) if rows2 else None
    return counts, designs


def _frequency_tables(r: StudyResult) -> tuple[Table, Table]:
    fr = r.frequency
    rec = [fr.margins.record(i) for i in (0, 1)]
    rows = [
        ["gain margin GM [dB]", *(table_number(x["gain_margin_db"]) for x in rec)],
        ["phase crossover ω_pc [rad/s]", *(table_number(x["phase_crossover"]) for x in rec)],
        ["phase margin PM [deg]", *(table_number(x["phase_margin_deg"]) for x in rec)],
        ["gain crossover ω_gc [rad/s]", *(table_number(x["gain_crossover"]) for x in rec)],
        [
            "closed-loop bandwidth (half power, −3.01 dB) [rad/s]",
            *(table_number(v) for v in fr.bandwidth),
        ],
        ["closed loop stable", *("yes" if x["stable"] else "no" for x in rec)],
    ]
    margins = Table(["figure", "uncorrected", "corrected"], rows, [False, True, True])
    prow = []
    for i, name in enumerate(("uncorrected", "corrected")):
        for p in fr.poles[i]:
            if math.isnan(p.real):
                continue
            wn = abs(p)
            damping = -p.real / wn if wn else math.nan
            prow.append([name, pole_text(complex(p)), table_number(wn), table_number(damping, 3)])
    header = ["drive", "pole λ [1/s]", "ωn [rad/s]", "ζ [-]"]
    return margins, Table(header, prow, [False, True, True, True])


def _step_cell(u: float, none: str) -> str:
    """A step height [V] of the key table: 3 significant digits, or why there is none."""
    return sig(u, 3) if u > 0 else none


def _physical(r: StudyResult, a: AmplitudeStudy) -> SimpleNamespace:
    """The physical drive's section: the key figures and the sweep over ΔU."""
    base, corr = a.baseline, a.corrected
    link = parameters_text(r.link, number=plain_number, skip_idle_inertia=True) or r.link.kind
    configured = volts(abs(a.configured))
    tol = f"{100 * a.tolerance:g} %"

    def last(values: Any) -> float:
        return float(np.asarray(values)[-1])

    key_rows = [
        [
            "linear range of ΔU: current command within ±I_max [V]",
            _step_cell(a.range_baseline, "none"),
            _step_cell(a.range_corrected, "none: an ideal derivative asks for an impulse"),
        ],
        [
            f"the linear figures hold within {tol} up to ΔU [V]",
            _step_cell(a.holds_baseline, "at no step"),
            _step_cell(a.holds_corrected, "at no step"),
        ],
        [
            f"settling time at ΔU = {configured}, linear model [s]",
            table_number(a.linear_baseline["settling_time"]),
            table_number(a.linear_corrected["settling_time"]),
        ],
        [
            f"settling time at ΔU = {configured}, physical drive [s]",
            table_number(last(base.settling_time)),
            table_number(last(corr.settling_time)),
        ],
        [
            f"overshoot at ΔU = {configured}, linear model [%]",
            table_number(a.linear_baseline["overshoot"], 3),
            table_number(a.linear_corrected["overshoot"], 3),
        ],
        [
            f"overshoot at ΔU = {configured}, physical drive [%]",
            table_number(last(base.overshoot), 3),
            table_number(last(corr.overshoot), 3),
        ],
        [
            f"current command beyond ±I_max at ΔU = {configured} [s]",
            table_number(last(base.saturated_time), 3),
            table_number(last(corr.saturated_time), 3),
        ],
        [
            f"peak piston velocity at ΔU = {configured} [m/s]",
            table_number(last(base.peak_velocity), 3),
            table_number(last(corr.peak_velocity), 3),
        ],
    ]
    key = Table(["figure", "uncorrected", link], key_rows, [False, True, True])
    header = ["ΔU [V]"]
    group = [
        "settling time [s]",
        "overshoot [%]",
        "time beyond ±I_max [s]",
        "peak current asked for [A]",
    ]
    header += group + group + ["speed-up [-]"]
    rows: list[list[Any]] = [
        [
            Markup("<i>linear model, any ΔU</i>"),
            table_number(a.linear_baseline["settling_time"]),
            table_number(a.linear_baseline["overshoot"], 3),
            "—",
            "—",
            table_number(a.linear_corrected["settling_time"]),
            table_number(a.linear_corrected["overshoot"], 3),
            "—",
            "—",
            table_number(a.linear_speedup, 3),
        ]
    ]
    for i, u in enumerate(np.asarray(a.steps, dtype=float).tolist()):
        row = [sig(u, 3)]
        for f in (base, corr):
            row += [
                table_number(float(np.asarray(f.settling_time)[i])),
                table_number(float(np.asarray(f.overshoot)[i]), 3),
                table_number(float(np.asarray(f.saturated_time)[i]), 3),
                table_number(float(np.asarray(f.peak_command)[i]), 3),
            ]
        row.append(table_number(float(np.asarray(a.speedup)[i]), 3))
        rows.append(row)
    sweep = Table(
        header,
        rows,
        [True] * len(header),
        groups=[("", 1), ("uncorrected", 4), (link, 4), ("", 1)],
    )
    return SimpleNamespace(
        configured=configured,
        smallest=volts(abs(float(a.steps[0]))),
        points=int(np.asarray(a.steps).size),
        link=link,
        tolerance=tol,
        key_table=key,
        sweep_table=sweep,
        impulse=a.range_corrected == 0,
        linear_speedup=sig(a.linear_speedup),
        physical_speedup=sig(a.physical_speedup),
    )


def _run_tables(timings: Mapping[str, float] | None) -> tuple[Table, Table | None]:
    from importlib.metadata import version

    import numba
    import scipy

    from ehsd import __version__

    versions = [
        ["ehsd", __version__],
        ["Python", platform.python_version()],
        ["numpy", np.__version__],
        ["scipy", scipy.__version__],
        ["numba", numba.__version__],
        ["matplotlib", version("matplotlib")],  # not imported here: helpers draw
        ["machine", f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()}"],
        ["generated", time.strftime("%Y-%m-%d %H:%M:%S %Z")],
    ]
    spent = None
    if timings:
        rows: list[list[Any]] = [[k, f"{v:.2f}"] for k, v in timings.items()]
        rows.append([Markup("<b>total</b>"), f"{sum(timings.values()):.2f}"])
        spent = Table(["stage", "time [s]"], rows, [False, True])
    return Table(["software and machine", "version"], versions), spent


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
        PNG bytes of every figure of the report (:func:`figure_names`).
    timings
        Seconds per stage, shown in the last section (never in ``summary.json``).
    files
        The report's other files (relative paths), listed with links.
    """
    return page_html(result, pngs, timings=timings, files=files, equation=equation_section(result))


def _captions(r: StudyResult, physical: SimpleNamespace | None) -> dict[str, str]:
    """Each figure's caption on the page, by name (the physical drive's with its section,
    :func:`_physical`)."""
    name = design_name(r.link)
    kf, Tf = r.k_family, r.T_family
    T_k = plain_number(Tf.fixed["k"])
    t_in_fixed = plain_number(float(kf.fixed.get("T_in", 0.0)))
    captions = {
        "step_baseline_corrected": f"Step response of the uncorrected drive and of {name}, "
        f"ΔU = {plain_number(r.step)} V, with the ±{plain_number(100 * r.band)} % band.",
        "family_k": f"Step responses of the real PD link for k = {values_text(kf.values)} at "
        f"T = 0, T_in = {t_in_fixed} s.",
        "family_T": f"Step responses of the real PD link for T = {values_text(Tf.values, ' s')} "
        f"at k = {T_k}, T_in = {t_in_fixed} s (unstable members not drawn).",
        "inertia_T_in": "Settling time and overshoot against the link's inertia T_in (log "
        "scale), with the ideal link's band, T_min and 0.1·T_min.",
        "sampling_T_s": "Settling time and overshoot of the link as a digital controller "
        "against its sample time T_s (log scale), with the continuous link's band, T_min and "
        "0.1·T_min.",
        "map_kT": "Character of the transient over the (k, T) plane, with the refined stability "
        "boundary T*(k), contours of settling time and overshoot, the configured and the "
        "fastest monotonic design.",
        "bode": "Open-loop Bode diagram of the uncorrected and the corrected drive with gain and "
        "phase margins, crossover frequencies and closed-loop bandwidth.",
        "poles": "Closed-loop poles of the uncorrected and the corrected drive.",
    }
    if physical is not None:
        captions["amplitude_sweep"] = (
            f"Settling time (log scale) and overshoot against the step ΔU from "
            f"{physical.smallest} to the configured {physical.configured}: the linear model "
            "(dashed, with the ±"
            f"{physical.tolerance} band) and the physical drive (markers), uncorrected and "
            f"with {name}; dotted, each one's linear range of ΔU; dash-dotted, the largest "
            "step for which the linear figures hold."
        )
        captions["amplitude_responses"] = (
            f"Step responses at the configured ΔU = {physical.configured}: the linear model "
            "(dashed) and the physical drive (solid), uncorrected and with "
            f"{name}, over the whole span and on a log time axis; dotted, the settling times."
        )
    return captions


def page_html(
    result: StudyResult,
    pngs: Mapping[str, bytes],
    *,
    timings: Mapping[str, float] | None,
    files: Sequence[str],
    equation: SimpleNamespace,
) -> str:
    """:func:`report_html` with the section of eq. (4) made already
    (:func:`equation_section`: the caller makes it while helpers draw).

    Parameters
    ----------
    result, pngs, timings, files
        As for :func:`report_html`.
    equation
        The section of eq. (4), from :func:`equation_section`.
    """
    r = result
    c = conclusions(r)
    name = design_name(r.link)
    kf, Tf = r.k_family, r.T_family
    T_k = plain_number(Tf.fixed["k"])
    physical = _physical(r, r.amplitude) if r.amplitude is not None else None
    captions = _captions(r, physical)
    figures = {
        key: SimpleNamespace(
            name=key, uri=data_uri(pngs[key]), caption=captions[key], number=number
        )
        for number, key in enumerate(figure_names(r), start=1)
    }
    numbers, contents = _sections(r)
    drive_table, link_table, inputs_table = _drive_tables(r)
    baseline_table = Table(
        ["drive", *(h for _, h, _ in _QUALITY_COLUMNS)],
        [
            ["uncorrected (W_c = 1)", *_quality_cells(r.baseline)],
            [
                parameters_text(r.link, number=plain_number, skip_idle_inertia=True) or r.link.kind,
                *_quality_cells(r.corrected),
            ],
        ],
        [False, *_QUALITY_NUMERIC],
        ["", "" if is_stable(r.corrected) else "unstable"],
    )
    record = r.T_limit.record()
    map_table, designs_table = _map_tables(r)
    margins_table, poles_table = _frequency_tables(r)
    versions_table, timings_table = _run_tables(timings)
    definitions = [
        SimpleNamespace(name=m.name, unit=m.display_unit, text=html_text(m))
        for m in METRIC.values()
    ]
    return render(
        "study.html.j2",
        title=f"ehsd study: {name}",
        lead=f"{cap(name)}; step ΔU = {plain_number(r.step)} V; settling band "
        f"±{plain_number(100 * r.band)} %."
        + (f" {r.settings.ranges}" if r.settings.ranges else ""),
        sections=contents,
        numbers=numbers,
        summary=[
            c.baseline[0],
            c.k_family[0],
            c.T_family[0],
            c.inertia[0],
            *([r.sampling.sentence()] if r.sampling is not None else []),
            c.map[0],
            c.frequency[0],
            *c.physical[:1],
        ],
        c=c,
        link=SimpleNamespace(
            title=r.link.title,
            kind=r.link.kind,
            formula=r.link.formula,
            entry_text=_ENTRY_TEXT[r.link.entry],
        ),
        drive_table=drive_table,
        link_table=link_table,
        inputs_table=inputs_table,
        tf=equation,
        figures=SimpleNamespace(**figures),
        baseline_table=baseline_table,
        costs_table=_costs_table(r),
        mass=plain_number(float(r.drive.m)),
        speedup=sig(r.speedup) if math.isfinite(r.speedup) else "",
        k_table=_family_table(kf),
        T_k=T_k,
        limit=SimpleNamespace(
            value=table_number(float(np.asarray(r.T_limit.limit)), 6),
            stable_at=table_number(record["stable_at"], 6),
            unstable_at=table_number(record["unstable_at"], 6),
        ),
        T_table=_family_table(Tf),
        unstable_table=_unstable_table(Tf),
        inertia=_inertia(r),
        sampling=_sampling(r),
        map_table=map_table,
        designs_table=designs_table,
        margins_table=margins_table,
        poles_table=poles_table,
        physical=physical,
        definitions=definitions,
        versions_table=versions_table,
        timings_table=timings_table,
        files=list(files),
    )
