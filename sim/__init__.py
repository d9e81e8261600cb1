"""The 2-DOF tub model of the rig with the nonlinear friction-damper law (docs/model.md).

Pure: numpy, scipy and its own compiled kernel; it imports no other layer of the project.
``import sim`` does not load numba: the kernel loads with the first run (``sim/kernel_cache.py``).
"""

from sim.kernel_cache import KERNEL_CACHE_DIR, kernel_is_compiled
from sim.metrics import SteadyState, half_peak_to_peak, steady_state
from sim.model import LiveModel, SolverSettings, Trace, compile_kernel, output_every_for
from sim.parameters import (
    Damper,
    DamperLaw,
    ParameterError,
    RigParameters,
    canonical_configuration,
    dampers_for,
    parse_configuration,
)
from sim.run import SimulationResult, simulate
from sim.speed import (
    RAD_S_PER_RPM,
    RPM_PER_RAD_S,
    ConstantSpeed,
    RampProfile,
    SampledSpeed,
    SpinSpeed,
    rad_s_to_rpm,
    rpm_to_rad_s,
)
from sim.sweep import SweepCase, SweepPoint, grid_cases, run_sweep

__all__ = [
    "KERNEL_CACHE_DIR",
    "RAD_S_PER_RPM",
    "RPM_PER_RAD_S",
    "ConstantSpeed",
    "Damper",
    "DamperLaw",
    "LiveModel",
    "ParameterError",
    "RampProfile",
    "RigParameters",
    "SampledSpeed",
    "SimulationResult",
    "SolverSettings",
    "SpinSpeed",
    "SteadyState",
    "SweepCase",
    "SweepPoint",
    "Trace",
    "canonical_configuration",
    "compile_kernel",
    "dampers_for",
    "grid_cases",
    "half_peak_to_peak",
    "kernel_is_compiled",
    "output_every_for",
    "parse_configuration",
    "rad_s_to_rpm",
    "rpm_to_rad_s",
    "run_sweep",
    "simulate",
    "steady_state",
]
