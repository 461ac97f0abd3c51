"""Tests of the configuration boundary: unit parsing (ehsd.config.units) and config files.

The paper's drive and link (section 4 of Sokolov, Krol, Stepanova, "Choice of Correcting
Link for Electrohydraulic Servo Drive of Technological Equipment") are the reference
values: a file that writes them with engineering units must load to exactly the floats
of the ``paper`` preset.
"""

from __future__ import annotations

import inspect
import math
from pathlib import Path

import pytest
from conftest import PAPER
from hypothesis import given, settings
from hypothesis import strategies as st

import ehsd
from ehsd.compute.quality import Relative
from ehsd.config.document import Config, config_from_dict, load_config, override
from ehsd.config.units import to_si
from ehsd.errors import ConfigError, ParameterError, UnitError
from ehsd.model.links import LeadLag, RealPD
from ehsd.model.parameters import DRIVE_UNITS, preset

EXAMPLE = """\
[drive]
preset = "paper"        # optional; if given, start from the preset and override single keys
k_eb = "1754 mA/V"
T_cw = "10 ms"
k_Qi = "5.16e-4 m^3/(s*A)"
T_2a = "1.27 ms"
T_1a = "1.17 ms"
F = "91.5 cm^2"
T_c = "2.62 ms"
zeta_c = 0.25
k_fb = "108 V/m"
[link]
type = "real-pd"
k = 6
T = "40 ms"
T_in = 0
[input]
step = "27 V"
ramp = "10 V/s"
[quality]
band = 0.02
reversal_tol = "1 um"
"""

#: Section 4 of the paper, SI (tests/conftest.py), and the mass the example assumes
PAPER_SI = {**PAPER, "m": 690.0}


