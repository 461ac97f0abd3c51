"""The linear structure's fit: exact recovery from a noiseless log, parameters the data
cannot tell apart named, and 95 % intervals that hold the true values in 91–99 % of 200
noisy logs (the 99 % binomial band around 95 %: a coverage test, not one lucky seed)."""

from __future__ import annotations

import numpy as np
import pytest

import ehsd
from ehsd.compute.simulation import forced_response
from ehsd.identification.linear import LINEAR, fit_linear
from ehsd.identification.logs import Log

DRIVE = ehsd.preset("paper")
LINK = ehsd.RealPD(k=6, T=0.04)
#: What a closed-loop test of u → y determines (k_eb, k_Qi and F only as a product).
FREE = ("T_cw", "T_2a", "T_1a", "T_c", "zeta_c", "k_fb")


def _log(seed: int, seconds: float, noise: float, quantum: float = 0.0) -> Log:
    """A test of random steps of ±0.5 V every second after 0.5 s at rest, at 1 kHz, the
    position with white noise of ``noise`` [m] and an encoder's ``quantum`` [m]."""
    rng = np.random.default_rng(seed)
    t = np.arange(round(seconds * 1000)) * 1e-3
    u = np.zeros_like(t)
    for k in range(500, t.size, 250):
        u[k:] = rng.uniform(-0.5, 0.5)
    y = forced_response(DRIVE, LINK, t, u).y + noise * rng.standard_normal(t.size)
    if quantum:
        y = quantum * np.round(y / quantum)
    return Log("synthetic", t, {"u": u, "y": y})


def _start(names: tuple[str, ...], factor: float) -> ehsd.DriveParameters:
    return DRIVE.replace(**{n: float(getattr(DRIVE, n)) * factor for n in names})


def test_a_noiseless_log_gives_the_parameters_to_1e6() -> None:
    fit = fit_linear(_start(FREE, 1.3), LINK, [_log(0, 10.0, 0.0)], FREE)
    true = np.array([float(getattr(DRIVE, n)) for n in FREE])
    assert np.all(np.abs(fit.values / true - 1) < 1e-6), dict(zip(FREE, fit.values, strict=True))
    assert fit.fit_percent > 99.9999 and fit.unidentifiable == ()


def test_the_gains_a_position_test_cannot_separate_are_named() -> None:
    """u → y of the closed loop sees k_eb·k_Qi/F only: the three are named, and their
    estimates are correlated by ±1."""
    fit = fit_linear(_start(LINEAR, 1.2), LINK, [_log(1, 5.0, 1e-6)], LINEAR)
    assert set(fit.unidentifiable) == {"k_eb", "k_Qi", "F"}
    i, j = LINEAR.index("k_eb"), LINEAR.index("F")
    assert abs(fit.correlation[i, j]) > 0.99


@pytest.mark.slow
def test_the_intervals_hold_the_true_values_in_95_percent_of_logs() -> None:
    """200 logs with 1 µm of sensor noise and a 1 µm encoder: each parameter's 95 %
    interval holds its true value in 91–99 % of them (182–198 of 200)."""
    true = np.array([float(getattr(DRIVE, n)) for n in FREE])
    held = np.zeros(len(FREE), dtype=int)
    for seed in range(200):
        fit = fit_linear(
            _start(FREE, 1.1), LINK, [_log(100 + seed, 3.0, 1e-6, 1e-6)], FREE, starts=1
        )
        held += (fit.low <= true) & (true <= fit.high)
    assert np.all((182 <= held) & (held <= 198)), dict(zip(FREE, held, strict=True))


@pytest.mark.parametrize(("coulomb", "explained"), [(0.0, True), (300.0, False)])
def test_a_drive_with_friction_fitted_by_the_linear_structure_is_a_poor_fit(
    coulomb: float, explained: bool
) -> None:
    """A 0.1 V step of the nonlinear physical drive (the current far below I_max, 1 µm of
    sensor noise): without friction the linear structure explains it; with 300 N of
    Coulomb friction the residuals are correlated and the verdict says so."""
    from ehsd.compute.nonlinear import nonlinear_step
    from ehsd.model.derivation import derive
    from ehsd.model.physical_presets import physical_preset

    link = ehsd.RealPD(k=1, T=0.0, T_in=1.17e-4)
    physical = physical_preset("paper").replace(F_c=coulomb, F_s=1.5 * coulomb)
    _, response = nonlinear_step(physical, link, 0.1, samples=2001, t_end=2.0)
    assert response is not None
    y = response.state("y")[0]
    u = np.full_like(response.t, 0.1)
    u[0] = 0.0
    noise = 1e-6 * np.random.default_rng(0).standard_normal(y.size)
    log = Log("step", response.t, {"u": u, "y": y - y[0] + noise})
    fit = fit_linear(derive(physical).drive, link, [log], FREE)
    assert ("poor fit" in fit.verdict) is not explained, fit.verdict
    assert (fit.experiments[0] > 99.0) is explained
