"""Inputs that cannot break ehsd (issue 9, section 2): physical ranges of every parameter,
config files that are too big, too deep or no files at all, error lines of bounded length,
bounded memory, and output directories that survive killed runs.

The property test draws drives and links across the whole declared ranges (log-uniform,
and the ends of each range) and requires every computation to finish without a warning
or a floating-point error: the ranges are chosen so that nothing inside them overflows.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from conftest import run
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ehsd
from ehsd.config.document import MAX_CONFIG_BYTES, load_config
from ehsd.config.requests import check_samples, check_sweep_size
from ehsd.errors import MAX_SHOWN, ConfigError, OutputError, ParameterError
from ehsd.model.links import DriveScale
from ehsd.model.physical import derive as ehsd_derive
from ehsd.model.records import BatchRecord, Parameter
from ehsd.report import files as _files

SRC = Path(__file__).resolve().parents[1] / "src"
EXAMPLE = str(Path(__file__).resolve().parents[1] / "examples" / "drive.toml")


# --------------------------------------------------------------------------- ranges


def test_every_parameter_declares_a_physical_range() -> None:
    records: list[type[BatchRecord]] = [ehsd.DriveParameters, *ehsd.LINK_TYPES.values()]
    for record in records:
        for name, spec in record.PARAMETERS.items():
            assert spec.has_range, f"{record.__name__}.{name}"
            assert 0 < spec.low < spec.high < math.inf, f"{record.__name__}.{name}"
            # wide enough for real drives, far from float64's ends; a leakage coefficient
            # in SI, m³/(s·Pa), is ~1e-10 on a real cylinder (the paper's K_ce: 1.6e-10)
            low = 1e-16 if spec.unit == "m^3/(s*Pa)" else 1e-12
            assert spec.low >= low and spec.high <= 1e12, f"{record.__name__}.{name}"


def test_the_paper_drive_and_the_tuning_defaults_lie_inside_the_ranges() -> None:
    paper = ehsd.preset("paper")
    for name, spec in ehsd.DriveParameters.PARAMETERS.items():
        assert spec.low <= getattr(paper, name) <= spec.high
    # condition (3)'s inertia T_min/10 of the fastest allowed drive is still a valid T_in
    fastest = min(ehsd.DriveParameters.PARAMETERS[n].low for n in ("T_cw", "T_2a", "T_1a", "T_c"))
    assert ehsd.RealPD.PARAMETERS["T_in"].low <= fastest / 10


@pytest.mark.parametrize(
    ("section", "line", "needle"),
    [
        ("drive", "F = 1e-308", "drive.F = 1e-308: expected a value from 1e-06 to 10 m^2"),
        (
            "drive",
            "k_eb = 1.7976931348623157e308",
            "drive.k_eb = 1.7976931348623157e+308: expected a value from 1e-06 to 10000 A/V",
        ),
        ("drive", "T_a = 5e-324", "drive.T_a: unknown key"),
        ("drive", "T_cw = 5e-324", "drive.T_cw = 5e-324: expected a value from 1e-05 to 100 s"),
        ("drive", 'T_c = "0.5 us"', "drive.T_c = '0.5 us': expected a value from 1e-05"),
        ("drive", "zeta_c = 1e300", "drive.zeta_c = 1e+300: expected a value from 0.001 to 10"),
    ],
)
def test_extreme_drive_values_are_one_line_errors(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    section: str,
    line: str,
    needle: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    Path("c.toml").write_text(f'[{section}]\npreset = "paper"\n{line}\n', encoding="utf-8")
    status, out, err = run(capsys, "simulate", "c.toml")
    assert status == 2 and out == "", err
    assert err.count("\n") == 1 and err.startswith("ehsd: error: c.toml: "), err
    assert needle in err, err


@pytest.mark.parametrize(
    ("link", "needle"),
    [
        ('type = "lead-lag"\nk = 1e-308\nT_1 = 0\nT_2 = "1 ms"', "link.k = 1e-308: expected a"),
        ('type = "acceleration-fb"\nk_a = 1\nT_a = 5e-324', "link.T_a = 5e-324: expected a"),
        ('type = "real-pd"\nk = 6\nT_in = "0.5 us"', "link.T_in = '0.5 us': expected 0 or a"),
        ('type = "pid"\nk_p = 1.7976931348623157e308', "link.k_p = 1.7976931348623157e+308"),
    ],
)
def test_extreme_link_values_are_one_line_errors(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    link: str,
    needle: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    Path("c.toml").write_text(f"[link]\n{link}\n", encoding="utf-8")
    status, out, err = run(capsys, "simulate", "c.toml")
    assert status == 2 and out == "", err
    assert err.count("\n") == 1 and needle in err, err


def test_flags_are_checked_against_the_ranges(capsys: pytest.CaptureFixture[str]) -> None:
    status, _, err = run(capsys, "simulate", "--k", "1e-308")
    assert status == 2 and "--k = '1e-308': expected 0 or a value from 1e-06 to 1e+06" in err
    status, _, err = run(capsys, "sweep", "--T", "0:5e-6:11")
    assert status == 2 and "it holds T = 5e-07; expected 0 or a value from 1e-06" in err


def test_a_record_takes_a_value_below_the_resolution_as_zero() -> None:
    # a tuner that approaches 0 gets the idealised link, not an error
    link = ehsd.PID(k_p=2.0, k_i=1e-12, k_d=1e-12, T_f=1e-9)
    assert (link.k_i, link.k_d, link.T_f) == (0.0, 0.0, 0.0)
    batch = ehsd.RealPD(k=6.0, T=0.04, T_in=np.array([0.0, 1e-9, 1e-4]))
    assert np.asarray(batch.T_in).tolist() == [0.0, 0.0, 1e-4]
    with pytest.raises(ParameterError, match=r"link\.T_2 = 1e-09: expected a value from 1e-06"):
        ehsd.LeadLag(k=1.0, T_1=0.0, T_2=1e-9)
    with pytest.raises(ParameterError, match=r"F = 100\.0: expected a value from 1e-06 to 10 m"):
        ehsd.preset("paper").replace(F=100.0)


def _values(spec: Parameter) -> st.SearchStrategy[float]:
    """Log-uniform over the range, its two ends, and 0 where allowed."""
    lo, hi = math.log(spec.low), math.log(spec.high)
    inner = st.floats(lo, hi).map(lambda x: min(max(math.exp(x), spec.low), spec.high))
    ends = st.sampled_from([spec.low, spec.high] + ([] if spec.positive else [0.0]))
    return st.one_of(inner, ends)


@st.composite
def designs(draw: st.DrawFn) -> tuple[ehsd.DriveParameters, ehsd.Link]:
    drive = ehsd.DriveParameters(
        **{n: draw(_values(p)) for n, p in ehsd.DriveParameters.PARAMETERS.items()}
    )
    kind = draw(st.sampled_from(list(ehsd.LINK_TYPES)))
    cls = ehsd.LINK_TYPES[kind]
    return drive, cls(**{n: draw(_values(p)) for n, p in cls.PARAMETERS.items()})


@pytest.mark.slow
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(designs())
def test_whatever_passes_the_ranges_computes_without_warnings(
    design: tuple[ehsd.DriveParameters, ehsd.Link],
) -> None:
    drive, link = design
    if link.hydromechanical and drive.m == 0:
        drive = drive.replace(m=1.0)  # a mass not given is refused (test_hydraulic)
    try:
        link.drive_for(drive)
    except ParameterError as exc:
        # in-range values whose combination moves a block of the drive out of its range
        # (a bypass leak that makes zeta_c > 10) are refused, naming the link
        assert exc.key == "link" and "within its range" in str(exc), str(exc)
        return
    with warnings.catch_warnings(), np.errstate(all="raise", under="ignore"):
        # underflow to 0 (exp of a fast mode's decay) is exact enough and not an error
        warnings.simplefilter("error")
        q = ehsd.step_quality(drive, link)
        m = ehsd.margins(drive, link)
        tf = ehsd.transfer_function(drive, link)
        ehsd.poles(drive, link)
    assert str(q.character) in ehsd.CHARACTERS
    assert np.all(np.isfinite(np.asarray(tf.denominator)))
    for name in ("settling_time", "overshoot_percent", "itae"):
        value = float(q.metric(name))
        assert math.isnan(value) or math.isfinite(value), (name, value)
    for margin in (m.phase_margin_deg, m.gain_margin_db):  # +inf: no crossover (documented)
        assert not np.isneginf(np.asarray(margin, dtype=float))


@st.composite
def scaled_designs(draw: st.DrawFn) -> tuple[ehsd.DriveParameters, ehsd.Link]:
    """The paper's drive and a link of any kind on another time scale (every time
    constant times s, the gains over s: the same dimensionless dynamics), each parameter
    then moved by up to 3 times: designs that settle, on time scales across the ranges."""
    s = 10 ** draw(st.floats(-1.9, 2.9))
    wobble = st.floats(-math.log(3), math.log(3)).map(math.exp)
    paper = ehsd.preset("paper").as_dict()
    values = {}
    for name, spec in ehsd.DriveParameters.PARAMETERS.items():
        v = float(paper[name]) * draw(wobble)
        v = v * s if spec.unit == "s" else v / s if name == "k_eb" else v
        values[name] = min(max(v, spec.low), spec.high)
    drive = ehsd.DriveParameters(**values)
    kind = draw(st.sampled_from(list(ehsd.LINK_TYPES)))
    cls = ehsd.LINK_TYPES[kind]
    scale = drive_scale_free(drive)
    bounds, fixed = cls.tuning(scale)
    params = dict(fixed)
    for name, (lo, hi) in bounds.items():
        # the kind's bounds scale with the drive; the parameter's range caps them
        value = lo + (hi - lo) * draw(st.floats(0.0, 1.0))
        params[name] = min(value, cls.PARAMETERS[name].high)
    return drive, cls(**params)


def drive_scale_free(drive: ehsd.DriveParameters) -> DriveScale:
    """The scales of the kinds' default bounds, without the stability search: the paper's
    k_max and T_max moved with the drive's time scale."""
    t = float(drive.T_min) / 1.17e-3
    return DriveScale(
        k_max=27.0,
        T_max=0.159 * t,
        T_min=float(drive.T_min),
        D_EHSD=float(drive.D_EHSD),
        k_fb=float(drive.k_fb),
        drive=drive,
    )


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scaled_designs())
def test_designs_that_settle_on_any_time_scale_compute_without_warnings(
    design: tuple[ehsd.DriveParameters, ehsd.Link],
) -> None:
    test_whatever_passes_the_ranges_computes_without_warnings.hypothesis.inner_test(design)  # type: ignore[attr-defined]


