"""The frequency-response fit: the model it fits against python-control's
``frequency_response`` of the same closed loop, exact recovery from a noiseless measured
response written as a file, intervals that hold the truth under noise, and the file's
defects refused in one line."""

from __future__ import annotations

from pathlib import Path

import control as ct
import numpy as np
import pytest

import ehsd
from ehsd.compute.frequency import closed_loop_response
from ehsd.identification.frequency import FrequencyResponse, fit_frequency, read_frf
from ehsd.identification.linear import interchanged
from ehsd.identification.logs import LogError

DRIVE = ehsd.preset("paper")
LINK = ehsd.RealPD(k=6, T=0.04)
FREE = ("T_cw", "T_2a", "T_1a", "T_c", "zeta_c", "k_fb")
F = np.logspace(-0.5, 2.7, 60)  # 0.3 Hz … 500 Hz


def _python_control() -> np.ndarray:
    """The closed loop's Y/U at F by python-control, from ehsd's block realisation."""
    ss = ehsd.closed_loop(DRIVE, LINK)
    sys = ct.ss(ss.A[0], ss.B[0][:, None], ss.C[0][None, :], ss.D[0])
    response = ct.frequency_response(sys, 2 * np.pi * F)
    return np.asarray(response.magnitude * np.exp(1j * response.phase)).ravel()


def _write(tmp_path: Path, H: np.ndarray, coherence: np.ndarray | None = None) -> Path:
    path = tmp_path / "frf.csv"
    header = "f [Hz], mag [dB], phase [deg]" + (", coherence" if coherence is not None else "")
    rows = []
    for k, f in enumerate(F):
        cells = [f, 20 * np.log10(abs(H[k])), np.degrees(np.angle(H[k]))]
        cells += [coherence[k]] if coherence is not None else []
        rows.append(", ".join(repr(float(c)) for c in cells))
    path.write_text(header + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return path


def _start(factor: float) -> ehsd.DriveParameters:
    return DRIVE.replace(**{n: float(getattr(DRIVE, n)) * factor for n in FREE})


def test_the_fitted_model_is_python_controls_response_of_the_same_loop() -> None:
    W = closed_loop_response(DRIVE, LINK, 2 * np.pi * F).ravel()
    assert np.allclose(W, _python_control(), rtol=1e-9, atol=0)


def test_a_noiseless_measured_response_gives_the_parameters_to_1e6(tmp_path: Path) -> None:
    measured = read_frf(_write(tmp_path, _python_control()))
    fit = fit_frequency(_start(1.3), LINK, measured, FREE)
    true = np.array([float(getattr(DRIVE, n)) for n in FREE])
    assert np.all(np.abs(fit.wald.values / true - 1) < 1e-6), fit.wald.values / true
    assert fit.fit_percent > 99.9999


def test_a_noisy_response_with_its_coherence_holds_the_truth(tmp_path: Path) -> None:
    """1 % of multiplicative noise, coherence 0.99: every 95 % interval holds the truth in
    at least 5 of 6 parameters for 20 of 20 seeds would be luck; the test asks the mean
    coverage over 40 seeds to lie in 85–100 %."""
    true = np.array([float(getattr(DRIVE, n)) for n in FREE])
    H = _python_control()
    held = 0
    for seed in range(40):
        rng = np.random.default_rng(seed)
        noisy = H * np.exp(0.01 * (rng.standard_normal(F.size) + 1j * rng.standard_normal(F.size)))
        path = _write(tmp_path, noisy, np.full(F.size, 0.99))
        fit = fit_frequency(_start(1.1), LINK, read_frf(path), FREE, starts=1)
        held += int(np.sum((fit.wald.low <= true) & (true <= fit.wald.high)))
    assert 0.85 <= held / (40 * len(FREE)) <= 1.0


@pytest.mark.parametrize(
    ("rows", "expected"),
    [
        (["10, -40, -10", "5, -41, -12"] + [f"{20 + k}, -42, -15" for k in range(25)],
         "line 3: f = 5 Hz: expected positive frequencies, strictly increasing"),
        ([f"{1 + k}, -40, -10, 1.2" for k in range(25)],
         "line 2: coherence 1.2: expected a value in (0, 1]"),
    ],
)  # fmt: skip
def test_a_bad_file_is_refused_in_one_line(tmp_path: Path, rows: list[str], expected: str) -> None:
    header = "f [Hz], mag [dB], phase [deg]" + (", coherence" if rows[0].count(",") == 3 else "")
    path = tmp_path / "bad.csv"
    path.write_text(header + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    with pytest.raises(LogError) as info:
        read_frf(path)
    assert str(info.value) == f"{path}: {expected}"


def test_a_file_without_phase_names_the_column(tmp_path: Path) -> None:
    path = tmp_path / "mag.csv"
    path.write_text("f [Hz], mag [dB]\n" + "\n".join(f"{k + 1}, -40" for k in range(25)) + "\n")
    with pytest.raises(LogError, match="no column phase: expected at least f, mag, phase"):
        read_frf(path)


def test_the_valve_and_cylinder_factors_interchanged_fit_alike_and_the_labelling_is_kept() -> None:
    """u → y sees the product of the amplifier's and the cylinder's second-order factors:
    the interchanged labelling has the same response (to rounding), and a search that
    ends there is given back in the labelling nearest the configured drive."""
    free = ("T_2a", "T_1a", "T_c", "zeta_c")
    x = np.log([float(getattr(DRIVE, n)) for n in free])
    swapped = dict(zip(free, np.exp(interchanged(free)(x)), strict=True))
    assert swapped["T_2a"] == pytest.approx(float(DRIVE.T_c), rel=1e-12)
    omega = np.logspace(0, 4, 50)
    W = ehsd.closed_loop_response(DRIVE, LINK, omega)
    W_swapped = ehsd.closed_loop_response(DRIVE.replace(**swapped), LINK, omega)
    assert np.max(np.abs(np.asarray(W_swapped) / np.asarray(W) - 1)) < 1e-9
    # from the swapped drive the search stays there; configured at the true one, it is mapped
    measured = FrequencyResponse("measured", omega / (2 * np.pi), np.asarray(W).ravel(), None)
    fit = fit_frequency(DRIVE.replace(**swapped), LINK, measured, free, starts=1)
    assert fit.wald.values[0] == pytest.approx(float(DRIVE.T_c), rel=1e-6)
    assert not fit.relabelled
