"""What a run shows while it runs (``Snapshot``, a new one after every block) and what it leaves
(``RunResult``): immutable, shared freely between threads."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from rig.analysis.holds import Hold, ShortHold
from rig.analysis.revolution import RevolutionFigures
from rig.analysis.run_up import RunUpPoint
from rig.analysis.summary import Summary
from rig.session.alarms import AlarmCount
from rig.session.context import ControlMode, SessionEvent, State


@dataclass(frozen=True, slots=True)
class Snapshot:
    """What a display or the CLI shows; a new one after every block (immutable, share freely)."""

    state: State
    samples_acquired: int
    samples_expected: int | None
    time_s: float
    speed_rpm: float
    speed_source: str
    setpoint_rpm: float
    alarm_levels: Mapping[str, str]
    worst_alarm: str
    interlock_tripped: bool
    interlock_reason: str
    last_revolution: RevolutionFigures | None
    running_summary: Summary | None
    revolutions: int
    events: int
    samples_lost: int
    recorder_flushed_samples: int
    error: str | None
    block_arrival: float  # clock time the newest block was read
    published: float  # clock time this snapshot was made
    drive_enabled: bool = False
    control: ControlMode = "none"  # who sets the speed: the profile, the operator, or nobody
    phase: str = "starting"  # "starting" (the model's compile, the recording), "running", "ending"


@dataclass(frozen=True, slots=True)
class InterlockTrip:
    """The interlock tripped at ``sample_index`` (``time_s`` into the run) because of ``reason``
    (an alarm's critical level; a fault is the run's ``error`` instead)."""

    sample_index: int
    time_s: float
    reason: str


@dataclass(frozen=True, slots=True)
class RunResult:
    """The end of a run: what was acquired, lost, recorded, compared and why it ended.

    ``summary`` is the steady-state comparison of the hold with the most revolutions (its last
    ``steady_window_s``); ``holds`` compares every steady hold the same way, in time order;
    ``short_holds`` are the holds too short for the window, not compared (in time order);
    ``run_up`` is amplitude and E_d against speed while the drum ran up."""

    state: State
    error: str | None
    samples_per_channel: int
    samples_expected: int | None
    samples_lost: int
    gaps: tuple[tuple[int, int], ...]
    revolutions: int
    summary: Summary | None
    events: tuple[SessionEvent, ...]
    recordings: tuple[str, ...]
    interlock_reason: str
    speed_sources: tuple[str, ...]
    # Every trip by an alarm (a reset and a new crossing trip again), first first.
    trips: tuple[InterlockTrip, ...] = ()
    # Why the run ended before its end, when it was stopped ("stopped by the operator ...").
    stopped: str = ""
    holds: tuple[Hold, ...] = ()
    run_up: tuple[RunUpPoint, ...] = ()
    # Every alarm that left its normal level: how often it rose, the worst level it reached.
    alarms: tuple[AlarmCount, ...] = ()
    short_holds: tuple[ShortHold, ...] = ()

    @property
    def ok(self) -> bool:
        """The run did not fail (a trip is no failure: see ``interlock_tripped``)."""
        return self.state == "finished" and self.error is None

    @property
    def interlock_tripped(self) -> bool:
        """An alarm tripped the interlock during the run (the run went on, recording)."""
        return bool(self.trips)

    def as_dict(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        out["ok"] = self.ok
        return out
