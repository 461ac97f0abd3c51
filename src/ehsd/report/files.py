"""Output files of the outer layers (CLI, figures, reports), written atomically.

A result file is either the complete new content or the old file untouched: the data go
to a temporary file in the same directory, which is flushed to disk and then renamed over
the target with :func:`os.replace` (atomic on POSIX and Windows within one file system).
A failure at any point removes the temporary file and leaves no half-written output.

A whole directory is built aside, in ``DIR.tmp-XXXX`` beside it, and swapped in at the
end.  Every directory ehsd builds holds the marker file :data:`MARKER`: a directory with
it is ehsd's own earlier output and is replaced without ``--force``; a non-empty
directory without it is someone else's and is refused.  While a run builds its staged
directory it holds a lock on the marker, and a file beside it (``.ehsd-building``,
removed when the directory is put in place) names the run's process, so the staged
directory of a run that was killed (the lock died with it, or the process it names is
gone: a forked child may hold an inherited lock a while longer) is removed at the next
run into the same DIR, and that of a run still going is left alone.  Whether a place
can be written is tried (:func:`check_writable`) before any computation.

The core never writes files; this module belongs to the layers around it.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import os
import re
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path

from ehsd.errors import OutputError

__all__ = [
    "MARKER",
    "atomic_write",
    "atomic_writer",
    "check_output_directory",
    "check_output_path",
    "check_writable",
    "clean_stale",
    "staging",
    "swap_in",
    "write_directory",
]


#: The file that marks a directory as written by ehsd (its content says so in words).
MARKER = ".ehsd-output"
_MARKER_TEXT = (
    "This directory was written by ehsd as a whole; the next run of the same command "
    "replaces it without --force.\n"
)
#: The file of a staged directory that names the run building it (pid, start time).
_OWNER_FILE = ".ehsd-building"
_OWNER = re.compile(r"^built by process (\d+) \(start (\S+)\)$", re.MULTILINE)
#: A staged directory without a marker (killed before writing it) is stale after this [s].
_UNMARKED_STALE = 600.0


def _directory(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


def check_writable(directory: str | os.PathLike[str], *, what: str = "") -> Path:
    """Check, by creating and removing an empty file in it, that ``directory`` can be
    written (permissions, a read-only file system; ``os.access`` would not see either for
    root or over some network file systems).

    Parameters
    ----------
    directory
        An existing directory.
    what
        How the user named the output (``"-o out"``, ``"--csv grid.csv"``), as the prefix
        of the message.

    Returns
    -------
    Path
        ``directory`` as a path.

    Raises
    ------
    OutputError
        ``"{what}: cannot write in '{directory}' (Permission denied)"``.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     check_writable(tmp) == Path(tmp)
    True
    """
    d = Path(directory)
    try:
        fd, probe = tempfile.mkstemp(dir=d, prefix=".ehsd-probe-")
    except OSError as exc:
        prefix = f"{what}: " if what else ""
        raise OutputError(f"{prefix}cannot write in '{d}' ({exc.strerror or exc})") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)
    return d


def check_output_path(
    path: str | os.PathLike[str], *, what: str = "", suffixes: Iterable[str] | None = None
) -> Path:
    """Check before any work is done that ``path`` can be an output file.

    Parameters
    ----------
    path
        The output file.
    what
        How the user named it (``"--csv"``), as the prefix of messages.
    suffixes
        Accepted file name endings, lower case with the dot (``(".png", ".svg")``); any if
        None.

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    OutputError
        If the name has another ending, the directory does not exist, or the path is a
        directory.

    Examples
    --------
    >>> check_output_path("out.svg", what="--plot", suffixes=(".png", ".svg")).suffix
    '.svg'
    >>> check_output_path("out.jpg", what="--plot", suffixes=(".png", ".svg"))
    Traceback (most recent call last):
    ...
    ehsd.errors.OutputError: --plot out.jpg: unsupported file type '.jpg'; expected .png or .svg
    """
    p = Path(path)
    prefix = f"{what} {p}" if what else str(p)
    if suffixes is not None:
        allowed = [s.lower() for s in suffixes]
        if p.suffix.lower() not in allowed:
            got = f"'{p.suffix}'" if p.suffix else "none"
            raise OutputError(
                f"{prefix}: unsupported file type {got}; expected {' or '.join(allowed)}"
            )
    directory = _directory(p)
    if not directory.is_dir():
        raise OutputError(f"{prefix}: cannot write file (directory '{directory}' does not exist)")
    if p.is_dir():
        raise OutputError(f"{prefix}: cannot write file (it is a directory)")
    check_writable(directory, what=prefix)
    return p


def _new_file_mode(path: Path) -> int:
    """Permissions of the result: those of the file it replaces, else 0o666 minus umask."""
    try:
        return path.stat().st_mode & 0o7777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def _write_all(fd: int, data: bytes) -> None:
    """Write every byte of ``data`` to the descriptor (``os.write`` may write less)."""
    view = memoryview(data)
    while view:
        written = os.write(fd, view)
        view = view[written:]


def atomic_write(path: str | os.PathLike[str], data: bytes | str, *, what: str = "") -> Path:
    """Replace the file ``path`` by ``data`` atomically.

    Parameters
    ----------
    path
        The output file; its directory must exist.
    data
        The complete content; ``str`` is encoded as UTF-8.
    what
        How the user named the file (``"--csv"``), as the prefix of messages.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    OutputError
        If the directory does not exist or the file cannot be written (permissions, disk
        full, ...).  A file already at ``path`` is then left as it was.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     p = atomic_write(Path(tmp) / "a.txt", "x = 1\\n")
    ...     p.read_text(), sorted(q.name for q in Path(tmp).iterdir())
    ('x = 1\\n', ['a.txt'])
    """
    with atomic_writer(path, what=what) as write:
        write(data)
    return Path(path)


@contextlib.contextmanager
def atomic_writer(
    path: str | os.PathLike[str], *, what: str = ""
) -> Iterator[Callable[[bytes | str], None]]:
    """Write the file ``path`` a part at a time, atomically: the parts go to a temporary
    file beside it, which takes the place of ``path`` when the block ends without error.

    The context yields ``write(data)`` (``str`` is encoded as UTF-8).  An error or an
    interruption in the block (a write that fails, a computation that raises, Ctrl-C)
    removes the temporary file and leaves a file already at ``path`` as it was.

    Parameters
    ----------
    path
        The output file; its directory must exist.
    what
        How the user named the file (``"--csv"``), as the prefix of messages.

    Raises
    ------
    OutputError
        If the directory does not exist or the file cannot be written; the block's own
        errors pass through unchanged.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     with atomic_writer(Path(tmp) / "a.csv") as write:
    ...         write("x\\n")
    ...         write(b"1\\n")
    ...     (Path(tmp) / "a.csv").read_text(), sorted(q.name for q in Path(tmp).iterdir())
    ('x\\n1\\n', ['a.csv'])
    """
    p = Path(path)
    prefix = f"{what} {p}" if what else str(p)
    directory = _directory(p)
    if not directory.is_dir():
        raise OutputError(f"{prefix}: cannot write file (directory '{directory}' does not exist)")

    def failed(exc: OSError) -> OutputError:
        return OutputError(f"{prefix}: cannot write file ({exc.strerror or exc})")

    mode = _new_file_mode(p)
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{p.name}.", suffix=".tmp")
    except OSError as exc:
        raise failed(exc) from None
    is_open, placed = True, False

    def write(data: bytes | str) -> None:
        try:
            _write_all(fd, data.encode("utf-8") if isinstance(data, str) else bytes(data))
        except OSError as exc:
            raise failed(exc) from None

    try:
        yield write
        try:
            os.fsync(fd)
            is_open = False
            os.close(fd)
            os.chmod(tmp, mode)
            os.replace(tmp, p)
        except OSError as exc:
            raise failed(exc) from None
        placed = True
    finally:
        if is_open:
            os.close(fd)
        if not placed:
            try:
                os.unlink(tmp)
            except OSError:
                pass


# ---------------------------------------------------------------- whole directories


def check_output_directory(
    directory: str | os.PathLike[str], *, force: bool = False, what: str = "the study"
) -> Path:
    """Check before any work that ``what`` may be written to ``directory``.

    Parameters
    ----------
    directory
        The output directory; it may not exist yet (its parent must).
    force
        Replace a non-empty directory that ehsd did not write (one without
        :data:`MARKER`).
    what
        What is written, for the messages.

    Returns
    -------
    Path
        The directory as a path.

    Raises
    ------
    OutputError
        If the parent does not exist or cannot be written, the path is a file, the
        directory is not empty, not ehsd's own output and ``force`` is not set, or it
        holds the current working directory.
    """
    prefix = f"-o {Path(directory)}"
    # a symbolic link to a directory: the directory it names is replaced, the link stays
    p = Path(os.path.realpath(directory)) if Path(directory).is_symlink() else Path(directory)
    parent = p.parent if str(p.parent) else Path(".")
    if p.exists() and not p.is_dir():
        raise OutputError(f"{prefix}: cannot write {what} (it is a file, not a directory)")
    if not parent.is_dir():
        raise OutputError(f"{prefix}: cannot write {what} (directory '{parent}' does not exist)")
    if p.is_dir():
        here, target = Path.cwd().resolve(), p.resolve()
        if here == target or target in here.parents:
            raise OutputError(
                f"{prefix}: refusing to replace a directory that holds the current directory"
            )
        if not force and not (p / MARKER).is_file() and any(p.iterdir()):
            raise OutputError(f"{prefix}: directory is not empty; use --force to replace it")
    check_writable(parent, what=prefix)
    clean_stale(p)
    return p


def _exchange(a: Path, b: Path) -> bool:
    """Swap two directories atomically (Linux ``renameat2(RENAME_EXCHANGE)``).

    Returns False where the system or file system cannot, so the caller falls back.
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_uint,
    ]
    renameat2.restype = ctypes.c_int
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP, errno.EXDEV):
        return False
    raise OSError(code, os.strerror(code), os.fspath(b))


