"""The noise figures of the costs (``tune``'s and ``choose``'s cost columns) against
computations of their own, independent of :mod:`ehsd.compute.costs`.

``noise_current`` is the RMS winding current per RMS gauge noise, white over ``[0, B]`` Hz:
:math:`\\sqrt{\\frac1B\\int_0^B|T_{ni}(j2\\pi f)|^2df}`, where the gauge's noise ``n`` enters
as the position does, so :math:`T_{ni} = -k_{eb}k_{fb}W_cW_{cw}/(1 + L)` for a series
link (:math:`W_{cw} = 1/(T_{cw}s+1)`, ``L`` the open loop of Fig. 3).  Here ``T_ni`` is
built from ``control.tf`` blocks and the integral is computed two ways:

* adaptive quadrature (``scipy.integrate.quad``) of :math:`|T_{ni}|^2`, evaluated by
  python-control, with the resonances as break points;
* in closed form, from the frequency-limited controllability Gramian (W. Gawronski,
  *Balanced Control of Flexible Structures*, Springer 1996, §2.4):
  :math:`P_\\Omega = S P + P S^H`, :math:`S = \\frac{j}{2\\pi}\\ln\\big((A + j\\Omega I)
  (A - j\\Omega I)^{-1}\\big)`, ``P`` the Lyapunov solution of :math:`AP + PA^T + bb^T = 0`
  (``scipy.linalg.solve_continuous_lyapunov``); then
  :math:`\\int_0^B|T|^2df = \\tfrac12 cP_\\Omega c^T` with :math:`\\Omega = 2\\pi B`, and
  for :math:`B\\to\\infty` it is half the squared H2 norm, :math:`\\tfrac12 cPc^T`.

``noise_gain`` is the largest gain of the link over frequency (but the low frequencies
of an integrator): here the maximum of :math:`|W_c(j\\omega)|` on a dense grid.
"""

from __future__ import annotations

import json
import math

import control as ct
import numpy as np
import pytest
import scipy.linalg as sl
from conftest import run
from scipy.integrate import quad

import ehsd
from ehsd.compute.costs import correction_costs

DRIVE = ehsd.preset("paper")

LINKS = {
    "none": ehsd.NoLink(),
    "real-pd": ehsd.RealPD(k=5.3, T=0.05, T_in=2.62e-4),
    "lead-lag": ehsd.LeadLag(k=2.0, T_1=0.05, T_2=0.005),
    "lag": ehsd.Lag(k=2.0, T=0.01),
    "pid": ehsd.PID(k_p=1.5, k_i=0.5, k_d=0.01, T_f=1e-3),
}


def _t_ni(drive: ehsd.DriveParameters, link: ehsd.Link) -> ct.TransferFunction:
    """Gauge noise [m] to the winding's current [A], from the blocks."""
    d = {k: float(v) for k, v in drive.as_dict().items()}
    num, den = link.polynomials()
    s = ct.tf("s")
    W_c = ct.tf(np.ravel(num).tolist(), np.ravel(den).tolist())
    W_cw = 1 / (d["T_cw"] * s + 1)
    rest = (
        d["k_Qi"]
        / (d["T_2a"] ** 2 * s**2 + d["T_1a"] * s + 1)
        / (d["F"] * s * (d["T_c"] ** 2 * s**2 + 2 * d["zeta_c"] * d["T_c"] * s + 1))
    )
    forward = d["k_eb"] * d["k_fb"] * W_c * W_cw  # the gauge's signal to the current
    return ct.minreal(-forward / (1 + forward * rest), verbose=False)


def _quad_rms(T: ct.TransferFunction, B: float) -> float:
    """``sqrt(1/B ∫_0^B |T(j2πf)|² df)`` by adaptive quadrature."""
    poles = np.asarray(T.poles())
    f_res = sorted(float(abs(p)) / (2 * math.pi) for p in poles if abs(p) / (2 * math.pi) < B)
    val, err = quad(
        lambda f: abs(complex(T(2j * math.pi * f))) ** 2,
        0.0,
        B,
        points=f_res or None,
        limit=500,
        epsabs=0.0,
        epsrel=1e-11,
    )
    assert err < 1e-9 * val
    return math.sqrt(val / B)


