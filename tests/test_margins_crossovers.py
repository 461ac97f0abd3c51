"""Margins of loops with several gain and phase crossovers, against python-control.

A lightly damped cylinder (ζ_c of a few thousandths) makes the open loop's magnitude peak
at the resonance 1/T_c: where the peak just rises above 0 dB, the loop has two more gain
crossovers a fraction of a percent apart, the nearest of the three to instability.  The
loop is built here from the blocks of Fig. 2 with ``control.tf`` (broken where
:mod:`ehsd.compute.frequency` breaks it: at the point where the series path and an
additional feedback meet), and ``control.stability_margins(..., returnall=True)`` lists
every crossover from the roots of polynomials, with no grid.  ehsd must report the
margins python-control would choose: the smallest ``|GM_dB|`` and the smallest ``|PM|``
modulo 360°.

Every kind of correcting link of :data:`ehsd.model.links.LINK_TYPES` has a case.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from conftest import PAPER, ct_blocks

import ehsd
from ehsd.model.links import LINK_TYPES

#: One link of every kind (their gains and feedbacks mild: the resonance stays light).
EXAMPLES: dict[str, ehsd.Link] = {
    "none": ehsd.NoLink(),
    "ideal-pd": ehsd.IdealPD(k=2.0, T=0.004),
    "real-pd": ehsd.RealPD(k=2.0, T=0.004, T_in=5e-4),
    "lead-lag": ehsd.LeadLag(k=2.0, T_1=0.05, T_2=0.005),
    "lag": ehsd.Lag(k=2.0, T=0.002),
    "pid": ehsd.PID(k_p=2.0, k_i=5.0, k_d=0.002, T_f=5e-4),
    "acceleration-fb": ehsd.AccelerationFeedback(k_a=2e-4, T_a=5e-4, k=2.0),
    "acceleration-fb-current": ehsd.AccelerationFeedbackCurrent(k_a=2e-4, T_a=5e-4, k=2.0),
    "velocity-fb": ehsd.VelocityFeedback(k_v=0.2, T_v=1e-3, k=2.0),
    "bypass-leakage": ehsd.BypassLeakage(C_b=1e-13, k=2.0),
    "dynamic-leakage": ehsd.DynamicLeakage(K_d=1e-12, T_d=0.005, k=2.0),
    "elastic-support": ehsd.ElasticSupport(k_s=1e11, k=2.0),
    "spool-damper": ehsd.SpoolDamper(zeta_d=0.01, mu_d=0.1, k=2.0),
    "pressure-feedback": ehsd.PressureFeedback(k_p=1e-11, T_p=2e-3, k=2.0),
}

#: The lightly damped drive: the paper's with ζ_c = 0.004, a mass for the hydraulics and a
#: faster winding (T_cw = 1 ms: the phase at the resonance 1/T_c is about −230°, so the
#: crossovers at its peak are the nearest to instability, not the one at low frequency).
LIGHT = {**PAPER, "zeta_c": 0.004, "T_cw": 1e-3, "m": 690.0}

#: How far the resonance peak of |L| rises above 0 dB [dB]: its two crossovers are
#: about 2·0.076·ζ_c ≈ 0.06 % apart in ω, a twentieth of the default grid's step.
PEAK_DB = 0.05


def _ct_loop(drive: ehsd.DriveParameters, link: ehsd.Link) -> ct.TransferFunction:
    """``L(s)`` from the blocks: the path from the loop's break point round to it.

    With an additional feedback ``u_f = (N_f/D_f)·y`` at the input, ``L = G·(k_fb + W_f)``;
    at the winding's current, ``L = W_amp·W_cyl·k_eb·(k_fb·W_c·W_cw + W_f)``; at the
    cylinder's flow, ``L = W_cyl·(k_eb·k_Qi·k_fb·W_c·W_cw·W_amp/k_Qi + W_f)``.
    """
    d0 = link.drive_for(drive)  # a hydromechanical correction changes the drive's blocks
    b = ct_blocks(d0, link)
    W_c, W_cw, W_amp, W_cyl = b["W_c"], b["W_cw"], b["W_amp"], b["W_cyl"]
    d = {"k_eb": b["k_eb"], "k_fb": b["k_fb"]}
    n_f, d_f = link.feedback_polynomials(d0)
    W_f = ct.tf(np.ravel(n_f).astype(float).tolist(), np.ravel(d_f).astype(float).tolist())
    if link.point == "input":
        return d["k_eb"] * W_c * W_cw * W_amp * W_cyl * (d["k_fb"] + W_f)
    if link.point == "current":
        return W_amp * W_cyl * d["k_eb"] * (d["k_fb"] * W_c * W_cw + W_f)
    assert link.point == "flow"
    return W_cyl * (d["k_eb"] * d["k_fb"] * W_c * W_cw * W_amp + W_f)


def _peak_db(drive: ehsd.DriveParameters, link: ehsd.Link) -> float:
    """The largest |L| [dB] within ±5 % of the resonance 1/T_c (a 10⁻⁵-fine grid)."""
    w0 = 1.0 / float(link.drive_for(drive).T_c)
    w = w0 * np.linspace(0.95, 1.05, 10001)
    mag = np.abs(_ct_loop(drive, link)(1j * w))
    return float(20 * np.log10(mag.max()))


def _light_drive(link: ehsd.Link) -> ehsd.DriveParameters:
    """The lightly damped drive with k_eb set so that the resonance peak of |L| is
    :data:`PEAK_DB` above 0 dB (|L| ∝ k_eb but for a feedback at the flow: iterated)."""
    k_eb = LIGHT["k_eb"]
    for _ in range(30):
        drive = ehsd.DriveParameters(**{**LIGHT, "k_eb": k_eb})
        off = _peak_db(drive, link) - PEAK_DB
        if abs(off) < 1e-3:
            return drive
        k_eb *= 10 ** (-off / 20)
    raise AssertionError(f"no k_eb puts the peak at {PEAK_DB} dB")


def _wrap(deg: float | np.ndarray) -> np.ndarray:
    """Into [−180°, 180°), as python-control reports the phase margin."""
    return np.remainder(np.asarray(deg, dtype=float) + 180.0, 360.0) - 180.0


def _check(
    drive: ehsd.DriveParameters, link: ehsd.Link, gain_crossovers: int
) -> tuple[float, float]:
    """ehsd's margins are python-control's nearest ones, of at least ``gain_crossovers``;
    returns python-control's chosen ``(ω_gc, ω_pc)`` (NaN without a phase crossover)."""
    gm, pm, _sm, wpc, wgc, _wms = ct.stability_margins(_ct_loop(drive, link), returnall=True)
    gm, pm, wpc, wgc = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (gm, pm, wpc, wgc))
    assert wgc.size >= gain_crossovers, f"the case lost its crossovers: {wgc}"
    m = ehsd.margins(drive, link)
    i = int(np.argmin(np.abs(_wrap(pm))))
    assert float(_wrap(float(m.phase_margin_deg))) == pytest.approx(_wrap(pm[i]), abs=1e-6)
    assert float(m.gain_crossover) == pytest.approx(wgc[i], rel=1e-8)
    if gm.size == 0:
        assert math.isinf(float(m.gain_margin_db))
    else:
        gm_db = 20 * np.log10(gm)
        j = int(np.argmin(np.abs(gm_db)))
        assert float(m.gain_margin_db) == pytest.approx(gm_db[j], abs=1e-6)
        assert float(m.phase_crossover) == pytest.approx(wpc[j], rel=1e-8)
        return float(wgc[i]), float(wpc[j])
    return float(wgc[i]), math.nan