# --------------------------------------------------------------------------- config files


def test_config_files_that_are_no_regular_files_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for path, why in (("/dev/zero", "not a regular file"), (str(tmp_path), "it is a directory")):
        status, out, err = run(capsys, "simulate", path)
        assert (status, out) == (2, ""), err
        assert err == f"ehsd: error: {path}: cannot read file ({why})\n"
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)  # opening it would wait for a writer: refused before opening
    status, _, err = run(capsys, "simulate", str(fifo))
    assert status == 2 and "not a regular file" in err


def test_config_files_over_the_limit_are_refused_before_parsing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    big = tmp_path / "big.toml"
    big.write_bytes(b"# " + b"x" * MAX_CONFIG_BYTES + b"\n")
    status, _, err = run(capsys, "simulate", str(big))
    assert status == 2 and err.count("\n") == 1
    assert f"a configuration file has at most {MAX_CONFIG_BYTES} bytes" in err


def test_deep_nesting_and_huge_numbers_are_config_errors(tmp_path: Path) -> None:
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"deep\.toml: invalid TOML \(nested too deeply\)"):
        load_config(deep)
    long = tmp_path / "long.toml"
    long.write_text('[drive]\npreset = "paper"\nF = ' + "9" * 900_000 + "\n", encoding="utf-8")
    with pytest.raises(ConfigError, match="a number too long to read"):
        load_config(long)


