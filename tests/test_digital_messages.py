"""What ehsd says about the digital link (issue 22, "Messages that say the wrong thing").

* ``simulate --sample-time`` of an unstable sampled loop reports the sampled loop's poles in
  z (their count on or outside the unit circle and the list), not the continuous loop's
  (all stable), and for the ideal PD by Tustin says why: its pole at z = −1;
* ``tune --sample-time`` of the ideal PD by Tustin leaves T at 0 because every T > 0 is
  unstable: the limit of the discretisation, not a physical one;
* the sampling study gives the largest stable sample time beside the largest one within
  5 % of the settling time.

Every expected value is computed here independently of ehsd's sampled-data code: the
drive's plant built from python-control's blocks of Fig. 3 (in state space, block by
block), discretised with ``control.sample_system`` (ZOH), the link by
``control.sample_system`` (``tustin``, ``zoh``, ``backward_diff``) or, for the improper
ideal PD, ``scipy.signal.bilinear``; the loop closed in numpy and its poles by
``np.linalg.eigvals``.  The issue's own independent figures of the largest stable T_s of
the paper's real PD (k = 6, T = 0.04 s, T_in = 0.117 ms) are 18.6 ms (Tustin), 6.64 ms
(Tustin, one sample of delay) and 0.421 ms (ZOH-matched).
"""

from __future__ import annotations

import json
import math

import control as ct
import numpy as np
import pytest
import scipy.signal
from conftest import run

import ehsd

DRIVE = ehsd.preset("paper")
T_MIN = float(DRIVE.T_min)
K_FB = float(DRIVE.k_fb)
PAPER = (6.0, 0.04, 1.17e-4)  # k, T, T_in


def _plant() -> ct.StateSpace:
    """The drive from the held command [V] to y [m], block by block (no product of
    polynomials: the state space stays well scaled at a 1 µs sample time)."""
    p = DRIVE.as_dict()
    winding = ct.ss(ct.tf([p["k_eb"]], [p["T_cw"], 1.0]))
    amplifier = ct.ss(ct.tf([p["k_Qi"]], [p["T_2a"] ** 2, p["T_1a"], 1.0]))
    F, T_c, zeta_c = p["F"], p["T_c"], p["zeta_c"]
    cylinder = ct.ss(ct.tf([1.0], [F * T_c**2, F * 2 * zeta_c * T_c, F, 0.0]))
    return cylinder * amplifier * winding


PLANT = _plant()


def _link(k: float, T: float, T_in: float, ts: float, method: str) -> ct.StateSpace:
    if T_in == 0.0 and method == "tustin":  # the ideal PD (improper): s -> 2(z-1)/(T_s(z+1))
        bz, az = scipy.signal.bilinear([T, k], [1.0], fs=1.0 / ts)
        return ct.ss(ct.tf(bz, az, ts))
    if T_in == 0.0:  # backward Euler, s -> (z - 1)/(T_s z): ((k + T/T_s) z - T/T_s)/z
        assert method == "backward-euler"
        return ct.ss(ct.tf([k + T / ts, -T / ts], [1.0, 0.0], ts))
    name = {"tustin": "tustin", "zoh": "zoh", "backward-euler": "backward_diff"}[method]
    return ct.sample_system(ct.ss(ct.tf([T, k], [T_in, 1.0])), ts, name)


def _poles(
    ts: float, k: float, T: float, T_in: float, method: str = "tustin", delay: bool = False
) -> np.ndarray:
    """The sampled loop's poles: x⁺ = Φx + Γw, w = C_l x_l + D_l e, e = ΔU − k_fb y."""
    P = ct.sample_system(PLANT, ts, "zoh")
    L = _link(k, T, T_in, ts, method)
    Al, Bl, Cl, Dl = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (L.A, L.B, L.C, L.D))
    if Al.size == 0:
        Al, Bl, Cl = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0))
    if delay:  # q⁺ = C_l x_l + D_l e, w = q
        m = Al.shape[0]
        Al = np.block([[Al, np.zeros((m, 1))], [Cl, np.zeros((1, 1))]])
        Bl = np.vstack([Bl, Dl])
        Cl = np.hstack([np.zeros((1, m)), np.ones((1, 1))])
        Dl = np.zeros((1, 1))
    Ap, Bp, Cp = (np.asarray(m, dtype=float) for m in (P.A, P.B, P.C))
    F = np.block([[Ap - K_FB * Bp @ Dl @ Cp, Bp @ Cl], [-K_FB * Bl @ Cp, Al]])
    return np.linalg.eigvals(F)


