"""The unbalance radius fitted on one of Table 2's speeds, and the other speed predicted with it.

The paper does not give r. Its Table 2 has the measured steady-state amplitudes (half the
peak-to-peak, x and y) at 600 and 800 rpm. Fitting r on one speed (least squares on the two
axes' relative errors) and predicting the other speed's amplitudes with it is the honest test of
the model against the paper's numbers: the prediction uses nothing of the speed it predicts.
The paper's own models miss Table 2 by 8.1 % (linear damper) and 9.2 % (its nonlinear law) on
average, with nothing held out.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from sim import RigParameters, simulate

AXES = ("x", "y")


@dataclass(frozen=True, slots=True)
class CrossSpeedPrediction:
    """r fitted at ``fit_rpm``; the amplitudes at ``predict_rpm`` predicted with it (mm), and
    the signed errors (model − measured) / measured, %."""

    fit_rpm: float
    predict_rpm: float
    radius_m: float
    fit_errors_pct: dict[str, float]
    predicted_mm: dict[str, float]
    measured_mm: dict[str, float]
    predicted_errors_pct: dict[str, float]

    @property
    def mean_abs_error_pct(self) -> float:
        """Mean |error| of the predicted speed's two amplitudes (Table 2's MAE over them)."""
        return float(np.mean([abs(v) for v in self.predicted_errors_pct.values()]))


def steady_amplitudes_mm(
    params: RigParameters, rpm: float, duration_s: float, window_s: float = 2.0
) -> dict[str, float]:
    """Half the peak-to-peak of x and y over the last ``window_s`` of a run from rest, mm."""
    steady = simulate(params, rpm, duration_s, window_s=window_s).steady
    return {"x": steady.amplitude_x_m * 1e3, "y": steady.amplitude_y_m * 1e3}


def cross_speed_prediction(
    measured_mm: Mapping[tuple[float, str], float],
    fit_rpm: float,
    predict_rpm: float,
    base: RigParameters,
    *,
    duration_s: float = 10.0,
    window_s: float = 2.0,
) -> CrossSpeedPrediction:
    """Fit ``base``'s unbalance radius to ``measured_mm[(fit_rpm, axis)]`` and predict
    ``measured_mm[(predict_rpm, axis)]``. Raises KeyError for a speed the table lacks."""
    at_fit = {a: float(measured_mm[(fit_rpm, a)]) for a in AXES}
    at_predict = {a: float(measured_mm[(predict_rpm, a)]) for a in AXES}

    def model(radius: float, rpm: float) -> dict[str, float]:
        params = dataclasses.replace(base, unbalance_radius_m=radius)
        return steady_amplitudes_mm(params, rpm, duration_s, window_s)

    def residuals(factor: np.ndarray) -> np.ndarray:
        amplitudes = model(base.unbalance_radius_m * float(factor[0]), fit_rpm)
        return np.array([amplitudes[a] / at_fit[a] - 1.0 for a in AXES])

    upper = 1.0 / base.unbalance_radius_m
    solution = least_squares(
        residuals, [1.0], bounds=([1e-3], [upper]), diff_step=1e-3, xtol=1e-10, ftol=1e-12
    )
    radius = base.unbalance_radius_m * float(solution.x[0])
    fitted = model(radius, fit_rpm)
    predicted = model(radius, predict_rpm)
    return CrossSpeedPrediction(
        fit_rpm=fit_rpm,
        predict_rpm=predict_rpm,
        radius_m=radius,
        fit_errors_pct={a: _pct(fitted[a], at_fit[a]) for a in AXES},
        predicted_mm=predicted,
        measured_mm=at_predict,
        predicted_errors_pct={a: _pct(predicted[a], at_predict[a]) for a in AXES},
    )


def _pct(model: float, measured: float) -> float:
    return (model - measured) / measured * 100.0 if measured else math.nan


def both_ways(
    measured_mm: Mapping[tuple[float, str], float],
    speeds_rpm: tuple[float, float],
    base: RigParameters,
    *,
    duration_s: float = 10.0,
    window_s: float = 2.0,
) -> tuple[CrossSpeedPrediction, CrossSpeedPrediction]:
    """Fit on the first speed and predict the second, and the other way round."""
    a, b = speeds_rpm
    return (
        cross_speed_prediction(measured_mm, a, b, base, duration_s=duration_s, window_s=window_s),
        cross_speed_prediction(measured_mm, b, a, base, duration_s=duration_s, window_s=window_s),
    )
