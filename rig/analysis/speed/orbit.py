"""The drum's speed from the tub's own orbit (``OrbitSpeed``): whole turns of the orbit's angle
timed, with the drive's ramp as a prior when the session drives the rig, a parabola's
steadiness test and the turns' acceleration without it; and the orbit's angle and phase offset
the model stage and a playback align the model's drum angle by (``orbit_angle``,
``orbit_phase_offset``). ``rig.analysis.speed.estimate`` says why it is built so."""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from rig.analysis.moving_average import MovingAverage
from rig.analysis.speed.estimate import TWO_PI, FloatArray, SpeedEstimate
from rig.analysis.speed.rolling import RollingRows
from sim import RPM_PER_RAD_S

# An orbit whose minor axis is below this fraction of its major axis is timed by its position
# along the major axis (OrbitSpeed._thin_axis): 0.2, so that the ellipses of every damper
# configuration the paper studies (minor/major ~0.6-0.9) keep the orbit's own angle.
THIN_ORBIT_RATIO = 0.2


class OrbitSpeed:
    """ω from the angle of the orbit (x, y in metres), with the commanded ω as the fallback.

    ``tolerance`` (a fraction; ``ramp_tolerance`` while the prior ramps) and ``floor_rad_s``:
    how far an estimate may be from the prior before it is rejected; ``offset_time_constant_s``:
    how fast (estimate − prior) follows a new value (see the module doc)."""

    def __init__(
        self,
        sample_rate_hz: float,
        *,
        min_orbit_m: float = 3e-4,
        window_revolutions: float = 3.0,
        min_window_s: float = 0.2,
        max_window_s: float = 1.5,
        centre_window_s: float = 1.0,
        tolerance: float = 0.15,
        ramp_tolerance: float = 0.05,
        floor_rad_s: float = 10.0 / RPM_PER_RAD_S,
        offset_time_constant_s: float = 1.5,
    ) -> None:
        self.rate = float(sample_rate_hz)
        self.tolerance = tolerance
        self.ramp_tolerance = ramp_tolerance
        self.offset_time_constant_s = offset_time_constant_s
        self.floor_rad_s = floor_rad_s
        self.rejected = 0  # blocks whose orbit estimate was too far from the prior
        # Estimates far from a flat prior, (time, ω): if they agree among themselves for
        # ``persist_s`` the drum does turn at that speed, and ``disagreement`` says so.
        self._disagreeing: deque[tuple[float, float]] = deque()
        self.persist_s = 1.0
        self.disagreement: tuple[float, float] | None = None  # (orbit rpm, drive's prior rpm)
        self.min_orbit_m = min_orbit_m
        self.window_revolutions = window_revolutions
        self.min_window_s = min_window_s
        self.max_window_s = max_window_s
        # Keep every k-th sample's angle: ~1 kHz is plenty for a fit over revolutions.
        self._decimate = max(1, round(self.rate / 1000.0))
        # Without a prior: the kept samples' running mean over ~10 ms (see update).
        # The mean position (y, x) over the last ~10 ms of kept samples (no prior: module doc).
        self._smooth = MovingAverage(2, max(2, round(0.01 * self.rate / self._decimate)))
        # The kept samples of the last seconds: time, the orbit's unwrapped angle, x, y and the
        # prior ω, in one buffer appended to block by block (rig/analysis/speed/rolling.py).
        self._history = RollingRows(5, capacity=4 * round(self.rate / self._decimate))
        self._history_blocks: deque[tuple[float, int]] = deque()  # (block end time, columns)
        self._history_valid: deque[tuple[float, bool]] = deque()  # (block end time, orbit ok)
        self._offset_end = 0.0  # estimate − prior at the end of the last block
        self._centre_window_s = centre_window_s
        self._last_angle: float | None = None
        self._omega_end = 0.0  # ω handed out at the end of the last block
        self._estimate = 0.0
        self.valid = False
        self.radius_m = 0.0
        self.centre_m = (0.0, 0.0)
        self._thin = False  # the last block's orbit too thin for its angle (_thin_axis)

    def _centre(self, t_end: float) -> tuple[float, float]:
        """Mean position over the last whole turns (about a second's worth): the orbit's centre,
        which drifts slowly. Whole turns, because a mean over a part-turn is pulled towards
        that part of the orbit, and a centre that moves from block to block spoils the timing
        of whole turns below."""
        recent = self._history.since(t_end - self._centre_span(), inclusive=False)
        return _mean(recent[2]), _mean(recent[3])

    def _centre_span(self) -> float:
        span = self._centre_window_s
        if self._estimate > 0:
            period = TWO_PI / self._estimate
            span = period * max(1, math.floor(self._centre_window_s / period))
        return span

    def _thin_axis(self, t_end: float, cx: float, cy: float) -> tuple[float, float] | None:
        """The orbit's major axis (a unit vector) where, in steady spin, the orbit is too thin
        for its angle to be timed (minor/major below ``THIN_ORBIT_RATIO`` over the centre's
        whole turns), else None. Along a line, as when the dampers on one side stick, the angle
        of (x, y) jumps by ±π each time the tub passes the centre, by + or − as the noise falls,
        and whole turns cannot be counted."""
        recent = self._history.since(t_end - self._centre_span(), inclusive=False)
        if recent.shape[1] < 8:
            return None
        if float(np.ptp(recent[4])) > 1e-3 * max(float(recent[4].max()), self.floor_rad_s):
            # While the drive ramps the orbit's own angle is timed, as always: the quadrature
            # is for steady spin, where a line orbit's estimate wandered.
            return None
        dx, dy = recent[2] - cx, recent[3] - cy
        sxx, syy, sxy = float(np.dot(dx, dx)), float(np.dot(dy, dy)), float(np.dot(dx, dy))
        half_trace, half_gap = 0.5 * (sxx + syy), math.hypot(0.5 * (sxx - syy), sxy)
        major, minor = half_trace + half_gap, max(half_trace - half_gap, 0.0)
        if major <= 0.0 or math.sqrt(minor / major) >= THIN_ORBIT_RATIO:
            return None
        direction = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
        return math.cos(direction), math.sin(direction)

    def _quadrature_angle(
        self, kept: FloatArray, axis: tuple[float, float], cx: float, cy: float
    ) -> FloatArray:
        """The phase-plane angle of a thin orbit: its position s along the major axis against
        the same a quarter turn earlier (the prior's quarter period). For s = A·cos ωt that is
        atan2(A·sin ωt, A·cos ωt) = ωt, which turns once a revolution whatever the orbit's
        shape, a line included."""
        times, prior = kept[0], kept[4]
        quarter = 0.25 * TWO_PI / np.maximum(prior, self.floor_rad_s)
        earlier = self._history.since(float(times[0] - quarter.max()) - 0.01)
        ux, uy = axis
        s_earlier = (earlier[2] - cx) * ux + (earlier[3] - cy) * uy
        s = (kept[2] - cx) * ux + (kept[3] - cy) * uy
        return np.arctan2(np.interp(times - quarter, earlier[0], s_earlier), s)

    def _persistent(self, t_end: float, omega: float) -> bool:
        """Whether estimates far from the (flat) prior have agreed within 1 % for persist_s."""
        self._disagreeing.append((t_end, omega))
        while self._disagreeing and self._disagreeing[0][0] < t_end - 1.5 * self.persist_s:
            self._disagreeing.popleft()
        if not _agree([w for _, w in self._disagreeing], 0.01):
            last = self._disagreeing[-1]
            self._disagreeing.clear()
            self._disagreeing.append(last)
            return False
        return t_end - self._disagreeing[0][0] >= self.persist_s

    def update(
        self,
        times_s: FloatArray,
        x: FloatArray,
        y: FloatArray,
        fallback: FloatArray,
        *,
        prior: bool = False,
    ) -> SpeedEstimate:
        """``fallback``: ω (rad/s) per sample when the orbit cannot tell; with ``prior`` it is
        also where the drum should be (the drive's ramp-limited setpoint): the estimate follows
        its shape and is rejected when far from it."""
        n = times_s.size
        t_end = float(times_s[-1])
        step = self._decimate
        kept = self._history.append(len(range(0, n, step)))
        self._history_blocks.append((t_end, kept.shape[1]))
        kept[0] = times_s[::step]
        kept[2] = x[::step]
        kept[3] = y[::step]
        kept[4] = fallback[::step]
        cx, cy = self._centre(t_end)
        self.centre_m = (cx, cy)
        # RMS radius about the centre over every sample, without a per-sample temporary:
        # mean((x − cx)²) = mean(x²) − 2·cx·mean(x) + cx²
        mean_x, mean_y = _mean(x), _mean(y)
        square = (float(np.dot(x, x)) + float(np.dot(y, y))) / max(n, 1)
        square += -2.0 * (cx * mean_x + cy * mean_y) + cx * cx + cy * cy
        radius = math.sqrt(max(square, 0.0))
        self.radius_m = radius
        thin = False
        if prior:
            # Only the kept samples' angles (~1 kHz) go into the history, so only theirs are
            # computed: the same values as every sample's angle taken every ``step``.
            axis = self._thin_axis(t_end, cx, cy)
            thin = axis is not None
            if axis is None:
                angle = np.arctan2(y[::step] - cy, x[::step] - cx)
            else:
                angle = self._quadrature_angle(kept, axis, cx, cy)
        else:
            dx = x - cx
            dy = y - cy
            # Without a prior the orbit is all there is, also while the tub is held by its
            # dampers and its orbit is a few tens of µm: the angle of the mean position over
            # each kept sample's ~1 ms, then over the last ``smooth_s`` (10 ms: a uniform delay,
            # which timing whole turns ignores), whose noise is ~10× smaller than one sample's.
            starts = np.arange(0, n, step)
            counts = np.diff(np.append(starts, n))
            mx = np.add.reduceat(dx, starts) / counts
            my = np.add.reduceat(dy, starts) / counts
            smoothed = np.empty((2, mx.size))
            self._smooth((my, mx), smoothed)
            angle = np.arctan2(smoothed[0], smoothed[1])
        if self._last_angle is not None:
            angle = np.unwrap(np.concatenate(([self._last_angle], angle)))[1:]
        else:
            angle = np.unwrap(angle)
        self._last_angle = float(angle[-1])
        kept[1] = angle
        # Without a prior a small orbit is trusted when its angle turns steadily (below). The
        # angle changes its meaning where the orbit becomes thin or round again: whole turns
        # are not timed across that block.
        switched = thin != self._thin
        self._thin = thin
        self._history_valid.append(
            (t_end, (radius >= self.min_orbit_m or not prior) and not switched)
        )

        window = self.max_window_s
        if self._estimate > 0:
            window = min(
                self.max_window_s,
                max(self.min_window_s, self.window_revolutions * TWO_PI / self._estimate),
            )
        start = t_end - window
        # The blocks that ended before the longest window (and the centre's) began are not
        # looked at again.
        horizon = t_end - max(self.max_window_s, self._centre_window_s) - 0.5
        while self._history_blocks and self._history_blocks[0][0] < horizon:
            self._history.drop_oldest(self._history_blocks.popleft()[1])
        while self._history_valid and self._history_valid[0][0] < start:
            self._history_valid.popleft()
        window_rows = self._history.since(start)
        t, a, p = window_rows[0], window_rows[1], window_rows[4]
        span = float(t[-1] - t[0]) if t.size else 0.0
        covered = t.size > 4 and span >= 0.8 * window
        if not prior and not covered and t.size > 4 and span >= self.min_window_s:
            # No prior to fall back on: a shorter stretch (the start of a run, or just after
            # the orbit was lost) will do if it holds a whole turn.
            covered = a[-1] - a[0] >= TWO_PI
        orbit_ok = all(ok for _, ok in self._history_valid) and (
            radius >= self.min_orbit_m or not prior
        )
        slope = 0.0
        steady = False
        accel = 0.0  # the orbit's own angular acceleration (without a prior), rad/s²
        if covered and orbit_ok:
            t_mean = _mean(t)
            tc = t - t_mean
            if prior:
                ac = a - _mean(a)
                slope = float(np.dot(tc, ac) / np.dot(tc, tc))
                residual = ac - slope * tc
                # An orbit turning steadily: the angle stays within ~1 rad of its straight line.
                steady = slope > 0 and math.sqrt(_mean(residual * residual)) < 1.0
            else:
                # No prior to give the ramp's shape: the orbit's angle is fitted with a
                # parabola (a constant acceleration over the window), which also lets a ramp
                # pass the steadiness test that a straight line would fail.
                c2, c1, c0 = np.polyfit(tc, a, 2)
                residual = a - (c2 * tc * tc + c1 * tc + c0)
                rms = math.sqrt(_mean(residual * residual))
                accel = 2.0 * float(c2)
                slope = float(c1) + accel * (float(t[-1]) - t_mean)  # the fit's ω at the end
                # Noise, whose angle turns at random, strays far from any parabola.
                steady = slope > 0 and rms < 1.0
        prior_end = float(fallback[-1]) if fallback.size else 0.0
        jump = False
        if steady:
            # The value: the time the orbit took for its last whole turns, from the same point
            # of the orbit to the same point. A straight-line fit over the window would be
            # biased by the orbit's non-uniform angle when the window does not hold whole turns.
            turns = math.floor((a[-1] - a[0]) / TWO_PI)
            since = t[0]
            timed = False
            if turns >= 1:
                target = a[-1] - turns * TWO_PI
                i = int(np.searchsorted(a, target, side="right")) - 1
                if 0 <= i < a.size - 1 and a[i + 1] > a[i]:
                    crossing = t[i] + (target - a[i]) / (a[i + 1] - a[i]) * (t[i + 1] - t[i])
                    if t[-1] > crossing:
                        slope = turns * TWO_PI / (t[-1] - crossing)
                        since = crossing
                        timed = True
            if not prior and timed:
                # The mean over whole turns lags a ramp by half their time: add the rise the
                # orbit's acceleration gives from their middle to the end. The acceleration
                # from the speeds of successive whole turns where there are two or more (the
                # parabola's is biased by the orbit's ellipticity; a turn's time is not).
                if turns >= 2:
                    accel = _turn_acceleration(t, a, turns)
                slope += accel * 0.5 * (t_end - since)
            if prior:
                # The mean over the window lags a ramp: add the prior's rise from its mean over
                # the same stretch to its end (zero in steady spin).
                rise = prior_end - _mean(p[t >= since])
                slope += rise
                # While the drive ramps (the tub's free vibration is excited then) an estimate
                # must agree closely; in steady spin a drive whose speed is a little off its
                # setpoint is still measured.
                ramping = abs(rise) > 1e-3 * max(prior_end, 1.0)
                tolerance = self.ramp_tolerance if ramping else self.tolerance
                if ramping:
                    self._disagreeing.clear()
                if abs(slope - prior_end) <= max(tolerance * prior_end, self.floor_rad_s):
                    self._disagreeing.clear()
                    self.disagreement = None
                elif not ramping and self._persistent(t_end, slope):
                    # A drum that turns steadily at another speed than the drive was asked for
                    # (a drive whose setpoint scale is off, a slipping belt): believe the orbit,
                    # at once when it is first found (it has persisted: it is no beat).
                    jump = self.disagreement is None
                    self.disagreement = (slope * RPM_PER_RAD_S, prior_end * RPM_PER_RAD_S)
                else:
                    steady = False
                    self.rejected += 1
        if steady:
            self._estimate = slope
            self.valid = True
            offset = slope - prior_end if prior else 0.0
            if prior:
                # The drive's departure from its prior changes slowly; what changes from one
                # block to the next is the free vibration's doing: follow it a part at a time,
                # a first-order filter stepped by the block's own length (the same filter
                # whatever the block size).
                gain = 1.0 if jump else -math.expm1(-n / self.rate / self.offset_time_constant_s)
                offset = self._offset_end + gain * (offset - self._offset_end)
                slope = prior_end + offset
                # The prior's shape across the block, offset by the estimate's difference from
                # it (interpolated from the last block's, so ω has no step).
                omega = (
                    np.asarray(fallback, dtype=np.float64)
                    + np.linspace(self._offset_end, offset, n + 1)[1:]
                )
            else:
                omega = (
                    np.linspace(self._omega_end, slope, n + 1)[1:] if n > 1 else np.array([slope])
                )
            self._omega_end = slope
            self._offset_end = offset
            return SpeedEstimate(omega, "orbit", True)
        self.valid = False
        if prior:
            self._estimate = prior_end
        # else: the window stays that of the last speed measured (a lost orbit is looked for
        # again over its last few turns, not over a window many turns long)
        self._omega_end = prior_end
        self._offset_end = 0.0
        return SpeedEstimate(np.asarray(fallback, dtype=np.float64), "setpoint", False)


