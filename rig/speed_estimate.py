"""The drum speed, block by block: from a tach, from the drive's speed monitor, or from the tub's
own orbit.

Without a speed sensor the LVDTs tell the speed: the unbalance turns once per revolution and, in
steady spin, drives the tub round an orbit once per revolution, so the angle of z = (x − x̄) +
i(y − ȳ) advances by 2π per revolution. ``OrbitSpeed`` unwraps that angle sample by sample; over
the last few revolutions (about 3) ω is the whole turns made divided by the time they took,
measured from one point of the orbit back to the same point. The orbit is an ellipse, not a
circle, so its angle does not advance uniformly within a revolution; timing whole turns makes that
irrelevant (a straight-line fit over a window of whole blocks would be biased by it, by 0.25 % at
600 rpm). A straight-line fit still checks that the angle rises steadily.

Whole turns give the mean speed over the window, which lags a ramp by half the window (15 % at
300 rpm on a 150 rpm/s ramp), and at low speed the tub's free vibration (x mode ≈ 0.5 Hz, y ≈
2.9 Hz, excited when the tub breaks free of its dampers) bends the orbit so that a turn can be
missed or gained. When the session drives the rig it knows where the drum should be: the setpoint
followed along the drive's ramp (``daq.drive.DriveFollower``, the *prior*). The orbit then gives
the level and the prior the shape: the estimate at the block's end is the orbit's mean speed plus
the prior's rise from its mean over the window to its end, so a ramp is followed without lag; an
estimate further than ``tolerance`` from the prior is rejected and the prior used, and the
difference between estimate and prior, which a real drive changes slowly (a belt's slip, a
setpoint scale a little off), follows its new value with a time constant of
``offset_time_constant_s`` (1.5 s). The orbit's own speed over three turns is not steady even
when the drum is: the free vibration the ramp excited beats with the forced orbit for seconds
after it (±2 % turn to turn at 300 rpm on the simulated rig), and a speed that followed it
within a few blocks split one hold into two; over 1.5 s the beat averages out (±0.3 %), and one
turn gained or missed moves the speed little. In steady spin the prior is flat, so the estimate
converges to the orbit's own mean, exact on a periodic orbit.

Without a prior (a TDMS file has no setpoint trace) the measurement is all there is.
``OrbitSpeed`` without a prior takes the angle of the position averaged over ~10 ms (so the held
tub's orbit of tens of µm is timed too), fits a parabola for its steadiness test (a ramp passes
it, noise does not), and moves the mean over whole turns to the block's end by the acceleration
the successive turns show; exact in steady spin, it loses the drum below ~300 rpm, where the
tub's free vibration bends the orbit. ``OrderSpeed`` follows the once-per-revolution order of
every channel instead (the LVDTs and the load cells: the damper cells carry the unbalance force
even while the tub is held): block means at ~250 Hz (``DECIMATED_RATE_HZ``; the drum turns at
most ~23 Hz, 1400 rpm, so a turn has 10 points and more; a 4 ms mean is a uniform delay, which
no frequency feels, and its first null falls on the decimated rate, so little folds into the
spin band), the chirp over the last three turns with the largest share of the channels' power,
found near the last speed within the drive's acceleration limits, and a phase loop that hands
back a turn missed at a change of ramp (``OrderSpeed`` says how). The session's speed stage
uses the order and, where the orbit is large and its whole turns agree, the orbit's timing.

A tub held by its friction dampers (at rest, during the slow distribution phase of a spin-up)
does not orbit: its LVDTs show noise, whose angle turns at random. The estimate is trusted only
while the orbit radius exceeds ``min_orbit_m`` and the fitted angle rises steadily; otherwise the
caller's fallback is used (the commanded speed: the drive follows its setpoint), and the result
says which source was used.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from rig.rolling import RollingRows
from sim import RPM_PER_RAD_S

FloatArray = npt.NDArray[np.float64]
TWO_PI = 2.0 * math.pi

SpeedSource = Literal["tach", "monitor", "orbit", "setpoint"]
# The order estimate without a prior works on block means at about this rate (module doc).
DECIMATED_RATE_HZ = 250.0
# An orbit whose minor axis is below this fraction of its major axis is timed by its position
# along the major axis (OrbitSpeed._thin_axis): 0.2, so that the ellipses of every damper
# configuration the paper studies (minor/major ~0.6-0.9) keep the orbit's own angle.
THIN_ORBIT_RATIO = 0.2


@dataclass(frozen=True, slots=True)
class SpeedEstimate:
    """ω at every sample of a block (rad/s), the source it came from, and its value at the end."""

    omega_rad_s: FloatArray
    source: SpeedSource
    measured: bool  # from the rig itself (tach, monitor, orbit) rather than the setpoint

    @property
    def rpm(self) -> float:
        return float(self.omega_rad_s[-1]) * RPM_PER_RAD_S if self.omega_rad_s.size else 0.0


class TachSpeed:
    """A counter's pulse frequency (Hz) → ω; a tach reading 0 Hz means the drum stopped."""

    def __init__(self, pulses_per_rev: float) -> None:
        self._factor = TWO_PI / pulses_per_rev

    def update(self, hz: FloatArray) -> SpeedEstimate:
        return SpeedEstimate(np.maximum(hz, 0.0) * self._factor, "tach", True)


