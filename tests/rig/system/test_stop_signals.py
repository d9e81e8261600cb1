"""rig.system.stop_signals: the termination signals and Windows' console events end a run as
Stop does.

The Windows console events cannot be raised off Windows; their handler (the routine
``SetConsoleCtrlHandler`` is given) is called here directly, on a thread of its own as Windows
calls it, in the middle of a real `hwm acquire` on the simulated card."""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from daq import Block
from daq.simulated.card import SimulatedOutputs
from recordings import Recording
from rig.cli.main import main
from rig.session import Session
from rig.session.record import RecordStage
from rig.system import stop_signals
from rig.system.stop_signals import (
    CONSOLE_EVENTS,
    CTRL_BREAK_EVENT,
    CTRL_C_EVENT,
    CTRL_CLOSE_EVENT,
    CTRL_LOGOFF_EVENT,
    CTRL_SHUTDOWN_EVENT,
    StopRequested,
    StopSignals,
    termination_signals,
)


@pytest.fixture
def handlers_back() -> Iterator[None]:
    """Whatever a test installs, the process's handlers are put back after it."""
    saved = {sig: signal.getsignal(sig) for sig in (*termination_signals(), signal.SIGINT)}
    yield
    for sig, handler in saved.items():
        signal.signal(sig, handler)


def test_the_termination_signals_of_this_platform() -> None:
    names = {sig.name for sig in termination_signals()}
    if sys.platform == "win32":
        assert names == {"SIGTERM", "SIGBREAK"}
    else:
        assert names == {"SIGTERM", "SIGHUP"}


def test_installed_handlers_are_in_force_only_inside_and_put_back(handlers_back: None) -> None:
    before = {sig: signal.getsignal(sig) for sig in termination_signals()}
    with stop_signals.installed() as stops:
        assert stop_signals.active() is stops
        for sig in termination_signals():
            assert signal.getsignal(sig) == stops.on_signal
    assert stop_signals.active() is not stops
    assert {sig: signal.getsignal(sig) for sig in termination_signals()} == before


def test_a_signal_raises_stop_requested_with_its_reason_then_only_hurries(
    handlers_back: None,
) -> None:
    stops = StopSignals()
    with pytest.raises(StopRequested) as raised:
        stops.on_signal(signal.SIGTERM, None)
    assert raised.value.reason == "stopped by SIGTERM (a termination signal)"
    assert raised.value.exit_code == 1
    assert stops.requested == raised.value.reason and not stops.hurried
    with stops.stopping():
        stops.on_signal(signal.SIGTERM, None)  # raises nothing while the run stops
        signal.getsignal(signal.SIGINT)(signal.SIGINT, None)  # nor does Ctrl-C
        stops.raise_if_requested()
    assert stops.hurried
    assert stops.requested == "stopped by SIGTERM (a termination signal)"  # the first one's


@pytest.mark.parametrize("first", ["interrupt", "signal"])
def test_after_one_stop_has_raised_a_second_signal_only_hurries_even_before_the_stopping(
    first: str,
) -> None:
    """Two signals close together (one to the process, one to its group): the second lands
    while the command is still handling the first, before ``stopping()``; it raises nothing
    there (it would cut the run's stop short), it asks to hurry."""
    stops = StopSignals()
    with pytest.raises(KeyboardInterrupt if first == "interrupt" else StopRequested):
        if first == "interrupt":
            stops.on_interrupt(signal.SIGINT, None)
        else:
            stops.on_signal(signal.SIGTERM, None)
    assert not stops.hurried
    stops.on_interrupt(signal.SIGINT, None)  # raises nothing
    stops.on_signal(signal.SIGTERM, None)  # nor does a termination signal
    stops.raise_if_requested()  # nor a console event's poll
    assert stops.hurried


def test_a_process_a_signal_ended_ignores_further_ones_as_it_exits(handlers_back: None) -> None:
    with stop_signals.installed() as stops, pytest.raises(StopRequested):
        stops.on_signal(signal.SIGTERM, None)
    for sig in (*termination_signals(), signal.SIGINT):
        assert signal.getsignal(sig) == signal.SIG_IGN


def test_ctrl_c_is_left_to_python_and_unknown_events_too() -> None:
    stops = StopSignals()
    assert stops.on_console_event(CTRL_C_EVENT) is False
    assert stops.on_console_event(99) is False
    assert stops.requested is None


