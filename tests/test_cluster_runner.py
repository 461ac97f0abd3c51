"""The cluster runner itself: results in the order of the chunks whatever order they
finish in, at most a window of chunks in flight, a chunk's error raised as itself with
the rest cancelled, a consumer that stops early leaving nothing running, a killed worker
changing nothing, and the chunk sizes."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from ehsd.compute.cluster import (
    CHUNK_BYTES,
    ClusterSpec,
    InProcess,
    Runner,
    chunk_size,
    runner,
)
from ehsd.errors import ConfigError, ParameterError

# slow: most tests start or use a local Dask cluster of worker processes
pytestmark = pytest.mark.slow


def _slow_square(x: int) -> int:
    """Later items finish first (the order of completion is the reverse of the items')."""
    time.sleep(0.02 * ((7 - x) % 8))
    return x * x


def _fails_at_three(x: int) -> int:
    if x == 3:
        raise ParameterError("x", x, "not 3")
    time.sleep(0.2)
    return x


def _sleepy(x: int) -> int:
    time.sleep(0.3)
    return x


def test_results_come_in_the_order_of_the_items(dask_cluster: ClusterSpec) -> None:
    finished: list[int] = []
    with runner(dask_cluster) as where:
        got = list(where.map(_slow_square, range(24), done=finished.append))
    assert got == [x * x for x in range(24)]
    assert sorted(finished) == list(range(24))
    assert finished != sorted(finished)  # they did finish out of order


def test_in_process_is_the_same_generator() -> None:
    finished: list[int] = []
    assert list(InProcess().map(_slow_square, range(5), done=finished.append)) == [
        0,
        1,
        4,
        9,
        16,
    ]
    assert finished == [0, 1, 2, 3, 4]


def test_at_most_a_window_of_chunks_is_in_flight(dask_cluster: ClusterSpec) -> None:
    """The client pulls the items as it submits them: a generator of 10⁶ items is not
    read ahead beyond the window."""
    taken: list[int] = []

    def items() -> object:
        for i in range(10**6):
            taken.append(i)
            yield i

    with runner(dask_cluster) as where:
        results = where.map(_slow_square, items())  # type: ignore[arg-type]
        first = [next(results) for _ in range(3)]
        assert first == [0, 1, 4]
        assert len(taken) <= where.window + 3
        results.close()  # type: ignore[attr-defined]


def test_a_chunks_error_is_raised_as_itself_and_the_rest_cancelled(
    dask_cluster: ClusterSpec,
) -> None:
    with runner(dask_cluster) as where:
        client = where.client  # type: ignore[attr-defined]
        with pytest.raises(ParameterError, match="x = 3: expected not 3"):
            list(where.map(_fails_at_three, range(40), name="failing"))
        _wait_until_no_tasks(client, "failing")


def test_a_consumer_that_stops_early_leaves_nothing_running(dask_cluster: ClusterSpec) -> None:
    with runner(dask_cluster) as where:
        client = where.client  # type: ignore[attr-defined]
        results = where.map(_sleepy, range(100), name="stopped")
        assert next(results) == 0
        results.close()  # type: ignore[attr-defined]
        _wait_until_no_tasks(client, "stopped")


def _wait_until_no_tasks(client: object, prefix: str) -> None:
    def count(dask_scheduler: object) -> int:
        tasks = dask_scheduler.tasks  # type: ignore[attr-defined]
        return sum(1 for key in tasks if str(key).startswith(prefix))

    deadline = time.monotonic() + 20
    while client.run_on_scheduler(count) and time.monotonic() < deadline:  # type: ignore[attr-defined]
        time.sleep(0.1)
    assert client.run_on_scheduler(count) == 0  # type: ignore[attr-defined]


def test_a_killed_worker_changes_nothing() -> None:
    """One of two workers killed while the chunks run: the scheduler runs its chunks on
    the other (and on the one the nanny starts in its place); the results are the same."""
    killed: list[int] = []
    with runner(ClusterSpec(workers=2)) as where:
        client = where.client  # type: ignore[attr-defined]
        pids = sorted(client.run(os.getpid).values())

        def kill_once(i: int) -> None:
            if not killed:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])

        got = list(where.map(_sleepy, range(12), done=kill_once))
    assert killed
    assert got == list(range(12))


# A worker that logs an error (with its traceback) once its run is shutting down, as a
# heartbeat does that reaches a scheduler already gone when the machine is loaded; and one
# error while the run goes on, which the user does see (quiet=False).  The thread is not a
# daemon: the worker process waits for it; it writes the marker once it has logged.
_LATE_LOG = """
import logging, pathlib, sys, threading, time
from ehsd.compute.cluster import ClusterSpec, runner

marker, how = pathlib.Path(sys.argv[1]), sys.argv[2]

def plant(dask_worker):
    from distributed.core import Status

    def late():
        while dask_worker.status in (Status.init, Status.running):
            time.sleep(0.01)
        try:
            raise TimeoutError("Timed out during handshake while connecting")
        except OSError:
            log = logging.getLogger("distributed.worker")
            log.exception("Failed to communicate with scheduler during heartbeat.")
        marker.write_text("logged")

    threading.Thread(target=late, name="late-heartbeat").start()
    logging.getLogger("distributed.worker").error("an error while the run goes on")
    return True

try:
    with runner(ClusterSpec(workers=1), quiet=False) as where:
        where.client.run(plant)
        if how == "interrupt":
            raise KeyboardInterrupt
except KeyboardInterrupt:
    print("interrupted", file=sys.stderr)
"""


