"""The command line starts at once, compiles its kernels once, and stops cleanly on Ctrl-C.

Section 3 of issue 9 ("Start at once") and the Ctrl-C item of section 2:

* ``ehsd --help`` and ``ehsd --version`` import none of numba, scipy, matplotlib, sympy
  or pint; ``ehsd simulate --json`` none of matplotlib, sympy, scipy.optimize or
  scipy.stats (checked on ``sys.modules`` of a fresh interpreter; the timings are
  measured by ``benchmarks/bench_startup.py``, never asserted);
* ``import ehsd`` is lazy (:pep:`562`) and still offers every name of ``__all__``;
* the kernels' cache falls back to a user and then a temporary directory when the
  package cannot be written, and ``import`` never fails for want of one; a first run
  that compiles says so; ``ehsd warmup`` compiles every kernel the commands call;
* Ctrl-C, while a command computes or while the commands are still being imported,
  ends with exit status 130 and the one line ``ehsd: interrupted``.
"""

from __future__ import annotations

import ast
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import pytest
from conftest import run

import ehsd
from ehsd.cli import app as cli_app
from ehsd.compute import jit

# slow: each test starts python processes, some compile or load the kernels
pytestmark = pytest.mark.slow

SRC = Path(__file__).resolve().parents[1] / "src"

#: What ``--help`` and ``--version`` must not import, and what ``simulate --json`` must not.
NOT_FOR_HELP = ("numba", "scipy", "matplotlib", "sympy", "pint")
NOT_FOR_SIMULATE = ("matplotlib", "sympy", "scipy.optimize", "scipy.stats")


def python(
    code: str, *, env: dict[str, str] | None = None, cwd: Path | None = None
) -> subprocess.CompletedProcess[str]:
    """``python -c code`` in a fresh interpreter that imports ehsd from this checkout."""
    base = {k: v for k, v in os.environ.items() if k != "EHSD_DEBUG"}
    base["PYTHONPATH"] = os.pathsep.join([str(SRC), *filter(None, [base.get("PYTHONPATH")])])
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        env={**base, **(env or {})},
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


def loaded_after(args: list[str], modules: tuple[str, ...]) -> tuple[int, list[str], str]:
    """Run ``main(args)`` in a fresh interpreter: its status, which of ``modules`` it has
    imported, and its stderr."""
    code = f"""
        import contextlib, io, json, sys
        from ehsd.cli import main
        with contextlib.redirect_stdout(io.StringIO()):
            status = main({args!r})
        print(json.dumps([status, [m for m in {list(modules)!r} if m in sys.modules]]))
    """
    proc = python(code)
    assert proc.returncode == 0, proc.stderr
    status, loaded = json.loads(proc.stdout.splitlines()[-1])
    return status, loaded, proc.stderr


# ---------------------------------------------------------------- what is imported


@pytest.mark.parametrize("flag", ["--help", "--version"])
def test_help_and_version_import_no_heavy_library(flag: str) -> None:
    status, loaded, err = loaded_after([flag], NOT_FOR_HELP)
    assert status == 0, err
    assert loaded == []


def test_simulate_json_imports_no_plotting_symbolic_or_optimiser() -> None:
    status, loaded, err = loaded_after(["simulate", "--json"], NOT_FOR_SIMULATE)
    assert status == 0, err
    assert loaded == []


def test_tf_json_imports_no_plotting_symbolic_or_optimiser() -> None:
    status, loaded, err = loaded_after(["tf", "--json"], NOT_FOR_SIMULATE)
    assert status == 0, err
    assert loaded == []


