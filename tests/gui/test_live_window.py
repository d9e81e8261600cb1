"""The live window over a simulated run: what it shows, what its controls do, and that a frozen
window costs no sample."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import QApplication
from pytestqt.qtbot import QtBot

from gui.live_window import LiveWindow
from recordings import Recording
from rig.cli.main import main
from rig.figures.style import NORMAL_COLOUR, TRIPPED_COLOUR
from rig.session.live_run import LiveRequest
from tests.gui.conftest import deleted_at_the_end, tripping_rig_file

POSIX_ONLY = "sends POSIX signals, looks in /proc and /dev/shm"


def _window(qtbot: QtBot, request: LiveRequest, start: bool = True) -> LiveWindow:
    window = deleted_at_the_end(LiveWindow(request, start=start))
    window.show()
    return window


def _until_started(qtbot: QtBot, window: LiveWindow) -> None:
    qtbot.waitUntil(lambda: window.session is not None, timeout=30_000)


def _until_ended(qtbot: QtBot, window: LiveWindow, timeout_ms: int = 60_000) -> None:
    _until_started(qtbot, window)
    session = window.session
    assert session is not None
    qtbot.waitUntil(lambda: session.wait(0), timeout=timeout_ms)
    window.draw_now()  # the run's end drawn whatever the pacing


def test_a_simulated_run_is_marked_simulated_everywhere_and_drawn(
    qtbot: QtBot, calibration_dir: str
) -> None:
    window = _window(
        qtbot, LiveRequest(rpm=600.0, seconds=6.0, fast=True, calibration_dir=calibration_dir)
    )
    _until_ended(qtbot, window)
    assert "SIMULATED" in window.windowTitle()
    assert "SIMULATED" in window.banner.text()
    plots = [*window.time_plots, window.orbit_plot, window.energy_plot, window.runup_plot]
    for plot in plots:
        assert "SIMULATED" in plot.titleLabel.text
    x_measured = window.curves[0].item
    x, y = x_measured.getData()
    assert x is not None and 0 < x.size <= 2 * window.graphics.width() + 4
    assert np.nanmax(np.abs(y)) > 3.0  # mm: the tub orbits at 600 rpm
    model_x, _ = window.curves[1].item.getData()
    assert model_x is not None and model_x.size > 0
    cell = next(c for c in window.curves if c.label == "damper_r1 model")
    _, force = cell.item.getData()
    assert force is not None and np.nanmax(force) - np.nanmin(force) > 10.0  # N, the model's
    orbit, _ = window.orbit_measured.item.getData()
    assert orbit is not None and orbit.size == 64
    assert window.table.table.rowCount() >= 5
    assert window.table.table.item(0, 0).text() != "–"
    assert "lost 0" in window.status.text()
    assert "speed from" in window.status.text()
    energy, _ = window.energy_measured.item.getData()
    assert energy is not None and energy.size == len(window.session.revolutions())
    # the energy per revolution on the traces' time base: seconds before now, the run's start
    # in view, its newest revolution within the last second, moved as the setpoint line is
    assert window.energy_plot.getAxis("bottom").labelText == "time before now (s)"
    ends, _ = window.energy_model.item.getData()
    shift = window.energy_measured.item.pos().x()
    assert shift == window.energy_model.item.pos().x() == window.setpoint_curve.item.pos().x()
    assert shift == -window.session.snapshot().time_s
    assert -1.0 < float(ends.max()) + shift <= 0.0
    left, right = window.energy_plot.vb.viewRange()[0]
    assert left <= float(ends.min()) + shift and right >= 0.0


def test_a_real_card_run_is_not_called_simulated(qtbot: QtBot) -> None:
    window = _window(qtbot, LiveRequest(device="Dev1"), start=False)
    assert "SIMULATED" not in window.windowTitle()
    assert "SIMULATED" not in window.banner.text()
    assert all("SIMULATED" not in p.titleLabel.text for p in window.time_plots)


def test_a_run_that_cannot_start_says_why_in_the_window(qtbot: QtBot) -> None:
    window = _window(qtbot, LiveRequest(device="Dev9", rpm=100.0))
    qtbot.waitUntil(lambda: "cannot start" in window.message.text(), timeout=30_000)
    assert window.session is None
    assert window.start_button.isEnabled()


def test_a_tripped_interlock_is_impossible_to_miss_and_can_be_reset(
    qtbot: QtBot, tmp_path: Path, calibration_dir: str
) -> None:
    rig = tripping_rig_file(tmp_path)
    window = _window(
        qtbot,
        LiveRequest(config_path=str(rig), rpm=600.0, seconds=12.0, calibration_dir=calibration_dir),
    )
    _until_started(qtbot, window)
    session = window.session
    assert session is not None
    qtbot.waitUntil(lambda: session.snapshot().interlock_tripped, timeout=30_000)
    qtbot.waitUntil(lambda: "INTERLOCK TRIPPED" in window.banner.text(), timeout=5_000)
    assert "#B00020" in window.banner.styleSheet()
    assert window.alarm_list.count() >= 1
    assert window.reset_button.isEnabled()
    first = window.alarm_list.item(0)
    assert first.font().bold()
    qtbot.mouseClick(window.ack_button, Qt.MouseButton.LeftButton)
    assert not window.alarm_list.item(0).font().bold()
    tripped_by = session.snapshot().interlock_reason
    qtbot.mouseClick(window.reset_button, Qt.MouseButton.LeftButton)

    def reset() -> bool:  # cleared, or tripped anew by the alarm that is still critical
        snap = session.snapshot()
        return not snap.interlock_tripped or snap.interlock_reason != tripped_by

    qtbot.waitUntil(reset, timeout=10_000)
    qtbot.mouseClick(window.stop_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: session.wait(0), timeout=30_000)
    marks = [e.message for e in session.events if e.kind == "mark"]
    assert any("acknowledged" in m for m in marks)
    assert "operator reset the interlock" in marks


def test_the_operators_speed_and_drive_enable_reach_the_session(
    qtbot: QtBot, calibration_dir: str
) -> None:
    window = _window(qtbot, LiveRequest(rpm=600.0, seconds=4.0, calibration_dir=calibration_dir))
    _until_started(qtbot, window)
    session = window.session
    assert session is not None
    window.rpm.setValue(300.0)
    qtbot.mouseClick(window.set_speed_button, Qt.MouseButton.LeftButton)
    window.drive_enable.setChecked(True)
    window.drive_enable.click()  # as the operator's click: unchecks, the drive disabled
    qtbot.waitUntil(lambda: session.wait(0), timeout=30_000)
    operator = [e.message for e in session.events if e.kind == "operator"]
    assert "operator: speed set to 300 rpm" in operator
    assert "operator: drive disabled" in operator


def _freeze_during_run(qtbot: QtBot, tmp_path: Path, calibration_dir: str, busy: bool) -> None:
    """A window that does not return to its event loop for 5 s (a modal dialog: ``sleep``; a
    long redraw: a pure-Python loop that holds the GIL between switches) loses no sample."""
    out = tmp_path / "frozen.h5"
    seconds = 8.0
    window = _window(
        qtbot,
        LiveRequest(rpm=600.0, seconds=seconds, record=out, calibration_dir=calibration_dir),
    )
    _until_started(qtbot, window)
    session = window.session
    assert session is not None
    qtbot.waitUntil(lambda: session.snapshot().samples_acquired > 5_000, timeout=30_000)
    frozen_at = session.snapshot().samples_acquired
    end = time.monotonic() + 5.0
    if busy:
        count = 0
        while time.monotonic() < end:
            count += 1
    else:
        time.sleep(5.0)
    during = session.snapshot().samples_acquired - frozen_at
    assert during >= 4.0 * session.rate  # acquisition went on while the window was frozen
    qtbot.waitUntil(lambda: session.wait(0), timeout=60_000)
    result = session.result
    assert result is not None and result.ok, result
    assert result.samples_lost == 0
    with Recording.open(out) as rec:
        assert rec.n_samples == round(seconds * session.rate)
        assert rec.gaps == ()
        data = rec.read_indices(0, rec.n_samples)
        assert np.isfinite(data).all()


def test_a_window_frozen_for_5_s_costs_no_sample(
    qtbot: QtBot, tmp_path: Path, calibration_dir: str
) -> None:
    _freeze_during_run(qtbot, tmp_path, calibration_dir, busy=False)


def test_a_window_busy_for_5_s_costs_no_sample(
    qtbot: QtBot, tmp_path: Path, calibration_dir: str
) -> None:
    _freeze_during_run(qtbot, tmp_path, calibration_dir, busy=True)


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason=POSIX_ONLY)
def test_a_run_process_that_dies_is_said_in_the_window(qtbot: QtBot, calibration_dir: str) -> None:
    window = _window(qtbot, LiveRequest(rpm=300.0, fast=True, calibration_dir=calibration_dir))
    _until_started(qtbot, window)
    session = window.session
    assert session is not None
    qtbot.waitUntil(lambda: session.snapshot().samples_acquired > 0, timeout=30_000)
    os.kill(session.pid or 0, signal.SIGKILL)
    qtbot.waitUntil(lambda: "RUN FAILED" in window.banner.text(), timeout=30_000)
    assert "the run's process was killed (SIGKILL)" in window.banner.text()
    assert "run failed" in window.windowTitle()
    assert window.start_button.isEnabled() and not window.stop_button.isEnabled()


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason=POSIX_ONLY)
def test_closing_the_window_mid_run_ends_the_run_its_process_and_its_ring(
    qtbot: QtBot, calibration_dir: str
) -> None:
    window = _window(qtbot, LiveRequest(rpm=300.0, fast=True, calibration_dir=calibration_dir))
    _until_started(qtbot, window)
    session = window.session
    assert session is not None
    qtbot.waitUntil(lambda: session.snapshot().samples_acquired > 0, timeout=30_000)
    maps = Path(f"/proc/{session.pid}/maps").read_text()
    assert "Qt6" not in maps and "PySide6" not in maps  # the run's process never loads Qt
    segment = Path("/dev/shm") / session.display.name
    assert segment.exists()
    window.tare()  # the tare runs in this process, and never beside a run
    assert "tare refused: a run is going" in window.message.text()
    window.close()
    assert session.wait(0) and not session.process_alive
    assert session.result is not None and session.result.ok, session.result
    assert session.result.stopped == "stopped by the operator (window closed)"
    assert not segment.exists()


def test_the_tare_button_records_new_zeros(qtbot: QtBot, calibration_dir: str) -> None:
    window = _window(qtbot, LiveRequest(calibration_dir=calibration_dir), start=False)
    qtbot.mouseClick(window.tare_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: "tared 5 load cells" in window.message.text(), timeout=30_000)
    assert (Path(calibration_dir) / "history.jsonl").exists()
    assert window.message.styleSheet() == f"color: {NORMAL_COLOUR}"
    # a refusal after it is in the alarm red again (it stayed the tare's green)
    window.profiled.setChecked(True)
    window.profile_file.setText("no-such-profile.csv")
    qtbot.mouseClick(window.start_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: "no such profile file" in window.message.text(), timeout=30_000)
    assert window.message.styleSheet() == f"color: {TRIPPED_COLOUR}"


def test_gui_screenshot_quits_with_exit_0(
    qtbot: QtBot, tmp_path: Path, calibration_dir: str, capsys: pytest.CaptureFixture[str]
) -> None:
    shot = tmp_path / "live.png"
    code = main(
        [
            "gui",
            "--rpm",
            "600",
            "--seconds",
            "4",
            "--calibration-dir",
            calibration_dir,
            "--screenshot",
            str(shot),
            "--quit-after",
            "2",
        ]
    )
    for widget in QApplication.topLevelWidgets():  # the command's window, closed by now
        if isinstance(widget, LiveWindow):
            deleted_at_the_end(widget)
    assert code == 0
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert str(shot) in capsys.readouterr().out


def test_gui_refuses_a_screenshot_without_a_time(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["gui", "--screenshot", "x.png"]) == 2
    assert "--quit-after" in capsys.readouterr().err


def test_gui_refuses_a_replay_of_a_missing_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["gui", "--replay", str(tmp_path / "none.h5")]) == 2
    err = capsys.readouterr().err
    assert "no such file" in err and err.count("\n") == 1


def test_the_run_started_from_the_controls_keeps_the_requests_rate_and_seed(
    qtbot: QtBot, calibration_dir: str
) -> None:
    request = LiveRequest(rpm=450.0, rate=20_000.0, seed=7, calibration_dir=calibration_dir)
    window = _window(qtbot, request, start=False)
    started = window.request_from_controls()
    assert (started.rate, started.seed, started.rpm) == (20_000.0, 7, 450.0)
    assert started.calibration_dir == calibration_dir


def test_the_command_lines_speed_and_length_are_started_as_given(
    qtbot: QtBot, calibration_dir: str
) -> None:
    """The run starts from the controls, whose boxes rounded them: --seconds 0.04 became "until
    stopped" (a run that never ended) and --rpm 450.6 became 451 rpm."""
    request = LiveRequest(rpm=450.6, seconds=0.04, calibration_dir=calibration_dir)
    started = _window(qtbot, request, start=False).request_from_controls()
    assert (started.rpm, started.seconds) == (450.6, 0.04)
    request = LiveRequest(rpm=600.0, seconds=12.34, calibration_dir=calibration_dir)
    window = _window(qtbot, request, start=False)
    assert (window.request_from_controls().rpm, window.request_from_controls().seconds) == (
        600.0,
        12.34,
    )
    assert window.rpm.text() == "600 rpm" and window.length.text() == "12.34 s"
    long_run = LiveRequest(rpm=600.0, seconds=2e6, calibration_dir=calibration_dir)
    assert _window(qtbot, long_run, start=False).request_from_controls().seconds == 2e6


