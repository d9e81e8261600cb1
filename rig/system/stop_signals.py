"""The signals and console events that end a run like Stop, on every platform.

A process that drives the rig must never just vanish: the card keeps its last outputs when the
program dies (docs/hardware.md), so SIGTERM and SIGHUP (POSIX), SIGBREAK and the console's
close, logoff and shutdown events (Windows, ``SetConsoleCtrlHandler``) each end the run as the
Stop button does: outputs safe first, then the recording closed and complete, the reason in its
events, exit 1. Ctrl-C stays Python's ``KeyboardInterrupt`` (exit 130).

``StopSignals.installed()`` installs the handlers for the length of a command and puts the old
ones back. A POSIX signal raises ``StopRequested`` in the main thread (as SIGINT raises
``KeyboardInterrupt``), so whatever the main thread waits on is left at once. A console event
arrives on a thread of its own: it only records the request (the run's watcher polls
``requested``) and then holds that thread until the command has ended, since Windows ends the
process as soon as the handler returns (and at the latest ``CONSOLE_GRACE_S`` after a close).

Once one signal or Ctrl-C has raised, and while a run is stopping (``stopping()``), a further
signal or Ctrl-C raises nothing: it only asks to hurry (``hurried``). Two signals close together
(``timeout -s INT`` sends one to the process and one to its group) would otherwise raise the
second in the command's own handling of the first, before the run was told to stop. An
exception landing in the middle of the stop is what left a recording open before: the main
thread gave up on the recorder and exited while the writer still held h5py's lock.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from types import FrameType
from typing import Any

# The termination signals there are on this platform, and what each one means to an operator.
SIGNAL_MEANINGS: dict[str, str] = {
    "SIGTERM": "a termination signal",
    "SIGHUP": "its terminal closed",
    "SIGBREAK": "Ctrl-Break",
}

# SetConsoleCtrlHandler's event codes (wincon.h). CTRL_C_EVENT (0) is left to Python: it is
# SIGINT, a KeyboardInterrupt.
CTRL_C_EVENT = 0
CTRL_BREAK_EVENT = 1
CTRL_CLOSE_EVENT = 2
CTRL_LOGOFF_EVENT = 5
CTRL_SHUTDOWN_EVENT = 6
CONSOLE_EVENTS: dict[int, str] = {
    CTRL_BREAK_EVENT: "Ctrl-Break (CTRL_BREAK_EVENT)",
    CTRL_CLOSE_EVENT: "the console window closing (CTRL_CLOSE_EVENT)",
    CTRL_LOGOFF_EVENT: "the user logging off (CTRL_LOGOFF_EVENT)",
    CTRL_SHUTDOWN_EVENT: "Windows shutting down (CTRL_SHUTDOWN_EVENT)",
}
# Windows ends a console process 5 s after a close event reached its handler (and after a
# logoff or shutdown event once the system's own timeout runs out): the handler holds on for
# the run's end a little less than that.
CONSOLE_GRACE_S = 4.5


class StopRequested(BaseException):
    """A termination signal or console event: the run ends as by Stop, the command exits 1.

    A BaseException like KeyboardInterrupt, so no ``except Exception`` swallows it."""

    exit_code = 1

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def signal_reason(name: str) -> str:
    """``stopped by SIGTERM (a termination signal)``: the run's end event."""
    return f"stopped by {name} ({SIGNAL_MEANINGS.get(name, 'a signal')})"


def termination_signals() -> tuple[signal.Signals, ...]:
    """SIGTERM everywhere; SIGHUP where there is one (POSIX); SIGBREAK where there is (Windows)."""
    names = ("SIGTERM", "SIGHUP", "SIGBREAK")
    return tuple(getattr(signal, n) for n in names if hasattr(signal, n))


