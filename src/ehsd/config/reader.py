"""Reading a configuration document: error lines that name the source, and spelling hints.

:class:`Reader` turns a value of a parsed document into SI or into one
:class:`~ehsd.errors.ConfigError` line prefixed by the document's source; the section
readers (:mod:`ehsd.config.document`, :mod:`ehsd.config.physical`,
:mod:`ehsd.config.sections`) share it.  :func:`did_you_mean` names the likely intended
spelling of an unknown key or value.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Mapping
from typing import Any

from ehsd.config.units import bare_number_hint, to_si
from ehsd.errors import ConfigError, ParameterError, UnitError
from ehsd.model.records import Parameter

__all__ = ["Reader", "did_you_mean", "out_of_range_hint"]


def out_of_range_hint(
    exc: ParameterError, written: object, specs: Mapping[str, Parameter] | None
) -> str:
    """The hint :func:`~ehsd.config.units.bare_number_hint` for ``exc``, the error of the
    parameter of ``specs`` its key names (``"link.T"``: ``T``), written as ``written``."""
    spec = None if specs is None else specs.get(exc.key.split(".")[-1])
    if spec is None:
        return ""
    return bare_number_hint(written, spec.unit, spec.low, spec.high)


def _typo_distance(a: str, b: str) -> int:
    """Edits (insert, delete, substitute, swap neighbours) that turn ``a`` into ``b``."""
    prev2: list[int] = []
    prev = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        row = [i]
        for j, cb in enumerate(b, 1):
            cost = min(prev[j] + 1, row[j - 1] + 1, prev[j - 1] + (ca != cb))
            if i > 1 and j > 1 and ca == b[j - 2] and a[i - 2] == cb:
                cost = min(cost, prev2[j - 2] + 1)
            row.append(cost)
        prev2, prev = prev, row
    return prev[-1]


def _suggest(word: str, choices: Iterable[str]) -> list[str]:
    """The likely intended spellings of ``word`` among ``choices`` (case-insensitive).

    A choice spelled the same but for case; else the one or two choices that have
    ``word`` as a part (``"pd"`` -> ``ideal-pd``, ``real-pd``); else the one closest by
    typing edits (ties: same length first) among difflib's close matches.
    """
    by_lower = {c.lower(): c for c in choices}
    low = word.lower()
    if low in by_lower:
        return [by_lower[low]]
    parts = [c for c in by_lower if low in re.split(r"[-_.\s]", c)]
    if 0 < len(parts) <= 2:
        return [by_lower[c] for c in parts]
    close = difflib.get_close_matches(low, list(by_lower), n=3, cutoff=0.6)
    if close:
        best = min(close, key=lambda c: (_typo_distance(low, c), abs(len(c) - len(low))))
        return [by_lower[best]]
    return []


def did_you_mean(word: str, choices: Iterable[str], *, fallback: bool = True) -> str:
    """``"; did you mean 'x'?"``, else ``"; expected one of a, b"`` (or ``""``)."""
    options = list(choices)
    found = _suggest(word, options)
    if found:
        return "; did you mean " + " or ".join(f"'{c}'" for c in found) + "?"
    return "; expected one of " + ", ".join(options) if fallback else ""


class Reader:
    """Reads one document, raising ConfigError lines prefixed by its source."""

    def __init__(self, source: str) -> None:
        self.source = source

    def error(self, message: str) -> ConfigError:
        return ConfigError(f"{self.source}: {message}")

    def invalid(self, key: str, value: object, expected: str) -> ConfigError:
        return self.error(str(ParameterError(key, value, expected)))

    def quantity(self, key: str, value: object, unit: str) -> float:
        try:
            return to_si(key, value, unit)
        except UnitError as exc:
            raise self.error(str(exc)) from None

    def rethrow(
        self,
        exc: ParameterError,
        where: Mapping[str, tuple[str, object]],
        prefix: str = "",
        specs: Mapping[str, Parameter] | None = None,
    ) -> ConfigError:
        """``exc`` from a record, re-keyed to the dotted key and the value as written (a
        bare number out of the range of its parameter in ``specs``: with the hint that it
        is SI, :func:`ehsd.config.units.bare_number_hint`)."""
        key, value = where.get(exc.key, (prefix + exc.key, exc.value))
        return self.invalid(key, value, exc.expected + out_of_range_hint(exc, value, specs))

    def section(self, data: Mapping[str, Any], name: str) -> dict[str, Any] | None:
        value = data.get(name)
        if value is None:
            return None
        if not isinstance(value, Mapping):
            raise self.invalid(name, value, f"a table [{name}]")
        return dict(value)

    def check_keys(
        self, table: Mapping[str, Any], section: str, allowed: Iterable[str], what: str = ""
    ) -> None:
        options = list(allowed)
        for key in table:
            if key not in options:
                hint = did_you_mean(str(key), options)
                raise self.error(f"{section}.{key}: unknown key{what}{hint}")
