"""The registry of kinds of correction: every kind is one class, and every part of ehsd
reads the kind from it.

Reference tier: each kind's closed loop is built three independent ways — the state-space
blocks (:func:`ehsd.closed_loop`, evaluated with a linear solve), the numeric polynomials
(:func:`ehsd.transfer_function`) and the sympy expansion (:mod:`ehsd.model.symbolic`,
substituted) — and the three must agree at complex frequencies, for random designs within
each kind's own default bounds.  The mechanism of a correction that changes the drive's
blocks is checked with a kind defined here: it must be the same as the changed drive
without a link.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from conftest import frequency_response

import ehsd
from ehsd.design.bounds import drive_scale, search_space
from ehsd.model.links import LINK_TYPES, Link, unregister
from ehsd.model.records import FloatArray, parameter
from ehsd.model.symbolic import symbolic_transfer_function

DRIVE = ehsd.preset("paper")
SCALE = drive_scale(DRIVE)
S = np.array([0.7j, 3.0 + 9.0j, 35j, -20.0 + 240j, 1500j])
KINDS = list(LINK_TYPES)


def _random_design(kind: str, rng: np.random.Generator) -> Link:
    """A design of ``kind`` drawn within its default search space (held values kept)."""
    bounds, fixed = search_space(DRIVE, kind, scale=SCALE, realisable=True)
    values = {n: float(rng.uniform(lo, hi)) for n, (lo, hi) in bounds.items()}
    return ehsd.make_link(kind, **values, **fixed)


def test_the_built_in_kinds_in_the_papers_order() -> None:
    papers = ["none", "ideal-pd", "real-pd", "lead-lag", "pid", "acceleration-fb", "velocity-fb"]
    assert [k for k in KINDS if k in papers] == papers
    assert KINDS[0] == "none"
    assert ehsd.KINDS == tuple(KINDS)


@pytest.mark.parametrize("kind", KINDS)
def test_each_kind_describes_itself(kind: str) -> None:
    cls = LINK_TYPES[kind]
    assert cls.kind == kind and cls.title and cls.formula
    assert cls.entry in ("series", "feedback", "drive")
    for name, spec in cls.PARAMETERS.items():
        assert spec.name == name and spec.label and spec.latex
        # the unit is one pint knows, of its own dimension
        assert ehsd.to_si(name, f"1 {spec.unit}" if spec.unit else "1", spec.unit) == 1.0
    assert cls.UNITS == {n: p.unit for n, p in cls.PARAMETERS.items()}
    # the default tuning problem names every parameter once
    bounds, fixed = cls.tuning(SCALE)
    assert sorted([*bounds, *fixed]) <= sorted(cls.PARAMETERS)
    b, f = search_space(DRIVE, kind, scale=SCALE)
    assert list(b) + list(f) == [n for n in cls.PARAMETERS if n in b] + [
        n for n in cls.PARAMETERS if n in f
    ]
    assert set(b) | set(f) == set(cls.PARAMETERS) and not set(b) & set(f)
    for lo, hi in b.values():
        assert np.isfinite(lo) and np.isfinite(hi) and lo < hi


@pytest.mark.parametrize("kind", KINDS)
def test_blocks_polynomials_and_symbolic_form_agree(kind: str) -> None:
    rng = np.random.default_rng(sum(map(ord, kind)))
    cls = LINK_TYPES[kind]
    for _ in range(3):
        link = _random_design(kind, rng)
        blocks = frequency_response(ehsd.closed_loop(DRIVE, link), S)[0]
        numeric = ehsd.transfer_function(DRIVE, link)(S)
        np.testing.assert_allclose(numeric, blocks, rtol=1e-9)
        inertia = cls.inertia is not None and float(getattr(link, cls.inertia)) > 0
        closed = symbolic_transfer_function(kind, inertia=inertia)
        num, den = closed.substitute({**DRIVE.as_dict(), **link.parameters()})  # type: ignore[arg-type]
        np.testing.assert_allclose(np.polyval(num, S) / np.polyval(den, S), blocks, rtol=1e-9)


@pytest.mark.parametrize("kind", [k for k in KINDS if LINK_TYPES[k].inertia is not None])
def test_without_its_inertia_a_kind_is_its_idealised_form(kind: str) -> None:
    cls = LINK_TYPES[kind]
    link = _random_design(kind, np.random.default_rng(3))
    ideal = ehsd.make_link(kind, **{**link.parameters(), cls.inertia: 0.0})  # type: ignore[arg-type, misc]
    closed = symbolic_transfer_function(kind)
    num, den = closed.substitute({**DRIVE.as_dict(), **ideal.parameters()})  # type: ignore[arg-type]
    np.testing.assert_allclose(
        np.polyval(num, S) / np.polyval(den, S), ehsd.transfer_function(DRIVE, ideal)(S), rtol=1e-9
    )


def test_inertia_only_for_kinds_that_have_one() -> None:
    with pytest.raises(ehsd.ParameterError, match="have an inertia"):
        symbolic_transfer_function("lead-lag", inertia=True)


def test_default_bounds_for_every_kind_from_the_library() -> None:
    """``ehsd.tune(drive, kind)`` needs no bounds for any kind (the library's defaults)."""
    for kind in KINDS:
        if not LINK_TYPES[kind].PARAMETERS:
            continue
        bounds = ehsd.default_bounds(DRIVE, kind, scale=SCALE)
        assert bounds and set(bounds) <= set(LINK_TYPES[kind].PARAMETERS)


def test_search_space_keeps_what_is_given_and_checks_it() -> None:
    b, f = search_space(DRIVE, "real-pd", bounds={"T": (0.0, 0.1)}, fixed={"T_in": 1e-4})
    assert b["T"] == (0.0, 0.1) and f == {"T_in": 1e-4}
    assert b["k"] == (1e-3, SCALE.k_max)
    for kwargs, key in (
        ({"bounds": {"T_2": (0.0, 0.1)}}, "bounds.T_2"),  # not a parameter of real-pd
        ({"bounds": {"T": (0.1, 0.0)}}, "bounds.T"),  # lo > hi
        ({"bounds": {"T": (-0.1, 0.1)}}, "bounds.T"),  # an end out of the parameter's range
        ({"fixed": {"T_in": -1.0}}, "fixed.T_in"),
        ({"bounds": {"T_in": (0.0, 1e-3)}, "fixed": {"T_in": 1e-4}}, "fixed.T_in"),
    ):
        with pytest.raises(ehsd.ParameterError) as info:
            search_space(DRIVE, "real-pd", **kwargs)  # type: ignore[arg-type]
        assert info.value.key == key


# ---------------------------------------------------------------- a kind that changes the drive


@pytest.fixture
def damper() -> Iterator[type[Link]]:
    """A damper on the spool of the amplifier, as a kind: it adds c to T_1a (defined for
    this test only, removed from the registry after it)."""

    @dataclass(frozen=True, eq=False)
    class SpoolDamper(Link):
        kind = "test-spool-damper"
        title = "spool damper (test)"
        formula = "T_1a → T_1a + c"
        entry = "drive"
        c: float | FloatArray = parameter(unit="s", label="added damping", latex="c")

        @staticmethod
        def drive_change(d: Any, p: Any) -> dict[str, Any]:
            return {"T_1a": d.T_1a + p.c}

    yield SpoolDamper
    unregister("test-spool-damper")


def test_a_kind_that_changes_the_drive_is_the_changed_drive(damper: type[Link]) -> None:
    link = damper(c=2e-3)  # type: ignore[call-arg]
    changed = DRIVE.replace(T_1a=DRIVE.T_1a + 2e-3)
    none = ehsd.NoLink()
    np.testing.assert_allclose(
        frequency_response(ehsd.closed_loop(DRIVE, link), S),
        frequency_response(ehsd.closed_loop(changed, none), S),
        rtol=1e-12,
    )
    np.testing.assert_allclose(
        ehsd.transfer_function(DRIVE, link)(S), ehsd.transfer_function(changed, none)(S)
    )
    q, q0 = ehsd.step_quality(DRIVE, link), ehsd.step_quality(changed, none)
    assert float(q.settling_time) == pytest.approx(float(q0.settling_time), rel=1e-12)
    m, m0 = ehsd.margins(DRIVE, link), ehsd.margins(changed, none)
    assert float(m.phase_margin_deg) == pytest.approx(float(m0.phase_margin_deg), rel=1e-12)
    # the damping slows the uncorrected drive down: the change is not a no-op
    assert float(q.settling_time) != pytest.approx(
        float(ehsd.step_quality(DRIVE, none).settling_time), rel=1e-3
    )
    closed = symbolic_transfer_function("test-spool-damper")
    num, den = closed.substitute({**DRIVE.as_dict(), "c": 2e-3})
    np.testing.assert_allclose(
        np.polyval(num, S) / np.polyval(den, S), ehsd.transfer_function(changed, none)(S)
    )
    assert "test-spool-damper" in LINK_TYPES
