import math

import pytest

from sim import (
    DamperLaw,
    ParameterError,
    RigParameters,
    canonical_configuration,
    dampers_for,
    parse_configuration,
)


@pytest.mark.parametrize(
    ("text", "expected"),
    [("1R2L", (1, 2)), ("1r1l", (1, 1)), ("2R5L", (2, 5)), ("0R2L", (0, 2)), (" 3R3L ", (3, 3))],
)
def test_configurations_parse(text: str, expected: tuple[int, int]) -> None:
    assert parse_configuration(text) == expected


@pytest.mark.parametrize(
    ("text", "expected"), [("1r2l", "1R2L"), (" 3R3L ", "3R3L"), ("0R2L", "0R2L")]
)
def test_a_configuration_has_one_spelling(text: str, expected: str) -> None:
    assert canonical_configuration(text) == expected
    assert RigParameters().with_configuration(text).configuration == expected


@pytest.mark.parametrize("text", ["1X2L", "0R0L", "R2L", "1R2", "", "10R1L", "-1R2L", "1.5R2L"])
def test_bad_configurations_name_the_value(text: str) -> None:
    with pytest.raises(ParameterError, match="damper configuration"):
        parse_configuration(text)
    with pytest.raises(ParameterError, match="damper configuration"):
        canonical_configuration(text)


def test_defaults_are_the_paper_rig() -> None:
    p = RigParameters()
    assert (p.tub_mass_kg, p.unbalance_mass_kg, p.spring_stiffness_n_m) == (32.5, 0.62, 5500.0)
    assert p.unbalance_radius_m == 0.25
    assert p.spring_angle_deg == 10.0
    assert p.configuration == "1R2L" and p.theta_d_deg == 33.0
    law = p.damper_law
    assert (law.c0, law.c1, law.c2) == (-14.305, 40.734, 59.243)


def test_damper_axes_point_outward_and_up() -> None:
    right, left = dampers_for("1R1L", 33.0)
    assert right.axis[0] > 0 and left.axis[0] < 0
    assert right.axis[1] == pytest.approx(math.cos(math.radians(33)))
    assert math.hypot(*right.axis) == pytest.approx(1.0)


def test_fit_limit_is_where_the_polynomial_peaks() -> None:
    assert DamperLaw().valid_speed_m_s == pytest.approx(40.734 / (2 * 14.305))
    assert DamperLaw.linear(500).valid_speed_m_s == math.inf


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("tub_mass_kg", -1.0, "tub_mass_kg = -1.0: must be > 0"),
        ("tub_mass_kg", math.nan, "tub_mass_kg = nan: must be a finite number"),
        ("unbalance_radius_m", math.inf, "unbalance_radius_m = inf"),
        ("unbalance_radius_m", 3.0, "must be <= 1 m"),
        ("spring_stiffness_n_m", 0.0, "spring_stiffness_n_m = 0.0: must be > 0"),
        ("unbalance_mass_kg", -0.1, "unbalance_mass_kg = -0.1: must be >= 0"),
        ("stick_velocity_m_s", 0.0, "stick_velocity_m_s"),
        ("unbalance_mass_kg", 40.0, "must be less than the tub's mass"),
    ],
)
def test_non_physical_parameters_are_refused_by_name(
    field: str, value: float, message: str
) -> None:
    with pytest.raises(ParameterError, match=message.replace("(", r"\(").replace(")", r"\)")):
        RigParameters(**{field: value})  # type: ignore[arg-type]


@pytest.mark.parametrize("angle", [0.0, 90.0, -5.0, 120.0, math.nan])
def test_theta_d_outside_open_interval_is_refused(angle: float) -> None:
    with pytest.raises(ParameterError, match="θD"):
        dampers_for("1R2L", angle)


def test_damper_law_that_turns_negative_inside_its_range_is_refused() -> None:
    with pytest.raises(ParameterError, match="turns negative"):
        DamperLaw(fit_limit_m_s=5.0)


def test_spring_preload_carries_the_weight() -> None:
    p = RigParameters()
    vertical = 2 * p.spring_preload_n * math.cos(math.radians(p.spring_angle_deg))
    assert vertical == pytest.approx(p.tub_mass_kg * p.gravity_m_s2)


@pytest.mark.parametrize(
    ("coefficients", "speed"),
    [
        ({"c1": 1e308}, "13.1"),  # C1·v overflows: it ran into a division by zero in a run
        ({"c0": 1e300}, "13.1"),  # C0·v² overflows
        ({"c0": 0.0, "c1": 1e7}, "13.1"),  # finite but beyond any damper
        ({"c2": 2e7}, "0"),  # the Coulomb part alone
        ({"c0": -1e6, "c1": 2e7}, "10"),  # a peak inside the range: the vertex is checked
    ],
)
def test_a_damper_law_with_absurd_forces_at_the_rig_s_speeds_is_refused(
    coefficients: dict[str, float], speed: str
) -> None:
    with pytest.raises(ParameterError, match=rf"at a piston speed of {speed} m/s; within the 13.1"):
        DamperLaw(**coefficients)


def test_a_damper_law_within_what_a_damper_gives_is_kept() -> None:
    assert DamperLaw(c0=0.0, c1=5e5, c2=1e3).c1 == 5e5  # 6.5 MN at 13 m/s: strong, accepted
    assert DamperLaw.linear(400.0).force_at(1.0) == 400.0
