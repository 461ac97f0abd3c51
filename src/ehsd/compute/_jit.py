"""Where the compiled kernels are cached, the compile hook, and the warm-up.

The kernels of :mod:`ehsd.compute.kernels` are compiled by numba on their first call and
cached on disk (``cache=True``), so the compile (about a minute) is paid once per
installation.  numba caches next to the source (``__pycache__``) when it can write there;
an installation that cannot (a read-only site-packages) would fall back to numba's own
user-wide directory, and with no writable home either, ``import`` would fail with
``RuntimeError: cannot cache function ...: no locator available``.  This module, imported
by :mod:`ehsd.compute.kernels` before it defines a kernel, chooses the directory once
(:func:`cache_directory`):

1. ``NUMBA_CACHE_DIR`` when the user has set it (left as it is);
2. the package's ``__pycache__``, when writable (numba's default, nothing to set);
3. ``$XDG_CACHE_HOME/ehsd/numba``, else ``~/.cache/ehsd/numba``;
4. ``<tmp>/ehsd-<uid>/numba`` (private to the user), else a fresh temporary directory;
5. none: the kernels are compiled without a cache, in every process, but they run.

For 3 and 4 it sets ``NUMBA_CACHE_DIR`` (numba reads it then for every cached function of
the process).  Nothing here imports numba before a kernel is defined, so that
``import ehsd`` and the command line's ``--help`` stay fast; :func:`on_compile` lets the
command line say that a first run compiles, and :func:`compile_all` compiles everything
up front (``ehsd warmup``).
"""

from __future__ import annotations

import contextlib
import os
import stat
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

__all__ = [
    "CACHE_DIR",
    "CACHE_SOURCE",
    "OMP_WAIT_POLICY",
    "cache_directory",
    "compile_all",
    "compiled_signatures",
    "dispatchers",
    "njit",
    "on_compile",
]

#: The directory of the package's own cache (numba's in-tree default).
_PACKAGE_CACHE = Path(__file__).resolve().parent / "__pycache__"


