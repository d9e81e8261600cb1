"""A run of the rig: blocks from a source pass through the stages (calibrate, speed, model,
alarms, record, compare, display) on one session thread, which also drives the motor from a
spin profile or the operator, and ends every run in the safe state (docs/session.md).

- ``runner``: ``Session``, the thread, the order of the stages, faults and the safe state;
- ``context``: the block context the stages fill, their reports, the recorded trace names;
- ``stage``: the interface every stage implements;
- ``calibrate``, ``speed``, ``model``, ``alarms``, ``record``, ``compare``, ``display``: the
  stages;
- ``control``: operator control and the drive prior;
- ``results``: ``Snapshot`` and ``RunResult``; ``rings``: the display rings;
- ``alarm_rules``: the alarm levels with hysteresis and the latched interlock the alarms stage
  and the control act on; ``recording_sink``: what of a run the recorder keeps (everything, or
  windows around events);
- ``device``: opening the card a run reads; ``live_run``: a live run asked for as one request
  (the window's and the live process's), checked and built.

It may import ``rig.calibration``, ``rig.config``, ``rig.analysis``, ``rig.output_files``,
``rig.user_input`` and the layers below (``daq/``, ``recordings/``, ``sim/``); not the replay,
the figures, the live process or the CLI, which all build on it.
"""

from rig.analysis.holds import Hold, ShortHold, find_holds, find_short_holds
from rig.analysis.run_up import RunUpPoint, run_up
from rig.session.context import (
    RECORDING_UNREADABLE,
    SETPOINT_TRACE,
    SPEED_TRACE,
    BlockContext,
    ControlMode,
    SessionEvent,
    State,
    Trip,
)
from rig.session.control import ControlRefused
from rig.session.record import RecordingPlan
from rig.session.results import InterlockTrip, RunResult, Snapshot
from rig.session.rings import RingBuffer
from rig.session.runner import Session
from rig.session.stage import Stage

__all__ = [
    "RECORDING_UNREADABLE",
    "SETPOINT_TRACE",
    "SPEED_TRACE",
    "BlockContext",
    "ControlMode",
    "ControlRefused",
    "Hold",
    "InterlockTrip",
    "RecordingPlan",
    "RingBuffer",
    "RunResult",
    "RunUpPoint",
    "Session",
    "SessionEvent",
    "ShortHold",
    "Snapshot",
    "Stage",
    "State",
    "Trip",
    "find_holds",
    "find_short_holds",
    "run_up",
]