def _radius(ts: float, *args: float | str | bool, **kw: str | bool) -> float:
    return float(np.abs(_poles(ts, *args, **kw)).max())  # type: ignore[arg-type]


# ------------------------------------------------------------------ simulate: the z poles


@pytest.mark.parametrize("ts_text", ["1 us", "100 us", "1 ms"])
def test_simulate_reports_the_sampled_loops_poles_when_it_is_unstable(
    ts_text: str, capsys: pytest.CaptureFixture[str]
) -> None:
    ts = {"1 us": 1e-6, "100 us": 1e-4, "1 ms": 1e-3}[ts_text]
    expected = _poles(ts, 6.0, 0.04, 0.0)
    # the ideal PD's Tustin pole at z = -1 stays on the unit circle (to 1e-5 at 1 ms)
    assert np.min(np.abs(expected + 1.0)) < 1e-4
    on_or_outside = int(np.sum(np.abs(expected) >= 1.0 - 1e-9))
    assert on_or_outside == 1
    status, out, _ = run(capsys, "simulate", "--sample-time", ts_text, "--json")
    assert status == 0
    record = json.loads(out)
    assert record["stable"] is False
    mine = np.array([complex(re, im) for re, im in record["sampled_poles"]])
    assert mine.size == expected.size
    for z in expected:  # every independent pole is one of ehsd's
        assert np.min(np.abs(mine - z)) < 1e-9, (z, mine)
    assert record["sampled_unstable_poles"] == on_or_outside
    assert record["rings_at_nyquist"] is True
    status, out, _ = run(capsys, "simulate", "--sample-time", ts_text)
    assert status == 0
    # not the continuous loop's count (0: all its poles are stable)
    assert "0 closed-loop pole(s) in the right half-plane" not in out
    assert f"the sampled loop has {on_or_outside} pole(s) on or outside the unit circle" in out
    assert "discretised by Tustin has a pole at z = −1" in out
    assert "--T-in" in out and "--discretisation backward-euler" in out
    assert "Sampled loop's poles (z)" in out and "|z|" in out


