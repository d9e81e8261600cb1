"""A recorded run for its figures, read from what the recording stores: no replay.

A recording made by the session (format 1.1 or later, recorded whole, closed cleanly, no gaps) holds
everything `hwm plot` draws: the volts and their calibration, the model's traces and the speed
in use (``/sim``, the live run's own), the drive's input, a min/max overview of every channel
(``/overview``) and the run's run-up curve (``/result/run_up``). Replaying it through the
session (``rig.replay.capture.replay_run``) would only compute the revolutions again (the
comparison, most of a replay's time) to give a run-up curve the file already keeps. So
``read_run`` reads, at the resolution each figure is drawn at:

- the time figure's envelope: the measured x and y from the stored overview level that
  ``envelope_samples_per_bin`` names (a few kB), the model's x and y, the speed and the
  setpoint binned from their traces over the window;
- the speed in use over the whole run, to find the steady holds as a played-back replay does
  (``SteadySpeed`` over the same 1 s blocks, ``rig.replay.opening.PLAYBACK_BLOCK_S``);
- at full resolution only what is drawn sample by sample: each hold's last seconds (orbits,
  load cells, spectra) and the requested window when it is short enough.

The arithmetic is the replay collector's (volts as stored, ``(v - offset) × scale`` with the
calibration chosen as for a replay, float32 rows), so both give the same figures
(tests/rig/replay/test_stored_run.py). ``NotStored`` says why a recording cannot be read this way
(a TDMS file, an older or cut recording, no model traces, gaps, a damaged chunk); ``run_for_
figures`` then replays it.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from recordings import (
    DamagedRecordingError,
    Recording,
    RecordingBase,
    RecordingFormatError,
    open_recording,
)
from recordings import format as fmt
from recordings.overview import reduce_bins
from rig.calibration.history import Calibration
from rig.replay.capture import (
    SETPOINT_TRACE,
    SPEED_TRACE,
    Envelope,
    Float32Array,
    FloatArray,
    ReplayedRun,
    Row,
    SteadyHold,
    SteadySpeed,
    Stretch,
    envelope_rows,
    envelope_samples_per_bin,
    hold_of,
    replay_run,
    run_rows,
    window_indices,
)
from rig.replay.opening import PLAYBACK_BLOCK_S, CalibrationChoice, ReplayError, choose_rig

if TYPE_CHECKING:
    from rig.analysis.run_up import RunUpPoint


class NotStored(Exception):
    """The recording does not store what the figures need; the message says what is missing."""


def _model_trace(row: Row) -> str:
    return f"model_{row.name}"


def _trace_of(row: Row) -> str | None:
    """The ``/sim`` trace that holds a row not measured, or None for a measured one."""
    if row.role == "model":
        return _model_trace(row)
    if row.role in ("speed", "setpoint"):
        return row.name
    return None


def _check_stored(recording: RecordingBase, rows: tuple[Row, ...]) -> Recording:
    if not isinstance(recording, Recording):
        raise NotStored("not an HDF5 recording")
    if not recording.complete:
        raise NotStored("the recording was not closed (still written, or its writer killed)")
    if recording.run_up is None:
        raise NotStored("the recording keeps no run-up curve (an older file, or an event window)")
    if recording.gaps:
        raise NotStored("the recording has gaps")
    have = set(recording.sim_trace_names)
    for row in rows:
        trace = _trace_of(row)
        if trace is not None and trace not in have:
            raise NotStored(f"the recording holds no trace {trace!r}")
    return recording


# Long traces are read in pieces of about this many samples: a fresh process pays for every
# page of memory it touches first (a whole trace in float64 is 48 MB for 10 minutes).
_PIECE = 1 << 19


class _Rows:
    """Reads every row of the run at recording indices, as the replay's collector computes them:
    the stored volts calibrated, the model's traces as recorded, the speed with NaN as 0."""

    def __init__(self, recording: Recording, rows: tuple[Row, ...], calibration: Calibration):
        self._recording = recording
        self.rows = rows
        names = recording.channel_names
        self.measured = [r.name for r in rows if r.role == "measured"]
        self._source_rows = [names.index(name) for name in self.measured]
        cal = [calibration.get(name) for name in self.measured]
        self.offsets = np.array([c.offset_v for c in cal])[:, None]
        self.scales = np.array([c.scale for c in cal])[:, None]

    def stored(self, name: str, start: int, stop: int) -> Float32Array:
        """One ``/sim`` trace over [start, stop) as stored (float32, NaN where none)."""
        values = self._recording.read_sim_indices(start, stop, (name,), np.float32)[name]
        return np.asarray(values, dtype=np.float32)

    @staticmethod
    def as_handed_on(name: str, values: FloatArray) -> FloatArray:
        """A stored trace as the session hands it to the recorder (float64)."""
        values = values.astype(np.float64)
        if name in (SPEED_TRACE, SETPOINT_TRACE):
            # PlaybackSpeedStage and the drive prior's recorded input: a NaN speed is 0.
            return np.nan_to_num(values, nan=0.0)
        return values

    def pieces(
        self, name: str, start: int, stop: int, multiple: int
    ) -> Iterator[tuple[int, Float32Array]]:
        """(first index, stored values) over [start, stop), in pieces of a multiple of
        ``multiple`` samples."""
        piece = max(multiple, (_PIECE // multiple) * multiple)
        for at in range(start, stop, piece):
            yield at, self.stored(name, at, min(stop, at + piece))

    def read(self, start: int, stop: int) -> Float32Array:
        """Every row over [start, stop) at full resolution (read in pieces: the float64 a
        piece is calculated in stays small beside the float32 result)."""
        out = np.empty((len(self.rows), stop - start), dtype=np.float32)
        n_measured = len(self.measured)
        for at in range(start, stop, _PIECE):
            end = min(stop, at + _PIECE)
            part = out[:, at - start : end - start]
            volts = self._recording.read_indices(at, end)[self._source_rows]
            part[:n_measured] = (volts - self.offsets) * self.scales
            for i, row in enumerate(self.rows[n_measured:], start=n_measured):
                trace = _trace_of(row)
                assert trace is not None
                part[i] = self.as_handed_on(trace, self.stored(trace, at, end))
        return out


def _envelope(
    recording: Recording, reader: _Rows, keep: tuple[int, ...], first: int, stop: int
) -> Envelope:
    """The bins of the kept rows that cover [first, stop): measured ones from the stored
    overview (converted as a replay converts every sample: the map is linear, so a bin's
    extremes map onto the extremes of its values), the others binned from their traces."""
    spb = envelope_samples_per_bin(stop - first)
    first_bin, stop_bin = first // spb, -(-stop // spb)
    level = next(k for k in range(fmt.OVERVIEW_LEVELS) if fmt.samples_per_bin(k) == spb)
    rate = recording.sample_rate_hz
    overview = recording.overview(
        level=level, start_s=first / rate, end_s=stop / rate, units="volts"
    )
    if overview.n_bins != stop_bin - first_bin or int(overview.first_index[0]) != first_bin * spb:
        # Never for a file the session wrote: its overview covers every sample.
        raise NotStored("the stored overview does not cover the window")
    names = recording.channel_names
    lows = np.empty((len(keep), stop_bin - first_bin))
    highs = np.empty_like(lows)
    end = min(stop_bin * spb, recording.n_samples)
    for at, row_index in enumerate(keep):
        row = reader.rows[row_index]
        trace = _trace_of(row)
        if trace is None:
            c = reader.measured.index(row.name)
            source = names.index(row.name)
            scale, offset = float(reader.scales[c, 0]), float(reader.offsets[c, 0])
            lo = (overview.min[source] - offset) * scale
            hi = (overview.max[source] - offset) * scale
            lows[at], highs[at] = np.fmin(lo, hi), np.fmax(lo, hi)
            continue
        for index, values in reader.pieces(trace, first_bin * spb, end, spb):
            # float32 extremes, then as handed on: the same as the extremes of the float64s.
            lo, hi = reduce_bins(values[None, :], values[None, :], spb)
            b = (index - first_bin * spb) // spb
            lows[at, b : b + lo.shape[1]] = reader.as_handed_on(trace, lo[0])
            highs[at, b : b + hi.shape[1]] = reader.as_handed_on(trace, hi[0])
    return Envelope(spb, rate, keep, first_bin, lows, highs)


def _holds(
    reader: _Rows, n: int, block: int, min_hold_s: float, rate: float, capture: int
) -> list[SteadyHold]:
    """The steady holds, found as a played-back replay finds them: on the speed's block means."""
    steady = SteadySpeed(round(min_hold_s * rate))
    stretches = []
    for at, values in reader.pieces(SPEED_TRACE, 0, n, block):
        for first in range(at, at + values.shape[0], block):
            speeds = reader.as_handed_on(SPEED_TRACE, values[first - at : first - at + block])
            ended, _ = steady.follow(first, speeds)
            if ended is not None:
                stretches.append(ended)
    last = steady.end()
    if last is not None:
        stretches.append(last)
    speed_row = len(reader.rows) - 2
    holds = []
    for s in stretches:
        start = max(s.start, s.end - capture)
        holds.append(hold_of(s, Stretch(start, rate, reader.read(start, s.end)), speed_row))
    return holds


def read_run(
    path: str | os.PathLike[str],
    *,
    config_path: str | os.PathLike[str] | None = None,
    calibration: CalibrationChoice | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    max_window_s: float = 120.0,
    hold_capture_s: float = 5.0,
) -> ReplayedRun:
    """The run as `hwm plot` draws it, read from the recording (see the module doc). Raises
    NotStored (the recording lacks something: replay it), ReplayError (a bad file or window)
    and ConfigError (a bad rig file)."""

    file = Path(path)
    if not file.exists():
        raise ReplayError(f"{file}: no such file")
    try:
        recording = open_recording(file)
    except (RecordingFormatError, ValueError) as error:
        raise ReplayError(str(error)) from None
    try:
        rig = choose_rig(recording, config_path, calibration)
        config = rig.config
        rows = run_rows(config)
        stored = _check_stored(recording, rows)
        rate = stored.sample_rate_hz
        n = stored.n_samples
        start, end, first, stop = window_indices(n, rate, start_s, end_s)
        reader = _Rows(stored, rows, rig.in_force())
        block = max(config.samples_per_block, round(PLAYBACK_BLOCK_S * rate))
        try:
            envelope = _envelope(stored, reader, envelope_rows(config, rows), first, stop)
            window = None
            if stop - first <= max_window_s * rate:
                window = Stretch(first, rate, reader.read(first, stop))
            capture = max(1, round(hold_capture_s * rate))
            holds = _holds(reader, n, block, config.session.steady_window_s, rate, capture)
            run_up = _stored_run_up(stored)
        except DamagedRecordingError as error:
            raise NotStored(f"a part of the recording cannot be read ({error})") from None
        return ReplayedRun(
            file=file.name,
            description=stored.description,
            simulated=bool(stored.metadata.simulated),
            sample_rate_hz=rate,
            n_samples=n,
            config=config,
            rows=rows,
            envelope=envelope,
            window=window,
            window_s=(start, end),
            holds=tuple(holds),
            notices=rig.notices,
            run_up=run_up,
            run_up_recorded=True,
            origin="recording",
        )
    finally:
        recording.close()


def _stored_run_up(recording: Recording) -> tuple[RunUpPoint, ...]:
    """The run-up curve the recording keeps (read as ``rig.session.record.recorded_run_up``
    reads it, without loading the session: a tenth of a second of imports)."""
    from rig.analysis.run_up import RunUpPoint

    columns = recording.run_up
    if columns is None:
        raise NotStored("the recording keeps no run-up curve")
    return RunUpPoint.from_columns(columns)


def run_for_figures(
    path: str | os.PathLike[str],
    *,
    config_path: str | os.PathLike[str] | None = None,
    channel_map: Mapping[str, str] | None = None,
    calibration: CalibrationChoice | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    before_replay: Callable[[], object] | None = None,
    salvage: bool = False,
) -> ReplayedRun:
    """The run `hwm plot` draws: read from the recording when it stores all of it, else
    replayed through the session (``ReplayedRun.replayed_because`` says why), ``before_replay``
    called first (`hwm plot` compiles the model there if it must). ``salvage``: a damaged or
    cut file replayed at its intact samples."""
    if channel_map:
        because = "a channel map given (a TDMS file)"
    elif salvage:
        because = "salvage asked for (a damaged or cut file, at its intact samples)"
    else:
        try:
            return read_run(
                path,
                config_path=config_path,
                calibration=calibration,
                start_s=start_s,
                end_s=end_s,
            )
        except NotStored as error:
            because = str(error)
    if before_replay is not None:
        before_replay()
    return replay_run(
        path,
        config_path=config_path,
        channel_map=channel_map,
        calibration=calibration,
        start_s=start_s,
        end_s=end_s,
        replayed_because=because,
        salvage=salvage,
    )
