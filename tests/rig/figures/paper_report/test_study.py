"""The study run with the real model: what its figures must be, by physics and by the paper."""

from __future__ import annotations

import numpy as np
import pytest

from rig.figures.paper_report import (
    PAPER_CONFIGURATIONS,
    CaseKey,
    PaperStudy,
    StudySpec,
    run_paper_study,
)


@pytest.fixture(scope="module")
def table2_study() -> PaperStudy:
    """Only the as-built rig (1R2L, 33°), at the paper's 10 s, for the Table 2 numbers."""
    return run_paper_study(
        StudySpec(theta_d_deg=(33.0,), configurations=("1R2L",), orbit_theta_d_deg=(33.0,))
    )


@pytest.fixture(scope="module")
def configuration_study() -> PaperStudy:
    return run_paper_study(
        StudySpec(theta_d_deg=(33.0,), configurations=PAPER_CONFIGURATIONS, orbit_theta_d_deg=())
    )


def test_our_model_is_within_8_percent_of_table2_and_beats_the_papers_models(
    table2_study: PaperStudy,
) -> None:
    ours = table2_study.mae_pct("ours")
    assert 0 < ours < 8.0
    assert ours < table2_study.mae_pct("paper linear") < table2_study.mae_pct("paper nonlinear")
    # The steady orbit of the as-built rig: every amplitude between 4 and 7 mm (Table 2: 4.5–5.9).
    for cell in table2_study.table2:
        assert 4.0 < cell.model_mm["ours"] < 7.0


def test_the_study_is_deterministic(table2_study: PaperStudy) -> None:
    again = run_paper_study(table2_study.spec)
    assert again.table2 == table2_study.table2


def test_the_study_runs_each_case_once_and_keeps_every_orbit() -> None:
    spec = StudySpec(
        duration_s=1.0,
        speeds_rpm=(600.0,),
        theta_d_deg=(20.0, 33.0),
        configurations=("1R1L", "1R2L"),
        orbit_theta_d_deg=(20.0,),
    )
    done: list[int] = []
    study = run_paper_study(spec, on_done=done.append)
    # 1R2L at 33° is in the θD grid, the configuration grid and Table 2: run once.
    assert set(study.steady) == {
        CaseKey("1R2L", 20.0, 600.0),
        CaseKey("1R2L", 33.0, 600.0),
        CaseKey("1R1L", 33.0, 600.0),
    }
    assert set(study.orbits) == {
        CaseKey("1R2L", 20.0, 600.0),
        CaseKey("1R1L", 33.0, 600.0),
        CaseKey("1R2L", 33.0, 600.0),
    }
    assert sum(done) == spec.n_runs == 6


def test_energy_grows_with_the_number_of_dampers_in_symmetric_configurations(
    configuration_study: PaperStudy,
) -> None:
    for rpm in (600.0, 800.0):
        energy = {c: s.dissipated_energy_j for c, s in configuration_study.configuration_sweep(rpm)}
        assert energy["1R1L"] < energy["1R2L"] < energy["2R2L"] < energy["3R3L"]
    # Joules of the Σ∫F·v dt kind: at least C2 × piston travel, hundreds of J in 10 s.
    assert dict(configuration_study.configuration_sweep(600.0))["1R2L"].dissipated_energy_j > 300


def test_orbit_traces_are_whole_runs_in_mm_with_the_piston_speed_per_side(
    table2_study: PaperStudy,
) -> None:
    orbit = table2_study.orbits[CaseKey("1R2L", 33.0, 600.0)]
    assert orbit.times_s[0] == 0.0 and orbit.times_s[-1] == pytest.approx(10.0)
    last = orbit.last_revolutions(5)
    # Five revolutions at 600 rpm are 0.5 s; the orbit is millimetres, not metres.
    assert orbit.times_s[-1] - orbit.times_s[last][0] == pytest.approx(0.5, abs=2e-3)
    assert 3.0 < float(np.abs(orbit.x_mm[last]).max()) < 8.0
    # A 5 mm orbit at 62.8 rad/s: piston speeds of a few tenths of a m/s on both sides.
    assert 0.05 < orbit.mean_piston_speed_m_s["R"] < 0.6
    assert 0.05 < orbit.mean_piston_speed_m_s["L"] < 0.6


@pytest.mark.parametrize(
    "bad",
    [
        {"duration_s": 0.0},
        {"duration_s": float("nan")},
        {"speeds_rpm": ()},
        {"configurations": ("1R9Q",)},
    ],
)
def test_a_spec_that_cannot_be_run_is_refused(bad: dict[str, object]) -> None:
    with pytest.raises(ValueError):
        StudySpec(**bad)  # type: ignore[arg-type]
