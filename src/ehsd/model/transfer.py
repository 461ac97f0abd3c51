r"""Closed-loop transfer function, eq. (4) of the paper, its poles and stability.

With :math:`W_c = N_c/D_c` and
:math:`P(s) = (T_{cw}s+1)(T_{2a}^2s^2+T_{1a}s+1)(T_c^2s^2+2\zeta_cT_cs+1)` the closed loop is

.. math:: W(s) = \frac{\Delta y}{\Delta U}
          = k_{yu}\,\frac{N_c(s)}{N_c(s) + s\,P(s)\,D_c(s)/D_{EHSD}},

which for :math:`W_c = Ts + k` is eq. (4): constant term of the denominator :math:`a_0 = k`,
:math:`a_1 = T + 1/D_{EHSD}`, …  The polynomials are formed from the blocks' factors (sums
of products, no cancellation); simulation never uses them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ehsd.model.links import Link
from ehsd.model.parameters import DriveParameters
from ehsd.model.poly import polyadd, polymul, trim
from ehsd.model.records import FloatArray, batch_shape
from ehsd.model.scheme import closed_loop, structure_groups

if TYPE_CHECKING:
    import control

__all__ = [
    "PoleTable",
    "TransferFunction",
    "closed_loop_polynomials",
    "loop_polynomials",
    "poles",
    "to_control",
    "transfer_function",
]


def _factors(d: dict[str, FloatArray]) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""The drive's lag factors as coefficient rows of the flat drive ``d``: the winding
    :math:`T_{cw}s+1`, the amplifier :math:`T_{2a}^2s^2+T_{1a}s+1` and the cylinder
    :math:`T_c^2s^2+2\zeta_cT_cs+1`, each ``(N, degree + 1)``."""
    T_cw = d["T_cw"]
    n = T_cw.size
    winding = np.empty((n, 2))
    winding[:, 0] = T_cw
    winding[:, 1] = 1.0
    amplifier = np.empty((n, 3))
    amplifier[:, 0] = d["T_2a"] ** 2
    amplifier[:, 1] = d["T_1a"]
    amplifier[:, 2] = 1.0
    cylinder = np.empty((n, 3))
    cylinder[:, 0] = d["T_c"] ** 2
    cylinder[:, 1] = 2 * d["zeta_c"] * d["T_c"]
    cylinder[:, 2] = 1.0
    return winding, amplifier, cylinder


def drive_polynomial(drive: DriveParameters, shape: tuple[int, ...] | None = None) -> FloatArray:
    """:math:`P(s)`, the product of the drive's lag factors (highest power first); flat,
    ``(size, 6)``.  A single drive keeps its own (read-only): a tuner asks for it at every
    design."""

    def product() -> FloatArray:
        winding, amplifier, cylinder = _factors(drive.flat(shape))
        return polymul(polymul(winding, amplifier), cylinder)

    if drive.shape == () and not shape:
        return drive._derived("P", lambda: _read_only(product()))
    return product()


def _read_only(a: FloatArray) -> FloatArray:
    a.setflags(write=False)
    return a


