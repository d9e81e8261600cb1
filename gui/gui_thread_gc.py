"""Python's cyclic garbage collector run on the GUI thread only, while a window is up.

The collector runs in whichever thread happens to allocate past its threshold. In the window's
process that may be a background thread (the replay's reader, a CSV export formatting millions
of numbers, the live run's pipe reader); if the cycles it collects hold Qt objects (a closed
dialog, a replaced plot's items, the wrappers of an earlier window), Qt deletes them off the
thread that owns them, and the process dies in C++ with no Python traceback. So while a window
is up, automatic collection is off and a timer on the GUI thread collects instead, a generation
at a time as the collector's own thresholds ask (pyqtgraph's documentation gives the same advice
for the same reason). Reference counting still frees everything that is not in a cycle at once.
"""

from __future__ import annotations

import gc

from PySide6.QtCore import QObject, QTimer

# Often enough that cycles do not pile up (a frame's worth of garbage is small), rarely enough
# that a check costs nothing: a young collection takes well under a millisecond.
COLLECT_INTERVAL_MS = 250


class GuiThreadCollector(QObject):
    """Holds automatic collection off from ``hold()`` to ``release()`` and collects on the GUI
    thread's timer meanwhile; nested holders (two windows) share the state: the last release
    collects once, on this thread, and gives automatic collection back as it was."""

    _holders = 0
    _was_enabled = True

    def __init__(self, parent: QObject | None = None, interval_ms: int = COLLECT_INTERVAL_MS):
        super().__init__(parent)
        self._timer = QTimer(self)
        self._timer.setInterval(interval_ms)
        self._timer.timeout.connect(self.collect_due)
        self._holding = False

    @property
    def holding(self) -> bool:
        return self._holding

    def hold(self) -> None:
        if self._holding:
            return
        cls = type(self)
        if cls._holders == 0:
            cls._was_enabled = gc.isenabled()
            gc.disable()
        cls._holders += 1
        self._holding = True
        self._timer.start()

    def release(self) -> None:
        if not self._holding:
            return
        self._holding = False
        self._timer.stop()
        cls = type(self)
        cls._holders -= 1
        if cls._holders == 0:
            gc.collect()
            if cls._was_enabled:
                gc.enable()

    def collect_due(self) -> int:
        """Collect the oldest generation whose count is past its threshold, as the automatic
        collector would have; the number of objects found unreachable."""
        counts, thresholds = gc.get_count(), gc.get_threshold()
        for generation in (2, 1, 0):
            if thresholds[generation] and counts[generation] > thresholds[generation]:
                return gc.collect(generation)
        return 0
