"""Stability limits of a link parameter, found by bisection on the stability verdict.

Where a design loses stability as one parameter of its link grows (the time constant T of
the PD link, for the paper's drive), the limit is bracketed on a grid and refined by
bisection on the Routh–Hurwitz verdict of the closed-loop characteristic polynomial (all
poles in the open left half-plane), vectorised over any number of designs (one bisection
step for all of them at once).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ehsd.compute.kernels import hurwitz_many
from ehsd.compute.pool import threads
from ehsd.errors import ParameterError
from ehsd.model.links import Link, make_link
from ehsd.model.parameters import DriveParameters
from ehsd.model.records import FloatArray
from ehsd.model.transfer import closed_loop_polynomials

__all__ = ["GainLimit", "StabilityLimit", "gain_limit", "stability_limit"]


@dataclass(frozen=True, eq=False)
class StabilityLimit:
    """The largest value of ``parameter`` up to which the loop stays stable.

    Attributes
    ----------
    parameter
        Name of the link parameter that grows (``"T"``).
    limit
        Per design: the first loss of stability as the parameter grows from ``start`` —
        stable on ``[start, limit)``, unstable just above; ``inf`` if stable over the whole
        searched range, ``nan`` if already unstable at ``start``.  SI units.
    lower, upper
        The final bracket (stable at ``lower``, unstable at ``upper``).
    start, stop
        The searched range.
    """

    parameter: str
    limit: FloatArray
    lower: FloatArray
    upper: FloatArray
    start: float
    stop: float

    def record(self, index: int | tuple[int, ...] = ()) -> dict[str, Any]:
        """One design's limit as plain values (``None`` for inf/nan)."""

        def plain(v: float) -> float | None:
            return float(v) if np.isfinite(v) else None

        return {
            "parameter": self.parameter,
            "limit": plain(float(self.limit[index])),
            "stable_at": plain(float(self.lower[index])),
            "unstable_at": plain(float(self.upper[index])),
            "searched": [self.start, self.stop],
        }


#: Batches smaller than this take the Routh–Hurwitz verdict in the calling thread: about a
#: microsecond a design, where waking the thread pool costs milliseconds on a busy machine
#: (a bisection step of :func:`stability_limit` has one design, 5 ms on two threads).
HURWITZ_SERIAL_BELOW = 512


def _stable(drive: DriveParameters, kind: str, params: dict[str, Any]) -> np.ndarray:
    """Routh–Hurwitz verdict on the closed-loop characteristic polynomial (the same test
    as :func:`ehsd.step_quality`'s ``stable``), batched."""
    return hurwitz_stable(drive, make_link(kind, **params))


def hurwitz_stable(drive: DriveParameters, link: Link) -> np.ndarray:
    """Routh–Hurwitz stability of the closed loop of each design of a batch (the
    broadcast shape of ``drive`` and ``link``)."""
    _, den = closed_loop_polynomials(drive, link)
    flat = np.ascontiguousarray(den.reshape(-1, den.shape[-1]))
    out = np.empty(flat.shape[0], dtype=np.bool_)
    with threads(1 if flat.shape[0] < HURWITZ_SERIAL_BELOW else flat.shape[0]):
        hurwitz_many(flat, out)
    return out.reshape(den.shape[:-1])


def stability_limit(
    drive: DriveParameters,
    link_type: str,
    parameter: str,
    fixed: dict[str, ArrayLike],
    *,
    start: float = 0.0,
    stop: float = 10.0,
    points: int = 400,
    rtol: float = 1e-6,
) -> StabilityLimit:
    """Limit of stability of ``parameter`` for each design of the ``fixed`` batch.

    Parameters
    ----------
    drive
        A single drive.
    link_type
        Config name of the link (``"real-pd"``).
    parameter
        The link parameter that grows (``"T"``).
    fixed
        The other link parameters; arrays give a batch of designs (e.g. ``k`` over a map).
    start, stop
        Range searched for the first loss of stability [SI].
    points
        Grid used to bracket the limit (log-spaced above ``start``).
    rtol
        Relative width of the final bracket.

    Examples
    --------
    >>> from ehsd import preset
    >>> lim = stability_limit(preset("paper"), "real-pd", "T", {"k": 6.0}, stop=1.0)
    >>> round(float(lim.limit), 4)
    0.1485
    """
    if not (np.isfinite(start) and np.isfinite(stop) and 0 <= start < stop):
        raise ParameterError(f"{parameter} range", [start, stop], "0 <= start < stop")
    if drive.shape != ():
        raise ParameterError("drive", f"a batch of shape {drive.shape}", "a single drive")
    shape = np.broadcast_shapes(*(np.shape(v) for v in fixed.values()))
    size = int(np.prod(shape, dtype=np.int64))
    flat = {k: np.broadcast_to(np.asarray(v, float), shape).ravel() for k, v in fixed.items()}
    lo_grid = start if start > 0 else stop * 1e-6
    grid = np.unique(np.concatenate([[start], np.geomspace(lo_grid, stop, points)]))
    # stability over the grid for all designs at once: (size, points)
    params: dict[str, Any] = {k: v[:, None] for k, v in flat.items()}
    params[parameter] = grid[None, :]
    stable = np.broadcast_to(_stable(drive, link_type, params), (size, grid.size))
    limit = np.full(size, np.inf)
    lower = np.full(size, stop)
    upper = np.full(size, np.inf)
    first_unstable = np.argmax(~stable, axis=1)
    has_loss = ~stable.all(axis=1)
    at_start = ~stable[:, 0]
    limit[at_start] = np.nan
    lower[at_start] = np.nan
    upper[at_start] = start
    todo = has_loss & ~at_start
    lo = np.where(todo, grid[np.maximum(first_unstable - 1, 0)], np.nan)
    hi = np.where(todo, grid[first_unstable], np.nan)
    idx = np.flatnonzero(todo)
    for _ in range(200):
        if idx.size == 0:
            break
        width = hi[idx] - lo[idx]
        active = width > rtol * hi[idx]
        if not np.any(active):
            break
        ia = idx[active]
        mid = 0.5 * (lo[ia] + hi[ia])
        p = {k: v[ia] for k, v in flat.items()}
        p[parameter] = mid
        ok = _stable(drive, link_type, p)
        lo[ia] = np.where(ok, mid, lo[ia])
        hi[ia] = np.where(ok, hi[ia], mid)
    limit[todo] = hi[todo]
    lower[todo] = lo[todo]
    upper[todo] = hi[todo]

    def r(a: np.ndarray) -> FloatArray:
        out: FloatArray = a.reshape(shape)
        return out

    return StabilityLimit(parameter, r(limit), r(lower), r(upper), float(start), float(stop))