def _writable(path: Path) -> bool:
    """Whether ``path`` exists or can be made, and a file can be written in it (the test
    numba itself makes before it caches there)."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def _private(path: Path) -> bool:
    """Whether ``path`` is a directory of this user that no one else can write: cached
    machine code is executed, so a shared temporary directory must not be taken over."""
    try:
        path.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = path.lstat()
    except OSError:
        return False
    mine = not hasattr(os, "getuid") or info.st_uid == os.getuid()
    return stat.S_ISDIR(info.st_mode) and mine and not info.st_mode & (stat.S_IWGRP | stat.S_IWOTH)


def _user_cache(environ: Mapping[str, str]) -> Path | None:
    xdg = environ.get("XDG_CACHE_HOME", "")
    if os.path.isabs(xdg):
        return Path(xdg) / "ehsd" / "numba"
    home = environ.get("HOME") or None
    try:
        base = Path(home) if home is not None else Path.home()
    except (RuntimeError, KeyError):  # no home directory at all
        return None
    return base / ".cache" / "ehsd" / "numba"


def _temporary() -> Iterator[Path]:
    try:
        tmp = Path(tempfile.gettempdir())
    except OSError:  # "No usable temporary directory found"
        return
    uid = os.getuid() if hasattr(os, "getuid") else os.getpid()
    shared = tmp / f"ehsd-{uid}"
    if _private(shared):
        yield shared / "numba"
    with contextlib.suppress(OSError):
        yield Path(tempfile.mkdtemp(prefix="ehsd-numba-"))


def cache_directory(
    environ: Mapping[str, str],
    *,
    package: Path = _PACKAGE_CACHE,
    writable: Callable[[Path], bool] = _writable,
    temporary: Callable[[], Iterable[Path]] = _temporary,
) -> tuple[str | None, str]:
    """The directory of the kernels' cache, and where it comes from.

    Parameters
    ----------
    environ : mapping
        The environment (``os.environ``): ``NUMBA_CACHE_DIR``, ``XDG_CACHE_HOME``,
        ``HOME``.
    package : Path
        The package's own cache directory (numba's default).
    writable : callable
        Whether a directory can be written (made if missing).
    temporary : callable
        The temporary directories to try, in order (made on demand).

    Returns
    -------
    directory : str or None
        The directory, or None when nothing is writable (no cache).
    source : str
        ``"NUMBA_CACHE_DIR"``, ``"package"``, ``"user"``, ``"temporary"`` or ``"none"``.

    Examples
    --------
    >>> cache_directory({"NUMBA_CACHE_DIR": "/srv/cache"})
    ('/srv/cache', 'NUMBA_CACHE_DIR')
    >>> cache_directory({"HOME": "/home/a"}, package=Path("/usr/lib/ehsd/__pycache__"),
    ...                 writable=lambda p: str(p).startswith("/home"))
    ('/home/a/.cache/ehsd/numba', 'user')
    """
    given = environ.get("NUMBA_CACHE_DIR", "")
    if given:
        return given, "NUMBA_CACHE_DIR"
    if writable(package):
        return str(package), "package"
    user = _user_cache(environ)
    if user is not None and writable(user):
        return str(user), "user"
    for candidate in temporary():
        if writable(candidate):
            return str(candidate), "temporary"
    return None, "none"


#: How OpenMP's threads wait between parallel kernels, unless the user has chosen
#: (``OMP_WAIT_POLICY``): asleep.  By default they spin for a while after each kernel; on
#: a machine whose cores are busy the spinning thread holds a core the next kernel's other
#: thread waits for, and a call on a few designs took 8–16 ms instead of 0.4 ms
#: (``benchmarks/bench_small_batch.py`` at load 4 on 2 cores).  Asleep, a thread costs a
#: wake-up (tens of µs) per kernel call.  Read by the OpenMP library when numba first
#: starts its threads, so it is set before any kernel runs.
OMP_WAIT_POLICY = "PASSIVE"


def _configure() -> tuple[str | None, str]:
    os.environ.setdefault("OMP_WAIT_POLICY", OMP_WAIT_POLICY)
    directory, source = cache_directory(os.environ)
    if source in ("user", "temporary"):
        assert directory is not None
        os.environ["NUMBA_CACHE_DIR"] = directory
        config: Any = sys.modules.get("numba.core.config")
        if config is not None:  # numba was imported first and has read the environment
            config.CACHE_DIR = directory
    return directory, source


#: The directory of the kernels' cache (None: no writable place, the kernels are not cached).
#: Chosen once, when this module is imported.
CACHE_DIR: str | None
#: Where :data:`CACHE_DIR` comes from (see :func:`cache_directory`).
CACHE_SOURCE: str
CACHE_DIR, CACHE_SOURCE = _configure()

_hooks: list[Callable[[], None]] = []
_listening = False


def _listen() -> None:
    """Report the compiles of ehsd's kernels (numba's ``numba:compile`` event, which a
    kernel loaded from the cache does not raise) to the hooks of :func:`on_compile`."""
    global _listening
    if _listening:
        return
    from numba.core import event

    class _Listener(event.Listener):
        def on_start(self, ev: Any) -> None:
            function = getattr(ev.data.get("dispatcher"), "py_func", None)
            if getattr(function, "__module__", "").startswith("ehsd.") and _hooks:
                for hook in list(_hooks):
                    hook()

        def on_end(self, ev: Any) -> None:
            pass

    event.register("numba:compile", _Listener())  # type: ignore[no-untyped-call]
    _listening = True


def njit(*args: Any, **options: Any) -> Any:
    """:func:`numba.njit`, with ``cache=True`` dropped when no directory is writable
    (:data:`CACHE_DIR` is None): the kernel then compiles in every process, but runs."""
    import numba

    _listen()
    if CACHE_DIR is None:
        options["cache"] = False
    return numba.njit(*args, **options)


@contextlib.contextmanager
def on_compile(callback: Callable[[], None]) -> Iterator[None]:
    """Call ``callback()`` once if a kernel of ehsd starts compiling inside the block.

    A kernel loaded from the cache does not count; nothing is imported here, so a block
    that computes nothing costs nothing.

    Examples
    --------
    >>> with on_compile(lambda: print("compiling")):
    ...     pass
    """
    called = False

    def once() -> None:
        nonlocal called
        if not called:
            called = True
            callback()

    _hooks.append(once)
    try:
        yield
    finally:
        _hooks.remove(once)


def dispatchers() -> dict[str, Any]:
    """The compiled functions of :mod:`ehsd.compute.kernels`, by name, and those of the
    nonlinear drive's :mod:`ehsd.compute._nonlinear_kernel` and of the digital link's
    :mod:`ehsd.compute._sampled_kernel`, by ``_nonlinear_kernel.name`` and
    ``_sampled_kernel.name`` (their private helpers share names with the linear kernels'
    own; the helpers the sampled kernel imports from :mod:`ehsd.compute.kernels` are
    listed once, under their own name)."""
    from numba.core.registry import CPUDispatcher

    from ehsd.compute import _nonlinear_kernel, _sampled_kernel, kernels

    found = {n: f for n, f in vars(kernels).items() if isinstance(f, CPUDispatcher)}
    for module in (_nonlinear_kernel, _sampled_kernel):
        prefix = module.__name__.rpartition(".")[2]
        found.update(
            (f"{prefix}.{n}", f)
            for n, f in vars(module).items()
            if isinstance(f, CPUDispatcher) and f.py_func.__module__ == module.__name__
        )
    return found


def compiled_signatures() -> dict[str, frozenset[str]]:
    """The signatures each kernel is compiled (or loaded from the cache) for, by name."""
    return {n: frozenset(map(str, f.signatures)) for n, f in dispatchers().items()}


def compile_all(progress: Callable[[str, int, int], None] | None = None) -> dict[str, float]:
    """Compile every kernel for the argument types the library calls it with.

    Runs each computation of :mod:`ehsd.compute` that calls a kernel on a small problem
    (the paper's drive with a real PD link and a lead-lag, a single design and a batch;
    a small nonlinear step of the physical preset ``paper``; the digital real PD link's
    figures and response), so that the compiled code
    lands in the cache (:data:`CACHE_DIR`) and a later run only loads it.  Kernels
    already in the cache load in a moment.

    Parameters
    ----------
    progress : callable, optional
        Called as ``progress(stage, done, total)`` before each stage.

    Returns
    -------
    dict
        The wall time of each stage [s].
    """
    import numpy as np

    from ehsd.compute.frequency import margins
    from ehsd.compute.nonlinear import nonlinear_step
    from ehsd.compute.quality import following_error, step_quality
    from ehsd.compute.sampled import sampled_step_quality, sampled_step_response
    from ehsd.compute.simulation import step_response
    from ehsd.compute.stability import stability_limit
    from ehsd.model.links import LeadLag, RealPD
    from ehsd.model.parameters import preset
    from ehsd.model.physical import physical_preset

    drive = preset("paper")
    # a batch large enough for the parallel kernels (smaller ones run serially)
    batch = RealPD(k=np.linspace(2.0, 6.0, 16), T=np.linspace(0.0, 0.04, 16))
    stages: dict[str, Callable[[], object]] = {
        "step figures": lambda: (
            step_quality(drive, RealPD(k=6.0, T=0.04)),
            step_quality(drive, batch),
            step_quality(drive, LeadLag(k=2.0, T_1=0.05, T_2=0.005)),
        ),
        "step response": lambda: step_response(drive, RealPD(k=6.0, T=0.04)),
        "stability limit": lambda: stability_limit(drive, "real-pd", "T", {"k": 6.0}),
        "margins": lambda: margins(drive, batch),
        "ramp error": lambda: following_error(drive, batch, rate=1.0),
        # one signature serves every link, span, load and sampling (simulate --nonlinear)
        "nonlinear step": lambda: [
            nonlinear_step(
                physical_preset("paper"), RealPD(k=6.0, T=0.04), 0.27, samples=3, method=method
            )
            for method in ("rosenbrock", "dopri5")
        ],
        "digital link": lambda: (
            sampled_step_quality(drive, RealPD(k=6.0, T=0.04, T_in=1.17e-4), sample_time=1e-4),
            sampled_step_response(
                drive,
                RealPD(k=6.0, T=0.04, T_in=1.17e-4),
                np.linspace(0.0, 1e-3, 3),
                sample_time=1e-4,
            ),
        ),
    }
    timings: dict[str, float] = {}
    for done, (stage, run) in enumerate(stages.items()):
        if progress is not None:
            progress(stage, done, len(stages))
        start = time.perf_counter()
        run()
        timings[stage] = time.perf_counter() - start
    if progress is not None:
        progress("done", len(stages), len(stages))
    return timings
