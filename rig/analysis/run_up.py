"""The run-up curve: the rising revolutions of a run, from the start to the first at its top
speed, in speed bins (``RUN_UP_BIN_RPM`` wide, centred on multiples of it), the means of each bin
(``run_up``, ``RunUpPoint``; ``binned_run_up`` from columns): the curve the session's results and
a recording keep, and the live window draws."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from rig.analysis.revolution import RevolutionFigures
from rig.analysis.revolution_log import RevolutionColumns

FloatArray = npt.NDArray[np.float64]
# The run-up curve's speed bins.
RUN_UP_BIN_RPM = 20.0


@dataclass(frozen=True, slots=True)
class RunUpPoint:
    """Amplitudes and energy per revolution, measured and model, averaged over the revolutions of
    one speed bin of the run-up (the revolutions up to the first at the run's top speed)."""

    speed_rpm: float
    revolutions: int
    amplitude_x_measured_mm: float
    amplitude_x_model_mm: float
    amplitude_y_measured_mm: float
    amplitude_y_model_mm: float
    energy_per_rev_measured_j: float
    energy_per_rev_model_j: float

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @staticmethod
    def from_columns(columns: Mapping[str, npt.NDArray[np.generic]]) -> tuple[RunUpPoint, ...]:
        """The curve a recording keeps (``Recording.run_up``: a column a field, a row a speed
        bin), point by point."""

        def at(name: str, i: int) -> float:
            return float(columns[name][i])

        return tuple(
            RunUpPoint(
                speed_rpm=at("speed_rpm", i),
                revolutions=int(columns["revolutions"][i]),
                amplitude_x_measured_mm=at("amplitude_x_measured_mm", i),
                amplitude_x_model_mm=at("amplitude_x_model_mm", i),
                amplitude_y_measured_mm=at("amplitude_y_measured_mm", i),
                amplitude_y_model_mm=at("amplitude_y_model_mm", i),
                energy_per_rev_measured_j=at("energy_per_rev_measured_j", i),
                energy_per_rev_model_j=at("energy_per_rev_model_j", i),
            )
            for i in range(len(columns["speed_rpm"]))
        )


RUN_UP_FIELDS = (
    "amplitude_x_measured_mm",
    "amplitude_x_model_mm",
    "amplitude_y_measured_mm",
    "amplitude_y_model_mm",
    "energy_per_rev_measured_j",
    "energy_per_rev_model_j",
)


def binned_run_up(
    speed_rpm: FloatArray, column: Callable[[str], FloatArray], bin_rpm: float = RUN_UP_BIN_RPM
) -> tuple[FloatArray, npt.NDArray[np.intp], dict[str, FloatArray]]:
    """The run-up curve from columns: every revolution's speed, and ``column(name)`` the
    revolutions' values of each of ``RUN_UP_FIELDS``. The revolutions from the start to the
    first at the top speed, binned by speed (``bin_rpm`` wide, centred on multiples of it);
    (the mean speed of each bin, its count of revolutions, the mean of each field's finite
    values in it), bins in speed order. The session's results and the live window both take
    it from here."""
    if speed_rpm.size == 0:
        return (
            np.empty(0),
            np.empty(0, dtype=np.intp),
            {name: np.empty(0) for name in RUN_UP_FIELDS},
        )
    speeds = speed_rpm[: int(np.argmax(speed_rpm)) + 1]  # the rising revolutions
    bins, which, counts = np.unique(
        np.round(speeds / bin_rpm), return_inverse=True, return_counts=True
    )

    def means(values: FloatArray) -> FloatArray:
        finite = np.isfinite(values)
        total = np.bincount(which, weights=np.where(finite, values, 0.0), minlength=bins.size)
        taken = np.bincount(which, weights=finite, minlength=bins.size)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(taken > 0, total / taken, math.nan)

    figures = {name: means(column(name)[: speeds.size]) for name in RUN_UP_FIELDS}
    return means(speeds), counts, figures


def run_up(
    revolutions: Sequence[RevolutionFigures], bin_rpm: float = RUN_UP_BIN_RPM
) -> list[RunUpPoint]:
    """The run-up curve of ``revolutions`` (``binned_run_up``), a point a speed bin."""
    if not revolutions:
        return []
    columns = RevolutionColumns(revolutions)
    speed, counts, figures = binned_run_up(columns.speed, columns.get, bin_rpm)
    return [
        RunUpPoint(
            speed_rpm=float(speed[i]),
            revolutions=int(counts[i]),
            **{name: float(values[i]) for name, values in figures.items()},
        )
        for i in range(speed.size)
    ]