#: The range searched for the largest stable gain of :func:`gain_limit` (the range of a
#: link's ``k``).
GAIN_RANGE = (1e-6, 1e6)


@dataclass(frozen=True)
class GainLimit:
    """The largest stable gain of a link on one drive, and the rule of thumb beside it
    (:func:`gain_limit`).

    Attributes
    ----------
    parameter
        The gain that grows: ``"k"`` (``"k_p"`` of a PID); for a link without a gain (the
        uncorrected drive) the ``k`` of a proportional link ``W_c = k``.
    link
        The link whose gain grows (the others held), as :meth:`Link.describe` gives it.
    largest
        The first loss of stability as the gain grows [-]: stable below it (Routh–Hurwitz
        on the closed loop with the valve and the coil); ``inf`` if stable up to
        ``GAIN_RANGE[1]``, ``nan`` if unstable already at ``GAIN_RANGE[0]``.
    rule_K_v
        The rule of thumb's bound on the velocity constant, ``K_v < 2·ζ_h·ω_h`` [1/s]
        (``2·zeta_c/T_c``: the same product as Merritt's ``ζ_h·ω_h``; the valve and the
        coil neglected).
    rule
        The bound it gives on the gain, ``2·ζ_h·ω_h/D_EHSD`` [-] (a proportional loop
        has ``K_v = k·D_EHSD``).
    proportional
        The link has no gain of its own: the limit is the proportional link's.
    """

    parameter: str
    link: dict[str, object]
    largest: float
    rule_K_v: float
    rule: float
    proportional: bool = False

    def record(self) -> dict[str, Any]:
        """The figures under plain names for JSON (``None`` for inf and nan; see
        ``largest_stable_k_bound`` for which)."""
        finite = bool(np.isfinite(self.largest))
        bound = "found" if finite else ("none" if np.isinf(self.largest) else "unstable")
        return {
            "largest_stable_k": self.largest if finite else None,
            "largest_stable_k_bound": bound,
            "largest_stable_k_of": {
                "parameter": self.parameter,
                "link": self.link,
                "proportional": self.proportional,
            },
            "rule_of_thumb_k": self.rule,
            "rule_of_thumb": self.rule_K_v,
        }


def gain_limit(drive: DriveParameters, link: Link) -> GainLimit:
    """The largest gain of ``link`` at which the loop on ``drive`` is stable, the others
    held, and the rule of thumb ``K_v < 2·ζ_h·ω_h`` beside it.

    The limit is exact for the linear model: the first loss of stability of the
    closed-loop characteristic polynomial (valve, coil, cylinder, link) as the gain grows,
    bisected on the Routh–Hurwitz verdict (:func:`stability_limit`).

    Examples
    --------
    >>> from ehsd import preset, RealPD
    >>> lim = gain_limit(preset("paper"), RealPD(k=6, T=0.04))
    >>> round(lim.largest, 2), round(lim.rule, 2)
    (33.6, 17.86)
    """
    if drive.shape != () or link.shape != ():
        raise ParameterError("drive", "a batch", "a single drive and link")
    rule_K_v = 2.0 * float(drive.zeta_c) / float(drive.T_c)
    units = type(link).UNITS
    kind = link.kind
    params = {name: float(getattr(link, name)) for name in units}
    gain = next((name for name in ("k", "k_p") if name in units), None)
    proportional = gain is None
    if gain is None:  # no gain of its own: the proportional link W_c = k
        kind, gain = "real-pd", "k"
        params = {"k": 1.0, "T": 0.0, "T_in": 0.0}
    fixed: dict[str, ArrayLike] = {name: v for name, v in params.items() if name != gain}
    lo, hi = GAIN_RANGE
    found = stability_limit(drive, kind, gain, fixed, start=lo, stop=hi, rtol=1e-9)
    described = dict(make_link(kind, **{**fixed, gain: 1.0}).describe())
    described.pop(gain, None)
    return GainLimit(
        parameter=gain,
        link=described,
        largest=float(found.limit),
        rule_K_v=rule_K_v,
        rule=rule_K_v / float(drive.D_EHSD),
        proportional=proportional,
    )
