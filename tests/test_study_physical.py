"""The study's report on a physical drive: where the linear study holds (issue 10, section 3).

``ehsd study`` on ``examples/paper-physical.toml`` (the paper's drive described
physically) gains a section with the sweep over the step's height ΔU, the linear ranges,
the largest steps for which the linear figures hold and the speed-up on the physical drive;
on ``examples/paper.toml`` (linear parameters only) the report is the linear study's.
Every number of the section is checked against
:func:`ehsd.design.saturation.amplitude_study` called here, not against the report's own
output; the figures with :func:`test_figures.layout_problems`.

The studies use a small ``[study]`` grid (the amplitude study does not depend on it).
"""

from __future__ import annotations

import contextlib
import csv
import html
import io
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_figures import layout_problems

import ehsd
from ehsd.cli import main
from ehsd.design.saturation import AmplitudeStudy, amplitude_study
from ehsd.report import study as _report
from ehsd.report.conclusions import summary_paragraph
from ehsd.report.data import AMPLITUDE_COLUMNS

REPO = Path(__file__).resolve().parents[1]
PHYSICAL = REPO / "examples" / "paper-physical.toml"
LINEAR = REPO / "examples" / "paper.toml"

#: A small grid for the linear part of the study (seconds instead of the full grid).
SMALL = """
[study]
k_family = [1, 3, 6]
T_family = [0.01, 0.04, 0.2]
t_in_points = 9
map_k = [1, 6, 12]
map_T = [0, 0.2, 12]
samples = 301
"""
SETTINGS = ehsd.StudySettings(
    k_family=(1.0, 3.0, 6.0),
    T_family=(0.01, 0.04, 0.2),
    t_in_points=9,
    map_k=(1.0, 6.0, 12),
    map_T=(0.0, 0.2, 12),
    samples=301,
)


def _run(example: Path, tmp: Path) -> dict[str, Any]:
    """``ehsd study`` on ``example`` with the small grid: its directory and stdout."""
    config = tmp / example.name
    config.write_text(example.read_text(encoding="utf-8") + SMALL, encoding="utf-8")
    out = tmp / "study"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        status = main(["study", str(config), "-o", str(out)])
    assert status == 0, stderr.getvalue()
    page = (out / "report.html").read_text(encoding="utf-8")
    return {"dir": out, "stdout": stdout.getvalue(), "page": page}


