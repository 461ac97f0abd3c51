"""``ehsd derive``: outputs, exit codes and error lines, the ``--toml`` round trip, and
every command on the shipped physical drives.

Reference values: the physical preset derives the drive of section 4 of the paper
(V. Sokolov, O. Krol, O. Stepanova, "Choice of Correcting Link for Electrohydraulic Servo
Drive of Technological Equipment"; ``conftest.PAPER``), with the static factor
κ = 1 + b·K_ce/A² = 16/15 (its ζ_c = 0.25 shared equally by leakage and friction in
Merritt's formula, ζ_h² = 1/15): Merritt's k_Qi is κ·5.16e-4 m³/(s·A), his T_c and ζ_c
are √κ times the paper's, ω_h = 1/(T_c·√κ), D_EHSD = k_eb·k_Qi·k_fb/F, and the largest
flow at I_max = I_N is Merritt's k_Qi·I_N.
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import pytest
from conftest import PAPER, run, write_files

from ehsd.config.document import load_config
from ehsd.model.physical import PHYSICAL_KEYS, physical_preset

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PHYSICAL_EXAMPLES = [EXAMPLES / "paper-physical.toml", EXAMPLES / "feed-drive.toml"]
KAPPA = 16 / 15

FILES = {
    "linear.toml": '[drive]\npreset = "paper"\n',
    "preset.toml": '[physical]\npreset = "paper"\n',
    "units.toml": '[physical]\npreset = "paper"\n[supply]\np_s = "16 m"\n',
    "both.toml": '[physical]\npreset = "paper"\n[drive]\nk_Qi = 1e-4\n',
}


@pytest.fixture
def files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    return write_files(tmp_path, monkeypatch, FILES)


def assert_error_line(status: int, err: str, expected: str) -> None:
    """Exit 2 and exactly the one line ``ehsd: error: {expected}``."""
    assert status == 2, err
    assert err == f"ehsd: error: {expected}\n", err


# --------------------------------------------------------------------------- text


def test_derive_prints_each_parameter_with_formula_textbook_and_inputs(
    capsys: pytest.CaptureFixture[str],
) -> None:
    status, out, err = run(capsys, "derive")
    assert (status, err) == (0, "")
    assert out.startswith("physical drive: physical preset paper\n")
    lines = out.splitlines()
    for name in PAPER:
        assert any(line.startswith(f"  {name:<6} = ") for line in lines), name
    assert "  k_Qi   = 0.000516 m^3/(s*A)   (Merritt 0.0005504 m^3/(s*A), ratio 0.9375)" in lines
    assert f"  T_c    = 0.00262 s   (Merritt {2.62e-3 * math.sqrt(KAPPA):.6g} s, ratio" in out
    assert f"  zeta_c = 0.25   (Merritt {0.25 * math.sqrt(KAPPA):.6g}, ratio 0.96825)" in out
    assert "  k_eb   = 1.754 A/V" in lines and "  k_fb   = 108 V/m" in lines
    assert "from valve.f_v, valve.zeta_v" in out
    assert "from valve.Q_N, valve.I_N, valve.dp_N, supply.p_s" in out
    assert f"kappa = 1 + b·K_ce/A² = {KAPPA:.8g}" in out
    omega_h = 1 / (2.62e-3 * math.sqrt(KAPPA))
    assert f"omega_h = {omega_h:.6g} rad/s" in out
    assert f"damping zeta_h = {math.sqrt(1 / 15):.5g}" in out
    D = PAPER["k_eb"] * PAPER["k_Qi"] * PAPER["k_fb"] / PAPER["F"]
    rule = 2 * math.sqrt(1 / 15) * omega_h
    assert f"D_EHSD = k_eb·k_Qi·k_fb/F = {D:.6g} 1/s; rule of thumb" in out
    assert f"2·zeta_h·omega_h = {rule:.6g} 1/s: below it" in out
    Q_max = 5.16e-4 * KAPPA  # at I_max = I_N = 1 A
    assert f"Q_max = {Q_max * 60e3:.5g} L/min" in out
    assert f"Q_max/A_A = {Q_max / 9.15e-3 * 1e3:.5g} mm/s" in out
    assert lines[-1] == "warnings: none"


def test_derive_of_an_example_names_the_keys_as_written(
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = str(EXAMPLES / "feed-drive.toml")
    status, out, err = run(capsys, "derive", path)
    assert (status, err) == (0, ""), err  # the warnings are in the output, not repeated
    assert "from valve.L, valve.R" in out  # T_cw = L/R
    assert "from valve.f_90, valve.zeta_v" in out
    assert "from cylinder.bore, cylinder.rod\n" in out  # F = A_A
    assert out.count("warning: ") == 2 and "Coulomb" in out and "folded" in out


def test_quiet_prints_nothing(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(capsys, "derive", "--quiet") == (0, "", "")


def test_help_has_examples(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(capsys, "derive", "--help")
    assert status == 0
    assert "Examples:" in out and "ehsd derive examples/feed-drive.toml --toml" in out


# --------------------------------------------------------------------------- JSON


def test_json_is_the_derivation(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run(capsys, "derive", "--json")
    assert (status, err) == (0, "")
    record = json.loads(out)
    for name, value in PAPER.items():
        assert math.isclose(record["drive"][name], value, rel_tol=1e-12), name
    assert [q["name"] for q in record["parameters"]] == [*PAPER, "m"]
    assert record["drive"]["m"] == physical_preset("paper").m
    assert math.isclose(record["kappa"], KAPPA, rel_tol=1e-14)
    assert math.isclose(record["zeta_h"], math.sqrt(1 / 15), rel_tol=1e-12)
    assert math.isclose(record["omega_h"], 1 / (2.62e-3 * math.sqrt(KAPPA)), rel_tol=1e-12)
    assert math.isclose(record["Q_max"], 5.16e-4 * KAPPA, rel_tol=1e-12)
    assert math.isclose(record["v_max"], 5.16e-4 * KAPPA / 9.15e-3, rel_tol=1e-12)
    D = PAPER["k_eb"] * PAPER["k_Qi"] * PAPER["k_fb"] / PAPER["F"]
    assert math.isclose(record["D_EHSD"], D, rel_tol=1e-12)
    assert math.isclose(record["rule_of_thumb"], 2 * record["zeta_h"] * record["omega_h"])
    assert record["fold_error"] < 1e-12 and record["warnings"] == []
    assert set(record["physical"]) == set(PHYSICAL_KEYS) == set(record["physical_units"])
    assert record["source"] == "physical preset paper"


# --------------------------------------------------------------------------- TOML


@pytest.mark.parametrize("path", [None, *PHYSICAL_EXAMPLES], ids=lambda p: getattr(p, "name", "-"))
def test_toml_loads_to_the_same_drive(
    path: Path | None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["derive", "--toml"] + ([str(path)] if path else [])
    status, out, err = run(capsys, *args)
    assert (status, err) == (0, ""), err
    assert "\n[drive]\n" in out
    written = tmp_path / "drive.toml"
    written.write_text(out, encoding="utf-8")
    linear = load_config(written)
    assert linear.physical is None
    physical = load_config(path).drive if path else None
    expected = (
        physical.as_dict() if physical else json.loads(run(capsys, "derive", "--json")[1])["drive"]
    )
    got = linear.drive.as_dict()
    for name, value in expected.items():
        assert math.isclose(got[name], value, rel_tol=1e-12), name


def test_toml_keeps_every_digit_and_si_units(capsys: pytest.CaptureFixture[str]) -> None:
    """Each derived value round-trips exactly: the number written is the float's shortest
    repr, and it reads back to the very float ``--json`` gives (not one library version's
    last digit: a derivation through numpy/scipy may differ there from wheel to wheel)."""
    _, out, _ = run(capsys, "derive", "--toml")
    derived = json.loads(run(capsys, "derive", "--json")[1])["drive"]
    section = tomllib.loads(out)["drive"]
    units = {  # the paper's section 4, in SI
        "k_eb": "A/V",
        "T_cw": "s",
        "k_Qi": "m^3/(s*A)",
        "T_2a": "s",
        "T_1a": "s",
        "F": "m^2",
        "T_c": "s",
        "zeta_c": "",
        "k_fb": "V/m",
        "m": "kg",
    }
    assert list(section) == list(units)
    lines = out[out.index("[drive]\n") :].splitlines()[1:]
    raw = dict(line.split(" = ", 1) for line in lines)  # each value as written
    for name, unit in units.items():
        number, _, got_unit = raw[name].strip('"').partition(" ")
        assert got_unit == unit, name
        value = section_value(section[name])
        assert value == derived[name], name  # every digit kept: it reads back exactly
        assert repr(value) == number, name  # and no more digits than the float has
    for name, value in PAPER.items():
        assert math.isclose(section_value(section[name]), value, rel_tol=1e-12), name
    assert section_value(section["m"]) == physical_preset("paper").m


def section_value(written: str | float) -> float:
    """The SI number of a ``[drive]`` value as ``--toml`` writes it (``"0.01 s"`` or 0.25)."""
    return float(written.partition(" ")[0]) if isinstance(written, str) else float(written)


def test_the_same_drive_simulates_the_same_from_its_toml(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = str(EXAMPLES / "feed-drive.toml")
    _, section, _ = run(capsys, "derive", path, "--toml")
    (tmp_path / "linear.toml").write_text(
        section + '[link]\ntype = "real-pd"\nk = 2\nT = 0\nT_in = 0\n[input]\nstep = "1 V"\n',
        encoding="utf-8",
    )
    status, physical, err = run(capsys, "simulate", path, "--json")
    assert status == 0 and err.count("ehsd: note: ") == 2, err
    status, linear, err = run(capsys, "simulate", str(tmp_path / "linear.toml"), "--json")
    assert (status, err) == (0, ""), err
    assert json.loads(physical) == json.loads(linear)


# --------------------------------------------------------------------------- -o


def test_output_writes_the_file_and_says_so(
    files: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _, printed, _ = run(capsys, "derive", "--toml")
    status, out, err = run(capsys, "derive", "--toml", "-o", "drive.toml")
    assert (status, out, err) == (0, "", "ehsd: wrote drive.toml\n")
    assert (files / "drive.toml").read_text(encoding="utf-8") == printed
    assert [p.name for p in files.iterdir() if p.name.startswith(".")] == []  # no temporary
    status, out, err = run(capsys, "derive", "--json", "-o", "d.json", "--quiet")
    assert (status, out, err) == (0, "", "")
    assert json.loads((files / "d.json").read_text(encoding="utf-8"))["kappa"] > 1
    status, out, err = run(capsys, "derive", "-o", "d.txt")
    assert (status, out) == (0, "") and (files / "d.txt").read_text("utf-8").startswith("physical")


def test_output_with_warnings_notes_them(files: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, _, err = run(
        capsys, "derive", str(EXAMPLES / "feed-drive.toml"), "--toml", "-o", "f.toml"
    )
    assert status == 0
    lines = err.splitlines()
    assert len(lines) == 3 and lines[-1] == "ehsd: wrote f.toml"
    assert all(line.startswith("ehsd: note: ") for line in lines[:2])


# --------------------------------------------------------------------------- errors


def test_a_file_without_physical_sections_is_an_error(
    files: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, out, err = run(capsys, "derive", "linear.toml")
    assert out == ""
    assert_error_line(
        status,
        err,
        "linear.toml has no physical sections; describe the drive by [supply], [fluid], "
        '[valve], [cylinder], [load], [gauge] and [amplifier], or [physical] preset = "paper" '
        "(see examples/paper-physical.toml)",
    )


def test_json_and_toml_together_is_an_error(capsys: pytest.CaptureFixture[str]) -> None:
    status, _, err = run(capsys, "derive", "--json", "--toml")
    assert_error_line(status, err, "--json and --toml cannot be combined")


def test_an_output_nowhere_is_refused_before_the_work(
    files: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, _, err = run(capsys, "derive", "--toml", "-o", "no/such/drive.toml")
    assert_error_line(
        status,
        err,
        "--output no/such/drive.toml: cannot write file (directory 'no/such' does not exist)",
    )


@pytest.mark.parametrize("command", ["derive", "simulate", "tf"])
def test_bad_physical_input_is_one_line_in_every_command(
    command: str, files: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, _, err = run(capsys, command, "units.toml")
    assert_error_line(
        status,
        err,
        "units.toml: supply.p_s = '16 m': expected a quantity in Pa (got a length, [length])",
    )
    status, _, err = run(capsys, command, "both.toml")
    assert_error_line(
        status,
        err,
        "both.toml: drive.k_Qi and physical.preset: k_Qi is derived from the physical "
        "sections; remove one",
    )


# --------------------------------------------------------------------------- the examples


@pytest.mark.slow
@pytest.mark.parametrize("path", PHYSICAL_EXAMPLES, ids=lambda p: p.name)
def test_each_physical_example_derives_simulates_and_tunes(
    path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for command in ("derive", "simulate", "tune"):
        status, out, err = run(capsys, command, str(path), "--json")
        assert status == 0, err
        assert "Traceback" not in err
        record = json.loads(out)
        if command == "simulate":
            assert record["stable"] is True
            derived = load_config(path).drive.as_dict()
            assert record["drive"]["T_c"] == derived["T_c"]  # the derived drive, not a preset
