r"""The correcting link as it is built: a digital controller sampled at :math:`T_s`.

The error :math:`e = ΔU - k_{fb}\,y` is sampled at :math:`t_k = k T_s`; the discrete link
computes its output :math:`w_k` from :math:`e_0 … e_k`, and a zero-order hold applies it
to the control winding until the next sample (with ``delay=True``: from :math:`t_{k+1}`,
one sample of computation time).  The rest of the drive (winding → amplifier → cylinder,
with the electronic block's gain :math:`k_{eb}`) is the continuous plant of
:mod:`ehsd.model.scheme`, built from its blocks with a unit link:

.. math:: \dot x_p = A_p x_p + B_p w,\qquad y = c_y x_p .

**Discretisation of the link** (:func:`discretise`).  From the realisation
:math:`\dot x_l = A x_l + B e`, :math:`w = C x_l + D e + E\dot e` of
:meth:`ehsd.Link.realise`:

* ``"tustin"`` (bilinear, :math:`s \mapsto \tfrac{2}{T_s}\tfrac{z-1}{z+1}`) and
  ``"backward-euler"`` (:math:`s \mapsto \tfrac{z-1}{T_s z}`) are the generalised
  bilinear transform with :math:`α = 1/2` and :math:`α = 1`:
  :math:`A_d = (I - αT_sA)^{-1}(I + (1-α)T_sA)`, :math:`B_d = (I - αT_sA)^{-1}T_sB`,
  :math:`C_d = C(I - αT_sA)^{-1}`, :math:`D_d = D + αC B_d` (scipy's ``cont2discrete``
  ``"bilinear"`` and ``"backward_diff"``).  The derivative feed-through of an improper
  link (the ideal PD, :math:`E \ne 0`) maps to the proper
  :math:`E\,\tfrac{z-1}{αT_s(z+β)}`, :math:`β = (1-α)/α`, realised in parallel with one
  more state (for Tustin a pole at :math:`z = -1`, the Tustin differentiator's ringing
  at the Nyquist frequency: see the stability verdict below).
* ``"zoh"`` is the exact discretisation of the link with its input held:
  :math:`A_d = e^{A T_s}`, :math:`B_d = \int_0^{T_s} e^{Aτ}dτ\,B`, :math:`C_d = C`,
  :math:`D_d = D`.  An improper link has no such equivalent (the derivative of a held,
  piecewise-constant input is a train of impulses): :math:`E \ne 0` is refused.  It is
  the least accurate of the three for a lead link: holding the error *into* the link
  delays the lag :math:`C x_l` against the large feed-through :math:`D = T/T_{in}`, an
  error of the derivative action amplified by :math:`T/T_{in}` (on the paper's link the
  settling time's first-order error is 45 times Tustin's).

**The loop at the samples** (:func:`sampled_loop`).  With the plant discretised
exactly, :math:`\begin{bmatrix}Φ & Γ\\0 & I\end{bmatrix} =
\exp\left(\begin{bmatrix}A_p & B_p\\0 & 0\end{bmatrix}T_s\right)`, the state
:math:`X_k = [x_{p,k};\,x_{l,k}]` obeys :math:`X_{k+1} = F X_k + G\,ΔU`,

.. math:: F = \begin{bmatrix} Φ - k_{fb}ΓD_d c_y & ΓC_d \\ -k_{fb}B_d c_y & A_d
          \end{bmatrix},\qquad G = \begin{bmatrix} ΓD_d \\ B_d \end{bmatrix},

and the design is stable when every eigenvalue of :math:`F` lies inside the unit circle
(by more than :data:`MARGINAL`).  The Tustin ideal PD (:math:`T_{in} = 0`) is not: its
differentiator's pole at :math:`z = -1` meets the sampling zero near :math:`-1` of the
drive's ZOH equivalent (relative degree 6) and stays on the unit circle (to rounding for
:math:`T_s` below about 0.1 ms, just outside it up to about 5 ms): the loop rings at the
Nyquist frequency.  Backward Euler, or :math:`T_{in} > 0`, realises it.  (From about
6 ms to 17 ms, far slower than the drive, the loop is stable again: the ZOH plant's
zeros have moved.)

**The figures** (:func:`sampled_step_quality`) are those of
:func:`ehsd.compute.quality.step_quality`, with the same definitions
(:data:`ehsd.compute.metrics.METRIC`), computed on the exact solution *between* the
samples: each sample interval is cut into :math:`M` sub-intervals with
:math:`hρ \le 2` (ρ the plant's spectral radius), the solution on each is the Taylor
series of the exact exponential, and every event (a level crossing, an extremum, the last
exit from the band) is a root of it.  The span is :math:`12/σ` with
:math:`σ = -\ln r(F)/T_s` (:math:`r` the spectral radius), extended until no event above
:math:`10^{-10}|y_{ss}|` can follow, as in :mod:`ehsd.compute.kernels`.

As :math:`T_s \to 0` the figures tend to those of the continuous link; the hold delays
the command by :math:`T_s/2` on average, so the difference is :math:`O(T_s)`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ehsd.compute._sampled_kernel import expm_many, sampled_metrics, sampled_response
from ehsd.compute.kernels import slots
from ehsd.compute.pool import threads
from ehsd.compute.quality import (
    DECAY_SPAN,
    MIN_INTERVALS,
    REVERSAL_TOL,
    RHO_H,
    ReversalTol,
    StepQuality,
    check_reversal_tol,
    check_step_settings,
    quality_from_slots,
)
from ehsd.compute.simulation import CHUNK
from ehsd.errors import ParameterError
from ehsd.model.links import Link, LinkRealisation
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import FloatArray
from ehsd.model.scheme import StateSpace, forward_path, structure_groups

__all__ = [
    "MARGINAL",
    "MAX_SAMPLED_INTERVALS",
    "METHODS",
    "DiscreteLink",
    "SampledLoop",
    "SampledResponse",
    "check_discretisation",
    "check_sample_time",
    "discretise",
    "sampled_loop",
    "sampled_step_quality",
    "sampled_step_response",
]

#: The discretisations of the link, by their config name.
METHODS: tuple[str, ...] = ("tustin", "backward-euler", "zoh")

#: Largest number of sub-intervals of one design's internal grid: a sample time far below
#: the drive's time constants needs ``span/T_s`` of them (1e-7 s: a few million); above
#: this the design is left unresolved (stable, ``settled = False``, no figures).
MAX_SAMPLED_INTERVALS = 1 << 27

#: A pole with |λ| >= 1 - MARGINAL counts as not stable: it never decays within any span
#: a simulation can follow (σ·T_s < 1e-12), and it is what rounding leaves of a pole on the
#: unit circle, such as the one the Tustin ideal PD (T_in = 0) puts at z ≈ −1, where the
#: drive's ZOH equivalent (relative degree 6) has a sampling zero.
MARGINAL = 1e-12

#: α of the generalised bilinear transform of each rational method.
_ALPHA = {"tustin": 0.5, "backward-euler": 1.0}


class DiscreteLink(NamedTuple):
    """Discrete realisation of a flat batch of links, ``x_{k+1} = A x_k + B e_k``,
    ``w_k = C x_k + D e_k`` (``e`` the sampled error [V], ``w`` the command [V]).

    Shapes: ``A`` (N, m, m), ``B`` (N, m), ``C`` (N, m), ``D`` (N,).
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray


