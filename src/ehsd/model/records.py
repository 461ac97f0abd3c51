"""Frozen parameter records whose fields may be scalars or arrays of designs.

A *design batch* is a record whose numeric fields broadcast together to one shape; a
single design is a batch of shape ``()``.  Records validate themselves on construction.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Self

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ehsd.errors import ParameterError

__all__ = ["BatchRecord", "FloatArray", "as_field"]

FloatArray = NDArray[np.float64]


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


class BatchRecord:
    """Mixin for frozen dataclasses whose float fields may hold arrays of designs."""

    def _numeric_fields(self) -> dict[str, float | FloatArray]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}  # type: ignore[arg-type]

    @property
    def shape(self) -> tuple[int, ...]:
        """Broadcast shape of all fields (``()`` for a single design)."""
        try:
            return np.broadcast_shapes(*(np.shape(v) for v in self._numeric_fields().values()))
        except ValueError:
            shapes = {k: np.shape(v) for k, v in self._numeric_fields().items()}
            raise ParameterError(
                type(self).__name__, shapes, "field arrays that broadcast to one shape"
            ) from None

    @property
    def size(self) -> int:
        """Number of designs in the batch."""
        return int(np.prod(self.shape, dtype=np.int64))

    def flat(self, shape: tuple[int, ...] | None = None) -> dict[str, FloatArray]:
        """All fields broadcast to ``shape`` (default: own shape) and raveled, as arrays."""
        target = self.shape if shape is None else shape
        return {
            k: np.broadcast_to(np.asarray(v, dtype=np.float64), target).ravel()
            for k, v in self._numeric_fields().items()
        }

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
