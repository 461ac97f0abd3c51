r"""Correcting links placed in series before the control winding (Fig. 3 of the paper).

Every link is a frozen record whose parameters may be scalars or arrays (a batch of
links of one type).  Each one knows its transfer function :math:`W_c(s)` as numerator
and denominator polynomials and its state-space realisation

.. math:: \dot x_l = A_l x_l + B_l u,\qquad w = C_l x_l + D_l u + E\,\dot u,

where the derivative feed-through :math:`E` is non-zero only for the improper ideal PD
(eq. 1); it is absorbed by the control winding when the scheme is assembled
(:mod:`ehsd.model.scheme`), so the closed loop stays proper.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ehsd.errors import ParameterError
from ehsd.model.records import BatchRecord, FloatArray, as_field

__all__ = [
    "LINK_TYPES",
    "PID",
    "AccelerationFeedback",
    "FeedbackBlock",
    "IdealPD",
    "LeadLag",
    "Link",
    "LinkRealisation",
    "NoLink",
    "RealPD",
    "VelocityFeedback",
    "make_link",
]


class LinkRealisation(NamedTuple):
    """State-space realisation of a flat batch of links with one structure.

    Shapes: ``A`` (N, m, m), ``B`` (N, m), ``C`` (N, m), ``D`` (N,), ``E`` (N,).
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    E: FloatArray


class FeedbackBlock(NamedTuple):
    """Additional feedback from a measured signal of the drive into the electronic block's
    input: ``z' = A z + B s``, ``u_f = C z + D s`` with ``s`` the named signal
    (``"velocity"`` [m/s] or ``"acceleration"`` [m/s²]).

    Shapes: ``A`` (N, m, m), ``B`` (N, m), ``C`` (N, m), ``D`` (N,).
    """

    signal: str
    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray


