"""Speed from the orbit, tach and monitor; the per-revolution comparison on known signals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig.comparison import Comparison, ForceChannel, summarise
from rig.speed_estimate import MonitorSpeed, OrbitSpeed, TachSpeed, orbit_phase_offset

RATE = 10_000.0


def _orbit(rpm: float, blocks: int, amplitude: tuple[float, float] = (4.5e-3, 5.4e-3)) -> list:
    w = rpm * 2 * math.pi / 60
    out = []
    for b in range(blocks):
        t = (b * 1000 + np.arange(1000)) / RATE
        # An ellipse with a second harmonic: its angle does not advance uniformly.
        x = amplitude[0] * np.cos(w * t + 3) + 3e-4 * np.cos(2 * w * t) + 1e-3
        y = amplitude[1] * np.sin(w * t + 2.7) - 2e-3
        out.append((t, x, y))
    return out


@pytest.mark.parametrize("rpm", [300.0, 600.0, 800.0, 1200.0])
def test_orbit_speed_times_whole_turns(rpm: float) -> None:
    estimator = OrbitSpeed(RATE)
    for t, x, y in _orbit(rpm, 25):
        estimate = estimator.update(t, x, y, np.zeros(t.size))
    assert estimate.source == "orbit" and estimate.measured
    assert estimate.rpm == pytest.approx(rpm, rel=5e-4)


def test_a_stuck_tub_falls_back_to_the_setpoint() -> None:
    estimator = OrbitSpeed(RATE, min_orbit_m=3e-4)
    rng = np.random.default_rng(0)
    for b in range(20):
        t = (b * 1000 + np.arange(1000)) / RATE
        noise = 1e-5 * rng.standard_normal((2, 1000))
        estimate = estimator.update(t, noise[0], noise[1], np.full(1000, 9.42))
    assert estimate.source == "setpoint" and not estimate.measured
    assert estimate.rpm == pytest.approx(90.0, rel=1e-3)


def test_tach_and_monitor() -> None:
    assert TachSpeed(2.0).update(np.array([20.0])).rpm == pytest.approx(600.0)
    assert TachSpeed(1.0).update(np.array([-1.0])).rpm == 0.0
    assert MonitorSpeed(0.01).update(np.array([6.0])).rpm == pytest.approx(600.0)


def test_orbit_phase_offset_sign() -> None:
    t = np.arange(1000) / RATE
    w = 2 * math.pi * 10
    lead, radius = orbit_phase_offset(
        np.cos(w * t + 0.3), np.sin(w * t + 0.3), np.cos(w * t), np.sin(w * t)
    )
    assert lead == pytest.approx(0.3, abs=1e-6) and radius == pytest.approx(1.0, rel=1e-3)


def test_revolution_figures_on_known_signals() -> None:
    rpm = 600.0
    w = rpm * 2 * math.pi / 60
    forces = [ForceChannel("damper", "damper", (math.sin(0.5), math.cos(0.5)))]
    comparison = Comparison(RATE, forces, steady_window_s=1.0)
    for b in range(30):
        t = (b * 1000 + np.arange(1000)) / RATE
        phase = w * t
        # Measured: 5 mm lagging 170° in x, 6 mm lagging 160° in y; model 4 mm and 5 mm, 175°.
        x = 5e-3 * np.cos(phase - math.radians(170))
        y = 6e-3 * np.sin(phase - math.radians(160))
        xs = 4e-3 * np.cos(phase - math.radians(175))
        ys = 5e-3 * np.sin(phase - math.radians(175))
        f = 80.0 * np.sin(phase)
        comparison.update(
            b * 1000,
            phase,
            np.full(1000, w),
            x,
            y,
            xs,
            ys,
            np.zeros(1000),
            f[None, :],
            0.9 * f[None, :],
        )
    rev = comparison.revolutions[-1]
    assert rev.speed_rpm == pytest.approx(600.0)
    assert rev.duration_s == pytest.approx(0.1, abs=2e-4)
    assert rev.amplitude_x_measured_mm == pytest.approx(5.0, rel=2e-3)
    assert rev.amplitude_y_model_mm == pytest.approx(5.0, rel=2e-3)
    assert rev.error_x_pct == pytest.approx(-20.0, abs=0.5)
    assert rev.phase_lag_x_measured_deg == pytest.approx(170.0, abs=0.5)
    assert rev.phase_lag_y_measured_deg == pytest.approx(160.0, abs=0.5)
    assert rev.phase_lag_x_model_deg == pytest.approx(175.0, abs=0.5)
    assert rev.forces[0].amplitude_measured_n == pytest.approx(80.0, rel=2e-3)
    assert rev.forces[0].error_pct == pytest.approx(-10.0, abs=0.3)
    assert rev.energy_per_rev_model_j == 0.0
    summary = comparison.running_summary()
    assert summary is not None and summary.steady and 9 <= summary.revolutions <= 11
    assert summary.amplitude_y_measured_mm == pytest.approx(6.0, rel=2e-3)
    final = comparison.final_summary()
    assert final is not None and final.error_y_pct == pytest.approx(-16.7, abs=0.3)
    assert "amplitude x (mm)" in final.table()
    assert summarise([], 1.0) is None


def test_measured_energy_from_damper_force_and_piston_motion() -> None:
    """A damper of constant friction F moving ±A along its axis dissipates 4·F·A a turn."""
    w = 2 * math.pi * 10
    axis = (0.0, 1.0)
    comparison = Comparison(RATE, [ForceChannel("d", "damper", axis)])
    amplitude, friction = 5e-3, 60.0
    for b in range(12):
        t = (b * 1000 + np.arange(1000)) / RATE
        y = amplitude * np.sin(w * t)
        force = friction * np.sign(np.cos(w * t))  # opposes the motion: tension when extending
        comparison.update(
            b * 1000,
            w * t,
            np.full(1000, w),
            np.zeros(1000),
            y,
            np.zeros(1000),
            y,
            np.zeros(1000),
            force[None, :],
            force[None, :],
        )
    rev = comparison.revolutions[-1]
    assert rev.energy_per_rev_measured_j == pytest.approx(4 * friction * amplitude, rel=0.01)


def test_a_stopped_drum_gives_no_revolutions() -> None:
    comparison = Comparison(RATE)
    for b in range(40):
        z = np.zeros(1000)
        comparison.update(
            b * 1000, z + 0.1, z, z, z, z, z, z, np.zeros((0, 1000)), np.zeros((0, 1000))
        )
    assert len(comparison.revolutions) == 0 and comparison.skipped_revolutions >= 1
    assert comparison.final_summary() is None


def test_display_ring_buffer_wraps_in_order() -> None:
    from rig.session import RingBuffer

    ring = RingBuffer(("a", "b"), 5, 10.0)
    ring.write(3, np.array([[0.0, 1, 2], [10, 11, 12]]))
    times, data = ring.read()
    assert times.tolist() == [0.0, 0.1, 0.2] and data[0].tolist() == [0, 1, 2]
    ring.write(7, np.array([[3.0, 4, 5, 6], [13, 14, 15, 16]]))
    times, data = ring.read()
    assert data[0].tolist() == [2, 3, 4, 5, 6] and data[1].tolist() == [12, 13, 14, 15, 16]
    assert times[-1] == pytest.approx(0.6)
    ring.write(20, np.arange(26.0).reshape(2, 13))
    assert ring.read()[1][0].tolist() == [8, 9, 10, 11, 12]


def test_final_summary_prefers_the_hold_at_speed_to_one_slow_turn() -> None:
    """A short run: one slow distribution turn (0.67 s) and a short hold at 600 rpm (0.5 s).
    The comparison reported is the hold, not the slow turn that lasted longer."""
    slow, fast = 90 * 2 * math.pi / 60, 600 * 2 * math.pi / 60
    t = np.arange(int(1.3 * RATE)) / RATE
    switch = 2 * math.pi / slow + 0.02  # just over one slow turn
    omega = np.where(t < switch, slow, fast)
    phase = np.concatenate([[0.0], np.cumsum(omega[:-1]) / RATE])
    x = 5e-3 * np.cos(phase - math.radians(170))
    y = 6e-3 * np.sin(phase - math.radians(160))
    comparison = Comparison(RATE, steady_window_s=2.0)
    for start in range(0, t.size, 1000):
        part = slice(start, start + 1000)
        n = x[part].size
        comparison.update(
            start,
            phase[part],
            omega[part],
            x[part],
            y[part],
            x[part],
            y[part],
            np.zeros(n),
            np.zeros((0, n)),
            np.zeros((0, n)),
        )
    final = comparison.final_summary()
    assert final is not None
    assert final.speed_rpm == pytest.approx(600.0, rel=0.01) and final.revolutions >= 4
    assert not final.steady  # shorter than the 2 s window, and it says so
