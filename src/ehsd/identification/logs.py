"""The drive's measurements, read: time-domain logs of a test, as CSV with units.

A log is a CSV file whose first line that is not a comment (``#``) names its columns, each
with its unit in brackets: ``t [ms], u [V], y [mm], i [mA]``.  A column without a unit is
taken as SI, as a bare number in a config is.  ``t``, ``u`` (the command, V) and ``y``
(the position) are required; ``i`` (the valve current), ``v`` (the velocity), ``p_a`` and
``p_b`` (the chambers' pressures) and ``F_load`` (the load force) are optional.  Every
column is converted once to SI (:data:`COLUMNS` lists each one's SI unit).

What cannot be fitted is refused in one line that names the file, the line or the column
and what was expected (:class:`LogError`): unsorted or repeated time stamps, a sampling
that is not uniform (unless ``resample=True`` asks for the log to be interpolated onto a
uniform grid), an empty or non-numeric cell, NaN or infinity, a row with too few or too
many cells, a missing, unknown or repeated column, a unit that does not fit its column, a
log of fewer than :data:`MIN_SAMPLES` samples, and a file larger than :data:`MAX_BYTES`
(refused with its size before it is read, never a memory blow-up).
"""

from __future__ import annotations

import io
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ehsd.config.units import to_si
from ehsd.errors import EhsdError, UnitError
from ehsd.model.records import FloatArray

__all__ = [
    "COLUMNS",
    "JITTER",
    "MAX_BYTES",
    "MIN_SAMPLES",
    "REQUIRED",
    "Log",
    "LogError",
    "Table",
    "read_log",
    "read_table",
]

#: The columns a log may have, with their SI units.
COLUMNS: dict[str, str] = {
    "t": "s",
    "u": "V",
    "y": "m",
    "i": "A",
    "v": "m/s",
    "p_a": "Pa",
    "p_b": "Pa",
    "F_load": "N",
}
#: The columns a log must have.
REQUIRED = ("t", "u", "y")
#: Fewer samples than this cannot show a drive's dynamics, whatever the sample time.
MIN_SAMPLES = 20
#: The largest log read (bytes): 256 MB is about 5 million rows of four columns.
MAX_BYTES = 256 * 2**20
#: The largest deviation of a sample step from the median step, relative to it, that is
#: still uniform sampling (a logger's time stamps printed to a few digits).
JITTER = 0.01

_HEADER = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[(.*)\])?\s*$")


class LogError(EhsdError, ValueError):
    """A log cannot be used as given; the message names the file, the line or the column,
    and what is expected.

    Parameters
    ----------
    path
        The file.
    where
        ``"line 12"``, ``"column 'y [mm]'"``, or ``""`` for the file as a whole.
    message
        What is wrong and what is expected.
    """

    def __init__(self, path: str | os.PathLike[str], where: str, message: str) -> None:
        self.path = str(path)
        self.where = where
        super().__init__(f"{self.path}{': ' + where if where else ''}: {message}")


@dataclass(frozen=True)
class Log:
    """A log in SI: its time stamps and its columns.

    Attributes
    ----------
    path
        The file it was read from.
    t
        Time stamps [s], uniform, as the file has them (not shifted to 0).
    columns
        Each column of the file but ``t`` in SI (:data:`COLUMNS`), keyed by name.
    units
        The unit each column was written in (``""`` for SI without one).
    resampled
        Whether the file's samples were interpolated onto a uniform grid.
    """

    path: str
    t: FloatArray
    columns: dict[str, FloatArray]
    units: dict[str, str] = field(default_factory=dict)
    resampled: bool = False

    @property
    def sample_time(self) -> float:
        """The sample time [s]."""
        return float((self.t[-1] - self.t[0]) / (self.t.size - 1))

    @property
    def u(self) -> FloatArray:
        """The command [V]."""
        return self.columns["u"]

    @property
    def y(self) -> FloatArray:
        """The position [m]."""
        return self.columns["y"]

    def __len__(self) -> int:
        return int(self.t.size)


