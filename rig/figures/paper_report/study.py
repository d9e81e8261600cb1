"""The paper's study run with our model: the θD sweep (Fig. 8), the configuration sweep (Fig. 11),
Table 2 and the whole-run traces the orbit figures need (Figs. 9, 10, 12, 13).

Computation only: nothing here draws or words anything, so ``findings`` and the tests can work on
a ``PaperStudy`` built from any numbers.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from rig.figures.paper_report.published import (
    PAPER_CONFIGURATIONS,
    PAPER_ORBIT_THETA_D_DEG,
    PAPER_RIG_CONFIGURATION,
    PAPER_RIG_THETA_D_DEG,
    PAPER_SPEEDS_RPM,
    PAPER_THETA_D_DEG,
    TABLE2_MEASURED_MM,
    TABLE2_PAPER_LINEAR_MM,
    TABLE2_PAPER_NONLINEAR_MM,
)
from rig.fit.table2 import CrossSpeedPrediction, both_ways
from sim import RigParameters, SteadyState, SweepCase, parse_configuration, run_sweep, simulate

FloatArray = npt.NDArray[np.float64]

MODEL_NAMES = ("paper linear", "paper nonlinear", "ours")
# The soft horizontal mode (≈0.5 Hz) needs a few seconds from rest to settle at θD = 33°.
SETTLED_DURATION_S = 5.0


@dataclass(frozen=True, slots=True)
class CaseKey:
    configuration: str
    theta_d_deg: float
    rpm: float

    @property
    def label(self) -> str:
        return f"{self.configuration} θD={self.theta_d_deg:g}° {self.rpm:g} rpm"


@dataclass(frozen=True, slots=True)
class StudySpec:
    """What to run. The defaults are the paper's whole study; tests pass a coarse grid."""

    duration_s: float = 10.0
    speeds_rpm: tuple[float, ...] = PAPER_SPEEDS_RPM
    theta_d_deg: tuple[float, ...] = PAPER_THETA_D_DEG
    configurations: tuple[str, ...] = PAPER_CONFIGURATIONS
    orbit_theta_d_deg: tuple[float, ...] = PAPER_ORBIT_THETA_D_DEG
    base: RigParameters = field(default_factory=RigParameters.paper_rig)
    workers: int | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ValueError(f"duration = {self.duration_s!r} s: must be a finite number > 0")
        if not self.speeds_rpm or not self.theta_d_deg or not self.configurations:
            raise ValueError("a study needs at least one speed, one θD and one configuration")
        for config in self.configurations:
            parse_configuration(config)

    def sweep_keys(self) -> list[CaseKey]:
        """Every steady-state case, each once: θD grid ∪ configuration grid ∪ Table 2's rig."""
        keys: list[CaseKey] = []
        for rpm in self.speeds_rpm:
            keys += [CaseKey(self.base.configuration, a, rpm) for a in self.theta_d_deg]
            keys += [CaseKey(c, self.base.theta_d_deg, rpm) for c in self.configurations]
            keys += [CaseKey(PAPER_RIG_CONFIGURATION, PAPER_RIG_THETA_D_DEG, rpm)]
        return list(dict.fromkeys(keys))

    def orbit_keys(self) -> list[CaseKey]:
        keys: list[CaseKey] = []
        for rpm in self.speeds_rpm:
            keys += [CaseKey(self.base.configuration, a, rpm) for a in self.orbit_theta_d_deg]
            keys += [CaseKey(c, self.base.theta_d_deg, rpm) for c in self.configurations]
        return list(dict.fromkeys(keys))

    @property
    def n_runs(self) -> int:
        return len(self.sweep_keys()) + len(self.orbit_keys())


@dataclass(frozen=True, slots=True, eq=False)
class OrbitTrace:
    """One run kept whole for an orbit figure, in mm."""

    key: CaseKey
    times_s: FloatArray
    x_mm: FloatArray
    y_mm: FloatArray
    phase_rad: FloatArray
    steady: SteadyState
    # Mean |piston speed| of one right and one left damper over the steady window ('R', 'L'):
    # dampers on one side share an axis, so they share a speed.
    mean_piston_speed_m_s: dict[str, float]

    def last_revolutions(self, count: int) -> slice:
        """Samples of the last ``count`` whole drum revolutions."""
        end_phase = float(self.phase_rad[-1])
        start = int(np.searchsorted(self.phase_rad, end_phase - 2 * math.pi * count))
        return slice(start, None)


@dataclass(frozen=True, slots=True)
class Table2Cell:
    rpm: float
    axis: str
    measured_mm: float
    model_mm: dict[str, float]  # MODEL_NAMES → amplitude

    def abs_error_mm(self, model: str) -> float:
        return abs(self.model_mm[model] - self.measured_mm)

    def pct_error(self, model: str) -> float:
        return 100.0 * self.abs_error_mm(model) / self.measured_mm


