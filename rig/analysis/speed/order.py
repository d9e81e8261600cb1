"""The drum's speed from the once-per-revolution order of every channel (``OrderSpeed``): block
means at about ``DECIMATED_RATE_HZ``, the chirp over the last three turns with the largest share
of the channels' power near the last speed, and a phase loop that hands back a turn missed at a
change of ramp. ``rig.analysis.speed.estimate`` says where it is used and why."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from rig.analysis.speed.estimate import TWO_PI, FloatArray, SpeedEstimate
from sim import RPM_PER_RAD_S

# The order estimate without a prior works on block means at about this rate (module doc).
DECIMATED_RATE_HZ = 250.0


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