def test_a_console_event_ends_the_live_run_as_stop_does_and_the_window_exits_1(
    qtbot: QtBot, calibration_dir: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Ctrl-Break's routine called directly (off Windows there is no console event); SIGTERM
    # and SIGHUP record the same request through the same handlers
    # (tests/rig/system/test_stop_signals).
    import gui.app
    from rig.system import stop_signals
    from rig.system.stop_signals import CONSOLE_EVENTS, CTRL_BREAK_EVENT, termination_signals

    out = tmp_path / "gui.h5"
    request = LiveRequest(rpm=300.0, seconds=60.0, record=out, calibration_dir=calibration_dir)
    made: list[LiveWindow] = []

    def make() -> LiveWindow:
        made.append(deleted_at_the_end(LiveWindow(request, start=True)))
        return made[0]

    saved = {sig: signal.getsignal(sig) for sig in (*termination_signals(), signal.SIGINT)}
    try:
        with stop_signals.installed() as stops:

            def break_once_recording() -> None:
                session = made[0].session if made else None
                if session is not None and session.snapshot().recorder_flushed_samples > 0:
                    assert stops.on_console_event(CTRL_BREAK_EVENT)
                else:
                    QTimer.singleShot(20, break_once_recording)

            QTimer.singleShot(0, break_once_recording)
            code = gui.app._show(gui.app.application(), make, None, None)
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)
    reason = f"stopped by {CONSOLE_EVENTS[CTRL_BREAK_EVENT]}"
    assert code == 1
    assert f"hwm gui: {reason}" in capsys.readouterr().err
    session = made[0].session
    assert session is not None and session.wait(0) and not session.process_alive
    result = session.result
    assert result is not None and result.ok and result.stopped == reason, result
    with Recording.open(out) as rec:
        assert rec.complete and rec.events[-1].message == f"run {reason}"