def write(tmp_path: Path, text: str, name: str = "config.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def error_of(path: Path) -> str:
    with pytest.raises(ConfigError) as info:
        load_config(path)
    message = str(info.value)
    assert "\n" not in message and "\r" not in message, message
    assert message.startswith(f"{path}: "), message
    return message


# --------------------------------------------------------------------------- loading


def test_example_loads_to_exactly_the_paper_values(tmp_path: Path) -> None:
    config = load_config(write(tmp_path, EXAMPLE))
    assert config.drive.as_dict() == PAPER_SI == preset("paper").as_dict()
    assert isinstance(config.link, RealPD)
    assert config.link.describe() == {"type": "real-pd", "k": 6.0, "T": 0.04, "T_in": 0.0}
    assert (config.step, config.ramp, config.band, config.reversal_tol) == (
        27.0,
        10.0,
        0.02,
        1e-6,
    )
    assert config.source == str(tmp_path / "config.toml")
    assert config.raw["drive"]["k_eb"] == "1754 mA/V"


def test_without_preset_all_nine_parameters_suffice(tmp_path: Path) -> None:
    text = EXAMPLE.replace('preset = "paper"', "")
    if "\nm = " in EXAMPLE:
        assert load_config(write(tmp_path, text)).drive.as_dict() == PAPER_SI
    # the mass is optional: without it, not given (0)
    text = "\n".join(line for line in text.splitlines() if not line.startswith("m = "))
    assert load_config(write(tmp_path, text)).drive.as_dict() == {**PAPER_SI, "m": 0.0}


def test_empty_file_is_the_paper_setup(tmp_path: Path) -> None:
    config = load_config(write(tmp_path, ""))
    assert config.drive.as_dict() == PAPER_SI
    assert config.link.describe() == {"type": "real-pd", "k": 6.0, "T": 0.04, "T_in": 0.0}
    assert (config.step, config.ramp, config.band, config.reversal_tol) == (
        27.0,
        None,
        0.02,
        1e-6,
    )
    assert Config().link.describe() == config.link.describe()


def test_preset_with_single_overrides() -> None:
    config = config_from_dict({"drive": {"preset": "paper", "T_cw": "12 ms", "k_eb": 2}})
    expected = {**PAPER_SI, "T_cw": 0.012, "k_eb": 2.0}
    assert config.drive.as_dict() == expected


def test_quality_as_percent_and_units_everywhere() -> None:
    config = config_from_dict(
        {
            "input": {"step": "27000 mV", "ramp": "0.01 V/ms"},
            "quality": {"band": "2 %", "reversal_tol": "0.1 %"},
            "link": {"type": "lead-lag", "k": 2, "T_1": "50 ms", "T_2": "5000 us"},
        }
    )
    assert config.step == 27.0 and config.ramp == 10.0
    assert config.band == 0.02
    assert config.reversal_tol == Relative(pytest.approx(0.001))  # type: ignore[arg-type]
    assert isinstance(config.link, LeadLag)
    assert config.link.describe() == {"type": "lead-lag", "k": 2.0, "T_1": 0.05, "T_2": 0.005}


def test_reserved_sections_are_kept_untouched(tmp_path: Path) -> None:
    text = EXAMPLE + '[study]\nk = [1, 2, 3]\n[criterion]\nw = 1\n[tolerances]\n[tune]\nx = "y"\n'
    config = load_config(write(tmp_path, text))
    assert config.raw["study"] == {"k": [1, 2, 3]}
    assert config.raw["criterion"] == {"w": 1}
    assert config.raw["tolerances"] == {}
    assert config.raw["tune"] == {"x": "y"}


def test_raw_is_a_copy() -> None:
    data = {"study": {"k": [1, 2]}}
    config = config_from_dict(data)
    data["study"]["k"].append(3)
    assert config.raw["study"]["k"] == [1, 2]


# --------------------------------------------------------------------------- file errors


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "config.toml"
    assert error_of(path) == f"{path}: cannot read file (No such file or directory)"


def test_directory_is_not_a_file(tmp_path: Path) -> None:
    assert "cannot read file" in error_of(tmp_path)


@pytest.mark.parametrize(
    ("text", "line"),
    [
        ('[drive]\npreset = "paper"\nT_cw = 10 ms\n', 3),
        ('[drive]\npreset = "paper"\npreset = "paper"\n', 3),
        ('[drive]\nT_cw = "10 ms\n', 2),
        ("[link]\nk = [\n", 2),
    ],
)
def test_invalid_toml_names_the_line(tmp_path: Path, text: str, line: int) -> None:
    path = write(tmp_path, text)
    message = error_of(path)
    assert message.startswith(f"{path}: line {line}: invalid TOML ("), message
    assert message.endswith(")")


def test_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "config.toml"
    path.write_bytes(b'[drive]\nT_cw = "\xff"\n')
    assert error_of(path) == f"{path}: line 2: invalid TOML (not UTF-8: byte 0xff)"


# --------------------------------------------------------------------------- value errors

PAPER = '[drive]\npreset = "paper"\n'

ERRORS = [
    # (file text, dotted key, value as written, a fragment of the expectation)
    (PAPER + 'T_cw = "-10 ms"\n', "drive.T_cw", "'-10 ms'", "a number > 0"),
    (PAPER + "T_c = 0\n", "drive.T_c", "= 0:", "a number > 0"),
    (PAPER + "T_cw = nan\n", "drive.T_cw", "nan", "a finite number"),
    (PAPER + "T_cw = inf\n", "drive.T_cw", "inf", "a finite number"),
    (PAPER + 'T_cw = "nan s"\n', "drive.T_cw", "'nan s'", "a finite number"),
    (PAPER + "T_cw = [1, 2]\n", "drive.T_cw", "[1, 2]", "a number or a string"),
    (PAPER + "T_cw = true\n", "drive.T_cw", "True", "not a boolean"),
    (PAPER + "T_cw = {a = 1}\n", "drive.T_cw", "{'a': 1}", "a number or a string"),
    (PAPER + "T_cw = 1979-05-27\n", "drive.T_cw", "1979-05-27", "a number or a string"),
    (
        PAPER + 'k_eb = "1754 mA"\n',
        "drive.k_eb",
        "'1754 mA'",
        "expected a quantity in A/V (got a current, [current])",
    ),
    (
        PAPER + 'k_eb = "1754 frobs"\n',
        "drive.k_eb",
        "'1754 frobs'",
        "a quantity in A/V, e.g. '1.754 A/V' (unknown unit 'frobs')",
    ),
    (PAPER + 'k_eb = "1754 m/"\n', "drive.k_eb", "'1754 m/'", "cannot parse unit 'm/'"),
    (PAPER + 'k_eb = "fast"\n', "drive.k_eb", "'fast'", "a number followed by a unit"),
    (PAPER + 'zeta_c = "25 ms"\n', "drive.zeta_c", "'25 ms'", "a dimensionless number"),
    ('[drive]\npreset = "papr"\n', "drive.preset", "'papr'", "did you mean 'paper'?"),
    ("[drive]\npreset = 1\n", "drive.preset", "= 1:", "one of paper"),
    ("drive = 5\n", "drive", "= 5:", "a table [drive]"),
    (
        '[link]\ntype = "pd"\n',
        "link.type",
        "'pd'",
        f"one of {', '.join(ehsd.LINK_TYPES)}; did you mean 'ideal-pd' or 'real-pd'?",
    ),
    ('[link]\ntype = "Real-PD"\n', "link.type", "'Real-PD'", "did you mean 'real-pd'?"),
    ("[link]\ntype = 3\n", "link.type", "= 3:", "one of none, ideal-pd"),
    ('[link]\ntype = "real-pd"\nk = -1\n', "link.k", "-1", "a number >= 0"),
    ('[link]\ntype = "real-pd"\nk = 6\nT = "-4 ms"\n', "link.T", "'-4 ms'", "a number >= 0"),
    ('[link]\ntype = "real-pd"\nk = 6\nT = "40 V"\n', "link.T", "'40 V'", "got a voltage"),
    (
        '[link]\ntype = "lead-lag"\nk = 1\nT_1 = 0\nT_2 = 0\n',
        "link.T_2",
        "= 0:",
        "a number > 0",
    ),
    ('[input]\nstep = "27 mA"\n', "input.step", "'27 mA'", "a quantity in V"),
    ('[input]\nstep = "-27 V"\n', "input.step", "'-27 V'", "a voltage from 1e-09 to 1e+09 V"),
    ('[input]\nramp = "0 V/s"\n', "input.ramp", "'0 V/s'", "a rate from 1e-09 to 1e+09 V/s"),
    ("[quality]\nband = 2\n", "quality.band", "= 2:", "0 < band < 1"),
    ('[quality]\nband = "0 %"\n', "quality.band", "'0 %'", "0 < band < 1"),
    ("[quality]\nreversal_tol = -0.1\n", "quality.reversal_tol", "-0.1", "a length with its"),
    ("[quality]\nreversal_tol = 0.001\n", "quality.reversal_tol", "0.001", "or a fraction of"),
    ('[quality]\nreversal_tol = "-1 um"\n', "quality.reversal_tol", "'-1 um'", "[1 nm, 1 m)"),
    ('[quality]\nreversal_tol = "1 s"\n', "quality.reversal_tol", "'1 s'", "a quantity in m"),
    ('[quality]\nreversal_tol = "100 %"\n', "quality.reversal_tol", "'100 %'", "in [1e-09, 1)"),
]


@pytest.mark.parametrize(("text", "key", "value", "expected"), ERRORS)
def test_value_errors_are_one_line_with_key_value_and_expectation(
    tmp_path: Path, text: str, key: str, value: str, expected: str
) -> None:
    message = error_of(write(tmp_path, text))
    assert f": {key} " in message, message
    assert value in message, message
    assert expected in message, message


def test_value_error_exact_format(tmp_path: Path) -> None:
    path = write(tmp_path, PAPER + 'T_cw = "-10 ms"\n')
    assert error_of(path) == f"{path}: drive.T_cw = '-10 ms': expected a number > 0"


UNKNOWN = [
    # (file text, exact message after the file prefix)
    (PAPER + "T_cv = 1\n", "drive.T_cv: unknown key; did you mean 'T_cw'?"),
    (PAPER + "K_EB = 1\n", "drive.K_EB: unknown key; did you mean 'k_eb'?"),
    ("[drvie]\nk_eb = 1\n", "drvie: unknown section; did you mean 'drive'?"),
    ("[qualty]\n", "qualty: unknown section; did you mean 'quality'?"),
    ("[studdy]\n", "studdy: unknown section; did you mean 'study'?"),
    (
        "[report]\n",
        "report: unknown section; expected one of drive, link, input, quality, study, "
        "criterion, tolerances, tune, costs, compute",
    ),
    ("k_eb = 1\n", "k_eb: unknown top-level key; put it under [drive]"),
    (
        '[link]\ntype = "real-pd"\nk = 6\nT_inn = 0\n',
        "link.T_inn: unknown key for real-pd; did you mean 'T_in'?",
    ),
    (
        '[link]\ntype = "lead-lag"\nk = 1\nT = 1\n',
        "link.T: unknown key for lead-lag; did you mean 'T_1' or 'T_2'?",
    ),
    ('[link]\ntype = "none"\nk = 1\n', "link.k: unknown key; link type none has no parameters"),
    ("[input]\nstpe = 1\n", "input.stpe: unknown key; did you mean 'step'?"),
    ("[quality]\nbnad = 0.1\n", "quality.bnad: unknown key; did you mean 'band'?"),
]


@pytest.mark.parametrize(("text", "expected"), UNKNOWN)
def test_unknown_keys_and_sections_suggest(tmp_path: Path, text: str, expected: str) -> None:
    path = write(tmp_path, text)
    assert error_of(path) == f"{path}: {expected}"


MISSING = [
    (
        "[drive]\n" + "".join(f"{k} = 1\n" for k in DRIVE_UNITS if k != "k_fb"),
        'drive.k_fb: missing; expected a quantity in V/m (or set preset = "paper")',
    ),
    ("[drive]\n", 'drive.k_eb: missing; expected a quantity in A/V (or set preset = "paper")'),
    (
        "[link]\nk = 6\n",
        f"link.type: missing; expected one of {', '.join(ehsd.LINK_TYPES)}",
    ),
    ('[link]\ntype = "real-pd"\n', "link.k: missing; expected a dimensionless number for real-pd"),
    (
        '[link]\ntype = "lead-lag"\nk = 1\nT_1 = 0\n',
        "link.T_2: missing; expected a quantity in s for lead-lag",
    ),
]


@pytest.mark.parametrize(("text", "expected"), MISSING)
def test_missing_parameters(tmp_path: Path, text: str, expected: str) -> None:
    path = write(tmp_path, text)
    assert error_of(path) == f"{path}: {expected}"


def test_config_from_dict_prefix_and_non_table() -> None:
    with pytest.raises(ConfigError, match=r"^<dict>: drive\.T_cv: unknown key"):
        config_from_dict({"drive": {"preset": "paper", "T_cv": 1}})
    with pytest.raises(ConfigError, match=r"^<dict>: expected a table of sections, got list$"):
        config_from_dict([1, 2])


def test_config_error_is_a_value_error() -> None:
    with pytest.raises(ValueError):
        config_from_dict({"quality": {"band": 5}})


def test_config_validates_itself() -> None:
    with pytest.raises(ParameterError, match=r"^quality\.band = 1\.5: "):
        Config(band=1.5)
    with pytest.raises(ParameterError, match=r"^input\.ramp = -1: "):
        Config(ramp=-1)


# --------------------------------------------------------------------------- override


def test_override_cli_flags() -> None:
    base = load_config_text(EXAMPLE)
    config = override(
        base,
        k=4,
        T="25 ms",
        T_in="0.1 ms",
        step=13.5,
        band="5 %",
        reversal_tol=0.002,
        ramp="20 V/s",
    )
    assert config.link.describe() == {"type": "real-pd", "k": 4.0, "T": 0.025, "T_in": 1e-4}
    assert (config.step, config.band, config.reversal_tol, config.ramp) == (13.5, 0.05, 0.002, 20.0)
    assert config.drive is base.drive and config.raw == base.raw and config.source == base.source
    # the original is unchanged
    assert base.link.describe()["k"] == 6.0 and base.band == 0.02


def test_override_accepts_dashes_and_skips_none() -> None:
    config = override(Config(), **{"T-in": "1 ms", "reversal-tol": "0.5 %"}, k=None)
    assert config.link.describe() == {"type": "real-pd", "k": 6.0, "T": 0.04, "T_in": 0.001}
    assert config.reversal_tol == Relative(pytest.approx(0.005))  # type: ignore[arg-type]
    assert override(Config()).link.describe() == Config().link.describe()


def load_config_text(text: str) -> Config:
    import tomllib

    return config_from_dict(tomllib.loads(text), source="config.toml")


def lead_lag() -> Config:
    return config_from_dict({"link": {"type": "lead-lag", "k": 2, "T_1": 0.05, "T_2": 0.005}})


@pytest.mark.parametrize(
    ("config", "changes", "expected"),
    [
        (lead_lag(), {"T": 0.04}, "--T: lead-lag has no parameter 'T' (it has k, T_1, T_2)"),
        (Config(), {"T_1": 1}, "--T-1: real-pd has no parameter 'T_1' (it has k, T, T_in)"),
        (
            config_from_dict({"link": {"type": "none"}}),
            {"k": 1},
            "--k: none has no parameter 'k' (it has no parameters)",
        ),
        (Config(), {"T_in": "-1 ms"}, "--T-in = '-1 ms': expected a number >= 0"),
        (Config(), {"T_in": "1 V"}, "--T-in = '1 V': expected a quantity in s (got a voltage, "),
        (lead_lag(), {"T_2": 0}, "--T-2 = 0: expected a number > 0"),
        (Config(), {"step": "27 A"}, "--step = '27 A': expected a quantity in V (got a current"),
        (Config(), {"band": 0}, "--band = 0: expected a fraction with 0 < band < 1"),
        (Config(), {"reversal_tol": 1}, "--reversal-tol = 1: expected a length with its unit"),
        (Config(), {"reversal_tol": "2 m"}, "--reversal-tol = '2 m': expected a length in [1 nm"),
        (Config(), {"ramp": "nan V/s"}, "--ramp = 'nan V/s': expected a finite number"),
        (Config(), {"k": True}, "--k = True: expected a number, not a boolean"),
        (Config(), {"bnd": 0.1}, "--bnd: unknown option; did you mean '--band'?"),
        (Config(), {"foo": 1}, "--foo: unknown option; expected one of --k, --T, --T-in, "),
    ],
)
def test_override_errors_use_flag_spelling(
    config: Config, changes: dict[str, object], expected: str
) -> None:
    with pytest.raises(ConfigError) as info:
        override(config, **changes)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(expected), message


# --------------------------------------------------------------------------- to_si


@pytest.mark.parametrize(
    ("value", "unit", "si"),
    [
        ("1754 mA/V", "A/V", 1.754),
        ("10 ms", "s", 0.01),
        ("91.5 cm^2", "m^2", 9.15e-3),
        ("5.16e-4 m^3/(s*A)", "m^3/(s*A)", 5.16e-4),
        ("0.516 cm^3/(s*mA)", "m^3/(s*A)", 5.16e-4),
        ("27 V", "V", 27.0),
        ("2 %", "", 0.02),
        ("0.25", "", 0.25),
        ("0.04", "s", 0.04),
        ("108 V/m", "V/m", 108.0),
        ("10 V/s", "V/s", 10.0),
        ("10 Hz", "1/s", 10.0),
        ("40ms", "s", 0.04),
        ("  -1.5e3 us ", "s", -1.5e-3),
        (6, "", 6.0),
        (0.04, "s", 0.04),
    ],
)
def test_to_si(value: object, unit: str, si: float) -> None:
    result = to_si("x", value, unit)
    assert type(result) is float
    assert result == si


@pytest.mark.parametrize(
    ("value", "unit", "message"),
    [
        ("1754 mA", "A/V", "k = '1754 mA': expected a quantity in A/V (got a current, [current])"),
        (
            "1754 frobs",
            "A/V",
            "k = '1754 frobs': expected a quantity in A/V, e.g. '1.754 A/V' (unknown unit 'frobs')",
        ),
        ("1754 furlongs", "A/V", "k = '1754 furlongs': expected a quantity in A/V (got a length"),
        ("2 %", "s", "k = '2 %': expected a quantity in s (got a dimensionless number)"),
        ("nan s", "s", "k = 'nan s': expected a finite number"),
        ("1e308 km", "m", "k = '1e308 km': expected a finite number"),
        (float("inf"), "s", "k = inf: expected a finite number"),
        (False, "s", "k = False: expected a number, not a boolean"),
        (None, "s", "k = None: expected a number or a string such as '10 ms'"),
        ("", "s", "k = '': expected a number followed by a unit"),
        ("ms", "s", "k = 'ms': expected a number followed by a unit, e.g. '10 ms'"),
        ("1 (s", "s", "k = '1 (s': expected a quantity in s, e.g. '10 ms' (cannot parse unit"),
    ],
)
def test_to_si_errors(value: object, unit: str, message: str) -> None:
    with pytest.raises(UnitError) as info:
        to_si("k", value, unit)
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, ParameterError)
    assert str(info.value).startswith(message), str(info.value)
    assert info.value.key == "k" and info.value.value is value


TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6}
GAIN_UNITS = {"A/V": 1.0, "mA/V": 1e-3}
positive = st.floats(min_value=1e-9, max_value=1e9, allow_nan=False, allow_infinity=False)


@settings(database=None, deadline=None)
@given(x=positive, prefix=st.sampled_from(sorted(TIME_UNITS)))
def test_to_si_time_round_trips(x: float, prefix: str) -> None:
    assert math.isclose(to_si("T", f"{x!r} {prefix}", "s"), x * TIME_UNITS[prefix], rel_tol=1e-12)


@settings(database=None, deadline=None)
@given(x=positive, prefix=st.sampled_from(sorted(GAIN_UNITS)))
def test_to_si_gain_round_trips(x: float, prefix: str) -> None:
    si = to_si("k_eb", f"{x!r} {prefix}", "A/V")
    assert math.isclose(si, x * GAIN_UNITS[prefix], rel_tol=1e-12)


@settings(database=None, deadline=None)
@given(x=st.floats(allow_nan=False, allow_infinity=False))
def test_to_si_numbers_are_si(x: float) -> None:
    assert to_si("T", x, "s") == x
    assert to_si("T", repr(x), "s") == x


# --------------------------------------------------------------------------- docs


@pytest.mark.parametrize("function", [load_config, config_from_dict, override, to_si])
def test_public_functions_document_parameters_and_examples(function: object) -> None:
    doc = inspect.getdoc(function) or ""
    assert "Examples\n--------" in doc
    for name in inspect.signature(function).parameters:  # type: ignore[arg-type]
        assert name in doc, f"{name} undocumented"
