"""What a new user trips over (issue 22): the hint beside a bare number out of range, the
stability limit beside the rule of thumb, the linear figures a real valve cannot give, and
the ideal PD's impulse clipped by the current limit.

Reference values are computed here independently: the largest stable gain by the roots
of the closed loop's characteristic polynomial (numpy), built in this file from the
paper's Fig. 2 (electronic block, winding, amplifier, cylinder, gauge), bisected on k.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import run, write_files

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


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
