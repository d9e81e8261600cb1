"""Spin-speed inputs ω(t): constant, a ramp profile, or a measured sequence.

The model needs ω at its output times only: between two output times the integrator takes ω as
linear in time, which gives the φ̈ term of the unbalance force exactly for piecewise-linear speeds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, TypeVar

import numpy as np
import numpy.typing as npt

from sim.parameters import ParameterError

FloatArray = npt.NDArray[np.float64]


# Beyond any washing machine's spin (they stop near 1 600 rpm) and beyond the small-motion model.
MAX_RPM = 5000.0


def _check_rpm(label: str, rpm: float) -> None:
    if not math.isfinite(rpm) or rpm < 0 or rpm > MAX_RPM:
        raise ParameterError(
            f"{label} = {rpm!r} rpm: must be a finite number from 0 to {MAX_RPM:g}"
        )


# The one conversion between rpm and rad/s of the project (the drive, the card, the session).
RAD_S_PER_RPM = 2.0 * math.pi / 60.0
RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)
_Speed = TypeVar("_Speed", float, FloatArray)


def rpm_to_rad_s(rpm: _Speed) -> _Speed:
    """rpm → rad/s, for a number or an array."""
    return rpm * RAD_S_PER_RPM


def rad_s_to_rpm(omega: _Speed) -> _Speed:
    """rad/s → rpm, for a number or an array."""
    return omega * RPM_PER_RAD_S


class SpinSpeed(Protocol):
    """A drum speed that can be evaluated at any times (s → rad/s)."""

    def omega_at(self, times_s: FloatArray) -> FloatArray: ...


@dataclass(frozen=True, slots=True)
class ConstantSpeed:
    """The paper's case: the drum at a steady speed from t = 0."""

    rpm: float

    def __post_init__(self) -> None:
        _check_rpm("spin speed", self.rpm)

    def omega_at(self, times_s: FloatArray) -> FloatArray:
        return np.full(np.shape(times_s), rpm_to_rad_s(self.rpm), dtype=np.float64)


@dataclass(frozen=True, slots=True)
class RampProfile:
    """Piecewise-linear speed through (time s, rpm) points; held at the last point afterwards.

    ``RampProfile.spin(800, ramp_s=5, hold_s=10)`` is a spin-up, a hold and a ramp down.
    """

    times_s: tuple[float, ...]
    rpm: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.times_s) != len(self.rpm) or len(self.times_s) < 1:
            raise ParameterError("speed profile: needs as many times as speeds, at least one point")
        values = np.asarray(self.times_s, dtype=float)
        speeds = np.asarray(self.rpm, dtype=float)
        if not (np.all(np.isfinite(values)) and np.all(np.isfinite(speeds))):
            raise ParameterError("speed profile: times and speeds must be finite numbers")
        if np.any(np.diff(values) <= 0):
            raise ParameterError(f"speed profile times {self.times_s}: must be strictly increasing")
        for value in speeds:
            _check_rpm("speed profile speed", float(value))

    @classmethod
    def spin(
        cls, rpm: float, ramp_s: float, hold_s: float, ramp_down_s: float | None = None
    ) -> RampProfile:
        down = ramp_s if ramp_down_s is None else ramp_down_s
        for name, value in (("ramp_s", ramp_s), ("hold_s", hold_s), ("ramp_down_s", down)):
            if not math.isfinite(value) or value <= 0:
                raise ParameterError(f"speed profile {name} = {value!r}: must be > 0 s")
        return cls(
            times_s=(0.0, ramp_s, ramp_s + hold_s, ramp_s + hold_s + down),
            rpm=(0.0, float(rpm), float(rpm), 0.0),
        )

    @property
    def duration_s(self) -> float:
        return self.times_s[-1]

    def rpm_at(self, times_s: FloatArray) -> FloatArray:
        return np.interp(times_s, self.times_s, self.rpm).astype(np.float64)

    def omega_at(self, times_s: FloatArray) -> FloatArray:
        return rpm_to_rad_s(self.rpm_at(times_s))


@dataclass(frozen=True, slots=True, eq=False)
class SampledSpeed:
    """A measured speed sequence (rad/s at given times), linearly interpolated."""

    sample_times_s: FloatArray
    omega_rad_s: FloatArray

    def __post_init__(self) -> None:
        if self.sample_times_s.shape != self.omega_rad_s.shape or self.sample_times_s.ndim != 1:
            raise ParameterError(
                "measured speed: times and speeds must be 1-D arrays of one length"
            )
        if self.sample_times_s.size == 0 or np.any(np.diff(self.sample_times_s) <= 0):
            raise ParameterError("measured speed: times must be non-empty and strictly increasing")
        if not np.all(np.isfinite(self.omega_rad_s)) or np.any(self.omega_rad_s < 0):
            raise ParameterError("measured speed: speeds must be finite and >= 0")
        if np.any(self.omega_rad_s > rpm_to_rad_s(MAX_RPM)):
            raise ParameterError(f"measured speed: above {MAX_RPM:g} rpm")

    def omega_at(self, times_s: FloatArray) -> FloatArray:
        return np.interp(times_s, self.sample_times_s, self.omega_rad_s).astype(np.float64)
