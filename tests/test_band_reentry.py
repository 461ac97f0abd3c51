"""Settling times of responses that enter the band, leave it and come back, by brute force.

The settling time of :func:`ehsd.step_quality` (the compiled kernel of
:mod:`ehsd.compute.kernels`) is the *last* entry into the band ``|y/y_ss − 1| <= band``.
Each design here enters the band early and leaves it again: a slow integral zero (a PID's)
that lifts the response past the band after it entered, a lightly damped cylinder whose
oscillation pokes out of the band, a lead-lag whose slow dipole drags the tail.  The
reference is computed here from scratch: the closed loop from ``control.tf`` blocks, its
step response exact on a fine grid (``scipy.linalg.expm`` of the augmented matrix), the
last grid point outside the band, then bisection on the exact ``y(t)`` to 1e-12 s.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pytest
import scipy.linalg as sl
from conftest import PAPER, ct_forward_path
from scipy.optimize import minimize_scalar

import ehsd

STEP = 27.0

#: (drive changes, link, band): each leaves the band after it first entered it.
CASES: dict[str, tuple[dict[str, float], ehsd.Link, float]] = {
    "pid-integral-bump": ({}, ehsd.PID(k_p=2.0, k_i=1.0, k_d=0.0, T_f=1e-3), 0.02),
    "light-pair-slow-mode": (
        {"zeta_c": 0.03},
        ehsd.PID(k_p=1.0, k_i=1.5, k_d=0.0, T_f=1e-3),
        0.02,
    ),
    "light-pair-oscillation": ({"zeta_c": 0.01, "k_eb": 3.0}, ehsd.NoLink(), 0.02),
    "lead-lag-dipole": ({"zeta_c": 0.05}, ehsd.LeadLag(k=6.0, T_1=0.3, T_2=0.24), 0.02),
    "lead-lag-dipole-wide-band": (
        {"zeta_c": 0.05},
        ehsd.LeadLag(k=6.0, T_1=0.3, T_2=0.24),
        0.05,
    ),
}


class _Exact:
    """The closed loop's step response, exact at any time (``expm`` of the balanced
    augmented matrix ``[[A, B·ΔU], [0, 0]]``), from python-control's realisation of
    ``feedback(G, k_fb)`` with ``G`` the blocks of Fig. 2 and the link."""

    def __init__(self, drive: ehsd.DriveParameters, link: ehsd.Link) -> None:
        d = {k: float(v) for k, v in drive.as_dict().items()}
        G = ct_forward_path(drive, link)
        closed = ct.ss(ct.feedback(G, d["k_fb"]))
        A, B, C = (np.asarray(m, dtype=float) for m in (closed.A, closed.B, closed.C))
        n = A.shape[0]
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = A
        M[:n, n] = B[:, 0] * STEP
        # balanced (a diagonal similarity): the realisation's condition number ~1e15
        # would cost expm eight digits
        self.M, T = sl.matrix_balance(M, permute=False)
        self.C = np.r_[C[0], 0.0] @ T
        self.z0 = np.linalg.solve(T, np.r_[np.zeros(n), 1.0])
        self.y_ss = float(-(C @ np.linalg.solve(A, B))[0, 0] * STEP)
        self.sigma = float(np.min(-np.linalg.eigvals(A).real))  # slowest decay rate

    def e(self, t: float) -> float:
        """``y(t)/y_ss − 1``."""
        return float(self.C @ (sl.expm(self.M * t) @ self.z0)) / self.y_ss - 1.0

    def grid(self, t_end: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``(t, e)`` on ``n`` equal steps over ``[0, t_end]``."""
        t = np.linspace(0.0, t_end, n + 1)
        step = sl.expm(self.M * t[1])
        z = self.z0.copy()
        e = np.empty(n + 1)
        for k in range(n + 1):
            e[k] = self.C @ z
            z = step @ z
        return t, e / self.y_ss - 1.0


def _bisect(f, a: float, b: float) -> float:  # type: ignore[no-untyped-def]
    fa = f(a)
    while b - a > 1e-12:
        m = 0.5 * (a + b)
        fm = f(m)
        if (fm > 0) == (fa > 0):
            a, fa = m, fm
        else:
            b = m
    return 0.5 * (a + b)


@pytest.mark.reference
@pytest.mark.parametrize("case", list(CASES))
def test_settling_time_is_the_last_entry(case: str) -> None:
    """The kernel's settling time is the brute force's last entry into the band, to
    1e-9 (relative; the exact |e| there is the band to 1e-12); the response did enter
    the band before and leave it again (the premise); the overshoot is the brute
    force's largest excursion, refined, to 1e-9 (relative)."""
    changes, link, band = CASES[case]
    drive = ehsd.DriveParameters(**{**PAPER, **changes})
    exact = _Exact(drive, link)
    t_end = 40.0 / exact.sigma  # the slowest mode down by e^-40: nothing can follow
    t, e = exact.grid(t_end, 200_000)
    out = np.abs(e) > band
    entries = np.flatnonzero(out[:-1] & ~out[1:])
    assert entries.size >= 2, "the case must enter the band, leave it and come back"
    k = int(entries[-1])
    assert not out[k + 1 :].any()
    ts = _bisect(lambda x: abs(exact.e(x)) - band, float(t[k]), float(t[k + 1]))
    q = ehsd.step_quality(drive, link, step=STEP, band=band)
    assert bool(q.settled)
    assert float(q.settling_time) == pytest.approx(ts, rel=1e-9)
    assert abs(exact.e(float(q.settling_time))) == pytest.approx(band, abs=1e-12)
    # the first entry lies well before: a kernel that kept it would be far off
    assert ts - t[int(entries[0]) + 1] > 0.01 * ts
    j = int(np.argmax(e))
    peak = minimize_scalar(
        lambda x: -exact.e(x),
        bounds=(t[max(j - 1, 0)], t[j + 1]),
        method="bounded",
        options={"xatol": 1e-12},
    )
    overshoot = 100.0 * -float(peak.fun)
    assert overshoot > 100 * band or case.startswith("light-pair-osc")
    assert float(q.overshoot_percent) == pytest.approx(overshoot, rel=1e-9)
