"""One recording as a least-squares problem: measured features per segment, and the model's.

A feature is a channel's once-per-revolution amplitude in the frame of the revolution's own
forward orbit (rig/fit/revolutions.py), averaged over the segment's revolutions: for a hold, one
complex number per channel (its size and its phase relative to the orbit). The model is driven
by the measured speed over the whole recording, from rest when the recording starts at rest and
otherwise after ``RUN_IN_S`` at the first speed (so that its start-up transient has died out),
and its features are taken over exactly the same samples and revolutions.

The residual of a channel in a segment is (model − measured) / |measured|: a relative error, so
an LVDT in metres and a load cell in newtons count alike, and every segment counts alike
whatever its length. A segment's residual is the RMS of its channels' relative errors; the
spin-up's bins together weigh as one hold.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from rig.fit.data import FitRecording
from rig.fit.revolutions import (
    Revolutions,
    Segment,
    SegmentRules,
    SkippedStretch,
    find_segments,
    orbit_frame,
)
from sim import LiveModel, RigParameters, Trace

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]
# A recording that starts spinning: the model runs this long at the first speed before it.
RUN_IN_S = 5.0
# Below this the drum is taken as at rest at the recording's start (rad/s, ~5 rpm).
AT_REST_RAD_S = 0.5
# The smallest amplitude a relative error is taken against: 1 µm, 0.1 N.
_FLOOR = {"x": 1e-6, "y": 1e-6, "spring": 0.1, "damper": 0.1}


@dataclass(frozen=True, slots=True)
class SegmentFeatures:
    segment: Segment
    measured: ComplexArray  # (channels,)
    scale: FloatArray  # (channels,) what the error is relative to
    weight: float
    # (channels, revolutions) the measured revolutions ``measured`` is the mean of.
    per_revolution: ComplexArray


class RecordingProblem:
    """The measured features of one recording's segments and the model's for any parameters."""

    def __init__(self, recording: FitRecording, rules: SegmentRules) -> None:
        self.recording = recording
        self.revolutions = Revolutions(recording.times_s, recording.speed_rad_s)
        segments, self.skipped = find_segments(self.revolutions, rules)
        self.channels = recording.channels
        self._x = next(i for i, c in enumerate(self.channels) if c.role == "x")
        self._y = next(i for i, c in enumerate(self.channels) if c.role == "y")
        measured = np.stack([c.values for c in self.channels])
        per_rev = orbit_frame(self.revolutions.amplitudes(measured), self._x, self._y)
        usable = np.all(np.isfinite(per_rev), axis=0)
        self._usable = usable
        n_bins = sum(1 for s in segments if s.kind == "spin-up")
        features: list[SegmentFeatures] = []
        floors = np.array([_FLOOR[c.role] for c in self.channels])
        for segment in segments:
            revs = self._revs(segment)
            if revs.size < 2:
                continue
            values = per_rev[:, revs]
            mean = values.mean(axis=1)
            spread = np.abs(values - mean[:, None]).std(axis=1) / math.sqrt(revs.size)
            scale = np.maximum.reduce([np.abs(mean), 3.0 * spread, floors])
            weight = 1.0 if segment.kind == "hold" else 1.0 / math.sqrt(n_bins)
            features.append(SegmentFeatures(segment, mean, scale, weight, values))
        self.features = tuple(features)
        last = max((f.segment.last for f in features), default=-1)
        self._end = int(self.revolutions.bounds[last + 1]) if last >= 0 else 0
        self.skipped = list(self.skipped) + [
            SkippedStretch(
                s.start_s, s.end_s, s.speed_rpm, "every revolution lost samples or is too short"
            )
            for s in segments
            if self._revs(s).size < 2
        ]

    def _revs(self, segment: Segment) -> npt.NDArray[np.int64]:
        revs = np.arange(segment.first, segment.last + 1)
        return revs[self._usable[revs]]

    @property
    def damper_rows(self) -> list[int]:
        """The rows (channels) of the damper cells, in the channels' order."""
        return [i for i, c in enumerate(self.channels) if c.role == "damper"]

    def model_trace(self, params: RigParameters) -> Trace:
        """The model driven by the measured speed up to the last sample a segment uses."""
        rec = self.recording
        times = rec.times_s[: self._end]
        omega = rec.speed_rad_s[: self._end]
        start_omega = float(omega[0])
        if start_omega < AT_REST_RAD_S:
            model = LiveModel(params, start_time_s=float(times[0]))
        else:
            model = LiveModel(
                params,
                start_time_s=float(times[0]) - RUN_IN_S,
                initial_omega_rad_s=start_omega,
            )
        return model.advance(times, omega)

    def model_signals(self, params: RigParameters, trace: Trace | None = None) -> FloatArray:
        """(channels, samples) the model's counterpart of every channel, up to the last sample
        a segment uses (of ``trace`` when given: the model at ``params``)."""
        trace = trace if trace is not None else self.model_trace(params)
        rows: list[FloatArray] = []
        springs = dampers = None
        for channel in self.channels:
            if channel.role == "x":
                rows.append(trace.x_m)
            elif channel.role == "y":
                rows.append(trace.y_m)
            elif channel.role == "spring":
                springs = trace.spring_forces_n if springs is None else springs
                rows.append(springs[channel.index])
            else:
                dampers = _interval_mean_damper_forces(trace) if dampers is None else dampers
                rows.append(dampers[channel.index])
        return np.stack(rows)

    def model_features(self, params: RigParameters) -> list[ComplexArray]:
        if not self.features:
            return []
        return self.features_of(self.model_signals(params))

    def features_of(self, signals: FloatArray) -> list[ComplexArray]:
        """Per segment, the features of ``signals`` (every channel, up to the last sample a
        segment uses), in the frame of their own orbit as the measured ones."""
        per_rev = self.per_revolution(signals)
        return [per_rev[:, self._revs(f.segment)].mean(axis=1) for f in self.features]

    def per_revolution(
        self, signals: FloatArray, orbit: ComplexArray | None = None
    ) -> ComplexArray:
        """(channels, revolutions) every revolution's amplitudes of ``signals``, turned by the
        angle of the revolution's forward orbit: their own x and y rows, or ``orbit`` when given
        (the amplitudes of x + i y of another signal set: the rows of ``signals`` need not
        hold x and y then)."""
        full = np.zeros((signals.shape[0], self.recording.times_s.size))
        full[:, : signals.shape[1]] = signals
        amplitudes = self.revolutions.amplitudes(full)
        if orbit is None:
            return orbit_frame(amplitudes, self._x, self._y)
        size = np.abs(orbit)
        turn = np.where(size > 0, np.conj(orbit) / np.where(size > 0, size, 1.0), 1.0)
        return np.asarray(amplitudes * turn[None, :], dtype=np.complex128)

    def orbit_of(self, signals: FloatArray) -> ComplexArray:
        """Every revolution's forward orbit A_x + i A_y of ``signals`` (all channels)."""
        rows = np.stack([signals[self._x], signals[self._y]])
        full = np.zeros((2, self.recording.times_s.size))
        full[:, : rows.shape[1]] = rows
        amplitudes = self.revolutions.amplitudes(full)
        return np.asarray(amplitudes[0] + 1j * amplitudes[1], dtype=np.complex128)

    def segment_revolutions(self, index: int) -> npt.NDArray[np.int64]:
        """The usable revolutions of feature ``index``'s segment."""
        return self._revs(self.features[index].segment)

    def relative_errors(self, params: RigParameters) -> list[ComplexArray]:
        """Per segment, (model − measured) / scale for every channel."""
        model = self.model_features(params)
        return [(m - f.measured) / f.scale for m, f in zip(model, self.features, strict=True)]


