"""The physical sections of a configuration file (ehsd.config.physical) and the drive they
derive, against values from elsewhere.

References: the areas of a cylinder, π·d²/4 and π(bore² - rod²)/4; a coil's time constant
L/R; the -90° frequency of a second-order valve, its natural frequency; the nine
parameters of section 4 of the paper (V. Sokolov, O. Krol, O. Stepanova, "Choice of
Correcting Link for Electrohydraulic Servo Drive of Technological Equipment", typed in as
``conftest.PAPER``); and for a symmetric cylinder at mid-stroke with viscous friction b
and leakage K_ce = K_c + C_ip the exact folding of Merritt's load-pressure model
(H. E. Merritt, *Hydraulic Control Systems*, 1967, ch. 6) with the static factor
κ = 1 + b·K_ce/A², written out by hand below.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from conftest import PAPER
from hypothesis import given, settings
from hypothesis import strategies as st

from ehsd.config.document import Config, config_from_dict, load_config
from ehsd.config.physical import ALTERNATIVES, field_keys, markdown_physical
from ehsd.errors import ConfigError
from ehsd.model.physical import (
    PHYSICAL_KEYS,
    PHYSICAL_SECTIONS,
    PhysicalDrive,
    derive,
    physical_preset,
)
from ehsd.model.records import Parameter

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: A symmetric double-rod drive, every required value written, datasheet units.
SYMMETRIC = """\
[supply]
p_s = "160 bar"
p_t = "3 bar"
[fluid]
beta_e = "1.3 GPa"
[valve]
Q_N = "25 L/min"
dp_N = "70 bar"
I_N = "20 mA"
I_max = "20 mA"
f_v = "80 Hz"
zeta_v = 0.6
K_c = "0.02 L/(min*bar)"
T_cw = "3 ms"
[cylinder]
bore = "80 mm"
rod = "40 mm"
double_rod = true
stroke = "400 mm"
V_dA = "0.3 L"
V_dB = "0.3 L"
C_ip = "0.01 L/(min*bar)"
[load]
m = "400 kg"
b = "30 kN*s/m"
[gauge]
k_fb = "25 V/m"
[amplifier]
k_eb = "50 mA/V"
"""


def write(tmp_path: Path, text: str, name: str = "config.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def error_of(tmp_path: Path, text: str) -> str:
    """The one-line error of a file, without its ``path: `` prefix."""
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    message = str(info.value)
    assert "\n" not in message, message
    assert message.startswith(f"{path}: "), message
    return message.removeprefix(f"{path}: ")


def with_preset(**sections: str) -> str:
    """A file that starts from the physical preset and adds ``sections`` (name: body)."""
    return '[physical]\npreset = "paper"\n' + "".join(
        f"[{name}]\n{body}\n" for name, body in sections.items()
    )


def rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


# --------------------------------------------------------------------------- closed forms


def test_bore_and_rod_give_the_areas_of_a_differential_cylinder() -> None:
    c = config_from_dict(
        {
            "physical": {"preset": "paper"},
            "cylinder": {"bore": "63 mm", "rod": "36 mm"},
        }
    )
    assert c.physical is not None
    assert rel(float(c.physical.A_A), math.pi * 0.063**2 / 4) < 1e-15
    assert rel(float(c.physical.A_B), math.pi * (0.063**2 - 0.036**2) / 4) < 1e-15
    assert c.drive.F == c.physical.A_A  # F = A_A, the piston side


def test_a_double_rod_has_the_annulus_on_both_sides(tmp_path: Path) -> None:
    c = load_config(write(tmp_path, SYMMETRIC))
    assert c.physical is not None
    annulus = math.pi * (0.08**2 - 0.04**2) / 4
    assert rel(float(c.physical.A_A), annulus) < 1e-15
    assert rel(float(c.physical.A_B), annulus) < 1e-15


def test_a_rod_of_zero_is_a_plain_piston() -> None:
    c = config_from_dict({"physical": {"preset": "paper"}, "cylinder": {"bore": 0.1, "rod": 0}})
    assert c.physical is not None
    assert float(c.physical.A_A) == float(c.physical.A_B) == math.pi * 0.1**2 / 4


def test_the_coil_gives_t_cw_as_l_over_r() -> None:
    c = config_from_dict(
        {"physical": {"preset": "paper"}, "valve": {"L": "0.44 H", "R": "220 ohm"}}
    )
    assert c.physical is not None
    assert rel(float(c.physical.T_cw), 0.44 / 220) < 1e-15
    assert rel(float(c.drive.T_cw), 0.002) < 1e-15


def test_f_90_is_the_natural_frequency_and_radians_are_divided_by_2_pi() -> None:
    by_f90 = config_from_dict({"physical": {"preset": "paper"}, "valve": {"f_90": "100 Hz"}})
    by_fv = config_from_dict({"physical": {"preset": "paper"}, "valve": {"f_v": "0.1 kHz"}})
    angular = config_from_dict(
        {"physical": {"preset": "paper"}, "valve": {"f_v": f"{200 * math.pi!r} rad/s"}}
    )
    for c in (by_f90, by_fv, angular):
        assert c.physical is not None
        assert rel(float(c.physical.f_v), 100.0) < 1e-15
        assert rel(float(c.drive.T_2a), 1 / (2 * math.pi * 100)) < 1e-15


def test_units_on_input_are_converted_once() -> None:
    c = config_from_dict(
        {
            "physical": {"preset": "paper"},
            "supply": {"p_s": "160 bar"},
            "valve": {"Q_N": "20.5 L/min", "K_c": "0.05 L/(min*bar)", "I_N": "10 mA"},
            "cylinder": {"V_dA": "0.2 L", "stroke": "500 mm"},
        }
    )
    p = c.physical
    assert p is not None
    assert rel(float(p.p_s), 16e6) < 1e-15
    assert rel(float(p.Q_N), 20.5e-3 / 60) < 1e-14
    assert rel(float(p.K_c), 0.05e-3 / 60 / 1e5) < 1e-14
    assert rel(float(p.I_N), 0.01) < 1e-15
    assert rel(float(p.V_dA), 2e-4) < 1e-15 and float(p.stroke) == 0.5


# --------------------------------------------------------------------------- the paper


def test_the_paper_physical_example_derives_the_papers_nine_parameters() -> None:
    c = load_config(EXAMPLES / "paper-physical.toml")
    assert c.physical is not None and c.notes == ()
    for name, value in PAPER.items():  # at least 4 significant digits (here about 6)
        assert rel(float(getattr(c.drive, name)), value) < 5e-6, name
    assert c.link.describe() == {"type": "real-pd", "k": 6.0, "T": 0.04, "T_in": 0.0}
    assert c.step == 27.0


def test_the_physical_preset_is_the_papers_drive() -> None:
    c = config_from_dict({"physical": {"preset": "paper"}})
    assert c.physical is not None
    assert c.physical.as_dict() == physical_preset("paper").as_dict()
    for name, value in PAPER.items():
        assert rel(float(getattr(c.drive, name)), value) < 1e-12, name


def test_the_example_writes_out_the_preset() -> None:
    written = load_config(EXAMPLES / "paper-physical.toml").physical
    assert written is not None
    preset = physical_preset("paper").as_dict()
    for name, value in written.as_dict().items():
        assert rel(float(value), float(preset[name])) < 5e-6 if preset[name] else value == 0, name


def test_a_config_built_in_python_derives_its_drive() -> None:
    c = Config(physical=physical_preset("paper"))
    assert c.drive.as_dict() == derive(physical_preset("paper")).drive.as_dict()
    assert Config().physical is None


# --------------------------------------------------------------------------- Merritt


def test_a_symmetric_drive_gives_merritts_model_folded_by_kappa(tmp_path: Path) -> None:
    """Merritt's formulas, with κ = 1 + b·K_ce/A² computed here by hand."""
    c = load_config(write(tmp_path, SYMMETRIC))
    lpm_bar = 1e-3 / 60 / 1e5  # 1 L/(min·bar) in m³/(s·Pa)
    A = math.pi * (0.08**2 - 0.04**2) / 4
    V_t = 2 * 0.3e-3 + A * 0.4
    beta, m, b = 1.3e9, 400.0, 30e3
    K_ce = (0.02 + 0.01) * lpm_bar
    kappa = 1 + b * K_ce / A**2
    k_Qi = (25e-3 / 60) / 0.02 * math.sqrt((16e6 - 3e5) / 7e6) / kappa
    T_c = math.sqrt(m * V_t / (4 * beta * A**2 * kappa))
    zeta_c = (m * K_ce + b * V_t / (4 * beta)) / (A**2 * kappa) / (2 * T_c)
    expected = {
        "k_eb": 0.05,
        "T_cw": 3e-3,
        "k_Qi": k_Qi,
        "T_2a": 1 / (2 * math.pi * 80),
        "T_1a": 2 * 0.6 / (2 * math.pi * 80),
        "F": A,
        "T_c": T_c,
        "zeta_c": zeta_c,
        "k_fb": 25.0,
    }
    for name, value in expected.items():
        assert rel(float(getattr(c.drive, name)), value) < 1e-9, name
    assert c.physical is not None
    d = derive(c.physical)
    assert rel(d.kappa, kappa) < 1e-12
    # the textbook values beside them: the same without the factor κ
    textbook = {q.name: q.textbook for q in d.parameters}
    assert rel(textbook["k_Qi"] or 0.0, k_Qi * kappa) < 1e-9
    assert rel(textbook["T_c"] or 0.0, T_c * math.sqrt(kappa)) < 1e-9
    assert rel(textbook["zeta_c"] or 0.0, zeta_c * math.sqrt(kappa)) < 1e-9


