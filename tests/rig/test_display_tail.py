"""The display ring's tail read: exactly the samples since an index, across the wrap."""

from __future__ import annotations

import numpy as np

from rig.display_tail import TailRing, install
from rig.session import RingBuffer


def _written(ring: TailRing, blocks: list[int]) -> np.ndarray:
    at = 0
    everything = []
    for n in blocks:
        rows = np.vstack([np.arange(at, at + n, dtype=np.float64), -np.arange(at, at + n)])
        ring.write(at + n, rows)
        everything.append(rows)
        at += n
    return np.concatenate(everything, axis=1)


def test_read_since_gives_only_the_new_samples_across_the_wrap() -> None:
    ring = TailRing(("a", "b"), 100, 10.0)
    truth = _written(ring, [30, 30, 30, 25])  # 115 written, the last 100 held, wrapped
    assert ring.end_index == 115
    first, data = ring.read_since(90)
    assert first == 90
    np.testing.assert_array_equal(data, truth[:, 90:115])
    first, data = ring.read_since(0)  # fell behind: from the oldest sample held
    assert first == 15
    np.testing.assert_array_equal(data, truth[:, 15:115])
    first, data = ring.read_since(115)
    assert first == 115 and data.shape == (2, 0)
    times, whole = ring.read()  # the ordinary read is unchanged
    np.testing.assert_array_equal(whole, truth[:, 15:])
    np.testing.assert_array_equal(times, np.arange(15, 115) / 10.0)


def test_install_replaces_a_plain_ring_and_leaves_anything_else_alone() -> None:
    class Holder:
        def __init__(self, ring: object) -> None:
            self.display = ring

    plain = Holder(RingBuffer(("a",), 10, 1.0))
    tail = install(plain)
    assert isinstance(tail, TailRing) and plain.display is tail
    assert (tail.names, tail.capacity, tail.rate) == (("a",), 10, 1.0)
    other = Holder(object())
    assert install(other) is None
