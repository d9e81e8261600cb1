"""The run: the session thread, the stages in their order, faults and the safe state.

Threads (docs/architecture.md): the card's driver thread (real card) or none (simulated card,
replay) fills the source; one session thread reads blocks and passes each through the stages
(calibrate, speed, model, alarms, record, compare, display; docs/session.md), then writes the
drive's next setpoint and publishes a snapshot; the recorder writes on its own thread behind a
bounded queue. Nothing here waits on a consumer: the recorder's queue refuses a block when full
(a fault: reported, recorded, the rig made safe), and the display side only ever takes the
latest snapshot, a ring's copy, or a frame from a queue that drops its oldest frame when nobody
reads it (``frames_skipped`` counts them).

Any fault (device lost, overflow, timeout, recorder error, an exception in a stage, a fault
while handling one) ends the run in the safe state (enable off, setpoint 0), with an event
recorded where the recording still takes one and the recording closed.
"""

from __future__ import annotations

import contextlib
import math
import queue
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import ClassVar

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
from recordings import RecorderError, RecordingFormatError, RecordingWriter
from rig.analysis.comparison import Comparison
from rig.analysis.holds import Hold, ShortHold
from rig.analysis.revolution import RevolutionFigures
from rig.analysis.run_up import RunUpPoint
from rig.calibration.history import Calibration
from rig.config import RigConfig
from rig.config.profiles import SpinProfile
from rig.session.alarm_rules import AlarmMonitor, Interlock
from rig.session.alarms import AlarmStage
from rig.session.calibrate import CalibrateStage
from rig.session.compare import CompareStage
from rig.session.context import (
    RECORDING_UNREADABLE,
    SETPOINT_TRACE,
    BlockContext,
    FloatArray,
    Report,
    SessionEvent,
    State,
    Trip,
)
from rig.session.control import DrivePrior, OperatorControl
from rig.session.display import DisplayStage
from rig.session.drift import DriftHold, DriftStage
from rig.session.ending import RunEnding, describe
from rig.session.model import ModelStage
from rig.session.playback import PlaybackModelStage, PlaybackSpeedStage, RecordedTraces
from rig.session.record import RecordingPlan, RecordStage, channel_infos
from rig.session.results import InterlockTrip, RunResult, Snapshot
from rig.session.rings import RingBuffer
from rig.session.speed import SpeedStage
from rig.session.stage import Stage
from sim import LiveModel