def clean_stale(target: str | os.PathLike[str]) -> list[Path]:
    """Remove the staged directories (``DIR.tmp-*``, ``DIR.old-*``) that killed runs into
    ``target`` left: those whose marker no run holds locked (a lock dies with its
    process), and unmarked ones older than ten minutes.  Returns what was removed.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     (Path(tmp) / "out.tmp-x1").mkdir()
    ...     _ = (Path(tmp) / "out.tmp-x1" / MARKER).write_text("")
    ...     [p.name for p in clean_stale(Path(tmp) / "out")]
    ['out.tmp-x1']
    """
    t = Path(target)
    parent = _directory(t)
    removed: list[Path] = []
    try:
        siblings = [
            q
            for q in parent.iterdir()
            if q.name.startswith((f"{t.name}.tmp-", f"{t.name}.old-")) and not q.is_symlink()
        ]
    except OSError:
        return removed
    for q in siblings:
        if q.is_dir() and _abandoned(q):
            shutil.rmtree(q, ignore_errors=True)
            removed.append(q)
    return removed


def _abandoned(staged: Path) -> bool:
    """No live run is building ``staged``."""
    try:
        fd = os.open(staged / MARKER, os.O_RDONLY)
    except FileNotFoundError:
        try:
            age = time.time() - staged.stat().st_mtime
        except OSError:
            return False
        return age > _UNMARKED_STALE
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        # locked: by the run, or by a child it forked that outlives it (the lock is
        # inherited); the run's own process decides
        try:
            text = (staged / _OWNER_FILE).read_text(encoding="utf-8", errors="replace")
        except OSError:
            return False
        owner = _OWNER.search(text)
        return owner is not None and not _running(int(owner[1]), owner[2])
    finally:
        os.close(fd)
    return True


