"""CSV export: a time column and one column per channel, readable by pandas, Excel and MATLAB."""

from __future__ import annotations

from typing import TextIO

import numpy as np

from recordings.base import RecordingBase, Units

# Samples a channel written per step: bounded memory for an hour-long export.
_ROWS_PER_STEP = 100_000


def export_csv(
    recording: RecordingBase,
    out: TextIO,
    start_s: float = 0.0,
    end_s: float | None = None,
    units: Units = "volts",
) -> int:
    """Write start_s <= t < end_s as CSV; lost samples are empty cells. Returns rows written."""
    start, stop = recording.index_range(start_s, end_s)
    unit_names = recording.units_of(units)
    header = ["time_s"] + [
        f"{name} [{unit}]" for name, unit in zip(recording.channel_names, unit_names, strict=True)
    ]
    out.write(",".join(header) + "\n")
    rate = recording.sample_rate_hz
    for at in range(start, stop, _ROWS_PER_STEP):
        end = min(stop, at + _ROWS_PER_STEP)
        data = recording.read_indices(at, end)
        if units == "engineering":
            data = recording.to_engineering(data)
        times = np.arange(at, end, dtype=np.float64) / rate
        table = np.vstack((times, data)).T
        lines = []
        for row in table:
            lines.append(",".join("" if v != v else f"{v:.9g}" for v in row))
        out.write("\n".join(lines) + "\n")
    return stop - start
