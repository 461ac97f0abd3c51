"""The plain lag k/(T s + 1): a kind added as one class (``ehsd.model.links.lags.Lag``), and
every part of ehsd takes it with no other edit — the model, ``simulate``, ``tf --symbolic``,
``study``, ``tune``, ``choose`` and their reports.

Reference: the closed loop derived by hand from Fig. 3 with W_c = k/(T s + 1),
W(s) = k_yu k / (k + s P(s) (T s + 1)/D_EHSD); with T = 0 it is the proportional link k
(the ideal PD link with T = 0); a lag adds phase lag, so at a fixed gain the phase margin
falls and the overshoot grows with T.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import frequency_response, run, run_json, write_files

import ehsd
from ehsd.model.transfer import drive_polynomial

DRIVE = ehsd.preset("paper")
S = np.array([0.5j, 4.0 + 12.0j, 60j, -10.0 + 300j, 2000j])
LAG = """[link]
type = "lag"
k = 2
T = "20 ms"
"""
SMALL_STUDY = """[study]
k_family = [1, 3]
T_family = [0.01, 0.2]
t_in_points = 5
map_k = [1, 6, 8]
map_T = [0, 0.2, 8]
samples = 201
"""


def _lag(k: float, T: float) -> ehsd.Link:
    return ehsd.make_link("lag", k=k, T=T)


@pytest.mark.parametrize(("k", "T"), [(2.0, 0.02), (1.0, 0.001), (5.0, 0.1), (0.5, 0.0)])
def test_closed_loop_is_the_hand_derived_formula(k: float, T: float) -> None:
    P = np.polyval(drive_polynomial(DRIVE)[0], S)
    expected = DRIVE.k_yu * k / (k + S * P * (T * S + 1) / DRIVE.D_EHSD)
    link = _lag(k, T)
    np.testing.assert_allclose(ehsd.transfer_function(DRIVE, link)(S), expected, rtol=1e-12)
    blocks = frequency_response(ehsd.closed_loop(DRIVE, link), S)[0]
    np.testing.assert_allclose(blocks, expected, rtol=1e-10)
    assert ehsd.closed_loop(DRIVE, link).order == 6 + (T > 0)


def test_without_its_lag_it_is_the_proportional_link() -> None:
    q = ehsd.step_quality(DRIVE, _lag(3.0, 0.0))
    p = ehsd.step_quality(DRIVE, ehsd.IdealPD(k=3.0, T=0.0))
    for name in ("settling_time", "rise_time", "overshoot_percent", "itae"):
        assert float(q.metric(name)) == pytest.approx(float(p.metric(name)), rel=1e-12)


def test_a_lag_costs_phase_margin_and_adds_overshoot() -> None:
    T = np.array([0.0, 0.005, 0.02, 0.05])
    links = _lag(2.0, T)  # a batch: designs of two structures (T = 0 and T > 0)
    pm = np.asarray(ehsd.margins(DRIVE, links).phase_margin_deg)
    over = np.asarray(ehsd.step_quality(DRIVE, links).overshoot_percent)
    assert np.all(np.diff(pm) < 0)
    assert np.all(np.diff(over) >= 0) and over[-1] > over[0]


def test_config_and_errors(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    write_files(tmp_path, monkeypatch, {"bad.toml": LAG.replace('"20 ms"', '"-1 ms"')})
    status, out, err = run(capsys, "simulate", "bad.toml")
    assert status == 2 and out == ""
    assert err == "ehsd: error: bad.toml: link.T = '-1 ms': expected a number >= 0\n"


@pytest.mark.slow
def test_simulate_tf_and_study_take_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    write_files(tmp_path, monkeypatch, {"lag.toml": LAG, "small.toml": LAG + SMALL_STUDY})
    record = run_json(capsys, "simulate", "lag.toml")
    q = ehsd.step_quality(DRIVE, _lag(2.0, 0.02))
    assert record["link"] == {"type": "lag", "k": 2.0, "T": 0.02}
    assert record["settling_time"] == float(q.settling_time)
    status, out, _ = run(capsys, "tf", "lag.toml", "--symbolic")
    assert status == 0
    assert out.startswith("W(s) = dy(s)/dU(s) = k_yu*k/(a7*s**7")
    assert "a1 = 1/D_EHSD" in out.splitlines()
    status, out, err = run(capsys, "study", "small.toml", "-o", "st", "--quiet")
    assert status == 0, err
    page = (tmp_path / "st" / "report.html").read_text(encoding="utf-8")
    assert "Correcting link: lag link" in page and "the lag link k = 2, T = 0.02 s" in page
    summary = json.loads((tmp_path / "st" / "summary.json").read_text(encoding="utf-8"))
    assert summary["link"] == {"type": "lag", "k": 2.0, "T": 0.02}


@pytest.mark.slow
def test_tune_and_choose_take_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    write_files(tmp_path, monkeypatch, {})
    api = ehsd.tune(DRIVE, "lag")
    cli = run_json(capsys, "tune", "--link", "lag")
    assert cli["link"] == api.link.describe()
    assert cli["feasible"] and cli["metrics"]["character"] == "monotonic"
    # a lag only costs phase: the tuner removes it (the proportional link it becomes)
    assert float(api.link.parameters()["T"]) < 0.01 * float(DRIVE.T_min)  # type: ignore[arg-type]
    status, _, err = run(capsys, "choose", "--kinds", "none,lag", "-o", "ch", "--quiet")
    assert status == 0, err
    choice = json.loads((tmp_path / "ch" / "choice.json").read_text(encoding="utf-8"))
    assert [r["kind"] for r in choice["ranking"]] == ["lag", "none"]
    assert "lag" in (tmp_path / "ch" / "report.html").read_text(encoding="utf-8")
