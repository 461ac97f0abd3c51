"""What a new user trips over (issue 22): the hint beside a bare number out of range, the
stability limit beside the rule of thumb, the linear figures a real valve cannot give, and
the ideal PD's impulse clipped by the current limit.

Reference values are computed here independently: the largest stable gain by the roots
of the closed loop's characteristic polynomial (numpy), built in this file from the
paper's Fig. 2 (electronic block, winding, amplifier, cylinder, gauge), bisected on k.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import run, write_files

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: The outside press drive of issue 22 (690 kg, piston area 10 cm², 21 MPa, a 40 L/min
#: valve at 70 bar with its 90° phase at 100 Hz, 40 mm stroke), the rest assumed: a
#: 10 mA valve driven at 1 mA/V, a gauge of 250 V/m (the paper's 27 V: 0.108 m).
PRESS = """
[supply]
p_s = "21 MPa"
p_t = "0 MPa"
[fluid]
beta_e = "1.4 GPa"
[valve]
Q_N = "40 L/min"
dp_N = "70 bar"
I_N = "10 mA"
I_max = "10 mA"
f_90 = "100 Hz"
zeta_v = 0.7
T_cw = "2 ms"
[cylinder]
A_A = "10 cm^2"
A_B = "10 cm^2"
stroke = "40 mm"
V_dA = "0.05 L"
V_dB = "0.05 L"
C_ip = "0.005 L/(min*bar)"
[load]
m = "690 kg"
b = "2000 N*s/m"
[gauge]
k_fb = "250 V/m"
[amplifier]
k_eb = "1 mA/V"
"""


def one_error_line(status: int, err: str) -> str:
    assert status == 2, err
    assert err.startswith("ehsd: error: ") and err.endswith("\n") and err.count("\n") == 1, err
    return err


# --------------------------------------------------------------------------- item 4


@pytest.mark.parametrize(
    ("toml", "key", "suggested"),
    [
        ('[physical]\npreset = "paper"\n[supply]\np_s = 21\n', "supply.p_s = 21", '"21 MPa"'),
        ('[physical]\npreset = "paper"\n[supply]\np_s = "21"\n', "supply.p_s = '21'", '"21 MPa"'),
        ('[drive]\npreset = "paper"\nF = 91.5\n', "drive.F = 91.5", '"91.5 cm^2"'),
        ('[link]\ntype = "real-pd"\nk = 6\nT = 400\n', "link.T = 400", '"400 ms"'),
        ('[physical]\npreset = "paper"\n[valve]\nf_90 = 1e6\n', "valve.f_90 = 1000000.0", "in Hz"),
    ],
)
def test_a_bare_number_out_of_range_is_said_to_be_si_with_the_form_with_a_unit(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    toml: str,
    key: str,
    suggested: str,
) -> None:
    write_files(tmp_path, monkeypatch, {"c.toml": toml})
    status, _, err = run(capsys, "simulate", "c.toml")
    line = one_error_line(status, err)
    assert f"{key}: expected " in line and "a value from" in line
    assert "a bare number is SI" in line and suggested in line


def test_a_bare_flag_out_of_range_gets_the_hint(capsys: pytest.CaptureFixture[str]) -> None:
    status, _, err = run(capsys, "simulate", "--T", "400")
    line = one_error_line(status, err)
    assert "--T = '400'" in line and "a bare number is SI, in s" in line and '"400 ms"' in line


@pytest.mark.parametrize(
    "toml",
    [
        '[physical]\npreset = "paper"\n[supply]\np_s = "2 GPa"\n',  # a unit: no hint
        '[drive]\npreset = "paper"\nzeta_c = 50\n',  # dimensionless: no hint
    ],
)
def test_no_hint_where_the_value_has_a_unit_or_none_is_meant(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], toml: str
) -> None:
    write_files(tmp_path, monkeypatch, {"c.toml": toml})
    status, _, err = run(capsys, "simulate", "c.toml")
    assert "bare number" not in one_error_line(status, err)


# --------------------------------------------------------------------------- item 2


def characteristic(d: dict[str, float], k: float, T: float, T_in: float) -> np.ndarray:
    """The closed loop's characteristic polynomial of the paper's Fig. 2, written here:
    (T_in s + 1)·s·(T_cw s + 1)(T_2a² s² + T_1a s + 1)(T_c² s² + 2ζ_c T_c s + 1)/D_EHSD
    + (T s + k), D_EHSD = k_eb k_Qi k_fb / F."""
    D = d["k_eb"] * d["k_Qi"] * d["k_fb"] / d["F"]
    plant = np.array([1.0, 0.0])
    for factor in (
        [T_in, 1.0],
        [d["T_cw"], 1.0],
        [d["T_2a"] ** 2, d["T_1a"], 1.0],
        [d["T_c"] ** 2, 2 * d["zeta_c"] * d["T_c"], 1.0],
    ):
        plant = np.polymul(plant, factor)
    return np.polyadd(plant / D, [T, k])


def largest_stable_k(d: dict[str, float], T: float = 0.0, T_in: float = 0.0) -> float:
    """The first k at which a root of :func:`characteristic` crosses into the right
    half-plane, scanned on a log grid and bisected on numpy's roots."""

    def stable(k: float) -> bool:
        return bool(np.all(np.roots(characteristic(d, k, T, T_in)).real < 0))

    grid = np.geomspace(1e-6, 1e6, 3000)
    assert stable(grid[0])
    first = next(i for i, k in enumerate(grid) if not stable(k))
    lo, hi = grid[first - 1], grid[first]
    while hi - lo > 1e-10 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return float(hi)


