"""The limits a new user should see beside the figures: the largest stable gain next to
the rule of thumb (``derive``, ``simulate``, ``tune``), and what the linear model asks of
the valve against what a real valve gives (``tune``'s costs, ``simulate``'s travel)."""

from __future__ import annotations

from typing import Any

import ehsd
from ehsd.report.text import gain_limit_text

__all__ = ["gain_limit_line", "gain_limit_record"]


def gain_limit_line(drive: ehsd.DriveParameters, link: ehsd.Link) -> str:
    """The largest stable gain of ``link`` on ``drive`` beside the rule of thumb, one line
    (:func:`ehsd.compute.stability.gain_limit`)."""
    from ehsd.compute.stability import gain_limit  # the kernels: only when it is used

    return gain_limit_text(gain_limit(drive, link))


def gain_limit_record(drive: ehsd.DriveParameters, link: ehsd.Link) -> dict[str, Any]:
    """The same for JSON: ``largest_stable_k``, ``rule_of_thumb_k``, ``rule_of_thumb``
    (:meth:`ehsd.compute.stability.GainLimit.record`)."""
    from ehsd.compute.stability import gain_limit

    return gain_limit(drive, link).record()
