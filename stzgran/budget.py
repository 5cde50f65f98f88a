"""The one wall-time budget and interrupt mechanism of stzgran.

:func:`time_budget`: SIGALRM rings at the earliest deadline of the blocks open now (they
nest: a verdict's inside a command's ``--max-seconds``) and raises that block's
exception in the main thread, so every loop stops without being wired to a deadline.
:func:`interrupts`: Ctrl-C raises :class:`Interrupted`. A command's budget and Ctrl-C
are BaseExceptions, which no ``except Exception`` swallows; while an output set writes a
file (:func:`stzgran.io.output.committing`) they wait for the file's end, then stop
the set, which is discarded whole (a signal inside a library writing a file can leave
it half written or surface as an unrelated error).
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time

#: Seconds between repeated alarms once a budget has run out: an exception raised while
#: the main thread runs a callback that swallows it (a gc callback, a ``__del__``) is
#: lost, so the alarm rings again until the block has been left.
REPEAT_S = 0.5


class OverBudget(Exception):
    """Raised inside a :func:`time_budget` block that exceeded its wall time (an Exception:
    the caller catches it and records status ``time-budget``)."""


class TimeLimitReached(BaseException):
    """A command's whole budget (``--max-seconds``) ran out: a BaseException, so neither
    ``except Exception`` nor an inner block's ``except OverBudget`` takes it."""


class Interrupted(BaseException):
    """Ctrl-C (a BaseException: no ``except Exception`` swallows it, and click does not
    turn it into "Aborted!")."""


#: The open budgets, outermost first: [deadline (time.monotonic, s), exception class];
#: the SIGALRM handler found when the outermost opened; the BaseException that arrived
#: while a file was written, and the probe telling whether one is.
_OPEN: list = []
_PREVIOUS: list = [None]
_DEFERRED: list = [None]
_COMMITTING: list = [lambda: False]


def _stop_or_wait(error) -> None:
    """Raise ``error`` now, or, for a command-level one while outputs are being written,
    at the end of the file being written."""
    if not issubclass(error, Exception) and _COMMITTING[0]():
        _DEFERRED[0] = _DEFERRED[0] or error
        return
    raise error()


def _arm() -> None:
    """Set the alarm to the earliest open deadline (now, for one already passed)."""
    if not _OPEN:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        return
    delay = min(deadline for deadline, _ in _OPEN) - time.monotonic()
    signal.setitimer(signal.ITIMER_REAL, max(delay, 1e-3), REPEAT_S)


def _on_alarm(signum, frame) -> None:
    now = time.monotonic()
    expired = [error for deadline, error in _OPEN if deadline <= now]
    if not expired:  # rang for a block that has been left: aim at the next deadline
        _arm()
        return
    _stop_or_wait(expired[0])  # the outermost expired budget wins


@contextlib.contextmanager
def time_budget(seconds: float | None, error: type[BaseException] = OverBudget):
    """Raise ``error`` in the block after ``seconds`` of wall time, then again every
    :data:`REPEAT_S` until the block is left.

    Parameters
    ----------
    seconds : float or None
        The budget (s). None, a thread other than the main one, or a platform without
        SIGALRM: the block runs unbounded.
    error : exception class
        :class:`OverBudget` (default) or, for a whole command, :class:`TimeLimitReached`.
    """
    if (seconds is None or not hasattr(signal, "setitimer")
            or threading.current_thread() is not threading.main_thread()):
        yield
        return
    if not _OPEN:
        _PREVIOUS[0] = signal.signal(signal.SIGALRM, _on_alarm)
    entry = [time.monotonic() + seconds, error]
    _OPEN.append(entry)
    _arm()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)  # no repeat may land in the clean-up
        _OPEN.remove(entry)
        _arm()
        if not _OPEN:
            signal.signal(signal.SIGALRM, _PREVIOUS[0])


def raise_deferred() -> None:
    """Raise the interrupt or time limit that arrived while a file was being written
    (an output set calls this at the end of each file and before it publishes)."""
    error, _DEFERRED[0] = _DEFERRED[0], None
    if error is not None:
        raise error()


def pending() -> type[BaseException] | None:
    """The interrupt or time limit still deferred (it arrived while files were renamed
    into place, after the last chance to stop the set)."""
    return _DEFERRED[0]


def _on_sigint(signum, frame) -> None:
    _stop_or_wait(Interrupted)


@contextlib.contextmanager
def interrupts():
    """Within the block, Ctrl-C raises :class:`Interrupted` (deferred to the end of the
    file being written, like a command's time limit). Main thread only."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    from stzgran.io.output import before_publish, committing

    _COMMITTING[0], _DEFERRED[0] = committing, None
    before_publish(raise_deferred)
    previous = signal.signal(signal.SIGINT, _on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        before_publish(lambda: None)
        _COMMITTING[0] = lambda: False


class Timer:
    """Wall-clock timer: ``with Timer() as t: ...; t.seconds`` (s; None inside the block)."""

    def __enter__(self):
        self._start = time.perf_counter()
        self.seconds = None
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self._start
        return False
