"""ehsd: model, simulate, analyse and tune an electrohydraulic servo drive (EHSD) with
throttle regulation, and choose its correcting link.

The public API, in the order of the engineering: drive parameters and presets, correcting
links, the structural scheme and its transfer function, exact simulation, transient
quality, parameter studies, and the configuration boundary.

Every name is loaded on first use (:pep:`562`): ``import ehsd`` alone imports none of
numba, scipy, sympy, pint or matplotlib, so that the command line starts at once;
``ehsd.step_quality`` then imports what a simulation needs, and ``ehsd.tune`` what a
tuning needs.

Examples
--------
>>> import ehsd
>>> q = ehsd.step_quality(ehsd.preset("paper"), ehsd.RealPD(k=6, T=0.04))
>>> str(q.character), round(float(q.steady_state), 6)
('oscillatory', 0.25)
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names for type checkers; at run time :func:`__getattr__` loads them
    from ehsd.compute.costs import Costs, correction_costs, high_frequency_gain, static_stiffness
    from ehsd.compute.frequency import (
        Margins,
        bandwidth,
        bode_data,
        closed_loop_response,
        margins,
        open_loop_response,
    )
    from ehsd.compute.metrics import METRIC, OBJECTIVES, Limit, Metric
    from ehsd.compute.quality import (
        CHARACTERS,
        METRIC_UNITS,
        METRICS,
        StepQuality,
        following_error,
        step_quality,
    )
    from ehsd.compute.reversal import REVERSAL_TOL, Relative
    from ehsd.compute.sampled import (
        DiscreteLink,
        SampledLoop,
        SampledResponse,
        discretise,
        sampled_loop,
        sampled_step_quality,
        sampled_step_response,
    )
    from ehsd.compute.simulation import Response, forced_response, ramp_response, step_response
    from ehsd.compute.stability import StabilityLimit, stability_limit
    from ehsd.config.document import Config, config_from_dict, load_config, override
    from ehsd.config.sections import criterion, study_settings, tolerances, tune_settings
    from ehsd.config.units import to_si
    from ehsd.design.choice import KINDS, Candidate, Choice, choose
    from ehsd.design.constraints import Constraints
    from ehsd.design.criterion import Criterion
    from ehsd.design.pareto import PARETO_LEVELS, ParetoFront, pareto
    from ehsd.design.robust import PERCENTILES, RobustCheck, Tolerances, check_robust, sample_drives
    from ehsd.design.sampling import SamplingStudy, sampling_study
    from ehsd.design.study import StudyResult, StudySettings, run_study
    from ehsd.design.sweep import SweepResult, sweep
    from ehsd.design.tuning import TuneResult, default_bounds, tune
    from ehsd.errors import ConfigError, EhsdError, OutputError, ParameterError, UnitError
    from ehsd.identification.api import Identification, identify
    from ehsd.model.links import (
        LINK_TYPES,
        PID,
        AccelerationFeedback,
        AccelerationFeedbackCurrent,
        BypassLeakage,
        DynamicLeakage,
        ElasticSupport,
        IdealPD,
        Lag,
        LeadLag,
        Link,
        NoLink,
        PressureFeedback,
        RealPD,
        SpoolDamper,
        VelocityFeedback,
        make_link,
    )
    from ehsd.model.parameters import DRIVE_UNITS, PRESETS, DriveParameters, preset
    from ehsd.model.scheme import StateSpace, closed_loop
    from ehsd.model.symbolic import symbolic_transfer_function
    from ehsd.model.transfer import (
        PoleTable,
        TransferFunction,
        poles,
        to_control,
        transfer_function,
    )

__all__ = [
    "CHARACTERS",
    "DRIVE_UNITS",
    "KINDS",
    "LINK_TYPES",
    "METRIC",
    "METRICS",
    "METRIC_UNITS",
    "OBJECTIVES",
    "PARETO_LEVELS",
    "PERCENTILES",
    "PID",
    "PRESETS",
    "REVERSAL_TOL",
    "AccelerationFeedback",
    "AccelerationFeedbackCurrent",
    "BypassLeakage",
    "Candidate",
    "Choice",
    "Config",
    "ConfigError",
    "Constraints",
    "Costs",
    "Criterion",
    "DiscreteLink",
    "DriveParameters",
    "DynamicLeakage",
    "EhsdError",
    "ElasticSupport",
    "IdealPD",
    "Identification",
    "Lag",
    "LeadLag",
    "Limit",
    "Link",
    "Margins",
    "Metric",
    "NoLink",
    "OutputError",
    "ParameterError",
    "ParetoFront",
    "PoleTable",
    "PressureFeedback",
    "RealPD",
    "Relative",
    "Response",
    "RobustCheck",
    "SampledLoop",
    "SampledResponse",
    "SamplingStudy",
    "SpoolDamper",
    "StabilityLimit",
    "StateSpace",
    "StepQuality",
    "StudyResult",
    "StudySettings",
    "SweepResult",
    "Tolerances",
    "TransferFunction",
    "TuneResult",
    "UnitError",
    "VelocityFeedback",
    "bandwidth",
    "bode_data",
    "check_robust",
    "choose",
    "closed_loop",
    "closed_loop_response",
    "config_from_dict",
    "correction_costs",
    "criterion",
    "default_bounds",
    "discretise",
    "following_error",
    "forced_response",
    "high_frequency_gain",
    "identify",
    "load_config",
    "make_link",
    "margins",
    "open_loop_response",
    "override",
    "pareto",
    "poles",
    "preset",
    "ramp_response",
    "run_study",
    "sample_drives",
    "sampled_loop",
    "sampled_step_quality",
    "sampled_step_response",
    "sampling_study",
    "stability_limit",
    "static_stiffness",
    "step_quality",
    "step_response",
    "study_settings",
    "sweep",
    "symbolic_transfer_function",
    "to_control",
    "to_si",
    "tolerances",
    "transfer_function",
    "tune",
    "tune_settings",
]

__version__ = "0.1.0"

#: Where each public name is defined: module → names, in the order of the engineering.
_EXPORTS: dict[str, tuple[str, ...]] = {
    "ehsd.compute.costs": ("Costs", "correction_costs", "static_stiffness", "high_frequency_gain"),
    "ehsd.compute.frequency": (
        "Margins",
        "bandwidth",
        "bode_data",
        "closed_loop_response",
        "margins",
        "open_loop_response",
    ),
    "ehsd.compute.metrics": ("METRIC", "OBJECTIVES", "Limit", "Metric"),
    "ehsd.compute.quality": (
        "CHARACTERS",
        "METRIC_UNITS",
        "METRICS",
        "StepQuality",
        "following_error",
        "step_quality",
    ),
    "ehsd.compute.reversal": ("REVERSAL_TOL", "Relative"),
    "ehsd.compute.sampled": (
        "DiscreteLink",
        "SampledLoop",
        "SampledResponse",
        "discretise",
        "sampled_loop",
        "sampled_step_quality",
        "sampled_step_response",
    ),
    "ehsd.compute.simulation": ("Response", "forced_response", "ramp_response", "step_response"),
    "ehsd.compute.stability": ("StabilityLimit", "stability_limit"),
    "ehsd.config.document": ("Config", "config_from_dict", "load_config", "override"),
    "ehsd.config.sections": ("criterion", "study_settings", "tolerances", "tune_settings"),
    "ehsd.config.units": ("to_si",),
    "ehsd.design.choice": ("KINDS", "Candidate", "Choice", "choose"),
    "ehsd.design.constraints": ("Constraints",),
    "ehsd.design.criterion": ("Criterion",),
    "ehsd.design.pareto": ("PARETO_LEVELS", "ParetoFront", "pareto"),
    "ehsd.design.robust": (
        "PERCENTILES",
        "RobustCheck",
        "Tolerances",
        "check_robust",
        "sample_drives",
    ),
    "ehsd.design.sampling": ("SamplingStudy", "sampling_study"),
    "ehsd.design.study": ("StudyResult", "StudySettings", "run_study"),
    "ehsd.design.sweep": ("SweepResult", "sweep"),
    "ehsd.design.tuning": ("TuneResult", "default_bounds", "tune"),
    "ehsd.errors": ("ConfigError", "EhsdError", "OutputError", "ParameterError", "UnitError"),
    "ehsd.identification.api": ("Identification", "identify"),
    "ehsd.model.links": (
        "LINK_TYPES",
        "PID",
        "AccelerationFeedback",
        "AccelerationFeedbackCurrent",
        "BypassLeakage",
        "DynamicLeakage",
        "ElasticSupport",
        "IdealPD",
        "Lag",
        "LeadLag",
        "Link",
        "NoLink",
        "PressureFeedback",
        "RealPD",
        "SpoolDamper",
        "VelocityFeedback",
        "make_link",
    ),
    "ehsd.model.parameters": ("DRIVE_UNITS", "PRESETS", "DriveParameters", "preset"),
    "ehsd.model.scheme": ("StateSpace", "closed_loop"),
    "ehsd.model.transfer": (
        "PoleTable",
        "TransferFunction",
        "poles",
        "to_control",
        "transfer_function",
    ),
    "ehsd.model.symbolic": ("symbolic_transfer_function",),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}


def __getattr__(name: str) -> object:
    """Load the public name ``name`` from its module on first use (:pep:`562`).

    The value is kept in the package's namespace, so this runs once per name.
    """
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'ehsd' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
