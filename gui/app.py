"""`hwm gui`: the Qt application around the live or the replay window.

Loaded by ``rig/commands/gui.py`` only when `hwm gui` runs, so that no other command pays for
Qt. ``--screenshot FILE --quit-after S`` grabs the window after S seconds, saves it and quits
with exit code 0 (offscreen too: ``QT_QPA_PLATFORM=offscreen``).
"""

from __future__ import annotations

import sys
from pathlib import Path

from PySide6.QtCore import QEventLoop, QTimer
from PySide6.QtWidgets import QApplication, QMainWindow

from rig.live_run import LiveRequest

EXIT_SCREENSHOT_FAILED = 1


def application() -> QApplication:
    app = QApplication.instance()
    if isinstance(app, QApplication):
        return app
    import pyqtgraph as pg

    pg.setConfigOptions(antialias=False, background="w", foreground="k")
    return QApplication(sys.argv[:1])


def make_window(
    request: LiveRequest,
    *,
    replay: str | None = None,
    start: bool = False,
    channel_map: dict[str, str] | None = None,
) -> QMainWindow:
    if replay is not None:
        from gui.replay_window import ReplayWindow

        return ReplayWindow(replay, config_path=request.config_path, channel_map=channel_map)
    from gui.live_window import LiveWindow

    return LiveWindow(request, start=start)


def run(
    request: LiveRequest,
    *,
    replay: str | None = None,
    start: bool = False,
    screenshot: Path | None = None,
    quit_after_s: float | None = None,
    channel_map: dict[str, str] | None = None,
) -> int:
    app = application()
    window = make_window(request, replay=replay, start=start, channel_map=channel_map)
    window.show()
    outcome = {"code": 0}
    # A loop of our own rather than app.exec()/app.quit(): quitting the application leaves a
    # host that owns it (a test's QApplication) unable to deliver queued signals afterwards.
    loop = QEventLoop()
    app.lastWindowClosed.connect(loop.quit)

    def finish() -> None:
        if screenshot is not None:
            image = window.grab()
            if not image.save(str(screenshot)):
                print(f"hwm gui: error: cannot write the screenshot {screenshot}", file=sys.stderr)
                outcome["code"] = EXIT_SCREENSHOT_FAILED
            else:
                print(screenshot)
        window.close()
        loop.quit()

    if quit_after_s is not None:
        QTimer.singleShot(round(quit_after_s * 1000), finish)
    loop.exec()
    app.lastWindowClosed.disconnect(loop.quit)
    shutdown = getattr(window, "shutdown", None)
    if callable(shutdown):
        shutdown()
    return outcome["code"]
