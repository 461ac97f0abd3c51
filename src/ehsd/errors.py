"""The one exception hierarchy of ehsd.

Every error ehsd raises on purpose derives from :class:`EhsdError`; each subclass also
inherits the built-in exception it refines, so ``except ValueError`` keeps working for
callers that do not know ehsd.  Messages name what was wrong, the value, and what is
expected, in one line.
"""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "EhsdError",
    "OutputError",
    "ParameterError",
    "UnitError",
]


class EhsdError(Exception):
    """Base class of every error raised by ehsd."""


class ParameterError(EhsdError, ValueError):
    """A physical or numerical parameter has an invalid value.

    Parameters
    ----------
    key
        Name of the parameter, as the user wrote it (``"T_cw"``, ``"link.k"``).
    value
        The offending value.
    expected
        What a valid value looks like (``"a finite number > 0"``).
    """

    def __init__(self, key: str, value: object, expected: str) -> None:
        self.key = key
        self.value = value
        self.expected = expected
        super().__init__(f"{key} = {_show(value)}: expected {expected}")


class UnitError(ParameterError):
    """A quantity was given with a unit of the wrong dimension, or an unknown unit.

    Parameters
    ----------
    key, value, expected
        As for :class:`ParameterError`.
    """


class ConfigError(EhsdError, ValueError):
    """A configuration file or command-line option cannot be used as given."""


class OutputError(EhsdError, OSError):
    """A result cannot be written where it was asked to go (missing directory, bad type)."""


def _show(value: object) -> str:
    if isinstance(value, str):
        return repr(value)
    return str(value)
