"""``ehsd sweep`` a chunk at a time (:func:`ehsd.design.sweep.sweep_chunks`): the figures,
the CSV, the map and the table are those of the whole grid computed at once, for grids
that span several chunks (the chunk made small here); the CSV is put in place only whole.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import run

import ehsd
from ehsd.cli import sweep as cli_sweep
from ehsd.compute.quality import METRICS
from ehsd.design import sweep as design_sweep
from ehsd.design.sweep import GridFigures, sweep_chunks
from ehsd.report.data import metrics_csv
from ehsd.report.figures import map_figure, render_figure

AXES = {"k": np.linspace(1.0, 6.0, 7), "T": np.linspace(0.0, 0.2, 5)}  # 35 designs


@pytest.fixture
def files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("EHSD_DEBUG", raising=False)
    monkeypatch.setattr(design_sweep, "SWEEP_CHUNK", 4)  # 35 designs: 9 chunks
    return tmp_path


def _whole() -> ehsd.SweepResult:
    return ehsd.sweep(ehsd.preset("paper"), "real-pd", AXES, {"T_in": 0.0})


@pytest.mark.parametrize("chunk", [1, 4, 34, 35, 100])
def test_the_chunks_hold_the_grid_s_figures_design_by_design(chunk: int) -> None:
    whole = _whole()
    parts = list(sweep_chunks(ehsd.preset("paper"), "real-pd", AXES, {"T_in": 0.0}, chunk=chunk))
    assert [p.start for p in parts] == list(range(0, 35, chunk))
    assert parts[-1].stop == 35
    for name in METRICS:
        got = np.concatenate([np.asarray(p.quality.metric(name)) for p in parts])
        np.testing.assert_array_equal(got, np.asarray(whole.quality.metric(name)).ravel(), name)
    k, T = np.meshgrid(*AXES.values(), indexing="ij")
    np.testing.assert_array_equal(np.concatenate([p.values["k"] for p in parts]), k.ravel())
    np.testing.assert_array_equal(np.concatenate([p.values["T"] for p in parts]), T.ravel())


def test_a_drive_parameter_as_an_axis_and_a_stop() -> None:
    axes = {"T_c": [2e-3, 2.62e-3, 3e-3], "k": [2.0, 6.0]}
    whole = ehsd.sweep(ehsd.preset("paper"), "real-pd", axes, {"T": 0.04})
    parts = list(sweep_chunks(ehsd.preset("paper"), "real-pd", axes, {"T": 0.04}, chunk=2, stop=5))
    assert [(p.start, p.stop) for p in parts] == [(0, 2), (2, 4), (4, 5)]
    got = np.concatenate([np.asarray(p.quality.settling_time) for p in parts])
    np.testing.assert_array_equal(got, np.asarray(whole.quality.settling_time).ravel()[:5])


def test_bad_requests_are_refused_before_any_chunk() -> None:
    with pytest.raises(ehsd.ParameterError, match="chunk"):
        sweep_chunks(ehsd.preset("paper"), "real-pd", AXES, chunk=0)
    with pytest.raises(ehsd.ParameterError, match=r"link\.type"):
        sweep_chunks(ehsd.preset("paper"), "no-such-link", AXES)


def test_the_chunked_csv_is_the_whole_grid_s(
    capsys: pytest.CaptureFixture[str], files: Path
) -> None:
    status, out, err = run(capsys, "sweep", "--k", "1:6:7", "--T", "0:0.2:5", "--csv", "g.csv")
    assert status == 0 and out == "" and "35 rows to g.csv" in err
    whole = _whole()
    text, rows = metrics_csv(
        {name: (v, "" if name == "k" else "s") for name, v in whole.axes.items()}, whole.quality
    )
    assert rows == 35
    assert (files / "g.csv").read_text(encoding="utf-8") == text
    assert sorted(p.name for p in files.iterdir()) == ["g.csv"]


def test_a_failure_in_a_later_chunk_leaves_the_old_csv(
    capsys: pytest.CaptureFixture[str], files: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (files / "g.csv").write_text("old\n", encoding="utf-8")
    real = design_sweep.step_quality
    calls = []

    def failing(*args: object, **kwargs: object) -> object:
        calls.append(1)
        if len(calls) == 3:
            raise ehsd.ParameterError("test", "chunk 3", "no failure")
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(design_sweep, "step_quality", failing)
    status, _, err = run(capsys, "sweep", "--k", "1:6:7", "--T", "0:0.2:5", "--csv", "g.csv")
    assert status == 2 and "chunk 3" in err
    assert (files / "g.csv").read_text(encoding="utf-8") == "old\n"
    assert sorted(p.name for p in files.iterdir()) == ["g.csv"]  # no temporary file left


def test_the_map_of_the_kept_figures_is_the_whole_grid_s(
    capsys: pytest.CaptureFixture[str], files: Path
) -> None:
    status, out, err = run(
        capsys, "sweep", "--k", "1:6:7", "--T", "0:0.2:5", "--plot", "m.svg", "--csv", "g.csv"
    )
    assert status == 0 and out == "", err
    whole = _whole()
    kept = GridFigures.empty(whole.quality.shape)
    for part in sweep_chunks(ehsd.preset("paper"), "real-pd", AXES, {"T_in": 0.0}):
        kept.fill(part)
    for name in ("stable", "settling_time", "overshoot_percent", "character"):
        np.testing.assert_array_equal(getattr(kept, name), getattr(whole.quality, name), name)
    x, y = AXES.values()
    assert render_figure(map_figure(x, y, kept), "svg") == render_figure(
        map_figure(x, y, whole.quality), "svg"
    )
    assert (files / "m.svg").stat().st_size > 0 and (files / "g.csv").stat().st_size > 0


def test_the_summary_of_a_map_counts_the_whole_grid(
    capsys: pytest.CaptureFixture[str], files: Path
) -> None:
    status, out, _ = run(capsys, "sweep", "--k", "1:6:7", "--T", "0:0.2:5", "--plot", "m.png")
    assert status == 0
    counts = {c: int(np.sum(_whole().quality.character == c)) for c in ehsd.CHARACTERS}
    line = ", ".join(f"{n} {c}" for c, n in counts.items() if n)
    assert f"35 designs (k 1..6, T 0..0.2 s): {line};" in " ".join(out.split())


def test_the_table_computes_only_the_rows_it_shows(
    capsys: pytest.CaptureFixture[str], files: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(cli_sweep, "MAX_TABLE_ROWS", 6)
    done: list[int] = []
    real = design_sweep.step_quality

    def counted(drive: ehsd.DriveParameters, link: ehsd.Link, **kwargs: object) -> object:
        q = real(drive, link, **kwargs)  # type: ignore[arg-type]
        done.append(q.stable.size)
        return q

    monkeypatch.setattr(design_sweep, "step_quality", counted)
    status, out, _ = run(capsys, "sweep", "--k", "1:6:7", "--T", "0:0.2:5")
    assert status == 0 and done == [4, 2]
    rows = [line for line in out.splitlines() if line.strip()[:1].isdigit()]
    assert len(rows) == 6 and "... 29 more rows" in out
    whole = _whole()
    assert [r.split()[2] for r in rows] == whole.quality.character.ravel()[:6].tolist()