@dataclass(frozen=True, slots=True, eq=False)
class PaperStudy:
    spec: StudySpec
    steady: dict[CaseKey, SteadyState]
    orbits: dict[CaseKey, OrbitTrace]
    table2: tuple[Table2Cell, ...]
    elapsed_s: float
    # The unbalance radius fitted on one of Table 2's speeds, the other predicted with it (both
    # ways round), when the study runs both speeds.
    radius_cross_speed: tuple[CrossSpeedPrediction, ...] = ()

    @property
    def window_s(self) -> float:
        """The steady-state window every run's figures were taken over."""
        return next(iter(self.steady.values())).window_s

    @property
    def model_names(self) -> tuple[str, ...]:
        """The models Table 2 compares, in the order of its rows."""
        return tuple(self.table2[0].model_mm) if self.table2 else MODEL_NAMES

    def mae_pct(self, model: str) -> float:
        """Mean absolute percentage error against Table 2's measured amplitudes."""
        return float(np.mean([cell.pct_error(model) for cell in self.table2]))

    def mae_mm(self, model: str) -> float:
        return float(np.mean([cell.abs_error_mm(model) for cell in self.table2]))

    def theta_sweep(self, rpm: float) -> list[tuple[float, SteadyState]]:
        config = self.spec.base.configuration
        return [(a, self.steady[CaseKey(config, a, rpm)]) for a in self.spec.theta_d_deg]

    def configuration_sweep(self, rpm: float) -> list[tuple[str, SteadyState]]:
        angle = self.spec.base.theta_d_deg
        return [(c, self.steady[CaseKey(c, angle, rpm)]) for c in self.spec.configurations]


def table2_cells(
    steady: dict[CaseKey, SteadyState], speeds: Sequence[float]
) -> tuple[Table2Cell, ...]:
    """Table 2 with our amplitudes beside the paper's, for the speeds it has (600, 800 rpm)."""
    cells: list[Table2Cell] = []
    for rpm in speeds:
        if (rpm, "x") not in TABLE2_MEASURED_MM:
            continue
        ours = steady[CaseKey(PAPER_RIG_CONFIGURATION, PAPER_RIG_THETA_D_DEG, rpm)]
        for axis, amplitude_m in (("x", ours.amplitude_x_m), ("y", ours.amplitude_y_m)):
            cells.append(
                Table2Cell(
                    rpm=rpm,
                    axis=axis,
                    measured_mm=TABLE2_MEASURED_MM[(rpm, axis)],
                    model_mm={
                        "paper linear": TABLE2_PAPER_LINEAR_MM[(rpm, axis)],
                        "paper nonlinear": TABLE2_PAPER_NONLINEAR_MM[(rpm, axis)],
                        "ours": amplitude_m * 1e3,
                    },
                )
            )
    return tuple(cells)


def _orbit_trace(spec: StudySpec, key: CaseKey) -> OrbitTrace:
    params = spec.base.with_configuration(key.configuration, key.theta_d_deg)
    result = simulate(params, key.rpm, spec.duration_s)
    trace = result.trace
    window = trace.times_s >= trace.times_s[-1] - result.steady.window_s
    velocity = np.stack([trace.vx_m_s[window], trace.vy_m_s[window]], axis=1)
    piston = np.abs(velocity @ trace.damper_axes.T).mean(axis=0)
    sides = [d.side for d in params.dampers]
    mean_speed = {
        side: float(np.mean([v for v, s in zip(piston, sides, strict=True) if s == side]))
        if side in sides
        else math.nan
        for side in ("R", "L")
    }
    return OrbitTrace(
        key=key,
        times_s=trace.times_s.copy(),
        x_mm=trace.x_m * 1e3,
        y_mm=trace.y_m * 1e3,
        phase_rad=trace.phase_rad.copy(),
        steady=result.steady,
        mean_piston_speed_m_s=mean_speed,
    )


def run_paper_study(
    spec: StudySpec | None = None, *, on_done: Callable[[int], None] | None = None
) -> PaperStudy:
    """Run the study: ``on_done(n)`` after every n finished runs (for a progress bar)."""
    spec = spec or StudySpec()
    started = time.perf_counter()
    sweep_keys = spec.sweep_keys()
    cases = [
        SweepCase(
            spec.base.with_configuration(k.configuration, k.theta_d_deg),
            k.rpm,
            spec.duration_s,
            k.label,
        )
        for k in sweep_keys
    ]
    points = run_sweep(cases, workers=spec.workers, on_done=on_done)
    steady = {k: p.steady for k, p in zip(sweep_keys, points, strict=True)}

    # run_sweep keeps only the steady-state figures; the orbit figures need whole traces, so
    # these few runs go through simulate() directly, on the same number of threads.
    def orbit_run(key: CaseKey) -> OrbitTrace:
        orbit = _orbit_trace(spec, key)
        if on_done is not None:
            on_done(1)
        return orbit

    workers = spec.workers or os.cpu_count() or 1
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="paper-orbit") as pool:
        orbits = {o.key: o for o in pool.map(orbit_run, spec.orbit_keys())}
    return PaperStudy(
        spec=spec,
        steady=steady,
        orbits=orbits,
        table2=table2_cells(steady, spec.speeds_rpm),
        radius_cross_speed=_radius_cross_speed(spec),
        elapsed_s=time.perf_counter() - started,
    )


def _radius_cross_speed(spec: StudySpec) -> tuple[CrossSpeedPrediction, ...]:
    speeds = sorted({rpm for rpm, _ in TABLE2_MEASURED_MM})
    if len(speeds) != 2 or not all(rpm in spec.speeds_rpm for rpm in speeds):
        return ()
    rig = spec.base.with_configuration(PAPER_RIG_CONFIGURATION, PAPER_RIG_THETA_D_DEG)
    return both_ways(TABLE2_MEASURED_MM, (speeds[0], speeds[1]), rig, duration_s=spec.duration_s)


def n_dampers(configuration: str) -> int:
    n_right, n_left = parse_configuration(configuration)
    return n_right + n_left


__all__ = [
    "MODEL_NAMES",
    "SETTLED_DURATION_S",
    "CaseKey",
    "OrbitTrace",
    "PaperStudy",
    "StudySpec",
    "Table2Cell",
    "n_dampers",
    "run_paper_study",
    "table2_cells",
]