def check_sample_time(sample_time: ArrayLike) -> FloatArray:
    """The sample time(s) as an array, checked: finite and > 0 [s].

    Parameters
    ----------
    sample_time
        :math:`T_s` [s], a number or an array.

    Raises
    ------
    ParameterError
        Keyed ``link.sample_time``, naming the first bad value.
    """
    try:
        ts = np.asarray(sample_time, dtype=np.float64)
    except (TypeError, ValueError):
        ts = np.asarray(np.nan)
    if ts.size == 0 or not np.all(np.isfinite(ts)) or not np.all(ts > 0.0):
        wrong = ts[~(np.isfinite(ts) & (ts > 0.0))]
        shown: object = sample_time if ts.ndim == 0 or wrong.size == 0 else float(wrong[0])
        raise ParameterError(
            "link.sample_time",
            shown,
            "a finite sample time > 0 [s], e.g. 1e-4 (0.1 ms; well below T_min)",
        )
    return ts


def check_discretisation(method: object) -> str:
    """The discretisation, checked: one of :data:`METHODS`.

    Parameters
    ----------
    method
        Its config name (``"tustin"``, ``"backward-euler"``, ``"zoh"``).

    Raises
    ------
    ParameterError
        Keyed ``link.discretisation``.
    """
    if not isinstance(method, str) or method not in METHODS:
        raise ParameterError("link.discretisation", method, f"one of {', '.join(METHODS)}")
    return method


