"""A whole run of the model: a spin speed, a duration, the trace and its steady-state figures."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.metrics import SteadyState, steady_state
from sim.model import LiveModel, SolverSettings, Trace
from sim.parameters import ParameterError, RigParameters
from sim.speed import ConstantSpeed, SpinSpeed

DEFAULT_OUTPUT_RATE_HZ = 1000.0


@dataclass(frozen=True, slots=True, eq=False)
class SimulationResult:
    params: RigParameters
    duration_s: float
    trace: Trace
    steady: SteadyState
    step_s: float


def _check_run(duration_s: float, output_rate_hz: float, window_s: float) -> None:
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ParameterError(f"duration = {duration_s!r} s: must be a finite number > 0")
    if duration_s > 3600:
        raise ParameterError(f"duration = {duration_s!r} s: at most 3600 s in one run")
    if not (math.isfinite(output_rate_hz) and output_rate_hz > 0):
        raise ParameterError(f"output rate = {output_rate_hz!r} Hz: must be > 0")
    if not (math.isfinite(window_s) and window_s > 0):
        raise ParameterError(f"steady-state window = {window_s!r} s: must be > 0")


def simulate(
    params: RigParameters | None = None,
    speed: SpinSpeed | float = 600.0,
    duration_s: float = 10.0,
    *,
    output_rate_hz: float = DEFAULT_OUTPUT_RATE_HZ,
    settings: SolverSettings | None = None,
    window_s: float = 2.0,
    initial_phase_rad: float = 0.0,
) -> SimulationResult:
    """Run the model from rest for ``duration_s``; ``speed`` is an rpm number or a SpinSpeed."""
    params = params or RigParameters()
    spin = ConstantSpeed(float(speed)) if isinstance(speed, int | float) else speed
    _check_run(duration_s, output_rate_hz, window_s)
    n_out = round(duration_s * output_rate_hz)
    times = np.arange(n_out + 1, dtype=np.float64) / output_rate_hz
    model = LiveModel(params, settings, initial_phase_rad=initial_phase_rad)
    trace = model.advance(times, spin.omega_at(times), dense=True)
    return SimulationResult(
        params=params,
        duration_s=duration_s,
        trace=trace,
        steady=steady_state(trace, min(window_s, duration_s)),
        step_s=model.step_s,
    )
