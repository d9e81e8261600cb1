"""One revolution's figures (``RevolutionFigures``) made up for the tests of what is computed
from them: the summary of a window, the holds of a run."""

from __future__ import annotations

from typing import Any

from rig.analysis.revolution import RevolutionFigures

RATE_HZ = 10_000.0


def revolution(
    number: int,
    start_index: int,
    end_index: int,
    *,
    speed_rpm: float,
    amplitude_x_mm: tuple[float, float],
    amplitude_y_mm: tuple[float, float],
    phase_lag_x_deg: tuple[float, float],
    phase_lag_y_deg: tuple[float, float],
    energy_per_rev_j: tuple[float, float],
    errors_pct: tuple[float, float, float],
    orbit: tuple[float, float],
    rate_hz: float = RATE_HZ,
    **more: Any,
) -> RevolutionFigures:
    """The revolution ``number`` over samples [``start_index``, ``end_index``) at ``rate_hz``;
    each pair is (measured, model); ``errors_pct`` is (x, y, energy), ``orbit`` (its phase in
    degrees, its error %); ``more``: the other fields (the forces, the mean positions)."""
    return RevolutionFigures(
        number=number,
        start_index=start_index,
        end_index=end_index,
        end_time_s=end_index / rate_hz,
        duration_s=(end_index - start_index) / rate_hz,
        speed_rpm=speed_rpm,
        amplitude_x_measured_mm=amplitude_x_mm[0],
        amplitude_x_model_mm=amplitude_x_mm[1],
        error_x_pct=errors_pct[0],
        amplitude_y_measured_mm=amplitude_y_mm[0],
        amplitude_y_model_mm=amplitude_y_mm[1],
        error_y_pct=errors_pct[1],
        phase_lag_x_measured_deg=phase_lag_x_deg[0],
        phase_lag_x_model_deg=phase_lag_x_deg[1],
        phase_lag_y_measured_deg=phase_lag_y_deg[0],
        phase_lag_y_model_deg=phase_lag_y_deg[1],
        orbit_phase_deg=orbit[0],
        orbit_error_pct=orbit[1],
        energy_per_rev_measured_j=energy_per_rev_j[0],
        energy_per_rev_model_j=energy_per_rev_j[1],
        energy_error_pct=errors_pct[2],
        **more,
    )
