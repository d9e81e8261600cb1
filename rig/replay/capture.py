"""A recording replayed through the session's pipeline, kept in memory for pictures.

What `hwm plot` draws, whichever way it was obtained: ``ReplayedRun`` (the rows, their envelope
over the window, the window at full resolution, the steady holds' tails, the run-up curve).
This module gets it by replay; ``rig.replay.stored_run`` reads it from a recording that stores it
all, with the same rows, bins, holds and arithmetic, so the two give the same figures.

``replay_run`` opens the file exactly as `hwm replay` does (``rig.replay.opening.open_replay``: the
recording's own rig file and calibration, or the ones given), runs the session over it as fast
as it goes, and collects what the pipeline produced on the way, through the session's recorder
interface (``writer_factory``): per sample the measured channels in their units, the model's
traces, the speed in use and the drive's input. Nothing is recomputed here: the model traces,
the speed and the revolutions are the replay's, so a picture agrees with `hwm replay`'s table.

Memory stays bounded for any length of recording:

- a min/max envelope over the requested window of the traces the time figure draws (x and y
  measured and model, the speed and the setpoint), in bins of an overview level of the
  recording format (``envelope_samples_per_bin``: at most ``ENVELOPE_BINS`` over the window);
- the requested time window at full resolution, when it is at most ``max_window_s`` long;
- for every steady hold (the speed in use within 1 % for at least ``min_hold_s``, judged on
  the mean of each block the session passes: ``SteadySpeed``), its last ``hold_capture_s``
  at full resolution (orbits, load cells and spectra are drawn from these).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from recordings import RecorderError
from recordings import format as fmt
from recordings.errors import DamagedRecordingError
from recordings.overview import OverviewAccumulator
from rig.config import RigConfig
from rig.kinds import Kind, kind_of_channel
from rig.replay.opening import CalibrationChoice, ReplayError

if TYPE_CHECKING:
    from daq import Block
    from recordings import RecordingWriter
    from rig.analysis.revolution import RevolutionFigures
    from rig.analysis.run_up import RunUpPoint
    from rig.session import RunResult, Session

# The session's names of the speed in use and the drive's input (rig.session.context): written
# here so that drawing a stored run does not import the session.
SPEED_TRACE = "speed_rpm"
SETPOINT_TRACE = "setpoint_rpm"

FloatArray = npt.NDArray[np.floating]
Float32Array = npt.NDArray[np.float32]
Role = Literal["measured", "model", "speed", "setpoint"]

ENVELOPE_BINS = 6000
HOLD_TOLERANCE = 0.01  # of the hold's speed
HOLD_TOLERANCE_RPM = 2.0  # at least this much, so that a slow hold's noise does not split it
MIN_HOLD_RPM = 30.0  # below this the drum is at rest: no hold to show


@dataclass(frozen=True, slots=True)
class Row:
    """One collected trace: a channel measured or modelled, or the speed or setpoint."""

    name: str  # the channel's name, or "speed_rpm" / "setpoint_rpm"
    role: Role
    kind: Kind
    units: str


def run_rows(config: RigConfig) -> tuple[Row, ...]:
    """The rows kept of a run, in order: every channel measured, the model's trace of every
    LVDT and load cell, then the speed in use and the drive's input."""
    rows = [
        Row(c.name, "measured", kind_of_channel(c.sensor, c.axis), c.units) for c in config.channels
    ]
    for c in config.channels:
        if c.sensor in ("lvdt", "spring_cell", "damper_cell"):
            rows.append(Row(c.name, "model", kind_of_channel(c.sensor, c.axis), c.units))
    rows.append(Row(SPEED_TRACE, "speed", "speed", "rpm"))
    rows.append(Row(SETPOINT_TRACE, "setpoint", "setpoint", "rpm"))
    return tuple(rows)


def envelope_rows(config: RigConfig, rows: Sequence[Row]) -> tuple[int, ...]:
    """Which of ``rows`` the envelope keeps: what the time figure draws at screen resolution
    (x and y measured and model, the speed in use and the drive's input)."""
    names = {c.name for c in (config.lvdt("x"), config.lvdt("y")) if c is not None}
    return tuple(
        i for i, r in enumerate(rows) if r.name in names or r.role in ("speed", "setpoint")
    )


def envelope_samples_per_bin(window_samples: int) -> int:
    """The envelope's bin: the finest overview level of the recording format that draws the
    window in at most ``ENVELOPE_BINS`` bins (so that a recording's stored overview gives the
    same bins as a replay)."""
    for level in range(fmt.OVERVIEW_LEVELS):
        spb = fmt.samples_per_bin(level)
        if math.ceil(window_samples / spb) <= ENVELOPE_BINS:
            return spb
    return fmt.samples_per_bin(fmt.OVERVIEW_LEVELS - 1)