def _gramian_rms(T: ct.TransferFunction, B: float | None) -> float:
    """The same from the frequency-limited Gramian (``B = None``: the H2 norm, ``∫_0^∞``)."""
    sys = ct.ss(T)
    A, b, c = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C))
    assert np.allclose(np.asarray(sys.D), 0.0)  # strictly proper: the integral converges
    A, Tb = sl.matrix_balance(A, permute=False)
    b, c = np.linalg.solve(Tb, b), c @ Tb
    P = sl.solve_continuous_lyapunov(A, -b @ b.T)
    if B is None:
        return math.sqrt(0.5 * float((c @ P @ c.T)[0, 0]))
    omega = 2 * math.pi * B
    eye = np.eye(A.shape[0])
    S = (1j / (2 * math.pi)) * sl.logm((A + 1j * omega * eye) @ np.linalg.inv(A - 1j * omega * eye))
    P_omega = S @ P + P @ S.conj().T
    return math.sqrt(0.5 * float((c @ P_omega @ c.T)[0, 0].real) / B)


@pytest.mark.reference
@pytest.mark.parametrize("kind", list(LINKS))
@pytest.mark.parametrize("B", [1000.0, 200.0])
def test_noise_current_is_the_band_limited_rms(kind: str, B: float) -> None:
    """correction_costs' noise current equals the quadrature and the Gramian to 1e-6
    (its trapezoidal rule on 4001 frequencies is the difference), the two references
    agree with each other to 1e-8."""
    link = LINKS[kind]
    T = _t_ni(DRIVE, link)
    by_quad, by_gramian = _quad_rms(T, B), _gramian_rms(T, B)
    assert by_gramian == pytest.approx(by_quad, rel=1e-8)
    got = float(correction_costs(DRIVE, link, noise_bandwidth=B).noise_current)
    assert got == pytest.approx(by_quad, rel=1e-6)


@pytest.mark.reference
def test_noise_current_tends_to_the_h2_norm() -> None:
    """Over a band far beyond the loop's last corner (the winding's current falls off
    as 1/f² there) ``B·rms²`` is ``∫_0^∞|T|²df = ‖T‖₂²/2`` from the Lyapunov equation."""
    link = LINKS["lead-lag"]
    T = _t_ni(DRIVE, link)
    B = 2e5
    got = float(
        correction_costs(DRIVE, link, noise_bandwidth=B, noise_points=400_001).noise_current
    )
    h2 = _gramian_rms(T, None)
    assert B * got**2 == pytest.approx(h2**2, rel=1e-3)
    assert B * _gramian_rms(T, B) ** 2 == pytest.approx(h2**2, rel=1e-3)


@pytest.mark.reference
@pytest.mark.parametrize("kind", [k for k in LINKS if k != "none"])
def test_noise_gain_is_the_largest_gain_of_the_link(kind: str) -> None:
    """The link's noise gain is the maximum of |W_c(jω)| on a dense grid from 10⁻¹ to
    10⁹ rad/s (python-control's evaluation), to 1e-6: above the integrator's region."""
    link = LINKS[kind]
    num, den = link.polynomials()
    W_c = ct.tf(np.ravel(num).tolist(), np.ravel(den).tolist())
    w = np.logspace(-1, 9, 200_001)
    gain = float(np.max(np.abs(W_c(1j * w))))
    got = float(correction_costs(DRIVE, link).noise_gain)
    assert got == pytest.approx(gain, rel=1e-6)


def test_tunes_noise_figures_against_the_references(capsys: pytest.CaptureFixture[str]) -> None:
    """``tune --json``: the tuned real PD's noise current is the Gramian's band-limited
    RMS over the default 1000 Hz, its noise gain the peak of |W_c(jω)|."""
    status, out, _ = run(capsys, "tune", "--T-in", "0.117 ms", "--json")
    assert status == 0
    record = json.loads(out)
    link = ehsd.make_link("real-pd", **{k: v for k, v in record["link"].items() if k != "type"})
    costs = record["costs"]["tuned"]
    assert costs["noise_bandwidth"] == 1000.0
    assert costs["noise_current"] == pytest.approx(
        _gramian_rms(_t_ni(DRIVE, link), 1000.0), rel=1e-6
    )
    W_c = ct.tf(*(np.ravel(p).tolist() for p in link.polynomials()))
    peak = float(np.max(np.abs(W_c(1j * np.logspace(-1, 9, 100_001)))))
    assert costs["noise_gain"] == pytest.approx(peak, rel=1e-6)
