"""The one moving average (the comparison's 1 ms smoothing, the orbit speed estimate's 10 ms
one): fed block by block it gives the direct formula's averages."""

from __future__ import annotations

import numpy as np
import pytest

from rig.analysis.moving_average import MovingAverage


def _direct_moving_average(values: np.ndarray, width: int) -> np.ndarray:
    """mean(values[i − width + 1 .. i]) at every i, one window at a time (fewer at the start)."""
    return np.array([values[max(0, i - width + 1) : i + 1].mean() for i in range(values.size)])


@pytest.mark.parametrize(("width", "stride"), [(10, 1), (143, 14), (1, 1), (3, 2)])
def test_the_moving_average_fed_block_by_block_equals_the_direct_moving_average(
    width: int, stride: int
) -> None:
    """Blocks of random sizes (shorter than the window too), rows given in parts, the average
    asked at every sample or on a stride's grid: each the mean of its own window."""
    rng = np.random.default_rng(5)
    n = 6000
    rows = np.vstack(
        [
            2e-3 * np.sin(np.arange(n) / 40.0) + 3e-5 * rng.standard_normal(n),
            -1e-3 + 3e-5 * rng.standard_normal(n),
            160.0 + 20.0 * rng.standard_normal((3, n)),
        ]
    )
    expected = np.vstack([_direct_moving_average(row, width) for row in rows])
    scale = np.abs(rows).max(axis=1, keepdims=True)
    smoother = MovingAverage(rows.shape[0], width)
    at = 0
    while at < n:
        size = int(rng.choice([1, 2, width - 1 if width > 1 else 1, int(rng.integers(1, 900))]))
        part = rows[:, at : at + size]
        size = part.shape[1]
        start = (-at) % stride
        picks = slice(start, None, stride)
        out = np.empty((rows.shape[0], len(range(start, size, stride))))
        given = smoother((part[0], part[1], part[2:]), out, picks if stride > 1 else None)
        np.testing.assert_array_equal(given, part)
        # Within rounding of each row's scale (a sum and a difference of the window's values).
        wanted = expected[:, at : at + size][:, picks]
        assert np.all(np.abs(out - wanted) <= 1e-12 * scale)
        at += size
