"""The live window's "last revolutions" view: the traces over the last N revolutions, phase-aligned.

At 600 or 800 rpm the 10 s traces hold a hundred cycles, drawn as their envelope: whether the
model follows the measurement within a cycle cannot be seen there. Here x, y and the damper
cells are drawn over the last ``count`` complete revolutions, each sample placed at its
revolution's number plus its fraction of that revolution (the comparison's revolutions, which
start at the drum angle's zero), so that every cycle sits at the same place from one revolution
to the next and the measurement (solid) and the model (dashed) are seen cycle by cycle. It is
drawn again when a revolution comes in, and only while it is shown.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt
import pyqtgraph as pg

from gui.decimate import min_max
from gui.pens import cell_pen, pen
from gui.plots import LINE_KEY, Line, Ranges, data_range, make_line, new_plot, pixel_columns
from rig.analysis.revolution_log import RevolutionLog
from rig.config import RigConfig
from rig.kinds import kind_of_channel

FloatArray = npt.NDArray[np.float64]
DEFAULT_COUNT = 5


class RingTail(Protocol):
    names: tuple[str, ...]
    rate: float

    def read_since(self, index: int) -> tuple[int, npt.NDArray[np.floating]]: ...


class Run(Protocol):
    @property
    def display(self) -> RingTail: ...

    @property
    def revolution_log(self) -> RevolutionLog: ...


@dataclass(slots=True)
class PhaseCurve:
    """A line of the view and the ring row it draws (``names``: the rows it may be, first
    found wins; ``row`` set when the run's ring is known)."""

    item: Line
    names: tuple[str, ...]
    plot: pg.PlotItem
    row: int | None = None


def phase_of(indices: npt.NDArray[np.int64], starts: FloatArray, ends: FloatArray) -> FloatArray:
    """Each sample index as revolutions before the end of the last of the revolutions
    [starts[i], ends[i]): revolution i of n spans -(n - i) to -(n - i - 1); a sample outside
    them is NaN."""
    n = starts.size
    which = np.searchsorted(starts, indices, side="right") - 1
    inside = (which >= 0) & (indices < ends[np.clip(which, 0, n - 1)])
    w = np.clip(which, 0, n - 1)
    fraction = (indices - starts[w]) / np.maximum(ends[w] - starts[w], 1.0)
    return np.where(inside, w - n + fraction, np.nan)


class RevolutionView:
    """The view's plots on ``graphics`` (their own widget, a tab of the live window)."""

    def __init__(self, graphics: pg.GraphicsLayoutWidget) -> None:
        self.graphics = graphics
        self.count = DEFAULT_COUNT
        self.curves: list[PhaseCurve] = []
        self.plots: list[pg.PlotItem] = []
        self.draws = 0
        self._drawn: tuple[int, int] | None = None  # (revolutions in the log, count) drawn
        self._ranges = Ranges()

    def build(self, config: RigConfig, simulated: bool) -> None:
        g = self.graphics
        g.clear()
        self.curves, self.plots, self._drawn, self._ranges = [], [], None, Ranges()
        bottom = "revolutions before the last complete one (drum angle 0 at each tick)"
        dampers = [c for c in config.channels if c.sensor == "damper_cell"]
        rows: list[tuple[str, str, list[tuple[str, str]]]] = [
            ("x", f"x (mm) {LINE_KEY}", []),
            ("y", "y (mm)", []),
        ]
        if dampers:
            rows.append(
                (
                    "dampers",
                    "damper cells (N):",
                    [
                        (c.name, cell_pen("damper_force", i, len(dampers)).color().name())
                        for i, c in enumerate(dampers)
                    ],
                )
            )
        for r, (key, title, names) in enumerate(rows):
            label = {"x": "x (mm)", "y": "y (mm)", "dampers": "force (N)"}[key]
            plot = new_plot(g, r, 0, title, label, bottom, simulated, names=names)
            if self.plots:
                plot.setXLink(self.plots[0])
            plot.setMouseEnabled(x=False, y=False)
            self.plots.append(plot)
            if key in ("x", "y"):
                channel = config.lvdt(key)
                if channel is None:
                    continue
                kind = kind_of_channel("lvdt", channel.axis)
                self._add(plot, pen(kind, "measured"), (channel.name,))
                self._add(plot, pen(kind, "model"), (f"model_{key}_mm", f"model_{channel.name}"))
            else:
                for i, c in enumerate(dampers):
                    self._add(plot, cell_pen("damper_force", i, len(dampers)), (c.name,))
                    self._add(
                        plot,
                        cell_pen("damper_force", i, len(dampers), "model"),
                        (f"model_{c.name}",),
                    )
        self._set_x()

    def _add(self, plot: pg.PlotItem, qpen: object, names: tuple[str, ...]) -> None:
        item = make_line(qpen)  # type: ignore[arg-type]
        plot.addItem(item)
        self.curves.append(PhaseCurve(item, names, plot))

    def _set_x(self) -> None:
        if self.plots:
            self.plots[0].setXRange(-float(self.count), 0.0, padding=0.0)
            for plot in self.plots:
                plot.getAxis("bottom").setTickSpacing(1.0, 0.25)

    def set_count(self, count: int) -> None:
        """Show the last ``count`` revolutions (drawn again at the next frame)."""
        self.count = max(1, int(count))
        self._drawn = None
        self._set_x()

    def set_rows(self, ring_names: tuple[str, ...]) -> None:
        index = {name: i for i, name in enumerate(ring_names)}
        for curve in self.curves:
            curve.row = next((index[n] for n in curve.names if n in index), None)
            curve.item.setData(np.empty(0), np.empty(0))
        self._drawn = None

    def visible(self) -> bool:
        return self.graphics.isVisible()

    def whole(self) -> bool:
        """Whether the view was drawn over as many revolutions as it shows."""
        return self._drawn is not None and self._drawn[0] >= self.count

    def draw(self, run: Run) -> bool:
        """The last revolutions drawn, when one came in since; True when anything was drawn."""
        log = run.revolution_log
        total = len(log)
        if total == 0 or self._drawn == (total, self.count):
            return False
        n = min(self.count, total)
        starts = log.column("start_index", total - n)[:n]
        ends = log.column("end_index", total - n)[:n]
        ring = run.display
        first, data = ring.read_since(int(starts[0]))
        if data.shape[1] == 0 or first > starts[-1]:
            return False  # the ring holds none of them any more (a window minimised for long)
        keep = min(data.shape[1], max(0, int(ends[-1]) - first))
        data = data[:, :keep]
        indices = first + np.arange(keep, dtype=np.int64)
        phase = phase_of(indices, starts, ends)
        inside = np.isfinite(phase)
        phase, data = phase[inside], data[:, inside]
        if phase.size < 2:
            return False
        self._drawn = (total, self.count)
        self.draws += 1
        columns = pixel_columns(self.plots[0]) if self.plots else 500
        for curve in self.curves:
            if curve.row is None:
                curve.item.setData(np.empty(0), np.empty(0))
                continue
            curve.item.setData(*min_max(phase, data[curve.row], columns))
        for plot in self.plots:
            rows = [c.row for c in self.curves if c.plot is plot and c.row is not None]
            span = data_range(data, rows)
            if span is not None:
                self._ranges.set(plot, 1, *span)
        return True


__all__ = ["DEFAULT_COUNT", "PhaseCurve", "RevolutionView", "phase_of"]
