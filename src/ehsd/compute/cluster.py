"""Where a large study runs: in this process, or on a Dask cluster.

A sweep of 10⁷ designs or a Monte Carlo check of 10⁷ drives is a long list of
independent chunks.  :class:`Runner` runs such a list: :class:`InProcess` one chunk
after the other (what ehsd does without a cluster, with no import of dask), and
:class:`DaskRunner` on the workers of a ``dask.distributed`` scheduler — an existing one
(:attr:`ClusterSpec.scheduler`, ``tcp://host:8786``) or a :class:`~distributed.LocalCluster`
of worker processes started for the run (:attr:`ClusterSpec.workers`).

Both give the chunks' results **in the order of the chunks**, so whatever a command
reduces from them (counts, sums, the best design, a table written chunk by chunk) is the
same in process and on a cluster: a chunk's result depends only on its own arguments
(its designs, or the block numbers of its random draws), never on the worker or on the
order in which the chunks finish.  :meth:`Runner.map` keeps at most
:attr:`Runner.window` chunks in flight, so the client holds a bounded number of
results whatever the number of chunks; a worker that dies has its chunks run again by
the scheduler (same arguments, same result); and an interrupt (Ctrl-C) cancels the
chunks still in flight before it propagates.

This module is the only one that imports dask, and only when a cluster is asked for.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import signal
import threading
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any, TypeVar

from ehsd.errors import ConfigError

__all__ = [
    "ClusterSpec",
    "DaskRunner",
    "InProcess",
    "Runner",
    "chunk_size",
    "need_dask",
    "runner",
]

T = TypeVar("T")
R = TypeVar("R")
#: What a runner calls with a chunk's index when the chunk has finished (or None).
Done = Callable[[int], None] | None

#: What a flag that needs dask says when dask is not installed.
_INSTALL = "pip install 'ehsd[distributed]'"

#: Memory a chunk may take on a worker thread [bytes], when the worker's limit is not
#: known (the chunk sizes of :func:`chunk_size`).
CHUNK_BYTES = 256 * 2**20

#: Seconds a client waits for a scheduler to answer (and then for a first worker) before
#: it gives up.
CONNECT_TIMEOUT = 10.0

#: Worker processes of a local cluster at most (``--workers``, ``[compute] workers``).
MAX_WORKERS = 1024
#: What a number of workers must be, as the error lines say it.
WORKERS_EXPECTED = f"a whole number of worker processes from 1 to {MAX_WORKERS}"


@dataclass(frozen=True)
class ClusterSpec:
    """The cluster a command was asked to run on.

    Attributes
    ----------
    scheduler
        Address of a running ``dask.distributed`` scheduler (``tcp://10.0.0.5:8786``);
        its workers need ehsd installed (the same version).
    workers
        Worker processes of a local cluster started for the run (one thread each), when
        no scheduler is given.
    """

    scheduler: str | None = None
    workers: int | None = None
    #: Where the request was written (``--scheduler``, ``compute.workers``, ...), for the
    #: error lines; by default the flag.
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if self.scheduler is None and self.workers is None:
            raise ConfigError("a cluster needs a scheduler address or a number of workers")
        if self.workers is not None and (
            isinstance(self.workers, bool)
            or not isinstance(self.workers, int)
            or not 1 <= self.workers <= MAX_WORKERS
        ):
            raise ConfigError(f"{self.flag} = {self.workers!r}: expected {WORKERS_EXPECTED}")
        if self.scheduler is not None and (
            not isinstance(self.scheduler, str)
            or not self.scheduler.strip()
            or any(c.isspace() for c in self.scheduler)
        ):
            raise ConfigError(
                f"{self.flag} = {self.scheduler!r}: expected a scheduler address, "
                "e.g. tcp://10.0.0.5:8786"
            )

    @property
    def flag(self) -> str:
        """The flag (or setting) that asked for the cluster, as error lines name it."""
        if self.source is not None:
            return self.source
        return "--scheduler" if self.scheduler is not None else "--workers"

    def describe(self) -> str:
        """One line for the progress notes: ``scheduler tcp://…`` or ``2 local workers``."""
        if self.scheduler is not None:
            return f"scheduler {self.scheduler}"
        n = self.workers
        return f"{n} local worker{'s' if n != 1 else ''}"


def need_dask(flag: str) -> None:
    """Raise a one-line :class:`~ehsd.errors.ConfigError` when ``dask.distributed`` is not
    installed (``flag`` is the option that needs it)."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise ConfigError(
            f"{flag} runs on a Dask cluster, and dask.distributed is not installed ({_INSTALL})"
        ) from None


class Runner:
    """Runs a list of independent chunks and gives their results in order."""

    #: Parallel slots (worker threads) the chunks are spread over.
    slots: int = 1
    #: Chunks in flight (submitted, not yet given back) at most.
    window: int = 1
    #: Memory a chunk may take [bytes].
    chunk_bytes: int = CHUNK_BYTES
    #: Whether the chunks run in this process.
    in_process: bool = True

    def map(
        self, fn: Callable[[T], R], items: Iterable[T], *, done: Done = None, name: str = "ehsd"
    ) -> Iterator[R]:
        """``fn(item)`` for each item, in the order of ``items``.

        ``done(i)`` is called when chunk ``i`` has finished (on a cluster possibly before
        an earlier one: progress follows the work, not the order).
        """
        raise NotImplementedError


class InProcess(Runner):
    """The chunks one after the other in this process (no dask)."""

    def map(
        self, fn: Callable[[T], R], items: Iterable[T], *, done: Done = None, name: str = "ehsd"
    ) -> Iterator[R]:
        for i, item in enumerate(items):
            result = fn(item)
            if done is not None:
                done(i)
            yield result


class DaskRunner(Runner):
    """The chunks on the workers of a ``dask.distributed`` client.

    Parameters
    ----------
    client
        A connected :class:`distributed.Client`.
    """

    in_process = False

    def __init__(self, client: Any) -> None:
        self.client = client
        self.slots = max(1, sum(int(n) for n in client.nthreads().values()))
        try:  # every worker's (a distributed without the n_workers keyword gives them all)
            info = client.scheduler_info(n_workers=-1)
        except TypeError:
            info = client.scheduler_info()
        workers = info.get("workers", {}).values()
        self.window = 4 * self.slots
        per_thread = [
            int(w["memory_limit"]) // max(1, int(w.get("nthreads", 1)))
            for w in workers
            if w.get("memory_limit")
        ]
        if per_thread:
            # a quarter of the smallest worker thread's share: the chunk's figures, its
            # workspace and what dask keeps of the results waiting to be collected
            self.chunk_bytes = min(CHUNK_BYTES, max(16 * 2**20, min(per_thread) // 4))

    def map(
        self, fn: Callable[[T], R], items: Iterable[T], *, done: Done = None, name: str = "ehsd"
    ) -> Iterator[R]:
        from distributed import as_completed

        source = enumerate(items)
        index: dict[Any, int] = {}  # future → chunk number
        ready: dict[int, Any] = {}  # finished futures not yet given back, by chunk number
        following = 0  # the chunk to give back next
        queue = as_completed()
        token = os.urandom(4).hex()

        def submit() -> bool:
            for i, item in source:
                future = self.client.submit(fn, item, key=f"{name}-{token}-{i}", pure=False)
                index[future] = i
                queue.add(future)
                return True
            return False

        try:
            while len(index) < self.window and submit():
                pass
            while index:
                if following in ready:
                    future = ready.pop(following)
                    del index[future]
                    result = future.result()  # raises the chunk's own error
                    future.release()
                    following += 1
                    submit()
                    yield result
                    continue
                future = next(queue)
                i = index[future]
                if future.status == "error":
                    future.result()  # the chunk's error, as raised on the worker
                ready[i] = future
                if done is not None:
                    done(i)
        except BaseException:  # Ctrl-C, an error in a chunk, or the consumer stopping
            pending = list(index)
            if pending:
                with contextlib.suppress(Exception):
                    self.client.cancel(pending, force=True)
            raise


def chunk_size(
    total: int, item_bytes: float, runner: Runner, *, block: int, base: int | None = None
) -> int:
    """Items per chunk: whole blocks of ``block`` items, within the runner's memory per
    chunk at ``item_bytes`` an item, and (on a cluster) small enough that every slot gets
    a few chunks.

    In process the chunk is ``base`` items (the command's own, when given).  The results
    never depend on this size: every chunk's result is a function of its items alone.

    >>> chunk_size(10**6, 2048, InProcess(), block=8192, base=8192)
    8192
    """
    if runner.in_process and base is not None:
        return base
    by_memory = max(1, int(runner.chunk_bytes // max(item_bytes, 1.0)))
    balanced = max(1, math.ceil(total / (4 * runner.slots)))
    items = min(by_memory, balanced)
    return max(block, (items // block) * block)


@contextlib.contextmanager
def runner(spec: ClusterSpec | None, *, quiet: bool = True) -> Iterator[Runner]:
    """The runner for ``spec``: in process for ``None``, else a client of the cluster
    (closed, and a local cluster shut down, on leaving).

    Raises
    ------
    ConfigError
        dask is not installed, or no scheduler answers at the address.
    """
    if spec is None:
        yield InProcess()
        return
    need_dask(spec.flag)
    with contextlib.ExitStack() as stack:
        try:
            if spec.scheduler is not None:
                client = _connect(spec)
                stack.callback(client.close)
            else:
                cluster = _local_cluster(spec, quiet)
                stack.callback(cluster.close)
                from distributed import Client

                client = Client(cluster)
                stack.callback(client.close)
                stack.callback(_silence_workers, cluster)  # first, as the run ends
            _check_workers(client, spec)
            yield DaskRunner(client)
        except BaseException:
            # an interrupt or an error ends the run: the cluster's closing words (cancelled
            # tasks, closed connections) are not the user's business
            logging.getLogger("distributed").setLevel(logging.CRITICAL)
            raise


def _connect(spec: ClusterSpec) -> Any:
    """A client of the scheduler at ``spec.scheduler``, within :data:`CONNECT_TIMEOUT`
    (plus a few seconds for the handshake) whatever answers there."""
    from distributed import Client

    box: dict[str, Any] = {}

    def connect() -> None:
        try:
            box["client"] = Client(spec.scheduler, timeout=CONNECT_TIMEOUT)
        except BaseException as exc:  # reported on the caller's thread
            box["error"] = exc

    # a thread of its own: something that accepts the connection and never answers
    # (a web server, the scheduler's dashboard port) would hold the handshake forever
    thread = threading.Thread(target=connect, name="ehsd-connect", daemon=True)
    thread.start()
    thread.join(CONNECT_TIMEOUT + 5.0)
    expected = "expected the address a running scheduler prints, e.g. tcp://10.0.0.5:8786"
    if thread.is_alive():
        raise ConfigError(
            f"{spec.flag} = {spec.scheduler!r}: no Dask scheduler answered there within "
            f"{CONNECT_TIMEOUT + 5.0:g} s; {expected}"
        )
    if "error" in box:
        exc = box["error"]
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(
            f"{spec.flag} = {spec.scheduler!r}: no Dask scheduler answered there "
            f"({type(exc).__name__}: {reason}); {expected}"
        )
    return box["client"]


def _local_cluster(spec: ClusterSpec, quiet: bool) -> Any:
    """A local cluster of ``spec.workers`` processes, one thread each.

    The worker processes are started with SIGINT ignored (they inherit it): a Ctrl-C on
    the terminal reaches the whole process group, and it is the client's to handle (it
    cancels the chunks and shuts the workers down); a worker would only print a
    traceback.  (A Ctrl-C in the second or two while they start is lost: press it again.)
    Once started (this module is their preload, :func:`dask_setup`), a SIGINT silences a
    worker instead: whatever it logs while the cluster shuts down (a heartbeat to a
    scheduler already gone, on a loaded machine) is not the user's business.
    """
    from distributed import LocalCluster

    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        return LocalCluster(
            n_workers=spec.workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # no fixed port: any free one (8787 may be taken)
            # the workers' warnings (tasks cancelled on Ctrl-C, ...) are not the user's
            # business; their errors are, unless quiet
            silence_logs=logging.CRITICAL if quiet else logging.ERROR,
            # one thread a worker: its kernels must not start threads of their own
            env={"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
            preload=[__name__],  # dask_setup, dask_teardown: silent as they shut down
        )
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)


def _silence_workers(cluster: Any) -> None:
    """Tell each worker process of the local ``cluster`` that the run ends: a SIGINT,
    which a started worker takes as "silence" (:func:`dask_setup`) and one still
    starting ignores.  A signal, not a message: a worker busy in a kernel that holds the
    GIL reads no message before it next logs, but runs the handler first."""
    for worker in list(getattr(cluster, "workers", {}).values()):
        pid = getattr(worker, "pid", None)
        if pid:
            with contextlib.suppress(OSError):  # it has just exited
                os.kill(pid, signal.SIGINT)


def dask_setup(worker: Any) -> None:
    """distributed's preload hook, run in each local worker process as it starts: from
    now on a SIGINT (a Ctrl-C on the terminal, or :func:`_silence_workers`) silences
    the process rather than being ignored."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _silence)


def dask_teardown(worker: Any) -> None:
    """distributed's preload hook, run as a local worker closes: it closes silently."""
    _silence()


def _silence(*_: object) -> None:
    """Nothing more from this (worker) process on stderr: no logging at all, and its
    file descriptor 2 on the null device (a traceback printed without logging too)."""
    logging.disable(logging.CRITICAL)
    with contextlib.suppress(OSError):
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 2)
        os.close(null)


