"""Where the compiled kernels are cached, and the compile hook every kernel is made by.

The kernels of :mod:`ehsd.compute` are compiled by numba on their first call and
cached on disk (``cache=True``), so the compile (about a minute) is paid once per
installation.  numba caches next to the source (``__pycache__``) when it can write there;
an installation that cannot (a read-only site-packages) would fall back to numba's own
user-wide directory, and with no writable home either, ``import`` would fail with
``RuntimeError: cannot cache function ...: no locator available``.  This module, imported
by every kernel module before it defines a kernel, chooses the directory once
(:func:`cache_directory`):

1. ``NUMBA_CACHE_DIR`` when the user has set it (left as it is);
2. the package's ``__pycache__``, when writable (numba's default, nothing to set);
3. ``$XDG_CACHE_HOME/ehsd/numba``, else ``~/.cache/ehsd/numba``;
4. ``<tmp>/ehsd-<uid>/numba`` (private to the user), else a fresh temporary directory;
5. none: the kernels are compiled without a cache, in every process, but they run.

For 3 and 4 it sets ``NUMBA_CACHE_DIR`` (numba reads it then for every cached function of
the process).  Nothing here imports numba before a kernel is defined, so that
``import ehsd`` and the command line's ``--help`` stay fast; :func:`on_compile` lets the
command line say that a first run compiles, and :func:`dispatchers` lists the kernels
made so far.  This module imports no kernel: compiling them all up front (``ehsd
warmup``) is :func:`ehsd.compute.warmup.compile_all`.

numba invalidates a kernel's cache only when the kernel's own file changes, but a kernel
carries the code of the kernels it calls from other files; :func:`clear_stale` removes
every cached kernel of :mod:`ehsd.compute` when any of its modules has changed.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import stat
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any, TypeVar

__all__ = [
    "CACHE_DIR",
    "CACHE_SOURCE",
    "LINEAR_KERNELS",
    "OMP_WAIT_POLICY",
    "STAMP",
    "UNCOUNTED",
    "cache_directory",
    "clear_stale",
    "compiled_signatures",
    "dispatchers",
    "njit",
    "on_compile",
    "sources_digest",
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


#: The file in the cache directory that holds :func:`sources_digest` of the sources the
#: cached kernels were compiled from.
STAMP = "ehsd-kernel-sources.sha256"

#: The package whose modules the kernels are compiled from (``ehsd.compute``).
_SOURCES = Path(__file__).resolve().parent


def sources_digest(root: Path) -> str:
    """The SHA-256 of every Python module under ``root``: their paths and contents."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def clear_stale(root: Path, directory: Path, *, in_tree: bool) -> bool:
    """Delete the cached kernels of the modules under ``root`` when any of those modules
    has changed since they were cached; returns whether it did.

    numba keys a kernel's cache on its own file's time stamp and size only, yet a kernel
    carries the compiled code of the kernels it calls, and inlines others, from other
    files: after an edit of ``linalg.py`` the cached step kernel would still run the old
    algebra.  The digest of all the modules (:func:`sources_digest`) is kept in
    ``directory`` (:data:`STAMP`); when it differs (or is missing) every cache file of
    those modules is removed, so they compile afresh.  ``in_tree``: numba caches next
    to each source (``__pycache__``), else in ``directory`` under folders named after
    the source's folder (numba's ``<folder>_<hash>``).  Files that cannot be removed or
    written are left: the check runs again next time.
    """
    stamp = directory / STAMP
    now = sources_digest(root)
    with contextlib.suppress(OSError):
        if stamp.read_text(encoding="ascii").strip() == now:
            return False
    for source in root.rglob("*.py"):
        if in_tree:
            places = [source.parent / "__pycache__"]
        else:
            places = list(directory.glob(f"{source.parent.name}_*"))
        for place in places:
            for cached in (
                *place.glob(f"{source.stem}.*.nbi"),
                *place.glob(f"{source.stem}.*.nbc"),
            ):
                with contextlib.suppress(OSError):
                    cached.unlink()
    with contextlib.suppress(OSError):
        directory.mkdir(parents=True, exist_ok=True)
        partial = directory / f"{STAMP}.{os.getpid()}.tmp"
        partial.write_text(now + "\n", encoding="ascii")
        os.replace(partial, stamp)
    return True


