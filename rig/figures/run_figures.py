"""PNG figures of a replayed recording (``rig.replay.capture.ReplayedRun``), for `hwm plot`: the
list of them (``FIGURES``, one module a figure, ``rig/figures/*_figure.py``, on the parts they
share, ``rig.figures.run_parts``) and writing them.

Every figure names the file and the time window in its title, and says SIMULATED when the
recording came from the simulated card. Measured data is solid, the model dashed in the same
hue (``rig.figures.style``); axes in mm, N, rpm, s.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from rig.figures.files import write_png
from rig.figures.loadcell_figure import loadcell_figure
from rig.figures.orbit_figure import orbit_figure
from rig.figures.runup_figure import runup_figure
from rig.figures.spectrum_figure import spectrum_figure
from rig.figures.time_figure import time_figure
from rig.replay.capture import ReplayedRun

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FIGURES: tuple[tuple[str, Callable[[ReplayedRun], Figure | None], str], ...] = (
    ("time", time_figure, "x and y against time"),
    ("orbits", orbit_figure, "no steady hold in the window: no orbit figure"),
    ("loadcells", loadcell_figure, "no load cell or no steady hold: no load-cell figure"),
    ("runup", runup_figure, "fewer than 2 speeds in the run-up: no run-up figure"),
    (
        "spectrum",
        spectrum_figure,
        "no steady hold in the window, too short a stretch to resolve the spin, or no samples in "
        "it (all lost): no spectrum",
    ),
)


def write_figures(
    run: ReplayedRun, out_dir: Path, stem: str, reads: Sequence[Path] = ()
) -> tuple[list[Path], list[str]]:
    """Every figure as ``<stem>-<name>.png`` in ``out_dir``; (paths written, notes on the ones
    that could not be drawn). Written through the shared output opener: never onto ``reads``
    (the recording plotted) or any recording, each figure whole or not at all. Raises
    OutputFileError."""
    written: list[Path] = []
    notes: list[str] = []
    for name, make, why_not in FIGURES:
        fig = make(run)
        if fig is None:
            notes.append(why_not)
            continue
        written.append(write_png(fig, out_dir / f"{stem}-{name}.png", reads=reads))
    return written, notes


__all__ = [
    "FIGURES",
    "loadcell_figure",
    "orbit_figure",
    "runup_figure",
    "spectrum_figure",
    "time_figure",
    "write_figures",
]
