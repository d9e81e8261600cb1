"""rig.analysis.ring.Ring: the newest columns by index, every held stretch one view."""

from __future__ import annotations

import numpy as np
import pytest

from rig.analysis.ring import Ring


def _columns(first: int, n: int) -> np.ndarray:
    """Two rows whose values are their column's index (and its negative)."""
    index = np.arange(first, first + n, dtype=np.float64)
    return np.vstack((index, -index))


def test_the_newest_capacity_columns_are_held_in_order_across_many_wraps() -> None:
    """Blocks of 1 to 7 columns through a ring of 10: after each, the held columns are the
    newest 10 (fewer at first), oldest first, in one contiguous view."""
    ring = Ring(2, 10)
    end = 0
    for k in range(200):
        n = 1 + k % 7
        ring.write(end + n, _columns(end, n))
        end += n
        held = ring.held()
        first = max(0, end - 10)
        np.testing.assert_array_equal(held, _columns(first, end - first))
        assert held.base is not None  # a view of the buffer, not a joined copy
        assert (ring.start_index, ring.end_index, len(ring)) == (first, end, end - first)


def test_read_since_copies_what_is_new_from_the_oldest_held() -> None:
    ring = Ring(2, 10)
    ring.write(25, _columns(0, 25))  # more than the ring: the newest 10 only
    first, data = ring.read_since(18)
    assert first == 18
    np.testing.assert_array_equal(data, _columns(18, 7))
    first, data = ring.read_since(3)  # fell behind: from the oldest held
    assert first == 15
    np.testing.assert_array_equal(data, _columns(15, 10))
    first, data = ring.read_since(25)  # nothing new
    assert (first, data.shape) == (25, (2, 0))


def test_skipped_columns_read_as_nan() -> None:
    ring = Ring(1, 10)
    ring.write(4, _columns(0, 4)[:1])
    ring.write(9, _columns(7, 2)[:1])  # 4, 5 and 6 skipped
    first, data = ring.read_since(0)
    assert first == 0
    assert data[0, :4].tolist() == [0, 1, 2, 3]
    assert np.isnan(data[0, 4:7]).all() and data[0, 7:].tolist() == [7, 8]


def test_a_growing_ring_keeps_what_is_not_dropped() -> None:
    ring = Ring(2, 2, grow=True)
    ring.append(5)[:] = _columns(0, 5)
    ring.append(6)[:] = _columns(5, 6)
    np.testing.assert_array_equal(ring.held(), _columns(0, 11))
    ring.drop_oldest(8)
    ring.append(3)[:] = _columns(11, 3)
    np.testing.assert_array_equal(ring.held(), _columns(8, 6))
    np.testing.assert_array_equal(ring.held(12), _columns(12, 2))


def test_a_fixed_ring_refuses_more_columns_than_it_holds_to_fill() -> None:
    with pytest.raises(ValueError, match="do not fit"):
        Ring(1, 4).append(5)
