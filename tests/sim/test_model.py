import math
from dataclasses import replace

import numpy as np
import pytest

from sim import (
    ConstantSpeed,
    DamperLaw,
    LiveModel,
    RampProfile,
    RigParameters,
    SampledSpeed,
    SolverSettings,
    half_peak_to_peak,
    rpm_to_rad_s,
    simulate,
)
from sim.reference import reference_states


def test_one_run_matches_the_adaptive_reference() -> None:
    params = RigParameters()
    result = simulate(params, 600.0, 3.0, output_rate_hz=2000.0)
    reference = reference_states(params, 600.0, result.trace.times_s, rtol=1e-9, atol=1e-11)
    window = result.trace.times_s >= 1.0
    for axis in (0, 1):
        ours = half_peak_to_peak(result.trace.states[window, axis])
        theirs = half_peak_to_peak(reference[window, axis])
        assert ours == pytest.approx(theirs, rel=5e-3)
    assert result.trace.dissipated_energy_j[-1] == pytest.approx(reference[-1, 5], rel=5e-3)


def test_spin_up_with_the_angular_acceleration_term_matches_the_reference() -> None:
    # A fast ramp (300 rpm/s from 100 rpm) makes the φ̈ term of the unbalance force matter. The
    # term does not depend on the friction law: shown with the regularised one, whose
    # reference can drop the term.
    params = RigParameters(friction_law="regularised")
    times = np.arange(0, 3001) / 1000.0
    speed = RampProfile(times_s=(0.0, 3.0), rpm=(100.0, 1000.0))
    ours = LiveModel(params).advance(times, speed.omega_at(times)).states
    reference = reference_states(params, 100.0, times, ramp_rpm_per_s=300.0, rtol=1e-9, atol=1e-11)
    scale = np.max(np.abs(reference[:, 0:2]))
    error = np.max(np.abs(ours[:, 0:2] - reference[:, 0:2]))
    assert error < 1e-3 * scale
    np.testing.assert_allclose(ours[:, 4], reference[:, 4], rtol=1e-9)
    # Without φ̈ the response differs by far more than our error: the term is really there.
    radial_only = reference_states(
        params, 100.0, times, ramp_rpm_per_s=300.0, rtol=1e-9, atol=1e-11, tangential=False
    )
    contribution = np.max(np.abs(radial_only[:, 0:2] - reference[:, 0:2]))
    assert contribution > 1e-2 * scale and contribution > 20 * error


def test_streaming_in_blocks_equals_one_whole_run() -> None:
    params = RigParameters()
    times = np.arange(1, 4001) / 1000.0
    omega = RampProfile.spin(600, ramp_s=2.0, hold_s=5.0).omega_at(times)
    whole = LiveModel(params).advance(times, omega)
    model = LiveModel(params)
    parts = [model.advance(times[i : i + 100], omega[i : i + 100]) for i in range(0, 4000, 100)]
    streamed = np.concatenate([p.states for p in parts])
    np.testing.assert_allclose(streamed, whole.states, rtol=0, atol=1e-12)
    assert model.time_s == pytest.approx(4.0)


def test_model_refuses_times_before_its_own() -> None:
    model = LiveModel(RigParameters())
    model.advance(np.array([0.1, 0.2]), np.array([10.0, 10.0]))
    with pytest.raises(ValueError, match="model time"):
        model.advance(np.array([0.15]), np.array([10.0]))


def test_no_excitation_stays_at_rest() -> None:
    result = simulate(RigParameters(unbalance_mass_kg=0.0), 600.0, 1.0)
    assert np.all(result.trace.states[:, :4] == 0.0)


def test_high_speed_amplitude_tends_to_the_mass_controlled_limit() -> None:
    # Far above both natural frequencies and with weak damping the tub moves as m·r/M.
    # A light viscous damper lets the start-up transient die out without limiting the response.
    params = RigParameters(damper_law=DamperLaw.linear(200.0))
    result = simulate(params, 3000.0, 8.0, output_rate_hz=5000.0)
    limit = params.unbalance_mass_kg * params.unbalance_radius_m / params.tub_mass_kg
    assert result.steady.amplitude_x_m == pytest.approx(limit, rel=0.01)
    assert result.steady.amplitude_y_m == pytest.approx(limit, rel=0.02)


def test_dissipated_energy_never_decreases_and_matches_the_power_integral() -> None:
    result = simulate(RigParameters(), 600.0, 2.0, output_rate_hz=5000.0)
    trace = result.trace
    assert np.all(np.diff(trace.dissipated_energy_j) >= 0)
    power = np.sum(trace.damper_forces_n * trace.piston_speeds_m_s, axis=0)
    integral = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(trace.times_s)))
    assert integral == pytest.approx(trace.dissipated_energy_j[-1], rel=1e-3)


def test_load_cell_forces_have_the_right_signs_and_preload() -> None:
    params = RigParameters()
    result = simulate(params, 600.0, 8.0)
    springs = result.trace.spring_forces_n
    assert springs.shape == (2, result.trace.n_samples)
    steady = result.trace.times_s > 6.0
    assert np.mean(springs[0, steady]) == pytest.approx(params.spring_preload_n, rel=0.01)
    # Tub up → shorter springs → less tension.
    up = result.trace.y_m > 0.004
    assert np.all(springs[:, up] < params.spring_preload_n)
    dampers = result.trace.damper_forces_n
    assert dampers.shape == (3, result.trace.n_samples)
    # A moving piston's force opposes its motion (at rest, at t = 0, it is its static friction).
    speeds = result.trace.piston_speeds_m_s
    moving = speeds != 0.0
    assert np.all(np.sign(dampers[moving]) == np.sign(speeds[moving]))
    assert np.all(np.abs(dampers[~moving]) <= params.damper_law.c2 + 1e-9)