def _check_series(link: Link) -> None:
    if link.entry != "series":
        raise ParameterError(
            "link.type",
            link.kind,
            f"a series link for a digital realisation (the sampled controller in the "
            f"error path; {link.kind!r} enters the scheme as {link.entry!r})",
        )


def _realisation(real: LinkRealisation, N: int) -> LinkRealisation:
    """The realisation broadcast to N designs (a constant link is a batch of one)."""
    return LinkRealisation(*(np.broadcast_to(a, (N, *np.shape(a)[1:])) for a in real))


def _discretise_realisation(real: LinkRealisation, ts: FloatArray, method: str) -> DiscreteLink:
    """The discrete equivalent of a flat batch of realisations (``ts`` (N,) [s])."""
    N = ts.size
    A, B, C, D, E = _realisation(real, N)
    m = A.shape[-1]
    eye = np.eye(m)
    T = ts[:, None, None]
    if method == "zoh":
        if np.any(E != 0.0):
            raise ParameterError(
                "link.discretisation",
                method,
                "tustin or backward-euler for an improper link (E != 0, the ideal PD: "
                "T_in = 0 has no zero-order-hold equivalent), or give the link T_in > 0",
            )
        if m == 0:
            return DiscreteLink(np.zeros((N, 0, 0)), np.zeros((N, 0)), np.zeros((N, 0)), D.copy())
        aug = np.zeros((N, m + 1, m + 1))
        aug[:, :m, :m] = A
        aug[:, :m, m] = B
        ex = _expm(aug * ts[:, None, None])
        return DiscreteLink(ex[:, :m, :m], ex[:, :m, m].copy(), C.copy(), D.copy())
    alpha = _ALPHA[method]
    if m:
        ima = eye - alpha * T * A
        Ad = np.asarray(np.linalg.solve(ima, eye + (1.0 - alpha) * T * A), dtype=np.float64)
        Bd = np.asarray(np.linalg.solve(ima, (ts[:, None] * B)[..., None])[..., 0], np.float64)
        Cd = np.asarray(np.linalg.solve(np.swapaxes(ima, 1, 2), C[..., None])[..., 0], np.float64)
        Dd = D + alpha * np.einsum("ni,ni->n", C, Bd)
    else:
        Ad, Bd, Cd, Dd = np.zeros((N, 0, 0)), np.zeros((N, 0)), np.zeros((N, 0)), D.copy()
    if not np.any(E != 0.0):
        return DiscreteLink(Ad, Bd, Cd, Dd)
    # E·s ↦ E(z − 1)/(α T_s (z + β)) = g − g(1 + β)/(z + β), g = E/(α T_s): one more state,
    # x⁺ = −β x + e, with its pole moved to 0 where E = 0 (an unobservable, harmless mode)
    beta = (1.0 - alpha) / alpha
    g = E / (alpha * ts)
    A2 = np.zeros((N, m + 1, m + 1))
    A2[:, :m, :m] = Ad
    A2[:, m, m] = np.where(E != 0.0, -beta, 0.0)
    B2 = np.concatenate([Bd, np.ones((N, 1))], axis=1)
    C2 = np.concatenate([Cd, (-(1.0 + beta) * g)[:, None]], axis=1)
    return DiscreteLink(A2, B2, C2, Dd + g)


def _expm(A: FloatArray) -> FloatArray:
    """The matrix exponential of each matrix of a batch (N, n, n)."""
    out = np.empty_like(A)
    if A.shape[0]:
        with threads(A.shape[0]):
            expm_many(np.ascontiguousarray(A), out)
    return out


def _with_delay(dl: DiscreteLink) -> DiscreteLink:
    """One sample of computation delay: ``q_{k+1} = C x_k + D e_k``, ``w_k = q_k``."""
    N, m = dl.B.shape
    A = np.zeros((N, m + 1, m + 1))
    A[:, :m, :m] = dl.A
    A[:, m, :m] = dl.C
    B = np.concatenate([dl.B, dl.D[:, None]], axis=1)
    C = np.zeros((N, m + 1))
    C[:, m] = 1.0
    return DiscreteLink(A, B, C, np.zeros(N))


