"""Reductions over consecutive segments of the columns of a (rows × samples) array.

The comparison cuts a stream into revolutions of different lengths; these compute a figure of
every row over every revolution at once (``numpy`` ``reduceat``), so the work per revolution is
no Python loop. Segments are given by their first columns ``starts`` (increasing, the first 0)
and run to the next one's start, the last to the end of the array; each holds at least one
column.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]


def lengths_of(starts: IntArray, n_columns: int) -> IntArray:
    """The number of columns of each segment."""
    return np.diff(np.append(starts, n_columns))


def sums(values: FloatArray, starts: IntArray) -> FloatArray:
    """(rows, segments): the sum of each row over each segment."""
    return np.add.reduceat(values, starts, axis=-1)


def means(values: FloatArray, starts: IntArray, lengths: IntArray) -> FloatArray:
    return sums(values, starts) / lengths


def centred(values: FloatArray, starts: IntArray, lengths: IntArray) -> FloatArray:
    """Each row less its mean over the segment each column belongs to."""
    return values - np.repeat(means(values, starts, lengths), lengths, axis=-1)


def _refined_maxima(values: FloatArray, starts: IntArray, lengths: IntArray) -> FloatArray:
    """(rows, segments): each row's largest value over each segment, refined by a parabola
    through the largest sample and its two neighbours when both are in the segment
    (``sim.metrics``'s rule, so that the amplitude does not depend on where the samples fall);
    NaN where the segment holds a NaN."""
    peak = np.maximum.reduceat(values, starts, axis=1)
    n = values.shape[1]
    # The first column of each segment holding its maximum (argmax per segment): the flat
    # positions of the hits come in row-major order, so the key (row, segment) never decreases.
    hits = np.flatnonzero(values == np.repeat(peak, lengths, axis=1))
    row, column = np.divmod(hits, n)
    key = row * starts.size + np.searchsorted(starts, column, side="right") - 1
    first = np.flatnonzero(np.concatenate(([True], key[1:] != key[:-1])))
    index = np.zeros(peak.shape, dtype=np.intp)  # a NaN segment has no hit: its peak is NaN
    index.flat[key[first]] = column[first]
    inside = index - starts
    rows = np.arange(values.shape[0])[:, None]
    left = values[rows, np.maximum(index - 1, 0)]
    right = values[rows, np.minimum(index + 1, n - 1)]
    curvature = left - 2.0 * peak + right
    with np.errstate(divide="ignore", invalid="ignore"):
        offset = 0.5 * (left - right) / curvature
    refine = (inside > 0) & (inside < lengths - 1) & (curvature != 0.0) & (np.abs(offset) <= 1.0)
    return np.where(refine, peak - 0.25 * (left - right) * offset, peak)


def half_peak_to_peak(values: FloatArray, starts: IntArray, lengths: IntArray) -> FloatArray:
    """(rows, segments): ``sim.half_peak_to_peak`` of each row over each segment."""
    # The minima as the negated maxima of the negated rows (the refinement is odd in the
    # values, so this is exact): one pass for both.
    rows = values.shape[0]
    extrema = _refined_maxima(np.concatenate([values, -values]), starts, lengths)
    return 0.5 * (extrema[:rows] + extrema[rows:])


def changes(values: FloatArray, starts: IntArray, lengths: IntArray) -> FloatArray:
    """(rows, segments): each row's last value in each segment less its first."""
    return values[..., starts + lengths - 1] - values[..., starts]
