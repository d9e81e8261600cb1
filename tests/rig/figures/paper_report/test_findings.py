"""Each of the paper's claims judged on studies whose figures are chosen, with known verdicts."""

from __future__ import annotations

import pytest

from rig.figures.paper_report.findings import (
    CONFIRMED,
    NOT_CONFIRMED,
    PARTLY_CONFIRMED,
    VERDICTS,
    damper_count_finding,
    degree_ranges,
    discuss,
    energy_vs_inclination_finding,
    fit_range_finding,
    inclination_stability_finding,
    paper_energy_formula_finding,
    recommended_inclination_finding,
    suitable_configurations_finding,
    table2_finding,
)
from rig.figures.paper_report.published import PAPER_CONFIGURATIONS
from rig.figures.paper_report.study import CaseKey, PaperStudy, StudySpec
from sim import SteadyState
from tests.rig.figures.paper_report.support import figures, measured_amplitudes, orbit, study_of

ANGLES = (10.0, 11.0, 12.0, 20.0, 33.0, 40.0)
THETA_SPEC = StudySpec(theta_d_deg=ANGLES, configurations=("1R2L",), orbit_theta_d_deg=())
CONFIG_SPEC = StudySpec(
    theta_d_deg=(33.0,), configurations=PAPER_CONFIGURATIONS, orbit_theta_d_deg=()
)
DAMPERS = {"1R1L": 2, "1R2L": 3, "2R2L": 4, "3R3L": 6, "2R4L": 6, "2R5L": 7}


def theta_study(
    unstable: set[tuple[float, float]], worst: tuple[float, float] | None = None
) -> PaperStudy:
    """The θD grid with the (θD, rpm) in ``unstable`` unstable; ``worst`` the least repeatable."""

    def steady_for(key: CaseKey) -> SteadyState:
        case = (key.theta_d_deg, key.rpm)
        bad = case in unstable
        repeat = 0.05 if case == worst else (0.03 if bad else 1e-4)
        return figures(stable=not bad, repeatability=repeat)

    return study_of(THETA_SPEC, steady_for)


def config_study(
    energy: dict[tuple[str, float], float] | None = None,
    unstable: set[tuple[str, float]] = frozenset(),  # type: ignore[assignment]
    spec: StudySpec = CONFIG_SPEC,
) -> PaperStudy:
    """The configuration grid: E = 100 J per damper unless ``energy`` says otherwise."""

    def steady_for(key: CaseKey) -> SteadyState:
        case = (key.configuration, key.rpm)
        joules = (energy or {}).get(case, 100.0 * DAMPERS[key.configuration])
        return figures(energy_j=joules, stable=case not in unstable)

    return study_of(spec, steady_for)


# --- Table 2 -------------------------------------------------------------------------------


def test_table2_errors_are_recomputed_from_the_papers_amplitudes() -> None:
    study = study_of(THETA_SPEC, measured_amplitudes)
    cells = {(c.rpm, c.axis): c for c in study.table2}
    assert set(cells) == {(600.0, "x"), (600.0, "y"), (800.0, "x"), (800.0, "y")}
    # The paper prints 17.65 % for its nonlinear 800 rpm y cell; |5.78 − 5.36| / 5.36 = 7.84 %.
    assert cells[(800.0, "y")].pct_error("paper nonlinear") == pytest.approx(7.836, abs=1e-3)
    # (0.04/4.61 + 1.04/5.89 + 0.10/4.48 + 0.63/5.36) / 4 and the same for the nonlinear model.
    assert study.mae_pct("paper linear") == pytest.approx(8.128, abs=1e-3)
    assert study.mae_pct("paper nonlinear") == pytest.approx(9.179, abs=1e-3)
    assert study.mae_mm("paper linear") == pytest.approx((0.04 + 1.04 + 0.10 + 0.63) / 4)


