"""`hwm gui`: the Qt application around the live or the replay window.

Loaded by ``rig/cli/commands/gui.py`` only when `hwm gui` runs, so that no other command pays for
Qt. ``--screenshot FILE --quit-after S`` grabs the window after S seconds, saves it and quits
with exit code 0 (offscreen too: ``QT_QPA_PLATFORM=offscreen``); a replay of a named file that
cannot be read exits 2 with its reason on stderr, as any command does (the window says it too).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from PySide6.QtCore import QEventLoop, QTimer
from PySide6.QtWidgets import QApplication, QMainWindow

from gui.gui_thread_gc import GuiThreadCollector
from rig.output_files import OutputFileError, output_path
from rig.system import stop_signals

if TYPE_CHECKING:  # the live run (the rig file, the session) is loaded for the live window only
    from rig.session.live_run import LiveRequest

EXIT_SCREENSHOT_FAILED = 1
EXIT_BAD_FILE = 2
EXIT_STOPPED_BY_SIGNAL = 1
STOP_POLL_MS = 100  # how often the loop looks for a termination signal or console event


def application() -> QApplication:
    app = QApplication.instance()
    if isinstance(app, QApplication):
        return app
    return QApplication(sys.argv[:1])


def run_live(
    request: LiveRequest,
    *,
    start: bool = False,
    screenshot: Path | None = None,
    quit_after_s: float | None = None,
) -> int:
    """The live window; ``start``: the run starts at once."""

    def make() -> QMainWindow:
        from gui.live_window import LiveWindow

        return LiveWindow(request, start=start)

    return _run(make, screenshot, quit_after_s)


def run_replay(
    path: str,
    *,
    config_path: str | None = None,
    channel_map: dict[str, str] | None = None,
    salvage: bool = False,
    screenshot: Path | None = None,
    quit_after_s: float | None = None,
) -> int:
    """The replay window over ``path`` (HDF5 or TDMS): the file's overview first, painted by
    Qt alone while pyqtgraph and the replay window load (gui/replay_opening.py)."""

    named_file_failed: list[str] = []

    def make() -> QMainWindow | None:
        from gui.replay_opening import OpeningWindow

        first = OpeningWindow(path, channel_map, salvage)
        first.show()
        waiting = QEventLoop()
        first.ended.connect(waiting.quit)
        waiting.exec()
        if first.summary is None and first.failure is not None:
            named_file_failed.append(first.failure)
        if first.closed_early:
            return None
        from gui.replay_window import ReplayWindow

        window = ReplayWindow(
            config_path=config_path,
            channel_map=channel_map,
            salvage=salvage,
            opening=first.opening(),
        )
        window.setGeometry(first.geometry())
        # Closed once the replay window is shown in its place (the caller shows it next).
        QTimer.singleShot(0, first.close)
        QTimer.singleShot(0, first.deleteLater)
        return window

    code = _run(make, screenshot, quit_after_s)
    if named_file_failed:
        # The window says it (File → Open is there for another file), and so does the exit
        # code: a script that names a file it cannot read learns it, as from any command.
        print(f"hwm gui: error: {' '.join(named_file_failed[0].split())}", file=sys.stderr)
        return code or EXIT_BAD_FILE
    return code


def save_screenshot(window: QMainWindow, path: Path) -> None:
    """The window as a PNG at ``path``, whatever its name ends in, written through the shared
    output opener: whole or not at all, never onto a recording. Raises OutputFileError."""
    image = window.grab()
    with output_path(path, force=True, option="--screenshot", force_option=None) as part:
        # The format named: the temporary file's ".part" would not tell Qt which to write.
        if not image.save(str(part), "PNG"):
            raise OutputFileError(f"--screenshot {path}: cannot write the PNG")


def _run(
    make: Callable[[], QMainWindow | None], screenshot: Path | None, quit_after_s: float | None
) -> int:
    app = application()
    # Garbage cycles collected on this thread only while the window is up (gui/gui_thread_gc.py).
    collector = GuiThreadCollector()
    collector.hold()
    try:
        return _show(app, make, screenshot, quit_after_s)
    finally:
        collector.release()


def _show(
    app: QApplication,
    make: Callable[[], QMainWindow | None],
    screenshot: Path | None,
    quit_after_s: float | None,
) -> int:
    window = make()
    if window is None:  # closed before it was built
        return 0
    window.show()
    outcome = {"code": 0}
    # A loop of our own rather than app.exec()/app.quit(): quitting the application leaves a
    # host that owns it (a test's QApplication) unable to deliver queued signals afterwards.
    loop = QEventLoop()
    app.lastWindowClosed.connect(loop.quit)

    def finish() -> None:
        if screenshot is not None:
            try:
                save_screenshot(window, screenshot)
            except OutputFileError as error:
                print(f"hwm gui: error: {error}", file=sys.stderr)
                outcome["code"] = EXIT_SCREENSHOT_FAILED
            else:
                print(screenshot)
        window.close()
        loop.quit()

    if quit_after_s is not None:
        QTimer.singleShot(round(quit_after_s * 1000), finish)

    # SIGTERM, SIGHUP, Ctrl-Break, the console closing (rig/system/stop_signals.py): a Qt slot
    # cannot take an exception, so the handlers only record the request and this timer acts on
    # it: the run is stopped with that reason (its process drains, records and leaves the outputs
    # safe) and the window closes, waiting for the run's end as at its close button.
    stops = stop_signals.active()
    stops.raising = False

    def stop_if_asked() -> None:
        reason = stops.requested
        if reason is None:
            return
        watcher.stop()
        stop_for = getattr(window, "stop_for", None)
        if callable(stop_for):
            stop_for(reason)
        outcome["code"] = EXIT_STOPPED_BY_SIGNAL
        print(f"hwm gui: {reason}", file=sys.stderr)
        window.close()
        loop.quit()

    watcher = QTimer()
    watcher.timeout.connect(stop_if_asked)
    watcher.start(STOP_POLL_MS)
    try:
        loop.exec()
    finally:
        watcher.stop()
    app.lastWindowClosed.disconnect(loop.quit)
    shutdown = getattr(window, "shutdown", None)
    if callable(shutdown):
        shutdown()
    return outcome["code"]
