"""How the bench times a call: repeated, and the fastest run kept."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

#: Timing: repeat a measurement until this much wall time has been spent (seconds), …
MIN_TIMING_S = {"full": 0.3, "quick": 0.02}
#: … at most this many times; the minimum is reported (least disturbed by other load).
MAX_REPEATS = {"full": 25, "quick": 3}


@dataclass(frozen=True)
class Timed:
    """A measured call: its value, the minimum wall and CPU time over repeats.

    Attributes
    ----------
    value : object
        What the calls returned (the last one; every call returns the same).
    seconds, cpu_seconds : float
        Wall time (s) of the fastest call and this process's CPU time (s) during it.
    repeats : int
        Calls timed.
    """

    value: object
    seconds: float
    cpu_seconds: float
    repeats: int


def timed(fn: Callable[[], object], mode: str) -> Timed:
    """Call ``fn`` repeatedly (see :data:`MIN_TIMING_S`) and keep the fastest run.

    The minimum is the least disturbed by other processes on a shared machine; the CPU
    time (of this process) is reported beside it because on a loaded machine wall time
    exceeds it. ``mode`` is ``"full"`` or ``"quick"``.
    """
    walls, cpus, value = [], [], None
    spent = 0.0
    while True:
        c0, t0 = time.process_time(), time.perf_counter()
        value = fn()
        wall = time.perf_counter() - t0
        walls.append(wall)
        cpus.append(time.process_time() - c0)
        spent += wall
        if spent >= MIN_TIMING_S[mode] or len(walls) >= MAX_REPEATS[mode]:
            break
    k = min(range(len(walls)), key=walls.__getitem__)
    return Timed(value, walls[k], cpus[k], len(walls))
