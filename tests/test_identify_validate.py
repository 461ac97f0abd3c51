"""The validation of a fit (MATLAB's ``compare`` and ``resid``): the fit percentage and the
correlations against sums written out here, white residuals passing in about 99 % of
seeds, and coloured or input-correlated residuals called a poor fit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from ehsd.errors import ParameterError
from ehsd.identification.validate import Z99, fit_percent, residual_test


def test_fit_percent_is_one_minus_the_normalised_error() -> None:
    rng = np.random.default_rng(0)
    y = np.cumsum(rng.standard_normal(500))
    y_hat = y + 0.1 * rng.standard_normal(500)
    by_hand = 100 * (1 - np.sqrt(np.sum((y - y_hat) ** 2) / np.sum((y - np.mean(y)) ** 2)))
    assert fit_percent(y, y_hat) == pytest.approx(by_hand, rel=1e-12)
    assert fit_percent(y, -y + 2 * y.mean()) == pytest.approx(-100.0, rel=1e-12)
    with pytest.raises(ParameterError, match="y = 'constant'"):
        fit_percent(np.ones(5), np.ones(5))


def test_the_correlations_are_the_sums_of_their_definition() -> None:
    rng = np.random.default_rng(1)
    e = rng.standard_normal(300)
    u = rng.standard_normal(300)
    test = residual_test(e, u, lags=7)
    n = e.size
    ec, uc = e - e.mean(), u - u.mean()
    se, su = np.sqrt(np.mean(ec**2)), np.sqrt(np.mean(uc**2))
    for k in range(8):
        assert test.auto[k] == pytest.approx(
            sum(ec[t] * ec[t - k] for t in range(k, n)) / n / se**2, rel=1e-12
        )
    for i, k in enumerate(range(-7, 8)):
        s = sum(ec[t] * uc[t - k] for t in range(max(k, 0), min(n, n + k)))
        assert test.cross[i] == pytest.approx(s / n / (se * su), rel=1e-12, abs=1e-15)
    assert test.auto_band == pytest.approx(Z99 / np.sqrt(n))


def test_white_residuals_pass_in_about_99_percent_of_seeds() -> None:
    """With one lag of 25 allowed outside a 99 % band, white noise passes with probability
    0.99²⁵ + 25 · 0.01 · 0.99²⁴ = 0.974: 185 or more of 200 seeds."""
    passed = 0
    for seed in range(200):
        rng = np.random.default_rng(seed)
        test = residual_test(rng.standard_normal(2000), rng.standard_normal(2000))
        passed += test.white and test.independent
    assert passed >= 185


def test_coloured_residuals_are_a_poor_fit() -> None:
    rng = np.random.default_rng(2)
    e = signal.lfilter([1.0], [1.0, -0.5], rng.standard_normal(2000))  # AR(1), a = 0.5
    test = residual_test(e, rng.standard_normal(2000))
    assert not test.white and test.independent
    assert test.verdict.startswith("poor fit: ") and "autocorrelation lags" in test.verdict


def test_residuals_that_follow_the_input_are_a_poor_fit() -> None:
    """A dynamic the structure lacks: the residual carries the input through a lag."""
    rng = np.random.default_rng(3)
    u = rng.standard_normal(4000)
    e = signal.lfilter([0.3], [1.0, -0.9], u) + rng.standard_normal(4000)
    test = residual_test(e, u)
    assert not test.independent and "cross-correlation lags" in test.verdict


def test_the_cross_band_widens_when_both_are_coloured() -> None:
    """P = Σ r_e(k) r_u(k) is 1 when either signal is white and (1 + ab)/(1 − ab) for two
    AR(1) signals of poles a and b (9.53 for a = b = 0.9)."""
    rng = np.random.default_rng(4)
    n = 20000
    white = rng.standard_normal(n)
    slow_e = signal.lfilter([1.0], [1.0, -0.9], rng.standard_normal(n))
    slow_u = signal.lfilter([1.0], [1.0, -0.9], rng.standard_normal(n))
    assert residual_test(white, slow_u).cross_band == pytest.approx(Z99 / np.sqrt(n), rel=0.1)
    both = residual_test(slow_e, slow_u).cross_band
    assert both == pytest.approx(Z99 * np.sqrt(1.81 / 0.19 / n), rel=0.25)
