"""``ehsd choose`` and the new ``ehsd tune`` flags (:mod:`ehsd.cli`): the criterion, the
margin constraints and the Pareto front; files, exit codes, one-line errors.

Reference: on the paper's drive (Sokolov, Krol, Stepanova, section 4) the fastest real PD
link without overshoot or reversal has a phase margin of 80.3° and a gain margin of
9.0 dB; asking for 85° costs speed.  Each percent of allowed overshoot buys speed up to
the width of the settling band (2 %).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import pytest
from conftest import assert_usage_error, run, run_json, write_files

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

FILES = {
    "crit.toml": "[criterion]\novershoot = 0.5\nreversals = 0.05\nitae = 0.5\n"
    '[tune]\nobjective = "criterion"\nmax_overshoot = "5 %"\nmax_reversals = 3\n',
    "margins.toml": '[tune]\nmin_phase_margin = "85 deg"\n',
    "badcrit.toml": "[criterion]\novershot = 0.5\n",
    "negcrit.toml": "[criterion]\nitae = -1\n",
    "badmargin.toml": '[tune]\nmin_gain_margin = "6 deg"\n',
    "tol.toml": '[tolerances]\nT_c = "±20 %"\nzeta_c = "±30 %"\nk_Qi = "±10 %"\n',
}


@pytest.fixture
def files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    return write_files(tmp_path, monkeypatch, FILES)


@pytest.mark.slow
def test_tune_margin_constraints(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    d = run_json(capsys, "tune", "--min-phase-margin", "85°")
    assert d["feasible"] is True
    assert d["constraints"]["min_phase_margin"] == 85.0
    assert d["constraints"]["min_gain_margin"] is None
    assert d["constraints"]["active"]["min_phase_margin"] is True
    assert d["margins"]["phase_margin_deg"] >= 85.0 - 1e-6
    e = run_json(capsys, "tune", "margins.toml")
    assert e["link"] == d["link"]
    status, out, err = run(capsys, "tune", "--min-gain-margin", "12 dB")
    assert status == 0, err
    assert "gain margin ≥ 12 dB (active)" in out
    assert "margins: phase" in out


@pytest.mark.slow
def test_tune_criterion_from_config(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    d = run_json(capsys, "tune", "crit.toml")
    assert d["objective"] == "criterion"
    assert d["criterion"]["weights"]["overshoot"] == 0.5
    assert d["criterion"]["formula"].startswith("J = 1·ts/ts0 + 0.5·overshoot/%")
    assert d["feasible"] is True
    assert d["metrics"]["overshoot_percent"] <= 5
    assert d["idealised"] is True
    status, out, err = run(capsys, "tune", "crit.toml")
    assert status == 0, err
    assert "complex quality criterion" in out and "criterion: J = " in out


@pytest.mark.slow
def test_tune_pareto_writes_the_front(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    d = run_json(capsys, "tune", "--pareto", "--levels", "0,1,2%", "-o", "front")
    assert [p["max_overshoot"] for p in d["points"]] == [0.0, 1.0, 2.0]
    times = [p["settling_time"] for p in d["points"]]
    assert times == sorted(times, reverse=True)
    out_dir = files / "front"
    assert sorted(p.name for p in out_dir.iterdir()) == [
        ".ehsd-output",
        "cloud.csv",
        "pareto.csv",
        "pareto.json",
        "pareto.png",
        "pareto.svg",
    ]
    assert (out_dir / "pareto.png").read_bytes().startswith(PNG_SIGNATURE)
    rows = list(csv.DictReader(io.StringIO((out_dir / "pareto.csv").read_text())))
    assert [float(r["settling_time [s]"]) for r in rows] == pytest.approx(times, rel=1e-15)
    assert json.loads((out_dir / "pareto.json").read_text())["points"][0]["feasible"] is True
    # its own earlier result (the marker file) is replaced without --force
    status, out, err = run(capsys, "tune", "--pareto", "--levels", "0,3", "-o", "front")
    assert status == 0, err
    assert "Fastest design at each allowed overshoot" in out and "wrote front" in out


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (("--min-phase-margin", "45 dB"), ("--min-phase-margin = '45 dB'", "deg")),
        (("--min-phase-margin", "200"), ("--min-phase-margin = '200'", "[0, 180)")),
        (("--min-gain-margin", "-3"), ("--min-gain-margin = '-3'",)),
        (("--levels", "0,1"), ("--levels applies only with --pareto",)),
        (("-o", "x"), ("--output applies only with --pareto",)),
        (("--pareto", "--levels", "2,1"), ("--levels = '2,1'", "increasing")),
        (("--pareto", "--levels", "0,,1"), ("--levels = '0,,1'",)),
        (("--pareto", "--levels", "a"), ("--levels = 'a'",)),
        (("--pareto", "--objective", "itae"), ("the Pareto front is of the settling time",)),
        (("tol.toml", "--pareto", "--robust", "8"), ("--pareto and --robust",)),
        (("badcrit.toml",), ("badcrit.toml: criterion.overshot: unknown key", "overshoot")),
        (("negcrit.toml",), ("negcrit.toml: criterion.itae = -1: expected",)),
        (("badmargin.toml",), ("badmargin.toml: tune.min_gain_margin = '6 deg'", "dB")),
    ],
)
def test_bad_new_tune_flags(
    capsys: pytest.CaptureFixture[str], files: Path, args: tuple[str, ...], needles: tuple[str, ...]
) -> None:
    status, out, err = run(capsys, "tune", *args)
    assert_usage_error(status, out, err, *needles)


@pytest.fixture(scope="module")
def choice_dir(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    """``ehsd choose`` on three kinds with robust columns (shared: it tunes each kind)."""
    import contextlib
    import os

    from ehsd.cli import main

    where = tmp_path_factory.mktemp("choose")
    (where / "tol.toml").write_text(FILES["tol.toml"], encoding="utf-8")
    old = os.getcwd()
    os.chdir(where)
    try:
        buffer = io.StringIO()
        with contextlib.redirect_stdout(buffer):
            args = ["choose", "tol.toml", "--kinds", "none,real-pd,velocity-fb"]
            assert main([*args, "--samples", "64", "-o", "out", "--json"]) == 0
    finally:
        os.chdir(old)
    return where / "out", json.loads(buffer.getvalue())


@pytest.mark.slow
def test_choose_json_and_files(choice_dir: tuple[Path, dict[str, Any]]) -> None:
    out_dir, d = choice_dir
    kinds = [r["kind"] for r in d["ranking"]]
    assert sorted(kinds) == ["none", "real-pd", "velocity-fb"]
    assert kinds[0] == "real-pd"
    assert d["recommendation"].startswith("Recommended: real-pd")
    assert d["robust_samples"] == 64 and d["robust_tuned"] is False
    for row in d["ranking"]:
        for key in (
            "objective",
            "metrics",
            "ramp_following_error",
            "phase_margin_deg",
            "gain_margin_db",
            "robust_worst",
            "robust_violation",
        ):
            assert key in row
        assert 0.0 <= row["robust_violation"] <= 1.0
    real = d["ranking"][0]
    assert real["link"]["T_in"] == pytest.approx(0.117e-3, rel=1e-9)  # T_min/10
    assert real["idealised"] is False
    assert sorted(p.name for p in out_dir.iterdir()) == [
        ".ehsd-output",
        "choice.json",
        "ranking.csv",
        "report.html",
        "transients.csv",
        "transients.png",
        "transients.svg",
    ]
    page = (out_dir / "report.html").read_text()
    assert "Choice of the correcting link" in page and "data:image/png;base64," in page
    assert d["recommendation"].split(".")[0] in page
    rows = list(csv.DictReader(io.StringIO((out_dir / "ranking.csv").read_text())))
    assert [r["kind"] for r in rows] == kinds
    trans = (out_dir / "transients.csv").read_text().splitlines()
    assert trans[0] == "t [s]," + ",".join(f"{k} y/y_ss" for k in kinds)
    assert json.loads((out_dir / "choice.json").read_text())["ranking"] == d["ranking"]


@pytest.mark.slow
def test_choose_plain_output(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    status, out, err = run(capsys, "choose", "--kinds", "none,ideal-pd", "-o", "c")
    assert status == 0, err
    assert "Ranking of the corrections" in out
    assert "Recommended: ideal-pd" in out
    assert "(ideal)" in out and "an idealisation" in out
    assert "wrote c/report.html" in out
    status, out, err = run(capsys, "choose", "--kinds", "none", "-o", "c", "--force", "-q")
    assert (status, out, err) == (0, "", "")


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (("--kinds", "real-pd,lead"), ("--kinds = 'lead'", "lead-lag")),
        (("--kinds", "none,none"), ("named twice",)),
        (("--kinds", ""), ("--kinds = ''",)),
        (("--samples", "10"), ("--samples", "[tolerances]")),
        (("--robust",), ("--robust", "[tolerances]")),
        (("--ramp", "0"), ("--ramp = '0'",)),
        (("--ramp", "1 m"), ("--ramp = '1 m'", "V/s")),
        (("--ramp-rate", "0"), ("--ramp = '0'",)),  # the old name, hidden
        (("--ramp-rate", "1", "--ramp", "1"), ("--ramp-rate", "old name of --ramp")),
        (("--T-in", "-1 ms"), ("--T-in = '-1 ms'",)),
        (("--objective", "speed"), ("--objective = 'speed'",)),
    ],
)
def test_bad_choose_flags(
    capsys: pytest.CaptureFixture[str], files: Path, args: tuple[str, ...], needles: tuple[str, ...]
) -> None:
    status, out, err = run(capsys, "choose", *args, "-o", "never")
    assert_usage_error(status, out, err, *needles)
    assert not (files / "never").exists()


def test_choose_help_has_examples(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(capsys, "choose", "--help")
    assert status == 0
    assert "Examples:" in out and "ehsd choose" in out


def test_check_robust_margin_constraints(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    args = ("check-robust", "tol.toml", "--samples", "200", "--k", "5.3", "--T", "49.8 ms")
    d = run_json(capsys, *args, "--min-phase-margin", "80", "--min-gain-margin", "6 dB")
    assert 0 < d["violations"]["min_phase_margin"] < 1
    assert "min_gain_margin" in d["violations"]
    assert "phase_margin_deg" in d["percentiles"]
    status, out, err = run(capsys, *args, "--min-phase-margin", "80")
    assert status == 0, err
    assert "phase margin < 80°:" in out and "phase margin  " in out
    status, out, err = run(capsys, *args, "--min-gain-margin", "6 deg")
    assert_usage_error(status, out, err, "--min-gain-margin = '6 deg'")


@pytest.mark.slow
def test_choose_infeasible_exit_3(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    """The uncorrected drive has a phase margin of 82.4°: asking for 85° of it alone, the
    ranking is written, the message names the constraints, the exit status is 3."""
    args = ("choose", "--kinds", "none", "--min-phase-margin", "85", "-o", "c")
    status, out, err = run(capsys, *args, "--json")
    assert status == 3
    d = json.loads(out)
    assert not any(r["feasible"] for r in d["ranking"])
    assert d["recommendation"].startswith("No kind of correction meets")
    assert err.startswith("ehsd: error: no kind of correction meets") and err.count("\n") == 1
    assert "phase margin ≥ 85°" in err
    assert (files / "c" / "report.html").is_file()


@pytest.mark.slow
def test_review_fixes_on_the_command_line(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    # a negative inertia names the flag, not the k bounds
    status, out, err = run(capsys, "tune", "--T-in", "-1 ms")
    assert_usage_error(status, out, err, "--T-in = '-1 ms': expected a time >= 0")
    # the overshoot is the Pareto front's axis
    status, out, err = run(capsys, "tune", "--pareto", "--max-overshoot", "5", "-o", "p")
    assert_usage_error(status, out, err, "--max-overshoot = '5'", "--levels")
    # typer's range errors carry the value
    status, out, err = run(capsys, "check-robust", "tol.toml", "--samples", "0")
    assert_usage_error(status, out, err, "--samples = '0': expected a value greater than")
    # no level feasible: the front is written, exit 3
    status, out, err = run(
        capsys, "tune", "--pareto", "--levels", "0,1", "--min-gain-margin", "60", "-o", "p"
    )
    assert status == 3
    assert "infeasible" in out
    assert err.startswith("ehsd: error: no design within the bounds meets the constraints")
    assert (files / "p" / "pareto.csv").is_file()
    # choose takes the real PD's inertia from [tune] T_in
    (files / "tin.toml").write_text('[tune]\nT_in = "1 ms"\n', encoding="utf-8")
    d = run_json(capsys, "choose", "tin.toml", "--kinds", "real-pd", "-o", "c")
    assert d["ranking"][0]["link"]["T_in"] == pytest.approx(1e-3)
    # -o through a symbolic link replaces the directory it names and keeps the link
    (files / "real").mkdir()
    (files / "link").symlink_to(files / "real")
    status, out, err = run(capsys, "choose", "--kinds", "none", "-o", "link", "--force", "-q")
    assert (status, out, err) == (0, "", "")
    assert (files / "link").is_symlink() and (files / "real" / "report.html").is_file()
    assert sorted(p.name for p in files.iterdir() if ".tmp-" in p.name) == []


def test_an_unwritable_output_parent_is_a_clean_error(
    capsys: pytest.CaptureFixture[str], files: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import tempfile

    def refuse(*args: Any, **kwargs: Any) -> str:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkdtemp", refuse)
    status, out, err = run(capsys, "choose", "--kinds", "none", "-o", "c")
    assert_usage_error(status, out, err, "-o c: cannot write in '.' (Permission denied)")


@pytest.mark.slow
def test_choose_table_fits_a_narrow_terminal(
    capsys: pytest.CaptureFixture[str], files: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """On an 80-column terminal the ranking keeps to 80 columns: no header or value is
    cut, and the parameters move below the table when their column does not fit."""
    import re
    import sys

    monkeypatch.setenv("COLUMNS", "80")
    monkeypatch.setattr(sys.stdout, "isatty", lambda: True)
    args = ("choose", "--kinds", "none,lead-lag,real-pd", "-o", "c", "--force")
    status, out, err = run(capsys, *args)
    assert status == 0, err
    lines = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", out).splitlines()
    assert max(len(line) for line in lines) <= 80, "\n".join(lines)
    assert "…" not in out
    assert "settling" in out and "overshoot" in out and "GM" in out
    assert any(line.startswith("2 lead-lag: k = ") for line in lines) or any(
        line.startswith("1 lead-lag: k = ") for line in lines
    )
    # a wide terminal keeps the parameters in the table
    monkeypatch.setenv("COLUMNS", "200")
    status, out, err = run(capsys, *args)
    assert status == 0, err
    assert "parameters" in out and not re.search(r"^\d lead-lag: ", out, re.M)


@pytest.mark.slow
def test_choose_ramp_from_the_flag_the_config_or_the_old_name(
    capsys: pytest.CaptureFixture[str], files: Path
) -> None:
    """``--ramp`` is the name of ``simulate``; ``[input] ramp`` is its default, then
    1 V/s; ``--ramp-rate`` still works, with a note."""
    args = ("--kinds", "none", "-o", "c", "--force")
    assert run_json(capsys, "choose", *args)["ramp_rate"] == 1.0
    assert run_json(capsys, "choose", *args, "--ramp", "2 V/s")["ramp_rate"] == 2.0
    (files / "ramp.toml").write_text('[input]\nramp = "3 V/s"\n', encoding="utf-8")
    assert run_json(capsys, "choose", "ramp.toml", *args)["ramp_rate"] == 3.0
    status, out, err = run(capsys, "choose", *args, "--ramp-rate", "4", "--json")
    assert status == 0 and json.loads(out)["ramp_rate"] == 4.0
    assert err == "ehsd: --ramp-rate is deprecated; it is now --ramp, as in 'ehsd simulate'\n"
    status, out, _ = run(capsys, "choose", "--help")
    assert "--ramp RATE" in out and "--ramp-rate" not in out
