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


def _refine(
    values: FloatArray,
    starts: IntArray,
    lengths: IntArray,
    at: IntArray,
    rows: IntArray,
) -> FloatArray:
    """(len(rows), segments): the value of row ``rows[r]`` at column ``at[r]`` of each segment
    (an extreme sample), refined by a parabola through it and its two neighbours when both are
    in the segment (``sim.metrics``'s rule, so that the amplitude does not depend on where the
    samples fall)."""
    n = values.shape[1]
    column = starts + at
    peak = values[rows, column]
    left = values[rows, np.maximum(column - 1, 0)]
    right = values[rows, np.minimum(column + 1, n - 1)]
    curvature = left - 2.0 * peak + right
    with np.errstate(divide="ignore", invalid="ignore"):
        offset = 0.5 * (left - right) / curvature
    refine = (at > 0) & (at < lengths - 1) & (curvature != 0.0) & (np.abs(offset) <= 1.0)
    return np.where(refine, peak - 0.25 * (left - right) * offset, peak)


def _first_hits(values: FloatArray, starts: IntArray, lengths: IntArray) -> IntArray:
    """(rows, segments): where in each segment its largest value first is (argmax), for
    segments of any lengths; NaN as argmax has it (the first NaN)."""
    peak = np.maximum.reduceat(values, starts, axis=1)
    n = values.shape[1]
    # The flat positions of the hits come in row-major order: the key (row, segment) never
    # decreases, and the first of each key is the segment's first hit.
    hits = np.flatnonzero((values == np.repeat(peak, lengths, axis=1)) | np.isnan(values))
    row, column = np.divmod(hits, n)
    segment = np.searchsorted(starts, column, side="right") - 1
    key = row * starts.size + segment
    first = np.flatnonzero(np.concatenate(([True], key[1:] != key[:-1])))
    at = np.zeros(peak.shape, dtype=np.intp)
    at.flat[key[first]] = column[first] - starts[segment[first]]
    return at


def half_peak_to_peak_per_segment(
    values: FloatArray, starts: IntArray, lengths: IntArray
) -> FloatArray:
    """(rows, segments): ``sim.half_peak_to_peak`` of each row over each segment."""
    longest = int(lengths.max())
    n_rows = values.shape[0]
    if starts.size == 1:
        # One segment, the whole array (a block that closes one revolution): along the rows.
        highest, lowest = values.argmax(axis=1)[:, None], values.argmin(axis=1)[:, None]
    elif longest * starts.size <= 2 * values.shape[1]:
        # Segments of similar lengths (revolutions at a steady or slowly changing speed): each
        # gathered into a row of the longest one's length, padded with its own last value (the
        # first extreme is the same), and the extremes found along it.
        padded = starts[:, None] + np.minimum(np.arange(longest), lengths[:, None] - 1)
        gathered = values[:, padded]
        highest, lowest = gathered.argmax(axis=2), gathered.argmin(axis=2)
    else:
        # The minima as the negated maxima of the negated rows.
        both = _first_hits(np.concatenate([values, -values]), starts, lengths)
        highest, lowest = both[:n_rows], both[n_rows:]
    # Both extremes of every row refined at once.
    rows = np.tile(np.arange(n_rows), 2)[:, None]
    refined = _refine(values, starts, lengths, np.concatenate([highest, lowest]), rows)
    return 0.5 * (refined[:n_rows] - refined[n_rows:])


def changes(values: FloatArray, starts: IntArray, lengths: IntArray) -> FloatArray:
    """(rows, segments): each row's last value in each segment less its first."""
    return values[..., starts + lengths - 1] - values[..., starts]
