"""Every public callable documents each of its parameters (a habit from python-control's
``test_docstrings``), and every module of the public face declares ``__all__``."""

from __future__ import annotations

import inspect
import re

import pytest

import ehsd


def _has_signature(obj: object) -> bool:
    try:
        inspect.signature(obj)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return False  # exceptions with the built-in constructor: nothing to document
    return True


PUBLIC = [
    getattr(ehsd, name)
    for name in ehsd.__all__
    if callable(getattr(ehsd, name)) and _has_signature(getattr(ehsd, name))
]


def _documented(obj: object) -> str:
    doc = inspect.getdoc(obj) or ""
    if inspect.isclass(obj):
        doc += "\n" + (inspect.getdoc(obj.__init__) or "")  # type: ignore[misc]
    return doc


@pytest.mark.parametrize("obj", PUBLIC, ids=lambda o: getattr(o, "__name__", str(o)))
def test_every_parameter_is_documented(obj: object) -> None:
    sig = inspect.signature(obj)  # type: ignore[arg-type]
    doc = _documented(obj)
    assert doc, f"{obj} has no docstring"
    missing = [
        name
        for name, p in sig.parameters.items()
        if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
        and name not in {"self", "cls", "_character"}
        and not re.search(rf"(^|[\s,`*]){re.escape(name)}([\s,:`]|$)", doc, re.M)
    ]
    assert not missing, f"{getattr(obj, '__name__', obj)}: undocumented parameters {missing}"


def test_the_public_face_is_explicit_both_ways() -> None:
    """``ehsd.__all__`` names exactly what the package offers: no name twice, each one
    defined, and every public name of the package in it (a submodule is no API)."""
    import types

    assert len(set(ehsd.__all__)) == len(ehsd.__all__)
    for name in ehsd.__all__:
        value = getattr(ehsd, name)  # raises AttributeError for a name that is not there
        assert not isinstance(value, types.ModuleType), name
    offered = {
        name
        for name, value in vars(ehsd).items()
        if not name.startswith("_")
        and not isinstance(value, types.ModuleType)
        and name not in ("annotations", "TYPE_CHECKING")
    }
    # the symbolic module loads on first use (sympy is slow to import)
    assert offered | {"symbolic_transfer_function"} == set(ehsd.__all__)


def test_every_module_declares_all() -> None:
    import importlib
    import pkgutil

    for info in pkgutil.walk_packages(ehsd.__path__, prefix="ehsd."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        assert hasattr(module, "__all__"), f"{info.name} has no __all__"


def test_readme_table_of_figures_is_generated_from_the_records() -> None:
    """The README's table of figures is the table of figures (``python -m
    ehsd.report.definitions README.md`` writes it), not a second definition."""
    from pathlib import Path

    from ehsd.report.definitions import BEGIN, END, markdown_table

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    block = text[text.index(BEGIN) + len(BEGIN) : text.index(END)]
    assert block == "\n" + markdown_table()