def rule_of_thumb_k(d: dict[str, float]) -> float:
    """k < 2 ζ_h ω_h / D_EHSD, with ζ_h ω_h = ζ_c/T_c."""
    return 2 * d["zeta_c"] / d["T_c"] / (d["k_eb"] * d["k_Qi"] * d["k_fb"] / d["F"])


def paper() -> dict[str, float]:
    from conftest import PAPER

    return dict(PAPER)


def drive_of(path: str) -> dict[str, float]:
    from ehsd.config.document import load_config

    return {k: float(v) for k, v in load_config(path).drive.as_dict().items()}


@pytest.mark.parametrize(
    ("flags", "T", "T_in"),
    [((), 0.04, 0.0), (("--k", "1", "--T", "0"), 0.0, 0.0), (("--T-in", "1 ms"), 0.04, 1e-3)],
)
def test_simulate_shows_the_largest_stable_k_beside_the_rule_of_thumb(
    capsys: pytest.CaptureFixture[str], flags: tuple[str, ...], T: float, T_in: float
) -> None:
    expected = largest_stable_k(paper(), T, T_in)
    rule = rule_of_thumb_k(paper())
    status, out, err = run(capsys, "simulate", *flags, "--json")
    assert (status, err) == (0, "")
    d = json.loads(out)
    assert d["largest_stable_k"] == pytest.approx(expected, rel=1e-6)
    assert d["rule_of_thumb_k"] == pytest.approx(rule, rel=1e-12)
    assert d["rule_of_thumb"] == pytest.approx(2 * 0.25 / 2.62e-3, rel=1e-12)
    status, out, err = run(capsys, "simulate", *flags)
    assert (status, err) == (0, "")
    line = next(x for x in out.splitlines() if x.startswith("stability limit:"))
    assert f"stable for k < {expected:.4g} " in line
    assert f"2·ζ_h·ω_h = {2 * 0.25 / 2.62e-3:.4g} 1/s: k < {rule:.4g}" in line


