"""``LiveProcess``: the window's handle on a run going in a process of its own (``worker``).

It offers the window what it reads of a ``Session`` (the latest snapshot, the display ring's
tail, events, revolutions, the orbit, the result) and its control API (stop, speed, drive
enable, resume profile, interlock reset, marks), all Qt-free and none of them blocking for
long: one link thread here asks the run's process for what is new about 30 times a second and
keeps the answers; the display ring is read straight from shared memory by whoever calls
``display.read_since``. An operator command waits for the run's answer (within
``COMMAND_TIMEOUT_S``), so a refusal comes back as ``ControlRefused`` with the session's own
words.

Every way the run's process ends reaches ``result``: the run's own result (normal end, stop,
fault, the run after a trip); or, when the process is gone without one (killed, crashed, not
answering for ``SILENCE_S``), a failed result saying so, after an attempt to put a real card's
outputs in their safe state from here (the heartbeat relay, docs/hardware.md, cuts the drive
regardless). The ring's segment is unlinked on every path.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import math
import multiprocessing
import signal
import threading
import time
from collections.abc import Callable
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess

from rig.analysis.revolution import RevolutionFigures
from rig.analysis.revolution_log import RevolutionLog
from rig.live_process.protocol import Layout, Message, Update
from rig.live_process.shared_ring import SharedRing
from rig.live_process.worker import serve
from rig.session import ControlRefused, RunResult, SessionEvent, Snapshot
from rig.session.context import FloatArray
from rig.session.live_run import LiveRequest, LiveRunError, check_request

START_TIMEOUT_S = 120.0  # a fresh interpreter's imports and the card opened, on a slow machine
UPDATE_S = 0.03  # how often the link asks for what is new (the window redraws every 33 ms)
COMMAND_TIMEOUT_S = 2.0
SILENCE_S = 60.0  # no answer for this long: the run's process is taken as hung, and ended
JOIN_S = 10.0  # for the process to exit once it has handed over its result
STOP_TIMEOUT_S = 30.0  # close(): for the run to end after a stop


def exit_reason(exitcode: int | None) -> str:
    """How the run's process ended, in the words the window shows."""
    if exitcode is None:
        return "the run's process stopped answering and was ended"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"the run's process was killed ({name}) before the run ended"
    if exitcode == 0:
        return "the run's process ended without a result"
    return f"the run's process crashed (exit code {exitcode}) before the run ended"


def safe_outputs_from_here(request: LiveRequest, layout: Layout) -> str:
    """After the run's process died: open the card's outputs here and write the safe state (the
    simulated card went with its process). A note for the run's error."""
    if request.device == "sim":
        return ""
    from rig.session.device import open_device
    from rig.user_input import CommandError

    try:
        source, outputs = open_device(layout.config, request.device, None)
    except CommandError as error:
        return f"; the outputs could not be made safe from the window ({error.message})"
    try:
        outputs.safe_state()
    finally:
        with contextlib.suppress(Exception):
            source.stop()
        close = getattr(outputs, "close", None)
        if callable(close):
            with contextlib.suppress(Exception):
                close()
    return "; the window put the outputs in their safe state"


def _first_message(connection: Connection, process: BaseProcess, timeout_s: float) -> Message:
    """The run's process's first word: ``built``, ``refused`` or ``failed``."""
    ready = wait([connection, process.sentinel], timeout_s)
    if connection in ready:
        try:
            message: Message = connection.recv()
            return message
        except (EOFError, OSError):
            pass
    if ready:
        process.join(JOIN_S)
        raise LiveRunError(f"{exit_reason(process.exitcode)} (before the run started)")
    raise LiveRunError(f"the run's process did not start within {timeout_s:g} s")


def _end(process: BaseProcess, timeout_s: float = JOIN_S) -> None:
    """The process gone, within bounds: it exits by itself, else it is terminated, else killed."""
    process.join(timeout_s)
    if process.is_alive():
        process.terminate()
        process.join(timeout_s)
    if process.is_alive():
        process.kill()
        process.join(timeout_s)


