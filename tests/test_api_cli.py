"""The command line and the Python API give the same result for the same request, for
every kind of correction: the bounds, held values, objective and constraints both use come
from the library (``ehsd.design.bounds``, ``ehsd.compute.metrics``), not from the CLI.

Reference: the API call written out here with the library's defaults only; the CLI's JSON
must name the same tuned link, to the last digit, and the same figures.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import run, run_json, write_files

import ehsd

DRIVE = ehsd.preset("paper")
TUNABLE = [k for k, cls in ehsd.LINK_TYPES.items() if cls.PARAMETERS]


@pytest.mark.slow
@pytest.mark.parametrize("kind", TUNABLE)
def test_tune_agrees_for_every_kind(
    kind: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    write_files(tmp_path, monkeypatch, {})
    api = ehsd.tune(DRIVE, kind)
    cli = run_json(capsys, "tune", "--link", kind)
    assert cli["link"] == api.link.describe()
    assert cli["bounds"] == {k: list(v) for k, v in api.bounds.items()}
    assert cli["metrics"]["settling_time"] == float(api.quality.settling_time)
    assert cli["feasible"] is api.feasible is True


@pytest.mark.slow
def test_tune_agrees_when_the_configured_link_is_another_kind(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Then the real PD link's inertia is the library's default, not the configured one."""
    config = '[link]\ntype = "lead-lag"\nk = 2\nT_1 = "20 ms"\nT_2 = "4 ms"\n'
    write_files(tmp_path, monkeypatch, {"ll.toml": config})
    api = ehsd.tune(DRIVE, "real-pd")
    cli = run_json(capsys, "tune", "ll.toml", "--link", "real-pd")
    assert cli["link"] == api.link.describe()
    assert cli["link"]["T_in"] == 0.0 and cli["idealised"] is True


@pytest.mark.slow
def test_tune_agrees_with_relaxed_constraints_and_another_objective(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    write_files(tmp_path, monkeypatch, {})
    cons = ehsd.Constraints(max_overshoot=2.0, max_reversals=1, min_phase_margin=50.0)
    api = ehsd.tune(DRIVE, "lead-lag", objective="itae", constraints=cons)
    args = ("--max-overshoot", "2 %", "--max-reversals", "1", "--min-phase-margin", "50 deg")
    cli = run_json(capsys, "tune", "--link", "lead-lag", "--objective", "itae", *args)
    assert cli["link"] == api.link.describe()
    assert cli["constraints"]["max_reversals"] == 1 and cli["objective"] == "itae"


@pytest.mark.slow
def test_choose_agrees_for_every_kind(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    write_files(tmp_path, monkeypatch, {})
    api = ehsd.choose(DRIVE)
    status, _, err = run(capsys, "choose", "-o", "c", "--quiet")
    assert status == 0, err
    cli = json.loads((tmp_path / "c" / "choice.json").read_text(encoding="utf-8"))
    assert [r["kind"] for r in cli["ranking"]] == [c.kind for c in api.ranking]
    assert sorted(c.kind for c in api.ranking) == sorted(ehsd.KINDS)
    for row, cand in zip(cli["ranking"], api.ranking, strict=True):
        assert row["link"] == cand.link.describe(), row["kind"]
        assert row["objective"] == cand.value
