"""mkdocs hooks: the pages' generated parts, written at build time from the records of the
code, so that no table of the documentation is a second definition that can go stale.

A page asks for a part by a marker line, ``<!-- ehsd:NAME -->``; :data:`PARTS` names what
each marker becomes:

``parameters``
    every drive and link parameter with its unit and range (the parameter records,
    :func:`ehsd.model.records.parameter`, through ``ehsd.config.reference``);
``physical``
    every key of the physical sections (the fields of ``PhysicalDrive`` and the datasheet
    alternatives, through ``ehsd.config.physical``);
``sections``
    the optional sections ``[study]``, ``[tune]``, ``[criterion]``, ``[tolerances]``,
    ``[costs]``, ``[compute]``: the keys as their readers declare them (the dataclass each
    one fills, the table of figures' limits, the readers' own examples);
``figures``
    the table of figures, one table per kind of figure, from :data:`ehsd.METRIC`;
``limits``
    the constraints the tuner takes, from the figures' limits;
``layers``
    what each package may import, as ``tests/test_layers.py`` enforces it (its ``ALLOWED``
    and ``OUTER_LIBRARIES``, read from the test's source);
``modules``
    every module of the package with the first sentence of its docstring (read from the
    sources, nothing imported), so the layout follows the code when modules move.

The benchmarks page is different: its numbers are measured, so
``python benchmarks/run_all.py --docs docs/benchmarks.md`` writes them into the page's
block (between ``<!-- run_all:begin -->`` and ``<!-- run_all:end -->``), as it does the
README's.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["PARTS", "on_page_markdown", "render"]

MARKER = re.compile(r"^<!-- ehsd:([a-z_]+) -->$", re.M)


def _parameters() -> str:
    from ehsd.config.reference import markdown_parameters

    return markdown_parameters()


def _physical() -> str:
    from ehsd.config.physical import markdown_physical

    return markdown_physical()


def _cell(text: str) -> str:
    return text.replace("``", "`").replace("|", "\\|")


def _figures() -> str:
    from ehsd import METRIC
    from ehsd.report.definitions import markdown_table

    titles = {
        "step": "Step figures",
        "frequency": "Frequency figures",
        "ramp": "Ramp figures",
        "cost": "What a correction costs",
        "study": "Figures of the study",
    }
    groups: dict[str, list[Any]] = {}
    for metric in METRIC.values():
        groups.setdefault(metric.source, []).append(metric)
    out = []
    for source, metrics in groups.items():
        out.append(f"## {titles.get(source, source)}\n")
        out.append(markdown_table(metrics))
        symbols = ", ".join(
            f"`{m.name}` \\({m.symbol}\\)" for m in metrics if getattr(m, "symbol", "")
        )
        if symbols:
            out.append(f"\nSymbols: {symbols}.\n")
    return "\n".join(out)


def _limits() -> str:
    from ehsd import METRIC

    rows = [
        "| key / flag | figure | sense | default | allowed | what it is |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for metric in METRIC.values():
        limit = metric.limit
        if limit is None:
            continue
        flag = "--" + limit.key.replace("_", "-")
        default = "none" if limit.default is None else f"{limit.default:g}{limit.suffix}"
        rows.append(
            f"| `{limit.key}`, `{flag}` | `{metric.name}` | {limit.sense} | {default} "
            f"| {_cell(limit.expected)} | {_cell(limit.help)} |"
        )
    return "\n".join(rows) + "\n"


def _example(function: Callable[..., Any]) -> str:
    """The TOML examples of a section reader's docstring (its ``::`` literal blocks)."""
    doc = inspect.getdoc(function) or ""
    blocks: list[str] = []
    lines = doc.splitlines()
    for i, line in enumerate(lines):
        if not line.rstrip().endswith("::"):
            continue
        body = []
        for follow in lines[i + 1 :]:
            if follow.strip() and not follow.startswith("    "):
                break
            body.append(follow[4:])
        text = "\n".join(body).strip("\n")
        if text:
            blocks.append(f"```toml\n{text}\n```\n")
    return "\n".join(blocks)