def test_a_model_that_hits_the_measurements_beats_both_of_the_papers_models() -> None:
    finding = table2_finding(study_of(THETA_SPEC, measured_amplitudes))
    assert finding is not None
    assert finding.verdict == CONFIRMED
    assert finding.evidence.startswith("mean absolute error 0.0 % (0.00 mm)")
    assert finding.evidence.endswith("Ours beats both.")


def test_a_model_ten_percent_off_does_not_beat_the_papers_nonlinear_model() -> None:
    # 10 % everywhere is worse than the linear model's 8.1 % and the nonlinear model's 9.2 %.
    finding = table2_finding(study_of(THETA_SPEC, lambda k: measured_amplitudes(k, 1.10)))
    assert finding is not None
    assert finding.verdict == NOT_CONFIRMED
    assert "mean absolute error 10.0 %" in finding.evidence
    assert finding.evidence.endswith("does not beat both.")


def test_without_the_papers_speeds_there_is_no_table2_finding() -> None:
    spec = StudySpec(speeds_rpm=(700.0,), theta_d_deg=(33.0,), configurations=("1R2L",))
    study = study_of(spec, lambda key: figures())
    assert study.table2 == ()
    assert table2_finding(study) is None
    assert all("Table 2" not in f.claim for f in discuss(study))


# --- inclination and stability -------------------------------------------------------------


def test_every_orbit_stable_does_not_confirm_the_unstable_ranges() -> None:
    finding = inclination_stability_finding(theta_study(set()))
    assert finding.verdict == NOT_CONFIRMED
    assert finding.evidence.startswith("stable for every θD from 10° to 40° at 600 and 800 rpm")


def test_unstable_small_inclinations_only_partly_confirm_the_claim() -> None:
    study = theta_study({(10.0, 600.0), (11.0, 600.0), (10.0, 800.0)}, worst=(11.0, 600.0))
    finding = inclination_stability_finding(study)
    assert finding.verdict == PARTLY_CONFIRMED
    assert "unstable orbits at 600 rpm: 10°–11°; 800 rpm: 10° (" in finding.evidence
    assert "up to θD = 11°; θD 12°, 20° (below 30°) stay stable." in finding.evidence
    assert "No θD above 35° is unstable" in finding.evidence
    assert "least repeatable orbit is θD = 11° at 600 rpm (repeatability 0.050)" in (
        finding.evidence
    )
    assert "Why: " in finding.evidence


def test_unstable_outside_and_stable_inside_the_papers_range_confirms_it() -> None:
    outside = {(a, 600.0) for a in ANGLES if a < 30 or a > 35}
    finding = inclination_stability_finding(theta_study(outside))
    assert finding.verdict == CONFIRMED
    assert "Above 35° the unstable θD are 40°." in finding.evidence


def test_only_a_large_inclination_unstable_is_said_as_such() -> None:
    finding = inclination_stability_finding(theta_study({(40.0, 800.0)}))
    assert finding.verdict == PARTLY_CONFIRMED
    assert "No θD below 30° is unstable." in finding.evidence
    assert "Above 35° the unstable θD are 40°." in finding.evidence
    assert "Why: " not in finding.evidence  # the reason given is the horizontal mode's


def test_an_unstable_inclination_inside_the_papers_stable_range_is_named() -> None:
    finding = inclination_stability_finding(theta_study({(33.0, 600.0)}))
    assert finding.verdict == NOT_CONFIRMED
    assert "θD 33°, inside the paper's stable range, are unstable too." in finding.evidence


def test_the_recommended_range_is_confirmed_when_stable_and_others_are_named() -> None:
    spec = StudySpec(theta_d_deg=(20.0, 30.0, 31.0, 33.0, 40.0), configurations=("1R2L",))
    stable = recommended_inclination_finding(study_of(spec, lambda key: figures()))
    assert stable is not None and stable.verdict == CONFIRMED
    assert stable.evidence == (
        "θD 30°–31°, 33°: stable at every speed studied; a safe choice, though in our model "
        "θD 20°, 40° are stable too."
    )
    one_bad = study_of(spec, lambda k: figures(stable=(k.theta_d_deg, k.rpm) != (31.0, 800.0)))
    unstable = recommended_inclination_finding(one_bad)
    assert unstable is not None and unstable.verdict == NOT_CONFIRMED
    assert unstable.evidence.endswith("unstable: θD 31°.")


