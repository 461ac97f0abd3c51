"""A study killed with SIGKILL while it writes its report: the next run removes the
staging folder it left (``DIR.tmp-…``), and leaves alone that of a run still going.

The report's figures are drawn by forked helper processes (``ehsd.report.parallel``):
a helper outlives a parent killed with SIGKILL unless told otherwise, and it inherits
the parent's lock on the staging folder's marker.  The helper is stopped (SIGSTOP) here
before the parent is killed, so that a helper which would outlive its parent holds the
lock for the whole test rather than for the few seconds of its drawing.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import run

from ehsd.report import files as _files

SRC = Path(__file__).resolve().parents[1] / "src"

STUDY = """\
[study]
map_k = [1, 6, 12]
map_T = ["0 s", "0.2 s", 12]
t_in_points = 5
sample_points = 5
"""

# a real `ehsd study`, with the report's helpers forced on (they depend on the load)
CHILD = """\
import sys
import ehsd.report.study as study
study.spare_core = lambda: True
from ehsd.cli import main
sys.exit(main(["study", sys.argv[1], "-o", sys.argv[2], "-q"]))
"""

HOLDER = """\
import sys, time
from pathlib import Path
from ehsd.report.files import staging
with staging(Path(sys.argv[1])) as tmp:
    print(tmp, flush=True)
    time.sleep(600)
"""


def _children(pid: int) -> list[int]:
    out = subprocess.run(
        ["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True, check=False
    ).stdout
    return [int(p) for p in out.split()]


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork helpers and /proc")
@pytest.mark.slow
def test_a_study_killed_mid_report_leaves_staging_the_next_run_removes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "s.toml").write_text(STUDY, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("EHSD_DEBUG", raising=False)
    env = dict(os.environ, PYTHONPATH=str(SRC))
    helpers: list[int] = []
    with (
        subprocess.Popen([sys.executable, "-c", CHILD, "s.toml", "out"], env=env) as study,
        subprocess.Popen(
            [sys.executable, "-c", HOLDER, str(tmp_path / "out")],
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        ) as holder,
    ):
        try:
            assert holder.stdout is not None
            live = Path(holder.stdout.readline().strip())  # another run, still going
            deadline = time.monotonic() + 600
            while not helpers and study.poll() is None and time.monotonic() < deadline:
                helpers = _children(study.pid)  # the report's helpers: drawing
                time.sleep(0.01)
            assert helpers, "the study ended before its report forked helpers"
            staged = [p for p in tmp_path.glob("out.tmp-*") if p != live]
            assert len(staged) == 1 and (staged[0] / _files.MARKER).is_file()
            for pid in helpers:
                os.kill(pid, signal.SIGSTOP)
            assert _files.clean_stale(tmp_path / "out") == []  # both runs alive
            study.kill()  # SIGKILL: nothing of the run cleans up
            study.wait()
            assert staged[0].is_dir()
            status, _, err = run(capsys, "study", "s.toml", "-o", "out", "-q")
            assert status == 0, err
            assert not staged[0].exists()  # the killed run's staging: removed
            assert live.is_dir()  # the live run's: left alone
            assert (tmp_path / "out" / "summary.json").is_file()
            for pid in helpers:  # a helper does not outlive its killed parent
                for _ in range(500):
                    if not _alive(pid):
                        break
                    time.sleep(0.01)
                assert not _alive(pid)
        finally:
            for pid in helpers:
                if _alive(pid):
                    os.kill(pid, signal.SIGKILL)
            holder.kill()
