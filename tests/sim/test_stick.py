"""The exact (set-valued) friction law: the dampers stick and slip as the law says, measured
against an event-driven solve_ivp reference written apart from the kernel (sim/reference.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sim import LiveModel, RigParameters, SolverSettings, half_peak_to_peak, simulate
from sim.model import Trace
from sim.parameters import ParameterError, dampers_for
from sim.reference import ExactReference, exact_reference


def _figures(states: np.ndarray, dampers: np.ndarray, times: np.ndarray, window_s: float) -> dict:
    """Amplitudes, mean position, E_d over the window and the damper cells' RMS force."""
    tail = times >= times[-1] - window_s
    amp_x = half_peak_to_peak(states[tail, 0])
    amp_y = half_peak_to_peak(states[tail, 1])
    return {
        "amp_x": amp_x,
        "amp_y": amp_y,
        "mean_x": float(np.mean(states[tail, 0])),
        "mean_y": float(np.mean(states[tail, 1])),
        "energy": float(states[-1, 5] - states[tail, 5][0]),
        "damper_rms": np.sqrt(np.mean(dampers[:, tail] ** 2, axis=1)),
        "scale": max(amp_x, amp_y),
    }


def _compare(trace: Trace, reference: ExactReference, window_s: float, tolerance: float) -> None:
    ours = _figures(trace.states, trace.damper_forces_n, trace.times_s, window_s)
    theirs = _figures(reference.states, reference.damper_forces_n, trace.times_s, window_s)
    for name in ("amp_x", "amp_y", "energy"):
        assert ours[name] == pytest.approx(theirs[name], rel=tolerance), name
    # The mean position is near 0: measured against the amplitude.
    for name in ("mean_x", "mean_y"):
        assert abs(ours[name] - theirs[name]) <= tolerance * theirs["scale"], name
    np.testing.assert_allclose(ours["damper_rms"], theirs["damper_rms"], rtol=tolerance)


@pytest.mark.parametrize(
    ("rpm", "configuration", "duration_s"),
    [(600.0, "1R2L", 1.5), (300.0, "2R4L", 1.5), (200.0, "1R2L", 1.5)],
)
def test_figures_match_the_event_driven_reference(
    rpm: float, configuration: str, duration_s: float
) -> None:
    # 600 rpm: the pistons pass through 0 and slip on; 300 rpm 2R4L and 200 rpm 1R2L: the left
    # dampers hold and the right ones stick and slip, twice a revolution.
    params = RigParameters().with_configuration(configuration)
    trace = simulate(params, rpm, duration_s).trace
    reference = exact_reference(params, rpm, trace.times_s, rtol=1e-9, atol=1e-12)
    assert reference.events > 0
    _compare(trace, reference, 1.0, 1e-4)
    # The whole path, at the default step (its error ≤ 1.2e-4 of the amplitude, docs/model.md).
    scale = np.max(np.abs(reference.states[:, 0:2]))
    assert np.max(np.abs(trace.states[:, 0:2] - reference.states[:, 0:2])) < 2e-4 * scale


def test_the_error_falls_at_fourth_order_as_the_step_halves() -> None:
    # 300 rpm 2R4L: stick and slip twice a revolution, so the events are in every step count.
    params = RigParameters().with_configuration("2R4L")
    rate = 100.0  # output every 10 ms: the step, not the output grid, sets the error
    times = np.arange(151) / rate
    reference = exact_reference(params, 300.0, times, rtol=1e-12, atol=1e-15)
    scale = np.max(np.abs(reference.states[:, 0:2]))
    errors = []
    for step in (2e-3, 1e-3, 5e-4):
        settings = SolverSettings(max_step_s=step)
        states = simulate(params, 300.0, 1.5, output_rate_hz=rate, settings=settings).trace.states
        errors.append(np.max(np.abs(states[:, 0:2] - reference.states[:, 0:2])) / scale)
    # Each halving divides the error by 2⁴ = 16 for a fourth-order method; a first-order one
    # (a regularised sign() at a fixed ε, or a time-stepping of the friction law) by 2 at most.
    assert errors[0] / errors[1] > 8
    assert errors[1] / errors[2] > 8
    # The default step (1 ms) is far inside 1 %.
    assert errors[1] < 1e-6


def test_a_stuck_configuration_stands_still_held_within_its_capacity() -> None:
    # 250 rpm, 2R2L: the unbalance (0.155 kg·m × 26.2² rad²/s² = 106 N) never overcomes the
    # dampers' 2 × 59 N on either side: the tub does not move at all.
    params = RigParameters().with_configuration("2R2L")
    trace = simulate(params, 250.0, 5.0).trace
    assert np.max(np.abs(trace.states[:, 0:2])) < 5e-6
    assert trace.dissipated_energy_j[-1] < 1e-9
    assert np.all(trace.stuck)
    forces = trace.damper_forces_n
    assert np.max(np.abs(forces)) <= params.damper_law.c2 + 1e-9
    # The holding forces balance the unbalance force: Σ F·e = m·r·ω²·(cos φ, sin φ).
    axes = np.array([d.axis for d in params.dampers])
    held = axes.T @ forces
    m_r = params.unbalance_mass_kg * params.unbalance_radius_m
    push = m_r * trace.omega_rad_s**2 * np.stack([np.cos(trace.phase_rad), np.sin(trace.phase_rad)])
    np.testing.assert_allclose(held, push, atol=1e-9)
    # The reference agrees, holding forces included.
    reference = exact_reference(params, 250.0, trace.times_s[:1001], rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(reference.states[:, 0:2])) < 5e-6
    np.testing.assert_allclose(forces[:, :1001], reference.damper_forces_n, atol=1e-6)


