"""The digital correcting link: discretisation, the sampled-data loop and its figures.

Reference tests (marked ``reference``) check against independent sources:

* scipy.signal.cont2discrete (``bilinear``, ``backward_diff``, ``zoh``) and
  scipy.signal.bilinear for the link's discrete equivalents;
* the closed-form recursions of the first-order lag 1/(T s + 1) (backward Euler
  y_k = (T y_{k-1} + T_s u_k)/(T + T_s), ZOH y_k = a y_{k-1} + (1 - a) u_{k-1} with
  a = e^{-T_s/T}, Tustin y_k = ((2T - T_s) y_{k-1} + T_s (u_k + u_{k-1}))/(2T + T_s));
* python-control: the whole loop discretised with ``control.sample_system`` and closed
  with ``control.feedback``, simulated with ``control.forced_response`` on the samples;
* the continuous figures of ``ehsd.step_quality`` as T_s -> 0: the sampler and hold delay
  the command by T_s/2 on average, so the difference is first order in T_s
  (measured: about 80·T_s relative for the settling time, 360·T_s for the overshoot of
  the paper's design); the limit is checked by Richardson extrapolation,
  2 f(T_s/2) - f(T_s) = f(0) + O(T_s²), to 1e-6, and the first order itself by halving.
"""

from __future__ import annotations

import json
import math

import control as ct
import numpy as np
import pytest
import scipy.signal
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from reference_helpers import reference_reversals

import ehsd
from ehsd.compute.sampled import (
    discretise,
    sampled_loop,
    sampled_step_quality,
    sampled_step_response,
)
from ehsd.design.sampling import sampling_study
from ehsd.errors import ParameterError

DRIVE = ehsd.preset("paper")
PAPER_LINK = ehsd.RealPD(k=6.0, T=0.04, T_in=1.17e-4)
TIMES = ("rise_time", "settling_time", "peak_time")
#: figures compared relative to the travel |y_ss| (a small overshoot's relative change
#: is no measure of the response's)
LENGTHS = ("peak", "max_back_travel")


def _figures(q: ehsd.StepQuality, i: int | tuple[int, ...] = ()) -> dict[str, float]:
    out = {name: float(np.asarray(getattr(q, name))[i]) for name in (*TIMES, *LENGTHS)}
    out["overshoot"] = float(np.asarray(q.overshoot_percent)[i]) / 100.0  # of the travel
    out["itae"] = float(np.asarray(q.itae)[i])
    out["ise"] = float(np.asarray(q.ise)[i])
    out["y_ss"] = float(np.asarray(q.steady_state)[i])
    return out


def _rel(a: dict[str, float], b: dict[str, float]) -> dict[str, float]:
    """Differences: times, ITAE and ISE relative; lengths and overshoot in travels
    (0 where both are the same infinity: a peak time without overshoot)."""
    out = {}
    for name in a:
        if a[name] == b[name]:
            out[name] = 0.0
            continue
        if name in ("peak", "max_back_travel"):
            scale = abs(b["y_ss"])
        elif name == "overshoot":
            scale = 1.0
        else:
            scale = abs(b[name])
        out[name] = abs(a[name] - b[name]) / scale
    return out


# ------------------------------------------------------------------ discretisation


def _scipy(link: ehsd.Link, ts: float, method: str) -> tuple[np.ndarray, ...]:
    A, B, C, D, E = link.realise()
    assert np.all(E == 0)
    sc = {"tustin": "bilinear", "backward-euler": "backward_diff", "zoh": "zoh"}[method]
    ad, bd, cd, dd, _ = scipy.signal.cont2discrete(
        (A[0], B[0][:, None], C[0][None, :], D[0]), ts, method=sc
    )
    return ad, bd[:, 0], cd[0], dd.ravel()


