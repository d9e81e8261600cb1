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

# The dampers hold the tub when both its measured amplitudes (half the peak-to-peak, x and y)
# are under this, mm: the session's ``min_orbit_mm`` (its default here; the session passes its
# own), the orbit under which the LVDT speed estimate and the orbit figure take the tub for
# still. The simulated LVDTs' noise is 10 µm RMS an axis (a 1 ms average leaves 3 µm: a still
# tub's amplitude reads 0.01-0.02 mm); the DCT 1000A's linearity is ±0.125 mm. At 90 rpm the
# unbalance's 14 N is far within three dampers' static capacity (3 × 59 N): 0.04 mm measured.
STILL_ORBIT_MM = 0.3
HOLDING_NOTE = "dampers holding: a position, not a response"


@dataclass(frozen=True, slots=True)
class Summary:
    """Means over ``revolutions`` consecutive revolutions from ``start_time_s`` to
    ``end_time_s``; ``steady`` says the stretch lasted at least the requested window (and, for
    a run's final summary, that it is a steady hold's: ``Comparison.final_summary``).

    ``dampers_holding``: the measured amplitudes x and y are both under ``still_orbit_mm``;
    the tub stands (or creeps) where its dampers hold it, so what compares is its mean
    position, and the response's figures (every error %, the phase lags, the orbit's phase
    and distance) are NaN: percent errors of amplitudes near zero say nothing."""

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
    mean_x_measured_mm: float = math.nan
    mean_x_model_mm: float = math.nan
    mean_y_measured_mm: float = math.nan
    mean_y_model_mm: float = math.nan
    dampers_holding: bool = False
    still_orbit_mm: float = STILL_ORBIT_MM

    @property
    def model_holding(self) -> bool:
        """The model's amplitudes x and y both under ``still_orbit_mm`` as well."""
        return _under(self.amplitude_x_model_mm, self.amplitude_y_model_mm, self.still_orbit_mm)

    def holding_line(self) -> str:
        """ "dampers holding: ..." with what it was judged by, and whether the model holds the
        tub too (empty when the dampers do not hold it)."""
        if not self.dampers_holding:
            return ""
        if self.model_holding:
            model = "the model's too"
        else:
            largest = max(self.amplitude_x_model_mm, self.amplitude_y_model_mm)
            model = f"the model's tub moves: {largest:.3f} mm"
        return f"{HOLDING_NOTE} (measured amplitudes under {self.still_orbit_mm:g} mm; {model})"

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def table(self) -> str:
        """A Table-2-like text table: amplitude measured vs model per axis, mean position, and
        the rest; a tub the dampers hold says so, with its position and forces and no error %."""
        lines = [
            f"{'steady state' if self.steady else 'not steady'} at {self.speed_rpm:.0f} rpm, "
            f"{self.revolutions} revolutions ({self.start_time_s:.1f}–{self.end_time_s:.1f} s)",
        ]
        if self.dampers_holding:
            lines.append(self.holding_line())
        lines += [
            f"{'':24}{'measured':>10}{'model':>10}{'error %':>10}",
            f"{'amplitude x (mm)':24}{self.amplitude_x_measured_mm:10.3f}"
            f"{self.amplitude_x_model_mm:10.3f}{_pct(self.error_x_pct)}",
            f"{'amplitude y (mm)':24}{self.amplitude_y_measured_mm:10.3f}"
            f"{self.amplitude_y_model_mm:10.3f}{_pct(self.error_y_pct)}",
            f"{'mean position x (mm)':24}{_mm(self.mean_x_measured_mm)}{_mm(self.mean_x_model_mm)}",
            f"{'mean position y (mm)':24}{_mm(self.mean_y_measured_mm)}{_mm(self.mean_y_model_mm)}",
        ]
        if not self.dampers_holding:
            lines += [
                f"{'phase lag x (deg)':24}{self.phase_lag_x_measured_deg:10.1f}"
                f"{self.phase_lag_x_model_deg:10.1f}",
                f"{'phase lag y (deg)':24}{self.phase_lag_y_measured_deg:10.1f}"
                f"{self.phase_lag_y_model_deg:10.1f}",
            ]
        lines.append(
            f"{'energy per rev (J)':24}{self.energy_per_rev_measured_j:10.3f}"
            f"{self.energy_per_rev_model_j:10.3f}{_pct(self.energy_error_pct)}"
        )
        for f in self.forces:
            if self.dampers_holding:  # what holds the tub: each cell's mean force
                lines.append(
                    f"{f.channel + ' mean (N)':24}{f.mean_measured_n:10.2f}{f.mean_model_n:10.2f}"
                )
            lines.append(
                f"{f.channel + ' ampl. (N)':24}{f.amplitude_measured_n:10.2f}"
                f"{f.amplitude_model_n:10.2f}{_pct(f.error_pct)}"
            )
        if not self.dampers_holding:
            lines.append(
                f"orbit: measured leads model by {self.orbit_phase_deg:.1f}°, RMS distance "
                f"{self.orbit_error_pct:.1f} % of the model's radius"
            )
        return "\n".join(lines)


def _mm(value: float) -> str:
    """A position in the table's column, 3 decimals, never "-0.000"."""
    return f"{round(value, 3) + 0.0:10.3f}" if math.isfinite(value) else f"{'–':>10}"


def _pct(value: float) -> str:
    """An error % in the table's column: "–" where there is none (a tub the dampers hold)."""
    return f"{value:10.1f}" if math.isfinite(value) else f"{'–':>10}"


