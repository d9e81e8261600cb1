"""How a run ends, whatever ends it: the safe state, the source stopped, the end event, the
run-up curve and the holds kept in the recording, the recording closed, and the result, once
(``RunEnding``, a part of ``rig.session.runner.Session``: the session thread ends its run
through ``_finish``; a fault while ending, or a watchdog's ``abandon`` from another thread,
through ``_last_resort``, whose every step is guarded)."""

from __future__ import annotations

import contextlib
import threading
import traceback
from collections.abc import Callable
from pathlib import Path

from daq import BlockSource, RigOutputs
from rig.analysis.holds import Hold, ShortHold
from rig.analysis.run_up import RunUpPoint
from rig.analysis.summary import Summary
from rig.calibration.history import Calibration
from rig.config import RigConfig
from rig.session.alarm_rules import Interlock
from rig.session.alarms import AlarmStage
from rig.session.compare import CompareStage
from rig.session.context import SessionEvent, State
from rig.session.control import OperatorControl
from rig.session.drift import DriftHold, DriftStage
from rig.session.record import RecordingPlan, RecordStage
from rig.session.results import InterlockTrip, RunResult, Snapshot
from rig.session.speed import SpeedStage


def describe(error: BaseException) -> str:
    """``Type: message (at file:line)``: one line saying what failed where."""
    frames = traceback.extract_tb(error.__traceback__)
    where = f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
    return f"{type(error).__name__}: {error}{where}"


