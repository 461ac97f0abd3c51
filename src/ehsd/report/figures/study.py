"""The study report's figures, by name: which ones a study has (:func:`figure_names`, in
the report's order) and each one drawn from the :class:`~ehsd.design.study.StudyResult`
(:func:`study_figure`), with its title, legend names and marked designs."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ehsd.errors import ParameterError
from ehsd.model.links import RealPD
from ehsd.report.conclusions import configured_point, figure, is_stable
from ehsd.report.figures.frequency import bode_figure, poles_figure
from ehsd.report.figures.maps import map_figure
from ehsd.report.figures.physical import amplitude_figure, amplitude_responses_figure
from ehsd.report.figures.responses import transient_figure
from ehsd.report.figures.thresholds import inertia_figure, sampling_figure
from ehsd.report.text import link_label, parameters_text, plain_number, sig, unit_suffix

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ehsd.design.study import StudyResult

__all__ = [
    "FIGURES",
    "PHYSICAL_FIGURES",
    "SAMPLING_FIGURES",
    "figure_names",
    "study_figure",
    "study_figures",
]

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

#: The figure of the digital link's sample time, after the inertia's (a series link).
SAMPLING_FIGURES = ("sampling_T_s",)

#: The figures a physical drive adds (:mod:`ehsd.report.figures.physical`), after
#: :data:`FIGURES`: the sweep over the step's height and the responses at the configured
#: step.
PHYSICAL_FIGURES = ("amplitude_sweep", "amplitude_responses")


def figure_names(result: StudyResult) -> tuple[str, ...]:
    """The figures of ``result``'s report, in its order: :data:`FIGURES` (with
    :data:`SAMPLING_FIGURES` after the inertia's where the link can be sampled), and with
    a physical drive :data:`PHYSICAL_FIGURES`.

    Parameters
    ----------
    result
        The study.
    """
    names = list(FIGURES)
    if result.sampling is not None:
        at = names.index("inertia_T_in") + 1
        names[at:at] = SAMPLING_FIGURES
    return (*names, *(PHYSICAL_FIGURES if result.amplitude is not None else ()))


def study_figures(result: StudyResult) -> dict[str, Figure]:
    """Every figure of the study, by name (:func:`figure_names`, in its order), as
    matplotlib figures.

    Parameters
    ----------
    result
        The study.
    """
    return {name: study_figure(result, name) for name in figure_names(result)}


def study_figure(result: StudyResult, name: str) -> Figure:
    """One figure of the study (a name of :func:`figure_names`).

    Parameters
    ----------
    result
        The study.
    name
        The figure's name (``"map_kT"``).

    Raises
    ------
    ParameterError
        If the study has no figure of that name.
    """
    if name not in figure_names(result):
        raise ParameterError("figure", name, f"one of {', '.join(figure_names(result))}")
    r = result
    band = r.band
    corrected = link_label(r.link)
    labels = ["none (uncorrected)", corrected]
    if name == "step_baseline_corrected":
        stable_c = is_stable(r.corrected)
        ts = [
            figure(q, "settling_time") if is_stable(q) else None for q in (r.baseline, r.corrected)
        ]
        shown = [f", t_s = {sig(v)} s (dotted)" if v is not None else "" for v in ts]
        return transient_figure(
            r.t,
            [
                ("none (uncorrected)" + shown[0], r.y_baseline),
                (corrected + shown[1], r.y_corrected),
            ],
            settling=ts,
            title=f"Step response, ΔU = {plain_number(r.step)} V: uncorrected and corrected drive",
            steady_state=[figure(r.baseline, "steady_state"), figure(r.corrected, "steady_state")],
            band=band,
            note=None if stable_c else f"{corrected}: unstable, not drawn",
        )
    if name in ("family_k", "family_T"):
        return _family_figure(r, name)
    if name == "inertia_T_in":
        return inertia_figure(
            r.inertia,
            title=(
                "Inertia of the link against condition (3): "
                f"k = {plain_number(float(getattr(r.link, 'k', 6.0)))}"
                if r.link.pd_point() is not None
                else "Inertia of the link against condition (3)"
            ),
        )
    if name == "sampling_T_s" and r.sampling is not None:
        return sampling_figure(
            r.sampling,
            title="The digital link: "
            + (parameters_text(r.sampling.link) if r.sampling.link is not None else "its T_s"),
        )
    if name == "map_kT":
        return _map_figure(r)
    if name == "bode":
        return bode_figure(r.frequency, labels)
    if name == "poles":
        return poles_figure(r.frequency.poles, labels)
    a = r.amplitude
    assert a is not None  # the names left are the physical drive's
    short = parameters_text(r.link, skip_idle_inertia=True)
    names = ("none (uncorrected)", f"{r.link.kind} {short}" if short else r.link.kind)
    if name == "amplitude_sweep":
        return amplitude_figure(a, labels=names, k_yu=float(r.drive.k_yu))
    return amplitude_responses_figure(
        a,
        labels=names,
        steady_state=float(r.drive.k_yu) * r.step,
        band=band,
        linear=(r.t, r.y_baseline, r.y_corrected),
    )


def _family_figure(r: StudyResult, name: str) -> Figure:
    """The family over k (Fig. 5) or over T (Fig. 6): each member's transient, the
    unstable ones named in a note."""
    f, fig_title = {
        "family_k": (r.k_family, "Family over k (Fig. 5 of the paper)"),
        "family_T": (r.T_family, "Family over T (Fig. 6 of the paper)"),
    }[name]
    stable = np.asarray(f.quality.stable)
    unit = unit_suffix(RealPD.UNITS[f.parameter])
    # each entry names the member's value; the legend's title what they share
    curves = [
        (f"{f.parameter} = {plain_number(float(v))}{unit}", f.y[i]) for i, v in enumerate(f.values)
    ]
    shared = ", ".join(
        f"{n} = {plain_number(float(value))}{unit_suffix(RealPD.UNITS[n])}"
        for n, value in f.fixed.items()
    )
    unstable = [float(v) for v, ok in zip(f.values, stable, strict=True) if not ok]
    note = None
    if unstable:
        note = f"unstable, not drawn: {f.parameter} = " + ", ".join(
            plain_number(v) + unit for v in unstable
        )
    return transient_figure(
        f.t,
        curves,
        title=fig_title,
        steady_state=[
            None if not ok else y
            for ok, y in zip(
                stable, np.asarray(f.quality.steady_state, dtype=float).tolist(), strict=True
            )
        ],
        band=r.band,
        colormap="viridis",
        note=note,
        legend_title=f"{RealPD.kind}, {shared}" if shared else RealPD.kind,
    )


def _map_figure(r: StudyResult) -> Figure:
    """The (k, T) map with the refined boundary T*(k), the configured and the fastest
    monotonic design."""
    m = r.map
    marks = []
    point = configured_point(r)
    if point is not None:
        marks.append(
            (
                f"configured: k = {plain_number(point[0])}, T = {plain_number(point[1])} s",
                *point,
                "*",
            )
        )
    if m.fastest_monotonic is not None:
        fm = m.fastest_monotonic
        marks.append(
            (
                f"fastest monotonic: k = {sig(fm['k'])}, T = {sig(fm['T'])} s, "
                f"t_s = {sig(fm['settling_time'])} s",
                fm["k"],
                fm["T"],
                "D",
            )
        )
    t_in = float(r.k_family.fixed.get("T_in", 0.0))
    return map_figure(
        m.k,
        m.T,
        m.quality,
        boundary=(m.k, np.asarray(m.limit.limit, dtype=float)),
        boundary_label="stability boundary T*(k)",
        marks=marks,
        title=f"Real PD link over (k, T), T_in = {plain_number(t_in)} s",
    )
