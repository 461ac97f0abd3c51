"""The ``ehsd`` command line (:mod:`ehsd.cli`): outputs, exit codes and error lines.

Most cases call :func:`ehsd.cli.main` in the test process (fast; ``capsys`` sees stdout
and stderr).  A few run ``python -m ehsd`` in a subprocess, the honest check that a user
sees no traceback and gets the documented exit status.

Reference values: the paper's drive with its real PD link k = 6, T = 0.04 s settles
(2 %) in about 0.043 s with Δy_ss = 0.25 m for a 27 V step; without derivative action
(k = 1, T = 0) the response is monotonic and about 7.6 times slower (section 4 of
Sokolov, Krol, Stepanova, "Choice of Correcting Link for Electrohydraulic Servo Drive of
Technological Equipment").  For a PD link the ramp following error is
ε = k_yu·rate/(D_EHSD·k), and in eq. (4) a0 = k, a1 = T + 1/D_EHSD.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import run, run_json, write_files

import ehsd
from ehsd.cli import output as _output
from ehsd.report import files as _io

SRC = Path(__file__).resolve().parents[1] / "src"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

#: Configuration files by name, each with one mistake (or none, for the first three).
FILES = {
    "unstable.toml": '[drive]\npreset = "paper"\nk_eb = "1754 A/V"\n',
    "ramp.toml": '[drive]\npreset = "paper"\n[input]\nramp = "10 V/s"\n',
    "leadlag.toml": '[link]\ntype = "lead-lag"\nk = 2\nT_1 = "50 ms"\nT_2 = "5 ms"\n',
    "bad.toml": "[drive\nk_eb = 1\n",
    "key.toml": '[drive]\npreset = "paper"\nT_cv = "10 ms"\n',
    "missing.toml": "[drive]\nk_eb = 1.754\n",
    "type.toml": '[drive]\npreset = "paper"\nT_cw = "abc"\n',
    "nan.toml": '[drive]\npreset = "paper"\nT_cw = nan\n',
    "negative.toml": '[drive]\npreset = "paper"\nT_cw = "-10 ms"\n',
    "dimension.toml": '[drive]\npreset = "paper"\nk_eb = "1754 mA"\n',
    "linktype.toml": '[link]\ntype = "real-pid"\nk = 6\n',
}


@pytest.fixture
def files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A working directory holding :data:`FILES`."""
    return write_files(tmp_path, monkeypatch, FILES)