def test_the_regularised_law_tends_to_the_exact_one_as_its_scale_shrinks() -> None:
    # y and E_d: x carries a slow start-up transient that would mask the ε effect in 4 s.
    # The exact law at a fine step (its default's error, 1e-4, would hide ε = 1e-5's).
    exact = simulate(RigParameters(), 600.0, 4.0, settings=SolverSettings(max_step_s=5e-4)).steady
    errors = []
    for eps in (1e-3, 1e-4, 1e-5):
        params = RigParameters(friction_law="regularised", stick_velocity_m_s=eps)
        s = simulate(params, 600.0, 4.0).steady
        errors.append(
            max(
                abs(s.amplitude_y_m / exact.amplitude_y_m - 1),
                abs(s.dissipated_energy_j / exact.dissipated_energy_j - 1),
            )
        )
    # At 600 rpm the pistons pass through 0 without sticking: each tenfold reduction of ε
    # brings the regularised model closer to the set-valued law's.
    assert errors[2] < errors[1] < errors[0] < 2e-3


def test_steps_shorten_inside_the_friction_switch_band_as_its_scale_shrinks() -> None:
    coarse = LiveModel(RigParameters(friction_law="regularised", stick_velocity_m_s=1e-3))
    fine = LiveModel(RigParameters(friction_law="regularised", stick_velocity_m_s=1e-4))
    assert fine.step_s == coarse.step_s  # outside the band the law is no stiffer
    assert fine.band_step_s < coarse.band_step_s / 3  # inside it, C2/ε sets the limit


def test_crossing_the_switch_band_does_not_depend_on_the_output_grid() -> None:
    # The step lands on the band's edge wherever the output samples fall: outputs at 1 kHz (1 ms
    # steps) and at 10 kHz (0.1 ms steps) give the same motion to 0.1 % of its size.
    params = RigParameters()
    coarse = simulate(params, 800.0, 3.0, output_rate_hz=1000.0).trace
    fine = simulate(params, 800.0, 3.0, output_rate_hz=10000.0).trace
    size = float(np.max(np.abs(fine.states[:, 0:2])))
    np.testing.assert_allclose(fine.states[::10, 0:2], coarse.states[:, 0:2], atol=1e-3 * size)


def test_piston_speed_beyond_the_fit_is_flagged() -> None:
    calm = simulate(RigParameters(), 600.0, 2.0)
    assert not calm.steady.beyond_fit_range
    # A big unbalance drives the pistons past the 1.42 m/s fitted range.
    violent = simulate(RigParameters(unbalance_mass_kg=6.0), 800.0, 2.0)
    assert violent.steady.max_piston_speed_m_s > 1.42
    assert violent.steady.beyond_fit_range
    # Beyond the fit the force is held at the range's end, never the falling (and, past 3.9 m/s,
    # negative) polynomial: the run stays bounded and E_d keeps rising.
    law = violent.params.damper_law
    peak = law.force_at(law.valid_speed_m_s)
    assert np.max(np.abs(violent.trace.damper_forces_n)) <= peak + 1e-9
    assert np.all(np.isfinite(violent.trace.states))
    assert np.all(np.diff(violent.trace.dissipated_energy_j) >= 0)


def test_ramp_spin_up_passes_through_resonance_and_settles() -> None:
    profile = RampProfile.spin(600, ramp_s=3.0, hold_s=5.0)
    result = simulate(RigParameters(), profile, 8.0)
    at_speed = simulate(RigParameters(), 600.0, 8.0)
    assert result.steady.amplitude_y_m == pytest.approx(at_speed.steady.amplitude_y_m, rel=0.02)
    np.testing.assert_allclose(result.trace.omega_rad_s[-1], rpm_to_rad_s(600.0), rtol=1e-12)


def test_measured_speed_sequence_drives_the_model() -> None:
    times = np.linspace(0.0, 6.0, 601)
    measured = SampledSpeed(times, np.full(601, rpm_to_rad_s(600.0)))
    a = simulate(RigParameters(), measured, 6.0)
    b = simulate(RigParameters(), ConstantSpeed(600.0), 6.0)
    np.testing.assert_allclose(a.trace.states, b.trace.states, atol=1e-12)


def test_phase_shift_rotates_the_steady_orbit() -> None:
    params = RigParameters(dampers=())
    params = replace(params, damper_law=DamperLaw.linear(200.0)).with_configuration("1R1L")
    base = simulate(params, 600.0, 4.0)
    shifted = simulate(params, 600.0, 4.0, initial_phase_rad=math.pi)
    # Half a turn of the unbalance flips the steady forced response.
    tail = base.trace.times_s > 3.0
    np.testing.assert_allclose(shifted.trace.x_m[tail], -base.trace.x_m[tail], atol=2e-5)


def test_high_speeds_keep_enough_steps_per_revolution() -> None:
    # At 3000 rpm a 1 ms step would be 2 steps a turn; the kernel takes at least 64.
    params = RigParameters()
    result = simulate(params, 3000.0, 2.0, output_rate_hz=1000.0)
    reference = reference_states(params, 3000.0, result.trace.times_s, rtol=1e-9, atol=1e-12)
    window = result.trace.times_s >= 1.0
    for axis in (0, 1):
        ours = half_peak_to_peak(result.trace.states[window, axis])
        assert ours == pytest.approx(half_peak_to_peak(reference[window, axis]), rel=5e-3)