def read_log(path: str | os.PathLike[str], *, resample: bool = False) -> Log:
    """Read a time-domain log (see the module's description for its format).

    Parameters
    ----------
    path
        The CSV file.
    resample
        Interpolate a log whose sample steps vary by more than :data:`JITTER` linearly onto
        a uniform grid of its median step (else such a log is refused).

    Returns
    -------
    Log
        The columns in SI.

    Raises
    ------
    LogError
        For every defect the module's description lists, in one line.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "step.csv"
    >>> rows = [f"{k}, {0 if k < 5 else 2.7}, {0.1 * max(k - 5, 0)}" for k in range(40)]
    >>> _ = f.write_text("t [ms], u [V], y [mm]\\n" + "\\n".join(rows) + "\\n")
    >>> log = read_log(f)
    >>> round(log.sample_time, 12), round(float(log.y[-1]), 12)   # s, m
    (0.001, 0.0034)
    """
    table = read_table(path, COLUMNS, REQUIRED)
    path, lines, head, names, units, data = (
        table.path,
        table.lines,
        table.head,
        table.names,
        table.units,
        table.data,
    )
    t = data[:, names.index("t")]
    _check_times(path, lines, head, t)
    columns = {name: data[:, j].copy() for j, name in enumerate(names) if name != "t"}
    t, columns, resampled = _uniform(path, lines, head, t, columns, resample)
    return Log(str(path), t, columns, dict(zip(names, units, strict=True)), resampled)


@dataclass(frozen=True)
class Table:
    """A CSV table of a measurement, in SI: what :func:`read_table` returns."""

    path: Path
    lines: list[str]
    head: int
    names: list[str]
    units: list[str]
    data: FloatArray


def read_table(
    path: str | os.PathLike[str], columns: dict[str, str], required: tuple[str, ...]
) -> Table:
    """A CSV table whose header names columns of ``columns`` (name → SI unit), each with
    its unit in brackets, converted to SI; the ``required`` ones must be there.  Raises
    :class:`LogError` for every defect of :func:`read_log` but those of the time stamps."""
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise LogError(path, "", f"cannot be read ({exc.strerror or exc})") from None
    if size > MAX_BYTES:
        raise LogError(
            path,
            "",
            f"is {size / 2**20:,.0f} MB: expected at most {MAX_BYTES / 2**20:.0f} MB "
            "(decimate it, or split the test into several files fitted jointly)",
        )
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise LogError(path, "", f"cannot be read as UTF-8 text ({exc})") from None
    lines = text.splitlines()
    head = next((k for k, line in enumerate(lines) if line.strip() and not _comment(line)), None)
    if head is None:
        example = ", ".join(f"{n} [{columns[n]}]" if columns[n] else n for n in required)
        raise LogError(path, "", f"has no header: expected a first line such as '{example}'")
    names, units, scales = _header(path, head + 1, lines[head], columns, required)
    data = _numbers(path, lines, head, len(names))
    data *= np.asarray(scales)
    return Table(path, lines, head, names, units, data)


def _comment(line: str) -> bool:
    return line.lstrip().startswith("#")


def _header(
    path: Path, lineno: int, line: str, columns: dict[str, str], required: tuple[str, ...]
) -> tuple[list[str], list[str], list[float]]:
    """The names, the written units and the factors to SI of the header's columns."""
    names: list[str] = []
    units: list[str] = []
    scales: list[float] = []
    for cell in line.split(","):
        match = _HEADER.match(cell)
        if match is None:
            raise LogError(
                path, f"line {lineno}", f"header cell {cell.strip()!r}: expected a name with "
                "its unit in brackets, such as 'y [mm]'"
            )  # fmt: skip
        name, unit = match.group(1), (match.group(2) or "").strip()
        if name not in columns:
            raise LogError(
                path, f"column {cell.strip()!r}", f"unknown: expected one of {', '.join(columns)}"
            )
        if name in names:
            raise LogError(path, f"column {cell.strip()!r}", "appears twice: expected it once")
        names.append(name)
        units.append(unit)
        scales.append(_scale(path, cell.strip(), unit, columns[name]))
    missing = [name for name in required if name not in names]
    if missing:
        raise LogError(
            path, f"line {lineno}", f"no column {', '.join(missing)}: expected at least "
            f"{', '.join(required)}"
        )  # fmt: skip
    return names, units, scales


