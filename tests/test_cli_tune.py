"""``ehsd tune`` and ``ehsd check-robust`` (:mod:`ehsd.cli`): results, exit codes, errors.

Reference: on the paper's drive (Sokolov, Krol, Stepanova, "Choice of Correcting Link for
Electrohydraulic Servo Drive of Technological Equipment", section 4) the uncorrected drive
settles in about 0.33 s; the fastest real PD link without overshoot or velocity reversal
(what machining asks) settles more than 4 times faster.  Allowing 2 % overshoot and 5
reversals admits a faster design.  With k in [20, 27] and T in [0.14, 0.15] s there is no
stable monotonic design, so tuning there must fail with exit status 3.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from conftest import assert_usage_error, run, run_json, write_files

from ehsd.cli import main

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

FILES = {
    "tol.toml": '[tolerances]\nT_c = "±20 %"\nzeta_c = "+-30 %"\nk_eb = 0.1\n',
    "normal.toml": '[tolerances]\nT_c = "20 %"\ndistribution = "normal"\n',
    "notol.toml": '[link]\ntype = "real-pd"\nk = 6\nT = "40 ms"\n',
    "wide.toml": '[tolerances]\nT_c = "±200 %"\n',
    "unknown.toml": '[tolerances]\nT_x = "10 %"\n',
    "beta.toml": '[tolerances]\nT_c = "10 %"\ndistribution = "beta"\n',
    "tune.toml": '[tune]\nmax_overshoot = "2 %"\nmax_reversals = 5\n',
    "badtune.toml": "[tune]\n[tune.bounds]\nk = [5, 1]\n",
}


@pytest.fixture
def files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    return write_files(tmp_path, monkeypatch, FILES)


@pytest.fixture(scope="module")
def default_tune() -> dict[str, Any]:
    """``ehsd tune --json`` on the defaults (shared: tuning takes about a second)."""
    import contextlib
    import io

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        assert main(["tune", "--json"]) == 0
    document: dict[str, Any] = json.loads(buffer.getvalue())
    return document


def test_tune_defaults_monotonic_and_fast(default_tune: dict[str, Any]) -> None:
    d = default_tune
    for key in ("link", "metrics", "baseline", "speedup", "constraints", "evaluations", "seconds"):
        assert key in d
    assert d["feasible"] is True
    assert d["link"]["type"] == "real-pd"
    assert d["link"]["T_in"] == 0.0
    assert d["metrics"]["overshoot_percent"] == 0
    assert d["metrics"]["velocity_reversals"] == 0
    assert d["speedup"] > 4
    assert d["constraints"]["max_overshoot"] == 0
    assert d["constraints"]["max_reversals"] == 0


def test_relaxed_constraints_give_a_faster_design(
    capsys: pytest.CaptureFixture[str], files: Path, default_tune: dict[str, Any]
) -> None:
    d = run_json(capsys, "tune", "--max-overshoot", "2", "--max-reversals", "5")
    assert d["feasible"] is True
    assert d["metrics"]["overshoot_percent"] <= 2 + 1e-9
    assert d["metrics"]["velocity_reversals"] <= 5
    assert d["metrics"]["settling_time"] < default_tune["metrics"]["settling_time"]
    assert d["speedup"] > default_tune["speedup"]
    # the same constraints from [tune] of a file
    e = run_json(capsys, "tune", "tune.toml")
    assert e["constraints"]["max_overshoot"] == 2.0
    assert e["constraints"]["max_reversals"] == 5


@pytest.mark.slow
def test_tune_plain_output(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    status, out, err = run(capsys, "tune", "--k-range", "1:10", "--T-range", "0:100ms")
    assert status == 0, err
    assert err == ""
    assert "Tuned parameters" in out and "uncorrected" in out
    assert "speed-up:" in out
    assert "0 … 0.1" in out  # the T range, in SI
    assert "T_in = 0 is the ideal PD link, an idealisation" in out
    assert "condition (3)" in out
    status, out, _ = run(capsys, "tune", "--T-in", "0.1 ms", "--quiet")
    assert status == 0 and out == ""


def test_infeasible_bounds_exit_3(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    args = ("tune", "--max-overshoot", "0", "--k-range", "20:27", "--T-range", "0.14:0.15")
    status, out, err = run(capsys, *args, "--json")
    assert status == 3
    d = json.loads(out)
    assert d["feasible"] is False
    assert 20 <= d["link"]["k"] <= 27
    assert err.startswith("ehsd: error: no design within the bounds meets")
    assert err.count("\n") == 1
    status, out, err = run(capsys, *args)
    assert status == 3
    assert "Tuned parameters" in out and "NOT met" in out
    assert err.count("\n") == 1


@pytest.mark.slow
def test_robust_tune(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    d = run_json(capsys, "tune", "tol.toml", "--robust", "32")
    assert d["feasible"] is True
    assert d["metrics"]["overshoot_percent"] == 0
    # what "value" is over: the worst case of 32 drives within the tolerances
    assert d["robust"] == {
        "samples": 32,
        "quantile": 1.0,
        "fraction": 1.0,
        "tolerances": {"T_c": 0.2, "zeta_c": 0.3, "k_eb": 0.1},
        "distribution": "uniform",
    }
    assert run_json(capsys, "tune", "--k-range", "1:6")["robust"] is None
    status, out, err = run(capsys, "tune", "notol.toml", "--robust", "32")
    assert_usage_error(status, out, err, "--robust", "[tolerances]", "notol.toml")
    status, out, err = run(capsys, "tune", "--robust", "32")
    assert_usage_error(status, out, err, "--robust", "[tolerances]")


@pytest.mark.slow
def test_check_robust_json_and_plot(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    d = run_json(capsys, "check-robust", "tol.toml", "--samples", "2000")
    assert d["samples"] == 2000
    assert len(d["percentile_levels"]) == len(d["percentiles"]["settling_time"])
    assert set(d["violations"]) >= {"max_overshoot", "max_reversals", "unstable"}
    # k = 6, T = 0.04 s overshoots on the nominal drive: almost every drive violates
    assert d["violations"]["max_overshoot"] > 0.9
    status, out, err = run(
        capsys, "check-robust", "normal.toml", "--samples", "500", "--plot", "hist.png", "-q"
    )
    assert status == 0, err
    assert out == ""
    assert (files / "hist.png").read_bytes().startswith(PNG_SIGNATURE)
    status, out, err = run(
        capsys, "check-robust", "tol.toml", "--samples", "300", "--k", "3.4", "--T", "26ms"
    )
    assert status == 0, err
    assert "p50" in out and "stable:" in out and "violating:" in out
    assert "real-pd k = 3.4, T = 0.026 s" in out


def test_check_robust_without_tolerances(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    status, out, err = run(capsys, "check-robust", "notol.toml", "--samples", "10")
    assert_usage_error(status, out, err, "check-robust", "[tolerances]")


def test_check_robust_requires_its_config(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    """The paper's drive has no tolerances: CONFIG is required, and the help says so."""
    status, out, err = run(capsys, "check-robust")
    assert_usage_error(status, out, err, "Missing argument 'CONFIG'")
    status, out, _ = run(capsys, "check-robust", "--help")
    assert status == 0
    assert "Usage: ehsd check-robust [OPTIONS] {CONFIG}" in out
    assert "[tolerances] (required" in " ".join(out.split())
    assert "default: the paper" not in out


