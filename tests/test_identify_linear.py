"""The linear structure's fit: exact recovery from a noiseless log, parameters the data
cannot tell apart named, and 95 % intervals that hold the true values in 91–99 % of 200
noisy logs (the 99 % binomial band around 95 %: a coverage test, not one lucky seed)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

import ehsd
from ehsd.identification.linear import LINEAR, fit_linear
from ehsd.identification.logs import Log

DRIVE = ehsd.preset("paper")
LINK = ehsd.RealPD(k=6, T=0.04)
#: What a closed-loop test of u → y determines (k_eb, k_Qi and F only as a product).
FREE = ("T_cw", "T_2a", "T_1a", "T_c", "zeta_c", "k_fb")


def _held(t: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The closed loop's response to the command held between samples: scipy's exact ZOH
    discretisation (``cont2discrete`` + ``dlsim``), independent of ehsd's simulation."""
    ss = ehsd.closed_loop(DRIVE, LINK)
    h = float(t[1] - t[0])
    system = (ss.A[0], ss.B[0][:, None], ss.C[0][None, :], np.zeros((1, 1)))
    discrete = signal.cont2discrete(system, h, method="zoh")
    _, y, _ = signal.dlsim((*discrete[:4], h), u, t)
    return np.asarray(y).ravel()


def _log(seed: int, seconds: float, noise: float, quantum: float = 0.0) -> Log:
    """A test of random steps of ±0.5 V every 0.25 s after 0.5 s at rest, at 1 kHz, held
    between samples (a digital controller's command), the position with white noise of
    ``noise`` [m] and an encoder's ``quantum`` [m]."""
    rng = np.random.default_rng(seed)
    t = np.arange(round(seconds * 1000)) * 1e-3
    u = np.zeros_like(t)
    for k in range(500, t.size, 250):
        u[k:] = rng.uniform(-0.5, 0.5)
    y = _held(t, u) + noise * rng.standard_normal(t.size)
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


NONLINEAR_LINK = ehsd.RealPD(k=1, T=0.0, T_in=1.17e-4)


def _nonlinear_log(physical: object, step: float, noise: float = 0.0) -> Log:
    """A step of the nonlinear physical drive with ``NONLINEAR_LINK`` after 0.1 s at rest,
    logged at 1 kHz (the command held from the sample where it steps, as the model's)."""
    from ehsd.compute.nonlinear import nonlinear_step

    _, response = nonlinear_step(physical, NONLINEAR_LINK, step, samples=2001, t_end=2.0)  # type: ignore[arg-type]
    assert response is not None
    y = np.concatenate([np.full(100, response.state("y")[0][0]), response.state("y")[0]])
    t = np.arange(y.size) * 1e-3
    u = np.where(t >= 0.1 - 1e-9, step, 0.0)
    y = y + noise * np.random.default_rng(0).standard_normal(y.size)
    return Log("step", t, {"u": u, "y": y})


def test_a_small_step_of_the_physical_drive_gives_its_linearisation() -> None:
    """A 5 mV step of the nonlinear physical drive (no noise): the linear structure's
    estimates are the linearisation at rest of :func:`ehsd.model.derivation.derive` within
    1 % (the valve's flow is nearly linear this close to its null), from the nominal drive
    30 % off."""
    from ehsd.model.derivation import derive
    from ehsd.model.physical_presets import physical_preset

    nominal = physical_preset("paper")
    physical = nominal.replace(beta_e=0.7 * nominal.beta_e, m=1.3 * nominal.m)
    true = derive(physical).drive
    fit = fit_linear(_start(FREE, 1.3), NONLINEAR_LINK, [_nonlinear_log(physical, 0.005)], FREE)
    expected = np.array([float(getattr(true, n)) for n in FREE])
    assert np.all(np.abs(fit.values / expected - 1) < 0.01), dict(
        zip(FREE, fit.values / expected, strict=True)
    )


