"""What the fit measures for the drift test: each drift figure's residual against the fitted
model, revolution by revolution over the holds it fitted, and its scatter.

The figures are the live drift test's (rig/analysis/drift.py): per damper cell its force's
once-per-revolution size and phase against the model's, the energy the instrumented dampers
dissipate per revolution, the orbit's size. Here both the measurement's and the model's
amplitudes are taken in the frame of each revolution's own forward orbit (rig/fit/
revolutions.py: the recording has no drum-angle reference), as the live test takes them against
the model's drum angle locked to the orbit. Per figure: the mean residual over all the holds'
revolutions (``bias_pct``) and the scatter of one revolution's residual about its hold's mean,
pooled over the holds (``scatter_pct``): the noise the live test normalises by.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from rig.fit.problem import RecordingProblem
from rig.fit.revolutions import orbit_frame
from rig.kinds import (
    DRIFT_ENERGY,
    DRIFT_ORBIT,
    drift_force_figure,
    drift_phase_figure,
    phase_groups,
)
from sim import RigParameters

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class FigureNoise:
    bias_pct: float
    scatter_pct: float
    revolutions: int


def _work_per_revolution(
    problem: RecordingProblem, signals: FloatArray, axes: Sequence[tuple[float, float]]
) -> FloatArray:
    """Σ_j ∫ F_j d(e_j·u) over each revolution, from (channels, samples) ``signals``."""
    channels = problem.channels
    ix = next(i for i, c in enumerate(channels) if c.role == "x")
    iy = next(i for i, c in enumerate(channels) if c.role == "y")
    x, y = signals[ix], signals[iy]
    work = np.zeros(x.size)
    for i, c in enumerate(channels):
        if c.role != "damper":
            continue
        ax, ay = axes[c.index]
        u = ax * x + ay * y
        f = signals[i]
        work[1:] += 0.5 * (f[1:] + f[:-1]) * np.diff(u)
    cumulative = np.cumsum(work)
    bounds = problem.revolutions.bounds
    return np.asarray(cumulative[bounds[1:]] - cumulative[bounds[:-1]], dtype=np.float64)


def _figures(problem: RecordingProblem, params: RigParameters) -> dict[str, FloatArray]:
    """Per figure, (revolutions,) residual in % (NaN outside what the model covers)."""
    revolutions = problem.revolutions
    n = problem.recording.times_s.size
    measured = np.stack([c.values for c in problem.channels])
    model = np.full_like(measured, np.nan)
    signals = problem.model_signals(params)
    model[:, : signals.shape[1]] = signals
    channels = problem.channels
    ix = next(i for i, c in enumerate(channels) if c.role == "x")
    iy = next(i for i, c in enumerate(channels) if c.role == "y")
    meas = orbit_frame(revolutions.amplitudes(measured), ix, iy)
    mod = orbit_frame(revolutions.amplitudes(model), ix, iy)
    out: dict[str, FloatArray] = {}
    with np.errstate(divide="ignore", invalid="ignore"):
        cells = [i for i, c in enumerate(channels) if c.role == "damper"]
        for i in cells:
            ratio = meas[i] / mod[i]
            out[drift_force_figure(channels[i].name)] = 100.0 * (np.abs(ratio) - 1.0)
        names = [channels[i].name for i in cells]
        axes = [params.dampers[channels[i].index].axis for i in cells]
        for group in phase_groups(names, axes):
            rows = [cells[names.index(g)] for g in group]
            ratio = meas[rows].sum(axis=0) / mod[rows].sum(axis=0)
            out[drift_phase_figure(group)] = 100.0 * np.angle(ratio)
        if any(c.role == "damper" for c in channels):
            axes = [d.axis for d in params.dampers]
            e_meas = _work_per_revolution(problem, np.nan_to_num(measured[:, :n]), axes)
            e_model = _work_per_revolution(problem, np.nan_to_num(model), axes)
            out[DRIFT_ENERGY] = 100.0 * (e_meas / e_model - 1.0)
        size = np.sqrt(np.abs(meas[ix]) ** 2 + np.abs(meas[iy]) ** 2)
        model_size = np.sqrt(np.abs(mod[ix]) ** 2 + np.abs(mod[iy]) ** 2)
        out[DRIFT_ORBIT] = 100.0 * (size / model_size - 1.0)
    return out


def drift_noise(
    problems: Sequence[RecordingProblem], fitted: Sequence[RigParameters]
) -> Mapping[str, FigureNoise]:
    """Each drift figure's bias and per-revolution scatter over the holds of ``problems``, with
    each recording's fitted model (``fitted``, in the same order)."""
    per_figure: dict[str, list[FloatArray]] = {}
    for problem, params in zip(problems, fitted, strict=True):
        figures = _figures(problem, params)
        for feature in problem.features:
            segment = feature.segment
            if segment.kind != "hold":
                continue
            revs = np.arange(segment.first, segment.last + 1)
            for name, values in figures.items():
                chosen = values[revs]
                per_figure.setdefault(name, []).append(chosen[np.isfinite(chosen)])
    out: dict[str, FigureNoise] = {}
    for name, holds in per_figure.items():
        holds = [h for h in holds if h.size >= 2]
        if not holds:
            continue
        everything = np.concatenate(holds)
        within = np.concatenate([h - h.mean() for h in holds])
        dof = max(everything.size - len(holds), 1)
        scatter = math.sqrt(float(np.sum(within**2)) / dof)
        out[name] = FigureNoise(float(everything.mean()), scatter, int(everything.size))
    return out


__all__ = ["FigureNoise", "drift_noise"]
