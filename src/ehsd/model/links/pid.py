"""The PID link with a filtered derivative."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ehsd.model.links.base import Coefficients, DriveScale, Link, TuningBounds
from ehsd.model.links.blocks import LinkRealisation, zero_blocks
from ehsd.model.links.lags import negligible_time
from ehsd.model.records import FloatArray, parameter

__all__ = ["PID"]


@dataclass(frozen=True, eq=False)
class PID(Link):
    r"""PID link with filtered derivative :math:`W_c = k_p + k_i/s + k_d s/(T_f s + 1)`.

    A zero ``k_i`` drops the integrator and a zero ``k_d`` the derivative filter from the
    realisation (no uncontrollable states); ``T_f = 0`` is the unfiltered derivative.

    Parameters
    ----------
    k_p
        Proportional gain [-], >= 0.
    k_i
        Integral gain [1/s], >= 0.
    k_d
        Derivative gain [s], >= 0.
    T_f
        Derivative filter time constant [s], >= 0.

    Examples
    --------
    >>> num, den = PID(k_p=2, k_i=10, k_d=0.01, T_f=0.001).polynomials()
    >>> num.round(6).tolist(), den.tolist()
    ([0.012, 2.01, 10.0], [0.001, 1.0, 0.0])
    """

    kind = "pid"
    title = "PID link"
    formula = "W_c = k_p + k_i/s + k_d·s/(T_f·s + 1)"
    k_p: float | FloatArray = parameter(
        unit="", label="proportional gain", latex="k_{p}", low=1e-6, high=1e6
    )
    k_i: float | FloatArray = parameter(
        unit="1/s", label="integral gain", latex="k_{i}", low=1e-6, high=1e6, default=0.0
    )
    k_d: float | FloatArray = parameter(
        unit="s", label="derivative gain", latex="k_{d}", low=1e-9, high=1e3, default=0.0
    )
    T_f: float | FloatArray = parameter(
        unit="s", label="filter time constant", latex="T_{f}", low=1e-6, high=100.0, default=0.0
    )

    @staticmethod
    def series(p: Any) -> tuple[Coefficients, Coefficients]:
        kp, ki, kd, tf = p.k_p, p.k_i, p.k_d, p.T_f
        return [kp * tf + kd, kp + ki * tf, ki], [tf, 1.0, 0.0]

    def polynomials(self) -> tuple[FloatArray, FloatArray]:
        p = self.values()
        # without a derivative term the filter is absent: keep the polynomials minimal
        p.T_f = np.where(np.asarray(p.k_d) > 0, p.T_f, 0.0)
        num, den = self.series(p)
        return self._stack(num), self._stack(den)

    def structure(self) -> FloatArray:
        ki = np.broadcast_to(np.asarray(self.k_i) > 0, self.shape)
        filt = np.broadcast_to((np.asarray(self.T_f) > 0) & (np.asarray(self.k_d) > 0), self.shape)
        return ki * 1.0 + filt * 2.0

    def realise(self) -> LinkRealisation:
        p = self.flat()
        n = p["k_p"].size
        code = np.unique(self.take(np.arange(n)).structure())
        self.one_structure()
        has_i, has_f = bool(int(code[0]) & 1), bool(int(code[0]) & 2)
        m = int(has_i) + int(has_f)
        A, B, C = zero_blocks(n, m)
        D = p["k_p"].copy()
        E = np.zeros(n)
        j = 0
        if has_i:
            B[:, j] = 1.0
            C[:, j] = p["k_i"]
            j += 1
        if has_f:
            A[:, j, j] = -1.0 / p["T_f"]
            B[:, j] = 1.0 / p["T_f"]
            C[:, j] = -p["k_d"] / p["T_f"]
            D = D + p["k_d"] / p["T_f"]
        else:
            E = p["k_d"].copy()
        return LinkRealisation(A, B, C, D, E)

    def tuned_remark(self, drive: Any) -> str | None:
        # k_i: any k_i > 0 makes the loop type 2, so only an exact zero avoids overshoot;
        # k_d: zero in effect when its derivative time k_d/k_p is negligible on the drive
        no_i = bool(np.all(np.asarray(self.k_i) == 0.0))
        k_p = np.maximum(np.asarray(self.k_p, dtype=float), 1e-300)
        no_d = negligible_time(np.asarray(self.k_d, dtype=float) / k_p, drive)
        parts = []
        if no_i:
            parts.append(
                "The PID's integral gain is tuned to zero: the cylinder already integrates, "
                "and with k_i > 0 the loop is of type 2, whose step response must overshoot."
            )
        if no_d:
            d = float(np.max(self.k_d))
            what = "the proportional link k_p" if no_i else "a PI link"
            parts.append(
                f"Its derivative gain is tuned to zero (k_d = {d:.2g} s, a derivative time "
                f"k_d/k_p below 1 % of the drive's smallest time constant): it is {what}."
                if no_i
                else f"The PID's derivative gain is tuned to zero (k_d = {d:.2g} s, a "
                "derivative time k_d/k_p below 1 % of the drive's smallest time constant): "
                f"it is {what}."
            )
        return " ".join(parts) or None

    @classmethod
    def tuning(cls, scale: DriveScale, *, realisable: bool = False) -> TuningBounds:
        # a realisable derivative: its filter at condition (3)'s inertia T_min/10
        bounds = {
            "k_p": (0.0, scale.k_max),
            "k_i": (0.0, 10.0 * scale.D_EHSD),
            "k_d": (0.0, scale.T_max),
        }
        return bounds, {"T_f": scale.T_min / 10}
