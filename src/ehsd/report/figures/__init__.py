r"""Figures of responses, studies and maps, for the command line and reports (matplotlib).

The figures are drawn by family, each in its module; this package is where they are
imported from:

* :mod:`~ehsd.report.figures.rendering`: the figure base, a new figure on the Agg canvas
  (no ``pyplot``: no global state, no GUI backend) and its bytes as PNG or SVG;
* :mod:`~ehsd.report.figures.responses`: step responses, families of transients, the
  nonlinear step response;
* :mod:`~ehsd.report.figures.maps`: the map of a (k, T) grid;
* :mod:`~ehsd.report.figures.thresholds`: the inertia T_in and the sample time T_s
  against the transient;
* :mod:`~ehsd.report.figures.frequency`: Bode diagram, closed-loop poles;
* :mod:`~ehsd.report.figures.design`: the choice of correction, the Pareto front, the
  robustness check's histograms;
* :mod:`~ehsd.report.figures.physical`: the physical drive's sweep over the step;
* :mod:`~ehsd.report.figures.labels`: room for markers and labels;
* :mod:`~ehsd.report.figures.study`: the study report's figures, by name.

The outer layers import it lazily; the core never imports it.  Every axis names its
quantity and unit; legends name the parameter values
(:func:`ehsd.report.text.link_label`).

Examples
--------
>>> import ehsd
>>> from ehsd.report.figures import step_figure
>>> from ehsd.report.text import link_label
>>> drive, link = ehsd.preset("paper"), ehsd.RealPD(k=6, T=0.04)
>>> r = ehsd.step_response(drive, link)
>>> fig = step_figure([(link_label(link), r)], steady_state=0.25)
>>> [ax.get_xlabel() for ax in fig.axes]
['time $t$ [s]']
>>> fig.axes[0].get_legend().get_texts()[0].get_text()
'real-pd k = 6, T = 0.04 s, T_in = 0 s'
"""

from __future__ import annotations

from ehsd.report.figures.design import choice_figure, pareto_figure, robust_histograms_figure
from ehsd.report.figures.frequency import bode_figure, poles_figure
from ehsd.report.figures.maps import CHARACTER_COLOURS, MapQuality, fill_to_boundary, map_figure
from ehsd.report.figures.rendering import (
    DPI,
    FIGURE_FORMATS,
    new_figure,
    render_figure,
    render_formats,
    save_figure,
)
from ehsd.report.figures.responses import nonlinear_figure, step_figure, transient_figure
from ehsd.report.figures.thresholds import inertia_figure, sampling_figure

__all__ = [
    "CHARACTER_COLOURS",
    "DPI",
    "FIGURE_FORMATS",
    "MapQuality",
    "bode_figure",
    "choice_figure",
    "fill_to_boundary",
    "inertia_figure",
    "map_figure",
    "new_figure",
    "nonlinear_figure",
    "pareto_figure",
    "poles_figure",
    "render_figure",
    "render_formats",
    "robust_histograms_figure",
    "sampling_figure",
    "save_figure",
    "step_figure",
    "transient_figure",
]
