"""Stage 7, drift: the rig leaving its fitted model, watched per steady revolution.

Against the model the rig file says was fitted (``[model.fitted]``, written by ``hwm fit
--save``), every revolution of a steady hold gives each drift figure (rig/analysis/drift.py:
each damper cell's force size and phase, the energy per revolution, the orbit) as a residual in
%, and a CUSUM per figure, normalised by the scatter the fit measured, decides whether it has
moved. It is armed only in a hold that is steady over seconds (rig/session/steady.py: the speed
within 0.5 % for the rig file's ``residual_settle_s``), and restarts with each hold: a figure is
reported at most once a hold, by an event of kind ``drift`` naming the channel and the figure
("damper_r1: force 14 % below the fitted model at 600 rpm since 23.4 s").

The test's settings are the rig file's ``[[alarms]]`` rule with ``quantity = "drift"``:
``warning`` the change it looks for (%, the CUSUM's allowance is half of it), ``threshold_sigma``
its decision threshold h, ``min_scatter_pct`` the least scatter assumed (the fit's recordings may
be quieter than a later day). Without such a rule, or with a model that is not fitted (or was
edited after its fit), nothing is watched, and one event says why.

Each hold's figures (the mean and scatter of each figure's residual, and its decision) are kept
(``holds``): the run's result and the recording store them (docs/recording-format.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rig.analysis.drift import (
    Cusum,
    Decision,
    describe,
    figure_names,
    revolution_figures,
    successive_scatter,
)
from rig.config import DRIFT_QUANTITY, AlarmConfig, RigConfig
from rig.kinds import phase_groups
from rig.session.context import BlockContext, FloatArray, Report, SessionEvent
from rig.session.steady import SteadySpeed
from sim import output_every_for

TWO_PI = 2.0 * math.pi
# Defaults of a drift rule's settings (docs/session.md, "Drift": measured by bench/bench_drift.py).
DEFAULT_SHIFT_PCT = 6.0
DEFAULT_THRESHOLD_SIGMA = 20.0
DEFAULT_MIN_SCATTER_PCT = 1.0
# A hold's first revolutions after it is armed are not tested before this many are seen: their
# scatter is the figures' own noise at this hold, which the test then assumes when it is larger
# than the fit's.
WARM_UP_REVOLUTIONS = 8
# A figure whose own scatter in the hold is above this fraction of the change looked for is not
# tested there (the dampers stick part of each turn at low speed: the size of a force's first
# harmonic then moves by tens of % from turn to turn): it cannot tell such a change from noise.
MAX_SCATTER_OF_SHIFT = 0.5
# The revolutions a figure's own scatter is taken over (the latest): a bounded cost a turn.
SCATTER_WINDOW = 64


@dataclass(frozen=True, slots=True)
class FigureStats:
    """One figure over one hold: its residual's mean and scatter (%), and the test's decision
    (``shift_pct`` and ``since_s``, NaN when it did not decide)."""

    mean_pct: float
    scatter_pct: float
    revolutions: int
    shift_pct: float = math.nan
    since_s: float = math.nan

    @property
    def decided(self) -> bool:
        return math.isfinite(self.shift_pct)


@dataclass(frozen=True, slots=True)
class DriftHold:
    """A steady hold the drift test watched: its speed, span, revolutions, and every figure."""

    speed_rpm: float
    start_s: float
    end_s: float
    revolutions: int
    figures: dict[str, FigureStats] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "speed_rpm": self.speed_rpm,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "revolutions": self.revolutions,
            "figures": {
                name: {
                    "mean_pct": f.mean_pct,
                    "scatter_pct": f.scatter_pct,
                    "revolutions": f.revolutions,
                    "decided": f.decided,
                    "shift_pct": f.shift_pct if f.decided else None,
                    "since_s": f.since_s if f.decided else None,
                }
                for name, f in self.figures.items()
            },
        }


def drift_rule(config: RigConfig) -> AlarmConfig | None:
    return next((a for a in config.alarms if a.quantity == DRIFT_QUANTITY), None)


def why_not_watched(config: RigConfig) -> str:
    """Why drift is not watched with this rig file ("" when it is)."""
    if drift_rule(config) is None:
        return f"no [[alarms]] rule watches quantity = '{DRIFT_QUANTITY}'"
    fit = config.model_fit
    if fit is None:
        return (
            "the rig file's model is not fitted (no [model.fitted]: `hwm fit RECORDING --save "
            "FILE` fits it and marks it, with the scatter the drift test needs)"
        )
    if fit.stale:
        return f"the fitted mark does not hold: {fit.stale}; fit it again"
    if not fit.drift:
        return "[model.fitted] has no drift figures (fitted by an older hwm fit): fit it again"
    if config.lvdt("x") is None or config.lvdt("y") is None:
        return "the rig file has no LVDT on x and y (the revolutions are cut by the orbit's angle)"
    return ""


class _HoldAccumulator:
    """Each figure's residuals over one hold."""

    def __init__(self, names: Sequence[str]) -> None:
        self.values: list[FloatArray] = []
        self.names = names
        self.start_s = math.nan
        self.end_s = math.nan
        self.rpm: list[float] = []
        self.starts: list[float] = []

    def add(self, figures: FloatArray, start_s: float, end_s: float, rpm: float) -> None:
        if not self.values:
            self.start_s = start_s
        self.end_s = end_s
        self.values.append(figures)
        self.rpm.append(rpm)
        self.starts.append(start_s)

    def tested_start_s(self, tested_revolution: int) -> float:
        """The start of the ``tested_revolution``-th revolution the test saw (after the
        warm-up's)."""
        i = min(WARM_UP_REVOLUTIONS + tested_revolution, len(self.starts) - 1)
        return self.starts[i]


