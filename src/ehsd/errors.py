"""The one exception hierarchy of ehsd.

Every error ehsd raises on purpose derives from :class:`EhsdError`; each subclass also
inherits the built-in exception it refines, so ``except ValueError`` keeps working for
callers that do not know ehsd.  Messages name what was wrong, the value, and what is
expected, in one line; a value is shown cut to about :data:`MAX_SHOWN` characters (a
5 MB number in a file gives a line of normal length).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TypeVar

__all__ = [
    "MAX_SHOWN",
    "ConfigError",
    "EhsdError",
    "OutputError",
    "ParameterError",
    "UnitError",
    "look_up",
    "show",
]

_V = TypeVar("_V")

#: Longest value an error line shows, in characters; longer ones are cut in the middle.
MAX_SHOWN = 60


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
        super().__init__(f"{_cut(key, MAX_SHOWN)} = {show(value)}: expected {expected}")


class UnitError(ParameterError):
    """A quantity was given with a unit of the wrong dimension, or an unknown unit.

    Parameters
    ----------
    key, value, expected
        As for :class:`ParameterError`.
    """


class ConfigError(EhsdError, ValueError):
    """A configuration file or command-line option cannot be used as given.

    A message longer than a few lines' worth (it quotes what the user wrote) is cut to
    :data:`MAX_SHOWN` characters per quoted part; see :func:`show`.
    """

    def __init__(self, message: str) -> None:
        super().__init__(_cut_line(message))


class OutputError(EhsdError, OSError):
    """A result cannot be written where it was asked to go (missing directory, bad type)."""


def look_up(table: Mapping[str, _V], name: str, key: str, *, in_order: bool = False) -> _V:
    """``table[name]``, or a :class:`ParameterError` that names ``key``, ``name`` and the
    names of ``table`` (sorted, or in the table's order with ``in_order``).

    Examples
    --------
    >>> look_up({"paper": 1}, "paper", "preset")
    1
    >>> look_up({"paper": 1, "b": 2}, "papr", "preset")
    Traceback (most recent call last):
    ehsd.errors.ParameterError: preset = 'papr': expected one of b, paper
    """
    try:
        return table[name]
    except KeyError:
        names = table if in_order else sorted(table)
        raise ParameterError(key, name, f"one of {', '.join(names)}") from None


def show(value: object, limit: int = MAX_SHOWN) -> str:
    """``value`` as an error line shows it: strings quoted, at most ``limit`` characters.

    A longer text keeps its start and end around ``…``, and says how long it was.

    Examples
    --------
    >>> show("10 ms"), show(0.5)
    ("'10 ms'", '0.5')
    >>> show("9" * 5_000_000)
    "'999999999999999999999…999999999999999999999' (5000002 characters)"
    """
    return _cut(repr(value) if isinstance(value, str) else str(value), limit)


#: Longest line a ConfigError keeps before it cuts what it quotes.
_MAX_LINE = 500  # room for the list of the kinds of correction


def _cut_line(message: str) -> str:
    """``message`` with every word longer than :data:`MAX_SHOWN` cut like :func:`show`
    (a value quoted from a file or a flag), then the line itself if still too long."""
    if len(message) <= _MAX_LINE:
        return message
    message = " ".join(_cut(word, MAX_SHOWN) for word in message.split(" "))
    return _cut(message, _MAX_LINE)


def _cut(text: str, limit: int) -> str:
    if len(text) <= limit:
        return text
    keep = (limit - 15) // 2
    return f"{text[:keep]}…{text[-keep:]} ({len(text)} characters)"
