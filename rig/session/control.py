"""Operator control and the drive prior: who sets the drum's speed (the spin profile, the
operator by hand, or nobody), what is written to the drive, and what the drive is asked for at
each sample (the setpoint trace the recording keeps and the speed estimate's prior).

Each operator request is checked at once on the caller's thread (a refusal raises
``ControlRefused``) and carried out by the session thread where the profile's setpoint is
written, after the block in hand: so it acts from the next block (within ~0.1 s), is recorded as
an event at the first sample it acts on, and a replay sees the same setpoints. After an
interlock trip every request is refused until ``interlock.reset()``; a reset leaves the drive
disabled at 0 rpm under manual control, so the drum restarts only when the operator asks.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Callable

import numpy as np

from daq import Block, DriveFollower, DriveRamp, RigOutputs
from rig.config import RigConfig
from rig.config.profiles import SpinProfile
from rig.session.alarm_rules import Interlock
from rig.session.context import ControlMode, FloatArray, SessionEvent


class ControlRefused(RuntimeError):
    """An operator command the session will not carry out; the message says why."""


class DrivePrior:
    """What the drive is asked for, from the sample at which each write acts, and where that
    takes the drum (the drive's ramp, ``daq.drive.DriveRamp``): the prior of the speed estimate.
    ``setpoint_trace`` (a replay) gives the recorded inputs instead."""

    def __init__(
        self,
        sample_rate_hz: float,
        ramp: DriveRamp,
        setpoint_trace: Callable[[int, int], FloatArray] | None = None,
    ) -> None:
        self._trace = setpoint_trace
        self._lock = threading.Lock()
        self._inputs: deque[tuple[int, float]] = deque()  # (acting index, rpm)
        self._input_rpm = 0.0  # the drive's input in force at the start of the next block
        self.follower = DriveFollower(sample_rate_hz, ramp)

    def input_from(self, index: int, rpm: float) -> None:
        """The drive is asked for ``rpm`` from sample ``index`` on (any thread)."""
        with self._lock:
            self._inputs.append((index, rpm))

    def setpoint_rpm(self, block: Block) -> FloatArray:
        """The drive's input at each sample of the block (the setpoint while enabled, 0 once
        disabled or tripped), rounded to float32 as the recording stores it, so that a replay
        has the same numbers."""
        if self._trace is not None:
            return self._trace(block.first_index, block.n_samples)
        values = np.full(block.n_samples, self._input_rpm)
        with self._lock:
            while self._inputs and self._inputs[0][0] < block.end_index:
                index, rpm = self._inputs.popleft()
                values[max(0, index - block.first_index) :] = rpm
                self._input_rpm = rpm
        return values.astype(np.float32).astype(np.float64)

    def expected_rpm(self, setpoint_rpm: FloatArray) -> FloatArray:
        """Where the drive takes the drum following ``setpoint_rpm`` (continued block to block)."""
        return self.follower.follow(setpoint_rpm)


class OperatorControl:
    """The drive's setpoint and enable, written once per block by the session thread (``apply``)
    from the profile or the operator's requests (any thread)."""

    def __init__(
        self,
        config: RigConfig,
        outputs: RigOutputs | None,
        profile: SpinProfile | None,
        prior: DrivePrior,
        interlock: Interlock,
        acting_index: Callable[[], int],
        sample_rate_hz: float,
    ) -> None:
        self.outputs = outputs
        self.profile = profile
        self.prior = prior
        self.interlock = interlock
        self._acting_index = acting_index
        self.rate = float(sample_rate_hz)
        sp = config.speed_setpoint
        self.max_rpm = sp.max_volts / sp.volts_per_rpm if sp is not None else 0.0
        # The session can drive the rig when it has outputs and a setpoint; a profile makes it
        # do so by itself, the operator API by hand.
        self.can_drive = outputs is not None and sp is not None
        controls = self.can_drive and profile is not None
        self.mode: ControlMode = "profile" if controls else ("manual" if self.can_drive else "none")
        self._lock = threading.Lock()
        self._requests: list[tuple[str, float]] = []
        self._ended = False
        self._manual_rpm = 0.0
        self.drive_enabled = False
        self._setpoint_written = 0.0
        self.commanded_rpm = 0.0

    # -- any thread ---------------------------------------------------------------------------

    def command_speed(self, rpm: float) -> None:
        limit = self.max_rpm
        if not (math.isfinite(rpm) and 0.0 <= rpm <= limit):
            raise ControlRefused(f"speed {rpm!r} rpm: must be 0–{limit:g} rpm")
        self._request("speed", float(rpm))

    def set_drive_enabled(self, enabled: bool) -> None:
        self._request("enable", 1.0 if enabled else 0.0)

    def resume_profile(self) -> None:
        if self.profile is None:
            raise ControlRefused("this run has no spin profile to resume")
        self._request("profile", 0.0)

    def end(self) -> None:
        """The run has ended: every later request is refused."""
        with self._lock:
            self._ended = True

    def _request(self, kind: str, value: float) -> None:
        if not self.can_drive:
            raise ControlRefused("this session does not drive the rig (no outputs or setpoint)")
        with self._lock:
            if self._ended:
                raise ControlRefused("the run has ended")
            if self.interlock.tripped:
                raise ControlRefused(
                    f"the interlock is tripped ({self.interlock.reason}); reset it first"
                )
            self._requests.append((kind, value))

    # -- the session thread -------------------------------------------------------------------

    def on_trip(self) -> None:
        """The interlock made the outputs safe (setpoint 0, enable off): the drive's input is 0
        from the present on."""
        if self.can_drive:
            self.prior.input_from(self._acting_index(), 0.0)

    def apply(self, index: int, time_s: float, *, first: bool = False) -> list[SessionEvent]:
        """Write the setpoint (and enable) for the next block: the operator's requests since
        the last block, then the profile's or the operator's speed. After a trip nothing is
        written (the interlock has made the outputs safe) and control falls back to manual."""
        if not self.can_drive:
            return []
        outputs = self.outputs
        assert outputs is not None
        events: list[SessionEvent] = []
        with self._lock:
            requests, self._requests = self._requests, []
            tripped = self.interlock.tripped
        if tripped:
            self.mode, self._manual_rpm, self.drive_enabled = "manual", 0.0, False
            self.commanded_rpm = self._setpoint_written = 0.0  # what safe_state wrote
            for kind, _ in requests:  # made just before the trip
                events.append(
                    SessionEvent(index, "operator", f"operator {kind} request dropped: interlock")
                )
            return events
        enable = self.drive_enabled
        if first and self.mode == "profile":
            enable = True
        for kind, value in requests:
            if kind == "speed":
                self.mode, self._manual_rpm = "manual", value
                events.append(
                    SessionEvent(index, "operator", f"operator: speed set to {value:g} rpm")
                )
            elif kind == "enable":
                enable = value > 0.5
                events.append(
                    SessionEvent(
                        index, "operator", f"operator: drive {'enabled' if enable else 'disabled'}"
                    )
                )
            elif kind == "profile" and self.profile is not None:
                self.mode = "profile"
                events.append(
                    SessionEvent(
                        index,
                        "operator",
                        f"operator: profile resumed at {index / self.rate:.2f} s "
                        f"({self.profile.rpm_at(time_s):g} rpm)",
                    )
                )
        rpm = self._manual_rpm
        if self.mode == "profile" and self.profile is not None:
            rpm = self.profile.rpm_at(time_s)
        if first or rpm != self._setpoint_written:
            outputs.set_speed_setpoint_rpm(rpm)
            self._setpoint_written = rpm
        if enable != self.drive_enabled or (first and enable):
            outputs.set_drive_enable(enable)
            if first and self.profile is not None and self.mode == "profile":
                events.append(
                    SessionEvent(0, "drive", f"drive enabled; profile: {self.profile.name}")
                )
        self.drive_enabled = enable
        # What the drive is asked for: its setpoint while enabled, a stop otherwise.
        commanded = rpm if enable else 0.0
        if first or commanded != self.commanded_rpm:
            self.prior.input_from(self._acting_index(), commanded)
        self.commanded_rpm = commanded
        return events