# --------------------------------------------------------------------------- notes


def test_the_derivations_warnings_are_notes_of_the_config() -> None:
    c = load_config(EXAMPLES / "feed-drive.toml")
    assert c.physical is not None
    warnings = derive(c.physical).warnings
    assert len(warnings) == 2
    source = str(EXAMPLES / "feed-drive.toml")
    assert c.notes == tuple(f"{source}: {w}" for w in warnings)
    assert any("Coulomb" in n for n in c.notes) and any("folded" in n for n in c.notes)


def test_the_keys_each_field_comes_from() -> None:
    keys = field_keys(
        {
            "physical": {"preset": "paper"},
            "valve": {"L": "1 H", "R": "100 ohm", "f_90": "90 Hz"},
            "cylinder": {"bore": "80 mm", "rod": "0 mm"},
        }
    )
    assert keys["T_cw"] == ("valve.L", "valve.R")
    assert keys["f_v"] == ("valve.f_90",)
    assert keys["A_A"] == keys["A_B"] == ("cylinder.bore", "cylinder.rod")
    assert keys["m"] == ("load.m",)


# --------------------------------------------------------------------------- errors

BAD = [
    # (file text, exact message after the file prefix)
    (with_preset(supply='p_s = "-16 MPa"'), "supply.p_s = '-16 MPa': expected a number > 0"),
    (
        with_preset(supply='p_s = "16 m"'),
        "supply.p_s = '16 m': expected a quantity in Pa (got a length, [length])",
    ),
    (
        with_preset(supply='p_t = "16 MPa"'),
        "supply.p_t = '16 MPa': expected a tank pressure below the supply pressure",
    ),
    (
        with_preset(supply='p_s = "5 bar"\np_t = "6 bar"'),
        "supply.p_t = '6 bar': expected a tank pressure below the supply pressure",
    ),
    (with_preset(cylinder="V_dA = 0"), "cylinder.V_dA = 0: expected a number > 0"),
    (with_preset(cylinder='V_dB = "0 L"'), "cylinder.V_dB = '0 L': expected a number > 0"),
    (with_preset(load='m = "0 kg"'), "load.m = '0 kg': expected a number > 0"),
    (with_preset(load='m = "-5 kg"'), "load.m = '-5 kg': expected a number > 0"),
    (
        with_preset(load='F_L = "150 kN"'),
        "load.F_L = '150 kN': expected a load force the supply can hold "
        "(|F_L|/A below 95 % of p_s - p_t)",
    ),
    (
        with_preset(valve='Q_N = "20 L"'),
        "valve.Q_N = '20 L': expected a quantity in m^3/s (got a volume, [length] ** 3)",
    ),
    (
        with_preset(valve='f_v = "100 Hz"\nf_90 = "100 Hz"'),
        "valve.f_v and valve.f_90: f_90 is f_v for a second-order valve; remove one",
    ),
    (
        with_preset(valve='T_cw = "2 ms"\nL = "0.4 H"\nR = "200 ohm"'),
        "valve.T_cw and valve.L: T_cw is L/R of the coil; remove one",
    ),
    (
        with_preset(valve='L = "0.4 H"'),
        "valve.R: missing; expected a quantity in ohm (T_cw = L/R needs valve.L and valve.R)",
    ),
    (with_preset(valve='L = "0.4 H"\nR = "0 ohm"'), "valve.R = '0 ohm': expected a number > 0"),
    (
        with_preset(valve='L = "1 uH"\nR = "100 ohm"'),
        "valve.L/valve.R = 1e-08: expected a value from 1e-05 to 100 s",
    ),
    (
        with_preset(cylinder='A_A = "30 cm^2"\nbore = "63 mm"\nrod = "36 mm"'),
        "cylinder.A_A and cylinder.bore: A_A and A_B follow from bore and rod; remove one",
    ),
    (
        with_preset(cylinder='bore = "63 mm"'),
        "cylinder.rod: missing; expected a quantity in m (the rod's diameter, 0 for none, "
        "with cylinder.bore)",
    ),
    (
        with_preset(cylinder='bore = "63 mm"\nrod = "63 mm"'),
        "cylinder.rod = '63 mm': expected a rod diameter below the bore (0.063 m)",
    ),
    (
        with_preset(cylinder='bore = "63 mm"\nrod = "36 mm"\ndouble_rod = "yes"'),
        "cylinder.double_rod = 'yes': expected true or false",
    ),
    (
        with_preset(cylinder="double_rod = true"),
        "cylinder.double_rod: applies only with cylinder.bore and cylinder.rod",
    ),
    (
        with_preset(cylinder='bore = "1 mm"\nrod = 0'),
        "π·cylinder.bore²/4 = 7.854e-07: expected a value from 1e-06 to 10 m^2",
    ),
    (with_preset(valve='Q_n = "20 L/min"'), "valve.Q_n: unknown key; did you mean 'Q_N'?"),
    (with_preset(valve='f90 = "100 Hz"'), "valve.f90: unknown key; did you mean 'f_90'?"),
    ("[cylindr]\nbore = 1\n", "cylindr: unknown section; did you mean 'cylinder'?"),
    ('p_s = "16 MPa"\n', "p_s: unknown top-level key; put it under [supply]"),
    ('bore = "63 mm"\n', "bore: unknown top-level key; put it under [cylinder]"),
    (
        '[physical]\npreset = "papr"\n',
        "physical.preset = 'papr': expected one of paper; did you mean 'paper'?",
    ),
    (
        '[physical]\npreset = "paper"\nname = 1\n',
        "physical.name: unknown key; expected one of preset",
    ),
    (
        '[supply]\np_s = "16 MPa"\n',
        'fluid.beta_e: missing; expected a quantity in Pa (or set [physical] preset = "paper")',
    ),
    (
        SYMMETRIC.replace('f_v = "80 Hz"\n', ""),
        "valve.f_v: missing; expected a quantity in Hz, or valve.f_90 "
        '(or set [physical] preset = "paper")',
    ),
    (
        SYMMETRIC.replace('T_cw = "3 ms"\n', ""),
        "valve.T_cw: missing; expected a quantity in s, or valve.L and valve.R "
        '(or set [physical] preset = "paper")',
    ),
    (
        SYMMETRIC.replace('bore = "80 mm"\nrod = "40 mm"\ndouble_rod = true\n', ""),
        "cylinder.A_A: missing; expected a quantity in m^2, or cylinder.bore and cylinder.rod "
        '(or set [physical] preset = "paper")',
    ),
    (
        SYMMETRIC.replace('k_eb = "50 mA/V"\n', ""),
        'amplifier.k_eb: missing; expected a quantity in A/V (or set [physical] preset = "paper")',
    ),
    # a linear parameter and the physical data it derives from
    (
        SYMMETRIC + '[drive]\nk_Qi = "5e-4 m^3/(s*A)"\n',
        "drive.k_Qi and valve.Q_N: k_Qi is derived from the physical sections; remove one",
    ),
    (
        SYMMETRIC + '[drive]\nF = "50 cm^2"\n',
        "drive.F and cylinder.bore: F is derived from the physical sections; remove one",
    ),
    (
        with_preset() + '[drive]\nT_c = "3 ms"\n',
        "drive.T_c and physical.preset: T_c is derived from the physical sections; remove one",
    ),
    (
        with_preset(load='m = "500 kg"') + '[drive]\nT_c = "3 ms"\n',
        "drive.T_c and load.m: T_c is derived from the physical sections; remove one",
    ),
    (
        SYMMETRIC + '[drive]\npreset = "paper"\n',
        "drive.preset and supply.p_s: the drive is derived from the physical sections; remove one",
    ),
    (with_preset() + "[drive]\nT_cv = 1\n", "drive.T_cv: unknown key; did you mean 'T_cw'?"),
    # a derived value outside the linear model's range, to 4 digits: T_c² = m·V_t/(4β_e·A²·κ)
    # is proportional to m, and the preset's m gives the paper's T_c = 2.62 ms
    (
        with_preset(load='m = "1 g"'),
        f"the derived drive.T_c = {2.62e-3 * math.sqrt(1e-3 / physical_preset('paper').m):.4g}: "
        "expected a value from 1e-05 to 100 s (it comes from physical.preset, load.m)",
    ),
]