class RunEnding:
    """The ending of a ``Session``'s run. What of the session it reads and sets is declared
    here; ``Session.__init__`` sets it all."""

    config: RigConfig
    calibration: Calibration
    source: BlockSource
    outputs: RigOutputs | None
    interlock: Interlock
    control: OperatorControl
    recording: RecordingPlan | None
    record: RecordStage | None
    compare: CompareStage
    speed: SpeedStage
    alarm_stage: AlarmStage
    drift: DriftStage
    _drift_holds: tuple[DriftHold, ...]
    samples_expected: int | None
    result: RunResult | None
    _now: Callable[[], float]
    _state: State
    _error: str | None
    _acquired: int
    _newest: int
    _lost: int
    _gaps: list[tuple[int, int]]
    _trips: list[InterlockTrip]
    _stop: threading.Event
    _stop_reason: str
    _done: threading.Event
    _end_lock: threading.Lock
    _snapshot: Snapshot
    _finishing: bool
    _faulting: bool
    _left_open: bool
    _events: list[SessionEvent]
    _events_lock: threading.Lock

    # The session's own, used here.
    def _event(self, event: SessionEvent) -> None:
        raise NotImplementedError

    def _alive(self, phase: str) -> None:
        raise NotImplementedError

    def _events_so_far(self) -> tuple[SessionEvent, ...]:
        with self._events_lock:
            return tuple(self._events)

    def _make_snapshot(self, arrival: float) -> Snapshot:
        raise NotImplementedError

    def _push_frame(self, snapshot: Snapshot) -> None:
        raise NotImplementedError

    def run_up(self) -> tuple[RunUpPoint, ...]:
        raise NotImplementedError

    def holds(self) -> tuple[Hold, ...]:
        raise NotImplementedError

    def short_holds(self) -> tuple[ShortHold, ...]:
        raise NotImplementedError

    def _finish(self, outcome: str | None, source_started: bool) -> None:
        """Safe state, the source stopped, the end event, the recording closed, the result.

        From here on the recording takes what it still can: an event it refuses (the writer
        stopped, the disk full) is not a new fault. Each step runs even if one before it failed;
        such a failure is added to the run's error."""
        self._finishing = True
        self._alive("ending")
        self.control.end()
        troubles: list[str] = []

        def attempt(step: str, action: Callable[[], object]) -> None:
            try:
                action()
            except Exception as error:
                troubles.append(f"{step} failed: {describe(error)}")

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
        kind = "fault" if outcome else "end"
        message = outcome or self._end_message(stopped)
        attempt("the end event", lambda: self._event(SessionEvent(index, kind, message)))
        # The run-up curve and the holds before the recording closes: the file keeps them
        # (/result/run_up, /result/holds).
        curve: tuple[RunUpPoint, ...] = ()
        result_errors: list[str] = []
        try:
            self._drift_holds = self.drift.finish()
        except Exception as error:
            result_errors.append(f"the drift figures failed: {describe(error)}")
        drift_record = self.record
        if drift_record is not None and not result_errors:
            holds_seen = self._drift_holds
            attempt("keeping the drift figures", lambda: drift_record.store_drift(holds_seen))
        try:
            curve = self.run_up()
        except Exception as error:
            result_errors.append(f"the run-up curve failed: {describe(error)}")
        record = self.record
        if record is not None and not result_errors:
            attempt("keeping the run-up curve", lambda: record.store_run_up(curve))
            attempt("keeping the holds", lambda: record.store_holds(self.holds()))
        recorder_error = None
        if self.record is not None:
            try:
                recorder_error = self.record.close()
            except Exception as error:
                troubles.append(f"closing the recording failed: {describe(error)}")
        if recorder_error is not None and self._error is None:
            self._error = f"recorder error: {recorder_error}"
        if troubles:
            self._error = "; ".join([*([self._error] if self._error else []), *troubles])
        self._state = "failed" if self._error else "finished"
        summary: Summary | None = None
        holds: tuple[Hold, ...] = ()
        short_holds: tuple[ShortHold, ...] = ()
        try:
            summary = self.compare.comparison.final_summary()
            holds = self.holds()
            short_holds = self.short_holds()
        except Exception as error:
            result_errors.append(f"the summary failed: {describe(error)}")
        if result_errors:
            self._error = "; ".join([*([self._error] if self._error else []), *result_errors])
            self._state = "failed"
        self._publish_result(stopped, summary, holds, curve, short_holds)

    def _publish_result(
        self,
        stopped: str,
        summary: Summary | None,
        holds: tuple[Hold, ...] = (),
        curve: tuple[RunUpPoint, ...] = (),
        short_holds: tuple[ShortHold, ...] = (),
    ) -> None:
        """The result, once: the first thread to end the run (the session's, or ``abandon``'s)
        writes it; the other changes nothing."""
        with self._end_lock:
            if self._done.is_set():
                return
            with contextlib.suppress(Exception):
                snapshot = self._make_snapshot(self._now())
                self._snapshot = snapshot
                self._push_frame(snapshot)
            self._publish(stopped, summary, holds, curve, short_holds)

    def _publish(
        self,
        stopped: str,
        summary: Summary | None,
        holds: tuple[Hold, ...],
        curve: tuple[RunUpPoint, ...],
        short_holds: tuple[ShortHold, ...],
    ) -> None:
        self.result = RunResult(
            state=self._state,
            error=self._error,
            samples_per_channel=self._samples_reported(),
            samples_expected=self.samples_expected,
            samples_lost=self._lost,
            gaps=tuple(self._gaps),
            revolutions=len(self.compare.comparison.revolutions),
            summary=summary,
            events=self._events_so_far(),
            recordings=tuple(str(p) for p in (self.record.paths if self.record else ())),
            interlock_reason=self.interlock.reason,
            speed_sources=tuple(sorted(self.speed.sources)),
            trips=tuple(self._trips),
            stopped=stopped,
            holds=holds,
            run_up=curve,
            alarms=self.alarm_stage.summary(),
            short_holds=short_holds,
            drift=self._drift_holds,
            drift_note=self.drift.unwatched,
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
            self.control.end()
        with contextlib.suppress(BaseException):
            self.interlock.trip(max(0, self._acquired - 1), reason)
        if self.outputs is not None:
            with contextlib.suppress(BaseException):
                self.outputs.safe_state()
        if close_sink and self.record is not None:
            with contextlib.suppress(BaseException):
                self.record.close()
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

    def abandon(self, reason: str) -> None:
        """End the run from another thread when the session thread no longer answers (stuck in
        a driver or a disk): the outputs are made safe from here and the run ends failed with
        ``reason``; the session thread, if it ever returns, changes nothing more. The recording
        is left to its writer (closing it could wait on the very disk that stalled)."""
        self._stop.set()
        self._left_open = True
        self._last_resort(reason, close_sink=False)

    def _samples_reported(self) -> int:
        """The run's samples per channel: those processed, or, for a recording left open to
        its writer (an abandoned run), those its file holds so far (what the writer flushed):
        a result never counts samples the file does not hold."""
        if self._left_open and self.record is not None:
            plan = self.recording
            if plan is not None and plan.mode == "all":
                with contextlib.suppress(Exception):
                    return min(self._acquired, int(self.record.flushed_samples))
        return self._acquired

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

    def _unguarded_drive(self) -> str:
        """The rig file's stated opt-out of the heartbeat relay, for the recording's events."""
        enable = self.config.drive_enable
        if enable is None or self.config.heartbeat is not None:
            return ""
        if not enable.run_without_heartbeat:
            return ""
        return (
            "the drive runs without a heartbeat relay (drive_enable.run_without_heartbeat = true "
            "in the rig file): if the program dies the card keeps its last outputs"
        )

    def _calibration_text(self) -> str:
        parts = [
            f"{c.channel}: ({c.method}) {c.scale:.6g} {c.units}/V, zero {c.offset_v:.6g} V"
            for c in self.calibration.channels
        ]
        return "; ".join(parts)
