"""The run-up figure of a run: amplitude x and y against speed, measured and model, from the
run-up curve the recording keeps or the replay's."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from rig.figures.run_parts import (
    axes_grid,
    legend_pair,
    new_figure,
    title,
)
from rig.figures.style import Role, style
from rig.replay.capture import ReplayedRun

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FloatArray = npt.NDArray[Any]


def runup_figure(run: ReplayedRun) -> Figure | None:
    """Amplitude x, y and energy per revolution against speed while the drum ran up (the run-up
    curve the recording keeps, or the replay's for a file without one)."""
    curve = run.run_up
    if len(curve) < 2:
        return None
    speeds = np.array([p.speed_rpm for p in curve])
    fig = new_figure(9, 8.5)
    axes = axes_grid(fig, 3, 1, right=1.5, sharex=True)
    panels: list[tuple[str, Any, str, str, str]] = [
        (
            "amplitude x (mm)",
            "displacement_x",
            "amplitude_x_measured_mm",
            "amplitude_x_model_mm",
            "x",
        ),
        (
            "amplitude y (mm)",
            "displacement_y",
            "amplitude_y_measured_mm",
            "amplitude_y_model_mm",
            "y",
        ),
        (
            "energy per revolution (J)",
            "energy",
            "energy_per_rev_measured_j",
            "energy_per_rev_model_j",
            "energy",
        ),
    ]
    for ax, (label, kind, measured, model, name) in zip(axes, panels, strict=True):
        pairs: tuple[tuple[Role, str], ...] = (("measured", measured), ("model", model))
        for role, field in pairs:
            values = np.array([getattr(p, field) for p in curve], dtype=np.float64)
            line = style(kind, role).matplotlib
            ax.plot(
                speeds, values, marker="o" if role == "measured" else None, markersize=2.5, **line
            )
        ax.set_ylabel(label)
        legend_pair(ax, kind, name)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("drum speed (rpm)")
    axes[-1].set_xlim(left=0)
    where = "kept in the recording" if run.run_up_recorded else "from the replay"
    # The curve is the run's, whatever the window: say so when a window was asked for.
    start, end = run.window_s
    whole = "" if start <= 0 and end >= run.duration_s else " of the whole run, not the window's"
    revolutions = sum(p.revolutions for p in curve)
    title(
        fig,
        run,
        f"Run-up{whole}: {len(curve)} speeds, {revolutions} revolutions up to the top speed "
        f"(the curve {where})",
        run.window_s,
    )
    return fig
