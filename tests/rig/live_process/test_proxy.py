"""A run in its own process as the window sees it: what reaches the window, what its controls
do, and every way the run's process can end reaching the window as a reason, with the recording
readable, no shared-memory segment and no thread left behind.

Each test here starts a process (about a second of imports), so each covers one way of ending.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from multiprocessing import shared_memory
from pathlib import Path

import numpy as np
import pytest

from daq import FaultPlan
from recordings import Recording
from rig.live_process import LiveProcess, exit_reason
from rig.live_process.protocol import Layout
from rig.live_process.proxy import safe_outputs_from_here
from rig.session import ControlRefused
from rig.session.live_run import LiveRequest, LiveRunError, build_session
from tests.platforms import WINDOWS, posix_only

ROOT = Path(__file__).resolve().parents[3]
# The run's process is started with spawn on every platform (Windows' only start method), so
# these run on Windows too, but for the ways of ending that only POSIX has.
POSIX_SIGNALS = posix_only("sends POSIX signals (SIGTERM, SIGKILL, SIGSTOP) and reads /proc")


def _until(condition: Callable[[], bool], timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)


def _segment_gone(run: LiveProcess) -> bool:
    if WINDOWS:  # no folder of segments: one that is gone cannot be attached by its name
        try:
            shared_memory.SharedMemory(run.display.name).close()
        except FileNotFoundError:
            return True
        return False
    return not (Path("/dev/shm") / run.display.name).exists()


def _rings_of_this_process() -> list[str]:
    if WINDOWS:  # Windows cannot list its named segments; _segment_gone checks each run's
        return []
    return [n for n in os.listdir("/dev/shm") if n.startswith(f"hwm-ring-{os.getpid()}-")]


def _all_gone(run: LiveProcess) -> None:
    """What every ending leaves: the process gone, no segment, no link thread."""
    run.close()
    assert not run.process_alive
    assert _segment_gone(run)
    assert not [t for t in threading.enumerate() if t.name == "hwm-live-link"]
    assert multiprocessing.active_children() == []
    assert _rings_of_this_process() == []


def test_a_run_in_its_own_process_reaches_the_window_whole(tmp_path: Path) -> None:
    out = tmp_path / "run.h5"
    run = LiveProcess.start(
        LiveRequest(rpm=600.0, seconds=6.0, record=out, fast=True, calibration_dir=str(tmp_path))
    )
    # Started as Windows starts every process (spawn), on every platform.
    assert isinstance(run._process, multiprocessing.context.SpawnProcess)
    assert run.wait(60)
    result = run.result
    assert result is not None and result.ok, result
    assert result.samples_per_channel == 60_000 and result.samples_lost == 0
    assert run.snapshot().samples_acquired == 60_000
    assert result.events[-1].message == "run ended normally"
    assert len(run.revolutions()) == result.revolutions > 20
    orbit = run.orbit()
    assert orbit is not None and orbit[0].shape == (2, 64)
    assert len(run.figure_latencies_s) == 1 and 0 < run.figure_latencies_s[-1] < 10.0
    with Recording.open(out) as rec:
        assert rec.n_samples == 60_000
        assert [e.message for e in rec.events] == [e.message for e in run.events]
        # The ring the window reads is the recorded run's: x in mm over the last 10 s.
        x_volts = rec.read_indices(0, rec.n_samples)[0]
    first, rows = run.display.read_since(0)
    assert first == 0 and rows.shape[1] == 60_000
    x_mm = rows[run.display.names.index("lvdt_x")]
    scale = np.polyfit(x_volts, x_mm, 1)[0]
    np.testing.assert_allclose(x_mm, np.polyval(np.polyfit(x_volts, x_mm, 1), x_volts), atol=1e-3)
    assert abs(scale) > 1.0  # mm per volt: calibrated, not the volts themselves
    _all_gone(run)


@POSIX_SIGNALS
def test_operator_commands_reach_the_run_and_refusals_come_back_in_its_words(
    tmp_path: Path,
) -> None:
    run = LiveProcess.start(LiveRequest(rpm=600.0, fast=True, calibration_dir=str(tmp_path)))
    try:
        _until(lambda: run.snapshot().samples_acquired > 20_000)
        with pytest.raises(ControlRefused, match="must be 0–"):
            run.command_speed(1e6)
        run.command_speed(300.0)
        run.set_drive_enabled(False)
        run.resume_profile()
        run.mark("tub loaded with 2 kg")
        _until(lambda: any(e.kind == "mark" for e in run.events))
        assert run.process_alive
        os.kill(run.pid or 0, signal.SIGTERM)  # ended as a service manager would end it
        assert run.wait(60)
    finally:
        run.close()
    result = run.result
    assert result is not None and result.ok, result
    assert result.stopped == "stopped by SIGTERM (a termination signal)"
    operator = [e.message for e in run.events if e.kind == "operator"]
    assert "operator: speed set to 300 rpm" in operator
    assert "operator: drive disabled" in operator
    assert [e.message for e in run.events if e.kind == "mark"] == ["tub loaded with 2 kg"]
    with pytest.raises(ControlRefused, match="the run has ended"):
        run.command_speed(100.0)
    _all_gone(run)


def test_a_fault_in_the_run_ends_it_with_the_sessions_reason(tmp_path: Path) -> None:
    out = tmp_path / "lost.h5"
    run = LiveProcess.start(
        LiveRequest(
            rpm=300.0,
            seconds=5.0,
            record=out,
            fast=True,
            calibration_dir=str(tmp_path),
            faults=FaultPlan(device_lost_after_samples=20_000),
        )
    )
    assert run.wait(60)
    result = run.result
    assert result is not None and result.state == "failed"
    assert result.error is not None and "device" in result.error.lower()
    assert run.snapshot().error == result.error
    assert any(e.kind == "fault" for e in run.events)
    with Recording.open(out) as rec:
        assert 0 < rec.n_samples <= 20_000
    _all_gone(run)


@POSIX_SIGNALS
def test_a_killed_run_process_is_reported_and_its_recording_stays_readable(
    tmp_path: Path,
) -> None:
    out = tmp_path / "killed.h5"
    made_safe: list[str] = []

    def make_safe(request: LiveRequest, layout: Layout) -> str:
        made_safe.append(request.device)
        return "; outputs safe (test)"

    run = LiveProcess.start(
        LiveRequest(rpm=300.0, record=out, calibration_dir=str(tmp_path)), make_safe=make_safe
    )
    _until(lambda: run.snapshot().recorder_flushed_samples > 5_000)
    os.kill(run.pid or 0, signal.SIGKILL)
    assert run.wait(30)
    result = run.result
    assert result is not None and result.state == "failed"
    assert result.error == "the run's process was killed (SIGKILL) before the run ended; " + (
        "outputs safe (test)"
    )
    assert run.snapshot().error == result.error  # what the window's banner shows
    assert made_safe == ["sim"]
    with Recording.open(out) as rec:  # as it was when the run died: readable, every sample whole
        assert rec.n_samples >= 5_000
        assert np.isfinite(rec.read_indices(0, rec.n_samples)).all()
    _all_gone(run)


def test_a_run_process_that_fails_ends_its_run_safely_first(tmp_path: Path) -> None:
    out = tmp_path / "crashed.h5"
    run = LiveProcess.start(LiveRequest(rpm=300.0, record=out, calibration_dir=str(tmp_path)))
    _until(lambda: run.snapshot().recorder_flushed_samples > 2_000)
    assert run._send(("command", 1))  # a message it cannot take: its loop fails
    assert run.wait(60)
    result = run.result
    assert result is not None
    assert result.error == "the run's process crashed (exit code 1) before the run ended"
    with Recording.open(out) as rec:  # stopped and closed before the process went
        assert rec.events[-1].message == "run stopped because the run's process failed"
        assert rec.n_samples >= 2_000 and rec.gaps == ()
    _all_gone(run)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGHUP is POSIX's")
def test_sighup_to_the_run_s_process_stops_the_run_as_stop_does(tmp_path: Path) -> None:
    out = tmp_path / "hup.h5"
    run = LiveProcess.start(LiveRequest(rpm=300.0, record=out, calibration_dir=str(tmp_path)))
    try:
        _until(lambda: run.snapshot().recorder_flushed_samples > 0)
        os.kill(run.pid or 0, signal.SIGHUP)  # its terminal closed
        assert run.wait(60)
    finally:
        run.close()
    result = run.result
    assert result is not None and result.ok, result
    assert result.stopped == "stopped by SIGHUP (its terminal closed)"
    assert run._process.exitcode == 0  # stopped by its handler, not killed by the signal
    with Recording.open(out) as rec:
        assert rec.complete
        assert rec.events[-1].message == "run stopped by SIGHUP (its terminal closed)"
    _all_gone(run)


def test_a_window_that_loses_its_link_ends_the_run_cleanly_and_says_why(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = LiveProcess.start(LiveRequest(rpm=300.0, fast=True, calibration_dir=str(tmp_path)))
    _until(lambda: run.snapshot().samples_acquired > 0)

    def broken(update: object) -> None:
        raise RuntimeError("a reply it cannot take")

    monkeypatch.setattr(run, "_take", broken)
    assert run.wait(60)
    result = run.result
    assert result is not None and result.error is not None
    assert result.error.startswith("the window lost its link to the run's process (RuntimeError")
    assert run._process.exitcode == 0  # told to quit through its pipe, not terminated
    _all_gone(run)


@POSIX_SIGNALS
def test_a_run_process_that_stops_answering_is_ended_and_reported(tmp_path: Path) -> None:
    run = LiveProcess.start(
        LiveRequest(rpm=300.0, fast=True, calibration_dir=str(tmp_path)), silence_s=1.0
    )
    _until(lambda: run.snapshot().samples_acquired > 0)
    os.kill(run.pid or 0, signal.SIGSTOP)  # hung: alive, silent
    assert run.wait(30)
    result = run.result
    assert result is not None and result.error is not None
    assert result.error.startswith("the run's process stopped answering (nothing for 1 s)")
    _all_gone(run)


_WINDOW_THAT_DIES = """
import os, sys
from pathlib import Path
sys.path.insert(0, {root!r})
from rig.live_process import LiveProcess
from rig.session.live_run import LiveRequest
run = LiveProcess.start(LiveRequest(rpm=300.0, record=Path({out!r}), calibration_dir={cal!r}))
while run.snapshot().recorder_flushed_samples < 3000:
    run.wait(0.02)
