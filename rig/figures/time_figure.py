"""The time figure of a run: x and y measured and model, the speed and the drive's input over the
window, as lines or, over a long window, min/max bands."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy.typing as npt

from rig.figures.run_parts import (
    SPEED_MIN_SPAN_RPM,
    Series,
    axes_grid,
    envelope_note,
    legend_pair,
    new_figure,
    title,
)
from rig.figures.style import style
from rig.replay.capture import ReplayedRun

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FloatArray = npt.NDArray[Any]


def time_figure(run: ReplayedRun) -> Figure:
    """x and y against time, measured over model, and the speed below."""
    series = Series(run)
    fig = new_figure(11, 7.5)
    axes = axes_grid(fig, 3, 1, right=1.6, sharex=True, height_ratios=[1, 1, 0.7])
    span = run.window_s
    for ax, axis in zip(axes[:2], ("x", "y"), strict=True):
        channel = run.config.lvdt(axis)
        kind = f"displacement_{axis}"
        if channel is None or not run.has(channel.name, "measured"):
            ax.text(0.5, 0.5, f"no LVDT on {axis}", transform=ax.transAxes, ha="center")
            continue
        series.draw(ax, run.row(channel.name, "measured"), kind, "measured")
        if run.has(channel.name, "model"):
            series.draw(ax, run.row(channel.name, "model"), kind, "model")
        ax.set_ylabel(f"{axis} ({channel.units})")
        legend_pair(ax, kind, axis)
        ax.grid(alpha=0.3)
    ax = axes[2]
    series.draw(ax, run.row("speed_rpm", "speed"), "speed", "measured")
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], **style("speed").matplotlib)]
    labels = ["speed in use"]
    if run.setpoint_recorded:
        series.draw(ax, run.row("setpoint_rpm", "setpoint"), "setpoint", "model")
        handles.append(Line2D([], [], **style("setpoint", "model").matplotlib))
        labels.append("drive's input\n(setpoint)")
    else:  # a TDMS file, an older recording: a line at 0 would read as a drive told to stop
        handles.append(Line2D([], [], linestyle="none"))
        labels.append("no drive input\nin the file")
    ax.legend(
        handles,
        labels,
        loc="upper left",
        bbox_to_anchor=(1.0, 1.0),
        fontsize=8,
    )
    ax.set_ylabel("speed (rpm)")
    # A steady speed's noise is a hundredth of an rpm: at least SPEED_MIN_SPAN_RPM shown, and
    # the values themselves on the axis (not an offset above it, "+8e2").
    low, high = ax.get_ylim()
    if high - low < SPEED_MIN_SPAN_RPM:
        middle = 0.5 * (low + high)
        ax.set_ylim(middle - SPEED_MIN_SPAN_RPM / 2, middle + SPEED_MIN_SPAN_RPM / 2)
    ax.ticklabel_format(axis="y", useOffset=False)
    ax.set_xlabel("time (s)")
    ax.set_xlim(span[0], span[1])
    ax.grid(alpha=0.3)
    title(fig, run, "Displacement, measured over model" + envelope_note(series), span)
    return fig
