"""CSV export: a time column, one column per channel and one per model trace, readable by pandas,
Excel and MATLAB. The header row names every column's unit: ``lvdt_x [mm]``."""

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
    units: Units = "engineering",
    *,
    sim: bool = True,
) -> int:
    """Write start_s <= t < end_s as CSV; lost samples are empty cells. Returns rows written.

    ``units``: the channels in engineering units (mm, N: the calibration stored with them) or as
    read ("volts"). ``sim``: the model traces of an HDF5 recording (``model_<channel>`` in the
    channel's engineering unit, the speed estimate ``speed_rpm``, the drive's ``setpoint_rpm``,
    …) follow the channels, each in its own unit whatever ``units`` says; NaN (none recorded)
    is an empty cell."""
    start, stop = recording.index_range(start_s, end_s)
    unit_names = recording.units_of(units)
    header = ["time_s"] + [
        f"{name} [{unit}]" for name, unit in zip(recording.channel_names, unit_names, strict=True)
    ]
    sim_names: tuple[str, ...] = tuple(getattr(recording, "stored_sim_traces", ())) if sim else ()
    if sim_names:
        sim_units = recording.sim_trace_units  # type: ignore[attr-defined]
        read_sim = recording.read_sim_indices  # type: ignore[attr-defined]
        header += [
            f"{name} [{unit}]" if unit else name
            for name, unit in zip(sim_names, sim_units, strict=True)
        ]
    out.write(",".join(header) + "\n")
    rate = recording.sample_rate_hz
    for at in range(start, stop, _ROWS_PER_STEP):
        end = min(stop, at + _ROWS_PER_STEP)
        data = recording.read_indices(at, end)
        if units == "engineering":
            data = recording.to_engineering(data)
        columns = [np.arange(at, end, dtype=np.float64) / rate, *data]
        if sim_names:
            traces = read_sim(at, end)
            columns += [traces[name] for name in sim_names]
        table = np.vstack(columns).T
        lines = []
        for row in table:
            lines.append(",".join("" if v != v else f"{v:.9g}" for v in row))
        out.write("\n".join(lines) + "\n")
    return stop - start
