"""The per-revolution comparison of measured and model on known signals, and its summary."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig.comparison import Comparison, ForceChannel, summarise

RATE = 10_000.0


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