@pytest.mark.parametrize(("text", "expected"), BAD, ids=[m for _, m in BAD])
def test_each_bad_input_is_one_exact_line(tmp_path: Path, text: str, expected: str) -> None:
    assert error_of(tmp_path, text) == expected


def test_a_file_without_physical_sections_has_no_physical_drive() -> None:
    c = load_config(EXAMPLES / "paper.toml")
    assert c.physical is None


def test_an_empty_drive_section_beside_the_physical_ones_is_nothing_to_refuse() -> None:
    c = config_from_dict({"physical": {"preset": "paper"}, "drive": {}})
    assert c.physical is not None


# --------------------------------------------------------------------------- the table


def test_the_table_names_every_field_and_alternative() -> None:
    table = markdown_physical()
    for key in (*PHYSICAL_KEYS.values(), *ALTERNATIVES, "physical.preset"):
        assert f"| `{key}` |" in table, key


def test_a_drive_that_cannot_be_linearised_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    """Whatever the derivation cannot solve ends as a ConfigError, not a traceback (found by
    drawing drives across the ranges: a huge external leakage with no friction)."""
    import numpy as np

    import ehsd.config.document as document

    def singular(p: object) -> None:
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(document, "derive", singular)
    with pytest.raises(ConfigError) as info:
        config_from_dict({"physical": {"preset": "paper"}}, "c.toml")
    assert str(info.value) == (
        "c.toml: the physical drive cannot be linearised at its operating point (Singular "
        "matrix); check that its leakages, friction and volumes are in proportion"
    )