def test_ctrl_break_asks_to_stop_and_returns_at_once() -> None:
    stops = StopSignals()
    assert stops.on_console_event(CTRL_BREAK_EVENT) is True
    assert stops.requested == "stopped by Ctrl-Break (CTRL_BREAK_EVENT)"
    with pytest.raises(StopRequested, match="Ctrl-Break"):
        stops.raise_if_requested()


@pytest.mark.parametrize("event", [CTRL_CLOSE_EVENT, CTRL_LOGOFF_EVENT, CTRL_SHUTDOWN_EVENT])
def test_close_logoff_and_shutdown_hold_their_thread_until_the_command_has_ended(
    event: int,
) -> None:
    stops = StopSignals()
    answered: list[bool] = []
    handler = threading.Thread(target=lambda: answered.append(stops.on_console_event(event)))
    handler.start()
    try:
        # Windows ends the process as soon as the routine returns: not before the end.
        assert stops.wait_requested(30)
        handler.join(0.05)
        assert handler.is_alive() and answered == []
    finally:
        stops.ended()
        handler.join(30)
    assert answered == [True]
    assert stops.requested == f"stopped by {CONSOLE_EVENTS[event]}"


def _console_event_mid_run(
    monkeypatch: pytest.MonkeyPatch, event: int, sample: int
) -> tuple[list[str], list[bool], list[threading.Thread]]:
    """At ``sample`` the session is held and the console event arrives on a thread of its own
    (as Windows calls the routine); the session goes on once the CLI has asked it to stop.
    Returns the order of the safe state and the recording's close, the routine's answer and
    its thread."""
    order: list[str] = []
    routines: list[threading.Thread] = []
    answered: list[bool] = []
    reached, released = threading.Event(), threading.Event()
    process, stop = Session._process, Session.stop
    safe_state, close = SimulatedOutputs.safe_state, RecordStage.close

    def held_process(self: Session, block: Block) -> None:
        if block.first_index >= sample and not reached.is_set():
            reached.set()
            stops = stop_signals.active()
            routine = threading.Thread(
                target=lambda: answered.append(stops.on_console_event(event)), daemon=True
            )
            routines.append(routine)
            routine.start()
            released.wait(30)
        process(self, block)

    def releasing_stop(self: Session, reason: str = "stopped by the operator") -> None:
        stop(self, reason)
        released.set()

    def logged_safe_state(self: SimulatedOutputs) -> None:
        order.append("safe state")
        safe_state(self)

    def logged_close(self: RecordStage) -> object:
        order.append("recording closed")
        return close(self)

    monkeypatch.setattr(Session, "_process", held_process)
    monkeypatch.setattr(Session, "stop", releasing_stop)
    monkeypatch.setattr(SimulatedOutputs, "safe_state", logged_safe_state)
    monkeypatch.setattr(RecordStage, "close", logged_close)
    return order, answered, routines


@pytest.mark.parametrize(
    "event", [CTRL_BREAK_EVENT, CTRL_CLOSE_EVENT, CTRL_LOGOFF_EVENT, CTRL_SHUTDOWN_EVENT]
)
def test_a_console_event_mid_run_ends_it_as_stop_does_exit_1(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    handlers_back: None,
    event: int,
) -> None:
    order, answered, routines = _console_event_mid_run(monkeypatch, event, 4000)
    out = tmp_path / "console.h5"
    argv = ["acquire", "--device", "sim", "--fast", "--rpm", "300", "--seconds", "8"]
    code = main([*argv, "--rate", "2000", "--out", str(out)])
    text, errors = capsys.readouterr()
    reason = f"stopped by {CONSOLE_EVENTS[event]}"
    assert code == 1, errors
    assert f"run {reason}" in text and "RUN FAILED" not in text
    assert f"hwm acquire: {reason}" in errors
    # The outputs safe first, then the recording closed (the session's own end).
    assert order[0] == "safe state" and "recording closed" in order
    assert order.index("safe state") < order.index("recording closed")
    with Recording.open(out) as rec:
        assert rec.complete
        assert rec.events[-1].message == f"run {reason}"
        assert 4000 <= rec.n_samples < 16_000
        assert f"samples per channel: {rec.n_samples} of 16000" in text
    # The routine returns once the command has ended (Windows would end the process then).
    routines[0].join(30)
    assert answered == [True]