def test_every_kind_has_a_case() -> None:
    """A kind added to the registry needs a case here."""
    assert set(EXAMPLES) == set(LINK_TYPES)


@pytest.mark.reference
@pytest.mark.parametrize("kind", list(EXAMPLES))
def test_margin_at_a_narrow_resonance_peak(kind: str) -> None:
    """The resonance peak just above 0 dB adds two gain crossovers ~0.06 % apart in ω
    (narrower than a step of the dense grid): the phase margin is read at one of them,
    not at the far crossover at low frequency."""
    link = EXAMPLES[kind]
    drive = _light_drive(link)
    w_gc, _ = _check(drive, link, 3)
    # the case's premise: the nearest crossover is one at the peak
    assert w_gc == pytest.approx(1.0 / float(link.drive_for(drive).T_c), rel=0.02)


@pytest.mark.reference
def test_phase_margin_is_chosen_modulo_360() -> None:
    """A lagging link on a lightly damped drive: three gain crossovers, the continuous
    phase below −360° at the last (PM −271.8°, 88.2° from −1 once wrapped, nearer than
    the +97.7° of the first crossover): python-control's choice, of the wrapped values."""
    drive = ehsd.DriveParameters(
        **{**PAPER, "zeta_c": 0.0019015, "T_c": 9.228683e-4, "T_cw": 2.2769301e-3}
    )
    link = ehsd.LeadLag(k=1.354077, T_1=0.1397697, T_2=0.01984282)
    _check(drive, link, 3)
    assert float(ehsd.margins(drive, link).phase_margin_deg) < -180.0  # continuous value
