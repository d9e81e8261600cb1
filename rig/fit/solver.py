"""The fit: least squares over the holds (and spin-up) of one or more recordings.

``scipy.optimize.least_squares`` (trust-region reflective, bounded) adjusts the chosen parameters,
each as a factor on its nominal value, to minimise the segments' relative errors
(rig/fit/problem.py). The uncertainty is the usual linearised one: the covariance
s²·(JᵀJ)⁻¹ with J the Jacobian at the solution and s² the residual's variance per degree of
freedom (sum of squares / (residuals − parameters)), so it grows with whatever the model cannot
follow: measurement noise, and the rig's departures from the model.

A fit is *determined* only when its numbers mean something; otherwise ``determined`` is False
and ``message`` says why: no steady hold (or only ones too short), fewer residuals than
parameters, a singular Jacobian (a parameter the data do not move), two parameters that trade
off (|correlation| above ``correlation_limit``), a parameter on its bound, or a residual that did
not fall (by at least ``min_improvement``).

With two or more holds each is also predicted by a fit on all the others (leave one out).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.optimize import least_squares

from rig.analysis.holds import STEADY_SPEED_TOLERANCE
from rig.fit.data import FitInputError, FitRecording
from rig.fit.parameters import (
    DEFAULT_PARAMETERS,
    apply_values,
    nominal_values,
    parameter,
)
from rig.fit.problem import RecordingProblem, residual_vector, segment_residual_pct
from rig.fit.revolutions import SegmentRules, SkippedStretch
from sim import ParameterError, RigParameters

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class FitOptions:
    parameters: tuple[str, ...] = DEFAULT_PARAMETERS
    rules: SegmentRules = field(default_factory=SegmentRules)
    correlation_limit: float = 0.95
    # The residual must fall at least this fraction for the fit to mean anything.
    min_improvement: float = 0.1
    prediction: bool = True
    max_evaluations: int = 200
    # A determined fit whose residual stays above this (%) gets a note saying so.
    large_residual_pct: float = 2.0


@dataclass(frozen=True, slots=True)
class FittedParameter:
    name: str
    nominal: float
    value: float | None
    uncertainty: float | None


@dataclass(frozen=True, slots=True)
class HoldResidual:
    file: str
    kind: str
    start_s: float
    end_s: float
    speed_rpm: float
    revolutions: int
    residual_before_pct: float
    residual_after_pct: float | None


@dataclass(frozen=True, slots=True)
class HoldPrediction:
    """A hold left out of the fit and predicted by the fit on the others."""

    file: str
    start_s: float
    end_s: float
    speed_rpm: float
    residual_nominal_pct: float
    residual_predicted_pct: float
    values: dict[str, float]


@dataclass(frozen=True, slots=True)
class FitResult:
    parameters: tuple[FittedParameter, ...]
    correlation: list[list[float]] | None
    holds: tuple[HoldResidual, ...]
    prediction: tuple[HoldPrediction, ...] | None
    prediction_note: str
    determined: bool
    message: str
    skipped: tuple[tuple[str, SkippedStretch], ...]
    residual_before_pct: float | None
    residual_after_pct: float | None
    evaluations: int
    files: tuple[str, ...]
    # Things worth knowing about a determined fit (a residual that stays large).
    notes: tuple[str, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    def value(self, name: str) -> float | None:
        return next(p.value for p in self.parameters if p.name == name)

    def fitted_model(self, nominal: RigParameters) -> RigParameters:
        """``nominal`` with the fitted values (only for a determined fit)."""
        if not self.determined:
            raise ValueError(f"the fit is not determined: {self.message}")
        values = [p.value for p in self.parameters]
        return apply_values(nominal, self.names, [float(v) for v in values if v is not None])

    def as_dict(self) -> dict[str, Any]:
        prediction: dict[str, Any]
        if self.prediction is None:
            prediction = {"available": False, "note": self.prediction_note}
        else:
            predicted = [p.residual_predicted_pct for p in self.prediction]
            prediction = {
                "available": True,
                "note": self.prediction_note,
                "mean_residual_nominal_pct": float(
                    np.mean([p.residual_nominal_pct for p in self.prediction])
                ),
                "mean_residual_predicted_pct": float(np.mean(predicted)),
                "holds": [
                    {
                        "file": p.file,
                        "speed_rpm": p.speed_rpm,
                        "start_s": p.start_s,
                        "end_s": p.end_s,
                        "residual_nominal_pct": p.residual_nominal_pct,
                        "residual_predicted_pct": p.residual_predicted_pct,
                        "fitted_without_it": p.values,
                    }
                    for p in self.prediction
                ],
            }
        return {
            "parameters": {
                p.name: {"value": p.value, "uncertainty": p.uncertainty, "nominal": p.nominal}
                for p in self.parameters
            },
            "correlation": self.correlation,
            "holds": [_segment_dict(h) for h in self.holds if h.kind == "hold"],
            # The spin-up's bins of revolutions, fitted with the holds (together they weigh as
            # one hold).
            "spin_up": [_segment_dict(h) for h in self.holds if h.kind != "hold"],
            "prediction": prediction,
            "determined": self.determined,
            "message": self.message,
            "residual_before_pct": self.residual_before_pct,
            "residual_after_pct": self.residual_after_pct,
            "skipped": [
                {
                    "file": file,
                    "start_s": s.start_s,
                    "end_s": s.end_s,
                    "speed_rpm": s.speed_rpm,
                    "reason": s.reason,
                }
                for file, s in self.skipped
            ],
            "files": list(self.files),
            "notes": list(self.notes),
            "evaluations": self.evaluations,
        }


def _segment_dict(h: HoldResidual) -> dict[str, Any]:
    return {
        "file": h.file,
        "speed_rpm": h.speed_rpm,
        "start_s": h.start_s,
        "end_s": h.end_s,
        "revolutions": h.revolutions,
        "residual_before_pct": h.residual_before_pct,
        "residual_after_pct": h.residual_after_pct,
    }


class _Objective:
    """The residual vector as a function of the parameter factors, over chosen segments."""

    def __init__(
        self, problems: Sequence[RecordingProblem], names: tuple[str, ...], nominal: FloatArray
    ) -> None:
        self.problems = problems
        self.names = names
        self.nominal = nominal
        self.evaluations = 0

    def errors(self, factors: FloatArray) -> list[list[npt.NDArray[np.complex128]]]:
        self.evaluations += 1
        values = factors * self.nominal
        out = []
        for problem in self.problems:
            params = apply_values(problem.recording.nominal, self.names, values.tolist())
            out.append(problem.relative_errors(params))
        return out

    def vector(self, factors: FloatArray, keep: Sequence[Sequence[bool]]) -> FloatArray:
        try:
            errors = self.errors(factors)
        except ParameterError:
            # Outside what the model allows (bounds keep the solver away): a large residual.
            return np.full(self.size(keep), 1e3)
        parts = [
            residual_vector(e, p.features, k)
            for e, p, k in zip(errors, self.problems, keep, strict=True)
        ]
        return np.concatenate(parts)

    def size(self, keep: Sequence[Sequence[bool]]) -> int:
        return sum(
            2 * f.measured.size
            for p, k in zip(self.problems, keep, strict=True)
            for f, use in zip(p.features, k, strict=True)
            if use
        )


def _common_nominal(recordings: Sequence[FitRecording], names: tuple[str, ...]) -> FloatArray:
    first = nominal_values(recordings[0].nominal, names)
    for rec in recordings[1:]:
        other = nominal_values(rec.nominal, names)
        for name, a, b in zip(names, first, other, strict=True):
            if not math.isclose(a, b, rel_tol=1e-9):
                raise FitInputError(
                    f"{rec.name}: its rig file's nominal {name} is {b:g}, {recordings[0].name}'s "
                    f"is {a:g}; fit recordings of one nominal model (or give --config)"
                )
    return np.array(first, dtype=np.float64)


def _solve(
    objective: _Objective,
    keep: Sequence[Sequence[bool]],
    bounds: tuple[FloatArray, FloatArray],
    max_evaluations: int,
) -> Any:
    return least_squares(
        lambda f: objective.vector(f, keep),
        np.ones(len(objective.names)),
        bounds=bounds,
        method="trf",
        diff_step=1e-3,
        x_scale=1.0,
        xtol=1e-7,
        ftol=1e-9,
        gtol=1e-9,
        max_nfev=max_evaluations,
    )


def fit(recordings: Sequence[FitRecording], options: FitOptions | None = None) -> FitResult:
    """Fit ``options.parameters`` to the recordings (see the module doc). Raises FitInputError
    for recordings of different nominal models; an undeterminable fit is a result, not an
    error."""
    options = options or FitOptions()
    if not recordings:
        raise FitInputError("no recording to fit")
    names = tuple(options.parameters)
    for name in names:
        parameter(name)
    nominal = _common_nominal(recordings, names)
    problems = [RecordingProblem(r, options.rules) for r in recordings]
    skipped = tuple((p.recording.name, s) for p in problems for s in p.skipped)
    files = tuple(r.name for r in recordings)
    empty_parameters = tuple(
        FittedParameter(n, float(v), None, None) for n, v in zip(names, nominal, strict=True)
    )

    def undetermined(message: str, **changes: Any) -> FitResult:
        base: dict[str, Any] = {
            "parameters": empty_parameters,
            "correlation": None,
            "holds": (),
            "prediction": None,
            "prediction_note": "no prediction: the fit is not determined",
            "determined": False,
            "message": message,
            "skipped": skipped,
            "residual_before_pct": None,
            "residual_after_pct": None,
            "evaluations": 0,
            "files": files,
        }
        base.update(changes)
        return FitResult(**base)

    n_holds = sum(1 for p in problems for f in p.features if f.segment.kind == "hold")
    if n_holds == 0:
        why = "; ".join(
            f"{file} {s.start_s:.1f}–{s.end_s:.1f} s at {s.speed_rpm:.0f} rpm: {s.reason}"
            for file, s in skipped
        )
        return undetermined(
            "no steady hold to fit"
            + (
                f" ({why})"
                if why
                else f" (the speed never stays within {STEADY_SPEED_TOLERANCE * 100:g} % for "
                f"{options.rules.settle_s + options.rules.min_hold_s:g} s at "
                f"{options.rules.min_hold_rpm:g} rpm or more)"
            )
        )
    objective = _Objective(problems, names, nominal)
    keep_all = [[True] * len(p.features) for p in problems]
    ranges = [parameter(n).factor_bounds(recordings[0].nominal) for n in names]
    lows = [lo for lo, _ in ranges]
    highs = [hi for _, hi in ranges]
    bounds = (np.array(lows), np.array(highs))
    ones = np.ones(len(names))
    before = objective.errors(ones)
    total_before = residual_vector_all(before, problems, keep_all)
    m = total_before.size
    if m <= len(names):
        return undetermined(f"too few data: {m} residuals for {len(names)} parameters")
    solution = _solve(objective, keep_all, bounds, options.max_evaluations)
    factors = np.asarray(solution.x, dtype=np.float64)
    after = objective.errors(factors)
    total_after = residual_vector_all(after, problems, keep_all)
    # Σ residual² = Σ_segments weight² · mean |relative error|²: the weighted RMS of the
    # segments' residuals, in %.
    total_weight = sum(f.weight**2 for p in problems for f in p.features)
    rms_before = float(100.0 * np.sqrt(np.sum(total_before**2) / total_weight))
    rms_after = float(100.0 * np.sqrt(np.sum(total_after**2) / total_weight))

    holds = tuple(
        HoldResidual(
            p.recording.name,
            f.segment.kind,
            f.segment.start_s,
            f.segment.end_s,
            f.segment.speed_rpm,
            f.segment.revolutions,
            segment_residual_pct(eb),
            segment_residual_pct(ea),
        )
        for p, bs, as_ in zip(problems, before, after, strict=True)
        for f, eb, ea in zip(p.features, bs, as_, strict=True)
    )
    jac = np.asarray(solution.jac, dtype=np.float64)
    dof = m - len(names)
    variance = float(np.sum(total_after**2)) / dof
    jtj = jac.T @ jac
    covariance: FloatArray | None = None
    if np.all(np.isfinite(jtj)) and np.linalg.cond(jtj) < 1e12:
        covariance = np.asarray(np.linalg.inv(jtj) * variance, dtype=np.float64)
    correlation: list[list[float]] | None = None
    sigma: FloatArray | None = None
    if covariance is not None:
        sigma_factor = np.sqrt(np.maximum(np.diag(covariance), 0.0))
        sigma = sigma_factor * nominal
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = covariance / np.outer(sigma_factor, sigma_factor)
        correlation = [[float(v) for v in row] for row in corr]

    message = ""
    if solution.status <= 0:
        message = f"the solver did not converge ({solution.message})"
    elif covariance is None:
        flat = [n for n, g in zip(names, np.abs(jac).sum(axis=0), strict=True) if g == 0]
        which = ", ".join(flat) if flat else ", ".join(names)
        message = f"the data do not determine {which} (the Jacobian is singular)"
    else:
        assert correlation is not None
        worst = 0.0
        pair = ("", "")
        for i in range(len(names)):
            for j in range(i + 1, len(names)):
                if abs(correlation[i][j]) > worst:
                    worst, pair = abs(correlation[i][j]), (names[i], names[j])
        at_bound = [
            n
            for n, f, lo, hi in zip(names, factors, lows, highs, strict=True)
            if f <= lo * (1 + 1e-6) or f >= hi * (1 - 1e-6)
        ]
        if worst > options.correlation_limit:
            message = (
                f"{pair[0]} and {pair[1]} trade off (correlation {worst:.3f} > "
                f"{options.correlation_limit:g}): these recordings determine a combination of "
                "them, not each; fit one of them, or add recordings that separate them"
            )
        elif at_bound:
            message = f"{', '.join(at_bound)} reached the bound of its range: not a fit"
        elif rms_after > (1.0 - options.min_improvement) * rms_before:
            message = (
                f"the residual did not fall ({rms_before:.2f} % → {rms_after:.2f} %): these "
                "recordings do not move the parameters from their nominal values"
            )
    determined = not message
    notes: tuple[str, ...] = ()
    if determined and rms_after > options.large_residual_pct:
        notes = (
            f"the residual after the fit is {rms_after:.1f} %: the model does not follow these "
            "recordings in something the fitted parameters cannot change (a simulated rig of "
            "the model's own physics leaves 0.1–0.5 %); see docs/fit.md, identifiability",
        )
    if determined:
        message = (
            f"fitted {len(names)} parameter(s) to {n_holds} hold(s) in {len(recordings)} "
            f"recording(s); residual {rms_before:.2f} % → {rms_after:.2f} %"
        )
    parameters = tuple(
        FittedParameter(
            n,
            float(v),
            float(f * v) if determined else None,
            float(sigma[i]) if determined and sigma is not None else None,
        )
        for i, (n, v, f) in enumerate(zip(names, nominal, factors, strict=True))
    )
    prediction: tuple[HoldPrediction, ...] | None = None
    note = ""
    if not determined:
        note = "no prediction: the fit is not determined"
    elif not options.prediction:
        note = "not asked for"
    elif n_holds < 2:
        note = "needs two or more holds (each is predicted by a fit on the others)"
    else:
        prediction = _leave_one_out(objective, problems, before, bounds, options, names, nominal)
        note = "each hold predicted by a fit on all the other holds (and the spin-up)"
    return FitResult(
        parameters=parameters,
        correlation=correlation,
        holds=holds,
        prediction=prediction,
        prediction_note=note,
        determined=determined,
        message=message,
        skipped=skipped,
        residual_before_pct=rms_before,
        residual_after_pct=rms_after,
        evaluations=objective.evaluations,
        files=files,
        notes=notes,
    )


def residual_vector_all(
    errors: Sequence[Sequence[npt.NDArray[np.complex128]]],
    problems: Sequence[RecordingProblem],
    keep: Sequence[Sequence[bool]],
) -> FloatArray:
    return np.concatenate(
        [residual_vector(e, p.features, k) for e, p, k in zip(errors, problems, keep, strict=True)]
    )


def _leave_one_out(
    objective: _Objective,
    problems: Sequence[RecordingProblem],
    before: Sequence[Sequence[npt.NDArray[np.complex128]]],
    bounds: tuple[FloatArray, FloatArray],
    options: FitOptions,
    names: tuple[str, ...],
    nominal: FloatArray,
) -> tuple[HoldPrediction, ...]:
    out: list[HoldPrediction] = []
    for pi, problem in enumerate(problems):
        for fi, feature in enumerate(problem.features):
            if feature.segment.kind != "hold":
                continue
            keep = [[True] * len(p.features) for p in problems]
            keep[pi][fi] = False
            solution = _solve(objective, keep, bounds, options.max_evaluations)
            factors = np.asarray(solution.x, dtype=np.float64)
            errors = objective.errors(factors)
            out.append(
                HoldPrediction(
                    problem.recording.name,
                    feature.segment.start_s,
                    feature.segment.end_s,
                    feature.segment.speed_rpm,
                    segment_residual_pct(before[pi][fi]),
                    segment_residual_pct(errors[pi][fi]),
                    {n: float(f * v) for n, f, v in zip(names, factors, nominal, strict=True)},
                )
            )
    return tuple(out)