@pytest.mark.parametrize("how", ["interrupt", "end"])
def test_a_worker_says_nothing_once_the_run_shuts_down(tmp_path: Path, how: str) -> None:
    """Whatever a local worker logs once the run ends (interrupted, or done) does not
    reach stderr, even at ERROR with a traceback, as the heartbeat failure does (issue:
    on a loaded machine a worker's "Failed to communicate with scheduler during
    heartbeat ... TimeoutError" came after ``ehsd: interrupted``); an error while the
    run goes on does (not quiet)."""
    import subprocess
    import sys

    marker = tmp_path / "logged"
    done = subprocess.run(
        [sys.executable, "-c", _LATE_LOG, str(marker), how],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert marker.read_text() == "logged"  # the late error was logged, in the worker
    assert "an error while the run goes on" in done.stderr
    assert "heartbeat" not in done.stderr and "Traceback" not in done.stderr, done.stderr
    if how == "interrupt":
        assert done.stderr.splitlines()[-1] == "interrupted", done.stderr


def test_chunk_sizes() -> None:
    here = InProcess()
    assert chunk_size(10**7, 2048, here, block=8192, base=8192) == 8192

    class Cluster(Runner):
        in_process = False
        slots = 8
        chunk_bytes = CHUNK_BYTES

    there = Cluster()
    # by memory: 256 MB / 2 kB = 131072 designs, a whole number of blocks
    assert chunk_size(10**9, 2048, there, block=8192) == 131072
    # by balance: every slot gets about 4 chunks
    assert chunk_size(10**6, 2048, there, block=8192) == 24576
    # never below one block, and a whole number of them
    assert chunk_size(10, 2048, there, block=8192) == 8192
    for total in (1, 8191, 8193, 10**5, 3 * 10**6 + 7):
        size = chunk_size(total, 300.0, there, block=1000)
        assert size % 1000 == 0 and size >= 1000


def test_a_spec_needs_a_scheduler_or_workers() -> None:
    with pytest.raises(ConfigError, match="scheduler address or a number of workers"):
        ClusterSpec()
    with pytest.raises(ConfigError, match="--workers = 0"):
        ClusterSpec(workers=0)
    assert ClusterSpec(workers=1).describe() == "1 local worker"
    assert ClusterSpec(scheduler="tcp://a:1").describe() == "scheduler tcp://a:1"


# ------------------------------------------------------------ what answers at the address


@pytest.fixture
def short_timeout(monkeypatch: pytest.MonkeyPatch) -> float:
    from ehsd.compute import cluster

    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT", 2.0)
    return 2.0


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.parametrize("server", ["http", "junk"])
def test_something_else_at_the_address_is_one_line_in_bounded_time(
    short_timeout: float, server: str
) -> None:
    """A web server (accepts, never speaks Dask: the handshake would wait forever) or a
    server that answers garbage (distributed reads a length of 3 EiB from it): one
    ConfigError line within the timeout and the handshake's few seconds."""
    import subprocess
    import sys

    port = _free_port()
    code = {
        "http": f"import http.server as h; h.test(h.SimpleHTTPRequestHandler, port={port}, "
        "bind='127.0.0.1')",
        "junk": "import socket\n"
        f"s = socket.socket(); s.bind(('127.0.0.1', {port})); s.listen()\n"
        "while True:\n"
        "    c, _ = s.accept(); c.sendall(b'HTTP/1.1 400 Bad Request\\r\\n\\r\\n' * 64)\n",
    }[server]
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        time.sleep(1.0)
        start = time.monotonic()
        with (
            pytest.raises(ConfigError) as info,
            runner(ClusterSpec(scheduler=f"tcp://127.0.0.1:{port}")),
        ):
            pass
        took = time.monotonic() - start
    finally:
        proc.kill()
        proc.wait()
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"--scheduler = 'tcp://127.0.0.1:{port}': no Dask scheduler")
    assert took < short_timeout + 5.0 + 3.0


def test_a_scheduler_without_workers_is_one_line(short_timeout: float) -> None:
    import logging

    from distributed import LocalCluster

    empty = LocalCluster(
        n_workers=0, processes=False, dashboard_address=":0", silence_logs=logging.ERROR
    )
    try:
        with (
            pytest.raises(ConfigError, match="the scheduler has no workers"),
            runner(
                ClusterSpec(
                    scheduler=empty.scheduler_address, source="drive.toml: compute.scheduler"
                )
            ),
        ):
            pass
    finally:
        empty.close()


def test_the_error_names_where_the_cluster_was_asked_for() -> None:
    with pytest.raises(ConfigError, match=r"^drive.toml: compute.workers = 0: expected"):
        ClusterSpec(workers=0, source="drive.toml: compute.workers")


def test_workers_of_another_version_are_one_line(
    dask_cluster: ClusterSpec, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The client's version against the workers' (each reads its own installation)."""
    from ehsd.compute import cluster

    monkeypatch.setattr(cluster, "_version", lambda: "9.9.9")
    with (
        pytest.raises(ConfigError, match=r"workers run ehsd \S+, this client 9\.9\.9"),
        runner(dask_cluster),
    ):
        pass
