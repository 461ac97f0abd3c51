"""The layout shows the architecture, and the layers keep their order.

The core — ``ehsd.model`` (the drive and its links) → ``ehsd.compute`` (simulation,
figures, stability, frequency) → ``ehsd.design`` (studies, tuning, choice) — does no file
I/O, prints nothing and never imports an outer layer (``ehsd.config``, ``ehsd.report``,
``ehsd.cli``) or an outer layer's library (matplotlib, jinja2, typer, rich, pint); each core
package imports only the ones before it.  The outer layers import the core; the
configuration and the report do not import each other, and only the command line imports
them both.

Every ``import`` statement of every module is read from its source (those inside
functions too), so a lazy import that breaks the order is caught as well.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import ehsd

SRC = Path(ehsd.__file__).resolve().parent

#: What each package may import from ehsd (itself always).
ALLOWED: dict[str, set[str]] = {
    "errors": set(),
    "model": {"errors"},
    "compute": {"errors", "model"},
    "design": {"errors", "model", "compute"},
    "config": {"errors", "model", "compute", "design"},
    "report": {"errors", "model", "compute", "design"},
    "serve": {"errors", "model", "compute", "design", "config", "report"},
    "cli": {"errors", "model", "compute", "design", "config", "report", "serve", "__init__"},
}

#: Libraries of the outer layers, which the core never imports.
OUTER_LIBRARIES = {"matplotlib", "jinja2", "markupsafe", "typer", "click", "rich", "pint", "PIL"}

CORE = ("errors", "model", "compute", "design")


def _modules() -> list[tuple[str, Path]]:
    out = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC)
        layer = rel.parts[0].removesuffix(".py")
        if layer in ("__init__", "__main__"):
            continue
        out.append((layer, path))
    return out


def _package(path: Path) -> str:
    return ".".join(("ehsd", *path.relative_to(SRC).with_suffix("").parts[:-1]))


def _imports(path: Path, package: str) -> list[tuple[int, str]]:
    """Every module named by an import statement, absolute (relative ones resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            if module == "ehsd":
                out += [(node.lineno, f"ehsd.{alias.name}") for alias in node.names]
            else:
                out.append((node.lineno, module))
    return out


def _layer_of(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "ehsd":
        return None
    return parts[1] if len(parts) > 1 else "__init__"


MODULES = _modules()


def test_every_module_belongs_to_a_layer() -> None:
    layers = {layer for layer, _ in MODULES}
    assert layers == set(ALLOWED), sorted(layers)


@pytest.mark.parametrize(
    ("layer", "path"), MODULES, ids=[str(p.relative_to(SRC)) for _, p in MODULES]
)
def test_imports_keep_the_order_of_the_layers(layer: str, path: Path) -> None:
    bad = _violations(layer, path, _package(path))
    assert not bad, f"{path.relative_to(SRC)} ({layer}) imports " + "; ".join(bad)


def _violations(layer: str, path: Path, package: str) -> list[str]:
    bad = []
    for line, module in _imports(path, package):
        if module == "ehsd.__version__":
            continue  # the package's version, which every layer may show
        target = _layer_of(module)
        if target is not None and target != layer and target not in ALLOWED[layer]:
            bad.append(f"line {line}: {module}")
        if layer in CORE and module.split(".")[0] in OUTER_LIBRARIES:
            bad.append(f"line {line}: {module} (a library of the outer layers)")
    return bad


@pytest.mark.parametrize(
    ("layer", "path"),
    [(lay, p) for lay, p in MODULES if lay in CORE],
    ids=[str(p.relative_to(SRC)) for lay, p in MODULES if lay in CORE],
)
def test_the_core_does_no_io_and_prints_nothing(layer: str, path: Path) -> None:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    calls = [
        f"line {node.lineno}: {node.func.id}()"
        for node in ast.walk(tree)
        if isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id in ("print", "open", "input")
    ]
    assert not calls, f"{path.relative_to(SRC)}: " + "; ".join(calls)


def test_the_checker_sees_a_broken_layer(tmp_path: Path) -> None:
    """The check fails on a core module that breaks the order: lazily, relatively, or by
    a library of the outer layers."""
    module = tmp_path / "bad.py"
    module.write_text(
        "import numpy\n"
        "from ehsd.model import links\n"
        "def f():\n"
        "    from ehsd.report import plots\n"
        "    from ..design import tuning\n"
        "    import matplotlib.pyplot\n",
        encoding="utf-8",
    )
    bad = _violations("compute", module, "ehsd.compute")
    assert bad == [
        "line 4: ehsd.report",
        "line 5: ehsd.design",
        "line 6: matplotlib.pyplot (a library of the outer layers)",
    ]


def test_the_public_face_loads_no_outer_library() -> None:
    """``import ehsd`` (the API, the config reader included) loads no plotting, templating
    or terminal library: they load when a figure, a page or a table is made."""
    code = (
        "import sys, ehsd\n"
        f"loaded = sorted(m for m in {sorted(OUTER_LIBRARIES - {'pint'})!r} if m in sys.modules)\n"
        "print(','.join(loaded))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == ""
