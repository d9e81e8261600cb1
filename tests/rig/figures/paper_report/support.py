"""Studies built from chosen figures, so each finding is checked against a known answer."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rig.figures.paper_report.published import TABLE2_MEASURED_MM
from rig.figures.paper_report.study import CaseKey, OrbitTrace, PaperStudy, StudySpec, table2_cells
from sim import SteadyState


def figures(
    *,
    energy_j: float = 400.0,
    stable: bool = True,
    repeatability: float = 1e-4,
    amplitude_x_mm: float = 4.5,
    amplitude_y_mm: float = 5.0,
    max_piston_m_s: float = 0.4,
    beyond_fit_range: bool = False,
) -> SteadyState:
    """Steady-state figures with the given values (and harmless ones for the rest)."""
    return SteadyState(
        window_s=2.0,
        amplitude_x_m=amplitude_x_mm * 1e-3,
        amplitude_y_m=amplitude_y_mm * 1e-3,
        mean_x_m=0.0,
        mean_y_m=0.0,
        drift_x_m_s=0.0,
        drift_y_m_s=0.0,
        orbit_repeatability=repeatability if stable else max(repeatability, 0.03),
        revolutions=20,
        orbit_stable=stable,
        dissipated_energy_j=energy_j,
        dissipation_power_w=energy_j / 10.0,
        max_piston_speed_m_s=max_piston_m_s,
        beyond_fit_range=beyond_fit_range,
    )


def measured_amplitudes(key: CaseKey, scale: float = 1.0) -> SteadyState:
    """Figures whose amplitudes are Table 2's measured ones times ``scale``."""
    return figures(
        amplitude_x_mm=TABLE2_MEASURED_MM[(key.rpm, "x")] * scale,
        amplitude_y_mm=TABLE2_MEASURED_MM[(key.rpm, "y")] * scale,
    )


def orbit(
    key: CaseKey, right_m_s: float = 0.2, left_m_s: float = 0.2, radius_mm: float = 4.0
) -> OrbitTrace:
    """A 3 s orbit trace at 600 rpm: a circle of ``radius_mm`` over 30 revolutions."""
    times = np.linspace(0.0, 3.0, 3001)
    phase = 20 * np.pi * times
    return OrbitTrace(
        key=key,
        times_s=times,
        x_mm=radius_mm * np.cos(phase),
        y_mm=radius_mm * np.sin(phase),
        phase_rad=phase,
        steady=figures(),
        mean_piston_speed_m_s={"R": right_m_s, "L": left_m_s},
    )


def study_of(
    spec: StudySpec,
    steady_for: Callable[[CaseKey], SteadyState],
    orbits: dict[CaseKey, OrbitTrace] | None = None,
) -> PaperStudy:
    """The study ``spec`` describes, with ``steady_for(key)`` as every run's figures."""
    steady = {key: steady_for(key) for key in spec.sweep_keys()}
    return PaperStudy(
        spec=spec,
        steady=steady,
        orbits=orbits or {},
        table2=table2_cells(steady, spec.speeds_rpm),
        elapsed_s=0.0,
    )
