"""The phase lock on synthetic orbits with a known time shift, and on a matched simulated rig
whose tub moves along a line (two left dampers stuck at 300 rpm, 2R4L)."""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rig.config.profiles import ramp_hold
from rig.session.phase_lock import PhaseLock
from tests.rig.session_helpers import config_with, sim_session

RATE = 10_000.0
OMEGA = 2 * math.pi * 5.0  # 300 rpm


def _orbit(
    phase: np.ndarray, axis_deg: float, minor: float, noise: float, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """The tub's response at drum angle ``phase``: an ellipse of semi-axes 1 mm and ``minor`` mm
    at ``axis_deg``, a little second harmonic in it, off centre; ``minor`` = 0: a line."""
    u = 1e-3 * (np.cos(phase) + 0.1 * np.cos(2 * phase + 0.3))
    v = 1e-3 * minor * np.sin(phase)
    a = math.radians(axis_deg)
    rng = np.random.default_rng(seed)
    x = 0.4e-3 + u * math.cos(a) - v * math.sin(a) + noise * rng.standard_normal(phase.size)
    y = -0.2e-3 + u * math.sin(a) + v * math.cos(a) + noise * rng.standard_normal(phase.size)
    return x, y


@settings(max_examples=40, deadline=None)
@given(
    shift_deg=st.floats(-170.0, 170.0),
    axis_deg=st.floats(0.0, 180.0),
    minor=st.sampled_from([0.0, 0.0085, 0.3, 1.0]),
)
def test_the_error_is_the_time_shift_on_any_orbit(
    shift_deg: float, axis_deg: float, minor: float
) -> None:
    t = np.arange(round(0.4 * RATE)) / RATE  # two whole turns
    model = _orbit(OMEGA * t, axis_deg, minor, 0.0, 0)
    measured = _orbit(OMEGA * t + math.radians(shift_deg), axis_deg, minor, 2e-6, 1)
    lock = PhaseLock(gain=0.3, min_amplitude_m=3e-4)
    error = lock.error(OMEGA * t, np.vstack(measured), np.vstack(model))
    assert error is not None
    assert math.degrees(error) == pytest.approx(shift_deg, abs=0.3)


def test_noise_alone_is_not_locked_to() -> None:
    t = np.arange(round(0.4 * RATE)) / RATE
    model = _orbit(OMEGA * t, 30.0, 0.5, 0.0, 0)
    rng = np.random.default_rng(2)
    held = (20e-6 * rng.standard_normal(t.size), 20e-6 * rng.standard_normal(t.size))
    lock = PhaseLock(gain=0.3, min_amplitude_m=3e-4)
    assert lock.error(OMEGA * t, np.vstack(held), np.vstack(model)) is None


def test_a_model_drum_running_fast_is_pulled_back_without_a_lag() -> None:
    """The model is given a speed 0.5 % high: the loop's integral learns it, and its drum
    angle ends within a degree of the rig's (a proportional loop alone would lag by
    error / gain, here 18° per revolution of 0.5 % at 0.3 of the error per turn)."""
    lock = PhaseLock(gain=0.3, min_amplitude_m=3e-4)
    n = round(RATE / 20)
    model_speed = 1.005 * OMEGA
    start = 1.0  # the model's drum starts a radian ahead of the rig's
    for k in range(400):  # 20 s of 50 ms blocks
        t = (k * n + np.arange(n)) / RATE
        phi = start + model_speed * (t - t[0])
        measured = _orbit(OMEGA * t, 10.0, 0.0085, 2e-6, k)
        model = _orbit(phi, 10.0, 0.0085, 0.0, 0)
        start = float(phi[-1]) + model_speed / RATE
        start += lock.update(t, phi, model_speed, measured, model)
        error_deg = math.degrees(math.remainder(start - OMEGA * (t[-1] + 1 / RATE), 2 * math.pi))
        if k >= 300:  # the last 5 s
            assert abs(error_deg) < 1.0
    assert lock.speed_correction_rad_s == pytest.approx(OMEGA - model_speed, rel=0.05)


@pytest.mark.parametrize(
    ("gain", "rpm"), [(0.3, 800.0), (1.0, 800.0), (1.0, 1500.0), (1.0, 3000.0)]
)
def test_the_loop_settles_with_its_correction_spread_over_the_next_block(
    gain: float, rpm: float
) -> None:
    """As the model stage applies it: the angle asked for after a block is turned over the
    next one. That lags a step by half a block, and at gain 1 the loop without a limit on its
    gain per block diverged from about 900 rpm (77–156° off after 20 s at 1500 and 3000
    rpm); with it, the model's drum, started a radian ahead and given a speed 0.5 % high,
    ends within 0.1° of the rig's, never more than 1.6 rad off on the way."""
    omega = rpm * math.pi / 30.0
    lock = PhaseLock(gain=gain, min_amplitude_m=3e-4)
    n = round(RATE / 20)
    model_speed = 1.005 * omega
    start, pending = 1.0, 0.0
    ramp = np.arange(1, n + 1) / n
    worst = 0.0
    for k in range(400):  # 20 s of 50 ms blocks
        t = (k * n + np.arange(n)) / RATE
        phi = start + model_speed * (t - t[0]) + pending * ramp
        measured = _orbit(omega * t, 10.0, 0.3, 2e-6, k)
        model = _orbit(phi, 10.0, 0.3, 0.0, 0)
        start = float(phi[-1]) + model_speed / RATE
        pending = lock.update(t, phi, model_speed, measured, model)
        error = math.remainder(float(phi[-1]) - omega * t[-1], 2 * math.pi)
        worst = max(worst, abs(error))
        if k >= 300:  # the last 5 s
            assert abs(math.degrees(error)) < 0.1
    assert worst < 1.6


def _matched(configuration: str) -> Any:
    def change(d: dict[str, Any]) -> None:
        d["model"]["configuration"] = configuration
        d["simulated"]["parameters"] = copy.deepcopy(d["model"])  # the rig is the model

    return config_with(change)


def test_on_a_line_orbit_the_matched_model_stays_in_phase_without_a_warning() -> None:
    config = _matched("2R4L")
    session, _, _ = sim_session(config, 16.0, None, profile=ramp_hold(300, ramp_s=2.0, hold_s=20))
    result = session.run()
    assert [e for e in result.events if e.kind == "alarm"] == []
    summary = result.summary
    assert summary is not None
    # the tub does move along a line: the orbit's minor axis is under 2 % of its major; its x
    # amplitude is the exact friction law's (0.840 mm converged, docs/model.md; the 0.99 mm
    # once seen here was the regularised law's +17.6 %)
    assert summary.amplitude_x_measured_mm == pytest.approx(0.85, abs=0.02)
    lag_x = summary.phase_lag_x_measured_deg - summary.phase_lag_x_model_deg
    lag_y = summary.phase_lag_y_measured_deg - summary.phase_lag_y_model_deg
    assert abs(lag_x) < 1.0 and abs(lag_y) < 1.0
    # the orbit agrees as the amplitudes do (was 163 % of the model's radius)
    assert summary.orbit_error_pct < 4.0
    assert abs(summary.error_x_pct) < 2.0 and abs(summary.error_y_pct) < 2.0
