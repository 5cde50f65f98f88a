"""The one wall-time budget mechanism of stzgran (a block that must finish within its seconds)."""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager


class OverBudget(Exception):
    """Raised by SIGALRM inside a block that exceeded its wall-time budget."""


@contextmanager
def time_budget(seconds: float | None):
    """Raise :class:`OverBudget` in the block after ``seconds`` of wall time.

    Main thread on Unix only (SIGALRM and setitimer); elsewhere, or with ``seconds``
    None, the block runs unbounded. The previous SIGALRM handler is restored after.
    """
    if (seconds is None or not hasattr(signal, "setitimer")
            or threading.current_thread() is not threading.main_thread()):
        yield
        return

    def _alarm(signum, frame):
        raise OverBudget()

    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