@dataclass(frozen=True, slots=True, eq=False)
class Stretch:
    """Every row at full resolution from recording index ``first_index`` (NaN where lost)."""

    first_index: int
    sample_rate_hz: float
    data: Float32Array  # rows × samples

    @property
    def n_samples(self) -> int:
        return int(self.data.shape[1])

    def times_s(self) -> FloatArray:
        return (
            self.first_index + np.arange(self.n_samples, dtype=np.float64)
        ) / self.sample_rate_hz


@dataclass(frozen=True, slots=True, eq=False)
class Envelope:
    """Min and max of the rows ``rows`` (indices into the run's rows) over bins of
    ``samples_per_bin`` samples on the grid from index 0, from bin ``first_bin`` on: the bins
    that cover the run's window."""

    samples_per_bin: int
    sample_rate_hz: float
    rows: tuple[int, ...]
    first_bin: int
    min: FloatArray
    max: FloatArray

    def times_s(self) -> FloatArray:
        """The middle of every bin."""
        n = self.min.shape[1]
        return (self.first_bin + np.arange(n) + 0.5) * self.samples_per_bin / self.sample_rate_hz

    def position(self, row: int) -> int:
        """Where run row ``row`` is in ``min``/``max``; KeyError when not kept."""
        try:
            return self.rows.index(row)
        except ValueError:
            raise KeyError(f"row {row} is not in the envelope") from None


@dataclass(frozen=True, slots=True, eq=False)
class SteadyHold:
    """A stretch of steady speed the figures draw: ``start_s``–``end_s`` at ``rpm``; ``tail`` its
    last seconds. Found block by block by ``SteadySpeed``, not from revolutions as the table's
    holds are (``rig.analysis.holds.Hold``), so the two need not be the same stretch."""

    start_s: float
    end_s: float
    rpm: float
    tail: Stretch


Origin = Literal["recording", "replay"]


@dataclass(frozen=True, slots=True, eq=False)
class ReplayedRun:
    """A recorded run as its figures need it, read from the recording or replayed."""

    file: str
    description: str
    simulated: bool
    sample_rate_hz: float
    n_samples: int
    config: RigConfig
    rows: tuple[Row, ...]
    envelope: Envelope
    window: Stretch | None  # the requested window at full resolution, when short enough
    window_s: tuple[float, float]
    holds: tuple[SteadyHold, ...]
    notices: tuple[str, ...]
    # The run-up curve the recording keeps (the live run's), else the replay's.
    run_up: tuple[RunUpPoint, ...] = ()
    run_up_recorded: bool = False
    # "recording": read from what the recording stores (rig.replay.stored_run), no replay; "replay":
    # through the session, and ``replayed_because`` says why the recording was not enough.
    origin: Origin = "replay"
    replayed_because: str = ""
    # The file holds the drive's input (``/sim/setpoint_rpm``); else the setpoint row is the
    # session's stand-in (0), not a recorded command.
    setpoint_recorded: bool = True
    # A replay's revolutions (its RevolutionLog) and result; none when read from the recording.
    revolutions: Sequence[RevolutionFigures] = ()
    result: RunResult | None = None

    @property
    def duration_s(self) -> float:
        return self.n_samples / self.sample_rate_hz

    @property
    def error(self) -> str:
        """Why the replay failed ("" when it did not, or when there was none)."""
        if self.result is None or self.result.ok:
            return ""
        return str(self.result.error)

    def row(self, name: str, role: Role) -> int:
        """Index of the row of ``name`` (a channel, or "speed_rpm") in ``role``; KeyError."""
        for i, r in enumerate(self.rows):
            if r.name == name and r.role == role:
                return i
        raise KeyError(f"no {role} trace {name!r}")

    def has(self, name: str, role: Role) -> bool:
        return any(r.name == name and r.role == role for r in self.rows)


@dataclass(frozen=True, slots=True)
class SteadyStretch:
    """Recording indices [start, end) at one speed: a hold when long and fast enough."""

    start: int
    end: int
    rpm: float  # the mean speed of the stretch's first block


