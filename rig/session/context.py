"""What the stages of a run share, below all of them: the block context a block's stages fill in
turn, what a stage reports (events and trips), and the names of the recorded traces.

A stage takes what it needs from the ``BlockContext`` and adds what it computes for the stages
after it; it never reaches into another stage or the runner. Everything here is per block and
owned by the session thread.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from daq import Block
from rig.analysis.speed.estimate import SpeedEstimate
from sim import Trace

FloatArray = npt.NDArray[np.float64]

# How a run's failure begins when the recording being replayed could not be read (a damaged
# chunk met while it is played): the file's fault, not the session's, which a command reports as
# bad input (exit 2), as it does a file it cannot open.
RECORDING_UNREADABLE = "the recording cannot be read"

# Traces the recording keeps beside the channels (under /sim; docs/recording-format.md).
SETPOINT_TRACE = "setpoint_rpm"  # the drive's input at each sample (0 once disabled or tripped)
SPEED_TRACE = "speed_rpm"  # the speed the model was run at
MODEL_ENERGY_TRACE = "model_energy_j"
# The model's drum angle, wrapped to [0, 2π) (format 1.2; rig/session/stored_phase.py says why).
MODEL_ANGLE_TRACE = "model_angle_rad"
MODEL_PHASE_TRACE = "model_phase_rad"  # the angle unwrapped, as recordings before 1.2 hold it


def model_trace_name(channel: str) -> str:
    """The model's counterpart of a channel in the recording (``model_lvdt_x``)."""
    return f"model_{channel}"


State = Literal["idle", "running", "finished", "failed"]
ControlMode = Literal["profile", "manual", "none"]  # who sets the speed


@dataclass(frozen=True, slots=True)
class SessionEvent:
    """Something that happened at a sample: recorded in the run's events and the recording."""

    sample_index: int
    kind: str
    message: str


@dataclass(frozen=True, slots=True)
class Trip:
    """A stage asks for the interlock to trip at ``sample_index`` because of ``reason``."""

    sample_index: int
    reason: str


Report = SessionEvent | Trip
Quantity = FloatArray | float
# A quantity an alarm may watch: its value, or how to compute it when a rule asks (so that a
# quantity no rule watches costs nothing).
QuantitySource = Quantity | Callable[[], Quantity]


@dataclass(slots=True)
class BlockContext:
    """One block on its way through the stages, in their order (docs/session.md):

    - the runner: ``block``, ``arrival``, ``setpoint_rpm`` and ``expected_rpm`` (the drive's
      input and where it takes the drum, from the drive prior), ``has_prior``;
    - calibrate: ``volts`` (as recorded, float32), ``units`` (mm, N) and ``si`` (m, N);
    - speed: ``speed`` (ω at every sample and its source);
    - model: ``trace``, ``model_rows`` (the model's value for each channel, channel units) and
      ``model_energy_j`` (its cumulative E_d over the dampers the comparison compares);
    - every stage: ``quantities`` for the alarms, ``traces`` for the recording.
    """

    block: Block
    arrival: float
    setpoint_rpm: FloatArray
    expected_rpm: FloatArray
    has_prior: bool
    volts: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    units: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    si: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    speed: SpeedEstimate | None = None
    trace: Trace | None = None
    model_rows: dict[str, FloatArray] = field(default_factory=dict)
    model_energy_j: FloatArray = field(default_factory=lambda: np.zeros(0))
    quantities: dict[str, QuantitySource] = field(default_factory=dict)
    traces: dict[str, FloatArray] = field(default_factory=dict)

    @property
    def first_index(self) -> int:
        return self.block.first_index

    @property
    def end_index(self) -> int:
        return self.block.end_index

    @property
    def n(self) -> int:
        return self.block.n_samples

    @property
    def omega(self) -> FloatArray:
        """ω (rad/s) at every sample; the speed stage has run."""
        assert self.speed is not None, "the speed stage runs before this one"
        return self.speed.omega_rad_s

    def times_s(self) -> FloatArray:
        return self.block.times_s()


def no_reports() -> Sequence[Report]:
    return ()
