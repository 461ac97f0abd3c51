"""Output files of the outer layers (CLI, figures, reports), written atomically.

A result file is either the complete new content or the old file untouched: the data go
to a temporary file in the same directory, which is flushed to disk and then renamed over
the target with :func:`os.replace` (atomic on POSIX and Windows within one file system).
A failure at any point removes the temporary file and leaves no half-written output.

The core never writes files; this module belongs to the layers around it.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from ._errors import OutputError

__all__ = ["atomic_write", "check_output_path"]


def _directory(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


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
    ehsd._errors.OutputError: --plot out.jpg: unsupported file type '.jpg'; expected .png or .svg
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
    p = Path(path)
    prefix = f"{what} {p}" if what else str(p)
    blob = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    directory = _directory(p)
    if not directory.is_dir():
        raise OutputError(f"{prefix}: cannot write file (directory '{directory}' does not exist)")
    mode = _new_file_mode(p)
    tmp: str | None = None
    try:
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{p.name}.", suffix=".tmp")
        try:
            _write_all(fd, blob)
            os.fsync(fd)
        finally:
            os.close(fd)
        os.chmod(tmp, mode)
        os.replace(tmp, p)
        tmp = None
    except OSError as exc:
        raise OutputError(f"{prefix}: cannot write file ({exc.strerror or exc})") from None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return p
