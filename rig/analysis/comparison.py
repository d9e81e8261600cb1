"""Measured vs model, per revolution of the drum and as a running summary.

The session hands every block's measured and model signals (SI units) with the model's unbalance
phase φ, which it keeps aligned with the rig (rig/session.py). A revolution is one turn of φ
(φ from 2πk to 2π(k+1)); for each one this module reports:

- amplitude per axis, half the peak-to-peak as in the paper's Table 2, measured and model, and
  the error (model − measured) / measured in %. Measured signals are smoothed by a 1 ms moving
  average first, so the LVDT noise does not inflate their peaks;
- phase lag per axis: how far the displacement's once-per-revolution component lags the
  unbalance force's component on that axis (x behind cos φ, y behind sin φ), in degrees in
  [0, 360), measured and model. Both use the model's φ as the drum angle: the rig has no angle
  reference of its own, so φ is the model's, aligned so that the two orbits coincide on average.
  The difference between the measured and model lags is therefore the per-axis part of the
  mismatch; ``orbit_phase_deg`` is what remains of the common part, the angle by which the
  measured orbit leads the model's in that revolution (≈ 0 once the alignment has settled);
- orbit error: RMS distance between the measured and model orbits / the model's RMS radius, %;
- spring and damper forces: amplitude (half peak-to-peak) and mean of every load cell against
  the model's force for the same spring or damper (the means differ by the spring preload when
  the spring cells are tared to zero at rest);
- energy per revolution (``energy_per_rev_*_j``), the energy the dampers dissipate in the
  revolution, J (a model run alone reports ``dissipated_energy_j``, over the whole run): model
  from its own integral;
  measured as Σ_j ∫ F_j d(e_j·u), the damper cells' forces times the piston displacement along
  each damper's axis from the LVDTs (trapezoidal rule).

All the revolutions a block completes are computed at once (``rig.analysis.segments``: reductions
over consecutive revolutions of one buffer), so a long block costs no Python work per revolution.

The running summary averages the revolutions of the last ``steady_window_s`` at the current speed;
the final summary does the same over the end of the longest steady-speed stretch of the run (the
hold at top speed of a spin profile): the paper's steady-state comparison.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Literal, overload

import numpy as np
import numpy.typing as npt

from rig.analysis import segments
from sim import rad_s_to_rpm

FloatArray = npt.NDArray[np.float64]
TWO_PI = 2.0 * math.pi
ORBIT_POINTS = 64
# Revolutions slower than this (a stopped or crawling drum) give no figures.
MAX_REVOLUTION_S = 2.5
# Consecutive revolutions within this fraction of the stretch's median speed are "steady".
STEADY_SPEED_TOLERANCE = 0.015


def _pct(model: float, measured: float) -> float:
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


_SUMMARY_FIELDS = (
    "speed_rpm",
    "amplitude_x_measured_mm",
    "amplitude_x_model_mm",
    "amplitude_y_measured_mm",
    "amplitude_y_model_mm",
    "phase_lag_x_measured_deg",
    "phase_lag_x_model_deg",
    "phase_lag_y_measured_deg",
    "phase_lag_y_model_deg",
    "orbit_phase_deg",
    "orbit_error_pct",
    "energy_per_rev_measured_j",
    "energy_per_rev_model_j",
)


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
    table = np.array([_row_of(r) for r in revs], dtype=np.float64)
    return _summary_of_rows(table, [(f.channel, f.kind) for f in revs[0].forces], window_s)


def _summary_of(
    revolutions: Sequence[RevolutionFigures], indices: npt.NDArray[np.intp], window_s: float
) -> Summary | None:
    """``summarise`` of ``revolutions[i] for i in indices``: from a ``RevolutionLog``'s rows
    without a figures object per revolution."""
    if not indices.size:
        return None
    if isinstance(revolutions, RevolutionLog):
        return _summary_of_rows(revolutions.rows(indices), revolutions.force_names, window_s)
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


def _summary_of_rows(
    table: FloatArray, forces: Sequence[tuple[str, str]], window_s: float
) -> Summary:
    """``summarise`` of revolutions given as rows in ``RevolutionLog``'s layout."""
    m = dict(zip(_SUMMARY_FIELDS, _finite_means(table[:, _SUMMARY_COLUMNS]).tolist(), strict=True))
    angles = _circular_means_deg(table[:, _ANGLE_COLUMNS]).tolist()
    m.update(zip(_ANGLE_FIELDS, angles, strict=True))
    orbit_phase = m["orbit_phase_deg"]
    m["orbit_phase_deg"] = (
        (orbit_phase + 180.0) % 360.0 - 180.0 if math.isfinite(orbit_phase) else orbit_phase
    )
    force_means = table[:, len(_COLUMNS) :].mean(axis=0).tolist()
    per = len(_FORCE_FIELDS)
    figures = []
    for i, (name, kind) in enumerate(forces):
        meas, model, _, mean_meas, mean_model = force_means[i * per : (i + 1) * per]
        figures.append(
            ForceFigures(name, kind, meas, model, _pct(model, meas), mean_meas, mean_model)
        )
    start = float(table[0, _COLUMNS["end_time_s"]] - table[0, _COLUMNS["duration_s"]])
    end = float(table[-1, _COLUMNS["end_time_s"]])
    return Summary(
        revolutions=table.shape[0],
        start_time_s=start,
        end_time_s=end,
        steady=end - start >= 0.95 * window_s,
        speed_rpm=m["speed_rpm"],
        amplitude_x_measured_mm=m["amplitude_x_measured_mm"],
        amplitude_x_model_mm=m["amplitude_x_model_mm"],
        error_x_pct=_pct(m["amplitude_x_model_mm"], m["amplitude_x_measured_mm"]),
        amplitude_y_measured_mm=m["amplitude_y_measured_mm"],
        amplitude_y_model_mm=m["amplitude_y_model_mm"],
        error_y_pct=_pct(m["amplitude_y_model_mm"], m["amplitude_y_measured_mm"]),
        phase_lag_x_measured_deg=m["phase_lag_x_measured_deg"],
        phase_lag_x_model_deg=m["phase_lag_x_model_deg"],
        phase_lag_y_measured_deg=m["phase_lag_y_measured_deg"],
        phase_lag_y_model_deg=m["phase_lag_y_model_deg"],
        orbit_phase_deg=m["orbit_phase_deg"],
        orbit_error_pct=m["orbit_error_pct"],
        energy_per_rev_measured_j=m["energy_per_rev_measured_j"],
        energy_per_rev_model_j=m["energy_per_rev_model_j"],
        energy_error_pct=_pct(m["energy_per_rev_model_j"], m["energy_per_rev_measured_j"]),
        forces=tuple(figures),
    )


