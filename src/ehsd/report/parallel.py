"""Parts of a report's work done in helper processes, beside the calling one.

Drawing is single-threaded and matplotlib is not thread-safe, so a report's figures are
drawn by forked helper processes (:class:`Helper`), each on its own copy of matplotlib,
which send back the bytes they made.  A helper may be started early, before the study is
computed, and load what drawing needs (``warm``: matplotlib, its fonts, the math-text
parser, sympy) on a core the computation leaves idle; the work it is then given arrives
pickled.

A helper is only an aid: if it fails in any way (an error, a crash, a result that cannot
be sent), :meth:`Helper.result` says so and the caller does that work itself, so that an
error is raised in the calling process exactly as without helpers.  An error or an
interruption (Ctrl-C) in the caller ends the helpers (:meth:`Helper.close`, also at the
end of a ``with`` block); a helper ignores Ctrl-C, which the caller handles.

Used only where it pays (:func:`two_cores`): Linux (``fork``: the loaded modules are
shared, not imported again) with at least two cores this process may run on.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import warnings
from collections.abc import Callable
from typing import Any

__all__ = ["Helper", "two_cores"]


def two_cores() -> bool:
    """Whether helpers can work beside this process: Linux with at least two cores this
    process may run on."""
    if not sys.platform.startswith("linux"):
        return False
    if "fork" not in multiprocessing.get_all_start_methods():
        return False
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    return cores >= 2


def _attempt(work: Callable[..., Any], *args: Any) -> tuple[bool, Any]:
    try:
        return True, work(*args)
    except BaseException:
        return False, None  # the caller repeats the work and raises the error itself


def _serve(warm: Callable[[], Any] | None, conn: Any, other: Any) -> None:
    """The helper's life: ``warm()``, then each job received until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the caller handles Ctrl-C and ends us
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    other.close()
    try:
        if warm is not None:
            conn.send(_attempt(warm))
        while True:
            job = conn.recv()
            if job is None:
                break
            work, args = job
            done = _attempt(work, *args)
            try:
                conn.send(done)
            except Exception:  # a result that cannot be pickled
                conn.send((False, None))
    except (EOFError, OSError):  # the caller is gone
        pass
    finally:
        conn.close()


class Helper:
    """A forked helper process: ``warm()`` at once, then the jobs it is given, in turn.

    Parameters
    ----------
    warm
        What to do at once (load modules, compute what the caller will ask for); its
        value is :meth:`warmed`.

    Examples
    --------
    >>> with Helper(lambda: "ready") as helper:
    ...     helper.submit(sum, range(10))
    ...     helper.warmed(), helper.result()
    True
    ((True, 'ready'), (True, 45))
    """

    def __init__(self, warm: Callable[[], Any] | None = None) -> None:
        context = multiprocessing.get_context("fork")
        self._conn, child = context.Pipe(duplex=True)
        self._process = context.Process(target=_serve, args=(warm, child, self._conn), daemon=True)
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
        self._warm: tuple[bool, Any] | None = None if warm is not None else (True, None)

    def _receive(self) -> tuple[bool, Any]:
        try:
            done, value = self._conn.recv()
        except (EOFError, OSError, ValueError):  # died without a word, or closed
            return False, None
        return bool(done), value

    def warmed(self) -> tuple[bool, Any]:
        """Wait for ``warm()``: ``(True, value)``, or ``(False, None)`` if it failed."""
        if self._warm is None:
            self._warm = self._receive()
        return self._warm

    def submit(self, work: Callable[..., Any], *args: Any) -> bool:
        """Give the helper ``work(*args)`` (pickled); False if it cannot take it."""
        try:
            self._conn.send((work, args))
        except Exception:
            return False
        return True

    def result(self) -> tuple[bool, Any]:
        """Wait for the job given last: ``(True, value)``, or ``(False, None)`` if it
        failed."""
        self.warmed()
        return self._receive()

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
