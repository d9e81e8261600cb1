"""`hwm paper`: the study's numbers, the report it writes, the command's handling of bad input."""

from __future__ import annotations

from pathlib import Path

import pytest

from rig.cli import main
from rig.paper_report import (
    PAPER_CONFIGURATIONS,
    CaseKey,
    PaperStudy,
    StudySpec,
    discuss,
    run_paper_study,
    write_paper_report,
)
from sim import parse_configuration

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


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


@pytest.fixture(scope="module")
def coarse_study() -> PaperStudy:
    """A short, coarse version of the whole study: every figure type, a fraction of the runs."""
    return run_paper_study(
        StudySpec(
            duration_s=3.0,
            theta_d_deg=(10.0, 20.0, 33.0, 45.0),
            configurations=("1R1L", "1R2L", "2R5L"),
            orbit_theta_d_deg=(10.0, 33.0),
        )
    )


def test_table2_has_every_cell_with_errors_recomputed(table2_study: PaperStudy) -> None:
    cells = {(c.rpm, c.axis): c for c in table2_study.table2}
    assert set(cells) == {(600.0, "x"), (600.0, "y"), (800.0, "x"), (800.0, "y")}
    assert cells[(600.0, "y")].measured_mm == 5.89
    # The paper prints 17.65 % for its nonlinear 800 rpm y cell; its own amplitudes give 7.8 %.
    assert cells[(800.0, "y")].pct_error("paper nonlinear") == pytest.approx(7.84, abs=0.01)
    assert table2_study.mae_pct("paper linear") == pytest.approx(8.13, abs=0.01)
    assert table2_study.mae_pct("paper nonlinear") == pytest.approx(9.18, abs=0.01)


def test_our_mae_beats_both_of_the_papers_models_with_the_default_radius(
    table2_study: PaperStudy,
) -> None:
    assert table2_study.spec.base.unbalance_radius_m == 0.25
    ours = table2_study.mae_pct("ours")
    assert ours < table2_study.mae_pct("paper linear")
    assert ours < table2_study.mae_pct("paper nonlinear")
    assert 0 < ours < 8.0
    assert discuss(table2_study)[0].verdict == "confirmed"


def test_the_study_is_deterministic(table2_study: PaperStudy) -> None:
    again = run_paper_study(table2_study.spec)
    assert again.mae_pct("ours") == table2_study.mae_pct("ours")


def test_energy_grows_with_the_number_of_dampers_in_symmetric_configurations(
    configuration_study: PaperStudy,
) -> None:
    for rpm in (600.0, 800.0):
        energy = {c: s.dissipated_energy_j for c, s in configuration_study.configuration_sweep(rpm)}
        assert energy["1R1L"] < energy["1R2L"] < energy["2R2L"] < energy["3R3L"]
    # Energies are joules of the Σ∫F·v dt kind: hundreds of J in 10 s, not the paper's ~7 J.
    assert dict(configuration_study.configuration_sweep(600.0))["1R2L"].dissipated_energy_j > 300


def test_the_damper_count_claim_is_judged_by_the_numbers(configuration_study: PaperStudy) -> None:
    finding = next(f for f in discuss(configuration_study) if f.claim.startswith("More dampers"))
    exceptions = [
        (more, fewer, rpm)
        for rpm in (600.0, 800.0)
        for fewer, a in configuration_study.configuration_sweep(rpm)
        for more, b in configuration_study.configuration_sweep(rpm)
        if sum(parse_configuration(fewer)) < sum(parse_configuration(more))
        and a.dissipated_energy_j >= b.dissipated_energy_j
    ]
    assert finding.verdict == ("partly confirmed" if exceptions else "confirmed")
    for more, fewer, rpm in exceptions:
        assert f"{more} (" in finding.evidence and f"{fewer} (" in finding.evidence
        assert f"{rpm:g} rpm" in finding.evidence


def test_every_finding_has_a_verdict_and_the_energy_units_are_stated(
    coarse_study: PaperStudy,
) -> None:
    findings = discuss(coarse_study)
    assert {f.verdict for f in findings} <= {"confirmed", "partly confirmed", "not confirmed"}
    energy = next(f for f in findings if "Fig. 8" in f.claim)
    assert "N·m·s" in energy.evidence and energy.verdict == "not confirmed"
    stability = next(f for f in findings if f.claim.startswith("θD < 30°"))
    unstable = [
        angle
        for rpm in coarse_study.spec.speeds_rpm
        for angle, s in coarse_study.theta_sweep(rpm)
        if not s.orbit_stable
    ]
    assert ("stable for every θD" in stability.evidence) == (not unstable)


def test_the_report_and_every_figure_are_written(coarse_study: PaperStudy, tmp_path: Path) -> None:
    report = write_paper_report(coarse_study, tmp_path / "out")
    text = report.read_text(encoding="utf-8")
    for heading in (
        "## Table 2",
        "## Discussion",
        "Fig. 8",
        "Figs. 9–10",
        "Fig. 11",
        "Figs. 12–13",
    ):
        assert heading in text
    for row in ("| measured |", "| paper linear |", "| paper nonlinear |", "| ours |"):
        assert row in text
    pngs = sorted(p.name for p in (tmp_path / "out").glob("*.png"))
    assert pngs == sorted(
        [
            "table2.png",
            "energy_theta.png",
            "energy_configuration.png",
            "orbits_theta_600.png",
            "orbits_theta_800.png",
            "x_time_theta_600.png",
            "x_time_theta_800.png",
            "orbits_config_600.png",
            "orbits_config_800.png",
        ]
    )
    for name in pngs:
        assert f"]({name})" in text
        data = (tmp_path / "out" / name).read_bytes()
        assert data.startswith(PNG_SIGNATURE) and len(data) > 10_000


def test_orbit_traces_are_whole_runs_in_mm(coarse_study: PaperStudy) -> None:
    orbit = coarse_study.orbits[CaseKey("1R2L", 33.0, 600.0)]
    assert orbit.times_s[-1] == pytest.approx(3.0)
    assert 3.0 < float(abs(orbit.x_mm[orbit.last_revolutions(5)]).max()) < 8.0
    assert orbit.mean_piston_speed_m_s["R"] > 0.05


def test_cli_writes_the_report_and_prints_the_headline(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "report"
    assert main(["paper", "--out", str(out), "--duration", "2", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert f"report: {out / 'report.md'}" in printed
    assert "paper's linear model 8.1 %, nonlinear 9.2 %" in printed
    assert (out / "report.md").is_file()


@pytest.mark.parametrize("duration", ["0", "-1", "nan", "inf", "ten"])
def test_cli_rejects_a_bad_duration_with_exit_code_2(
    duration: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as stopped:
        main(["paper", "--out", str(tmp_path), "--duration", duration, "--no-progress"])
    assert stopped.value.code == 2
    assert "--duration" in capsys.readouterr().err


def test_cli_rejects_an_output_path_that_is_a_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    a_file = tmp_path / "taken"
    a_file.write_text("not a folder")
    assert main(["paper", "--out", str(a_file), "--no-progress"]) == 2
    assert main(["paper", "--out", str(a_file / "below"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("hwm paper: error: --out") == 2
    assert "Traceback" not in err