@pytest.fixture(scope="module")
def physical(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    return _run(PHYSICAL, tmp_path_factory.mktemp("physical"))


@pytest.fixture(scope="module")
def linear(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    return _run(LINEAR, tmp_path_factory.mktemp("linear"))


@pytest.fixture(scope="module")
def reference() -> AmplitudeStudy:
    """The amplitude study of the physical example, computed here."""
    cfg = ehsd.load_config(PHYSICAL)
    assert cfg.physical is not None
    return amplitude_study(cfg.physical, cfg.drive, cfg.link, step=cfg.step, band=cfg.band)


# --------------------------------------------------------------------------- the page


def _section(page: str) -> str:
    return page[page.index('<h2 id="physical">') : page.index('<h2 id="definitions">')]


def _tables(part: str) -> list[list[list[str]]]:
    """The tables of a part of the page: rows of cell texts (tags removed, unescaped)."""
    out = []
    for table in re.findall(r"<table>(.*?)</table>", part, re.S):
        rows = []
        for row in re.findall(r"<tr[^>]*>(.*?)</tr>", table, re.S):
            cells = re.findall(r"<t[dh][^>]*>(.*?)</t[dh]>", row, re.S)
            rows.append([html.unescape(re.sub(r"<[^>]+>", "", c)).strip() for c in cells])
        out.append(rows)
    return out


def _agrees(cell: str, value: float, digits: int) -> bool:
    """The cell writes ``value`` to ``digits`` significant digits (a dash for NaN)."""
    if not math.isfinite(value):
        return cell == "—"
    shown = float(cell.replace("−", "-"))
    if value == 0:
        return shown == 0
    unit = 10.0 ** (math.floor(math.log10(abs(value))) - digits + 1)
    return abs(shown - value) <= 0.5 * unit * (1 + 1e-9)


@pytest.mark.slow
def test_the_section_appears_for_the_physical_drive(physical: dict[str, Any]) -> None:
    page = physical["page"]
    assert '<a href="#physical">10. The physical drive: where the linear study holds</a>' in page
    assert '<h2 id="physical">10. The physical drive: where the linear study holds</h2>' in page
    assert '<h2 id="definitions">11. Definitions' in page and '<h2 id="run">12. About' in page
    # the series link adds the sampling figure
    names = _report.FIGURES + _report.SAMPLING_FIGURES + _report.PHYSICAL_FIGURES
    assert len(re.findall(r"<img\b", page)) == len(names)
    for name in _report.PHYSICAL_FIGURES:
        assert f'id="fig-{name}"' in _section(page)
        for ext in ("png", "svg"):
            assert (physical["dir"] / "figures" / f"{name}.{ext}").stat().st_size > 10_000
            assert f'href="figures/{name}.{ext}"' in page
        assert (physical["dir"] / "data" / f"{name}.csv").is_file()


@pytest.mark.slow
def test_no_section_without_a_physical_drive(linear: dict[str, Any]) -> None:
    page = linear["page"]
    assert 'id="physical"' not in page and "physical drive" not in page
    assert '<h2 id="definitions">10. Definitions' in page and '<h2 id="run">11. About' in page
    figures = sorted(p.stem for p in (linear["dir"] / "figures").iterdir())
    shown = _report.FIGURES + _report.SAMPLING_FIGURES
    assert figures == sorted(n for n in shown for _ in ("png", "svg"))
    assert not list((linear["dir"] / "data").glob("amplitude_*"))


def test_the_sweep_table_is_the_amplitude_study(
    physical: dict[str, Any], reference: AmplitudeStudy
) -> None:
    a = reference
    key, sweep = _tables(_section(physical["page"]))
    groups, header, lin, *rows = sweep
    assert groups[1:3] == ["uncorrected", "k = 6, T = 0.04 s"]
    assert header[0] == "ΔU [V]" and header[-1] == "speed-up [-]"
    assert header[1:5] == header[5:9]
    assert header[1:5] == [
        "settling time [s]",
        "overshoot [%]",
        "time beyond ±I_max [s]",
        "peak current asked for [A]",
    ]
    # the linear model's row: its figures do not depend on ΔU
    assert lin[0] == "linear model, any ΔU"
    assert _agrees(lin[1], a.linear_baseline["settling_time"], 4)
    assert _agrees(lin[2], a.linear_baseline["overshoot"], 3)
    assert _agrees(lin[5], a.linear_corrected["settling_time"], 4)
    assert _agrees(lin[6], a.linear_corrected["overshoot"], 3)
    assert _agrees(lin[9], a.linear_speedup, 3)
    assert len(rows) == a.steps.size
    for i, row in enumerate(rows):
        assert _agrees(row[0], float(a.steps[i]), 3)
        for offset, f in ((1, a.baseline), (5, a.corrected)):
            assert _agrees(row[offset], float(f.settling_time[i]), 4), (i, row)
            assert _agrees(row[offset + 1], float(f.overshoot[i]), 3), (i, row)
            assert _agrees(row[offset + 2], float(f.saturated_time[i]), 3), (i, row)
            assert _agrees(row[offset + 3], float(f.peak_command[i]), 3), (i, row)
        assert _agrees(row[9], float(a.speedup[i]), 3), (i, row)
    # the key figures: the linear ranges and how far the linear figures hold
    rows_by_name = {row[0]: row[1:] for row in key}
    ranges = rows_by_name["linear range of ΔU: current command within ±I_max [V]"]
    assert _agrees(ranges[0], a.range_baseline, 3)
    # the paper's link is an ideal PD (T_in = 0): no linear range at all
    assert a.range_corrected == 0 and ranges[1].startswith("none: an ideal derivative")
    holds = rows_by_name["the linear figures hold within 10 % up to ΔU [V]"]
    assert _agrees(holds[0], a.holds_baseline, 3)
    assert a.holds_corrected == 0 and holds[1] == "at no step"
    settled = rows_by_name["settling time at ΔU = 27 V, physical drive [s]"]
    assert _agrees(settled[0], float(a.baseline.settling_time[-1]), 4)
    assert _agrees(settled[1], float(a.corrected.settling_time[-1]), 4)
    speedups = re.search(
        r"linear model <b>([^<]+)</b>, physical drive <b>([^<]+)</b>", _section(physical["page"])
    )
    assert speedups is not None
    assert _agrees(speedups[1], a.linear_speedup, 3)
    assert _agrees(speedups[2], a.physical_speedup, 3)


def test_the_paragraph_says_it_in_one_sentence(
    physical: dict[str, Any], linear: dict[str, Any], reference: AmplitudeStudy
) -> None:
    sentence = reference.sentence()
    lines = physical["stdout"].splitlines()
    assert len(lines) == 1 and sentence in lines[0]
    assert lines[0].count("On the physical drive") == 1
    assert sentence in html.unescape(_section(physical["page"]))
    assert "On the physical drive" not in linear["stdout"]


def test_the_sentences_follow_the_numbers(physical: dict[str, Any]) -> None:
    text = html.unescape(_section(physical["page"]))
    # the paper's 7x is a small-signal result: at 27 V the step is rate-limited
    assert "the step is rate-limited by the valve's flow at the current limit" in text
    assert "Without the link its current stays within ±I_max up to ΔU = 570 mV" in text
    assert "where the linear model promises 7.64 times at any step" in text


# --------------------------------------------------------------------------- the files


def _read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with path.open(encoding="utf-8", newline="") as f:
        header, *rows = list(csv.reader(f))
    return header, rows


def _floats(rows: list[list[str]], j: int) -> np.ndarray:
    return np.array([float(r[j]) if r[j] else math.nan for r in rows])


def test_the_csv_files_are_the_amplitude_study(
    physical: dict[str, Any], reference: AmplitudeStudy
) -> None:
    a = reference
    header, rows = _read_csv(physical["dir"] / "data" / "amplitude_sweep.csv")
    expected = ["step [V]"]
    for name in ("baseline", "corrected"):
        expected += [f"{q} {name} [{u}]" for q, u in AMPLITUDE_COLUMNS]
    expected += ["speedup [-]"]
    for name in ("baseline", "corrected"):
        expected += [f"linear settling_time {name} [s]", f"linear overshoot {name} [%]"]
    assert header == expected
    assert len(rows) == a.steps.size
    np.testing.assert_array_equal(_floats(rows, 0), a.steps)
    for offset, figures in ((1, a.baseline), (1 + len(AMPLITUDE_COLUMNS), a.corrected)):
        for j, (quantity, _) in enumerate(AMPLITUDE_COLUMNS):
            np.testing.assert_array_equal(
                _floats(rows, offset + j), np.asarray(getattr(figures, quantity)), quantity
            )
    n = 1 + 2 * len(AMPLITUDE_COLUMNS)
    np.testing.assert_array_equal(_floats(rows, n), a.speedup)
    for k, linear in enumerate((a.linear_baseline, a.linear_corrected)):
        assert set(_floats(rows, n + 1 + 2 * k)) == {linear["settling_time"]}
        assert set(_floats(rows, n + 2 + 2 * k)) == {linear["overshoot"]}
    header, rows = _read_csv(physical["dir"] / "data" / "amplitude_responses.csv")
    assert header == [
        "t [s]",
        "y linear baseline [m]",
        "y linear corrected [m]",
        "y nonlinear baseline [m]",
        "y nonlinear corrected [m]",
    ]
    np.testing.assert_array_equal(_floats(rows, 0), a.t)
    for i in range(4):
        np.testing.assert_array_equal(_floats(rows, 1 + i), a.y[i])


# --------------------------------------------------------------------------- the figures


@pytest.fixture(scope="module", params=["paper-physical", "feed-drive"])
def study(request: pytest.FixtureRequest) -> Any:
    cfg = ehsd.load_config(REPO / "examples" / f"{request.param}.toml")
    return ehsd.run_study(
        cfg.drive,
        cfg.link,
        step=cfg.step,
        band=cfg.band,
        settings=SETTINGS,
        physical=cfg.physical,
    )


@pytest.mark.slow
def test_the_new_figures_are_clean(study: Any) -> None:
    figures = _report.study_figures(study)
    assert list(figures) == list(_report.figure_names(study))
    for name in _report.PHYSICAL_FIGURES:
        assert layout_problems(figures[name]) == [], name


def test_the_sweep_figure_shows_linear_lines_and_physical_curves(study: Any) -> None:
    a = study.amplitude
    fig = _report.study_figures(study)["amplitude_sweep"]
    top, bottom = fig.axes[:2]
    assert top.get_xscale() == "log" and top.get_yscale() == "log"
    lines = [ln for ln in top.get_lines() if len(ln.get_xdata())]
    curves = [ln for ln in lines if ln.get_marker() not in ("None", "", None)]
    assert len(curves) == 2
    for curve, figures in zip(curves, (a.baseline, a.corrected), strict=True):
        np.testing.assert_array_equal(curve.get_ydata(), figures.settling_time)
    levels = {float(ln.get_ydata()[0]) for ln in lines if ln.get_linestyle() == "--"}
    assert levels == {a.linear_baseline["settling_time"], a.linear_corrected["settling_time"]}
    # every mark inside the view is a vertical line on both panels
    lo = float(abs(a.steps[0])) / 1.33
    marks = {a.range_baseline, a.range_corrected, a.holds_baseline, a.holds_corrected}
    shown = {m for m in marks if m >= lo}
    for ax in (top, bottom):
        drawn = {
            float(ln.get_xdata()[0])
            for ln in ax.get_lines()
            if ln.get_linestyle() in (":", "-.") and len(ln.get_xdata())
        }
        assert drawn == shown
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert len([t for t in texts if "linear figures hold" in t]) == 2
    assert len([t for t in texts if "I_max" in t]) == 2


def test_the_responses_figure_shows_all_four(study: Any) -> None:
    a = study.amplitude
    fig = _report.study_figures(study)["amplitude_responses"]
    full, logt = fig.axes[:2]
    assert full.get_xscale() == "linear" and logt.get_xscale() == "log"
    # the log axis shows the linear model's start and the physical drive's end
    left, right = logt.get_xlim()
    assert left < 0.2 * a.linear_corrected["settling_time"]
    assert right >= float(a.corrected.settling_time[-1])
    curves = [ln for ln in full.get_lines() if len(ln.get_xdata()) > 10]
    assert len(curves) == 4
    labels = [c.get_label() for c in curves]
    assert sum("linear model" in t for t in labels) == 2
    assert sum("physical drive" in t for t in labels) == 2
    # a curve on another is drawn narrower on top of it, so both stay visible
    base, corr = curves[2], curves[3]
    if np.max(np.abs(a.y[3] - a.y[2])) <= 1e-3 * abs(a.y[0][-1]):
        assert "on the uncorrected curve" in corr.get_label()
    assert corr.get_linewidth() < base.get_linewidth()
    assert corr.get_zorder() >= base.get_zorder()


def test_summary_paragraph_has_the_sentence_once(study: Any) -> None:
    text = summary_paragraph(study)
    assert text.count(study.amplitude.sentence()) == 1
    assert text.endswith(study.amplitude.sentence())