def _under(x_mm: float, y_mm: float, floor_mm: float) -> bool:
    """Both amplitudes known and under ``floor_mm``."""
    return math.isfinite(x_mm) and math.isfinite(y_mm) and max(x_mm, y_mm) < floor_mm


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
  mean position x, y (mm)  the tub's mean position over the revolutions (the
                          orbits are compared about their own centres, so a model
                          that sits off centre shows here)
  <cell> ampl. (N)        half the peak-to-peak force of each load cell
  <cell> mean (N)         each load cell's mean force (shown where the dampers
                          hold the tub: the force that holds it)
  error %                 (model - measured) / measured x 100: negative when the
                          model is below the measurement
  orbit                   the tub's x-y path over a revolution: by how many
                          degrees the measured path leads the model's, and the
                          RMS distance between them as a % of the model's radius
  dampers holding         the measured amplitudes x and y are both under the
                          session's min_orbit_mm (0.3 mm): the dampers hold the
                          tub, which has a position, not a response; no error %,
                          phase or orbit then, and each cell's mean force (N)"""


def summarise(
    revs: Sequence[RevolutionFigures], window_s: float, *, still_orbit_mm: float = STILL_ORBIT_MM
) -> Summary | None:
    """The means over ``revs`` (see ``Summary``); None when there are none."""
    if not revs:
        return None
    table = np.array([row_of(r) for r in revs], dtype=np.float64)
    forces = [(f.channel, f.kind) for f in revs[0].forces]
    return summary_of_rows(table, forces, window_s, still_orbit_mm=still_orbit_mm)


def summary_of(
    revolutions: Sequence[RevolutionFigures],
    indices: npt.NDArray[np.intp],
    window_s: float,
    *,
    still_orbit_mm: float = STILL_ORBIT_MM,
) -> Summary | None:
    """``summarise`` of ``revolutions[i] for i in indices``: from a ``RevolutionLog``'s rows
    without a figures object per revolution."""
    if not indices.size:
        return None
    if isinstance(revolutions, RevolutionLog):
        rows = revolutions.rows(indices)
        return summary_of_rows(
            rows, revolutions.force_names, window_s, still_orbit_mm=still_orbit_mm
        )
    chosen = [revolutions[int(i)] for i in indices]
    return summarise(chosen, window_s, still_orbit_mm=still_orbit_mm)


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
    table: FloatArray,
    forces: Sequence[tuple[str, str]],
    window_s: float,
    *,
    still_orbit_mm: float = STILL_ORBIT_MM,
) -> Summary:
    """``summarise`` of revolutions given as rows in ``RevolutionLog``'s layout; the dampers
    hold the tub when its measured amplitudes are under ``still_orbit_mm`` (``Summary``)."""
    m = dict(zip(SUMMARY_FIELDS, _finite_means(table[:, SUMMARY_COLUMNS]).tolist(), strict=True))
    angles = _circular_means_deg(table[:, ANGLE_COLUMNS]).tolist()
    m.update(zip(ANGLE_FIELDS, angles, strict=True))
    orbit_phase = m["orbit_phase_deg"]
    m["orbit_phase_deg"] = (
        (orbit_phase + 180.0) % 360.0 - 180.0 if math.isfinite(orbit_phase) else orbit_phase
    )
    force_means = table[:, len(COLUMNS) :].mean(axis=0).tolist()
    per = len(FORCE_FIELDS)
    holding = _under(m["amplitude_x_measured_mm"], m["amplitude_y_measured_mm"], still_orbit_mm)

    def error(model: float, measured: float) -> float:
        return math.nan if holding else error_pct(model, measured)

    if holding:  # a position, not a response: no phase to speak of
        for name in ANGLE_FIELDS:
            m[name] = math.nan
        m["orbit_error_pct"] = math.nan
    figures = []
    for i, (name, kind) in enumerate(forces):
        meas, model, _, mean_meas, mean_model = force_means[i * per : (i + 1) * per]
        figures.append(
            ForceFigures(name, kind, meas, model, error(model, meas), mean_meas, mean_model)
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
        error_x_pct=error(m["amplitude_x_model_mm"], m["amplitude_x_measured_mm"]),
        amplitude_y_measured_mm=m["amplitude_y_measured_mm"],
        amplitude_y_model_mm=m["amplitude_y_model_mm"],
        error_y_pct=error(m["amplitude_y_model_mm"], m["amplitude_y_measured_mm"]),
        phase_lag_x_measured_deg=m["phase_lag_x_measured_deg"],
        phase_lag_x_model_deg=m["phase_lag_x_model_deg"],
        phase_lag_y_measured_deg=m["phase_lag_y_measured_deg"],
        phase_lag_y_model_deg=m["phase_lag_y_model_deg"],
        orbit_phase_deg=m["orbit_phase_deg"],
        orbit_error_pct=m["orbit_error_pct"],
        energy_per_rev_measured_j=m["energy_per_rev_measured_j"],
        energy_per_rev_model_j=m["energy_per_rev_model_j"],
        energy_error_pct=error(m["energy_per_rev_model_j"], m["energy_per_rev_measured_j"]),
        forces=tuple(figures),
        mean_x_measured_mm=m["mean_x_measured_mm"],
        mean_x_model_mm=m["mean_x_model_mm"],
        mean_y_measured_mm=m["mean_y_measured_mm"],
        mean_y_model_mm=m["mean_y_model_mm"],
        dampers_holding=holding,
        still_orbit_mm=still_orbit_mm,
    )
