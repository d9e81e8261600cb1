"""Steady-state figures of a trace: amplitude, mean and drift, orbit repeatability, energy.

Orbit repeatability (the number MODEL.md asks for): split the window into whole revolutions of the
drum by its phase, sample each revolution's orbit at the same 64 phases, and take the RMS distance
between successive revolutions' orbits, averaged over the window, divided by the larger axis
amplitude. 0 is an orbit that repeats exactly; 0.05 means successive orbits sit 5 % of the
amplitude apart. Drift is the slope of the per-revolution mean position over the window.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import numpy.typing as npt

from sim.model import Trace

FloatArray = npt.NDArray[np.float64]

ORBIT_PHASES = 64
# An orbit is called stable when successive revolutions coincide to 2 % of the amplitude and the
# mean position moves by less than 2 % of the amplitude over the window.
STABLE_REPEATABILITY = 0.02
STABLE_DRIFT_FRACTION = 0.02


def _refined_extremum(values: FloatArray, largest: bool) -> float:
    """Peak of a sampled sine-like signal, refined by a parabola through the top three samples,
    so the amplitude does not depend on where the samples happen to fall."""
    index = int(np.argmax(values) if largest else np.argmin(values))
    peak = float(values[index])
    if 0 < index < values.size - 1:
        left, right = float(values[index - 1]), float(values[index + 1])
        curvature = left - 2.0 * peak + right
        if curvature != 0.0:
            offset = 0.5 * (left - right) / curvature
            if abs(offset) <= 1.0:
                peak = peak - 0.25 * (left - right) * offset
    return peak


def half_peak_to_peak(values: FloatArray) -> float:
    if values.size == 0:
        return math.nan
    return 0.5 * (_refined_extremum(values, True) - _refined_extremum(values, False))


def _revolution_orbits(phase: FloatArray, x: FloatArray, y: FloatArray) -> FloatArray:
    """(revolutions, 2, ORBIT_PHASES): each whole revolution's orbit at the same phases."""
    if phase.size < 2 or not np.all(np.diff(phase) > 0):
        return np.empty((0, 2, ORBIT_PHASES))
    first = math.ceil(phase[0] / (2 * math.pi))
    last = math.floor(phase[-1] / (2 * math.pi))
    if last - first < 1:
        return np.empty((0, 2, ORBIT_PHASES))
    grid = (
        2 * math.pi * np.arange(first, last)[:, None]
        + (2 * math.pi / ORBIT_PHASES) * np.arange(ORBIT_PHASES)[None, :]
    )
    return np.stack([np.interp(grid, phase, x), np.interp(grid, phase, y)], axis=1)


def _slope(t: FloatArray, values: FloatArray) -> float:
    """The least-squares line's slope through (t, values), written out: ``np.polyfit`` takes a
    LAPACK solve (and wakes BLAS's threads, whose spinning a run's CPU time counts) for it."""
    offsets = t - t.mean()
    return float(np.sum(offsets * (values - values.mean())) / np.sum(offsets * offsets))


@dataclass(frozen=True, slots=True)
class SteadyState:
    """Figures over the last ``window_s`` of a run, in SI units (see the module doc)."""

    window_s: float
    amplitude_x_m: float
    amplitude_y_m: float
    mean_x_m: float
    mean_y_m: float
    drift_x_m_s: float
    drift_y_m_s: float
    orbit_repeatability: float
    revolutions: int
    orbit_stable: bool
    dissipated_energy_j: float
    dissipation_power_w: float
    max_piston_speed_m_s: float
    beyond_fit_range: bool

    def as_dict(self) -> dict[str, float | int | bool]:
        return asdict(self)

    def report(self) -> dict[str, float | int | bool]:
        """The figures in the units the lab reads: mm, mm/s, J, W, m/s."""
        return {
            "amplitude_x_mm": self.amplitude_x_m * 1e3,
            "amplitude_y_mm": self.amplitude_y_m * 1e3,
            "mean_x_mm": self.mean_x_m * 1e3,
            "mean_y_mm": self.mean_y_m * 1e3,
            "drift_x_mm_s": self.drift_x_m_s * 1e3,
            "drift_y_mm_s": self.drift_y_m_s * 1e3,
            "orbit_repeatability": self.orbit_repeatability,
            "orbit_stable": self.orbit_stable,
            "revolutions_in_window": self.revolutions,
            "window_s": self.window_s,
            "dissipated_energy_j": self.dissipated_energy_j,
            "dissipation_power_w": self.dissipation_power_w,
            "max_piston_speed_m_s": self.max_piston_speed_m_s,
            "beyond_fit_range": self.beyond_fit_range,
        }


def steady_state(trace: Trace, window_s: float = 2.0) -> SteadyState:
    """Steady-state figures over the last ``window_s`` seconds of ``trace``."""
    times = trace.times_s
    if times.size == 0:
        raise ValueError("empty trace: nothing to measure")
    in_window = times >= times[-1] - window_s
    x = trace.x_m[in_window]
    y = trace.y_m[in_window]
    phase = trace.phase_rad[in_window]
    t = times[in_window]
    amp_x = half_peak_to_peak(x)
    amp_y = half_peak_to_peak(y)
    orbits = _revolution_orbits(phase, x, y)
    revolutions = int(orbits.shape[0])
    if revolutions >= 1:
        # Means over whole revolutions, so a part-revolution does not bias them.
        means = orbits.mean(axis=2)
        mean_x, mean_y = float(means[:, 0].mean()), float(means[:, 1].mean())
    else:
        mean_x, mean_y = float(x.mean()), float(y.mean())
    drift_x = drift_y = math.nan
    repeatability = math.nan
    if revolutions >= 2:
        centres = np.interp(
            2 * math.pi * (np.ceil(phase[0] / (2 * math.pi)) + np.arange(revolutions) + 0.5),
            phase,
            t,
        )
        drift_x = _slope(centres, means[:, 0])
        drift_y = _slope(centres, means[:, 1])
        steps = np.sqrt(np.mean(np.sum(np.diff(orbits, axis=0) ** 2, axis=1), axis=1))
        scale = max(amp_x, amp_y)
        repeatability = float(steps.mean() / scale) if scale > 0 else 0.0
    drift_span = max(abs(drift_x), abs(drift_y)) * window_s if revolutions >= 2 else math.nan
    stable = bool(
        revolutions >= 2
        and repeatability <= STABLE_REPEATABILITY
        and drift_span <= STABLE_DRIFT_FRACTION * max(amp_x, amp_y)
    )
    energy = trace.dissipated_energy_j
    span = float(t[-1] - t[0])
    power = float((energy[in_window][-1] - energy[in_window][0]) / span) if span > 0 else 0.0
    return SteadyState(
        window_s=window_s,
        amplitude_x_m=amp_x,
        amplitude_y_m=amp_y,
        mean_x_m=mean_x,
        mean_y_m=mean_y,
        drift_x_m_s=drift_x,
        drift_y_m_s=drift_y,
        orbit_repeatability=repeatability,
        revolutions=revolutions,
        orbit_stable=stable,
        dissipated_energy_j=float(energy[-1]),
        dissipation_power_w=power,
        max_piston_speed_m_s=trace.max_piston_speed_m_s,
        beyond_fit_range=trace.beyond_fit_range,
    )
