"""The documentation cannot go stale: every public callable documents each of its parameters
(a habit from python-control's ``test_docstrings``), every module of the public face declares
``__all__``, every command and Python example of the README and of ``docs/`` runs as shown,
the site's generated tables are the records' own, and the site builds.

Which blocks run, in README.md and docs/**/*.md:

* a ``python`` block runs as it is, in a fresh namespace, in a temporary directory;
* a ``console`` block is a terminal session: each ``$ COMMAND`` runs in order in one
  temporary directory (with a copy of ``examples/``); the lines after it are its output,
  and when they start with ``ehsd: error:`` the command must fail with exit status 2 and
  print that line exactly, else it must succeed and print every line shown, in the order
  shown (an excerpt: ``...`` stands for lines left out, ``  # ...`` ends a line with the
  page's annotation);
* an ``sh`` block runs its ``ehsd ...`` lines (its other lines — pip, pytest, the
  benchmarks, dask's daemons — set up or test the project and are not run here).

An HTML comment on the line before a block marks it: ``<!-- test: slow -->`` (it takes
more than a few seconds: the test gets the ``slow`` marker), ``<!-- test: output -->`` (the
output shown is the whole output: it must be printed word for word, however a terminal
wraps it — stdout, or stderr for a command that prints only notes; ``slow, output``
both), or ``<!-- test: skip REASON -->`` (it cannot run in a test: a server that runs
until Ctrl-C, a cluster at another address); the reason is shown in the test's report.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import inspect
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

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


# --------------------------------------------------------------------------- the docs' blocks

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
_FENCE = re.compile(r"^```(\w*)\s*$")
_MARK = re.compile(r"^<!-- test: (.*?)\s*-->$")
RUN = ("python", "console", "sh")


@dataclasses.dataclass(frozen=True)
class Block:
    """A fenced block of a page: where it is, its language, its text and its mark."""

    page: Path
    line: int
    language: str
    text: str
    marks: frozenset[str] = frozenset()
    reason: str = ""

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def blocks(page: Path) -> list[Block]:
    """The fenced blocks of ``page`` (a fence's language; the mark of the line before)."""
    lines = page.read_text(encoding="utf-8").splitlines()
    out: list[Block] = []
    i = 0
    while i < len(lines):
        opened = _FENCE.match(lines[i].strip())
        if not opened:
            i += 1
            continue
        indent = len(lines[i]) - len(lines[i].lstrip())
        j = i + 1
        while j < len(lines) and lines[j].strip() != "```":
            j += 1
        body = "\n".join(line[indent:] for line in lines[i + 1 : j])
        before = lines[i - 1].strip() if i > 0 else ""
        mark = _MARK.match(before)
        words = mark.group(1) if mark else ""
        if words.startswith("skip"):
            marks, reason = frozenset({"skip"}), words.removeprefix("skip").strip()
        else:
            marks, reason = frozenset(w.strip() for w in words.split(",") if w.strip()), ""
        assert marks <= {"slow", "skip", "output"}, f"{page}:{i}: unknown mark {words!r}"
        out.append(Block(page, i + 1, opened.group(1), body, marks, reason))
        i = j + 1
    return out


def _params() -> list[Any]:
    out = []
    for page in PAGES:
        for block in blocks(page):
            if block.language not in RUN or not _commands(block):
                continue
            marks: list[Any] = []
            if "slow" in block.marks:
                marks.append(pytest.mark.slow)
            if "skip" in block.marks:
                marks.append(pytest.mark.skip(reason=block.reason or "marked skip"))
            out.append(pytest.param(block, id=block.id, marks=marks))
    return out


def _commands(block: Block) -> list[tuple[str, list[str]]]:
    """The commands a block runs, each with the output the page shows after it."""
    if block.language == "python":
        return [(block.text, [])]
    lines = block.text.splitlines()
    if block.language == "sh":
        return [(line, []) for line in lines if line.startswith("ehsd ")]
    out: list[tuple[str, list[str]]] = []
    for line in lines:
        if line.startswith("$ "):
            out.append((line[2:], []))
        elif out:
            out[-1][1].append(line)
    return out


def _workdir(tmp_path: Path) -> Path:
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    return tmp_path


@pytest.mark.parametrize("block", _params())
def test_the_docs_examples_run_as_shown(
    block: Block, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every command and Python example of the README and the site runs; an error it shows
    is the error it gives."""
    where = _workdir(tmp_path)
    if block.language == "python":
        monkeypatch.chdir(where)
        exec(compile(block.text, block.id, "exec"), {"__name__": "__docs__"})
        return
    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    env.setdefault("PYTHONPATH", str(ROOT / "src"))
    for command, shown in _commands(block):
        done = subprocess.run(
            ["bash", "-c", command], cwd=where, env=env, capture_output=True, text=True
        )
        errors = [line for line in shown if line.startswith("ehsd: error:")]
        said = f"{block.id}: $ {command}\n{done.stdout[-2000:]}{done.stderr[-2000:]}"
        if errors:
            assert done.returncode == 2, said
            assert errors[0] in done.stderr.splitlines(), said
        else:
            assert done.returncode == 0, said
            if "output" in block.marks and shown:  # the words, as a terminal wraps them
                printed = done.stdout if done.stdout.strip() else done.stderr
                assert printed.split() == "\n".join(shown).split(), said
            elif shown:  # an excerpt: each line shown is printed, in the order shown
                stale = _not_printed(shown, done.stdout + "\n" + done.stderr)
                assert stale is None, f"{said}\nnot printed (in this order): {stale!r}"


def _not_printed(shown: list[str], printed: str) -> str | None:
    """The first line of an excerpt ``shown`` whose words are not a run of the words of
    ``printed`` after the run of the line before it (``...`` stands for what is left out,
    ``  # ...`` at a line's end is the page's annotation; a line of prose the page wraps
    is matched line by line), or None when all are."""
    words = printed.split()
    at = 0
    for line in shown:
        line = re.sub(r"\s{2,}#\s.*$", "", line)  # the page's annotation after a line
        want = [word for word in line.split() if word != "..."]
        if not want:
            continue
        found = next(
            (k for k in range(at, len(words) - len(want) + 1) if words[k : k + len(want)] == want),
            None,
        )
        if found is None:
            return line
        at = found + len(want)
    return None


def test_an_excerpt_is_checked_line_by_line_in_order() -> None:
    """A shown excerpt passes when its lines are printed in order (rows cut, prose wrapped
    at other places, ``...`` between), and fails on a changed number or a swapped order."""
    printed = "table\n  a  1.5  x\n  b  2.5  y\n  c  3.5  z\nthe verdict: it settles in 4.41 s\n"
    assert (
        _not_printed(["...", "  a  1.5  x", "  c  3.5  z", "the verdict: it", "settles"], printed)
        is None
    )
    assert _not_printed(["... it settles in 4.41 s"], printed) is None
    assert _not_printed(["  b  2.5  y   # the second row"], printed) is None
    assert _not_printed(["  a  1.5  x", "  c  3.6  z"], printed) == "  c  3.6  z"
    assert _not_printed(["  c  3.5  z", "  a  1.5  x"], printed) == "  a  1.5  x"


def test_the_blocks_are_found() -> None:
    """The parser sees the pages' blocks (a broken fence would hide them silently)."""
    found = [b for page in PAGES for b in blocks(page) if b.language in RUN and _commands(b)]
    assert len(found) >= 30  # 30 when this was written
    assert any("slow" in b.marks for b in found)
    assert any("output" in b.marks for b in found)
    assert {b.page.name for b in found if b.language == "python"} >= {"README.md", "python.md"}


# --------------------------------------------------------------------------- generated parts


def _hooks() -> Any:
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_generated_tables_are_the_records_own() -> None:
    """The site's tables of parameters, physical keys and figures are written at build time
    from the records (``docs/hooks.py``), never stored in a page: a page holds the marker,
    the hook puts the records' table there."""
    from ehsd.config.physical import markdown_physical
    from ehsd.config.reference import markdown_parameters
    from ehsd.report.definitions import markdown_table

    hooks = _hooks()
    config = (ROOT / "docs" / "reference" / "config.md").read_text(encoding="utf-8")
    figures = (ROOT / "docs" / "reference" / "figures.md").read_text(encoding="utf-8")
    for marker in ("parameters", "physical", "sections"):
        assert f"<!-- ehsd:{marker} -->" in config
    assert "<!-- ehsd:figures -->" in figures
    rendered = hooks.render(config)
    assert markdown_parameters() in rendered
    assert markdown_physical() in rendered
    assert markdown_table() in hooks.render(figures)
    for page in PAGES:  # no page keeps a copy of a generated table
        text = page.read_text(encoding="utf-8")
        assert "| `drive.k_eb` |" not in text, page
        assert "| `supply.p_s` |" not in text, page
        assert "| `settling_time` | settling time |" not in text, page


def test_every_key_of_the_optional_sections_is_listed() -> None:
    import ehsd

    text = _hooks().render("<!-- ehsd:sections -->")
    for cls in (ehsd.StudySettings, ehsd.Criterion):
        for field in dataclasses.fields(cls):
            if field.name != "ranges":
                assert f"| `{field.name}` |" in text, field.name
    for key in ("max_overshoot", "max_reversals", "load_step", "noise_bandwidth", "scheduler"):
        assert key in text


def test_an_unknown_marker_fails_the_build() -> None:
    with pytest.raises(KeyError):
        _hooks().render("<!-- ehsd:nothing -->")


@pytest.mark.slow
def test_the_site_builds_strict(tmp_path: Path) -> None:
    """``mkdocs build --strict``: every link, every page of the navigation, every
    docstring of the API reference; no network."""
    pytest.importorskip("mkdocs")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    env.setdefault("PYTHONPATH", str(ROOT / "src"))
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    api = (tmp_path / "site" / "reference" / "api" / "index.html").read_text(encoding="utf-8")
    for name in ("step_quality", "tune", "choose", "RealPD", "DriveParameters"):
        assert f'id="ehsd.{name}"' in api, name


def test_the_layout_lists_every_module_and_the_enforced_layers() -> None:
    """The architecture page's module list and layers are read from the sources and from
    ``tests/test_layers.py``: a module that moves moves there too."""
    hooks = _hooks()
    modules = hooks.render("<!-- ehsd:modules -->")
    src = ROOT / "src" / "ehsd"
    for path in src.glob("*/**/*.py"):
        parts = path.relative_to(src).with_suffix("").parts
        name = ".".join(("ehsd", *(parts[:-1] if parts[-1] == "__init__" else parts)))
        if name.count(".") > 1 or parts[-1] != "__init__":
            assert f"`{name}`" in modules, name
    layers = hooks.render("<!-- ehsd:layers -->")
    assert "| `ehsd.model` | core | `errors` |" in layers
