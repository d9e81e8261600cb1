"""Reductions over consecutive segments against the same figure computed segment by segment."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig.analysis import segments
from sim import half_peak_to_peak


def _split(values: np.ndarray, starts: np.ndarray) -> list[np.ndarray]:
    return np.split(values, starts[1:], axis=-1)


@pytest.mark.parametrize(
    "starts",
    [
        # Segments of 1, 2 and 3 columns (no neighbours to refine by), and longer ones.
        [0, 1, 3, 6, 150, 151, 700, 1333, 1999],
        # Similar lengths, as revolutions at a steady speed.
        [0, 137, 275, 412, 550, 688, 825, 963, 1100, 1238, 1375, 1513, 1650, 1788, 1925],
        # One segment, the whole array (a block that closes one revolution).
        [0],
    ],
)
def test_half_peak_to_peak_per_segment_equals_sims_on_each_segment(starts: list[int]) -> None:
    rng = np.random.default_rng(4)
    t = np.arange(2000) / 1000.0
    values = np.vstack(
        [
            np.sin(2 * math.pi * 7.3 * t) + 0.01 * rng.standard_normal(t.size),
            np.round(3 * np.cos(2 * math.pi * 2 * t)),  # flat tops: ties for the extremum
            np.where(t < 1.0, 0.0, 1.0),  # an edge
        ]
    )
    lengths = segments.lengths_of(np.array(starts), values.shape[1])
    ours = segments.half_peak_to_peak_per_segment(values, np.array(starts), lengths)
    for row in range(values.shape[0]):
        expected = [half_peak_to_peak(part) for part in _split(values[row], starts)]
        np.testing.assert_allclose(ours[row], expected, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("starts", [[0, 100, 200], [0, 1, 2, 3, 4, 5, 6, 100, 200], [0]])
def test_a_segment_holding_a_nan_has_a_nan_amplitude_and_the_others_do_not(
    starts: list[int],
) -> None:
    values = np.sin(np.arange(300) / 10.0)[None, :].copy()
    values[0, 120] = math.nan
    at = np.array(starts)
    ours = segments.half_peak_to_peak_per_segment(values, at, segments.lengths_of(at, 300))[0]
    expected = [half_peak_to_peak(part) for part in _split(values[0], at)]
    held = len(starts) - 2 if len(starts) > 1 else 0  # the segment that holds sample 120
    assert math.isnan(ours[held]) and math.isnan(expected[held])
    np.testing.assert_array_equal(np.delete(ours, held), np.delete(expected, held))


def test_means_centred_and_changes_per_segment() -> None:
    values = np.arange(20.0).reshape(2, 10) ** 2
    starts = np.array([0, 4, 9])
    lengths = segments.lengths_of(starts, 10)
    assert lengths.tolist() == [4, 5, 1]
    parts = _split(values, starts)
    np.testing.assert_allclose(
        segments.means(values, starts, lengths), np.column_stack([p.mean(axis=1) for p in parts])
    )
    np.testing.assert_allclose(
        segments.centred(values, starts, lengths),
        np.hstack([p - p.mean(axis=1, keepdims=True) for p in parts]),
    )
    np.testing.assert_array_equal(
        segments.changes(values, starts, lengths),
        np.column_stack([p[:, -1] - p[:, 0] for p in parts]),
    )
