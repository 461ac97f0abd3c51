r"""The complex quality criterion: one number that weighs the figures of a transient.

The paper ends with "select the optimal values by a complex quality criterion"; this is
that criterion, as a weighted sum of dimensionless terms:

.. math::

    J = w_t \frac{t_s}{t_{s,0}} + w_o \frac{\sigma}{1\,\%} + w_r\, n_{rev}
        + w_i \frac{\mathrm{ITAE}}{\mathrm{ITAE}_0}
        + w_\varphi \frac{\max(0,\ \varphi_{min} - \varphi_m)}{1°}

with :math:`t_s` the settling time, :math:`\sigma` the overshoot [%], :math:`n_{rev}` the
velocity reversals, ITAE the integral of time-weighted absolute error and
:math:`\varphi_m` the phase margin [deg].  Times and ITAE are measured against the
uncorrected drive (:math:`t_{s,0}`, :math:`\mathrm{ITAE}_0`), so every weight is
dimensionless and a weight of 1 on settling time means "the uncorrected drive's settling
time costs 1".  When the uncorrected drive is unstable or does not settle, the references
are those of a first-order loop with the drive's open-loop gain D:
:math:`t_{s,0} = 4/D` and :math:`\mathrm{ITAE}_0 = |\Delta y|/D^2`.

The hard constraints of :class:`ehsd.Constraints` still apply; the criterion ranks the
designs that meet them.  With the machining defaults (no overshoot, no reversal) its
overshoot and reversal terms are zero: they matter once the constraints are relaxed.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ehsd.compute.quality import StepQuality
from ehsd.errors import ParameterError
from ehsd.model.records import FloatArray

__all__ = ["Criterion"]


@dataclass(frozen=True)
class Criterion:
    """Weights of the complex quality criterion (see the module documentation).

    Parameters
    ----------
    settling_time
        Weight :math:`w_t` of the settling time relative to the uncorrected drive's [-].
    overshoot
        Weight :math:`w_o` per percent of overshoot [1/%].
    reversals
        Weight :math:`w_r` per velocity reversal [-].
    itae
        Weight :math:`w_i` of the ITAE relative to the uncorrected drive's [-].
    phase_margin
        Weight :math:`w_\\varphi` per degree of phase margin below ``min_phase_margin``
        [1/deg].
    min_phase_margin
        :math:`\\varphi_{min}`, the phase margin below which the penalty starts [deg].

    Examples
    --------
    >>> Criterion().formula()
    'J = 1·ts/ts0 + 0.1·overshoot/% + 0.1·reversals + 1·ITAE/ITAE0 + 0.02·max(0, 45° − PM)/°'
    """

    settling_time: float = 1.0
    overshoot: float = 0.1
    reversals: float = 0.1
    itae: float = 1.0
    phase_margin: float = 0.02
    min_phase_margin: float = 45.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"criterion.{name}", value, "a number")
            if not (math.isfinite(value) and value >= 0):
                raise ParameterError(f"criterion.{name}", value, "a finite number >= 0")
        if self.min_phase_margin >= 180:
            raise ParameterError(
                "criterion.min_phase_margin", self.min_phase_margin, "degrees in [0, 180)"
            )
        if not any(v > 0 for k, v in asdict(self).items() if k != "min_phase_margin"):
            raise ParameterError("criterion", asdict(self), "at least one weight > 0")

    @property
    def needs_margins(self) -> bool:
        """The phase-margin term is weighed (the margins must be computed)."""
        return self.phase_margin > 0

    def evaluate(
        self,
        q: StepQuality,
        phase_margin_deg: FloatArray | float,
        ts_ref: float,
        itae_ref: float,
    ) -> FloatArray:
        """J of every design of the batch (``nan`` where a figure is undefined).

        Parameters
        ----------
        q
            Step figures.
        phase_margin_deg
            Phase margins [deg] (ignored when ``phase_margin`` is 0).
        ts_ref, itae_ref
            The references :math:`t_{s,0}` [s] and :math:`\\mathrm{ITAE}_0` [m·s²].
        """
        j = self.settling_time * np.asarray(q.settling_time, dtype=float) / ts_ref
        if self.overshoot:
            j = j + self.overshoot * np.asarray(q.overshoot_percent, dtype=float)
        if self.reversals:
            j = j + self.reversals * np.asarray(q.velocity_reversals, dtype=float)
        if self.itae:
            j = j + self.itae * np.asarray(q.itae, dtype=float) / itae_ref
        if self.phase_margin:
            pm = np.asarray(phase_margin_deg, dtype=float)
            with np.errstate(invalid="ignore"):
                short = np.maximum(0.0, self.min_phase_margin - pm)
            j = j + self.phase_margin * short
        out: FloatArray = np.asarray(j, dtype=float)
        return out

    def formula(self) -> str:
        """The criterion with its weights, as one line of text."""

        def w(x: float) -> str:
            return f"{x:g}"

        return (
            f"J = {w(self.settling_time)}·ts/ts0 + {w(self.overshoot)}·overshoot/% + "
            f"{w(self.reversals)}·reversals + {w(self.itae)}·ITAE/ITAE0 + "
            f"{w(self.phase_margin)}·max(0, {w(self.min_phase_margin)}° − PM)/°"
        )

    def to_dict(self) -> dict[str, Any]:
        """The weights as plain numbers."""
        return {k: float(v) for k, v in asdict(self).items()}


def references(baseline: StepQuality, d_ehsd: float, step_response: float) -> tuple[float, float]:
    """The criterion's references (t_s0 [s], ITAE_0 [m·s²]) from the uncorrected drive,
    or from a first-order loop of gain ``d_ehsd`` [1/s] when it does not settle."""
    ts = float(baseline.settling_time)
    itae = float(baseline.itae)
    if bool(baseline.stable) and math.isfinite(ts) and ts > 0 and math.isfinite(itae) and itae > 0:
        return ts, itae
    return 4.0 / d_ehsd, abs(step_response) / d_ehsd**2