class SteadySpeed:
    """Follows the speed in use block by block and says where a steady stretch ends.

    A block whose mean speed is within ``HOLD_TOLERANCE`` (at least ``HOLD_TOLERANCE_RPM``) of
    the stretch's first block continues it; any other block, or lost samples, ends it. An ended
    stretch at least ``min_hold_samples`` long and at ``MIN_HOLD_RPM`` or faster is a hold. The
    replay's collector and the reader of a stored run both feed it the same blocks."""

    def __init__(self, min_hold_samples: int) -> None:
        self._min_hold = max(1, min_hold_samples)
        self._rpm = math.nan
        self._start = 0
        self._end = 0

    def follow(self, first: int, speeds: FloatArray) -> tuple[SteadyStretch | None, bool]:
        """(the hold the block ended, if any; whether the block starts a new stretch)."""
        rpm = float(np.nanmean(speeds)) if np.isfinite(speeds).any() else math.nan
        reference = self._rpm
        tolerance = max(HOLD_TOLERANCE * abs(reference), HOLD_TOLERANCE_RPM)
        ended: SteadyStretch | None = None
        new = not (math.isfinite(rpm) and abs(rpm - reference) <= tolerance)
        if new:
            ended = self.end()
            self._rpm = rpm
            self._start = first
        self._end = first + speeds.shape[0]
        return ended, new

    def end(self) -> SteadyStretch | None:
        """End the stretch (lost samples, the run's end): the hold it was, if it was one."""
        stretch = SteadyStretch(self._start, self._end, self._rpm)
        self._rpm = math.nan
        self._start = self._end
        if stretch.end - stretch.start >= self._min_hold and stretch.rpm >= MIN_HOLD_RPM:
            return stretch
        return None


class _Ring:
    """The last ``capacity`` samples of every row, for the tail of the current stretch."""

    def __init__(self, rows: int, capacity: int) -> None:
        self.data = np.full((rows, capacity), np.nan, dtype=np.float32)
        self.capacity = capacity
        self.count = 0
        self.end = 0  # recording index one past the newest sample
        self._position = 0  # where the next sample goes

    def reset(self, start_index: int) -> None:
        self.count = 0
        self.end = start_index
        self._position = 0

    def write(self, first_index: int, rows: FloatArray) -> None:
        if self.count and first_index > self.end:  # a gap inside the stretch: NaN over it
            self._put(np.full((rows.shape[0], min(first_index - self.end, self.capacity)), np.nan))
        self._put(rows)
        self.end = first_index + rows.shape[1]

    def _put(self, rows: FloatArray) -> None:
        n = rows.shape[1]
        if n >= self.capacity:
            self.data[:] = rows[:, -self.capacity :]
            self._position = 0
            self.count = self.capacity
            return
        at = self._position
        first = min(n, self.capacity - at)
        self.data[:, at : at + first] = rows[:, :first]
        self.data[:, : n - first] = rows[:, first:]
        self._position = (at + n) % self.capacity
        self.count = min(self.capacity, self.count + n)

    def copy(self) -> Float32Array:
        """The samples held, oldest first."""
        start = (self._position - self.count) % self.capacity
        index = (start + np.arange(self.count)) % self.capacity
        return self.data[:, index].copy()


def hold_of(stretch: SteadyStretch, tail: Stretch, speed_row: int) -> SteadyHold:
    """The hold of ``stretch``, its last samples ``tail``; its speed the tail's mean."""
    rate = tail.sample_rate_hz
    return SteadyHold(
        stretch.start / rate,
        stretch.end / rate,
        float(np.nanmean(tail.data[speed_row])),
        tail,
    )


