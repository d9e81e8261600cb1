"""The one ring of the project: the newest columns of a few rows of samples, by an ever-growing
column index, every held stretch one contiguous view.

Its users: the orbit speed's look-back window (``rig.analysis.speed.rolling.RollingRows``: the
ring with a time row, grown as the window needs, dropped by time), the session's display ring
(``rig.session.rings.RingBuffer``: the newest ``capacity`` columns, read by other threads) and
the live window's display ring in shared memory (``rig.live_process.shared_ring.SharedRing``:
the same ring with its header and samples in a segment another process reads).

The columns lie in one buffer twice as wide as the ring: a new column goes after the newest,
and when the buffer's end is reached the held columns move to its front (each column moves at
most once per ``capacity`` columns written, so a write costs its own columns, amortised, and
no read has to join two pieces). Where column ``i`` lies is ``i - base``; the header holds a
sequence counter, ``base``, the oldest index held (``start``) and one past the newest
(``end``). One writer, any number of readers and no lock: the writer makes the counter odd
before it touches anything and even once done; a reader copies and keeps its copy only when
the counter was even and did not move meanwhile (a sequence lock). Across processes this relies
on 8-byte aligned loads and stores being single instructions and on stores reaching other cores
in program order, which x86-64 gives (TSO).
"""

from __future__ import annotations

import time

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
Header = npt.NDArray[np.int64]

HEADER = 4  # the header's int64s: sequence counter, base, start, end
SEQUENCE, BASE, START, END = 0, 1, 2, 3
READ_ATTEMPTS = 50


def ring_width(capacity: int) -> int:
    """The buffer's columns for a ring of ``capacity``: twice it."""
    return 2 * max(1, capacity)


class Ring:
    """The newest columns of ``rows`` rows, at most ``capacity`` of them unless ``grow`` (then
    the buffer grows to hold what is not dropped). ``header`` and ``data`` (``HEADER`` int64s,
    rows × ``ring_width(capacity)`` float64) may be given, e.g. in shared memory; else they are
    allocated (the samples NaN)."""

    def __init__(
        self,
        rows: int,
        capacity: int,
        *,
        grow: bool = False,
        header: Header | None = None,
        data: FloatArray | None = None,
    ) -> None:
        if capacity < 1 or rows < 1:
            raise ValueError(f"a ring needs at least one row and one column, got {rows}×{capacity}")
        self.capacity = capacity
        self._grow = grow
        self._header: Header = np.zeros(HEADER, dtype=np.int64) if header is None else header
        if data is None:
            data = np.full((rows, ring_width(capacity)), np.nan)
        if data.shape != (rows, ring_width(capacity)):
            raise ValueError(f"a ring's buffer is {rows}×{ring_width(capacity)}, got {data.shape}")
        self._data = data

    # -- what it holds ----------------------------------------------------------------------

    @property
    def rows(self) -> int:
        return int(self._data.shape[0])

    @property
    def end_index(self) -> int:
        """One past the newest column written (a reader can tell whether anything is new)."""
        return int(self._header[END])

    @property
    def start_index(self) -> int:
        """The oldest column held."""
        return int(self._header[START])

    def __len__(self) -> int:
        return int(self._header[END] - self._header[START])

    def sequence(self) -> int:
        """The write counter: odd while a write is under way, two more after each write."""
        return int(self._header[SEQUENCE])

    def held(self, first: int | None = None) -> FloatArray:
        """The columns from index ``first`` (the oldest held when None or older) to the newest:
        a view, valid until the next write. For the writer's own thread; other threads copy
        with ``read_since``."""
        header = self._header
        base, start, end = int(header[BASE]), int(header[START]), int(header[END])
        a = start if first is None else min(end, max(first, start))
        return self._data[:, a - base : end - base]

    # -- the writer ---------------------------------------------------------------------------

    def append(self, n: int) -> FloatArray:
        """``n`` new columns after the newest, for the caller to fill (a view, valid until the
        next write); the oldest beyond ``capacity`` are dropped unless the ring grows. Readers
        on other threads must use ``write``, which fills the columns inside the lock."""
        header = self._header
        if not self._grow and n > self.capacity:
            raise ValueError(f"{n} columns do not fit a ring of {self.capacity}")
        self._make_room(n)
        base, end = int(header[BASE]), int(header[END])
        new = self._data[:, end - base : end - base + n]
        header[END] = end + n
        if not self._grow:
            header[START] = max(int(header[START]), end + n - self.capacity)
        return new

    def write(self, end_index: int, columns: FloatArray) -> None:
        """The columns ending at index ``end_index`` (only the newest ``capacity`` when more);
        columns skipped since the last write read as NaN. Under the sequence lock."""
        n = columns.shape[1]
        if n == 0:
            return
        header = self._header
        header[SEQUENCE] += 1  # odd: a write is under way
        try:
            end = int(header[END])
            first = end_index - n
            if first < end or not end:
                # The first write, or columns before the newest: the ring starts again there.
                header[BASE] = header[START] = header[END] = max(0, first)
            elif first > end:  # skipped columns: NaN, the newest capacity of them at most
                skipped = first - end
                if skipped > self.capacity and not self._grow:
                    skipped = self.capacity
                    header[BASE] = header[START] = header[END] = first - skipped
                self._append_filled(np.full((self.rows, skipped), np.nan))
            if n > self.capacity and not self._grow:
                columns = columns[:, -self.capacity :]
                header[BASE] = header[START] = header[END] = end_index - self.capacity
            self._append_filled(columns)
        finally:
            header[SEQUENCE] += 1  # even: the ring is whole again

    def _append_filled(self, columns: FloatArray) -> None:
        self.append(columns.shape[1])[:] = columns

    def drop_oldest(self, n: int) -> None:
        """Forget the ``n`` oldest columns."""
        header = self._header
        header[START] = min(int(header[START]) + n, int(header[END]))

    def _make_room(self, n: int) -> None:
        header = self._header
        base, start, end = int(header[BASE]), int(header[START]), int(header[END])
        width = self._data.shape[1]
        if end - base + n <= width:
            return
        kept = end - start
        if self._grow and 2 * (kept + n) > width:
            grown = np.empty((self.rows, 2 * (kept + n)))
            grown[:, :kept] = self._data[:, start - base : end - base]
            self._data = grown
            self.capacity = grown.shape[1] // 2
        elif kept:
            self._data[:, :kept] = self._data[:, start - base : end - base]
        header[BASE] = start

    # -- readers (any thread, or any process that maps the header and the buffer) ------------

    def read_since(self, index: int) -> tuple[int, FloatArray]:
        """(first index, rows × columns) copied from ``index`` on, oldest first; from the
        oldest held when ``index`` is older (the reader fell more than the ring behind);
        ``(end, empty)`` when nothing is new, and ``(index, empty)`` when no consistent copy
        could be had (the writer kept writing, or died mid-write)."""
        header = self._header
        for attempt in range(READ_ATTEMPTS):
            before = int(header[SEQUENCE])
            if before % 2:
                time.sleep(0 if attempt < 10 else 0.0005)  # the writer is mid-write
                continue
            base, start, end = int(header[BASE]), int(header[START]), int(header[END])
            first = min(end, max(index, start))
            data = self._copy(first - base, end - base)
            if int(header[SEQUENCE]) == before:
                return (first if data.shape[1] else end), data
        return index, np.zeros((self.rows, 0))

    def _copy(self, a: int, b: int) -> FloatArray:
        """The buffer's columns [a, b), copied (a reader's one copy, checked after)."""
        return self._data[:, a:b].copy()
