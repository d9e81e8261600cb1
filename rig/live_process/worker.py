"""The run's process: the window's session and its recorder, away from the window's interpreter.

Started by ``LiveProcess`` with multiprocessing's ``spawn`` (a fresh interpreter: no Qt, no
threads and no locks inherited from the window's process). It builds the session the window
asked for, says what it built, attaches to the display ring the window created in shared
memory, starts the run and then answers the window's requests (``protocol``) until the run has
ended and the window has its result.

Every way this process ends ends the run with a reason: the run's own end or a fault (the
session's result); a stop from the window; the window's process gone (its end of the pipe
closes: the run is stopped as by the operator, drained, recorded and left safe, and the ring's
name unlinked here); SIGTERM, SIGHUP, SIGBREAK and Windows' console close, logoff and shutdown
(this process shares the window's console), through ``rig.system.stop_signals``, and the window's
"quit" (its link failed: told through the pipe, never TerminateProcess'ed on Windows), each
stopped the same way; a session thread that stops responding (abandoned, outputs safe). Ctrl-C
in the terminal is the window's to handle: ignored here.
"""

from __future__ import annotations

import dataclasses
import signal
import time
import traceback
from multiprocessing.connection import Connection
from pathlib import Path

from rig.live_process.protocol import (
    MAX_EVENTS,
    MAX_REVOLUTIONS,
    Layout,
    Message,
    Update,
)
from rig.live_process.shared_ring import SharedRing
from rig.session import ControlRefused, Session
from rig.session.live_run import LiveRequest, LiveRunError, build_session
from rig.system import stop_signals
from rig.system.stop_signals import StopSignals

POLL_S = 0.02  # the longest a request waits to be read
GO_WAIT_S = 60.0  # from "built" to the window's "go" (it creates the ring meanwhile)
HANDOVER_S = 60.0  # after the run's end, how long the result waits for the window to take it
HANDOVER_TERMINATED_S = 2.0  # the same after a signal or a quit: whoever sent it wants it gone
WINDOW_GONE = "stopped because the window's process ended"


def describe(error: BaseException) -> str:
    frames = traceback.extract_tb(error.__traceback__)
    where = f" (at {Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
    return f"{type(error).__name__}: {error}{where}"


