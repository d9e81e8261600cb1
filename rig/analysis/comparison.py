"""Measured vs model, per revolution of the drum and as a running summary.

The session hands every block's measured and model signals (SI units) with the model's unbalance
phase φ, which it keeps aligned with the rig (rig/session.py). A revolution is one turn of φ
(φ from 2πk to 2π(k+1)); for each one this module reports:

- amplitude per axis, half the peak-to-peak as in the paper's Table 2, measured and model, and
  the error (model − measured) / measured in %. Measured signals are smoothed by a 1 ms moving
  average first, so the LVDT noise inflates their peaks less; what is left of it (10 µm RMS on
  the simulated LVDTs, 3.2 µm after the average) still raises a half peak-to-peak by up to ~3σ
  of it where the displacement rests near its extremes: a tub stuck at the ends of its travel
  for ~22 % of a turn at 200 rpm 1R2L reads +9 µm, 2–3 % of its 0.43 × 0.28 mm orbit (0.02 % at
  600 rpm). On a matched rig that is the whole of the amplitude error (bench/bench_phase_lock.py);
- phase lag per axis: how far the displacement's once-per-revolution component lags the
  unbalance force's component on that axis (x behind cos φ, y behind sin φ), in degrees in
  [0, 360), measured and model. Both use the model's φ as the drum angle: the rig has no angle
  reference of its own, so φ is the model's, aligned so that the two orbits coincide on average.
  The difference between the measured and model lags is therefore the per-axis part of the
  mismatch; ``orbit_phase_deg`` is what remains of the common part, the angle by which the
  measured orbit leads the model's in that revolution (≈ 0 once the alignment has settled);
- orbit error: RMS distance between the measured and model orbits / the model's RMS radius, %;
- mean position per axis, measured and model, mm: the orbits above are compared about their own
  centres, so a model sitting off centre shows only here (and a tub the dampers hold has a
  position and no orbit);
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
from collections.abc import Iterable, Sequence

import numpy as np
import numpy.typing as npt

from rig.analysis import segments
from rig.analysis.holds import (
    HOLD_MIN_RPM,
    STEADY_SPEED_TOLERANCE,
    Hold,
    ShortHold,
    find_holds,
    find_short_holds,
    longest_hold,
    median_of,
    steady_bounds,
    tail_window_of,
)
from rig.analysis.moving_average import MovingAverage
from rig.analysis.revolution import (
    MAX_REVOLUTION_S,
    ORBIT_POINTS,
    TWO_PI,
    ForceChannel,
    RevolutionFigures,
)
from rig.analysis.revolution_log import COLUMNS, FORCE_FIELDS, RevolutionColumns, RevolutionLog
from rig.analysis.run_up import RunUpPoint, run_up
from rig.analysis.summary import STILL_ORBIT_MM, Summary, summary_of, summary_of_rows
from sim import rad_s_to_rpm

FloatArray = npt.NDArray[np.float64]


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
            return len(COLUMNS) + i * len(FORCE_FIELDS) + FORCE_FIELDS.index(name)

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
        self.mean_position_columns = indices(
            COLUMNS[f"mean_{axis}_{role}_mm"] for role in _ROLES for axis in "xy"
        )
        self.orbit_rows = indices([self.PHASE, *self.displacements])
        # The lags are of x behind cos φ and of y behind sin φ = cos(φ − π/2).
        self.lag_quarters = np.array([0.0, math.pi / 2, 0.0, math.pi / 2])[:, None]
        self.lag_columns = indices(
            COLUMNS[f"phase_lag_{axis}_{role}_deg"] for role in _ROLES for axis in "xy"
        )
        self.end_time = COLUMNS["end_time_s"]
        self.duration = COLUMNS["duration_s"]
        self.speed = COLUMNS["speed_rpm"]
        self.orbit_phase = COLUMNS["orbit_phase_deg"]
        self.orbit_error = COLUMNS["orbit_error_pct"]
        # Measured, model and error %: x, y, every load cell, then the energy per revolution.
        self.measured_columns, self.model_columns = (
            indices(
                [
                    COLUMNS[f"amplitude_x_{role}_mm"],
                    COLUMNS[f"amplitude_y_{role}_mm"],
                    *(force(i, f"amplitude_{role}_n") for i in forces),
                    COLUMNS[f"energy_per_rev_{role}_j"],
                ]
            )
            for role in _ROLES
        )
        self.error_columns = indices(
            [
                COLUMNS["error_x_pct"],
                COLUMNS["error_y_pct"],
                *(force(i, "error_pct") for i in forces),
                COLUMNS["energy_error_pct"],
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
        still_orbit_mm: float = STILL_ORBIT_MM,
    ) -> None:
        if stride < 1:
            raise ValueError(f"stride must be >= 1, got {stride}")
        self.stride = stride
        self.rate = float(sample_rate_hz)
        self.forces = tuple(forces)
        self.steady_window_s = steady_window_s
        self.still_orbit_mm = still_orbit_mm
        n_forces = len(self.forces)
        self._layout = _Layout(n_forces)
        self._smooth = MovingAverage(2 + n_forces, max(1, round(self.rate / 1000.0)))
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
            amplitudes = segments.half_peak_to_peak_per_segment(
                columns[at.amplitudes], starts, lengths
            )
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
        out[:, at.mean_position_columns] = centre.T * 1e3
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
            speed = recent[:, COLUMNS["speed_rpm"]]
            start_index = recent[:, COLUMNS["start_index"]]
            end_index = recent[:, COLUMNS["end_index"]]
            end_time = recent[:, COLUMNS["end_time_s"]]
            start_time = end_time - recent[:, COLUMNS["duration_s"]]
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
                return summary_of_rows(
                    recent[first:], log.force_names, window, still_orbit_mm=self.still_orbit_mm
                )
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
        columns = RevolutionColumns(self.revolutions)
        durations = columns.get("duration_s")
        stretches = [
            (a, b)
            for a, b in steady_bounds(columns)
            if median_of(columns.speed[a:b].tolist()) >= HOLD_MIN_RPM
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
        tail = tail_window_of(columns, a, b, window)
        summary = summary_of(self.revolutions, tail, window, still_orbit_mm=self.still_orbit_mm)
        return dataclasses.replace(summary, steady=False) if summary is not None else None

    def holds(self) -> list[Hold]:
        """Every steady hold so far (``find_holds``); worked out again only when a revolution
        was added."""
        count = len(self.revolutions)
        if self._holds is None or self._holds[0] != count:
            found = find_holds(
                self.revolutions, self.steady_window_s, still_orbit_mm=self.still_orbit_mm
            )
            self._holds = (count, tuple(found))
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