def test_derive_shows_the_press_limit_beside_its_rule_of_thumb(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    write_files(tmp_path, monkeypatch, {"press.toml": PRESS + '[link]\ntype = "none"\n'})
    d = drive_of("press.toml")
    expected, rule = largest_stable_k(d), rule_of_thumb_k(d)
    assert expected != pytest.approx(rule, rel=0.05)  # the rule of thumb is not the limit
    status, out, err = run(capsys, "derive", "press.toml", "--json")
    assert (status, err) == (0, "")
    record = json.loads(out)
    assert record["largest_stable_k"] == pytest.approx(expected, rel=1e-6)
    assert record["rule_of_thumb_k"] == pytest.approx(rule, rel=1e-9)
    # derive's own rule of thumb (Merritt's zeta_h omega_h) is the same bound in K_v
    assert record["rule_of_thumb"] == pytest.approx(rule * record["D_EHSD"], rel=1e-9)
    assert record["largest_stable_k_of"]["proportional"] is True
    status, out, err = run(capsys, "derive", "press.toml")
    assert (status, err) == (0, "")
    line = next(x for x in out.splitlines() if x.startswith("stability limit:"))
    assert f"stable for k < {expected:.4g} (a proportional link" in line
    assert line.endswith(f"k < {rule:.4g}")


@pytest.fixture(scope="module")
def paper_tune() -> tuple[str, dict[str, Any]]:
    """``ehsd tune`` on the paper's drive, as text and as JSON (tuning takes seconds)."""
    import contextlib
    import io

    from ehsd.cli import main

    texts = []
    for extra in ([], ["--json"]):
        buffer = io.StringIO()
        with contextlib.redirect_stdout(buffer):
            assert main(["tune", *extra]) == 0
        texts.append(buffer.getvalue())
    return texts[0], json.loads(texts[1])


def test_tune_shows_the_tuned_links_largest_stable_k(
    paper_tune: tuple[str, dict[str, Any]],
) -> None:
    text, record = paper_tune
    link = record["link"]
    expected = largest_stable_k(paper(), link["T"], link["T_in"])
    assert record["largest_stable_k"] == pytest.approx(expected, rel=1e-6)
    assert record["rule_of_thumb_k"] == pytest.approx(rule_of_thumb_k(paper()), rel=1e-12)
    line = next(x for x in text.splitlines() if x.startswith("stability limit:"))
    assert f"stable for k < {expected:.4g} " in line
    assert f"k < {rule_of_thumb_k(paper()):.4g}" in line


# --------------------------------------------------------------------------- item 3


def test_the_verdict_says_the_current_limit_clipped_the_ideal_derivatives_impulse(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The paper's ideal PD (T_in = 0) at 2.7 mV: the command stays far below I_max but
    for the derivative's impulse, which the current limit clips to nothing."""
    physical = str(EXAMPLES / "paper-physical.toml")
    status, out, err = run(
        capsys, "simulate", physical, "--nonlinear", "--step", "2.7 mV", "--json"
    )
    assert (status, err) == (0, "")
    d = json.loads(out)
    assert d["nonlinear"]["saturated_time"] == 0  # what the old verdict went by
    # the linear model's jump of the winding's current at t = 0: k_eb·T·ΔU/T_cw
    assert d["derivative_jump"] == pytest.approx(1.754 * 0.04 * 2.7e-3 / 0.01, rel=1e-9)
    assert d["impulse_clipped"] is True
    assert "clips the ideal derivative's impulse at the step to nothing" in d["verdict"]
    assert "current stays within" not in d["verdict"]
    assert "T_in > 0 spreads the impulse" in d["verdict"]
    # the linear model's stability limit beside it (item 2)
    expected = largest_stable_k(drive_of(physical), 0.04, 0.0)
    assert d["largest_stable_k"] == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize(
    "flags", [("--T-in", "0.117 ms"), ("--no-current-limit",)], ids=["real-pd", "no-limit"]
)
def test_no_clipped_impulse_with_an_inertia_or_without_the_limit(
    capsys: pytest.CaptureFixture[str], flags: tuple[str, ...]
) -> None:
    physical = str(EXAMPLES / "paper-physical.toml")
    args = ("simulate", physical, "--nonlinear", "--step", "2.7 mV", *flags, "--json")
    status, out, err = run(capsys, *args)
    assert (status, err) == (0, "")
    d = json.loads(out)
    assert d["impulse_clipped"] is False
    assert "impulse" not in d["verdict"]


# --------------------------------------------------------------------------- item 1


def test_tune_marks_the_valve_figures_a_real_valve_cannot_give(
    paper_tune: tuple[str, dict[str, Any]],
) -> None:
    """No physical sections: held against a typical servo valve's 1 A and k_Qi·1 A."""
    text, record = paper_tune
    costs = record["costs"]
    i_typ, q_typ = 1.0, 5.16e-4 * 1.0
    for side in ("tuned", "uncorrected"):
        valve = costs["valve"][side]
        assert (valve["I_max"], valve["limits_from"]) == (1.0, "typical")
        assert valve["Q_max"] == pytest.approx(q_typ, rel=1e-12)
        assert valve["current_exceeds"] is (costs[side]["valve_peak_current"] > i_typ)
        assert valve["flow_exceeds"] is (costs[side]["valve_peak_flow"] > q_typ)
    assert costs["tuned"]["valve_peak_current"] > 100 * i_typ  # the 228 A
    lines = text.splitlines()
    row = next(x for x in lines if x.strip().startswith("peak valve current"))
    assert row.count("(> I_max)") == 2
    row = next(x for x in lines if x.strip().startswith("peak valve flow"))
    assert row.count("(> Q_max)") == 2
    note = next(x for x in lines if x.startswith("note: the linear model asks the valve"))
    assert "I_max = 1 A" in note and "typical" in note and "--nonlinear" in note


def test_tune_holds_the_valve_figures_against_the_configured_valve() -> None:
    """With physical sections the configured I_max and Q_max (the valve's record)."""
    from ehsd.cli.limits import valve_excess, valve_note
    from ehsd.config.document import load_config

    cfg = load_config(EXAMPLES / "paper-physical.toml")
    assert cfg.physical is not None
    q_max = float(cfg.physical.Q_max)
    below = {"valve_peak_current": 0.5, "valve_peak_flow": 0.5 * q_max}
    above = {"valve_peak_current": 228.0, "valve_peak_flow": 2 * q_max}
    ok = valve_excess(cfg, below)
    assert (ok["I_max"], ok["limits_from"]) == (1.0, "configured")
    assert not ok["current_exceeds"] and not ok["flow_exceeds"]
    assert valve_note(cfg, ok, below) is None
    over = valve_excess(cfg, above)
    assert over["current_exceeds"] and over["flow_exceeds"]
    note = valve_note(cfg, over, above)
    assert note is not None and "228 A" in note and "--nonlinear gives" in note


def test_simulate_warns_of_a_travel_beyond_the_stroke(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The press: 27 V on 250 V/m is 0.108 m on a 40 mm stroke."""
    write_files(tmp_path, monkeypatch, {"press.toml": PRESS + '[link]\ntype = "none"\n'})
    status, out, err = run(capsys, "simulate", "press.toml", "--json")
    assert status == 0 and json.loads(out)["steady_state"] == pytest.approx(27 / 250)
    assert err.startswith("ehsd: warning: the travel Δy = ΔU/k_fb = 0.108 m does not fit ")
    assert "stroke 0.04 m" in err and err.count("\n") == 1
    status, out, err = run(capsys, "simulate", "press.toml", "--step", "5 V")
    assert (status, err) == (0, "")  # 20 mm fits


def test_no_travel_warning_without_a_stroke(capsys: pytest.CaptureFixture[str]) -> None:
    status, _, err = run(capsys, "simulate", "--step", "1000 V")  # 9.3 m, no stroke known
    assert (status, err) == (0, "")