def _mean(values: FloatArray) -> float:
    """``np.mean`` of a 1-d array (the same value: the same sum over the same count), without
    its wrapper's cost (a few calls a block)."""
    return float(np.add.reduce(values)) / values.size


def _turn_acceleration(t: FloatArray, a: FloatArray, turns: int) -> float:
    """rad/s²: the slope of the speeds of the last ``turns`` whole turns of the unwrapped angle
    ``a`` at times ``t``, each turn's speed 2π over its time, at its middle."""
    rising = np.maximum.accumulate(a)
    targets = rising[-1] - TWO_PI * np.arange(turns, -1, -1)
    times = np.interp(targets, rising, t)
    durations = np.diff(times)
    if np.any(durations <= 0):
        return 0.0
    speeds = TWO_PI / durations
    middles = times[:-1] + 0.5 * durations
    mc = middles - middles.mean()
    return float(np.dot(mc, speeds - speeds.mean()) / np.dot(mc, mc))


def _agree(values: list[float], fraction: float) -> bool:
    return max(values) - min(values) <= fraction * max(values)


def orbit_phase_offset(
    x_meas: FloatArray, y_meas: FloatArray, x_model: FloatArray, y_model: FloatArray
) -> tuple[float, float]:
    """(angle by which the measured orbit leads the model's, rad; model orbit RMS radius, m).

    The amplitude-weighted circular mean of the angle between the two (centred) orbits over the
    same samples: angle(Σ z_meas · conj(z_model))."""
    if not x_model.size:
        return 0.0, 0.0
    a, b, c, d = (v - np.add.reduce(v) / v.size for v in (x_meas, y_meas, x_model, y_model))
    return orbit_angle(a, b, c, d), math.sqrt((np.dot(c, c) + np.dot(d, d)) / c.size)


def orbit_angle(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> float:
    """The angle by which the orbit (a, b) leads (c, d), both centred (rad):
    angle(Σ (a + ib)·(c − id)), in real dot products (no complex temporaries)."""
    real = float(np.dot(c, a)) + float(np.dot(d, b))
    imaginary = float(np.dot(c, b)) - float(np.dot(d, a))
    return math.atan2(imaginary, real)
