"""The fit's stated uncertainty covers the truth: the damper forces' interval means place a
stopping piston's switch where it is, and the bootstrap's σ covers what the sampling of that
switch and the revolutions' noise leave (rig/fit/uncertainty.py)."""

from __future__ import annotations

import numpy as np
import pytest

from rig.fit import FitOptions, fit, load_recording
from rig.fit.problem import interval_mean_damper_forces
from sim import RigParameters
from tests.rig.fit.simulated_runs import TWO_HOLDS, record, rig_data

RATE_HZ = 1000.0
TRUTH = {"unbalance_radius_m": 0.27, "damper_law_scale": 0.90, "theta_d_deg": 33.0}
SEEDS = (1, 2, 3, 4)


def test_a_stopping_pistons_switch_is_placed_within_a_few_thousandths_of_a_sample() -> None:
    """A piston that decelerates at 20 m/s² to a stop and reaccelerates at 17 m/s² (its
    damper's friction turned over): over the stop's offsets within a sample, the interval
    means' error in where the Coulomb force switched is 0.003 of a sample (chords between the
    samples: 0.025, always the same way), against the law's exact mean over each interval."""
    params = RigParameters()
    law, eps = params.damper_law, params.stick_velocity_m_s
    h = 1e-3
    t = np.arange(-5, 6) * h

    def velocity(times: np.ndarray, stop: float) -> np.ndarray:
        return np.where(times < stop, 20.0 * (times - stop), 17.0 * (times - stop))

    def force(v: np.ndarray) -> np.ndarray:
        speed = np.minimum(np.abs(v), law.valid_speed_m_s)
        return v / np.sqrt(v * v + eps * eps) * (law.c2 + law.c1 * speed + law.c0 * speed**2)

    fine = (np.arange(20_000) + 0.5) / 20_000 * h - h / 2
    shifts = []
    for fraction in np.linspace(0.05, 0.95, 19):
        stop = fraction * h
        exact = np.array([force(velocity(ti + fine, stop)).mean() for ti in t])
        means = interval_mean_damper_forces(velocity(t, stop)[None, :], params)[0]
        # The switch's time error, as a fraction of a sample: the force's error summed over
        # the samples around it over the switch's jump 2·C2.
        shifts.append(float(np.sum(means - exact)) / (2 * law.c2))
    assert abs(np.mean(shifts)) < 0.006
    assert max(abs(s) for s in shifts) < 0.02


@pytest.fixture(scope="module")
def seeded_fits(tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, tuple[float, float]]]:
    """Fits of r, the damper scale and θD (free) to four recordings of one true rig at
    1 kS/s, holds at 600 and 800 rpm (a revolution a whole number of samples: the switch
    falls at one offset all through a hold); per seed another noise and a start of the
    profile shifted by a fraction of a sample."""
    folder = tmp_path_factory.mktemp("coverage")
    out = []
    for seed in SEEDS:
        shift = ((seed * 0.6180339887498949) % 1.0) / RATE_HZ
        times = [TWO_HOLDS[0][0], *(v + shift for v in TWO_HOLDS[0][1:])]
        data = rig_data(0.27, 0.90, profile=(times, TWO_HOLDS[1]), rate_hz=RATE_HZ, seed=seed)
        data["device"]["block_size"] = round(RATE_HZ / 10)
        path = record(data, folder / f"seed{seed}.h5")
        result = fit([load_recording(path)], FitOptions(tuple(TRUTH), prediction=False))
        assert result.determined, result.message
        fitted = {}
        for p in result.parameters:
            assert p.value is not None and p.uncertainty and p.linearised_uncertainty
            fitted[p.name] = (p.value - TRUTH[p.name], p.uncertainty, p.linearised_uncertainty)
        out.append(fitted)
    return out


def test_every_parameters_truth_lies_within_two_sigma_on_every_seed(
    seeded_fits: list[dict[str, tuple[float, float, float]]],
) -> None:
    for fitted in seeded_fits:
        for name, (error, sigma, _) in fitted.items():
            assert abs(error) <= 2.0 * sigma, (name, error, sigma)


def test_the_white_noise_sigma_would_not_cover_theta_d(
    seeded_fits: list[dict[str, tuple[float, float, float]]],
) -> None:
    """What the bootstrap is for: the linearised σ (s²·(JᵀJ)⁻¹) puts θD's truth 3-6 σ off on
    these recordings, and the bootstrap's σ is the larger for it."""
    for fitted in seeded_fits:
        error, sigma, linearised = fitted["theta_d_deg"]
        assert abs(error) > 2.0 * linearised and sigma > 1.5 * linearised