# A steady hold: at least this fast, as long as the steady window, and not a slow ramp (its
# speed's trend over the hold within the steady tolerance of its median: ``_drift_rpm``).
HOLD_MIN_RPM = 60.0
# ... and its revolutions within the steady tolerance of its median, but for as many as the
# merging of stretches lets through (two that strayed between stretches) or a tenth of them:
# the top of a slow ramp up and down has no trend, but spans the tolerance several times.
HOLD_STRAYS = 2
HOLD_STRAY_FRACTION = 0.1
# A stretch that followed a slow ramp is cut again against the median of each piece's first
# revolutions (``_anchored_pieces``).
HOLD_ANCHOR_REVOLUTIONS = 5
# A hold like that but shorter than the steady window is reported as not compared
# (``find_short_holds``) once it lasts this fraction of the window and this many revolutions.
# Measured on the simulated card: the top of a profile that ramps up to 1000 rpm and straight
# down again at 50-100 rpm/s stays within the tolerance for 0.55-0.73 s (9-12 revolutions, a
# trend of 0.4-1.3 %: no ramp by the drift rule); a hold the profile gives 1 s or more lasts
# 1.05-1.5 s on the drum. Revolutions do not tell the two apart, time does. Three revolutions at
# least: with fewer the drift rule has no revolution between its first and last third.
SHORT_HOLD_MIN_WINDOW_FRACTION = 0.5
SHORT_HOLD_MIN_REVOLUTIONS = 3
# The run-up curve's speed bins.
RUN_UP_BIN_RPM = 20.0


@dataclass(frozen=True, slots=True)
class Hold:
    """One steady hold of a run: ``start_time_s`` to ``end_time_s``, ``revolutions`` turns at a
    median ``speed_rpm``; ``figures`` compares its last steady window, as the run's summary."""

    speed_rpm: float
    start_time_s: float
    end_time_s: float
    revolutions: int
    figures: Summary

    @property
    def duration_s(self) -> float:
        return self.end_time_s - self.start_time_s

    def as_dict(self) -> dict[str, Any]:
        """The hold (``speed_rpm``, ``start_time_s``, ``end_time_s``, ``revolutions``,
        ``duration_s``) and the summary's figures over its compared window (``window_*``)."""
        figures = self.figures.as_dict()
        out: dict[str, Any] = {
            "speed_rpm": self.speed_rpm,
            "start_time_s": self.start_time_s,
            "end_time_s": self.end_time_s,
            "duration_s": self.duration_s,
            "revolutions": self.revolutions,
            "window_start_time_s": figures.pop("start_time_s"),
            "window_end_time_s": figures.pop("end_time_s"),
            "window_revolutions": figures.pop("revolutions"),
            "window_speed_rpm": figures.pop("speed_rpm"),
        }
        out.update(figures)
        return out

    def table(self) -> str:
        return (
            f"hold at {self.speed_rpm:.0f} rpm, {self.start_time_s:.1f}–{self.end_time_s:.1f} s "
            f"({self.duration_s:.1f} s, {self.revolutions} revolutions); compared: "
            + self.figures.table()
        )


@dataclass(frozen=True, slots=True)
class ShortHold:
    """A steady hold too short to compare (``find_short_holds``): ``revolutions`` turns at a
    median ``speed_rpm`` from ``start_time_s`` to ``end_time_s``; ``reason`` says why it was not
    compared."""

    speed_rpm: float
    start_time_s: float
    end_time_s: float
    revolutions: int
    reason: str

    @property
    def duration_s(self) -> float:
        return self.end_time_s - self.start_time_s

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def line(self) -> str:
        """One line for the text result, e.g. "hold at 800 rpm, 1.5 s (t 6.1–7.6 s): not
        compared, shorter than the 2.0 s steady window"."""
        return (
            f"hold at {self.speed_rpm:.0f} rpm, {self.duration_s:.1f} s "
            f"(t {self.start_time_s:.1f}–{self.end_time_s:.1f} s): not compared, {self.reason}"
        )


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


def revolution_column(revolutions: Sequence[RevolutionFigures], name: str) -> FloatArray:
    """One field of every revolution (``RevolutionLog.column``'s names), as an array: from a
    ``RevolutionLog`` without making a figures object per revolution."""
    if isinstance(revolutions, RevolutionLog):
        return revolutions.column(name)
    return np.array([getattr(r, name) for r in revolutions], dtype=np.float64)


class _Columns:
    """The numbers of a run's revolutions that holds and stretches are found by, as arrays
    (taken from a ``RevolutionLog`` without making a figures object per revolution)."""

    def __init__(self, revolutions: Sequence[RevolutionFigures]) -> None:
        def get(name: str) -> FloatArray:
            return revolution_column(revolutions, name)

        self.get = get
        self.speed = get("speed_rpm")
        self.start_index = get("start_index")
        self.end_index = get("end_index")
        self.start_time = get("end_time_s") - get("duration_s")
        self.end_time = get("end_time_s")


def _median(values: Sequence[float]) -> float:
    """``np.median`` of a few numbers (the same value), without numpy's overhead per call."""
    ordered = sorted(values)
    half = len(ordered) // 2
    return ordered[half] if len(ordered) % 2 else (ordered[half - 1] + ordered[half]) / 2


def _steady_bounds(columns: _Columns) -> list[tuple[int, int]]:
    """``steady_stretches`` as [first, stop) index ranges."""
    speed = columns.speed.tolist()
    starts = columns.start_index.tolist()
    ends = columns.end_index.tolist()
    out: list[tuple[int, int]] = []
    first = 0
    for i in range(1, len(speed)):
        reference = _median(speed[max(first, i - 20) : i])
        contiguous = starts[i] == ends[i - 1]
        if contiguous and abs(speed[i] - reference) <= STEADY_SPEED_TOLERANCE * reference:
            continue
        out.append((first, i))
        first = i
    if speed:
        out.append((first, len(speed)))
    return out


def steady_stretches(revolutions: Sequence[RevolutionFigures]) -> list[list[RevolutionFigures]]:
    """Consecutive revolutions at a steady speed (within the tolerance of the median of the
    stretch's last 20)."""
    return [list(revolutions[a:b]) for a, b in _steady_bounds(_Columns(revolutions))]


def tail_window(revs: Sequence[RevolutionFigures], window_s: float) -> list[RevolutionFigures]:
    """The revolutions of the last ``window_s`` of ``revs`` (one steady stretch)."""
    if not revs:
        return []
    end = revs[-1].end_time_s
    return [r for r in revs if r.end_time_s - r.duration_s >= end - window_s - 1e-9]


def _tail_window_of(columns: _Columns, a: int, b: int, window_s: float) -> npt.NDArray[np.intp]:
    """``tail_window`` of the stretch of revolutions [a, b): their indices."""
    keep = columns.start_time[a:b] >= columns.end_time[b - 1] - window_s - 1e-9
    return a + np.flatnonzero(keep)


