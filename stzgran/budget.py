"""The one wall-time budget (:func:`time_budget`) and interrupt mechanism (:func:`interrupts`)."""

import contextlib
import signal
import threading
import time


class OverBudget(Exception):
    """A :func:`time_budget` block exceeded its wall time."""


class TimeLimitReached(BaseException):
    """A command's ``--max-seconds`` ran out (no ``except Exception`` takes it)."""


class Interrupted(BaseException):
    """Ctrl-C, SIGTERM or SIGHUP (:func:`signal_number`): a BaseException click leaves alone."""


#: Open budgets [deadline, error], outermost first.
_OPEN: list = []
#: SIGALRM's old handler, the interrupt deferred while files are written, open OutputSets, signal.
_STATE = {"previous": None, "deferred": None, "staging": 0, "signal": signal.SIGINT}
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _stop_or_wait(error) -> None:
    """Raise ``error`` now, or (a BaseException while a file is written) at its end."""
    if not issubclass(error, Exception) and _STATE["staging"] > 0:
        _STATE["deferred"] = _STATE["deferred"] or error
        return
    raise error()


def _arm() -> None:
    if not _OPEN:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        return
    delay = min(deadline for deadline, _ in _OPEN) - time.monotonic()
    # repeated every 0.5 s once out: a callback may swallow one alarm
    signal.setitimer(signal.ITIMER_REAL, max(delay, 1e-3), 0.5)


def _on_alarm(signum, frame) -> None:
    now = time.monotonic()
    expired = [error for deadline, error in _OPEN if deadline <= now]
    if expired:
        _stop_or_wait(expired[0])  # the outermost expired budget wins
    else:  # rang for a block that has been left
        _arm()


@contextlib.contextmanager
def time_budget(seconds: float | None, error: type[BaseException] = OverBudget):
    """Raise ``error`` in the block past ``seconds`` of wall time, repeatedly (None: unbounded)."""
    if seconds is None or threading.current_thread() is not threading.main_thread():
        yield
        return
    if not _OPEN:
        _STATE["previous"] = signal.signal(signal.SIGALRM, _on_alarm)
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
            signal.signal(signal.SIGALRM, _STATE["previous"])


def staging(delta: int) -> None:
    """Count an output set opened (+1) or closed (−1): meanwhile an interrupt waits for the file."""
    _STATE["staging"] += delta


def raise_deferred() -> None:
    """Raise the interrupt or time limit deferred while a file was written."""
    error, _STATE["deferred"] = _STATE["deferred"], None
    if error is not None:
        raise error()


def pending() -> type[BaseException] | None:
    """The interrupt or time limit still deferred (it came while files were renamed)."""
    return _STATE["deferred"]


def _on_stop(signum, frame) -> None:
    _STATE["signal"] = signum
    _stop_or_wait(Interrupted)


def signal_number() -> int:
    """The number of the signal that raised the last :class:`Interrupted`."""
    return _STATE["signal"]


@contextlib.contextmanager
def interrupts():
    """Ctrl-C, SIGTERM and SIGHUP (unless ignored, as under nohup) raise :class:`Interrupted`."""
    _STATE.update(deferred=None, signal=signal.SIGINT)
    previous = {number: signal.signal(number, _on_stop) for number in STOP_SIGNALS
                if number == signal.SIGINT or signal.getsignal(number) is not signal.SIG_IGN}
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


class Timer:
    """Wall-clock timer: ``with Timer() as t: ...; t.seconds`` (s; None inside the block)."""

    def __enter__(self):
        self._start = time.perf_counter()
        self.seconds = None
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self._start
