"""The search space of a tuning: which parameters are searched, over what, and which held.

Every kind of correction states its default bounds and held parameters as functions of
the drive's scales (:meth:`ehsd.Link.tuning`); :func:`drive_scale` measures those scales
once, and :func:`search_space` completes what a caller gives (bounds of some parameters,
values of others) with the kind's defaults and checks every end.  The API
(:func:`ehsd.tune`, :func:`ehsd.choose`) and the command line get their bounds here, so
the same request gives the same search.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from ehsd.compute.stability import stability_limit
from ehsd.errors import ParameterError
from ehsd.model.links import DriveScale, link_class
from ehsd.model.parameters import DriveParameters

__all__ = ["Bounds", "choice_space", "default_bounds", "drive_scale", "search_space"]

#: Search bounds by parameter name, ``(lo, hi)`` in SI units.
Bounds = dict[str, tuple[float, float]]


def drive_scale(drive: DriveParameters) -> DriveScale:
    """The scales of ``drive`` that every kind's default bounds follow.

    The stable region of the paper's PD link: k up to its stability limit k* at T = 0,
    and 1.05 times the largest stability limit T*(k) over 24 values of k in
    (0.05 k*, 0.95 k*); with the drive's smallest time constant, gain and gauge.

    Parameters
    ----------
    drive
        A single drive.

    Examples
    --------
    >>> from ehsd import preset
    >>> s = drive_scale(preset("paper"))
    >>> round(s.k_max, 3), round(s.T_max, 4), s.T_min
    (27.181, 0.159, 0.00117)
    """
    if drive.shape != ():
        raise ParameterError("drive", f"a batch of shape {drive.shape}", "a single drive")
    k_lim = stability_limit(drive, "real-pd", "k", {"T": 0.0}, start=1e-3, stop=1e3)
    k_hi = float(k_lim.limit) if np.isfinite(k_lim.limit) else 1e3
    ks = np.linspace(0.05 * k_hi, 0.95 * k_hi, 24)
    t_lim = stability_limit(drive, "real-pd", "T", {"k": ks}, stop=10.0)
    finite = np.asarray(t_lim.limit)[np.isfinite(t_lim.limit)]
    t_hi = float(finite.max()) if finite.size else 1.0
    return DriveScale(
        k_max=k_hi,
        T_max=1.05 * t_hi,
        T_min=float(drive.T_min),
        D_EHSD=float(drive.D_EHSD),
        k_fb=float(drive.k_fb),
        drive=drive,
    )


def default_bounds(
    drive: DriveParameters, link_type: str, *, scale: DriveScale | None = None
) -> Bounds:
    """The default search bounds of a kind for the drive (:meth:`ehsd.Link.tuning`).

    For the PD links: k up to its stability limit at T = 0, T up to the largest limit
    T*(k); the other kinds scale theirs with the same region.

    Parameters
    ----------
    drive
        A single drive.
    link_type
        The kind (a name of :data:`ehsd.LINK_TYPES`).
    scale
        The drive's scales, if already measured (:func:`drive_scale`).

    Examples
    --------
    >>> from ehsd import preset
    >>> sorted(default_bounds(preset("paper"), "lead-lag"))
    ['T_1', 'T_2', 'k']
    """
    cls = link_class(link_type)
    return cls.tuning(scale or drive_scale(drive))[0]


def search_space(
    drive: DriveParameters,
    link_type: str,
    *,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    fixed: Mapping[str, float] | None = None,
    realisable: bool = False,
    scale: DriveScale | None = None,
) -> tuple[Bounds, dict[str, float]]:
    """The bounds of the searched parameters and the values of the held ones.

    What is given is kept; every other parameter of the kind takes the kind's default:
    searched over its default bounds, or held at its default value (:meth:`ehsd.Link.tuning`;
    ``realisable`` holds the values that make the link buildable, e.g. the real PD link's
    T_in = T_min/10).  Every end of every range must be a valid value of its parameter.

    Parameters
    ----------
    drive
        A single drive.
    link_type
        The kind to tune.
    bounds
        ``{name: (lo, hi)}`` of parameters to search (SI).
    fixed
        ``{name: value}`` of parameters to hold (SI).
    realisable
        Hold the realisable defaults instead of the idealised ones.
    scale
        The drive's scales, if already measured (:func:`drive_scale`).

    Returns
    -------
    bounds, fixed
        Both complete and in the kind's parameter order.

    Raises
    ------
    ParameterError
        Keyed ``bounds.NAME`` or ``fixed.NAME``: an unknown parameter, one both searched
        and held, a range that is not ``lo < hi`` or whose end is no valid value.

    Examples
    --------
    >>> from ehsd import preset
    >>> b, f = search_space(preset("paper"), "pid")
    >>> list(b), f
    (['k_p', 'k_i', 'k_d'], {'T_f': 0.000117})
    """
    cls = link_class(link_type)
    names = list(cls.PARAMETERS)
    given_b = {k: (float(lo), float(hi)) for k, (lo, hi) in (bounds or {}).items()}
    given_f = {k: float(v) for k, v in (fixed or {}).items()}
    takes = ", ".join(names) if names else "no parameters"
    for where, given in (("bounds", given_b), ("fixed", given_f)):
        for name, value in given.items():
            if name not in names:
                raise ParameterError(
                    f"{where}.{name}", value, f"a parameter of {link_type} ({takes})"
                )
    for name in given_b.keys() & given_f.keys():
        raise ParameterError(f"fixed.{name}", given_f[name], "no value: it has bounds (searched)")
    for name, (lo, hi) in given_b.items():
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ParameterError(f"bounds.{name}", [lo, hi], "lo < hi, both finite")
    missing = [n for n in names if n not in given_b and n not in given_f]
    if missing:
        d_bounds, d_fixed = cls.tuning(scale or drive_scale(drive), realisable=realisable)
        defaults = {
            f.name: f.default
            for f in dataclasses.fields(cls)  # type: ignore[arg-type]
            if f.default is not dataclasses.MISSING
        }
        for name in missing:
            if name in d_bounds:
                given_b[name] = d_bounds[name]
            elif name in d_fixed:
                given_f[name] = d_fixed[name]
            elif name in defaults:
                given_f[name] = float(defaults[name])
            else:
                unit = cls.PARAMETERS[name].unit
                raise ParameterError(
                    f"bounds.{name}", "missing", f"bounds of {name} [{unit or '-'}] for {link_type}"
                )
    out_b = {n: given_b[n] for n in names if n in given_b}
    out_f = {n: given_f[n] for n in names if n in given_f}
    # every held value and every end must be valid (the search evaluates the ends)
    upper = {n: hi for n, (_, hi) in out_b.items()}
    try:
        cls(**{**upper, **out_f})
    except ParameterError as exc:
        name = exc.key.removeprefix("link.")
        if name in out_f:
            raise ParameterError(f"fixed.{name}", out_f[name], exc.expected) from None
        raise ParameterError(f"bounds.{name}", list(out_b[name]), exc.expected) from None
    for name, ends in out_b.items():
        for end in ends:
            try:
                cls(**{**upper, **out_f, name: end})
            except ParameterError as exc:
                raise ParameterError(f"bounds.{name}", list(ends), exc.expected) from None
    return out_b, out_f


def choice_space(
    drive: DriveParameters, link_type: str, scale: DriveScale, T_in: float | None
) -> tuple[Bounds, dict[str, float]]:
    """The search space of a kind in a choice of the corrections: the realisable
    defaults (:func:`search_space`), with the real PD link's inertia ``T_in`` [s] where
    one is given (else its default T_min/10).

    >>> from ehsd import preset
    >>> d = preset("paper")
    >>> choice_space(d, "real-pd", drive_scale(d), 1e-4)[1]
    {'T_in': 0.0001}
    """
    bounds, fixed = search_space(drive, link_type, realisable=True, scale=scale)
    if T_in is not None and "T_in" in fixed:
        fixed["T_in"] = float(T_in)
    return bounds, fixed