def test_simulate_says_up_to_which_sample_time_the_loop_is_stable(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The real PD sampled at 30 ms: one pole outside, found independently; the largest
    stable sample time is bracketed by the independent spectral radius."""
    expected = _poles(30e-3, *PAPER)
    outside = int(np.sum(np.abs(expected) >= 1.0))
    assert outside == 1
    status, out, _ = run(
        capsys, "simulate", "--T-in", "0.117 ms", "--sample-time", "30 ms", "--json"
    )
    assert status == 0
    record = json.loads(out)
    assert record["sampled_unstable_poles"] == outside
    assert record["rings_at_nyquist"] is False
    limit = record["stable_up_to"]
    assert _radius(limit * (1 - 1e-6), *PAPER) < 1.0 < _radius(limit * (1 + 1e-6), *PAPER)
    assert limit == pytest.approx(18.6e-3, rel=3e-3)
    status, out, _ = run(capsys, "simulate", "--T-in", "0.117 ms", "--sample-time", "30 ms")
    assert status == 0
    assert "the sampled loop has 1 pole(s) on or outside the unit circle" in out
    assert f"stable for every T_s up to {limit:.4g} s: shorten --sample-time" in out
    assert "z = −1" not in out


# ------------------------------------------------------------------ tune: T = 0 by Tustin


@pytest.mark.slow
def test_tune_says_the_ideal_pds_T_is_held_at_0_by_the_discretisation(
    capsys: pytest.CaptureFixture[str],
) -> None:
    status, out, _ = run(capsys, "tune", "--sample-time", "100 us")
    assert status == 0
    assert "at its physical limit: T = 0" not in out
    assert "at the limit of the discretisation, not a physical one: T = 0" in out
    assert "z = −1" in out
    # the claim, checked independently at the tuned k: every T > 0 leaves the loop on
    # (or outside) the unit circle
    k = next(float(line.split()[1]) for line in out.splitlines() if line.split()[:1] == ["k"])
    assert 0 < k < 27.2
    for T in np.geomspace(1e-6, 0.159, 7):
        assert _radius(1e-4, k, float(T), 0.0) >= 1.0 - 1e-9, T


def test_discretisation_limited_only_for_the_ideal_pd_by_tustin() -> None:
    from ehsd.cli.digital import discretisation_limited
    from ehsd.design.sampling import Sampling

    bounds = {"T": (0.0, 0.159)}
    ideal = ehsd.RealPD(k=2.0, T=0.0)
    assert discretisation_limited(DRIVE, ideal, Sampling(1e-4), ["T"], bounds) == ["T"]
    # backward Euler realises it, and so does an inertia: T > 0 is then stable
    assert (
        discretisation_limited(DRIVE, ideal, Sampling(1e-4, "backward-euler"), ["T"], bounds) == []
    )
    real = ehsd.RealPD(k=2.0, T=0.0, T_in=1.17e-4)
    assert discretisation_limited(DRIVE, real, Sampling(1e-4), ["T"], bounds) == []
    assert _radius(1e-4, 2.0, 0.01, 0.0, "backward-euler") < 1.0  # independently
    assert _radius(1e-4, 2.0, 0.01, 1.17e-4) < 1.0


# ------------------------------------------------------------------ the largest stable T_s


@pytest.mark.parametrize(
    ("method", "delay", "issue"),
    [("tustin", False, 18.6e-3), ("tustin", True, 6.64e-3), ("zoh", False, 0.421e-3)],
    ids=["tustin", "tustin-delay", "zoh"],
)
def test_the_largest_stable_sample_time_is_exact(method: str, delay: bool, issue: float) -> None:
    from ehsd.design.sampling import stability_limit

    limit, inside = stability_limit(
        DRIVE, ehsd.RealPD(k=6.0, T=0.04, T_in=1.17e-4), method=method, delay=delay
    )
    assert inside
    assert limit == pytest.approx(issue, rel=3e-3)
    args = (*PAPER, method)
    # the crossing itself, to 1e-6 relative, by the independent spectral radius
    below = _radius(limit * (1 - 1e-6), *args, delay=delay)
    above = _radius(limit * (1 + 1e-6), *args, delay=delay)
    assert below < 1.0 < above
    # and the first one: stable at every sample time of an independent scan below it
    scan = np.geomspace(0.01 * T_MIN, limit * (1 - 1e-6), 80)
    assert all(_radius(float(ts), *args, delay=delay) < 1.0 for ts in scan)


def test_the_sampling_study_gives_both_limits() -> None:
    from ehsd.design.sampling import sampling_study

    link = ehsd.RealPD(k=6.0, T=0.04, T_in=1.17e-4)
    grid = np.geomspace(0.01 * T_MIN, 2 * T_MIN, 9)
    s = sampling_study(DRIVE, link, grid)
    assert 0 < s.threshold < s.stable_limit
    assert _radius(s.stable_limit * (1 - 1e-6), *PAPER) < 1.0
    assert _radius(s.stable_limit * (1 + 1e-6), *PAPER) > 1.0
    record = s.to_dict()
    assert record["stable_limit"] == s.stable_limit and record["stable_within_range"] is True
    text = s.sentence()
    assert f"up to T_s = {s.threshold * 1e3:.3g} ms" in text  # within 5 %
    assert f"stays stable up to T_s = {s.stable_limit * 1e3:.3g} ms" in text
    assert "largest stable sample time" in text
    zoh = sampling_study(DRIVE, link, grid, method="zoh")
    assert _radius(zoh.stable_limit * (1 - 1e-6), *PAPER, "zoh") < 1.0
    assert _radius(zoh.stable_limit * (1 + 1e-6), *PAPER, "zoh") > 1.0
    assert zoh.threshold < 1.17e-4 < zoh.stable_limit < s.stable_limit
    assert "usable only for T_s well below its inertia T_in = 0.117 ms" in zoh.sentence()
    assert "well below its inertia" not in text
    assert math.isfinite(zoh.threshold)
