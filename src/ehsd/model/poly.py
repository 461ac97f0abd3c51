"""Batched polynomial arithmetic on coefficient arrays (highest power first).

Used to form transfer functions from block polynomials.  Only products and sums of the
blocks' low-order factors are formed (no cancellation-prone conversions); simulation never
goes through these polynomials.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ehsd.model.records import FloatArray

__all__ = ["polyadd", "polymul", "polyval", "trim"]


def polymul(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Product of polynomials batched over leading axes.

    Examples
    --------
    >>> polymul([1.0, 2.0], [1.0, 3.0])
    array([1., 5., 6.])
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    na, nb = a.shape[-1], b.shape[-1]
    if (na == 1 or nb == 1) and na + nb > 1:
        # each coefficient is one product, added to 0 as in the sum below (-0 becomes 0)
        one: FloatArray = a * b
        one += 0.0
        return one
    lead_a, lead_b = a.shape[:-1], b.shape[:-1]
    shape = lead_a if lead_a == lead_b else np.broadcast_shapes(lead_a, lead_b)
    out = np.zeros((*shape, na + nb - 1))
    # out[k] = sum of a[i] b[k - i] over increasing i; the loop runs over the shorter
    # factor, in the order that keeps that sum's order (and so its rounding)
    if na <= nb:
        for i in range(na):
            out[..., i : i + nb] += a[..., i : i + 1] * b
    else:
        for j in range(nb - 1, -1, -1):
            out[..., j : j + na] += a * b[..., j : j + 1]
    return out


def polyadd(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Sum of polynomials (right-aligned), batched over leading axes.

    Examples
    --------
    >>> polyadd([1.0, 0.0, 0.0], [2.0, 3.0])
    array([1., 2., 3.])
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape[-1] < b.shape[-1]:
        a, b = b, a  # the sum is symmetric: pad the shorter one, b
    n = a.shape[-1]
    if b.shape[-1] < n:
        b = np.concatenate([np.zeros((*b.shape[:-1], n - b.shape[-1])), b], axis=-1)
    out: FloatArray = a + b
    return out


def polyval(p: ArrayLike, s: ArrayLike) -> np.ndarray:
    """Evaluate batched polynomials ``p`` (..., m) at points ``s`` broadcast against (...)."""
    p = np.asarray(p)
    s = np.asarray(s)
    out = np.zeros(np.broadcast_shapes(p.shape[:-1], s.shape), dtype=np.result_type(p, s))
    for j in range(p.shape[-1]):
        out = out * s + p[..., j]
    return out


def trim(p: ArrayLike) -> FloatArray:
    """Drop leading coefficients that are zero in every polynomial of the batch."""
    p = np.asarray(p, dtype=np.float64)
    m = p.shape[-1]
    rows = p.reshape(-1, m)
    # the powers with a coefficient != 0 (or NaN) in some polynomial
    used = rows[0] != 0 if rows.shape[0] == 1 else np.asarray(rows.any(axis=0))
    start = int(used.argmax())
    if not used[start]:
        start = m - 1
    return p[..., start:]
