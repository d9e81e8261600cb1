"""The window's tests: offscreen, and a Qt warning fails the test (pytest-qt's log check).

The offscreen platform itself says once that it "does not support propagateSizeHints()" when a
window is shown: a property of the platform, not of the window, so that one line is ignored.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TypeVar

import pytest

from gui.gui_thread_gc import GuiThreadCollector

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

W = TypeVar("W")

RIG_FILE = Path(__file__).resolve().parents[2] / "rig" / "data" / "default_rig.toml"


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if "tests/gui" in str(item.fspath).replace(os.sep, "/"):
            item.add_marker(pytest.mark.qt_log_level_fail("WARNING"))
            item.add_marker(pytest.mark.qt_log_ignore("does not support propagateSizeHints"))


@pytest.fixture(autouse=True)
def gui_thread_collection(request: pytest.FixtureRequest, qapp: object) -> Iterator[None]:
    """As in `hwm gui` (gui/app.py): garbage cycles collected on the GUI thread only, so a test's
    background thread (a reader, an export) never deletes an earlier test's Qt objects; its own
    windows are collected here, on this thread, once it has ended."""
    if request.node.get_closest_marker("collector_state") is not None:
        yield
        return
    collector = GuiThreadCollector()
    collector.hold()
    yield
    collector.release()


_WINDOWS: list[Any] = []


def deleted_at_the_end(window: W) -> W:
    """``window`` closed and deleted (Qt's object, at once) when the test ends."""
    _WINDOWS.append(window)
    return window


@pytest.fixture(autouse=True)
def _windows_deleted_on_this_thread() -> Iterator[None]:
    """The windows a test made are closed and deleted at its end, here on the GUI thread. A
    window's wrapper sits in reference cycles (its slots): left to Python's cyclic collector,
    it would be freed wherever that next runs, perhaps on a later test's worker thread (a
    reader's, an export's), where deleting a Qt widget starts timers from the wrong thread or
    crashes."""
    yield
    import shiboken6

    while _WINDOWS:
        window = _WINDOWS.pop()
        if shiboken6.isValid(window):
            window.close()
            shiboken6.delete(window)


@pytest.fixture
def calibration_dir(tmp_path: Path) -> Iterator[str]:
    """A calibration history of the test's own: a tare never touches the user's."""
    directory = tmp_path / "calibration"
    directory.mkdir()
    yield str(directory)


def tripping_rig_file(folder: Path) -> Path:
    """The bundled rig with the 'tub x' alarm's critical level at 2 mm: a 600 rpm run trips."""
    text = RIG_FILE.read_text(encoding="utf-8")
    text = text.replace("warning = 15.0 ", "warning = 1.0 ", 1).replace(
        "critical = 22.0", "critical = 2.0", 1
    )
    path = folder / "tripping.toml"
    path.write_text(text, encoding="utf-8")
    return path
