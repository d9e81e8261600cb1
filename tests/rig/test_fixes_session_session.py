"""The session says how a run ended: after an interlock trip (``RunResult.trips``, the end
event), stopped by the operator (``stop(reason)``), or by a fault (which is no alarm trip)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from daq import FaultPlan
from recordings import Recording
from rig.profiles import ramp_hold
from tests.rig.session_helpers import config_with, sim_session


def _tripping(d: dict[str, Any]) -> None:
    d["alarms"] = [
        {"name": "tub x", "quantity": "lvdt_x", "warning": 1.5, "critical": 2.0, "hysteresis": 0.2}
    ]


def test_a_trip_is_in_the_result_and_the_end_event(tmp_path: Path) -> None:
    out = tmp_path / "trip.h5"
    session, _, _ = sim_session(config_with(_tripping), 6.0, out, profile=ramp_hold(500, hold_s=10))
    result = session.run()
    assert result.ok and result.interlock_tripped and result.stopped == ""
    first = result.trips[0]
    assert first.sample_index == session.interlock.sample_index
    assert first.time_s == first.sample_index / session.rate
    assert first.reason.startswith("tub x: CRITICAL")
    with Recording.open(out) as rec:
        end = rec.events[-1]
    assert end.kind == "end"
    assert end.message.startswith(f"run ended after an interlock trip at {first.time_s:.2f} s")


def test_a_fault_is_not_counted_as_an_alarm_trip(tmp_path: Path) -> None:
    session, _, _ = sim_session(
        config_with(), 3.0, tmp_path / "lost.h5", faults=FaultPlan(device_lost_after_samples=9_000)
    )
    result = session.run()
    assert result.state == "failed" and not result.interlock_tripped
    assert result.events[-1].kind == "fault"


def test_a_stop_says_who_stopped_the_run(tmp_path: Path) -> None:
    out = tmp_path / "stop.h5"
    session, _, _ = sim_session(config_with(), 3.0, out)
    session.stop()  # before the first block: a GUI's stop button
    session.start()
    session.wait()
    result = session.result
    assert result is not None and result.ok and result.stopped == "stopped by the operator"
    with Recording.open(out) as rec:
        assert rec.events[-1].message == "run stopped by the operator"
