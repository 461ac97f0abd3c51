"""Output directories of the choice of correcting link (``ehsd choose``) and of the
Pareto front (``ehsd tune --pareto``): figures, data and, for the choice, one page.

An outer layer: it calls the core's results and writes files, each directory at once
(:func:`ehsd.report.files.write_directory`), so a failed run leaves the old directory as it was.
"""

from __future__ import annotations

import base64
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ehsd.compute.quality import METRIC_UNITS_ASCII
from ehsd.design.choice import Choice
from ehsd.design.tuning import ParetoFront
from ehsd.report.files import check_output_directory, write_directory
from ehsd.report.study import _CSS, _csv, _e, _n, _table

__all__ = [
    "CHOICE_DIRECTORY",
    "PARETO_DIRECTORY",
    "choice_csv",
    "choice_html",
    "pareto_csv",
    "write_choice",
    "write_pareto",
]

#: Default output directories.
CHOICE_DIRECTORY = "ehsd-choice"
PARETO_DIRECTORY = "ehsd-pareto"

#: Figures of the ranking, in its columns' order.
_RANK_FIGURES = (
    "settling_time",
    "rise_time",
    "overshoot_percent",
    "velocity_reversals",
    "itae",
    "ise",
)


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
    ranking, _ = _csv(header, cols)
    t, ys = choice.transients()
    names = [c.kind for c, y in zip(choice.ranking, ys, strict=True) if y is not None]
    trans, _ = _csv(
        ["t [s]", *(f"{n} y/y_ss" for n in names)], [t, *(y for y in ys if y is not None)]
    )
    return {"ranking.csv": ranking, "transients.csv": trans}


def _ranking_table(choice: Choice) -> str:
    robust = choice.robust_samples > 0
    header = [
        "rank",
        "kind",
        "parameters",
        "objective",
        "settling time [s]",
        "rise time [s]",
        "overshoot [%]",
        "reversals",
        "ITAE [m·s²]",
        "ramp error [mm]",
        "phase margin [°]",
        "gain margin [dB]",
    ]
    if robust:
        header += ["worst case", "violating [%]"]
    rows, classes = [], []
    for i, c in enumerate(choice.ranking, start=1):
        q = c.quality.record()
        units = c.link.UNITS
        params = ", ".join(
            f"{k} = {_n(v)}" + (f" {units[k]}" if units.get(k) else "")
            for k, v in c.link.describe().items()
            if k != "type"
        )
        if c.idealised:
            params += " (ideal: T_in = 0)"
        row = [
            str(i),
            _e(c.kind),
            _e(params or "—"),
            _n(c.value),
            _n(q["settling_time"]),
            _n(q["rise_time"]),
            _n(q["overshoot_percent"], 3),
            str(q["velocity_reversals"]) if q["stable"] else "—",
            _n(q["itae"], 3),
            _n(c.following_error * 1e3, 3),
            _n(c.phase_margin_deg, 3),
            _n(c.gain_margin_db, 3),
        ]
        if robust:
            row += [_n(c.robust_worst), _n(100 * c.robust_violation, 3)]
        rows.append(row)
        classes.append("" if c.feasible else "unstable")
    numeric = [True, False, False] + [True] * (len(header) - 3)
    return _table(header, rows, numeric=numeric, classes=classes)


def choice_html(choice: Choice, png: bytes) -> str:
    """One self-contained page: the recommendation, the ranking and the overlay figure."""
    data = base64.b64encode(png).decode("ascii")
    objective = choice.objective.replace("_", " ")
    if choice.criterion is not None:
        objective += f": {choice.criterion.formula()}"
    robust = (
        f"Robust columns: {choice.robust_samples} drives within the [tolerances], "
        + (
            "each kind tuned over them (worst case)."
            if choice.robust_tuned
            else "each tuned design checked on them."
        )
        if choice.robust_samples
        else "No [tolerances] given: no robust columns."
    )
    base = choice.baseline.record()
    return (
        '<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
        f"<title>ehsd choice of correcting link</title><style>{_CSS}</style></head><body>"
        "<h1>Choice of the correcting link</h1>"
        f'<p class="conclusion">{_e(choice.recommendation())}</p>'
        f"<p>Objective: {_e(objective)}. Constraints: {_e(choice.constraints.describe())}. "
        f"Uncorrected drive: settling time {_n(base['settling_time'])} s. "
        f"Ramp error: steady following error of a {choice.ramp_rate:g} V/s ramp. "
        f"{_e(robust)} Rows in grey do not meet the constraints.</p>"
        f"{_ranking_table(choice)}"
        f'<figure id="fig-transients"><img src="data:image/png;base64,{data}" '
        'alt="Best transient of each kind of correction"><figcaption>Figure 1. Best '
        "transient of each kind of correction, y/y<sub>ss</sub> against time "
        '(<a href="transients.svg">SVG</a> · <a href="transients.png">PNG</a> · '
        '<a href="transients.csv">data (CSV)</a>).</figcaption></figure>'
        f"<p>Computed in {choice.seconds:.3g} s. Files: "
        '<a href="ranking.csv">ranking.csv</a>, <a href="choice.json">choice.json</a>.</p>'
        "</body></html>"
    )


def _json(data: Any) -> str:
    def clean(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [clean(x) for x in v]
        return v

    return json.dumps(clean(data), indent=2, ensure_ascii=False) + "\n"


def write_choice(
    choice: Choice, directory: str | os.PathLike[str] = CHOICE_DIRECTORY, *, force: bool = False
) -> Path:
    """Write ``report.html``, ``ranking.csv``, ``transients.{png,svg,csv}`` and
    ``choice.json`` as the directory, at once.

    Raises
    ------
    OutputError
        If the directory cannot be used or written (the old one is then left as it was).
    """
    from ehsd.report.plots import choice_figure, render_formats

    target = check_output_directory(directory, force=force, what="the choice")
    blobs = render_formats(choice_figure(choice), ("png", "svg"))
    files: dict[str, bytes | str] = {
        "transients.png": blobs["png"],
        "transients.svg": blobs["svg"],
        **choice_csv(choice),
        "choice.json": _json(choice.to_dict()),
        "report.html": choice_html(choice, blobs["png"]),
    }
    return write_directory(target, files, what="the choice")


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
    front_csv, _ = _csv(header, cols)
    cloud, _ = _csv(
        ["overshoot [%]", "settling_time [s]", "meets_other_constraints"],
        [front.cloud_overshoot, front.cloud_settling_time, front.cloud_feasible],
    )
    return {"pareto.csv": front_csv, "cloud.csv": cloud}


def write_pareto(
    front: ParetoFront, directory: str | os.PathLike[str] = PARETO_DIRECTORY, *, force: bool = False
) -> Path:
    """Write ``pareto.{png,svg,csv,json}`` and ``cloud.csv`` as the directory, at once.

    Raises
    ------
    OutputError
        If the directory cannot be used or written (the old one is then left as it was).
    """
    from ehsd.report.plots import pareto_figure, render_formats

    target = check_output_directory(directory, force=force, what="the Pareto front")
    blobs = render_formats(pareto_figure(front), ("png", "svg"))
    files: dict[str, bytes | str] = {
        "pareto.png": blobs["png"],
        "pareto.svg": blobs["svg"],
        **pareto_csv(front),
        "pareto.json": _json(front.to_dict()),
    }
    return write_directory(target, files, what="the Pareto front")
