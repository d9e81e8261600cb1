"""Reading only what is new in the session's display ring, for a window redrawing 30 times a
second.

``RingBuffer.read`` copies the whole ring (10 s of every displayed signal: a million values at
10 kS/s) on every call; a window that draws 30 times a second wants only the 0.03 s that
arrived since its last frame: ``read_since(index)`` copies only the samples from ``index`` on.
``install`` swaps a ``TailRing`` in for a session's display ring before the run starts (same
names, capacity and rate) when the session's ring is the plain ``RingBuffer`` this knows;
otherwise it leaves the session alone and says so, and the caller reads the whole ring.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from rig.session import RingBuffer

FloatArray = npt.NDArray[np.float64]

_INTERNALS = ("_data", "_end", "_count", "_version", "capacity", "rate", "names")


class TailRing(RingBuffer):
    """The session's ring; ``read_since`` (the ring's own, lock-free) reads only the tail."""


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
