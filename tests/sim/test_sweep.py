import pytest

from sim import ParameterError, RigParameters, grid_cases, run_sweep


def test_grid_is_every_combination_in_order() -> None:
    cases = grid_cases(
        RigParameters(),
        theta_d_deg=[30, 33],
        configurations=["1R1L", "2R2L"],
        rpm=[600, 800],
        duration_s=1.0,
    )
    assert len(cases) == 8
    assert cases[0].params.configuration == "1R1L" and cases[0].params.theta_d_deg == 30
    assert cases[-1].params.configuration == "2R2L" and cases[-1].rpm == 800


def test_sweep_over_any_numeric_parameter() -> None:
    cases = grid_cases(RigParameters(), overrides={"unbalance_radius_m": [0.2, 0.3]}, duration_s=2)
    points = run_sweep(cases, workers=2)
    assert [p.case.params.unbalance_radius_m for p in points] == [0.2, 0.3]
    assert points[1].steady.amplitude_x_m > points[0].steady.amplitude_x_m


def test_sweep_refuses_a_non_numeric_parameter() -> None:
    with pytest.raises(ParameterError, match="dampers"):
        grid_cases(RigParameters(), overrides={"dampers": [1.0]})


def test_parallel_sweep_equals_sequential_and_reports_progress() -> None:
    cases = grid_cases(RigParameters(), configurations=["1R1L", "3R3L"], duration_s=2.0)
    done: list[int] = []
    parallel = run_sweep(cases, workers=2, on_done=done.append)
    sequential = run_sweep(cases, workers=1)
    assert sum(done) == 2
    for a, b in zip(parallel, sequential, strict=True):
        assert a.steady == b.steady
    # More dampers dissipate more energy.
    assert parallel[1].steady.dissipated_energy_j > parallel[0].steady.dissipated_energy_j
