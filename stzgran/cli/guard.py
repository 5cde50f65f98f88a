"""Ctrl-C and the wall-time budget of a command: one-line messages, exit 130 and
status ``time-limit``, never click's "Aborted!".

The budget is a watchdog thread that, when ``--max-seconds`` runs out, interrupts the main
thread the way Ctrl-C does (``_thread.interrupt_main``), flagged as a time limit, so that
every loop of every command stops without being wired to a deadline. Both arrive as
BaseExceptions, which no ``except Exception`` in the library swallows; output sets
discard their staging on them.
"""

from __future__ import annotations

import contextlib
import functools
import signal
import threading

import click


class Interrupted(BaseException):
    """Raised in the main thread by Ctrl-C (a BaseException: no ``except Exception`` in
    the library swallows it, and click does not turn it into "Aborted!")."""


class TimeLimitReached(BaseException):
    """Raised in the main thread when the ``--max-seconds`` budget runs out."""


class _Budget:
    """State of the running command's wall-time budget (one command per process)."""

    def __init__(self):
        self.seconds = None
        self.expired = False
        self.reached = None    # callable → str: what the command has reached so far
        self.deferred = None   # signal that arrived while the outputs were being written

    def describe(self) -> str:
        try:
            return self.reached() if self.reached is not None else ""
        except Exception:  # a progress note must never hide the time limit itself
            return ""


BUDGET = _Budget()


def note_progress(describe) -> None:
    """Tell the time-limit message what the command has reached: ``describe()`` → str."""
    BUDGET.reached = describe


def _on_sigint(signum, frame):
    if _COMMITTING_PROBE[0]():  # let the outputs finish: a result set is never half written
        BUDGET.deferred = "time-limit" if BUDGET.expired else "interrupt"
        return
    if BUDGET.expired:
        if _WATCHDOG["timer"] is None:  # the command is over: a late repeat, ignore it
            return
        raise TimeLimitReached()
    raise Interrupted()


def _raise_deferred() -> None:
    """Raise the interrupt or time limit that arrived while outputs were being staged
    (called by an output set just before it publishes, so it is discarded whole)."""
    deferred, BUDGET.deferred = BUDGET.deferred, None
    if deferred == "time-limit":
        raise TimeLimitReached()
    if deferred == "interrupt":
        raise Interrupted()


#: Tells the handler whether outputs are being staged or renamed into place (set on install).
_COMMITTING_PROBE = [lambda: False]


@contextlib.contextmanager
def _interrupt_handler():
    """Ctrl-C (and the budget's watchdog, which simulates it) raise our exceptions."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    from stzgran.io.output import before_publish, committing  # never inside the handler

    _COMMITTING_PROBE[0] = committing
    before_publish(_raise_deferred)
    previous = signal.signal(signal.SIGINT, _on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        before_publish(lambda: None)


def _one_line(text: str) -> str:
    return "; ".join(line.strip() for line in str(text).splitlines() if line.strip())


#: Seconds between repeated interruptions once the budget has run out: an exception
#: raised while the main thread runs a callback that swallows it (a gc callback, a
#: __del__) is lost, so the watchdog knocks again until the command has stopped.
_REPEAT_S = 0.5


class _Watchdog(threading.Thread):
    """Interrupts the main thread after ``seconds``, then every :data:`_REPEAT_S`."""

    def __init__(self, seconds):
        super().__init__(daemon=True)
        self.seconds = seconds
        self.stopped = threading.Event()

    def run(self):
        import _thread

        if self.stopped.wait(self.seconds):
            return
        BUDGET.expired = True
        while not self.stopped.is_set():
            _thread.interrupt_main()
            self.stopped.wait(_REPEAT_S)

    def cancel(self):
        self.stopped.set()


_WATCHDOG = {"timer": None}


def _stop_watchdog():
    timer = _WATCHDOG["timer"]
    if timer is not None:
        timer.cancel()
        _WATCHDOG["timer"] = None


def max_seconds_option(default: float):
    """Add ``--max-seconds S``, the command's wall-time budget (default ``default``).

    When it runs out the command stops where it is (the main thread gets the same
    interruption as Ctrl-C, flagged as a time limit), writes no file, and reports status
    ``time-limit``, what it had reached (see :func:`note_progress`) and exit status 1.
    """

    def decorator(func):
        @functools.wraps(func)
        def wrapper(*args, max_seconds, **kwargs):
            BUDGET.seconds = max_seconds
            note_progress(lambda: "still starting up (imports and input checks)")
            if threading.current_thread() is threading.main_thread():
                _stop_watchdog()
                timer = _Watchdog(max_seconds)
                _WATCHDOG["timer"] = timer
                timer.start()
            try:
                return func(*args, **kwargs)
            finally:
                _stop_watchdog()

        return click.option(
            "--max-seconds", "max_seconds", type=float, default=default, show_default=True,
            callback=_budget_seconds, metavar="S",
            help="Wall-time budget: past it the command stops, writes no file and exits 1 "
                 "with status time-limit.")(wrapper)

    return decorator


#: Largest --max-seconds accepted (one week): the watchdog needs a finite delay.
MAX_BUDGET_SECONDS = 7 * 24 * 3600.0


def _budget_seconds(ctx, param, value):
    if not (value > 0 and value <= MAX_BUDGET_SECONDS):
        raise click.BadParameter(f"must be in (0, {MAX_BUDGET_SECONDS:g}] seconds, got {value}")
    return value
