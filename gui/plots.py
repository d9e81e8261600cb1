"""The plots both windows draw, built once and fed with ``setData`` on every frame.

Curves are created when a plot is built, never per frame; data arrives already decimated
(``gui.decimate.min_max``: two points per pixel column). Ranges are set by the window a few
times a second, not per frame, since re-ranging makes pyqtgraph rebuild its axes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import pyqtgraph as pg
from PySide6.QtCore import QRectF
from PySide6.QtGui import QPainter, QPainterPath, QPen
from PySide6.QtWidgets import QGraphicsItem, QGraphicsPathItem

from gui.decimate import min_max
from gui.pens import pen
from rig.figures.style import SIMULATED_COLOUR, SIMULATED_LABEL, Role, hue
from rig.kinds import Kind

if TYPE_CHECKING:  # a type only: the replay window's first frame needs no comparison
    pass

FloatArray = npt.NDArray[np.floating]

# Every window's plots black on white, without antialiasing (a redraw's cost): set where the
# plots' library is loaded for them, which the replay's first frame does without.
pg.setConfigOptions(antialias=False, background="w", foreground="k")


LINE_KEY = "━ measured&nbsp;&nbsp;╍ model"


def title_html(text: str, simulated: bool, names: Sequence[tuple[str, str]] = ()) -> str:
    """A plot's title: what it shows, its curves' names in their colours (the legend, kept out
    of the data), and SIMULATED in red when the data is the simulated card's."""
    parts = [f"<span style='font-size:9pt'>{text}</span>"]
    for name, colour in names:
        parts.append(f"<span style='font-size:9pt; color:{colour}'><b>{name}</b></span>")
    if simulated:
        parts.append(
            f"<span style='font-size:9pt; color:{SIMULATED_COLOUR}; font-weight:bold'>"
            f"{SIMULATED_LABEL}</span>"
        )
    return "&nbsp;&nbsp;".join(parts)


