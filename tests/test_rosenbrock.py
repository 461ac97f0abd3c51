"""The two integrators of the nonlinear drive: Rodas4 (the default,
``method="rosenbrock"``) and the explicit Dormand–Prince 5(4) (``method="dopri5"``).

:mod:`test_nonlinear` runs with the default; every test of it that integrates is run
again here with Dormand–Prince (the small steps against the linear model, the rate limit,
the plateau, the mass balance, LSODA, the spool's stop and the load step), the figures of
the paper's 27 V step are the same from both, and the Rosenbrock kernel's analytic
Jacobian equals central differences of the compiled right-hand side.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
import test_nonlinear as tn

from ehsd.compute import _nonlinear_model as kern
from ehsd.compute.nonlinear import _prepare, nonlinear_step, reference_rhs
from ehsd.errors import ParameterError
from ehsd.model.links import NoLink, RealPD


@pytest.fixture
def dopri5(monkeypatch: pytest.MonkeyPatch) -> None:
    """test_nonlinear's nonlinear_step, with the other kernel (Dormand–Prince)."""
    monkeypatch.setattr(tn, "nonlinear_step", functools.partial(nonlinear_step, method="dopri5"))


@pytest.mark.usefixtures("dopri5")
@pytest.mark.parametrize(
    ("link", "limit"),
    [(NoLink(), True)] + [(link, False) for link in tn.LINKS[1:]],
    ids=lambda v: getattr(v, "kind", str(v)),
)
def test_small_step_gives_the_linear_figures(link, limit):
    tn.test_small_step_gives_the_linear_figures(link, limit)


@pytest.mark.usefixtures("dopri5")
def test_large_step_is_rate_limited_at_q_max_over_a():
    tn.test_large_step_is_rate_limited_at_q_max_over_a()


@pytest.mark.usefixtures("dopri5")
def test_plateau_with_leakage_and_friction_is_the_closed_form_balance():
    tn.test_plateau_with_leakage_and_friction_is_the_closed_form_balance()


@pytest.mark.usefixtures("dopri5")
@pytest.mark.parametrize("drive", [tn.PAPER, tn.OTHER], ids=["paper", "asymmetric-loaded"])
def test_mass_balance_of_each_chamber(drive):
    tn.test_mass_balance_of_each_chamber(drive)


@pytest.mark.usefixtures("dopri5")
def test_batched_integrator_agrees_with_solve_ivp():
    tn.test_batched_integrator_agrees_with_solve_ivp()


@pytest.mark.usefixtures("dopri5")
def test_spool_stays_within_its_stop_and_a_load_step_has_the_static_deflection():
    tn.test_spool_stays_within_its_stop_and_a_load_step_has_the_static_deflection()


LINKS_27V = [
    NoLink(),
    RealPD(k=6.0, T=0.04, T_in=0.0),
    RealPD(k=6.0, T=0.04, T_in=1.17e-4),
    RealPD(k=[2.0, 4.0, 8.0], T=[0.0, 0.03, 0.06], T_in=1.17e-4),
]


@pytest.mark.parametrize("link", LINKS_27V, ids=["none", "pd", "pd-t_in", "pd-batch"])
def test_figures_of_the_27_v_step_equal_dormand_prince(link):
    """rtol 1e-7, the paper's preset: the same figures (settling time within 1e-5) in far
    fewer steps, the spool's fast mode no longer limiting the step."""
    a, _ = nonlinear_step(tn.PAPER, link, 27.0, rtol=1e-7, method="dopri5")
    b, _ = nonlinear_step(tn.PAPER, link, 27.0, rtol=1e-7, method="rosenbrock")
    assert not np.any(b.failed)
    assert np.all(np.abs(b.settling_time / a.settling_time - 1) < 1e-5)
    assert np.all(np.abs(b.rise_time / a.rise_time - 1) < 1e-5)
    for name in ("peak_current", "peak_command", "peak_velocity", "p_min", "p_max"):
        x, y = getattr(a, name), getattr(b, name)
        assert np.allclose(y, x, rtol=1e-4, atol=1e-6 * np.max(np.abs(x))), name
    assert np.allclose(b.overshoot, a.overshoot, rtol=1e-3, atol=1e-4)
    assert np.allclose(b.saturated_time, a.saturated_time, rtol=1e-3, atol=1e-6)
    assert np.all(b.steps < a.steps / 5)


def test_unknown_method_is_refused():
    with pytest.raises(ParameterError):
        nonlinear_step(tn.PAPER, NoLink(), 27.0, method="euler")


@pytest.mark.parametrize("drive", [tn.PAPER, tn.OTHER], ids=["paper", "asymmetric-loaded"])
@pytest.mark.parametrize("link", tn.LINKS, ids=lambda link: link.kind)
def test_analytic_jacobian_equals_central_differences(drive, link):
    """Along a response that saturates the current and reaches the spool's stop: every
    entry (scaled by the states' sizes) to 1e-6 of the largest, off the model's switches
    (the stop, the spool's centre, where a difference straddles two branches)."""
    step = 2.0
    f, _, _ = reference_rhs(drive, link, step)
    prep = _prepare(
        drive.take([0], (1,)),
        link.take([0], (1,)),
        np.array([step]),
        limit_current=True,
        t_end=1.0,
        rtol=1.0,
    )
    size = prep.scale[0]
    m = prep.LA.shape[1]
    x_max = prep.P[0, kern.P_XMAX]
    _, resp = nonlinear_step(drive, link, step, samples=41, t_end=1.0, method="rosenbrock")
    n = size.size
    checked = 0
    for z in resp.states[0][1:]:
        if not 1e-6 * x_max < abs(z[m + 1]) < (1 - 1e-6) * x_max:
            continue
        J = np.zeros((n, n))
        kern.jacobian(
            z.copy(),
            prep.P[0],
            prep.LA[0],
            prep.LB[0],
            prep.LC[0],
            float(prep.LD[0]),
            prep.FA[0],
            prep.FB[0],
            prep.FC[0],
            float(prep.FD[0]),
            prep.fsig,
            0.0,
            J,
            np.zeros(n),
            np.zeros(n),
        )
        Jd = np.zeros((n, n))
        for j in range(n):
            h = 1e-7 * max(abs(z[j]), size[j])
            zp, zm = z.copy(), z.copy()
            zp[j] += h
            zm[j] -= h
            Jd[:, j] = (f(0.5, zp) - f(0.5, zm)) / (2 * h)
        S = size[None, :] / size[:, None]
        assert np.max(np.abs((J - Jd) * S)) <= 1e-6 * np.max(np.abs(Jd * S))
        checked += 1
    assert checked >= 10
