"""Every way the session thread can end ends the run: the outputs safe, a failed result with the
reason, the reason in the recording's last event where the file still takes it, and nobody
waiting for ever (a recorder that stops, an event the recorder refuses, a fault while handling a
fault, a session thread that stops responding, Ctrl-C)."""

from __future__ import annotations

import shutil
import threading
from collections import namedtuple
from pathlib import Path
from typing import Any

import pytest

import recordings.writer as writer_module
from daq import Block, FaultPlan
from recordings import RecorderError, Recording, RecordingMetadata, RecordingWriter
from rig.analysis.comparison import Comparison
from rig.cli.commands import run_support
from rig.cli.commands.run_support import HURRY_TIMEOUT_S, STOP_TIMEOUT_S, watch
from rig.cli.main import main
from rig.config.profiles import ramp_hold
from rig.session import Session
from rig.session.record import RecordStage
from tests.recordings.support import SteppingClock
from tests.rig.session_helpers import config_with, sim_session

Usage = namedtuple("Usage", "total used free")
_real_disk_usage = shutil.disk_usage


def _record(session: Session) -> RecordStage:
    assert session.record is not None
    return session.record


def _disk_fills_after(monkeypatch: pytest.MonkeyPatch, checks: int) -> None:
    """The recorder's disk-space checks see a full disk from the ``checks``-th on (other callers
    of disk_usage, such as the CLI's up-front check, see the real disk)."""
    seen = {"n": 0}

    def disk_usage(path: Any) -> Any:
        if threading.current_thread().name.startswith("recorder"):
            seen["n"] += 1
            if seen["n"] >= checks:
                return Usage(10**12, 10**12, 0)
        return _real_disk_usage(path)

    monkeypatch.setattr(writer_module.shutil, "disk_usage", disk_usage)


def _stepping_writer(session_ref: list[Session]) -> Any:
    def factory(path: Path, first_index: int) -> RecordingWriter:
        session = session_ref[0]
        return RecordingWriter(
            path,
            _record(session).infos,
            session.rate,
            RecordingMetadata(),
            sim_trace_names=_record(session).sim_names,
            first_index=first_index,
            clock=SteppingClock(),
            queue_blocks=1000,
        )

    return factory


def _assert_safe(logged: Any, card: Any) -> None:
    assert ("safe", None) in [(c[0], c[1]) for c in logged.calls]
    assert card.outputs.enabled is False and card.outputs.setpoint_v == 0.0


def _ended(session: Session) -> Any:
    session.start()
    assert session.wait(60), "the run did not end"
    assert session.result is not None
    return session.result


def _trip_config() -> Any:
    def change(d: dict[str, Any]) -> None:
        d["alarms"] = [{"name": "tub x", "quantity": "lvdt_x", "warning": 1.5, "critical": 2.0}]

    return config_with(change)


def test_a_recorder_that_stops_for_a_full_disk_ends_the_run_safe_with_the_reason_in_the_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _disk_fills_after(monkeypatch, 6)
    ref: list[Session] = []
    out = tmp_path / "full.h5"
    session, card, logged = sim_session(
        _trip_config(),
        8.0,
        out,
        profile=ramp_hold(500, hold_s=10),
        writer_factory=_stepping_writer(ref),
    )
    ref.append(session)
    result = _ended(session)
    assert result.state == "failed" and "disk is nearly full" in (result.error or "")
    assert "recorder error" in (result.error or "")
    _assert_safe(logged, card)
    assert 0 < result.samples_per_channel < 80_000
    with Recording.open(out) as rec:
        assert rec.complete and 0 < rec.n_samples <= result.samples_per_channel
        last = rec.events[-1]
    assert last.kind == "fault" and "disk is nearly full" in last.message


class _RefusingInterlockEvents(RecordingWriter):
    """A writer that has stopped by the time the interlock's event comes (as on a full disk)."""

    def add_event(self, sample_index: int, kind: str, message: str) -> None:
        if kind == "interlock":
            raise RecorderError("recording stopped: the disk is full (test)")
        super().add_event(sample_index, kind, message)


def test_an_interlock_event_the_recorder_refuses_ends_the_run_instead_of_killing_the_thread(
    tmp_path: Path,
) -> None:
    ref: list[Session] = []

    def factory(path: Path, first_index: int) -> RecordingWriter:
        s = ref[0]
        return _RefusingInterlockEvents(
            path,
            _record(s).infos,
            s.rate,
            RecordingMetadata(),
            sim_trace_names=_record(s).sim_names,
            first_index=first_index,
        )

    out = tmp_path / "refused.h5"
    session, card, logged = sim_session(
        _trip_config(), 8.0, out, profile=ramp_hold(500, hold_s=10), writer_factory=factory
    )
    ref.append(session)
    result = _ended(session)
    assert result.state == "failed"
    assert "recorder error" in (result.error or "") and "disk is full" in (result.error or "")
    _assert_safe(logged, card)
    with Recording.open(out) as rec:  # the file took the fault, not the interlock event
        assert rec.complete and rec.events[-1].kind == "fault"
        assert "disk is full" in rec.events[-1].message