def test_import_ehsd_alone_imports_only_the_standard_library() -> None:
    proc = python(
        """
        import sys, ehsd
        print(sorted(m for m in ("numpy", "numba", "scipy", "typer", "pydantic")
                     if m in sys.modules))
        """
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_help_lists_every_command_and_each_module_registers_its_own() -> None:
    status, loaded, err = loaded_after(
        ["--help"], tuple(f"ehsd.cli.{e.module}" for e in cli_app.COMMANDS.values())
    )
    assert status == 0, err
    assert loaded == [], "listing the commands imported their modules"
    for name, entry in cli_app.COMMANDS.items():
        __import__(f"ehsd.cli.{entry.module}")
        assert name in cli_app._APPS, f"ehsd.cli.{entry.module} registers no command {name!r}"
    assert set(cli_app._APPS) == set(cli_app.COMMANDS)


def test_help_shows_each_summary(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(capsys, "--help")
    assert status == 0
    for name, entry in cli_app.COMMANDS.items():
        assert any(line.split() == [name, *entry.summary.split()] for line in out.splitlines())


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert run(capsys, "--version") == (0, f"ehsd {ehsd.__version__}\n", "")


# ---------------------------------------------------------------- the lazy public face


def test_every_public_name_resolves_and_is_listed() -> None:
    assert set(ehsd.__all__) == set(ehsd._MODULE_OF)
    assert len(ehsd.__all__) == len(set(ehsd.__all__))
    for name in ehsd.__all__:
        value = getattr(ehsd, name)
        module = __import__(ehsd._MODULE_OF[name], fromlist=[name])
        assert value is getattr(module, name)
    assert set(ehsd.__all__) <= set(dir(ehsd))
    from ehsd import RealPD, step_quality  # the from-import of a lazy name

    assert RealPD is ehsd.RealPD and step_quality is ehsd.step_quality


def test_an_unknown_name_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no attribute 'stepquality'"):
        ehsd.stepquality  # noqa: B018


def test_the_type_checkers_imports_match_the_lazy_table() -> None:
    """The ``if TYPE_CHECKING:`` imports (what mypy sees) name the same modules and names
    as the table :func:`ehsd.__getattr__` loads from."""
    tree = ast.parse(Path(ehsd.__file__).read_text(encoding="utf-8"))
    block = next(n for n in tree.body if isinstance(n, ast.If))
    seen = {
        node.module: tuple(a.name for a in node.names)
        for node in block.body
        if isinstance(node, ast.ImportFrom)
    }
    assert {m: set(n) for m, n in seen.items()} == {m: set(n) for m, n in ehsd._EXPORTS.items()}


# ---------------------------------------------------------------- the kernels' cache


def test_the_cache_falls_back_in_order() -> None:
    package = Path("/usr/lib/ehsd/compute/__pycache__")
    env = {"HOME": "/home/u"}

    def only(*prefixes: str) -> Any:
        return lambda p: str(p).startswith(prefixes)

    def choose(environ: dict[str, str], writable: Any) -> tuple[str | None, str]:
        temporary = [Path("/tmp/ehsd-0/numba"), Path("/tmp/ehsd-numba-x")]
        return jit.cache_directory(
            environ, package=package, writable=writable, temporary=lambda: temporary
        )

    assert choose(env, only("/usr")) == (str(package), "package")
    assert choose(env, only("/home")) == ("/home/u/.cache/ehsd/numba", "user")
    xdg = {**env, "XDG_CACHE_HOME": "/var/cache/u"}
    assert choose(xdg, only("/var")) == ("/var/cache/u/ehsd/numba", "user")
    assert choose(env, only("/tmp")) == ("/tmp/ehsd-0/numba", "temporary")
    assert choose(env, only("/tmp/ehsd-numba")) == ("/tmp/ehsd-numba-x", "temporary")
    assert choose(env, lambda p: False) == (None, "none")
    given = {**env, "NUMBA_CACHE_DIR": "/mine"}
    assert choose(given, lambda p: False) == ("/mine", "NUMBA_CACHE_DIR")


#: Make the package and HOME read-only for the checks of both ehsd and numba (which
#: write a temporary file to test a directory), as a root user's chmod cannot.
READ_ONLY = """
    import os, sys, tempfile
    _real = tempfile.TemporaryFile
    READ_ONLY = {read_only!r}

    def _temporary_file(*args, dir=None, **kwargs):
        if dir is not None and str(dir).startswith(tuple(READ_ONLY)):
            raise PermissionError(13, "Read-only file system", str(dir))
        return _real(*args, dir=dir, **kwargs)

    tempfile.TemporaryFile = _temporary_file
"""


def _read_only_run(tmp_path: Path, read_only: list[str], env: dict[str, str]) -> dict[str, object]:
    code = (
        READ_ONLY.format(read_only=read_only)
        + """
    import json
    import numba
    import ehsd.compute.kernels as K
    from ehsd.compute import jit
    print(json.dumps({
        "dir": jit.CACHE_DIR, "source": jit.CACHE_SOURCE,
        "numba": numba.config.CACHE_DIR, "env": os.environ.get("NUMBA_CACHE_DIR"),
        "cached": K.poly_hurwitz._cache.cache_path if jit.CACHE_DIR else None,
        "stable": bool(K.poly_hurwitz(__import__("numpy").array([1.0, 3.0, 2.0]))),
    }))
    """
    )
    base = {"HOME": str(tmp_path / "home"), "TMPDIR": str(tmp_path / "tmp")}
    (tmp_path / "tmp").mkdir(exist_ok=True)
    proc = python(code, env={**base, **env})
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    result: dict[str, object] = json.loads(proc.stdout.splitlines()[-1])
    return result


@pytest.fixture
def no_user_cache_dir(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME"):
        monkeypatch.delenv(name, raising=False)


@pytest.mark.usefixtures("no_user_cache_dir")
def test_a_read_only_package_caches_in_the_users_cache(tmp_path: Path) -> None:
    package = str(Path(jit.__file__).parent)
    got = _read_only_run(tmp_path, [package], {})
    user = str(tmp_path / "home" / ".cache" / "ehsd" / "numba")
    assert got["source"] == "user"
    assert got["dir"] == got["numba"] == got["env"] == user
    assert str(got["cached"]).startswith(user)
    assert got["stable"] is True


@pytest.mark.usefixtures("no_user_cache_dir")
def test_without_a_writable_home_the_cache_is_temporary(tmp_path: Path) -> None:
    """The issue's failure: read-only package and home made numba raise 'no locator
    available' at import."""
    package = str(Path(jit.__file__).parent)
    got = _read_only_run(tmp_path, [package, str(tmp_path / "home")], {})
    assert got["source"] == "temporary"
    assert str(got["dir"]).startswith(str(tmp_path / "tmp"))
    assert got["numba"] == got["dir"]
    assert got["stable"] is True


@pytest.mark.usefixtures("no_user_cache_dir")
def test_with_nothing_writable_the_kernels_run_uncached(tmp_path: Path) -> None:
    package = str(Path(jit.__file__).parent)
    got = _read_only_run(tmp_path, [package, str(tmp_path), "/"], {})
    assert (got["source"], got["dir"], got["env"]) == ("none", None, None)
    assert got["stable"] is True


def test_a_cache_dir_of_the_user_is_kept(tmp_path: Path) -> None:
    mine = str(tmp_path / "mine")
    package = str(Path(jit.__file__).parent)
    got = _read_only_run(tmp_path, [package], {"NUMBA_CACHE_DIR": mine})
    assert (got["source"], got["dir"], got["env"]) == ("NUMBA_CACHE_DIR", mine, mine)


def test_a_shared_temporary_directory_of_someone_else_is_not_used(tmp_path: Path) -> None:
    shared = tmp_path / "shared"
    shared.mkdir(mode=0o777)
    shared.chmod(0o777)  # writable by all: anyone could plant machine code in it
    assert not jit._private(shared)
    assert jit._private(tmp_path / "mine")


# ---------------------------------------------------------------- compiling, and saying so


def _fresh_kernel() -> object:
    """A tiny kernel of an ehsd module that is not compiled yet (nor cached)."""
    scope: dict[str, object] = {"__name__": "ehsd.compute.probe"}
    exec("def probe(x):\n    return x + 1.0\n", scope)
    return jit.njit(cache=False)(scope["probe"])


@pytest.mark.parametrize(
    ("tty", "quiet", "said"), [(True, False, 1), (True, True, 0), (False, False, 0)]
)
def test_a_compile_says_so_on_a_terminal(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tty: bool,
    quiet: bool,
    said: int,
) -> None:
    monkeypatch.setattr(sys.stderr, "isatty", lambda: tty)
    kernel = _fresh_kernel()
    with cli_app._compile_note(quiet):
        kernel(1.0)  # type: ignore[operator]
        kernel(2.0)  # type: ignore[operator]  # compiled: says nothing more
    err = capsys.readouterr().err
    assert err.count(cli_app.COMPILE_NOTE) == said, err
    assert err.count("\n") == said


def test_a_kernel_loaded_from_the_cache_says_nothing(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)
    with cli_app._compile_note(False):
        ehsd.step_quality(ehsd.preset("paper"), ehsd.RealPD(k=6.0, T=0.04))
    assert capsys.readouterr().err == ""


def _kernels_called_from_python() -> set[str]:
    """The kernels that a module of ehsd other than the kernels' own names: imported by
    name, or used as an attribute of the imported module (``K.step_metrics``)."""
    from ehsd.compute import kernels

    names: set[str] = set()
    for path in Path(ehsd.__file__).parent.rglob("*.py"):
        if path.name == "jit.py" or path.parent.name == "kernels":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module == "ehsd.compute.kernels":
                names |= {a.name for a in node.names}
            elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
                names.add(node.attr)
    return names & set(jit.dispatchers()) & set(kernels.__all__)


def test_warmup_compiles_every_kernel_the_commands_call(tmp_path: Path) -> None:
    """After ``compile_all`` every public kernel is compiled (or loaded from the cache),
    and no command needs a signature it did not compile."""
    code = """
        import contextlib, io, json
        from ehsd.compute import jit, warmup
        from ehsd.cli import main
        warmup.compile_all()
        before = jit.compiled_signatures()
        called = set(json.loads({called!r}))
        uncompiled = sorted(n for n, d in jit.dispatchers().items()
                            if (n in called or n in ("_nonlinear_kernel.integrate",
                                                     "_nonlinear_kernel.integrate_rosenbrock"))
                            and not d.signatures)
        runs = [["simulate", "--json"], ["simulate", "--T-in", "0.1 ms", "--json"],
                ["sweep", "--k", "1:6:3", "--T", "0,0.04", "--json"],
                ["simulate", "--k", "1", "--T", "0", "--ramp", "1", "--json"],
                ["check-robust", "tol.toml", "--samples", "16", "--json"],
                ["simulate", "--nonlinear", "--step", "2.7 V", "--json"]]
        for args in runs:
            with contextlib.redirect_stdout(io.StringIO()):
                assert main(args) == 0, args
        after = jit.compiled_signatures()
        new = {n: sorted(after[n] - before[n]) for n in after if after[n] - before[n]}
        print(json.dumps({"uncompiled": uncompiled, "new": new}))
    """
    (tmp_path / "tol.toml").write_text("[tolerances]\nT_c = '±20 %'\n", encoding="utf-8")
    called = _kernels_called_from_python()
    assert {"step_metrics", "grid_response", "hurwitz_many"} <= called
    proc = python(code.replace("{called!r}", repr(json.dumps(sorted(called)))), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout.splitlines()[-1])
    assert got == {"uncompiled": [], "new": {}}


def test_warmup_reports_the_cache(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run(capsys, "warmup", "--json")
    assert status == 0, err
    d = json.loads(out)
    assert d["cache_dir"] == jit.CACHE_DIR and d["cache_source"] == jit.CACHE_SOURCE
    assert set(d["stages"]) == {
        "step figures",
        "step response",
        "stability limit",
        "margins",
        "ramp error",
        "nonlinear step",
        "digital link",
    }
    assert {"_nonlinear_kernel.integrate", "_nonlinear_kernel.integrate_rosenbrock"} <= set(
        d["kernels"]
    )
    assert {"_sampled_kernel.sampled_metrics", "_sampled_kernel.sampled_response"} <= set(
        d["kernels"]
    )
    status, out, err = run(capsys, "warmup")
    assert status == 0 and out.startswith("numerical kernels ") and err == ""


# ---------------------------------------------------------------- Ctrl-C


def test_ctrl_c_inside_a_command_is_one_line(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(ehsd, "step_quality", interrupted)
    assert run(capsys, "simulate") == (130, "", "ehsd: interrupted\n")


def test_sigint_inside_a_command_is_one_line(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupted(*args: object, **kwargs: object) -> None:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(5)  # the handler runs at once, in this thread

    monkeypatch.setattr(ehsd, "step_quality", interrupted)
    before = signal.getsignal(signal.SIGINT)
    assert run(capsys, "simulate", "--json") == (130, "", "ehsd: interrupted\n")
    assert signal.getsignal(signal.SIGINT) is before  # main() gives the handler back


@pytest.mark.parametrize(
    ("module", "how"),
    [
        ("ehsd.cli.messages", "signal"),  # while the command line itself is imported
        ("typer", "raise"),
        ("ehsd.cli.simulate", "signal"),  # while a command's module is imported
        ("ehsd.cli.simulate", "raise"),
        ("ehsd.compute.kernels", "signal"),
    ],
)
def test_ctrl_c_during_an_import_is_one_line(module: str, how: str) -> None:
    """A Ctrl-C at the moment ``module`` is imported, as a signal or as a raised
    KeyboardInterrupt."""
    code = f"""
        import os, signal, sys

        class Interrupt:
            def find_spec(self, name, path=None, target=None):
                if name == {module!r}:
                    sys.meta_path.remove(self)
                    if {how!r} == "signal":
                        os.kill(os.getpid(), signal.SIGINT)
                    else:
                        raise KeyboardInterrupt
                return None

        sys.meta_path.insert(0, Interrupt())
        from ehsd.cli import main
        sys.exit(main(["simulate", "--json"]))
    """
    proc = python(code)
    assert (proc.returncode, proc.stdout, proc.stderr) == (130, "", "ehsd: interrupted\n")


def test_sigint_ends_a_long_sweep_with_one_line(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "EHSD_DEBUG"}
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), *filter(None, [env.get("PYTHONPATH")])])
    proc = subprocess.Popen(
        [sys.executable, "-m", "ehsd", "sweep", "--k", "1:6:500", "--T", "0:0.1:600", "--json"],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        time.sleep(4)  # inside the sweep (3e5 designs take about half a minute)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert (proc.returncode, out, err) == (130, "", "ehsd: interrupted\n")


_CALLEE = "from numba import njit\n\n\n@njit(cache=True)\ndef g():\n    return {value}\n"
_CALLER = (
    "from numba import njit\nfrom stalepkg.callee import g\n\n\n"
    "@njit(cache=True)\ndef f():\n    return g() + 10\n"
)
_RUN = """
    import sys
    from pathlib import Path
    sys.path.insert(0, {top!r})
    if {clear!r}:
        from ehsd.compute.jit import clear_stale
        clear_stale(Path({root!r}), Path({root!r}) / "__pycache__", in_tree=True)
    from stalepkg.caller import f
    print(f())
"""


def test_a_callee_edited_in_another_file_is_not_served_from_a_stale_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """numba keeps f's cached code, which has g's inside, when only g's file changes: the
    edit is not seen (the first assertion shows numba's behaviour); after
    :func:`clear_stale` it is, and a second check with nothing changed keeps the cache."""
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    root = tmp_path / "stalepkg"
    root.mkdir()
    (root / "__init__.py").write_text("", encoding="utf-8")
    (root / "caller.py").write_text(_CALLER, encoding="utf-8")
    callee = root / "callee.py"
    callee.write_text(_CALLEE.format(value=1), encoding="utf-8")

    def run(clear: bool) -> str:
        code = _RUN.format(top=str(tmp_path), root=str(root), clear=clear)
        proc = python(code, env={"NUMBA_CACHE_DIR": ""})
        assert proc.returncode == 0, proc.stderr
        return proc.stdout.strip()

    assert run(clear=True) == "11"
    callee.write_text(_CALLEE.format(value=2), encoding="utf-8")
    # numba alone: f's cache, with the old g in it (should numba ever see the edit itself,
    # this fails, and clear_stale is no longer needed)
    assert run(clear=False) == "11"
    assert run(clear=True) == "12"
    cached = sorted(p.name for p in (root / "__pycache__").glob("*.nb*"))
    assert any(name.startswith("caller.f-") for name in cached)
    assert not jit.clear_stale(root, root / "__pycache__", in_tree=True)  # unchanged: kept
    assert sorted(p.name for p in (root / "__pycache__").glob("*.nb*")) == cached


def test_the_stale_check_in_a_cache_directory_of_its_own(tmp_path: Path) -> None:
    """Out of tree, numba's folders are named after the source's folder: only the files of
    the changed package's modules go, another project's stay."""
    root = tmp_path / "src" / "compute"
    root.mkdir(parents=True)
    (root / "step.py").write_text("x = 1\n", encoding="utf-8")
    cache = tmp_path / "cache"
    ours, theirs = cache / "compute_0123abcd", cache / "elsewhere_4567"
    for folder in (ours, theirs):
        folder.mkdir(parents=True)
        for name in ("step.f-3.py311.nbi", "step.f-3.py311.1.nbc", "other.g-1.py311.nbi"):
            (folder / name).write_bytes(b"")
    assert jit.clear_stale(root, cache, in_tree=False)
    assert sorted(p.name for p in ours.iterdir()) == ["other.g-1.py311.nbi"]
    assert len(list(theirs.iterdir())) == 3
    stamp = (cache / jit.STAMP).read_text(encoding="ascii").strip()
    assert stamp == jit.sources_digest(root)
    assert not jit.clear_stale(root, cache, in_tree=False)
    (root / "step.py").write_text("x = 2\n", encoding="utf-8")
    assert jit.sources_digest(root) != stamp
    assert jit.clear_stale(root, cache, in_tree=False)
