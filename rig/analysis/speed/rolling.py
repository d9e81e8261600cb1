"""The last stretch of a few rows of samples, the first row their times: the orbit speed's
look-back window (its last second or two, its centre).

``RollingRows`` is the project's one ring (``rig.analysis.ring.Ring``), grown as the window
needs and dropped by time: a block's columns are written once after the ones before, the oldest
are dropped by moving a start index, and the stretch since a time is a view, so per block the
cost is the block's own columns, not the window's. The first row is time and increases from
column to column, so "since t" is a search.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from rig.analysis.ring import FloatArray, Ring


class RollingRows(Ring):
    """``rows`` rows of float64 samples, the first the time of each column (increasing)."""

    def __init__(self, rows: int, capacity: int = 1024) -> None:
        super().__init__(rows, max(1, capacity // 2), grow=True)

    def times(self) -> FloatArray:
        return self.held()[0]

    def since(self, time: float, *, inclusive: bool = True) -> FloatArray:
        """(rows, k): the columns at ``time`` or after it (after it only, ``inclusive=False``),
        a view valid until the next ``append``."""
        side: Literal["left", "right"] = "left" if inclusive else "right"
        held = self.held()
        return held[:, int(np.searchsorted(held[0], time, side=side)) :]
