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
from PySide6.QtGui import QColor, QImage, QPainter, QPen, QPolygonF
from PySide6.QtWidgets import QGraphicsItem, QStyleOptionGraphicsItem, QWidget

from gui.decimate import ColumnStrip

PAD = 64  # pixels of the picture beyond the plot's right edge: it scrolls once per PAD / 2
LEAD_S = 0.5  # the newest samples may be this far ahead of the time shown (gui.frame_pacing)
DASH = 6  # pixel columns on, then off, of an envelope's dashed outline (the model's)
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
    # drawn as an envelope: a filled band (the measurement) or else its dashed outline (model)
    band: bool = False
    _last: tuple[float, float] | None = None  # the last point drawn (abs time s, value)
    _trim_at: int = KEEP_CHUNKS  # drawn pieces kept before those out of view are let go
    _drawn: list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]] = field(
        default_factory=list
    )
    # an envelope's last column drawn: (column, its time s, lower and upper y in the picture;
    # NaN where a dash is off). Its time, not its place: the picture scrolls under it
    _outline: tuple[int, float, float, float] | None = None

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
        # what is newer than the time shown waits beyond the right edge, out of view
        keep = (t >= now + x0 - self.owner.column_s) & (t <= now + 1e-9)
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
        self.envelope = 0  # columns an envelope's min/max runs over; 0: the waveforms
        self._shown_s: float | None = None  # the time shown at the right edge (None: newest)
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIgnoresParentOpacity, False)
        plot.vb.sigRangeChanged.connect(self._view_changed)
        plot.vb.sigResized.connect(self._view_changed)

    def add(self, qpen: QPen, row: int | None = None, *, band: bool = False) -> StripTrace:
        """A trace of the strip's ``row``; ``band``: as an envelope, the measurement's filled
        band (the pen's colour, lightened), else the model's dashed outline. Drawn in the
        order added, in the pen's width when wider than a pixel, else one pixel."""
        drawn = QPen(qpen)
        if drawn.widthF() <= 1.0:
            drawn.setWidthF(0.0)  # one pixel, as gui.plots.Line's: the raster engine's fast path
        # wider (gui.pens.halo_width: several cells on one plot, the earlier drawn the wider)
        # stays as it is, so that a cell lying under another shows as an edge around it
        trace = StripTrace(weakref.ref(self), drawn, row, band)
        self.traces.append(trace)
        self._geometry = None
        return trace

    def set_row(self, trace: StripTrace, row: int | None) -> None:
        if trace.row != row:
            trace.row = row
            self._geometry = None  # drawn again whole at the next frame

    # -- drawing ----------------------------------------------------------------------------------

    def set_envelope(self, columns: int) -> None:
        """Draw the traces as envelopes, each column's band the min/max over the ``columns``
        columns up to it (about a revolution: the vibration's envelope, not aliased cycles),
        or as the waveforms (``columns`` 0). A change redraws the picture whole."""
        columns = max(0, int(columns))
        if columns != self.envelope:
            self.envelope = columns
            self._geometry = None
            if self._strip is not None:
                self._show(self._strip)

    def show_strip(self, strip: ColumnStrip, shown_s: float | None = None) -> None:
        """The strip's newest columns into the picture (only the new ones, when nothing else
        changed), the picture moved under the axis, and the column being filled as the head.
        ``shown_s``: the time at the plot's right edge (the display clock's, at most
        ``LEAD_S`` behind the newest sample); None: the newest sample's."""
        self._shown_s = shown_s
        self._show(strip)

    def move_to(self, shown_s: float) -> bool:
        """The picture moved so that ``shown_s`` is at the plot's right edge, nothing drawn;
        True when it moved by a pixel or more (a paint follows)."""
        strip = self._strip
        if strip is None or strip.end_index is None:
            return False
        self._shown_s = shown_s
        before = self.pos().x()
        self.now_s = self._now(strip)
        self._move()
        return self.pos().x() != before

    def _now(self, strip: ColumnStrip) -> float:
        newest = (strip.end_index or 0) / strip.rate
        if self._shown_s is None:
            return newest
        return min(newest, max(self._shown_s, newest - LEAD_S))

    def _move(self) -> None:
        # the picture's pixel p is absolute time (p + base) / pps; the view's x = 0 is now + x0
        offset = round(self._base - (self.now_s + self.view_x[0]) * self._pps)
        if self.pos().x() != offset or self.pos().y() != 0.0:
            self.setPos(float(offset), 0.0)

    def _show(self, strip: ColumnStrip) -> None:
        if strip.end_index is None:
            return
        self.now_s = self._now(strip)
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
        lead = math.ceil(LEAD_S * self._pps)  # the samples newer than the time shown
        self._image = QImage(
            int(width) + PAD + lead, int(height), QImage.Format.Format_ARGB32_Premultiplied
        )
        self._image.fill(Qt.GlobalColor.transparent)
        for trace in self.traces:
            trace._last, trace._drawn, trace._trim_at = None, [], KEEP_CHUNKS
            trace._outline = None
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
        if self.envelope:
            self._draw_envelope(strip, first, n, active)
            return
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

    def _draw_envelope(
        self, strip: ColumnStrip, first: int, n: int, active: list[StripTrace]
    ) -> None:
        """Columns ``first`` to ``first + n`` as envelopes: each column's band is the min/max
        of the ``envelope`` columns up to it (those before ``first`` from the strip, as far as
        it holds them). A band is a vertical line a column in the pen's colour lightened; an
        outline the band's upper and lower lines, dashed by absolute column number (so that
        the dashes scroll with the trace and never restart per frame)."""
        k = self.envelope
        since, lo, hi = strip.complete_since(first - k + 1)
        rows = [trace.row for trace in active if trace.row is not None]
        lo, hi = lo[rows], hi[rows]
        before = first - since  # columns of history before the new ones
        if lo.shape[1] < n + before or n == 0:
            return
        # k - 1 columns of nothing before the oldest held: a window's min/max of what there is
        # (the window slid by k shifted views: a frame draws a column or two, and a few ufunc
        # calls cost less than building strided windows)
        pad = np.full((2, len(rows), k - 1 + n), np.nan)
        pad[0, :, k - 1 - before :] = lo[:, : before + n]
        pad[1, :, k - 1 - before :] = hi[:, : before + n]
        env_lo, env_hi = pad[0, :, :n].copy(), pad[1, :, :n].copy()
        for shift in range(1, k):
            np.fmin(env_lo, pad[0, :, shift : shift + n], out=env_lo)
            np.fmax(env_hi, pad[1, :, shift : shift + n], out=env_hi)
        columns = first + np.arange(n)
        times = (columns + 0.5) * strip.per / strip.rate
        x, y_lo = self._to_picture(times, env_lo)
        _, y_hi = self._to_picture(times, env_hi)
        on = (columns // DASH) % 2 == 0
        painter = QPainter(self._image)
        try:
            for k_row, trace in enumerate(active):
                lo_row, hi_row = y_lo[k_row], y_hi[k_row]
                last = trace._outline
                joined = last is not None and last[0] == columns[0] - 1
                if trace.band:
                    # a filled polygon, joined to the last column drawn: lines a column apart
                    # would leave a pixel blank wherever columns are wider than a pixel
                    xs, los, his = x, lo_row, hi_row
                    if joined:
                        assert last is not None
                        xs = np.concatenate(([last[1] * self._pps - self._base], x))
                        los = np.concatenate(([last[2]], lo_row))
                        his = np.concatenate(([last[3]], hi_row))
                    ok = np.isfinite(los) & np.isfinite(his)
                    painter.setPen(Qt.PenStyle.NoPen)
                    painter.setBrush(_lightened(trace.qpen.color()))
                    for piece in _runs(ok):
                        if piece.stop - piece.start >= 2:
                            painter.drawPolygon(
                                _polyline(
                                    np.concatenate((xs[piece], xs[piece][::-1])),
                                    np.concatenate((his[piece], los[piece][::-1])),
                                )
                            )
                    painter.setBrush(Qt.BrushStyle.NoBrush)
                    trace._outline = (
                        int(columns[-1]),
                        float(times[-1]),
                        float(lo_row[-1]),
                        float(hi_row[-1]),
                    )
                else:
                    solid = QPen(trace.qpen)
                    solid.setStyle(Qt.PenStyle.SolidLine)
                    painter.setPen(solid)
                    # the model's outline dashed; a measured outline (several cells on one
                    # plot, whose bands would hide one another) solid
                    dashed = trace.qpen.style() != Qt.PenStyle.SolidLine
                    shown_on = on if dashed else np.ones(n, dtype=bool)
                    for line, value in ((0, lo_row), (1, hi_row)):
                        xs, ys = x, np.where(shown_on, value, np.nan)
                        if last is not None and shown_on[0] and joined:
                            xs = np.concatenate(([last[1] * self._pps - self._base], xs))
                            ys = np.concatenate(([last[2 + line]], ys))
                        _draw_finite(painter, xs, ys)
                    trace._outline = (
                        int(columns[-1]),
                        float(times[-1]),
                        float(lo_row[-1]) if shown_on[-1] else math.nan,
                        float(hi_row[-1]) if shown_on[-1] else math.nan,
                    )
                pair = np.empty(2 * n)
                pair[0::2], pair[1::2] = env_lo[k_row], env_hi[k_row]
                trace._last = (float(times[-1]), float(env_hi[k_row, -1]))
                trace._drawn.append((np.repeat(times, 2), pair))
                if len(trace._drawn) > trace._trim_at:
                    self._forget_old(trace)
        finally:
            painter.end()

    def _forget_old(self, trace: StripTrace) -> None:
        left = self.now_s + self.view_x[0] - self.column_s
        trace._drawn = [c for c in trace._drawn if c[0][-1] >= left]
        trace._trim_at = max(KEEP_CHUNKS, 2 * len(trace._drawn))

    def _place(self, strip: ColumnStrip) -> None:
        partial = strip.partial()
        self._head = None
        if partial is not None and not self.envelope:  # an envelope has no head: a column late
            lo, hi, middle = partial
            self._head = (self._next_column, lo, hi, middle)
        self._move()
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


def _runs(ok: npt.NDArray[np.bool_]) -> list[slice]:
    """The runs of True in ``ok``, as slices."""
    if ok.all():
        return [slice(0, ok.size)] if ok.size else []
    edges = np.flatnonzero(np.diff(np.concatenate(([0], ok.astype(np.int8), [0]))))
    return [slice(int(a), int(b)) for a, b in zip(edges[0::2], edges[1::2], strict=True)]


def _draw_finite(painter: QPainter, x: npt.NDArray[np.float64], y: npt.NDArray[np.float64]) -> None:
    """The line through the points, broken where ``y`` is NaN (a polyline a finite run of two
    points or more: ``pg.arrayToQPath(connect="finite")``'s line, at a fraction of its cost)."""
    ok = np.isfinite(y)
    if ok.all():
        if y.size >= 2:
            painter.drawPolyline(_polyline(x, y))
        return
    for piece in _runs(ok):
        if piece.stop - piece.start >= 2:
            painter.drawPolyline(_polyline(x[piece], y[piece]))


def _lightened(colour: QColor, towards_white: float = 0.55) -> QColor:
    """``colour`` mixed with white: a band under its dashed model outline, both readable."""
    r, g, b = colour.red(), colour.green(), colour.blue()
    mix = towards_white
    return QColor(
        round(r + (255 - r) * mix), round(g + (255 - g) * mix), round(b + (255 - b) * mix)
    )


def _polyline(x: npt.NDArray[np.float64], y: npt.NDArray[np.float64]) -> QPolygonF:
    """A polyline through the points, filled from numpy in place (no point objects)."""
    polyline = QPolygonF()
    polyline.resize(x.size)
    if x.size:
        view = pg.functions.ndarray_from_qpolygonf(polyline)
        view[:, 0] = x
        view[:, 1] = y
    return polyline


ENVELOPE_REVOLUTIONS = 12.0  # more revolutions than this in the window: envelopes
WAVEFORM_REVOLUTIONS = 8.0  # fewer: waveforms (between the two: as it was, no flicker)


def envelope_columns(span_s: float, rpm: float, column_s: float, current: int) -> int:
    """The columns an envelope should run over for a window of ``span_s`` seconds at ``rpm``
    drawn in columns of ``column_s``: about one revolution's (at least 2), when the window
    holds more than ``ENVELOPE_REVOLUTIONS``; 0 (the waveforms) when it holds fewer than
    ``WAVEFORM_REVOLUTIONS``, or the drum is still. ``current`` is kept between the two, and
    while the speed moves by less than a quarter (each change redraws the plot whole)."""
    if not (rpm > 0 and span_s > 0 and column_s > 0) or not math.isfinite(rpm):
        return 0
    revolutions = span_s * rpm / 60.0
    if revolutions < WAVEFORM_REVOLUTIONS:
        return 0
    wanted = max(2, math.ceil(60.0 / rpm / column_s))
    if revolutions <= ENVELOPE_REVOLUTIONS:
        # between the two: an envelope stays one (over a revolution's columns), waveforms stay
        return wanted if current else 0
    if current and abs(wanted - current) <= 0.25 * current:
        return current
    return wanted


__all__ = ["DASH", "LEAD_S", "PAD", "ScrollingTraces", "StripTrace", "envelope_columns"]
