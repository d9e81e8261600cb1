"""The operator's drive control (for a GUI): set a speed, switch the drive, resume the profile;
refused after an interlock trip until it is reset; every command an event in the recording."""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from daq import Block
from recordings import open_recording
from rig.config.profiles import ramp_hold
from rig.replay.opening import open_replay
from rig.session import ControlRefused, Session
from tests.rig.session_helpers import config_with, sim_session


def at_blocks(session: Session, actions: dict[int, Callable[[], None]]) -> list[float]:
    """Run ``actions[k]`` after the session has processed block k (deterministic: on the session
    thread, between blocks); returns the setpoint in force at each block."""
    process = session._process
    setpoints: list[float] = []
    count = 0

    def wrapped(block: Block) -> None:
        nonlocal count
        process(block)
        setpoints.append(session.snapshot().setpoint_rpm)
        action = actions.get(count)
        if action is not None:
            action()
        count += 1

    session._process = wrapped  # type: ignore[method-assign]
    return setpoints


def test_speed_enable_and_resume_by_hand(tmp_path: Path) -> None:
    out = tmp_path / "manual.h5"
    config = config_with(lambda d: d["device"].update(block_size=1000))  # 0.1 s blocks
    session, card, logged = sim_session(
        config, 6.0, out, profile=ramp_hold(400, ramp_s=2.0, hold_s=10.0)
    )
    refused: list[str] = []

    def trip_then_try() -> None:
        session.interlock.trip(session.snapshot().samples_acquired - 1, "test trip")
        for command in (
            lambda: session.command_speed(100),
            lambda: session.set_drive_enabled(True),
            session.resume_profile,
        ):
            with pytest.raises(ControlRefused, match="interlock is tripped") as error:
                command()
            refused.append(str(error.value))

    def reset_and_restart() -> None:
        session.interlock.reset()
        session.command_speed(150)
        session.set_drive_enabled(True)

    setpoints = at_blocks(
        session,
        {
            9: lambda: session.command_speed(250),
            19: lambda: session.set_drive_enabled(False),
            24: lambda: (session.set_drive_enabled(True), session.resume_profile()),
            34: trip_then_try,
            39: reset_and_restart,
        },
    )
    with pytest.raises(ControlRefused, match="must be 0–1000 rpm"):
        session.command_speed(5000)
    result = session.run()
    assert result.ok and len(refused) == 3
    # setpoints[k] is written after block k for block k + 1; a request made after block k is
    # carried out after block k + 1. Profile ramp (20 rpm per block) → 250 by hand → drive off
    # (0) → profile again (400 rpm) → trip (0, nothing written) → 150 by hand after the reset
    assert setpoints[4] == pytest.approx(120.0)
    assert setpoints[10:20] == [250.0] * 10
    assert setpoints[20:25] == [0.0] * 5
    assert setpoints[25:35] == [400.0] * 10
    assert setpoints[35:40] == [0.0] * 5
    assert setpoints[40:] == [150.0] * (len(setpoints) - 40)
    assert session.snapshot().control == "manual"
    assert card.outputs.enabled is False  # the end of the run made it safe
    # the card saw each at the next block's first sample, the trip at once
    enables = [(value, index) for kind, value, index in logged.calls if kind == "enable"]
    assert enables == [(True, 0), (False, 21_000), (True, 26_000), (True, 41_000)]
    safe = [index for kind, _, index in logged.calls if kind == "safe"]
    assert safe[0] == 35_000
    assert not [c for c in logged.calls if c[0] == "setpoint" and 35_000 <= c[2] < 41_000]
    with open_recording(out) as rec:
        operator = [(e.sample_index, e.message) for e in rec.events if e.kind == "operator"]
    assert operator == [
        (11_000, "operator: speed set to 250 rpm"),
        (21_000, "operator: drive disabled"),
        (26_000, "operator: drive enabled"),
        (26_000, "operator: profile resumed at 2.60 s (400 rpm)"),
        (41_000, "operator: speed set to 150 rpm"),
        (41_000, "operator: drive enabled"),
    ]
    with pytest.raises(ControlRefused, match="the run has ended"):
        session.command_speed(100)
    replay = open_replay(out)
    try:
        with pytest.raises(ControlRefused, match="does not drive the rig"):
            replay.session.command_speed(100)
    finally:
        replay.recording.close()


def test_commands_from_another_thread_while_running(tmp_path: Path) -> None:
    session, _, logged = sim_session(config_with(), 3.0, None, profile=ramp_hold(300))
    speeds = [float(v) for v in range(100, 300, 10)]
    go = threading.Event()

    def operator() -> None:
        go.wait()
        for rpm in speeds:
            session.command_speed(rpm)

    thread = threading.Thread(target=operator)
    thread.start()
    at_blocks(session, {0: go.set})
    result = session.run()
    thread.join()
    assert result.ok
    written = [value for kind, value, _ in logged.calls if kind == "setpoint"]
    assert written[-1] == speeds[-1]  # every request applied, in order, the last one last
    assert [w for w in written if w in speeds] == sorted(set(w for w in written if w in speeds))


def test_a_reset_does_not_outlast_a_critical_alarm() -> None:
    def change(d: dict[str, Any]) -> None:
        d["device"]["block_size"] = 1000
        # critical from 300 rpm, cleared only below 50 rpm: the run-down keeps it critical
        d["alarms"] = [
            {"name": "drum speed", "quantity": "speed_rpm", "critical": 300.0, "hysteresis": 250.0}
        ]

    session, _, logged = sim_session(
        config_with(change), 6.0, None, profile=ramp_hold(500, hold_s=10)
    )
    tripped_at: list[int | None] = []

    def reset() -> None:
        tripped_at.append(session.interlock.sample_index)
        session.interlock.reset()

    # The trip comes at ~3.0 s (300 rpm on the 150 rpm/s ramp); reset at 3.1 s, still 270 rpm.
    at_blocks(session, {30: reset})
    result = session.run()
    assert result.ok and tripped_at[0] is not None and 29_000 <= tripped_at[0] < 30_000
    trips = [e for e in result.events if e.kind == "interlock"]
    assert len(trips) == 2 and "drum speed: still CRITICAL" in trips[1].message
    assert trips[1].sample_index == 31_999  # the first block processed after the reset
    assert [c for c in logged.calls if c[0] == "safe"][1][2] == 32_000
