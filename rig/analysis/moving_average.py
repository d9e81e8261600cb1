"""The one moving average of the project: causal, over ``width`` samples, carried from block to
block, with fewer samples at the start (``MovingAverage``). The comparison smooths the measured
signals with it (1 ms) before their peaks are taken; the orbit speed estimate smooths the mean
position (10 ms) before its angle is taken. scipy's ``uniform_filter1d`` is centred and pads the
array's ends, so a block's last averages would depend on samples not yet read and change when
they arrive; this one gives each sample the mean of it and the ``width − 1`` before it, once."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


class MovingAverage:
    """Causal moving average over ``width`` samples, carried across blocks.

    A block's rows are written once, after the ``width − 1`` samples carried from the block
    before, into a work buffer that is reused from block to block; the average is the difference
    of that buffer's cumulative sums ``width`` apart. The sums start again at every block (from
    the carried samples), so no sum grows over the run and rounding does not build up; the
    result is the direct formula's, mean(v[i − width + 1 .. i]) (fewer samples at the start)."""

    def __init__(self, rows: int, width: int) -> None:
        self.width = width
        self._rows = rows
        self._used = 0  # columns of _work the last block filled, the carried ones included
        self._work = np.zeros((rows, 0))  # the carried samples, then the block's
        self._sums = np.zeros((rows, 1))  # 0, then the cumulative sums of _work

    def __call__(
        self, parts: Sequence[FloatArray], out: FloatArray, picks: slice | None = None
    ) -> FloatArray:
        """Add a block given as consecutive rows in ``parts`` (1-d arrays are one row each);
        write the average at every sample of it, or only at ``picks``, into ``out``. Returns the
        block's rows as given, a view that is valid until the next call."""
        n = parts[0].shape[-1]
        width = self.width
        # The samples the first averages need from the blocks before, to the front.
        carried = min(width - 1, self._used)
        if carried and self._used > carried:
            self._work[:, :carried] = self._work[:, self._used - carried : self._used]
        used = carried + n
        self._used = used
        if self._work.shape[1] < used:
            work = np.empty((self._rows, max(used, 2 * self._work.shape[1])))
            work[:, :carried] = self._work[:, :carried]
            self._work = work
            self._sums = np.zeros((self._rows, work.shape[1] + 1))
        block = self._work[:, carried:used]
        row = 0
        for part in parts:
            rows = 1 if part.ndim == 1 else part.shape[0]
            block[row : row + rows] = part
            row += rows
        if width <= 1:
            out[...] = block if picks is None else block[:, picks]
            return block
        sums = self._sums[:, : used + 1]
        np.cumsum(self._work[:, :used], axis=1, out=sums[:, 1:])
        if carried == width - 1:  # a whole window behind every sample: slices, no gathering
            high = sums[:, width:]
            low = sums[:, :n]
            if picks is not None:
                high, low = high[:, picks], low[:, picks]
            np.subtract(high, low, out=out)
            out /= width
        else:
            ends = np.arange(carried + 1, used + 1)
            if picks is not None:
                ends = ends[picks]
            counts = np.minimum(ends, width)
            np.divide(sums[:, ends] - sums[:, ends - counts], counts, out=out)
        return block
