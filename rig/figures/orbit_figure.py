"""The orbit figure of a run: the last revolution's orbit of each steady hold in the window (the
longest ``MAX_ORBIT_PANELS``), measured over model; none without a hold."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from rig.figures.run_parts import (
    MAX_ORBIT_PANELS,
    ORBIT_REVOLUTIONS,
    axes_grid,
    hold_data,
    holds_in_window,
    legend_pair,
    new_figure,
    revolution_span,
    title,
)
from rig.figures.style import style
from rig.replay.capture import ReplayedRun, SteadyHold

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FloatArray = npt.NDArray[Any]


def _no_orbit(run: ReplayedRun, hold: SteadyHold, x_name: str, y_name: str) -> bool:
    """The tub does not orbit at this hold (held by its dampers): measured and model orbits
    both smaller than the session's ``min_orbit_mm`` (RMS radius)."""
    data = hold.tail.data
    minimum = run.config.session.min_orbit_mm
    for role in ("measured", "model"):
        if run.has(x_name, role) and run.has(y_name, role):
            x = data[run.row(x_name, role)].astype(np.float64)
            y = data[run.row(y_name, role)].astype(np.float64)
            radius = math.sqrt(
                float(np.nanmean((x - np.nanmean(x)) ** 2 + (y - np.nanmean(y)) ** 2))
            )
            if radius >= minimum:
                return False
    return True


def orbit_figure(run: ReplayedRun) -> Figure | None:
    """The orbit (x against y) at each steady hold, measured over model."""
    lx, ly = run.config.lvdt("x"), run.config.lvdt("y")
    if lx is None or ly is None:
        return None
    holds: list[SteadyHold] = []
    still: list[SteadyHold] = []
    for hold in holds_in_window(run):
        (still if _no_orbit(run, hold, lx.name, ly.name) else holds).append(hold)
    if not holds:
        return None
    if len(holds) > MAX_ORBIT_PANELS:  # the longest ones, in time order
        holds = sorted(
            sorted(holds, key=lambda h: h.start_s - h.end_s)[:MAX_ORBIT_PANELS],
            key=lambda h: h.start_s,
        )
    columns = min(4, len(holds))
    rows = math.ceil(len(holds) / columns)
    fig = new_figure(max(3.6 * columns + 1.8, 8.0), 3.7 * rows + 1.0)
    grid = np.atleast_1d(
        axes_grid(fig, rows, columns, right=1.5, top=1.0, hgap=0.85, wgap=0.8, squeeze=False)
    ).ravel()
    for ax, hold in zip(grid, holds, strict=False):
        stretch = hold_data(run, hold)
        span = revolution_span(stretch, run, hold.rpm, ORBIT_REVOLUTIONS)
        data = stretch.data[:, span]
        for role in ("measured", "model"):
            if not (run.has(lx.name, role) and run.has(ly.name, role)):
                continue
            x = data[run.row(lx.name, role)]
            y = data[run.row(ly.name, role)]
            ax.plot(x, y, **style("displacement_x", role).matplotlib)
        t0, t1 = stretch.times_s()[span][[0, -1]]
        ax.set_title(f"{hold.rpm:.0f} rpm, {t0:.1f}–{t1:.1f} s", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(f"x ({lx.units})")
        ax.set_ylabel(f"y ({ly.units})")
        ax.grid(alpha=0.3)
    for ax in grid[len(holds) :]:
        ax.set_visible(False)
    legend_pair(grid[min(columns, len(holds)) - 1], "displacement_x", "orbit")
    quiet = ""
    if still:
        speeds = ", ".join(f"{h.rpm:.0f}" for h in still)
        quiet = f"\n(no orbit at {speeds} rpm: the tub is held by its dampers)"
    title(
        fig,
        run,
        "Orbit at each steady hold (its last revolution), measured over model" + quiet,
        run.window_s,
    )
    return fig
