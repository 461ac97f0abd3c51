"""Frequency-domain analysis: open and closed loop, stability margins, bandwidth, Bode data.

Sources:

* **python-control** 0.10.2: ``control.frequency_response`` / evaluation of a
  ``TransferFunction`` (``control/lti.py``), ``control.stability_margins``
  (``control/margins.py``: ``gm`` a ratio, ``pm`` wrapped into [−180°, 180°), ``wpc`` the
  phase crossover, ``wgc`` the gain crossover; of several crossovers the smallest
  ``|log gm|`` and ``|pm|``) and ``control.bandwidth`` (``control/lti.py``: first frequency
  where the gain drops by ``dbdrop`` dB, −3 dB by default; ehsd's default is the
  half-power level −3.0103 dB, compared with ``dbdrop`` set to it).  The loop is built here from
  the block transfer functions of Fig. 3 of the paper (V. Sokolov, O. Krol, O. Stepanova,
  "Choice of Correcting Link for Electrohydraulic Servo Drive of Technological
  Equipment") as products of ``control.tf`` objects, independently of ``ehsd``.
* **Closed forms**: the integrator with one lag :math:`L = D/(s(Ts+1))` has
  :math:`\\omega_{gc}^2 = (\\sqrt{1+4D^2T^2}-1)/(2T^2)`,
  :math:`PM = 90° - \\arctan(\\omega_{gc}T)` and the closed loop :math:`D/(Ts^2+s+D)`
  whose half-power frequency solves :math:`(D-T\\omega^2)^2 + \\omega^2 = 2D^2`; the pure
  integrator :math:`L = D/s` has :math:`\\omega_{gc} = D`, :math:`PM = 90°`.
* **The Nyquist criterion** for these minimum-phase loops: the closed loop is stable
  exactly when both margins are positive.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from conftest import PAPER, ct_forward_path, random_drive, rel_err

import ehsd
from ehsd import PID, LeadLag, NoLink, RealPD
from ehsd.compute.frequency import (
    HALF_POWER_DB,
    Margins,
    _Polynomial,
    _refine,
    bandwidth,
    bode_data,
    closed_loop_response,
    margins,
    open_loop_response,
)

DRIVE = ehsd.preset("paper")

#: The links of the brief, on the paper's drive.
LINKS: list[ehsd.Link] = [
    NoLink(),
    RealPD(k=6, T=0.04),
    RealPD(k=3, T=0.02, T_in=5e-4),
    LeadLag(k=2, T_1=0.05, T_2=0.005),
    PID(k_p=2, k_i=5, k_d=0.01, T_f=1e-3),
]

OMEGA = np.logspace(-1, 5, 50)


def _ct_loop(drive: ehsd.DriveParameters, link: ehsd.Link) -> tuple[ct.TransferFunction, float]:
    """The forward path ``G`` of Fig. 3 from block transfer functions, and ``k_fb``.

    ``L = G·k_fb`` and ``W = feedback(G, k_fb)``.
    """
    return ct_forward_path(drive, link), float(drive.k_fb)


def _ct_margins(L: ct.TransferFunction) -> tuple[float, float, float, float]:
    """``(gm_db, pm, wpc, wgc)`` from ``control.stability_margins``."""
    gm, pm, _sm, wpc, wgc, _wms = ct.stability_margins(L)
    gm_db = 20 * math.log10(gm) if math.isfinite(gm) else math.inf
    return gm_db, float(pm), float(wpc), float(wgc)


def _wrap(deg: float) -> float:
    """Into [−180°, 180°), as python-control reports the phase margin."""
    return float(np.remainder(deg + 180.0, 360.0) - 180.0)


def _random_designs(count: int = 36) -> list[tuple[ehsd.DriveParameters, ehsd.Link]]:
    """Stable random drives (each parameter within ×2 of the paper's) with random links."""
    rng = np.random.default_rng(20240611)
    out: list[tuple[ehsd.DriveParameters, ehsd.Link]] = []
    while len(out) < count:
        drive = random_drive(rng, 2.0)
        kind = len(out) % 5
        link: ehsd.Link
        if kind == 0:
            link = NoLink()
        elif kind == 1:
            link = RealPD(k=rng.uniform(1, 6), T=rng.uniform(0, 0.06))
        elif kind == 2:
            link = RealPD(k=rng.uniform(1, 6), T=rng.uniform(0, 0.06), T_in=rng.uniform(1e-5, 5e-4))
        elif kind == 3:
            link = LeadLag(
                k=rng.uniform(0.5, 3), T_1=rng.uniform(0, 0.1), T_2=rng.uniform(1e-3, 0.02)
            )
        else:
            link = PID(
                k_p=rng.uniform(0.5, 4),
                k_i=rng.uniform(0, 20),
                k_d=rng.uniform(0, 0.02),
                T_f=rng.uniform(2e-4, 2e-3),
            )
        lam = ehsd.poles(drive, link).poles
        if np.all(lam.real < -1e-6 * np.abs(lam)):
            out.append((drive, link))
    return out


RANDOM = _random_designs()
CASES = [(DRIVE, lk) for lk in LINKS] + RANDOM
IDS = [f"paper-{type(lk).__name__}-{i}" for i, lk in enumerate(LINKS)] + [
    f"random-{type(lk).__name__}-{i}" for i, (_, lk) in enumerate(RANDOM)
]


# ------------------------------------------------------------------- python-control


@pytest.mark.reference
@pytest.mark.parametrize(("drive", "link"), CASES, ids=IDS)
def test_responses_match_python_control(drive: ehsd.DriveParameters, link: ehsd.Link) -> None:
    """L(jω) and W(jω) at 50 frequencies agree with python-control to 1e-10 (relative)."""
    G, k_fb = _ct_loop(drive, link)
    L_ct = ct.frequency_response(G * k_fb, OMEGA).complex
    W_ct = (ct.feedback(G, k_fb))(1j * OMEGA)
    assert rel_err(open_loop_response(drive, link, OMEGA), L_ct) < 1e-10
    assert rel_err(closed_loop_response(drive, link, OMEGA), W_ct) < 1e-10


@pytest.mark.reference
@pytest.mark.parametrize(("drive", "link"), CASES, ids=IDS)
def test_margins_match_python_control(drive: ehsd.DriveParameters, link: ehsd.Link) -> None:
    """GM [dB], PM (modulo 360°), ω_pc and ω_gc agree with ``control.stability_margins``."""
    G, k_fb = _ct_loop(drive, link)
    gm_db, pm, wpc, wgc = _ct_margins(G * k_fb)
    m = margins(drive, link)
    assert m.shape == ()
    if math.isinf(gm_db):
        assert math.isinf(float(m.gain_margin_db)) and math.isnan(float(m.phase_crossover))
    else:
        assert rel_err(m.gain_margin_db, gm_db) < 1e-6
        assert rel_err(m.phase_crossover, wpc) < 1e-6
    assert rel_err(_wrap(float(m.phase_margin_deg)), pm) < 1e-6
    assert rel_err(m.gain_crossover, wgc) < 1e-6
    assert bool(m.stable)


@pytest.mark.reference
@pytest.mark.parametrize(("drive", "link"), CASES, ids=IDS)
def test_bandwidth_matches_python_control(drive: ehsd.DriveParameters, link: ehsd.Link) -> None:
    """The bandwidth is the half-power one (|W|/|W(0)| = 1/√2, −3.0103 dB) by default:
    ``control.bandwidth`` with the matching ``dbdrop``; any other drop agrees as well."""
    G, k_fb = _ct_loop(drive, link)
    W = ct.feedback(G, k_fb)
    assert rel_err(bandwidth(drive, link), ct.bandwidth(W, dbdrop=HALF_POWER_DB)) < 1e-6
    assert rel_err(bandwidth(drive, link, dbdrop=-3.0), ct.bandwidth(W, dbdrop=-3.0)) < 1e-6


@pytest.mark.parametrize("link", LINKS, ids=[type(lk).__name__ for lk in LINKS])
def test_bandwidth_is_the_half_power_frequency(link: ehsd.Link) -> None:
    """One definition: at the default bandwidth ω_b, |W(jω_b)|/|W(0)| = 1/√2 exactly
    (not the −3.0 dB level, 0.9994 of it), and below ω_b it has not fallen that far."""
    w_b = float(bandwidth(DRIVE, link))
    dc = abs(complex(closed_loop_response(DRIVE, link, [1e-9])[0]))
    ratio = np.abs(closed_loop_response(DRIVE, link, [w_b, 0.99 * w_b])) / dc
    assert ratio[0] == pytest.approx(1 / math.sqrt(2), rel=1e-9)
    assert ratio[1] > 1 / math.sqrt(2)
    assert HALF_POWER_DB == pytest.approx(20 * math.log10(1 / math.sqrt(2)), rel=1e-15)


def _marginal_gain(link_at: object) -> float:
    """The factor g that brings the loop g·L to the stability boundary, by bisection on the
    eigenvalues of the closed loop (``link_at(g)`` is the link with its gains times g)."""
    lo, hi = 1.0, 1e4
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        stable = bool(ehsd.poles(DRIVE, link_at(mid)).stable)  # type: ignore[operator]
        lo, hi = (mid, hi) if stable else (lo, mid)
        if hi / lo - 1 < 1e-13:
            break
    return math.sqrt(lo * hi)


@pytest.mark.reference
@pytest.mark.parametrize(
    ("link_at", "name"),
    [(lambda g: RealPD(k=g, T=0.0), "uncorrected"), (lambda g: RealPD(k=6 * g, T=0.04 * g), "k6")],
)
def test_paper_drive_gain_margin_is_the_gain_to_instability(link_at: object, name: str) -> None:
    """The paper's drive, uncorrected and with the link k = 6, T = 0.04 s of section 4:
    the gain margin is the factor g that makes g·L marginal, found on the closed loop's
    eigenvalues (no frequency response), and at that gain two poles sit on the imaginary
    axis at ±jω_pc; PM, ω_gc and the half-power bandwidth are python-control's."""
    link = link_at(1.0)  # type: ignore[operator]
    m = margins(DRIVE, link)
    g = _marginal_gain(link_at)
    assert float(m.gain_margin_db) == pytest.approx(20 * math.log10(g), rel=1e-9)
    lam = ehsd.poles(DRIVE, link_at(g)).poles  # type: ignore[operator]
    on_axis = lam[np.argmin(np.abs(lam.real))]
    assert abs(on_axis.real) < 1e-6 * abs(on_axis)
    assert float(m.phase_crossover) == pytest.approx(abs(on_axis.imag), rel=1e-6)
    G, k_fb = _ct_loop(DRIVE, link)
    _, pm, _, wgc = _ct_margins(G * k_fb)
    assert float(m.phase_margin_deg) == pytest.approx(pm, rel=1e-9)
    assert float(m.gain_crossover) == pytest.approx(wgc, rel=1e-9)
    hp = ct.bandwidth(ct.feedback(G, k_fb), dbdrop=HALF_POWER_DB)
    assert float(bandwidth(DRIVE, link)) == pytest.approx(hp, rel=1e-9)


# ------------------------------------------------------------------- closed forms


@pytest.mark.reference
def test_integrator_with_one_lag_closed_form() -> None:
    """L = D/(s(T_cw s+1)) (the other time constants scaled by 1e-6): ω_gc, PM, bandwidth.

    On a time scale 1e4 times slower (T_cw = 100 s, D/1e4), so that the tiny time
    constants stay within their physical range; the margins scale with it exactly."""
    tiny = {k: PAPER[k] * 1e-6 * 1e4 for k in ("T_2a", "T_1a", "T_c")}
    drive = DRIVE.replace(**tiny, T_cw=PAPER["T_cw"] * 1e4, k_eb=20.0 * 1e-4)  # D·T_cw ≈ 1.2
    D, T = float(drive.D_EHSD), float(drive.T_cw)
    w_gc = math.sqrt((math.sqrt(1 + 4 * D**2 * T**2) - 1) / (2 * T**2))
    pm = 90.0 - math.degrees(math.atan(w_gc * T))
    # (D - T x)^2 + x = 2 D^2 with x = ω²
    x = ((2 * D * T - 1) + math.sqrt((2 * D * T - 1) ** 2 + 4 * T**2 * D**2)) / (2 * T**2)
    m = margins(drive, NoLink())
    assert rel_err(m.gain_crossover, w_gc) < 1e-6
    assert rel_err(m.phase_margin_deg, pm) < 1e-6
    assert rel_err(bandwidth(drive, NoLink()), math.sqrt(x)) < 1e-6


@pytest.mark.reference
def test_pure_integrator_limit() -> None:
    """All time constants of the paper's drive scaled by 1e-4 against 1/D_EHSD: L → D/s, so
    ω_gc → D_EHSD, PM → 90° and the bandwidth → D_EHSD (time constants scaled by 1e-2 and
    D_EHSD by 1e-2, to stay within their physical ranges)."""
    scaled = {k: PAPER[k] * 1e-2 for k in ("T_cw", "T_2a", "T_1a", "T_c")}
    drive = DRIVE.replace(**scaled, k_eb=PAPER["k_eb"] * 1e-2)
    m = margins(drive, NoLink())
    D = float(drive.D_EHSD)
    assert rel_err(m.gain_crossover, D) < 1e-3
    assert rel_err(m.phase_margin_deg, 90.0) < 1e-3
    assert rel_err(bandwidth(drive, NoLink()), D) < 1e-3


def test_refine_finds_known_roots() -> None:
    """The vectorised bisection finds √2, e and 10 to 1e-12 in one call."""
    targets = np.array([math.sqrt(2), math.e, 10.0])
    rows = np.arange(3)

    def fun(w: np.ndarray, r: np.ndarray) -> np.ndarray:
        result: np.ndarray = np.log(w) - np.log(targets[r])
        return result

    root = _refine(fun, rows, np.array([1.0, 2.0, 3.0]), np.array([2.0, 3.0, 30.0]))
    assert rel_err(root, targets) < 1e-12


def test_polynomial_phase_is_continuous() -> None:
    """(s + 1)(s² + 2 s + 100)·s: the followed phase goes 90° → 360° without jumps and
    equals the angle of the value modulo 360°."""
    p = np.polymul(np.polymul([1.0, 1.0], [1.0, 2.0, 100.0]), [1.0, 0.0])[None, :]
    poly = _Polynomial(p)
    assert int(poly.m[0]) == 1
    w = np.logspace(-3, 4, 4001)[None, :]
    rows = np.array([0])
    phase = np.degrees(poly.phase(w, rows))[0]
    assert phase[0] == pytest.approx(90.0, abs=0.1)
    assert phase[-1] == pytest.approx(360.0, abs=0.1)
    assert np.max(np.abs(np.diff(phase))) < 5.0
    direct = np.degrees(np.angle(poly.value(1j * w, rows)))[0]
    assert np.max(np.abs(np.remainder(phase - direct + 180, 360) - 180)) < 1e-9


# ------------------------------------------------------------------- stability


@pytest.mark.reference
@pytest.mark.parametrize("k_eb", [1.754, 1754.0], ids=["paper", "literal"])
def test_margins_agree_with_poles(k_eb: float) -> None:
    """Nyquist for these minimum-phase loops: stable ⇔ GM > 0 dB and PM > 0.  With the
    literal k_eb = 1754 A/V every design is unstable and has a negative margin."""
    drive = DRIVE.replace(k_eb=k_eb)
    k = np.array([0.5, 1.0, 3.0, 6.0, 10.0])[:, None]
    T = np.array([0.0, 0.02, 0.04, 0.1, 0.2, 0.4])[None, :]
    link = RealPD(k=k, T=T)
    m = margins(drive, link)
    stable = np.asarray(ehsd.poles(drive, link).stable)
    assert np.array_equal(m.stable, stable)
    assert np.array_equal(stable, (m.gain_margin_db > 0) & (m.phase_margin_deg > 0))
    if k_eb > 100:
        assert not stable.any()
        assert np.all((m.gain_margin_db < 0) | (m.phase_margin_deg < 0))
        assert np.all(np.isnan(bandwidth(drive, link)))
    else:
        assert stable.any() and not stable.all()


def test_literal_drive_numbers() -> None:
    """k_eb = 1754 A/V without a link: the loop is the paper's times 1000, so the gain
    margin falls by exactly 60 dB at the same ω_pc; the phase at its gain crossover
    (≈ 701 rad/s), summed here from the angles of the blocks' factors, is below −360°: PM
    is that phase + 180° (python-control wraps it into [−180°, 180°))."""
    paper = margins(DRIVE, NoLink())
    literal = DRIVE.replace(k_eb=1754.0)
    m = margins(literal, NoLink())
    assert float(m.gain_margin_db) == pytest.approx(float(paper.gain_margin_db) - 60.0, rel=1e-10)
    assert float(m.phase_crossover) == pytest.approx(float(paper.phase_crossover), rel=1e-10)
    w = float(m.gain_crossover)
    d = PAPER
    phase = -90.0 - math.degrees(
        math.atan(w * d["T_cw"])
        + math.atan2(w * d["T_1a"], 1 - (w * d["T_2a"]) ** 2) % math.pi
        + math.atan2(2 * d["zeta_c"] * d["T_c"] * w, 1 - (w * d["T_c"]) ** 2) % math.pi
    )
    assert phase < -360.0
    assert float(m.phase_margin_deg) == pytest.approx(180.0 + phase, rel=1e-9)
    G, k_fb = _ct_loop(literal, NoLink())
    assert _wrap(float(m.phase_margin_deg)) == pytest.approx(_ct_margins(G * k_fb)[1], rel=1e-9)
    assert not bool(m.stable)


# ------------------------------------------------------------------- batches


def test_batch_equals_single_designs() -> None:
    """k over (n, 1) and T over (1, m) give (n, m) results equal to per-design calls."""
    k = np.array([1.0, 3.0, 6.0])[:, None]
    T = np.array([0.0, 0.01, 0.04, 0.12])[None, :]
    link = RealPD(k=k, T=T)
    m = margins(DRIVE, link)
    bw = bandwidth(DRIVE, link)
    L = open_loop_response(DRIVE, link, OMEGA)
    W = closed_loop_response(DRIVE, link, OMEGA)
    _, mag, ph = bode_data(DRIVE, link, OMEGA)
    assert m.shape == bw.shape == (3, 4)
    assert L.shape == W.shape == mag.shape == ph.shape == (3, 4, OMEGA.size)
    for i in range(3):
        for j in range(4):
            single = RealPD(k=float(k[i, 0]), T=float(T[0, j]))
            mi = margins(DRIVE, single)
            for name in Margins.FIELDS:
                assert np.array_equal(getattr(m, name)[i, j], getattr(mi, name), equal_nan=True)
            assert np.array_equal(bw[i, j], bandwidth(DRIVE, single), equal_nan=True)
            assert np.array_equal(L[i, j], open_loop_response(DRIVE, single, OMEGA))
            assert np.array_equal(W[i, j], closed_loop_response(DRIVE, single, OMEGA))
            _, mag_i, ph_i = bode_data(DRIVE, single, OMEGA)
            assert np.array_equal(mag[i, j], mag_i) and np.array_equal(ph[i, j], ph_i)


def test_drive_batch_broadcasts_with_link_batch() -> None:
    """A batch of drives (n,) with a batch of links (m, 1) gives (m, n) results."""
    drive = DRIVE.replace(k_eb=np.array([1.0, 1.754, 3.0]))
    link = RealPD(k=np.array([[2.0], [6.0]]), T=0.04)
    m = margins(drive, link)
    assert m.shape == (2, 3)
    single = margins(DRIVE.replace(k_eb=3.0), RealPD(k=2.0, T=0.04))
    assert float(m.gain_crossover[0, 2]) == float(single.gain_crossover)
    assert open_loop_response(drive, link, 5.0).shape == (2, 3)


def test_chunking_does_not_change_results() -> None:
    """A batch larger than one evaluation chunk (600 designs) matches its own pieces."""
    k = np.linspace(0.5, 8.0, 600)
    link = RealPD(k=k, T=0.03)
    m = margins(DRIVE, link)
    tail = margins(DRIVE, RealPD(k=k[500:], T=0.03))
    assert np.array_equal(m.gain_crossover[500:], tail.gain_crossover)
    assert np.array_equal(m.gain_margin_db[500:], tail.gain_margin_db)


def test_grid_independence() -> None:
    """Four times as many bracketing points change no crossover by more than 1e-12."""
    link = RealPD(k=np.array([1.0, 3.0, 6.0]), T=np.array([0.0, 0.02, 0.04]))
    coarse = margins(DRIVE, link)
    fine = margins(DRIVE, link, points=8000)
    for name in ("gain_margin_db", "phase_crossover", "phase_margin_deg", "gain_crossover"):
        assert rel_err(getattr(coarse, name), getattr(fine, name)) < 1e-12
    assert rel_err(bandwidth(DRIVE, link), bandwidth(DRIVE, link, points=8000)) < 1e-12


def test_omega_limits() -> None:
    """A bracketing grid that ends below the phase crossover finds none: GM = +inf."""
    m = margins(DRIVE, NoLink(), omega_max=100.0)
    assert math.isinf(float(m.gain_margin_db)) and math.isnan(float(m.phase_crossover))
    # the gain crossover does not depend on where the grid ends
    assert float(m.gain_crossover) == pytest.approx(
        float(margins(DRIVE, NoLink()).gain_crossover), rel=1e-12
    )
    with pytest.raises(ehsd.ParameterError, match="omega_min"):
        margins(DRIVE, NoLink(), omega_min=1e3, omega_max=10.0)
    with pytest.raises(ehsd.ParameterError, match="omega_max"):
        margins(DRIVE, NoLink(), omega_max=-1.0)


# ------------------------------------------------------------------- Bode data and records


@pytest.mark.parametrize(("link", "start"), [(NoLink(), -90.0), (LINKS[-1], -180.0)])
def test_bode_phase_is_continuous(link: ehsd.Link, start: float) -> None:
    """The phase starts at −90°·q (q integrators: 1 for the drive, 2 with the PID's integral
    action), has no 360° jumps, and ends at −90°·(relative degree)."""
    omega, mag, phase = bode_data(DRIVE, link, np.logspace(-4, 7, 3000))
    assert phase[0] == pytest.approx(start, abs=0.1)
    assert np.max(np.abs(np.diff(phase))) < 10.0  # a 360° jump would show
    assert phase[-1] == pytest.approx(-540.0, abs=0.5)
    L = open_loop_response(DRIVE, link, omega)
    assert rel_err(mag, 20 * np.log10(np.abs(L))) < 1e-12
    wrapped = np.remainder(phase - np.degrees(np.angle(L)) + 180.0, 360.0) - 180.0
    assert np.max(np.abs(wrapped)) < 1e-9


def test_bode_default_grid_covers_crossovers() -> None:
    """The default grid: 1000 points spanning a decade beyond the corners and crossovers."""
    link = RealPD(k=np.array([1.0, 6.0]), T=0.04)
    omega, mag, phase = bode_data(DRIVE, link)
    m = margins(DRIVE, link)
    assert omega.shape == (1000,) and mag.shape == phase.shape == (2, 1000)
    assert omega[0] <= 0.1 * np.min(m.gain_crossover)
    assert omega[-1] >= 10 * np.max(m.phase_crossover)
    with pytest.raises(ehsd.ParameterError, match="omega"):
        bode_data(DRIVE, link, [0.0, 1.0])


def test_record_is_plain_json() -> None:
    """``record`` gives plain floats and bools, ``None`` for inf and NaN."""
    import json

    m = margins(DRIVE, RealPD(k=np.array([3.0, 6.0]), T=0.04), omega_max=np.array([1e5, 100.0]))
    r0, r1 = m.record(0), m.record(1)
    assert isinstance(r0["gain_margin_db"], float) and r0["stable"] is True
    assert r1["gain_margin_db"] is None and r1["phase_crossover"] is None
    json.dumps([r0, r1])


def test_bad_arguments() -> None:
    """Errors name the argument and say what is expected."""
    with pytest.raises(ehsd.ParameterError, match="dbdrop"):
        bandwidth(DRIVE, NoLink(), dbdrop=3.0)
    with pytest.raises(ehsd.ParameterError, match="points"):
        margins(DRIVE, NoLink(), points=1)
    with pytest.raises(ehsd.ParameterError, match="omega"):
        open_loop_response(DRIVE, NoLink(), [1.0, math.nan])