def _configure() -> tuple[str | None, str]:
    os.environ.setdefault("OMP_WAIT_POLICY", OMP_WAIT_POLICY)
    directory, source = cache_directory(os.environ)
    if source in ("user", "temporary"):
        assert directory is not None
        os.environ["NUMBA_CACHE_DIR"] = directory
        config: Any = sys.modules.get("numba.core.config")
        if config is not None:  # numba was imported first and has read the environment
            config.CACHE_DIR = directory
    if directory is not None:
        clear_stale(_SOURCES, Path(directory), in_tree=source == "package")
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


#: The package of the linear kernels, whose functions :func:`dispatchers` lists by their
#: own names.
LINEAR_KERNELS = "ehsd.compute.kernels"

#: Every function :func:`njit` made, by (module, name).
_kernels: dict[tuple[str, str], Any] = {}


#: A kernel's Python function.
Kernel = TypeVar("Kernel", bound=Callable[..., Any])

#: numba's option for a kernel compiled without its reference counting (NRT): the
#: stepping loops, which read their work arrays from records or take them as arguments
#: and allocate nothing.  numba counts a reference (an atomic operation) for every array
#: read from a record, every view and every array handed to a callee, in every step.
#: Measured in one process, calls interleaved with the tree before (20 rounds, 1 thread):
#: the batched step figures of the 100 × 100 grid lost 6 % to it once split into records
#: (min over min 1.063–1.068; 0.99–1.01 without, where the tree against itself gives
#: 1.00–1.01), the nonlinear step of 1,000 designs ran 1.19× (Rodas4) and 1.46×
#: (Dormand–Prince) faster without it than the kernels before, which counted.  A kernel's
#: callees are compiled the same way, so one that allocated would fail to compile rather
#: than leak; the arrays are the caller's.  (``_nrt`` is numba's own option, used by its
#: tests, though not among its documented ones.)
UNCOUNTED: dict[str, Any] = {"_nrt": False}


def njit(**options: Any) -> Callable[[Kernel], Any]:
    """:func:`numba.njit` with ``options``, with ``cache=True`` dropped when no directory
    is writable (:data:`CACHE_DIR` is None): the kernel then compiles in every process,
    but runs.  Every kernel made is listed by :func:`dispatchers`."""
    import numba

    _listen()
    if CACHE_DIR is None:
        options["cache"] = False
    made = numba.njit(**options)

    def decorate(function: Kernel) -> Any:
        """The dispatcher of ``function`` (a numba ``CPUDispatcher``), listed."""
        dispatcher = made(function)
        _kernels[(function.__module__, function.__name__)] = dispatcher
        return dispatcher

    return decorate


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
    """The compiled functions of ehsd (every function :func:`njit` made, of the modules
    imported so far: :func:`ehsd.compute.warmup.compile_all` imports them all), by name.

    A function of the linear kernels (a module of the package
    :mod:`ehsd.compute.kernels`) is listed by its own name (``step_metrics``; their
    names are unique across the package); one of any other module by the module's last
    name and its own (``_nonlinear_kernel.integrate``, ``_sampled_kernel.sampled_metrics``),
    whose private helpers may share names with the linear kernels'.
    """
    found: dict[str, Any] = {}
    for (module, name), function in _kernels.items():
        if module.startswith(LINEAR_KERNELS + "."):
            found[name] = function
        else:
            found[f"{module.rpartition('.')[2]}.{name}"] = function
    return found


def compiled_signatures() -> dict[str, frozenset[str]]:
    """The signatures each kernel is compiled (or loaded from the cache) for, by name."""
    return {n: frozenset(map(str, f.signatures)) for n, f in dispatchers().items()}
