"""How a washing-machine drive moves the drum: the commanded speed followed at a limited
acceleration (and braked at its own rate), zero with the enable line off.

The speed is piecewise linear in time, so it is evaluated exactly at any sample times,
vectorised; each command starts a new piece at the moment it was given. Two users, one law:
``DriveModel`` is the simulated card's motor (setpoint volts and enable line in, drum speed
out, in ``daq/simulated/``'s virtual rig); ``DriveFollower`` is where a real run's drive should
have taken the drum, the prior the session's speed estimate leans on (``rig/session/control.py``,
``DriveRamp``: the ramp rates a rig file gives).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class DriveRamp:
    """How a drive moves the drum toward a commanded speed: at ``accel_rpm_per_s`` when speeding
    up, at ``brake_rpm_per_s`` when slowing down, then it holds. The one ramp of the project:
    the simulated drive (``DriveModel``) moves the virtual drum along it and the session's prior
    (``DriveFollower``) expects the real drum along it."""

    accel_rpm_per_s: float = 150.0
    brake_rpm_per_s: float = 300.0

    def rate_rpm_per_s(self, from_rpm: float, to_rpm: float) -> float:
        return self.accel_rpm_per_s if to_rpm > from_rpm else self.brake_rpm_per_s

    def path(self, from_rpm: float, to_rpm: float, elapsed_s: FloatArray) -> FloatArray:
        """The speed (rpm) ``elapsed_s`` after leaving ``from_rpm`` for ``to_rpm`` (negative
        elapsed times are the start)."""
        delta = to_rpm - from_rpm
        if delta == 0.0:
            return np.full(np.shape(elapsed_s), from_rpm, dtype=np.float64)
        rate = self.rate_rpm_per_s(from_rpm, to_rpm)
        reach = np.clip(np.asarray(elapsed_s, dtype=np.float64) * rate, 0.0, abs(delta))
        return from_rpm + math.copysign(1.0, delta) * reach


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

    @property
    def ramp(self) -> DriveRamp:
        return DriveRamp(self.accel_rpm_per_s, self.brake_rpm_per_s)


@dataclass(frozen=True, slots=True)
class _Piece:
    """From ``t0`` at ``rpm0``, heading for ``target_rpm`` along the drive's ramp."""

    t0: float
    rpm0: float
    target_rpm: float

    def rpm(self, ramp: DriveRamp, times_s: FloatArray) -> FloatArray:
        return ramp.path(self.rpm0, self.target_rpm, times_s - self.t0)


class DriveModel:
    """Drum speed as a function of time under a sequence of timed commands.

    Not thread-safe by itself: the simulated card serialises access.
    """

    def __init__(self, parameters: DriveParameters, volts_per_rpm: float) -> None:
        self.parameters = parameters
        self._ramp = parameters.ramp
        self._volts_per_rpm = parameters.volts_per_rpm or volts_per_rpm
        self._pieces = [_Piece(0.0, 0.0, 0.0)]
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
        rpm0 = float(last.rpm(self._ramp, np.array([time_s]))[0])
        self._setpoint_v = setpoint_v
        self._enabled = enabled
        target = 0.0
        if enabled:
            target = min(max(setpoint_v / self._volts_per_rpm, 0.0), self.parameters.max_rpm)
        self._pieces.append(_Piece(time_s, rpm0, target))

    def omega_at(self, times_s: FloatArray) -> FloatArray:
        """Drum speed (rad/s) at increasing ``times_s`` (``rpm_at`` in rad/s)."""
        # Imported here: the simulated drive runs only with the simulated card, which loads the
        # model anyway, and ``daq`` itself must load no model (the NI path does not need it).
        from sim import rpm_to_rad_s

        return rpm_to_rad_s(self.rpm_at(times_s))

    def rpm_at(self, times_s: FloatArray) -> FloatArray:
        """Drum speed (rpm) at increasing ``times_s``; pieces that end before ``times_s[0]``
        are forgotten, so later calls must not ask for earlier times."""
        starts = np.array([piece.t0 for piece in self._pieces])
        if times_s.size:
            keep = max(0, int(np.searchsorted(starts, times_s[0], side="right")) - 1)
            del self._pieces[:keep]
            starts = starts[keep:]
        if len(self._pieces) == 1:
            return self._pieces[0].rpm(self._ramp, times_s)
        out = np.empty_like(times_s)
        bounds = np.searchsorted(times_s, starts[1:], side="left")
        for piece, lo, hi in zip(self._pieces, (0, *bounds), (*bounds, times_s.size), strict=True):
            out[lo:hi] = piece.rpm(self._ramp, times_s[lo:hi])
        return out


class DriveFollower:
    """The drum speed a drive reaches following a setpoint along its ``DriveRamp``, sample by
    sample: ``follow`` takes the setpoint in force at each sample (rpm) and returns the speed at
    each sample, continuing from the previous call; a setpoint held over a stretch is followed
    in one vectorised step."""

    def __init__(self, sample_rate_hz: float, ramp: DriveRamp) -> None:
        self._dt = 1.0 / float(sample_rate_hz)
        self.ramp = ramp
        self.rpm = 0.0  # the speed at the next sample

    def follow(self, setpoint_rpm: FloatArray) -> FloatArray:
        n = setpoint_rpm.size
        out = np.empty(n)
        bounds = (0, *(np.flatnonzero(np.diff(setpoint_rpm)) + 1).tolist(), n)
        w = self.rpm
        for lo, hi in itertools.pairwise(bounds):
            if hi <= lo:
                continue
            target = float(setpoint_rpm[lo])
            path = self.ramp.path(w, target, np.arange(hi - lo + 1, dtype=np.float64) * self._dt)
            out[lo:hi] = path[:-1]
            w = float(path[-1])
        self.rpm = w
        return out
