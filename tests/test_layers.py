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
    "identification": {"errors", "model", "compute", "design", "config"},
    "report": {"errors", "model", "compute", "design", "identification"},
    "serve": {"errors", "model", "compute", "design", "config", "report", "identification"},
    "cli": {
        "errors",
        "model",
        "compute",
        "design",
        "config",
        "identification",
        "report",
        "serve",
        "__init__",
    },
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


def _statements(path: Path, package: str) -> list[tuple[int, str, str | None]]:
    """``(line, module, attribute)`` for every import of ``path`` (those inside functions
    and ``TYPE_CHECKING`` blocks too), relative ones resolved against ``package``:
    ``attribute`` is the name of ``from module import attribute``, ``None`` for ``import
    module``."""
    out: list[tuple[int, str, str | None]] = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name, None) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            out += [(node.lineno, module, alias.name) for alias in node.names]
    return out


def _imports(path: Path, package: str) -> list[tuple[int, str]]:
    """Every module named by an import statement, absolute (relative ones resolved)."""
    out: list[tuple[int, str]] = []
    for line, module, attribute in _statements(path, package):
        entry = (line, f"ehsd.{attribute}" if module == "ehsd" and attribute else module)
        if entry not in out[-1:]:
            out.append(entry)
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


# --- no private name across modules, no import cycle at any level --------------------------


def _dotted(path: Path, root: Path, top: str) -> str:
    """The module name of ``path`` (a package is named by its ``__init__.py``)."""
    parts = path.relative_to(root).with_suffix("").parts
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join((top, *parts))


def _imported(path: Path, name: str, is_package: bool) -> list[tuple[int, str, str | None]]:
    """:func:`_statements` of the module ``name`` (a package's own name is its package)."""
    return _statements(path, name if is_package else name.rpartition(".")[0])


def _graph(root: Path, top: str) -> tuple[dict[str, set[str]], list[str]]:
    """The import graph of the package at ``root`` (module → the modules it imports:
    ``from a import b`` points at ``a.b`` when that is a module, else at ``a``) and every
    import of a private name of another module: an attribute ``_x`` of another module, or
    a private module (``a._m``) from outside the package that holds it."""
    paths = {_dotted(p, root, top): p for p in sorted(root.rglob("*.py"))}
    graph: dict[str, set[str]] = {name: set() for name in paths}
    private: list[str] = []
    for name, path in paths.items():
        for line, module, attribute in _imported(path, name, path.name == "__init__.py"):
            if module.split(".")[0] != top:
                continue
            target = f"{module}.{attribute}" if f"{module}.{attribute}" in paths else module
            if target in paths and target != name:
                graph[name].add(target)
            where = f"{path.relative_to(root)}:{line}"
            if attribute and attribute.startswith("_") and not attribute.startswith("__"):
                if target == module:
                    private.append(f"{where} imports {attribute} of {module}")
            parts = target.split(".")
            for i, part in enumerate(parts):
                if part.startswith("_") and not part.startswith("__"):
                    holder = ".".join(parts[:i])
                    if not (name == holder or name.startswith(holder + ".")):
                        private.append(f"{where} imports the private module {target}")
                    break
    return graph, private


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for start in graph:
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, edges = work[-1]
            for nxt in edges:
                if nxt not in index:
                    index[nxt] = low[nxt] = len(index)
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(graph[nxt]))))
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
    return found


def test_no_module_imports_a_private_name_of_another() -> None:
    _, private = _graph(SRC, "ehsd")
    assert private == []


def test_no_import_cycle_at_any_level() -> None:
    """Also inside a package, and through imports made lazily inside functions."""
    graph, _ = _graph(SRC, "ehsd")
    assert [" ↔ ".join(c) for c in _cycles(graph)] == []


def test_the_checkers_see_a_cycle_and_a_private_import(tmp_path: Path) -> None:
    """A package whose ``__init__`` imports a module that imports the package back, two
    modules that import each other lazily, a private helper and a private module taken
    from outside: each is found; a private module of one's own package is not."""
    root = tmp_path / "pkg"
    (root / "sub").mkdir(parents=True)
    files = {
        "__init__.py": "from pkg.a import f\n",
        "a.py": "from pkg import VERSION\ndef f():\n    from pkg.b import _g\n",
        "b.py": "def _g():\n    import pkg.a\n",
        "c.py": "from pkg.sub._impl import h\nfrom pkg.sub import _impl\n",
        "sub/__init__.py": "",
        "sub/_impl.py": "def h(): ...\n",
        "sub/user.py": "from pkg.sub._impl import h\nfrom pkg.sub import _impl\n",
    }
    for rel, text in files.items():
        (root / rel).write_text(text, encoding="utf-8")
    graph, private = _graph(root, "pkg")
    assert _cycles(graph) == [["pkg", "pkg.a", "pkg.b"]]
    assert private == [
        "a.py:3 imports _g of pkg.b",
        "c.py:1 imports the private module pkg.sub._impl",
        "c.py:2 imports the private module pkg.sub._impl",
    ]


# --- the house's sizes --------------------------------------------------------------------

#: A module a reader can hold, a function a reader can follow (the house style).
MAX_MODULE_LINES = 900
MAX_FUNCTION_LINES = 150


def _too_long(path: Path, label: str) -> list[str]:
    """The module itself when over :data:`MAX_MODULE_LINES`, and every function (methods
    and nested ones included, decorators not counted) over :data:`MAX_FUNCTION_LINES`."""
    text = path.read_text(encoding="utf-8")
    out = []
    lines = len(text.splitlines())
    if lines > MAX_MODULE_LINES:
        out.append(f"{label}: {lines} lines")
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            length = (node.end_lineno or node.lineno) - node.lineno + 1
            if length > MAX_FUNCTION_LINES:
                out.append(f"{label}:{node.lineno} {node.name}: {length} lines")
    return out


def test_no_module_or_function_is_too_long() -> None:
    long = [x for p in sorted(SRC.rglob("*.py")) for x in _too_long(p, str(p.relative_to(SRC)))]
    assert long == []


def test_the_size_check_sees_a_long_function(tmp_path: Path) -> None:
    """A function of exactly the limit passes, one line more is named with its line."""
    body = [f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES)]
    fits = ["def fits():", *body[:-1]]  # MAX_FUNCTION_LINES lines
    module = tmp_path / "long.py"
    module.write_text("\n".join([*fits, "", "def f():", *body, ""]), encoding="utf-8")
    start = len(fits) + 2
    assert _too_long(module, "long.py") == [f"long.py:{start} f: {MAX_FUNCTION_LINES + 1} lines"]
