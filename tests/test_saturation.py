"""Where the linear study holds (issue 10, section 3), against closed forms.

* the uncorrected block's command peaks at t = 0+ at k_eb ΔU: its linear range is
  I_max / k_eb;
* a real PD link's command peaks at its derivative kick k_eb (T/T_in) ΔU (issue 10:
  ΔU = I_max T_in / (k_eb T)); an ideal PD's is an impulse: no linear range;
* at the paper's 27 V both drives are rate-limited at the plateau velocity, so the
  physical speed-up is about 1, far below the linear one.
"""

from __future__ import annotations

import math

import pytest

from ehsd.design.saturation import amplitude_study, linear_range
from ehsd.model.links import NoLink, RealPD
from ehsd.model.physical import derive, physical_preset

PAPER = physical_preset("paper")
DRIVE = derive(PAPER).drive


def test_linear_range_of_the_uncorrected_block_is_i_max_over_k_eb():
    assert linear_range(PAPER, NoLink()) == pytest.approx(
        float(PAPER.I_max) / float(PAPER.k_eb), rel=1e-6
    )


@pytest.mark.parametrize("T_in_over_T_min", [0.1, 0.3])
def test_linear_range_of_a_real_pd_is_its_derivative_kick(T_in_over_T_min):
    T_in = T_in_over_T_min * float(DRIVE.T_min)
    link = RealPD(k=5.3, T=0.05, T_in=T_in)
    # the command at 0+ is k_eb (T/T_in) ΔU: the link's high-frequency gain
    assert linear_range(PAPER, link) == pytest.approx(
        float(PAPER.I_max) * T_in / (float(PAPER.k_eb) * 0.05), rel=1e-6
    )


def test_an_ideal_pd_has_no_linear_range():
    assert linear_range(PAPER, RealPD(k=6.0, T=0.04, T_in=0.0)) == 0.0


def test_the_paper_step_is_rate_limited_with_and_without_the_link():
    link = RealPD(k=5.3, T=0.05, T_in=0.1 * float(DRIVE.T_min))
    a = amplitude_study(PAPER, DRIVE, link, points=7)
    # the tiny step is linear for the uncorrected drive: its figures hold there
    assert a.holds_baseline > a.steps[0]
    assert a.holds_corrected < a.configured
    # the slew: Δy / plateau speed bounds the settling from below on the physical drive
    dy = 27.0 / float(PAPER.k_fb)
    v_plateau = float(a.baseline.peak_velocity[-1])
    assert float(a.baseline.settling_time[-1]) > 0.9 * dy / v_plateau
    assert a.physical_speedup == pytest.approx(1.0, abs=0.05)
    assert a.linear_speedup > 4.0
    assert "instead of the linear" in a.sentence()
    assert math.isfinite(a.record()["physical_speedup"])


def test_linear_range_leaves_the_command_that_holds_the_load():
    """A load held against leakage needs a current at rest, I_N x_0: the step has
    I_max - |I_N x_0| left, at k_eb per volt for the uncorrected block."""
    from ehsd.config.document import load_config
    from ehsd.model.physical import operating_point

    physical = load_config("examples/feed-drive.toml").physical
    held = float(physical.I_N) * float(operating_point(physical).x[0])
    assert held != 0.0
    want = (float(physical.I_max) - abs(held)) / float(physical.k_eb)
    assert linear_range(physical, NoLink()) == pytest.approx(want, rel=1e-6)