@pytest.mark.reference
@pytest.mark.parametrize("method", ["tustin", "backward-euler", "zoh"])
@pytest.mark.parametrize(
    "link",
    [
        ehsd.RealPD(k=6.0, T=0.04, T_in=1.17e-4),
        ehsd.RealPD(k=2.0, T=0.0, T_in=3e-3),
        ehsd.LeadLag(k=2.0, T_1=0.05, T_2=0.005),
        ehsd.PID(k_p=2.0, k_i=5.0, k_d=0.01, T_f=1e-3),
        ehsd.Lag(k=3.0, T=0.02),
    ],
    ids=["paper", "lag-pd", "lead-lag", "pid", "lag"],
)
def test_discretise_matches_scipy(link: ehsd.Link, method: str) -> None:
    ts = 2.5e-4
    d = discretise(link, ts, method)
    ad, bd, cd, dd = _scipy(link, ts, method)
    np.testing.assert_allclose(d.A[0], ad, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(d.B[0], bd, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(d.C[0], cd, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(d.D, dd, rtol=1e-12)


def _simulate(d: object, u: np.ndarray) -> np.ndarray:
    A, B, C, D = (np.asarray(a)[0] for a in d)  # type: ignore[attr-defined]
    x = np.zeros(A.shape[0])
    out = np.empty(u.size)
    for k, uk in enumerate(u):
        out[k] = C @ x + D * uk
        x = A @ x + B * uk
    return out


@pytest.mark.reference
def test_first_order_lag_closed_forms() -> None:
    T, ts = 0.01, 2e-3
    lag = ehsd.RealPD(k=1.0, T=0.0, T_in=T)  # 1/(T s + 1)
    u = np.random.default_rng(1).normal(size=40)
    y_be = np.zeros(u.size)
    y_zoh = np.zeros(u.size)
    y_tu = np.zeros(u.size)
    a = math.exp(-ts / T)
    for k in range(u.size):
        prev = (y_be[k - 1], y_zoh[k - 1], y_tu[k - 1], u[k - 1]) if k else (0, 0, 0, 0)
        y_be[k] = (T * prev[0] + ts * u[k]) / (T + ts)
        y_zoh[k] = a * prev[1] + (1 - a) * prev[3]
        y_tu[k] = ((2 * T - ts) * prev[2] + ts * (u[k] + prev[3])) / (2 * T + ts)
    np.testing.assert_allclose(
        _simulate(discretise(lag, ts, "backward-euler"), u), y_be, rtol=1e-12, atol=1e-14
    )
    np.testing.assert_allclose(
        _simulate(discretise(lag, ts, "zoh"), u), y_zoh, rtol=1e-12, atol=1e-14
    )
    np.testing.assert_allclose(
        _simulate(discretise(lag, ts, "tustin"), u), y_tu, rtol=1e-12, atol=1e-14
    )


@pytest.mark.reference
def test_ideal_pd_tustin_and_backward_euler() -> None:
    k, T, ts = 6.0, 0.04, 1e-3
    pd = ehsd.IdealPD(k=k, T=T)
    # Tustin: the transfer function of the realisation is scipy's bilinear of T s + k
    d = discretise(pd, ts, "tustin")
    num, den = scipy.signal.ss2tf(d.A[0], d.B[0][:, None], d.C[0][None, :], d.D[:1])
    bz, az = scipy.signal.bilinear([T, k], [1.0], fs=1 / ts)
    np.testing.assert_allclose(num[0] / den[0], bz / az[0], rtol=1e-12)
    np.testing.assert_allclose(den, az / az[0], rtol=1e-12)
    # backward Euler: w_k = k e_k + T (e_k - e_{k-1})/T_s
    u = np.random.default_rng(2).normal(size=30)
    w = _simulate(discretise(pd, ts, "backward-euler"), u)
    np.testing.assert_allclose(w, k * u + T * np.diff(u, prepend=0.0) / ts, rtol=1e-12)
    with pytest.raises(ParameterError, match=r"link\.discretisation") as err:
        discretise(pd, ts, "zoh")
    assert "T_in > 0" in str(err.value)


# ------------------------------------------------------------------ the loop at the samples


def _control_plant(drive: ehsd.DriveParameters) -> ct.StateSpace:
    """The drive's continuous plant from the command to y, built from python-control's
    transfer-function blocks of Fig. 3 (independent of ehsd's scheme)."""
    p = drive.as_dict()
    winding = ct.tf([1.0], [p["T_cw"], 1.0])
    amplifier = ct.tf([p["k_Qi"]], [p["T_2a"] ** 2, p["T_1a"], 1.0])
    F, T_c, zeta_c = p["F"], p["T_c"], p["zeta_c"]
    cylinder = ct.tf([1.0], [F * T_c**2, F * 2 * zeta_c * T_c, F, 0.0])
    return ct.ss(p["k_eb"] * winding * amplifier * cylinder)


def _control_loop(
    drive: ehsd.DriveParameters,
    num: list[float],
    den: list[float],
    ts: float,
    method: str,
    delay: bool,
) -> ct.StateSpace:
    plant = ct.sample_system(_control_plant(drive), ts, "zoh")
    link = ct.sample_system(ct.ss(ct.tf(num, den)), ts, method)
    if delay:
        link = ct.ss(ct.tf([1.0], [1.0, 0.0], ts)) * link
    return ct.feedback(plant * link, float(drive.k_fb))


@pytest.mark.reference
@pytest.mark.parametrize(
    ("link", "num", "den", "ts", "method", "delay"),
    [
        (PAPER_LINK, [0.04, 6.0], [1.17e-4, 1.0], 1e-4, "tustin", False),
        (PAPER_LINK, [0.04, 6.0], [1.17e-4, 1.0], 5e-4, "tustin", True),
        (ehsd.RealPD(k=3.0, T=0.02, T_in=1e-3), [0.02, 3.0], [1e-3, 1.0], 1e-3, "zoh", False),
        (ehsd.RealPD(k=3.0, T=0.02, T_in=1e-3), [0.02, 3.0], [1e-3, 1.0], 2e-3, "zoh", True),
        (ehsd.NoLink(), [1.0], [1.0], 5e-3, "tustin", True),
    ],
    ids=["paper-tustin", "paper-tustin-delay", "zoh", "zoh-delay", "none-delay"],
)
def test_samples_match_python_control(
    link: ehsd.Link, num: list[float], den: list[float], ts: float, method: str, delay: bool
) -> None:
    cl = _control_loop(DRIVE, num, den, ts, method, delay)
    t = np.arange(600) * ts
    ref = ct.forced_response(cl, T=t, U=np.full(t.size, 27.0)).outputs
    r = sampled_step_response(DRIVE, link, t, sample_time=ts, method=method, delay=delay)
    np.testing.assert_allclose(r.y, ref, rtol=0, atol=1e-9 * 0.25)
    # and the loop's poles are the python-control system's
    loop = sampled_loop(DRIVE, link, sample_time=ts, method=method, delay=delay)
    np.testing.assert_allclose(
        np.sort_complex(loop.poles[0]), np.sort_complex(cl.poles()), rtol=1e-7, atol=1e-9
    )


@pytest.mark.reference
def test_ideal_pd_tustin_matches_python_control() -> None:
    ts = 2e-4
    pd = ehsd.IdealPD(k=6.0, T=0.04)
    bz, az = scipy.signal.bilinear([0.04, 6.0], [1.0], fs=1 / ts)
    plant = ct.sample_system(_control_plant(DRIVE), ts, "zoh")
    cl = ct.feedback(plant * ct.ss(ct.tf(bz, az, ts)), 108.0)
    t = np.arange(400) * ts
    ref = ct.forced_response(cl, T=t, U=np.full(t.size, 27.0)).outputs
    r = sampled_step_response(DRIVE, pd, t, sample_time=ts, method="tustin")
    np.testing.assert_allclose(r.y, ref, rtol=0, atol=1e-9 * 0.25)


def test_response_between_samples_and_hold() -> None:
    """Between samples the command is held: y is the continuous plant's response to it."""
    ts = 1e-3
    t = np.linspace(0.0, 0.05, 501)
    r = sampled_step_response(DRIVE, PAPER_LINK, t, sample_time=ts)
    held = r.command[np.searchsorted(t, np.floor(t / ts + 1e-9) * ts)]
    np.testing.assert_array_equal(r.command, held)
    # the plant from rest driven by the held command, simulated by ehsd's forced response
    # of a unit link (piecewise-linear input: exact when the steps are resolved)
    fine = np.arange(0, 50_001) * 1e-6
    cmd = np.repeat(r.command[::10][:50], 1000)
    cmd = np.append(cmd, cmd[-1])
    from ehsd.compute.sampled import _plant  # the plant alone

    plant = _plant(DRIVE.flat(()))
    sys_ = ct.ss(plant.A[0], plant.B[0][:, None], plant.C[0][None, :], 0.0)
    y = ct.forced_response(sys_, T=fine, U=cmd).outputs
    np.testing.assert_allclose(r.y[:-1], y[::100][:-1], atol=2e-3 * 0.25)


# ------------------------------------------------------------------ stability and delay


def test_delay_is_less_damped_and_adds_a_root() -> None:
    ts = 1e-3
    fast = sampled_step_quality(DRIVE, PAPER_LINK, sample_time=ts)
    late = sampled_step_quality(DRIVE, PAPER_LINK, sample_time=ts, delay=True)
    assert bool(fast.stable) and bool(late.stable)
    assert float(late.overshoot_percent) > float(fast.overshoot_percent) + 0.5  # 2.34 % vs 1.65 %
    a = sampled_loop(DRIVE, PAPER_LINK, sample_time=ts)
    b = sampled_loop(DRIVE, PAPER_LINK, sample_time=ts, delay=True)
    assert b.F.shape[-1] == a.F.shape[-1] + 1
    assert b.spectral_radius[0] > a.spectral_radius[0]


@pytest.mark.reference
@pytest.mark.parametrize("delay", [False, True])
def test_characteristic_polynomial_closed_form(delay: bool) -> None:
    """1 + k_fb·z^{-d}·W(z)·P(z) = 0: the char. polynomial is z^d·D_P·D_W + k_fb·N_P·N_W
    (P the plant's ZOH equivalent, W the link's Tustin), one degree more with the delay."""
    ts = 1e-3
    p = DRIVE.as_dict()
    num = [p["k_eb"] * p["k_Qi"]]
    den = np.polymul(
        np.polymul([p["T_cw"], 1.0], [p["T_2a"] ** 2, p["T_1a"], 1.0]),
        [p["F"] * p["T_c"] ** 2, p["F"] * 2 * p["zeta_c"] * p["T_c"], p["F"], 0.0],
    )
    nP, dP, _ = scipy.signal.cont2discrete((num, den), ts, method="zoh")
    nW, dW = scipy.signal.bilinear([0.04, 6.0], [1.17e-4, 1.0], fs=1 / ts)
    char = np.polyadd(
        np.polymul(np.polymul(dP, dW), [1.0, 0.0] if delay else [1.0]),
        p["k_fb"] * np.polymul(np.trim_zeros(nP[0], "f"), nW),
    )
    char = char / char[0]
    loop = sampled_loop(DRIVE, PAPER_LINK, sample_time=ts, delay=delay)
    mine = loop.characteristic_polynomial()[0]
    assert mine.size == 8 + int(delay) == char.size
    np.testing.assert_allclose(mine, char, rtol=1e-6, atol=1e-9)


def test_unstable_design_is_a_result() -> None:
    """A long sample time destabilises the loop: a verdict, not an error.  (With Tustin
    the paper's link k = 6, T = 0.04 s, T_in = 0.117 ms is stable again at 10 ms, where
    2·T_in/T_s is small and the link's pole sits near z = -1; python-control agrees.)"""
    link = ehsd.RealPD(k=6.0, T=0.04, T_in=1.17e-4)
    q = sampled_step_quality(DRIVE, link, sample_time=10e-3, method="zoh")
    assert not bool(q.stable)
    assert str(q.character) == "unstable"
    assert math.isnan(float(q.settling_time))
    loop = sampled_loop(DRIVE, link, sample_time=10e-3, method="zoh")
    assert loop.spectral_radius[0] > 4.0
    t = np.linspace(0, 0.2, 50)
    r = sampled_step_response(DRIVE, link, t, sample_time=10e-3, method="zoh")
    assert np.abs(r.y[-1]) > 1.0  # it grows
    # the ideal PD (T_in = 0) by Tustin at 5 ms, in a batch beside a stable design
    ideal = ehsd.RealPD(k=6.0, T=0.04)
    qb = sampled_step_quality(
        DRIVE, ideal, sample_time=np.array([5e-3, 5e-3]), method=np.array(["tustin"])[0]
    )
    assert not qb.stable.any()
    qb = sampled_step_quality(DRIVE, link, sample_time=np.array([1e-4, 10e-3, 5e-3]), method="zoh")
    assert qb.stable.tolist() == [True, False, False]
    assert math.isfinite(float(qb.settling_time[0]))
    assert qb.character.tolist() == ["oscillatory", "unstable", "unstable"]


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize("ts", [0.0, -1e-3, math.nan, math.inf, "fast"])
def test_bad_sample_time(ts: object) -> None:
    with pytest.raises(ParameterError, match=r"link\.sample_time") as err:
        sampled_step_quality(DRIVE, PAPER_LINK, sample_time=ts)  # type: ignore[arg-type]
    assert "> 0" in str(err.value)
    with pytest.raises(ParameterError, match=r"link\.sample_time"):
        discretise(PAPER_LINK, ts, "tustin")  # type: ignore[arg-type]


def test_bad_method_and_kind() -> None:
    with pytest.raises(ParameterError, match=r"link\.discretisation = 'euler'") as err:
        sampled_step_quality(DRIVE, PAPER_LINK, sample_time=1e-4, method="euler")
    assert "tustin, backward-euler, zoh" in str(err.value)
    fb = ehsd.VelocityFeedback(k_v=2.0)
    with pytest.raises(ParameterError, match=r"link\.type") as err:
        sampled_step_quality(DRIVE, fb, sample_time=1e-4)
    assert "series" in str(err.value)
    with pytest.raises(ParameterError, match=r"link\.type"):
        discretise(fb, 1e-4)


# ------------------------------------------------------------------ T_s -> 0: the continuous link

LIMIT_DESIGNS = ehsd.RealPD(
    k=np.array([6.0, 1.0, 3.0, 5.0, 2.0])[:, None],
    T=np.array([0.04, 0.0, 0.02, 0.06, 0.01])[:, None],
    T_in=np.array([1.17e-4, 1e-4, 5e-4, 2e-4, 1e-3])[:, None],
)


@pytest.mark.slow
@pytest.mark.reference
def test_limit_direct_paper_design() -> None:
    """At T_s = 10 ns the figures are today's to 1e-6: the difference is first order in
    T_s with a coefficient of about 80/s (settling time, relative), so 1e-8 s bounds it by
    8e-7 (1e-7 s would give 8e-6)."""
    q = sampled_step_quality(DRIVE, PAPER_LINK, sample_time=1e-8)
    c = ehsd.step_quality(DRIVE, PAPER_LINK)
    assert str(q.character) == str(c.character) == "oscillatory"
    assert int(q.velocity_reversals) == int(c.velocity_reversals)
    diff = _rel(_figures(q), _figures(c))
    assert max(diff.values()) < 1e-6, diff


@pytest.mark.reference
def test_limit_first_order_and_richardson() -> None:
    """Halving T_s halves every figure's difference from the continuous link (first
    order: the hold's mean delay T_s/2); the Richardson extrapolation 2 f(T_s/2) - f(T_s)
    cancels it and agrees with ehsd.step_quality to 1e-6."""
    ts = np.array([4e-6, 2e-6, 1e-6])
    q = sampled_step_quality(DRIVE, LIMIT_DESIGNS, sample_time=ts)
    c = ehsd.step_quality(DRIVE, LIMIT_DESIGNS)
    assert q.shape == (5, 3)
    assert (q.character == c.character).all()
    for i in range(5):
        f0 = _figures(c, (i, 0))
        f = [_figures(q, (i, j)) for j in range(3)]
        err = [_rel(x, f0) for x in f]
        for name in f0:
            if err[2][name] > 1e-9:  # figures that move with T_s
                assert 1.95 < err[0][name] / err[1][name] < 2.05, (i, name)
                assert 1.95 < err[1][name] / err[2][name] < 2.05, (i, name)
                assert err[2][name] < 1e-3  # about 1e-4·(T_s/1 µs) at most
        rich = {n: (2 * f[2][n] - f[1][n]) if math.isfinite(f0[n]) else f[2][n] for n in f0}
        assert max(_rel(rich, f0).values()) < 1e-6, (i, _rel(rich, f0))


@pytest.mark.parametrize(
    ("method", "bound"), [("tustin", 1e-4), ("backward-euler", 1e-4), ("zoh", 4e-3)]
)
def test_every_method_converges(method: str, bound: float) -> None:
    """Every method tends to the continuous link at first order.  The ZOH equivalent's
    coefficient is 45 times Tustin's on the paper's link: it holds the error *into* the
    link, and the lag C x of the lead's large feed-through D = T/T_in = 342 then lags by
    T_s/2, an error of the derivative action amplified by T/T_in."""
    q = sampled_step_quality(DRIVE, PAPER_LINK, sample_time=np.array([2e-6, 1e-6]), method=method)
    c = _figures(ehsd.step_quality(DRIVE, PAPER_LINK))
    e = [_rel(_figures(q, j), c)["settling_time"] for j in range(2)]
    assert e[1] < bound
    assert 1.9 < e[0] / e[1] < 2.1


# ------------------------------------------------------------------ between the samples


@pytest.mark.reference
@pytest.mark.parametrize(
    ("ts", "method", "delay"),
    [
        (2e-3, "tustin", False),
        (1e-2, "tustin", False),
        (2e-4, "zoh", True),
        (5e-4, "backward-euler", True),
    ],
)
def test_figures_against_a_dense_exact_grid(ts: float, method: str, delay: bool) -> None:
    """At long sample times (the inter-sample motion large; at 10 ms four sub-intervals
    per sample) every figure agrees with brute force on 200 000 exact points of
    sampled_step_response: the maximum, the last exit from the band and the 10/90 %
    crossings within a grid step, ITAE and ISE by the trapezoidal rule."""
    q = sampled_step_quality(DRIVE, PAPER_LINK, sample_time=ts, method=method, delay=delay)
    assert bool(q.stable) and bool(q.settled)
    t = np.linspace(0.0, float(q.t_end), 200_001)
    dt = t[1]
    y = sampled_step_response(DRIVE, PAPER_LINK, t, sample_time=ts, method=method, delay=delay).y
    yss = float(q.steady_state)
    assert yss == pytest.approx(0.25, rel=1e-12)
    e = y / yss - 1.0
    slope = np.abs(np.diff(y)).max() / yss  # largest change over one grid step
    assert float(q.peak) / yss >= y.max() / yss - 1e-12
    assert float(q.peak) / yss - y.max() / yss < 1e-6
    out = np.flatnonzero(np.abs(e) > q.band)
    assert t[out[-1]] <= float(q.settling_time) <= t[out[-1]] + dt
    t10 = t[np.argmax(e >= -0.9)]
    t90 = t[np.argmax(e >= -0.1)]
    assert abs(float(q.rise_time) - (t90 - t10)) <= 2 * dt
    itae = np.trapezoid(t * np.abs(y - yss), t)
    ise = np.trapezoid((y - yss) ** 2, t)
    assert float(q.itae) == pytest.approx(itae, rel=1e-6)
    assert float(q.ise) == pytest.approx(ise, rel=1e-6)
    # back travel: the largest retreat from the highest point reached so far
    back = (np.maximum.accumulate(y) - y).max()
    assert float(q.max_back_travel) >= back - 1e-12
    assert float(q.max_back_travel) - back < slope * yss
    assert int(q.velocity_reversals) == reference_reversals(y / yss, float(q.reversal_tol) / yss)


# ------------------------------------------------------------------ the sampling study


@pytest.mark.parametrize(("method", "delay"), [("tustin", False), ("tustin", True)])
def test_sampling_study_against_a_fine_grid(method: str, delay: bool) -> None:
    """The bisected threshold is the first exit from the 5 % band that a brute-force
    grid of 600 sample times finds (within its spacing)."""
    grid = np.geomspace(1e-5, 2e-3, 8)
    s = sampling_study(DRIVE, PAPER_LINK, grid, method=method, delay=delay)
    assert s.within_range and 0.0 < s.threshold < grid[-1]
    fine = np.geomspace(grid[0], grid[-1], 600)
    q = sampled_step_quality(DRIVE, PAPER_LINK, sample_time=fine, method=method, delay=delay)
    ts0 = s.continuous_settling_time
    assert ts0 == pytest.approx(float(ehsd.step_quality(DRIVE, PAPER_LINK).settling_time))
    ok = q.stable & (np.abs(q.settling_time / ts0 - 1) < 0.05)
    j = int(np.argmax(~ok))
    assert ok[:j].all()
    assert fine[j - 1] * (1 - 1e-4) <= s.threshold <= fine[j]
    assert s.ratio == pytest.approx(s.threshold / DRIVE.T_min)
    # the grid's figures are the batch's
    np.testing.assert_allclose(
        s.settling_time,
        sampled_step_quality(
            DRIVE, PAPER_LINK, sample_time=grid, method=method, delay=delay
        ).settling_time,
    )


def test_sampling_study_words_and_json() -> None:
    s = sampling_study(DRIVE, PAPER_LINK, np.geomspace(1e-5, 2e-3, 8))
    text = s.sentence()
    assert text.startswith("The digital link (Tustin, held output) stays within 5 % of")
    assert f"T_s = {s.threshold * 1e3:.3g} ms = T_min/{1 / s.ratio:.2g}" in text
    d = s.to_dict()
    assert json.loads(json.dumps(d)) == d  # plain values only (NaN as None)
    assert d["threshold"] == s.threshold and d["sentence"] == text
    z = sampling_study(DRIVE, PAPER_LINK, np.geomspace(1e-5, 2e-3, 8), method="zoh").to_dict()
    assert json.loads(json.dumps(z)) == z
    assert z["stable"].count(False) >= 1 and None in z["settling_time"]  # unstable at 1 ms
    # never outside over the range: the top of the range, said as such
    whole = sampling_study(DRIVE, PAPER_LINK, [1e-6, 1e-5])
    assert not whole.within_range and whole.threshold == 1e-5
    assert "over the whole range" in whole.sentence()
    # outside from the start: the ZOH equivalent at 0.1 ms already
    none = sampling_study(DRIVE, PAPER_LINK, [1e-4, 1e-3], method="zoh")
    assert none.threshold == 0.0 and "already at the shortest" in none.sentence()


def test_sampling_study_bad_input() -> None:
    with pytest.raises(ParameterError, match="single design"):
        sampling_study(DRIVE, ehsd.RealPD(k=[1.0, 2.0], T=0.01, T_in=1e-4), [1e-4, 1e-3])
    with pytest.raises(ParameterError, match=r"link\.sample_time"):
        sampling_study(DRIVE, PAPER_LINK, [1e-4, -1.0])
    with pytest.raises(ParameterError, match="sample_times"):
        sampling_study(DRIVE, PAPER_LINK, [1e-4])
    with pytest.raises(ParameterError, match="tolerance"):
        sampling_study(DRIVE, PAPER_LINK, [1e-4, 1e-3], tolerance=5.0)
    with pytest.raises(ParameterError, match=r"link\.discretisation"):
        sampling_study(DRIVE, PAPER_LINK, [1e-4, 1e-3], method="bilinear")


def test_tustin_ideal_pd_is_marginal_backward_euler_is_not() -> None:
    """The Tustin ideal PD leaves a pole on the unit circle at z ≈ -1 (its
    differentiator's pole against the ZOH plant's sampling zero near -1): not stable at
    any sample time up to 5 ms (at 6-17 ms, far slower than the drive, it is again);
    backward Euler of the same link is stable and tends to the
    continuous figures."""
    pd = ehsd.IdealPD(k=6.0, T=0.04)
    ts = np.array([1e-7, 1e-5, 1e-3])
    loop = sampled_loop(DRIVE, pd, sample_time=ts)
    assert not loop.stable.any()
    assert np.all(np.abs(loop.spectral_radius - 1.0) < 1e-5)
    assert not sampled_loop(DRIVE, pd, sample_time=np.geomspace(1e-3, 5e-3, 9)).stable.any()
    near = loop.poles[np.arange(3), np.argmax(np.abs(loop.poles), axis=1)]
    np.testing.assert_allclose(near, -1.0, atol=1e-2)
    q = sampled_step_quality(DRIVE, pd, sample_time=1e-6, method="backward-euler")
    c = ehsd.step_quality(DRIVE, pd)
    assert bool(q.stable)
    assert float(q.settling_time) == pytest.approx(float(c.settling_time), rel=1e-4)


# ------------------------------------------------------------------ properties


@settings(
    deadline=None,
    max_examples=30,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    k=st.floats(1.0, 6.0),
    T=st.floats(0.0, 0.06),
    T_in=st.floats(5e-5, 2e-3),
    ts=st.floats(2e-5, 2e-3),
    method=st.sampled_from(["tustin", "backward-euler", "zoh"]),
    delay=st.booleans(),
)
def test_random_designs_against_exact_points(
    k: float, T: float, T_in: float, ts: float, method: str, delay: bool
) -> None:
    """Over random digital designs: the figures bound what 20 000 exact points of the
    response show (the peak above their maximum, the last exit from the band within a
    grid step of theirs), the steady state is ΔU/k_fb, and the response at the samples
    is the recursion X_{k+1} = F X_k + G ΔU of the loop's matrices."""
    link = ehsd.RealPD(k=k, T=T, T_in=T_in)
    q = sampled_step_quality(DRIVE, link, sample_time=ts, method=method, delay=delay)
    loop = sampled_loop(DRIVE, link, sample_time=ts, method=method, delay=delay)
    assert bool(q.stable) == bool(loop.stable[0])
    samples = np.arange(60) * ts
    r = sampled_step_response(DRIVE, link, samples, sample_time=ts, method=method, delay=delay)
    X = np.zeros(loop.F.shape[-1])
    ys = []
    for _ in samples:
        ys.append(loop.C[0] @ X)
        X = loop.F[0] @ X + loop.G[0] * 27.0
    scale = max(0.25, float(np.abs(ys).max()))
    np.testing.assert_allclose(r.y, ys, rtol=0, atol=1e-9 * scale)
    assume(bool(q.stable) and bool(q.settled))
    assert float(q.steady_state) == pytest.approx(27.0 / 108.0, rel=1e-9)
    t = np.linspace(0.0, float(q.t_end), 20_001)
    y = sampled_step_response(DRIVE, link, t, sample_time=ts, method=method, delay=delay).y
    yss = float(q.steady_state)
    assert float(q.peak) >= y.max() - 1e-12 * yss
    out = np.flatnonzero(np.abs(y / yss - 1) > q.band)
    if out.size:
        assert t[out[-1]] <= float(q.settling_time) * (1 + 1e-12) <= t[out[-1] + 1]
