"""The display rings: the last seconds of every displayed signal, written by the session thread,
read by any thread without a lock the writer could wait on."""

from __future__ import annotations

import time

import numpy as np

from rig.session.context import FloatArray

_READ_ATTEMPTS = 100


class RingBuffer:
    """The last ``capacity`` samples of ``rows`` signals at ``sample_rate_hz`` (the display's
    rate, which may be a fraction of the card's), for a display to redraw from.

    One writer (the session thread) and any number of readers. The writer never waits: it
    bumps a version before and after each write (odd while writing), and a reader copies, then
    checks that the version did not move, retrying if it did (a sequence lock). ``read`` returns
    a consistent copy."""

    def __init__(self, names: tuple[str, ...], capacity: int, sample_rate_hz: float) -> None:
        self.names = names
        self.capacity = capacity
        self.rate = sample_rate_hz
        self._data = np.full((len(names), capacity), np.nan)
        self._end = 0  # index one past the newest sample, in the ring's own samples
        self._count = 0
        self._version = 0

    def write(self, end_index: int, rows: FloatArray) -> None:
        n = rows.shape[1]
        if n == 0:
            return
        self._version += 1
        try:
            if n >= self.capacity:
                self._data[:] = rows[:, -self.capacity :]
                count = self.capacity
            else:
                position = end_index % self.capacity
                start = (position - n) % self.capacity
                if start + n <= self.capacity:
                    self._data[:, start : start + n] = rows
                else:
                    split = self.capacity - start
                    self._data[:, start:] = rows[:, :split]
                    self._data[:, : n - split] = rows[:, split:]
                count = min(self.capacity, self._count + n)
            self._count = count
            self._end = end_index
        finally:
            self._version += 1

    @property
    def end_index(self) -> int:
        """One past the newest sample written (a reader can tell whether anything is new)."""
        return self._end

    def read_since(self, index: int) -> tuple[int, FloatArray]:
        """(first index, rows × samples) of the samples from ``index`` on, oldest first; from
        the oldest sample held when ``index`` is older than that (the reader fell behind)."""
        start = end = 0
        data = np.zeros((len(self.names), 0))
        for _ in range(_READ_ATTEMPTS):
            version = self._version
            if version % 2:
                time.sleep(0)
                continue
            end, count = self._end, self._count
            start = max(index, end - count)
            n = max(0, end - start)
            position = start % self.capacity
            if n == 0:
                data = np.zeros((len(self.names), 0))
            elif position + n <= self.capacity:
                data = self._data[:, position : position + n].copy()
            else:
                split = self.capacity - position
                data = np.concatenate((self._data[:, position:], self._data[:, : n - split]), 1)
            if self._version == version:
                break
        return (start if data.shape[1] else end), data

    def read(self) -> tuple[FloatArray, FloatArray]:
        """(times s, rows × samples), oldest first."""
        data = np.zeros((len(self.names), 0))
        count = end = 0
        for _ in range(_READ_ATTEMPTS):
            version = self._version
            if version % 2:
                time.sleep(0)  # the writer is mid-write: let it finish
                continue
            count, end = self._count, self._end
            position = end % self.capacity
            index = np.arange(position - count, position) % self.capacity
            data = self._data[:, index]  # fancy indexing: a copy
            if self._version == version:
                break
        times = np.arange(end - count, end, dtype=np.float64) / self.rate
        return times, data
