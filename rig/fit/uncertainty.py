"""The fit's stated uncertainty: a bootstrap of what its data's errors are made of.

The features a fit compares are each hold's mean once-per-revolution amplitude of every channel
(rig/fit/problem.py). Two errors stand between a measured feature and the model's at the true
parameters, and neither is the white noise that the linearised covariance s²·(JᵀJ)⁻¹ supposes:

- **The damper cells' switch, resolved to one sample.** A damper's Coulomb force C2 turns over
  within microseconds as its piston stops, twice a revolution. Sampled at points, the switch is
  placed to within a sample: the first harmonic of a sampled square wave moves by up to
  2·C2·ω·h/π as the switch slides through a sample interval h. The model's damper forces are
  averaged over each sample's interval (the mean of a point sample over an unknown sub-sample
  offset, so unbiased over offsets), but a steady speed whose revolution is a whole number of
  sample intervals (600 rpm at 1, 2 or 10 kS/s: every rate that is a multiple of 10 Hz) puts
  the switch at the same offset in every revolution of the hold: its error does not average
  out over the revolutions and stays as a phase error of the damper forces of up to half a
  sample (1.8° at 600 rpm and 1 kS/s). Right and left dampers turn over at different instants,
  so the errors differ in sign between them, as a change of θD would: this is the bias of θD
  seen with θD free (−0.22° at 1 kS/s, −0.02 to −0.03° at 10 kS/s, each 5-8 × the linearised σ;
  the radius and the damper scale move far less).
- **Noise correlated from revolution to revolution** (the speed estimate's and the phase
  lock's wander, the ramps' free vibration dying out), which a hold's mean averages less than
  white noise.

So the bootstrap replicates both. (1) The sampling: the model's damper forces at the fitted
parameters, the whole response shifted by an offset δ within one card sample (the middles of
``SAMPLING_OFFSETS`` equal strata, each recording its own: their offsets are independent),
sampled at points as the card samples them (each fit point the mean of ``samples_averaged``
card samples; the piston velocity at the shifted instants along its tangent: the velocity is
smooth, only the force switches), less the interval means the fit compares with. (2) The
noise: a moving-block bootstrap, over each segment's revolutions, of their residuals (measured
less the model at the solution) about their mean, in circular blocks of ⌈√N⌉ revolutions, so
correlated wander counts as it came and what the model follows (a ramp's free vibration) not
at all. Each replica's change of the fitted factors is the linearised one,
Δθ = −(JᵀJ)⁻¹ Jᵀ ΔR (the perturbations are a per cent or less: linear); the two parts are
independent, so their covariances (second moments) add. Should the fit leave more residual
than the replicas do (``inflation``: the model lacks something the errors above do not
explain), the covariance is scaled up by the ratio, as s² scales the linearised one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from rig.fit.problem import (
    RecordingProblem,
    interval_mean_damper_forces,
    point_damper_forces,
    residual_vector,
    tangent_steps,
)
from sim import RigParameters, Trace

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]
# Replicas at a time: each holds the damper rows of a whole recording.
_CHUNK = 16
# The sub-sample offsets the sampling's error is worked out at (the middles of as many equal
# strata of a card sample): its second moment over the offset, a smooth periodic function of
# it, to within a few per cent.
SAMPLING_OFFSETS = 16


@dataclass(frozen=True, slots=True)
class BootstrapSpread:
    """The bootstrap's covariance of the fitted factors (parameters / nominal), the replicas'
    mean shift of them, how much the fit's residual exceeds the replicas' (≥ 1: the
    covariance is scaled by it) and the number of noise replicas."""

    covariance: FloatArray
    mean_shift: FloatArray
    inflation: float
    replicas: int


def _sampling_errors(
    problem: RecordingProblem,
    params: RigParameters,
    trace: Trace,
    signals: FloatArray,
    offsets: int,
) -> list[list[ComplexArray]]:
    """Per offset, per segment: the feature error (every channel; only the damper cells'
    non-zero) of sampling the model's damper forces (``trace``, whose signals the fit
    compares are ``signals``) at points at one of ``offsets`` sub-sample offsets spread evenly
    over a card sample (the middles of equal strata), against the interval means the fit
    compares with."""
    replicas = offsets
    channels = problem.channels
    n_channels = len(channels)
    n_features = len(problem.features)
    zero = [[np.zeros(n_channels, dtype=np.complex128) for _ in range(n_features)]]
    rows = problem.damper_rows
    if not rows or not n_features:
        return zero * replicas
    orbit = problem.orbit_of(signals)
    speeds = trace.piston_speeds_m_s[[channels[r].index for r in rows]]
    exact = trace.group_forces_n is not None  # the law set-valued at v = 0 (sim/kernel_stick.py)
    rec = problem.recording
    group = max(1, rec.samples_averaged)
    step = float(np.median(np.diff(rec.times_s))) if rec.times_s.size > 1 else 0.0
    card_step = step / group
    # The piston velocity's change per second along its tangent at each sample.
    slope = tangent_steps(speeds) / step if step > 0 else np.zeros_like(speeds)
    within = (np.arange(group) - (group - 1) / 2.0) * card_step
    revs = [problem.segment_revolutions(i) for i in range(n_features)]
    # Point samples and interval means differ only where a piston stops within reach of a
    # sample (elsewhere the sign is ±1 to within 2e-4 at 50 ε, and the rest of the law is
    # smooth): worked out there only.
    near = np.abs(speeds) <= np.abs(slope) * step + 50.0 * params.stick_velocity_m_s
    where_row, where_sample = np.nonzero(near)
    v_near = speeds[near]
    slope_near = slope[near]
    steps_near = slope_near * step
    out: list[list[ComplexArray]] = []
    for first in range(0, replicas, _CHUNK):
        count = min(_CHUNK, replicas - first)
        strata = (np.arange(first, first + count) + 0.5) / replicas - 0.5
        shifts = strata * card_step
        # The whole response shifted by δ against the sample grid (so no delay between the
        # channels): the card's point samples of it less the interval means of it.
        forces = np.zeros((count * len(rows), speeds.shape[1]))
        for b, shift in enumerate(shifts):
            shifted = v_near + shift * slope_near
            total = np.zeros_like(shifted)
            for offset in within:
                total += point_damper_forces(shifted + offset * slope_near, params, exact=exact)
            total /= group
            total -= interval_mean_damper_forces(shifted, params, steps_near, exact=exact)
            forces[b * len(rows) + where_row, where_sample] = total
        per_rev = problem.per_revolution(forces, orbit)
        for b in range(count):
            error = per_rev[b * len(rows) : (b + 1) * len(rows)]
            replica = []
            for r in revs:
                full = np.zeros(n_channels, dtype=np.complex128)
                full[rows] = error[:, r].mean(axis=1)
                replica.append(full)
            out.append(replica)
    return out


def _noise_errors(
    problem: RecordingProblem, signals: FloatArray, rng: np.random.Generator, replicas: int
) -> list[list[ComplexArray]]:
    """Per replica, per segment: a moving-block bootstrap of the mean of the revolutions'
    residuals, measured less the model's (``signals``, at the solution), about their mean
    over the segment (circular blocks of ⌈√N⌉ revolutions): what the model follows (a
    ramp's free vibration) is no noise, what it does not is, correlated as it came."""
    model = problem.per_revolution(signals)
    per_feature: list[ComplexArray] = []
    blocks: list[npt.NDArray[np.intp]] = []
    for i, feature in enumerate(problem.features):
        values = feature.per_revolution - model[:, problem.segment_revolutions(i)]
        n = values.shape[1]
        residual = values - values.mean(axis=1, keepdims=True)
        per_feature.append(residual)
        length = max(1, math.ceil(math.sqrt(n)))
        blocks.append(np.arange(length))
    out: list[list[ComplexArray]] = []
    for _ in range(replicas):
        replica = []
        for residual, block in zip(per_feature, blocks, strict=True):
            n = residual.shape[1]
            starts = rng.integers(0, n, math.ceil(n / block.size))
            picks = ((starts[:, None] + block[None, :]) % n).ravel()[:n]
            replica.append(residual[:, picks].mean(axis=1))
        out.append(replica)
    return out


def bootstrap_spread(
    problems: Sequence[RecordingProblem],
    params: Sequence[RigParameters],
    jacobian: FloatArray,
    residual: FloatArray,
    *,
    replicas: int,
    seed: int,
    offsets: int = SAMPLING_OFFSETS,
) -> BootstrapSpread:
    """The covariance of the fitted factors (see the module doc): ``params`` each problem's
    model at the solution, ``jacobian`` and ``residual`` the fit's at the solution (over every
    segment, in ``residual_vector``'s order). The sampling's part is worked out over
    ``offsets`` sub-sample offsets of each recording (its own: the recordings' are
    independent), the noise's over ``replicas`` block-bootstrap replicas; the two are
    independent, so their covariances add."""
    rng = np.random.default_rng(seed)
    jtj = jacobian.T @ jacobian
    gain = np.linalg.solve(jtj, jacobian.T)  # (p, m): Δθ = −gain · ΔR
    n_params = jacobian.shape[1]
    sizes = [
        residual_vector(
            [np.zeros(len(p.channels), dtype=np.complex128)] * len(p.features),
            p.features,
            [True] * len(p.features),
        ).size
        for p in problems
    ]
    starts = np.concatenate(([0], np.cumsum(sizes)))

    def perturbation(problem: RecordingProblem, errors: Sequence[ComplexArray]) -> FloatArray:
        # The measured feature off by d: the residual (model − measured)/scale by −d/scale.
        scaled = [-d / f.scale for d, f in zip(errors, problem.features, strict=True)]
        return residual_vector(scaled, problem.features, [True] * len(problem.features))

    covariance = np.zeros((n_params, n_params))
    mean_shift = np.zeros(n_params)
    expected_left = 0.0  # the residual the replicas leave after the fit, expected
    noise_columns: list[list[FloatArray]] = [[] for _ in range(replicas)]
    for k, (problem, p) in enumerate(zip(problems, params, strict=True)):
        trace = problem.model_trace(p)
        signals = problem.model_signals(p, trace)
        sampled = _sampling_errors(problem, p, trace, signals, offsets)
        block = np.zeros((residual.size, len(sampled)))
        for j, errors in enumerate(sampled):
            block[starts[k] : starts[k + 1], j] = perturbation(problem, errors)
        shifts = -gain @ block
        covariance += shifts @ shifts.T / len(sampled)
        mean_shift += shifts.mean(axis=1)
        left = block + jacobian @ shifts
        expected_left += float(np.mean(np.sum(left * left, axis=0)))
        for b, errors in enumerate(_noise_errors(problem, signals, rng, replicas)):
            noise_columns[b].append(perturbation(problem, errors))
    if replicas:
        noise = np.stack([np.concatenate(c) for c in noise_columns], axis=1)
        shifts = -gain @ noise
        covariance += shifts @ shifts.T / replicas
        mean_shift += shifts.mean(axis=1)
        left = noise + jacobian @ shifts
        expected_left += float(np.mean(np.sum(left * left, axis=0)))
    actual = float(np.sum(residual * residual))
    inflation = max(1.0, actual / expected_left) if expected_left > 0 else 1.0
    return BootstrapSpread(
        covariance=np.asarray(inflation * covariance, dtype=np.float64),
        mean_shift=np.asarray(mean_shift, dtype=np.float64),
        inflation=inflation,
        replicas=replicas,
    )
