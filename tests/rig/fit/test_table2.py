"""The radius fitted on one of Table 2's speeds, and the other speed predicted with it."""

from __future__ import annotations

import dataclasses

import pytest

from rig.figures.paper_report import StudySpec, run_paper_study
from rig.figures.paper_report.markdown import report_markdown
from rig.fit.table2 import both_ways, cross_speed_prediction, steady_amplitudes_mm
from sim import RigParameters

DURATION_S = 6.0  # long enough for a steady amplitude at 600-800 rpm; short for a test


def _table_from_model(radius_m: float) -> dict[tuple[float, str], float]:
    params = dataclasses.replace(RigParameters.paper_rig(), unbalance_radius_m=radius_m)
    table: dict[tuple[float, str], float] = {}
    for rpm in (600.0, 800.0):
        for axis, value in steady_amplitudes_mm(params, rpm, DURATION_S).items():
            table[(rpm, axis)] = value
    return table


def test_amplitudes_made_by_the_model_give_back_its_radius_and_predict_exactly() -> None:
    table = _table_from_model(0.3)
    forward, backward = both_ways(table, (600.0, 800.0), RigParameters(), duration_s=DURATION_S)
    for p in (forward, backward):
        assert p.radius_m == pytest.approx(0.3, rel=1e-4)
        assert max(abs(v) for v in p.fit_errors_pct.values()) < 0.01
        assert p.mean_abs_error_pct < 0.01
    assert (forward.fit_rpm, forward.predict_rpm) == (600.0, 800.0)
    assert (backward.fit_rpm, backward.predict_rpm) == (800.0, 600.0)


def test_the_fitted_radius_is_the_least_squares_optimum_at_the_fit_speed() -> None:
    # Amplitudes the model cannot match on both axes with one radius: x 10 % above, y 10 % below.
    table = _table_from_model(0.25)
    table[(600.0, "x")] *= 1.1
    table[(600.0, "y")] *= 0.9
    p = cross_speed_prediction(table, 600.0, 800.0, RigParameters(), duration_s=DURATION_S)

    def cost(radius: float) -> float:
        params = dataclasses.replace(RigParameters(), unbalance_radius_m=radius)
        model = steady_amplitudes_mm(params, 600.0, DURATION_S)
        return sum((model[a] / table[(600.0, a)] - 1.0) ** 2 for a in ("x", "y"))

    best = cost(p.radius_m)
    assert best <= cost(p.radius_m * 1.002) and best <= cost(p.radius_m * 0.998)
    # x wants a larger radius, y a smaller one: the fit sits between, near 0.25 m.
    assert p.fit_errors_pct["x"] < 0 < p.fit_errors_pct["y"]
    assert p.radius_m == pytest.approx(0.25, rel=0.02)


def test_a_speed_table_2_lacks_is_a_key_error() -> None:
    with pytest.raises(KeyError):
        cross_speed_prediction(_table_from_model(0.25), 600.0, 700.0, RigParameters())


def test_the_paper_report_gives_both_predictions_against_the_papers_errors() -> None:
    spec = StudySpec(
        duration_s=DURATION_S,
        theta_d_deg=(33.0,),
        configurations=("1R2L",),
        orbit_theta_d_deg=(33.0,),
        workers=1,
    )
    study = run_paper_study(spec)
    assert [(p.fit_rpm, p.predict_rpm) for p in study.radius_cross_speed] == [
        (600.0, 800.0),
        (800.0, 600.0),
    ]
    text = report_markdown(study, _AnyFigure())
    assert "the other speed predicted" in text
    assert "8.1 %" in text and "9.2 %" in text
    for p in study.radius_cross_speed:
        assert f"**{p.mean_abs_error_pct:.1f}**" in text


class _AnyFigure(dict[str, str]):
    """Every figure's file name is its own name."""

    def __missing__(self, key: str) -> str:
        return f"{key}.png"


def test_a_study_without_both_speeds_has_no_prediction() -> None:
    spec = StudySpec(
        duration_s=2.0,
        speeds_rpm=(600.0,),
        theta_d_deg=(33.0,),
        configurations=("1R2L",),
        orbit_theta_d_deg=(33.0,),
        workers=1,
    )
    assert run_paper_study(spec).radius_cross_speed == ()