def test_a_fault_while_handling_a_fault_still_ends_the_run_with_both_reasons(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    session, card, logged = sim_session(
        config_with(), 4.0, tmp_path / "f.h5", faults=FaultPlan(device_lost_after_samples=20_000)
    )

    def broken_stop() -> None:
        raise OSError("the driver is gone too")

    def broken_summary(self: Comparison) -> None:
        raise ValueError("no figures")

    monkeypatch.setattr(card, "stop", broken_stop)
    monkeypatch.setattr(Comparison, "final_summary", broken_summary)
    result = _ended(session)
    assert result.state == "failed"
    error = result.error or ""
    assert error.startswith("device lost")
    assert "stopping the card failed: OSError: the driver is gone too" in error
    assert "the summary failed: ValueError: no figures" in error
    _assert_safe(logged, card)
    with Recording.open(tmp_path / "f.h5") as rec:
        assert rec.complete and rec.events[-1].kind == "fault"
        assert "device lost" in rec.events[-1].message


def test_a_recording_that_cannot_close_still_ends_the_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    session, card, logged = sim_session(config_with(), 2.0, tmp_path / "c.h5")
    original = RecordingWriter.close

    def broken_close(self: RecordingWriter) -> None:
        original(self)
        raise RuntimeError("close failed")

    monkeypatch.setattr(RecordingWriter, "close", broken_close)
    result = _ended(session)
    assert result.state == "failed"
    assert "closing the recording failed: RuntimeError: close failed" in (result.error or "")
    _assert_safe(logged, card)


def test_when_ending_the_run_itself_fails_the_last_resort_still_ends_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    session, card, logged = sim_session(config_with(), 2.0, tmp_path / "l.h5")

    def broken(self: Session, *args: Any) -> None:
        raise MemoryError("injected")

    monkeypatch.setattr(Session, "_publish", broken)
    result = _ended(session)
    assert result.state == "failed"
    assert "session error while ending the run: MemoryError: injected" in (result.error or "")
    _assert_safe(logged, card)


class _StuckSource:
    """Wraps a card; its read blocks (a driver that hangs) from ``stuck_at`` until released."""

    def __init__(self, card: Any, stuck_at: int) -> None:
        self.card = card
        self.stuck_at = stuck_at
        self.reached = threading.Event()
        self.release = threading.Event()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.card, name)

    def read_block(self, timeout_s: float = 1.0) -> Block | None:
        block = self.card.read_block(timeout_s)
        if block is not None and block.first_index >= self.stuck_at:
            self.reached.set()
            self.release.wait(30)
        return block


class FakeTime:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_a_session_that_stops_responding_is_abandoned_safe_and_the_run_fails(
    tmp_path: Path,
) -> None:
    clock = FakeTime()
    session, card, logged = sim_session(config_with(), 4.0, tmp_path / "s.h5", now=clock)
    stuck = _StuckSource(card, 10_000)
    session.source = stuck
    try:
        session.start()
        assert stuck.reached.wait(30)
        assert session.unresponsive() is None  # a block's read is allowed its time
        clock.t += 31.0
        reason = session.unresponsive()
        assert reason is not None and "stopped responding while acquiring" in reason
        watch(session, label="t", quiet=True, poll_s=0.001)
        assert session.wait(0)
        result = session.result
        assert result is not None and result.state == "failed"
        assert "stopped responding" in (result.error or "")
        _assert_safe(logged, card)
        # The file left open to its writer: the run counts only what it holds (a reader of the
        # live file sees the flushed samples), not the 10 000 the session had processed.
        with Recording.open(tmp_path / "s.h5") as live:
            held = live.n_samples
        assert result.samples_per_channel <= held < 10_000
    finally:
        stuck.release.set()
        assert session._thread is not None
        session._thread.join(30)
    assert session.result is result  # the thread, once back, changed nothing


