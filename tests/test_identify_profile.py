"""Profile-likelihood intervals: each bound is where the F test of holding the parameter
there, the others refitted from scratch, reaches its 95 % quantile; where the model is
nearly linear in the parameters over the interval they are the Wald intervals; and
``profile="auto"`` picks the wide ones."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats
from test_identify_linear import DRIVE, FREE, LINK, _log, _start

import ehsd
from ehsd.identification.linear import fit_linear


@pytest.fixture(scope="module")
def short() -> ehsd.Identification:
    """A short noisy log: wide intervals for the valve's parameters."""
    log = _log(11, 1.0, 3e-5, 1e-6)
    return ehsd.identify([log], ehsd.Config(drive=_start(FREE, 1.1), link=LINK), free=FREE)


def test_each_bound_is_where_the_f_test_reaches_its_quantile(short: ehsd.Identification) -> None:
    """Held at a profile bound, T_1a's fit (the others refitted from the configured start)
    has (RSS_j − RSS)/(RSS/dof) = F₁,dof(0.95), to the 0.1 % of the Wald width the bound is
    found to.  One start: held there, the interchanged labelling of the valve's and the
    cylinder's factors has a basin of its own, which the profile of this labelling leaves
    out (as the fit does)."""
    log = _log(11, 1.0, 3e-5, 1e-6)
    full = fit_linear(_start(FREE, 1.1), LINK, [log], FREE)
    assert "T_1a" in short.profiled
    j = short.names.index("T_1a")
    others = tuple(n for n in FREE if n != "T_1a")
    quantile = float(stats.f.ppf(0.95, 1, full.dof))
    for bound in (float(short.profile_low[j]), float(short.profile_high[j])):  # type: ignore[index]
        start = _start(FREE, 1.1)
        held = fit_linear(start.replace(T_1a=bound), LINK, [log], others, starts=1, around=start)
        statistic = (held.rss - full.rss) / (full.rss / full.dof)
        assert statistic == pytest.approx(quantile, rel=0.01), (bound, statistic, quantile)


def test_auto_profiles_the_wide_and_leaves_the_narrow(short: ehsd.Identification) -> None:
    half = 0.5 * (short.high - short.low) / short.values
    expected = {n for n, h in zip(short.names, half, strict=True) if h > 0.1}
    assert set(short.profiled) == expected and expected
    assert "k_fb" not in short.profiled


def test_where_the_model_is_nearly_linear_the_profile_is_the_wald_interval() -> None:
    """A long, quiet log (every Wald interval within ±0.5 %): both intervals agree to 2 %
    of their width."""
    log = _log(12, 6.0, 1e-7)
    result = ehsd.identify(
        [log], ehsd.Config(drive=_start(FREE, 1.1), link=LINK), free=FREE, profile="all"
    )
    assert set(result.profiled) == set(FREE)
    width = result.high - result.low
    assert np.all(np.abs(result.profile_low - result.low) < 0.02 * width)  # type: ignore[operator]
    assert np.all(np.abs(result.profile_high - result.high) < 0.02 * width)  # type: ignore[operator]


def test_a_parameter_the_data_cannot_bound_is_unbounded() -> None:
    """k_eb with k_Qi and F free: only k_eb·k_Qi/F counts, so holding k_eb anywhere in
    the search box costs nothing: its profile interval is the whole box, unbounded."""
    log = _log(13, 2.0, 1e-6)
    free = ("k_eb", "k_Qi", "F", "T_c")
    result = ehsd.identify([log], ehsd.Config(drive=DRIVE, link=LINK), free=free, profile=["k_eb"])
    j = result.names.index("k_eb")
    assert result.profile_low[j] == 0.0 and math.isinf(result.profile_high[j])  # type: ignore[index]
    assert result.to_dict()["profile"]["k_eb"] == [None, None]
