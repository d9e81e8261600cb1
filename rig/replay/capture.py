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
- for every steady hold of the run's table (``rig.analysis.holds.find_holds`` over the replay's
  revolutions: the holds `hwm replay` quotes), its last ``hold_capture_s`` at full resolution
  (orbits, load cells and spectra are drawn from these). The holds are known only once the
  run is over, so every row goes to a scratch file as it comes (float32, the rows' own values;
  about 56 bytes a sample with the bundled rig's channels: 0.34 GB for 10 minutes at 10 kS/s,
  on the disk, not in memory) and the holds' tails are read back from it.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal, Protocol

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
    """A steady hold as the figures draw it: one of the run's table's holds
    (``rig.analysis.holds.Hold``, found by ``find_holds`` from the revolutions), ``start_s``–
    ``end_s`` at ``rpm`` (the hold's median revolution speed, as the table quotes it);
    ``tail`` its last seconds at full resolution."""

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


class HeldTimes(Protocol):
    """What the figures take of a table's hold (``rig.analysis.holds.Hold`` has it)."""

    @property
    def speed_rpm(self) -> float: ...
    @property
    def start_time_s(self) -> float: ...
    @property
    def end_time_s(self) -> float: ...


def steady_holds(
    holds: Iterable[HeldTimes],
    rate: float,
    capture: int,
    read: Callable[[int, int], Float32Array],
) -> tuple[SteadyHold, ...]:
    """The figures' holds of the table's ``holds``: each with its last ``capture`` samples
    (all of it when shorter), which ``read(first, stop)`` gives at recording indices. A
    revolution starts and ends on a sample (its times are its indices over the rate)."""
    out = []
    for hold in holds:
        start = round(hold.start_time_s * rate)
        end = round(hold.end_time_s * rate)
        first = max(start, end - capture)
        out.append(
            SteadyHold(
                hold.start_time_s,
                hold.end_time_s,
                float(hold.speed_rpm),
                Stretch(first, rate, read(first, end)),
            )
        )
    return tuple(out)


class _ScratchRows:
    """Every row of the run at full resolution in a scratch file, sample after sample (NaN over
    lost samples), read back by recording index once the holds are known; the file goes when
    closed (a temporary file: the system removes it, on Windows too)."""

    def __init__(self, rows: int) -> None:
        self._rows = rows
        # Open for the collector's life, closed by close(): no context manager fits.
        self._file = tempfile.TemporaryFile(prefix="hwm-plot-")  # noqa: SIM115
        self._start: int | None = None
        self._end = 0

    def write(self, first_index: int, rows: FloatArray) -> None:
        if self._start is None:
            self._start = self._end = first_index
        if first_index > self._end:  # lost samples: NaN over them, in pieces
            for at in range(self._end, first_index, 1 << 16):
                n = min(1 << 16, first_index - at)
                self._file.write(np.full((n, self._rows), np.nan, dtype=np.float32).tobytes())
        self._file.write(np.ascontiguousarray(rows.T, dtype=np.float32).tobytes())
        self._end = first_index + rows.shape[1]

    def read(self, first: int, stop: int) -> Float32Array:
        """The rows over [first, stop), NaN where the file holds none."""
        out = np.full((self._rows, max(0, stop - first)), np.nan, dtype=np.float32)
        if self._start is None:
            return out
        a, b = max(first, self._start), min(stop, self._end)
        if b > a:
            self._file.seek((a - self._start) * self._rows * 4)
            raw = self._file.read((b - a) * self._rows * 4)
            values = np.frombuffer(raw, dtype=np.float32).reshape(b - a, self._rows)
            out[:, a - first : b - first] = values.T
            self._file.seek(0, os.SEEK_END)
        return out

    def close(self) -> None:
        self._file.close()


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
    ) -> None:
        self.rate = sample_rate_hz
        self.n_samples = n_samples
        self._window = window
        self._full_window = full_window
        self._hold_capacity = max(1, round(hold_capture_s * sample_rate_hz))
        start, stop = window
        self.samples_per_bin = envelope_samples_per_bin(stop - start)
        # The envelope's bins that cover the window: [first bin, stop bin).
        self._bins = (start // self.samples_per_bin, -(-stop // self.samples_per_bin))
        self.rows: tuple[Row, ...] = ()
        self.first_index = 0
        self.error: RecorderError | None = None
        self.flushed_samples = 0
        self.keeps_run_up = False  # the replay's curve and holds are in its result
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
        self._scratch = _ScratchRows(n_rows)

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
        ((lo, hi),) = self._envelope.finish()
        self._keep_bins(lo, hi)

    def holds(self, holds: Iterable[HeldTimes]) -> tuple[SteadyHold, ...]:
        """The figures' holds of the replay's table ``holds``, their tails read back; then
        the scratch file goes."""
        try:
            return steady_holds(holds, self.rate, self._hold_capacity, self._scratch.read)
        finally:
            self._scratch.close()

    def discard(self) -> None:
        """The scratch file goes (the replay failed before its holds were asked for)."""
        self._scratch.close()

    # -- what it keeps ----------------------------------------------------------------------

    def _take(self, first: int, rows: FloatArray) -> None:
        if first > self._next:  # lost samples: NaN in the envelope
            self._push_envelope(np.full((rows.shape[0], first - self._next), np.nan))
        self._push_envelope(rows)
        self._next = first + rows.shape[1]
        if self.window is not None:
            start, stop = self._window
            a, b = max(first, start), min(first + rows.shape[1], stop)
            if b > a:
                self.window[:, a - start : b - start] = rows[:, a - first : b - first]
        self._scratch.write(first, rows)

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
        )
        collector.attach(session)
        pending["collector"] = collector
        try:
            result = session.run()
        except BaseException:
            collector.discard()
            raise
        # The table's holds, found from the replay's revolutions: the figures draw these.
        holds = collector.holds(result.holds)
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
        holds=holds,
        notices=plan.notices,
        run_up=recorded if recorded is not None else result.run_up,
        run_up_recorded=recorded is not None,
        origin="replay",
        replayed_because=replayed_because,
        setpoint_recorded=setpoint_recorded,
        revolutions=session.comparison.revolutions,
        result=result,
    )
