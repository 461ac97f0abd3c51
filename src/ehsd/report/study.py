r"""The study's report: one directory written all at once, or not at all.

:func:`write_study` turns a :class:`~ehsd.design.study.StudyResult` into a directory::

    report.html     one self-contained page (figures embedded as PNG data URIs, CSS
                    inline, no script, nothing fetched from a network)
    figures/        every figure as PNG (150 dpi) and SVG
    data/           the transients, the inertia study, the map, Bode data and poles as CSV,
                    header lines with units (with a physical drive also the sweep over
                    the step's height and the responses at the configured step)
    summary.json    StudyResult.summary(), deterministic (identical input, identical bytes)

Everything is built in a temporary sibling directory (``DIR.tmp-XXXX``) and then swapped
into place (:mod:`ehsd.report.files`).  The sentences come from
:mod:`ehsd.report.conclusions`, the data files from :mod:`ehsd.report.data`, the page from
the template ``templates/study.html.j2`` (:mod:`ehsd.report.study_page` gathers what the
page shows), the figures from :mod:`ehsd.report.figures.study`; this module draws them
(in helper processes where a core is spare) and writes the directory.

This is an outer layer: it reads the core's results and writes files; the core never
imports it.
"""

from __future__ import annotations

import contextlib
import functools
import os
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ehsd.errors import OutputError
from ehsd.report.conclusions import conclusions, summary_paragraph
from ehsd.report.data import metrics_csv, study_csv, summary_json
from ehsd.report.figures import rendering
from ehsd.report.figures.study import (
    FIGURES,
    PHYSICAL_FIGURES,
    SAMPLING_FIGURES,
    figure_names,
    study_figure,
    study_figures,
)
from ehsd.report.files import atomic_write, check_output_directory, staging, swap_in
from ehsd.report.parallel import Helper, cores, spare_core
from ehsd.report.study_page import equation_section, page_html, report_html

if TYPE_CHECKING:
    from ehsd.design.study import StudyResult

__all__ = [
    "DEFAULT_DIRECTORY",
    "FIGURES",
    "PHYSICAL_FIGURES",
    "SAMPLING_FIGURES",
    "check_study_directory",
    "conclusions",
    "figure_names",
    "metrics_csv",
    "report_html",
    "study_csv",
    "study_figure",
    "study_figures",
    "summary_json",
    "summary_paragraph",
    "write_study",
]

#: Where ``ehsd study`` writes without ``-o``.
DEFAULT_DIRECTORY = "ehsd-study"

Progress = Callable[[str, int, int], None]

#: Seconds each figure takes to draw as PNG and SVG (measured on the project's 2-core
#: machine): only to share the figures evenly between the helpers.
_DRAWING_COST = {
    "step_baseline_corrected": 0.2,
    "family_k": 0.2,
    "family_T": 0.2,
    "inertia_T_in": 0.75,
    "sampling_T_s": 0.55,
    "map_kT": 0.75,
    "bode": 0.55,
    "poles": 0.3,
    "amplitude_sweep": 0.6,
    "amplitude_responses": 0.6,
}


def _share(names: Sequence[str], lanes: int) -> list[list[str]]:
    """The figures each of ``lanes`` processes draws, in the report's order: the dearest
    first, each to the process with least to do."""
    load = [0.0] * lanes
    taken: list[set[str]] = [set() for _ in load]
    for name in sorted(names, key=lambda n: -_DRAWING_COST.get(n, 0.5)):
        lane = load.index(min(load))
        taken[lane].add(name)
        load[lane] += _DRAWING_COST.get(name, 0.5)
    return [[n for n in names if n in lane] for lane in taken]


def _draw(result: StudyResult, names: Sequence[str]) -> dict[str, dict[str, bytes]]:
    """The figures ``names`` of the study as PNG and SVG bytes."""
    return {
        name: rendering.render_formats(study_figure(result, name), ("png", "svg")) for name in names
    }


def check_study_directory(directory: str | os.PathLike[str], *, force: bool = False) -> Path:
    """Check before any work that the study may be written to ``directory``
    (:func:`ehsd.report.files.check_output_directory`)."""
    return check_output_directory(directory, force=force, what="the study")


