"""The fit recovers a simulated card's true rig from its recordings, and says when it cannot."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from rig.fit import FitOptions, FitRecording, FitResult, apply_values, fit, load_recording
from tests.rig.fit.conftest import TRUTH_A, TRUTH_B

DEFAULT = ("unbalance_radius_m", "damper_law_scale")


def _window(recording: FitRecording, start_s: float, end_s: float) -> FitRecording:
    """The same recording cut to [start_s, end_s): a shorter run of the same rig."""
    keep = (recording.times_s >= start_s) & (recording.times_s < end_s)
    return dataclasses.replace(
        recording,
        times_s=recording.times_s[keep],
        speed_rad_s=recording.speed_rad_s[keep],
        channels=tuple(dataclasses.replace(c, values=c.values[keep]) for c in recording.channels),
    )


@pytest.fixture(scope="module")
def loaded_a(recording_a: Path) -> FitRecording:
    return load_recording(recording_a)


@pytest.fixture(scope="module")
def fit_a(loaded_a: FitRecording) -> FitResult:
    return fit([loaded_a])


@pytest.fixture(scope="module")
def fit_b(recording_b: Path) -> FitResult:
    return fit([load_recording(recording_b)], FitOptions(prediction=False))


@pytest.mark.parametrize(("which", "truth"), [("a", TRUTH_A), ("b", TRUTH_B)])
def test_fit_recovers_radius_within_2_pct_and_damper_scale_within_3_pct(
    which: str, truth: tuple[float, float], fit_a: FitResult, fit_b: FitResult
) -> None:
    result = fit_a if which == "a" else fit_b
    assert result.determined, result.message
    radius, scale = result.value("unbalance_radius_m"), result.value("damper_law_scale")
    assert radius is not None and scale is not None
    assert radius == pytest.approx(truth[0], rel=0.02)
    assert scale == pytest.approx(truth[1], rel=0.03)
    # Far better than the bounds in practice: the model is the card's own physics.
    assert radius == pytest.approx(truth[0], rel=0.005)
    assert scale == pytest.approx(truth[1], rel=0.005)


def test_uncertainties_are_small_positive_and_the_correlation_a_correlation_matrix(
    fit_a: FitResult,
) -> None:
    for p in fit_a.parameters:
        assert p.uncertainty is not None and p.value is not None
        assert 0 < p.uncertainty < 0.01 * abs(p.value)
    corr = np.array(fit_a.correlation)
    assert corr.shape == (2, 2)
    np.testing.assert_allclose(np.diag(corr), 1.0, atol=1e-9)
    np.testing.assert_allclose(corr, corr.T, atol=1e-12)
    assert abs(corr[0, 1]) < 0.95


def test_every_hold_residual_falls_and_the_nominal_values_are_reported(fit_a: FitResult) -> None:
    holds = [h for h in fit_a.holds if h.kind == "hold"]
    assert [round(h.speed_rpm) for h in holds] == [600, 800]
    for h in fit_a.holds:
        assert h.residual_after_pct is not None
        assert h.residual_after_pct < h.residual_before_pct / 5
    assert [p.nominal for p in fit_a.parameters] == [0.25, 1.0]


def test_each_hold_left_out_is_predicted_by_the_fit_on_the_others(fit_a: FitResult) -> None:
    assert fit_a.prediction is not None and len(fit_a.prediction) == 2
    for held_out in fit_a.prediction:
        assert held_out.residual_predicted_pct < held_out.residual_nominal_pct / 5
        assert held_out.values["unbalance_radius_m"] == pytest.approx(TRUTH_A[0], rel=0.01)


def test_several_recordings_fit_together(loaded_a: FitRecording, recording_a_500: Path) -> None:
    other = load_recording(recording_a_500)
    result = fit([loaded_a, other], FitOptions(prediction=False))
    assert result.determined, result.message
    assert {round(h.speed_rpm) for h in result.holds if h.kind == "hold"} == {500, 600, 800}
    assert result.value("unbalance_radius_m") == pytest.approx(TRUTH_A[0], rel=0.005)
    assert result.value("damper_law_scale") == pytest.approx(TRUTH_A[1], rel=0.005)


def test_a_recording_without_a_steady_hold_is_not_determined(loaded_a: FitRecording) -> None:
    result = fit([_window(loaded_a, 0.0, 4.0)])  # the spin-up only
    assert not result.determined
    assert "no steady hold" in result.message
    assert all(p.value is None and p.uncertainty is None for p in result.parameters)


def test_a_hold_too_short_to_settle_is_left_out_with_the_reason(loaded_a: FitRecording) -> None:
    result = fit([_window(loaded_a, 0.0, 6.0)])  # 600 rpm from 4 s: 2 s of it
    assert not result.determined
    assert "no steady hold" in result.message
    assert re.search(r"steady for [12]\.\d s only", result.message)
    assert [round(s.speed_rpm) for _, s in result.skipped] == [600]


def test_a_single_hold_is_fitted_but_cannot_be_predicted(loaded_a: FitRecording) -> None:
    result = fit([_window(loaded_a, 0.0, 8.5)])
    assert result.determined, result.message
    assert result.prediction is None
    assert "two or more holds" in result.prediction_note
    assert result.value("unbalance_radius_m") == pytest.approx(TRUTH_A[0], rel=0.01)


def test_radius_and_tub_mass_trade_off_at_one_supercritical_speed(
    loaded_a: FitRecording,
) -> None:
    # With the damper law right, one 800 rpm hold sees the unbalance through m·r/M only.
    true_law = apply_values(loaded_a.nominal, ("damper_law_scale",), (TRUTH_A[1],))
    hold_800 = dataclasses.replace(_window(loaded_a, 9.5, 14.0), nominal=true_law)
    result = fit([hold_800], FitOptions(parameters=("unbalance_radius_m", "tub_mass_kg")))
    assert not result.determined
    assert "trade off" in result.message and "tub_mass_kg" in result.message
    assert result.correlation is not None and abs(result.correlation[0][1]) > 0.95
    assert all(p.value is None for p in result.parameters)


def test_a_nominal_model_that_already_fits_is_not_a_fit(loaded_a: FitRecording) -> None:
    truth = apply_values(loaded_a.nominal, DEFAULT, TRUTH_A)
    result = fit([dataclasses.replace(loaded_a, nominal=truth)], FitOptions(prediction=False))
    assert not result.determined
    assert "did not fall" in result.message


def test_the_fitted_model_carries_the_values(fit_a: FitResult, loaded_a: FitRecording) -> None:
    model = fit_a.fitted_model(loaded_a.nominal)
    assert model.unbalance_radius_m == fit_a.value("unbalance_radius_m")
    scale = fit_a.value("damper_law_scale")
    assert scale is not None
    assert model.damper_law.c1 == pytest.approx(loaded_a.nominal.damper_law.c1 * scale)
    assert model.tub_mass_kg == loaded_a.nominal.tub_mass_kg


def test_a_residual_that_stays_large_is_noted(loaded_a: FitRecording) -> None:
    # The damper law is 10 % off and not fitted: the radius cannot make up for it.
    result = fit([loaded_a], FitOptions(parameters=("unbalance_radius_m",), prediction=False))
    assert result.determined, result.message
    assert result.residual_after_pct is not None and result.residual_after_pct > 2.0
    assert result.notes and "does not follow" in result.notes[0]


def test_a_fit_that_follows_the_rig_has_no_note(fit_a: FitResult) -> None:
    assert fit_a.notes == ()
