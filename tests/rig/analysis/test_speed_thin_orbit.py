"""The LVDT speed estimate on an orbit too thin for its angle: the tub along a line, as when the
dampers on one side stick (300 rpm, 2R4L)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig.analysis.speed.orbit import OrbitSpeed

RATE = 10_000.0


@pytest.mark.parametrize("minor", [0.0, 0.0085, 0.1])
@pytest.mark.parametrize("axis_deg", [5.0, 75.0, 140.0])
def test_a_thin_orbit_is_timed_at_the_drums_speed(minor: float, axis_deg: float) -> None:
    """The drum at 300.6 rpm, the drive's setpoint at 300: the estimate finds 300.6 within
    0.02 % on every block of the last 5 s (the orbit's angle, jumping ±π at each pass through
    the centre as the noise fell, wandered 297.8–301.7 rpm)."""
    true_rpm, prior_rpm = 300.6, 300.0
    omega = true_rpm * 2 * math.pi / 60
    estimate = OrbitSpeed(RATE, min_orbit_m=3e-4)
    rng = np.random.default_rng(4)
    n = round(RATE / 20)
    a = math.radians(axis_deg)
    for k in range(200):  # 10 s
        t = (k * n + np.arange(n)) / RATE
        phase = omega * t
        u = 1e-3 * (np.cos(phase) + 0.08 * np.cos(2 * phase + 1.0))
        v = 1e-3 * minor * np.sin(phase)
        x = 1e-4 + u * math.cos(a) - v * math.sin(a) + 3e-6 * rng.standard_normal(n)
        y = -3e-4 + u * math.sin(a) + v * math.cos(a) + 3e-6 * rng.standard_normal(n)
        prior = np.full(n, prior_rpm * 2 * math.pi / 60)
        speed = estimate.update(t, x, y, prior, prior=True)
        if k >= 100:
            assert speed.source == "orbit"
            assert speed.rpm == pytest.approx(true_rpm, rel=2e-4)


def test_a_round_orbit_keeps_its_own_angle() -> None:
    """A round orbit is timed by its angle as before: the thin orbit's axis is not looked for."""
    estimate = OrbitSpeed(RATE, min_orbit_m=3e-4)
    n = round(RATE / 20)
    omega = 600 * 2 * math.pi / 60
    for k in range(60):
        t = (k * n + np.arange(n)) / RATE
        x, y = 4e-3 * np.cos(omega * t), 5e-3 * np.sin(omega * t)
        estimate.update(t, x, y, np.full(n, omega), prior=True)
        assert estimate._thin_axis(float(t[-1]), 0.0, 0.0) is None
