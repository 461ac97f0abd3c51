r"""What a correcting link is, and the registry of its kinds.

Every kind of correction is one class, a frozen record of its parameters (scalars or
arrays: a batch of links of one kind), and everything ehsd knows about the kind is defined
on that class:

* its config name :attr:`Link.kind`, its display name :attr:`Link.title` and formula;
* its parameters, each declared once with :func:`ehsd.model.records.parameter` (SI unit,
  what it is, LaTeX symbol, sign);
* where it enters the structural scheme, :attr:`Link.entry`: ``"series"`` (before the
  control winding, :math:`W_c = N_c/D_c`), ``"feedback"`` (an additional feedback from a
  measured signal of the drive into the electronic block's input,
  :math:`u_f = (N_f/D_f)\,y`), or ``"drive"`` (it changes parameters of the drive's own
  blocks);
* its polynomials, written once in :meth:`Link.series` / :meth:`Link.feedback` /
  :meth:`Link.drive_change` for numbers, arrays and sympy symbols alike;
* its state-space realisation (:meth:`Link.realise`, :meth:`Link.feedback_block`);
* its default tuning problem for a drive (:meth:`Link.tuning`).

Defining such a class registers it (:data:`LINK_TYPES`): the config reader, the symbolic
transfer function, the study, the tuner, the choice and the reports all read the kind from
the registry, so adding a kind is one class plus its tests.

The realisation of a series link is

.. math:: \dot x_l = A_l x_l + B_l u,\qquad w = C_l x_l + D_l u + E\,\dot u,

where the derivative feed-through :math:`E` is non-zero only for an improper link (the
ideal PD, eq. 1); it is absorbed by the control winding when the scheme is assembled
(:mod:`ehsd.model.scheme`), so the closed loop stays proper.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType, SimpleNamespace
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike

from ehsd.errors import ParameterError, look_up
from ehsd.model.links.blocks import FeedbackBlock, LinkRealisation, zero_blocks
from ehsd.model.records import BatchRecord, FloatArray, ParameterOptions, batch_shape

__all__ = [
    "LINK_TYPES",
    "SERIES_GAIN",
    "DriveScale",
    "Entry",
    "Link",
    "Point",
    "TuningBounds",
    "link_class",
    "make_link",
    "unregister",
]

#: Where a kind of correction enters the structural scheme.
Entry = Literal["series", "feedback", "drive"]

#: Where an additional feedback's output joins the loop: the electronic block's input
#: (``u_f`` [V], beside the gauge), after the control winding (``k_eb u_f`` [A] subtracted
#: from the current the amplifier sees, as with a current amplifier) or the cylinder's flow
#: (``u_f`` [m³/s] taken from the flow into the cylinder, a hydraulic device).
Point = Literal["input", "current", "flow"]

#: Coefficient lists of a polynomial, highest power first (numbers, arrays or symbols).
Coefficients = Sequence[Any]

#: What :meth:`Link.tuning` returns: ``{name: (lo, hi)}`` of the tuned parameters (SI)
#: and ``{name: value}`` of the held ones.
TuningBounds = tuple[dict[str, tuple[float, float]], dict[str, float]]

#: The proportional series gain ``k`` of the corrections that add a feedback or a
#: hydraulic device (:func:`ehsd.model.records.parameter` keywords).
SERIES_GAIN: ParameterOptions = {
    "unit": "",
    "label": "series gain",
    "latex": "k",
    "positive": True,
    "low": 1e-6,
    "high": 1e6,
    "default": 1.0,
}


@dataclass(frozen=True)
class DriveScale:
    """The scales of a drive that the default tuning bounds of every kind follow.

    Attributes
    ----------
    k_max
        Stability limit of the real PD link's k at T = 0 [-] (1e3 if none).
    T_max
        1.05 times the largest stability limit T*(k) of the real PD link over k in
        (0, k_max) [s] (1 s if none).
    T_min
        The drive's smallest time constant [s].
    D_EHSD
        Open-loop gain [1/s].
    k_fb
        Transfer coefficient of the feedback gauge [V/m].
    drive
        The drive itself (a :class:`ehsd.DriveParameters`), for the scales of the
        hydromechanical kinds (its mass and :meth:`~ehsd.DriveParameters.hydraulics`).
    """

    k_max: float
    T_max: float
    T_min: float
    D_EHSD: float
    k_fb: float
    drive: Any = None


_REGISTRY: dict[str, type[Link]] = {}

#: Link classes by their config name, in the order they were defined (read-only view of
#: the registry; defining a subclass of :class:`Link` with a ``kind`` adds it).
LINK_TYPES: Mapping[str, type[Link]] = MappingProxyType(_REGISTRY)


def unregister(kind: str) -> None:
    """Remove a kind from the registry (for kinds defined by tests or plug-ins)."""
    _REGISTRY.pop(kind, None)


class Link(BatchRecord):
    """Base class of correcting links (see the module documentation).

    A subclass is a frozen dataclass whose fields are declared with
    :func:`ehsd.model.records.parameter`; giving it a :attr:`kind` registers it.
    """

    #: Config name (``"real-pd"``).
    kind: ClassVar[str]
    #: Display name (``"real PD link"``).
    title: ClassVar[str]
    #: Its transfer function or law, as plain text.
    formula: ClassVar[str]
    #: Where it enters the scheme.
    entry: ClassVar[Entry] = "series"
    #: The parameter that is the link's own inertia (0 is the idealised link), or None.
    inertia: ClassVar[str | None] = None
    #: Where its additional feedback joins the loop (kinds with one).
    point: ClassVar[Point] = "input"
    #: It acts on the load pressure or the cylinder's hydraulics: it needs the drive's
    #: moving mass :attr:`ehsd.DriveParameters.m` (see
    #: :meth:`ehsd.DriveParameters.hydraulics`).
    hydromechanical: ClassVar[bool] = False
    #: It is a hydraulic device (the paper's hydromechanical corrections), not an
    #: electronic link.
    hydraulic: ClassVar[bool] = False
    #: The nonlinear physical model (:func:`ehsd.compute.nonlinear.nonlinear_step`) has
    #: it: a series link, or a feedback of the velocity or the acceleration into the
    #: electronic block's input.
    nonlinear: ClassVar[bool] = True
    KEY_PREFIX: ClassVar[str] = "link."

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "kind" not in cls.__dict__:
            return  # an abstract family (shared methods, no kind of its own)
        for name in ("title", "formula"):
            if not isinstance(getattr(cls, name, None), str):
                raise TypeError(f"link kind {cls.kind!r} must define {name}")
        if cls.entry == "feedback" and cls.feedback is Link.feedback:
            raise TypeError(f"link kind {cls.kind!r}: entry 'feedback' needs feedback()")
        if cls.entry == "drive" and cls.drive_change is Link.drive_change:
            raise TypeError(f"link kind {cls.kind!r}: entry 'drive' needs drive_change()")
        if cls.inertia is not None and cls.inertia not in cls.PARAMETERS:
            raise TypeError(f"link kind {cls.kind!r}: inertia {cls.inertia!r} is no parameter")
        old = _REGISTRY.get(cls.kind)
        if old is not None and (old.__module__, old.__qualname__) != (
            cls.__module__,
            cls.__qualname__,
        ):
            raise TypeError(f"link kind {cls.kind!r} is defined twice ({old.__qualname__})")
        _REGISTRY[cls.kind] = cls

    def __post_init__(self) -> None:
        self._validate()

    # ------------------------------------------------------------------ the laws

    @staticmethod
    def series(p: Any) -> tuple[Coefficients, Coefficients]:
        """Numerator and denominator of the series link :math:`W_c = N_c/D_c`, highest
        power first, from the parameters ``p`` (attributes: numbers, arrays or sympy
        symbols).  Default: :math:`W_c = 1`."""
        return [1.0], [1.0]

    @staticmethod
    def feedback(p: Any, d: Any) -> tuple[Coefficients, Coefficients] | None:
        """Numerator and denominator of the additional feedback
        :math:`u_f = (N_f/D_f)\\,y` at :attr:`point` (in the units of that point per m
        of displacement), or None (series links), from the link's parameters ``p`` and the
        drive's ``d``.  :math:`N_f` has a factor :math:`s` (a derivative).  A law on the
        load pressure uses :math:`p_L = (m/F)\\,s^2 y` (the step response: no load
        force)."""
        return None

    @staticmethod
    def drive_change(d: Any, p: Any) -> dict[str, Any]:
        """The drive parameters the link changes, ``{name: new value}``, from the drive's
        parameters ``d`` and the link's ``p`` (numbers, arrays or symbols).  Default:
        none."""
        return {}

    # ------------------------------------------------------------------ numbers

    def values(self) -> SimpleNamespace:
        """The parameters as a namespace of floats or arrays (for :meth:`series`...)."""
        return SimpleNamespace(**{name: getattr(self, name) for name in self.PARAMETERS})

    def _stack(self, coefficients: Coefficients) -> FloatArray:
        shape = self.shape
        if shape == ():  # one design: the coefficients are numbers
            return np.array([np.asarray(c, dtype=np.float64) for c in coefficients])
        return np.stack(
            [np.broadcast_to(np.asarray(c, dtype=np.float64), shape) for c in coefficients],
            axis=-1,
        )

    def polynomials(self) -> tuple[FloatArray, FloatArray]:
        """Numerator and denominator of :math:`W_c(s)`, highest power first.

        Returns arrays of shape ``self.shape + (degree + 1,)``; leading coefficients may
        be zero where a parameter is zero.
        """
        num, den = self.series(self.values())
        return self._stack(num), self._stack(den)

    def feedback_polynomials(self, drive: Any) -> tuple[FloatArray, FloatArray]:
        """Additional feedback at :attr:`point`, ``u_f = (N_f/D_f)·y``; shapes
        ``broadcast(self.shape, drive.shape) + (m,)``.  Series links have none: ``0/1``.
        ``drive`` is the :class:`ehsd.DriveParameters` as the link leaves it
        (:meth:`drive_for`)."""
        shape = batch_shape(self.shape, drive.shape)
        fb = None if type(self).feedback is Link.feedback else self.feedback(self.values(), drive)
        if fb is None:
            return np.zeros((*shape, 1)), np.ones((*shape, 1))

        def stack(coefficients: Coefficients) -> FloatArray:
            return np.stack(
                [np.broadcast_to(np.asarray(c, dtype=np.float64), shape) for c in coefficients],
                axis=-1,
            )

        return stack(fb[0]), stack(fb[1])

    def check_drive(self, drive: Any) -> None:
        """Raise unless the drive has what the kind needs (a hydromechanical correction:
        the moving mass)."""
        if self.hydromechanical and np.any(np.asarray(drive.m) <= 0):
            raise ParameterError(
                "drive.m",
                0.0,
                f"the moving mass [kg]: the {self.title} acts on the load pressure "
                "(give drive.m, or a physical drive)",
            )

    def drive_for(self, drive: Any) -> Any:
        """The drive as the link leaves it (:meth:`drive_change`); broadcast with the
        link's batch.  ``drive`` is a :class:`ehsd.DriveParameters`."""
        self.check_drive(drive)
        if type(self).drive_change is Link.drive_change:
            return drive  # the kind changes nothing (as most do)
        changes = self.drive_change(drive, self.values())
        if not changes:
            return drive
        try:
            return drive.replace(**changes)
        except ParameterError as exc:
            # in-range values whose combination moves a block of the drive out of range
            spec = type(drive).PARAMETERS[exc.key]
            raise ParameterError(
                "link",
                self.describe(),
                f"a correction ({self.title}) that leaves the drive's {exc.key} within its "
                f"range ({spec.range_text}; it makes it {exc.value})",
            ) from None

    def structure(self) -> FloatArray:
        """An integer code per design; designs with equal codes share one realisation."""
        return np.zeros(self.shape)

    def realise(self) -> LinkRealisation:
        """State-space realisation of the series part for the flat batch (all designs of
        one structure).  Default: the gain of :meth:`series` when it is a constant."""
        p = self.flat()
        n = max((v.size for v in p.values()), default=1)
        num, den = self.polynomials()
        if num.shape[-1] != 1 or den.shape[-1] != 1:
            raise NotImplementedError(f"{self.kind}: a dynamic series link must define realise()")
        gain = np.broadcast_to((num[..., 0] / den[..., 0]), self.shape).ravel()
        return LinkRealisation(*zero_blocks(n, 0), np.broadcast_to(gain, (n,)).copy(), np.zeros(n))

    def feedback_block(self, drive: dict[str, FloatArray] | None = None) -> FeedbackBlock | None:
        """Realisation of the additional feedback (flat batch), or ``None``; ``drive``
        is the flat drive (:meth:`ehsd.DriveParameters.flat`) as the link leaves it, for
        a feedback whose gain holds drive parameters."""
        return None

    def one_structure(self) -> None:
        """Raise unless every design of the batch has the same structure."""
        code = np.unique(np.asarray(self.structure()))
        if code.size > 1:
            raise ParameterError(
                "link", "a batch of several structures", "one structure: split it by structure()"
            )

    # ------------------------------------------------------------------ description

    def parameters(self) -> dict[str, float | list[float]]:
        """The link's parameters in SI units."""
        return self.as_dict()

    def describe(self) -> dict[str, object]:
        """Type and parameters, as written to JSON output."""
        return {"type": self.kind, **self.parameters()}

    def idealised(self) -> bool:
        """The link is an idealisation no device realises (an ideal PD, no inertia)."""
        return False

    def tuned_remark(self, drive: Any) -> str | None:
        """What the link's values say when they are a tuner's optimum on ``drive`` (a
        :class:`ehsd.DriveParameters`), for the choice's recommendation (a PID tuned to
        k_i = 0: its integral action cannot pay), or None."""
        return None

    def inert(self, drive: Any) -> bool:
        """The correction is tuned to nothing on ``drive``: only its series gain acts (an
        additional feedback or a hydraulic device whose effect is negligible).  A single
        design."""
        return False

    def pd_point(self) -> dict[str, float] | None:
        """The design as a point ``{k, T, T_in}`` of the paper's real PD link (the study's
        families and map), or None if it is no PD link.  A single design."""
        return None

    # ------------------------------------------------------------------ tuning

    @classmethod
    def tuning(cls, scale: DriveScale, *, realisable: bool = False) -> TuningBounds:
        """Default search bounds and held parameters of the kind for a drive.

        Parameters
        ----------
        scale
            The drive's scales (stable region of the PD link, smallest time constant).
        realisable
            Hold the parameters that make the link buildable (an inertia T_in > 0)
            rather than their idealised values.

        Returns
        -------
        bounds, fixed
            ``{name: (lo, hi)}`` of the tuned parameters (SI) and ``{name: value}`` of
            the held ones; together every parameter of the kind.
        """
        return {}, {}


def link_class(kind: str) -> type[Link]:
    """The class of the kind ``kind`` (its config name).

    Raises
    ------
    ParameterError
        If no kind has that name.
    """
    return look_up(_REGISTRY, kind, "link.type", in_order=True)


def make_link(kind: str, **parameters: ArrayLike) -> Link:
    """Build a link from its config name and parameters (SI floats or arrays).

    Parameters
    ----------
    kind
        Config name: one of :data:`LINK_TYPES` (``none``, ``ideal-pd``, ``real-pd``,
        ``lead-lag``, ``pid``, ...).
    **parameters
        The link's parameters in SI units.

    Examples
    --------
    >>> make_link("real-pd", k=6, T=0.04).describe()
    {'type': 'real-pd', 'k': 6.0, 'T': 0.04, 'T_in': 0.0}
    """
    cls = link_class(kind)
    names = list(cls.PARAMETERS)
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