class LiveProcess:
    """A run in its own process, as the window sees it. Made by ``LiveProcess.start``."""

    def __init__(
        self,
        request: LiveRequest,
        process: BaseProcess,
        connection: Connection,
        layout: Layout,
        ring: SharedRing,
        *,
        make_safe: Callable[[LiveRequest, Layout], str] = safe_outputs_from_here,
        silence_s: float = SILENCE_S,
    ) -> None:
        self.request = request
        self.layout = layout
        self.config = layout.config
        self.rate = layout.rate
        self.profile = layout.profile
        self.recording = layout.recording
        self.samples_expected = layout.samples_expected
        self.max_rpm = layout.max_rpm
        self.display = ring
        self.result: RunResult | None = None
        # The newest figure's latency only (the run's process keeps the whole history).
        self.figure_latencies_s: collections.deque[float] = collections.deque(maxlen=1)
        self._process = process
        self._connection = connection
        self._make_safe = make_safe
        self._silence_s = silence_s
        self._lock = threading.Lock()
        self._send_lock = threading.Lock()
        self._events: list[SessionEvent] = []
        self._revolutions = RevolutionLog(layout.forces)  # compact: a long run has many
        self._orbit: tuple[FloatArray, FloatArray] | None = None
        self._snapshot = _first_snapshot(layout)
        self._phase = "starting"
        self._answers: dict[int, list[object]] = {}
        self._numbers = 0
        self._ending_reason: str | None = None  # why close() ended the process itself
        self._done = threading.Event()
        self._link = threading.Thread(target=self._run_link, name="hwm-live-link", daemon=True)
        self._link.start()

    @classmethod
    def start(
        cls,
        request: LiveRequest,
        *,
        start_timeout_s: float = START_TIMEOUT_S,
        make_safe: Callable[[LiveRequest, Layout], str] = safe_outputs_from_here,
        silence_s: float = SILENCE_S,
    ) -> LiveProcess:
        """Check the request, start the run's process, and return once the run has started.
        Raises LiveRunError with the one line that says why it cannot start."""
        check_request(request)  # a bad rig file, an existing recording: no process for them
        context = multiprocessing.get_context("spawn")
        here, there = context.Pipe(duplex=True)
        process = context.Process(target=serve, args=(there, request), name="hwm-run", daemon=True)
        process.start()
        there.close()  # the run's process holds its own end; EOF here when it is gone
        try:
            message = _first_message(here, process, start_timeout_s)
            if message[0] != "built":
                raise LiveRunError(str(message[1]))
            layout: Layout = message[1]
            ring = SharedRing.create(layout.ring_names, layout.ring_capacity, layout.ring_rate)
        except BaseException:
            _end(process)
            here.close()
            raise
        try:
            here.send(("go", ring.name))
        except OSError:
            ring.unlink()
            _end(process)
            here.close()
            why = exit_reason(process.exitcode)
            raise LiveRunError(f"{why} (before the run started)") from None
        return cls(request, process, here, layout, ring, make_safe=make_safe, silence_s=silence_s)

    # -- what the window reads (any thread) -----------------------------------------------

    @property
    def pid(self) -> int | None:
        return self._process.pid

    @property
    def process_alive(self) -> bool:
        return self._process.is_alive()

    @property
    def phase(self) -> str:
        return "ended" if self._done.is_set() else self._phase

    def snapshot(self) -> Snapshot:
        return self._snapshot

    @property
    def events(self) -> tuple[SessionEvent, ...]:
        with self._lock:
            return tuple(self._events)

    def revolutions(self, since: int = 0) -> tuple[RevolutionFigures, ...]:
        with self._lock:
            log = self._revolutions
            return tuple(log[i] for i in range(since, len(log)))

    def orbit(self) -> tuple[FloatArray, FloatArray] | None:
        return self._orbit

    def wait(self, timeout_s: float | None = None) -> bool:
        """True once the run has ended and its process is gone (its recording closed)."""
        return self._done.wait(timeout_s)

    # -- the control API (any thread) -------------------------------------------------------

    def stop(self, reason: str = "stopped by the operator") -> None:
        if not self._done.is_set():
            self._send(("stop", reason))

    def command_speed(self, rpm: float) -> None:
        self._command("speed", float(rpm))

    def set_drive_enabled(self, enabled: bool) -> None:
        self._command("enable", bool(enabled))

    def resume_profile(self) -> None:
        self._command("resume", None)

    def reset_interlock(self) -> None:
        """Clear a trip (the outputs stay safe until commanded); the next snapshot says whether
        an alarm still critical tripped it again."""
        self._command("reset_interlock", None)

    def mark(self, message: str) -> None:
        """An operator's mark at the newest sample (recorded); never refused while running."""
        if not self._done.is_set():
            self._send(("command", 0, "mark", message))

    def close(self, timeout_s: float = STOP_TIMEOUT_S) -> None:
        """The run ended (stopped if it still goes, within ``timeout_s``; past that its process
        is ended), the link thread joined, the ring unlinked. Idempotent."""
        if not self._done.is_set():
            self.stop("stopped by the operator (window closed)")
            if not self._done.wait(timeout_s):
                self._ending_reason = (
                    f"the run did not end within {timeout_s:g} s of the window closing; its "
                    "process was ended"
                )
                self._process.kill()
        self._link.join(JOIN_S + timeout_s)
        self.display.unlink()
        self.display.close()

    # -- the link thread --------------------------------------------------------------------

    def _send(self, message: Message) -> bool:
        with self._send_lock:
            try:
                self._connection.send(message)
            except (OSError, ValueError):
                return False
        return True

    def _command(self, name: str, argument: object) -> None:
        if self._done.is_set():
            raise ControlRefused("the run has ended")
        answer = threading.Event()
        with self._lock:
            self._numbers += 1
            number = self._numbers
            self._answers[number] = [answer, None]
        try:
            if not self._send(("command", number, name, argument)):
                raise ControlRefused("the run has ended")
            if not answer.wait(COMMAND_TIMEOUT_S):
                raise ControlRefused(
                    f"the run's process did not answer within {COMMAND_TIMEOUT_S:g} s"
                )
            refusal = self._answers[number][1]
        finally:
            with self._lock:
                self._answers.pop(number, None)
        if refusal is not None:
            raise ControlRefused(str(refusal))

    def _answer(self, number: int, refusal: object) -> None:
        with self._lock:
            waiting = self._answers.get(number)
        if waiting is not None:
            waiting[1] = refusal
            event = waiting[0]
            assert isinstance(event, threading.Event)
            event.set()

    def _run_link(self) -> None:
        try:
            self._link_loop()
        except BaseException as error:  # whatever happens here, the run ends with a reason
            # Unwatched, the run must not go on: it is told through its pipe to stop as the
            # operator would (drained, recorded, outputs safe) and to end. terminate() only if
            # the pipe is gone: on Windows that is TerminateProcess, which skips all of it.
            if not self._send(("quit", "stopped because the window lost its link to the run")):
                self._process.terminate()
            self._end_process()
            self._gone(f"the window lost its link to the run's process ({error!r})")
        finally:
            if not self._done.is_set():
                self._gone(exit_reason(self._process.exitcode))

    def _link_loop(self) -> None:
        connection, sentinel = self._connection, self._process.sentinel
        asked_at = -math.inf
        answered_at = time.monotonic()
        waiting_for_update = False
        while not self._done.is_set():
            now = time.monotonic()
            if not waiting_for_update and now - asked_at >= UPDATE_S:
                with self._lock:
                    held = (len(self._events), len(self._revolutions))
                if self._send(("update", *held)):
                    waiting_for_update, asked_at = True, now
            ready = wait([connection, sentinel], UPDATE_S)
            if connection in ready:
                try:
                    message: Message = connection.recv()
                except (EOFError, OSError):
                    self._gone(exit_reason(self._end_process()))
                    return
                answered_at = time.monotonic()
                if message[0] == "update":
                    waiting_for_update = False
                    self._take(message[1])
                elif message[0] == "answer":
                    self._answer(int(message[1]), message[2])
            elif sentinel in ready and not connection.poll(0):
                self._gone(exit_reason(self._end_process()))
                return
            elif time.monotonic() - answered_at > self._silence_s:
                self._process.kill()
                self._end_process()
                self._gone(
                    f"the run's process stopped answering (nothing for {self._silence_s:g} s) "
                    "and was ended"
                )
                return

    def _end_process(self) -> int | None:
        _end(self._process)
        return self._process.exitcode

    def _take(self, update: Update) -> None:
        with self._lock:
            self._events.extend(update.events)
            self._revolutions.extend(update.revolutions)
            complete = len(self._events) == update.events_total
        self._orbit = update.orbit
        self._phase = update.phase
        if update.figure_latency_s is not None:
            self.figure_latencies_s.append(update.figure_latency_s)
        self._snapshot = update.snapshot
        if update.result is not None and complete:
            self._send(("bye",))
            self._end_process()
            self.result = dataclasses.replace(update.result, events=self.events)
            self._finish()

    def _gone(self, reason: str) -> None:
        """The run's process ended without handing over a result."""
        if self._done.is_set():
            return
        reason = self._ending_reason or reason
        try:
            note = self._make_safe(self.request, self.layout)
        except Exception as failure:
            note = f"; the outputs could not be made safe from the window ({failure!r})"
        error = reason + note
        last = self._snapshot
        self._snapshot = dataclasses.replace(last, state="failed", error=error, phase="ended")
        plan = self.recording
        self.result = RunResult(
            state="failed",
            error=error,
            samples_per_channel=last.samples_acquired,
            samples_expected=self.samples_expected,
            samples_lost=last.samples_lost,
            gaps=(),
            revolutions=len(self._revolutions),
            summary=None,
            events=self.events,
            recordings=(str(plan.path),) if plan is not None else (),
            interlock_reason=last.interlock_reason,
            speed_sources=(last.speed_source,) if last.speed_source else (),
        )
        self._finish()

    def _finish(self) -> None:
        self.display.unlink()  # the name; the window still reads what it holds until close()
        with contextlib.suppress(OSError):
            self._connection.close()
        with self._lock:
            waiting = list(self._answers.values())
        for entry in waiting:
            entry[1] = "the run has ended"
            event = entry[0]
            assert isinstance(event, threading.Event)
            event.set()
        self._done.set()


def _first_snapshot(layout: Layout) -> Snapshot:
    """What the window shows before the run's first answer."""
    return Snapshot(
        state="running",
        samples_acquired=0,
        samples_expected=layout.samples_expected,
        time_s=0.0,
        speed_rpm=0.0,
        speed_source="",
        setpoint_rpm=0.0,
        alarm_levels={},
        worst_alarm="normal",
        interlock_tripped=False,
        interlock_reason="",
        last_revolution=None,
        running_summary=None,
        revolutions=0,
        events=0,
        samples_lost=0,
        recorder_flushed_samples=0,
        error=None,
        block_arrival=0.0,
        published=0.0,
    )