def discretise(link: Link, sample_time: ArrayLike, method: str = "tustin") -> DiscreteLink:
    r"""The discrete realisation of a batch of series links sampled at ``sample_time``.

    Parameters
    ----------
    link
        Series links (``link.entry == "series"``) of one structure.
    sample_time
        :math:`T_s` [s], > 0; broadcasts with the link's batch.
    method
        ``"tustin"`` (bilinear), ``"backward-euler"`` or ``"zoh"`` (the exact
        discretisation with the input held; refused for an improper link such as the
        ideal PD).  See the module documentation for the formulas.

    Returns
    -------
    DiscreteLink
        ``A, B, C, D`` of the flat batch (broadcast shape, raveled).

    Raises
    ------
    ParameterError
        ``link.sample_time`` not finite and > 0; ``link.discretisation`` unknown, or
        ``"zoh"`` of an improper link; ``link.type`` not a series link.

    Examples
    --------
    >>> from ehsd import RealPD
    >>> d = discretise(RealPD(k=6, T=0.04, T_in=1e-3), 1e-3, "backward-euler")
    >>> float(d.A[0, 0, 0]), float(d.D[0])   # pole T_in/(T_in + T_s); 20 + 6/2 = 23
    (0.5, 23.0)
    """
    _check_series(link)
    method = check_discretisation(method)
    ts = check_sample_time(sample_time)
    shape = np.broadcast_shapes(link.shape, ts.shape)
    N = int(np.prod(shape, dtype=np.int64))
    flat = link.take(np.arange(N), shape) if link.PARAMETERS else link
    return _discretise_realisation(
        flat.realise(), np.broadcast_to(ts, shape).ravel().copy(), method
    )


def _unit_link(N: int) -> LinkRealisation:
    z = np.zeros
    return LinkRealisation(z((N, 0, 0)), z((N, 0)), z((N, 0)), np.ones(N), z(N))


def _plant(d: dict[str, FloatArray]) -> StateSpace:
    """The continuous plant from the held command [V] to the displacement: the drive's
    forward path (electronic block, winding, amplifier, cylinder) with a unit link."""
    return forward_path(d, _unit_link(d["k_fb"].size))


@dataclass(frozen=True, eq=False)
class SampledLoop:
    r"""The sampled-data loop of a flat batch of designs of one structure, at the samples.

    Attributes
    ----------
    plant
        The continuous plant from the held command [V] to ``y`` [m].
    link
        The discrete link (the computation delay included as a state).
    sample_time
        :math:`T_s` [s], (N,).
    k_fb
        The gauge [V/m], (N,).
    F, G, C
        :math:`X_{k+1} = F X_k + G ΔU`, :math:`y_k = C X_k`; shapes (N, p, p), (N, p),
        (N, p) with ``p = plant.order + link order``.
    poles
        Eigenvalues of ``F``, (N, p) complex.
    spectral_radius
        :math:`\max |λ(F)|`, (N,).
    stable
        All poles inside the unit circle, by more than :data:`MARGINAL`, (N,).
    """

    plant: StateSpace
    link: DiscreteLink
    sample_time: FloatArray
    k_fb: FloatArray
    F: FloatArray
    G: FloatArray
    C: FloatArray
    poles: np.ndarray
    spectral_radius: FloatArray
    stable: np.ndarray

    def characteristic_polynomial(self) -> FloatArray:
        """Monic characteristic polynomial of ``F`` in z, highest power first, (N, p + 1)."""
        coeffs = np.ones((self.poles.shape[0], 1), dtype=complex)
        for j in range(self.poles.shape[1]):
            lam = self.poles[:, j : j + 1]
            coeffs = np.concatenate([coeffs, np.zeros_like(lam)], axis=1) - np.concatenate(
                [np.zeros_like(lam), coeffs * lam], axis=1
            )
        out: FloatArray = coeffs.real
        return out


