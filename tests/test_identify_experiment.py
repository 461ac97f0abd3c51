"""``ehsd identify --design-experiment``: the multisine's spectrum, the sizing to the
valve against python-control's simulation of the valve current, and the expected
intervals against the intervals of fits to noisy tests of that signal."""

from __future__ import annotations

import math
from pathlib import Path

import control as ct
import numpy as np
import pytest
from conftest import assert_usage_error, run, run_json
from test_identify_linear import _held

import ehsd
from ehsd.identification.experiment import design_experiment
from ehsd.identification.linear import fit_linear
from ehsd.identification.logs import Log

DRIVE = ehsd.preset("paper")
LINK = ehsd.RealPD(k=6, T=0.04)
FREE = ("T_cw", "T_2a", "T_1a", "T_c", "zeta_c", "k_fb")


def test_the_multisine_has_equal_lines_in_its_band_and_none_outside() -> None:
    d = design_experiment(DRIVE, LINK, duration=4.0, band=(2.0, 150.0), periods=4)
    rest = round(0.05 * d.t.size)
    assert np.all(d.u[:rest] == 0) and d.u[rest] != 0  # from rest
    u = d.u[rest:]
    period = u.size // 4
    spectrum = np.abs(np.fft.rfft(u[:period]))
    f = np.fft.rfftfreq(period, float(d.t[1] - d.t[0]))
    inside = (f >= 2.0) & (f <= 150.0)
    assert np.ptp(spectrum[inside]) < 1e-9 * spectrum[inside].max()
    assert spectrum[~inside].max() < 1e-9 * spectrum[inside].max()
    assert np.array_equal(u[:period], u[period : 2 * period])  # whole periods


@pytest.mark.parametrize("kind", ["multisine", "chirp", "prbs"])
def test_the_test_is_sized_to_the_valve_s_current(kind: str) -> None:
    """The peak valve current of the designed test, simulated by python-control (the
    command held between samples), is 80 % of the limit when the current binds and
    below it otherwise."""
    d = design_experiment(DRIVE, LINK, kind=kind, duration=3.0, current_limit=0.5)
    ss = ehsd.closed_loop(DRIVE, LINK)
    row = np.zeros((1, ss.order))
    row[0, ss.states.index("i")] = 1.0
    system = ct.c2d(ct.ss(ss.A[0], ss.B[0][:, None], row, 0), float(d.t[1]), "zoh")
    current = np.max(np.abs(ct.forced_response(system, d.t, d.u).outputs))
    assert current <= 0.8 * 0.5 * (1 + 1e-9)
    if d.bound == "current":
        assert current == pytest.approx(0.8 * 0.5, rel=1e-9)


@pytest.mark.slow
def test_the_expected_intervals_are_those_of_fits_to_the_test() -> None:
    """40 noisy tests of the designed multisine (1 µm of noise, scipy's exact ZOH
    simulation): the intervals the fits report are the expected ones within 10 %
    (median), and they hold the true values in at least 34 of 40 (95 %: 38 expected)."""
    d = design_experiment(DRIVE, LINK, duration=2.0, free=FREE, noise=1e-6)
    clean = _held(d.t, d.u)
    start = DRIVE.replace(**{n: 1.05 * float(getattr(DRIVE, n)) for n in FREE})
    true = np.array([float(getattr(DRIVE, n)) for n in FREE])
    widths, held = [], np.zeros(len(FREE), int)
    for seed in range(40):
        y = clean + 1e-6 * np.random.default_rng(seed).standard_normal(clean.size)
        fit = fit_linear(start, LINK, [Log("test", d.t, {"u": d.u, "y": y})], FREE, starts=1)
        widths.append(0.5 * (fit.high - fit.low) / fit.values)
        held += (fit.low <= true) & (true <= fit.high)
    ratio = np.median(np.array(widths), axis=0) / d.relative
    assert np.all(np.abs(ratio - 1) < 0.1), dict(zip(FREE, ratio, strict=True))
    assert np.all(held >= 34), dict(zip(FREE, held, strict=True))


def test_the_command_writes_the_signal_and_its_design(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = tmp_path / "test.csv"
    record = run_json(
        capsys, "identify", "--design-experiment", "-o", str(out), "--duration", "2 s",
        "--current-limit", "500 mA", "-q",
    )  # fmt: skip
    assert record["limits"]["current"] == 0.5 and record["bound_by"] in ("current", "flow")
    lines = out.read_text().splitlines()
    assert lines[2] == "t [s],u [V]" and len(lines) == 3 + 2000
    assert "expected 95 % intervals" in lines[1]
    u = np.array([float(line.split(",")[1]) for line in lines[3:]])
    assert np.max(np.abs(u)) == pytest.approx(record["amplitude_v"], rel=1e-5)
    assert math.isclose(float(lines[4].split(",")[0]), 1e-3)


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--design-experiment"], ["-o FILE.csv"]),
        (["x.csv", "--design-experiment", "-o", "t.csv"], ["takes no LOG"]),
        (["--design-experiment", "-o", "t.csv", "--signal", "sine"], ["--signal 'sine'"]),
        (["--design-experiment", "-o", "t.csv", "--band", "150"], ["--band '150'", "LOW:HIGH"]),
        (["--design-experiment", "-o", "t.csv", "--band", "100:10 Hz"], ["band", "low < high"]),
        (["--design-experiment", "-o", "t.csv", "--noise", "1 V"], ["--noise"]),
        ([], ["missing LOG"]),
    ],
)
def test_bad_designs_are_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
    args: list[str], needles: list[str],
) -> None:  # fmt: skip
    monkeypatch.chdir(tmp_path)
    assert_usage_error(*run(capsys, "identify", *args), *needles)
    assert not (tmp_path / "t.csv").exists()
