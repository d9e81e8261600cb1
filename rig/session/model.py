"""Stage 3, model: the live model advances over the block at the block's speed, from its own
state; the phase lock (rig/session/phase_lock.py) then says how far its drum must turn to
bring its response in phase with the measured one, which keeps the two curves overlaid. That
correction is spread over the next block as a speed added to the block's (its drum angle
continuous), not stepped into the drum angle between blocks: a step once a block is a phase
modulation at the block rate, 20 Hz, and at 800 rpm (13.33 Hz) it put lines in the model's
spectrum at |13.33 − 20| Hz = 0.5× and 20 Hz = 1.5× the spin. Adds the
model's value for every channel, its E_d over the compared dampers, its traces for the recording
and the model-residual quantities for the alarms.

At a sample rate above 20 kS/s the model is integrated at >= 10 kS/s and interpolated between
(``sim.output_every_for``): its traces still have every sample, at a fraction of the cost. The
phase lock and the residual quantities use the integrated points only: 10 kS/s is 1000 points a
turn at 600 rpm and 120 at the model's top speed (5000 rpm), far more than an orbit's angle or an
RMS over a block needs, and interpolated points add nothing a line between knots does not hold.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rig.config import RigConfig
from rig.session.context import (
    MODEL_ANGLE_TRACE,
    MODEL_ENERGY_TRACE,
    BlockContext,
    FloatArray,
    Report,
    model_trace_name,
)
from rig.session.phase_lock import PhaseLock
from rig.session.steady import SteadySpeed
from rig.session.stored_phase import wrapped_phase
from sim import LiveModel, Trace, output_every_for

# The most the phase lock's correction may add to or take from the block's speed, as a
# fraction of it. The model's unbalance force goes as ω², so the speed the model is given must
# stay near the drum's: 20 % is 44 % more force for a block, met only while the lock pulls in
# from a large error (the loop asks for at most ``phase_gain``·|δ|/2π of the speed, 15 % at
# the default 0.3 and δ = π, plus what the integral has learnt) or over a block much shorter
# than the one the correction was computed on (the last of a run). The clamp also keeps the
# model's drum turning the drum's way. What it holds back is not carried on: the lock sees it
# again in its next window and asks for it again (carried, it would be counted twice).
MAX_CORRECTION_FRACTION = 0.2


class ModelStage:
    name = "model"

    def __init__(self, config: RigConfig, sample_rate_hz: float) -> None:
        settings = config.session
        self.config = config
        self.rate = float(sample_rate_hz)
        self.model = LiveModel(config.model)
        self.output_every = output_every_for(self.rate)
        self._min_orbit_m = settings.min_orbit_mm * 1e-3
        self.phase_lock = PhaseLock(settings.phase_gain, self._min_orbit_m)
        self.steady = SteadySpeed(self.rate, settings.residual_settle_s)
        lx, ly = config.lvdt("x"), config.lvdt("y")
        self._ix = config.channels.index(lx) if lx else None
        self._iy = config.channels.index(ly) if ly else None
        self._mapped = [
            c for c in config.channels if c.sensor in ("lvdt", "spring_cell", "damper_cell")
        ]
        self._record = settings.record_model
        self.trace_names = (
            (
                *(model_trace_name(c.name) for c in self._mapped),
                MODEL_ENERGY_TRACE,
                MODEL_ANGLE_TRACE,
            )
            if self._record
            else ()
        )
        # With dampers the rig has no load cell on, the measured E_d covers only the instrumented
        # ones, so the model's must too: (time, power, energy) carried from block to block.
        self._energy_dampers = (
            np.array(config.instrumented_dampers, dtype=np.intp)
            if config.uninstrumented_dampers
            else None
        )
        self._energy_carry: tuple[float, float, float] | None = None
        # The drum angle (rad) the phase lock asked for after the last block, to be turned
        # over the next one.
        self._pending_rad = 0.0

    def warm_up(self) -> None:
        """The model's first call loads its compiled kernel (~0.3 s; minutes the first time on
        a new machine): done on a throwaway model before the card starts, so the first block is
        not late, nor the drive."""
        LiveModel(self.config.model).advance(np.arange(3) / self.rate, np.zeros(3))

    def process(self, block: BlockContext) -> Sequence[Report]:
        omega = block.omega
        times = block.times_s()
        given = omega
        if self._pending_rad and times.size:
            given = omega + self._correction_speed(self._pending_rad, times, omega)
        self._pending_rad = 0.0
        trace = self.model.advance(times, given, output_every=self.output_every)
        block.trace = trace
        ix, iy = self._ix, self._iy
        if ix is not None and iy is not None:
            # The orbits' angle and the residual from the model's integrated points (every
            # ``output_every``-th sample, >= 10 kS/s: hundreds of points a turn, the same
            # statistics as every sample), not from the points interpolated between them.
            picks = slice(self.output_every - 1, None, self.output_every)
            x, y = block.si[ix, picks], block.si[iy, picks]
            mx, my = trace.x_m[picks], trace.y_m[picks]
            # The lock is told the block's speed, not the corrected one: its integral is the
            # drum's speed less the block's, and ``trace.phase_rad`` is the model's own drum
            # angle, every correction turned so far included.
            self._pending_rad = self.phase_lock.update(
                trace.times_s[picks], trace.phase_rad[picks], float(omega[-1]), (x, y), (mx, my)
            )
            self._residual(block, x, y, mx, my)
        rows = self._model_rows(trace)
        block.model_rows = rows
        block.model_energy_j = self._model_energy(trace)
        if self._record:
            for c in self._mapped:
                block.traces[model_trace_name(c.name)] = rows[c.name]
            block.traces[MODEL_ENERGY_TRACE] = trace.dissipated_energy_j
            block.traces[MODEL_ANGLE_TRACE] = wrapped_phase(trace.phase_rad)
        return ()

    def _correction_speed(self, angle_rad: float, times: FloatArray, omega: FloatArray) -> float:
        """The speed (rad/s) that turns the model's drum by ``angle_rad`` more than ``omega``
        over this block: from the model's time (the end of the last block) to the block's last
        sample, whatever the block's length; within ``MAX_CORRECTION_FRACTION`` of the block's
        slowest speed. ω is linear from the last block's last sample to this block's first, so
        a change of the correction is spread over that interval too, and what it leaves of one
        block's angle is turned at the start of the next: the corrections add up to the angles
        asked for."""
        duration = float(times[-1]) - self.model.time_s
        if not duration > 0.0:
            return 0.0
        limit = MAX_CORRECTION_FRACTION * float(np.min(np.abs(omega)))
        return min(max(angle_rad / duration, -limit), limit)

    def _residual(
        self, block: BlockContext, x: FloatArray, y: FloatArray, mx: FloatArray, my: FloatArray
    ) -> None:
        # Each orbit centred once; the radii and the residuals are then sums of products (dot
        # products: no complex or squared temporaries).
        n = x.size
        if n == 0 or not self._residual_armed(block):  # n = 0: a block shorter than the stride
            return
        a, b, c, d = (v - np.add.reduce(v) / n for v in (x, y, mx, my))
        model_radius = math.sqrt((np.dot(c, c) + np.dot(d, d)) / n)
        minimum = self._min_orbit_m
        ex, ey = x - mx, y - my
        residual_mm = math.sqrt((np.dot(ex, ex) + np.dot(ey, ey)) / n) * 1e3
        if math.isfinite(residual_mm):
            block.quantities["model_residual_mm"] = residual_mm
        if model_radius >= minimum:
            # centred: an LVDT's zero (where it is mounted) is no disagreement
            a -= c
            b -= d
            residual_pct = math.sqrt((np.dot(a, a) + np.dot(b, b)) / n) / model_radius * 100
            if math.isfinite(residual_pct):
                block.quantities["model_residual_pct"] = residual_pct

    def _residual_armed(self, block: BlockContext) -> bool:
        """The model-residual alarms watch steady spin only: the drive has held one speed for
        ``residual_settle_s`` (the speed in use when the session has no setpoint), judged over
        that time, not per block (rig/session/steady.py). During a ramp, and while the tub
        breaks free of its dampers, its free vibration is a residual the model is not meant to
        follow."""
        return self.steady.update(block)

    def _model_rows(self, trace: Trace) -> dict[str, FloatArray]:
        """The model's value for every channel it has a counterpart for, in the channel's units
        (LVDTs in mm, load cells in N)."""
        rows: dict[str, FloatArray] = {}
        springs: FloatArray | None = None
        dampers: FloatArray | None = None
        for c in self._mapped:
            if c.sensor == "lvdt":
                values = trace.x_m if c.axis == "x" else trace.y_m
                rows[c.name] = values / c.si_per_unit
            elif c.sensor == "spring_cell":
                if springs is None:
                    springs = trace.spring_forces_n
                rows[c.name] = springs[0 if c.spring == "right" else 1]
            elif c.damper is not None:
                if dampers is None:
                    dampers = trace.damper_forces_n
                rows[c.name] = dampers[c.damper]
        return rows

    def _model_energy(self, trace: Trace) -> FloatArray:
        """The model's cumulative dissipated energy over the dampers that are compared: all of
        them, or, when some have no load cell, only the instrumented ones (trapezoid rule on
        Σ F·v, continued from the previous block)."""
        if self._energy_dampers is None:
            return trace.dissipated_energy_j
        idx = self._energy_dampers
        power = np.sum(trace.damper_forces_n[idx] * trace.piston_speeds_m_s[idx], axis=0)
        times = trace.times_s
        if self._energy_carry is None:
            self._energy_carry = (float(times[0]), float(power[0]), 0.0)
        last_t, last_p, last_e = self._energy_carry
        t = np.concatenate([[last_t], times])
        p = np.concatenate([[last_p], power])
        energy = last_e + np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(t))
        self._energy_carry = (float(times[-1]), float(power[-1]), float(energy[-1]))
        return energy
