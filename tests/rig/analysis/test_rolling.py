"""The rolling rows: blocks appended in place, the oldest dropped, the stretch since a time."""

from __future__ import annotations

import numpy as np

from rig.analysis.speed.rolling import RollingRows


def test_the_rows_since_a_time_are_those_of_the_blocks_kept_joined() -> None:
    """Against the blocks kept as a list and joined: after every block (sizes at random, the
    buffer growing and its columns moving to the front many times), the same columns."""
    rng = np.random.default_rng(2)
    rolling = RollingRows(3, capacity=16)
    kept: list[np.ndarray] = []
    t = 0.0
    for _ in range(500):
        n = int(rng.integers(1, 120))
        times = t + np.cumsum(rng.uniform(1e-4, 2e-3, n))
        t = float(times[-1])
        block = np.vstack([times, rng.standard_normal(n), np.arange(n, dtype=np.float64)])
        rolling.append(n)[...] = block
        kept.append(block)
        while len(kept) > 1 and rng.random() < 0.4:
            rolling.drop_oldest(kept.pop(0).shape[1])
        joined = np.hstack(kept)
        assert len(rolling) == joined.shape[1]
        np.testing.assert_array_equal(rolling.times(), joined[0])
        for since in (joined[0, 0] - 1.0, float(rng.choice(joined[0])), t - 0.05, t + 1.0):
            np.testing.assert_array_equal(rolling.since(since), joined[:, joined[0] >= since])
            np.testing.assert_array_equal(
                rolling.since(since, inclusive=False), joined[:, joined[0] > since]
            )


def test_dropping_more_than_is_held_leaves_nothing() -> None:
    rolling = RollingRows(2)
    rolling.append(5)[...] = np.arange(10.0).reshape(2, 5)
    rolling.drop_oldest(8)
    assert len(rolling) == 0 and rolling.since(-1.0).shape == (2, 0)
    rolling.append(2)[...] = [[7.0, 8.0], [1.0, 2.0]]
    np.testing.assert_array_equal(rolling.since(7.5), [[8.0], [2.0]])
