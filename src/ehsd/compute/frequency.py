r"""Frequency-domain analysis of the drive's loop: responses, stability margins, bandwidth.

The loop of Fig. 3 of the paper, broken at the feedback gauge, is

.. math:: L(s) = \frac{D_{EHSD}\,W_c(s)}{s\,P(s)},\qquad
          P(s) = (T_{cw}s+1)(T_{2a}^2s^2+T_{1a}s+1)(T_c^2s^2+2\zeta_cT_cs+1),

with :math:`D_{EHSD} = k_{eb}k_{Qi}k_{fb}/F` [1/s] and the correcting link
:math:`W_c = N_c/D_c`; the closed loop is :math:`W(s) = k_{yu}\,L/(1+L)` [m/V].

Every response is a product of the blocks' factors, each evaluated at :math:`j\omega`
(no expanded high-order polynomial is ever evaluated, so no digits are lost near the
resonances).  The phase is *continuous*: the drive's factors have positive imaginary
parts for :math:`\omega > 0`, so each contributes an ``atan2`` without jumps, and the
link's factors are followed through their roots; at :math:`\omega \to 0` the phase tends
to :math:`-90°\,q` for a loop with :math:`q` integrators (:math:`q = 1` for the drive with
a PD or lead-lag link, :math:`q = 2` with a PID link that has integral action).

Crossover frequencies are exact roots, not grid points: they are bracketed on a dense
logarithmic grid (:data:`GRID_POINTS` points from :math:`10^{-3}\omega_{low}` to
:math:`10^{3}\omega_{high}`, where :math:`\omega_{low}`, :math:`\omega_{high}` are the
smallest and largest corner frequencies of the blocks and the crossings of the loop's
low- and high-frequency asymptotes with 0 dB) and then refined by vectorised bisection
in :math:`\ln\omega` to a relative width below :data:`RTOL`, finished by one step of
linear interpolation.  Around every lightly damped pair of roots (natural frequency
:math:`\omega_n`, damping :math:`\zeta`) the grid has extra points
:math:`\omega_n e^{\zeta u}`, :math:`|u| \le 12`: the peak of a resonance that rises above
0 dB in a band narrower than the grid's step is not stepped over.  Two crossings closer
together than one step of these grids (a magnitude curve that just touches 0 dB) can be
missed.

Conventions follow python-control's ``stability_margins`` where it defines them:

``gain_margin_db``
    :math:`-20\log_{10}|L(j\omega_{pc})|` [dB] at a phase crossover :math:`\omega_{pc}`
    (the phase equals −180° modulo 360°); ``+inf`` if there is none.  Of several
    crossovers the one with the smallest :math:`|GM_{dB}|` is reported.
``phase_margin_deg``
    :math:`180° + \angle L(j\omega_{gc})` [deg] at a gain crossover :math:`\omega_{gc}`
    (:math:`|L| = 1`), with the continuous phase described above (python-control wraps
    the same number into [−180°, 180°)); ``+inf`` if there is none.  Of several
    crossovers the one with the smallest :math:`|PM|` wrapped into [−180°, 180°) is
    reported (the continuous value of it).
``bandwidth``
    The first frequency where :math:`|W(j\omega)|/|W(0)|` falls to :math:`1/\sqrt2`
    (−3.01 dB) [rad/s].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ehsd.compute.quality import plain_value
from ehsd.errors import ParameterError
from ehsd.model.links import Link
from ehsd.model.parameters import DriveParameters
from ehsd.model.poly import polyadd, polymul, trim
from ehsd.model.records import FloatArray
from ehsd.model.transfer import injection_polynomial, poles

__all__ = [
    "BODE_POINTS",
    "GRID_POINTS",
    "HALF_POWER_DB",
    "RTOL",
    "Margins",
    "bandwidth",
    "bode_data",
    "closed_loop_response",
    "margins",
    "open_loop_response",
]

ComplexArray = NDArray[np.complex128]
IntArray = NDArray[np.intp]

#: Points of the logarithmic grid on which crossovers are bracketed.
GRID_POINTS = 2000

#: Relative accuracy in ω to which every crossover is refined.
RTOL = 1e-12

#: The half-power level :math:`20\log_{10}(1/\sqrt2) \approx -3.0103` dB, the one
#: definition of the bandwidth in ehsd (:func:`bandwidth`'s default; python-control's
#: ``bandwidth`` takes −3 dB by default and gives this number with ``dbdrop=HALF_POWER_DB``).
HALF_POWER_DB = -10.0 * math.log10(2.0)

#: Points of the default Bode grid.
BODE_POINTS = 1000

#: Decades added to both ends of the corner and crossover frequencies for the Bode grid.
_BODE_DECADES = 1.0

#: Designs evaluated together on the dense grid (bounds the memory to a few MB).
_CHUNK = 128

_DB = 20.0 / math.log(10.0)  # dB per neper


# ------------------------------------------------------------------------- the loop


class _Polynomial:
    r"""A flat batch of real polynomials prepared for evaluation at :math:`j\omega`.

    ``p(s) = c_m s^m \prod_k (1 - \rho_k s)`` with ``c_m`` the lowest non-zero
    coefficient: ``m`` is the multiplicity of the root at the origin and the ``\rho_k``
    are the reciprocals of the other roots (0 where the degree is lower than the array's
    width).  Each factor :math:`1 - j\omega\rho_k` runs along a straight line from 1 that
    does not cross the negative real axis (unless the root lies on the imaginary axis), so
    the sum of their angles is the continuous phase of :math:`p(j\omega)/c_m`.
    """

    def __init__(self, coefficients: FloatArray) -> None:
        p = np.asarray(coefficients, dtype=np.float64)  # (N, k), highest power first
        self.coefficients = p
        n, k = p.shape
        low = p[:, ::-1]  # lowest power first
        nonzero = low != 0
        self.zero = ~nonzero.any(axis=1)
        self.m = np.argmax(nonzero, axis=1)
        rows = np.arange(n)
        self.degree = np.where(self.zero, 0, k - 1 - np.argmax(p != 0, axis=1))
        self.lowest = low[rows, self.m]
        self.highest = low[rows, self.degree]
        # monic x^r + b_1 x^(r-1) + ... + b_r with b_i = c_(m+i)/c_m: its roots are ρ_k
        r = k - 1
        idx = self.m[:, None] + np.arange(1, r + 1)[None, :]
        safe = np.where(self.zero, 1.0, self.lowest)
        b = np.where(idx < k, low[rows[:, None], np.minimum(idx, k - 1)], 0.0) / safe[:, None]
        if r == 0:
            self.rho: ComplexArray = np.zeros((n, 0), dtype=complex)
        else:
            companion = np.zeros((n, r, r))
            companion[:, 0, :] = -b
            companion[:, np.arange(1, r), np.arange(r - 1)] = 1.0
            self.rho = np.linalg.eigvals(companion).astype(complex)

    def value(self, s: np.ndarray, rows: IntArray) -> ComplexArray:
        """:math:`p(s)` by Horner's scheme; ``s`` has shape ``(len(rows), ...)``."""
        c = self.coefficients[rows]
        out = np.zeros(s.shape, dtype=complex)
        for j in range(c.shape[1]):
            out = out * s + _col(c[:, j], s.ndim)
        return out

    def phase(self, w: FloatArray, rows: IntArray) -> FloatArray:
        """Continuous :math:`\\arg p(j\\omega)` for ``ω > 0`` (up to rounding) [rad]."""
        phi = np.angle(self.lowest[rows]) + self.m[rows] * (np.pi / 2)
        out: FloatArray = np.broadcast_to(_col(phi, w.ndim), w.shape).copy()
        rho = self.rho[rows]
        for j in range(rho.shape[1]):
            out += np.angle(1.0 - 1j * w * _col(rho[:, j], w.ndim))
        return out

    def corners(self) -> FloatArray:
        """Moduli of the non-zero roots [rad/s], NaN where absent; shape ``(N, r)``."""
        a = np.abs(self.rho)
        with np.errstate(divide="ignore"):
            out: FloatArray = np.where(a > 0, 1.0 / a, np.nan)
        return out