class StopSignals:
    """The requests to stop that arrived, and the handlers that record them."""

    def __init__(self) -> None:
        self._requested = threading.Event()
        self._ended = threading.Event()
        self._hurry = threading.Event()
        self._lock = threading.Lock()
        self._reason: str | None = None
        self._stopping = False
        self._signalled = False  # a real signal or console event reached this process
        self._raised = False  # a stop or an interrupt has been raised: the command is ending
        # Whether a signal raises StopRequested in the main thread; a Qt window's loop cannot
        # take an exception in a slot, so it polls ``requested`` instead (gui/app.py).
        self.raising = True
        self._console_routine: Any = None  # the ctypes callback, kept alive while installed

    # -- what the command reads ----------------------------------------------------------------

    @property
    def requested(self) -> str | None:
        """The reason of the first stop asked by a signal or console event, or None."""
        return self._reason if self._requested.is_set() else None

    @property
    def hurried(self) -> bool:
        """Whether a second signal or Ctrl-C came while the run was stopping."""
        return self._hurry.is_set()

    def wait_requested(self, timeout_s: float) -> bool:
        """Whether a stop was asked, waiting up to ``timeout_s`` for one."""
        return self._requested.wait(timeout_s)

    def raise_if_requested(self) -> None:
        """For a watcher's poll: a console event (recorded on its own thread) ends the wait."""
        reason = self.requested
        if reason is not None and not self._stopping and not self._raised:
            self._raised = True
            raise StopRequested(reason)

    def ended(self) -> None:
        """The command has ended (its run closed): a console handler waiting for it returns."""
        self._ended.set()

    @contextlib.contextmanager
    def stopping(self) -> Iterator[None]:
        """While a run stops: signals and Ctrl-C only ask to hurry, nothing is raised."""
        previous_int = _set_handler(signal.SIGINT, self._on_hurry)
        self._stopping = True
        try:
            yield
        finally:
            self._stopping = False
            if previous_int is not None:
                _set_handler(signal.SIGINT, previous_int)

    # -- the handlers (called by the platform; callable directly for tests) -------------------

    def request(self, reason: str) -> bool:
        """Record a request to stop; True for the first one."""
        with self._lock:
            first = not self._requested.is_set()
            if first:
                self._reason = reason
                self._requested.set()
        if not first or self._stopping:
            self._hurry.set()
        return first

    def on_signal(self, signum: int, _frame: FrameType | None) -> None:
        """SIGTERM, SIGHUP, SIGBREAK: the run stops as by Stop (``StopRequested`` in the main
        thread), or hurries when it is already stopping."""
        self._signalled = True
        name = signal.Signals(signum).name
        self.request(signal_reason(name))
        if self.raising and not self._stopping and not self._raised:
            self._raised = True
            raise StopRequested(signal_reason(name))

    def on_interrupt(self, signum: int, frame: FrameType | None) -> None:
        """SIGINT (Ctrl-C): Python's own KeyboardInterrupt, noted as a signal received; once
        one stop has been raised, only a hurry."""
        self._signalled = True
        if self._raised:
            self._hurry.set()
            return
        self._raised = True
        signal.default_int_handler(signum, frame)

    def on_console_event(self, event: int) -> bool:
        """``SetConsoleCtrlHandler``'s routine, on a thread Windows makes for it. Ctrl-C is not
        handled here (False: Python's own handler makes it a KeyboardInterrupt); the other
        events ask the run to stop, and close, logoff and shutdown hold on until the command
        has ended (Windows ends the process when this returns)."""
        reason = CONSOLE_EVENTS.get(event)
        if reason is None:
            return False
        self._signalled = True
        self.request(f"stopped by {reason}")
        if event != CTRL_BREAK_EVENT:
            self._ended.wait(CONSOLE_GRACE_S)
        return True

    def _on_hurry(self, signum: int, _frame: FrameType | None) -> None:
        self._signalled = True
        self._hurry.set()

    # -- installation ---------------------------------------------------------------------------

    @contextlib.contextmanager
    def installed(self, *, raising: bool = True) -> Iterator[StopSignals]:
        """The handlers in force for the block (main thread only; elsewhere nothing is
        installed). ``raising=False``: a signal only records the request (a process whose main
        thread polls, like the live run's; ``raising`` may also be changed later)."""
        self.raising = raising
        previous: dict[signal.Signals, Any] = {}
        if threading.current_thread() is threading.main_thread():
            for sig in termination_signals():
                old = _set_handler(sig, self.on_signal)
                if old is not None:
                    previous[sig] = old
            if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
                previous[signal.SIGINT] = _set_handler(signal.SIGINT, self.on_interrupt)
            self._install_console_handler()
        try:
            yield self
        finally:
            self.ended()
            # A process a signal is ending ignores further ones until it has exited: a second
            # Ctrl-C as it leaves (the run closed, its result printed) would otherwise kill it
            # while the interpreter finalises (which puts Python-level handlers back to the
            # default first), not let it end with its exit code.
            for sig, old in previous.items():
                _set_handler(sig, signal.SIG_IGN if self._signalled else old)
            self._remove_console_handler()

    if sys.platform == "win32":

        def _install_console_handler(self) -> None:
            import ctypes
            from ctypes import wintypes

            routine_type = ctypes.WINFUNCTYPE(wintypes.BOOL, wintypes.DWORD)
            routine = routine_type(lambda event: bool(self.on_console_event(int(event))))
            if ctypes.windll.kernel32.SetConsoleCtrlHandler(routine, True):
                self._console_routine = routine

        def _remove_console_handler(self) -> None:
            import ctypes

            if self._console_routine is not None:
                ctypes.windll.kernel32.SetConsoleCtrlHandler(self._console_routine, False)
                self._console_routine = None

    else:

        def _install_console_handler(self) -> None:
            """No console events off Windows: SIGHUP and SIGTERM are their counterparts."""

        def _remove_console_handler(self) -> None:
            pass


def _set_handler(sig: signal.Signals, handler: Any) -> Any:
    """Install ``handler`` for ``sig``; the previous handler, or None where this thread cannot
    (only the main thread sets signal handlers)."""
    try:
        return signal.signal(sig, handler)
    except ValueError:
        return None


_active: StopSignals | None = None


@contextlib.contextmanager
def installed(*, raising: bool = True) -> Iterator[StopSignals]:
    """A fresh ``StopSignals`` installed for the block and made the ``active()`` one."""
    global _active
    stops = StopSignals()
    outer = _active
    _active = stops
    try:
        with stops.installed(raising=raising):
            yield stops
    finally:
        _active = outer


def active() -> StopSignals:
    """The installed handlers' requests; outside ``installed()`` a fresh one nothing reaches."""
    return _active if _active is not None else StopSignals()
