"""``ehsd identify`` and ``ehsd.identify``: the shipped example identified, its model
predicting a second, different experiment, the configuration it writes read by the other
commands with the intervals as tolerances, and every bad input one line with exit 2.

The example logs (``examples/identify/make_logs.py``) are steps of the nonlinear physical
drive with softer oil, a slower valve and a heavier load than the nominal drive of
``rig.toml``: the references are that nominal drive and the linearisation of the true
one (:func:`ehsd.model.derivation.derive`), computed independently of the fit.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_usage_error, run, run_json

import ehsd
from ehsd.identification.linear import compare
from ehsd.identification.logs import read_log
from ehsd.model.derivation import derive

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "identify"
STEPS, DOWN, RIG = (str(EXAMPLE / n) for n in ("steps.csv", "step-down.csv", "rig.toml"))


def _true_linearisation() -> ehsd.DriveParameters:
    sys.path.insert(0, str(EXAMPLE))
    try:
        from make_logs import true_drive
    finally:
        sys.path.remove(str(EXAMPLE))
    return derive(true_drive()).drive


@pytest.fixture(scope="module")
def result() -> ehsd.Identification:
    return ehsd.identify([STEPS], RIG, validate=[DOWN])


def test_the_model_from_one_step_predicts_the_other_step(result: ehsd.Identification) -> None:
    """Held out, the −0.4 V step from another position: the identified model's fit is
    above 99.5 % and better than the nominal drive's and than the linearisation of the
    true drive at rest (the steps see the valve's flow away from its null)."""
    link = ehsd.load_config(RIG).link
    down = read_log(DOWN)
    held = result.experiments[-1]
    assert held.held_out and held.path == DOWN
    nominal, _ = compare(ehsd.load_config(RIG).drive, link, down)
    linearised, _ = compare(_true_linearisation(), link, down)
    assert held.fit_percent > 99.5
    assert held.fit_percent > max(nominal, linearised), (held.fit_percent, nominal, linearised)
    assert "independent of u" in result.experiments[0].verdict
    assert "explains the data" in result.verdict


def test_the_estimates_move_the_way_the_rig_differs(result: ehsd.Identification) -> None:
    """Softer oil and a heavier load lengthen T_c by √(1.3/0.7) (its interval holds the
    true linearisation's value); the gains k_Qi and k_fb stay within 1 % of theirs."""
    true = _true_linearisation()
    values = dict(zip(result.names, result.values, strict=True))
    i = result.names.index("T_c")
    assert result.low[i] <= float(true.T_c) <= result.high[i]
    assert abs(values["k_fb"] / float(true.k_fb) - 1) < 0.01
    assert abs(values["k_Qi"] / float(true.k_Qi) - 1) < 0.01
    assert result.unidentifiable == () and result.agreeing >= 1


def test_the_written_configuration_is_read_by_every_command_with_its_tolerances(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, result: ehsd.Identification
) -> None:
    out = tmp_path / "identified.toml"
    status, _, err = run(capsys, "identify", STEPS, "-c", RIG, "-o", str(out), "-q")
    assert status == 0 and err == "", err
    cfg = ehsd.load_config(out)
    for name, value in zip(result.names, result.values, strict=True):
        assert float(getattr(cfg.drive, name)) == float(value)  # every digit kept
    assert cfg.link.describe() == ehsd.load_config(RIG).link.describe()
    assert f"ehsd {ehsd.__version__} (ehsd identify)" in out.read_text()
    tol = ehsd.tolerances(cfg)
    assert tol is not None and tol.distribution == "normal"
    for name, width in result.tolerances().items():
        assert tol.relative[name] == pytest.approx(width, rel=1e-3)  # written to 4 digits
    assert tol.relative["T_c"] == pytest.approx(
        3 * result.relative_error[result.names.index("T_c")], rel=1e-3
    )
    doc = run_json(capsys, "check-robust", str(out), "--samples", "64")
    assert doc["samples"] == 64


def test_json_is_the_api_s_record(
    capsys: pytest.CaptureFixture[str], result: ehsd.Identification
) -> None:
    doc = run_json(capsys, "identify", STEPS, "-c", RIG, "--validate", DOWN)
    assert list(doc["parameters"]) == list(result.names)
    for name, value in zip(result.names, result.values, strict=True):
        assert doc["parameters"][name]["value"] == pytest.approx(float(value), rel=1e-9)
    assert doc["experiments"][1]["held_out"] is True
    assert np.asarray(doc["correlation"]).shape == (7, 7)


def test_the_text_report(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(
        capsys, "identify", STEPS, "-c", RIG, "--free", "T_c,zeta_c", "--fix", "k_fb=108"
    )
    assert status == 0
    assert "2 free" in out and "held: k_eb = 1.754 A/V" in out and "k_fb = 108 V/m" in out
    assert "95 % interval" in out and "verdict:" in out


def _write(tmp: Path, name: str, text: str) -> str:
    path = tmp / name
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--free", "T_x"], ["--free T_x", "k_eb"]),
        (["--fix", "F"], ["--fix 'F'", "NAME=VALUE"]),
        (["--fix", "F=3 s"], ["F", "3 s"]),
        (["--free", "F", "--fix", "F=0.01"], ["free", "F", "not also fixed"]),
        (["--starts", "0"], ["--starts"]),
    ],
)
def test_bad_flags_are_one_line(
    capsys: pytest.CaptureFixture[str], args: list[str], needles: list[str]
) -> None:
    assert_usage_error(*run(capsys, "identify", STEPS, "-c", RIG, *args), *needles)