@pytest.mark.parametrize(
    ("name", "needles"),
    [
        ("wide.toml", ("wide.toml: tolerances.T_c = '±200 %': expected",)),
        ("unknown.toml", ("unknown.toml: tolerances.T_x: unknown key",)),
        ("beta.toml", ("beta.toml: tolerances.distribution = 'beta'", "uniform")),
    ],
)
def test_bad_tolerances(
    capsys: pytest.CaptureFixture[str], files: Path, name: str, needles: tuple[str, ...]
) -> None:
    status, out, err = run(capsys, "check-robust", name, "--samples", "10")
    assert_usage_error(status, out, err, *needles)


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (("--k-range", "5:1"), ("--k-range = '5:1'", "LO < HI")),
        (("--k-range", "a:b"), ("--k-range = 'a:b'",)),
        (("--k-range", "1:2:3"), ("LO:HI",)),
        (("--T-range", "0:2 V"), ("--T-range",)),
        (("--k-range", "-1:5"), ("k must be",)),
        (("--range", "x=1:2"), ("--range x", "has no parameter 'x'")),
        (("--range", "k"), ("NAME=LO:HI",)),
        (("--objective", "settle"), ("did you mean 'settling_time'",)),
        (("--max-overshoot", "-2"), ("--max-overshoot = '-2'",)),
        (("--link", "ideal-pd", "--T-in", "1ms"), ("--T-in",)),
        (("--quantile", "0.5"), ("--robust",)),
        (("--fraction", "0.9"), ("--fraction applies only with --robust",)),
        (("tol.toml", "--robust", "8", "--fraction", "1.5"), ("--fraction = 1.5",)),
        (("badtune.toml",), ("tune.bounds.k = [5, 1]",)),
    ],
)
def test_bad_tune_flags(
    capsys: pytest.CaptureFixture[str], files: Path, args: tuple[str, ...], needles: tuple[str, ...]
) -> None:
    status, out, err = run(capsys, "tune", *args)
    assert_usage_error(status, out, err, *needles)


def test_help_has_examples(capsys: pytest.CaptureFixture[str]) -> None:
    for command in ("tune", "check-robust"):
        status, out, _ = run(capsys, command, "--help")
        assert status == 0
        assert "Examples:" in out and f"ehsd {command}" in out


@pytest.mark.slow
def test_every_link_type_has_default_bounds(
    capsys: pytest.CaptureFixture[str], files: Path
) -> None:
    """Without ranges, the other link types use the bounds of ehsd choose (scaled to the
    drive's stable region; a PID's filter held at T_min/10, a velocity feedback's T_v at
    its default 0)."""
    d = run_json(capsys, "tune", "--link", "lead-lag")
    assert d["feasible"] is True
    assert d["bounds"]["T_2"][0] == pytest.approx(0.117e-3)
    assert d["metrics"]["settling_time"] < 0.04
    v = run_json(capsys, "tune", "--link", "velocity-fb")
    assert set(v["bounds"]) == {"k", "k_v"} and v["link"]["T_v"] == 0.0
    # a given range still wins
    e = run_json(capsys, "tune", "--link", "lead-lag", "--range", "T_2=1ms:20ms")
    assert e["bounds"]["T_2"] == [0.001, 0.02]