def _loop(
    d: dict[str, FloatArray], lk: Link, ts: FloatArray, method: str, delay: bool
) -> SampledLoop:
    """The sampled loop of a flat batch (``d`` and ``lk`` flat, of one structure)."""
    N = ts.size
    plant = _plant(d)
    dl = _discretise_realisation(lk.realise(), ts, method)
    if delay:
        dl = _with_delay(dl)
    n, m = plant.order, dl.A.shape[-1]
    aug = np.zeros((N, n + 1, n + 1))
    aug[:, :n, :n] = plant.A
    aug[:, :n, n] = plant.B
    ex = _expm(aug * ts[:, None, None])
    Phi, Gam = ex[:, :n, :n], ex[:, :n, n]
    cy = plant.row("y")
    kfb = d["k_fb"]
    p = n + m
    F = np.zeros((N, p, p))
    F[:, :n, :n] = Phi - (kfb * dl.D)[:, None, None] * Gam[:, :, None] * cy[:, None, :]
    F[:, :n, n:] = Gam[:, :, None] * dl.C[:, None, :]
    F[:, n:, :n] = -kfb[:, None, None] * dl.B[:, :, None] * cy[:, None, :]
    F[:, n:, n:] = dl.A
    G = np.concatenate([Gam * dl.D[:, None], dl.B], axis=1)
    C = np.concatenate([cy, np.zeros((N, m))], axis=1)
    poles = np.linalg.eigvals(F) if N else np.zeros((0, p), dtype=complex)
    radius = np.abs(poles).max(axis=1, initial=0.0)
    stable = np.isfinite(radius) & (radius < 1.0 - MARGINAL)
    return SampledLoop(plant, dl, ts, kfb, F, G, C, poles, radius, stable)


def _flat_designs(
    drive: DriveParameters, link: Link, sample_time: ArrayLike
) -> tuple[tuple[int, ...], DriveParameters, Link, FloatArray]:
    """Drive, link and sample time broadcast together and raveled (validated)."""
    _check_series(link)
    ts = check_sample_time(sample_time)
    drive = link.drive_for(drive)
    shape = np.broadcast_shapes(drive.shape, link.shape, ts.shape)
    N = int(np.prod(shape, dtype=np.int64))
    idx = np.arange(N)
    d = drive.take(idx, shape)
    lk = link.take(idx, shape) if link.PARAMETERS else link
    return shape, d, lk, np.broadcast_to(ts, shape).ravel().copy()


def sampled_loop(
    drive: DriveParameters,
    link: Link,
    *,
    sample_time: ArrayLike,
    method: str = "tustin",
    delay: bool = False,
) -> SampledLoop:
    """The sampled-data loop at the sample instants (transition matrix, poles, verdict).

    Parameters
    ----------
    drive, link
        The designs (broadcast together and with ``sample_time``); the link a series
        link of one structure.
    sample_time
        :math:`T_s` [s].
    method
        Discretisation of the link (:data:`METHODS`).
    delay
        One sample of computation delay.

    Examples
    --------
    >>> from ehsd import preset, RealPD
    >>> loop = sampled_loop(preset("paper"), RealPD(k=6, T=0.04, T_in=1.17e-4),
    ...                     sample_time=1e-4)
    >>> loop.F.shape, bool(loop.stable[0])
    ((1, 7, 7), True)
    """
    method = check_discretisation(method)
    _, d, lk, ts = _flat_designs(drive, link, sample_time)
    lk.one_structure()
    return _loop(d.flat(), lk, ts, method, bool(delay))