def test_no_recommended_inclination_in_the_grid_gives_no_finding() -> None:
    spec = StudySpec(theta_d_deg=(20.0, 40.0), configurations=("1R2L",))
    assert recommended_inclination_finding(study_of(spec, lambda key: figures())) is None


# --- dissipated energy ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("high_j", "verdict", "spread"),
    [(410.0, CONFIRMED, "2.5%"), (440.0, NOT_CONFIRMED, "9.5%")],
)
def test_energy_is_flat_over_the_inclination_below_a_five_percent_spread(
    high_j: float, verdict: str, spread: str
) -> None:
    spec = StudySpec(theta_d_deg=(10.0, 40.0), configurations=("1R2L",))
    study = study_of(spec, lambda k: figures(energy_j=high_j if k.theta_d_deg == 40 else 400.0))
    finding = energy_vs_inclination_finding(study)
    assert finding.verdict == verdict
    # (high − 400) / mean: 10 / 405 = 2.5 %, 40 / 420 = 9.5 %.
    assert f"600 rpm: 400–{high_j:.0f} J ({spread} spread)" in finding.evidence


@pytest.mark.parametrize(
    ("energy_800_j", "ratio"), [(685.0, "100 times"), (1370.0, "100–200 times")]
)
def test_our_energy_is_compared_with_the_papers_values_as_a_ratio(
    energy_800_j: float, ratio: str
) -> None:
    # The paper quotes 7.38 at 600 rpm and 6.85 at 800 rpm for θD = 33°.
    spec = StudySpec(theta_d_deg=(33.0,), configurations=("1R2L",))
    study = study_of(spec, lambda k: figures(energy_j=738.0 if k.rpm == 600 else energy_800_j))
    finding = paper_energy_formula_finding(study)
    assert finding.verdict == NOT_CONFIRMED
    assert f"{ratio} the paper's values." in finding.evidence
    assert "738 J at 600 rpm (74 W in steady spin)" in finding.evidence


def test_energy_rising_with_every_added_damper_confirms_the_claim() -> None:
    finding = damper_count_finding(config_study())
    assert finding is not None and finding.verdict == CONFIRMED


def test_an_exception_to_more_dampers_more_energy_is_listed_with_its_speeds() -> None:
    study = config_study({("2R5L", 800.0): 550.0})
    key = CaseKey("2R5L", 33.0, 800.0)
    study.orbits[key] = orbit(key, right_m_s=0.2, left_m_s=0.08)
    finding = damper_count_finding(study)
    assert finding is not None and finding.verdict == PARTLY_CONFIRMED
    # 2R5L (7 dampers) below both six-damper configurations at 800 rpm; 600 rpm rises throughout.
    assert "2R5L (550 J) ≤ 3R3L (600 J) at 800 rpm" in finding.evidence
    assert "2R5L (550 J) ≤ 2R4L (600 J) at 800 rpm" in finding.evidence
    assert finding.evidence.count(" ≤ ") == 2
    assert finding.evidence.startswith(
        "the dissipated energy rises with the number of dampers at 600 rpm and along "
        "1R1L → 2R2L → 3R3L at every speed, but not everywhere"
    )
    assert "2R5L at 800 rpm: R 0.20, L 0.08 m/s" in finding.evidence


def test_exceptions_at_every_speed_and_in_the_symmetric_series_do_not_confirm() -> None:
    low = {("3R3L", rpm): 300.0 for rpm in (600.0, 800.0)}
    finding = damper_count_finding(config_study(low))
    assert finding is not None and finding.verdict == NOT_CONFIRMED


