"""Reference tier: the paper, python-control, scipy and closed forms.

Sources:

* **The paper**: V. Sokolov, O. Krol, O. Stepanova, "Choice of Correcting Link for
  Electrohydraulic Servo Drive of Technological Equipment".  Eq. (4) (the closed-loop
  transfer function with its coefficients a6..a0, typed in below from the paper's text);
  section 4 (the drive's parameters, the 27 V step that commands 0.25 m, Fig. 5: raising k
  at T = 0 raises the oscillation, Fig. 6: T changes the character of the transient,
  "with k = 6 and T = 0.04 s the servo drive response speed increases by 7 times");
  condition (3) (the link's inertia has no effect when T_in << T_min).
* **python-control** 0.10.2 (``control.step_response``, ``control.step_info`` from
  ``control/timeresp.py``): the response and the step metrics on a fine grid.
* **scipy** (``scipy.linalg.solve_continuous_lyapunov``): the ISE as ``C X Cᵀ``.
* **Closed forms**: ITAE as a brute-force integral of the exact response, the ramp
  following error ``V/(D_EHSD k)``, a brute-force count of velocity reversals.

What the model says about the paper's claims (numbers in the test docstrings):
the headline ratio is 7.64 (2 % band) and 7.56 (5 % band); at T = 0 the character goes
monotonic (k < 2.49) → aperiodic → oscillatory (k >= 3.54) with the overshoot rising; at
k = 6 the T family over 0.01…0.6 s is oscillatory, aperiodic (0.0276–0.0388 s),
oscillatory, and unstable from T = 0.1485 s on — so 77 % of the paper's T range is
unstable in the model and no monotonic design exists at k = 6 (monotonic ones exist at
small k and T).
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.linalg
from conftest import PAPER, STEP_U, STEP_Y, frequency_response, random_drive, rel_err
from reference_helpers import reference_reversals

import ehsd
from ehsd import PID, IdealPD, LeadLag, NoLink, RealPD
from ehsd.compute.quality import Relative

pytestmark = pytest.mark.reference

DRIVE = ehsd.preset("paper")

#: The paper judges the character of a transient from its plots, where a wiggle under
#: 0.1 % of the travel (0.25 mm of 0.25 m) does not show: its claims about the character
#: are checked at that hysteresis, not at the machining default of 1 µm.
PAPER_TOL = Relative(1e-3)

#: Fig. 6's range of T (the paper, section 4) [s].
T_PAPER = np.linspace(0.01, 0.6, 60)


def paper_eq4(
    k: float,
    T: float,
    *,
    k_eb: float,
    T_cw: float,
    k_Qi: float,
    T_2a: float,
    T_1a: float,
    F: float,
    T_c: float,
    zeta_c: float,
    k_fb: float,
    m: float = 0.0,
) -> tuple[float, list[float]]:
    """k_yu and [a6, ..., a0] of eq. (4), as printed in the paper (the mass m, which
    the paper does not give, does not enter it)."""
    D = k_eb * k_Qi * k_fb / F
    z = zeta_c
    a0 = k
    a1 = T + 1 / D
    a2 = (T_cw + T_1a + 2 * T_c * z) / D
    a3 = (T_cw * T_1a + 2 * T_c * z * T_cw + T_2a**2 + 2 * T_c * z * T_1a + T_c**2) / D
    a4 = (
        T_2a**2 * T_cw
        + 2 * T_c * z * T_cw * T_1a
        + T_c**2 * T_cw
        + 2 * T_c * z * T_2a**2
        + T_1a * T_c**2
    ) / D
    a5 = (2 * T_2a**2 * T_c * z * T_cw + T_c**2 * T_cw * T_1a + T_2a**2 * T_c**2) / D
    a6 = T_2a**2 * T_c**2 * T_cw / D
    return 1 / k_fb, [a6, a5, a4, a3, a2, a1, a0]


# ---------------------------------------------------------------- eq. (4)


def _random_eq4_sets(n: int = 120) -> list[tuple[dict[str, float], float, float]]:
    rng = np.random.default_rng(4)
    return [
        (random_drive(rng, 3.0).as_dict(), float(rng.uniform(0.5, 10)), float(rng.uniform(0, 0.2)))
        for _ in range(n)
    ]


EQ4_SETS = _random_eq4_sets()
S_EQ4 = np.array([1j, 10j, 60j, 250j, 900j, 3000j, -5 + 20j, 30 - 400j, 0.5 + 0j])


class TestEquation4:
    """The paper, eq. (4): W(s) = k_yu (T s + k) / (a6 s^6 + ... + a0)."""

    def test_denominator_equals_the_printed_coefficients(self) -> None:
        assert len(EQ4_SETS) >= 100
        for p, k, T in EQ4_SETS:
            k_yu, a = paper_eq4(k, T, **p)
            tf = ehsd.transfer_function(ehsd.DriveParameters(**p), RealPD(k=k, T=T))
            assert tf.denominator.shape == (7,)
            assert rel_err(tf.denominator, a) < 1e-10, (p, k, T)
            np.testing.assert_array_equal(tf.numerator, [T, k])
            assert tf.k_yu == pytest.approx(k_yu, rel=1e-15)
            # the ideal PD of eq. (1) is the same closed loop
            tf_i = ehsd.transfer_function(ehsd.DriveParameters(**p), IdealPD(k=k, T=T))
            assert rel_err(tf_i.denominator, a) < 1e-10

    def test_denominator_in_one_batch(self) -> None:
        fields = {name: np.array([p[name] for p, _, _ in EQ4_SETS]) for name in PAPER}
        k = np.array([k for _, k, _ in EQ4_SETS])
        T = np.array([T for _, _, T in EQ4_SETS])
        tf = ehsd.transfer_function(ehsd.DriveParameters(**fields), RealPD(k=k, T=T))
        expected = np.array([paper_eq4(k, T, **p)[1] for p, k, T in EQ4_SETS])
        assert rel_err(tf.denominator, expected) < 1e-10

    def test_block_realisation_equals_eq4(self) -> None:
        s = S_EQ4
        for p, k, T in EQ4_SETS:
            k_yu, a = paper_eq4(k, T, **p)
            W_eq4 = k_yu * (T * s + k) / np.polyval(a, s)
            ss = ehsd.closed_loop(ehsd.DriveParameters(**p), RealPD(k=k, T=T))
            assert rel_err(frequency_response(ss, s)[0], W_eq4) < 1e-10, (p, k, T)

    def test_paper_step_commands_quarter_metre(self) -> None:
        """Section 4: ΔU = 27 V corresponds to Δy = 0.25 m."""
        q = ehsd.step_quality(DRIVE, RealPD(k=np.arange(1.0, 7.0), T=0.0))
        np.testing.assert_allclose(q.steady_state, STEP_Y, rtol=1e-12)


# ---------------------------------------------------------------- section 4's claims


class TestPaperClaims:
    def test_headline_speed_up(self) -> None:
        """ "With k = 6 and T = 0.04 s the servo drive response speed increases by 7 times."

        Settling time of (k=1, T=0) over (k=6, T=0.04 s): model 0.3257 s / 0.0426 s = 7.64
        with the 2 % band, 0.2529 s / 0.0335 s = 7.56 with the 5 % band.
        """
        for band in (0.02, 0.05):
            slow = ehsd.step_quality(DRIVE, RealPD(k=1, T=0.0), band=band)
            fast = ehsd.step_quality(DRIVE, RealPD(k=6, T=0.04), band=band)
            ratio = float(slow.settling_time / fast.settling_time)
            assert 6.5 <= ratio <= 8.5, (band, ratio)

    def test_uncorrected_gain_is_monotonic(self) -> None:
        q = ehsd.step_quality(DRIVE, RealPD(k=1, T=0.0))
        assert str(q.character) == "monotonic"
        assert q.overshoot_percent == 0 and q.velocity_reversals == 0

    def test_fig5_overshoot_grows_with_k(self) -> None:
        """Fig. 5: at T = 0 "an increase in the value of k leads to an increase in the
        oscillation".  Model: no overshoot up to k = 2.22, then strictly increasing
        (0.11 % at k = 2.5, 14.8 % at k = 6); monotonic (to k = 2.49: the overshoot stays
        below the 0.1 % reversal tolerance) → aperiodic → oscillatory (from k = 3.54)."""
        k = np.linspace(1.0, 6.0, 51)
        q = ehsd.step_quality(DRIVE, RealPD(k=k, T=0.0), reversal_tol=PAPER_TOL)
        assert np.all(q.stable)
        os_ = q.overshoot_percent
        assert np.all(np.diff(os_) >= 0)
        nz = os_ > 0
        assert nz.any() and not nz.all()
        first = int(np.flatnonzero(nz)[0])
        assert np.all(nz[first:])  # once there, it stays
        assert np.all(np.diff(os_[first:]) > 0)  # strictly increasing once nonzero
        assert os_[-1] == pytest.approx(14.83, abs=0.01)
        order = {"monotonic": 0, "aperiodic": 1, "oscillatory": 2}
        codes = [order[c] for c in q.character]
        assert codes[0] == 0 and codes[-1] == 2
        assert np.all(np.diff(codes) >= 0)
        assert np.all(np.diff(q.velocity_reversals) >= 0)

    def test_fig6_time_constant_changes_the_character(self) -> None:
        """Fig. 6: at k = 6, T over 0.01…0.6 s "appreciably determines the type of the
        transient process".  Model: oscillatory (T < 0.0276 s), aperiodic (to 0.0388 s),
        oscillatory, and unstable for T >= 0.1485 s; never monotonic at k = 6."""
        q = ehsd.step_quality(DRIVE, RealPD(k=6, T=T_PAPER), reversal_tol=PAPER_TOL)
        chars = set(q.character[q.stable].tolist())
        assert chars == {"aperiodic", "oscillatory"}
        assert not q.stable[T_PAPER >= 0.15].any()
        assert q.stable[T_PAPER <= 0.14].all()
        T_fine = np.linspace(0.14, 0.16, 2001)
        boundary = T_fine[np.argmax(~ehsd.poles(DRIVE, RealPD(k=6, T=T_fine)).stable)]
        assert boundary == pytest.approx(0.1485, abs=2e-4)
        at = {"reversal_tol": PAPER_TOL}
        assert str(ehsd.step_quality(DRIVE, RealPD(k=6, T=0.03), **at).character) == "aperiodic"
        assert str(ehsd.step_quality(DRIVE, RealPD(k=6, T=0.04), **at).character) == "oscillatory"

    def test_all_three_characters_over_the_papers_ranges(self) -> None:
        """ "The change of T in 0.01…0.6 s and k in 1…6 makes it possible to achieve an
        aperiodic, monotonic and oscillatory character": true on the grid (monotonic at
        small k and T, e.g. k = 1, T = 0.01 s)."""
        link = RealPD(k=np.linspace(1, 6, 11)[:, None], T=T_PAPER)
        q = ehsd.step_quality(DRIVE, link, reversal_tol=PAPER_TOL)
        assert set(q.character.ravel().tolist()) == {
            "monotonic",
            "aperiodic",
            "oscillatory",
            "unstable",
        }
        assert str(ehsd.step_quality(DRIVE, RealPD(k=1, T=0.01)).character) == "monotonic"

    def test_literal_k_eb_is_unstable_everywhere(self) -> None:
        """k_eb = 1754 A/V as printed (D_EHSD ≈ 10683 1/s): every setting the paper shows
        is unstable — by ehsd's poles and by numpy.roots of the paper's eq. (4)."""
        literal = {**PAPER, "k_eb": 1754.0}
        d = ehsd.DriveParameters(**literal)
        settings = [(float(k), 0.0) for k in range(1, 7)] + [(6.0, float(T)) for T in T_PAPER]
        k = np.array([s[0] for s in settings])
        T = np.array([s[1] for s in settings])
        assert not ehsd.poles(d, RealPD(k=k, T=T)).stable.any()
        q = ehsd.step_quality(d, RealPD(k=k, T=T))
        assert not q.stable.any() and np.isnan(q.settling_time).all()
        for kk, TT in settings:
            _, a = paper_eq4(kk, TT, **literal)
            assert np.roots(a).real.max() > 0, (kk, TT)

    def test_condition_3_inertia(self) -> None:
        """Condition (3), T_in << T_min = 1.17 ms, at k = 6, T = 0.04 s.

        Model: t_s = 42.640 ms (T_in = 0), 42.594 ms (T_in = T_min/100, −0.11 %),
        42.089 ms (T_min/10, −1.3 %), 55.19 ms (T_min, +29 %, aperiodic), 129.15 ms
        (10 T_min, +203 %, overshoot 25.9 % against 1.12 %)."""
        T_min = DRIVE.T_min
        T_in = np.array([0.0, T_min / 100, 10 * T_min])
        q = ehsd.step_quality(DRIVE, RealPD(k=6, T=0.04, T_in=T_in))
        ts0, ts_small, ts_big = q.settling_time
        assert abs(ts_small / ts0 - 1) < 0.01
        assert ts_big / ts0 - 1 > 1.0
        assert q.overshoot_percent[2] > 10 * q.overshoot_percent[0]


# ---------------------------------------------------------------- python-control


def _stable_random_designs(n: int = 50) -> list[tuple[ehsd.DriveParameters, RealPD]]:
    rng = np.random.default_rng(10)
    out: list[tuple[ehsd.DriveParameters, RealPD]] = []
    while len(out) < n:
        d = random_drive(rng, 2.0)
        link = RealPD(k=float(rng.uniform(1, 6)), T=float(rng.uniform(0, 0.08)))
        if bool(ehsd.poles(d, link).stable):
            out.append((d, link))
    return out


PC_DESIGNS = _stable_random_designs()
PC_SAMPLES = 20001


@pytest.mark.parametrize("i", range(len(PC_DESIGNS)))
def test_python_control_step_response_and_step_info(i: int) -> None:
    """python-control ``step_response`` and ``step_info`` on a 20001-point grid.

    ``step_info`` (control/timeresp.py) reads the metrics off the samples: RiseTime and
    SettlingTime are sample times (SettlingTime = the first sample after the last one with
    |y/y_ss − 1| >= 2 %), Overshoot and Peak the largest sample.  ehsd refines each event on
    the exact solution, so times agree within the grid step dt and the sampled extremum
    lies below the exact one by O(dt²).
    """
    drive, link = PC_DESIGNS[i]
    q = ehsd.step_quality(drive, link)
    assert bool(q.stable) and bool(q.settled)
    # the grid spans the transient (not ehsd's internal span t_end, which may run on far
    # longer): 1.25…1.75 times the settling time (or the peak time), a factor that varies
    # with i so that t_s does not sit at one fixed fraction of a grid step
    end = max(float(q.settling_time), float(np.nan_to_num(q.peak_time, posinf=0.0)))
    span = end * (1.25 + 0.5 * math.modf(i * 0.6180339887498949)[0])
    grid = np.linspace(0.0, span, PC_SAMPLES)
    dt = grid[1]
    sys = STEP_U * ehsd.to_control(drive, link)
    resp = control.step_response(sys, timepts=grid)
    y_ss = float(q.steady_state)
    assert y_ss == pytest.approx(STEP_U * drive.k_yu, rel=1e-12)
    y = ehsd.step_response(drive, link, t=grid).y
    assert np.max(np.abs(y - resp.outputs)) <= 1e-8 * abs(y_ss)

    # final_output = the dc gain, exactly what step_info(sys) uses for an LTI system
    info = control.step_info(resp.outputs, timepts=grid, final_output=float(sys.dcgain()))
    assert info["SteadyStateValue"] == pytest.approx(y_ss, rel=1e-10)
    assert abs(info["RiseTime"] - float(q.rise_time)) <= 2 * dt
    lag = info["SettlingTime"] - float(q.settling_time)
    assert -1e-9 <= lag <= dt + 1e-9  # one-sided by python-control's definition
    os_exact = float(q.overshoot_percent)
    # the sampled maximum lies below the exact one; 1e-8 %: both y_ss agree to ~1e-11
    assert -1e-8 <= os_exact - info["Overshoot"] <= 1e-3 * os_exact + 1e-4
    assert info["Undershoot"] == pytest.approx(float(q.undershoot_percent), abs=1e-4)
    if os_exact > 1e-2:
        assert info["Peak"] == pytest.approx(float(q.peak), rel=1e-3)
        assert abs(info["PeakTime"] - float(q.peak_time)) <= 2 * dt
    else:
        # without overshoot ehsd's peak is the unattained supremum y_ss (peak_time = inf);
        # python-control's Peak/PeakTime are then the largest sample near the end of the
        # grid, a grid artefact: not compared
        assert float(q.peak) == pytest.approx(y_ss, rel=1e-3)


# ---------------------------------------------------------------- ISE, ITAE, ramp


def _random_stable_links(n: int, seed: int) -> list[tuple[ehsd.DriveParameters, ehsd.Link]]:
    rng = np.random.default_rng(seed)
    makers = [
        lambda: RealPD(k=rng.uniform(1, 6), T=rng.uniform(0, 0.08)),
        lambda: RealPD(k=rng.uniform(1, 6), T=rng.uniform(0, 0.08), T_in=rng.uniform(0, 1e-3)),
        lambda: LeadLag(
            k=rng.uniform(0.5, 4), T_1=rng.uniform(0, 0.05), T_2=rng.uniform(1e-3, 0.02)
        ),
        lambda: PID(
            k_p=rng.uniform(1, 4),
            k_i=rng.uniform(0.1, 3),
            k_d=rng.uniform(0, 0.01),
            T_f=rng.uniform(0, 2e-3),
        ),
        lambda: NoLink(),
    ]
    out: list[tuple[ehsd.DriveParameters, ehsd.Link]] = []
    j = 0
    while len(out) < n:
        d = random_drive(rng, 2.0)
        link = makers[j % len(makers)]()
        j += 1
        if bool(ehsd.poles(d, link).stable):
            out.append((d, link))
    return out


ISE_DESIGNS = _random_stable_links(40, seed=11)


def test_ise_equals_lyapunov_solution() -> None:
    """ISE = ∫ (y − y_ss)² dt = C X Cᵀ with A X + X Aᵀ + d0 d0ᵀ = 0, d0 = −x_ss
    (scipy.linalg.solve_continuous_lyapunov on ehsd's closed-loop realisation)."""
    for drive, link in ISE_DESIGNS:
        q = ehsd.step_quality(drive, link)
        ss = ehsd.closed_loop(drive, link)
        A, B, C = ss.A[0], ss.B[0] * STEP_U, ss.C[0]
        d0 = np.linalg.solve(A, B)  # = −x_ss
        X = scipy.linalg.solve_continuous_lyapunov(A, -np.outer(d0, d0))
        assert float(q.ise) == pytest.approx(C @ X @ C, rel=1e-9), link.describe()


@pytest.mark.parametrize("i", range(0, 40, 4))
def test_itae_equals_brute_force_integral(i: int) -> None:
    """ITAE = ∫ t |y − y_ss| dt: trapezoid rule on 400001 exact samples (ehsd's sampled
    response, a different code path from the metric kernel) over three times the span."""
    drive, link = ISE_DESIGNS[i]
    q = ehsd.step_quality(drive, link)
    t = np.linspace(0, 3 * float(q.t_end), 400_001)
    y = ehsd.step_response(drive, link, t=t).y
    itae = np.trapezoid(t * np.abs(y - float(q.steady_state)), t)
    assert float(q.itae) == pytest.approx(itae, rel=1e-4), link.describe()


@pytest.mark.parametrize(("k", "T"), [(6, 0.04), (3, 0.0), (6, 0.03), (6, 0.12), (6, 0.05)])
def test_itae_counts_the_oscillating_tail(k: float, T: float) -> None:
    """ITAE is documented as the exact ∫₀^∞ t|y − y_ss| dt, computed "on the exact solution"
    (a figure changes "by far less than 1e-6"), and step_quality's figures "do not depend on
    t_final as long as the span covers the transient".

    Oscillatory designs on the paper drive whose error still changes sign after the internal
    span t_end: those zeros must be found, or the tail |F(z_last)| cancels lobes of the
    t-weighted error.  Reference: trapezoid rule on 600001 exact samples over 4·t_end
    (converged to ~1e-9), and the same ITAE with ``t_final = 4·t_end``.  Regression test:
    earlier kernels gave ITAE values low by up to 8e-5 — first by stopping at t_end
    (k=6, T=0.12 s), then by looking on past t_end only for a quarter of the span after the
    last zero (k=6, T=0.04 s: the slowest poles −72.3 ± 44.8j have a half period of 70 ms,
    the zeros at 0.189 and 0.256 s were missed; 2.4e-5 low), 5.5e-5 (k=3, T=0).
    """
    link = RealPD(k=k, T=T)
    q = ehsd.step_quality(DRIVE, link)
    t = np.linspace(0, 4 * float(q.t_end), 600_001)
    y = ehsd.step_response(DRIVE, link, t=t).y
    brute = float(np.trapezoid(t * np.abs(y - float(q.steady_state)), t))
    longer = ehsd.step_quality(DRIVE, link, t_final=4 * float(q.t_end))
    assert float(longer.itae) == pytest.approx(brute, rel=1e-6)
    assert float(q.itae) == pytest.approx(brute, rel=1e-6)


RAMP_LINKS = [
    RealPD(k=6, T=0.04),
    RealPD(k=1),
    RealPD(k=3, T=0.02, T_in=5e-4),
    IdealPD(k=4, T=0.01),
    LeadLag(k=2, T_1=0.05, T_2=0.005),
]


@pytest.mark.parametrize("link", RAMP_LINKS, ids=lambda lk: f"{lk.kind}{lk.parameters()}")
@pytest.mark.parametrize("rate", [10.0, -3.0])
def test_following_error_closed_form(link: ehsd.Link, rate: float) -> None:
    """A ramp ΔU = rate·t: the displacement lags k_yu·rate·t by ε = V/(D_EHSD k),
    V = k_yu·rate (closed form from eq. (4): ε = V (a1 − T)/a0); same for the lead-lag
    with gain k.  Checked also against the end of ``ramp_response`` (40 time constants)."""
    eps = float(ehsd.following_error(DRIVE, link, rate=rate))
    V = DRIVE.k_yu * rate
    assert eps == pytest.approx(V / (DRIVE.D_EHSD * link.k), rel=1e-10)
    sigma = -ehsd.poles(DRIVE, link).poles.real.max()
    t = np.linspace(0, 40 / sigma, 4001)
    r = ehsd.ramp_response(DRIVE, link, rate=rate, t=t)
    assert DRIVE.k_yu * rate * t[-1] - r.y[-1] == pytest.approx(eps, rel=1e-7)
    assert r.v[-1] == pytest.approx(V, rel=1e-9)


def test_following_error_other_links() -> None:
    """No correction: ε = V/D_EHSD.  Integral action (two integrators in the loop): ε = 0."""
    V = DRIVE.k_yu * 10.0
    assert float(ehsd.following_error(DRIVE, NoLink(), rate=10.0)) == pytest.approx(
        V / DRIVE.D_EHSD, rel=1e-10
    )
    eps = float(ehsd.following_error(DRIVE, PID(k_p=2, k_i=1.0), rate=10.0))
    assert abs(eps) < 1e-12 * V / DRIVE.D_EHSD


# ---------------------------------------------------------------- velocity reversals


@pytest.mark.parametrize(
    ("k", "T"), [(6, 0.04), (6, 0.05), (6, 0.1), (1, 0.04), (6, 0.03), (3, 0.0), (4, 0.0), (1, 0)]
)
def test_velocity_reversals_brute_force(k: float, T: float) -> None:
    """Reversal count and overshoot against 400001 exact samples of the response."""
    link = RealPD(k=k, T=T)
    q = ehsd.step_quality(DRIVE, link)
    t = np.linspace(0, float(q.t_end), 400_001)
    y = ehsd.step_response(DRIVE, link, t=t).y / float(q.steady_state)
    tol = q.record()["reversal_tol"] / abs(float(q.steady_state))  # 1 µm in units of y_ss
    assert int(q.velocity_reversals) == reference_reversals(y, tol)
    # the largest sample lies below the exact maximum, by O((omega dt)^2); the samples
    # themselves carry the rounding of 4e5 chained steps (~1e-12 of y_ss, seen 7e-13 at
    # k = 6, T = 0.03 s, where scipy's expm at ehsd's peak time gives ehsd's value)
    os_samples = 100 * max(0.0, y.max() - 1)
    assert -1e-9 <= float(q.overshoot_percent) - os_samples <= 1e-5
    assert math.isfinite(float(q.itae))
