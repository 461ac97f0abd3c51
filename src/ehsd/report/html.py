"""The HTML of the reports, rendered from templates (``templates/``, jinja2).

Python builds what a page shows — the numbers already written as text
(:mod:`ehsd.report.text`), the tables as :class:`Table`, the sentences
(:mod:`ehsd.report.conclusions`) — and the templates lay it out.  Text is escaped by
the template engine; a cell that is HTML already (a symbol with a subscript) comes as
:class:`markupsafe.Markup`.  Every page is self-contained: CSS inline, figures as PNG data
URIs, no script, nothing fetched from a network.
"""

from __future__ import annotations

import base64
import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from markupsafe import Markup

__all__ = ["Markup", "Table", "code", "data_uri", "render"]


@dataclass(frozen=True)
class Table:
    """A table for a page: a header, rows of cells, which columns are numbers.

    Attributes
    ----------
    header
        Column headings (text or :class:`Markup`).
    rows
        The cells, row by row (text or :class:`Markup`).
    numeric
        Per column: right-aligned, tabular digits.
    classes
        Per row: a CSS class (``"unstable"``) or ``""``.
    groups
        A heading row above the header: ``(text, columns)`` per group of columns, from
        the left (none if empty).
    """

    header: Sequence[Any]
    rows: Sequence[Sequence[Any]]
    numeric: Sequence[bool] = ()
    classes: Sequence[str] = field(default_factory=tuple)
    groups: Sequence[tuple[Any, int]] = ()

    def is_numeric(self, column: int) -> bool:
        """Whether column ``column`` holds numbers."""
        return column < len(self.numeric) and bool(self.numeric[column])

    def row_class(self, row: int) -> str:
        """The CSS class of row ``row`` (``""`` if none)."""
        return self.classes[row] if row < len(self.classes) else ""


def code(name: str) -> Markup:
    """An identifier as ``<code>`` (escaped)."""
    return Markup("<code>{}</code>").format(name)


def data_uri(png: bytes) -> str:
    """A PNG as a ``data:`` URI, for an ``<img src>`` that fetches nothing."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


@functools.cache
def _environment() -> Any:
    from jinja2 import Environment, PackageLoader, StrictUndefined, select_autoescape

    return Environment(
        loader=PackageLoader("ehsd.report", "templates"),
        autoescape=select_autoescape(["html.j2"]),
        undefined=StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )


def render(template: str, **context: Any) -> str:
    """The page of ``template`` (a file of ``templates/``) with ``context``.

    Examples
    --------
    >>> page = render("choice.html.j2", title="t", recommendation="r", facts="f",
    ...               ranking=Table(["a"], [["1"]]), costs=Table(["b"], [["2"]]),
    ...               cost_facts="c", figure=data_uri(b""), seconds="1")
    >>> page.startswith("<!DOCTYPE html>"), "<script" in page
    (True, False)
    """
    out: str = _environment().get_template(template).render(**context)
    return out
