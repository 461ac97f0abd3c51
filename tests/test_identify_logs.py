"""Reading a drive's logs: units to SI, and every defect refused in one line that names the
file, the line or the column (the expected messages are written here, not copied)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ehsd.identification import logs
from ehsd.identification.logs import LogError, read_log


def _write(tmp_path: Path, header: str, rows: list[str], name: str = "test.csv") -> Path:
    path = tmp_path / name
    path.write_text(header + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def _rows(n: int = 50, h: float = 1.0, start: float = 0.0) -> list[str]:
    """n rows of (t, u, y): a step at the 5th sample and a ramp of 0.1 per sample after it."""
    return [f"{start + k * h:g}, {0 if k < 5 else 2.7}, {0.1 * max(k - 5, 0):g}" for k in range(n)]


def _error(path: Path, **kw: object) -> str:
    with pytest.raises(LogError) as info:
        read_log(path, **kw)  # type: ignore[arg-type]
    message = str(info.value)
    assert "\n" not in message and message.startswith(str(path))
    return message


def test_units_in_brackets_are_converted_to_si(tmp_path: Path) -> None:
    rows = [f"{k}, 2.7, {0.5 * k}, {100 + k}, {-(k % 3)}" for k in range(30)]
    log = read_log(_write(tmp_path, "t [ms], u [V], y [mm], i [mA], p_a [bar]", rows))
    assert log.sample_time == pytest.approx(1e-3, rel=1e-12)
    assert log.t[0] == 0.0 and log.t[-1] == pytest.approx(0.029, rel=1e-12)
    assert log.y[4] == pytest.approx(2e-3, rel=1e-12)  # 2 mm
    assert log.columns["i"][1] == pytest.approx(0.101, rel=1e-12)  # 101 mA
    assert log.columns["p_a"][2] == pytest.approx(-2e5, rel=1e-12)  # -2 bar
    assert log.units == {"t": "ms", "u": "V", "y": "mm", "i": "mA", "p_a": "bar"}
    assert len(log) == 30 and not log.resampled


def test_a_column_without_a_unit_is_si(tmp_path: Path) -> None:
    log = read_log(_write(tmp_path, "t, u, y", _rows(h=0.002)))
    assert log.sample_time == pytest.approx(0.002, rel=1e-12)
    assert log.y[-1] == pytest.approx(0.1 * 44, rel=1e-12)


def test_comments_are_skipped_and_lines_counted(tmp_path: Path) -> None:
    rows = _rows()
    rows[10] = "# the logger paused here (a comment)"
    rows.insert(20, "20.5, 2.7, nan")  # the file's line 1 (comment) + 1 (header) + 21
    path = tmp_path / "c.csv"
    path.write_text("# bench 3, 2026-12-25\nt [s], u [V], y [m]\n" + "\n".join(rows) + "\n")
    message = _error(path)
    assert message == f"{path}: line 23: cell 3 is nan: expected a finite number"


def test_jitter_within_one_percent_is_uniform_sampling(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    rows = [f"{k * 1e-3 + rng.uniform(-4e-6, 4e-6):.9f}, 1, {k}" for k in range(100)]
    log = read_log(_write(tmp_path, "t [s], u [V], y [um]", rows))
    assert np.allclose(np.diff(log.t), log.sample_time, rtol=1e-12, atol=0)


def test_uneven_sampling_is_refused_or_resampled_on_request(tmp_path: Path) -> None:
    t = np.concatenate([np.arange(40) * 1e-3, 0.039 + np.arange(1, 21) * 2e-3])
    rows = [f"{x:.6f}, {x * 10:.9g}, {x * 3:.9g}" for x in t]  # u and y linear in t
    path = _write(tmp_path, "t [s], u [V], y [m]", rows)
    message = _error(path)
    # 39 steps of 1 ms, then 20 of 2 ms: the first of those, into the 41st sample (line 42)
    assert message.startswith(f"{path}: line 42: a sample step of 0.002 s against the median")
    assert "expected uniform sampling" in message and "--resample" in message
    log = read_log(path, resample=True)
    assert log.resampled
    step = float(np.median(np.diff(t)))
    assert log.sample_time == pytest.approx(step, rel=1e-9)
    assert np.allclose(log.u, 10 * log.t, rtol=0, atol=1e-12)  # linear data: exact
    assert np.allclose(log.y, 3 * log.t, rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    ("row", "expected"),
    [
        ("11, 2.7, 0.5", "line 15: the time goes back from 12 s: expected time stamps"),
        ("12, 2.7, 0.5", "line 15: the time repeats 12 s: expected time stamps"),
    ],
)
def test_unsorted_or_repeated_time_stamps(tmp_path: Path, row: str, expected: str) -> None:
    rows = _rows()
    rows.insert(13, row)  # after t = 12 (the file's line 14): the row at line 15
    path = _write(tmp_path, "t [s], u [V], y [m]", rows)
    assert _error(path).startswith(f"{path}: {expected}")


@pytest.mark.parametrize(
    ("cell", "expected"),
    [
        ("", "cell 2 is empty: expected a number"),
        ("2,7", "4 cells: expected 3, one per column"),
        ("abc", "cell 2 is 'abc': expected a number"),
        ("inf", "cell 2 is inf: expected a finite number"),
    ],
)
def test_a_bad_cell_names_its_line_and_column(tmp_path: Path, cell: str, expected: str) -> None:
    rows = _rows()
    rows[7] = f"7, {cell}, 0.2"
    path = _write(tmp_path, "t [s], u [V], y [m]", rows)
    assert _error(path) == f"{path}: line 9: {expected}"


def test_a_short_row_names_its_line(tmp_path: Path) -> None:
    rows = _rows()
    rows[3] = "3, 0"
    path = _write(tmp_path, "t [s], u [V], y [m]", rows)
    assert _error(path) == f"{path}: line 5: 2 cells: expected 3, one per column"


@pytest.mark.parametrize(
    ("header", "expected"),
    [
        ("t [s], u [V]", "line 1: no column y: expected at least t, u, y"),
        ("t [s], u [V], y [m], z [m]", "column 'z [m]': unknown: expected one of t, u, y, i,"),
        ("t [s], u [V], y [m], y [mm]", "column 'y [mm]': appears twice"),
        ("t [s], u [V], y [V]", "column 'y [V]': expected "),
        ("t [s], u [V], y [furlongs2]", "column 'y [furlongs2]': expected "),
        ("t [s], u [V], y (mm)", "line 1: header cell 'y (mm)': expected a name with its unit"),
    ],
)
def test_a_bad_header_names_its_column(tmp_path: Path, header: str, expected: str) -> None:
    width = header.count(",") + 1
    rows = [", ".join(["1"] * width)] * 30
    path = _write(tmp_path, header, rows)
    assert _error(path).startswith(f"{path}: {expected}")


def test_a_unit_of_another_dimension_says_which_one_fits(tmp_path: Path) -> None:
    path = _write(tmp_path, "t [s], u [V], y [V]", _rows())
    message = _error(path)
    assert "m" in message.split("expected", 1)[1] and "voltage" in message


def test_too_short_empty_and_headerless_logs(tmp_path: Path) -> None:
    path = _write(tmp_path, "t [s], u [V], y [m]", _rows(n=10))
    assert _error(path) == (
        f"{path}: has 10 samples: expected at least 20 (a log must cover the drive's dynamics)"
    )
    empty = _write(tmp_path, "t [s], u [V], y [m]", [], name="empty.csv")
    assert _error(empty) == f"{empty}: has no data rows: expected at least 20"
    bare = tmp_path / "bare.csv"
    bare.write_text("# nothing but a comment\n\n", encoding="utf-8")
    assert "has no header" in _error(bare)


def test_a_file_that_cannot_be_read(tmp_path: Path) -> None:
    missing = tmp_path / "nope.csv"
    assert _error(missing).startswith(f"{missing}: cannot be read")
    binary = tmp_path / "bin.csv"
    binary.write_bytes(b"\xff\xfe\x00t")
    assert "cannot be read as UTF-8 text" in _error(binary)


def test_a_log_too_large_is_refused_with_its_size_before_it_is_read(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = _write(tmp_path, "t [s], u [V], y [m]", _rows(n=60_000))
    size = path.stat().st_size
    monkeypatch.setattr(logs, "MAX_BYTES", size - 1)
    read = []
    monkeypatch.setattr(Path, "read_text", lambda self, **kw: read.append(self) or "")
    message = _error(path)
    assert message == (
        f"{path}: is {size / 2**20:,.0f} MB: expected at most {(size - 1) / 2**20:.0f} MB "
        "(decimate it, or split the test into several files fitted jointly)"
    )
    assert read == []  # refused from its size alone