def _scale(path: Path, cell: str, unit: str, si: str) -> float:
    """The factor from ``unit`` to the column's SI unit ``si`` (1 for the same name: a
    column in dB stays in dB)."""
    if not unit or unit == si:
        return 1.0
    try:
        return to_si(cell, f"1 {unit}", si)
    except UnitError as exc:
        raise LogError(path, f"column {cell!r}", f"expected {exc.expected}") from None


def _numbers(path: Path, lines: list[str], head: int, width: int) -> FloatArray:
    """The data rows below the header as an (n, width) array, every cell a finite number."""
    if not _data_lines(lines, head):
        raise LogError(path, "", f"has no data rows: expected at least {MIN_SAMPLES}")
    body = "\n".join(lines[head + 1 :])
    try:
        data = np.loadtxt(io.StringIO(body), delimiter=",", comments="#", ndmin=2)
    except ValueError:
        _find_bad_cell(path, lines, head, width)  # raises with the line and the column
        raise  # pragma: no cover - a cell numpy refuses is always found above
    if data.shape[1] != width:
        _find_bad_cell(path, lines, head, width)
    bad = ~np.isfinite(data)
    if bad.any():
        row, col = (int(x[0]) for x in np.nonzero(bad))
        lineno = _data_lines(lines, head)[row]
        raise LogError(
            path, f"line {lineno}", f"cell {col + 1} is {data[row, col]}: expected a finite number"
        )
    if data.shape[0] < MIN_SAMPLES:
        raise LogError(
            path, "", f"has {data.shape[0]} samples: expected at least {MIN_SAMPLES} "
            "(a log must cover the drive's dynamics)"
        )  # fmt: skip
    return np.asarray(data, dtype=float)


def _data_lines(lines: list[str], head: int) -> list[int]:
    """The line numbers (from 1) of the data rows, in order."""
    return [
        k + 1 for k in range(head + 1, len(lines)) if lines[k].strip() and not _comment(lines[k])
    ]


def _find_bad_cell(path: Path, lines: list[str], head: int, width: int) -> None:
    """Raise for the first row with a wrong number of cells or a cell that is no number."""
    for lineno in _data_lines(lines, head):
        cells = lines[lineno - 1].split("#", 1)[0].split(",")
        if len(cells) != width:
            raise LogError(
                path, f"line {lineno}", f"{len(cells)} cells: expected {width}, one per column"
            )
        for col, cell in enumerate(cells, start=1):
            try:
                float(cell)
            except ValueError:
                what = "empty" if not cell.strip() else repr(cell.strip())
                raise LogError(
                    path, f"line {lineno}", f"cell {col} is {what}: expected a number"
                ) from None


def _check_times(path: Path, lines: list[str], head: int, t: FloatArray) -> None:
    """Time stamps strictly increasing, else the line of the first that is not."""
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        lineno = _data_lines(lines, head)[k]
        what = "repeats" if step[k - 1] == 0 else "goes back from"
        raise LogError(
            path, f"line {lineno}", f"the time {what} {t[k - 1]:.6g} s: expected time "
            "stamps strictly increasing"
        )  # fmt: skip


def _uniform(
    path: Path,
    lines: list[str],
    head: int,
    t: FloatArray,
    columns: dict[str, FloatArray],
    resample: bool,
) -> tuple[FloatArray, dict[str, FloatArray], bool]:
    """The log on a uniform grid: as it is when its steps are within :data:`JITTER` of their
    median (the time stamps then evened out), interpolated with ``resample``, else refused."""
    step = np.diff(t)
    h = float(np.median(step))
    off = np.abs(step - h) > JITTER * h
    if not off.any():
        return t[0] + h * np.arange(t.size), columns, False
    if not resample:
        k = int(np.flatnonzero(off)[0])
        lineno = _data_lines(lines, head)[k + 1]
        raise LogError(
            path, f"line {lineno}", f"a sample step of {step[k]:.6g} s against the median "
            f"{h:.6g} s: expected uniform sampling (resample=True, --resample, interpolates "
            "the log onto a uniform grid)"
        )  # fmt: skip
    n = math.floor((t[-1] - t[0]) / h + 1e-9) + 1
    grid = t[0] + h * np.arange(n)
    return grid, {name: np.interp(grid, t, x) for name, x in columns.items()}, True
