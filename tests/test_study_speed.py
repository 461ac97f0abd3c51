"""The study's figures drawn by helper processes (:mod:`ehsd.report.parallel`, used by
:func:`ehsd.report.study.write_study`): the same files as drawn in the calling process,
a helper that fails or dies is replaced by the caller (which then raises any error
itself), and Ctrl-C ends the command and its helpers with one line.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

import ehsd
from ehsd.report import parallel as _parallel
from ehsd.report import study as _report
from ehsd.report.figures import rendering as _figures

SRC = Path(__file__).resolve().parents[1] / "src"

pytestmark = [
    pytest.mark.slow,  # slow: whole studies, with helper processes
    pytest.mark.skipif(_parallel.cores() < 2, reason="helpers need 2 cores (Linux)"),
]

SMALL = """[study]
k_family = [1, 3, 6]
T_family = [0.01, 0.04, 0.2]
t_in_points = 9
map_k = [1, 6, 12]
map_T = [0, 0.2, 12]
samples = 301
"""


@pytest.fixture(scope="module")
def study() -> Any:
    settings = ehsd.StudySettings(
        k_family=(1.0, 3.0, 6.0),
        T_family=(0.01, 0.04, 0.2),
        t_in_points=9,
        map_k=(1.0, 6.0, 12),
        map_T=(0.0, 0.2, 12),
        samples=301,
    )
    return ehsd.run_study(ehsd.preset("paper"), ehsd.RealPD(k=6, T=0.04), settings=settings)


def _files(target: Path) -> dict[str, bytes]:
    """Every file but the page (which shows the run's timings and date)."""
    return {
        str(p.relative_to(target)): p.read_bytes()
        for p in target.rglob("*")
        if p.is_file() and p.name != "report.html"
    }


@pytest.fixture(scope="module")
def serial(study: Any, tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    target = tmp_path_factory.mktemp("serial") / "out"
    _report.write_study(study, target, parallel=False)
    return _files(target)


def test_helpers_write_the_same_files(
    study: Any, serial: dict[str, bytes], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    caller = os.getpid()
    here: list[int] = []
    real = _figures.render_formats

    def counted(*args: Any, **kwargs: Any) -> dict[str, bytes]:
        if os.getpid() == caller:
            here.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(_figures, "render_formats", counted)
    _report.write_study(study, tmp_path / "a", parallel=True)
    assert _files(tmp_path / "a") == serial
    assert here == []  # every figure drawn by the helpers
    page = (tmp_path / "a" / "report.html").read_text(encoding="utf-8")
    assert page.count("data:image/png;base64,") == len(_report.figure_names(study))


def test_a_failing_helper_is_replaced_by_the_caller(
    study: Any, serial: dict[str, bytes], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    caller = os.getpid()
    real = _figures.render_formats

    def only_here(*args: Any, **kwargs: Any) -> dict[str, bytes]:
        if os.getpid() != caller:
            raise RuntimeError("helper on fire")
        return real(*args, **kwargs)

    monkeypatch.setattr(_figures, "render_formats", only_here)
    _report.write_study(study, tmp_path / "out", parallel=True)
    assert _files(tmp_path / "out") == serial


def test_a_helper_that_dies_is_replaced_by_the_caller(
    study: Any, serial: dict[str, bytes], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    caller = os.getpid()
    real = _figures.render_formats

    def die_there(*args: Any, **kwargs: Any) -> dict[str, bytes]:
        if os.getpid() != caller:
            os._exit(3)
        return real(*args, **kwargs)

    monkeypatch.setattr(_figures, "render_formats", die_there)
    _report.write_study(study, tmp_path / "out", parallel=True)
    assert _files(tmp_path / "out") == serial


def test_an_error_in_the_figures_is_raised_by_the_caller(
    study: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken(*args: Any, **kwargs: Any) -> dict[str, bytes]:
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(_figures, "render_formats", broken)
    with pytest.raises(RuntimeError, match="disk on fire"):
        _report.write_study(study, tmp_path / "out", parallel=True)
    assert not (tmp_path / "out").exists()
    assert list(tmp_path.iterdir()) == []


def test_a_helper_does_its_work_and_reports_failure() -> None:
    with _parallel.Helper(lambda: divmod(7, 2)) as helper:
        assert helper.result() == (True, (3, 1))
    assert not helper._process.is_alive()
    with _parallel.Helper(lambda: 1 / 0) as helper:
        assert helper.result() == (False, None)
    with _parallel.Helper(lambda: lambda: 1) as helper:  # a result that cannot be sent
        assert helper.result() == (False, None)
    with _parallel.Helper(lambda: os._exit(1)) as helper:
        assert helper.result() == (False, None)
    with _parallel.Helper(lambda: time.sleep(60)) as helper:
        pass  # ended at once, not waited for
    assert not helper._process.is_alive()


@pytest.mark.parametrize("whom", ["process", "group"])
def test_ctrl_c_ends_the_study_and_its_helpers(tmp_path: Path, whom: str) -> None:
    (tmp_path / "small.toml").write_text(SMALL, encoding="utf-8")
    env = {k: v for k, v in os.environ.items() if k != "EHSD_DEBUG"}
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), *filter(None, [env.get("PYTHONPATH")])])
    code = (  # the helpers used whatever the machine's load
        "import sys\n"
        "from ehsd.report import study\n"
        "study.spare_core = lambda: True\n"
        "from ehsd.cli import main\n"
        "sys.exit(main(['study', 'small.toml', '-o', 'out']))\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's job
    )
    try:
        deadline = time.monotonic() + 120
        # Ctrl-C while the helpers draw
        while len(_group(proc.pid)) < 3 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        assert proc.poll() is None and len(_group(proc.pid)) >= 3
        if whom == "group":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert (proc.returncode, out, err) == (130, "", "ehsd: interrupted\n")
    deadline = time.monotonic() + 10
    while _group(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _group(proc.pid) == []  # no helper left behind
    assert sorted(p.name for p in tmp_path.iterdir()) == ["small.toml"]


def _group(pgid: int) -> list[int]:
    """The live (not zombie) processes of a process group."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            found.append(int(entry.name))
    return found
