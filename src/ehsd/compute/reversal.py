"""The hysteresis of the velocity-reversal count: a length, or a fraction of the travel.

"No reversal of the piston's speed" is a machining rule in micrometres: by default a
turning point of the piston counts as a reversal when it moves back by more than 1 µm
(:data:`REVERSAL_TOL`, the positioning class of a machine-tool feed drive).  The paper's
plots resolve about 0.1 % of the travel; that relative form is :class:`Relative`.

This module is plain Python (no numba, no numpy): the configuration and the command line
read it without loading the kernels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ehsd.errors import ParameterError

__all__ = [
    "MIN_RTOL",
    "REVERSAL_TOL",
    "STEP_RANGE",
    "Relative",
    "ReversalTol",
    "check_reversal_tol",
    "tolerance_setting",
    "tolerance_text",
]

#: The default hysteresis of the reversal count [m]: 1 µm, the positioning class of a
#: machine-tool feed drive.
REVERSAL_TOL = 1e-6

#: Sizes of the step ΔU [V] the figures are computed for: the linear model is
#: homogeneous, and within these its state and its figures stay far inside float64
#: (a step of 1e308 V overflowed the input vector).
STEP_RANGE = (1e-9, 1e9)

#: Smallest hysteresis of the count relative to |y_ss|: ten times the resolution of the
#: figures (the exact solution is followed until no wiggle above 1e-10·|y_ss| can follow).
MIN_RTOL = 1e-9


@dataclass(frozen=True)
class Relative:
    """A tolerance as a fraction of the step's travel |y_ss| (``Relative(0.001)``: 0.1 %).

    Examples
    --------
    >>> Relative(0.001).of(0.25)
    0.00025
    """

    fraction: float

    def of(self, travel: float) -> float:
        """The tolerance as a length [m] for the travel ``travel`` [m]."""
        return self.fraction * abs(travel)

    def __str__(self) -> str:
        return f"{100 * self.fraction:g} % of |y_ss|"


#: The hysteresis of the reversal count: a length [m], or a fraction of |y_ss|.
ReversalTol = float | Relative


def check_reversal_tol(value: object) -> tuple[float, float]:
    """(length [m], fraction): the kernel's two forms of the tolerance (one is 0).

    Raises
    ------
    ParameterError
        Keyed ``reversal_tol``, for a length outside [1 nm, 1 m) or a fraction outside
        [1e-9, 1).

    Examples
    --------
    >>> check_reversal_tol(1e-6), check_reversal_tol(Relative(0.001))
    ((1e-06, 0.0), (0.0, 0.001))
    """
    if isinstance(value, Relative):
        f = value.fraction
        if isinstance(f, (int, float)) and not isinstance(f, bool) and math.isfinite(f):
            if MIN_RTOL <= f < 1.0:
                return 0.0, float(f)
        raise ParameterError(
            "reversal_tol", f"{value}", f"a fraction of |y_ss| in [{MIN_RTOL:g}, 1)"
        )
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        v = float(value)
        if math.isfinite(v) and 1e-9 <= v < 1.0:
            return v, 0.0
    raise ParameterError("reversal_tol", value, "a length in [1 nm, 1 m), e.g. 1e-6 (1 µm)")


def tolerance_setting(value: ReversalTol) -> str:
    """The tolerance as a setting a config file reads back (the form of JSON summaries).

    Examples
    --------
    >>> tolerance_setting(1e-6), tolerance_setting(Relative(0.001))
    ('1e-06 m', '0.1 %')
    """
    if isinstance(value, Relative):
        return f"{100 * value.fraction:.12g} %"
    return f"{value:.12g} m"


def tolerance_text(value: ReversalTol) -> str:
    """The tolerance as written in reports.

    Examples
    --------
    >>> tolerance_text(1e-6), tolerance_text(2.5e-4), tolerance_text(Relative(0.001))
    ('1 µm', '250 µm', '0.1 % of |y_ss|')
    """
    if isinstance(value, Relative):
        return str(value)
    from ehsd.compute.metrics import METRIC  # plain Python too

    limit = METRIC["max_back_travel"].limit
    assert limit is not None
    return limit.text(value)
