"""The costs of a correction in ``tune`` and ``choose`` (issue 11, part 2): the noise gain as
a constraint, the cost columns of the ranking and its files, and the recommendation that
names the cost that decides.  Values are checked against :mod:`ehsd.compute.costs` called
directly (itself tested against hand derivations in ``tests/test_hydraulic.py``) and
closed forms.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest
from conftest import run

import ehsd
from ehsd.compute.costs import correction_costs, high_frequency_gain

DRIVE = ehsd.preset("paper")


@pytest.mark.slow
def test_the_noise_gain_constrains_the_tuner(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(capsys, "tune", "--T-in", "0.117 ms", "--max-noise-gain", "50", "--json")
    assert status == 0
    record = json.loads(out)
    link = record["link"]
    # the real PD's high-frequency gain T/T_in, at most 50
    assert link["T"] / link["T_in"] <= 50 * (1 + 1e-9)
    assert record["constraints"]["max_noise_gain"] == 50.0
    # without it the optimum passes noise ~400-fold: the constraint binds
    status, out, _ = run(capsys, "tune", "--T-in", "0.117 ms", "--json")
    free = json.loads(out)["link"]
    assert free["T"] / free["T_in"] > 100
    status, _, err = run(capsys, "tune", "--max-noise-gain", "-1")
    assert status == 2 and "max_noise_gain" in err.replace("-", "_") and err.count("\n") == 1


@pytest.mark.slow
def test_choose_shows_and_writes_what_each_kind_costs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / "choice"
    kinds = "none,real-pd,bypass-leakage,dynamic-leakage"
    status, out, _ = run(capsys, "choose", "--kinds", kinds, "-o", str(target), "--json")
    assert status == 0
    record = json.loads(out)
    rows = {row["kind"]: row for row in record["ranking"]}
    for kind, row in rows.items():
        params = {k: v for k, v in row["link"].items() if k != "type"}
        direct = correction_costs(DRIVE, ehsd.make_link(kind, **params)).record()
        for name in ("static_stiffness", "valve_peak_current", "noise_current"):
            assert row["costs"][name] == pytest.approx(direct[name], rel=1e-12), (kind, name)
    # the closed form of the stiffness of a proportional loop: F² D k / K_ce
    K_ce, _ = DRIVE.hydraulics()
    k = rows["dynamic-leakage"]["link"]["k"]
    S = DRIVE.F**2 * DRIVE.D_EHSD * k / K_ce
    assert rows["dynamic-leakage"]["costs"]["static_stiffness"] == pytest.approx(S, rel=1e-9)
    with (target / "ranking.csv").open(encoding="utf-8") as f:
        table = list(csv.DictReader(f))
    assert [r["kind"] for r in table] == [r["kind"] for r in record["ranking"]]
    assert float(table[0]["noise_gain [-]"]) == pytest.approx(
        record["ranking"][0]["costs"]["noise_gain"], rel=1e-12
    )
    html = (target / "report.html").read_text(encoding="utf-8")
    assert "What each correction costs" in html and "m = 690 kg" in html
    assert "assumed" in html
    text = record["recommendation"]
    assert "N/µm against a load force" in text and "decides" in text


@pytest.mark.slow
def test_the_deciding_cost_is_the_runner_ups_worst_ratio() -> None:
    # real PD first, the transient leak 1 % slower with 0.58 of its stiffness (0.0635 s
    # against 0.0644 s; 28.5 against 16.5 N/µm): the stiffness decides, not the speed
    c = ehsd.choose(DRIVE, kinds=("none", "real-pd", "dynamic-leakage"))
    assert [r.kind for r in c.ranking[:2]] == ["real-pd", "dynamic-leakage"]
    S = [r.costs["static_stiffness"] for r in c.ranking[:2]]
    assert S[0] / S[1] > 1.5
    assert "the stiffness decides" in c.recommendation()
    # two kinds tuned to the same design (the PID with k_i = 0 is the real PD) differ
    # by nothing that decides
    same = ehsd.choose(DRIVE, kinds=("real-pd", "pid"))
    assert "the two are equivalent" in same.recommendation()
    assert "decides" not in same.recommendation()


@pytest.mark.slow
def test_an_integrator_holds_any_force_and_the_sentence_says_so() -> None:
    from ehsd.design.constraints import Constraints

    c = ehsd.choose(
        DRIVE,
        kinds=("none", "pid", "real-pd"),
        objective="itae",
        constraints=Constraints(max_overshoot=20.0, max_reversals=None),  # type: ignore[arg-type]
    )
    pid = next(r for r in c.ranking if r.kind == "pid")
    assert float(pid.link.k_i) > 0 and pid.costs["static_stiffness"] == math.inf  # type: ignore[attr-defined]
    text = c.recommendation()
    assert "any constant" in text and "nan" not in text and "inf" not in text


@pytest.mark.slow
def test_a_drive_without_mass_leaves_the_hydraulic_kinds_out() -> None:
    light = DRIVE.replace(m=0.0)
    c = ehsd.choose(light, kinds=("none", "real-pd", "bypass-leakage"))
    assert [r.kind for r in c.ranking] == ["real-pd", "none"]
    assert "bypass-leakage" in c.skipped and "drive.m" in c.skipped["bypass-leakage"]
    assert "Not compared: bypass-leakage" in c.recommendation()
    assert math.isnan(c.ranking[0].costs["static_stiffness"])


def test_high_frequency_gain_of_the_tuned_lead_lag() -> None:
    link = ehsd.LeadLag(k=5.726, T_1=0.01102, T_2=0.004637)
    assert float(high_frequency_gain(link)) == pytest.approx(5.726 * 0.01102 / 0.004637)


@pytest.mark.slow
def test_tune_says_what_the_tuned_design_costs(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(capsys, "tune", "--T-in", "0.117 ms", "--json")
    assert status == 0
    record = json.loads(out)
    k = record["link"]["k"]
    K_ce, _ = DRIVE.hydraulics()
    F2D = DRIVE.F**2 * DRIVE.D_EHSD
    assert record["costs"]["tuned"]["static_stiffness"] == pytest.approx(F2D * k / K_ce, rel=1e-9)
    assert record["costs"]["uncorrected"]["static_stiffness"] == pytest.approx(F2D / K_ce, rel=1e-9)
    T, T_in = record["link"]["T"], record["link"]["T_in"]
    assert record["costs"]["tuned"]["noise_gain"] == pytest.approx(T / T_in, rel=1e-12)
    status, out, _ = run(capsys, "tune")
    assert status == 0 and "What it costs" in out and "static stiffness" in out


@pytest.mark.slow
def test_the_costs_section_sets_the_load_step_and_the_noise_band(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "c.toml"
    path.write_text('[costs]\nload_step = "5 kN"\nnoise_bandwidth = "200 Hz"\n', encoding="utf-8")
    status, out, _ = run(capsys, "tune", str(path), "--T-in", "0.117 ms", "--json")
    assert status == 0
    record = json.loads(out)
    link = ehsd.make_link("real-pd", **{k: v for k, v in record["link"].items() if k != "type"})
    direct = correction_costs(DRIVE, link, load_step=5000.0, noise_bandwidth=200.0).record()
    got = record["costs"]["tuned"]
    assert got["load_step"] == 5000.0 and got["noise_bandwidth"] == 200.0
    assert got["load_peak_deflection"] == pytest.approx(direct["load_peak_deflection"], rel=1e-12)
    assert got["noise_current"] == pytest.approx(direct["noise_current"], rel=1e-12)
    path.write_text('[costs]\nload_step = "-1 kN"\n', encoding="utf-8")
    status, _, err = run(capsys, "tune", str(path))
    assert status == 2 and "costs.load_step = '-1 kN': expected a value > 0" in err
    path.write_text('[costs]\nload = "1 kN"\n', encoding="utf-8")
    status, _, err = run(capsys, "tune", str(path))
    assert status == 2 and "costs.load: unknown key" in err


@pytest.mark.slow
def test_the_noise_gain_constrains_the_nonlinear_tuner_too() -> None:
    from ehsd.compute.costs import noise_gain
    from ehsd.design.constraints import Constraints
    from ehsd.design.physical_tuning import tune_nonlinear
    from ehsd.model.physical import physical_preset

    physical = physical_preset("paper")
    free = tune_nonlinear(physical, "real-pd", fixed={"T_in": 1.17e-4})
    assert float(noise_gain(free.link)) > 60  # unconstrained, the optimum passes more
    r = tune_nonlinear(
        physical, "real-pd", fixed={"T_in": 1.17e-4}, constraints=Constraints(max_noise_gain=20)
    )
    assert r.feasible and float(noise_gain(r.link)) <= 20 * (1 + 1e-9)