def _interval_mean_damper_forces(trace: Trace) -> FloatArray:
    """``interval_mean_damper_forces`` of the trace's piston velocities; with the exact law
    (the trace carries the groups' forces) a stuck damper's force is the one holding it."""
    exact = trace.group_forces_n is not None
    forces = interval_mean_damper_forces(trace.piston_speeds_m_s, trace.params, exact=exact)
    if exact:
        forces = np.where(trace.stuck, trace.damper_forces_n, forces)
    return np.asarray(forces, dtype=np.float64)


def tangent_steps(v: FloatArray) -> FloatArray:
    """(rows, samples) each sample's tangent of ``v`` as the change over one sample interval:
    the central difference, but the one-sided difference from the side away from a zero of
    ``v`` between this sample and a neighbour.

    A piston's acceleration jumps where it stops (its damper's Coulomb force turns over), so
    a chord across that instant is bent: its zero misses the piston's by up to a quarter of
    the interval times the jump's share of the acceleration (about 0.04 of a sample, always
    the same way, as friction always reverses against the motion: a phase bias of the damper
    forces that grows with the sample interval, 0.1-0.2 % of their first harmonic at 1 kS/s,
    which a fit with θD free took up as θD 0.07° off). The tangent from the other side reaches
    the zero within the interval's square."""
    steps = np.empty_like(v)
    if v.shape[-1] < 2:
        steps[...] = 0.0
        return steps
    forward = np.diff(v, axis=-1)  # v[i+1] − v[i]
    steps[..., 1:-1] = 0.5 * (forward[..., 1:] + forward[..., :-1])
    steps[..., 0] = forward[..., 0]
    steps[..., -1] = forward[..., -1]
    positive = v > 0
    after = np.zeros(v.shape, dtype=bool)  # a zero between sample i and i + 1
    after[..., :-1] = positive[..., :-1] != positive[..., 1:]
    before = np.zeros(v.shape, dtype=bool)  # a zero between sample i − 1 and i
    before[..., 1:] = after[..., :-1]
    only_after = after & ~before
    only_before = before & ~after
    backward = np.zeros_like(v)
    backward[..., 1:] = forward
    ahead = np.zeros_like(v)
    ahead[..., :-1] = forward
    steps[only_after] = backward[only_after]
    steps[only_before] = ahead[only_before]
    return steps


