"""Clocks that pace sources: the real one, and one for tests that never sleeps for real."""

from __future__ import annotations

import threading
import time
from typing import Protocol


class Clock(Protocol):
    """Monotonic time in seconds and a way to wait until a moment."""

    def now(self) -> float: ...

    def sleep_until(self, deadline: float) -> None: ...


class SystemClock:
    """Wall-clock pacing for live demos: behaves like hardware in real time."""

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, deadline: float) -> None:
        delay = deadline - time.monotonic()
        if delay > 0:
            time.sleep(delay)


class ManualClock:
    """A clock tests drive by hand: ``sleep_until`` jumps time forward instead of waiting.

    ``advance`` lets a test simulate a consumer that took too long (to provoke an overflow).
    """

    def __init__(self, start: float = 0.0) -> None:
        self._now = start
        self._lock = threading.Lock()

    def now(self) -> float:
        with self._lock:
            return self._now

    def sleep_until(self, deadline: float) -> None:
        with self._lock:
            self._now = max(self._now, deadline)

    def advance(self, seconds: float) -> None:
        with self._lock:
            self._now += seconds