def _zeros(n: int, m: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    return np.zeros((n, m, m)), np.zeros((n, m)), np.zeros((n, m))


class Link(BatchRecord):
    """Base class of correcting links.

    Subclasses define ``kind`` (the config name), ``UNITS`` (SI unit of each parameter),
    :meth:`polynomials` and :meth:`realise`.
    """

    kind: ClassVar[str]
    UNITS: ClassVar[dict[str, str]]

    def _check(self, positive: tuple[str, ...] = (), nonnegative: tuple[str, ...] = ()) -> None:
        for name in positive:
            object.__setattr__(
                self, name, as_field(f"link.{name}", getattr(self, name), positive=True)
            )
        for name in nonnegative:
            object.__setattr__(
                self, name, as_field(f"link.{name}", getattr(self, name), nonnegative=True)
            )
        _ = self.shape

    def polynomials(self) -> tuple[FloatArray, FloatArray]:
        """Numerator and denominator of :math:`W_c(s)`, highest power first.

        Returns arrays of shape ``self.shape + (degree + 1,)``; leading coefficients may
        be zero where a parameter is zero.
        """
        raise NotImplementedError

    def structure(self) -> FloatArray:
        """An integer code per design; designs with equal codes share one realisation."""
        return np.zeros(self.shape)

    def realise(self) -> LinkRealisation:
        """State-space realisation of the flat batch (all designs of one structure)."""
        raise NotImplementedError

    def parameters(self) -> dict[str, float | list[float]]:
        """The link's parameters in SI units."""
        return self.as_dict()

    def feedback_polynomials(self) -> tuple[FloatArray, FloatArray]:
        """Additional feedback into the electronic block's input, ``u_f = (N_f/D_f)·y``
        [V]; shapes ``self.shape + (m,)``.  Series links have none: ``0/1``."""
        return np.zeros((*self.shape, 1)), np.ones((*self.shape, 1))

    def feedback_block(self) -> FeedbackBlock | None:
        """Realisation of the additional feedback (flat batch), or ``None``."""
        return None

    def describe(self) -> dict[str, object]:
        """Type and parameters, as written to JSON output."""
        return {"type": self.kind, **self.parameters()}


def _stack(*polys: ArrayLike) -> FloatArray:
    arrays = np.broadcast_arrays(*(np.asarray(p, dtype=np.float64) for p in polys))
    return np.stack(arrays, axis=-1)


@dataclass(frozen=True, eq=False)
class NoLink(Link):
    r"""No correction, :math:`W_c(s) = 1` (the uncorrected drive).

    Examples
    --------
    >>> NoLink().polynomials()
    (array([1.]), array([1.]))
    """

    kind: ClassVar[str] = "none"
    UNITS: ClassVar[dict[str, str]] = {}

    def polynomials(self) -> tuple[FloatArray, FloatArray]:
        return np.ones(1), np.ones(1)

    def realise(self) -> LinkRealisation:
        return LinkRealisation(*_zeros(1, 0), np.ones(1), np.zeros(1))


@dataclass(frozen=True, eq=False)
class IdealPD(Link):
    r"""Ideal proportional-differentiating link, eq. (1): :math:`W_c(s) = T s + k`.

    Parameters
    ----------
    k
        Transfer coefficient [-], >= 0.
    T
        Time constant [s], >= 0.

    Examples
    --------
    >>> IdealPD(k=6, T=0.04).polynomials()[0]
    array([0.04, 6.  ])
    """

    kind: ClassVar[str] = "ideal-pd"
    UNITS: ClassVar[dict[str, str]] = {"k": "", "T": "s"}
    k: float | FloatArray
    T: float | FloatArray = 0.0

    def __post_init__(self) -> None:
        self._check(nonnegative=("k", "T"))

    def polynomials(self) -> tuple[FloatArray, FloatArray]:
        return _stack(self.T, self.k), np.broadcast_to(np.ones(1), (*self.shape, 1))

    def realise(self) -> LinkRealisation:
        p = self.flat()
        n = p["k"].size
        return LinkRealisation(*_zeros(n, 0), p["k"], p["T"])


@dataclass(frozen=True, eq=False)
class RealPD(Link):
    r"""Real proportional-differentiating link, eq. (2): :math:`W_c = (Ts+k)/(T_{in}s+1)`.

    With ``T_in = 0`` it is the ideal PD link of eq. (1).

    Parameters
    ----------
    k
        Transfer coefficient [-], >= 0.
    T
        Time constant [s], >= 0.
    T_in
        Time constant of the link's inertia [s], >= 0.

    Examples
    --------
    >>> num, den = RealPD(k=6, T=0.04, T_in=1e-4).polynomials()
    >>> num, den
    (array([0.04, 6.  ]), array([1.e-04, 1.e+00]))
    """

    kind: ClassVar[str] = "real-pd"
    UNITS: ClassVar[dict[str, str]] = {"k": "", "T": "s", "T_in": "s"}
    k: float | FloatArray
    T: float | FloatArray = 0.0
    T_in: float | FloatArray = 0.0

    def __post_init__(self) -> None:
        self._check(nonnegative=("k", "T", "T_in"))

    def polynomials(self) -> tuple[FloatArray, FloatArray]:
        return _stack(self.T, self.k), _stack(self.T_in, np.ones(self.shape))

    def structure(self) -> FloatArray:
        return np.broadcast_to(np.asarray(self.T_in) > 0, self.shape).astype(float)

    def realise(self) -> LinkRealisation:
        p = self.flat()
        n = p["k"].size
        if np.all(p["T_in"] == 0):
            return LinkRealisation(*_zeros(n, 0), p["k"], p["T"])
        if not np.all(p["T_in"] > 0):
            raise ParameterError(
                "link", "a batch of several structures", "one structure: split it by structure()"
            )
        A, B, C = _zeros(n, 1)
        A[:, 0, 0] = -1.0 / p["T_in"]
        B[:, 0] = 1.0 / p["T_in"]
        C[:, 0] = p["k"] - p["T"] / p["T_in"]
        return LinkRealisation(A, B, C, p["T"] / p["T_in"], np.zeros(n))


@dataclass(frozen=True, eq=False)
class LeadLag(Link):
    r"""Lead-lag link :math:`W_c(s) = k (T_1 s + 1)/(T_2 s + 1)`.

    Parameters
    ----------
    k
        Gain [-], > 0.
    T_1
        Lead time constant [s], >= 0.
    T_2
        Lag time constant [s], > 0.

    Examples
    --------
    >>> LeadLag(k=2, T_1=0.05, T_2=0.005).polynomials()
    (array([0.1, 2. ]), array([0.005, 1.   ]))
    """

    kind: ClassVar[str] = "lead-lag"
    UNITS: ClassVar[dict[str, str]] = {"k": "", "T_1": "s", "T_2": "s"}
    k: float | FloatArray
    T_1: float | FloatArray
    T_2: float | FloatArray

    def __post_init__(self) -> None:
        self._check(positive=("k", "T_2"), nonnegative=("T_1",))

    def polynomials(self) -> tuple[FloatArray, FloatArray]:
        return _stack(self.k * self.T_1, self.k), _stack(self.T_2, np.ones(self.shape))

    def realise(self) -> LinkRealisation:
        p = self.flat()
        n = p["k"].size
        A, B, C = _zeros(n, 1)
        A[:, 0, 0] = -1.0 / p["T_2"]
        B[:, 0] = 1.0 / p["T_2"]
        C[:, 0] = p["k"] * (1.0 - p["T_1"] / p["T_2"])
        return LinkRealisation(A, B, C, p["k"] * p["T_1"] / p["T_2"], np.zeros(n))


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

    kind: ClassVar[str] = "pid"
    UNITS: ClassVar[dict[str, str]] = {"k_p": "", "k_i": "1/s", "k_d": "s", "T_f": "s"}
    k_p: float | FloatArray
    k_i: float | FloatArray = 0.0
    k_d: float | FloatArray = 0.0
    T_f: float | FloatArray = 0.0

    def __post_init__(self) -> None:
        self._check(nonnegative=("k_p", "k_i", "k_d", "T_f"))

    def polynomials(self) -> tuple[FloatArray, FloatArray]:
        kp, ki, kd = self.k_p, self.k_i, self.k_d
        # without a derivative term the filter is absent: keep the polynomials minimal
        tf = np.where(np.asarray(kd) > 0, self.T_f, 0.0)
        num = _stack(kp * tf + kd, kp + ki * tf, ki)
        den = _stack(tf, np.ones(self.shape), np.zeros(self.shape))
        return num, den

    def structure(self) -> FloatArray:
        ki = np.broadcast_to(np.asarray(self.k_i) > 0, self.shape)
        filt = np.broadcast_to((np.asarray(self.T_f) > 0) & (np.asarray(self.k_d) > 0), self.shape)
        return ki * 1.0 + filt * 2.0

    def realise(self) -> LinkRealisation:
        p = self.flat()
        n = p["k_p"].size
        code = np.unique(self.take(np.arange(n)).structure())
        if code.size != 1:
            raise ParameterError(
                "link", "a batch of several structures", "one structure: split it by structure()"
            )
        has_i, has_f = bool(int(code[0]) & 1), bool(int(code[0]) & 2)
        m = int(has_i) + int(has_f)
        A, B, C = _zeros(n, m)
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


class _FeedbackLink(Link):
    """A correction by additional feedback, with a proportional series gain ``W_c = k``
    (the feedback lets the gain rise without the oscillation it would bring)."""

    k: float | FloatArray

    def polynomials(self) -> tuple[FloatArray, FloatArray]:
        return _stack(self.k), np.ones((*self.shape, 1))

    def realise(self) -> LinkRealisation:
        p = self.flat()
        n = p["k"].size
        return LinkRealisation(*_zeros(n, 0), p["k"].copy(), np.zeros(n))


@dataclass(frozen=True, eq=False)
class AccelerationFeedback(_FeedbackLink):
    r"""Negative feedback of the piston's acceleration, through a real differentiating
    link, into the electronic block's input: :math:`u_f = k_a s^2/(T_a s + 1)\,y`.

    The paper names it the one additional feedback that lowers the oscillation without
    reacting to the steady speed (it vanishes at constant velocity).

    Parameters
    ----------
    k_a
        Gain [V·s²/m], >= 0.
    T_a
        Time constant of the real differentiating link [s], > 0.
    k
        Proportional series gain [-], > 0 (1: the drive as it is).

    Examples
    --------
    >>> AccelerationFeedback(k_a=0.5, T_a=0.002).feedback_polynomials()
    (array([0.5, 0. , 0. ]), array([0.002, 1.   ]))
    """

    kind: ClassVar[str] = "acceleration-fb"
    UNITS: ClassVar[dict[str, str]] = {"k_a": "V*s^2/m", "T_a": "s", "k": ""}
    k_a: float | FloatArray
    T_a: float | FloatArray
    k: float | FloatArray = 1.0

    def __post_init__(self) -> None:
        self._check(positive=("T_a", "k"), nonnegative=("k_a",))

    def feedback_polynomials(self) -> tuple[FloatArray, FloatArray]:
        z = np.zeros(self.shape)
        return _stack(self.k_a, z, z), _stack(self.T_a, np.ones(self.shape))

    def feedback_block(self) -> FeedbackBlock:
        p = self.flat()
        n = p["k_a"].size
        A, B, C = _zeros(n, 1)
        A[:, 0, 0] = -1.0 / p["T_a"]
        B[:, 0] = p["k_a"] / p["T_a"]
        C[:, 0] = 1.0
        return FeedbackBlock("acceleration", A, B, C, np.zeros(n))


@dataclass(frozen=True, eq=False)
class VelocityFeedback(_FeedbackLink):
    r"""Negative feedback of the piston's velocity into the electronic block's input,
    :math:`u_f = k_v s/(T_v s + 1)\,y` (``T_v = 0``: an ideal velocity gauge).

    For comparison: it reacts to the steady speed, so a ramp is followed with an error
    that grows with :math:`k_v` (see :func:`ehsd.following_error`).

    Parameters
    ----------
    k_v
        Gain [V·s/m], >= 0.
    T_v
        Filter time constant [s], >= 0.
    k
        Proportional series gain [-], > 0 (1: the drive as it is).

    Examples
    --------
    >>> VelocityFeedback(k_v=2.0).feedback_polynomials()
    (array([2., 0.]), array([0., 1.]))
    """

    kind: ClassVar[str] = "velocity-fb"
    UNITS: ClassVar[dict[str, str]] = {"k_v": "V*s/m", "T_v": "s", "k": ""}
    k_v: float | FloatArray
    T_v: float | FloatArray = 0.0
    k: float | FloatArray = 1.0

    def __post_init__(self) -> None:
        self._check(positive=("k",), nonnegative=("k_v", "T_v"))

    def structure(self) -> FloatArray:
        return np.broadcast_to(np.asarray(self.T_v) > 0, self.shape).astype(float)

    def feedback_polynomials(self) -> tuple[FloatArray, FloatArray]:
        return _stack(self.k_v, np.zeros(self.shape)), _stack(self.T_v, np.ones(self.shape))

    def feedback_block(self) -> FeedbackBlock:
        p = self.flat()
        n = p["k_v"].size
        if np.all(p["T_v"] == 0):
            return FeedbackBlock("velocity", *_zeros(n, 0), p["k_v"].copy())
        if not np.all(p["T_v"] > 0):
            raise ParameterError(
                "link", "a batch of several structures", "one structure: split it by structure()"
            )
        A, B, C = _zeros(n, 1)
        A[:, 0, 0] = -1.0 / p["T_v"]
        B[:, 0] = p["k_v"] / p["T_v"]
        C[:, 0] = 1.0
        return FeedbackBlock("velocity", A, B, C, np.zeros(n))


#: Link classes by their config name.
LINK_TYPES: dict[str, type[Link]] = {
    cls.kind: cls
    for cls in (NoLink, IdealPD, RealPD, LeadLag, PID, AccelerationFeedback, VelocityFeedback)
}


def make_link(kind: str, **parameters: ArrayLike) -> Link:
    """Build a link from its config name and parameters (SI floats or arrays).

    Parameters
    ----------
    kind
        Config name: one of :data:`LINK_TYPES` (``none``, ``ideal-pd``, ``real-pd``,
        ``lead-lag``, ``pid``).
    **parameters
        The link's parameters in SI units.

    Examples
    --------
    >>> make_link("real-pd", k=6, T=0.04).describe()
    {'type': 'real-pd', 'k': 6.0, 'T': 0.04, 'T_in': 0.0}
    """
    try:
        cls = LINK_TYPES[kind]
    except KeyError:
        raise ParameterError("link.type", kind, f"one of {', '.join(LINK_TYPES)}") from None
    names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    for key in parameters:
        if key not in names:
            expected = f"one of {', '.join(names)}" if names else "no parameters"
            raise ParameterError(f"link.{key}", parameters[key], f"{kind} takes {expected}")
    required = [
        f.name
        for f in dataclasses.fields(cls)  # type: ignore[arg-type]
        if f.default is dataclasses.MISSING
    ]
    for key in required:
        if key not in parameters:
            raise ParameterError(f"link.{key}", "missing", f"a value for {kind}")
    return cls(**parameters)
