"""A strip chart's traces drawn once: new columns rasterised into a picture that scrolls.

A plot whose time axis is "seconds before now" moves every pixel of every trace at every frame,
so a trace drawn as a path is stroked whole again each time (at 1600 × 1000, 16 traces of about
1000 points, most of a frame's paint). Here every trace of a plot is drawn into one picture kept
in absolute time: a frame rasterises only the columns completed since the last one (a few
segments a trace), the picture is scrolled by whole pixels when its right edge is reached, and
the item is moved so that the picture sits under the axis; the paint is then one copy of the
picture, and the column still being filled is drawn over it as a short line. A new range or size
of the plot, a trace given a new row, or columns that went missing redraw the picture whole from
the strip's columns (``gui.decimate.ColumnStrip``): the same pixels as drawing it a frame at a
time, since the points are the same and so is their place in the picture.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import pyqtgraph as pg
from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QImage, QPainter, QPen, QPolygonF
from PySide6.QtWidgets import QGraphicsItem, QStyleOptionGraphicsItem, QWidget

from gui.decimate import ColumnStrip

PAD = 64  # pixels of the picture beyond the plot's right edge: it scrolls once per PAD / 2
KEEP_CHUNKS = 64  # drawn pieces kept per trace (for ``points``) before the old ones are cut


@dataclass(eq=False)
class StripTrace:
    """One trace of a ``ScrollingTraces``: its pen, the strip row it draws (None: nothing).

    It holds its plot's traces by a weak reference: a cycle between a Qt item's wrapper and
    plain objects is freed by Python's cyclic collector, which may run on any thread (a
    reader's, an export's) and must never be the one to free a Qt object."""

    _owner: weakref.ref[ScrollingTraces]
    qpen: QPen
    row: int | None = None
    _last: tuple[float, float] | None = None  # the last point drawn (abs time s, value)
    _trim_at: int = KEEP_CHUNKS  # drawn pieces kept before those out of view are let go
    _drawn: list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]] = field(
        default_factory=list
    )

    @property
    def owner(self) -> ScrollingTraces:
        owner = self._owner()
        if owner is None:
            raise RuntimeError("the plot of this trace is gone")
        return owner

    def pen(self) -> QPen:
        return self.qpen

    def points(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(times s since the start, values) of the points drawn into the picture since its
        last whole redraw (the columns still in view, each its min then its max), then those of
        the column being filled."""
        chunks = [*self._drawn, *self.owner.head_points(self, joined=False)]
        if not chunks:
            return np.empty(0), np.empty(0)
        return np.concatenate([c[0] for c in chunks]), np.concatenate([c[1] for c in chunks])

    def getData(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """What the plot shows of the trace: (times before now s, values) of its points that
        are in view, as ``Line.getData`` gives a line's."""
        t, v = self.points()
        now = self.owner.now_s
        x0 = self.owner.view_x[0]
        keep = t >= now + x0 - self.owner.column_s
        return t[keep] - now, v[keep]


class ScrollingTraces(QGraphicsItem):
    """Every trace of one plot, as one picture (see the module's doc). A child of the plot's
    view box: its coordinates are the picture's pixels, placed in the view by ``setPos``."""

    def __init__(self, plot: pg.PlotItem) -> None:
        super().__init__(plot.vb)
        self.plot = plot
        self.traces: list[StripTrace] = []
        self.now_s = 0.0
        self.view_x = (0.0, 1.0)
        self.column_s = 0.0
        self.redraws = 0  # whole redraws of the picture
        self.columns_drawn = 0  # complete columns drawn a frame at a time
        self._image = QImage()
        self._base = 0  # the picture's left edge, in whole pixels of absolute time
        self._geometry: tuple[float, ...] | None = None
        self._strip: ColumnStrip | None = None
        self._next_column = 0  # the strip's column drawn next
        self._head: tuple[int, npt.NDArray[np.float64], npt.NDArray[np.float64], float] | None = (
            None
        )
        self._heads: list[tuple[QPen, QPolygonF]] = []
        self._pps = 1.0
        self._y = (0.0, 1.0)
        self._height = 1
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIgnoresParentOpacity, False)
        plot.vb.sigRangeChanged.connect(self._view_changed)
        plot.vb.sigResized.connect(self._view_changed)

    def add(self, qpen: QPen, row: int | None = None) -> StripTrace:
        thin = QPen(qpen)
        thin.setWidthF(0.0)  # one pixel, as gui.plots.Line's
        trace = StripTrace(weakref.ref(self), thin, row)
        self.traces.append(trace)
        self._geometry = None
        return trace

    def set_row(self, trace: StripTrace, row: int | None) -> None:
        if trace.row != row:
            trace.row = row
            self._geometry = None  # drawn again whole at the next frame

    # -- drawing ----------------------------------------------------------------------------------

    def show_strip(self, strip: ColumnStrip) -> None:
        """The strip's newest columns into the picture (only the new ones, when nothing else
        changed), the picture moved under the axis, and the column being filled as the head."""
        self._show(strip)

    def _show(self, strip: ColumnStrip) -> None:
        if strip.end_index is None:
            return
        self.now_s = strip.end_index / strip.rate
        self.column_s = strip.per / strip.rate
        vb = self.plot.vb
        (x0, x1), (y0, y1) = vb.viewRange()
        width, height = max(1, round(vb.width())), max(1, round(vb.height()))
        geometry = (x0, x1, y0, y1, float(width), float(height), float(strip.per), strip.rate)
        first = strip.first_column
        if (
            strip is not self._strip
            or geometry != self._geometry
            or first > self._next_column  # columns went by undrawn (a resized strip, a jump)
        ):
            self._redraw(strip, geometry)
        else:
            self._draw_new(strip)
        self._place(strip)

    def _redraw(self, strip: ColumnStrip, geometry: tuple[float, ...]) -> None:
        x0, x1, y0, y1, width, height = geometry[:6]
        self._strip, self._geometry = strip, geometry
        self.view_x = (x0, x1)
        self._pps = width / max(x1 - x0, 1e-12)
        self._y = (y0, y1)
        self._height = int(height)
        self._base = math.floor((self.now_s + x0) * self._pps) - 2
        self._image = QImage(
            int(width) + PAD, int(height), QImage.Format.Format_ARGB32_Premultiplied
        )
        self._image.fill(Qt.GlobalColor.transparent)
        for trace in self.traces:
            trace._last, trace._drawn, trace._trim_at = None, [], KEEP_CHUNKS
        self._next_column = strip.first_column
        self.redraws += 1
        self._draw_new(strip, whole=True)

    def _draw_new(self, strip: ColumnStrip, *, whole: bool = False) -> None:
        first, lo, hi = strip.complete_since(self._next_column)
        n = lo.shape[1]
        active = [trace for trace in self.traces if trace.row is not None]
        self._next_column = first + n
        if n == 0 or not active:
            return
        if not whole:
            self.columns_drawn += n
        self._scroll_for(strip, first + n)
        # every trace's points at once, each row led by the trace's last point drawn (the same
        # time for every trace: the column before these), so that the lines join up
        rows = [trace.row for trace in active if trace.row is not None]
        times = np.empty(2 * n + 1)
        times[1:] = np.repeat((first + np.arange(n) + 0.5) * strip.per / strip.rate, 2)
        values = np.empty((len(active), 2 * n + 1))
        values[:, 1::2] = lo[rows]
        values[:, 2::2] = hi[rows]
        lasts = [trace._last for trace in active]
        joined = all(last is not None for last in lasts)
        if joined:
            times[0] = lasts[0][0]  # type: ignore[index]
            values[:, 0] = [last[1] for last in lasts]  # type: ignore[index]
        begin = 0 if joined else 1
        x, y = self._to_picture(times[begin:], values[:, begin:])
        whole_rows = np.asarray(np.isfinite(y).all(axis=1)).tolist()
        painter = QPainter(self._image)
        try:
            for k, trace in enumerate(active):
                painter.setPen(trace.qpen)
                if whole_rows[k]:
                    painter.drawPolyline(_polyline(x, y[k]))
                else:  # lost samples: the line breaks over them
                    painter.drawPath(pg.arrayToQPath(x, y[k], connect="finite"))
                trace._last = (float(times[-1]), float(values[k, -1]))
                trace._drawn.append((times[1:], values[k, 1:]))
                if len(trace._drawn) > trace._trim_at:
                    self._forget_old(trace)
        finally:
            painter.end()

    def _to_picture(
        self, t: npt.NDArray[np.float64], v: npt.NDArray[np.floating]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        y0, y1 = self._y
        x = t * self._pps - self._base
        y = (y1 - v.astype(np.float64, copy=False)) * (self._height / max(y1 - y0, 1e-300))
        return x, y

    def _scroll_for(self, strip: ColumnStrip, end_column: int) -> None:
        """Room in the picture for the columns up to ``end_column``: the picture scrolled left
        by whole pixels (what scrolls out is older than the plot's left edge)."""
        right = math.ceil(end_column * strip.per / strip.rate * self._pps) - self._base + 2
        width = self._image.width()
        if right < width:
            return
        shift = right - width + PAD // 2
        self._base += shift
        bits = self._image.bits()
        pixels = np.frombuffer(bits, np.uint32).reshape(self._image.height(), -1)
        if shift < width:
            pixels[:, : width - shift] = pixels[:, shift:width].copy()
            pixels[:, width - shift :] = 0
        else:
            pixels[:] = 0

    def _forget_old(self, trace: StripTrace) -> None:
        left = self.now_s + self.view_x[0] - self.column_s
        trace._drawn = [c for c in trace._drawn if c[0][-1] >= left]
        trace._trim_at = max(KEEP_CHUNKS, 2 * len(trace._drawn))

    def _place(self, strip: ColumnStrip) -> None:
        partial = strip.partial()
        self._head = None
        if partial is not None:
            lo, hi, middle = partial
            self._head = (self._next_column, lo, hi, middle)
        # the picture's pixel p is absolute time (p + base) / pps; the view's x = 0 is now + x0
        offset = round(self._base - (self.now_s + self.view_x[0]) * self._pps)
        if self.pos().x() != offset or self.pos().y() != 0.0:
            self.setPos(float(offset), 0.0)
        # the heads' polylines made once a frame, not at every paint
        self._heads = []
        active = [trace for trace in self.traces if trace.row is not None]
        if self._head is not None and active:
            _, lo, hi, middle = self._head
            rows = [trace.row for trace in active if trace.row is not None]
            lasts = [trace._last for trace in active]
            joined = all(last is not None for last in lasts)
            start = lasts[0][0] if joined else middle  # type: ignore[index]
            times = np.array([start, middle, middle])
            values = np.empty((len(active), 3))
            values[:, 0] = [last[1] for last in lasts] if joined else lo[rows]  # type: ignore[index]
            values[:, 1], values[:, 2] = lo[rows], hi[rows]
            x, y = self._to_picture(times, values)
            for k, trace in enumerate(active):
                keep = np.isfinite(y[k])
                if keep.all():
                    self._heads.append((trace.qpen, _polyline(x, y[k])))
                elif keep.sum() >= 2:
                    self._heads.append((trace.qpen, _polyline(x[keep], y[k][keep])))
        self.update()

    def head_points(
        self, trace: StripTrace, *, joined: bool = True
    ) -> list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]]:
        """The column being filled (abs times s), from the trace's last drawn point when
        ``joined``."""
        if self._head is None or trace.row is None:
            return []
        _, lo, hi, middle = self._head
        t = np.array([middle, middle])
        v = np.array([lo[trace.row], hi[trace.row]])
        if joined and trace._last is not None:
            t = np.concatenate(([trace._last[0]], t))
            v = np.concatenate(([trace._last[1]], v))
        return [(t, v)]

    # -- QGraphicsItem -----------------------------------------------------------------------------

    def boundingRect(self) -> QRectF:
        return QRectF(0.0, 0.0, float(self._image.width()), float(self._image.height()))

    def paint(
        self, painter: QPainter, option: QStyleOptionGraphicsItem, widget: QWidget | None = None
    ) -> None:
        if self._image.isNull():
            return
        painter.drawImage(QPointF(0.0, 0.0), self._image)
        for qpen, polyline in self._heads:
            painter.setPen(qpen)
            painter.drawPolyline(polyline)

    def _view_changed(self, *args: object) -> None:
        """A new range or size: the picture is drawn again for it (now, so that a view that
        changes with no run going is right too)."""
        if self._strip is not None:
            self._geometry = None
            self._show(self._strip)


def _polyline(x: npt.NDArray[np.float64], y: npt.NDArray[np.float64]) -> QPolygonF:
    """A polyline through the points, filled from numpy in place (no point objects)."""
    polyline = QPolygonF()
    polyline.resize(x.size)
    if x.size:
        view = pg.functions.ndarray_from_qpolygonf(polyline)
        view[:, 0] = x
        view[:, 1] = y
    return polyline


__all__ = ["PAD", "ScrollingTraces", "StripTrace"]
