"""Tuning on the physical drive (issue 10, section 3): the constraints hold on the
nonlinear response at both steps, and what the link buys there."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import run

from ehsd.compute.nonlinear import nonlinear_step
from ehsd.config.document import load_config
from ehsd.design.constraints import Constraints
from ehsd.design.physical_tuning import tune_nonlinear
from ehsd.errors import ParameterError
from ehsd.model.links import NoLink, make_link
from ehsd.model.physical import physical_preset

PAPER = physical_preset("paper")


def test_the_constraints_hold_on_the_recomputed_nonlinear_responses():
    r = tune_nonlinear(PAPER, popsize=6, maxiter=8)
    assert r.feasible
    for step in (r.step, r.small_step):
        f, _ = nonlinear_step(PAPER, r.link, step)
        assert float(f.overshoot) == 0.0
        assert float(f.back_travel) <= 1e-6
        assert np.isfinite(float(f.settling_time))
    # on the rate-limited 27 V step the link can buy nothing: both ride Q_max/A
    assert r.speedup == pytest.approx(1.0, abs=0.02)
    assert r.linear_speedup > 3.0


@pytest.mark.slow
def test_a_step_the_drive_follows_linearly_lets_the_link_buy_its_speed_up():
    """At 5 mV the uncorrected command (k_eb ΔU = 8.8 mA) is far from I_max: the tuned
    link's physical speed-up is a real one (> 2), not the rate limit's 1."""
    r = tune_nonlinear(PAPER, step=5e-3, popsize=6, maxiter=10)
    assert r.feasible
    base, _ = nonlinear_step(PAPER, NoLink(), 5e-3)
    f, _ = nonlinear_step(PAPER, r.link, 5e-3)
    assert r.speedup == pytest.approx(float(base.settling_time) / float(f.settling_time))
    assert r.speedup > 2.0


def test_a_reverse_speed_limit_is_refused():
    with pytest.raises(ParameterError, match="max_reverse_speed"):
        tune_nonlinear(PAPER, constraints=Constraints(max_reverse_speed=1e-3))


@pytest.mark.slow
def test_cli_tune_nonlinear(capsys, tmp_path):
    status, out, err = run(
        capsys, "tune", "examples/paper-physical.toml", "--nonlinear", "--json", "--quiet"
    )
    assert status == 0, err
    data = json.loads(out)
    link = make_link(data["link"]["type"], **{k: v for k, v in data["link"].items() if k != "type"})
    physical = load_config("examples/paper-physical.toml").physical
    f, _ = nonlinear_step(physical, link, 27.0)
    assert data["nonlinear"]["settling_time"] == pytest.approx(float(f.settling_time), rel=1e-9)
    assert data["feasible"] is True


def test_cli_tune_nonlinear_needs_a_physical_drive(capsys):
    status, _, err = run(capsys, "tune", "examples/paper.toml", "--nonlinear")
    assert status == 2
    assert err.count("\n") == 1 and "--nonlinear needs a physical drive" in err


def test_cli_tune_nonlinear_refuses_pareto(capsys):
    status, _, err = run(capsys, "tune", "examples/paper-physical.toml", "--nonlinear", "--pareto")
    assert status == 2 and "--nonlinear and --pareto cannot be combined" in err


@pytest.mark.slow
def test_margins_are_required_by_default_and_hold_at_the_optimum():
    """Friction can damp a loop at the edge of stability: --nonlinear requires 30° and
    6 dB of the small-signal loop unless told otherwise; the margins are recomputed."""
    from ehsd.compute.frequency import margins
    from ehsd.model.physical import derive

    physical = load_config("examples/feed-drive.toml").physical
    r = tune_nonlinear(physical, step=1.0, popsize=6, maxiter=8)
    assert r.constraints.min_phase_margin == 30.0 and r.constraints.min_gain_margin == 6.0
    mg = margins(derive(physical).drive, r.link)
    assert float(mg.phase_margin_deg) >= 30.0 and float(mg.gain_margin_db) >= 6.0
    assert r.feasible


@pytest.mark.slow
def test_choose_nonlinear_ranks_on_the_physical_drive(capsys, tmp_path):
    """Every kind rides the rate limit at 27 V: the ranking is flat and says so; the
    ranking's settling times are the nonlinear responses of the tuned links."""
    out_dir = tmp_path / "c"
    status, out, err = run(
        capsys,
        "choose",
        "examples/paper-physical.toml",
        "--nonlinear",
        "--kinds",
        "none,ideal-pd",
        "-o",
        str(out_dir),
        "--json",
    )
    assert status == 0, err
    data = json.loads(out)
    physical = load_config("examples/paper-physical.toml").physical
    for row in data["ranking"]:
        link = make_link(
            row["link"]["type"], **{k: v for k, v in row["link"].items() if k != "type"}
        )
        f, _ = nonlinear_step(physical, link, 27.0)
        assert row["settling_time"] == pytest.approx(float(f.settling_time), rel=1e-9)
    assert "rate-limited" in data["recommendation"]
    assert json.loads((out_dir / "choice.json").read_text())["nonlinear"] is True
    assert (out_dir / "ranking.csv").read_text().startswith("rank,kind,feasible")
