"""Reading only what is new in the session's display ring, for a window redrawing 30 times a
second.

``RingBuffer.read`` copies the whole ring (10 s of every displayed signal: a million values at
10 kS/s) under its lock on every call; a window that draws 30 times a second wants only the
0.03 s that arrived since its last frame. ``TailRing`` is the same ring with one more read,
``read_since(index)``, that copies only the samples from ``index`` on. ``install`` swaps it in
for a session's display ring before the run starts (same names, capacity and rate), when the
session's ring is the plain ``RingBuffer`` this knows; otherwise it leaves the session alone and
says so, and the caller reads the whole ring as before.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from rig.session import RingBuffer

FloatArray = npt.NDArray[np.float64]

_INTERNALS = ("_data", "_end", "_count", "_lock", "capacity", "rate", "names")


class TailRing(RingBuffer):
    @property
    def end_index(self) -> int:
        """One past the newest sample written."""
        return int(self._end)

    def read_since(self, index: int) -> tuple[int, FloatArray]:
        """(first index, rows × samples) of the samples from ``index`` on, oldest first; from
        the oldest sample held when ``index`` is older than that (the reader fell behind)."""
        with self._lock:
            end = self._end
            count = self._count
            start = max(index, end - count)
            n = max(0, end - start)
            if n == 0:
                return end, np.empty((len(self.names), 0))
            position = start % self.capacity
            if position + n <= self.capacity:
                data = self._data[:, position : position + n].copy()
            else:
                split = self.capacity - position
                data = np.concatenate(
                    (self._data[:, position:], self._data[:, : n - split]), axis=1
                )
        return start, data


def install(session: Any) -> TailRing | None:
    """Give ``session`` a ``TailRing`` as its display ring (before it starts); None when its
    ring is not the plain ``RingBuffer`` or cannot be replaced."""
    ring = getattr(session, "display", None)
    if type(ring) is not RingBuffer or not all(hasattr(ring, a) for a in _INTERNALS):
        return None
    tail = TailRing(ring.names, ring.capacity, ring.rate)
    try:
        session.display = tail
    except AttributeError:
        return None
    return tail
