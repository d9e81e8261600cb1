"""A run of the rig: blocks from a source pass through the stages (calibrate, speed, model,
alarms, record, compare, display) on one session thread, which also drives the motor from a
spin profile or the operator, and ends every run in the safe state (docs/session.md).

- ``runner``: ``Session``, the thread, the order of the stages, faults and the safe state;
  ``ending``: how a run ends, whatever ends it (the safe state, the result once);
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

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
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

# What each name is imported from, when first asked for: importing one module of the package
# (``rig.session.device``, ``rig.session.live_run``) then loads no runner, no stage and no model.
_WHERE = {
    "Hold": "rig.analysis.holds",
    "ShortHold": "rig.analysis.holds",
    "find_holds": "rig.analysis.holds",
    "find_short_holds": "rig.analysis.holds",
    "RunUpPoint": "rig.analysis.run_up",
    "run_up": "rig.analysis.run_up",
    "RECORDING_UNREADABLE": "rig.session.context",
    "SETPOINT_TRACE": "rig.session.context",
    "SPEED_TRACE": "rig.session.context",
    "BlockContext": "rig.session.context",
    "ControlMode": "rig.session.context",
    "SessionEvent": "rig.session.context",
    "State": "rig.session.context",
    "Trip": "rig.session.context",
    "ControlRefused": "rig.session.control",
    "RecordingPlan": "rig.session.record",
    "InterlockTrip": "rig.session.results",
    "RunResult": "rig.session.results",
    "Snapshot": "rig.session.results",
    "RingBuffer": "rig.session.rings",
    "Session": "rig.session.runner",
    "Stage": "rig.session.stage",
}


def __getattr__(name: str) -> Any:
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module 'rig.session' has no attribute {name!r}")
    value = getattr(importlib.import_module(where), name)
    globals()[name] = value
    return value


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
