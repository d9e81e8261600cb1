"""The comparison's summary: the revolutions of a window averaged (circular means for the angles),
as the table ``hwm acquire`` and ``hwm replay`` print (``Summary``, ``TABLE_HELP``)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from rig.analysis.revolution import ForceFigures, RevolutionFigures, error_pct
from rig.analysis.revolution_log import (
    ANGLE_COLUMNS,
    ANGLE_FIELDS,
    COLUMNS,
    FORCE_FIELDS,
    SUMMARY_COLUMNS,
    SUMMARY_FIELDS,
    RevolutionLog,
    row_of,
)

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Summary:
    """Means over ``revolutions`` consecutive revolutions from ``start_time_s`` to
    ``end_time_s``; ``steady`` says the stretch lasted at least the requested window (and, for
    a run's final summary, that it is a steady hold's: ``Comparison.final_summary``)."""

    revolutions: int
    start_time_s: float
    end_time_s: float
    steady: bool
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
    forces: tuple[ForceFigures, ...] = field(default=())

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def table(self) -> str:
        """A Table-2-like text table: amplitude measured vs model per axis, and the rest."""
        lines = [
            f"{'steady state' if self.steady else 'not steady'} at {self.speed_rpm:.0f} rpm, "
            f"{self.revolutions} revolutions ({self.start_time_s:.1f}–{self.end_time_s:.1f} s)",
            f"{'':24}{'measured':>10}{'model':>10}{'error %':>10}",
            f"{'amplitude x (mm)':24}{self.amplitude_x_measured_mm:10.3f}"
            f"{self.amplitude_x_model_mm:10.3f}{self.error_x_pct:10.1f}",
            f"{'amplitude y (mm)':24}{self.amplitude_y_measured_mm:10.3f}"
            f"{self.amplitude_y_model_mm:10.3f}{self.error_y_pct:10.1f}",
            f"{'phase lag x (deg)':24}{self.phase_lag_x_measured_deg:10.1f}"
            f"{self.phase_lag_x_model_deg:10.1f}",
            f"{'phase lag y (deg)':24}{self.phase_lag_y_measured_deg:10.1f}"
            f"{self.phase_lag_y_model_deg:10.1f}",
            f"{'energy per rev (J)':24}{self.energy_per_rev_measured_j:10.3f}"
            f"{self.energy_per_rev_model_j:10.3f}{self.energy_error_pct:10.1f}",
        ]
        for f in self.forces:
            lines.append(
                f"{f.channel + ' ampl. (N)':24}{f.amplitude_measured_n:10.2f}"
                f"{f.amplitude_model_n:10.2f}{f.error_pct:10.1f}"
            )
        lines.append(
            f"orbit: measured leads model by {self.orbit_phase_deg:.1f}°, RMS distance "
            f"{self.orbit_error_pct:.1f} % of the model's radius"
        )
        return "\n".join(lines)


# What the table of ``Summary.table`` shows, for the --help of the commands that print it. Kept
# beside the table so that a new row is explained where it is added.
TABLE_HELP = """\
the comparison printed at the end: measured beside the model, averaged over the
revolutions of the steady state (the hold at top speed)
  amplitude x, y (mm)     half the peak-to-peak displacement of the tub (the
                          paper's Table 2), horizontal x and vertical y
  phase lag x, y (deg)    how far the displacement lags the unbalance force
  energy per rev (J)      the energy the dampers dissipate in one revolution
                          (measured: damper cell forces times piston travel)
  <cell> ampl. (N)        half the peak-to-peak force of each load cell
  error %                 (model - measured) / measured x 100: negative when the
                          model is below the measurement
  orbit                   the tub's x-y path over a revolution: by how many
                          degrees the measured path leads the model's, and the
                          RMS distance between them as a % of the model's radius"""


def summarise(revs: Sequence[RevolutionFigures], window_s: float) -> Summary | None:
    """The means over ``revs`` (see ``Summary``); None when there are none."""
    if not revs:
        return None
    table = np.array([row_of(r) for r in revs], dtype=np.float64)
    return summary_of_rows(table, [(f.channel, f.kind) for f in revs[0].forces], window_s)


def summary_of(
    revolutions: Sequence[RevolutionFigures], indices: npt.NDArray[np.intp], window_s: float
) -> Summary | None:
    """``summarise`` of ``revolutions[i] for i in indices``: from a ``RevolutionLog``'s rows
    without a figures object per revolution."""
    if not indices.size:
        return None
    if isinstance(revolutions, RevolutionLog):
        return summary_of_rows(revolutions.rows(indices), revolutions.force_names, window_s)
    return summarise([revolutions[int(i)] for i in indices], window_s)


def _finite_means(table: FloatArray) -> FloatArray:
    """The mean of each column's finite values (NaN where there is none)."""
    finite = np.isfinite(table)
    counts = finite.sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(counts > 0, np.where(finite, table, 0.0).sum(axis=0) / counts, math.nan)


def _circular_means_deg(table: FloatArray) -> FloatArray:
    """The circular mean of each column's finite angles (deg, [0, 360); NaN where none)."""
    radians = np.radians(table)
    finite = np.isfinite(radians)
    counts = finite.sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        sines = np.where(finite, np.sin(radians), 0.0).sum(axis=0) / counts
        cosines = np.where(finite, np.cos(radians), 0.0).sum(axis=0) / counts
    return np.where(counts > 0, np.degrees(np.arctan2(sines, cosines)) % 360.0, math.nan)


def summary_of_rows(
    table: FloatArray, forces: Sequence[tuple[str, str]], window_s: float
) -> Summary:
    """``summarise`` of revolutions given as rows in ``RevolutionLog``'s layout."""
    m = dict(zip(SUMMARY_FIELDS, _finite_means(table[:, SUMMARY_COLUMNS]).tolist(), strict=True))
    angles = _circular_means_deg(table[:, ANGLE_COLUMNS]).tolist()
    m.update(zip(ANGLE_FIELDS, angles, strict=True))
    orbit_phase = m["orbit_phase_deg"]
    m["orbit_phase_deg"] = (
        (orbit_phase + 180.0) % 360.0 - 180.0 if math.isfinite(orbit_phase) else orbit_phase
    )
    force_means = table[:, len(COLUMNS) :].mean(axis=0).tolist()
    per = len(FORCE_FIELDS)
    figures = []
    for i, (name, kind) in enumerate(forces):
        meas, model, _, mean_meas, mean_model = force_means[i * per : (i + 1) * per]
        figures.append(
            ForceFigures(name, kind, meas, model, error_pct(model, meas), mean_meas, mean_model)
        )
    start = float(table[0, COLUMNS["end_time_s"]] - table[0, COLUMNS["duration_s"]])
    end = float(table[-1, COLUMNS["end_time_s"]])
    return Summary(
        revolutions=table.shape[0],
        start_time_s=start,
        end_time_s=end,
        steady=end - start >= 0.95 * window_s,
        speed_rpm=m["speed_rpm"],
        amplitude_x_measured_mm=m["amplitude_x_measured_mm"],
        amplitude_x_model_mm=m["amplitude_x_model_mm"],
        error_x_pct=error_pct(m["amplitude_x_model_mm"], m["amplitude_x_measured_mm"]),
        amplitude_y_measured_mm=m["amplitude_y_measured_mm"],
        amplitude_y_model_mm=m["amplitude_y_model_mm"],
        error_y_pct=error_pct(m["amplitude_y_model_mm"], m["amplitude_y_measured_mm"]),
        phase_lag_x_measured_deg=m["phase_lag_x_measured_deg"],
        phase_lag_x_model_deg=m["phase_lag_x_model_deg"],
        phase_lag_y_measured_deg=m["phase_lag_y_measured_deg"],
        phase_lag_y_model_deg=m["phase_lag_y_model_deg"],
        orbit_phase_deg=m["orbit_phase_deg"],
        orbit_error_pct=m["orbit_error_pct"],
        energy_per_rev_measured_j=m["energy_per_rev_measured_j"],
        energy_per_rev_model_j=m["energy_per_rev_model_j"],
        energy_error_pct=error_pct(m["energy_per_rev_model_j"], m["energy_per_rev_measured_j"]),
        forces=tuple(figures),
    )
