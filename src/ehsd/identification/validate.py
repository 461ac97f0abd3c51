"""Does the structure explain the data?  The checks of MATLAB's ``compare`` and ``resid``.

:func:`fit_percent` is ``compare``'s fit, 100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖): 100 % for a
perfect prediction, 0 % for the mean, negative for worse.  :func:`residual_test` is
``resid``'s: the residuals' autocorrelation at lags 1 … M and their cross-correlation
with the input at lags −M … M, each against its 99 % band.  Residuals that are white and
uncorrelated with the input (every lag inside its band, up to the 1 % that fall outside
by chance) say that the structure has taken from the data all it can explain; a
structure that misses dynamics the drive has (friction, a mode) leaves them correlated,
and the verdict says so instead of giving numbers.

The bands are the asymptotic ones (Ljung, *System Identification*, 2nd ed., 1999,
sec. 16.6): ±z/√N for the normalised autocorrelation of white residuals, and
±z·√(P/N) for the cross-correlation, with P = Σₖ rₑ(k) rᵤ(k) the sum over all lags of
the products of the two normalised autocorrelations (the input's own colour widens it),
z = 2.576 for 99 %.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ehsd.errors import ParameterError
from ehsd.model.records import FloatArray

__all__ = ["Z99", "ResidualTest", "fit_percent", "residual_test"]

#: The two-sided 99 % quantile of the normal distribution.
Z99 = 2.5758293035489004


def fit_percent(y: FloatArray, y_hat: FloatArray) -> float:
    """MATLAB ``compare``'s fit [%]: 100 (1 − ‖y − ŷ‖ / ‖y − ȳ‖).

    Examples
    --------
    >>> import numpy as np
    >>> y = np.array([0.0, 1.0, 2.0, 3.0])
    >>> fit_percent(y, y), fit_percent(y, np.full(4, 1.5))
    (100.0, 0.0)
    """
    y = np.asarray(y, dtype=float)
    y_hat = np.asarray(y_hat, dtype=float)
    if y.shape != y_hat.shape or y.size < 2:
        raise ParameterError("y_hat", f"shape {y_hat.shape}", f"shape {y.shape}, as y's")
    spread = float(np.linalg.norm(y - y.mean()))
    if spread == 0.0:
        raise ParameterError("y", "constant", "a measured signal that varies")
    return 100.0 * (1.0 - float(np.linalg.norm(y - y_hat)) / spread)


@dataclass(frozen=True)
class ResidualTest:
    """The result of :func:`residual_test`.

    Attributes
    ----------
    lags
        The lags of the autocorrelation, 0 … M [samples].
    auto
        The residuals' normalised autocorrelation at ``lags`` (1 at lag 0).
    auto_band
        Its 99 % band (±) for white residuals.
    cross_lags
        The lags of the cross-correlation, −M … M (positive: the input before the
        residual).
    cross
        The normalised cross-correlation of the residuals with the input.
    cross_band
        Its 99 % band (±).
    auto_outside, cross_outside
        How many lags (of 1 … M, and of −M … M) lie outside their band.
    white, independent
        Whether the residuals pass as white, and as uncorrelated with the input: at most
        the lags that fall outside a 99 % band by chance (1 %, and at least one).
    """

    lags: FloatArray
    auto: FloatArray
    auto_band: float
    cross_lags: FloatArray
    cross: FloatArray
    cross_band: float
    auto_outside: int
    cross_outside: int
    white: bool
    independent: bool

    @property
    def verdict(self) -> str:
        """One sentence: whether the structure explains the data."""
        if self.white and self.independent:
            return (
                "the residuals are white and uncorrelated with the input: the structure "
                "explains the data"
            )
        parts = []
        if not self.white:
            parts.append(f"{self.auto_outside} of {self.lags.size - 1} autocorrelation lags")
        if not self.independent:
            parts.append(f"{self.cross_outside} of {self.cross_lags.size} cross-correlation lags")
        return (
            "poor fit: " + " and ".join(parts) + " lie outside their 99 % band: the structure "
            "misses dynamics of the drive (friction, a mode, a delay), its numbers do not hold"
        )


def residual_test(residual: FloatArray, u: FloatArray, lags: int = 25) -> ResidualTest:
    """MATLAB ``resid``'s test of the residuals ``residual`` of a fit to the input ``u``.

    Parameters
    ----------
    residual, u
        The residuals (measured minus simulated) and the input, at the same samples.
    lags
        M, the largest lag [samples].

    Returns
    -------
    ResidualTest
        The correlations, their bands and the verdict.
    """
    e = np.asarray(residual, dtype=float)
    x = np.asarray(u, dtype=float)
    n = e.size
    if x.shape != e.shape:
        raise ParameterError("u", f"shape {x.shape}", f"shape {e.shape}, as the residuals'")
    if not 1 <= lags < n // 2:
        raise ParameterError("lags", lags, f"a whole number from 1 to {n // 2 - 1}")
    e = e - e.mean()
    x = x - x.mean()
    se, sx = float(np.sqrt(e @ e / n)), float(np.sqrt(x @ x / n))
    if se == 0.0 or sx == 0.0:
        raise ParameterError("residual" if se == 0.0 else "u", "constant", "a signal that varies")
    auto = np.array([e[k:] @ e[: n - k] / n for k in range(lags + 1)]) / se**2
    # the cross-correlation: r_eu(k) = E[e(t) u(t − k)], k = −M … M
    ks = np.arange(-lags, lags + 1)
    cross = np.array([(e[k:] @ x[: n - k] if k >= 0 else e[: n + k] @ x[-k:]) / n for k in ks]) / (
        se * sx
    )
    # P = Σ over all lags of r_e(k) r_u(k), both normalised (their whole sums, both sides)
    r_e = np.correlate(e, e, mode="full") / (n * se**2)
    r_u = np.correlate(x, x, mode="full") / (n * sx**2)
    p = float(r_e @ r_u)
    auto_band = Z99 / np.sqrt(n)
    cross_band = Z99 * np.sqrt(max(p, 0.0) / n)
    auto_out = int(np.sum(np.abs(auto[1:]) > auto_band))
    cross_out = int(np.sum(np.abs(cross) > cross_band))
    allowed_auto = max(1, int(np.ceil(0.01 * lags)))
    allowed_cross = max(1, int(np.ceil(0.01 * ks.size)))
    return ResidualTest(
        lags=np.arange(lags + 1, dtype=float),
        auto=auto,
        auto_band=float(auto_band),
        cross_lags=ks.astype(float),
        cross=cross,
        cross_band=float(cross_band),
        auto_outside=auto_out,
        cross_outside=cross_out,
        white=auto_out <= allowed_auto,
        independent=cross_out <= allowed_cross,
    )
