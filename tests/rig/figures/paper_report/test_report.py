"""report.md and its figures, from studies whose figures are chosen."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from matplotlib.axes import Axes
from matplotlib.colors import to_hex
from matplotlib.figure import Figure

from rig.figures.paper_report import write_paper_report
from rig.figures.paper_report.markdown import report_figures, report_file_names, report_markdown
from rig.figures.paper_report.study import CaseKey, PaperStudy, StudySpec
from rig.figures.style import UNSTABLE_COLOUR, hue
from rig.output_files import OutputFileError
from sim import SteadyState
from tests.rig.figures.paper_report.support import figures, measured_amplitudes, orbit, study_of

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
SPEC = StudySpec(
    duration_s=3.0,
    theta_d_deg=(10.0, 33.0),
    configurations=("1R1L", "1R2L"),
    orbit_theta_d_deg=(10.0, 33.0),
)
ALL_FIGURES = {
    "table2",
    "energy_theta",
    "energy_configuration",
    "orbits_theta_600",
    "orbits_theta_800",
    "x_time_theta_600",
    "x_time_theta_800",
    "orbits_config_600",
    "orbits_config_800",
}


@pytest.fixture(scope="module")
def study() -> PaperStudy:
    """Measured amplitudes, 738 J (600 rpm) and 1000 J (800 rpm), θD = 10° unstable; orbits of
    4 mm, but 6 mm for 1R1L at 800 rpm."""

    def steady_for(key: CaseKey) -> SteadyState:
        amplitudes = measured_amplitudes(key)
        return figures(
            energy_j=738.0 if key.rpm == 600 else 1000.0,
            stable=key.theta_d_deg != 10.0,
            amplitude_x_mm=amplitudes.amplitude_x_m * 1e3,
            amplitude_y_mm=amplitudes.amplitude_y_m * 1e3,
        )

    orbits = {
        key: orbit(key, radius_mm=6.0 if key == CaseKey("1R1L", 33.0, 800.0) else 4.0)
        for key in SPEC.orbit_keys()
    }
    return study_of(SPEC, steady_for, orbits)


def test_the_report_tables_give_each_run_its_figures_with_units(study: PaperStudy) -> None:
    text = report_markdown(study, {name: f"{name}.png" for name in ALL_FIGURES})
    assert (
        "| θD (°) | 600 rpm dissipated energy (J) | 600 rpm x / y (mm) | 600 rpm repeatability |"
        in text
    )
    assert "| 33 | 738.0 | 4.61 / 5.89 | 0.0001 | yes | 1000.0 | 4.48 / 5.36 | 0.0001 | yes |" in (
        text
    )
    assert "| 10 | 738.0 | 4.61 / 5.89 | 0.0300 | **no** |" in text
    assert "| 1R1L | 2 | 738.0 | 4.61 / 5.89 | yes | 1000.0 |" in text
    # Table 2: our amplitudes are the measured ones, so every error of ours is 0.
    assert "| ours | 4.61 | 5.89 | 4.48 | 5.36 | **0.0** | 0.00 |" in text
    assert "| ours: error (%) | 0.0 | 0.0 | 0.0 | 0.0 |  |  |" in text
    assert "| paper linear | 4.57 | 4.85 | 4.58 | 4.73 | **8.1** | 0.45 |" in text
    assert "**Caution:** 3 s runs are shorter than the 5 s" in text


def test_the_report_links_every_figure_it_writes(study: PaperStudy, tmp_path: Path) -> None:
    report = write_paper_report(study, tmp_path / "new" / "out")
    text = report.read_text(encoding="utf-8")
    pngs = {p.stem for p in report.parent.glob("*.png")}
    assert pngs == ALL_FIGURES
    assert {p.name for p in report.parent.iterdir()} == set(report_file_names(SPEC))
    for name in pngs:
        assert f"]({name}.png)" in text
        data = (report.parent / f"{name}.png").read_bytes()
        assert data.startswith(PNG_SIGNATURE) and len(data) > 10_000


def _visible_axes(study: PaperStudy, name: str) -> list[Axes]:
    return [ax for ax in report_figures(study)[name].axes if ax.get_visible()]


def test_every_orbit_panel_of_the_report_has_one_scale(study: PaperStudy) -> None:
    drawn = report_figures(study)
    orbit_axes = [
        ax
        for name, figure in drawn.items()
        if name.startswith("orbits_")
        for ax in figure.axes
        if ax.get_visible()
    ]
    assert len(orbit_axes) == 8  # 2 θD + 2 configurations, at 2 speeds
    # The largest orbit is 6 mm: the frame is ceil(1.1 × 6) = 7 mm either side, in every panel.
    for ax in orbit_axes:
        assert ax.get_xlim() == pytest.approx((-7.0, 7.0))
        assert ax.get_ylim() == pytest.approx((-7.0, 7.0))


def test_x_of_t_is_one_panel_per_inclination_on_a_shared_mm_axis(study: PaperStudy) -> None:
    axes = _visible_axes(study, "x_time_theta_600")
    assert len(axes) == len(SPEC.orbit_theta_d_deg)
    assert [ax.get_ylabel() for ax in axes] == ["θD = 10°\nx (mm)", "θD = 33°\nx (mm)"]
    # 4 mm orbits: the shared axis spans them with 5 % to spare, and no trace is offset.
    for ax in axes:
        assert ax.get_ylim() == pytest.approx((-4.2, 4.2))
        (line,) = ax.get_lines()
        assert abs(float(line.get_ydata().mean())) < 0.1  # type: ignore[union-attr]


def test_our_energy_and_the_papers_values_are_on_separate_panels_with_their_units(
    study: PaperStudy,
) -> None:
    ours, papers, stability = _visible_axes(study, "energy_theta")
    assert ours.get_ylabel() == "dissipated energy (J)"
    assert papers.get_ylabel() == "paper's value (N·m·s)"
    assert "not an energy" in papers.get_title()
    assert stability.get_yscale() == "log"
    # Our points are ours only (738 J at 600 rpm); the paper's three quoted values per speed.
    ours_600, papers_600 = ours.get_lines()[0], papers.get_lines()[0]
    assert list(ours_600.get_ydata()) == [738.0, 738.0]  # type: ignore[arg-type]
    assert list(papers_600.get_ydata()) == [8.16, 7.38, 8.18]  # type: ignore[arg-type]


def test_the_figures_are_drawn_in_the_rigs_shared_style(study: PaperStudy) -> None:
    unstable_key = CaseKey("1R2L", 10.0, 600.0)
    orbits = dict(study.orbits)
    orbits[unstable_key] = dataclasses.replace(orbits[unstable_key], steady=figures(stable=False))
    x_time = _visible_axes(dataclasses.replace(study, orbits=orbits), "x_time_theta_600")
    for ax in x_time:
        (line,) = ax.get_lines()
        assert line.get_color() == hue("displacement_x") and line.get_linestyle() == "-"
    verdicts = [t for ax in x_time for t in ax.texts]
    assert [t.get_text() for t in verdicts] == ["UNSTABLE", "stable"]
    assert [t.get_color() for t in verdicts] == [UNSTABLE_COLOUR, "black"]
    ours, _, stability = _visible_axes(study, "energy_theta")
    slow, fast = (line.get_color() for line in ours.get_lines()[:2])
    assert slow != fast
    assert {slow, fast} <= {hue("energy", shade) for shade in range(5)}
    curves = [line for line in stability.get_lines() if str(line.get_label()).endswith("rpm")]
    assert len({line.get_color() for line in curves}) == 2
    assert {line.get_color() for line in curves} <= {
        hue("displacement_x", shade) for shade in range(5)
    }
    marks = [line for line in stability.get_lines() if line.get_label() == "unstable"]
    assert marks and all(line.get_color() == UNSTABLE_COLOUR for line in marks)
    (table,) = _visible_axes(study, "table2")
    measured, *models = table.containers
    assert all(to_hex(bar.get_facecolor()) == hue("displacement_x").lower() for bar in measured)
    assert all(not bar.get_hatch() for bar in measured)
    assert all(bar.get_hatch() for container in models for bar in container)


def _recording_bytes() -> bytes:
    return b"\x89HDF\r\n\x1a\n" + bytes(100)


def test_a_recording_where_a_figure_would_go_is_never_overwritten(
    study: PaperStudy, tmp_path: Path
) -> None:
    out = tmp_path / "report"
    out.mkdir()
    (out / "table2.png").write_bytes(_recording_bytes())
    with pytest.raises(OutputFileError, match="a recording is never overwritten"):
        write_paper_report(study, out)
    assert (out / "table2.png").read_bytes() == _recording_bytes()
    assert sorted(p.name for p in out.iterdir()) == ["table2.png"]  # nothing else written


def test_an_interrupted_report_leaves_the_last_one_whole(
    study: PaperStudy, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    report = write_paper_report(study, tmp_path)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    drawn = 0

    def failing_savefig(self: Figure, *args: object, **kwargs: object) -> None:
        nonlocal drawn
        drawn += 1
        if drawn == 3:
            raise OSError(28, "No space left on device")
        original(self, *args, **kwargs)

    original = Figure.savefig
    monkeypatch.setattr(Figure, "savefig", failing_savefig)
    with pytest.raises(OSError, match="No space left"):
        write_paper_report(study, tmp_path)
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    # The two figures drawn before the failure are new (and whole); the rest, report.md among
    # them, are the last report's; no temporary file is left behind.
    assert set(after) == set(before)
    assert after[report.name] == before[report.name]
    assert sum(after[name] == before[name] for name in before) >= len(before) - 2
