"""The load-cell figure of a run: every cell's force, measured and model, over a few
revolutions: the window's when it is short, else the main hold's last ones."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from rig.figures.run_parts import (
    LOADCELL_REVOLUTIONS,
    axes_grid,
    legend_pair,
    new_figure,
    short_stretch,
    title,
)
from rig.figures.style import style
from rig.kinds import Kind
from rig.replay.capture import ReplayedRun

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FloatArray = npt.NDArray[Any]


def loadcell_figure(run: ReplayedRun) -> Figure | None:
    """Every load cell, measured against the model's force, over a few revolutions."""
    cells = [c for c in run.config.channels if c.sensor in ("spring_cell", "damper_cell")]
    what = short_stretch(run, LOADCELL_REVOLUTIONS)
    if not cells or what is None:
        return None
    stretch, span, where = what
    times = stretch.times_s()[span]
    fig = new_figure(11, 1.7 * len(cells) + 1.2)
    axes = np.atleast_1d(
        axes_grid(fig, len(cells), 1, left=1.0, right=1.85, sharex=True, squeeze=False)
    ).ravel()
    for ax, cell in zip(axes, cells, strict=True):
        kind: Kind = "spring_force" if cell.sensor == "spring_cell" else "damper_force"
        for role in ("measured", "model"):
            if run.has(cell.name, role):
                values = stretch.data[run.row(cell.name, role), span]
                ax.plot(times, values, **style(kind, role).matplotlib)
        ax.set_ylabel(f"{cell.name}\n({cell.units})", fontsize=8)
        legend_pair(ax, kind, cell.name)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    t0, t1 = float(times[0]), float(times[-1])
    title(
        fig, run, f"Load cells, measured vs model, over {where} ({t0:.2f}–{t1:.2f} s)", run.window_s
    )
    return fig