def _fixed_point(loop: SampledLoop, step: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    r"""The loop at rest after the step, ``(x_p, x_l, y_ss)``, for stable designs.

    Solved in the form that stays well conditioned as :math:`T_s \to 0`: the plant at
    rest under the held command, :math:`A_p x_p + B_p w = 0`, the link at rest,
    :math:`(A_d - I)x_l + B_d e = 0`, :math:`w = C_d x_l + D_d e`, and
    :math:`e = ΔU - k_{fb} c_y x_p`.
    """
    P, dl = loop.plant, loop.link
    N, n, m = P.A.shape[0], P.order, dl.A.shape[-1]
    q = n + m + 2
    S = np.zeros((N, q, q))
    S[:, :n, :n] = P.A
    S[:, :n, n + m] = P.B
    S[:, n : n + m, n : n + m] = dl.A - np.eye(m)
    S[:, n : n + m, n + m + 1] = dl.B
    S[:, n + m, n : n + m] = dl.C
    S[:, n + m, n + m] = -1.0
    S[:, n + m, n + m + 1] = dl.D
    S[:, n + m + 1, :n] = loop.k_fb[:, None] * P.row("y")
    S[:, n + m + 1, n + m + 1] = 1.0
    rhs = np.zeros((N, q))
    rhs[:, -1] = step
    x = np.linalg.solve(S, rhs[..., None])[..., 0] if N else rhs
    xp, xl = x[:, :n], x[:, n : n + m]
    return xp, xl, np.einsum("ni,ni->n", P.row("y"), xp)


def sampled_step_quality(
    drive: DriveParameters,
    link: Link,
    *,
    sample_time: ArrayLike,
    method: str = "tustin",
    delay: bool = False,
    step: float = 27.0,
    band: float = 0.02,
    reversal_tol: ReversalTol = REVERSAL_TOL,
) -> StepQuality:
    """Exact step figures of the drive with a digital link, for a whole batch.

    Parameters
    ----------
    drive, link
        The designs; their shapes broadcast together and with ``sample_time``.  The link
        must be a series link.
    sample_time
        :math:`T_s` [s], > 0 (scalar or an array broadcasting with the designs).
    method
        Discretisation of the link: ``"tustin"``, ``"backward-euler"`` or ``"zoh"``.
    delay
        The output computed from :math:`e_k` is applied at :math:`t_{k+1}` (one sample of
        computation time) instead of at :math:`t_k`.
    step, band, reversal_tol
        As for :func:`ehsd.step_quality`.

    Returns
    -------
    StepQuality
        The figures of :func:`ehsd.step_quality`, with the same definitions, of the
        exact sampled-data response (between the samples included); ``stable`` is the
        verdict of the discrete closed loop (every eigenvalue of its transition matrix
        inside the unit circle).  An unstable design is a result (``stable=False``).

    Examples
    --------
    >>> from ehsd import preset, RealPD
    >>> q = sampled_step_quality(preset("paper"), RealPD(k=6, T=0.04, T_in=1.17e-4),
    ...                          sample_time=1e-4)
    >>> bool(q.stable), round(float(q.settling_time), 4)
    (True, 0.0417)
    """
    tol_abs, tol_rel = check_reversal_tol(reversal_tol)
    check_step_settings(step, band)
    method = check_discretisation(method)
    shape, d, lk, ts = _flat_designs(drive, link, sample_time)
    size = ts.size
    f = np.full((size, slots.N_FLOAT), np.nan)
    iv = np.zeros((size, slots.N_INT), dtype=np.int64)
    _, groups = structure_groups(d, lk)
    for idx, dg, lg in groups:
        for start in range(0, idx.size, CHUNK):
            sub = idx[start : start + CHUNK]
            dd = dg.take(np.arange(start, start + sub.size), (idx.size,)).flat()
            ll = lg.take(np.arange(start, start + sub.size), (idx.size,)) if lg.PARAMETERS else lg
            loop = _loop(dd, ll, ts[sub], method, bool(delay))
            _run(loop, float(step), float(band), tol_abs, tol_rel, f, iv, sub)
    return quality_from_slots(f, iv, shape, float(band), reversal_tol, float(step))


def _kernel_loop(loop: SampledLoop) -> tuple[FloatArray, ...]:
    """The arrays of ``loop`` as the kernels take them, contiguous: the plant's A, B and
    rows of y and v, the link's A, B, C, D and the gauge
    (:data:`ehsd.compute._sampled_kernel.LOOP_ARRAYS`)."""
    P, dl = loop.plant, loop.link
    c = np.ascontiguousarray
    return (
        c(P.A),
        c(P.B),
        c(P.row("y")),
        c(P.row("v")),
        c(dl.A),
        c(dl.B),
        c(dl.C),
        c(dl.D),
        c(loop.k_fb),
    )


def _run(
    loop: SampledLoop,
    step: float,
    band: float,
    tol_abs: float,
    tol_rel: float,
    f: FloatArray,
    iv: np.ndarray,
    where: np.ndarray,
) -> None:
    P, dl = loop.plant, loop.link
    N, n, m = P.A.shape[0], P.order, dl.A.shape[-1]
    stable = loop.stable
    xp = np.zeros((N, n))
    xl = np.zeros((N, m))
    yss = np.full(N, np.nan)
    if stable.any():
        s = np.flatnonzero(stable)
        sub = SampledLoop(
            StateSpace(P.A[s], P.B[s], P.C[s], P.D[s], P.states),
            DiscreteLink(dl.A[s], dl.B[s], dl.C[s], dl.D[s]),
            loop.sample_time[s],
            loop.k_fb[s],
            loop.F[s],
            loop.G[s],
            loop.C[s],
            loop.poles[s],
            loop.spectral_radius[s],
            stable[s],
        )
        xp[s], xl[s], yss[s] = _fixed_point(sub, step)
    rho = np.abs(np.linalg.eigvals(P.A)).max(axis=1) if N else np.zeros(0)
    rho = np.where(rho > 0.0, rho, 1.0 / loop.sample_time)  # (a plant of integrators only)
    of = np.empty((N, slots.N_FLOAT))
    oi = np.empty((N, slots.N_INT), dtype=np.int64)
    c = np.ascontiguousarray
    with threads(N) as used:
        sampled_metrics(
            _kernel_loop(loop),
            c(-xp),
            c(-xl),
            c(yss),
            c(loop.sample_time),
            c(rho),
            c(loop.spectral_radius),
            c(stable),
            (band, tol_abs, tol_rel, DECAY_SPAN, RHO_H, MIN_INTERVALS, MAX_SAMPLED_INTERVALS),
            used,
            of,
            oi,
        )
    f[where] = of
    iv[where] = oi


@dataclass(frozen=True, eq=False)
class SampledResponse:
    """Exact response of a batch of sampled-data designs on a time grid.

    Attributes
    ----------
    t
        Times [s], (K,).
    y
        Piston displacement Δy [m], ``batch_shape + (K,)``.
    v
        Piston velocity [m/s], same shape.
    command
        The held output of the digital link [V] (before the electronic block's gain
        k_eb), same shape: constant between samples, the new value from each sample on.
    sample_time
        :math:`T_s` [s], ``batch_shape``.
    """

    t: FloatArray
    y: FloatArray
    v: FloatArray
    command: FloatArray
    sample_time: FloatArray


def sampled_step_response(
    drive: DriveParameters,
    link: Link,
    t: ArrayLike,
    *,
    sample_time: ArrayLike,
    method: str = "tustin",
    delay: bool = False,
    step: float = 27.0,
) -> SampledResponse:
    r"""Exact response from rest to a step ``ΔU = step`` [V] at the times ``t``.

    The loop is run sample by sample on the exact discretisation; at
    :math:`t = t_k + τ` the plant's state is the exact
    :math:`e^{\bar Aτ}[x_{p,k};\,w_k]` (:math:`\bar A` the plant augmented with its held
    input), so the values between the samples are exact too.  Unstable designs are
    simulated as well.

    Parameters
    ----------
    drive, link
        The designs (broadcast together and with ``sample_time``); a series link.
    t
        Times [s], non-decreasing, >= 0 (any grid: they need not be samples).
    sample_time, method, delay
        As for :func:`sampled_step_quality`.
    step
        Step of the control voltage [V].

    Examples
    --------
    >>> import numpy as np
    >>> from ehsd import preset, RealPD
    >>> r = sampled_step_response(preset("paper"), RealPD(k=6, T=0.04, T_in=1.17e-4),
    ...                           np.linspace(0, 1, 5), sample_time=1e-4)
    >>> round(float(r.y[-1]), 6)
    0.25
    """
    method = check_discretisation(method)
    check_step_settings(step)
    tt = np.asarray(t, dtype=np.float64)
    if tt.ndim != 1 or tt.size == 0 or not np.all(np.isfinite(tt)):
        raise ParameterError("t", f"an array of shape {tt.shape}", "a 1-D array of finite times")
    if np.any(tt < 0.0) or np.any(np.diff(tt) < 0.0):
        raise ParameterError("t", "negative or decreasing times", "non-decreasing times >= 0")
    shape, d, lk, ts = _flat_designs(drive, link, sample_time)
    size = ts.size
    y = np.empty((size, tt.size))
    v = np.empty((size, tt.size))
    w = np.empty((size, tt.size))
    _, groups = structure_groups(d, lk)
    c = np.ascontiguousarray
    for idx, dg, lg in groups:
        loop = _loop(dg.flat((idx.size,)), lg, ts[idx], method, bool(delay))
        oy = np.empty((idx.size, tt.size))
        ov = np.empty_like(oy)
        ow = np.empty_like(oy)
        with threads(idx.size):
            sampled_response(
                _kernel_loop(loop),
                np.full(idx.size, float(step)),
                c(loop.sample_time),
                c(tt),
                oy,
                ov,
                ow,
            )
        y[idx], v[idx], w[idx] = oy, ov, ow
    return SampledResponse(
        tt,
        y.reshape(*shape, tt.size),
        v.reshape(*shape, tt.size),
        w.reshape(*shape, tt.size),
        ts.reshape(shape),
    )