def write_study(
    result: StudyResult,
    directory: str | os.PathLike[str] = DEFAULT_DIRECTORY,
    *,
    force: bool = False,
    timings: Mapping[str, float] | None = None,
    progress: Progress | None = None,
    parallel: bool | None = None,
) -> Path:
    """Write the study's directory: ``report.html``, ``figures/``, ``data/``, ``summary.json``.

    All files are built in a temporary sibling directory, which then takes the place of
    ``directory`` in one step: a failure at any point leaves the old directory (or none)
    and no temporary files.

    Parameters
    ----------
    result
        The study (:func:`ehsd.design.study.run_study`).
    directory
        Where to write; created if missing.
    force
        Replace a non-empty ``directory``.
    timings
        Seconds per computing stage, shown in the report (not in ``summary.json``).
    progress
        Called as ``progress(step, done, total)`` before each file group.
    parallel
        Draw the figures in two helper processes (:class:`ehsd.report.parallel.Helper`)
        while this one writes the data and eq. (4): ``True`` where the machine has two
        cores, ``False`` never, ``None`` (default) where a core is spare
        (:func:`ehsd.report.parallel.spare_core`).  The files are the same bytes either
        way.

    Returns
    -------
    Path
        The directory.

    Raises
    ------
    OutputError
        If ``directory`` cannot be used (see :func:`check_study_directory`) or a file
        cannot be written.
    """

    target = check_study_directory(directory, force=force)
    names = figure_names(result)
    steps = [*(f"figure {n}" for n in names), "data", "report", "summary"]
    done = iter(range(len(steps)))

    def tick(step: str) -> None:
        if progress is not None:
            progress(step, next(done), len(steps))

    spent: dict[str, float] = dict(timings or {})
    with staging(target) as tmp, contextlib.ExitStack() as stack:
        (tmp / "figures").mkdir()
        (tmp / "data").mkdir()
        start = time.perf_counter()
        blobs: dict[str, dict[str, bytes]] = {}
        data_time = 0.0
        if not (spare_core() if parallel is None else parallel and cores() >= 2):
            for name in names:
                tick(f"figure {name}")
                blobs.update(_draw(result, [name]))
            data = None
        else:
            # matplotlib loaded once, here, for both helpers (else each imports it)
            from matplotlib import figure, mathtext  # noqa: F401
            from matplotlib.backends import backend_agg, backend_svg  # noqa: F401

            lanes = _share(names, 2)
            helpers = [
                stack.enter_context(Helper(functools.partial(_draw, result, lane)))
                for lane in lanes
            ]
            data_start = time.perf_counter()
            data = study_csv(result)
            data_time = time.perf_counter() - data_start
            equation = equation_section(result)
            for helper, lane in zip(helpers, lanes, strict=True):
                ok, theirs = helper.result()
                for name in lane:
                    tick(f"figure {name}")
                # a helper that failed: its figures drawn here, raising its error here
                blobs.update(theirs if ok and theirs is not None else _draw(result, lane))
        for name in names:
            for fmt, blob in blobs[name].items():
                atomic_write(tmp / "figures" / f"{name}.{fmt}", blob)
        pngs = {name: blobs[name]["png"] for name in names}
        spent["figures"] = time.perf_counter() - start - data_time
        tick("data")
        start = time.perf_counter()
        if data is None:
            data = study_csv(result)
            equation = equation_section(result)
        for name, text in data.items():
            atomic_write(tmp / "data" / name, text)
        spent["data"] = data_time + time.perf_counter() - start
        tick("report")
        start = time.perf_counter()
        files = [f"figures/{n}.{ext}" for n in names for ext in ("png", "svg")]
        files += [f"data/{n}" for n in data] + ["summary.json"]
        page = page_html(result, pngs, timings=spent, files=files, equation=equation)
        atomic_write(tmp / "report.html", page)
        tick("summary")
        atomic_write(tmp / "summary.json", summary_json(result))
        try:
            swap_in(tmp, target)
        except OSError as exc:
            raise OutputError(
                f"-o {target}: cannot put the study in place ({exc.strerror or exc})"
            ) from None
    return target