def _value(value: Any) -> str:
    if isinstance(value, float) and math.isinf(value):
        return "∞"
    if isinstance(value, tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if value is None:
        return "derived (the drive, the configured link)"
    if isinstance(value, str):
        return f"`{value!r}`"
    return f"{value:g}" if isinstance(value, float) else str(value)


def _fields(cls: type, skip: tuple[str, ...] = ()) -> str:
    rows = ["| key | type | default |", "| --- | --- | --- |"]
    for field in dataclasses.fields(cls):
        if field.name in skip or not field.init:
            continue
        if field.default is not dataclasses.MISSING:
            default = _value(field.default)
        elif field.default_factory is not dataclasses.MISSING:
            default = _value(field.default_factory())
        else:
            default = "required"
        rows.append(f"| `{field.name}` | `{_cell(str(field.type))}` | {default} |")
    return "\n".join(rows) + "\n"


def _sections() -> str:
    import ehsd
    from ehsd.config import sections

    costs = inspect.signature(ehsd.correction_costs).parameters
    out = [
        "## `[study]`\n",
        "What `ehsd study` computes; every key is optional. The defaults are the paper's;"
        " the ranges a file leaves out follow from its drive (`from the drive`, or the"
        " paper's for the paper's drive). Values in SI, or strings with their unit.\n",
        _example(sections.study_settings),
        _fields(ehsd.StudySettings, skip=("ranges",)),
        "\n## `[tune]`\n",
        "The tuner's settings; the command line's flags override each.\n",
        _example(sections.tune_settings),
        "Objectives: " + ", ".join(f"`{o}`" for o in ehsd.OBJECTIVES) + ". Constraints:\n",
        _limits(),
        "\n## `[criterion]`\n",
        "The weights of the complex quality criterion (`--objective criterion`).\n",
        _example(sections.criterion),
        _fields(ehsd.Criterion),
        "\n## `[tolerances]`\n",
        "The scatter of the drive's parameters, for `--robust`, `check-robust` and"
        " `choose`: any parameter of the drive, and `distribution`.\n",
        _example(sections.tolerances),
        _fields(ehsd.Tolerances, skip=("relative",)),
        "\n## `[costs]`\n",
        "How the costs of a correction are measured (`ehsd.correction_costs`).\n",
        _example(sections.cost_settings),
        "| key | SI unit | default |\n| --- | --- | --- |\n"
        f"| `load_step` | N | {costs['load_step'].default:g} |\n"
        f"| `noise_bandwidth` | Hz | {costs['noise_bandwidth'].default:g} |\n",
        "\n## `[compute]`\n",
        "Where the large runs go (a Dask cluster); a flag replaces either key.\n",
        _example(sections.compute_settings),
    ]
    return "\n".join(out)


ROOT = Path(__file__).resolve().parents[1]


def _layers() -> str:
    tree = ast.parse((ROOT / "tests" / "test_layers.py").read_text(encoding="utf-8"))
    found: dict[str, Any] = {}
    target: ast.expr
    for node in tree.body:
        if isinstance(node, ast.AnnAssign) and node.value is not None:
            target, value = node.target, node.value
        elif isinstance(node, ast.Assign) and len(node.targets) == 1:
            target, value = node.targets[0], node.value
        else:
            continue
        if isinstance(target, ast.Name) and target.id in ("ALLOWED", "OUTER_LIBRARIES", "CORE"):
            found[target.id] = ast.literal_eval(value)
    rows = ["| package | layer | may import from ehsd |", "| --- | --- | --- |"]
    for package, allowed in found["ALLOWED"].items():
        layer = "core" if package in found["CORE"] else "outer"
        names = ", ".join(f"`{a}`" for a in sorted(allowed) if a != "__init__")
        if "__init__" in allowed:
            names += ", the public face `ehsd`"
        rows.append(f"| `ehsd.{package}` | {layer} | {names or 'nothing'} |")
    libraries = ", ".join(f"`{x}`" for x in sorted(found["OUTER_LIBRARIES"]))
    rows.append(f"\nThe core never imports the outer layers' libraries: {libraries}.")
    return "\n".join(rows) + "\n"


def _summary(path: Path) -> str:
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    text = " ".join(doc.split("\n\n")[0].split())
    end = r"(?<=[a-z0-9)\]`'])(?<!\beq)(?<!Fig)(?<!e\.g)(?<!i\.e)\.\s"
    sentence = re.split(end, text, maxsplit=1)[0].rstrip(".")
    return _cell(re.sub(r":[a-z]+:`~?", "`", sentence).replace("``", "`"))


def _modules() -> str:
    src = ROOT / "src" / "ehsd"
    out: list[str] = []
    for package in sorted(p for p in src.iterdir() if (p / "__init__.py").exists()):
        out.append(f"### `ehsd.{package.name}`\n")
        out.append(f"{_summary(package / '__init__.py')}.\n")
        out.append("| module | what it holds |\n| --- | --- |")
        for path in sorted(package.rglob("*.py")):
            if path.name == "__init__.py" and path.parent == package:
                continue
            parts = path.relative_to(src).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out.append(f"| `ehsd.{'.'.join(parts)}` | {_summary(path)} |")
        out.append("")
    return "\n".join(out)


#: What each marker becomes.
PARTS: dict[str, Callable[[], str]] = {
    "parameters": _parameters,
    "physical": _physical,
    "sections": _sections,
    "figures": _figures,
    "limits": _limits,
    "layers": _layers,
    "modules": _modules,
}


def render(markdown: str) -> str:
    """``markdown`` with every ``<!-- ehsd:NAME -->`` marker replaced by its part.

    Raises
    ------
    KeyError
        For a marker that names no part (a build fails rather than leave it).
    """
    return MARKER.sub(lambda m: PARTS[m.group(1)]().rstrip("\n") + "\n", markdown)


def on_page_markdown(markdown: str, **_: Any) -> str:
    """The mkdocs event: fill in the generated parts of a page."""
    return render(markdown)