def serve(connection: Connection, request: LiveRequest) -> None:
    """The process's whole life (multiprocessing's target)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # The signals only record the request: the loop below polls it every POLL_S.
    with stop_signals.installed(raising=False) as stops:
        Worker(connection, request, stops).run()


class Worker:
    def __init__(
        self, connection: Connection, request: LiveRequest, stops: StopSignals | None = None
    ) -> None:
        self.connection = connection
        self.request = request
        self.stops = stops if stops is not None else StopSignals()
        self.quit_reason = ""  # the window's "quit": its link failed, the run must not go on
        self.window_gone = False

    @property
    def terminated(self) -> str:
        """Why this process was asked to end (a signal, a console event, the window's quit), or
        ""."""
        return self.stops.requested or self.quit_reason

    def send(self, message: Message) -> bool:
        """False when the window's end of the pipe is gone."""
        try:
            self.connection.send(message)
        except (OSError, ValueError):
            self.window_gone = True
            return False
        return True

    def run(self) -> None:
        try:
            session = build_session(self.request)
        except LiveRunError as error:
            self.send(("refused", str(error)))
            return
        except Exception as error:
            self.send(("failed", describe(error)))
            return
        ring = session.display
        layout = Layout(
            config=session.config,
            rate=session.rate,
            profile=session.profile,
            recording=session.recording,
            samples_expected=session.samples_expected,
            max_rpm=session.max_rpm,
            ring_names=ring.names,
            ring_capacity=ring.capacity,
            ring_rate=ring.rate,
            description=session.source.description,
            forces=tuple(session.comparison.forces),
        )
        shared = self.attach(session, layout) if self.send(("built", layout)) else None
        if shared is None:
            self.close_unstarted(session)
            return
        try:
            session.start()
            self.serve_run(session)
        except BaseException:
            # A failure here must not leave the run going unwatched: it ends as if stopped
            # (drained, recorded, outputs safe) before this process reports the failure.
            session.stop("stopped because the run's process failed")
            self.wait_for_end(session)
            raise
        finally:
            if self.window_gone:
                shared.unlink()  # nobody else will
            shared.close()

    def attach(self, session: Session, layout: Layout) -> SharedRing | None:
        """The window's ring, once it says "go"; None when it cancels, goes or never answers."""
        deadline = time.monotonic() + GO_WAIT_S
        while time.monotonic() < deadline and not self.terminated:
            try:
                if not self.connection.poll(POLL_S):
                    continue
                message = self.connection.recv()
            except (EOFError, OSError):
                self.window_gone = True
                return None
            if message[0] != "go":
                return None
            shared = SharedRing.attach(
                message[1], layout.ring_names, layout.ring_capacity, layout.ring_rate
            )
            session.display = shared
            return shared
        return None

    @staticmethod
    def close_unstarted(session: Session) -> None:
        """The card was opened for a run that never started: leave it safe and closed."""
        try:
            if session.outputs is not None:
                session.outputs.safe_state()
        finally:
            session.source.stop()

    def serve_run(self, session: Session) -> None:
        ended_at: float | None = None
        stopping = False
        while True:
            if self.terminated and not stopping:
                session.stop(self.terminated)
                stopping = True
            try:
                if (
                    self.connection.poll(POLL_S)
                    and self.handle(session, self.connection.recv()) == "bye"
                ):
                    return
            except (EOFError, OSError):
                self.window_gone = True
            if self.window_gone:
                session.stop(WINDOW_GONE)
                self.wait_for_end(session)
                return
            stuck = session.unresponsive()
            if stuck is not None:
                session.abandon(stuck)
            if session.wait(0):
                ended_at = ended_at if ended_at is not None else time.monotonic()
                handover = HANDOVER_TERMINATED_S if self.terminated else HANDOVER_S
                if time.monotonic() - ended_at > handover:
                    return  # the window never came for its result; the recording is closed

    @staticmethod
    def wait_for_end(session: Session) -> None:
        """The run's end with nobody watching: bounded by the session's own allowances, past
        which it is abandoned (outputs safe)."""
        while not session.wait(0.25):
            stuck = session.unresponsive()
            if stuck is not None:
                session.abandon(stuck)

    def handle(self, session: Session, message: Message) -> str | None:
        kind = message[0]
        if kind == "update":
            self.send(("update", self.update(session, int(message[1]), int(message[2]))))
        elif kind == "command":
            _, number, name, argument = message
            self.send(("answer", number, self.command(session, name, argument)))
        elif kind == "stop":
            session.stop(str(message[1]))
        elif kind == "quit":
            self.quit_reason = str(message[1])
        elif kind == "bye":
            return "bye"
        return None

    @staticmethod
    def command(session: Session, name: str, argument: object) -> str | None:
        """The operator's command carried out; the refusal's text, or None."""
        try:
            if name == "speed":
                session.command_speed(float(argument))  # type: ignore[arg-type]
            elif name == "enable":
                session.set_drive_enabled(bool(argument))
            elif name == "resume":
                session.resume_profile()
            elif name == "reset_interlock":
                if session.interlock.tripped:
                    session.interlock.reset()
            elif name == "mark":
                session.mark(str(argument))
            else:
                return f"no such command {name!r}"
        except ControlRefused as error:
            return str(error)
        except Exception as error:
            return describe(error)
        return None

    @staticmethod
    def update(session: Session, events_held: int, revolutions_held: int) -> Update:
        ended = session.wait(0)
        snapshot = session.snapshot()
        events = session.events
        log = session.comparison.revolutions
        total = len(log)
        upto = min(total, revolutions_held + MAX_REVOLUTIONS)
        latencies = session.figure_latencies_s
        result = session.result if ended else None
        return Update(
            snapshot=snapshot,
            events=events[events_held : events_held + MAX_EVENTS],
            events_total=len(events),
            revolutions=tuple(log[i] for i in range(revolutions_held, upto)),
            revolutions_total=total,
            orbit=session.orbit(),
            figure_latency_s=latencies[-1] if latencies else None,
            phase=session.phase,
            result=dataclasses.replace(result, events=()) if result is not None else None,
        )