class RunCollector:
    """Takes the session's recorder calls and keeps the envelope, the window and the holds.

    It stands in for ``RecordingWriter`` (the same calls); ``attach`` gives it the session's
    configuration and calibration before the run starts."""

    def __init__(
        self,
        n_samples: int,
        sample_rate_hz: float,
        *,
        window: tuple[int, int],
        full_window: bool,
        hold_capture_s: float,
        min_hold_s: float,
    ) -> None:
        self.rate = sample_rate_hz
        self.n_samples = n_samples
        self._window = window
        self._full_window = full_window
        self._hold_capacity = max(1, round(hold_capture_s * sample_rate_hz))
        self._steady = SteadySpeed(round(min_hold_s * sample_rate_hz))
        start, stop = window
        self.samples_per_bin = envelope_samples_per_bin(stop - start)
        # The envelope's bins that cover the window: [first bin, stop bin).
        self._bins = (start // self.samples_per_bin, -(-stop // self.samples_per_bin))
        self.rows: tuple[Row, ...] = ()
        self.first_index = 0
        self.error: RecorderError | None = None
        self.flushed_samples = 0
        self.keeps_run_up = False  # the replay's curve is in its result
        self.holds: list[SteadyHold] = []
        self._pending: Block | None = None
        self._next = 0
        self._bins_out = 0  # envelope bins emitted so far, from index 0

    # -- before the run -------------------------------------------------------------------

    def attach(self, session: Session) -> None:
        config = session.config
        source_names = session.source.channel_names
        self._source_rows = [source_names.index(c.name) for c in config.channels]
        cal = [session.calibration.get(c.name) for c in config.channels]
        self._offsets = np.array([c.offset_v for c in cal])[:, None]
        self._scales = np.array([c.scale for c in cal])[:, None]
        self.rows = run_rows(config)
        self._model_names = [f"model_{r.name}" for r in self.rows if r.role == "model"]
        n_rows = len(self.rows)
        self._speed_row = n_rows - 2
        self._envelope_rows = envelope_rows(config, self.rows)
        self._envelope = OverviewAccumulator(
            len(self._envelope_rows), self.samples_per_bin, 2, 1, np.dtype(np.float64)
        )
        self._env_min: list[FloatArray] = []
        self._env_max: list[FloatArray] = []
        self.window: Float32Array | None = None
        if self._full_window:
            start, stop = self._window
            self.window = np.full((n_rows, stop - start), np.nan, dtype=np.float32)
        self._ring = _Ring(n_rows, self._hold_capacity)

    # -- the recorder's interface, called by the session thread -----------------------------

    def start(self) -> None:
        return None

    def submit(self, block: Block, *, timeout_s: float = 0.0) -> None:
        self._pending = block

    def submit_sim(
        self, first_index: int, traces: Mapping[str, FloatArray], *, timeout_s: float = 0.0
    ) -> None:
        block = self._pending
        if block is None or block.first_index != first_index:
            raise RecorderError(f"model traces at {first_index} without their block")
        self._pending = None
        volts = block.volts[self._source_rows].astype(np.float32).astype(np.float64)
        measured = (volts - self._offsets) * self._scales
        n = block.n_samples
        nan = np.full(n, np.nan)
        model = [traces.get(name, nan) for name in self._model_names]
        rows = np.vstack(
            [measured, *model, traces.get(SPEED_TRACE, nan), traces.get(SETPOINT_TRACE, nan)]
        )
        self._take(first_index, rows)
        self.flushed_samples = block.end_index

    def add_event(self, sample_index: int, kind: str, message: str) -> None:
        return None

    def add_gap(self, first_index: int, count: int) -> None:
        return None

    def close(self) -> None:
        self._close_stretch(self._steady.end())
        ((lo, hi),) = self._envelope.finish()
        self._keep_bins(lo, hi)

    # -- what it keeps ----------------------------------------------------------------------

    def _take(self, first: int, rows: FloatArray) -> None:
        if first > self._next:  # lost samples: NaN in the envelope, the stretch ends
            self._push_envelope(np.full((rows.shape[0], first - self._next), np.nan))
            self._close_stretch(self._steady.end())
        self._push_envelope(rows)
        self._next = first + rows.shape[1]
        if self.window is not None:
            start, stop = self._window
            a, b = max(first, start), min(first + rows.shape[1], stop)
            if b > a:
                self.window[:, a - start : b - start] = rows[:, a - first : b - first]
        ended, new = self._steady.follow(first, rows[self._speed_row])
        self._close_stretch(ended)
        if new:
            self._ring.reset(first)
        self._ring.write(first, rows)

    def _push_envelope(self, rows: FloatArray) -> None:
        if self._next >= self._bins[1] * self.samples_per_bin:
            return  # past the window: nothing more is kept
        kept = rows[list(self._envelope_rows)]
        for at in range(0, kept.shape[1], 1 << 16):  # a long gap in pieces
            ((lo, hi),) = self._envelope.push(kept[:, at : at + (1 << 16)])
            self._keep_bins(lo, hi)

    def _keep_bins(self, lo: FloatArray, hi: FloatArray) -> None:
        """Of the bins just completed, those that cover the window."""
        first = self._bins_out
        self._bins_out += lo.shape[1]
        a = max(0, self._bins[0] - first)
        b = min(lo.shape[1], self._bins[1] - first)
        if b > a:
            self._env_min.append(lo[:, a:b])
            self._env_max.append(hi[:, a:b])

    def _close_stretch(self, ended: SteadyStretch | None) -> None:
        if ended is None or not self._ring.count:
            return
        tail = self._ring.copy()
        first = self._ring.end - tail.shape[1]
        self.holds.append(hold_of(ended, Stretch(first, self.rate, tail), self._speed_row))

    def envelope(self) -> Envelope:
        n = len(self._envelope_rows)
        lo = np.concatenate(self._env_min, axis=1) if self._env_min else np.empty((n, 0))
        hi = np.concatenate(self._env_max, axis=1) if self._env_max else np.empty((n, 0))
        return Envelope(self.samples_per_bin, self.rate, self._envelope_rows, self._bins[0], lo, hi)


def window_indices(
    n_samples: int, rate: float, start_s: float | None, end_s: float | None
) -> tuple[float, float, int, int]:
    """The window asked for, checked against the recording: (start s, end s, first index,
    stop index). Raises ReplayError."""
    duration = n_samples / rate
    start = 0.0 if start_s is None else start_s
    end = duration if end_s is None else min(end_s, duration)
    if not (math.isfinite(start) and math.isfinite(end)):
        raise ReplayError(f"--start/--end must be finite numbers, got {start}..{end}")
    if start < 0 or start >= duration:
        raise ReplayError(f"--start {start:g} s: outside the recording (0 to {duration:.3f} s)")
    if end <= start:
        raise ReplayError(f"--end {end:g} s: must be after --start {start:g} s")
    # As RecordingBase.index_range: a hair of tolerance so that t = k / rate lands on sample k.
    first = min(n_samples, max(0, math.ceil(start * rate - 1e-6)))
    stop = min(n_samples, max(0, math.ceil(end * rate - 1e-6)))
    if stop - first < 2:
        # Between two samples, or after the last one (which is 1/rate before the end): nothing
        # to draw a line, a hold or a spectrum from (an empty window failed deep in the reader).
        raise ReplayError(
            f"the window {start:.10g} to {end:.10g} s holds {max(0, stop - first)} sample(s) "
            f"of the recording, at least 2 needed (one every {1e3 / rate:g} ms, the last at "
            f"{(n_samples - 1) / rate:.4f} s)"
        )
    return start, end, first, stop


def replay_run(
    path: str | os.PathLike[str],
    *,
    config_path: str | os.PathLike[str] | None = None,
    channel_map: Mapping[str, str] | None = None,
    calibration: CalibrationChoice | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    max_window_s: float = 120.0,
    hold_capture_s: float = 5.0,
    playback: bool = True,
    replayed_because: str = "",
    salvage: bool = False,
) -> ReplayedRun:
    """Replay the file through the session and collect it (see the module doc). Raises
    ReplayError (a bad file or window) and ConfigError (a bad rig file). ``salvage``: a
    damaged or cut file at its intact samples (``open_replay``'s).

    ``playback`` (the default): the model traces the recording holds are played back rather
    than the model integrated again (``open_replay``'s ``playback``): the same revolutions and
    summary as `hwm replay` within float32 rounding, in a fraction of the time."""
    from rig.replay.opening import open_replay
    from rig.session.record import recorded_run_up

    pending: dict[str, object] = {}

    def factory(_path: Path, first_index: int) -> RecordingWriter:
        collector = pending["collector"]
        assert isinstance(collector, RunCollector)
        collector.first_index = first_index
        return collector  # type: ignore[return-value]  # the writer's interface, in memory

    plan = open_replay(
        path,
        config_path=config_path,
        channel_map=channel_map,
        calibration=calibration,
        writer_factory=factory,
        playback=playback,
        salvage=salvage,
    )
    try:
        recording = plan.recording
        session = plan.session
        rate = recording.sample_rate_hz
        n = recording.n_samples
        start, end, first, stop = window_indices(n, rate, start_s, end_s)
        full = (stop - first) <= max_window_s * rate
        collector = RunCollector(
            n,
            rate,
            window=(first, stop),
            full_window=full,
            hold_capture_s=hold_capture_s,
            min_hold_s=session.config.session.steady_window_s,
        )
        collector.attach(session)
        pending["collector"] = collector
        result = session.run()
        simulated = bool(recording.metadata.simulated)
        description = recording.description
        try:
            recorded = recorded_run_up(recording)
        except DamagedRecordingError:  # a salvaged file's kept curve: the replay's own instead
            recorded = None
        setpoint_recorded = SETPOINT_TRACE in getattr(recording, "sim_trace_names", ())
    finally:
        plan.recording.close()
    return ReplayedRun(
        file=Path(path).name,
        description=description,
        simulated=simulated,
        sample_rate_hz=rate,
        n_samples=n,
        config=session.config,
        rows=collector.rows,
        envelope=collector.envelope(),
        window=Stretch(first, rate, collector.window) if collector.window is not None else None,
        window_s=(start, end),
        holds=tuple(collector.holds),
        notices=plan.notices,
        run_up=recorded if recorded is not None else result.run_up,
        run_up_recorded=recorded is not None,
        origin="replay",
        replayed_because=replayed_because,
        setpoint_recorded=setpoint_recorded,
        revolutions=session.comparison.revolutions,
        result=result,
    )
