"""Parts of a report's work done in helper processes, beside the calling one.

Drawing is single-threaded and matplotlib is not thread-safe, so a report's figures are
drawn by forked helper processes (:class:`Helper`), each on its own copy of matplotlib,
which send back the bytes they made.  A helper is forked when its work is due: it shares
the modules already loaded and the data to draw with the calling process (nothing is
imported twice or pickled on the way in), so the helpers add no work, only use a core
that would otherwise wait.

A helper is only an aid: if it fails in any way (an error, a crash, a result that cannot
be sent), :meth:`Helper.result` says so and the caller does that work itself, so that an
error is raised in the calling process exactly as without helpers.  An error or an
interruption (Ctrl-C) in the caller ends the helpers (:meth:`Helper.close`, also at the
end of a ``with`` block); a helper ignores Ctrl-C, which the caller handles.

Used only where it pays (:func:`spare_core`): Linux (``fork``) with at least two cores
this process may run on, not all of them busy.  On a machine whose cores are all taken
by other work, helpers only compete for them (measured: about 1 s slower on the study's
figures at a load of 3.5 on 2 cores, against 1.7 s faster at a load of 1.3).
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import warnings
from collections.abc import Callable
from typing import Any

__all__ = ["Helper", "cores", "spare_core"]


def cores() -> int:
    """The cores helpers could use: those this process may run on, on Linux (``fork``);
    1 elsewhere."""
    if not sys.platform.startswith("linux"):
        return 1
    if "fork" not in multiprocessing.get_all_start_methods():
        return 1
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def spare_core() -> bool:
    """Whether a helper would find a core to work on: at least two :func:`cores`, and a
    1-minute load average below their number (some of them idle)."""
    n = cores()
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = 0.0
    return n >= 2 and load < n


def _die_with(parent: int) -> None:
    """End this process when ``parent`` dies (Linux ``PR_SET_PDEATHSIG``), even by
    SIGKILL: a helper would draw on for nothing, holding what it inherited (the lock on
    a staged directory's marker)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # it died before we asked
        os._exit(1)


def _serve(work: Callable[[], Any], conn: Any, other: Any, parent: int) -> None:
    """The helper's life: ``work()``, its result sent back."""
    _die_with(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the caller handles Ctrl-C and ends us
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    other.close()
    try:
        message: tuple[bool, Any] = (True, work())
    except BaseException:
        message = (False, None)  # the caller repeats the work and raises the error itself
    try:
        conn.send(message)
    except Exception:  # a result that cannot be pickled, or the caller is gone
        try:
            conn.send((False, None))
        except Exception:
            pass
    finally:
        conn.close()


class Helper:
    """``work()`` done in a forked helper process while the caller goes on.

    Parameters
    ----------
    work
        What to do (it sees this process's memory as it was when the helper was made);
        its result must be picklable (bytes, strings, dicts of them).

    Examples
    --------
    >>> with Helper(lambda: sum(range(10))) as helper:
    ...     helper.result()
    (True, 45)
    """

    def __init__(self, work: Callable[[], Any]) -> None:
        context = multiprocessing.get_context("fork")
        self._conn, child = context.Pipe(duplex=False)
        self._process = context.Process(
            target=_serve, args=(work, child, self._conn, os.getpid()), daemon=True
        )
        # Ctrl-C held back while forking: the helper ignores it from its first instant,
        # this process gets it once the helper is started
        held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            with warnings.catch_warnings():
                # Python >= 3.12 warns of fork in a threaded process: a helper only draws
                # and never runs the compiled kernels whose threads may be running
                warnings.simplefilter("ignore", DeprecationWarning)
                self._process.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, held)
        child.close()

    def result(self) -> tuple[bool, Any]:
        """Wait for the helper: ``(True, value)``, or ``(False, None)`` if it failed."""
        try:
            done, value = self._conn.recv()
        except (EOFError, OSError, ValueError):  # died without a word, or closed
            return False, None
        return bool(done), value

    def close(self) -> None:
        """End the helper (if still running) and release it."""
        if self._process.is_alive():
            self._process.terminate()
        self._process.join()
        self._conn.close()

    def __enter__(self) -> Helper:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
