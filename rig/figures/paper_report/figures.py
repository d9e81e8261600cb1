"""The report's figures, drawn with matplotlib's Agg canvas (no pyplot: no global figure state, no
GUI backend). Each function takes the study and returns a ``Figure``; nothing here computes a
finding.

They look like every other picture of the rig (``rig.figures.style``): one hue per kind of quantity
(displacement, energy). Table 2 sets the measurement beside the models: the measured bars are
filled, the models' hatched (the bars' dashes) in lighter shades of the same hue. Everything else
is the model alone, drawn solid in its hue (``model_alone``); the two speeds of the study are two
shades of the kind's hue, and a verdict of instability is in the alarm red. Written through
``rig.figures.files`` like `hwm plot`'s.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine

from rig.figures.files import write_png
from rig.figures.paper_report.published import PAPER_FIG8_VALUES_N_M_S
from rig.figures.paper_report.study import OrbitTrace, PaperStudy, n_dampers
from rig.figures.style import UNSTABLE_COLOUR, hue, model_alone
from rig.kinds import Kind
from sim.metrics import STABLE_REPEATABILITY

LAST_REVOLUTIONS = 5
ORBIT_COLUMNS = 3
# The first second from rest swings up to ~4× the steady orbit; framing the axes on it would
# shrink the steady orbit, which is what the figure is for, to a dot. x(t) shows the start-up.
ORBIT_FRAME_FROM_S = 1.0
# A repeatability of exactly 0 cannot be drawn on a log axis; it is drawn at this floor.
REPEATABILITY_FLOOR = 1e-6
DPI = 110
# Table 2's bars: the measurement filled, each model hatched (the bars' dashes) in a lighter
# shade of the same hue, a hatch of its own.
TABLE2_KIND: Kind = "displacement_x"
_MODEL_HATCHES = ("//", "\\\\", "xx")


# The study's speeds (600, then 800 rpm): a lighter and a darker shade of the kind's hue, the
# slower lighter, and a marker each, so the two read apart in grey too.
_SPEED_SHADES = (2, 1, 4, 3)
SPEED_MARKERS = ("o", "s", "^", "D")


def speed_colour(kind: Kind, index: int) -> str:
    """The ``index``-th speed of the study in the hue of ``kind``."""
    return hue(kind, _SPEED_SHADES[index % len(_SPEED_SHADES)])


def speed_marker(index: int) -> str:
    return SPEED_MARKERS[index % len(SPEED_MARKERS)]


def save_figure(figure: Figure, path: Path) -> None:
    """``figure`` as a PNG at ``path`` through the shared writer (never onto a recording; a
    figure there from an earlier report is replaced)."""
    write_png(figure, path, dpi=DPI)


def table2_figure(study: PaperStudy) -> Figure:
    figure = Figure(figsize=(8.0, 4.2), layout="constrained")
    ax = figure.add_subplot()
    cells = study.table2
    labels = [f"{c.rpm:g} rpm, {c.axis}" for c in cells]
    names = study.model_names
    series = [("measured", [c.measured_mm for c in cells])] + [
        (name, [c.model_mm[name] for c in cells]) for name in names
    ]
    width = 0.8 / len(series)
    positions = np.arange(len(cells), dtype=np.float64)
    edge = hue(TABLE2_KIND)
    for i, (name, values) in enumerate(series):
        legend = name if name == "measured" else f"{name} (MAE {study.mae_pct(name):.1f} %)"
        offset = (i - (len(series) - 1) / 2) * width
        measured = name == "measured"
        bars = ax.bar(
            positions + offset,
            values,
            width,
            label=legend,
            color=edge if measured else hue(TABLE2_KIND, (2, 4)[i % 2]),
            edgecolor=edge,
            hatch=None if measured else _MODEL_HATCHES[(i - 1) % len(_MODEL_HATCHES)],
            linewidth=0.8,
        )
        ax.bar_label(bars, fmt="%.2f", fontsize=7, padding=1)
    ax.set_xticks(positions, labels)
    ax.set_ylabel("steady-state amplitude, half peak-to-peak (mm)")
    ax.set_title("Table 2: 1R2L at θD = 33°, measured vs models")
    ax.set_ylim(0, max(max(v) for _, v in series) * 1.2)
    ax.legend(loc="upper center", ncols=2, fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    return figure


def energy_vs_theta_figure(study: PaperStudy) -> Figure:
    """Fig. 8 as three panels: our energy (J), the paper's quoted values (N·m·s), stability.

    Our J and the paper's N·m·s are different quantities, so they get separate panels with their
    own units instead of two y axes on one panel, which would invite reading one against the other.
    """
    spec = study.spec
    figure = Figure(figsize=(8.0, 9.6), layout="constrained")
    ax_energy, ax_paper, ax_repeat = figure.subplots(
        3, 1, sharex=True, gridspec_kw={"height_ratios": (1.0, 0.8, 1.1)}
    )
    assert isinstance(ax_energy, Axes) and isinstance(ax_paper, Axes)
    assert isinstance(ax_repeat, Axes)
    for i, rpm in enumerate(spec.speeds_rpm):
        colour = speed_colour("energy", i)
        model = model_alone("energy", _SPEED_SHADES[i % len(_SPEED_SHADES)]).matplotlib
        marker = speed_marker(i)
        sweep = study.theta_sweep(rpm)
        angles = np.array([a for a, _ in sweep])
        energy = np.array([s.dissipated_energy_j for _, s in sweep])
        repeat = np.maximum(
            np.nan_to_num(np.array([s.orbit_repeatability for _, s in sweep]), nan=1.0),
            REPEATABILITY_FLOOR,
        )
        unstable = np.array([not s.orbit_stable for _, s in sweep])
        ax_energy.plot(angles, energy, marker=marker, ms=3.5, **model, label=f"{rpm:g} rpm")
        ax_repeat.semilogy(
            angles,
            repeat,
            marker=marker,
            ms=3.5,
            **model_alone("displacement_x", _SPEED_SHADES[i % len(_SPEED_SHADES)]).matplotlib,
            label=f"{rpm:g} rpm",
        )
        if unstable.any():
            ax_repeat.plot(
                angles[unstable],
                repeat[unstable],
                "x",
                ms=9,
                mew=2,
                color=UNSTABLE_COLOUR,
                label="unstable" if i == 0 else None,
            )
        quoted = PAPER_FIG8_VALUES_N_M_S.get(rpm)
        if quoted:
            ax_paper.plot(
                list(quoted),
                list(quoted.values()),
                marker=marker,
                ls=":",  # the paper's printed values: points, not a curve of ours
                mfc="none",
                color=colour,
                label=f"{rpm:g} rpm",
            )
    ax_energy.set_ylabel("dissipated energy (J)")
    ax_energy.set_title(
        f"Fig. 8, ours: energy the dampers dissipate over the {spec.duration_s:g} s run from rest, "
        f"Σ∫F(v)·v dt, {spec.base.configuration}",
        fontsize=10,
    )
    ax_energy.set_ylim(bottom=0)
    ax_energy.legend(loc="lower right", fontsize=8)
    ax_paper.set_ylabel("paper's value (N·m·s)")
    ax_paper.set_title(
        "Fig. 8, the paper's quoted values: ∫(F_LD·x_LD + F_RD·x_RD) dt, force × displacement, "
        "so N·m·s:\nnot an energy, and not comparable with the panel above",
        fontsize=10,
    )
    quoted_max = max((max(v.values()) for v in PAPER_FIG8_VALUES_N_M_S.values()), default=1.0)
    ax_paper.set_ylim(0, quoted_max * 1.15)
    ax_paper.legend(loc="lower right", fontsize=8)
    ax_repeat.axhline(STABLE_REPEATABILITY, color=UNSTABLE_COLOUR, lw=1, ls=":")
    ax_repeat.text(
        max(spec.theta_d_deg),
        STABLE_REPEATABILITY * 1.15,
        f"stability limit {STABLE_REPEATABILITY:.0%}",
        color=UNSTABLE_COLOUR,
        fontsize=8,
        ha="right",
    )
    ax_repeat.set_ylabel(
        f"orbit repeatability\n(RMS orbit-to-orbit / amplitude,\nfloor {REPEATABILITY_FLOOR:g})"
    )
    ax_repeat.set_xlabel("damper inclination θD from vertical (°)")
    ax_repeat.set_title(f"orbit stability over the last {study.window_s:g} s", fontsize=10)
    ax_repeat.legend(fontsize=8, loc="center right")
    for ax in (ax_energy, ax_paper):
        ax.grid(alpha=0.3)
    ax_repeat.grid(alpha=0.3, which="both")
    return figure


def energy_vs_configuration_figure(study: PaperStudy) -> Figure:
    spec = study.spec
    figure = Figure(figsize=(8.0, 4.4), layout="constrained")
    ax = figure.add_subplot()
    configs = spec.configurations
    positions = np.arange(len(configs), dtype=np.float64)
    speeds = spec.speeds_rpm
    width = 0.8 / len(speeds)
    for i, rpm in enumerate(speeds):
        energy = [s.dissipated_energy_j for _, s in study.configuration_sweep(rpm)]
        bars = ax.bar(
            positions + (i - (len(speeds) - 1) / 2) * width,
            energy,
            width,
            label=f"{rpm:g} rpm",
            color=speed_colour("energy", i),
            edgecolor=hue("energy"),
            hatch="//",  # the model's
            linewidth=0.8,
        )
        ax.bar_label(bars, fmt="%.0f", fontsize=7, padding=1)
    ax.set_xticks(positions, [f"{c}\n({n_dampers(c)} dampers)" for c in configs])
    ax.set_xlabel("damper configuration (dampers on the right R, on the left L)")
    ax.set_ylabel(f"dissipated energy over the {spec.duration_s:g} s run (J)")
    ax.set_title(
        f"Fig. 11: dissipated energy vs damper configuration, θD = {spec.base.theta_d_deg:g}°"
    )
    ax.legend(loc="upper left")
    ax.grid(axis="y", alpha=0.3)
    return figure


def orbit_limit_mm(orbits: Sequence[OrbitTrace]) -> float:
    """Half-width of a square frame that holds every orbit after the first swing from rest."""
    peaks = []
    for o in orbits:
        later = o.times_s >= min(ORBIT_FRAME_FROM_S, 0.5 * float(o.times_s[-1]))
        peaks.append(float(max(np.abs(o.x_mm[later]).max(), np.abs(o.y_mm[later]).max())))
    return float(math.ceil(max(peaks) * 1.1))


def _repeatability_text(value: float) -> str:
    if math.isnan(value):
        return "not measured (under 2 revolutions)"
    return "< 0.001" if value < 1e-3 else f"{value:.3f}"


FADE_STEPS = 24
# The model's orbit: five revolutions on top of each other.
_ORBIT_STYLE = model_alone("displacement_x", width=1.0).matplotlib


def _faded_path(x: np.ndarray, y: np.ndarray) -> LineCollection:
    """The path from rest in ``FADE_STEPS`` pieces, each more opaque than the one before: the
    start-up swings stay visible as a faint context and the settling revolutions read darker."""
    bounds = np.linspace(0, len(x) - 1, FADE_STEPS + 1).astype(int)
    pieces = [np.column_stack([x[a : b + 1], y[a : b + 1]]) for a, b in itertools.pairwise(bounds)]
    colours = [(0.45, 0.45, 0.45, alpha) for alpha in np.linspace(0.06, 0.55, FADE_STEPS)]
    return LineCollection(pieces, colors=colours, linewidths=0.5)


def _orbit_panel(ax: Axes, orbit: OrbitTrace, title: str) -> None:
    last = orbit.last_revolutions(LAST_REVOLUTIONS)
    before = slice(0, (last.start or 0) + 1)
    ax.add_collection(_faded_path(orbit.x_mm[before], orbit.y_mm[before]))
    ax.plot(orbit.x_mm[last], orbit.y_mm[last], **_ORBIT_STYLE)
    s = orbit.steady
    state = "stable" if s.orbit_stable else "UNSTABLE"
    ax.set_title(
        f"{title}: {state}\nrepeatability {_repeatability_text(s.orbit_repeatability)}",
        fontsize=9,
        color="black" if s.orbit_stable else UNSTABLE_COLOUR,
        pad=3,
    )
    ax.set_aspect("equal", adjustable="box")
    ax.grid(alpha=0.3)
    ax.tick_params(labelsize=8)


def orbits_figure(
    orbits: Sequence[tuple[str, OrbitTrace]], suptitle: str, limit_mm: float
) -> Figure:
    """Small multiples of orbits, every panel on the same ±``limit_mm`` square frame."""
    rows = max(1, math.ceil(len(orbits) / ORBIT_COLUMNS))
    # Square panels ~2.9 in wide; the height leaves room for two title lines per row only.
    figure = Figure(
        figsize=(9.6, 3.3 * rows + 1.0), layout=ConstrainedLayoutEngine(h_pad=0.03, hspace=0.0)
    )
    axes = figure.subplots(rows, ORBIT_COLUMNS, squeeze=False, sharex=True, sharey=True)
    for index, ax in enumerate(axes.flat):
        if index >= len(orbits):
            ax.set_visible(False)
            continue
        title, orbit = orbits[index]
        _orbit_panel(ax, orbit, title)
        ax.set_xlim(-limit_mm, limit_mm)
        ax.set_ylim(-limit_mm, limit_mm)
        if index % ORBIT_COLUMNS == 0:
            ax.set_ylabel("y, vertical (mm)")
        if index // ORBIT_COLUMNS == rows - 1 or index + ORBIT_COLUMNS >= len(orbits):
            ax.set_xlabel("x, horizontal (mm)")
            ax.xaxis.set_tick_params(labelbottom=True)
    duration = max(float(o.times_s[-1]) for _, o in orbits)
    figure.legend(
        handles=[
            LineCollection([], colors=[(0.45, 0.45, 0.45, 0.4)], linewidths=1.5),
            *axes.flat[0].get_lines()[:1],
        ],
        labels=[
            f"path from rest, 0–{duration:g} s (fainter = earlier; the first swings may leave "
            "the frame)",
            f"last {LAST_REVOLUTIONS} revolutions",
        ],
        loc="outside lower center",
        ncols=2,
        fontsize=8,
    )
    figure.suptitle(f"{suptitle}\n(one scale for every orbit of the report)", fontsize=11)
    return figure


# x of the model, thin: about 100 revolutions across the panel.
_X_TIME_STYLE = model_alone("displacement_x", width=0.5).matplotlib


def x_time_figure(orbits: Sequence[tuple[str, OrbitTrace]], suptitle: str) -> Figure:
    """x(t) over the whole run, one panel per case on a shared mm axis: the paper's 'ramp-up of
    x' is read off this, not off the orbit."""
    rows = len(orbits)
    figure = Figure(
        figsize=(9.6, 1.25 * rows + 1.0), layout=ConstrainedLayoutEngine(h_pad=0.01, hspace=0.0)
    )
    axes = figure.subplots(rows, 1, squeeze=False, sharex=True, sharey=True)[:, 0]
    limit = max(float(np.abs(o.x_mm).max()) for _, o in orbits) * 1.05
    for ax, (title, orbit) in zip(axes, orbits, strict=True):
        window_start = float(orbit.times_s[-1]) - orbit.steady.window_s
        ax.axvspan(window_start, float(orbit.times_s[-1]), color="0.92", lw=0)
        ax.plot(orbit.times_s, orbit.x_mm, **_X_TIME_STYLE)
        stable = orbit.steady.orbit_stable
        ax.set_ylabel(f"{title}\nx (mm)", fontsize=8)
        ax.text(
            1.006,
            0.5,
            "stable" if stable else "UNSTABLE",
            transform=ax.transAxes,
            rotation=90,
            fontsize=8,
            va="center",
            color="black" if stable else UNSTABLE_COLOUR,
        )
        ax.set_ylim(-limit, limit)
        ax.tick_params(labelsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel(
        "time from rest (s); shaded: the steady-state window the figures are taken over"
    )
    figure.suptitle(suptitle)
    return figure


__all__ = [
    "LAST_REVOLUTIONS",
    "energy_vs_configuration_figure",
    "energy_vs_theta_figure",
    "orbit_limit_mm",
    "orbits_figure",
    "save_figure",
    "table2_figure",
    "x_time_figure",
]