def test_bad_files_are_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """Unsorted stamps (the file and the line), a missing file, a frequency response mixed
    with logs, and a response given to --validate."""
    bad = _write(tmp_path, "bad.csv", "t [s],u [V],y [mm]\n" + "".join(
        f"{t},0,0\n" for t in [0.0, 0.001, 0.003, 0.002] + [0.001 * k for k in range(4, 40)]
    ))  # fmt: skip
    rows = "".join(f"{f},{-0.1 * f},{-2 * f}\n" for f in range(1, 31))
    frf = _write(tmp_path, "bode.csv", "f [Hz],mag [dB],phase [deg]\n" + rows)
    cases = [
        ([bad], [bad, "line 5"]),
        ([str(tmp_path / "none.csv")], ["none.csv", "cannot be read"]),
        ([STEPS, frf], ["one frequency response alone"]),
        ([STEPS, "--validate", frf], ["validate", "time-domain logs"]),
    ]
    for args, needles in cases:
        assert_usage_error(*run(capsys, "identify", *args), *needles)


def test_the_api_takes_logs_in_memory_and_one_path(result: ehsd.Identification) -> None:
    again = ehsd.identify([read_log(STEPS)], RIG)
    assert np.array_equal(again.values, result.values)
    single = ehsd.identify(STEPS, RIG)
    assert np.array_equal(single.values, result.values)
    assert json.dumps(single.to_dict())  # plain values


def test_samples_at_the_current_limit_are_left_out_and_counted(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """With the valve's limit at 250 mA the step's 39 samples above 247.5 mA (|i| ≥ 99 %
    of it, counted here from the log itself) are left out, with a warning; at 10 mA more
    than a fifth of the log sits at it, and the log is refused in one line."""
    current = read_log(STEPS).columns["i"]
    expected = int(np.sum(np.abs(current) >= 0.99 * 0.25))
    status, out, _ = run(capsys, "identify", STEPS, "-c", RIG, "--current-limit", "250 mA")
    assert status == 0
    assert f"warning: {STEPS}: {expected} samples at the current limit 0.25 A" in out
    result = ehsd.identify(STEPS, RIG, current_limit=0.25)
    assert sum(e.samples for e in result.experiments) == len(current)
    assert result.warnings and str(expected) in result.warnings[0]
    assert_usage_error(
        *run(capsys, "identify", STEPS, "-c", RIG, "--current-limit", "10 mA"),
        STEPS, "column 'i'", "% of the samples are at the current limit 0.01 A",
    )  # fmt: skip


def test_the_report_is_what_a_test_engineer_files(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """The report's files, its page self-contained (no script, nothing fetched), one
    comparison and one residual figure per log, the data as written: the residual is the
    measured position minus the model's, the model's fit % the table's."""
    import csv

    target = tmp_path / "report"
    status, _, err = run(
        capsys, "identify", STEPS, "-c", RIG, "--validate", DOWN, "--report", str(target), "-q"
    )
    assert status == 0 and err == ""
    names = {p.relative_to(target).as_posix() for p in target.rglob("*") if p.is_file()}
    figures = {f"figures/{n}-{kind}.{ext}" for n in ("1-steps", "2-step-down")
               for kind in ("compare", "resid") for ext in ("png", "svg")}  # fmt: skip
    assert figures | {"report.html", "identification.json", "identified.toml",
                      "data/1-steps.csv", "data/2-step-down.csv"} <= names  # fmt: skip
    page = (target / "report.html").read_text()
    assert "<script" not in page and "http" not in page.replace("http://www.w3.org", "")
    assert page.count("<figure") == 4 and "held out" in page
    with open(target / "data" / "2-step-down.csv") as handle:
        rows = list(csv.DictReader(handle))
    y = np.array([float(r["y_m"]) for r in rows])
    model = np.array([float(r["y_model_m"]) for r in rows])
    residual = np.array([float(r["residual_m"]) for r in rows])
    assert np.allclose(residual, y - model, atol=1e-12)
    fit = 100 * (1 - np.linalg.norm(y - model) / np.linalg.norm(y - y.mean()))
    doc = json.loads((target / "identification.json").read_text())
    assert fit == pytest.approx(doc["experiments"][1]["fit_percent"], abs=1e-6)
    assert_usage_error(
        *run(capsys, "identify", STEPS, "-c", RIG, "--report", str(tmp_path)), str(tmp_path)
    )  # a directory ehsd did not write is not replaced without --force


def test_the_delay_is_estimated(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """The rig's step with its command written 4 samples early: ``--delay auto`` finds the
    4 samples (the residual is smallest there, the profile says so), and the estimates
    are those of the log as it was."""
    from test_identify_linear import _early

    path = tmp_path / "late.csv"
    log = _early(read_log(STEPS), 4)
    rows = "".join(f"{t},{u},{y}\n" for t, u, y in zip(log.t, log.u, log.y, strict=True))
    path.write_text("t [s],u [V],y [m]\n" + rows)
    late = ehsd.identify(str(path), RIG, delay="auto")
    assert late.delay == 4
    sigma = dict(late.delay_profile)
    assert sigma[4] < min(sigma[3], sigma[5])
    on_time = ehsd.identify(STEPS, RIG)
    assert np.allclose(late.values, on_time.values, rtol=1e-4)
    status, out, _ = run(capsys, "identify", str(path), "-c", RIG, "--delay", "auto")
    assert status == 0 and "delay of the command: 4 samples (4 ms), estimated" in out
    assert_usage_error(*run(capsys, "identify", str(path), "--delay", "x"), "--delay 'x'")