def interval_mean_damper_forces(
    v: FloatArray, params: RigParameters, steps: FloatArray | None = None, *, exact: bool = False
) -> FloatArray:
    """(dampers, samples) each damper's force averaged over its sample's interval (from half
    way to the previous sample to half way to the next).

    The Coulomb part of the law switches sign within microseconds as a piston passes v = 0,
    so a force sampled at points moves in steps as the parameters move a switch across a
    sample: the residual would be a staircase and its Jacobian noise. Averaged over the
    interval (the piston velocity taken along its tangent at the sample, ``tangent_steps``,
    where the mean of the smooth sign v/√(v²+ε²) is exact: Δ√(v²+ε²)/Δv), the force moves
    smoothly with the parameters, and its first harmonic is the continuous signal's: the mean,
    over a uniformly unknown offset of the sample grid, of what a card sampling at points
    reads. ``steps``: the tangents' change over a sample (default ``tangent_steps(v)``; given,
    ``v`` may be any samples, not a sequence). ``exact``: the law set-valued at v = 0 (the
    limit ε → 0 of the smooth sign: the mean of sign(v) along the tangent)."""
    law = params.damper_law
    eps = 0.0 if exact else params.stick_velocity_m_s
    half_step = 0.5 * (tangent_steps(v) if steps is None else steps)

    def mean_sign(a: FloatArray, b: FloatArray) -> FloatArray:
        da = np.sqrt(a * a + eps * eps)
        db = np.sqrt(b * b + eps * eps)
        span = b - a
        safe = np.abs(span) > 1e-12
        point = 0.5 * (a + b)
        at_point = np.sign(point) if exact else point / np.sqrt(point * point + eps * eps)
        return np.where(safe, (db - da) / np.where(safe, span, 1.0), at_point)

    sign = mean_sign(v - half_step, v + half_step)
    speed = np.minimum(np.abs(v), law.valid_speed_m_s)
    direction = np.sign(v) if exact else v / np.sqrt(v * v + eps * eps)
    smooth = direction * (law.c1 * speed + law.c0 * speed * speed)
    return np.asarray(law.c2 * sign + smooth, dtype=np.float64)


def point_damper_forces(v: FloatArray, params: RigParameters, *, exact: bool = False) -> FloatArray:
    """Each damper's force at the piston velocities ``v`` (dampers × samples) as a load cell
    sampled at those instants reads it (``Trace.damper_forces_n``'s law; ``exact``: the
    set-valued law's sign(v))."""
    law = params.damper_law
    eps = params.stick_velocity_m_s
    speed = np.minimum(np.abs(v), law.valid_speed_m_s)
    value = law.c2 + law.c1 * speed + law.c0 * speed * speed
    direction = np.sign(v) if exact else v / np.sqrt(v * v + eps * eps)
    return np.asarray(direction * value, dtype=np.float64)


def residual_vector(
    errors: Sequence[ComplexArray], features: Sequence[SegmentFeatures], keep: Sequence[bool]
) -> FloatArray:
    parts: list[FloatArray] = []
    for error, feature, use in zip(errors, features, keep, strict=True):
        if not use:
            continue
        scaled = error * (feature.weight / math.sqrt(error.size))
        parts.append(np.concatenate([scaled.real, scaled.imag]))
    return np.concatenate(parts) if parts else np.zeros(0)


def segment_residual_pct(error: ComplexArray) -> float:
    """RMS over the channels of |relative error|, in %."""
    return float(100.0 * np.sqrt(np.mean(np.abs(error) ** 2)))