def test_a_derived_value_is_shown_outside_the_range_it_misses(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A derived value is shown to 4 digits, unless 4 would round it into the range that
    refused it (9.99996e-06 s is not "1e-05" against "from 1e-05")."""
    import ehsd.config.document as document
    from ehsd.errors import ParameterError

    def below(p: object) -> None:
        raise ParameterError("T_c", 9.99996e-06, "a value from 1e-05 to 100 s")

    monkeypatch.setattr(document, "derive", below)
    with pytest.raises(ConfigError) as info:
        config_from_dict({"physical": {"preset": "paper"}}, "c.toml")
    assert str(info.value).startswith(
        "c.toml: the derived drive.T_c = 9.99996e-06: expected a value from 1e-05 to 100 s"
    )


def _physical_value(spec: Parameter) -> st.SearchStrategy[object]:
    """A value for a field: across its range, at its ends, zero, negative, or nonsense."""
    low = spec.low if spec.low > 0 else 1e-15
    high = spec.high if math.isfinite(spec.high) else 1e15
    across = st.floats(math.log(low), math.log(high)).map(math.exp)
    return st.one_of(
        across,
        st.sampled_from([0, -1.0, low, high, high * 10, "1 m", "x", True]),
    )


@st.composite
def physical_documents(draw: st.DrawFn) -> dict[str, dict[str, object]]:
    """The physical preset with one to four fields replaced."""
    doc: dict[str, dict[str, object]] = {"physical": {"preset": "paper"}}
    for _ in range(draw(st.integers(1, 4))):
        name = draw(st.sampled_from(list(PhysicalDrive.PARAMETERS)))
        spec = PhysicalDrive.PARAMETERS[name]
        doc.setdefault(PHYSICAL_SECTIONS[name], {})[name] = draw(_physical_value(spec))
    return doc


@settings(max_examples=200, deadline=None)
@given(doc=physical_documents())
def test_any_physical_document_loads_or_is_one_line(doc: dict[str, dict[str, object]]) -> None:
    """Drawn across the ranges: a drive loads (its derived drive valid) or the file is one
    ConfigError line; never another exception or a warning (warnings are errors here)."""
    try:
        c = config_from_dict(doc, "c.toml")
    except ConfigError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("c.toml: ")
        return
    assert c.physical is not None
    assert all(math.isfinite(float(v)) for v in c.drive.as_dict().values())  # type: ignore[arg-type]