class Session(RunEnding):
    """One run. ``start()`` launches the session thread; ``wait()`` returns when it has ended;
    ``result`` then says how. ``snapshot()``, ``frames``, ``display``, ``orbit()``,
    ``revolutions()`` and ``run_up()`` are the views a GUI or the CLI reads from any thread.
    ``stop()`` ends the run early (the card is drained first, so nothing acquired is lost)."""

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
        recorded: RecordedTraces | None = None,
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
        self._read_timeout_s = read_timeout_s
        self._now = now
        self.rate = float(source.sample_rate_hz)

        names = source.channel_names
        missing = [c.name for c in config.channels if c.name not in names]
        if missing:
            raise DaqConfigurationError(
                f"the source has no channel {missing[0]!r} (it has {', '.join(names)})"
            )
        self.interlock = Interlock(outputs, self._on_trip)
        self.prior = DrivePrior(self.rate, config.drive, setpoint_trace)
        self.control = OperatorControl(
            config, outputs, profile, self.prior, self.interlock, self._acting_index, self.rate
        )
        # The session knows where the drum should be when it drives the rig, or when a replay
        # brings the run's setpoints: the LVDT estimate then has a prior
        # (rig/analysis/speed/estimate.py).
        self._has_prior = self.control.can_drive or setpoint_trace is not None

        # The stages, in their order (docs/session.md).
        self.calibrate = CalibrateStage(config, self.calibration, names)
        # A replay of a recording's own model traces plays them back (rig/session/playback.py).
        self.speed: SpeedStage
        self.model_stage: ModelStage
        if recorded is None:
            self.speed = SpeedStage(config, self.rate, names, drives=self.control.can_drive)
            self.model_stage = ModelStage(config, self.rate)
        else:
            self.speed = PlaybackSpeedStage(config, self.rate, names, recorded)
            self.model_stage = PlaybackModelStage(config, self.rate, recorded)
        self.alarm_stage = AlarmStage(config.alarms, lambda: self.interlock.tripped)
        self.compare = CompareStage(config, self.rate, self._now)
        self.display_stage = DisplayStage(config, self.rate)
        self.drift = DriftStage(config, self.rate)
        producing: list[Stage] = [self.calibrate, self.speed, self.model_stage, self.alarm_stage]
        trace_names = (*(n for s in producing for n in s.trace_names), SETPOINT_TRACE)
        self.record: RecordStage | None = None
        if recording is not None:
            infos = channel_infos(
                config, self.calibration, source, tach=self.speed.tach is not None
            )
            self.record = RecordStage(
                recording,
                config,
                infos,
                trace_names,
                self.rate,
                paced=source.realtime,
                writer_factory=writer_factory,
                drift_figures=self.drift.names if not self.drift.unwatched else None,
            )
        self.stages: tuple[Stage, ...] = (
            *producing,
            *((self.record,) if self.record is not None else ()),
            self.compare,
            self.drift,
            self.display_stage,
        )

        self.frames: queue.Queue[Snapshot] = queue.Queue(
            maxsize=config.session.display_queue_frames
        )
        self.frames_skipped = 0
        self._events: list[SessionEvent] = []
        self._events_lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._stop_reason = ""
        self._trips: list[InterlockTrip] = []
        self._faulting = False  # the trip in _finish is the fault's, not an alarm's
        self._finishing = False  # the run is ending: events go to the recording if they can
        self._left_open = False  # abandoned: the recording is left to its writer, not closed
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
        self._newest_revolution: tuple[int, RevolutionFigures | None] = (0, None)
        self._drift_holds: tuple[DriftHold, ...] = ()
        self._snapshot = self._make_snapshot(0.0)
        self.result: RunResult | None = None
        self.started_at: float | None = None  # clock time of sample 0 (source started)
        # UTC time of acquisition index 0; every recording's start_time_utc derives from it.
        self.start_time_utc: datetime | None = None
        self.trip_time: float | None = None  # clock time the interlock tripped
        self.latencies_s: deque[float] = deque(maxlen=10_000)  # block arrival → snapshot

    # -- views for a display or the CLI (any thread) ------------------------------------------

    @property
    def model(self) -> LiveModel:
        return self.model_stage.model

    @property
    def comparison(self) -> Comparison:
        return self.compare.comparison

    @property
    def alarms(self) -> AlarmMonitor:
        return self.alarm_stage.monitor

    @property
    def display(self) -> RingBuffer:
        """The last ``display_seconds`` of every channel (mm, N), the model's x and y (mm) and
        the speed (rpm), at ``display.rate`` (the card's rate, or a tenth-of-a-millisecond grid
        at a higher one)."""
        return self.display_stage.ring

    @display.setter
    def display(self, ring: RingBuffer) -> None:
        """A ring of the same names, capacity and rate (a window's own kind), before the start."""
        if self._thread is not None:
            raise RuntimeError("the display ring is replaced only before the run starts")
        current = self.display_stage.ring
        if (ring.names, ring.capacity, ring.rate) != (
            current.names,
            current.capacity,
            current.rate,
        ):
            raise ValueError("a display ring must have the session's names, capacity and rate")
        self.display_stage.ring = ring

    @property
    def figure_latencies_s(self) -> deque[float]:
        return self.compare.figure_latencies_s

    def snapshot(self) -> Snapshot:
        return self._snapshot

    @property
    def events(self) -> tuple[SessionEvent, ...]:
        with self._events_lock:
            return tuple(self._events)

    def orbit(self) -> tuple[FloatArray, FloatArray] | None:
        """The last revolution's orbit, measured and model, (2, 64) each in metres."""
        return self.comparison.last_orbit

    def revolutions(self, since: int = 0) -> tuple[RevolutionFigures, ...]:
        """The revolutions compared so far (from number ``since`` in the list), oldest first."""
        return tuple(self.comparison.revolutions[since:])

    def run_up(self) -> tuple[RunUpPoint, ...]:
        """The run-up curve so far (amplitudes and E_d against speed, measured and model)."""
        return tuple(self.comparison.run_up())

    def holds(self) -> tuple[Hold, ...]:
        """Every steady hold so far, each compared over its last steady window."""
        return tuple(self.comparison.holds())

    def short_holds(self) -> tuple[ShortHold, ...]:
        """Every hold so far too short for the steady window: seen, not compared."""
        return tuple(self.comparison.short_holds())

    # -- life cycle ---------------------------------------------------------------------------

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

    def join(self, timeout_s: float) -> bool:
        """True once the session thread has ended (never started counts as ended): after an
        ``abandon`` it may still be stuck in a driver or a disk, with the recording open."""
        if self._thread is None:
            return True
        self._thread.join(timeout_s)
        return not self._thread.is_alive()

    def run(self) -> RunResult:
        """Start, wait for the end, return the result (tests and scripts; the CLI watches)."""
        self.start()
        self.wait()
        assert self.result is not None
        return self.result

    # -- operator control (any thread; rig/session/control.py) -------------------------------

    def command_speed(self, rpm: float) -> None:
        """Set the speed by hand (pauses the profile until ``resume_profile``)."""
        self.control.command_speed(rpm)

    def set_drive_enabled(self, enabled: bool) -> None:
        """Switch the drive enable line; disabling lets the drum brake to a stop."""
        self.control.set_drive_enabled(enabled)

    def resume_profile(self) -> None:
        """Hand the speed back to the profile, at the point the run has reached in it."""
        self.control.resume_profile()

    @property
    def max_rpm(self) -> float:
        """The highest speed the setpoint output can command."""
        return self.control.max_rpm

    def mark(self, message: str) -> None:
        """An operator's mark at the newest sample (recorded)."""
        self._event(SessionEvent(max(0, self._acquired - 1), "mark", message))

    # -- the session thread -------------------------------------------------------------------

    def _run(self) -> None:
        """The session thread. Whatever happens in it, fault handling included, the run ends:
        the outputs safe, a result, ``wait`` returning (``_last_resort`` if all else fails)."""
        try:
            outcome, source_started = self._acquire()
            self._finish(outcome, source_started)
        except BaseException as error:  # a fault while handling a fault: still end the run
            self._last_resort(f"session error while ending the run: {describe(error)}")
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
            self.model_stage.warm_up()
            # The time of sample 0: the card starts right after the recording is created.
            self.start_time_utc = datetime.now(UTC)
            if self.record is not None:
                self.record.open(self.start_time_utc)
            self._event(SessionEvent(0, "start", f"run started: {self.source.description}"))
            self._event(SessionEvent(0, "calibration", self._calibration_text()))
            unguarded = self._unguarded_drive()
            if unguarded:
                self._event(SessionEvent(0, "safety", unguarded))
            self.source.start()
            source_started = True
            self.started_at = self._now()
            self._events_from(self.control.apply(0, 0.0, first=True))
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
            if error.first_lost_index is not None and self.record is not None:
                with contextlib.suppress(Exception):
                    self.record.gap(error.first_lost_index, 1)
        except DaqTimeoutError as error:
            outcome = f"acquisition stalled: {error}"
        except RecorderError as error:
            outcome = f"recorder error: {error}"
        except DaqError as error:
            outcome = f"acquisition error: {error}"
        except RecordingFormatError as error:  # a replayed file's damaged chunk
            outcome = f"{RECORDING_UNREADABLE}: {error}"
        except BaseException as error:  # any failure at all must end in the safe state
            outcome = f"session error: {describe(error)}"
        return outcome, source_started

    def _process(self, block: Block) -> None:
        arrival = self._now()
        n = block.n_samples
        if n == 0:
            return
        first = block.first_index
        if self._next_index is not None and first != self._next_index:
            lost = first - self._next_index
            self._lost += lost
            self._gaps.append((self._next_index, lost))
            if self.record is not None:
                self.record.gap(self._next_index, lost)
            self._event(
                SessionEvent(
                    self._next_index, "gap", f"{lost} samples lost from {self._next_index}"
                )
            )
        self._next_index = block.end_index
        self._newest = block.end_index
        setpoint = self.prior.setpoint_rpm(block)
        context = BlockContext(
            block,
            arrival,
            setpoint_rpm=setpoint,
            expected_rpm=self.prior.expected_rpm(setpoint),
            has_prior=self._has_prior,
        )
        context.traces[SETPOINT_TRACE] = setpoint
        for stage in self.stages:
            try:
                reports = stage.process(context)
            except RecorderError:
                if stage is self.record and self.record.refused:
                    # The refused samples (the blocks handed over together) are a recorded loss.
                    refused_first, count = self.record.refused[-1]
                    self._lost += count
                    self._gaps.append((refused_first, count))
                raise
            self._reports(reports)
            if stage is self.record:
                self._acquired = block.end_index
        self._acquired = block.end_index
        self._events_from(self.control.apply(block.end_index, (block.end_index + n) / self.rate))
        snapshot = self._make_snapshot(arrival)
        self._snapshot = snapshot
        self.latencies_s.append(snapshot.published - arrival)
        self._push_frame(snapshot)

    def _reports(self, reports: Sequence[Report]) -> None:
        for report in reports:
            if isinstance(report, Trip):
                self.interlock.trip(report.sample_index, report.reason)
            else:
                self._event(report)

    def _events_from(self, events: Sequence[SessionEvent]) -> None:
        for event in events:
            self._event(event)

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

    @property
    def phase(self) -> str:
        """ "starting" (the model's first compile, the recording created), "running", "ending",
        or "ended"."""
        return "ended" if self._done.is_set() else self._progress[0]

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

    def _event(self, event: SessionEvent) -> None:
        with self._events_lock:
            self._events.append(event)
        if self.record is not None:
            try:
                self.record.event(event)
            except RecorderError:
                # While the run ends the recording takes what it still can; before, a recording
                # that refuses an event is a fault (the run ends for it).
                if not self._finishing:
                    raise

    def _acting_index(self) -> int:
        """The sample at which an output written now acts: the card's present (a write waits
        for nothing), never before the next block. A slow block (the first one compiles the
        model) therefore delays the drive, and the prior knows it."""
        index = self._acquired
        output_time = self.source.output_time_s()
        if output_time is not None:
            return max(index, math.floor(output_time * self.rate + 1e-9))
        if self.started_at is not None:
            index = max(index, math.floor((self._now() - self.started_at) * self.rate))
        return index

    def _on_trip(self, sample_index: int, reason: str) -> None:
        self.trip_time = self._now()
        if not self._faulting:
            self._trips.append(InterlockTrip(sample_index, sample_index / self.rate, reason))
        self.control.on_trip()  # safe_state: setpoint 0, enable off
        self._event(SessionEvent(sample_index, "interlock", f"interlock tripped: {reason}"))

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

    def _last_revolution(self, count: int) -> RevolutionFigures | None:
        """The newest revolution's figures, built once per revolution, not once per block."""
        if self._newest_revolution[0] != count:
            self._newest_revolution = (count, self.comparison.revolutions[-1] if count else None)
        return self._newest_revolution[1]

    def _make_snapshot(self, arrival: float) -> Snapshot:
        revolutions = self.comparison.revolutions
        count = len(revolutions)
        speed = self.speed.last
        return Snapshot(
            state=self._state,
            samples_acquired=self._acquired,
            samples_expected=self.samples_expected,
            time_s=self._acquired / self.rate,
            speed_rpm=speed.rpm if speed is not None else 0.0,
            speed_source=speed.source if speed is not None else "",
            setpoint_rpm=self.control.commanded_rpm,
            alarm_levels=self.alarms.levels(),
            worst_alarm=self.alarms.worst().name.lower(),
            interlock_tripped=self.interlock.tripped,
            interlock_reason=self.interlock.reason,
            last_revolution=self._last_revolution(count),
            running_summary=self.comparison.running_summary() if count else None,
            revolutions=count,
            events=len(self._events),
            samples_lost=self._lost,
            recorder_flushed_samples=self.record.flushed_samples if self.record else 0,
            error=self._error,
            block_arrival=arrival,
            published=self._now(),
            drive_enabled=self.control.drive_enabled and not self.interlock.tripped,
            control=self.control.mode,
            phase=self._progress[0] if not self._done.is_set() else "ended",
        )
