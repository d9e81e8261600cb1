"""Min/max decimation for drawing: about two points per pixel column, peaks kept.

A column of many samples is drawn as its minimum and maximum, in the order they occur, so a
line through them covers exactly the band the samples cover: nothing of a peak is lost however
far the view is zoomed out, and a curve never holds more than ``2 × columns`` points, which is
what keeps pyqtgraph at 30 frames a second (a raw 100 000-point curve per frame manages 6).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.floating]


def min_max(
    times: FloatArray, values: FloatArray, columns: int
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(times, values) with at most ``2 * columns`` points: per column its min and max in time
    order. Fewer samples than that are returned as they are. NaN (lost samples) is skipped
    inside a column; a column of nothing but NaN stays NaN, so the line breaks over a gap."""
    n = int(values.shape[0])
    if columns < 1:
        raise ValueError(f"columns must be >= 1, got {columns}")
    if n <= 2 * columns:
        return np.asarray(times, dtype=np.float64), np.asarray(values, dtype=np.float64)
    per = -(-n // columns)
    whole = n // per
    body = values[: whole * per].reshape(whole, per)
    finite = np.isfinite(body)
    filled_low = np.where(finite, body, np.inf)
    filled_high = np.where(finite, body, -np.inf)
    low_at = filled_low.argmin(axis=1)
    high_at = filled_high.argmax(axis=1)
    first = np.minimum(low_at, high_at)
    second = np.maximum(low_at, high_at)
    base = np.arange(whole) * per
    index = np.empty(2 * whole, dtype=np.int64)
    index[0::2] = base + first
    index[1::2] = base + second
    if whole * per < n:  # the partial last column
        tail = values[whole * per :]
        if np.isfinite(tail).any():
            lo = int(np.nanargmin(tail))
            hi = int(np.nanargmax(tail))
            extra = np.array(sorted((lo, hi)), dtype=np.int64) + whole * per
        else:
            extra = np.array([whole * per, n - 1], dtype=np.int64)
        index = np.concatenate([index, extra])
    out_v = np.asarray(values[index], dtype=np.float64)
    empty = ~finite.any(axis=1)
    if empty.any():
        out_v[: 2 * whole].reshape(whole, 2)[empty] = np.nan
    return np.asarray(times[index], dtype=np.float64), out_v


class ColumnStrip:
    """A scrolling strip chart's min/max columns, kept up to date from new samples only.

    Columns are ``per`` samples wide and aligned on absolute sample indices, so a column once
    complete never changes: each frame folds in only what arrived since the last one, and the
    drawing is the last ``columns`` complete columns plus the one being filled. A jump in the
    indices (lost samples, a reader that fell behind) leaves NaN columns: the line breaks."""

    def __init__(self, rows: int, per: int, columns: int, rate: float) -> None:
        if per < 1 or columns < 1:
            raise ValueError(f"per and columns must be >= 1, got {per}, {columns}")
        self.rows, self.per, self.columns, self.rate = rows, per, columns, rate
        self._lo = np.full((rows, columns), np.nan)
        self._hi = np.full((rows, columns), np.nan)
        self._head = 0  # column number (absolute) of the next complete column
        self._filled = 0
        self._carry: npt.NDArray[np.floating] = np.empty((rows, 0))
        self._next: int | None = None  # sample index expected next

    def push(self, first_index: int, data: npt.NDArray[np.floating]) -> None:
        n = data.shape[1]
        if n == 0:
            return
        if self._next is None:
            self._head = first_index // self.per
            self._carry = np.full((self.rows, first_index - self._head * self.per), np.nan)
        elif first_index > self._next:  # samples missing: NaN over them
            data = np.concatenate((np.full((self.rows, first_index - self._next), np.nan), data), 1)
            first_index = self._next
        elif first_index < self._next:  # already folded in
            skip = self._next - first_index
            if skip >= n:
                return
            data, first_index = data[:, skip:], self._next
        self._next = first_index + data.shape[1]
        samples = np.concatenate((self._carry, data), axis=1) if self._carry.size else data
        complete = samples.shape[1] // self.per
        whole = complete
        if whole:
            body = samples[:, : whole * self.per].reshape(self.rows, whole, self.per)
            lo = np.fmin.reduce(body, axis=2)
            hi = np.fmax.reduce(body, axis=2)
            if whole > self.columns:
                lo, hi = lo[:, -self.columns :], hi[:, -self.columns :]
                self._head += whole - self.columns
                whole = self.columns
            slots = (self._head + np.arange(whole)) % self.columns
            self._lo[:, slots] = lo
            self._hi[:, slots] = hi
            self._head += whole
            self._filled = min(self.columns, self._filled + whole)
        self._carry = samples[:, complete * self.per :].copy()

    def lines(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(times s, rows × points): every column's min then max, oldest first, at the column's
        middle, then the column being filled."""
        first = self._head - self._filled
        slots = (first + np.arange(self._filled)) % self.columns
        lo, hi = self._lo[:, slots], self._hi[:, slots]
        middle = (first + np.arange(self._filled) + 0.5) * self.per / self.rate
        if self._carry.shape[1]:
            with np.errstate(all="ignore"):
                clo = np.fmin.reduce(self._carry, axis=1)[:, None]
                chi = np.fmax.reduce(self._carry, axis=1)[:, None]
            lo = np.concatenate((lo, clo), axis=1)
            hi = np.concatenate((hi, chi), axis=1)
            start = self._head * self.per
            middle = np.append(middle, (start + 0.5 * self._carry.shape[1]) / self.rate)
        times = np.repeat(middle, 2)
        values = np.empty((self.rows, 2 * lo.shape[1]))
        values[:, 0::2] = lo
        values[:, 1::2] = hi
        return times, values

    @property
    def end_index(self) -> int | None:
        return self._next

    @property
    def first_column(self) -> int:
        """The absolute number of the oldest complete column held."""
        return self._head - self._filled

    def complete_since(
        self, column: int
    ) -> tuple[int, npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(first column, lows, highs: rows × columns) of the complete columns from number
        ``column`` on (from the oldest held when that is older); none when there are none. A
        column's middle is at ``(number + 0.5) * per / rate`` seconds."""
        first = max(column, self.first_column)
        count = max(0, self._head - first)
        slots = (first + np.arange(count)) % self.columns
        return first, self._lo[:, slots], self._hi[:, slots]

    def partial(
        self,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float] | None:
        """(lows, highs, the middle of its samples in seconds) of the column being filled,
        None when no sample of it came yet."""
        n = self._carry.shape[1]
        if n == 0:
            return None
        with np.errstate(all="ignore"):
            lo = np.fmin.reduce(self._carry, axis=1)
            hi = np.fmax.reduce(self._carry, axis=1)
        return lo, hi, (self._head * self.per + 0.5 * n) / self.rate
