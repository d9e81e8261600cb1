"""A run of the rig: blocks from a source, calibrated, fanned out to the recorder, the live model,
the comparison, the alarms and the display buffers; the drive commanded by a spin profile.

Threads (docs/architecture.md): the card's driver thread (real card) or none (simulated card,
replay) fills the source; one session thread reads blocks and does everything below in order;
the recorder writes on its own thread behind a bounded queue. Nothing here waits on a consumer:
the recorder's queue refuses a block when full (a fault: reported, recorded, the rig made safe),
and the display side only ever takes the latest snapshot or a frame from a queue that drops its
oldest frame when nobody reads it (``frames_skipped`` counts them).

Per block, on the session thread:
 1. the volts are rounded to float32, what the recording keeps, so that replaying a recording
    repeats this run's arithmetic exactly;
 2. calibration (rig/calibration.py) gives mm and N, and SI for the model;
 3. the drum speed: tach, speed monitor, or the LVDT orbit, else the commanded speed
    (rig/speed_estimate.py);
 4. the live model advances over the block at that speed, from its own state; its unbalance phase
    is then nudged so that its orbit turns in phase with the measured one (``phase_gain`` of the
    remaining angle per block), which keeps the two curves overlaid;
 5. alarms: those on channels right after calibration (a trip must not wait for the model),
    those on the speed and the model's residual once known; a critical one trips the interlock;
 6. the block and the model's traces go to the recorder;
 7. the comparison cuts revolutions and updates the figures; the display rings and the snapshot
    are updated.

Any fault (device lost, overflow, timeout, recorder error, an exception here) ends the run in the
safe state (enable off, setpoint 0), with an event recorded and the recording closed.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import queue
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt

from daq import (
    Block,
    BlockSource,
    DaqConfigurationError,
    DaqError,
    DaqOverflowError,
    DaqTimeoutError,
    DeviceLostError,
    RigOutputs,
)
from recordings import (
    CalibrationInfo,
    ChannelInfo,
    RecorderError,
    RecordingMetadata,
    RecordingWriter,
)
from rig.alarms import AlarmMonitor, AlarmTransition, Interlock, Level
from rig.calibration import Calibration
from rig.comparison import Comparison, ForceChannel, RevolutionFigures, Summary
from rig.config import ChannelConfig, RigConfig
from rig.profiles import SpinProfile
from rig.recording_sink import ContinuousSink, EventWindowSink, Sink
from rig.speed_estimate import (
    RPM_PER_RAD_S,
    DriveFollower,
    MonitorSpeed,
    OrbitSpeed,
    SpeedEstimate,
    TachSpeed,
    orbit_phase_offset,
)
from sim import LiveModel, Trace

FloatArray = npt.NDArray[np.float64]
State = Literal["idle", "running", "finished", "failed"]
SETPOINT_TRACE = "setpoint_rpm"
SPEED_TRACE = "speed_rpm"


def _describe(error: BaseException) -> str:
    """``Type: message (at file:line)``: one line saying what failed where."""
    frames = traceback.extract_tb(error.__traceback__)
    where = f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
    return f"{type(error).__name__}: {error}{where}"


class ControlRefused(RuntimeError):
    """An operator command the session will not carry out; the message says why."""


ControlMode = Literal["profile", "manual", "none"]


@dataclass(frozen=True, slots=True)
class SessionEvent:
    sample_index: int
    kind: str
    message: str


@dataclass(frozen=True, slots=True)
class RecordingPlan:
    """Where and how to record: ``mode`` "all" or "events" (windows around events)."""

    path: Path
    metadata: RecordingMetadata = field(default_factory=RecordingMetadata)
    mode: Literal["all", "events"] = "all"


@dataclass(frozen=True, slots=True)
class Snapshot:
    """What a display or the CLI shows; a new one after every block (immutable, share freely)."""

    state: State
    samples_acquired: int
    samples_expected: int | None
    time_s: float
    speed_rpm: float
    speed_source: str
    setpoint_rpm: float
    alarm_levels: Mapping[str, str]
    worst_alarm: str
    interlock_tripped: bool
    interlock_reason: str
    last_revolution: RevolutionFigures | None
    running_summary: Summary | None
    revolutions: int
    events: int
    samples_lost: int
    recorder_flushed_samples: int
    error: str | None
    block_arrival: float  # clock time the newest block was read
    published: float  # clock time this snapshot was made
    drive_enabled: bool = False
    control: ControlMode = "none"  # who sets the speed: the profile, the operator, or nobody


@dataclass(frozen=True, slots=True)
class InterlockTrip:
    """The interlock tripped at ``sample_index`` (``time_s`` into the run) because of ``reason``
    (an alarm's critical level; a fault is the run's ``error`` instead)."""

    sample_index: int
    time_s: float
    reason: str


@dataclass(frozen=True, slots=True)
class RunResult:
    """The end of a run: what was acquired, lost, recorded, compared and why it ended."""

    state: State
    error: str | None
    samples_per_channel: int
    samples_expected: int | None
    samples_lost: int
    gaps: tuple[tuple[int, int], ...]
    revolutions: int
    summary: Summary | None
    events: tuple[SessionEvent, ...]
    recordings: tuple[str, ...]
    interlock_reason: str
    speed_sources: tuple[str, ...]
    # Every trip by an alarm (a reset and a new crossing trip again), first first.
    trips: tuple[InterlockTrip, ...] = ()
    # Why the run ended before its end, when it was stopped ("stopped by the operator ...").
    stopped: str = ""

    @property
    def ok(self) -> bool:
        """The run did not fail (a trip is no failure: see ``interlock_tripped``)."""
        return self.state == "finished" and self.error is None

    @property
    def interlock_tripped(self) -> bool:
        """An alarm tripped the interlock during the run (the run went on, recording)."""
        return bool(self.trips)

    def as_dict(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        out["ok"] = self.ok
        return out


class RingBuffer:
    """The last ``capacity`` samples of ``rows`` signals, for a display to redraw from.

    The session writes; any thread reads a consistent copy with ``read``."""

    def __init__(self, names: tuple[str, ...], capacity: int, sample_rate_hz: float) -> None:
        self.names = names
        self.capacity = capacity
        self.rate = sample_rate_hz
        self._data = np.full((len(names), capacity), np.nan)
        self._end = 0  # acquisition index one past the newest sample
        self._count = 0
        self._lock = threading.Lock()

    def write(self, end_index: int, rows: FloatArray) -> None:
        n = rows.shape[1]
        with self._lock:
            if n >= self.capacity:
                self._data[:] = rows[:, -self.capacity :]
                self._count = self.capacity
            else:
                position = end_index % self.capacity
                start = (position - n) % self.capacity
                if start + n <= self.capacity:
                    self._data[:, start : start + n] = rows
                else:
                    split = self.capacity - start
                    self._data[:, start:] = rows[:, :split]
                    self._data[:, : n - split] = rows[:, split:]
                self._count = min(self.capacity, self._count + n)
            self._end = end_index

    def read(self) -> tuple[FloatArray, FloatArray]:
        """(times s, rows × samples), oldest first."""
        with self._lock:
            count = self._count
            end = self._end
            position = end % self.capacity
            index = (np.arange(position - count, position)) % self.capacity
            data = self._data[:, index].copy()
        times = (np.arange(end - count, end, dtype=np.float64)) / self.rate
        return times, data


class Session:
    """One run. ``start()`` launches the session thread; ``wait()`` returns when it has ended;
    ``result`` then says how. ``snapshot()``, ``frames``, ``display`` and ``orbit()`` are the
    views a GUI or the CLI reads from any thread. ``stop()`` ends the run early (the card is
    drained first, so nothing acquired is lost)."""

    def __init__(
        self,
        config: RigConfig,
        source: BlockSource,
        outputs: RigOutputs | None = None,
        *,
        calibration: Calibration | None = None,
        profile: SpinProfile | None = None,
        recording: RecordingPlan | None = None,
        samples_expected: int | None = None,
        setpoint_trace: Callable[[int, int], FloatArray] | None = None,
        writer_factory: Callable[[Path, int], RecordingWriter] | None = None,
        read_timeout_s: float = 2.0,
        now: Callable[[], float] = time.monotonic,
    ) -> None:
        self.config = config
        self.source = source
        self.outputs = outputs
        self.calibration = calibration or Calibration.datasheet(config)
        self.profile = profile
        self.recording = recording
        self.samples_expected = samples_expected
        self._setpoint_trace = setpoint_trace
        self._writer_factory = writer_factory
        self._read_timeout_s = read_timeout_s
        self._now = now
        self.rate = float(source.sample_rate_hz)
        settings = config.session

        names = source.channel_names
        self._rows = [names.index(c.name) for c in config.channels if c.name in names]
        missing = [c.name for c in config.channels if c.name not in names]
        if missing:
            raise DaqConfigurationError(
                f"the source has no channel {missing[0]!r} (it has {', '.join(names)})"
            )
        cal = [self.calibration.get(c.name) for c in config.channels]
        self._offsets = np.array([c.offset_v for c in cal])[:, None]
        self._scales = np.array([c.scale for c in cal])[:, None]
        self._si = np.array([c.si_per_unit for c in config.channels])[:, None]
        self._units = tuple(c.units for c in config.channels)
        lx, ly = config.lvdt("x"), config.lvdt("y")
        self._ix = config.channels.index(lx) if lx else None
        self._iy = config.channels.index(ly) if ly else None
        dampers = config.model.dampers
        force_channels: list[ForceChannel] = []
        self._force_rows: list[int] = []
        for i, c in enumerate(config.channels):
            if c.sensor == "spring_cell" and c.spring is not None:
                force_channels.append(
                    ForceChannel(c.name, "spring", 0 if c.spring == "right" else 1)
                )
                self._force_rows.append(i)
            elif c.sensor == "damper_cell" and c.damper is not None:
                force_channels.append(
                    ForceChannel(c.name, "damper", c.damper, dampers[c.damper].axis)
                )
                self._force_rows.append(i)
        self._force_channels = tuple(force_channels)
        self._damper_rows = [i for i, c in enumerate(config.channels) if c.sensor == "damper_cell"]

        speed = config.speed_input
        self._speed_row: int | None = None
        self._tach: TachSpeed | None = None
        self._monitor: MonitorSpeed | None = None
        if speed is not None and speed.name in names:
            self._speed_row = names.index(speed.name)
            if speed.kind == "tach":
                self._tach = TachSpeed(speed.pulses_per_rev)
            else:
                self._monitor = MonitorSpeed(speed.volts_per_rpm)
        self._orbit = (
            OrbitSpeed(
                self.rate,
                min_orbit_m=settings.min_orbit_mm * 1e-3,
                tolerance=settings.speed_tolerance,
                ramp_tolerance=settings.speed_ramp_tolerance,
                floor_rad_s=settings.speed_floor_rpm / RPM_PER_RAD_S,
            )
            if self._ix is not None and self._iy is not None
            else None
        )
        self.model = LiveModel(config.model)
        # With dampers the rig has no load cell on, the measured E_d covers only the instrumented
        # ones, so the model's must too: (time, power, energy) carried from block to block.
        self._energy_dampers = (
            np.array(config.instrumented_dampers, dtype=np.intp)
            if config.uninstrumented_dampers
            else None
        )
        self._energy_carry: tuple[float, float, float] | None = None
        self.comparison = Comparison(
            self.rate, force_channels, steady_window_s=settings.steady_window_s
        )
        self.alarms = AlarmMonitor(config.alarms)
        self.interlock = Interlock(outputs, self._on_trip)
        # The session can drive the rig when it has outputs and a setpoint; a profile makes it
        # do so by itself, the operator API (command_speed, ...) by hand.
        self._can_drive = outputs is not None and config.speed_setpoint is not None
        self._controls = self._can_drive and profile is not None
        self._control_lock = threading.Lock()
        self._requests: list[tuple[str, float]] = []  # applied by the session thread
        self._mode: ControlMode = (
            "profile" if self._controls else ("manual" if self._can_drive else "none")
        )
        self._manual_rpm = 0.0
        self._drive_enabled = False
        self._setpoint_written = 0.0

        display_names = (
            *(c.name for c in config.channels),
            "model_x_mm",
            "model_y_mm",
            SPEED_TRACE,
        )
        self.display = RingBuffer(
            display_names, max(1, round(settings.display_seconds * self.rate)), self.rate
        )
        self.frames: queue.Queue[Snapshot] = queue.Queue(maxsize=settings.display_queue_frames)
        self.frames_skipped = 0

        self._sim_names = self._sim_trace_names()
        self._events: list[SessionEvent] = []
        self._events_lock = threading.Lock()
        self._sink: Sink | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._stop_reason = ""
        self._trips: list[InterlockTrip] = []
        self._faulting = False  # the trip in _finish is the fault's, not an alarm's
        self._finishing = False  # the run is ending: events go to the recording if they can
        self._end_lock = threading.Lock()  # one result, from whichever thread ends the run
        # The session thread's last sign of life, for a watchdog in another thread: (phase,
        # clock time). A phase's allowance: the model's first compile, a block, the file's close.
        self._progress: tuple[str, float] = ("starting", now())
        self._done = threading.Event()
        self._state: State = "idle"
        self._error: str | None = None
        self._next_index: int | None = None
        self._acquired = 0
        self._newest = 0  # one past the newest sample read (processed or not)
        self._lost = 0
        self._gaps: list[tuple[int, int]] = []
        self._commanded_rpm = 0.0
        # What the drive is asked for, from the sample at which each write acts: (index, rpm).
        self._drive_inputs: deque[tuple[int, float]] = deque()
        self._input_rpm = 0.0  # the drive's input in force at the start of the next block
        self._drive = DriveFollower(
            self.rate, config.drive.accel_rpm_per_s, config.drive.brake_rpm_per_s
        )
        # The session knows where the drum should be when it drives the rig, or when a replay
        # brings the run's setpoints: the LVDT estimate then has a prior (rig/speed_estimate.py).
        self._has_prior = self._can_drive or setpoint_trace is not None
        self._steady_from = 0  # first sample of the current steady-speed stretch
        self._disagreement_reported = False
        self._settle_samples = round(settings.residual_settle_s * self.rate)
        self._last_speed: SpeedEstimate | None = None
        self._speed_sources: set[str] = set()
        self._last_arrival = 0.0
        self._snapshot = self._make_snapshot(0.0)
        self.result: RunResult | None = None
        self.started_at: float | None = None  # clock time of sample 0 (source started)
        # UTC time of acquisition index 0; every recording's start_time_utc derives from it.
        self.start_time_utc: datetime | None = None
        self.trip_time: float | None = None  # clock time the interlock tripped
        self.latencies_s: deque[float] = deque(maxlen=10_000)  # block arrival → snapshot
        # A revolution's figure is published once its last sample has arrived: its latency is
        # counted from the arrival of its first sample's block (the worst sample of it).
        self.figure_latencies_s: deque[float] = deque(maxlen=10_000)
        self._arrivals: deque[tuple[int, float]] = deque(maxlen=256)  # (block end, arrival)

    # -- public API --------------------------------------------------------------------------

    def start(self) -> None:
        if self._thread is not None:
            raise RuntimeError("a session runs once; make a new Session for a new run")
        self._state = "running"
        self._thread = threading.Thread(target=self._run, name="hwm-session", daemon=True)
        self._thread.start()

    def stop(self, reason: str = "stopped by the operator") -> None:
        """Ask the run to end after the current block (the card is drained); ``reason`` goes
        into the run's end event ("run stopped by the operator (interrupt)")."""
        if not self._stop.is_set():
            self._stop_reason = reason
        self._stop.set()

    def wait(self, timeout_s: float | None = None) -> bool:
        """True once the run has ended (the recording is closed by then)."""
        return self._done.wait(timeout_s)

    def run(self) -> RunResult:
        """Start, wait for the end, return the result (the CLI and tests)."""
        self.start()
        self.wait()
        assert self.result is not None
        return self.result

    def snapshot(self) -> Snapshot:
        return self._snapshot

    @property
    def events(self) -> tuple[SessionEvent, ...]:
        with self._events_lock:
            return tuple(self._events)

    def orbit(self) -> tuple[FloatArray, FloatArray] | None:
        """The last revolution's orbit, measured and model, (2, 64) each in metres."""
        return self.comparison.last_orbit

    # -- operator control (any thread) ---------------------------------------------------------
    #
    # Each request is checked here (a refusal raises ControlRefused at once) and carried out by
    # the session thread where the profile's setpoint is written, after the block in hand: so it
    # acts from the next block (within ~0.1 s), is recorded as an event at the first sample it
    # acts on, and a replay sees the same setpoints. After an interlock trip every request is
    # refused until ``interlock.reset()``; a reset leaves the drive disabled at 0 rpm under
    # manual control, so the drum restarts only when the operator asks.

    def command_speed(self, rpm: float) -> None:
        """Set the speed by hand (pauses the profile until ``resume_profile``)."""
        limit = self.max_rpm
        if not (math.isfinite(rpm) and 0.0 <= rpm <= limit):
            raise ControlRefused(f"speed {rpm!r} rpm: must be 0–{limit:g} rpm")
        self._request("speed", float(rpm))

    def set_drive_enabled(self, enabled: bool) -> None:
        """Switch the drive enable line; disabling lets the drum brake to a stop."""
        self._request("enable", 1.0 if enabled else 0.0)

    def resume_profile(self) -> None:
        """Hand the speed back to the profile, at the point the run has reached in it."""
        if self.profile is None:
            raise ControlRefused("this run has no spin profile to resume")
        self._request("profile", 0.0)

    @property
    def max_rpm(self) -> float:
        """The highest speed the setpoint output can command."""
        sp = self.config.speed_setpoint
        return sp.max_volts / sp.volts_per_rpm if sp is not None else 0.0

    def _request(self, kind: str, value: float) -> None:
        if not self._can_drive:
            raise ControlRefused("this session does not drive the rig (no outputs or setpoint)")
        if self._done.is_set():
            raise ControlRefused("the run has ended")
        with self._control_lock:
            if self.interlock.tripped:
                raise ControlRefused(
                    f"the interlock is tripped ({self.interlock.reason}); reset it first"
                )
            self._requests.append((kind, value))

    def mark(self, message: str) -> None:
        """An operator's mark at the newest sample (recorded)."""
        self._event(max(0, self._acquired - 1), "mark", message)

    # -- the session thread ------------------------------------------------------------------

    def _sim_trace_names(self) -> tuple[str, ...]:
        if not self.config.session.record_model:
            return (SETPOINT_TRACE,)
        names = [f"model_{c.name}" for c in self._model_mapped_channels()]
        return (*names, "model_energy_j", "model_phase_rad", SPEED_TRACE, SETPOINT_TRACE)

    def _model_mapped_channels(self) -> list[ChannelConfig]:
        return [
            c for c in self.config.channels if c.sensor in ("lvdt", "spring_cell", "damper_cell")
        ]

    def _channel_infos(self) -> list[ChannelInfo]:
        infos = []
        names = self.source.channel_names
        by_name = {c.name: c for c in self.config.channels}
        for name in names:
            c = by_name.get(name)
            if c is None:  # the speed row
                units = "Hz" if self._tach is not None else "V"
                infos.append(ChannelInfo(name, units=units, range_v=math.nan))
                continue
            cal = self.calibration.get(name)
            infos.append(
                ChannelInfo(
                    name=name,
                    physical_channel=c.physical_channel,
                    units="V",
                    range_v=c.range_v,
                    calibration=CalibrationInfo(
                        scale=cal.scale,
                        offset=cal.offset_v,
                        units=cal.units,
                        date=cal.date or cal.method,
                        sensor_model=cal.sensor_model,
                        serial=cal.serial,
                    ),
                )
            )
        return infos

    def _open_sink(self) -> None:
        plan = self.recording
        if plan is None:
            return
        infos = self._channel_infos()
        metadata = plan.metadata
        if not metadata.config_text:
            metadata = dataclasses.replace(metadata, config_text=self.config.text)
        queue_blocks = 2 * self.config.session.recorder_queue_blocks

        def default_factory(path: Path, first_index: int) -> RecordingWriter:
            # Sample i of the file is at start_time_utc + i / rate (docs/recording-format.md):
            # an event window's file starts at its first sample's time, not when it was opened.
            start = self.start_time_utc
            if start is not None:
                start = start + timedelta(seconds=first_index / self.rate)
            return RecordingWriter(
                path,
                infos,
                self.rate,
                metadata,
                queue_blocks=queue_blocks,
                sim_trace_names=self._sim_names,
                first_index=first_index,
                start_time_utc=start,
            )

        factory = self._writer_factory or default_factory
        # A source no clock paces (the simulated card as fast as possible) acquires nothing
        # while the session waits, so it waits for the recorder rather than fail; a card paced
        # by its clock never waits (a full queue is then a fault, see the module doc).
        wait_s = 10.0 if getattr(self.source, "realtime", True) is False else 0.0
        if plan.mode == "events":
            s = self.config.session
            self._sink = EventWindowSink(
                plan.path, factory, self.rate, s.pre_trigger_s, s.post_trigger_s, wait_s
            )
        else:
            self._sink = ContinuousSink(plan.path, factory, wait_s)

    def _run(self) -> None:
        """The session thread. Whatever happens in it, fault handling included, the run ends:
        the outputs safe, a result, ``wait`` returning (``_last_resort`` if all else fails)."""
        try:
            outcome, source_started = self._acquire()
            self._finish(outcome, source_started)
        except BaseException as error:  # a fault while handling a fault: still end the run
            self._last_resort(f"session error while ending the run: {_describe(error)}")
        finally:
            if not self._done.is_set():
                self._last_resort("the session thread ended without a result")

    def _acquire(self) -> tuple[str | None, bool]:
        """Read and process blocks until the end, a stop or a fault; (the fault, or None; whether
        the source was started)."""
        outcome: str | None = None
        source_started = False
        try:
            self._alive("starting")
            # The model's first call loads its compiled kernel (~0.3 s): done on a throwaway
            # model before the card starts, so the first block is not late, nor the drive.
            LiveModel(self.config.model).advance(np.arange(2) / self.rate, np.zeros(2))
            # The time of sample 0: the card starts right after the recording is created.
            self.start_time_utc = datetime.now(UTC)
            self._open_sink()
            self._event(0, "start", f"run started: {self.source.description}")
            self._event(0, "calibration", self._calibration_text())
            self.source.start()
            source_started = True
            self.started_at = self._now()
            self._command(0.0, first=True)
            while not self._stop.is_set():
                self._alive("running")
                block = self.source.read_block(self._read_timeout_s)
                if block is None:
                    break
                self._process(block)
                if self.outputs is not None:
                    # Only a session that keeps processing blocks keeps the drive's relay
                    # closed: a hang, a crash or a lost card stops the pulses (docs/hardware.md).
                    self.outputs.heartbeat()
            # drain() raises a failure still pending (an overflow as the run was stopped) once
            # its good blocks are out, so it is asked until it is empty: a gap is never silent.
            while blocks := self.source.drain():
                for block in blocks:
                    self._alive("running")
                    self._process(block)
        except DeviceLostError as error:
            outcome = f"device lost: {error}"
        except DaqOverflowError as error:
            outcome = f"samples lost (overflow): {error}"
            if error.first_lost_index is not None and self._sink is not None:
                with contextlib.suppress(Exception):
                    self._sink.gap(error.first_lost_index, 1)
        except DaqTimeoutError as error:
            outcome = f"acquisition stalled: {error}"
        except RecorderError as error:
            outcome = f"recorder error: {error}"
        except DaqError as error:
            outcome = f"acquisition error: {error}"
        except BaseException as error:  # any failure at all must end in the safe state
            outcome = f"session error: {_describe(error)}"
        return outcome, source_started

    def _finish(self, outcome: str | None, source_started: bool) -> None:
        """Safe state, the source stopped, the end event, the recording closed, the result.

        From here on the recording takes what it still can: an event it refuses (the writer
        stopped, the disk full) is not a new fault. Each step runs even if one before it failed;
        such a failure is added to the run's error."""
        self._finishing = True
        self._alive("ending")
        troubles: list[str] = []

        def attempt(step: str, action: Callable[[], object]) -> None:
            try:
                action()
            except Exception as error:
                troubles.append(f"{step} failed: {_describe(error)}")

        # The newest sample read: a fault in a block's processing comes after its events.
        index = max(0, self._acquired - 1, self._newest - 1)
        if outcome is not None:
            self._error = outcome
            self._faulting = True
            attempt("the interlock trip", lambda: self.interlock.trip(index, outcome))
        if self.outputs is not None:
            attempt("the safe state", self.outputs.safe_state)
        if source_started:
            attempt("stopping the card", self.source.stop)
        stopped = self._stop_reason if self._stop.is_set() else ""
        attempt(
            "the end event",
            lambda: self._event(
                index, "fault" if outcome else "end", outcome or self._end_message(stopped)
            ),
        )
        recorder_error = None
        if self._sink is not None:
            try:
                recorder_error = self._sink.close()
            except Exception as error:
                troubles.append(f"closing the recording failed: {_describe(error)}")
        if recorder_error is not None and self._error is None:
            self._error = f"recorder error: {recorder_error}"
        if troubles:
            self._error = "; ".join([*([self._error] if self._error else []), *troubles])
        self._state = "failed" if self._error else "finished"
        summary: Summary | None = None
        try:
            summary = self.comparison.final_summary()
        except Exception as error:
            self._error = "; ".join(
                [*([self._error] if self._error else []), f"the summary failed: {_describe(error)}"]
            )
            self._state = "failed"
        self._publish_result(stopped, summary)

    def _publish_result(self, stopped: str, summary: Summary | None) -> None:
        """The result, once: the first thread to end the run (the session's, or ``abandon``'s)
        writes it; the other changes nothing."""
        with self._end_lock:
            if self._done.is_set():
                return
            with contextlib.suppress(Exception):
                snapshot = self._make_snapshot(self._now())
                self._snapshot = snapshot
                self._push_frame(snapshot)
            self._publish(stopped, summary)

    def _publish(self, stopped: str, summary: Summary | None) -> None:
        self.result = RunResult(
            state=self._state,
            error=self._error,
            samples_per_channel=self._acquired,
            samples_expected=self.samples_expected,
            samples_lost=self._lost,
            gaps=tuple(self._gaps),
            revolutions=len(self.comparison.revolutions),
            summary=summary,
            events=self.events,
            recordings=tuple(str(p) for p in (self._sink.paths if self._sink else ())),
            interlock_reason=self.interlock.reason,
            speed_sources=tuple(sorted(self._speed_sources)),
            trips=tuple(self._trips),
            stopped=stopped,
        )
        self._done.set()

    def _last_resort(self, reason: str, *, close_sink: bool = True) -> None:
        """End the run when ending it normally failed: outputs safe, a failed result, ``wait``
        released. Only plain steps that cannot fail in turn (each one guarded)."""
        if self._done.is_set():
            return
        self._finishing = True
        self._error = "; ".join([*([self._error] if self._error else []), reason])
        self._state = "failed"
        with contextlib.suppress(BaseException):
            self.interlock.trip(max(0, self._acquired - 1), reason)
        if self.outputs is not None:
            with contextlib.suppress(BaseException):
                self.outputs.safe_state()
        if close_sink and self._sink is not None:
            with contextlib.suppress(BaseException):
                self._sink.close()
        try:
            self._publish_result(self._stop_reason if self._stop.is_set() else "", None)
        except BaseException:
            if self._done.is_set():
                return
            self.result = RunResult(
                state="failed",
                error=self._error,
                samples_per_channel=self._acquired,
                samples_expected=self.samples_expected,
                samples_lost=self._lost,
                gaps=(),
                revolutions=0,
                summary=None,
                events=(),
                recordings=(),
                interlock_reason=self.interlock.reason,
                speed_sources=(),
            )
            self._done.set()

    # Longest silence of the session thread in each phase before a watchdog gives up on it: the
    # model's first compile (minutes on a slow machine), one block read and processed, the
    # recording's close (its writer draining a full queue to a slow disk).
    PHASE_ALLOWANCE_S: ClassVar[Mapping[str, float]] = {
        "starting": 600.0,
        "running": 30.0,
        "ending": 120.0,
    }

    def _alive(self, phase: str) -> None:
        self._progress = (phase, self._now())

    def unresponsive(self) -> str | None:
        """Why the session thread looks stuck (silent for longer than its phase allows, on the
        session's clock), or None. For a watchdog; cheap, any thread."""
        if self._done.is_set() or self._thread is None:
            return None
        if not self._thread.is_alive():
            return "the session thread ended without a result"
        phase, since = self._progress
        silent = self._now() - since
        allowed = max(self.PHASE_ALLOWANCE_S[phase], 10 * self._read_timeout_s)
        if silent <= allowed:
            return None
        doing = {"starting": "starting", "running": "acquiring", "ending": "ending"}[phase]
        return f"the session stopped responding while {doing} (no progress for {silent:.0f} s)"

    def abandon(self, reason: str) -> None:
        """End the run from another thread when the session thread no longer answers (stuck in
        a driver or a disk): the outputs are made safe from here and the run ends failed with
        ``reason``; the session thread, if it ever returns, changes nothing more. The recording
        is left to its writer (closing it could wait on the very disk that stalled)."""
        self._stop.set()
        self._last_resort(reason, close_sink=False)

    def _end_message(self, stopped: str) -> str:
        """The end event: how the run ended (normally, stopped, after an interlock trip)."""
        trip = ""
        if self._trips:
            first = self._trips[0]
            trip = f"after an interlock trip at {first.time_s:.2f} s ({first.reason})"
            if len(self._trips) > 1:
                trip += f", {len(self._trips)} trips in all"
        if stopped:
            return f"run {stopped}" + (f", {trip}" if trip else "")
        if trip:
            return f"run ended {trip}; the drive was stopped and the run-down recorded"
        return "run ended normally"

    def _calibration_text(self) -> str:
        parts = [
            f"{c.channel}: ({c.method}) {c.scale:.6g} {c.units}/V, zero {c.offset_v:.6g} V"
            for c in self.calibration.channels
        ]
        return "; ".join(parts)

    def _event(self, sample_index: int, kind: str, message: str) -> None:
        event = SessionEvent(sample_index, kind, message)
        with self._events_lock:
            self._events.append(event)
        if self._sink is not None:
            try:
                self._sink.event(sample_index, kind, message)
            except RecorderError:
                # While the run ends the recording takes what it still can; before, a recording
                # that refuses an event is a fault (the run ends for it).
                if not self._finishing:
                    raise
            except ValueError:  # an index before an event window's first sample
                pass

    def _acting_index(self) -> int:
        """The sample at which an output written now acts: the card's present (a write waits
        for nothing), never before the next block. A slow block (the first one compiles the
        model) therefore delays the drive, and the prior knows it."""
        index = self._acquired
        # The simulated card says when on its own clock (as fast as possible it has no present);
        # a real card's outputs act at the session clock's present.
        output_time = getattr(self.source, "output_time_s", None)
        if callable(output_time):
            return max(index, math.floor(float(output_time()) * self.rate + 1e-9))
        if self.started_at is not None:
            index = max(index, math.floor((self._now() - self.started_at) * self.rate))
        return index

    def _drive_input(self, rpm: float) -> None:
        with self._control_lock:
            self._drive_inputs.append((self._acting_index(), rpm))

    def _on_trip(self, sample_index: int, reason: str) -> None:
        self.trip_time = self._now()
        if not self._faulting:
            self._trips.append(InterlockTrip(sample_index, sample_index / self.rate, reason))
        if self._can_drive:
            self._drive_input(0.0)  # safe_state: setpoint 0, enable off
        self._event(sample_index, "interlock", f"interlock tripped: {reason}")

    def _command(self, time_s: float, first: bool = False) -> None:
        """Write the setpoint (and enable) for the next block: the operator's requests since
        the last block, then the profile's or the operator's speed. After a trip nothing is
        written (the interlock has made the outputs safe) and control falls back to manual."""
        if not self._can_drive:
            return
        assert self.outputs is not None
        index = self._acquired
        with self._control_lock:
            requests, self._requests = self._requests, []
            tripped = self.interlock.tripped
        if tripped:
            self._mode, self._manual_rpm, self._drive_enabled = "manual", 0.0, False
            self._commanded_rpm = self._setpoint_written = 0.0  # what safe_state wrote
            for kind, _ in requests:  # made just before the trip
                self._event(index, "operator", f"operator {kind} request dropped: interlock")
            return
        enable = self._drive_enabled
        if first and self._mode == "profile":
            enable = True
        for kind, value in requests:
            if kind == "speed":
                self._mode, self._manual_rpm = "manual", value
                self._event(index, "operator", f"operator: speed set to {value:g} rpm")
            elif kind == "enable":
                enable = value > 0.5
                self._event(
                    index, "operator", f"operator: drive {'enabled' if enable else 'disabled'}"
                )
            elif kind == "profile" and self.profile is not None:
                self._mode = "profile"
                self._event(
                    index,
                    "operator",
                    f"operator: profile resumed at {index / self.rate:.2f} s "
                    f"({self.profile.rpm_at(time_s):g} rpm)",
                )
        rpm = self._manual_rpm
        if self._mode == "profile" and self.profile is not None:
            rpm = self.profile.rpm_at(time_s)
        if first or rpm != self._setpoint_written:
            self.outputs.set_speed_setpoint_rpm(rpm)
            self._setpoint_written = rpm
        if enable != self._drive_enabled or (first and enable):
            self.outputs.set_drive_enable(enable)
            if first and self.profile is not None and self._mode == "profile":
                self._event(0, "drive", f"drive enabled; profile: {self.profile.name}")
        self._drive_enabled = enable
        # What the drive is asked for: its setpoint while enabled, a stop otherwise.
        commanded = rpm if enable else 0.0
        if first or commanded != self._commanded_rpm:
            self._drive_input(commanded)
        self._commanded_rpm = commanded

    def _setpoint_rpm(self, block: Block) -> FloatArray:
        """The drive's input at each sample of the block (the setpoint while enabled, 0 once
        disabled or tripped) from the sample each write acted at, rounded to float32 as the
        recording stores it (``setpoint_rpm``), so that a replay has the same numbers."""
        if self._setpoint_trace is not None:
            return self._setpoint_trace(block.first_index, block.n_samples)
        values = np.full(block.n_samples, self._input_rpm)
        with self._control_lock:
            while self._drive_inputs and self._drive_inputs[0][0] < block.end_index:
                index, rpm = self._drive_inputs.popleft()
                values[max(0, index - block.first_index) :] = rpm
                self._input_rpm = rpm
        return values.astype(np.float32).astype(np.float64)

    def _process(self, block: Block) -> None:
        arrival = self._now()
        self._last_arrival = arrival
        n = block.n_samples
        if n == 0:
            return
        first = block.first_index
        if self._next_index is not None and first != self._next_index:
            lost = first - self._next_index
            self._lost += lost
            self._gaps.append((self._next_index, lost))
            if self._sink is not None:
                self._sink.gap(self._next_index, lost)
            self._event(self._next_index, "gap", f"{lost} samples lost from {self._next_index}")
        self._next_index = block.end_index
        self._newest = block.end_index
        volts = block.volts.astype(np.float32).astype(np.float64)
        times = block.times_s()
        units = (volts[self._rows] - self._offsets) * self._scales  # mm, N
        si = units * self._si  # m, N
        self._measured_alarms(block, units, si)

        setpoint_rpm = self._setpoint_rpm(block)
        expected_rpm = self._drive.follow(setpoint_rpm)  # where the drive takes the drum
        fallback = expected_rpm / RPM_PER_RAD_S
        if self._tach is not None and self._speed_row is not None:
            speed = self._tach.update(volts[self._speed_row])
        elif self._monitor is not None and self._speed_row is not None:
            speed = self._monitor.update(volts[self._speed_row])
        elif self._orbit is not None and self._ix is not None and self._iy is not None:
            speed = self._orbit.update(
                times, si[self._ix], si[self._iy], fallback, prior=self._has_prior
            )
            self._report_disagreement(block)
        else:
            speed = SpeedEstimate(fallback, "setpoint", False)
        self._last_speed = speed
        self._speed_sources.add(speed.source)
        omega = speed.omega_rad_s

        trace = self.model.advance(times, omega)
        x = si[self._ix] if self._ix is not None else None
        y = si[self._iy] if self._iy is not None else None
        residual_mm = residual_pct = math.nan
        if x is not None and y is not None:
            offset, model_radius = orbit_phase_offset(x, y, trace.x_m, trace.y_m)
            measured_radius = float(np.sqrt(np.mean((x - x.mean()) ** 2 + (y - y.mean()) ** 2)))
            minimum = self.config.session.min_orbit_mm * 1e-3
            if measured_radius >= minimum and model_radius >= minimum:
                self.model.shift_phase(self.config.session.phase_gain * offset)
            if self._residual_armed(block, expected_rpm, omega):
                residual_mm = float(
                    np.sqrt(np.mean((x - trace.x_m) ** 2 + (y - trace.y_m) ** 2)) * 1e3
                )
                if model_radius >= minimum:
                    # centred: an LVDT's zero (where it is mounted) is no disagreement
                    dx = (x - x.mean()) - (trace.x_m - trace.x_m.mean())
                    dy = (y - y.mean()) - (trace.y_m - trace.y_m.mean())
                    residual_pct = float(np.sqrt(np.mean(dx * dx + dy * dy))) / model_radius * 100

        spring_forces = trace.spring_forces_n
        damper_forces = trace.damper_forces_n
        model_rows: dict[str, FloatArray] = {}
        for c in self.config.channels:
            if c.sensor == "lvdt":
                values = trace.x_m if c.axis == "x" else trace.y_m
                model_rows[c.name] = values / c.si_per_unit
            elif c.sensor == "spring_cell":
                model_rows[c.name] = spring_forces[0 if c.spring == "right" else 1]
            elif c.sensor == "damper_cell" and c.damper is not None:
                model_rows[c.name] = damper_forces[c.damper]

        self._derived_alarms(block, omega, expected_rpm, speed, residual_mm, residual_pct)

        if self._sink is not None:
            sim: dict[str, FloatArray] = {SETPOINT_TRACE: setpoint_rpm}
            if self.config.session.record_model:
                for name, values in model_rows.items():
                    sim[f"model_{name}"] = values
                sim["model_energy_j"] = trace.dissipated_energy_j
                sim["model_phase_rad"] = trace.phase_rad
                sim[SPEED_TRACE] = omega * RPM_PER_RAD_S
            try:
                self._sink.submit(block, sim)
            except RecorderError:
                self._lost += n
                self._gaps.append((first, n))
                with contextlib.suppress(Exception):
                    self._sink.gap(first, n)
                raise

        self._acquired = block.end_index
        if x is not None and y is not None:
            forces = si[self._force_rows] if self._force_rows else np.zeros((0, n))
            model_forces = (
                np.vstack([model_rows[f.name] for f in self._force_channels])
                if self._force_channels
                else np.zeros((0, n))
            )
            done = self.comparison.update(
                first,
                trace.phase_rad,
                omega,
                x,
                y,
                trace.x_m,
                trace.y_m,
                self._model_energy(trace),
                forces,
                model_forces,
            )
            self._arrivals.append((block.end_index, arrival))
            if done:
                published = self._now()
                for rev in done:
                    came = next((t for end, t in self._arrivals if end > rev.start_index), arrival)
                    self.figure_latencies_s.append(published - came)
        model_x_mm = trace.x_m * 1e3
        model_y_mm = trace.y_m * 1e3
        self.display.write(
            block.end_index, np.vstack([units, model_x_mm, model_y_mm, omega * RPM_PER_RAD_S])
        )
        self._command(block.end_index / self.rate + n / self.rate)
        snapshot = self._make_snapshot(arrival)
        self._snapshot = snapshot
        self.latencies_s.append(snapshot.published - arrival)
        self._push_frame(snapshot)

    def _report_disagreement(self, block: Block) -> None:
        """Once per stretch: the drum turns steadily at another speed than the drive's."""
        orbit = self._orbit
        assert orbit is not None
        if orbit.disagreement is None:
            self._disagreement_reported = False
        elif not self._disagreement_reported:
            self._disagreement_reported = True
            measured, expected = orbit.disagreement
            self._event(
                block.end_index - 1,
                "speed",
                f"the drum turns at {measured:.0f} rpm (LVDT orbit), not the {expected:.0f} rpm "
                "the drive was asked for; the orbit's speed is used (check the drive's setpoint "
                "scale, speed_setpoint.volts_per_rpm)",
            )

    def _residual_armed(self, block: Block, expected_rpm: FloatArray, omega: FloatArray) -> bool:
        """The model-residual alarms watch steady spin only: the drive has held one speed for
        ``residual_settle_s`` (the speed in use when the session has no setpoint). During a
        ramp, and while the tub breaks free of its dampers, its free vibration is a residual
        the model is not meant to follow."""
        rpm = expected_rpm if self._has_prior else omega * RPM_PER_RAD_S
        low, high = float(rpm.min()), float(rpm.max())
        if low < 1.0 or high - low > 0.01 * high:
            self._steady_from = block.end_index
        return (block.end_index - self._steady_from) >= self._settle_samples

    def _measured_alarms(self, block: Block, units: FloatArray, si: FloatArray) -> None:
        """Alarms on what was measured, evaluated before anything else is done with the block,
        so that a trip follows the crossing sample's arrival by microseconds."""
        if not self.alarms.rules:
            return
        quantities: dict[str, FloatArray | float] = {
            c.name: units[i] for i, c in enumerate(self.config.channels)
        }
        if self._ix is not None and self._iy is not None:
            quantities["displacement_mm"] = np.hypot(si[self._ix], si[self._iy]) * 1e3
        if self._damper_rows:
            quantities["damper_force_n"] = np.max(np.abs(si[self._damper_rows]), axis=0)
        for t in self.alarms.evaluate(quantities, block.first_index, block.end_index):
            self._alarm_event(t)
        self._trip_while_critical(block)

    def _model_energy(self, trace: Trace) -> FloatArray:
        """The model's cumulative dissipated energy over the dampers that are compared: all of
        them, or, when some have no load cell, only the instrumented ones (trapezoid rule on
        Σ F·v, continued from the previous block)."""
        if self._energy_dampers is None:
            return trace.dissipated_energy_j
        idx = self._energy_dampers
        power = np.sum(trace.damper_forces_n[idx] * trace.piston_speeds_m_s[idx], axis=0)
        times = trace.times_s
        if self._energy_carry is None:
            self._energy_carry = (float(times[0]), float(power[0]), 0.0)
        last_t, last_p, last_e = self._energy_carry
        t = np.concatenate([[last_t], times])
        p = np.concatenate([[last_p], power])
        energy = last_e + np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(t))
        self._energy_carry = (float(times[-1]), float(power[-1]), float(energy[-1]))
        return energy

    def _derived_alarms(
        self,
        block: Block,
        omega: FloatArray,
        expected_rpm: FloatArray,
        speed: SpeedEstimate,
        residual_mm: float,
        residual_pct: float,
    ) -> None:
        """Alarms on the speed and on the model's residual, once those are known. The speed
        error is against where the drive should have taken the drum (its ramp-limited
        setpoint), so a ramp the drive follows is no error."""
        if not self.alarms.rules:
            return
        rpm = omega * RPM_PER_RAD_S
        quantities: dict[str, FloatArray | float] = {"speed_rpm": rpm}
        if speed.source in ("tach", "monitor") and self._can_drive:
            quantities["speed_error_rpm"] = np.abs(rpm - expected_rpm)
        if math.isfinite(residual_mm):
            quantities["model_residual_mm"] = residual_mm
        if math.isfinite(residual_pct):
            quantities["model_residual_pct"] = residual_pct
        for t in self.alarms.evaluate(quantities, block.first_index, block.end_index):
            self._alarm_event(t)
        self._trip_while_critical(block)

    def _alarm_event(self, t: AlarmTransition) -> None:
        self._event(t.sample_index, "alarm", t.message)
        if t.level == Level.CRITICAL:
            self.interlock.trip(t.sample_index, t.message)

    def _trip_while_critical(self, block: Block) -> None:
        """A reset does not outlast a critical alarm: while a rule is still at its critical
        level (it leaves it only ``hysteresis`` back), the interlock trips again."""
        if self.interlock.tripped or self.alarms.worst() != Level.CRITICAL:
            return
        names = [r.config.name for r in self.alarms.rules if r.level == Level.CRITICAL]
        self.interlock.trip(block.end_index - 1, f"{', '.join(names)}: still CRITICAL")

    def _push_frame(self, snapshot: Snapshot) -> None:
        """Latest-wins: a display that is behind loses its oldest frame, never the session."""
        while True:
            try:
                self.frames.put_nowait(snapshot)
                return
            except queue.Full:
                with contextlib.suppress(queue.Empty):
                    self.frames.get_nowait()
                    self.frames_skipped += 1

    def _make_snapshot(self, arrival: float) -> Snapshot:
        revolutions = self.comparison.revolutions
        speed = self._last_speed
        return Snapshot(
            state=self._state,
            samples_acquired=self._acquired,
            samples_expected=self.samples_expected,
            time_s=self._acquired / self.rate,
            speed_rpm=speed.rpm if speed is not None else 0.0,
            speed_source=speed.source if speed is not None else "",
            setpoint_rpm=self._commanded_rpm,
            alarm_levels=self.alarms.levels(),
            worst_alarm=self.alarms.worst().name.lower(),
            interlock_tripped=self.interlock.tripped,
            interlock_reason=self.interlock.reason,
            last_revolution=revolutions[-1] if revolutions else None,
            running_summary=self.comparison.running_summary() if revolutions else None,
            revolutions=len(revolutions),
            events=len(self._events),
            samples_lost=self._lost,
            recorder_flushed_samples=self._sink.flushed_samples if self._sink else 0,
            error=self._error,
            block_arrival=arrival,
            published=self._now(),
            drive_enabled=self._drive_enabled and not self.interlock.tripped,
            control=self._mode,
        )
