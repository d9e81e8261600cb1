"""The virtual motor drive: speed setpoint volts and enable line in, drum speed out.

A washing-machine drive ramps: it moves the drum speed toward the commanded speed at a limited
acceleration (and brakes at its own rate), and with the enable line off it commands zero. The speed
is piecewise linear in time, so it is evaluated exactly at any sample times, vectorised; each
command starts a new piece at the moment it was given.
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


@dataclass(frozen=True, slots=True)
class _Piece:
    """From ``t0`` at speed ``w0`` (rad/s), heading for ``target`` at ``rate`` (rad/s²)."""

    t0: float
    w0: float
    target: float
    rate: float

    def omega(self, times_s: FloatArray) -> FloatArray:
        delta = self.target - self.w0
        if delta == 0.0:
            return np.full(times_s.shape, self.w0)
        reach = np.clip((times_s - self.t0) * self.rate, 0.0, abs(delta))
        return self.w0 + math.copysign(1.0, delta) * reach


class DriveModel:
    """Drum speed as a function of time under a sequence of timed commands.

    Not thread-safe by itself: the simulated card serialises access.
    """

    def __init__(self, parameters: DriveParameters, volts_per_rpm: float) -> None:
        self.parameters = parameters
        self._volts_per_rpm = parameters.volts_per_rpm or volts_per_rpm
        self._pieces = [_Piece(0.0, 0.0, 0.0, 0.0)]
        self._setpoint_v = 0.0
        self._enabled = False

    @property
    def setpoint_v(self) -> float:
        return self._setpoint_v

    @property
    def enabled(self) -> bool:
        return self._enabled

    def command(self, time_s: float, *, setpoint_v: float, enabled: bool) -> None:
        """Apply new inputs from ``time_s`` on (never before the previous command)."""
        last = self._pieces[-1]
        time_s = max(time_s, last.t0)
        w0 = float(last.omega(np.array([time_s]))[0])
        self._setpoint_v = setpoint_v
        self._enabled = enabled
        target = 0.0
        if enabled:
            rpm = min(max(setpoint_v / self._volts_per_rpm, 0.0), self.parameters.max_rpm)
            target = rpm * RPM_TO_RAD_S
        p = self.parameters
        rate = (p.accel_rpm_per_s if target > w0 else p.brake_rpm_per_s) * RPM_TO_RAD_S
        self._pieces.append(_Piece(time_s, w0, target, rate))

    def omega_at(self, times_s: FloatArray) -> FloatArray:
        """Drum speed (rad/s) at increasing ``times_s``; pieces that end before ``times_s[0]``
        are forgotten, so later calls must not ask for earlier times."""
        starts = np.array([piece.t0 for piece in self._pieces])
        if times_s.size:
            keep = max(0, int(np.searchsorted(starts, times_s[0], side="right")) - 1)
            del self._pieces[:keep]
            starts = starts[keep:]
        if len(self._pieces) == 1:
            return self._pieces[0].omega(times_s)
        out = np.empty_like(times_s)
        bounds = np.searchsorted(times_s, starts[1:], side="left")
        for piece, lo, hi in zip(self._pieces, (0, *bounds), (*bounds, times_s.size), strict=True):
            out[lo:hi] = piece.omega(times_s[lo:hi])
        return out
