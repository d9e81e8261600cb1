"""The virtual motor drive: speed setpoint volts and enable line in, drum speed out.

A washing-machine drive ramps: it moves the drum speed toward the commanded speed at a limited
acceleration (and brakes at its own rate), and with the enable line off it commands zero. The speed
is piecewise linear in time, so it is evaluated exactly at any sample times, vectorised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

RPM_TO_RAD_S = 2.0 * math.pi / 60.0


@dataclass(frozen=True, slots=True)
class DriveParameters:
    """``volts_per_rpm`` is the drive's own setpoint scale (None: the one the configuration's
    AO uses, i.e. a correctly calibrated drive); speeds beyond ``max_rpm`` are clamped.
    ``monitor_volts_per_rpm`` scales the drive's analog speed-monitor output."""

    volts_per_rpm: float | None = None
    max_rpm: float = 1400.0
    accel_rpm_per_s: float = 150.0
    brake_rpm_per_s: float = 300.0
    monitor_volts_per_rpm: float = 0.01


class DriveModel:
    """Drum speed as a function of time, with setpoint changes taking effect at given times.

    Not thread-safe by itself: the simulated card serialises access.
    """

    def __init__(self, parameters: DriveParameters, volts_per_rpm: float) -> None:
        self.parameters = parameters
        self._volts_per_rpm = parameters.volts_per_rpm or volts_per_rpm
        # Segment: from time t0 at speed w0 (rad/s), heading for target (rad/s).
        self._t0 = 0.0
        self._w0 = 0.0
        self._target = 0.0
        self._setpoint_v = 0.0
        self._enabled = False

    @property
    def setpoint_v(self) -> float:
        return self._setpoint_v

    @property
    def enabled(self) -> bool:
        return self._enabled

    def _commanded(self) -> float:
        if not self._enabled:
            return 0.0
        rpm = min(max(self._setpoint_v / self._volts_per_rpm, 0.0), self.parameters.max_rpm)
        return rpm * RPM_TO_RAD_S

    def _rate(self, w_from: float, w_to: float) -> float:
        rpm_per_s = (
            self.parameters.accel_rpm_per_s if w_to > w_from else self.parameters.brake_rpm_per_s
        )
        return rpm_per_s * RPM_TO_RAD_S

    def command(self, time_s: float, *, setpoint_v: float, enabled: bool) -> None:
        """Apply new inputs from ``time_s`` on (not before the current segment's start)."""
        time_s = max(time_s, self._t0)
        self._w0 = float(self.omega_at(np.array([time_s]))[0])
        self._t0 = time_s
        self._setpoint_v = setpoint_v
        self._enabled = enabled
        self._target = self._commanded()

    def omega_at(self, times_s: FloatArray) -> FloatArray:
        """Drum speed (rad/s) at ``times_s``, all at or after the last command."""
        delta = self._target - self._w0
        if delta == 0.0:
            return np.full(times_s.shape, self._w0)
        reach = np.clip((times_s - self._t0) * self._rate(self._w0, self._target), 0.0, abs(delta))
        return self._w0 + math.copysign(1.0, delta) * reach