def _merged_bounds(columns: _Columns) -> list[tuple[int, int]]:
    """Steady stretches, with stretches at the same speed joined across up to two revolutions
    that strayed (a revolution's mean speed jitters by about a percent with the speed estimate
    and the phase lock; one that strays a little further does not end a hold)."""
    speed = columns.speed.tolist()
    out: list[list[int]] = []
    between: list[int] = []  # the revolutions that strayed, since the last stretch
    for a, b in _steady_bounds(columns):
        if out and b - a <= 2 and len(between) + b - a <= 2:
            between.extend(range(a, b))
            continue
        if out:
            last_a, last_b = out[-1]
            reference = _median(speed[max(last_a, last_b - 20) : last_b])
            here = _median(speed[a : min(b, a + 20)])
            near = all(
                abs(speed[i] - reference) <= 3 * STEADY_SPEED_TOLERANCE * reference for i in between
            )
            if near and abs(here - reference) <= STEADY_SPEED_TOLERANCE * reference:
                out[-1][1] = b  # the revolutions between and this stretch follow it
                between = []
                continue
            out.extend([i, i + 1] for i in between)
            between = []
        out.append([a, b])
    out.extend([i, i + 1] for i in between)
    return [(a, b) for a, b in out]


def _drift_rpm(speeds: Sequence[float], times_s: Sequence[float], duration_s: float) -> float:
    """How much the speed changes over ``duration_s`` along the line through the medians of
    the first and the last third of the revolutions (speed and mid time of each): a trend a
    stray revolution does not move, as it would move a least-squares line."""
    k = max(1, len(speeds) // 3)
    dt = _median(times_s[-k:]) - _median(times_s[:k])
    if dt <= 0.0:
        return 0.0
    return (_median(speeds[-k:]) - _median(speeds[:k])) / dt * duration_s


def _strayed(speeds: Sequence[float], median: float) -> int:
    """How many of ``speeds`` lie further than the steady tolerance from ``median``."""
    band = STEADY_SPEED_TOLERANCE * median
    return sum(abs(v - median) > band for v in speeds)


def _too_spread(speeds: Sequence[float]) -> bool:
    """More revolutions than a hold lets stray lie outside the tolerance of their median."""
    allowed = max(HOLD_STRAYS, HOLD_STRAY_FRACTION * len(speeds))
    return _strayed(speeds, _median(speeds)) > allowed


def _anchored_pieces(speed: Sequence[float], a: int, b: int) -> list[tuple[int, int]]:
    """A stretch too spread for a hold (it followed a slow ramp: its reference is the median
    of its last revolutions) cut where a revolution strays the tolerance from the median of
    its piece's first ``HOLD_ANCHOR_REVOLUTIONS``, each piece with the revolutions at its ends
    that lie outside half the tolerance of the piece's median left out: a hold the ramp led
    into is one of the pieces, and a ramp's pieces keep its trend."""
    cuts: list[tuple[int, int]] = []
    first = a
    for i in range(a + 1, b):
        anchor = _median(speed[first : min(first + HOLD_ANCHOR_REVOLUTIONS, i)])
        if abs(speed[i] - anchor) > STEADY_SPEED_TOLERANCE * anchor:
            cuts.append((first, i))
            first = i
    cuts.append((first, b))
    out: list[tuple[int, int]] = []
    for lo, hi in cuts:
        median = _median(speed[lo:hi])
        # Half the tolerance: the ramp's revolutions on either side of a hold it led into go,
        # and both sides alike (one side's longer tail would read as a trend).
        band = 0.5 * STEADY_SPEED_TOLERANCE * median
        while lo < hi and abs(speed[lo] - median) > band:
            lo += 1
        while hi > lo and abs(speed[hi - 1] - median) > band:
            hi -= 1
        if hi > lo:
            out.append((lo, hi))
    return out


def _hold_candidates(columns: _Columns) -> list[tuple[int, int, float]]:
    """``_merged_bounds``, with a stretch too spread for a hold cut into anchored pieces; each
    with the trend it may have, as a fraction of its speed. A slow ramp's anchored piece spans
    about the tolerance, so its trend is about the tolerance too: among them a hold is told by
    a trend within half of it (a hold's is a few tenths of a percent)."""
    speed = columns.speed.tolist()
    out: list[tuple[int, int, float]] = []
    for a, b in _merged_bounds(columns):
        if _too_spread(speed[a:b]):
            out.extend(
                (lo, hi, 0.5 * STEADY_SPEED_TOLERANCE) for lo, hi in _anchored_pieces(speed, a, b)
            )
        else:
            out.append((a, b, STEADY_SPEED_TOLERANCE))
    return out


def _held_stretches(columns: _Columns, min_s: float) -> list[tuple[int, int, float, float, float]]:
    """The stretches of ``_merged_bounds`` at ``HOLD_MIN_RPM`` or faster, lasting ``min_s`` or
    more and not a slow ramp, in time order: (first, stop, median speed, start and end time)."""
    out: list[tuple[int, int, float, float, float]] = []
    for a, b, trend_allowed in _hold_candidates(columns):
        speeds = columns.speed[a:b].tolist()
        median = _median(speeds)
        start = float(columns.start_time[a])
        end = float(columns.end_time[b - 1])
        if median < HOLD_MIN_RPM or end - start < min_s:
            continue
        # A ramp slower than a stretch's tolerance is cut into stretches that each change the
        # speed by about twice the tolerance (a stretch ends once a revolution strays the
        # tolerance from the median of the last 20): their trend, not their ends, tells them
        # from a hold, whose trend stays well within the tolerance.
        middles = (columns.start_time[a:b] + columns.end_time[a:b]) / 2
        drift = _drift_rpm(speeds, middles.tolist(), end - start)
        if abs(drift) > trend_allowed * median:
            continue
        # The top of a slow ramp up and down has no trend between its thirds, but its speed
        # spans the tolerance several times over: a hold keeps its revolutions, all but a few
        # that strayed, within the tolerance of its own median.
        if _too_spread(speeds):
            continue
        out.append((a, b, median, start, end))
    return out


def _long_enough(steady_window_s: float) -> float:
    """How long a stretch must last to be compared: the window, less the part of a revolution
    that straddles the window's start."""
    return 0.95 * steady_window_s


def find_holds(revolutions: Sequence[RevolutionFigures], steady_window_s: float) -> list[Hold]:
    """Every steady hold of a run, in time order: consecutive revolutions at one speed (within
    ``STEADY_SPEED_TOLERANCE`` of its median; up to two revolutions that strayed do not end it),
    at ``HOLD_MIN_RPM`` or faster, lasting at least ``steady_window_s`` and not a slow ramp;
    each compared over its last ``steady_window_s``. Works on any revolutions: a live run's, or
    a replay's (``Session.revolutions()``)."""
    out: list[Hold] = []
    columns = _Columns(revolutions)
    for a, b, median, start, end in _held_stretches(columns, _long_enough(steady_window_s)):
        figures = _summary_of(
            revolutions, _tail_window_of(columns, a, b, steady_window_s), steady_window_s
        )
        if figures is not None:
            # The hold lasted the steady window even when the revolutions of its last window
            # cover a little less of it (one that straddles the window's start is left out).
            figures = dataclasses.replace(figures, steady=True)
            out.append(Hold(median, start, end, b - a, figures))
    return out


def find_short_holds(
    revolutions: Sequence[RevolutionFigures], steady_window_s: float
) -> list[ShortHold]:
    """The holds ``find_holds`` leaves out only for being shorter than ``steady_window_s``, in
    time order: steady, at ``HOLD_MIN_RPM`` or faster, not a slow ramp, lasting at least
    ``SHORT_HOLD_MIN_WINDOW_FRACTION`` of the window and ``SHORT_HOLD_MIN_REVOLUTIONS``
    revolutions (shorter is the top of a ramp up and down as often as a hold)."""
    columns = _Columns(revolutions)
    long_enough = _long_enough(steady_window_s)
    # "2.0 s" as the rig file's window usually reads, but all of a window such as 2.25 s.
    window = (
        f"{steady_window_s:.1f}" if (steady_window_s * 10).is_integer() else f"{steady_window_s:g}"
    )
    reason = f"shorter than the {window} s steady window"
    floor = SHORT_HOLD_MIN_WINDOW_FRACTION * steady_window_s
    return [
        ShortHold(median, start, end, b - a, reason)
        for a, b, median, start, end in _held_stretches(columns, floor)
        if end - start < long_enough and b - a >= SHORT_HOLD_MIN_REVOLUTIONS
    ]


def longest_hold(holds: Sequence[Hold]) -> Hold | None:
    """The hold with the most revolutions (ties: the later): the run's summary."""
    if not holds:
        return None
    return max(reversed(holds), key=lambda h: h.revolutions)


_RUN_UP_FIELDS = (
    "amplitude_x_measured_mm",
    "amplitude_x_model_mm",
    "amplitude_y_measured_mm",
    "amplitude_y_model_mm",
    "energy_per_rev_measured_j",
    "energy_per_rev_model_j",
)


def run_up(
    revolutions: Sequence[RevolutionFigures], bin_rpm: float = RUN_UP_BIN_RPM
) -> list[RunUpPoint]:
    """The run-up curve: the revolutions from the start to the first at the run's top speed,
    binned by speed (``bin_rpm`` wide, centred on multiples of it), means of each bin (of its
    finite values)."""
    if not revolutions:
        return []
    columns = _Columns(revolutions)
    speeds = columns.speed[: int(np.argmax(columns.speed)) + 1]  # the rising revolutions
    bins, which, counts = np.unique(
        np.round(speeds / bin_rpm), return_inverse=True, return_counts=True
    )

    def means(values: FloatArray) -> FloatArray:
        finite = np.isfinite(values)
        total = np.bincount(which, weights=np.where(finite, values, 0.0), minlength=bins.size)
        taken = np.bincount(which, weights=finite, minlength=bins.size)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(taken > 0, total / taken, math.nan)

    figures = {name: means(columns.get(name)[: speeds.size]) for name in _RUN_UP_FIELDS}
    speed = means(speeds)
    return [
        RunUpPoint(
            speed_rpm=float(speed[i]),
            revolutions=int(counts[i]),
            **{name: float(values[i]) for name, values in figures.items()},
        )
        for i in range(bins.size)
    ]


_REVOLUTION_FIELDS = (
    "end_time_s",
    "duration_s",
    "speed_rpm",
    "amplitude_x_measured_mm",
    "amplitude_x_model_mm",
    "error_x_pct",
    "amplitude_y_measured_mm",
    "amplitude_y_model_mm",
    "error_y_pct",
    "phase_lag_x_measured_deg",
    "phase_lag_x_model_deg",
    "phase_lag_y_measured_deg",
    "phase_lag_y_model_deg",
    "orbit_phase_deg",
    "orbit_error_pct",
    "energy_per_rev_measured_j",
    "energy_per_rev_model_j",
    "energy_error_pct",
)
_FORCE_FIELDS = (
    "amplitude_measured_n",
    "amplitude_model_n",
    "error_pct",
    "mean_measured_n",
    "mean_model_n",
)
_LOG_CHUNK = 1024
_ANGLE_FIELDS = (
    "phase_lag_x_measured_deg",
    "phase_lag_x_model_deg",
    "phase_lag_y_measured_deg",
    "phase_lag_y_model_deg",
    "orbit_phase_deg",
)


def _row_of(rev: RevolutionFigures) -> list[float]:
    """A revolution as a row of numbers in ``RevolutionLog``'s layout."""
    row = [float(rev.number), float(rev.start_index), float(rev.end_index)]
    row.extend(getattr(rev, name) for name in _REVOLUTION_FIELDS)
    for f in rev.forces:
        row.extend(getattr(f, name) for name in _FORCE_FIELDS)
    return row


_COLUMNS = {
    name: i for i, name in enumerate(("number", "start_index", "end_index", *_REVOLUTION_FIELDS))
}
_SUMMARY_COLUMNS = [_COLUMNS[name] for name in _SUMMARY_FIELDS]
_ANGLE_COLUMNS = [_COLUMNS[name] for name in _ANGLE_FIELDS]


class RevolutionLog(Sequence[RevolutionFigures]):
    """Every revolution of a run, kept as rows of numbers (376 bytes a revolution with five
    load cells, not the ~2 kB of the figures' objects: a ten-minute run at full speed stays
    within a few MB) and handed out as ``RevolutionFigures``, exactly as they were added.
    Appended to by one thread; indexing and ``len`` are safe from others."""

    def __init__(self, forces: Sequence[ForceChannel]) -> None:
        self._forces = tuple(forces)
        self.width = 3 + len(_REVOLUTION_FIELDS) + len(_FORCE_FIELDS) * len(self._forces)
        self._chunks: list[FloatArray] = []
        self._count = 0

    @property
    def force_names(self) -> list[tuple[str, str]]:
        """(name, kind) of every load cell, in the rows' order."""
        return [(f.name, f.kind) for f in self._forces]

    def append(self, rev: RevolutionFigures) -> None:
        self._add(np.array([_row_of(rev)], dtype=np.float64))

    def extend(self, revs: Sequence[RevolutionFigures]) -> None:
        for rev in revs:
            self.append(rev)

    def extend_rows(self, table: FloatArray) -> list[RevolutionFigures]:
        """Add revolutions given as rows of numbers (number, start and end index, then the
        figures in the log's order); returns them as ``RevolutionFigures``."""
        self._add(table)
        return [self._figures(values) for values in table.tolist()]

    def _add(self, table: FloatArray) -> None:
        count, done = self._count, 0
        while done < table.shape[0]:
            chunk, at = divmod(count + done, _LOG_CHUNK)
            if chunk == len(self._chunks):
                self._chunks.append(np.empty((_LOG_CHUNK, self.width)))
            take = min(table.shape[0] - done, _LOG_CHUNK - at)
            self._chunks[chunk][at : at + take] = table[done : done + take]
            done += take
        self._count = count + done  # after the rows are written: readers see whole rows

    def __len__(self) -> int:
        return self._count

    def column(self, name: str, since: int = 0) -> FloatArray:
        """One field of every revolution from ``since`` on, in order: ``number``,
        ``start_index``, ``end_index`` or one of ``RevolutionFigures``' figures."""
        index = _COLUMNS[name]
        count = self._count
        first = since // _LOG_CHUNK
        parts = [chunk[:, index] for chunk in self._chunks[first : -(-count // _LOG_CHUNK)]]
        if not parts:
            return np.empty(0)
        return np.concatenate(parts)[since - first * _LOG_CHUNK : count - first * _LOG_CHUNK]

    def rows_since(self, since: int) -> FloatArray:
        """The revolutions from ``since`` on as rows of numbers (a view when they lie in one
        chunk; do not write to it)."""
        count = self._count
        first, last = since // _LOG_CHUNK, max(since, count - 1) // _LOG_CHUNK
        if since >= count:
            return np.empty((0, self.width))
        if first == last:
            return self._chunks[first][since - first * _LOG_CHUNK : count - first * _LOG_CHUNK]
        head = self._chunks[first][since - first * _LOG_CHUNK :]
        tail = self._chunks[last][: count - last * _LOG_CHUNK]
        return np.concatenate([head, *self._chunks[first + 1 : last], tail])

    def rows(self, indices: npt.NDArray[np.intp]) -> FloatArray:
        """The revolutions at ``indices`` as rows of numbers (a copy)."""
        chunk, at = np.divmod(indices, _LOG_CHUNK)
        if indices.size and chunk[0] == chunk[-1]:
            return self._chunks[int(chunk[0])][at]
        return np.array([self._chunks[c][a] for c, a in zip(chunk, at, strict=True)])

    def _figures(self, values: list[float]) -> RevolutionFigures:
        n = len(_REVOLUTION_FIELDS)
        width = len(_FORCE_FIELDS)
        forces = tuple(
            ForceFigures(fc.name, fc.kind, *values[3 + n + k * width : 3 + n + (k + 1) * width])
            for k, fc in enumerate(self._forces)
        )
        return RevolutionFigures(
            number=int(values[0]),
            start_index=int(values[1]),
            end_index=int(values[2]),
            forces=forces,
            **dict(zip(_REVOLUTION_FIELDS, values[3 : 3 + n], strict=True)),
        )

    def _row(self, i: int) -> RevolutionFigures:
        chunk, at = divmod(i, _LOG_CHUNK)
        return self._figures(self._chunks[chunk][at].tolist())

    @overload
    def __getitem__(self, index: int) -> RevolutionFigures: ...

    @overload
    def __getitem__(self, index: slice) -> list[RevolutionFigures]: ...

    def __getitem__(self, index: int | slice) -> RevolutionFigures | list[RevolutionFigures]:
        count = self._count
        if isinstance(index, slice):
            return [self._row(i) for i in range(*index.indices(count))]
        if index < 0:
            index += count
        if not 0 <= index < count:
            raise IndexError("revolution index out of range")
        return self._row(index)


class _Smoother:
    """Causal moving average over ``width`` samples, carried across blocks.

    A block's rows are written once, after the ``width − 1`` samples carried from the block
    before, into a work buffer that is reused from block to block; the average is the difference
    of that buffer's cumulative sums ``width`` apart. The sums start again at every block (from
    the carried samples), so no sum grows over the run and rounding does not build up; the
    result is the direct formula's, mean(v[i − width + 1 .. i]) (fewer samples at the start)."""

    def __init__(self, rows: int, width: int) -> None:
        self.width = width
        self._rows = rows
        self._used = 0  # columns of _work the last block filled, the carried ones included
        self._work = np.zeros((rows, 0))  # the carried samples, then the block's
        self._sums = np.zeros((rows, 1))  # 0, then the cumulative sums of _work

    def __call__(
        self, parts: Sequence[FloatArray], out: FloatArray, picks: slice | None = None
    ) -> FloatArray:
        """Add a block given as consecutive rows in ``parts`` (1-d arrays are one row each);
        write the average at every sample of it, or only at ``picks``, into ``out``. Returns the
        block's rows as given, a view that is valid until the next call."""
        n = parts[0].shape[-1]
        width = self.width
        # The samples the first averages need from the blocks before, to the front.
        carried = min(width - 1, self._used)
        if carried and self._used > carried:
            self._work[:, :carried] = self._work[:, self._used - carried : self._used]
        used = carried + n
        self._used = used
        if self._work.shape[1] < used:
            work = np.empty((self._rows, max(used, 2 * self._work.shape[1])))
            work[:, :carried] = self._work[:, :carried]
            self._work = work
            self._sums = np.zeros((self._rows, work.shape[1] + 1))
        block = self._work[:, carried:used]
        row = 0
        for part in parts:
            rows = 1 if part.ndim == 1 else part.shape[0]
            block[row : row + rows] = part
            row += rows
        if width <= 1:
            out[...] = block if picks is None else block[:, picks]
            return block
        sums = self._sums[:, : used + 1]
        np.cumsum(self._work[:, :used], axis=1, out=sums[:, 1:])
        if carried == width - 1:  # a whole window behind every sample: slices, no gathering
            high = sums[:, width:]
            low = sums[:, :n]
            if picks is not None:
                high, low = high[:, picks], low[:, picks]
            np.subtract(high, low, out=out)
            out /= width
        else:
            ends = np.arange(carried + 1, used + 1)
            if picks is not None:
                ends = ends[picks]
            counts = np.minimum(ends, width)
            np.divide(sums[:, ends] - sums[:, ends - counts], counts, out=out)
        return block


class _PendingRevolution:
    """The columns of the revolution under way and of the block being added after them, in one
    buffer that grows in place: a block's columns are written once, where they stay until their
    revolution closes (its figures are computed from a view), so the revolution under way is
    not copied again at every block; only the columns after the last revolution a block closes
    move to the front."""

    def __init__(self, rows: int) -> None:
        self._buffer = np.empty((rows, 0))
        self.held = 0  # columns in use
        self.start_index = 0  # the acquisition index of the revolution's first sample

    def extend(self, n: int) -> FloatArray:
        """``n`` more columns after the held ones (a view, to be filled), now held too."""
        used = self.held + n
        if used > self._buffer.shape[1]:
            grown = np.empty((self._buffer.shape[0], max(used, 2 * self._buffer.shape[1], 64)))
            grown[:, : self.held] = self._buffer[:, : self.held]
            self._buffer = grown
        new = self._buffer[:, self.held : used]
        self.held = used
        return new

    def columns(self) -> FloatArray:
        """The held columns (a view, valid until the next ``extend`` or ``keep_from``)."""
        return self._buffer[:, : self.held]

    def keep_from(self, column: int) -> None:
        """Drop the held columns before ``column``; the rest move to the front."""
        rest = self.held - column
        if rest and column:
            self._buffer[:, :rest] = self._buffer[:, column : self.held]
        self.held = rest


_ROLES = ("measured", "model")


class _Layout:
    """Where a revolution's figures come from (rows of the buffer the revolutions are cut
    from) and go (columns of the log's rows), so that all revolutions' figures are written in
    a few array operations. The buffer's rows: the phase, ω, the measured and the model
    energy, then x, y and the load cells measured, the same smoothed (amplitudes are taken of
    these), then x, y and the load cells of the model: rows that are used together are
    neighbours, and are taken as slices."""

    PHASE, OMEGA, ENERGY_MEASURED, ENERGY_MODEL = range(4)
    ENERGY = slice(2, 4)
    X_MEASURED, Y_MEASURED = 4, 5

    def __init__(self, n_forces: int) -> None:
        def force(i: int, name: str) -> int:
            return len(_COLUMNS) + i * len(_FORCE_FIELDS) + _FORCE_FIELDS.index(name)

        def indices(values: Iterable[int]) -> npt.NDArray[np.intp]:
            return np.array(list(values), dtype=np.intp)

        nf = n_forces
        forces = range(nf)
        self.rows = 10 + 3 * nf
        self.raw = slice(4, 6 + nf)  # x, y, load cells as measured
        self.raw_forces = slice(6, 6 + nf)
        self.smoothed = slice(6 + nf, 8 + 2 * nf)  # x, y, load cells, smoothed
        self.model = slice(8 + 2 * nf, 10 + 3 * nf)  # x, y, load cells of the model
        self.model_forces = slice(10 + 2 * nf, 10 + 3 * nf)
        self.model_force_rows = range(10 + 2 * nf, 10 + 3 * nf)
        self.x_model, self.y_model = 8 + 2 * nf, 9 + 2 * nf
        self.amplitudes = slice(6 + nf, 10 + 3 * nf)  # smoothed then model
        self.amplitude_scale = np.array(([1e3] * 2 + [1.0] * nf) * 2)[:, None]  # m → mm
        # x and y measured, x and y model.
        self.displacements = indices([4, 5, self.x_model, self.y_model])
        self.orbit_rows = indices([self.PHASE, *self.displacements])
        # The lags are of x behind cos φ and of y behind sin φ = cos(φ − π/2).
        self.lag_quarters = np.array([0.0, math.pi / 2, 0.0, math.pi / 2])[:, None]
        self.lag_columns = indices(
            _COLUMNS[f"phase_lag_{axis}_{role}_deg"] for role in _ROLES for axis in "xy"
        )
        self.end_time = _COLUMNS["end_time_s"]
        self.duration = _COLUMNS["duration_s"]
        self.speed = _COLUMNS["speed_rpm"]
        self.orbit_phase = _COLUMNS["orbit_phase_deg"]
        self.orbit_error = _COLUMNS["orbit_error_pct"]
        # Measured, model and error %: x, y, every load cell, then the energy per revolution.
        self.measured_columns, self.model_columns = (
            indices(
                [
                    _COLUMNS[f"amplitude_x_{role}_mm"],
                    _COLUMNS[f"amplitude_y_{role}_mm"],
                    *(force(i, f"amplitude_{role}_n") for i in forces),
                    _COLUMNS[f"energy_per_rev_{role}_j"],
                ]
            )
            for role in _ROLES
        )
        self.error_columns = indices(
            [
                _COLUMNS["error_x_pct"],
                _COLUMNS["error_y_pct"],
                *(force(i, "error_pct") for i in forces),
                _COLUMNS["energy_error_pct"],
            ]
        )
        self.mean_measured_columns = indices(force(i, "mean_measured_n") for i in forces)
        self.mean_model_columns = indices(force(i, "mean_model_n") for i in forces)


class Comparison:
    """Cuts the stream into revolutions and computes their figures (not thread-safe: the session
    thread owns it; others read ``revolutions`` copies through the session's snapshot).

    ``stride`` > 1 computes the figures from every ``stride``-th sample (on the acquisition's
    sample grid) after the full-rate work that needs every sample (the 1 ms moving average, the
    measured E_d's integral): at a card's full rate the revolution's figures then cost what they
    cost at 10 kS/s, which resolves the orbit as well (sim.output_every_for)."""

    def __init__(
        self,
        sample_rate_hz: float,
        forces: Sequence[ForceChannel] = (),
        *,
        steady_window_s: float = 2.0,
        stride: int = 1,
    ) -> None:
        if stride < 1:
            raise ValueError(f"stride must be >= 1, got {stride}")
        self.stride = stride
        self.rate = float(sample_rate_hz)
        self.forces = tuple(forces)
        self.steady_window_s = steady_window_s
        n_forces = len(self.forces)
        self._layout = _Layout(n_forces)
        self._smooth = _Smoother(2 + n_forces, max(1, round(self.rate / 1000.0)))
        self._pending = _PendingRevolution(self._layout.rows)
        self._revolution_k: int | None = None
        self._energy_measured = 0.0
        dampers = [i for i, f in enumerate(self.forces) if f.kind == "damper" and f.axis]
        self._damper_rows = dampers
        axes = np.array([self.forces[i].axis for i in dampers], dtype=np.float64).reshape(-1, 2)
        self._damper_axes = (axes[:, 0:1], axes[:, 1:2])
        # The piston positions and damper forces, the previous block's last sample first
        # (column 0; none before the first block), reused from block to block.
        self._pistons = np.empty((len(dampers), 0))
        self._damper_forces = np.empty((len(dampers), 0))
        self._started = False
        self.revolutions = RevolutionLog(self.forces)
        self._running: tuple[int, Summary | None] | None = None
        self._holds: tuple[int, tuple[Hold, ...]] | None = None
        self._short_holds: tuple[int, tuple[ShortHold, ...]] | None = None
        self._last_orbit: tuple[FloatArray, tuple[FloatArray, FloatArray]] | None = None
        self._last_orbit_rows: FloatArray | None = None
        self.skipped_revolutions = 0

    @property
    def dissipated_energy_measured_j(self) -> float:
        """The energy the compared dampers dissipated since the start, measured (J)."""
        return self._energy_measured

    def _measured_energy(
        self, x: FloatArray, y: FloatArray, forces: FloatArray, out: FloatArray
    ) -> None:
        """The measured dissipated energy since the start at each sample (J), into ``out``."""
        n = x.size
        if not self._damper_rows:
            out[...] = self._energy_measured
            return
        if self._pistons.shape[1] < n + 1:
            pistons = np.empty((len(self._damper_rows), n + 1))
            damper_forces = np.empty_like(pistons)
            if self._started:
                pistons[:, 0] = self._pistons[:, 0]
                damper_forces[:, 0] = self._damper_forces[:, 0]
            self._pistons, self._damper_forces = pistons, damper_forces
        u = self._pistons[:, : n + 1]
        f = self._damper_forces[:, : n + 1]
        ax, ay = self._damper_axes
        np.multiply(ax, x, out=u[:, 1:])
        u[:, 1:] += ay * y
        f[:, 1:] = forces[self._damper_rows]
        if not self._started:  # the first sample has no interval before it
            self._started = True
            u[:, 0], f[:, 0] = u[:, 1], f[:, 1]
        # Trapezoids: ½ (F[i−1] + F[i]) (u[i] − u[i−1]), summed over the dampers.
        work = f[:, 1:] + f[:, :-1]
        work *= np.subtract(u[:, 1:], u[:, :-1])
        increments = np.add.reduce(work, axis=0)
        increments *= 0.5
        np.cumsum(increments, out=out)
        out += self._energy_measured
        self._energy_measured = float(out[-1])
        u[:, 0], f[:, 0] = u[:, n], f[:, n]

    def update(
        self,
        first_index: int,
        phase_rad: FloatArray,
        omega_rad_s: FloatArray,
        x_m: FloatArray,
        y_m: FloatArray,
        model_x_m: FloatArray,
        model_y_m: FloatArray,
        model_energy_j: FloatArray,
        forces_n: FloatArray,
        model_forces_n: FloatArray | Sequence[FloatArray],
    ) -> list[RevolutionFigures]:
        """Add one block; return the revolutions it completed. ``forces_n`` is
        (len(forces), n) in the order of ``forces``, ``model_forces_n`` the same or its rows."""
        n_samples = phase_rad.size
        if n_samples == 0:
            return []
        stride = self.stride
        start = (-first_index) % stride  # the first sample of the block on the stride's grid
        picks = slice(start, None, stride)
        n = len(range(start, n_samples, stride))
        at = self._layout
        # The block's columns go after the revolution under way's, in one buffer that the
        # revolutions are then cut from as views.
        pending = self._pending
        held = pending.held
        data = pending.extend(n)
        if stride == 1:
            raw = self._smooth((x_m, y_m, forces_n), data[at.smoothed])
            data[at.raw] = raw
            self._measured_energy(x_m, y_m, forces_n, data[at.ENERGY_MEASURED])
        else:
            full_rate = self._smooth((x_m, y_m, forces_n), data[at.smoothed], picks)
            data[at.raw] = full_rate[:, picks]
            energy = np.empty(n_samples)
            self._measured_energy(x_m, y_m, forces_n, energy)
            data[at.ENERGY_MEASURED] = energy[picks]
        if n == 0:
            return []
        if stride == 1:
            data[at.PHASE] = phase_rad
            data[at.OMEGA] = omega_rad_s
            data[at.ENERGY_MODEL] = model_energy_j
            data[at.x_model] = model_x_m
            data[at.y_model] = model_y_m
            for row, values in zip(at.model_force_rows, model_forces_n, strict=True):
                data[row] = values
        else:
            data[at.PHASE] = phase_rad[picks]
            data[at.OMEGA] = omega_rad_s[picks]
            data[at.ENERGY_MODEL] = model_energy_j[picks]
            data[at.x_model] = model_x_m[picks]
            data[at.y_model] = model_y_m[picks]
            for row, values in zip(at.model_force_rows, model_forces_n, strict=True):
                data[row] = values[picks]
        first = first_index + start  # the acquisition index of the first column
        k = np.divide(data[at.PHASE], TWO_PI)
        np.floor(k, out=k)
        if self._revolution_k is None:
            self._revolution_k = int(k[0])
            pending.start_index = first
        # A phase alignment step may move φ back a little: a revolution is never counted twice.
        np.maximum(k, self._revolution_k, out=k)
        np.maximum.accumulate(k, out=k)
        done: list[RevolutionFigures] = []
        if k[-1] > self._revolution_k:
            boundaries = np.flatnonzero(np.diff(k, prepend=self._revolution_k) > 0)
            done = self._close_revolutions(pending.columns(), held, boundaries, k, first)
            pending.keep_from(held + int(boundaries[-1]))
        if pending.held * stride > MAX_REVOLUTION_S * self.rate:
            # The drum is (nearly) stopped: no revolution to report; drop what piled up.
            pending.keep_from(pending.held)
            pending.start_index = first + n * stride
            self.skipped_revolutions += 1
        return done

    def _close_revolutions(
        self,
        columns: FloatArray,
        held: int,
        boundaries: npt.NDArray[np.intp],
        k: FloatArray,
        first: int,
    ) -> list[RevolutionFigures]:
        """Close the revolutions that end at the block's ``boundaries`` (its columns, after the
        ``held`` columns of the revolution that was under way): the first one is what was held
        and the block up to the first boundary, each of the others lies in the block. All their
        figures are computed at once; the ones too short or not contiguous (a gap) are left
        out. Adds them to the log and returns them."""
        stride = self.stride
        starts = np.concatenate(([0], held + boundaries[:-1]))
        start_index = np.concatenate(
            ([self._pending.start_index], first + boundaries[:-1] * stride)
        )
        end_index = first + boundaries * stride
        numbers = np.concatenate(([self._revolution_k or 0], k[boundaries[:-1]]))
        self._revolution_k = int(k[boundaries[-1]])
        self._pending.start_index = int(end_index[-1])
        if held + boundaries[0] == 0:  # nothing before the first boundary
            starts, start_index, end_index, numbers = (
                starts[1:],
                start_index[1:],
                end_index[1:],
                numbers[1:],
            )
            if not starts.size:
                return []
        closed = columns[:, starts[0] : held + boundaries[-1]]
        starts = starts - starts[0]
        lengths = segments.lengths_of(starts, closed.shape[1])
        keep = (lengths >= 8) & (start_index + lengths * stride == end_index)
        if not keep.any():
            return []
        table = self._revolution_table(closed, starts, lengths, end_index)
        table[:, 0], table[:, 1], table[:, 2] = numbers, start_index, end_index
        self._keep_last_orbit(closed, starts[keep], lengths[keep])
        return self.revolutions.extend_rows(table[keep] if not keep.all() else table)

    def _revolution_table(
        self,
        columns: FloatArray,
        starts: npt.NDArray[np.intp],
        lengths: npt.NDArray[np.intp],
        end_index: npt.NDArray[np.intp],
    ) -> FloatArray:
        """(revolutions, fields): every revolution's figures in ``RevolutionLog``'s order (see
        the module doc for what each one is), the number and indices left to the caller."""
        at = self._layout
        out = np.empty((starts.size, self.revolutions.width))
        means = segments.means(columns, starts, lengths)
        centre = means[at.displacements]
        # One revolution (the usual block's): its means broadcast; several: each repeated over
        # its own columns.
        centred = columns[at.displacements] - (
            centre if starts.size == 1 else np.repeat(centre, lengths, axis=1)
        )
        xm, ym, xs, ys = centred
        phase = columns[at.PHASE]
        # Every sum over a revolution in one pass: the once-per-revolution component of each
        # displacement, Σ (v − v̄)·e^(−iφ) (its cosine and sine parts), and of the orbits as
        # complex z = x + iy, Σ conj(z_model)·z_measured and the RMS radii.
        products = np.empty((12, phase.size))
        np.multiply(centred, np.cos(phase), out=products[0:4])
        np.multiply(centred, np.sin(phase), out=products[4:8])
        products[8] = xs * xm + ys * ym
        products[9] = xs * ym - ys * xm
        products[10] = xs * xs + ys * ys
        products[11] = (xm - xs) ** 2 + (ym - ys) ** 2
        sums = segments.sums(products, starts)
        cosines, sines = sums[0:4], sums[4:8]
        with np.errstate(divide="ignore", invalid="ignore"):
            lags = np.degrees(-np.arctan2(-sines, cosines) - at.lag_quarters) % 360.0
            lags[(cosines == 0) & (sines == 0)] = math.nan
            out[:, at.lag_columns] = lags.T
            out[:, at.orbit_phase] = np.degrees(np.arctan2(sums[9], sums[8]))
            radius = np.sqrt(sums[10] / lengths)
            apart = np.sqrt(sums[11] / lengths)
            out[:, at.orbit_error] = np.where(radius != 0, apart / radius * 100, math.nan)
            # Measured beside model: amplitudes of x, y and each load cell, and the energy
            # (between the first and last sample it covers n − 1 of the n sample intervals).
            amplitudes = segments.half_peak_to_peak(columns[at.amplitudes], starts, lengths)
            amplitudes *= at.amplitude_scale
            energy = segments.changes(columns[at.ENERGY], starts, lengths)
            energy *= lengths / (lengths - 1)
            half = amplitudes.shape[0] // 2
            measured = np.vstack([amplitudes[:half], energy[:1]])
            model = np.vstack([amplitudes[half:], energy[1:]])
            errors = (model - measured) / measured * 100.0
            errors[measured == 0] = math.nan
        out[:, at.measured_columns] = measured.T
        out[:, at.model_columns] = model.T
        out[:, at.error_columns] = errors.T
        out[:, at.mean_measured_columns] = means[at.raw_forces].T
        out[:, at.mean_model_columns] = means[at.model_forces].T
        out[:, at.end_time] = end_index / self.rate
        out[:, at.duration] = lengths * self.stride / self.rate
        out[:, at.speed] = rad_s_to_rpm(means[at.OMEGA])
        return out

    def _keep_last_orbit(
        self, columns: FloatArray, starts: npt.NDArray[np.intp], lengths: npt.NDArray[np.intp]
    ) -> None:
        """Keep the latest of these revolutions whose phase only increases, for ``last_orbit``."""
        # The steps of φ that do not increase, counted up to each column (one pass for all).
        stalls = np.concatenate(([0], np.cumsum(np.diff(columns[self._layout.PHASE]) <= 0)))
        ends = starts + lengths - 1
        increasing = np.flatnonzero(stalls[ends] == stalls[starts])
        if increasing.size:
            start, length = int(starts[increasing[-1]]), int(lengths[increasing[-1]])
            self._last_orbit_rows = columns[self._layout.orbit_rows, start : start + length]

    @property
    def last_orbit(self) -> tuple[FloatArray, FloatArray] | None:
        """The latest revolution's orbit (whose phase only increases), measured and model, each
        (2, 64): x and y on 64 phases from its start; None before the first one. Worked out
        when asked for (read from other threads: the revolution it is of is taken once)."""
        rows = self._last_orbit_rows
        cached = self._last_orbit
        if rows is None:
            return None
        if cached is not None and cached[0] is rows:
            return cached[1]
        phase, xm, ym, xs, ys = rows
        grid = phase[0] + np.arange(ORBIT_POINTS) * (TWO_PI / ORBIT_POINTS)
        orbit = (
            np.vstack([np.interp(grid, phase, xm), np.interp(grid, phase, ym)]),
            np.vstack([np.interp(grid, phase, xs), np.interp(grid, phase, ys)]),
        )
        self._last_orbit = (rows, orbit)
        return orbit

    # -- summaries ---------------------------------------------------------------------------

    def running_summary(self) -> Summary | None:
        """The current steady stretch's last window (None before the first revolution); the
        same object until a revolution is added (it is asked for once per block)."""
        count = len(self.revolutions)
        if self._running is not None and self._running[0] == count:
            return self._running[1]
        summary = self._running_summary()
        self._running = (count, summary)
        return summary

    def _running_summary(self) -> Summary | None:
        # Walk back from the latest revolution only: over the last few rows of the log, more
        # when all of them belong to the window.
        log = self.revolutions
        count = len(log)
        if not count:
            return None
        look = 64
        while True:
            since = max(0, count - look)
            recent = log.rows_since(since)
            speed = recent[:, _COLUMNS["speed_rpm"]]
            start_index = recent[:, _COLUMNS["start_index"]]
            end_index = recent[:, _COLUMNS["end_index"]]
            end_time = recent[:, _COLUMNS["end_time_s"]]
            start_time = end_time - recent[:, _COLUMNS["duration_s"]]
            reference = speed[-1]
            start = end_time[-1] - self.steady_window_s - 1e-9
            # Whether each earlier revolution joins the one after it in the tail.
            joins = (
                (start_time[:-1] >= start)
                & (end_index[:-1] == start_index[1:])
                & (np.abs(speed[:-1] - reference) <= STEADY_SPEED_TOLERANCE * reference)
            )
            breaks = np.flatnonzero(~joins)
            if breaks.size or since == 0:
                first = int(breaks[-1]) + 1 if breaks.size else 0
                window = self.steady_window_s
                return _summary_of_rows(recent[first:], log.force_names, window)
            look *= 4

    def final_summary(self) -> Summary | None:
        """The run's steady-state comparison: the hold with the most revolutions (its last
        steady window); without a hold, the last window of the steady stretch with the most
        revolutions (ties: the longer, then the later one), marked not steady (a stretch of a
        slow ramp lasts the window, and is still no hold). Counting revolutions, not seconds,
        so one slow turn during a spin-up does not outweigh a short hold at speed."""
        hold = longest_hold(self.holds())
        if hold is not None:
            return hold.figures
        columns = _Columns(self.revolutions)
        durations = columns.get("duration_s")
        stretches = [
            (a, b)
            for a, b in _steady_bounds(columns)
            if _median(columns.speed[a:b].tolist()) >= HOLD_MIN_RPM
        ]
        if not stretches:
            return None
        best = max(
            range(len(stretches)),
            key=lambda i: (
                stretches[i][1] - stretches[i][0],
                float(np.sum(durations[stretches[i][0] : stretches[i][1]])),
                i,
            ),
        )
        a, b = stretches[best]
        window = self.steady_window_s
        summary = _summary_of(self.revolutions, _tail_window_of(columns, a, b, window), window)
        return dataclasses.replace(summary, steady=False) if summary is not None else None

    def holds(self) -> list[Hold]:
        """Every steady hold so far (``find_holds``); worked out again only when a revolution
        was added."""
        count = len(self.revolutions)
        if self._holds is None or self._holds[0] != count:
            self._holds = (count, tuple(find_holds(self.revolutions, self.steady_window_s)))
        return list(self._holds[1])

    def short_holds(self) -> list[ShortHold]:
        """Every hold so far too short to compare (``find_short_holds``); worked out again only
        when a revolution was added."""
        count = len(self.revolutions)
        if self._short_holds is None or self._short_holds[0] != count:
            found = find_short_holds(self.revolutions, self.steady_window_s)
            self._short_holds = (count, tuple(found))
        return list(self._short_holds[1])

    def run_up(self) -> list[RunUpPoint]:
        """The run-up curve so far (``run_up``)."""
        return run_up(self.revolutions)