class MonitorSpeed:
    """The drive's analog speed monitor (V) → ω."""

    def __init__(self, volts_per_rpm: float) -> None:
        self._factor = 1.0 / (volts_per_rpm * RPM_PER_RAD_S)

    def update(self, volts: FloatArray) -> SpeedEstimate:
        return SpeedEstimate(np.maximum(volts, 0.0) * self._factor, "monitor", True)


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
        self._smooth = max(2, round(0.01 * self.rate / self._decimate))
        self._tail_x = np.zeros(0)
        self._tail_y = np.zeros(0)
        # The kept samples of the last seconds: time, the orbit's unwrapped angle, x, y and the
        # prior ω, in one buffer appended to block by block (rig/rolling.py).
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
            mx = np.concatenate((self._tail_x, np.add.reduceat(dx, starts) / counts))
            my = np.concatenate((self._tail_y, np.add.reduceat(dy, starts) / counts))
            k, carried = self._smooth, self._tail_x.size
            self._tail_x, self._tail_y = mx[-(k - 1) :], my[-(k - 1) :]
            angle = np.arctan2(_running_mean(my, k, carried), _running_mean(mx, k, carried))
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


class OrderSpeed:
    """ω from the once-per-revolution order that every channel carries, without a prior.

    ``sample_rate_hz``: the block's rate; ``rows`` passed to ``update`` are the channels in SI
    units (LVDTs first: ``orbit_rows`` are their positions), decimated inside to about
    ``decimated_rate_hz`` by block means (see the module doc for why 250 Hz suffices).
    ``accel_rpm_per_s`` / ``brake_rpm_per_s``: how fast the drive can change the speed (the rig
    file's ``[drive]``), which bounds how far the estimate looks from one block to the next.
    """

    def __init__(
        self,
        sample_rate_hz: float,
        *,
        orbit_rows: Sequence[int] = (0, 1),
        accel_rpm_per_s: float = 150.0,
        brake_rpm_per_s: float = 300.0,
        decimated_rate_hz: float = DECIMATED_RATE_HZ,
        min_rpm: float = 30.0,
        max_rpm: float = 1500.0,
        window_turns: float = 3.0,
        min_window_s: float = 0.3,
        max_window_s: float = 2.0,
        min_share: float = 0.5,
    ) -> None:
        self._step = max(1, round(sample_rate_hz / decimated_rate_hz))
        rate = sample_rate_hz / self._step
        # margin: a drive that is a little quicker than its rig file says is still followed
        self._accel = 1.5 * accel_rpm_per_s / RPM_PER_RAD_S
        self._brake = 1.5 * brake_rpm_per_s / RPM_PER_RAD_S
        self._omega_min = min_rpm / RPM_PER_RAD_S
        # at least 8 decimated samples a turn
        self._omega_max = min(max_rpm / RPM_PER_RAD_S, TWO_PI * rate / 8.0)
        self._window_turns = window_turns
        self._min_window_s = min_window_s
        self._max_window_s = max_window_s
        self._min_share = min_share
        self._orbit_rows = list(orbit_rows)
        self._carry_t = np.zeros(0)
        self._carry: FloatArray | None = None
        self._t = np.zeros(0)
        self._rows: FloatArray | None = None
        self._norm = np.zeros(0)
        self.locked = False
        self.alpha_rad_s2 = 0.0
        self.phase_time_constant_s = 1.0
        # (block end time, phase handed out there, correction in it) and the phase loop's state
        self._phase: deque[tuple[float, float, float]] = deque()
        self._fit: tuple[float, npt.NDArray[np.complex128], FloatArray] | None = None
        self._reference: npt.NDArray[np.complex128] | None = None
        self._error_raw = 0.0
        self._error = 0.0
        self._omega_end = 0.0
        self._t_end = 0.0

    def update(self, times_s: FloatArray, rows: FloatArray) -> SpeedEstimate:
        n = times_s.size
        t, decimated = self._decimate(times_s, np.asarray(rows, dtype=np.float64))
        self._rows = decimated if self._rows is None else np.hstack((self._rows, decimated))
        self._t = np.concatenate((self._t, t))
        t_end = float(times_s[-1])
        keep = self._t > t_end - self._max_window_s - 0.1
        self._t, self._rows = self._t[keep], self._rows[:, keep]
        was_locked = self.locked
        omega = self._estimate(t_end)
        start, t_start, self._t_end = self._omega_end, self._t_end, t_end
        if omega is None:
            self.locked = False
            self._omega_end = 0.0
            self._phase.clear()
            return SpeedEstimate(np.zeros(n), "setpoint", False)
        self.locked = True
        self._omega_end = omega
        correction = self._phase_correction(was_locked, t_end - t_start if was_locked else 0.0)
        ramp = np.linspace(start, omega, n + 1)[1:]
        if correction:
            ramp = ramp + correction / max(t_end - t_start, 1e-9)
        # the output phase at the block's end (times are the samples'; the block spans n of them)
        advance = float(np.sum(ramp)) * (t_end - float(times_s[0])) / max(n - 1, 1)
        last = self._phase[-1][1] if self._phase else 0.0
        self._phase.append((t_end, last + advance, correction))
        while len(self._phase) > 2 and self._phase[1][0] < t_end - self._max_window_s - 0.5:
            self._phase.popleft()
        return SpeedEstimate(ramp, "orbit", True)

    def _phase_correction(self, was_locked: bool, dt: float) -> float:
        """rad to add to this block's turning: the drum's phase, as the channels show it at the
        window's middle, against the phase handed out (the integral of ω) at that time. Both
        agree up to a constant per channel while the estimate follows the drum; the speeds
        at the window's end, extrapolated along its chirp, miss a little after each change of
        ramp, and that miss, which would stay in the turns counted, is taken back a part per
        block. Corrections handed out after the window's middle are not in what it shows yet
        (a Smith predictor), so the loop does not overshoot."""
        fit = self._fit
        if fit is None or not self._phase:
            self._reference = None
            return 0.0
        t_mid, m0, norm = fit
        times = np.array([p[0] for p in self._phase])
        phases = np.array([p[1] for p in self._phase])
        handed = float(np.interp(t_mid, times, phases))
        relative = m0 * np.exp(-1j * handed)
        if not was_locked or self._reference is None or self._reference.shape != m0.shape:
            self._reference = relative / np.maximum(np.abs(relative), 1e-300)
            self._error_raw = 0.0
            self._error = 0.0
            return 0.0
        raw = float(np.angle(np.sum(norm * relative * np.conj(self._reference))))
        self._error += math.remainder(raw - self._error_raw, TWO_PI)
        self._error_raw = raw
        pending = sum(c for t, _, c in self._phase if t > t_mid)
        remaining = self._error - pending
        gain = min(1.0, dt / self.phase_time_constant_s)
        # never more than a tenth of the speed: the speed handed out stays the drum's
        limit = 0.1 * self._omega_end * dt
        return float(np.clip(gain * remaining, -limit, limit))

    def _decimate(self, times_s: FloatArray, rows: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Means of consecutive groups of ``step`` samples (a partial group waits for the next
        block); a sample that is not a number counts as 0 (a gap)."""
        rows = np.nan_to_num(rows, nan=0.0, posinf=0.0, neginf=0.0)
        if self._carry is not None and self._carry.shape[1]:
            rows = np.hstack((self._carry, rows))
            times_s = np.concatenate((self._carry_t, times_s))
        groups = times_s.size // self._step
        used = groups * self._step
        self._carry, self._carry_t = rows[:, used:], times_s[used:]
        t = times_s[:used].reshape(groups, self._step).mean(axis=1)
        return t, rows[:, :used].reshape(rows.shape[0], groups, self._step).mean(axis=2)

    def _shares(
        self, tau: FloatArray, weighted: FloatArray, omegas: FloatArray, alpha: float
    ) -> FloatArray:
        """Each channel's share of its power at each candidate chirp (ω at the window's middle,
        acceleration α): 1 for a pure sinusoid at that chirp, ~3/samples for noise."""
        theta = np.outer(omegas, tau) + 0.5 * alpha * tau * tau
        # (real products: numpy's complex matrix product is many times slower here)
        real, imag = weighted @ np.cos(theta).T, weighted @ np.sin(theta).T
        shares: FloatArray = (real * real + imag * imag) * self._norm[:, None]
        return shares

    def _turning(self, shares: FloatArray) -> npt.NDArray[np.bool_]:
        """Where the orbit turns: the unbalance force rotates, so it moves the tub in x and in y
        at once, each with at least half ``min_share`` of its power; the tub's free vibration
        at a natural frequency moves it along one axis (x ≈ 0.5 Hz, y ≈ 2.9 Hz), and a load
        cell may ring on its own (a damper's stick-slip)."""
        orbit = shares[self._orbit_rows]
        turning: npt.NDArray[np.bool_] = np.all(orbit >= 0.5 * self._min_share, axis=0) & (
            orbit.sum(axis=0) >= self._min_share
        )
        return turning

    def _estimate(self, t_end: float) -> float | None:
        assert self._rows is not None
        if self._t.size < 8 or self._t[-1] - self._t[0] < self._min_window_s:
            return None
        window = self._max_window_s
        if self.locked:
            turns_s = self._window_turns * TWO_PI / max(self._omega_end, 1e-3)
            window = min(self._max_window_s, max(self._min_window_s, turns_s))
        keep = self._t >= self._t[-1] - window
        t, rows = self._t[keep], self._rows[:, keep]
        t_mid = 0.5 * float(t[0] + t[-1])
        tau = t - t_mid
        span = float(t[-1] - t[0])
        resolution = TWO_PI / span  # rad/s: one bin of the window
        rows = rows - rows.mean(axis=1, keepdims=True)
        # The search sees the rows without their linear trend (the tub's drift as it breaks
        # free, a load cell's creep); the fit below does not, since a trend removed over a
        # window that is not whole turns would bend the sinusoid's phase.
        unit = tau / max(float(np.max(np.abs(tau))), 1e-12)
        detrended = rows - np.outer(rows @ unit / float(unit @ unit), unit)
        hann = np.hanning(t.size + 2)[1:-1]
        power = (detrended * detrended) @ hann
        self._norm = np.where(power > 0, 2.0 / (hann.sum() * np.where(power > 0, power, 1.0)), 0.0)
        if self.locked:
            # Near where the drum was, within what the drive can do since the last block.
            alpha = self.alpha_rad_s2
            centre = self._omega_end + alpha * (t_mid - self._t_end)
            half = max(0.5 * resolution, max(self._accel, self._brake) * (t_end - self._t_end))
            grid = np.linspace(centre - half, centre + half, 17)
            grid = grid[(grid >= 0.5 * self._omega_min) & (grid <= self._omega_max)]
            if grid.size < 3:
                return None
            total = self._shares(tau, detrended * hann, grid, alpha).sum(axis=0)
            omega = float(grid[int(np.argmax(total))])
        else:
            # Anywhere, with at least two turns in the window, and seen by the orbit: a load
            # cell alone may ring at its own frequency (a damper's stick-slip).
            grid = np.arange(
                max(self._omega_min, 2.0 * resolution), self._omega_max, resolution / 4
            )
            if grid.size == 0:
                return None
            shares = self._shares(tau, detrended * hann, grid, 0.0)
            total = np.where(self._turning(shares), shares.sum(axis=0), 0.0)
            k = int(np.argmax(total))
            if total[k] <= 0:
                return None
            omega, alpha = float(grid[k]), 0.0
        omega, alpha = _chirp_peak(tau, rows * hann, self._norm, omega, alpha, resolution)
        if omega <= 0 or (not self.locked and omega < 2.0 * resolution):
            return None
        shares = self._shares(tau, rows * hann, np.array([omega]), alpha)[:, 0]
        if shares.sum() < self._min_share or (not self.locked and not self._turning(shares)):
            return None
        self.alpha_rad_s2 = float(np.clip(alpha, -self._brake, self._accel))
        theta = omega * tau + 0.5 * alpha * tau * tau
        m0 = (rows * hann) @ np.cos(theta) - 1j * ((rows * hann) @ np.sin(theta))
        self._fit = (t_mid, m0, self._norm.copy())
        return max(0.0, omega + self.alpha_rad_s2 * (t_end - t_mid))


def _chirp_peak(
    tau: FloatArray,
    weighted: FloatArray,
    norm: FloatArray,
    omega: float,
    alpha: float,
    resolution: float,
) -> tuple[float, float]:
    """(ω, α) of the largest weighted sum of the channels' power along the chirp
    exp(i(ω τ + α τ²/2)), by Newton steps from (``omega``, ``alpha``): the maximum of the
    windowed chirp periodogram, not a grid point, so no interpolation bias. ``weighted``: the
    rows times the window; the steps are limited to half a bin, so it stays on its peak."""
    t2 = tau * tau
    moments = np.vstack((np.ones_like(tau), tau, t2, t2 * tau, t2 * t2)).T  # T × 5
    alpha_step = 4.0 * resolution / max(float(tau[-1] - tau[0]), 1e-12)
    for _ in range(4):
        theta = omega * tau + 0.5 * alpha * t2
        m = (weighted * np.cos(theta)) @ moments - 1j * ((weighted * np.sin(theta)) @ moments)
        m0, m1, m2, m3, m4 = m.T
        m0c = np.conj(m0)
        g_w = float(np.sum(norm * 2.0 * np.real(m0c * -1j * m1)))
        g_a = float(np.sum(norm * np.real(m0c * -1j * m2)))
        h_ww = float(np.sum(norm * 2.0 * (np.abs(m1) ** 2 - np.real(m0c * m2))))
        h_aa = float(np.sum(norm * 0.5 * (np.abs(m2) ** 2 - np.real(m0c * m4))))
        h_wa = float(np.sum(norm * (np.real(np.conj(m1) * m2) - np.real(m0c * m3))))
        det = h_ww * h_aa - h_wa * h_wa
        if h_ww < 0 and h_aa < 0 and det > 0:
            d_w = -(h_aa * g_w - h_wa * g_a) / det
            d_a = -(h_ww * g_a - h_wa * g_w) / det
        elif h_ww < 0:
            d_w, d_a = -g_w / h_ww, 0.0
        else:
            break
        omega += float(np.clip(d_w, -0.5 * resolution, 0.5 * resolution))
        alpha += float(np.clip(d_a, -alpha_step, alpha_step))
        if abs(d_w) < 1e-7 * max(omega, 1.0) and abs(d_a) < 1e-5:
            break
    return omega, alpha


def _mean(values: FloatArray) -> float:
    """``np.mean`` of a 1-d array (the same value: the same sum over the same count), without
    its wrapper's cost (a few calls a block)."""
    return float(np.add.reduce(values)) / values.size


def _running_mean(values: FloatArray, k: int, carried: int) -> FloatArray:
    """The mean of each value and the k − 1 before it (fewer at the start), for the values after
    the first ``carried`` (those carried over from the last block)."""
    sums = np.cumsum(np.concatenate(([0.0], values)))
    ends = np.arange(carried + 1, values.size + 1)
    begins = np.maximum(ends - k, 0)
    return (sums[ends] - sums[begins]) / (ends - begins)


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