print(run.pid, run.display.name, flush=True)
os.kill(os.getpid(), 9)
"""


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state not in ("Z", "X")


@POSIX_SIGNALS
def test_the_run_ends_itself_safely_when_the_windows_process_dies(tmp_path: Path) -> None:
    out = tmp_path / "orphan.h5"
    code = _WINDOW_THAT_DIES.format(root=str(ROOT), out=str(out), cal=str(tmp_path))
    window = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120
    )
    assert window.returncode == -signal.SIGKILL, window.stderr
    pid_text, name = window.stdout.split()
    pid = int(pid_text)
    _until(lambda: not _running(pid), timeout_s=60)
    assert not (Path("/dev/shm") / name).exists()
    with Recording.open(out) as rec:
        assert rec.events[-1].message == "run stopped because the window's process ended"
        assert rec.n_samples >= 3000 and rec.gaps == ()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"config_path": "/nonexistent/rig.toml"}, "rig.toml"),
        ({"record": "exists"}, "already exists; a recording is never overwritten"),
        ({"rpm": 100.0, "profile_path": "p.csv"}, "a speed or a profile, not both"),
    ],
)
def test_a_run_refused_before_its_process_starts_says_why_in_one_line(
    tmp_path: Path, change: dict[str, object], message: str
) -> None:
    if change.get("record") == "exists":
        existing = tmp_path / "old.h5"
        existing.write_bytes(b"")
        change = {"record": existing}
    request = LiveRequest(calibration_dir=str(tmp_path), **change)  # type: ignore[arg-type]
    with pytest.raises(LiveRunError) as refused:
        LiveProcess.start(request)
    assert message in str(refused.value) and "\n" not in str(refused.value)
    assert multiprocessing.active_children() == []


def test_a_device_the_run_process_cannot_open_is_refused_with_build_sessions_words(
    tmp_path: Path,
) -> None:
    request = LiveRequest(device="Dev9", rpm=100.0, calibration_dir=str(tmp_path))
    with pytest.raises(LiveRunError) as here:
        build_session(request)
    with pytest.raises(LiveRunError) as there:
        LiveProcess.start(request)
    assert str(there.value) == str(here.value)
    assert "NI-DAQmx driver" in str(there.value)
    assert multiprocessing.active_children() == []
    assert _rings_of_this_process() == []


@pytest.mark.parametrize(
    ("code", "reason"),
    [
        (-9, "the run's process was killed (SIGKILL) before the run ended"),
        (-15, "the run's process was killed (SIGTERM) before the run ended"),
        (1, "the run's process crashed (exit code 1) before the run ended"),
        (0, "the run's process ended without a result"),
    ],
)
def test_the_way_a_run_process_ended_is_said_in_words(code: int, reason: str) -> None:
    assert exit_reason(code) == reason


def _layout() -> Layout:
    session = build_session(LiveRequest(rpm=100.0, seconds=0.1, fast=True))
    session.source.stop()
    return Layout(
        config=session.config,
        rate=session.rate,
        profile=session.profile,
        recording=None,
        samples_expected=None,
        max_rpm=session.max_rpm,
        ring_names=session.display.names,
        ring_capacity=session.display.capacity,
        ring_rate=session.display.rate,
        description="",
        forces=(),
    )


def test_after_a_dead_run_process_a_real_cards_outputs_are_made_safe_from_the_window(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    calls: list[str] = []

    class Outputs:
        def safe_state(self) -> None:
            calls.append("safe_state")

        def close(self) -> None:
            calls.append("outputs closed")

    class Source:
        def stop(self) -> None:
            calls.append("source stopped")

    def open_device(config: object, device: str, samples: object) -> tuple[Source, Outputs]:
        calls.append(f"opened {device}")
        return Source(), Outputs()

    monkeypatch.setattr("rig.session.device.open_device", open_device)
    note = safe_outputs_from_here(LiveRequest(device="Dev1"), _layout())
    assert note == "; the window put the outputs in their safe state"
    assert calls == ["opened Dev1", "safe_state", "source stopped", "outputs closed"]
    # The simulated card's outputs went with its process: nothing to open.
    assert safe_outputs_from_here(LiveRequest(device="sim"), _layout()) == ""


def test_a_card_the_window_cannot_open_after_a_dead_run_is_said_in_the_reason() -> None:
    note = safe_outputs_from_here(LiveRequest(device="Dev1"), _layout())
    assert note.startswith("; the outputs could not be made safe from the window (")
    assert "NI-DAQmx driver" in note
