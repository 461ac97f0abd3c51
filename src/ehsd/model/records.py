"""Frozen parameter records whose fields may be scalars or arrays of designs.

A *design batch* is a record whose numeric fields broadcast together to one shape; a
single design is a batch of shape ``()``.  Records validate themselves on construction.

Each field is declared once with :func:`parameter`: its SI unit, what it is, its symbol,
its sign and its physical range.  Everything that shows or checks a parameter (config
units, error messages, axis labels, LaTeX, the report's tables) reads that one
:class:`Parameter`.

The range keeps every computation inside float64: a value that passes it computes without
overflow, underflow to denormals or warnings (``tests/test_hardening.py`` draws designs
across the whole ranges).  Where 0 is allowed (an idealised link), a positive value below
the range's lower end is below the model's resolution: a record takes it as 0 (a tuner
approaching 0 gets 0), while the configuration boundary refuses it as written
(:meth:`Parameter.check` with ``strict=True``).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, ClassVar, Self, TypedDict, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ehsd.errors import ParameterError

__all__ = [
    "BatchRecord",
    "FloatArray",
    "Parameter",
    "ParameterOptions",
    "as_field",
    "batch_shape",
    "declared_parameters",
    "format_range",
    "parameter",
]

FloatArray = NDArray[np.float64]

_T = TypeVar("_T")


def as_field(
    name: str, value: ArrayLike, *, positive: bool = False, nonnegative: bool = False
) -> float | FloatArray:
    """Convert one record field to a float (scalar) or a read-only float array, validated.

    Raises
    ------
    ParameterError
        If the value is not numeric, not finite, or violates the sign requirement.
    """
    if isinstance(value, bool):
        raise ParameterError(name, value, "a number, not a boolean")
    if type(value) is float and math.isfinite(value):  # the common scalar case, fast
        if (positive and not value > 0) or (nonnegative and not value >= 0):
            expected = "a number > 0" if positive else "a number >= 0"
            raise ParameterError(name, value, expected)
        return value
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ParameterError(name, value, "a number") from None
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].flat[0] if arr.ndim else arr
        raise ParameterError(name, float(bad), "a finite number")
    if positive and not np.all(arr > 0):
        bad = arr[~(arr > 0)].flat[0] if arr.ndim else arr
        raise ParameterError(name, float(bad), "a number > 0")
    if nonnegative and not np.all(arr >= 0):
        bad = arr[~(arr >= 0)].flat[0] if arr.ndim else arr
        raise ParameterError(name, float(bad), "a number >= 0")
    if arr.ndim == 0:
        return float(arr)
    arr.setflags(write=False)
    return arr


def batch_shape(*shapes: tuple[int, ...]) -> tuple[int, ...]:
    """The broadcast of record shapes (:func:`numpy.broadcast_shapes`), at once where they
    are equal or one design's ``()``: the common case of a batch with a single drive.

    Examples
    --------
    >>> batch_shape((), (3,)), batch_shape((2, 1), (1, 4))
    ((3,), (2, 4))
    """
    if len(shapes) == 2:
        a, b = shapes
        if a == b or b == ():
            return tuple(a)
        if a == ():
            return tuple(b)
    return tuple(np.broadcast_shapes(*shapes))


def format_range(low: float, high: float, unit: str, *, zero: bool = False) -> str:
    """A range as text: ``"a value from 1e-05 to 100 s"``, with ``zero`` ``"0 or ..."``.

    Examples
    --------
    >>> format_range(1e-6, 100.0, "s", zero=True)
    '0 or a value from 1e-06 to 100 s'
    """
    tail = f" {unit}" if unit else ""
    text = f"a value from {low:g} to {high:g}{tail}"
    return f"0 or {text}" if zero else text


@dataclass(frozen=True)
class Parameter:
    """What one parameter of a record is.

    Attributes
    ----------
    name
        Its name, the record's field (``"T_in"``).
    unit
        Its SI unit as pint writes it (``"s"``, ``"m^3/(s*A)"``; ``""``: dimensionless).
    label
        What it is, as a noun phrase (``"inertia of the link"``); axis labels and tables.
    latex
        Its symbol in LaTeX (``"T_{in}"``).
    positive
        It must be > 0 (else 0 is allowed too).
    low, high
        Its physical range [SI]: a positive value lies in ``[low, high]``.  ``low = 0``
        and ``high = inf`` (a kind that declares no range) check only the sign.
    """

    name: str
    unit: str
    label: str
    latex: str
    positive: bool = False
    low: float = 0.0
    high: float = math.inf

    @property
    def sign(self) -> str:
        """The sign rule as text: ``"> 0"`` or ``">= 0"``."""
        return "> 0" if self.positive else ">= 0"

    @property
    def has_range(self) -> bool:
        """It declares a physical range (not only a sign)."""
        return self.low > 0 or math.isfinite(self.high)

    @property
    def range_text(self) -> str:
        """The allowed values as text (``"0 or a value from 1e-06 to 100 s"``)."""
        if not self.has_range:
            return f"a number {self.sign}"
        return format_range(self.low, self.high, self.unit, zero=not self.positive)

    def check(
        self, key: str, value: float | FloatArray, *, strict: bool = False
    ) -> float | FloatArray:
        """``value`` (finite, of the right sign) checked against the range.

        Parameters
        ----------
        key
            The name in messages (``"link.T_in"``, ``"--T-in"``).
        value
            A float or an array of floats, already finite and of the right sign.
        strict
            Refuse a positive value below ``low`` where 0 is allowed, rather than take it
            as 0 (the configuration boundary: the user wrote it).

        Raises
        ------
        ParameterError
            Naming ``key``, the first value out of range and the range.

        Examples
        --------
        >>> p = Parameter("T_in", "s", "inertia", "T_{in}", low=1e-6, high=100.0)
        >>> p.check("T_in", 1e-9), p.check("T_in", 0.5)
        (0.0, 0.5)
        >>> p.check("link.T_in", 1e-9, strict=True)
        Traceback (most recent call last):
        ...
        ehsd.errors.ParameterError: link.T_in = 1e-09: expected 0 or a value from 1e-06 to 100 s
        """
        if not self.has_range:
            return value
        if type(value) is float:  # one design: the same rule in plain floats, fast
            below_ = 0.0 < value < self.low
            if value > self.high or ((self.positive or strict) and below_):
                raise ParameterError(key, value, self.range_text)
            return 0.0 if below_ and not self.positive else value
        arr = np.asarray(value)
        below = (arr > 0) & (arr < self.low)  # 0 itself passed the sign check
        bad = arr > self.high
        if self.positive or strict:
            bad = bad | below
        if np.any(bad):
            first = arr[bad].flat[0] if arr.ndim else arr
            raise ParameterError(key, float(first), self.range_text)
        if self.positive or not np.any(below):
            return value
        if arr.ndim == 0:
            return 0.0
        out = np.where(below, 0.0, arr)
        out.setflags(write=False)
        return out


_NO_DEFAULT: Any = dataclasses.MISSING


class ParameterOptions(TypedDict, total=False):
    """The keywords of :func:`parameter`, for a declaration several records share
    (``parameter(**SERIES_GAIN)``)."""

    unit: str
    label: str
    latex: str
    positive: bool
    low: float
    high: float
    default: Any


def parameter(
    *,
    unit: str,
    label: str,
    latex: str,
    positive: bool = False,
    low: float = 0.0,
    high: float = math.inf,
    default: Any = _NO_DEFAULT,
) -> Any:
    """A field of a parameter record, declared with what it is (see :class:`Parameter`).

    Parameters
    ----------
    unit, label, latex, positive, low, high
        As for :class:`Parameter`; every built-in parameter declares its range.
    default
        The field's default value [SI]; without one the field is required.
    """
    if not 0 <= low < high:
        raise ValueError(f"parameter {label!r}: range [{low}, {high}] is empty")
    meta = {"ehsd": Parameter("", unit, label, latex, positive, float(low), float(high))}
    if default is _NO_DEFAULT:
        return dataclasses.field(metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def declared_parameters(cls: type) -> dict[str, Parameter]:
    """The :func:`parameter` fields declared in the body of ``cls``, in order.

    Works while the class is being created (before :func:`dataclasses.dataclass` has
    turned the fields into defaults), from ``cls.__dict__``.
    """
    out: dict[str, Parameter] = {}
    for name in inspect.get_annotations(cls):
        value = cls.__dict__.get(name)
        if isinstance(value, dataclasses.Field) and "ehsd" in value.metadata:
            out[name] = dataclasses.replace(value.metadata["ehsd"], name=name)
    return out


class BatchRecord:
    """Mixin for frozen dataclasses whose float fields may hold arrays of designs.

    Subclasses declare their fields with :func:`parameter`; :attr:`PARAMETERS` and
    :attr:`UNITS` are read from those declarations, and construction checks every field
    (finite, its sign and its range; see :meth:`Parameter.check`).

    A record is frozen, so what is derived from its fields alone is kept once it is known:
    its broadcast :attr:`shape`, for a single design its :meth:`flat` arrays (read-only),
    and what the model derives from a single drive (its :math:`P(s)`, its amplifier and
    cylinder blocks: :meth:`_derived`).  These caches are not fields:
    ``dataclasses.replace`` builds a record that derives its own, equality and hashing
    never see them, and pickling leaves them out (a record that arrives in a worker
    process derives them again).
    """

    #: The parameters by name, in field order.
    PARAMETERS: ClassVar[Mapping[str, Parameter]] = MappingProxyType({})
    #: The SI unit of every parameter, in field order.
    UNITS: ClassVar[dict[str, str]] = {}
    #: Prefix of the parameters' names in error messages (``"link."``).
    KEY_PREFIX: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        own = declared_parameters(cls)
        if own:
            cls.PARAMETERS = MappingProxyType(own)
            cls.UNITS = {name: p.unit for name, p in own.items()}

    @classmethod
    def _field_names(cls) -> tuple[str, ...]:
        """The dataclass fields' names, in order (read once per class: a class's fields
        are fixed once :func:`dataclasses.dataclass` has made it)."""
        names: tuple[str, ...] | None = cls.__dict__.get("_FIELD_NAMES")
        if names is None:
            names = tuple(f.name for f in dataclasses.fields(cls))  # type: ignore[arg-type]
            cls._FIELD_NAMES = names  # type: ignore[attr-defined]
        return names

    def _validate(self) -> None:
        """Convert every declared parameter to a checked float or read-only array."""
        for name, spec in self.PARAMETERS.items():
            key = self.KEY_PREFIX + name
            value = as_field(
                key, getattr(self, name), positive=spec.positive, nonnegative=not spec.positive
            )
            object.__setattr__(self, name, spec.check(key, value))
        _ = self.shape  # fields must broadcast together (and the shape is kept)

    def __getstate__(self) -> dict[str, Any]:
        # the caches stay behind: the receiver derives them from the fields
        return {k: v for k, v in self.__dict__.items() if not k.startswith(_CACHED)}

    def _derived(self, name: str, make: Callable[[], _T]) -> _T:
        """``make()``, computed once for this record: a value derived from its fields alone
        (kept beside them as a cache; see the class documentation)."""
        key = _CACHED + name
        try:
            value: _T = self.__dict__[key]
        except KeyError:
            value = make()
            object.__setattr__(self, key, value)
        return value

    def _numeric_fields(self) -> dict[str, float | FloatArray]:
        return {name: getattr(self, name) for name in self._field_names()}

    @property
    def shape(self) -> tuple[int, ...]:
        """Broadcast shape of all fields (``()`` for a single design)."""
        shape: tuple[int, ...] | None = self.__dict__.get(_SHAPE)
        if shape is not None:
            return shape
        values = [getattr(self, name) for name in self._field_names()]
        if all(type(v) is float for v in values):
            shape = ()
        else:
            try:
                shape = np.broadcast_shapes(*(np.shape(v) for v in values))
            except ValueError:
                shapes = {k: np.shape(v) for k, v in self._numeric_fields().items()}
                raise ParameterError(
                    type(self).__name__, shapes, "field arrays that broadcast to one shape"
                ) from None
        object.__setattr__(self, _SHAPE, shape)
        return shape

    @property
    def size(self) -> int:
        """Number of designs in the batch."""
        return math.prod(self.shape)

    def flat(self, shape: tuple[int, ...] | None = None) -> dict[str, FloatArray]:
        """All fields broadcast to ``shape`` (default: own shape) and raveled, as arrays."""
        own = self.shape
        target = own if shape is None else shape
        if own == () and target == ():
            return dict(self._derived("flat", self._row))  # a single design: derived once
        return {
            k: np.broadcast_to(np.asarray(v, dtype=np.float64), target).ravel()
            for k, v in self._numeric_fields().items()
        }

    def _row(self) -> dict[str, FloatArray]:
        """The fields of a single design as arrays of one, views of one read-only row."""
        names = self._field_names()
        values = np.array([getattr(self, k) for k in names], dtype=np.float64)
        values.setflags(write=False)
        return {k: values[i : i + 1] for i, k in enumerate(names)}

    def take(self, index: ArrayLike, shape: tuple[int, ...] | None = None) -> Self:
        """The sub-batch at flat positions ``index`` of the record broadcast to ``shape``."""
        idx = np.asarray(index)
        values: dict[str, Any] = {k: v[idx] for k, v in self.flat(shape).items()}
        return dataclasses.replace(self, **values)  # type: ignore[type-var]

    def item(self, i: int = 0, shape: tuple[int, ...] | None = None) -> Self:
        """One design of the batch (flat position ``i``) as a scalar record."""
        values: dict[str, Any] = {k: float(v[i]) for k, v in self.flat(shape).items()}
        return dataclasses.replace(self, **values)  # type: ignore[type-var]

    def as_dict(self) -> dict[str, float | list[float]]:
        """Fields as plain Python floats (or nested lists for batches), SI units."""
        out: dict[str, float | list[float]] = {}
        for k, v in self._numeric_fields().items():
            out[k] = float(v) if np.ndim(v) == 0 else np.asarray(v).tolist()
        return out


# the prefix of a record's caches in its __dict__ (no field has a leading underscore)
_CACHED = "_cached_"
_SHAPE = _CACHED + "shape"
