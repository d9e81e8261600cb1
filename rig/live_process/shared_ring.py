"""The display ring in shared memory: the run's process writes it, the window's process reads
only the samples that are new to it.

One writer, any number of readers, no lock shared between the processes (a lock the window held
while frozen would stop the session). The segment holds a header of three int64, a sequence
counter, the index one past the newest sample and the count held, then the (rows × capacity)
float64 samples. The writer makes the counter odd, writes the samples, then the end and the
count, and makes the counter even again; a reader notes the counter (even), copies the end, the
count and the samples it wants, and keeps its copy only when the counter has not moved meanwhile
(a sequence lock). A copy the writer overwrote half-way is therefore never used: the reader tries
again, and after a few tries hands back nothing new for now; it asks again from the same index
next time, so nothing is skipped. This relies on 8-byte aligned loads and stores being single
instructions and on stores reaching other cores in program order, which x86-64 gives (TSO).

The window's process creates and unlinks the segment (``create``, ``unlink``); the run's process
attaches to it by name (``attach``). Reads take the ring's ``read_since`` shape (``TailRing``).
"""

from __future__ import annotations

import contextlib
import os
import secrets
import time
from multiprocessing import shared_memory

import numpy as np
import numpy.typing as npt

from rig.session import RingBuffer

FloatArray = npt.NDArray[np.float64]

PREFIX = "hwm-ring-"
_HEADER = 3  # sequence counter, end index, count
_SEQUENCE, _END, _COUNT = 0, 1, 2
_READ_ATTEMPTS = 50


def segment_bytes(rows: int, capacity: int) -> int:
    return 8 * (_HEADER + rows * capacity)


class SharedRing(RingBuffer):
    """The session's display ring (its ``write``, ``end_index``, ``read_since``, ``read``) held
    in a shared-memory segment named ``name``. A subclass of ``RingBuffer`` so that the session
    takes it as its display ring; nothing of the base's own storage is used."""

    def __init__(
        self,
        segment: shared_memory.SharedMemory,
        names: tuple[str, ...],
        capacity: int,
        sample_rate_hz: float,
        *,
        owner: bool,
    ) -> None:
        # The base's __init__ is not called: it would allocate a second, private ring.
        self.names = names
        self.capacity = capacity
        self.rate = sample_rate_hz
        self.owner = owner
        self._segment: shared_memory.SharedMemory | None = segment
        self._named = segment  # kept after close(): unlinking needs only its name
        self._name = segment.name
        needed = segment_bytes(len(names), capacity)
        if segment.size < needed:
            raise ValueError(
                f"shared ring {segment.name}: {segment.size} bytes, {needed} needed for "
                f"{len(names)} rows × {capacity} samples"
            )
        self._header: npt.NDArray[np.int64] = np.ndarray(
            (_HEADER,), dtype=np.int64, buffer=segment.buf
        )
        self._data = np.ndarray(
            (len(names), capacity), dtype=np.float64, buffer=segment.buf, offset=8 * _HEADER
        )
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
        self._header = np.zeros(_HEADER, dtype=np.int64)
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

    # -- the writer (one thread of one process) -----------------------------------------------

    def write(self, end_index: int, rows: FloatArray) -> None:
        n = rows.shape[1]
        if n == 0 or self._segment is None:
            return
        header, data, capacity = self._header, self._data, self.capacity
        header[_SEQUENCE] += 1  # odd: a write is under way
        try:
            if n >= capacity:  # only the newest capacity samples, each at its own place
                rows, n = rows[:, -capacity:], capacity
            start = (end_index - n) % capacity
            if start + n <= capacity:
                data[:, start : start + n] = rows
            else:
                split = capacity - start
                data[:, start:] = rows[:, :split]
                data[:, : n - split] = rows[:, split:]
            count = min(capacity, int(header[_COUNT]) + n)
            header[_COUNT] = count
            header[_END] = end_index
        finally:
            header[_SEQUENCE] += 1  # even: the ring is whole again

    # -- readers (any process) ----------------------------------------------------------------

    @property
    def end_index(self) -> int:
        return int(self._header[_END])

    def sequence(self) -> int:
        """The write counter: odd while a write is under way, two more after each write."""
        return int(self._header[_SEQUENCE])

    def _copy(self, first: int, n: int) -> FloatArray:
        position = first % self.capacity
        if position + n <= self.capacity:
            return self._data[:, position : position + n].copy()
        split = self.capacity - position
        return np.concatenate((self._data[:, position:], self._data[:, : n - split]), axis=1)

    def read_since(self, index: int) -> tuple[int, FloatArray]:
        """(first index, rows × samples) of the samples from ``index`` on, oldest first; from the
        oldest sample held when ``index`` is older than that (the reader fell more than the
        ring behind); ``(end, empty)`` when nothing is new, and ``(index, empty)`` when no
        consistent copy could be had (the writer kept writing, or died mid-write)."""
        header = self._header
        for attempt in range(_READ_ATTEMPTS):
            before = int(header[_SEQUENCE])
            if before % 2:
                time.sleep(0 if attempt < 10 else 0.0005)  # the writer is mid-write
                continue
            end, count = int(header[_END]), int(header[_COUNT])
            first = max(index, end - count)
            n = max(0, end - first)
            data = self._copy(first, n) if n else np.zeros((len(self.names), 0))
            if int(header[_SEQUENCE]) == before:
                return (first if n else end), data
        return index, np.zeros((len(self.names), 0))

    def read(self) -> tuple[FloatArray, FloatArray]:
        """(times s, rows × samples) of everything held, oldest first."""
        first, data = self.read_since(0)
        times = np.arange(first, first + data.shape[1], dtype=np.float64) / self.rate
        return times, data
