"""Corrections by additional feedback (issue 4): acceleration and velocity feedback.

Reference: closed forms derived by hand from Fig. 3 with the extra feedback path
e = U − k_fb·y − u_f,
W(s) = k_yu k / (k (1 + h(s)/k_fb) + s P(s)/D_EHSD),  h = k_a s²/(T_a s + 1) or k_v s/(T_v s + 1),
with the series gain k;
the ramp following error ε = V (1/D_EHSD + k_v/k_fb) with V = k_yu·rate (velocity feedback),
ε = V/D_EHSD (acceleration feedback: it does not react to the steady speed).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sl
from conftest import run, write_files

import ehsd
from ehsd.compute.frequency import HALF_POWER_DB
from ehsd.model.transfer import drive_polynomial

DRIVE = ehsd.preset("paper")
S = np.array([0.3j, 2.0 + 5.0j, 40j, -3.0 + 150j, 900j])
LINKS = [
    ehsd.AccelerationFeedback(k_a=0.05, T_a=0.002),
    ehsd.AccelerationFeedback(k_a=0.1, T_a=0.2),
    ehsd.VelocityFeedback(k_v=2.0),
    ehsd.VelocityFeedback(k_v=0.5, T_v=0.001),
    ehsd.AccelerationFeedback(k_a=0.1, T_a=0.2, k=4.0),
    ehsd.VelocityFeedback(k_v=1.0, k=3.0),
]


def _closed_form(link: ehsd.Link, s: np.ndarray) -> np.ndarray:
    P = np.polyval(drive_polynomial(DRIVE)[0], s)
    D, k_fb = DRIVE.D_EHSD, DRIVE.k_fb
    if isinstance(link, ehsd.AccelerationFeedback):
        h = link.k_a * s**2 / (link.T_a * s + 1)
    else:
        h = link.k_v * s / (link.T_v * s + 1)
    return DRIVE.k_yu * link.k / (link.k * (1 + h / k_fb) + s * P / D)


@pytest.mark.parametrize("link", LINKS, ids=lambda lk: f"{lk.kind}{lk.parameters()}")
def test_transfer_function_equals_closed_form_and_realisation(link: ehsd.Link) -> None:
    tf = ehsd.transfer_function(DRIVE, link)
    np.testing.assert_allclose(tf(S), _closed_form(link, S), rtol=1e-12)
    ss = ehsd.closed_loop(DRIVE, link)
    n = ss.order
    H = [ss.C[0] @ np.linalg.solve(si * np.eye(n) - ss.A[0], ss.B[0]) for si in S]
    np.testing.assert_allclose(H, tf(S), rtol=1e-10)
    assert tf.dc_gain == pytest.approx(DRIVE.k_yu, rel=1e-14)


@pytest.mark.parametrize("link", LINKS, ids=lambda lk: f"{lk.kind}{lk.parameters()}")
def test_step_figures_and_ise(link: ehsd.Link) -> None:
    q = ehsd.step_quality(DRIVE, link)
    assert bool(q.stable)
    assert float(q.steady_state) == pytest.approx(27.0 / 108.0, rel=1e-12)
    ss = ehsd.closed_loop(DRIVE, link)
    x_ss = -np.linalg.solve(ss.A[0], ss.B[0] * 27.0)
    W = sl.solve_continuous_lyapunov(ss.A[0].T, -np.outer(ss.C[0], ss.C[0]))
    assert float(q.ise) == pytest.approx(float(x_ss @ W @ x_ss), rel=1e-9)


def test_velocity_feedback_costs_a_following_error_that_grows_with_its_gain() -> None:
    rate = 10.0
    V = DRIVE.k_yu * rate
    gains = np.array([0.0, 0.5, 1.0, 2.0, 4.0])
    eps = np.array(
        [float(ehsd.following_error(DRIVE, ehsd.VelocityFeedback(k_v=g), rate=rate)) for g in gains]
    )
    np.testing.assert_allclose(eps, V * (1 / DRIVE.D_EHSD + gains / DRIVE.k_fb), rtol=1e-10)
    assert np.all(np.diff(eps) > 0)
    # the acceleration feedback does not react to the steady speed
    acc_fb = ehsd.AccelerationFeedback(k_a=0.1, T_a=0.2)
    acc = float(ehsd.following_error(DRIVE, acc_fb, rate=rate))
    assert acc == pytest.approx(V / DRIVE.D_EHSD, rel=1e-10)
    # and the end of an exact ramp response agrees
    link = ehsd.VelocityFeedback(k_v=2.0)
    t = np.linspace(0.0, 3.0, 3001)
    r = ehsd.ramp_response(DRIVE, link, rate=rate, t=t)
    lag = DRIVE.k_yu * rate * t[-1] - float(r.y[-1])
    assert lag == pytest.approx(eps[3], rel=1e-6)


def test_acceleration_feedback_damps_the_oscillation() -> None:
    """A drive made oscillatory by a stiffer electronic block (k_eb × 6, overshoot 14.8 %):
    acceleration feedback through a slow real differentiating link (T_a = 0.2 s, in effect
    a washed-out velocity feedback) lowers the overshoot without any steady-speed error;
    through a fast one (T_a = 1 ms) it lowers the damping instead (it adds to a2)."""
    stiff = DRIVE.replace(k_eb=6 * 1.754)

    def overshoot(k_a: float, T_a: float) -> float:
        q = ehsd.step_quality(stiff, ehsd.AccelerationFeedback(k_a=k_a, T_a=T_a))
        return float(q.overshoot_percent)

    slow = [overshoot(k_a, 0.2) for k_a in (0.0, 0.05, 0.1)]
    assert slow[0] > slow[1] > slow[2]
    assert slow[2] < slow[0] / 2
    assert overshoot(1e-3, 1e-3) > slow[0]
    rate = 10.0
    V = stiff.k_yu * rate
    eps = float(ehsd.following_error(stiff, ehsd.AccelerationFeedback(k_a=0.1, T_a=0.2), rate=rate))
    assert eps == pytest.approx(V / stiff.D_EHSD, rel=1e-10)


def test_feedback_links_from_a_config() -> None:
    cfg = ehsd.config_from_dict(
        {"link": {"type": "acceleration-fb", "k_a": "0.05 V*s^2/m", "T_a": "2 ms"}}
    )
    assert cfg.link.describe() == {"type": "acceleration-fb", "k_a": 0.05, "T_a": 0.002, "k": 1.0}
    with pytest.raises(ehsd.ConfigError):
        ehsd.config_from_dict({"link": {"type": "velocity-fb", "k_v": "2 V/m"}})


@pytest.mark.parametrize("link", LINKS, ids=lambda lk: f"{lk.kind}{lk.parameters()}")
def test_frequency_domain_sees_the_additional_feedback(link: ehsd.Link) -> None:
    """The loop broken at the error includes the extra path: W(jω) from the frequency
    module equals the transfer function, the half-power bandwidth (−3.01 dB) is a
    half-power point of it, and the margins agree with the poles."""
    w = np.array([0.5, 5.0, 50.0, 300.0])
    tf = ehsd.transfer_function(DRIVE, link)
    np.testing.assert_allclose(ehsd.closed_loop_response(DRIVE, link, w), tf(1j * w), rtol=1e-10)
    bw = float(ehsd.bandwidth(DRIVE, link))
    drop = 20 * np.log10(abs(tf(1j * bw)) / abs(tf(0.0)))
    assert drop == pytest.approx(HALF_POWER_DB, abs=1e-9)
    m = ehsd.margins(DRIVE, link)
    assert bool(ehsd.poles(DRIVE, link).stable) == (
        float(m.gain_margin_db) > 0 and float(m.phase_margin_deg) > 0
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    ("config", "symbol"),
    [
        ('[link]\ntype = "acceleration-fb"\nk_a = 0.01\nT_a = "5 ms"\nk = 2\n', "k_a"),
        ('[link]\ntype = "velocity-fb"\nk_v = 1.0\nT_v = "1 ms"\nk = 4\n', "k_v"),
    ],
    ids=["acceleration-fb", "velocity-fb"],
)
def test_study_and_symbolic_form_of_the_feedback_kinds(
    config: str,
    symbol: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """``ehsd tf --symbolic`` and ``ehsd study`` take the feedback kinds (they exited 2
    before, the symbolic table knowing only the series links); the closed form carries the
    feedback's gain through k_yu = 1/k_fb, as derived by hand above."""
    small = "[study]\nk_family = [1, 3]\nT_family = [0.01, 0.2]\nt_in_points = 5\n"
    small += "map_k = [1, 6, 6]\nmap_T = [0, 0.2, 6]\nsamples = 201\n"
    write_files(tmp_path, monkeypatch, {"fb.toml": config + small})
    status, out, err = run(capsys, "tf", "fb.toml", "--symbolic")
    assert status == 0, err
    assert any(symbol in line and "k_yu" in line for line in out.splitlines()[1:])
    status, _, err = run(capsys, "study", "fb.toml", "-o", "st", "--quiet")
    assert status == 0, err
    page = (tmp_path / "st" / "report.html").read_text(encoding="utf-8")
    assert "additional feedback from the piston" in page and f"<code>{symbol}</code>" in page