def _check_workers(client: Any, spec: ClusterSpec) -> None:
    """Wait for a first worker, and have every worker load the kernels now, side by
    side (from numba's cache; a worker with none compiles them, as ``ehsd warmup``
    does), not in its first chunk; a worker that cannot import ehsd, or has another
    version of it, is one line."""
    mine = _version()
    where = f"{spec.flag} = {spec.scheduler!r}" if spec.scheduler else spec.flag
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT)
    except TimeoutError:
        raise ConfigError(
            f"{where}: the scheduler has no workers (none joined within "
            f"{CONNECT_TIMEOUT:g} s); start some, e.g. dask worker {spec.scheduler}"
        ) from None
    try:
        versions = client.run(_load_kernels)
    except Exception as exc:  # a worker without ehsd: the error is its import's
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(
            f"{where}: a worker cannot run ehsd ({type(exc).__name__}: {reason}); install "
            f"ehsd {mine} with its [distributed] extra where the workers run"
        ) from None
    other = sorted({v for v in versions.values() if v != mine})
    if other:
        raise ConfigError(
            f"{where}: workers run ehsd {', '.join(other)}, this client {mine}; "
            "install the same version on both"
        )


def _load_kernels() -> str:
    """Load (or compile) the compiled kernels in this process (run on each worker); the
    version of ehsd it runs."""
    from ehsd.compute.warmup import compile_all

    compile_all()
    return _version()


def _version() -> str:
    """The installed version of ehsd (its package's metadata; ``unknown`` when it runs
    from a source tree that is not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ehsd")
    except PackageNotFoundError:
        return "unknown"