def test_the_regularised_law_creeps_where_the_exact_one_holds() -> None:
    # What the exact law is for: the regularised sign() holds a stuck tub with a creep
    # velocity of order ε, and its figures are off by far more than the exact law's error.
    params = RigParameters().with_configuration("2R2L")
    exact = simulate(params, 250.0, 5.0).steady
    creeping = simulate(replace(params, friction_law="regularised"), 250.0, 5.0).steady
    assert exact.amplitude_x_m == 0.0 and exact.dissipated_energy_j == 0.0
    assert creeping.amplitude_x_m > 2e-5
    assert creeping.dissipated_energy_j > 1.0


def test_streaming_in_blocks_through_stick_and_slip_equals_one_whole_run() -> None:
    params = RigParameters().with_configuration("2R4L")
    times = np.arange(1, 3001) / 1000.0
    omega = np.full(times.size, 300.0 * np.pi / 30.0)
    whole = LiveModel(params).advance(times, omega)
    model = LiveModel(params)
    parts = [model.advance(times[i : i + 50], omega[i : i + 50]) for i in range(0, 3000, 50)]
    np.testing.assert_allclose(
        np.concatenate([p.states for p in parts]), whole.states, rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(
        np.concatenate([p.damper_forces_n for p in parts], axis=1),
        whole.damper_forces_n,
        rtol=0,
        atol=1e-9,
    )
    assert np.any(whole.stuck) and not np.all(whole.stuck)


def test_a_strided_trace_keeps_the_holding_forces_between_its_knots() -> None:
    # A card far above what resolves the motion gets every k-th sample integrated and the rest
    # interpolated: the forces too, the holding forces of a stuck tub included.
    params = RigParameters().with_configuration("2R2L")
    times = np.arange(1, 20001) / 40_000.0
    omega = np.full(times.size, 250.0 * np.pi / 30.0)
    every = LiveModel(params).advance(times, omega)
    strided = LiveModel(params).advance(times, omega, output_every=4)
    np.testing.assert_allclose(strided.damper_forces_n, every.damper_forces_n, atol=1e-3)
    assert np.all(strided.stuck)


def test_more_than_two_damper_axes_are_refused_by_the_exact_law() -> None:
    dampers = (*dampers_for("1R1L", 33.0), *dampers_for("1R0L", 40.0))
    params = RigParameters(dampers=dampers)
    with pytest.raises(ParameterError, match="two axes at most"):
        LiveModel(params)
    assert LiveModel(replace(params, friction_law="regularised")).exact_friction is False


def test_an_unknown_friction_law_is_refused_by_name() -> None:
    with pytest.raises(ParameterError, match="friction_law = 'smooth': must be one of exact"):
        RigParameters(friction_law="smooth")  # type: ignore[arg-type]


def test_a_spin_up_from_stick_matches_the_reference() -> None:
    # From 100 rpm (held) at 200 rpm/s: the dampers break away one side after the other as the
    # unbalance grows, with φ̈ in the force; the modes change many times on the way.
    params = RigParameters()
    times = np.arange(0, 2001) / 1000.0
    omega = (100.0 + 200.0 * times) * np.pi / 30.0
    trace = LiveModel(params).advance(times, omega)
    reference = exact_reference(params, 100.0, times, rtol=1e-9, atol=1e-12, ramp_rpm_per_s=200.0)
    assert reference.events > 10
    scale = np.max(np.abs(reference.states[:, 0:2]))
    assert np.max(np.abs(trace.states[:, 0:2] - reference.states[:, 0:2])) < 1e-5 * scale
    assert trace.dissipated_energy_j[-1] == pytest.approx(reference.states[-1, 5], rel=1e-5)


def test_a_worn_damper_carries_its_own_share_of_its_groups_force() -> None:
    # 1R2L with the second left damper's law at 0.8: on the left axis the pistons share one
    # velocity, so each left cell reads its own factor of the group's force, slipping or stuck,
    # as the regularised law's cells do.
    left = dampers_for("1R2L")[1]
    worn = replace(left, law_scale=0.8)
    params = replace(RigParameters(), dampers=(*dampers_for("1R2L")[:2], worn))
    for law in ("exact", "regularised"):
        trace = simulate(replace(params, friction_law=law), 600.0, 1.0).trace
        forces = trace.damper_forces_n
        moving = np.abs(forces[1]) > 1.0
        assert moving.any(), law
        np.testing.assert_allclose(forces[2][moving] / forces[1][moving], 0.8, rtol=1e-9)
