"""What the window's process and the run's process say to each other over their pipe.

Every message is a tuple whose first item names it. The run's process only ever answers: one
reply to each request, so its sends never fill the pipe whatever the window does, and each
reply is bounded (at most ``MAX_EVENTS`` events and ``MAX_REVOLUTIONS`` revolutions; the rest
come with the next ones). The samples themselves go through the shared ring, not the pipe.

The window's process to the run's:
- ``("go", ring_name)`` or ``("cancel",)``, once, after ``built``;
- ``("update", events_held, revolutions_held)``: what is new since;
- ``("command", number, name, argument)``: operator control, answered ``answer``;
- ``("stop", reason)``; ``("bye",)`` once the result has arrived;
- ``("quit", reason)``: the window can no longer watch the run (its link failed): stop it as
  by Stop and end without waiting long for the window to take the result (the portable
  counterpart of SIGTERM: on Windows ``terminate()`` is TerminateProcess, no safe state).

The run's process to the window's:
- ``("built", Layout)``, ``("refused", message)`` (the run cannot start as asked: a
  LiveRunError's one line) or ``("failed", message)`` (anything else that kept it from
  starting);
- ``("update", Update)``; ``("answer", number, refusal or None)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rig.analysis.revolution import ForceChannel, RevolutionFigures
from rig.config import RigConfig
from rig.config.profiles import SpinProfile
from rig.session import RecordingPlan, RunResult, SessionEvent, Snapshot
from rig.session.context import FloatArray

MAX_EVENTS = 100
MAX_REVOLUTIONS = 20

COMMANDS = ("speed", "enable", "resume", "reset_interlock", "mark")


@dataclass(frozen=True, slots=True)
class Layout:
    """The run as built in its process: what the window needs before the first sample."""

    config: RigConfig
    rate: float  # the card's samples per second per channel
    profile: SpinProfile | None
    recording: RecordingPlan | None
    samples_expected: int | None
    max_rpm: float
    ring_names: tuple[str, ...]
    ring_capacity: int
    ring_rate: float
    description: str
    forces: tuple[ForceChannel, ...]  # the load cells a revolution's figures are given for


@dataclass(frozen=True, slots=True)
class Update:
    """The run's state now, and the events and revolutions from the counts the window held.
    ``result`` (its ``events`` left out: the window has them) once the run has ended."""

    snapshot: Snapshot
    events: tuple[SessionEvent, ...]
    events_total: int
    revolutions: tuple[RevolutionFigures, ...]
    revolutions_total: int
    orbit: tuple[FloatArray, FloatArray] | None
    figure_latency_s: float | None
    phase: str
    result: RunResult | None


Message = tuple[Any, ...]
