"""The data files of the reports: CSV with units in the header, and JSON.

Every CSV cell is exact (floats as Python's shortest round-trip ``repr``), NaN, infinity
and the figures an unstable design has not are empty, booleans ``true``/``false``.  JSON
documents have no NaN (``null``) and identical input gives identical bytes.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.compute.metrics import METRIC, in_view
from ehsd.compute.quality import METRIC_UNITS_ASCII, METRICS, StepQuality
from ehsd.report.text import plain_number

if TYPE_CHECKING:
    from ehsd.design.choice import Choice
    from ehsd.design.pareto import ParetoFront
    from ehsd.design.saturation import AmplitudeStudy
    from ehsd.design.study import StudyResult

__all__ = [
    "AMPLITUDE_COLUMNS",
    "amplitude_csv",
    "choice_csv",
    "csv_text",
    "json_text",
    "metrics_csv",
    "metrics_csv_header",
    "metrics_csv_rows",
    "pareto_csv",
    "study_csv",
    "summary_json",
]

#: Figures of the ranking, in its columns' order.
_RANK_FIGURES = tuple(m.name for m in in_view("rank", "step"))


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


def csv_text(header: Sequence[str], columns: Sequence[Any]) -> tuple[str, int]:
    """A CSV document: the header line, then one row per index of the columns."""
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(header)
    rows, count = _rows_text(columns)
    return buffer.getvalue() + rows, count


def _rows_text(columns: Sequence[Any]) -> tuple[str, int]:
    """One CSV line per index of the columns."""
    cells = [_column(c) for c in columns]
    rows = len(cells[0]) if cells else 0
    if any(len(c) != rows for c in cells):
        raise ValueError("CSV columns of different lengths")
    # the cells are numbers, names and booleans: nothing to quote
    return "".join(",".join(row) + "\n" for row in zip(*cells, strict=True)), rows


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
    values = [np.asarray(v, dtype=float) for v, _ in axes.values()]
    columns: list[Any] = list(np.meshgrid(*values, indexing="ij")) if values else []
    header = metrics_csv_header({n: unit for n, (_, unit) in axes.items()})
    rows, count = metrics_csv_rows(columns, quality)
    return header + rows, count


def metrics_csv_header(axes: Mapping[str, str]) -> str:
    """The header line of :func:`metrics_csv` (newline included).

    Parameters
    ----------
    axes
        Name → SI unit of each grid dimension, in the grid's order.
    """
    header = [f"{n} [{unit or '-'}]" for n, unit in axes.items()]
    header += [f"{m} [{METRIC_UNITS_ASCII[m]}]" if METRIC_UNITS_ASCII[m] else m for m in METRICS]
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(header)
    return buffer.getvalue()


def metrics_csv_rows(axes: Sequence[Any], quality: StepQuality) -> tuple[str, int]:
    """The data rows of :func:`metrics_csv` for a batch of designs (no header): a chunk of
    a grid written a part at a time (``ehsd sweep --csv``) gives the same bytes.

    Parameters
    ----------
    axes
        The value of each swept parameter for each design, one array per grid dimension
        (the shape of ``quality``).
    quality
        The designs' figures.

    Returns
    -------
    text, rows
        The rows and their number.
    """
    columns: list[Any] = list(axes)
    stable = np.asarray(quality.stable)
    for m in METRICS:
        value = np.asarray(quality.metric(m))
        if m == "velocity_reversals":
            value = np.where(stable, value.astype(object), np.array(None))  # none if unstable
        columns.append(value)
    return _rows_text(columns)


def _transients_csv(t: np.ndarray, names: Sequence[str], ys: Sequence[np.ndarray]) -> str:
    header = ["t [s]", *(f"y {n} [m]" for n in names)]
    return csv_text(header, [np.asarray(t).tolist(), *(np.asarray(y).tolist() for y in ys)])[0]


def _family_name(parameter: str, value: float) -> str:
    return f"{parameter}={plain_number(value)}"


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
    if r.sampling is not None:
        out["sampling_T_s.csv"] = metrics_csv(
            {"T_s": (r.sampling.sample_times, "s")}, r.sampling.quality
        )[0]
    out["map_kT.csv"] = metrics_csv({"k": (r.map.k, ""), "T": (r.map.T, "s")}, r.map.quality)[0]
    fr = r.frequency
    header = ["omega [rad/s]"]
    columns: list[Any] = [np.asarray(fr.omega).tolist()]
    for i, name in enumerate(("baseline", "corrected")):
        header += [f"magnitude {name} [dB]", f"phase {name} [deg]"]
        columns += [np.asarray(fr.magnitude_db[i]).tolist(), np.asarray(fr.phase_deg[i]).tolist()]
    out["bode.csv"] = csv_text(header, columns)[0]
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
    out["poles.csv"] = csv_text(
        ["drive", "re [1/s]", "im [rad/s]", "natural_frequency [rad/s]", "damping [-]"], rows
    )[0]
    if r.amplitude is not None:
        out.update(amplitude_csv(r.amplitude))
    return out


#: The physical drive's figures of the sweep's CSV, with their SI units (ASCII).
AMPLITUDE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("settling_time", "s"),
    ("overshoot", "%"),
    ("back_travel", "m"),
    ("peak_current", "A"),
    ("peak_command", "A"),
    ("saturated_time", "s"),
    ("peak_flow", "m^3/s"),
    ("peak_velocity", "m/s"),
)


def amplitude_csv(study: AmplitudeStudy) -> dict[str, str]:
    """The amplitude study's data files: ``amplitude_sweep.csv`` and
    ``amplitude_responses.csv``.

    ``amplitude_sweep.csv`` has one row per step ΔU: the physical drive's figures
    (:data:`AMPLITUDE_COLUMNS`) of the uncorrected drive (``baseline``) and of the link
    (``corrected``), the speed-up between them, and the linear model's settling time and
    overshoot (the same in every row: they do not depend on ΔU).
    ``amplitude_responses.csv`` has the four responses at the configured step: linear
    and physical (``nonlinear``), uncorrected and corrected.

    Parameters
    ----------
    study
        The amplitude study (:func:`ehsd.design.saturation.amplitude_study`).
    """
    a = study
    n = np.asarray(a.steps).size
    header = ["step [V]"]
    columns: list[Any] = [np.asarray(a.steps, dtype=float)]
    for name, figures in (("baseline", a.baseline), ("corrected", a.corrected)):
        for quantity, unit in AMPLITUDE_COLUMNS:
            header.append(f"{quantity} {name} [{unit}]")
            columns.append(np.asarray(getattr(figures, quantity), dtype=float))
    header.append("speedup [-]")
    columns.append(np.asarray(a.speedup, dtype=float))
    for name, linear in (("baseline", a.linear_baseline), ("corrected", a.linear_corrected)):
        header += [f"linear settling_time {name} [s]", f"linear overshoot {name} [%]"]
        columns += [np.full(n, linear["settling_time"]), np.full(n, linear["overshoot"])]
    sweep, _ = csv_text(header, columns)
    names = ["linear baseline", "linear corrected", "nonlinear baseline", "nonlinear corrected"]
    y = np.asarray(a.y, dtype=float)
    responses = _transients_csv(np.asarray(a.t), names, list(y))
    return {"amplitude_sweep.csv": sweep, "amplitude_responses.csv": responses}


def summary_json(result: StudyResult) -> str:
    """``result.summary()`` as JSON text: the summary's key order, indent 2, no NaN.

    Identical input gives identical text (nothing in it depends on the time or the run).

    Parameters
    ----------
    result
        The study.
    """
    return json.dumps(result.summary(), indent=2, allow_nan=False, ensure_ascii=False) + "\n"


def _parameters(record: Mapping[str, Any]) -> str:
    """``k=5.3;T=0.0498`` from a link record (SI)."""
    return ";".join(f"{k}={v:.6g}" for k, v in record.items() if k != "type")


def choice_csv(choice: Choice) -> dict[str, str]:
    """``ranking.csv`` (one row per kind, SI units in the header) and ``transients.csv``
    (y/y_ss of each kind's best design on a common time grid)."""
    header = ["rank", "kind", "feasible", "parameters", "objective"]
    header += [
        f"{m} [{METRIC_UNITS_ASCII[m]}]" if METRIC_UNITS_ASCII[m] else m for m in _RANK_FIGURES
    ]
    header += [
        "ramp_following_error [m]",
        "phase_margin [deg]",
        "gain_margin [dB]",
        "robust_worst",
        "robust_violation [-]",
        "idealised",
    ]
    costs = [m.name for m in in_view("rank") if m.source == "cost"]
    header += [f"{m} [{METRIC[m].unit or '-'}]" for m in costs] + ["saturates"]
    rows = [c.record() for c in choice.ranking]
    cols: list[list[Any]] = [
        list(range(1, len(rows) + 1)),
        [r["kind"] for r in rows],
        [r["feasible"] for r in rows],
        [_parameters(r["link"]) for r in rows],
        [r["objective"] for r in rows],
    ]
    cols += [[r["metrics"][m] for r in rows] for m in _RANK_FIGURES]
    for key in (
        "ramp_following_error",
        "phase_margin_deg",
        "gain_margin_db",
        "robust_worst",
        "robust_violation",
        "idealised",
    ):
        cols.append([r[key] for r in rows])
    cols += [[r["costs"].get(m) for r in rows] for m in costs]
    cols.append([r["saturates"] for r in rows])
    ranking, _ = csv_text(header, cols)
    t, ys = choice.transients()
    names = [c.kind for c, y in zip(choice.ranking, ys, strict=True) if y is not None]
    trans, _ = csv_text(
        ["t [s]", *(f"{n} y/y_ss" for n in names)], [t, *(y for y in ys if y is not None)]
    )
    return {"ranking.csv": ranking, "transients.csv": trans}


def json_text(data: Any) -> str:
    def clean(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [clean(x) for x in v]
        return v

    return json.dumps(clean(data), indent=2, ensure_ascii=False) + "\n"


def pareto_csv(front: ParetoFront) -> dict[str, str]:
    """``pareto.csv`` (one row per level) and ``cloud.csv`` (the sampled designs)."""
    rows = front.rows()
    header = [
        "max_overshoot [%]",
        "max_reversals",
        "feasible",
        "overshoot [%]",
        "settling_time [s]",
        "speedup",
        "velocity_reversals",
        "phase_margin [deg]",
        "parameters",
    ]
    keys = (
        "max_overshoot",
        "max_reversals",
        "feasible",
        "overshoot_percent",
        "settling_time",
        "speedup",
        "velocity_reversals",
        "phase_margin_deg",
    )
    cols: list[Sequence[Any]] = [[r[k] for r in rows] for k in keys]
    cols.append([_parameters(r["link"]) for r in rows])
    front_csv, _ = csv_text(header, cols)
    cloud, _ = csv_text(
        ["overshoot [%]", "settling_time [s]", "meets_other_constraints"],
        [front.cloud_overshoot, front.cloud_settling_time, front.cloud_feasible],
    )
    return {"pareto.csv": front_csv, "cloud.csv": cloud}
