"""Coulomb and static friction of the nonlinear physical drive, against closed forms.

The friction law of :mod:`ehsd.compute.nonlinear` is
:math:`F_f = (F_c + (F_s - F_c)e^{-(v/v_s)^2})\\tanh(v/v_{reg})`: at a speed far above
``v_s`` and ``v_reg`` it is the Coulomb force :math:`F_c\\,\\mathrm{sign}(v)`; at rest it
holds up to :math:`F_s` (a creep below ``v_reg`` is what the regularisation leaves).

* A large step saturates the current, the spool opens fully and the piston runs at a
  constant velocity whose force balance :math:`A p_L = b v + F_c` and flow balance
  :math:`A v + C_{ip} p_L = K_v\\sqrt{(p_s - p_L)/2}` (symmetric cylinder, the spool at
  its stop, no external leakage) have a closed-form solution.
* A breakaway force above all the cylinder can push (:math:`A_A p_s + A_B p_{atm}`, the
  chamber A at the supply, B at absolute zero) holds the piston: its speed stays below the
  creep speed at which the law's friction first equals that force.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ehsd.compute.nonlinear import nonlinear_step
from ehsd.model.links import NoLink
from ehsd.model.physical import physical_preset

PAPER = physical_preset("paper")
#: Without the leakage across the piston, whose flow would limit the load pressure the
#: open valve can hold (to ~5 MPa on the paper's drive): at rest the chambers reach p_s, 0.
TIGHT = PAPER.replace(C_ip=0.0)


def _plateau(drive, F_c: float) -> tuple[float, float]:
    """``(v, p_L)`` of the saturated run: the flow and force balances, by fixed point."""
    A, b, C = float(drive.A_A), float(drive.b), float(drive.C_ip)
    K, p_s = float(drive.K_v), float(drive.p_s)
    v = 0.05
    for _ in range(200):
        p_L = (b * v + F_c) / A
        v = (K * math.sqrt((p_s - p_L) / 2) - C * p_L) / A
    return v, (b * v + F_c) / A


@pytest.mark.parametrize(("F_c", "F_s"), [(3e4, 3e4), (3e4, 4e4)], ids=["coulomb", "stribeck"])
def test_constant_velocity_against_coulomb_friction_is_the_closed_form_balance(
    F_c: float, F_s: float
) -> None:
    """Mid-travel, the piston's velocity and the load pressure p_A − p_B solve the flow and
    force balances with F_c·sign(v) to 1 % (the Stribeck excess has died out at that
    speed); without the friction the velocity would be ≥ 5 % higher."""
    drive = PAPER.replace(F_c=F_c, F_s=F_s, v_s=1e-3)
    _, resp = nonlinear_step(drive, NoLink(), 27.0, samples=2001)
    assert resp is not None
    v_want, p_want = _plateau(drive, F_c)
    assert _plateau(drive, 0.0)[0] > 1.05 * v_want  # the friction matters here
    mid = (resp.dy[0] > 0.25 * 0.3) & (resp.dy[0] < 0.25 * 0.7)
    assert mid.sum() > 20
    v = resp.state("v")[0][mid]
    p_L = (resp.state("p_A")[0] - resp.state("p_B")[0])[mid]
    assert np.all(np.abs(v / v_want - 1) < 0.01)
    assert np.all(np.abs(p_L / p_want - 1) < 0.01)


def _creep_speed(F_c: float, F_s: float, v_s: float, v_reg: float, force: float) -> float:
    """The smallest speed at which the friction law reaches ``force`` (a fine grid)."""
    v = np.geomspace(1e-6 * v_reg, 10 * v_s, 2_000_001)
    friction = (F_c + (F_s - F_c) * np.exp(-((v / v_s) ** 2))) * np.tanh(v / v_reg)
    k = int(np.argmax(friction >= force))
    assert friction[k] >= force and k > 0
    return float(v[k])


def test_static_friction_above_the_available_force_holds_the_piston() -> None:
    """F_s = 1.2 × the largest force the pressures can give, F_c below it: the piston
    creeps at most at the speed where the friction law first reaches that force (≈ 1.1
    v_reg), so it moves under 1e-4 of the 28 mm it was asked for, while the valve opens
    and the chambers go to the supply and towards absolute zero."""
    p_s, p_atm = float(PAPER.p_s), float(PAPER.p_atm)
    available = float(PAPER.A_A) * p_s + float(PAPER.A_B) * p_atm
    F_c, F_s, v_s, v_reg = 0.5 * available, 1.2 * available, 1e-2, 1e-6
    drive = TIGHT.replace(F_c=F_c, F_s=F_s, v_s=v_s, v_reg=v_reg)
    step, t_end = 3.0, 0.5
    fig, resp = nonlinear_step(drive, NoLink(), step, samples=2001, t_end=t_end)
    assert resp is not None and not bool(fig.failed)
    p_A, p_B = resp.state("p_A")[0], resp.state("p_B")[0]
    assert np.all(p_A <= p_s * (1 + 1e-6)) and np.all(p_B >= -p_atm)  # the bound holds
    assert float(np.max(p_A - p_B)) > 0.9 * p_s  # and the drive pushes with all it has
    creep = _creep_speed(F_c, F_s, v_s, v_reg, available)
    assert np.max(np.abs(resp.state("v")[0])) <= creep
    assert np.max(np.abs(resp.dy[0])) <= creep * t_end
    assert np.max(np.abs(resp.dy[0])) < 1e-4 * step / float(PAPER.k_fb)


def test_static_friction_below_the_available_force_lets_the_piston_go() -> None:
    """The same drive with F_s at half the available force travels most of the way in
    the same time (the test above holds the piston by the friction, not by its setup)."""
    available = float(PAPER.A_A) * float(PAPER.p_s)
    drive = TIGHT.replace(F_c=0.3 * available, F_s=0.5 * available, v_s=1e-2, v_reg=1e-6)
    step = 3.0
    _, resp = nonlinear_step(drive, NoLink(), step, samples=2001, t_end=0.5)
    assert resp is not None
    assert resp.dy[0][-1] > 0.5 * step / float(PAPER.k_fb)
