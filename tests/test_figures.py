"""Every figure a report writes, as a reader sees it: no marker cut by the axes' edge or
drawn outside them, no text on top of other text.

matplotlib reports both after a layout pass (``Figure.draw_without_rendering``): a
marker's extent is its point in display coordinates ± half its size (points × dpi/72), a
text's is ``Text.get_window_extent``.  The figures are those of the study (the paper's
drive on a small grid, with the configured design at T = 0, above the zoomed rows and on
the fastest monotonic design), of the choice, of the Pareto front and of the robustness
check.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest

import ehsd
from ehsd.model.links import RealPD
from ehsd.report import figures as plots
from ehsd.report.study import study_figures

DRIVE = ehsd.preset("paper")


def _small_study(link: ehsd.Link) -> Any:
    settings = ehsd.StudySettings(
        k_family=(1.0, 3.0, 6.0),
        T_family=(0.01, 0.04, 0.1, 0.3),
        t_in_points=9,
        map_k=(0.5, 8.0, 40),
        map_T=(0.0, 0.6, 60),
        samples=301,
    )
    return ehsd.run_study(DRIVE, link, settings=settings)


def _drawn_texts(fig: Any) -> list[Any]:
    """The texts a reader sees: titles, labels, tick labels in view, legends, notes."""
    texts: list[Any] = [fig._suptitle, *fig.texts]
    for ax in fig.axes:
        texts += [ax.title, ax._left_title, ax._right_title, ax.xaxis.label, ax.yaxis.label]
        texts += [ax.xaxis.get_offset_text(), ax.yaxis.get_offset_text(), *ax.texts]
        for axis, (lo, hi) in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            lo, hi = sorted((lo, hi))
            for tick in axis.get_major_ticks():
                if lo <= tick.get_loc() <= hi:
                    texts.append(tick.label1)
        legend = ax.get_legend()
        if legend is not None:
            texts += [legend.get_title(), *legend.get_texts()]
    for legend in fig.legends:
        texts += [legend.get_title(), *legend.get_texts()]
    unique = {id(t): t for t in texts if t is not None}  # the suptitle is in fig.texts too
    return [t for t in unique.values() if t.get_visible() and t.get_text().strip()]


def layout_problems(fig: Any) -> list[str]:
    """What a reader would see wrong: markers outside their axes, overlapping texts."""
    from matplotlib.lines import Line2D

    fig.draw_without_rendering()
    renderer = fig.canvas.get_renderer()
    problems = []
    for ax in fig.axes:
        frame = ax.get_window_extent(renderer)
        (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
        for line in ax.get_lines():
            if not isinstance(line, Line2D) or line.get_marker() in (None, "", "None", " "):
                continue
            xy = np.asarray(line.get_xydata(), dtype=float)
            xy = xy[np.all(np.isfinite(xy), axis=1)]
            if line.get_clip_on():
                # a clipped point outside the view is not drawn; one inside must fit
                xy = xy[(xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)]
            if not len(xy):
                continue
            r = (line.get_markersize() / 2 + line.get_markeredgewidth() / 2) * fig.dpi / 72
            px = line.get_transform().transform(xy)
            out = (
                (px[:, 0] - r < frame.x0 - 0.5)
                | (px[:, 0] + r > frame.x1 + 0.5)
                | (px[:, 1] - r < frame.y0 - 0.5)
                | (px[:, 1] + r > frame.y1 + 0.5)
            )
            if np.any(out):
                problems.append(
                    f"marker {line.get_marker()!r} of {line.get_label()!r} at "
                    f"{xy[out][0].tolist()} is not inside the axes {ax.get_title()!r}"
                )
    boxes = [(t, t.get_window_extent(renderer).padded(-0.5)) for t in _drawn_texts(fig)]
    for (a, box_a), (b, box_b) in itertools.combinations(boxes, 2):
        if box_a.overlaps(box_b):
            problems.append(f"text {a.get_text()!r} overlaps {b.get_text()!r}")
    return problems


def _study_cases() -> list[tuple[str, ehsd.Link]]:
    return [
        ("paper", RealPD(k=6, T=0.04)),
        ("at T = 0", RealPD(k=5, T=0.0)),
        ("above the zoom", RealPD(k=6, T=0.3)),
        ("at the map's edge", RealPD(k=8, T=0.6)),
    ]


@pytest.fixture(scope="module")
def study_sets() -> dict[str, dict[str, Any]]:
    return {name: study_figures(_small_study(link)) for name, link in _study_cases()}


@pytest.mark.slow
@pytest.mark.parametrize("case", [name for name, _ in _study_cases()])
def test_study_figures_are_clean(study_sets: dict[str, dict[str, Any]], case: str) -> None:
    for name, fig in study_sets[case].items():
        assert layout_problems(fig) == [], name


def test_map_marks_stay_inside_and_visible(study_sets: dict[str, dict[str, Any]]) -> None:
    """A design above the zoomed rows widens the zoom instead of floating over the
    title; the legend gives the settling time with its unit."""
    fig = study_sets["above the zoom"]["map_kT"]
    ax = fig.axes[0]
    assert ax.get_ylim()[1] > 0.3
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(label.startswith("fastest monotonic") and "t_s = " in label for label in labels)


def test_family_colours_spread_over_the_drawn_members(
    study_sets: dict[str, dict[str, Any]],
) -> None:
    """Only the stable members are drawn, and they take the whole colour range; each
    entry names the member's value, the legend's title what they share."""
    ax = study_sets["paper"]["family_T"].axes[0]
    legend = ax.get_legend()
    entries = [t.get_text() for t in legend.get_texts() if t.get_text().startswith("T = ")]
    assert entries == ["T = 0.01 s", "T = 0.04 s", "T = 0.1 s"]
    assert legend.get_title().get_text() == "real-pd, k = 6, T_in = 0 s"
    colours = [line.get_color() for line in ax.get_lines() if line.get_label() in entries]
    first, last = colours[0], colours[-1]
    from matplotlib import colormaps

    assert np.allclose(first, colormaps["viridis"](0.0))
    assert np.allclose(last, colormaps["viridis"](0.85))


def test_poles_are_crosses(study_sets: dict[str, dict[str, Any]]) -> None:
    ax = study_sets["paper"]["poles"].axes[0]
    drives = [line for line in ax.get_lines() if line.get_linestyle() == "None"]
    assert drives and all(line.get_marker() == "x" for line in drives)


@pytest.fixture(scope="module")
def choice() -> Any:
    return ehsd.choose(DRIVE, kinds=("none", "real-pd", "ideal-pd", "pid", "lead-lag"))


@pytest.mark.slow
def test_choice_figure_is_clean_and_merges_equal_curves(choice: Any) -> None:
    fig = plots.choice_figure(choice)
    assert layout_problems(fig) == []
    legend = fig.axes[0].get_legend()
    assert legend is not None
    labels = [t.get_text() for t in legend.get_texts()]
    # the PD links and the PID tuned to the same transient: one entry, one curve
    merged = [label for label in labels if " = " in label.split(":")[0]]
    assert merged and all(label.count(":") == 1 for label in merged)
    assert len(fig.axes[0].get_lines()) < len(choice.ranking) + 3


@pytest.mark.slow
def test_pareto_figure_is_clean() -> None:
    front = ehsd.pareto(DRIVE, levels=(0.0, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0), cloud=128)
    fig = plots.pareto_figure(front)
    assert layout_problems(fig) == []
    labels = [t.get_text() for t in fig.axes[0].texts]
    assert len(labels) == len(set(labels)), labels


def test_robust_histograms_are_clean() -> None:
    check = ehsd.check_robust(
        DRIVE, RealPD(k=6, T=0.04), ehsd.Tolerances({"T_c": 0.2, "k_Qi": 0.1}), samples=200
    )
    fig = plots.robust_histograms_figure(check)
    assert layout_problems(fig) == []
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    # undershoot is 0 on every drive: a bar and its value, not an empty panel
    assert any(t.startswith("all 200 drives: 0") for t in texts), texts
    legends = [ax.get_legend() for ax in fig.axes]
    medians = [t.get_text() for lg in legends if lg is not None for t in lg.get_texts()]
    assert any(m.endswith(" s") for m in medians), medians


def test_the_check_sees_a_cut_marker_and_overlapping_text() -> None:
    """The check itself: a marker on the axes' edge and two texts on one spot fail."""
    fig = plots.new_figure(4.0, 3.0)
    ax = fig.subplots()
    ax.plot([0.0, 1.0], [0.0, 1.0])
    ax.plot([0.0], [0.5], "D", markersize=12, clip_on=False)
    ax.set_xlim(0.0, 1.0)
    ax.text(0.5, 0.5, "a label")
    ax.text(0.5, 0.5, "another")
    problems = layout_problems(fig)
    assert any(p.startswith("marker 'D'") for p in problems)
    assert any("overlaps" in p for p in problems)


def test_map_cells_meet_the_boundary() -> None:
    """A cell is centred on its grid point: the first unstable cell above a stable one
    reaches below the refined limit T*, and is drawn in the stable colour up to the line
    (above it the unstable fill covers the rest)."""
    x, y = np.array([1.0, 2.0]), np.array([0.0, 0.1, 0.2, 0.3])
    codes = np.array([[0.0, 2.0, 3.0, 3.0], [0.0, 2.0, 2.0, 3.0]])
    stable = codes < 3
    limit = (x, np.array([0.18, 0.28]))  # T* in the lower half of rows 2 and 3
    out = plots.fill_to_boundary(codes, x, y, stable, limit)
    assert out[0].tolist() == [0.0, 2.0, 2.0, 3.0]  # row 2 (from 0.15) reaches T* = 0.18
    assert out[1].tolist() == [0.0, 2.0, 2.0, 2.0]  # row 3 (from 0.25) reaches T* = 0.28