class DriftStage:
    name = "drift"
    trace_names: tuple[str, ...] = ()

    def __init__(self, config: RigConfig, sample_rate_hz: float) -> None:
        self.rate = float(sample_rate_hz)
        self.stride = output_every_for(self.rate)
        self.unwatched = why_not_watched(config)
        self._said = False
        self.holds: list[DriftHold] = []
        self.decisions: list[Decision] = []
        self.steady = SteadySpeed(self.rate, config.session.residual_settle_s)
        cells = [c for c in config.channels if c.sensor == "damper_cell" and c.damper is not None]
        self._cells = [c.name for c in cells]
        self._cell_rows = [config.channels.index(c) for c in cells]
        dampers = config.model.dampers
        self._axes = np.array([dampers[c.damper].axis for c in cells if c.damper is not None])
        self._axes = self._axes.reshape(-1, 2)
        cell_axes = [tuple(a) for a in self._axes.tolist()]
        self.names = figure_names(self._cells, cell_axes)
        groups = phase_groups(self._cells, cell_axes)
        self._groups = [[self._cells.index(c) for c in g] for g in groups]
        lx, ly = config.lvdt("x"), config.lvdt("y")
        self._ix = config.channels.index(lx) if lx else None
        self._iy = config.channels.index(ly) if ly else None
        rule = drift_rule(config)
        self.tests: list[Cusum] = []
        if not self.unwatched and rule is not None and config.model_fit is not None:
            shift = rule.warning if rule.warning is not None else DEFAULT_SHIFT_PCT
            h = rule.threshold_sigma or DEFAULT_THRESHOLD_SIGMA
            floor = rule.min_scatter_pct or DEFAULT_MIN_SCATTER_PCT
            noise = config.model_fit.drift
            for name in self.names:
                n = noise.get(name)
                bias, scatter = (n.bias_pct, n.scatter_pct) if n is not None else (0.0, math.inf)
                if math.isfinite(scatter):
                    self.tests.append(Cusum(name, bias, max(scatter, floor), shift, h))
        self._tested = {t.figure for t in self.tests}
        # The revolution under way: its columns (phase, forces, model forces, x, y, model x, y,
        # measured and model energy), and where the revolutions are counted from.
        self._pending: FloatArray | None = None
        self._pending_start = 0  # acquisition index of its first column
        self._k: int | None = None
        self._energy = 0.0
        self._last_piston: FloatArray | None = None
        self._last_force: FloatArray | None = None
        self._stretch = -1
        self._hold: _HoldAccumulator | None = None
        self._armed_from = 0

    def process(self, block: BlockContext) -> Sequence[Report]:
        reports: list[Report] = []
        if self.unwatched:
            if not self._said:
                self._said = True
                reports.append(
                    SessionEvent(block.first_index, "note", f"drift not watched: {self.unwatched}")
                )
            return reports
        trace = block.trace
        ix, iy = self._ix, self._iy
        if trace is None or ix is None or iy is None or block.n == 0:
            return reports
        armed = self.steady.update(block)
        if self.steady.stretch != self._stretch or not armed:
            self._end_hold()
            self._stretch = self.steady.stretch
            self._reset_revolutions()
            if not armed:
                return reports
            self._armed_from = block.first_index
        columns, first = self._columns(block)
        reports.extend(self._revolutions(columns, first))
        return reports

    # -- revolutions ----------------------------------------------------------------------

    def _reset_revolutions(self) -> None:
        self._pending = None
        self._k = None
        for test in self.tests:
            test.reset()

    def _columns(self, block: BlockContext) -> tuple[FloatArray, int]:
        """The block's columns on the stride's grid; the energies cumulative at full rate."""
        si = block.si
        trace = block.trace
        assert trace is not None and self._ix is not None and self._iy is not None
        x, y = si[self._ix], si[self._iy]
        forces = si[self._cell_rows] if self._cell_rows else np.zeros((0, block.n))
        energy = self._measured_energy(x, y, forces)
        start = (-block.first_index) % self.stride
        picks = slice(start, None, self.stride)
        model_forces = [block.model_rows[name] for name in self._cells]
        rows = [
            trace.phase_rad[picks][None, :],
            forces[:, picks],
            np.array([m[picks] for m in model_forces]).reshape(-1, len(trace.phase_rad[picks])),
            x[picks][None, :],
            y[picks][None, :],
            trace.x_m[picks][None, :],
            trace.y_m[picks][None, :],
            energy[picks][None, :],
            block.model_energy_j[picks][None, :],
        ]
        return np.vstack(rows), block.first_index + start

    def _measured_energy(self, x: FloatArray, y: FloatArray, forces: FloatArray) -> FloatArray:
        """The instrumented dampers' dissipated energy since the test was armed, cumulative."""
        if not self._cells:
            return np.zeros(x.size)
        pistons = self._axes[:, 0:1] * x + self._axes[:, 1:2] * y
        if self._last_piston is None or self._last_force is None:
            prev_u, prev_f = pistons[:, :1], forces[:, :1]
        else:
            prev_u, prev_f = self._last_piston, self._last_force
        u = np.hstack((prev_u, pistons))
        f = np.hstack((prev_f, forces))
        work = 0.5 * np.sum((f[:, 1:] + f[:, :-1]) * np.diff(u, axis=1), axis=0)
        out = self._energy + np.cumsum(work)
        self._energy = float(out[-1])
        self._last_piston, self._last_force = pistons[:, -1:], forces[:, -1:]
        return np.asarray(out, dtype=np.float64)

    def _revolutions(self, columns: FloatArray, first: int) -> list[Report]:
        k = np.floor(columns[0] / TWO_PI)
        if self._k is None:
            self._k = int(k[0])
            self._pending_start = first
            self._pending = columns[:, :0]
        np.maximum(k, self._k, out=k)
        np.maximum.accumulate(k, out=k)
        assert self._pending is not None
        held = self._pending.shape[1]
        data = np.hstack((self._pending, columns))
        kk = np.concatenate((np.full(held, float(self._k)), k))
        boundaries = np.flatnonzero(np.diff(kk) > 0) + 1
        reports: list[Report] = []
        start = 0
        for boundary in boundaries:
            b = int(boundary)
            if start > 0 or self._pending_start >= self._armed_from:
                # a whole revolution (the first one after arming may have begun before it)
                reports.extend(self._revolution(data[:, start : b + 1], first - held + start))
            start = b
        self._k = int(kk[-1])
        self._pending = data[:, start:].copy()
        if start:
            self._pending_start = first - held + start
        return reports

    def _revolution(self, cols: FloatArray, first_index: int) -> list[Report]:
        """One revolution's columns (and the next revolution's first, for the energy)."""
        nc = len(self._cells)
        body = cols[:, :-1]
        if body.shape[1] < 8:
            return []
        phase = body[0]
        forces, model_forces = body[1 : 1 + nc], body[1 + nc : 1 + 2 * nc]
        orbit, model_orbit = body[1 + 2 * nc : 3 + 2 * nc], body[3 + 2 * nc : 5 + 2 * nc]
        energy = None
        if nc:
            e_meas = float(cols[5 + 2 * nc, -1] - cols[5 + 2 * nc, 0])
            e_model = float(cols[6 + 2 * nc, -1] - cols[6 + 2 * nc, 0])
            energy = (e_meas, e_model)
        figures = revolution_figures(
            phase, forces, model_forces, orbit, model_orbit, energy, self._groups
        )
        start_s = first_index / self.rate
        end_s = (first_index + body.shape[1] * self.stride) / self.rate
        duration = end_s - start_s
        rpm = 60.0 / duration if duration > 0 else math.nan
        if self._hold is None:
            self._hold = _HoldAccumulator(self.names)
        self._hold.add(figures, start_s, end_s, rpm)
        if len(self._hold.values) <= WARM_UP_REVOLUTIONS:
            return []
        reports: list[Report] = []
        index = {name: i for i, name in enumerate(self.names)}
        history = np.vstack(self._hold.values[-SCATTER_WINDOW:])
        for test in self.tests:
            column = index[test.figure]
            own = successive_scatter(history[:, column])
            if not own <= MAX_SCATTER_OF_SHIFT * test.shift:  # NaN too: not testable here
                continue
            decision = test.update(float(figures[column]), own)
            if decision is None:
                continue
            self.decisions.append(decision)
            hold_rpm = float(np.median(self._hold.rpm))
            since_s = self._hold.tested_start_s(decision.since_revolution)
            message = (
                f"{describe(decision.figure, decision.shift_pct)} the fitted model at "
                f"{hold_rpm:.0f} rpm since {since_s:.1f} s"
            )
            at = round(end_s * self.rate) - 1
            reports.append(SessionEvent(max(at, 0), "drift", message))
        return reports

    def _end_hold(self) -> None:
        hold = self._hold
        self._hold = None
        self._energy = 0.0
        self._last_piston = self._last_force = None
        if hold is None or not hold.values:
            return
        values = np.vstack(hold.values)
        decided = {t.figure: t.decided for t in self.tests if t.decided is not None}
        figures: dict[str, FigureStats] = {}
        for i, name in enumerate(self.names):
            column = values[:, i]
            finite = column[np.isfinite(column)]
            mean = float(finite.mean()) if finite.size else math.nan
            scatter = float(finite.std(ddof=1)) if finite.size > 1 else math.nan
            decision = decided.get(name)
            if decision is not None:
                figures[name] = FigureStats(
                    mean,
                    scatter,
                    int(finite.size),
                    decision.shift_pct,
                    hold.tested_start_s(decision.since_revolution),
                )
            else:
                figures[name] = FigureStats(mean, scatter, int(finite.size))
        self.holds.append(
            DriftHold(
                float(np.median(hold.rpm)), hold.start_s, hold.end_s, len(hold.values), figures
            )
        )

    def finish(self) -> tuple[DriftHold, ...]:
        """The run's end: the hold under way is closed; every watched hold."""
        self._end_hold()
        return tuple(self.holds)

    def statistic(self) -> float:
        """The largest test statistic now (1 decides), 0 when nothing is tested."""
        return max((t.statistic for t in self.tests), default=0.0)