def test_an_empty_config_file_says_the_paper_drive_is_used(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    Path("empty.toml").write_text("", encoding="utf-8")
    status, out, err = run(capsys, "tf", "empty.toml", "--json")
    assert status == 0 and out.startswith("{")
    assert err == (
        "ehsd: note: empty.toml is empty: the paper's drive and link are used (preset paper)\n"
    )


# --------------------------------------------------------------------------- examples

EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "examples"
EXAMPLES = sorted(EXAMPLES_DIR.glob("*.toml"))


def test_the_examples_the_readme_uses_are_shipped() -> None:
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    names = [p.name for p in EXAMPLES]
    assert names == [
        "drive.toml",
        "feed-drive.toml",
        "paper-physical-tolerances.toml",
        "paper-physical.toml",
        "paper.toml",
        "press.toml",
    ]
    for name in names:
        assert f"examples/{name}" in readme


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_each_example_loads_and_simulates(path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = load_config(path)
    # a physical drive's notes are its derivation's warnings, nothing else
    warnings = () if config.physical is None else ehsd_derive(config.physical).warnings
    notes = tuple(f"{path}: {w}" for w in warnings)
    assert config.notes == notes
    status, out, err = run(capsys, "simulate", str(path), "--json")
    lines = [f"ehsd: note: {n}" for n in notes]
    assert (status, err.splitlines()) == (0, lines), err
    assert json.loads(out)["stable"] is True
    status, out, err = run(capsys, "tf", str(path), "--json")
    assert (status, err.splitlines()) == (0, lines), err


def test_the_paper_example_is_the_built_in_one() -> None:
    config = load_config(EXAMPLES_DIR / "paper.toml")
    assert config.drive.as_dict() == ehsd.preset("paper").as_dict()
    assert config.link.describe() == ehsd.Config().link.describe()
    assert (config.step, config.band) == (27.0, 0.02)


def test_the_second_example_has_study_tolerances_and_criterion(
    capsys: pytest.CaptureFixture[str],
) -> None:
    config = load_config(EXAMPLES_DIR / "drive.toml")
    assert config.drive.as_dict() != ehsd.preset("paper").as_dict()
    assert ehsd.study_settings(config).map_k == (0.5, 8.0, 120)
    scatter = ehsd.tolerances(config)
    assert scatter is not None and set(scatter.relative) == {"T_c", "zeta_c", "k_Qi"}
    assert ehsd.criterion(config) is not None
    status, out, err = run(
        capsys, "check-robust", str(EXAMPLES_DIR / "drive.toml"), "--samples", "64", "--json"
    )
    assert status == 0, err
    assert json.loads(out)["samples"] == 64


# --------------------------------------------------------------------------- error lines


def test_error_lines_cut_the_values_they_quote(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    huge = "1" * 900_000
    Path("c.toml").write_text(f'[drive]\npreset = "paper"\nT_cw = "{huge} s"\n', "utf-8")
    status, _, err = run(capsys, "simulate", "c.toml")
    assert status == 2 and err.count("\n") == 1
    assert len(err) < 300 and "(900004 characters)" in err, err
    status, _, err = run(capsys, "simulate", "--T", huge + "e-3")
    assert status == 2 and len(err) < 300, err
    assert len(str(ParameterError("k", "x" * 10_000, "a number"))) < MAX_SHOWN + 50
    assert len(str(ConfigError("f: " + "y" * 10_000))) < 400


# --------------------------------------------------------------------------- memory


def test_requests_too_big_for_memory_are_refused_up_front(
    capsys: pytest.CaptureFixture[str],
) -> None:
    status, out, err = run(capsys, "sweep", "--k", "1:6:7000", "--T", "0:0.1:7000")
    assert (status, out) == (2, "") and err.count("\n") == 1
    assert "--k × --T = 7000 × 7000 = 49000000 designs: about" in err and "GB" in err
    status, _, err = run(capsys, "check-robust", EXAMPLE, "--samples", "100000000")
    assert status == 2 and "--samples = 100000000: about" in err and "min" in err
    status, _, err = run(capsys, "tune", EXAMPLE, "--robust", "1000000")
    assert status == 2 and err.startswith("ehsd: error: --robust = 1000000: about")
    assert check_sweep_size({"k": np.ones(1000), "T": np.ones(1000)}, ["--k", "--T"], rows=False)
    with pytest.raises(ConfigError):
        check_sweep_size({"k": np.ones(1000), "T": np.ones(1000)}, ["--k", "--T"], rows=True)
    assert check_samples("--samples", 1_000_000) == 1_000_000


def _peak_mb(*args: str, cwd: Path) -> tuple[int, float, str]:
    """Exit status, peak resident memory [MB] and stderr of ``python -m ehsd *args``."""
    env = {k: v for k, v in os.environ.items() if k != "EHSD_DEBUG"}
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), *filter(None, [env.get("PYTHONPATH")])])
    code = (
        "import resource, subprocess, sys\n"
        "r = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)\n"
        "sys.stderr.buffer.write(r.stderr)\n"
        "print(r.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, sys.executable, "-m", "ehsd", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    status, kb = done.stdout.split()
    return int(status), int(kb) / 1024, done.stderr


@pytest.mark.slow
def test_the_largest_sweep_allowed_with_a_table_stays_under_a_gigabyte(tmp_path: Path) -> None:
    # 600 x 600 = 360000 designs written as CSV: just under the limit of a table (375000)
    status, peak, err = _peak_mb(
        "sweep", "--k", "1:6:600", "--T", "0:0.1:600", "--csv", "grid.csv", "-q", cwd=tmp_path
    )
    assert status == 0, err
    assert peak < 1000, f"peak {peak:.0f} MB"  # measured 0.82 GB (2026-12-16)


# --------------------------------------------------------------------------- output directories


def test_stale_staging_of_a_killed_run_is_cleaned_a_live_one_is_not(tmp_path: Path) -> None:
    target = tmp_path / "out"
    dead = tmp_path / "out.tmp-dead"
    dead.mkdir()
    (dead / _files.MARKER).write_text("", encoding="utf-8")
    (dead / "report.html").write_text("half", encoding="utf-8")
    with _files.staging(target) as live:
        assert not dead.exists()  # no process holds its marker: a killed run's
        assert live.is_dir() and (live / _files.MARKER).is_file()
        assert _files.clean_stale(target) == []  # this run holds its own marker
        assert live.is_dir()
    assert not live.exists()


def test_a_killed_run_leaves_staging_that_the_next_run_removes(tmp_path: Path) -> None:
    code = (
        "import os, sys, time\n"
        "from pathlib import Path\n"
        "from ehsd.report.files import staging\n"
        "with staging(Path(sys.argv[1])) as tmp:\n"
        "    print(tmp, flush=True)\n"
        "    time.sleep(60)\n"
    )
    env = dict(os.environ, PYTHONPATH=str(SRC))
    with subprocess.Popen(
        [sys.executable, "-c", code, str(tmp_path / "out")],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    ) as child:
        assert child.stdout is not None
        staged = Path(child.stdout.readline().strip())
        assert staged.is_dir()
        assert _files.clean_stale(tmp_path / "out") == []  # alive: left alone
        child.kill()
        child.wait()
    assert staged.is_dir()  # SIGKILL: nothing cleaned up
    assert _files.check_output_directory(tmp_path / "out") == tmp_path / "out"
    assert not staged.exists()


def test_own_output_is_replaced_without_force_a_foreign_one_is_not(tmp_path: Path) -> None:
    target = tmp_path / "out"
    _files.write_directory(target, {"a.txt": "1"})
    assert (target / _files.MARKER).is_file()
    assert _files.check_output_directory(target) == target  # its own: no --force needed
    _files.write_directory(target, {"b.txt": "2"})
    assert sorted(p.name for p in target.iterdir()) == [_files.MARKER, "b.txt"]
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("x", encoding="utf-8")
    with pytest.raises(OutputError, match="directory is not empty; use --force"):
        _files.check_output_directory(foreign)


def test_unwritable_output_is_refused_before_the_computation(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # /proc refuses new files even to root (chmod would not stop root)
    status, out, err = run(capsys, "study", "-o", "/proc/ehsd-out", "--quiet")
    assert (status, out) == (2, "") and err.count("\n") == 1
    assert "-o /proc/ehsd-out: cannot write in '/proc'" in err, err
    status, _, err = run(capsys, "sweep", "--k", "1,2", "--csv", "/proc/grid.csv")
    assert status == 2 and "cannot write in '/proc'" in err, err
