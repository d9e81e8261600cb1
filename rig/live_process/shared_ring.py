"""The display ring in shared memory: the run's process writes it, the window's process reads
only the samples that are new to it.

It is the session's display ring (``rig.session.rings.RingBuffer``, on the project's one ring,
``rig.analysis.ring.Ring``) with its header and samples in a shared-memory segment: the
segment holds the ring's header (``HEADER`` int64: the sequence counter, base, start, end),
then its (rows × ``ring_width(capacity)``) float64 buffer. One writer, any number of readers,
no lock shared between the processes (a lock the window held while frozen would stop the
session): the ring's sequence lock, whose every field lives in the segment. A copy the writer
overwrote half-way is never used: the reader tries again, and after a few tries hands back
nothing new for now; it asks again from the same index next time, so nothing is skipped.

The window's process creates and unlinks the segment (``create``, ``unlink``); the run's process
attaches to it by name (``attach``).
"""

from __future__ import annotations

import contextlib
import os
import secrets
from multiprocessing import shared_memory

import numpy as np
import numpy.typing as npt

from rig.analysis.ring import HEADER, FloatArray, ring_width
from rig.session import RingBuffer

PREFIX = "hwm-ring-"


def segment_bytes(rows: int, capacity: int) -> int:
    return 8 * (HEADER + rows * ring_width(capacity))


class SharedRing(RingBuffer):
    """The session's display ring (its ``write``, ``end_index``, ``read_since``, ``read``) held
    in a shared-memory segment named ``name``: a ``RingBuffer`` whose header and buffer are the
    segment's, so that the session takes it as its display ring."""

    def __init__(
        self,
        segment: shared_memory.SharedMemory,
        names: tuple[str, ...],
        capacity: int,
        sample_rate_hz: float,
        *,
        owner: bool,
    ) -> None:
        self._segment: shared_memory.SharedMemory | None = None  # until the views are made
        needed = segment_bytes(len(names), capacity)
        if segment.size < needed:
            raise ValueError(
                f"shared ring {segment.name}: {segment.size} bytes, {needed} needed for "
                f"{len(names)} rows × {capacity} samples"
            )
        header: npt.NDArray[np.int64] = np.ndarray((HEADER,), dtype=np.int64, buffer=segment.buf)
        data: FloatArray = np.ndarray(
            (len(names), ring_width(capacity)),
            dtype=np.float64,
            buffer=segment.buf,
            offset=8 * HEADER,
        )
        super().__init__(names, capacity, sample_rate_hz, header=header, data=data)
        self.owner = owner
        self._segment = segment
        self._named = segment  # kept after close(): unlinking needs only its name
        self._name = segment.name
        self._unlinked = False

    # -- making and ending a segment ---------------------------------------------------------

    @classmethod
    def create(cls, names: tuple[str, ...], capacity: int, sample_rate_hz: float) -> SharedRing:
        """A new, empty ring (the window's process: it unlinks it, on every path)."""
        if capacity < 1 or not names:
            raise ValueError("a shared ring needs at least one row and one sample")
        name = f"{PREFIX}{os.getpid()}-{secrets.token_hex(4)}"
        segment = shared_memory.SharedMemory(
            name=name, create=True, size=segment_bytes(len(names), capacity)
        )
        ring = cls(segment, names, capacity, sample_rate_hz, owner=True)
        ring._header[:] = 0
        ring._data[:] = np.nan
        return ring

    @classmethod
    def attach(
        cls, name: str, names: tuple[str, ...], capacity: int, sample_rate_hz: float
    ) -> SharedRing:
        """The ring ``create`` made, by its name (the run's process: it writes)."""
        segment = shared_memory.SharedMemory(name=name)
        return cls(segment, names, capacity, sample_rate_hz, owner=False)

    @property
    def name(self) -> str:
        return self._name

    def close(self) -> None:
        """Unmap the segment here (other processes keep theirs). A write after this does
        nothing, a read finds nothing."""
        segment, self._segment = self._segment, None
        if segment is None:
            return
        self._header = np.zeros(HEADER, dtype=np.int64)
        self._data = np.full((len(self.names), 0), np.nan)
        # A write still under way on another thread holds a view: the mapping then goes with
        # the process.
        with contextlib.suppress(BufferError):
            segment.close()

    def unlink(self) -> None:
        """Remove the segment's name, so that no process can attach to it any more and its
        memory goes when the last mapping does (this one stays readable until ``close``); once,
        whichever process does it, and harmless when the name is gone already."""
        if self._unlinked:
            return
        self._unlinked = True
        with contextlib.suppress(FileNotFoundError):
            self._named.unlink()

    def __del__(self) -> None:
        self.close()  # the views first, so that the segment's own close can unmap

    def write(self, end_index: int, columns: FloatArray) -> None:
        """The ring's ``write``; nothing once the segment is closed here."""
        if self._segment is not None:
            super().write(end_index, columns)