class Line(QGraphicsPathItem):
    """A line through points already decimated to the view, drawn by Qt alone.

    ``pg.PlotDataItem`` costs about half a millisecond a ``setData`` in Python (its own
    downsampling, clipping, finite check, bounds and path), once per curve per frame, and
    paints through Python. This builds the path once per ``setData`` (pyqtgraph's array to path
    conversion; NaN breaks the line over lost samples) and leaves the painting and the bounds
    to ``QGraphicsPathItem``, in C++: a frame's paint then never waits for the interpreter,
    which the run's threads share. The pen is the same pen at width 0, Qt's one-pixel cosmetic
    line, so that the bounds are the path's own rather than a stroke of it in data units."""

    def __init__(self, qpen: QPen) -> None:
        super().__init__()
        thin = QPen(qpen)
        thin.setWidthF(0.0)
        self.setPen(thin)
        self._x: npt.NDArray[np.float64] = np.empty(0)
        self._y: npt.NDArray[np.float64] = np.empty(0)

    def setData(self, x: npt.ArrayLike, y: npt.ArrayLike) -> None:
        xs = np.asarray(x, dtype=np.float64)
        ys = np.asarray(y, dtype=np.float64)
        if xs.shape != ys.shape or xs.ndim != 1:
            raise ValueError(f"x and y must be 1-D of one length, got {xs.shape}, {ys.shape}")
        self._x, self._y = xs, ys
        self.setPath(pg.arrayToQPath(xs, ys, connect="finite") if xs.size else QPainterPath())

    def getData(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        return self._x, self._y

    def drawn_pen(self) -> QPen:
        """The pen the line is painted with (``pen()`` is the one-pixel pen of its bounds)."""
        return self.pen()


class WideLine(Line):
    """A ``Line`` painted with a pen wider than a pixel (``gui.pens.halo_width``), its bounds
    still the path's own: Qt works out a wide pen's bounds by stroking the whole path, in data
    units, at every ``setData``. The paint is the one call through Python; the update region Qt
    pads by 2 pixels covers the extra width of a line up to 5 pixels wide."""

    def __init__(self, qpen: QPen) -> None:
        super().__init__(qpen)
        self._wide = QPen(qpen)

    def drawn_pen(self) -> QPen:
        return self._wide

    def paint(self, painter: QPainter, option: object, widget: object = None) -> None:
        painter.setPen(self._wide)
        painter.drawPath(self.path())


def make_line(qpen: QPen) -> Line:
    """A ``Line`` in ``qpen``: a ``WideLine`` when the pen is wider than a pixel."""
    return WideLine(qpen) if qpen.widthF() > 1.0 else Line(qpen)


@dataclass(slots=True)
class Curve:
    """A curve, the plot it is on and the row of the data it draws (``row`` None: fed by
    hand)."""

    item: pg.PlotDataItem | Line
    row: int | None
    label: str
    plot: pg.PlotItem | None = None


class GridAxis(pg.AxisItem):
    """An axis whose grid lines are drawn by Qt alone, over the plot's view, not by the axis.

    pyqtgraph draws a grid by running the axis's ticks across the plot: the axis then covers
    the plot area, and every frame that redraws a trace there replays the axis's picture, its
    lines and its tick labels, through Python. This axis works out its ticks as pyqtgraph does
    (the same lines, levels and alphas, above the traces as before) but hands the lines to path
    items of its own and keeps only its line and labels in its picture, so that its bounds are
    its own strip beside the plot: a redrawn trace repaints the grid (C++), never the axis. The
    lines follow the axis: they are rebuilt whenever its picture is (a new range or size)."""

    grid: float | bool  # pyqtgraph's: the grid's alpha (0-255), or False

    def __init__(self, orientation: str, **kwargs: object) -> None:
        super().__init__(orientation, **kwargs)
        self._lines: list[QGraphicsPathItem] = []
        # The axis's picture (its line, ticks and labels) changes only with its range or size,
        # but is painted whenever a redrawn trace's update touches the strip (a trace's dirty
        # rect is padded by Qt for antialiasing, so it reaches the axis beside the plot): from a
        # cached pixmap, Qt repaints it without calling into Python at all.
        self.setCacheMode(QGraphicsItem.CacheMode.DeviceCoordinateCache)

    def boundingRect(self) -> QRectF:
        # The axis's own strip (and the room pyqtgraph leaves labels past its ends): not the
        # plot, and not the short ticks pyqtgraph draws into it without a grid either.
        rect = QRectF(self.mapRectFromParent(self.geometry()))
        hide = self.style["hideOverlappingLabels"]
        try:
            m = 0 if hide is True else 15 if hide is False else int(hide)
        except (TypeError, ValueError):
            m = 0
        if self.orientation in ("left", "right"):
            return rect.adjusted(0, -m, 0, m)
        return rect.adjusted(-m, 0, m, 0)

    def generateDrawSpecs(self, p: QPainter) -> object:
        specs = super().generateDrawSpecs(p)
        view = self.linkedView()
        if specs is None or self.grid is False or view is None:
            for line in self._lines:
                line.hide()
            return specs
        axis_spec, tick_specs, text_specs = specs
        paths: dict[tuple[int, float], tuple[QPen, QPainterPath]] = {}
        for tick_pen, start, stop in tick_specs:
            key = (tick_pen.color().rgba(), tick_pen.widthF())
            _, path = paths.setdefault(key, (tick_pen, QPainterPath()))
            path.moveTo(start)
            path.lineTo(stop)
        while len(self._lines) < len(paths):
            self._lines.append(QGraphicsPathItem(self))
        for line, (tick_pen, path) in zip(self._lines, paths.values(), strict=False):
            line.setPen(tick_pen)
            line.setPath(path)
            line.show()
        for line in self._lines[len(paths) :]:
            line.hide()
        return axis_spec, [], text_specs


def new_plot(
    layout: pg.GraphicsLayoutWidget,
    row: int,
    col: int,
    title: str,
    left: str,
    bottom: str,
    simulated: bool,
    *,
    rowspan: int = 1,
    colspan: int = 1,
    names: Sequence[tuple[str, str]] = (),
) -> pg.PlotItem:
    plot: pg.PlotItem = layout.addPlot(
        row=row,
        col=col,
        rowspan=rowspan,
        colspan=colspan,
        title=title_html(title, simulated, names),
        axisItems={side: GridAxis(side) for side in ("left", "bottom")},
        enableMenu=False,  # never shown (below); building it is a sixth of a plot's cost
    )
    # A fixed width for the value axis: otherwise a tick label that grows by a digit widens the
    # axis, which re-lays out (and repaints) every plot of the window; it also lines up the
    # stacked plots' time axes.
    plot.getAxis("left").setWidth(58)
    for side in ("left", "bottom"):
        # The labels carry their unit in their text, so pyqtgraph's SI prefix never shows;
        # left on, it sets the label's text again on every range change.
        plot.getAxis(side).enableAutoSIPrefix(False)
    plot.setLabel("left", left)
    plot.setLabel("bottom", bottom)
    plot.showGrid(x=True, y=True, alpha=0.25)
    plot.setMenuEnabled(False)
    plot.disableAutoRange()
    plot.hideButtons()
    return plot


def add_curve(
    plot: pg.PlotItem,
    kind: Kind,
    role: Role,
    label: str,
    row: int | None,
    shade: int = 0,
    *,
    dense: bool = False,
) -> Curve:
    """A curve on ``plot``; ``dense``: a ``Line`` for a trace set every frame from decimated
    columns, else a ``pg.PlotDataItem`` (a few hundred points set now and then)."""
    item: pg.PlotDataItem | Line
    if dense:
        item = Line(pen(kind, role, shade))
    else:
        item = pg.PlotDataItem(pen=pen(kind, role, shade), connect="finite")
        item.setClipToView(False)  # the data is already decimated to the view
    plot.addItem(item)
    return Curve(item, row, label, plot)


def pixel_columns(plot: pg.PlotItem) -> int:
    """How many pixel columns the plot's view has (at least 100)."""
    return max(100, int(plot.vb.width()))


def feed(curves: Sequence[Curve], times: FloatArray, rows: FloatArray, columns: int) -> None:
    """Every curve its row, decimated to ``columns`` (min/max)."""
    for curve in curves:
        if curve.row is None:
            continue
        t, v = min_max(times, rows[curve.row], columns)
        curve.item.setData(t, v)


def data_range(rows: FloatArray, indices: Sequence[int]) -> tuple[float, float] | None:
    """(min, max) over the given rows, a little padded; None when there is nothing finite."""
    if not indices:
        return None
    values = rows[list(indices)]
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return None
    low, high = float(finite.min()), float(finite.max())
    # 10 %: the range follows a few times a second, a growing amplitude must stay in view.
    pad = max(0.1 * (high - low), 1e-3 * max(abs(low), abs(high)), 1e-6)
    return low - pad, high + pad


class Ranges:
    """Sets plots' ranges only when they have moved: re-ranging makes pyqtgraph rebuild the
    axis (tick values, labels, the grid), the dearest thing a frame can do, and a steady
    signal's range wobbles a little at every refresh. A range within ``tolerance`` of its span
    of the one set last is left as it is; the data ranges given carry more padding than that,
    so what is drawn stays in view."""

    def __init__(self, tolerance: float = 0.02) -> None:
        self.tolerance = tolerance
        self._last: dict[tuple[int, int], tuple[float, float]] = {}
        self._plots: list[pg.PlotItem] = []  # held, so that an id is never reused while kept

    def set(
        self, plot: pg.PlotItem, axis: int, low: float, high: float, padding: float = 0.0
    ) -> bool:
        """Range of ``axis`` (0 x, 1 y) of ``plot``; True when it was set."""
        key = (id(plot), axis)
        last = self._last.get(key)
        if last is not None:
            span = max(last[1] - last[0], 1e-12)
            if abs(low - last[0]) <= self.tolerance * span and abs(high - last[1]) <= (
                self.tolerance * span
            ):
                return False
        else:
            self._plots.append(plot)
        self._last[key] = (low, high)
        if axis == 0:
            plot.setXRange(low, high, padding=padding)
        else:
            plot.setYRange(low, high, padding=padding)
        return True


__all__ = [
    "Curve",
    "GridAxis",
    "Line",
    "Ranges",
    "WideLine",
    "add_curve",
    "data_range",
    "feed",
    "hue",
    "make_line",
    "new_plot",
    "pixel_columns",
    "title_html",
]
