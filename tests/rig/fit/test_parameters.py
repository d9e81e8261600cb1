"""The fit's parameter names and how each value is put into the model."""

from __future__ import annotations

import pytest

from rig.fit import FitParameterError, apply_values, parse_parameter_list
from rig.fit.parameters import DEFAULT_PARAMETERS, parameter
from sim import RigParameters


def test_the_default_list_is_radius_and_damper_scale() -> None:
    assert parse_parameter_list(",".join(DEFAULT_PARAMETERS)) == (
        "unbalance_radius_m",
        "damper_law_scale",
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("radius", "not a fit parameter"),
        ("", "comma-separated"),
        ("unbalance_radius_m,", "comma-separated"),
        ("tub_mass_kg,tub_mass_kg", "given twice"),
    ],
)
def test_a_bad_parameter_list_is_refused_with_the_allowed_names(text: str, message: str) -> None:
    with pytest.raises(FitParameterError, match=message):
        parse_parameter_list(text)


def test_values_go_into_the_model_field_by_field() -> None:
    nominal = RigParameters()
    names = (
        "unbalance_radius_m",
        "damper_law_scale",
        "spring_stiffness_n_m",
        "tub_mass_kg",
        "theta_d_deg",
    )
    model = apply_values(nominal, names, (0.3, 1.2, 6000.0, 30.0, 36.0))
    assert model.unbalance_radius_m == 0.3
    assert (model.damper_law.c0, model.damper_law.c1, model.damper_law.c2) == pytest.approx(
        (-14.305 * 1.2, 40.734 * 1.2, 59.243 * 1.2)
    )
    assert model.spring_stiffness_n_m == 6000.0
    assert model.tub_mass_kg == 30.0
    assert [d.angle_deg for d in model.dampers] == [36.0, 36.0, 36.0]
    assert model.configuration == "1R2L"
    assert model.unbalance_mass_kg == nominal.unbalance_mass_kg


def test_bounds_keep_the_model_physical() -> None:
    nominal = RigParameters()
    low, high = parameter("theta_d_deg").factor_bounds(nominal)
    assert low * 33.0 > 0 and high * 33.0 < 90.0
    low, high = parameter("unbalance_radius_m").factor_bounds(nominal)
    assert high * 0.25 <= 1.0 and low == 0.2