def _cancel_s(num: FloatArray, den: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Cancel, design by design, powers of ``s`` common to numerator and denominator
    (rows shift right, zero-padded on the left); without one, the arrays themselves."""
    if not (den[:, -1] == 0).any() or not ((num[:, -1] == 0) & (den[:, -1] == 0)).any():
        return num, den
    num, den = num.copy(), den.copy()
    for _ in range(num.shape[-1] - 1):
        common = (num[:, -1] == 0) & (den[:, -1] == 0) & np.any(num != 0, axis=1)
        if not np.any(common):
            break
        for p in (num, den):
            p[common] = np.concatenate([np.zeros((int(common.sum()), 1)), p[common][:, :-1]], 1)
    return num, den


def injection_polynomial(
    drive: DriveParameters,
    point: str,
    num_c: FloatArray,
    den_c: FloatArray,
    shape: tuple[int, ...],
) -> FloatArray:
    r"""The factor :math:`M` of an additional feedback's term :math:`M N_f/k_{fb}` in the
    characteristic polynomial, by where it joins the loop (flat, ``(size, m)``).

    With :math:`y = G_e(U - k_{fb}y) - G_p u_f` and :math:`\Pi` the common denominator of
    the forward path, :math:`M = \Pi G_p/(k_{eb}k_{Qi})`: the link's numerator
    :math:`N_c` at the electronic block's input; :math:`(T_{cw}s + 1)D_c` after the winding
    (:math:`u_f` in volts, times :math:`k_{eb}`); :math:`(T_{cw}s+1)(T_{2a}^2s^2+T_{1a}s+1)
    D_c/(k_{eb}k_{Qi})` at the cylinder's flow (:math:`u_f` in m³/s).
    """
    if point == "input":
        return num_c
    d = drive.flat(shape)
    winding, amplifier, _ = _factors(d)
    out = polymul(winding, den_c)
    if point == "current":
        return out
    if point == "flow":
        return polymul(amplifier, out) / (d["k_eb"] * d["k_Qi"])[:, None]
    raise ValueError(f"unknown injection point {point!r}")


def loop_polynomials(
    drive: DriveParameters, link: Link
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Flat ``(num, den, err)``: ``N_c D_f``, ``N_c (D_f + N_f/k_fb) + s P D_c D_f/D`` and
    ``(den - num)/s`` (for a series link, ``N_f = 0``, ``D_f = 1``: ``N_c``,
    ``N_c + s P D_c/D`` and ``P D_c/D``).

    ``err`` is the numerator of the step error: ``(W(s) − W(0))/s = −k_yu·err/den`` when
    ``den(0) = num(0)`` (a loop with an integrator).  Common factors ``s`` of the link's
    numerator and denominator (a PID without integral action) are cancelled first.
    Shapes ``(size, m)``, zero-padded on the left to a common degree.
    """
    drive = link.drive_for(drive)  # a correction that changes the drive's own blocks
    shape = batch_shape(drive.shape, link.shape)
    size = math.prod(shape)
    num_c, den_c = link.polynomials()
    num_c, den_c = _cancel_s(_rows(num_c, shape, size), _rows(den_c, shape, size))
    P = drive_polynomial(drive, shape)
    D = _rows(np.asarray(drive.D_EHSD, dtype=float)[..., None], shape, size)[:, 0]
    # additional feedback u_f = (N_f/D_f)·y (zero for series links); N_f has a factor s
    n_f, d_f = link.feedback_polynomials(drive)
    k_fb = _rows(np.asarray(drive.k_fb, dtype=float)[..., None], shape, size)[:, 0]
    n_f = _rows(n_f, shape, size) / k_fb[:, None]
    d_f = _rows(d_f, shape, size)
    num = polymul(num_c, d_f)
    inject = injection_polynomial(drive, link.point, num_c, den_c, shape)
    err = polyadd(
        polymul(inject, n_f[:, :-1]), polymul(polymul(P / D[:, None], den_c), d_f)
    )  # (den - num)/s, formed without cancellation
    den = polyadd(num, np.concatenate([err, np.zeros((size, 1))], axis=1))
    return trim(num), trim(den), trim(err)


def _rows(p: FloatArray, shape: tuple[int, ...], size: int) -> FloatArray:
    """Coefficients ``p`` (``(..., m)``, broadcasting to ``shape``) as ``(size, m)`` rows."""
    if p.shape[:-1] != shape:
        p = np.broadcast_to(p, (*shape, p.shape[-1]))
    return p.reshape(size, -1)


def closed_loop_polynomials(drive: DriveParameters, link: Link) -> tuple[FloatArray, FloatArray]:
    """Numerator ``N_c`` and denominator ``N_c + s P D_c / D`` for the broadcast batch.

    Shapes ``shape + (m,)``, highest power first.
    """
    shape = batch_shape(drive.shape, link.shape)
    num, den, _ = loop_polynomials(drive, link)
    return num.reshape(*shape, -1), den.reshape(*shape, -1)


@dataclass(frozen=True, eq=False)
class TransferFunction:
    r"""Closed-loop :math:`W(s) = k_{yu}\,b(s)/a(s)` normalised as in eq. (4).

    Attributes
    ----------
    numerator, denominator
        Coefficients of :math:`b(s)` and :math:`a(s)`, highest power first; shape
        ``batch_shape + (m,)``.  For a PD link :math:`a_0 = k`.
    k_yu
        Transfer coefficient by the control signal, :math:`1/k_{fb}` [m/V].
    D_EHSD
        Open-loop gain [1/s].

    Examples
    --------
    >>> from ehsd import preset, RealPD
    >>> tf = transfer_function(preset("paper"), RealPD(k=6, T=0.04))
    >>> tf.denominator[-2:].round(6).tolist()   # a1 = T + 1/D, a0 = k
    [0.133609, 6.0]
    """

    numerator: FloatArray
    denominator: FloatArray
    k_yu: float | FloatArray
    D_EHSD: float | FloatArray

    @property
    def dc_gain(self) -> float | FloatArray:
        """Static gain :math:`W(0)` [m/V] (equals ``k_yu`` for a loop with an integrator)."""
        g = np.asarray(self.k_yu) * self.numerator[..., -1] / self.denominator[..., -1]
        return float(g) if np.ndim(g) == 0 else g

    def to_dict(self) -> dict[str, Any]:
        """Plain lists, SI units (for JSON)."""

        def plain(v: Any) -> Any:
            return np.asarray(v).tolist()

        return {
            "numerator": plain(self.numerator),
            "denominator": plain(self.denominator),
            "k_yu": plain(self.k_yu),
            "D_EHSD": plain(self.D_EHSD),
        }

    def __call__(self, s: complex | np.ndarray) -> np.ndarray:
        """Evaluate :math:`W(s)` at complex frequencies ``s`` (broadcast with the batch)."""
        from ehsd.model.poly import polyval

        w: np.ndarray = (
            np.asarray(self.k_yu) * polyval(self.numerator, s) / polyval(self.denominator, s)
        )
        return w


def transfer_function(drive: DriveParameters, link: Link) -> TransferFunction:
    """Closed-loop transfer function from ``ΔU`` [V] to ``Δy`` [m], eq. (4).

    Parameters
    ----------
    drive, link
        The designs (broadcast together); batched coefficients have the batch's shape
        plus one axis of powers.
    """
    num, den = closed_loop_polynomials(drive, link)
    shape = batch_shape(drive.shape, link.shape)
    if shape == ():
        num, den = num.reshape(-1), den.reshape(-1)
    changed = link.drive_for(drive)
    k_yu = np.broadcast_to(np.asarray(changed.k_yu), shape)
    D = np.broadcast_to(np.asarray(changed.D_EHSD), shape)
    return TransferFunction(
        num, den, float(k_yu) if shape == () else k_yu.copy(), float(D) if shape == () else D.copy()
    )


@dataclass(frozen=True, eq=False)
class PoleTable:
    """Closed-loop poles with natural frequency and damping of each.

    ``poles`` has shape ``batch_shape + (n,)``, sorted by increasing natural frequency;
    designs of lower order than the largest in the batch are padded with NaN.
    """

    poles: np.ndarray

    @property
    def natural_frequency(self) -> FloatArray:
        """:math:`\\omega_n = |\\lambda|` [rad/s]."""
        w: FloatArray = np.abs(self.poles)
        return w

    @property
    def damping(self) -> FloatArray:
        """:math:`\\zeta = -\\mathrm{Re}\\,\\lambda/|\\lambda|` [-]."""
        with np.errstate(invalid="ignore", divide="ignore"):
            z: FloatArray = -self.poles.real / np.abs(self.poles)
        return z

    @property
    def stable(self) -> np.ndarray:
        """True where every pole has a negative real part."""
        ok: np.ndarray = np.all(np.isnan(self.poles.real) | (self.poles.real < 0), axis=-1)
        return ok


def poles(drive: DriveParameters, link: Link) -> PoleTable:
    """Eigenvalues of the block realisation of the closed loop (LAPACK, batched).

    Parameters
    ----------
    drive, link
        The designs (broadcast together).

    Examples
    --------
    >>> from ehsd import preset, NoLink
    >>> pt = poles(preset("paper"), NoLink())
    >>> bool(pt.stable), round(float(pt.poles[0].real), 2)
    (True, -12.6)
    """
    shape, groups = structure_groups(drive, link)
    size = math.prod(shape)
    results = []
    for idx, d, lk in groups:
        ss = closed_loop(d, lk)
        lam: np.ndarray = np.linalg.eigvals(ss.A).astype(complex)
        # by natural frequency, then the positive imaginary part of a pair first
        order = np.lexsort((-lam.imag, np.round(np.abs(lam), 10)), axis=-1)
        lam = np.take_along_axis(lam, order, -1)
        results.append((idx, lam))
    n = max(r[1].shape[-1] for r in results)
    if len(results) == 1:
        out = results[0][1]  # one structure: the designs in order already
    else:
        out = np.full((size, n), np.nan + 0j)
        for idx, lam in results:
            out[idx, : lam.shape[-1]] = lam
    return PoleTable(out.reshape(*shape, n))


def to_control(drive: DriveParameters, link: Link) -> control.StateSpace:
    """The closed loop of one design as a python-control ``StateSpace`` (``ΔU`` → ``Δy``).

    Requires the ``control`` package (``pip install control``).

    Parameters
    ----------
    drive, link
        One design (scalar parameters).
    """
    try:
        import control
    except ImportError:  # pragma: no cover - depends on the environment
        from ehsd.errors import EhsdError

        raise EhsdError("to_control() needs python-control: pip install control") from None
    shape = np.broadcast_shapes(drive.shape, link.shape)
    if shape != ():
        from ehsd.errors import ParameterError

        raise ParameterError("design", f"a batch of shape {shape}", "a single design")
    ss = closed_loop(drive, link)
    return control.ss(ss.A[0], ss.B[0][:, None], ss.C[0][None, :], ss.D[0])
