"""The table of figures (``ehsd.compute.metrics``): one record per figure, and every part of
ehsd that shows, checks or constrains a figure reads it from there.

These are invariants of the table against the classes that carry the figures: a figure
added to the table without its field (or a field without its record) fails here.
"""

from __future__ import annotations

import dataclasses

import pytest

import ehsd
from ehsd.compute.metrics import LIMITS, METRIC, OBJECTIVES, in_view
from ehsd.compute.quality import METRIC_UNITS, METRICS

#: Fields of StepQuality that are no figures: diagnostics and the settings used.
DIAGNOSTICS = {"settled", "t_end", "intervals", "band", "reversal_tol", "step", "_character"}


def test_every_step_figure_is_a_field_of_the_step_quality_and_back() -> None:
    fields = {f.name for f in dataclasses.fields(ehsd.StepQuality)} - DIAGNOSTICS
    step = {m.name for m in METRIC.values() if m.source == "step"} - {"character"}
    assert fields == step
    assert METRICS == tuple(m.name for m in METRIC.values() if m.source == "step")
    q = ehsd.step_quality(ehsd.preset("paper"), ehsd.RealPD(k=6, T=0.04))
    assert list(q.record())[: len(METRICS)] == list(METRICS)


def test_every_limit_is_a_field_of_the_constraints_with_its_default() -> None:
    fields = {f.name: f.default for f in dataclasses.fields(ehsd.Constraints)}
    assert list(fields) == list(LIMITS)
    for key, metric in LIMITS.items():
        assert metric.limit is not None and metric.limit.key == key
        assert fields[key] == metric.limit.default, key
    assert ehsd.Constraints().limits() == {"max_overshoot": 0.0, "max_reversals": 0}


def test_frequency_figures_are_those_of_the_margins() -> None:
    margins = set(ehsd.Margins.FIELDS) - {"stable"}
    frequency = {m.name for m in METRIC.values() if m.source == "frequency"}
    assert margins == frequency - {"bandwidth"}


@pytest.mark.parametrize("name", list(METRIC))
def test_each_record_is_complete(name: str) -> None:
    m = METRIC[name]
    assert m.name == name and m.label and m.definition.endswith(".")
    assert m.definition.count("``") % 2 == 0  # identifiers are closed
    if m.unit and m.unit not in ("%", "deg", "dB"):
        assert ehsd.to_si(name, f"1 {m.unit}", m.unit) == 1.0  # a unit pint knows
    if m.objective:
        assert m.source == "step" and m.kind == "float"


def test_objectives_and_views() -> None:
    assert OBJECTIVES[0] == "settling_time" and OBJECTIVES[-1] == "criterion"
    assert set(OBJECTIVES[:-1]) == {m.name for m in METRIC.values() if m.objective}
    for view in ("simulate", "tune", "sweep", "robust", "rank", "study", "histogram"):
        assert in_view(view), view  # type: ignore[arg-type]
    assert METRIC_UNITS["itae"] == "m·s²" and METRIC_UNITS["velocity_reversals"] == ""


def test_a_limit_checks_its_values() -> None:
    for bad, key in ((-1.0, "max_overshoot"), (1.5, "max_reversals"), (180.0, "min_phase_margin")):
        metric = LIMITS[key]
        assert metric.limit is not None
        with pytest.raises(ehsd.ParameterError) as info:
            metric.limit.check(bad)
        assert info.value.key == key