def test_the_process_of_an_abandoned_run_ends_without_the_interpreter_s_exit(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # A session thread still stuck may hold h5py's lock: the interpreter's exit would wait on
    # it for ever, so the process ends by os._exit with the command's code, its output flushed.
    class Stuck:
        def join(self, timeout_s: float) -> bool:
            return False

    class Ended:
        def join(self, timeout_s: float) -> bool:
            return True

    ended: list[int] = []

    def exit_now(code: int) -> None:
        ended.append(code)
        raise SystemExit(code)

    monkeypatch.setattr(run_support.os, "_exit", exit_now)
    assert run_support.leave_now_if_abandoned(Ended(), 3) == 3  # type: ignore[arg-type]
    assert ended == []
    with pytest.raises(SystemExit):
        run_support.leave_now_if_abandoned(Stuck(), 1)  # type: ignore[arg-type]
    assert ended == [1]


def test_ctrl_c_ends_the_run_even_when_the_session_does_not_stop(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    clock = FakeTime()
    session, card, logged = sim_session(config_with(), 4.0, tmp_path / "k.h5", now=clock)
    stuck = _StuckSource(card, 10_000)
    session.source = stuck
    wait = session.wait
    calls = {"n": 0}

    def interrupted_once_then_time_passes(timeout_s: float | None = None) -> bool:
        calls["n"] += 1
        if calls["n"] == 1:
            assert stuck.reached.wait(30)
            raise KeyboardInterrupt
        clock.t += 5.0
        return wait(0)

    monkeypatch.setattr(session, "wait", interrupted_once_then_time_passes)
    try:
        session.start()
        with pytest.raises(KeyboardInterrupt):
            watch(session, label="t", quiet=True, stop_timeout_s=12.0, now=clock)
        result = session.result
        assert result is not None and result.state == "failed"
        assert "did not end within 12 s" in (result.error or "")
        assert result.stopped == "stopped by the operator (interrupt)"
        _assert_safe(logged, card)
    finally:
        stuck.release.set()
        assert session._thread is not None
        session._thread.join(30)


def test_a_second_ctrl_c_shortens_the_wait_for_a_session_that_does_not_stop(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    clock = FakeTime()
    session, card, logged = sim_session(config_with(), 4.0, tmp_path / "k2.h5", now=clock)
    stuck = _StuckSource(card, 10_000)
    session.source = stuck
    waits: list[float] = []

    def always_interrupted(timeout_s: float | None = None) -> bool:
        assert stuck.reached.wait(30)
        waits.append(clock.t)
        clock.t += 1.0
        raise KeyboardInterrupt

    monkeypatch.setattr(session, "wait", always_interrupted)
    try:
        session.start()
        with pytest.raises(KeyboardInterrupt):
            watch(session, label="t", quiet=True, stop_timeout_s=STOP_TIMEOUT_S, now=clock)
        result = session.result
        assert result is not None and result.state == "failed"
        assert f"did not end within {HURRY_TIMEOUT_S:g} s, after a second interrupt" in (
            result.error or ""
        )
        # Abandoned once the shortened wait ran out, not at the second interrupt, nor at the
        # full stop timeout: the recorder had its chance to close the file.
        assert HURRY_TIMEOUT_S <= clock.t - waits[1] <= HURRY_TIMEOUT_S + 2.0
        assert clock.t < STOP_TIMEOUT_S
        _assert_safe(logged, card)
    finally:
        stuck.release.set()
        assert session._thread is not None
        session._thread.join(30)


def test_acquire_with_a_recorder_that_stops_exits_1_with_one_line_on_stderr(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    _disk_fills_after(monkeypatch, 4)
    monkeypatch.setattr(writer_module, "_system_clock", SteppingClock)
    out = tmp_path / "cli.h5"
    argv = ["acquire", "--device", "sim", "--fast", "--rpm", "400", "--seconds", "10", "--json"]
    code = main([*argv, "--out", str(out)])
    text, err = capsys.readouterr()
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hwm acquire: RUN FAILED: recorder error: ")
    assert "disk is nearly full" in lines[0] and "safe state" in lines[0]
    assert '"state": "failed"' in text
    with Recording.open(out) as rec:
        assert rec.complete and "disk is nearly full" in rec.events[-1].message


def test_the_up_front_disk_check_counts_the_recorder_s_reserve(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    # 2 s at 10 kS/s: ~2 MB of data; the writer keeps 64 MiB + 10 s of data free. A disk with
    # room for the data but not for the reserve is refused before the card starts.
    reserve = writer_module.reserve_bytes(10_000.0, 7)
    monkeypatch.setattr(
        shutil, "disk_usage", lambda path: Usage(10**12, 10**12, reserve // 2 + 5_000_000)
    )
    out = tmp_path / "r.h5"
    code = main(["acquire", "--device", "sim", "--fast", "--seconds", "2", "--out", str(out)])
    text, err = capsys.readouterr()
    assert code == 2 and text == ""
    assert len(err.strip().splitlines()) == 1
    assert "the recorder keeps free" in err and not out.exists()
    assert reserve == (64 << 20) + 10 * 10_000 * 7 * 4
