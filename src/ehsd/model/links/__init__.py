"""Correcting links: the base class, the registry of kinds, and the built-in kinds.

Importing this package registers every built-in kind, in the order of the paper's
candidates (none, the PD links, the lead-lag link, the PID, the additional feedbacks, the
hydromechanical corrections),
then any further module of the package (a new kind may live in a file of its own).
"""

from __future__ import annotations

import importlib
import pkgutil

from ehsd.model.links.base import (
    LINK_TYPES,
    DriveScale,
    Entry,
    Link,
    link_class,
    make_link,
    unregister,
)
from ehsd.model.links.blocks import FeedbackBlock, LinkRealisation

# isort: off
# the order of these imports is the order of the registry (of tables and of the choice)
from ehsd.model.links.none import NoLink
from ehsd.model.links.pd import IdealPD, RealPD
from ehsd.model.links.lags import Lag, LeadLag
from ehsd.model.links.pid import PID
from ehsd.model.links.feedback import (
    AccelerationFeedback,
    AccelerationFeedbackCurrent,
    VelocityFeedback,
)
from ehsd.model.links.hydraulic import (
    BypassLeakage,
    DynamicLeakage,
    ElasticSupport,
    PressureFeedback,
    SpoolDamper,
)
# isort: on

__all__ = [
    "LINK_TYPES",
    "PID",
    "AccelerationFeedback",
    "AccelerationFeedbackCurrent",
    "BypassLeakage",
    "DriveScale",
    "DynamicLeakage",
    "ElasticSupport",
    "Entry",
    "FeedbackBlock",
    "IdealPD",
    "Lag",
    "LeadLag",
    "Link",
    "LinkRealisation",
    "NoLink",
    "PressureFeedback",
    "RealPD",
    "SpoolDamper",
    "VelocityFeedback",
    "link_class",
    "make_link",
    "unregister",
]

_ORDER = ("none", "pd", "lags", "pid", "feedback", "hydraulic")
for _info in pkgutil.iter_modules(__path__):
    if _info.name not in (*_ORDER, "base", "blocks"):
        importlib.import_module(f"{__name__}.{_info.name}")
