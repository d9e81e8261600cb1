"""Reductions over consecutive segments against the same figure computed segment by segment."""

from __future__ import annotations

import math

import numpy as np

from rig import segments
from sim import half_peak_to_peak


def _split(values: np.ndarray, starts: np.ndarray) -> list[np.ndarray]:
    return np.split(values, starts[1:], axis=-1)


def test_half_peak_to_peak_per_segment_equals_sims_on_each_segment() -> None:
    rng = np.random.default_rng(4)
    t = np.arange(2000) / 1000.0
    values = np.vstack(
        [
            np.sin(2 * math.pi * 7.3 * t) + 0.01 * rng.standard_normal(t.size),
            np.round(3 * np.cos(2 * math.pi * 2 * t)),  # flat tops: ties for the extremum
            np.where(t < 1.0, 0.0, 1.0),  # an edge
        ]
    )
    # Segments of 1, 2 and 3 columns (no neighbours to refine by), and longer ones.
    starts = np.array([0, 1, 3, 6, 150, 151, 700, 1333, 1999])
    lengths = segments.lengths_of(starts, values.shape[1])
    ours = segments.half_peak_to_peak(values, starts, lengths)
    for row in range(values.shape[0]):
        expected = [half_peak_to_peak(part) for part in _split(values[row], starts)]
        np.testing.assert_allclose(ours[row], expected, rtol=1e-12, atol=1e-15)


def test_a_segment_holding_a_nan_has_a_nan_amplitude_and_the_others_do_not() -> None:
    values = np.sin(np.arange(300) / 10.0)[None, :].copy()
    values[0, 120] = math.nan
    starts = np.array([0, 100, 200])
    ours = segments.half_peak_to_peak(values, starts, segments.lengths_of(starts, 300))
    assert math.isnan(ours[0, 1])
    assert ours[0, 0] == half_peak_to_peak(values[0, :100])
    assert ours[0, 2] == half_peak_to_peak(values[0, 200:])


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
