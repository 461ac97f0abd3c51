"""The benchmarks stay runnable: each script of ``benchmarks/`` imports as ``run_all.py``
imports it (its own folder first on the path), and ``run_all.py --help`` answers.

A benchmark is timed, never run, by the suite (its figures are not asserted), so without
this a renamed helper that a benchmark imports breaks it silently: ``run_all.py`` then
prints "not measured: ImportError" in the table of the docs.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT / "benchmarks"
SCRIPTS = sorted(p.stem for p in BENCHMARKS.glob("*.py"))


def _python(code: str) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(BENCHMARKS), str(ROOT / "src")])
    return subprocess.run(
        [sys.executable, "-c", code], cwd=BENCHMARKS, env=env, capture_output=True, text=True
    )


def test_the_scripts_are_found() -> None:
    assert {"run_all", "bench_step_metrics", "bench_tune", "kernel_ab"} <= set(SCRIPTS)


@pytest.mark.parametrize("name", SCRIPTS)
def test_a_benchmark_imports(name: str) -> None:
    done = _python(f"import {name}")
    assert done.returncode == 0, done.stderr[-3000:]


def test_a_broken_import_is_caught(tmp_path: Path) -> None:
    """The check fails on a script that imports a name its neighbour no longer has."""
    (tmp_path / "helper.py").write_text("def kept():\n    return 1\n", encoding="utf-8")
    (tmp_path / "bench_x.py").write_text("from helper import gone\n", encoding="utf-8")
    done = subprocess.run(
        [sys.executable, "-c", "import bench_x"], cwd=tmp_path, capture_output=True, text=True
    )
    assert done.returncode != 0 and "cannot import name 'gone'" in done.stderr


def test_run_all_answers_help() -> None:
    done = _python("import sys, run_all; sys.argv = ['run_all.py', '--help']; run_all.main()")
    assert "--quick" in done.stdout, done.stderr[-3000:]
