"""The figures of one revolution of the drum, measured against the model (``RevolutionFigures``,
one ``ForceFigures`` a load cell), and the load cells they are computed for (``ForceChannel``).
``rig.analysis.comparison`` computes them block by block; the module docstring there says what
each figure means."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
TWO_PI = 2.0 * math.pi
ORBIT_POINTS = 64
# Revolutions slower than this (a stopped or crawling drum) give no figures.
MAX_REVOLUTION_S = 2.5


def error_pct(model: float, measured: float) -> float:
    return (model - measured) / measured * 100.0 if measured else math.nan


@dataclass(frozen=True, slots=True)
class ForceChannel:
    """A load cell and the kind of model force it is compared with; ``axis`` is the damper's
    axis (for the measured E_d), None for a spring."""

    name: str
    kind: Literal["spring", "damper"]
    axis: tuple[float, float] | None = None


@dataclass(frozen=True, slots=True)
class ForceFigures:
    channel: str
    kind: str
    amplitude_measured_n: float
    amplitude_model_n: float
    error_pct: float
    mean_measured_n: float
    mean_model_n: float


@dataclass(frozen=True, slots=True)
class RevolutionFigures:
    """One revolution's comparison (see the module doc); sample indices are [start, end)."""

    number: int
    start_index: int
    end_index: int
    end_time_s: float
    duration_s: float
    speed_rpm: float
    amplitude_x_measured_mm: float
    amplitude_x_model_mm: float
    error_x_pct: float
    amplitude_y_measured_mm: float
    amplitude_y_model_mm: float
    error_y_pct: float
    phase_lag_x_measured_deg: float
    phase_lag_x_model_deg: float
    phase_lag_y_measured_deg: float
    phase_lag_y_model_deg: float
    orbit_phase_deg: float
    orbit_error_pct: float
    energy_per_rev_measured_j: float
    energy_per_rev_model_j: float
    energy_error_pct: float
    forces: tuple[ForceFigures, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)