def subprocess_run(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """``python -m ehsd *args`` in a fresh interpreter."""
    env = {k: v for k, v in os.environ.items() if k != "EHSD_DEBUG"}
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), *filter(None, [env.get("PYTHONPATH")])])
    return subprocess.run(
        [sys.executable, "-m", "ehsd", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def assert_error_line(status: int, err: str, *parts: str) -> None:
    """Exit 2 and exactly one line ``ehsd: error: ...`` containing ``parts``."""
    assert status == 2, err
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("ehsd: error: "), err
    for part in parts:
        assert part in lines[0]


# --------------------------------------------------------------------------- simulate


@pytest.mark.slow
def test_simulate_json_defaults_in_a_subprocess(tmp_path: Path) -> None:
    proc = subprocess_run(tmp_path, "simulate", "--json")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    q = json.loads(proc.stdout)
    assert q["stable"] is True
    assert q["character"] == "oscillatory"
    assert 0.040 <= q["settling_time"] <= 0.045
    assert q["steady_state"] == pytest.approx(0.25, rel=1e-9)
    assert q["link"] == {"type": "real-pd", "k": 6.0, "T": 0.04, "T_in": 0.0}
    assert q["step"] == 27.0 and q["band"] == 0.02 and q["reversal_tol"] == 1e-6
    assert set(ehsd.METRICS) <= set(q)
    assert len(q["poles"]) == 6 and all(len(p) == 2 for p in q["poles"])
    assert len(q["natural_frequency"]) == len(q["damping"]) == 6
    drive = q["drive"]
    assert drive["k_eb"] == 1.754
    assert drive["D_EHSD"] == pytest.approx(10.6827, rel=1e-4)
    assert drive["k_yu"] == pytest.approx(1 / 108)
    assert drive["T_min"] == pytest.approx(1.17e-3)
    assert "ramp_following_error" not in q


def test_simulate_without_derivative_action_is_monotonic_and_slower(
    capsys: pytest.CaptureFixture[str], files: Path
) -> None:
    slow = run_json(capsys, "simulate", "--k", "1", "--T", "0")
    fast = run_json(capsys, "simulate")
    assert slow["character"] == "monotonic"
    assert slow["velocity_reversals"] == 0
    assert slow["overshoot_percent"] == 0.0
    assert slow["peak_time"] is None  # no overshoot: the peak y_ss is never attained
    assert 6.5 <= slow["settling_time"] / fast["settling_time"] <= 8.5


def test_flags_accept_units(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    q = run_json(capsys, "simulate", "--T", "40 ms", "--step", "27 V", "--band", "5 %")
    assert q["link"]["T"] == 0.04
    assert q["band"] == 0.05


def test_unstable_design_is_a_result(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    q = run_json(capsys, "simulate", "unstable.toml")
    assert q["stable"] is False
    assert q["character"] == "unstable"
    assert len(q["poles"]) == 6
    assert all(isinstance(x, float) for p in q["poles"] for x in p)
    assert any(re > 0 for re, _ in q["poles"])
    for name in ("steady_state", "rise_time", "settling_time", "overshoot_percent", "peak"):
        assert q[name] is None, name
    for name in ("peak_time", "itae", "ise", "undershoot_percent"):
        assert q[name] is None, name
    assert q["velocity_reversals"] is None  # no count for an unstable design (not -1)

    status, out, err = run(capsys, "simulate", "unstable.toml")
    assert status == 0 and err == ""
    assert "unstable" in out
    assert "re [1/s]" in out


@pytest.mark.slow
def test_unstable_design_in_a_subprocess(files: Path) -> None:
    proc = subprocess_run(files, "simulate", "unstable.toml", "--json")
    assert proc.returncode == 0, proc.stderr
    assert "NaN" not in proc.stdout and "Infinity" not in proc.stdout
    q = json.loads(proc.stdout)
    assert q["stable"] is False and q["settling_time"] is None and len(q["poles"]) == 6


def test_ramp_following_error(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    q = run_json(capsys, "simulate", "ramp.toml")
    drive = q["drive"]
    expected = drive["k_yu"] * 10.0 / (drive["D_EHSD"] * 6.0)
    assert q["ramp_following_error"] == pytest.approx(expected, rel=1e-9)
    flagged = run_json(capsys, "simulate", "--ramp", "10 V/s")
    assert flagged["ramp"] == 10.0
    assert flagged["ramp_following_error"] == pytest.approx(expected, rel=1e-9)


def test_simulate_table(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    status, out, err = run(capsys, "simulate")
    assert status == 0 and err == ""
    for text in ("settling time", "overshoot", "oscillatory", "m·s²", "m²·s", "ωn [rad/s]"):
        assert text in out
    status, out, err = run(capsys, "simulate", "--quiet")
    assert (status, out, err) == (0, "", "")


def test_plot_png_and_svg(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    status, out, err = run(capsys, "simulate", "--plot", "step.png", "--quiet")
    assert (status, out, err) == (0, "", "")
    blob = (files / "step.png").read_bytes()
    assert blob.startswith(PNG_SIGNATURE) and len(blob) > 1000
    status, out, err = run(capsys, "simulate", "--plot", "step.svg", "--json")
    assert status == 0
    json.loads(out)  # stdout holds only the JSON; the note went to stderr
    assert "step.svg" in err
    assert b"<svg" in (files / "step.svg").read_bytes()[:2000]
    assert sorted(p.name for p in files.iterdir() if p.name.startswith("step")) == [
        "step.png",
        "step.svg",
    ]


# --------------------------------------------------------------------------- tf


def test_tf_json(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    w = run_json(capsys, "tf")
    assert w["denominator"][-1] == 6.0
    assert w["denominator"][-2] == pytest.approx(0.04 + 1 / w["D_EHSD"], rel=1e-12)
    assert len(w["denominator"]) == 7
    assert w["numerator"] == [0.04, 6.0]
    assert w["k_yu"] == pytest.approx(1 / 108)
    assert w["link"] == {"type": "real-pd", "k": 6.0, "T": 0.04, "T_in": 0.0}


def test_tf_text_and_symbolic(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    status, out, _ = run(capsys, "tf")
    assert status == 0
    assert out.startswith("W(s) = ")
    assert "a0 = 6\n" in out and "b1 = 0.04\n" in out and "D_EHSD = 10.68" in out
    status, out, _ = run(capsys, "tf", "--symbolic")
    assert status == 0
    assert "a1 = T + 1/D_EHSD" in out.splitlines()
    status, out, _ = run(capsys, "tf", "--T-in", "0.1 ms", "--latex")
    assert status == 0
    assert r"\frac" in out and "a_{7}" in out  # with inertia the denominator is 7th order
    status, out, _ = run(capsys, "tf", "leadlag.toml", "--symbolic")
    assert status == 0 and "T_1" in out


# --------------------------------------------------------------------------- sweep


def test_sweep_json(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    r = run_json(capsys, "sweep", "--k", "1:6:3", "--T", "0,0.04")
    assert r["axes"] == {"k": [1.0, 3.5, 6.0], "T": [0.0, 0.04]}
    metrics = r["metrics"]
    assert {"stable", "character", "settling_time"} <= set(metrics)
    for name in ehsd.METRICS:
        assert len(metrics[name]) == 3 and all(len(row) == 2 for row in metrics[name]), name
    assert metrics["character"][0][0] == "monotonic"
    assert metrics["character"][2][1] == "oscillatory"
    assert metrics["stable"] == [[True, True]] * 3


def test_sweep_spec_with_units(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    r = run_json(capsys, "sweep", "--T", "0:40ms:5")
    assert r["axes"]["T"] == pytest.approx([0.0, 0.01, 0.02, 0.03, 0.04])
    assert r["link"] == {"type": "real-pd", "k": 6.0, "T_in": 0.0}


def test_sweep_csv(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    status, out, err = run(capsys, "sweep", "--k", "1:6:3", "--T", "0,0.04", "--csv", "grid.csv")
    assert status == 0 and out == ""
    assert "6 rows" in err
    lines = (files / "grid.csv").read_text(encoding="utf-8").splitlines()
    assert len(lines) == 7
    header = lines[0].split(",")
    assert header[:5] == ["k [-]", "T [s]", "stable", "character", "steady_state [m]"]
    assert "settling_time [s]" in header and "overshoot_percent [%]" in header
    assert len(header) == 2 + len(ehsd.METRICS)
    first = lines[1].split(",")
    assert first[:4] == ["1.0", "0.0", "true", "monotonic"]
    assert all(len(line.split(",")) == len(header) for line in lines[1:])
    assert not [p for p in files.iterdir() if p.name.endswith(".tmp")]


def test_sweep_table(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    status, out, err = run(capsys, "sweep", "--k", "1,6", "--T", "0")
    assert status == 0 and err == ""
    assert "link: real-pd with T_in = 0 s" in out
    assert "settling time [s]" in out and "monotonic" in out


# --------------------------------------------------------------------------- errors

ERRORS = [
    (["simulate", "bad.toml"], ["bad.toml: line 1: invalid TOML"]),
    (["simulate", "key.toml"], ["drive.T_cv: unknown key", "did you mean 'T_cw'"]),
    (["simulate", "missing.toml"], ["drive.T_cw: missing"]),
    (["simulate", "type.toml"], ["drive.T_cw = 'abc'"]),
    (["simulate", "nan.toml"], ["drive.T_cw = nan", "finite"]),
    (["simulate", "negative.toml"], ["drive.T_cw = '-10 ms'", "> 0"]),
    (["simulate", "dimension.toml"], ["drive.k_eb = '1754 mA'", "A/V"]),
    (["simulate", "linktype.toml"], ["link.type = 'real-pid'", "did you mean 'real-pd'"]),
    (["simulate", "nowhere.toml"], ["nowhere.toml: cannot read file"]),
    (["simulate", "--k", "nan"], ["--k = 'nan'", "finite"]),
    (["simulate", "--T", "-1 ms"], ["--T = '-1 ms'", ">= 0"]),
    (["simulate", "--k", "1754 mA"], ["--k = '1754 mA'"]),
    (["simulate", "leadlag.toml", "--T", "1"], ["--T: lead-lag has no parameter 'T'"]),
    (["simulate", "--kk", "3"], ["No such option: --kk", "(did you mean --k?)"]),
    (["simulate", "--t", "3"], ["No such option: --t", "--T"]),
    (["simulate", "--k"], ["--k"]),
    (["simulate", "a.toml", "b.toml"], ["unexpected extra argument"]),
    (["simlate"], ["No such command", "'simulate'"]),
    ([], ["missing command", "simulate, tf, sweep"]),
    (["simulate", "--plot", "step.jpg"], ["--plot step.jpg", "'.jpg'", ".png or .svg"]),
    (["simulate", "--plot", "no/such/dir/step.png"], ["no/such/dir/step.png", "does not exist"]),
    (["tf", "--json", "--symbolic"], ["--json"]),
    (["sweep", "--k", "1:2"], ["--k = '1:2'", "start:stop:num"]),
    (["sweep", "--k", "a,b"], ["--k = 'a'"]),
    (["sweep", "--k", "1:2:0"], ["--k = '1:2:0'"]),
    (["sweep", "--k", "1:2:2.5"], ["--k = '1:2:2.5'"]),
    (["sweep", "--k", "1,,2"], ["--k = '1,,2'", "empty"]),
    (["sweep", "--T", "0,-1"], ["--T = '-1'", ">= 0"]),
    (["sweep", "--T", "0:1m:3"], ["--T = '1m'", "a length"]),
    (["sweep"], ["--k, --T, --T-in"]),
    (["sweep", "leadlag.toml", "--T-in", "0,1"], ["--T-in: lead-lag has no parameter 'T_in'"]),
    (["sweep", "--k", "1,2", "--csv", "no/such/dir/g.csv"], ["--csv no/such/dir/g.csv"]),
    (["sweep", "--k", "1,2", "--csv", "g.csv", "--json"], ["--json and --csv"]),
]


@pytest.mark.parametrize(("args", "parts"), ERRORS, ids=[" ".join(a) or "-" for a, _ in ERRORS])
def test_errors_are_one_line(
    capsys: pytest.CaptureFixture[str], files: Path, args: list[str], parts: list[str]
) -> None:
    status, out, err = run(capsys, *args)
    assert out == ""
    assert_error_line(status, err, *parts)
    assert not (files / "step.jpg").exists()


@pytest.mark.slow
@pytest.mark.parametrize(
    "args",
    [
        ["simulate", "bad.toml"],
        ["simulate", "nowhere.toml"],
        ["simulate", "--kk", "3"],
        ["sweep", "--k", "1:2"],
    ],
)
def test_errors_in_a_subprocess(files: Path, args: list[str]) -> None:
    proc = subprocess_run(files, *args)
    assert proc.stdout == ""
    assert_error_line(proc.returncode, proc.stderr)


def test_internal_error(
    capsys: pytest.CaptureFixture[str], files: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("boom")

    monkeypatch.setattr(ehsd, "step_quality", broken)
    status, out, err = run(capsys, "simulate")
    assert status == 1
    assert err == "ehsd: internal error: RuntimeError: boom\n"
    monkeypatch.setenv("EHSD_DEBUG", "1")
    status, out, err = run(capsys, "simulate")
    assert status == 1 and out == ""
    assert "Traceback" in err and err.endswith("ehsd: internal error: RuntimeError: boom\n")


# --------------------------------------------------------------------------- help, version


@pytest.mark.parametrize("command", [[], ["simulate"], ["tf"], ["sweep"]])
def test_help(capsys: pytest.CaptureFixture[str], command: list[str]) -> None:
    status, out, err = run(capsys, *command, "--help")
    assert status == 0 and err == ""
    assert "Examples:" in out
    assert "ehsd " + (command[0] if command else "simulate") in out


def test_version_in_a_subprocess(tmp_path: Path) -> None:
    proc = subprocess_run(tmp_path, "--version")
    assert proc.returncode == 0
    assert proc.stdout == f"ehsd {ehsd.__version__}\n"


# --------------------------------------------------------------------------- atomic output


def test_failed_write_leaves_the_old_file(
    capsys: pytest.CaptureFixture[str], files: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = files / "grid.csv"
    target.write_text("old content\n", encoding="utf-8")
    real_write = os.write

    def write_half_then_fail(fd: int, data: bytes | memoryview) -> int:
        real_write(fd, bytes(data[: len(data) // 2]))
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(_io.os, "write", write_half_then_fail)
    status, out, err = run(capsys, "sweep", "--k", "1,6", "--csv", "grid.csv")
    assert out == ""
    assert_error_line(status, err, "--csv grid.csv: cannot write file (No space left on device)")
    assert target.read_text(encoding="utf-8") == "old content\n"
    assert sorted(p.name for p in files.iterdir() if "grid" in p.name) == ["grid.csv"]


def test_failed_replace_leaves_the_old_plot(files: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = files / "step.png"
    target.write_bytes(b"old")

    def refuse(src: str, dst: object) -> None:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(_io.os, "replace", refuse)
    with pytest.raises(ehsd.EhsdError, match="Permission denied"):
        _io.atomic_write(target, PNG_SIGNATURE + b"new")
    assert target.read_bytes() == b"old"
    assert [p.name for p in files.iterdir() if "step" in p.name] == ["step.png"]


def test_atomic_write_keeps_permissions(files: Path) -> None:
    target = files / "out.txt"
    target.write_text("a", encoding="utf-8")
    target.chmod(0o640)
    _io.atomic_write(target, "b")
    assert target.read_text(encoding="utf-8") == "b"
    assert target.stat().st_mode & 0o777 == 0o640


def test_json_ready() -> None:
    value = {"a": [float("nan"), float("inf"), -0.0, 1], "b": (True, "x", None)}
    assert _output.json_ready(value) == {"a": [None, None, 0.0, 1], "b": [True, "x", None]}


# --------------------------------------------------------------------------- study, sweep --plot


@pytest.mark.slow
def test_sweep_plot_draws_the_map(capsys: pytest.CaptureFixture[str], files: Path) -> None:
    status, out, err = run(capsys, "sweep", "--k", "1:6:8", "--T", "0:0.2:8", "--plot", "map.svg")
    assert status == 0 and "wrote map.svg" in err
    # the map shows the grid: the terminal gets a summary, not the 64 rows
    assert "settling time [s]" not in out and len(out.splitlines()) == 2
    assert out.splitlines()[1].startswith("64 designs (k 1..6, T 0..0.2 s): ")
    assert "unstable" in out and "--csv FILE or --json" in out
    svg = (files / "map.svg").read_text(encoding="utf-8")
    assert "<svg" in svg[:1000] and "<image" in svg  # regions as a raster image
    assert "stability limit T*(k)" in svg  # the refined boundary is in the legend
    status, out, err = run(
        capsys, "sweep", "--k", "1,6", "--T-in", "0:1ms:3", "--plot", "m.png", "--quiet"
    )
    assert (status, out, err) == (0, "", "")
    assert (files / "m.png").read_bytes().startswith(PNG_SIGNATURE)
    # --json (or --csv) still asks for every row
    status, out, err = run(
        capsys, "sweep", "--k", "1,6", "--T", "0,0.04", "--plot", "m.png", "--json"
    )
    assert status == 0
    characters = json.loads(out)["metrics"]["character"]
    assert characters == [["monotonic", "oscillatory"], ["oscillatory", "oscillatory"]]


STUDY_ERRORS = [
    (["sweep", "--k", "1:6:3", "--plot", "m.png"], ["--plot", "two swept parameters", "--k"]),
    (
        ["sweep", "--k", "1:6:3", "--T", "0", "--plot", "m.png"],
        ["--plot: --T = '0'", "2 increasing"],
    ),
    (["sweep", "--k", "1:6:3", "--T", "0,1", "--plot", "m.jpg"], ["--plot m.jpg", "'.jpg'"]),
    (["study", "--k", "nan"], ["--k = 'nan'"]),
    (["study", "-o", "no/such/dir"], ["-o no/such/dir", "does not exist"]),
    (["study", "bad.toml"], ["bad.toml: line 1: invalid TOML"]),
    (["study", "--jsn"], ["No such option: --jsn", "--json"]),
]


@pytest.mark.parametrize(
    ("args", "parts"), STUDY_ERRORS, ids=[" ".join(a) for a, _ in STUDY_ERRORS]
)
def test_study_and_plot_errors_are_one_line(
    capsys: pytest.CaptureFixture[str], files: Path, args: list[str], parts: list[str]
) -> None:
    status, out, err = run(capsys, *args)
    assert out == ""
    assert_error_line(status, err, *parts)
    assert not [p for p in files.iterdir() if p.name.startswith(("m.", "ehsd-study"))]


def test_study_help(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run(capsys, "study", "--help")
    assert status == 0 and err == ""
    assert "Examples:" in out and "ehsd study" in out
    for option in ("--output", "-o", "--force", "--json", "--quiet"):
        assert option in out
    status, out, _ = run(capsys, "--help")
    assert "ehsd study" in out and "study" in out