def _start(pid: int) -> str:
    """When process ``pid`` started (clock ticks after boot, Linux), ``"-"`` where unknown;
    with the pid, it tells the process from a later one given the same pid."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            fields = f.read().rsplit(b")", 1)[1].split()
    except (OSError, IndexError):
        return "-"
    return fields[19].decode() if len(fields) > 19 else "-"


def _running(pid: int, start: str) -> bool:
    """Process ``pid`` exists (not a zombie) and is the one that started at ``start``."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # someone else's process: it exists
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            if f.read().rsplit(b")", 1)[1].split()[0] == b"Z":
                return False
    except (OSError, IndexError):
        pass
    return start == "-" or _start(pid) in ("-", start)


def swap_in(new: Path, target: Path) -> None:
    """Put the complete directory ``new`` at ``target``; an old ``target`` is removed."""
    with contextlib.suppress(FileNotFoundError):
        os.unlink(new / _OWNER_FILE)  # the staging's, not the output's
    if not target.exists():
        os.rename(new, target)
        return
    if not any(target.iterdir()):
        os.replace(new, target)  # POSIX: a directory may replace an empty one
        return
    if _exchange(new, target):
        shutil.rmtree(new, ignore_errors=True)  # now the old content
        return
    aside = Path(tempfile.mkdtemp(prefix=f"{target.name}.old-", dir=target.parent))
    os.replace(target, aside)
    try:
        os.replace(new, target)
    except BaseException:
        os.replace(aside, target)
        raise
    shutil.rmtree(aside, ignore_errors=True)


@contextlib.contextmanager
def staging(target: Path) -> Iterator[Path]:
    """A temporary sibling ``DIR.tmp-XXXX`` of ``target``, removed unless swapped in; it
    holds :data:`MARKER`, locked until the context ends (see :func:`clean_stale`)."""
    parent = target.parent if str(target.parent) else Path(".")
    clean_stale(target)
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f"{target.name}.tmp-", dir=parent))
    except OSError as exc:
        raise OutputError(
            f"-o {target}: cannot write in '{parent}' ({exc.strerror or exc})"
        ) from None
    lock: int | None = None
    try:
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o777 & ~mask)
        # the marker, locked while this run builds: a later run sees whether it lives
        lock = os.open(tmp / MARKER, os.O_WRONLY | os.O_CREAT, 0o666 & ~mask)
        fcntl.flock(lock, fcntl.LOCK_EX)
        _write_all(lock, _MARKER_TEXT.encode("utf-8"))
        pid = os.getpid()
        (tmp / _OWNER_FILE).write_text(
            f"built by process {pid} (start {_start(pid)})\n", encoding="utf-8"
        )
        yield tmp
    finally:
        if lock is not None:
            os.close(lock)
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def write_directory(
    target: Path, files: Mapping[str, bytes | str], *, what: str = "the results"
) -> Path:
    """Write ``files`` ({relative path: content}) as the whole directory ``target``, at
    once: staged in a temporary sibling and swapped in (see :func:`swap_in`); a failure
    leaves the old directory (or none).  Check ``target`` first with
    :func:`check_output_directory`."""
    with staging(target) as tmp:
        for name, data in files.items():
            path = tmp / name
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(path, data)
        try:
            swap_in(tmp, target)
        except OSError as exc:
            raise OutputError(
                f"-o {target}: cannot put {what} in place ({exc.strerror or exc})"
            ) from None
    return target
