"""Min/max decimation: every column's extremes kept, in time order, at most two per column."""

from __future__ import annotations

import numpy as np
import pytest

from gui.decimate import ColumnStrip, min_max


def test_every_columns_extremes_are_kept_in_time_order() -> None:
    rng = np.random.default_rng(7)
    values = rng.normal(size=10_007)
    times = np.arange(values.size) / 1000.0
    t, v = min_max(times, values, 100)
    assert v.size <= 2 * 100 + 2
    assert np.all(np.diff(t) >= 0)
    per = -(-values.size // 100)
    for column in range(values.size // per):
        chunk = values[column * per : (column + 1) * per]
        inside = v[(t >= times[column * per]) & (t < times[column * per] + per / 1000.0 - 1e-12)]
        assert inside.min() == chunk.min()
        assert inside.max() == chunk.max()
    assert v.max() == values.max() and v.min() == values.min()


def test_a_short_trace_is_returned_whole() -> None:
    values = np.array([1.0, 3.0, 2.0])
    t, v = min_max(np.arange(3.0), values, 10)
    np.testing.assert_array_equal(v, values)
    np.testing.assert_array_equal(t, np.arange(3.0))


def test_a_column_of_lost_samples_stays_a_gap() -> None:
    values = np.arange(1000, dtype=np.float64)
    values[300:400] = np.nan  # exactly columns 3 of 10
    t, v = min_max(np.arange(1000.0), values, 10)
    gap = (t >= 300) & (t < 400)
    assert np.isnan(v[gap]).all() and gap.any()
    assert np.isfinite(v[~gap]).all()


def test_columns_must_be_positive() -> None:
    with pytest.raises(ValueError, match="columns"):
        min_max(np.arange(3.0), np.arange(3.0), 0)


def test_a_strip_folded_frame_by_frame_equals_one_decimation_of_everything() -> None:
    rng = np.random.default_rng(3)
    data = rng.normal(size=(3, 5_003))
    strip = ColumnStrip(3, 50, 40, 1000.0)
    at = 0
    for n in (7, 300, 1, 1_000, 2_500, 1_195):  # frames of any size
        strip.push(at, data[:, at : at + n])
        at += n
    times, values = strip.lines()
    # the last 40 whole columns (samples 3000..5000) and the partial one (5000..5003)
    for k in range(40):
        column = data[:, 3_000 + 50 * k : 3_050 + 50 * k]
        np.testing.assert_array_equal(values[:, 2 * k], column.min(axis=1))
        np.testing.assert_array_equal(values[:, 2 * k + 1], column.max(axis=1))
        assert times[2 * k] == pytest.approx((3_000 + 50 * k + 25) / 1000.0)
    np.testing.assert_array_equal(values[:, -1], data[:, 5_000:].max(axis=1))
    assert values.shape[1] == 2 * 41


def test_a_strip_breaks_its_line_over_missing_samples() -> None:
    strip = ColumnStrip(1, 10, 100, 100.0)
    strip.push(0, np.ones((1, 100)))
    strip.push(200, np.ones((1, 100)))  # samples 100..199 never came
    _, values = strip.lines()
    assert np.isnan(values[0, 20:40]).all()
    assert np.isfinite(values[0, :20]).all() and np.isfinite(values[0, 40:]).all()