def test_one_configuration_gives_no_damper_count_finding() -> None:
    spec = StudySpec(theta_d_deg=(33.0,), configurations=("1R2L",))
    assert damper_count_finding(config_study(spec=spec)) is None


# --- stable configurations -----------------------------------------------------------------


@pytest.mark.parametrize(
    ("unstable", "verdict", "evidence"),
    [
        (set(), PARTLY_CONFIRMED, "but so do 2R4L, 2R5L: our model gives no reason"),
        ({("2R4L", 600.0), ("2R5L", 800.0)}, CONFIRMED, "; 2R4L, 2R5L do not."),
        ({("2R4L", 800.0)}, PARTLY_CONFIRMED, "of the others 2R4L do not, but 2R5L do"),
        ({("1R1L", 600.0)}, NOT_CONFIRMED, "1R1L lose a stable orbit (unstable at 600 rpm: 1R1L"),
    ],
)
def test_the_suitable_configurations_are_judged_by_which_lose_a_stable_orbit(
    unstable: set[tuple[str, float]], verdict: str, evidence: str
) -> None:
    finding = suitable_configurations_finding(config_study(unstable=unstable))
    assert finding is not None
    assert finding.verdict == verdict
    assert evidence in finding.evidence


def test_only_the_papers_suitable_configurations_all_stable_confirms() -> None:
    spec = StudySpec(theta_d_deg=(33.0,), configurations=("1R1L", "2R2L"))
    finding = suitable_configurations_finding(config_study(spec=spec))
    assert finding is not None and finding.verdict == CONFIRMED
    assert finding.evidence == "1R1L, 2R2L keep a stable orbit at every speed."


# --- the damper law's range ----------------------------------------------------------------


def test_piston_speeds_beyond_the_fit_are_named_by_run() -> None:
    spec = StudySpec(theta_d_deg=(33.0,), configurations=("1R2L", "2R5L"))
    inside = fit_range_finding(config_study(spec=spec))
    assert inside.verdict == CONFIRMED
    assert inside.evidence == (
        "the fastest piston in any run reaches 0.40 m/s, below the speed the damper law is "
        "trusted to (1.42 m/s)."
    )

    def steady_for(key: CaseKey) -> SteadyState:
        fast = key == CaseKey("2R5L", 33.0, 800.0)
        return figures(max_piston_m_s=1.6 if fast else 0.4, beyond_fit_range=fast)

    beyond = fit_range_finding(study_of(spec, steady_for))
    assert beyond.verdict == NOT_CONFIRMED
    assert beyond.evidence.endswith(
        "1.60 m/s, beyond the speed the damper law is trusted to (1.42 m/s) in 2R5L θD=33° 800 rpm."
    )


# --- the whole discussion ------------------------------------------------------------------


def test_the_discussion_judges_every_claim_the_grid_allows_in_order() -> None:
    study = study_of(
        StudySpec(theta_d_deg=(10.0, 33.0), configurations=("1R1L", "1R2L", "2R5L")),
        measured_amplitudes,
    )
    findings = discuss(study)
    assert [f.claim.split(" ")[0] for f in findings] == [
        "Our",  # Table 2
        "θD",  # unstable ranges
        "Choose",  # 30°–33°
        "The",  # energy vs inclination
        "E_d",  # the paper's formula
        "More",  # dampers
        "1R1L,",  # suitable configurations
        "Piston",  # the fit's range
    ]
    assert all(f.verdict in VERDICTS for f in findings)


@pytest.mark.parametrize(
    ("angles", "text"),
    [
        ([10.0, 11.0, 12.0, 15.0], "10°–12°, 15°"),
        ([15.0, 10.0, 11.0], "10°–11°, 15°"),
        ([33.0], "33°"),
        ([10.5, 11.5], "10.5°–11.5°"),
        ([], "none"),
    ],
)
def test_degree_ranges_group_consecutive_degrees(angles: list[float], text: str) -> None:
    assert degree_ranges(angles) == text
