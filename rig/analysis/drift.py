"""Drift: the figures that carry the dampers' state, per revolution, and a sequential test on
each that knows its own noise.

Per steady revolution (one turn of the model's drum angle φ) each figure is a residual of the
measurement against the fitted model, in %:

- ``<damper cell>.force``: the cell's once-per-revolution force against the model's, the size
  (|F_measured| / |F_model| − 1);
- ``<damper cells>.phase``, per axis (the cells of the dampers on one side, joined by ``+``:
  they share the piston's velocity, so their forces turn together, and one of them weakening
  moves the phase of all): the angle by which the measured force of the group leads the
  model's, as 100 × radians (a 1 % figure is 0.57°: a turn of the complex ratio as large as a
  1 % change of its size);
- ``energy``: the energy the instrumented dampers dissipated in the revolution, measured
  (Σ F·d(e·u), the cells' forces and the LVDTs' piston motion) against the model's;
- ``orbit``: the tub's once-per-revolution orbit size √(|X|² + |Y|²) against the model's.

The first harmonics are Σ (s − s̄)·e^(−iφ) over the revolution's samples: in steady spin, where
the test is armed, the samples are evenly spread in φ.

The test (``Cusum``) is Page's two-sided CUSUM on z = (r − b) / σ, b and σ the figure's bias and
per-revolution scatter as the fit measured them (``rig.fit``, ``[model.fitted.drift]``), with an
allowance of half the change it is to find (``shift_pct``): g⁺ ← max(0, g⁺ + z − k),
g⁻ ← max(0, g⁻ − z − k), k = shift / (2σ); it decides when g⁺ or g⁻ passes ``h``. The change
began after the last revolution at which that sum was 0 (the CUSUM's own estimate), and its size
is the median of r − b since then. σ is the larger of the fit's scatter and the figure's own
scatter in the hold so far (``successive_scatter``: from successive differences, which a step
moves by one only), so a figure noisier at this speed than in the fit's recordings is judged by
its own noise.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from rig.kinds import (
    DRIFT_ENERGY,
    DRIFT_ORBIT,
    drift_figure_names,
    drift_force_figure,
    drift_phase_figure,
)

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]

ENERGY = DRIFT_ENERGY
ORBIT = DRIFT_ORBIT
force_figure = drift_force_figure
phase_figure = drift_phase_figure  # of the cells on one axis
figure_names = drift_figure_names


def describe(figure: str, value_pct: float) -> str:
    """``damper_r1: force 14 % below`` / ``energy per revolution 6.0 % above`` / ``damper_l1:
    force phase 3.1° ahead``, for a residual ``value_pct`` of ``figure``."""
    if figure == ENERGY:
        what = "energy per revolution"
    elif figure == ORBIT:
        what = "orbit"
    else:
        channel, kind = figure.rsplit(".", 1)
        cells = channel.split("+")
        if len(cells) > 1:
            channel = f"{', '.join(cells[:-1])} and {cells[-1]} (one axis)"
        what = f"{channel}: force" if kind == "force" else f"{channel}: force phase"
        if kind == "phase":
            degrees = math.degrees(value_pct / 100.0)
            side = "ahead of" if degrees > 0 else "behind"
            return f"{what} {abs(degrees):.1f}° {side}"
    size = abs(value_pct)
    text = f"{size:.0f}" if size >= 10 else f"{size:.1f}"
    return f"{what} {text} % {'above' if value_pct > 0 else 'below'}"


def first_harmonic(values: FloatArray, phase_rad: FloatArray) -> ComplexArray:
    """(rows,) Σ (s − s̄)·e^(−iφ) · 2/n of each row of ``values`` over ``phase_rad``."""
    n = phase_rad.size
    e = np.exp(-1j * phase_rad)
    centred = values - values.mean(axis=-1, keepdims=True)
    return np.asarray(centred @ e * (2.0 / n), dtype=np.complex128)


def revolution_figures(
    phase_rad: FloatArray,
    forces: FloatArray,
    model_forces: FloatArray,
    orbit: FloatArray,
    model_orbit: FloatArray,
    energy_pair: tuple[float, float] | None,
    groups: Sequence[Sequence[int]] | None = None,
) -> FloatArray:
    """One revolution's figures in ``figure_names`` order (NaN where a model value is 0).

    ``forces`` and ``model_forces`` are (damper cells, samples); ``groups`` the cells (rows) on
    each axis, for the phases (None: each cell on its own); ``orbit`` and ``model_orbit`` (2,
    samples), x and y; ``energy_pair`` the revolution's dissipated energy (measured, model),
    None without damper cells."""
    out: list[float] = []
    if forces.shape[0]:
        measured = first_harmonic(forces, phase_rad)
        model = first_harmonic(model_forces, phase_rad)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = measured / model
        out += [100.0 * (abs(q) - 1.0) if np.isfinite(q) and q != 0 else math.nan for q in ratio]
        for rows in groups if groups is not None else [[i] for i in range(forces.shape[0])]:
            total = complex(np.sum(model[list(rows)]))
            q = complex(np.sum(measured[list(rows)])) / total if total != 0 else math.nan
            out.append(100.0 * math.atan2(q.imag, q.real) if cmath.isfinite(q) else math.nan)
    if energy_pair is not None:
        e_meas, e_model = energy_pair
        out.append(100.0 * (e_meas / e_model - 1.0) if e_model > 0 else math.nan)
    xy = first_harmonic(orbit, phase_rad)
    mxy = first_harmonic(model_orbit, phase_rad)
    size = math.sqrt(float(np.sum(np.abs(xy) ** 2)))
    model_size = math.sqrt(float(np.sum(np.abs(mxy) ** 2)))
    out.append(100.0 * (size / model_size - 1.0) if model_size > 0 else math.nan)
    return np.array(out, dtype=np.float64)


@dataclass(frozen=True, slots=True)
class Decision:
    """A figure that left its fitted value: by ``shift_pct`` (mean since the change), from the
    revolution ``since_revolution`` of the test on (0: the first armed one)."""

    figure: str
    shift_pct: float
    since_revolution: int
    decided_revolution: int


def successive_scatter(values: FloatArray) -> float:
    """The scatter of a series from its successive differences (a robust σ: 1.4826 × the median
    |difference| / √2), which a step in the series moves by one difference only: the noise of a
    figure, not its drift. NaN with fewer than 3 values."""
    finite = values[np.isfinite(values)]
    if finite.size < 3:
        return math.nan
    return float(1.4826 * np.median(np.abs(np.diff(finite))) / math.sqrt(2.0))


class Cusum:
    """Two-sided CUSUM on one figure (see the module doc); ``update`` per revolution returns a
    ``Decision`` once, when it decides. ``sigma_pct`` is the scatter it assumes, which
    ``update`` may raise for one revolution (a figure noisier than the fit saw)."""

    def __init__(self, figure: str, bias_pct: float, sigma_pct: float, shift_pct: float, h: float):
        if not (sigma_pct > 0 and math.isfinite(sigma_pct)):
            raise ValueError(f"{figure}: the scatter must be > 0, got {sigma_pct!r}")
        self.figure = figure
        self.bias = float(bias_pct)
        self.sigma = float(sigma_pct)
        self.shift = float(shift_pct)
        self.h = float(h)
        self.reset()

    def reset(self) -> None:
        self.up = 0.0
        self.down = 0.0
        self.count = 0
        self._up_from = 0  # the first revolution after the up-sum was last 0
        self._down_from = 0
        self._residuals: list[float] = []  # r − b, per revolution
        self.decided: Decision | None = None

    @property
    def statistic(self) -> float:
        """max(g⁺, g⁻) / h: 1 decides."""
        return max(self.up, self.down) / self.h

    def update(self, residual_pct: float, sigma_pct: float | None = None) -> Decision | None:
        if self.decided is not None or not math.isfinite(residual_pct):
            return None
        sigma = max(self.sigma, sigma_pct) if sigma_pct is not None else self.sigma
        n = self.count
        self.count += 1
        d = residual_pct - self.bias
        self._residuals.append(d)
        z = d / sigma
        k = 0.5 * self.shift / sigma
        self.up = max(0.0, self.up + z - k)
        self.down = max(0.0, self.down - z - k)
        if self.up == 0.0:
            self._up_from = n + 1
        if self.down == 0.0:
            self._down_from = n + 1
        if self.up > self.h or self.down > self.h:
            start = self._up_from if self.up > self.h else self._down_from
            # The median since the change: the revolution it began in counts it in part only.
            shift = float(np.median(self._residuals[start:]))
            self.decided = Decision(self.figure, shift, start, n)
            return self.decided
        return None


__all__ = [
    "ENERGY",
    "ORBIT",
    "Cusum",
    "Decision",
    "describe",
    "figure_names",
    "first_harmonic",
    "force_figure",
    "phase_figure",
    "revolution_figures",
    "successive_scatter",
]
