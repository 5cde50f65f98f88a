"""Wall-clock timing of a study's computation (the sidecars' ``wall_time_s``)."""

from __future__ import annotations

import time


class Timer:
    """Wall-clock timer: ``with Timer() as t: ...; t.seconds`` (s; None inside the block)."""

    def __enter__(self):
        self._start = time.perf_counter()
        self.seconds = None
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self._start
        return False
