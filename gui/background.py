"""Work the GUI thread must not wait for (opening a card, reading a file, a tare), done on a
plain thread whose result comes back to the GUI thread by a queued signal.

A plain ``threading.Thread`` rather than a QThreadPool: the test suite fails any test that
leaves a thread running, which a pool's idle threads would do, and ``join`` on close is exact.
"""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable
from typing import Any

from PySide6.QtCore import QObject, Signal


class BackgroundCall(QObject):
    """Runs ``work()`` on its own thread; ``done(result)`` or ``failed(message)`` arrive on the
    thread this object lives in (the GUI thread), never both, exactly once."""

    done = Signal(object)
    failed = Signal(str)

    def __init__(self, name: str, work: Callable[[], Any], parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._work = work
        self._thread = threading.Thread(target=self._run, name=f"hwm-gui-{name}", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def join(self, timeout_s: float) -> bool:
        """True once the work has ended (its signal may still be queued)."""
        if self._thread.ident is None:
            return True
        self._thread.join(timeout_s)
        return not self._thread.is_alive()

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def _run(self) -> None:
        try:
            result = self._work()
        except Exception as error:  # reported to the operator, never a crash of the window
            message = str(error) or type(error).__name__
            if not isinstance(error, ValueError):
                where = traceback.extract_tb(error.__traceback__)[-1]
                message = f"{type(error).__name__}: {message} (at {where.name}:{where.lineno})"
            self.failed.emit(message)
            return
        self.done.emit(result)
