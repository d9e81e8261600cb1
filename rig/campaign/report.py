"""``DIR/report.md``: the campaign's Table 2 and its energy figures, from the catalog.

Only counted runs go in (complete, not set aside: a cut run is never counted). The table is the
paper's Table 2 over every configuration and speed the campaign held: each hold's amplitudes in
x and y measured, model and the model's error, with the run's recording linked. The figures set
the measurement beside the model (solid and dashed in one hue, ``rig.figures.style``): the energy
the dampers dissipate in one revolution against the configuration, and against θD, one shade per
speed (the paper's Figures 8 and 9, now from the rig), and the amplitudes against the
configuration. A measured energy counts only the dampers that carry a cell (docs/campaigns.md).
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from rig.campaign.catalog import Catalog
from rig.campaign.folder import FIGURES_DIR, REPORT_NAME
from rig.figures.files import write_png
from rig.figures.style import style
from rig.kinds import Kind
from sim import parse_configuration

DPI = 100
# The measured energy is the cells' dampers' only (and the model's, in the comparison, the same).
ENERGY_LABEL = "energy per revolution, dampers with a cell (J)"
_SPEED_ROUND_RPM = 10.0  # holds grouped by speed to the nearest 10 rpm


def _speed(hold: dict[str, Any]) -> float:
    return round(float(hold["speed_rpm"]) / _SPEED_ROUND_RPM) * _SPEED_ROUND_RPM


def _order(configuration: str) -> tuple[int, int, int]:
    try:
        n_right, n_left = parse_configuration(configuration)
    except ValueError:
        return (99, 99, 99)
    return (n_right + n_left, n_right, n_left)


def _cell(value: float | None, digits: int = 2) -> str:
    return "—" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def _error(model: float | None, measured: float | None) -> str:
    if model is None or measured is None or measured == 0:
        return "—"
    return f"{(model - measured) / measured * 100.0:+.1f} %"


def _link(file: str) -> str:
    return f"[{file}](<{file}>)"


def _table(runs: Sequence[dict[str, Any]]) -> list[str]:
    lines = [
        "| configuration | θD (°) | speed (rpm) | x measured (mm) | x model (mm) | x error | "
        "y measured (mm) | y model (mm) | y error | run |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    rows = []
    for run in runs:
        for hold in run["holds"]:
            rows.append(
                (_order(run["dampers"]), run["theta_d_deg"] or 0.0, _speed(hold), run, hold)
            )
    for _, theta, speed, run, h in sorted(rows, key=lambda r: r[:3]):
        lines.append(
            f"| {run['dampers']} | {theta:g} | {speed:g} | "
            f"{_cell(h['amplitude_x_measured_mm'])} | {_cell(h['amplitude_x_model_mm'])} | "
            f"{_error(h['amplitude_x_model_mm'], h['amplitude_x_measured_mm'])} | "
            f"{_cell(h['amplitude_y_measured_mm'])} | {_cell(h['amplitude_y_model_mm'])} | "
            f"{_error(h['amplitude_y_model_mm'], h['amplitude_y_measured_mm'])} | "
            f"{_link(run['file'])} |"
        )
    if not rows:
        lines.append("| no steady hold in any counted run | | | | | | | | | |")
    return lines


# (configuration, θD, speed) → means of (measured, model) of a column over the holds there.
Points = dict[tuple[str, float, float], tuple[float, float]]


def _points(runs: Sequence[dict[str, Any]], column: str) -> Points:
    sums: dict[tuple[str, float, float], list[tuple[float, float]]] = defaultdict(list)
    for run in runs:
        for hold in run["holds"]:
            measured, model = (
                hold[f"{column}_measured{_unit(column)}"],
                hold[f"{column}_model{_unit(column)}"],
            )
            if measured is None or model is None:
                continue
            sums[(run["dampers"], float(run["theta_d_deg"] or 0.0), _speed(hold))].append(
                (measured, model)
            )
    return {
        key: (sum(v[0] for v in values) / len(values), sum(v[1] for v in values) / len(values))
        for key, values in sums.items()
    }


def _unit(column: str) -> str:
    return "_j" if column.startswith("energy") else "_mm"


def _pair(
    ax: Any,
    xs: Sequence[float],
    pairs: Sequence[tuple[float, float]],
    kind: Kind,
    shade: int,
    label: str,
) -> None:
    measured = style(kind, "measured", shade).matplotlib
    model = style(kind, "model", shade).matplotlib
    ax.plot(xs, [p[0] for p in pairs], marker="o", label=f"{label} measured", **measured)
    ax.plot(
        xs, [p[1] for p in pairs], marker="s", fillstyle="none", label=f"{label} model", **model
    )


def _modal_theta(points: Points) -> float:
    counts = Counter(theta for (_, theta, _) in points)
    return counts.most_common(1)[0][0]


def energy_by_configuration(
    points: Points, *, kind: Kind = "energy", title: str = "", ylabel: str = ""
) -> Figure:
    figure = Figure(figsize=(7.5, 4.2), dpi=DPI, layout="constrained")
    ax = figure.add_subplot()
    theta = _modal_theta(points)
    configurations = sorted({c for (c, t, _) in points if t == theta}, key=_order)
    speeds = sorted({s for (c, t, s) in points if t == theta})
    for shade, speed in enumerate(speeds):
        xs, pairs = [], []
        for i, configuration in enumerate(configurations):
            value = points.get((configuration, theta, speed))
            if value is not None:
                xs.append(float(i))
                pairs.append(value)
        _pair(ax, xs, pairs, kind, shade, f"{speed:g} rpm")
    ax.set_xticks(range(len(configurations)), configurations)
    ax.set_xlabel(f"damper configuration (θD = {theta:g}°)")
    ax.set_ylabel(ylabel or ENERGY_LABEL)
    ax.set_title(title or "Energy per revolution against the configuration")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return figure


def energy_by_angle(points: Points) -> Figure:
    figure = Figure(figsize=(7.5, 4.2), dpi=DPI, layout="constrained")
    ax = figure.add_subplot()
    every = sorted({(c, s) for (c, _, s) in points}, key=lambda cs: (_order(cs[0]), cs[1]))
    # The configurations measured at several angles: one at a single θD is no curve against θD
    # (it is in the figure against the configuration), unless no configuration has more.
    swept = [cs for cs in every if sum(1 for (c, _, s) in points if (c, s) == cs) > 1]
    series = swept or every
    for shade, (configuration, speed) in enumerate(series):
        angles = sorted(t for (c, t, s) in points if c == configuration and s == speed)
        _pair(
            ax,
            angles,
            [points[(configuration, t, speed)] for t in angles],
            "energy",
            shade,
            f"{configuration} {speed:g} rpm",
        )
    ax.set_xlabel("damper inclination θD (°)")
    ax.set_ylabel(ENERGY_LABEL)
    ax.set_title("Energy per revolution against θD")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return figure


def write_report(folder: Path, catalog: Catalog | None = None) -> Path:
    """Write ``report.md`` and its figures into ``folder`` from its (synced) catalog."""
    catalog = catalog or Catalog(folder)
    catalog.sync()
    everything = catalog.runs()
    runs = [r for r in everything if r["counted"]]
    campaigns = sorted({r["campaign"] for r in runs if r["campaign"]})
    title = ", ".join(campaigns) or folder.name
    lines = [f"# Campaign report: {title}", ""]
    simulated = any(r["simulated"] for r in runs)
    lines.append(
        f"{len(runs)} counted runs ({sum(len(r['holds']) for r in runs)} steady holds)"
        + (
            f"; {len(everything) - len(runs)} recordings kept but not counted (cut, repeated "
            "or incomplete)"
            if len(everything) > len(runs)
            else ""
        )
        + ". Measured beside the model of each run's own configuration."
    )
    if simulated:
        lines += ["", "**SIMULATED**: runs made on the simulated card, not on the rig."]
    lines += ["", "## Table 2: steady amplitudes (half the peak-to-peak)", ""]
    lines += _table(runs)
    figures_dir = folder / FIGURES_DIR
    energy = _points(runs, "energy_per_rev")
    amplitude_x = _points(runs, "amplitude_x")
    drawn: list[tuple[str, str, Figure]] = []
    if energy:
        drawn.append(
            (
                "energy-by-configuration.png",
                "Energy per revolution against the configuration",
                energy_by_configuration(energy),
            )
        )
        drawn.append(
            ("energy-by-angle.png", "Energy per revolution against θD", energy_by_angle(energy))
        )
    if amplitude_x:
        drawn.append(
            (
                "amplitude-x-by-configuration.png",
                "Amplitude in x against the configuration",
                energy_by_configuration(
                    amplitude_x,
                    kind="displacement_x",
                    title="Amplitude in x against the configuration",
                    ylabel="amplitude x (mm)",
                ),
            )
        )
    if drawn:
        figures_dir.mkdir(exist_ok=True)
        lines += ["", "## Figures", ""]
        for name, caption, figure in drawn:
            write_png(figure, figures_dir / name)
            lines += [f"### {caption}", "", f"![{caption}]({FIGURES_DIR}/{name})", ""]
        lines.append(
            "Measured solid (filled circles), model dashed (open squares), one shade per speed; "
            "the measured energy counts the dampers that carry a load cell only."
        )
    lines += [
        "",
        "## Runs",
        "",
        "| # | run | configuration | θD (°) | state | holds | recording |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in everything:
        state = "counted" if r["counted"] else (r["set_aside"] or "incomplete")
        if r["problem"]:
            state += f" ({r['problem']})"
        index = "" if r["run_index"] is None else str(r["run_index"] + 1)
        theta = "—" if r["theta_d_deg"] is None else f"{r['theta_d_deg']:g}"
        lines.append(
            f"| {index} | {r['run_name']} | {r['dampers'] or '—'} | {theta} | {state} | "
            f"{len(r['holds'])} | {_link(r['file'])} |"
        )
    path = folder / REPORT_NAME
    part = path.with_name(path.name + ".part")
    part.write_text("\n".join(lines) + "\n", encoding="utf-8")
    part.replace(path)
    return path