@pytest.mark.parametrize(("coulomb", "explained"), [(0.0, True), (300.0, False)])
def test_a_drive_with_friction_fitted_by_the_linear_structure_is_a_poor_fit(
    coulomb: float, explained: bool
) -> None:
    """A 50 mV step of the nonlinear physical drive (the current far below I_max, 1 µm of
    sensor noise): without friction the linear structure explains it; with 300 N of
    Coulomb friction the residuals are correlated and the verdict says so.  (At 0.1 V
    the frictionless drive's valve is already far enough from its null for a few
    cross-correlation lags to leave their band.)"""
    from ehsd.model.derivation import derive
    from ehsd.model.physical_presets import physical_preset

    physical = physical_preset("paper").replace(F_c=coulomb, F_s=1.5 * coulomb)
    log = _nonlinear_log(physical, 0.05, noise=1e-6)
    fit = fit_linear(derive(physical).drive, NONLINEAR_LINK, [log], FREE)
    assert ("poor fit" in fit.verdict) is not explained, fit.verdict
    assert (fit.experiments[0] > 99.0) is explained


@pytest.mark.parametrize("intersample", ["zoh", "foh"])
def test_the_response_to_a_held_or_linear_command_is_the_references(intersample: str) -> None:
    """A held command against scipy's exact ZOH discretisation of the same closed loop
    (``cont2discrete`` + ``dlsim``), a linear one against python-control's
    ``forced_response`` (linear between samples), on a random command: 1e-9 of the
    largest position."""
    import control as ct
    from scipy import signal

    from ehsd.identification.linear import response

    t = np.arange(2000) * 1e-3
    u = np.random.default_rng(5).uniform(-1, 1, t.size)
    ss = ehsd.closed_loop(DRIVE, LINK)
    A, B, C = ss.A[0], ss.B[0][:, None], ss.C[0][None, :]
    if intersample == "zoh":
        discrete = signal.cont2discrete((A, B, C, np.zeros((1, 1))), 1e-3, method="zoh")
        _, expected, _ = signal.dlsim((*discrete[:4], 0.001), u, t)
    else:
        expected = ct.forced_response(ct.ss(A, B, C, 0), t, u).outputs
    got = response(DRIVE, LINK, t, u, intersample)
    assert np.max(np.abs(np.ravel(got) - np.ravel(expected))) < 1e-9 * np.max(np.abs(expected))


def test_excluded_samples_do_not_count() -> None:
    """A noiseless log with 50 samples corrupted by 1 mm: left out, the fit is exact again
    (1e-6); counted, it is not."""
    log = _log(7, 4.0, 0.0)
    y = log.y.copy()
    bad = np.zeros(y.size, bool)
    bad[1200:1250] = True
    y[bad] += 1e-3
    corrupted = Log("corrupted", log.t, {"u": log.u, "y": y})
    true = np.array([float(getattr(DRIVE, n)) for n in FREE])
    left_out = fit_linear(_start(FREE, 1.2), LINK, [corrupted], FREE, exclude=[bad], starts=1)
    counted = fit_linear(_start(FREE, 1.2), LINK, [corrupted], FREE, starts=1)
    assert np.all(np.abs(left_out.values / true - 1) < 1e-6)
    assert np.max(np.abs(counted.values / true - 1)) > 1e-3


def _early(log: Log, delay: int) -> Log:
    """The log with its command ``delay`` samples early: the loop saw it that much later."""
    u = np.concatenate([log.u[delay:], np.full(delay, log.u[-1])])
    return Log(log.path, log.t, {"u": u, "y": log.y})


def test_a_known_delay_is_taken_out_exactly() -> None:
    """A noiseless log whose command reached the loop 3 samples late: with delay=3 the
    parameters to 1e-6; with none the fit is poor."""
    log = _early(_log(4, 4.0, 0.0), 3)
    true = np.array([float(getattr(DRIVE, n)) for n in FREE])
    fit = fit_linear(_start(FREE, 1.2), LINK, [log], FREE, delay=3)
    assert np.all(np.abs(fit.values / true - 1) < 1e-6) and fit.delay == 3
    assert "poor fit" in fit_linear(_start(FREE, 1.2), LINK, [log], FREE, starts=1).verdict
