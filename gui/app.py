"""`hwm gui`: the Qt application around the live or the replay window.

Loaded by ``rig/cli/commands/gui.py`` only when `hwm gui` runs, so that no other command pays for
Qt. ``--screenshot FILE --quit-after S`` grabs the window after S seconds, saves it and quits
with exit code 0 (offscreen too: ``QT_QPA_PLATFORM=offscreen``); ``--screenshot FILE`` alone
grabs it when its first full frame is drawn (the live window: every plot drawn over the whole
time window, a revolution compared, or the run ended; the replay window: the first window at
full resolution) and quits. Qt's notices that say nothing to an operator (the offscreen
platform's "does not support propagateSizeHints()") are not printed. A replay of a named file
that cannot be read exits 2 with its reason on stderr, as any command does (the window says it
too).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from PySide6.QtCore import (
    QEventLoop,
    QMessageLogContext,
    QTimer,
    QtMsgType,
    qInstallMessageHandler,
)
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
FULL_FRAME_WAIT_S = 120.0  # --screenshot alone: taken by then whatever the window drew
# Qt's words that tell an operator nothing: not printed
QUIET_MESSAGES = ("This plugin does not support propagateSizeHints()",)


class QtMessages:
    """Qt's messages while a window is up, but for ``QUIET_MESSAGES``: the others go on to the
    handler there was before (pytest-qt's in the tests) or, with none, to stderr as Qt writes
    them."""

    def __init__(self) -> None:
        self._previous: object = None
        self.held: list[str] = []  # the messages kept quiet

    def install(self) -> None:
        self._previous = qInstallMessageHandler(self._handle)

    def remove(self) -> None:
        qInstallMessageHandler(self._previous)  # type: ignore[arg-type]

    def _handle(self, kind: QtMsgType, context: QMessageLogContext, message: str) -> None:
        if any(quiet in message for quiet in QUIET_MESSAGES):
            self.held.append(message)
            return
        previous = self._previous
        if callable(previous):
            previous(kind, context, message)
        else:
            print(message, file=sys.stderr)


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
    view: str = "traces",
) -> int:
    """The live window, opened on ``view`` (``gui.live_window.VIEWS``); ``start``: the run
    starts at once."""

    def make() -> QMainWindow:
        from gui.live_window import LiveWindow

        return LiveWindow(request, start=start, view=view)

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


def run_campaign(
    campaign: Any, *, screenshot: Path | None = None, quit_after_s: float | None = None
) -> int:
    """The campaign view over an open ``rig.campaign.runner.Campaign`` (closed with it)."""

    def make() -> QMainWindow:
        from gui.campaign_view import CampaignWindow

        return CampaignWindow(campaign)

    return _run(make, screenshot, quit_after_s)


def save_screenshot(window: QMainWindow, path: Path) -> None:
    """The window as a PNG at ``path``, whatever its name ends in, written through the shared
    output opener: whole or not at all, never onto a recording. Raises OutputFileError."""
    image = window.grab()
    with output_path(path, force=True, option="--screenshot", force_option=None) as part:
        # The format named: the temporary file's ".part" would not tell Qt which to write.
        if not image.save(str(part), "PNG"):
            raise OutputFileError(f"--screenshot {path}: cannot write the PNG")


def _full_frame_shown(window: QMainWindow) -> bool:
    """Whether the window has drawn its first full frame already."""
    return (
        getattr(window, "full_frame_s", None) is not None
        or getattr(window, "first_window_s", None) is not None
    )


def _run(
    make: Callable[[], QMainWindow | None], screenshot: Path | None, quit_after_s: float | None
) -> int:
    app = application()
    # Garbage cycles collected on this thread only while the window is up (gui/gui_thread_gc.py).
    collector = GuiThreadCollector()
    collector.hold()
    messages = QtMessages()
    messages.install()
    try:
        return _show(app, make, screenshot, quit_after_s)
    finally:
        messages.remove()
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
    elif screenshot is not None:
        # the picture of the first full frame (the window's own signal), or of what there is
        # after FULL_FRAME_WAIT_S
        taken = {"done": False}

        def take() -> None:
            if not taken["done"]:
                taken["done"] = True
                QTimer.singleShot(0, finish)

        def late() -> None:
            if not taken["done"]:
                print(
                    f"hwm gui: no full frame in {FULL_FRAME_WAIT_S:g} s: the picture is of "
                    "what the window shows",
                    file=sys.stderr,
                )
                take()

        if _full_frame_shown(window):
            take()
        else:
            signal = getattr(window, "full_frame_drawn", None) or getattr(
                window, "first_window_shown", None
            )
            if signal is not None:
                signal.connect(take)
            QTimer.singleShot(round(FULL_FRAME_WAIT_S * 1000), late)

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
