"""The layout of a design's output in the kernels of the step figures: the slots of the
float row ``out_f`` and of the integer row ``out_i`` (:func:`~.step.step_metrics`, and
the sampled-data kernel's ``sampled_metrics``)."""

from __future__ import annotations

__all__ = [
    "F_BACK",
    "F_ISE",
    "F_ITAE",
    "F_MAX",
    "F_MAX_T",
    "F_MIN",
    "F_REVERSE",
    "F_RHO",
    "F_RISE",
    "F_SETTLING",
    "F_SIGMA",
    "F_T10",
    "F_T90",
    "F_T_END",
    "F_YSS",
    "I_EXTREMA",
    "I_INTERVALS",
    "I_REVERSALS",
    "I_SETTLED",
    "I_STABLE",
    "N_FLOAT",
    "N_INT",
]

#: Slots of the per-design float output ``out_f`` of :func:`step_metrics`: y_ss, rise
#: time, t10, t90, settling time, max(y/y_ss), its time, min(y/y_ss), ITAE, ISE, the
#: simulated span, the decay rate σ* and the spectral bound ρ, the largest back travel
#: (÷ |y_ss|) and the largest speed against the step (÷ |y_ss|, 1/s).
(
    F_YSS,
    F_RISE,
    F_T10,
    F_T90,
    F_SETTLING,
    F_MAX,
    F_MAX_T,
    F_MIN,
    F_ITAE,
    F_ISE,
    F_T_END,
    F_SIGMA,
    F_RHO,
    F_BACK,
    F_REVERSE,
) = range(15)
#: Number of float slots.
N_FLOAT = 15
#: Slots of the per-design integer output ``out_i``: stable, velocity reversals, settled,
#: sample intervals run, extrema found.
I_STABLE, I_REVERSALS, I_SETTLED, I_INTERVALS, I_EXTREMA = range(5)
#: Number of integer slots.
N_INT = 5
