import math

import numpy as np
import pytest

from sim import RigParameters, half_peak_to_peak, simulate, steady_state
from sim.model import Trace


def _synthetic_trace(x: np.ndarray, y: np.ndarray, times: np.ndarray, omega: float) -> Trace:
    states = np.zeros((times.size, 6))
    states[:, 0] = x
    states[:, 1] = y
    states[:, 4] = omega * times
    params = RigParameters()
    return Trace(
        params, times, np.full(times.size, omega), states, np.zeros((3, 2)), np.zeros((2, 2)), 0.1
    )


def test_half_peak_to_peak_is_independent_of_sample_placement() -> None:
    for offset in (0.0, 0.3, 0.5):
        t = (np.arange(100) + offset) / 100.0
        assert half_peak_to_peak(2.0 * np.sin(2 * math.pi * 3 * t)) == pytest.approx(2.0, rel=1e-4)


def test_a_repeating_orbit_is_stable_with_no_drift() -> None:
    times = np.arange(0, 2000) / 1000.0
    omega = 2 * math.pi * 10
    trace = _synthetic_trace(
        0.004 * np.cos(omega * times), 0.005 * np.sin(omega * times), times, omega
    )
    s = steady_state(trace)
    assert s.amplitude_x_m == pytest.approx(0.004, rel=1e-4)
    assert s.amplitude_y_m == pytest.approx(0.005, rel=1e-4)
    assert s.orbit_repeatability < 1e-6
    assert abs(s.drift_x_m_s) < 1e-9 and s.orbit_stable


def test_a_ramping_mean_is_drift_and_not_stable() -> None:
    times = np.arange(0, 2000) / 1000.0
    omega = 2 * math.pi * 10
    ramp = 0.002 * times  # 2 mm/s
    trace = _synthetic_trace(
        0.004 * np.cos(omega * times) + ramp, 0.005 * np.sin(omega * times), times, omega
    )
    s = steady_state(trace)
    assert s.drift_x_m_s == pytest.approx(0.002, rel=1e-3)
    assert not s.orbit_stable


def test_a_beating_orbit_has_poor_repeatability() -> None:
    times = np.arange(0, 2000) / 1000.0
    omega = 2 * math.pi * 10
    slow = 0.002 * np.sin(2 * math.pi * 0.5 * times)  # a low-frequency sway on top
    trace = _synthetic_trace(
        0.004 * np.cos(omega * times) + slow, 0.005 * np.sin(omega * times), times, omega
    )
    s = steady_state(trace)
    assert s.orbit_repeatability > 0.02 and not s.orbit_stable


def test_paper_case_is_stable_and_close_to_table_2() -> None:
    s = simulate(RigParameters(), 600.0, 10.0).steady
    assert s.orbit_stable
    assert s.amplitude_x_m * 1e3 == pytest.approx(4.61, rel=0.10)
    assert s.amplitude_y_m * 1e3 == pytest.approx(5.89, rel=0.15)
    assert s.max_piston_speed_m_s < 1.0
