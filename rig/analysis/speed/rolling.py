"""The last stretch of a few rows of samples, kept in one buffer that blocks are appended to.

A stream's consumers that look back over the last second or two (the orbit speed's window, its
centre) would otherwise join a list of per-block arrays at every block. ``RollingRows`` writes a
block's columns once, after the ones before, drops the oldest by moving a start index, and hands
out the stretch since a time as a view: per block, the cost is the block's own columns, not the
window's. The first row is time and increases from column to column, so "since t" is a search.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


class RollingRows:
    """``rows`` rows of float64 samples, the first the time of each column (increasing)."""

    def __init__(self, rows: int, capacity: int = 1024) -> None:
        self._buffer = np.empty((rows, max(1, capacity)))
        self._start = 0  # the oldest column kept
        self._end = 0  # one past the newest

    def __len__(self) -> int:
        return self._end - self._start

    def append(self, n: int) -> FloatArray:
        """``n`` new columns after the newest (a view, for the caller to fill; it stays valid
        until the next ``append``)."""
        end = self._end + n
        if end > self._buffer.shape[1]:
            kept = self._end - self._start
            if 2 * (kept + n) > self._buffer.shape[1]:
                grown = np.empty((self._buffer.shape[0], 2 * (kept + n)))
                grown[:, :kept] = self._buffer[:, self._start : self._end]
                self._buffer = grown
            elif kept:
                self._buffer[:, :kept] = self._buffer[:, self._start : self._end]
            self._start, self._end = 0, kept
            end = kept + n
        new = self._buffer[:, self._end : end]
        self._end = end
        return new

    def drop_oldest(self, n: int) -> None:
        """Forget the ``n`` oldest columns."""
        self._start = min(self._start + n, self._end)

    def times(self) -> FloatArray:
        return self._buffer[0, self._start : self._end]

    def since(self, time: float, *, inclusive: bool = True) -> FloatArray:
        """(rows, k): the columns at ``time`` or after it (after it only, ``inclusive=False``),
        a view valid until the next ``append``."""
        side: Literal["left", "right"] = "left" if inclusive else "right"
        first = self._start + int(np.searchsorted(self.times(), time, side=side))
        return self._buffer[:, first : self._end]
