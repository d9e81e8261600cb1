"""The report as Markdown, and ``write_paper_report``, which draws the figures beside it."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from matplotlib.figure import Figure

from rig.figures.paper_report import figures as draw
from rig.figures.paper_report.findings import Finding, discuss
from rig.figures.paper_report.study import (
    SETTLED_DURATION_S,
    CaseKey,
    PaperStudy,
    StudySpec,
    n_dampers,
)
from rig.output_files import check_output, open_output
from sim.metrics import ORBIT_PHASES, STABLE_DRIFT_FRACTION, STABLE_REPEATABILITY


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def _stable_text(stable: bool) -> str:
    return "yes" if stable else "**no**"


def _table2_section(study: PaperStudy, figures: dict[str, str]) -> list[str]:
    cells = study.table2
    header = ["", *[f"{c.rpm:g} rpm {c.axis} (mm)" for c in cells], "MAE (%)", "MAE (mm)"]
    rows = [["measured", *[f"{c.measured_mm:.2f}" for c in cells], "", ""]]
    for name in study.model_names:
        rows.append(
            [
                name,
                *[f"{c.model_mm[name]:.2f}" for c in cells],
                f"**{study.mae_pct(name):.1f}**",
                f"{study.mae_mm(name):.2f}",
            ]
        )
        rows.append(
            [f"{name}: abs. error (mm)", *[f"{c.abs_error_mm(name):.2f}" for c in cells], "", ""]
        )
        rows.append([f"{name}: error (%)", *[f"{c.pct_error(name):.1f}" for c in cells], "", ""])
    return [
        "## Table 2: steady-state amplitudes, 1R2L at θD = 33°\n",
        markdown_table(header, rows) + "\n",
        "Error (%) is |model − measured| / measured; MAE is its mean over the four cells. The "
        "errors are recomputed from the amplitudes: several of the paper's printed error cells do "
        "not follow from its own amplitudes (e.g. its nonlinear 800 rpm y error is printed as "
        "17.65 %; |5.78 − 5.36| / 5.36 is 7.8 %).\n",
        f"![Table 2]({figures['table2']})\n",
        *_radius_cross_speed_section(study),
    ]


def _radius_cross_speed_section(study: PaperStudy) -> list[str]:
    """The radius fitted on one speed of Table 2 and the other speed predicted with it."""
    if not study.radius_cross_speed:
        return []
    header = [
        "r fitted on",
        "r (m)",
        "error there x, y (%)",
        "predicted",
        "x, y (mm)",
        "measured x, y (mm)",
        "error x, y (%)",
        "MAE (%)",
    ]
    rows = [
        [
            f"{p.fit_rpm:g} rpm",
            f"{p.radius_m:.4f}",
            f"{p.fit_errors_pct['x']:+.1f}, {p.fit_errors_pct['y']:+.1f}",
            f"{p.predict_rpm:g} rpm",
            f"{p.predicted_mm['x']:.2f}, {p.predicted_mm['y']:.2f}",
            f"{p.measured_mm['x']:.2f}, {p.measured_mm['y']:.2f}",
            f"{p.predicted_errors_pct['x']:+.1f}, {p.predicted_errors_pct['y']:+.1f}",
            f"**{p.mean_abs_error_pct:.1f}**",
        ]
        for p in study.radius_cross_speed
    ]
    return [
        "### The unbalance radius fitted on one speed, the other speed predicted\n",
        "The paper does not give r. Fitted (least squares on the x and y amplitudes) at one of "
        "Table 2's speeds, the model predicts the other speed's amplitudes from nothing measured "
        "at it:\n",
        markdown_table(header, rows) + "\n",
        f"The paper's own models miss Table 2 by {study.mae_pct('paper linear'):.1f} % (linear "
        f"damper) and {study.mae_pct('paper nonlinear'):.1f} % (its nonlinear law) on average, "
        "over all four cells with nothing held out.\n",
    ]


def _findings_section(findings: Sequence[Finding]) -> list[str]:
    lines = ["## Discussion: the paper's claims against our model\n"]
    lines += [f"- **{f.verdict.upper()}**: {f.claim} — {f.evidence}" for f in findings]
    return [*lines, ""]


def _theta_section(study: PaperStudy, figures: dict[str, str]) -> list[str]:
    spec = study.spec
    header = ["θD (°)"]
    for rpm in spec.speeds_rpm:
        header += [
            f"{rpm:g} rpm dissipated energy (J)",
            f"{rpm:g} rpm x / y (mm)",
            f"{rpm:g} rpm repeatability",
            f"{rpm:g} rpm stable",
        ]
    sweeps = {rpm: study.theta_sweep(rpm) for rpm in spec.speeds_rpm}
    rows = []
    for index, angle in enumerate(spec.theta_d_deg):
        row = [f"{angle:g}"]
        for rpm in spec.speeds_rpm:
            s = sweeps[rpm][index][1]
            row += [
                f"{s.dissipated_energy_j:.1f}",
                f"{s.amplitude_x_m * 1e3:.2f} / {s.amplitude_y_m * 1e3:.2f}",
                f"{s.orbit_repeatability:.4f}",
                _stable_text(s.orbit_stable),
            ]
        rows.append(row)
    lines = [
        "## Dissipated energy and stability vs damper inclination (Fig. 8)\n",
        f"![dissipated energy vs θD]({figures['energy_theta']})\n",
        "Our dissipated energy and the paper's Fig. 8 values are drawn in separate panels because "
        "they are different quantities: ours is Σ∫F(v)·v dt, force × piston velocity, in J; the "
        "paper's is ∫(F_LD·x_LD + F_RD·x_RD) dt, force × displacement, in N·m·s, which is not an "
        "energy. Their sizes cannot be compared.\n",
        markdown_table(header, rows) + "\n",
        "## Orbits vs damper inclination (Figs. 9–10)\n",
    ]
    for rpm in spec.speeds_rpm:
        if f"orbits_theta_{rpm:g}" in figures:
            lines.append(f"![orbits vs θD, {rpm:g} rpm]({figures[f'orbits_theta_{rpm:g}']})\n")
            lines.append(f"![x(t) vs θD, {rpm:g} rpm]({figures[f'x_time_theta_{rpm:g}']})\n")
    return lines


def _configuration_section(study: PaperStudy, figures: dict[str, str]) -> list[str]:
    spec = study.spec
    header = ["configuration", "dampers"]
    for rpm in spec.speeds_rpm:
        header += [
            f"{rpm:g} rpm dissipated energy (J)",
            f"{rpm:g} rpm x / y (mm)",
            f"{rpm:g} rpm stable",
        ]
    sweeps = {rpm: study.configuration_sweep(rpm) for rpm in spec.speeds_rpm}
    rows = []
    for index, config in enumerate(spec.configurations):
        row = [config, str(n_dampers(config))]
        for rpm in spec.speeds_rpm:
            s = sweeps[rpm][index][1]
            row += [
                f"{s.dissipated_energy_j:.1f}",
                f"{s.amplitude_x_m * 1e3:.2f} / {s.amplitude_y_m * 1e3:.2f}",
                _stable_text(s.orbit_stable),
            ]
        rows.append(row)
    lines = [
        "## Dissipated energy vs damper configuration (Fig. 11)\n",
        f"![dissipated energy vs configuration]({figures['energy_configuration']})\n",
        markdown_table(header, rows) + "\n",
        "## Orbits vs damper configuration (Figs. 12–13)\n",
    ]
    for rpm in spec.speeds_rpm:
        lines.append(
            f"![orbits vs configuration, {rpm:g} rpm]({figures[f'orbits_config_{rpm:g}']})\n"
        )
    return lines


def _definitions_section() -> list[str]:
    return [
        "## How the numbers are defined\n",
        "- Amplitude: half the peak-to-peak displacement over the window (Table 2's definition).\n"
        f"- Orbit repeatability: each revolution's orbit is sampled at {ORBIT_PHASES} drum phases; "
        "the RMS distance between successive revolutions, averaged over the window, divided by "
        "the larger axis amplitude (sim/metrics.py). Drift: slope of the per-revolution mean "
        "position.\n"
        f"- Stable: repeatability ≤ {STABLE_REPEATABILITY:.0%} and drift over the window ≤ "
        f"{STABLE_DRIFT_FRACTION:.0%} of the amplitude.\n"
        "- Dissipated energy (E_d) = Σ_j ∫ F(v_j)·v_j dt over the whole run from rest, in J "
        "(a live run reports it per revolution instead, as energy per revolution). The paper's "
        "∫(F_LD·x_LD + F_RD·x_RD) dt has units N·m·s and is not an energy.\n",
    ]


def report_markdown(study: PaperStudy, figures: dict[str, str]) -> str:
    """report.md's text; ``figures`` maps each figure's name to its file name."""
    spec = study.spec
    base = spec.base
    out = [
        "# Reproducing “The Effect of Damper Configurations on the Vibration of Horizontal "
        "Washing Machines” with the hwm-rig model\n",
        f"Model: 2-DOF tub, odd-extended friction-damper law F(v) = sign(v)(C2 + C1|v| + C0 v²), "
        f"default parameters (M = {base.tub_mass_kg:g} kg, m = {base.unbalance_mass_kg:g} kg at "
        f"r = {base.unbalance_radius_m:g} m, not fitted; k = {base.spring_stiffness_n_m:g} N/m, "
        f"θs = {base.spring_angle_deg:g}°). Each run starts from rest at constant speed and lasts "
        f"{spec.duration_s:g} s; amplitudes, stability and power are taken over the last "
        f"{study.window_s:g} s, the dissipated energy is the total over the whole run. "
        f"{len(study.steady)} steady-state runs and {len(study.orbits)} orbit runs took "
        f"{study.elapsed_s:.2f} s.\n",
    ]
    if spec.duration_s < SETTLED_DURATION_S:
        out.append(
            f"**Caution:** {spec.duration_s:g} s runs are shorter than the "
            f"{SETTLED_DURATION_S:g} s the start-up transient needs to die out; the amplitudes "
            "and stability verdicts below describe the transient, not the steady spin.\n"
        )
    if study.table2:
        out += _table2_section(study, figures)
    out += _findings_section(discuss(study))
    out += _theta_section(study, figures)
    out += _configuration_section(study, figures)
    out += _definitions_section()
    return "\n".join(out)


REPORT_FILE = "report.md"


def report_file_names(spec: StudySpec) -> list[str]:
    """Every file a report of ``spec`` may write into its folder (Table 2's figure only when the
    study has Table 2's speeds)."""
    names = ["table2", "energy_theta", "energy_configuration"]
    for rpm in spec.speeds_rpm:
        names += [f"orbits_theta_{rpm:g}", f"x_time_theta_{rpm:g}", f"orbits_config_{rpm:g}"]
    return [REPORT_FILE, *(f"{name}.png" for name in names)]


def report_figures(study: PaperStudy) -> dict[str, Figure]:
    """Every figure of the report by name (its file is ``NAME.png``)."""
    spec = study.spec
    config, angle = spec.base.configuration, spec.base.theta_d_deg
    found: dict[str, Figure] = {}
    if study.table2:
        found["table2"] = draw.table2_figure(study)
    found["energy_theta"] = draw.energy_vs_theta_figure(study)
    found["energy_configuration"] = draw.energy_vs_configuration_figure(study)
    # One frame for every orbit figure, so orbits compare across speeds and across figures.
    limit = draw.orbit_limit_mm(list(study.orbits.values())) if study.orbits else 1.0
    for rpm in spec.speeds_rpm:
        by_theta = [
            (f"θD = {a:g}°", study.orbits[CaseKey(config, a, rpm)]) for a in spec.orbit_theta_d_deg
        ]
        if by_theta:
            found[f"orbits_theta_{rpm:g}"] = draw.orbits_figure(
                by_theta, f"Figs. 9–10: tub orbits, {config}, {rpm:g} rpm, vs θD", limit
            )
            found[f"x_time_theta_{rpm:g}"] = draw.x_time_figure(
                by_theta, f"horizontal displacement x(t) from rest, {config}, {rpm:g} rpm, vs θD"
            )
        by_config = [(c, study.orbits[CaseKey(c, angle, rpm)]) for c in spec.configurations]
        found[f"orbits_config_{rpm:g}"] = draw.orbits_figure(
            by_config,
            f"Figs. 12–13: tub orbits, θD = {angle:g}°, {rpm:g} rpm, vs configuration",
            limit,
        )
    return found


def write_paper_report(study: PaperStudy, out_dir: Path) -> Path:
    """Render every figure and ``report.md`` into ``out_dir`` (created); returns report.md.

    Every file goes through the shared output opener (``rig.output_files``): each is written
    whole under a temporary name and renamed, so an interrupted report leaves the files of the
    last one as they were; a report of an earlier run is replaced, a recording never (raises
    ``OutputFileError`` before anything of this report is written over). The report is written
    last: one that names its figures is never beside figures of another run."""
    out_dir.mkdir(parents=True, exist_ok=True)
    figures = report_figures(study)
    files = {name: f"{name}.png" for name in figures}
    report = out_dir / REPORT_FILE
    for target in (report, *(out_dir / f for f in files.values())):
        check_output(target, force=True, force_option=None)
    for name, figure in figures.items():
        draw.save_figure(figure, out_dir / files[name])
    with open_output(report, force=True, force_option=None) as handle:
        handle.write(report_markdown(study, files))
    return report


__all__ = [
    "REPORT_FILE",
    "markdown_table",
    "report_figures",
    "report_file_names",
    "report_markdown",
    "write_paper_report",
]