def _col(a: np.ndarray, ndim: int) -> Any:
    """Per-design values ``(n,)`` shaped to broadcast against arrays ``(n, ...)``."""
    return a.reshape(a.shape[:1] + (1,) * (ndim - 1))


def _quadratic_corners(T: FloatArray, c: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Moduli of the roots of :math:`T^2s^2 + cs + 1` (both ``1/T`` if complex)."""
    disc = c * c - 4.0 * T * T
    root = np.sqrt(np.maximum(disc, 0.0))
    complex_ = disc < 0
    small = np.where(complex_, 1.0 / T, 2.0 / (c + root))
    large = np.where(complex_, 1.0 / T, (c + root) / (2.0 * T * T))
    return small, large


class _Loop:
    """The open loop of a flat batch of designs, evaluated factor by factor."""

    def __init__(self, drive: DriveParameters, link: Link) -> None:
        drive = link.drive_for(drive)  # a correction that changes the drive's own blocks
        shape = np.broadcast_shapes(drive.shape, link.shape)
        self.shape: tuple[int, ...] = shape
        self.size = int(np.prod(shape, dtype=np.int64))
        d = drive.flat(shape)
        self.D = np.broadcast_to(np.asarray(drive.D_EHSD, dtype=float), shape).ravel()
        self.k_yu = np.broadcast_to(np.asarray(drive.k_yu, dtype=float), shape).ravel()
        self.T_cw, self.T_2a, self.T_1a = d["T_cw"], d["T_2a"], d["T_1a"]
        self.T_c, self.zeta_c = d["T_c"], d["zeta_c"]
        num, den = link.polynomials()
        num = np.broadcast_to(num, (*shape, num.shape[-1])).reshape(self.size, -1)
        den = np.broadcast_to(den, (*shape, den.shape[-1])).reshape(self.size, -1)
        # an additional feedback u_f = (N_f/D_f)·y joins the gauge k_fb: the loop broken
        # at the error carries (D_f + N_f/k_fb)/D_f, the closed loop the inverse of it
        n_f, d_f = link.feedback_polynomials(drive)
        k_fb = np.broadcast_to(np.asarray(drive.k_fb, dtype=float), shape).ravel()
        n_f = np.broadcast_to(n_f, (*shape, n_f.shape[-1])).reshape(self.size, -1)
        d_f = np.broadcast_to(d_f, (*shape, d_f.shape[-1])).reshape(self.size, -1)
        if link.point == "input":
            sensed = trim(polyadd(d_f, n_f / k_fb[:, None]))
            self.num = _Polynomial(trim(polymul(num, sensed)))
            self.gauge = _Polynomial(d_f)  # D_f
            self.sensed = _Polynomial(sensed)  # D_f + N_f/k_fb
        else:
            # a feedback that joins after the electronic block: the loop is broken where
            # both paths pass (the winding's current, the cylinder's flow), and
            # L = D (N_c D_f + M N_f/k_fb)/(s P D_c D_f) (ehsd.model.transfer)
            inject = injection_polynomial(drive, link.point, num, den, shape)
            gauge = trim(polymul(num, d_f))
            whole = trim(polyadd(gauge, polymul(inject, n_f / k_fb[:, None])))
            self.num = _Polynomial(whole)
            self.gauge = _Polynomial(gauge)  # N_c D_f
            self.sensed = _Polynomial(whole)  # N_c D_f + M N_f/k_fb
        self.den = _Polynomial(trim(polymul(den, d_f)))
        if np.any(self.den.zero):
            raise ParameterError("link", link.describe(), "a link with a non-zero denominator")
        #: integrators of the loop: the cylinder's one, the link's poles at the origin,
        #: less the link's zeros there
        self.type = 1 + self.den.m - self.num.m

    def share(self, w: FloatArray, rows: IntArray) -> ComplexArray:
        r""":math:`D_f/(D_f + N_f/k_{fb})` at :math:`s = j\omega`: the part of the gauge in
        the whole feedback (1 without an additional feedback)."""
        s: ComplexArray = (1j * w).astype(np.complex128)
        out: ComplexArray = self.gauge.value(s, rows) / self.sensed.value(s, rows)
        return out

    def factors(
        self, w: FloatArray, rows: IntArray
    ) -> tuple[ComplexArray, ComplexArray, tuple[ComplexArray, ...]]:
        r"""``D N_c``, ``D_c`` and the drive's lag factors at :math:`s = j\omega`.

        The lags are :math:`s`, :math:`1+sT_{cw}`, :math:`1-T_{2a}^2\omega^2+sT_{1a}` and
        :math:`1-T_c^2\omega^2+2\zeta_cT_cs`; ``w`` has shape ``(len(rows), ...)``.
        """
        s: ComplexArray = (1j * w).astype(np.complex128)
        T_cw, T_2a, T_1a = (_col(a[rows], w.ndim) for a in (self.T_cw, self.T_2a, self.T_1a))
        T_c, zeta = _col(self.T_c[rows], w.ndim), _col(self.zeta_c[rows], w.ndim)
        # 1 − (ωT)² as a product: no cancellation near the resonance
        amp = (1.0 - w * T_2a) * (1.0 + w * T_2a) + s * T_1a
        cyl = (1.0 - w * T_c) * (1.0 + w * T_c) + 2.0 * s * zeta * T_c
        forward = _col(self.D[rows], w.ndim) * self.num.value(s, rows)
        return forward, self.den.value(s, rows), (s, 1.0 + s * T_cw, amp, cyl)

    def terms(self, w: FloatArray, rows: IntArray) -> tuple[ComplexArray, ComplexArray]:
        r"""``(D N_c, s P D_c)`` at :math:`s = j\omega`, so that ``L = first/second``."""
        forward, dc, (s, f_cw, f_a, f_c) = self.factors(w, rows)
        return forward, dc * s * f_cw * f_a * f_c

    def log_mag_phase(self, w: FloatArray, rows: IntArray) -> tuple[FloatArray, FloatArray]:
        r""":math:`\ln|L(j\omega)|` and the continuous :math:`\angle L(j\omega)` [rad], ω > 0."""
        forward, dc, (s, f_cw, f_a, f_c) = self.factors(w, rows)
        with np.errstate(divide="ignore", invalid="ignore"):
            L = forward / (dc * s * f_cw * f_a * f_c)
            log_mag: FloatArray = np.log(np.abs(L))
        # the drive's factors have Im > 0: their angles are continuous; the link's are
        # followed through its roots.  The sum picks the branch of the exact angle of L.
        followed = (
            self.num.phase(w, rows)
            - self.den.phase(w, rows)
            - np.pi / 2
            - np.angle(f_cw)
            - np.angle(f_a)
            - np.angle(f_c)
        )
        direct = np.angle(L)
        phase: FloatArray = direct + 2 * np.pi * np.round((followed - direct) / (2 * np.pi))
        return log_mag, phase

    def dc_ratio(self) -> FloatArray:
        """:math:`W(0)/k_{yu}`: 1 with an integrator, :math:`L_0/(1+L_0)` without, else 0."""
        L0 = self.D * self.num.lowest / self.den.lowest
        out: FloatArray = np.where(self.type > 0, 1.0, np.where(self.type == 0, L0 / (1 + L0), 0.0))
        return out

    def resonances(self) -> tuple[FloatArray, FloatArray]:
        r"""Natural frequencies [rad/s] and damping ratios of every pair of complex roots
        of the loop (the amplifier's, the cylinder's, the link's zeros and poles), shape
        ``(N, k)``, NaN where a column has no such pair.

        Near a pair with damping :math:`\zeta` the magnitude and the phase change over a
        width :math:`\sim\zeta` in :math:`\ln\omega`: narrower than the grid's step for a
        lightly damped one.
        """
        T_2a = np.where(self.T_1a < 2.0 * self.T_2a, self.T_2a, np.nan)  # complex roots
        T_c = np.where(self.zeta_c < 1.0, self.T_c, np.nan)
        drive_w = np.stack([1.0 / T_2a, 1.0 / T_c], axis=1)
        drive_z = np.stack([self.T_1a / (2.0 * T_2a), np.where(T_c > 0, self.zeta_c, np.nan)], 1)
        rho = np.concatenate([self.num.rho, self.den.rho], axis=1)
        pair = rho.imag > 0  # one of each conjugate pair
        with np.errstate(divide="ignore", invalid="ignore"):
            root_w = np.where(pair, 1.0 / np.abs(rho), np.nan)
            root_z = np.where(pair, np.abs(rho.real) / np.abs(rho), np.nan)
        w_n: FloatArray = np.concatenate([drive_w, root_w], axis=1)
        zeta: FloatArray = np.concatenate([drive_z, root_z], axis=1)
        return w_n, zeta

    def corners(self) -> FloatArray:
        """Corner frequencies of every block and the 0-dB crossings of the asymptotes.

        Shape ``(N, k)`` [rad/s], NaN where a feature is absent.
        """
        amp = _quadratic_corners(self.T_2a, self.T_1a)
        cyl = _quadratic_corners(self.T_c, 2.0 * self.zeta_c * self.T_c)
        nz = ~self.num.zero
        lowest = np.abs(self.num.lowest / self.den.lowest)
        highest = np.abs(self.num.highest / self.den.highest)
        q = self.type
        with np.errstate(divide="ignore", invalid="ignore"):
            low = np.where(nz & (q > 0), (self.D * lowest) ** (1.0 / np.maximum(q, 1)), np.nan)
            r = 6 + self.den.degree - self.num.degree  # relative degree of L
            K = self.D * highest / (self.T_cw * self.T_2a**2 * self.T_c**2)
            high = np.where(nz & (r > 0), K ** (1.0 / np.maximum(r, 1)), np.nan)
        columns = [1.0 / self.T_cw, *amp, *cyl, low, high]
        out: FloatArray = np.concatenate(
            [np.stack(columns, axis=1), self.num.corners(), self.den.corners()], axis=1
        )
        return out


# ------------------------------------------------------------------------- responses


def _omega(omega: ArrayLike, *, positive: bool) -> FloatArray:
    try:
        w = np.array(omega, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError("omega", omega, "real angular frequencies [rad/s]") from None
    if not np.all(np.isfinite(w)) or (positive and not np.all(w > 0)):
        bad = w[~(np.isfinite(w) & ((w > 0) | (not positive)))].flat[0] if w.ndim else w
        expected = "finite angular frequencies > 0 [rad/s]" if positive else "finite [rad/s]"
        raise ParameterError("omega", float(bad), expected)
    return w


def _loop_at(
    drive: DriveParameters, link: Link, omega: ArrayLike
) -> tuple[_Loop, FloatArray, IntArray]:
    """The loop of the designs, the frequencies ``omega`` (ω = 0 allowed) and the rows of
    the batch, for a frequency response."""
    w = _omega(omega, positive=False)
    loop = _Loop(drive, link)
    return loop, w, np.arange(loop.size)


def _on_batch(loop: _Loop, w: FloatArray) -> FloatArray:
    out: FloatArray = np.broadcast_to(w, (loop.size, *w.shape))
    return out


def open_loop_response(drive: DriveParameters, link: Link, omega: ArrayLike) -> ComplexArray:
    r"""Open-loop frequency response :math:`L(j\omega)` [-].

    .. math:: L(j\omega) = \frac{D_{EHSD}\,N_c(j\omega)}{j\omega\,(1+j\omega T_{cw})
              (1-T_{2a}^2\omega^2+j\omega T_{1a})(1-T_c^2\omega^2+2j\zeta_c\omega T_c)
              \,D_c(j\omega)}

    evaluated as a product of the factors.

    Parameters
    ----------
    drive, link
        The designs (broadcast together).
    omega
        Angular frequencies [rad/s], any shape (at ω = 0 the loop's integrator gives an
        infinite or undefined value).

    Returns
    -------
    numpy.ndarray
        Complex, shape ``batch_shape + omega.shape``.

    Examples
    --------
    >>> import ehsd
    >>> L = open_loop_response(ehsd.preset("paper"), ehsd.NoLink(), [1.0, 10.0])
    >>> np.abs(L).round(4).tolist()
    [10.6823, 1.0637]
    """
    loop, w, rows = _loop_at(drive, link, omega)
    with np.errstate(divide="ignore", invalid="ignore"):
        forward, back = loop.terms(_on_batch(loop, w), rows)
        L: ComplexArray = forward / back
    return L.reshape(*loop.shape, *w.shape)


def closed_loop_response(drive: DriveParameters, link: Link, omega: ArrayLike) -> ComplexArray:
    r"""Closed-loop frequency response :math:`W(j\omega) = k_{yu}\,L/(1+L)` [m/V].

    Computed as :math:`k_{yu}/(1 + 1/L)` with :math:`1/L` formed from the factors, so it
    is finite at ω = 0 (:math:`W(0) = k_{yu}` for a loop with an integrator).

    Parameters
    ----------
    drive, link
        The designs (broadcast together).
    omega
        Angular frequencies [rad/s], any shape.

    Returns
    -------
    numpy.ndarray
        Complex [m/V], shape ``batch_shape + omega.shape``.

    Examples
    --------
    >>> import ehsd
    >>> W = closed_loop_response(ehsd.preset("paper"), ehsd.RealPD(k=6, T=0.04), [0.0, 50.0])
    >>> (np.abs(W) * 108).round(4).tolist()   # |W|/k_yu
    [1.0, 0.901]
    """
    loop, w, rows = _loop_at(drive, link, omega)
    with np.errstate(divide="ignore", invalid="ignore"):
        forward, back = loop.terms(_on_batch(loop, w), rows)
        share = loop.share(_on_batch(loop, w), rows)
        W: ComplexArray = _col(loop.k_yu, w.ndim + 1) * share / (1.0 + back / forward)
    return W.reshape(*loop.shape, *w.shape)


# ------------------------------------------------------------------------- root finding


def _refine(
    fun: Callable[[FloatArray, IntArray], FloatArray],
    rows: IntArray,
    lo: FloatArray,
    hi: FloatArray,
) -> FloatArray:
    """Roots of ``fun(ω, rows)`` in the brackets ``[lo, hi]`` (a sign change in each).

    Bisection in ``ln ω`` until the bracket's relative width is below :data:`RTOL`, then
    one step of linear interpolation inside it.  All brackets advance together.
    """
    x_lo, x_hi = np.log(lo), np.log(hi)
    f_lo, f_hi = fun(lo, rows), fun(hi, rows)
    for _ in range(200):
        # a converged bracket is frozen, so a design's root does not depend on its batch
        active = x_hi - x_lo > 0.25 * RTOL
        if not np.any(active):
            break
        x_mid = 0.5 * (x_lo + x_hi)
        f_mid = fun(np.exp(x_mid), rows)
        same = np.sign(f_mid) == np.sign(f_lo)
        low, high = active & same, active & ~same
        x_lo, f_lo = np.where(low, x_mid, x_lo), np.where(low, f_mid, f_lo)
        x_hi, f_hi = np.where(high, x_mid, x_hi), np.where(high, f_mid, f_hi)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.clip(f_lo / (f_lo - f_hi), 0.0, 1.0)
    t = np.where(np.isfinite(t), t, 0.5)
    root: FloatArray = np.exp(x_lo + t * (x_hi - x_lo))
    return root


def _limits(
    loop: _Loop,
    omega_min: ArrayLike | None,
    omega_max: ArrayLike | None,
) -> tuple[FloatArray, FloatArray]:
    """Per-design ends of the bracketing grid [rad/s]."""
    features = loop.corners()
    lo = 1e-3 * np.nanmin(features, axis=1)
    hi = 1e3 * np.nanmax(features, axis=1)
    for name, value, target in (("omega_min", omega_min, lo), ("omega_max", omega_max, hi)):
        if value is None:
            continue
        v = np.asarray(value, dtype=np.float64)
        if not np.all(np.isfinite(v) & (v > 0)):
            raise ParameterError(name, value, "finite angular frequencies > 0 [rad/s]")
        try:
            target[...] = np.broadcast_to(v, loop.shape).ravel()
        except ValueError:
            raise ParameterError(
                name, f"an array of shape {v.shape}", f"a shape broadcasting to {loop.shape}"
            ) from None
    if not np.all(lo < hi):
        raise ParameterError("omega_min", omega_min, "a frequency below omega_max")
    return lo, hi


def _grid(lo: FloatArray, hi: FloatArray, points: int) -> FloatArray:
    t = np.linspace(0.0, 1.0, points)
    w: FloatArray = np.exp(np.log(lo)[:, None] + t[None, :] * np.log(hi / lo)[:, None])
    return w


#: Offsets, in damping ratios, of the points added around each lightly damped pair
#: of roots: :math:`\omega_n e^{\zeta u}` for these :math:`u`.
_LOCAL = np.linspace(-12.0, 12.0, 193)


def _local_grid(loop: _Loop, rows: IntArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    r"""The points :math:`\omega_n e^{\zeta u}` (:data:`_LOCAL`) around each pair of
    complex roots with :math:`\zeta < 1` of the designs ``rows``, within ``[lo, hi]``
    (``lo`` where a pair is absent), shape ``(len(rows), k·len(_LOCAL))``.

    Without them the magnitude's peak at a lightly damped resonance, which rises above
    0 dB in a band narrower than the dense grid's step, is stepped over: its two gain
    crossovers (and the phase's fast turn there) are missed.
    """
    w_n, zeta = (a[rows] for a in loop.resonances())
    zeta = np.minimum(zeta, 1.0)
    with np.errstate(invalid="ignore"):
        w = w_n[:, :, None] * np.exp(zeta[:, :, None] * _LOCAL[None, None, :])
    w = w.reshape(len(rows), -1)
    inside = np.isfinite(w) & (w >= lo[:, None]) & (w <= hi[:, None])
    out: FloatArray = np.where(inside, w, lo[:, None])
    return out


def _select(
    design: IntArray,
    margin: FloatArray,
    root: FloatArray,
    n: int,
    missing: float,
    distance: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Per design, the margin with the smallest ``distance`` (by default its magnitude)
    and its crossover (lowest ω on ties).

    Designs without a crossover get ``missing`` and NaN.
    """
    value = np.full(n, missing)
    where = np.full(n, np.nan)
    if design.size:
        key = np.abs(margin) if distance is None else distance
        order = np.lexsort((root, key, design))
        uniq, start = np.unique(design[order], return_index=True)
        value[uniq] = margin[order[start]]
        where[uniq] = root[order[start]]
    return value, where


# ------------------------------------------------------------------------- margins


@dataclass(frozen=True, eq=False)
class Margins:
    """Stability margins of a batch of designs (arrays of the batch's shape).

    See the module documentation for the definitions and for which crossover is
    reported when there are several.

    Attributes
    ----------
    gain_margin_db
        :math:`-20\\log_{10}|L(j\\omega_{pc})|` [dB]; ``+inf`` without a phase crossover.
    phase_crossover
        :math:`\\omega_{pc}`, where the phase is −180° (mod 360°) [rad/s]; NaN if none.
    phase_margin_deg
        :math:`180° + \\angle L(j\\omega_{gc})` [deg], continuous phase; ``+inf`` without
        a gain crossover.
    gain_crossover
        :math:`\\omega_{gc}`, where :math:`|L| = 1` [rad/s]; NaN if none.
    stable
        The closed loop's poles all lie in the open left half-plane (``ehsd.poles``).
    """

    gain_margin_db: FloatArray
    phase_crossover: FloatArray
    phase_margin_deg: FloatArray
    gain_crossover: FloatArray
    stable: np.ndarray

    FIELDS: ClassVar[tuple[str, ...]] = (
        "gain_margin_db",
        "phase_crossover",
        "phase_margin_deg",
        "gain_crossover",
        "stable",
    )

    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape."""
        return tuple(self.stable.shape)

    def record(self, index: int | tuple[int, ...] = ()) -> dict[str, Any]:
        """Margins of one design as plain Python values (``None`` for inf and NaN).

        Parameters
        ----------
        index
            Position of the design in the batch (``()`` for a single design).

        Examples
        --------
        >>> import ehsd
        >>> sorted(margins(ehsd.preset("paper"), ehsd.NoLink()).record())
        ['gain_crossover', 'gain_margin_db', 'phase_crossover', 'phase_margin_deg', 'stable']
        """
        return {name: plain_value(np.asarray(getattr(self, name))[index]) for name in self.FIELDS}


def margins(
    drive: DriveParameters,
    link: Link,
    *,
    omega_min: ArrayLike | None = None,
    omega_max: ArrayLike | None = None,
    points: int = GRID_POINTS,
) -> Margins:
    r"""Gain and phase margins and their crossover frequencies, refined to :data:`RTOL`.

    .. math:: GM = -20\log_{10}|L(j\omega_{pc})|,\quad \angle L(j\omega_{pc}) = -180°
              \pmod{360°};\qquad PM = 180° + \angle L(j\omega_{gc}),\quad
              |L(j\omega_{gc})| = 1.

    Of several crossovers, the one nearest to instability in the absolute sense is
    reported, as python-control's ``stability_margins`` does: the smallest
    :math:`|GM_{dB}|` and the smallest :math:`|PM|` modulo 360° (wrapped into
    [−180°, 180°)).

    Parameters
    ----------
    drive, link
        The designs (broadcast together).
    omega_min, omega_max
        Ends of the bracketing grid [rad/s] (scalars or arrays broadcasting to the
        batch); by default three decades beyond the smallest and largest corner
        frequencies.
    points
        Points of the bracketing grid.

    Returns
    -------
    Margins
        Arrays of the batch's shape.

    Examples
    --------
    >>> import ehsd
    >>> m = margins(ehsd.preset("paper"), ehsd.NoLink())
    >>> round(float(m.gain_margin_db), 3), round(float(m.phase_margin_deg), 3)
    (28.685, 82.42)
    >>> round(float(m.phase_crossover), 3), round(float(m.gain_crossover), 4)
    (179.016, 10.6312)
    """
    if not isinstance(points, int) or points < 2:
        raise ParameterError("points", points, "a whole number >= 2")
    loop = _Loop(drive, link)
    lo, hi = _limits(loop, omega_min, omega_max)
    n = loop.size
    gain_brackets: list[tuple[IntArray, FloatArray, FloatArray]] = []
    phase_brackets: list[tuple[IntArray, FloatArray, FloatArray, FloatArray]] = []
    for start in range(0, n, _CHUNK):
        rows = np.arange(start, min(start + _CHUNK, n))
        w = np.sort(
            np.concatenate(
                [_grid(lo[rows], hi[rows], points), _local_grid(loop, rows, lo[rows], hi[rows])],
                axis=1,
            ),
            axis=1,
        )
        log_mag, phase = loop.log_mag_phase(w, rows)
        ok = np.isfinite(log_mag) & np.isfinite(phase)
        pair = ok[:, :-1] & ok[:, 1:]
        # gain crossovers: ln|L| changes sign
        above = log_mag > 0
        i, j = np.nonzero(pair & (above[:, :-1] != above[:, 1:]))
        gain_brackets.append((rows[i], w[i, j], w[i, j + 1]))
        # phase crossovers: the phase passes −180° + 360°·k
        turn = np.floor((np.where(ok, phase, 0.0) + np.pi) / (2 * np.pi))
        i, j = np.nonzero(pair & (turn[:, :-1] != turn[:, 1:]))
        level = -np.pi + 2 * np.pi * np.maximum(turn[i, j], turn[i, j + 1])
        phase_brackets.append((rows[i], w[i, j], w[i, j + 1], level))
    # refine all brackets of the batch together
    design, w_lo, w_hi = (np.concatenate(parts) for parts in zip(*gain_brackets, strict=True))
    root = _refine(lambda x, r: loop.log_mag_phase(x, r)[0], design, w_lo, w_hi)
    pm_all = 180.0 + np.degrees(loop.log_mag_phase(root, design)[1])
    # the nearest to instability: the least angle to −180° modulo 360°, as python-control
    # wraps it (a continuous PM of −271.8° is 88.2° from −1, nearer than one of 97.7°)
    wrapped = np.abs(np.remainder(pm_all + 180.0, 360.0) - 180.0)
    pm, wgc = _select(design, pm_all, root, n, math.inf, wrapped)
    design, w_lo, w_hi, level = (
        np.concatenate(parts) for parts in zip(*phase_brackets, strict=True)
    )

    def off_level(x: FloatArray, r: IntArray) -> FloatArray:
        return loop.log_mag_phase(x, r)[1] - level

    root = _refine(off_level, design, w_lo, w_hi)
    gm_all = -_DB * loop.log_mag_phase(root, design)[0]
    gm, wpc = _select(design, gm_all, root, n, math.inf)
    stable = np.asarray(poles(drive, link).stable).reshape(loop.shape)
    return Margins(
        gain_margin_db=gm.reshape(loop.shape),
        phase_crossover=wpc.reshape(loop.shape),
        phase_margin_deg=pm.reshape(loop.shape),
        gain_crossover=wgc.reshape(loop.shape),
        stable=stable,
    )


# ------------------------------------------------------------------------- bandwidth


def bandwidth(
    drive: DriveParameters,
    link: Link,
    *,
    dbdrop: float = HALF_POWER_DB,
    points: int = GRID_POINTS,
) -> FloatArray:
    r"""Closed-loop bandwidth [rad/s]: the first ω where :math:`|W(j\omega)|/|W(0)|`
    falls to :math:`1/\sqrt2` (the half-power level, −3.0103 dB; another level with
    ``dbdrop``).

    As python-control's ``bandwidth`` with ``dbdrop=HALF_POWER_DB`` (its default, −3 dB,
    gives a 0.2 % lower frequency): the first frequency of the dense grid below the
    level brackets the root, which is then refined to :data:`RTOL`.  NaN where the closed
    loop is unstable or :math:`W(0) = 0`; ``inf`` where the gain never drops that far.

    Parameters
    ----------
    drive, link
        The designs (broadcast together).
    dbdrop
        The drop below the static gain [dB], < 0 (default :data:`HALF_POWER_DB`,
        :math:`20\log_{10}(1/\sqrt2)` = −3.0103 dB).
    points
        Points of the bracketing grid.

    Returns
    -------
    numpy.ndarray
        Shape ``batch_shape`` [rad/s].

    Examples
    --------
    >>> import ehsd
    >>> round(float(bandwidth(ehsd.preset("paper"), ehsd.NoLink())), 4)
    12.3613
    """
    if not (isinstance(dbdrop, (int, float)) and math.isfinite(dbdrop) and dbdrop < 0):
        raise ParameterError("dbdrop", dbdrop, "a finite, negative drop in dB")
    if not isinstance(points, int) or points < 2:
        raise ParameterError("points", points, "a whole number >= 2")
    loop = _Loop(drive, link)
    lo, hi = _limits(loop, None, None)
    n = loop.size
    level = dbdrop / _DB  # in nepers
    dc = np.abs(loop.dc_ratio())
    out = np.full(n, np.inf)

    def drop(x: FloatArray, r: IntArray) -> FloatArray:
        forward, back = loop.terms(x, r)
        with np.errstate(divide="ignore", invalid="ignore"):
            g: FloatArray = (
                np.log(np.abs(loop.share(x, r)))
                - np.log(np.abs(1.0 + back / forward))
                - np.log(_col(dc[r], x.ndim))
            )
        return g - level

    brackets: list[tuple[IntArray, FloatArray, FloatArray]] = []
    for start in range(0, n, _CHUNK):
        rows = np.arange(start, min(start + _CHUNK, n))
        w = _grid(lo[rows], hi[rows], points)
        below = drop(w, rows) < 0
        k = np.flatnonzero(below.any(axis=1))
        j = np.argmax(below[k], axis=1)
        # (the grid starts three decades below every corner: j = 0 does not occur in
        # practice; the bracket is then widened downwards)
        w_lo = np.where(j > 0, w[k, np.maximum(j - 1, 0)], w[k, 0] * 1e-6)
        brackets.append((rows[k], w_lo, w[k, j]))
    design, w_lo, w_hi = (np.concatenate(parts) for parts in zip(*brackets, strict=True))
    out[design] = _refine(drop, design, w_lo, w_hi)
    stable = np.asarray(poles(drive, link).stable).ravel()
    out[~stable | (dc == 0)] = np.nan
    result: FloatArray = out.reshape(loop.shape)
    return result


# ------------------------------------------------------------------------- Bode data


def bode_data(
    drive: DriveParameters, link: Link, omega: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""Magnitude [dB] and continuous phase [deg] of :math:`L(j\omega)`, for Bode plots.

    .. math:: |L|_{dB} = 20\log_{10}|L(j\omega)|,\qquad
              \varphi = \angle L(j\omega) \to -90°\,q \ (\omega \to 0),

    :math:`q` the number of the loop's integrators; the phase has no 360° jumps.

    Parameters
    ----------
    drive, link
        The designs (broadcast together).
    omega
        Angular frequencies [rad/s], > 0, any shape.  By default :data:`BODE_POINTS`
        log-spaced points from a decade below the smallest corner or crossover frequency
        of the batch to a decade above the largest one (rounded to whole decades).

    Returns
    -------
    omega, magnitude_db, phase_deg
        ``omega`` [rad/s] as used; the others have shape ``batch_shape + omega.shape``.

    Examples
    --------
    >>> import ehsd
    >>> w, mag, ph = bode_data(ehsd.preset("paper"), ehsd.NoLink())
    >>> w.shape, float(w[0]), float(w[-1])
    ((1000,), 1.0, 10000.0)
    >>> round(float(ph[0]), 2), round(float(ph[-1]), 2)
    (-90.72, -534.16)
    """
    loop = _Loop(drive, link)
    if omega is None:
        m = margins(drive, link)
        features = np.concatenate(
            [
                loop.corners().ravel(),
                np.ravel(m.gain_crossover),
                np.ravel(m.phase_crossover),
            ]
        )
        features = features[np.isfinite(features) & (features > 0)]
        lo = math.floor(math.log10(float(features.min())) - _BODE_DECADES)
        hi = math.ceil(math.log10(float(features.max())) + _BODE_DECADES)
        w = np.logspace(lo, hi, BODE_POINTS)
    else:
        w = _omega(omega, positive=True)
    log_mag, phase = loop.log_mag_phase(_on_batch(loop, w), np.arange(loop.size))
    shape = (*loop.shape, *w.shape)
    return w, (_DB * log_mag).reshape(shape), np.degrees(phase).reshape(shape)
