"""The model's drum angle locked to the rig's, on any orbit.

Without a tach the rig's drum angle is not measured; the model's is set so that its response
turns in phase with the measured one. What stays observable on every orbit is each axis's own
phase at the spin frequency: demodulated by the model's drum angle φ over the last whole
revolutions, x and y each give a complex amplitude X = Σ (s − s̄)·e^(−iφ), measured and model
alike, and the angle by which the measurement leads the model is

    δ = angle(Σ_axes X_measured · conj(X_model)),

each axis weighted by the product of its two amplitudes. A time shift τ along any orbit turns
both axes' X by ωτ, so δ sees it whether the tub moves round an ellipse or, with dampers stuck on
one side, along a straight line. The centred orbits' angle (Σ z_meas·conj(z_model), z = x + iy)
did not: along a line it is 0 or π whatever the shift, and the model's drum wandered 20–30° off
at 300 rpm with two left dampers stuck.

Demodulating over whole revolutions (the window is ``revolutions`` turns at the block's speed,
cut sample-exact) cancels the twice-per-revolution term of e^(−iφ)·cos φ and the mean exactly in
steady spin; over a fraction of a turn it would not, and a block is a quarter turn at 300 rpm.
Because δ is an average over the window, a correction shows in it only gradually, and the loop is
paced by revolutions, not blocks: it removes ``gain`` of δ per revolution (a fixed fraction per
block over a window of many blocks overshoots and oscillates at low speed, where one turn is 13
blocks at 90 rpm). An integral term learns the difference between the drum's speed and the
speed the model is given, so a speed estimate a fraction of a percent off leaves no lag.

The correction is the angle the model's drum must turn more than its speed over the next block;
the model stage spreads it over that block as a speed (rig/session/model.py), so the model's
drum angle is continuous. The window then sees a correction half a block later than it would
see a step, a delay the loop does not notice where the window spans many blocks; where a block
is a large part of a turn it does (in a linear model of the loop, gain 1 diverged from 900 rpm,
where the step had held to 2300 rpm). So the proportional part removes at most
``MAX_BLOCK_GAIN`` of δ per block, the integral's gain following (ζ = 1): in that linear model
the loop is then stable at any gain up to 1 and any speed up to the model's 5000 rpm (gain 1:
a first error overshot by 16–51 %, within 1 % of it after 32–35 blocks at 800–5000 rpm). At
the default gain the limit acts above 1400 rpm only.

Nothing is corrected while either first harmonic is below ``min_amplitude_m`` (a held tub
shows noise, whose phase turns at random) or the window holds less than its whole turns.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from rig.session.context import FloatArray

TWO_PI = 2.0 * math.pi
# The largest fraction of δ the proportional part corrects in one block (see above).
MAX_BLOCK_GAIN = 0.35


class PhaseLock:
    """Per block: the model's drum-angle correction (rad) from the last whole revolutions.

    ``gain``: the fraction of the phase error removed per revolution; ``min_amplitude_m``: the
    smallest first harmonic (of measurement and model alike) locked to."""

    def __init__(self, gain: float, min_amplitude_m: float, revolutions: int = 2) -> None:
        self.gain = float(gain)
        self.min_amplitude_m = float(min_amplitude_m)
        self.revolutions = int(revolutions)
        # The window's points, block by block: (t, φ, x, y, model x, model y).
        self._blocks: deque[FloatArray] = deque()
        self.last_error_rad = math.nan  # δ of the last block (NaN: not observable)
        self.speed_correction_rad_s = 0.0  # the loop's integral: the drum faster than its speed

    def reset(self) -> None:
        self._blocks.clear()
        self.last_error_rad = math.nan
        self.speed_correction_rad_s = 0.0

    def update(
        self,
        times_s: FloatArray,
        phase_rad: FloatArray,
        omega_rad_s: float,
        measured: tuple[FloatArray, FloatArray],
        model: tuple[FloatArray, FloatArray],
    ) -> float:
        """The angle (rad) the model's drum must turn more than its speed over the next block
        (0.0 when nothing can be seen). ``phase_rad`` is the model's drum angle at ``times_s``,
        at which the four positions are sampled."""
        self.last_error_rad = math.nan
        if times_s.size == 0:
            return 0.0
        self._blocks.append(np.vstack((times_s, phase_rad, *measured, *model)))
        if not (omega_rad_s > 0.0 and math.isfinite(omega_rad_s)):
            self.reset()
            return 0.0
        window_s = self.revolutions * TWO_PI / omega_rad_s
        start = float(times_s[-1]) - window_s
        while len(self._blocks) > 1 and self._blocks[1][0, 0] <= start:
            self._blocks.popleft()
        if self._blocks[0][0, 0] > start:  # less than the whole turns seen yet
            return 0.0
        points = np.hstack(self._blocks) if len(self._blocks) > 1 else self._blocks[0]
        points = points[:, np.searchsorted(points[0], start) :]
        error = self.error(points[1], points[2:4], points[4:6])
        if error is None:  # nothing to lock to; a speed error learnt before may not hold now
            self.speed_correction_rad_s = 0.0
            return 0.0
        self.last_error_rad = error
        step_s = float(points[0, -1] - points[0, 0]) / max(points.shape[1] - 1, 1)
        block_s = times_s.size * step_s
        # A critically damped proportional-integral loop (ζ = 1: ki = kp²/4): the integral is
        # the drum's speed less the speed the model is given, which a steady error of the speed
        # estimate would otherwise turn into a steady phase lag of error / kp.
        kp = min(self.gain * omega_rad_s / TWO_PI, MAX_BLOCK_GAIN / block_s)
        self.speed_correction_rad_s += 0.25 * kp * kp * error * block_s
        return (kp * error + self.speed_correction_rad_s) * block_s

    def error(self, phase_rad: FloatArray, measured: FloatArray, model: FloatArray) -> float | None:
        """δ over these points (rows: axes), or None where either first harmonic is too small."""
        n = phase_rad.size
        cos, sin = np.cos(phase_rad), np.sin(phase_rad)
        total = 0j
        strongest = (0.0, 0.0)
        for meas_row, model_row in zip(measured, model, strict=True):
            m = _harmonic(meas_row, cos, sin) / n
            p = _harmonic(model_row, cos, sin) / n
            total += m * p.conjugate()
            strongest = max(strongest, (abs(m), abs(p)), key=lambda pair: pair[0] * pair[1])
        # the axis amplitudes are 2|X|/n: both orbits must show the spin, not noise
        if 2.0 * min(strongest) < self.min_amplitude_m or total == 0:
            return None
        return math.atan2(total.imag, total.real)


def _harmonic(values: FloatArray, cos: FloatArray, sin: FloatArray) -> complex:
    """Σ (v − v̄)·e^(−iφ), in real dot products."""
    centred = values - np.add.reduce(values) / values.size
    return complex(float(np.dot(centred, cos)), -float(np.dot(centred, sin)))
