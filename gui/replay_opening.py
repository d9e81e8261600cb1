"""The replay window's first frame: the whole file's overview, painted by Qt alone.

Opening a recording from the command line (`hwm gui --replay FILE`) shows this window first:
the file's reader opens it and reads the recorder's overview levels on its thread, and the
overview is painted here as soon as it is read, with the timeline's look (its title, the LVDTs'
min/max in their colours, gaps and events, time in seconds) where the replay window's timeline
will be. Only then are pyqtgraph and the replay window loaded and built, behind this picture:
pyqtgraph alone takes longer to load than Qt, numpy and h5py together (it goes through every Qt
class as it loads), and the file is on screen without waiting for it. The replay window takes
over the open reader, the summary and the first window already asked for (``Opening``), so the
file is opened once; this window closes as the replay window is shown in its place.

Nothing here imports pyqtgraph or the replay window, and nothing reads the file on the GUI
thread.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import numpy as np
import numpy.typing as npt
from PySide6.QtCore import QPointF, QRectF, Qt, QTimer, Signal, Slot
from PySide6.QtGui import QCloseEvent, QColor, QFont, QPainter, QPaintEvent, QPen, QPolygonF
from PySide6.QtWidgets import QLabel, QMainWindow, QVBoxLayout, QWidget

from gui.file_reader import FileReader, FileSummary
from rig.figures.style import SIMULATED_COLOUR, SIMULATED_LABEL, hue
from rig.kinds import Kind, kind_of_channel

# What the first frame does not wait for, each tenths of a second to load in a fresh
# interpreter: loaded behind the overview (the plots' library and the replay window), or only
# when Play is first pressed (the live run and the rig file, the session and replay pipeline,
# the comparison, the model and its compiler, the figures' library, TDMS, the card). Checked
# in a fresh interpreter by tests/gui/test_app.py and bench/bench_gui_replay.py.
LOADED_BEHIND_THE_OVERVIEW = ("pyqtgraph", "gui.replay_window", "gui.plots")
LOADED_ON_PLAY = (
    "rig.session.live_run",
    "rig.config",
    "rig.session",
    "rig.replay.opening",
    "rig.analysis.comparison",
    "sim",
    "numba",
    "scipy",
    "matplotlib",
    "nptdms",
    "daq",
)
DEFAULT_WINDOW_S = 10.0  # the window first shown of a file, from its start
TIMELINE_HEIGHT = 190  # the timeline's height in both windows, pixels
WINDOW_SIZE = (1600, 1000)
# How long the overview, once read, may wait for its paint before the replay window is loaded
# without it (a minimised window is not painted).
PAINT_WAIT_MS = 500
# Events that mark every run (its start, its calibration, its end) are not drawn: the others
# (alarms, trips, faults, operator notes) are what a reader looks for on the timeline.
ROUTINE_EVENTS = ("start", "calibration", "end")
EVENT_COLOURS = {"alarm": "#E69F00", "interlock": "#B00020", "fault": "#B00020", "gap": "#B00020"}
GAP_COLOUR = QColor(176, 0, 32, 90)
FloatLike = TypeVar("FloatLike", float, npt.NDArray[np.float64])


def channel_kind(channel: str) -> Kind:
    """The quantity kind of a recorded channel, by its name (the replay has no rig file)."""
    if channel.startswith("lvdt"):
        return kind_of_channel("lvdt", "y" if channel.endswith("y") else "x")
    if channel.startswith("spring"):
        return "spring_force"
    if channel.startswith("damper"):
        return "damper_force"
    return "voltage"


def timeline_unit(summary: FileSummary) -> str:
    """The timeline's vertical unit: the LVDTs' as recorded (mm once calibrated; a file of raw
    volts says V)."""
    units = {
        u for n, u in zip(summary.channel_names, summary.units, strict=True) if n.startswith("lvdt")
    }
    return ", ".join(sorted(units)) or "mm"


def first_columns(window_width: int) -> int:
    """Pixel columns to ask the first window for, before the plots are laid out (their width is
    near the window's)."""
    return max(100, window_width - 80)


def nice_ticks(low: float, high: float, most: int) -> list[float]:
    """Round tick values (1, 2 or 5 times a power of ten apart) in [low, high], at most
    ``most`` of them."""
    span = high - low
    if not (math.isfinite(span) and span > 0) or most < 1:
        return []
    raw = span / most
    power = 10.0 ** math.floor(math.log10(raw))
    step = next(m * power for m in (1.0, 2.0, 5.0, 10.0) if m * power >= raw)
    first = math.ceil(low / step)
    ticks = [k * step for k in range(first, math.floor(high / step) + 1)]
    return [0.0 if abs(t) < 1e-9 * step else t for t in ticks]


def tick_label(value: float, step: float) -> str:
    digits = max(0, -math.floor(math.log10(step))) if step > 0 else 0
    return f"{value:.{digits}f}"


@dataclass(frozen=True, slots=True)
class Opening:
    """What the replay window takes over from this window: the open reader, the file's summary
    (None when it could not be read, then ``failure`` says why), the first window asked for
    and when the file was asked for and its overview painted (``time.perf_counter``)."""

    reader: FileReader
    summary: FileSummary | None
    failure: str | None
    request: int
    asked: tuple[float, float, int]
    asked_at: float
    painted_at: float | None


@dataclass(frozen=True, slots=True)
class Frame:
    """The plot area in pixels and the data ranges it shows: data to pixels, floats or arrays."""

    area: QRectF
    t_span: tuple[float, float]
    y_span: tuple[float, float]

    def x(self, t: FloatLike) -> FloatLike:
        t0, t1 = self.t_span
        return self.area.left() + (t - t0) / (t1 - t0) * self.area.width()

    def y(self, v: FloatLike) -> FloatLike:
        y0, y1 = self.y_span
        return self.area.bottom() - (v - y0) / (y1 - y0) * self.area.height()


class OverviewPicture(QWidget):
    """The whole file's min/max overview, drawn as the replay window's timeline draws it."""

    painted = Signal()  # the overview is on screen (once)

    # left, top, right, bottom: room for the axes' labels and the title, near where the replay
    # window's timeline has its plot (its overview is drawn in its place a moment later)
    MARGINS = (70, 42, 14, 48)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.summary: FileSummary | None = None
        self._said = False
        self.setFixedHeight(TIMELINE_HEIGHT)

    def show_summary(self, summary: FileSummary) -> None:
        self.summary = summary
        self.update()

    def paintEvent(self, event: QPaintEvent) -> None:
        painter = QPainter(self)
        try:
            painter.fillRect(self.rect(), Qt.GlobalColor.white)
            if self.summary is not None:
                self._paint(painter, self.summary)
        finally:
            painter.end()
        if self.summary is not None and not self._said:
            self._said = True
            self.painted.emit()

    def frame(self) -> Frame | None:
        """Where the overview is drawn and what it shows (None: no file, or no room)."""
        summary = self.summary
        left, top, right, bottom = self.MARGINS
        area = QRectF(left, top, self.width() - left - right, self.height() - top - bottom)
        if summary is None or area.width() < 10 or area.height() < 10:
            return None
        end = max(summary.duration_s, 1e-3)
        return Frame(area, (-0.01 * end, 1.01 * end), y_span(summary))

    def _paint(self, painter: QPainter, summary: FileSummary) -> None:
        frame = self.frame()
        if frame is None:
            return
        area = frame.area
        font = QFont(painter.font())
        font.setPointSizeF(9.0)
        painter.setFont(font)
        self._paint_title(painter, summary, area)
        self._paint_axes(painter, frame)
        rate = summary.sample_rate_hz
        for gap in summary.gaps:
            a, b = frame.x(gap.first_index / rate), frame.x(gap.end_index / rate)
            painter.fillRect(QRectF(a, area.top(), max(1.0, b - a), area.height()), GAP_COLOUR)
        painter.setClipRect(area)
        for i, name in enumerate(summary.channel_names):
            if name.startswith("lvdt"):
                colour = QColor(hue(channel_kind(name)))
                self._paint_envelope(painter, frame, summary, i, colour)
        painter.setClipping(False)
        for event in summary.events:
            if event.kind in ROUTINE_EVENTS:
                continue
            colour = QColor(EVENT_COLOURS.get(event.kind, "#555555"))
            x = frame.x(event.sample_index / rate)
            painter.setPen(QPen(colour, 1, Qt.PenStyle.DotLine))
            painter.drawLine(QPointF(x, area.top()), QPointF(x, area.bottom()))
            painter.setPen(colour)
            painter.drawText(QPointF(x + 3, area.top() + 0.1 * area.height() + 10), event.kind)

    def _paint_title(self, painter: QPainter, summary: FileSummary, area: QRectF) -> None:
        parts = [(f"{Path(summary.path).name}: whole file (min/max)", QColor("#000000"), False)]
        if summary.simulated:
            parts.append((SIMULATED_LABEL, QColor(SIMULATED_COLOUR), True))
        metrics = painter.fontMetrics()
        space = metrics.horizontalAdvance("  ")
        widths = [metrics.horizontalAdvance(text) for text, _, _ in parts]
        x = area.center().x() - 0.5 * (sum(widths) + space * (len(parts) - 1))
        plain = QFont(painter.font())
        for (text, colour, bold), width in zip(parts, widths, strict=True):
            font = QFont(plain)
            font.setBold(bold)
            painter.setFont(font)
            painter.setPen(colour)
            painter.drawText(QPointF(x, area.top() - 12), text)
            x += width + space
        painter.setFont(plain)

    def _paint_axes(self, painter: QPainter, frame: Frame) -> None:
        area = frame.area
        metrics = painter.fontMetrics()
        grid = QPen(QColor(0, 0, 0, 40), 0)
        axis = QPen(QColor("#000000"), 0)
        t_ticks = nice_ticks(*frame.t_span, max(2, int(area.width() // 90)))
        y_ticks = nice_ticks(*frame.y_span, max(2, int(area.height() // 30)))
        t_step = t_ticks[1] - t_ticks[0] if len(t_ticks) > 1 else 1.0
        y_step = y_ticks[1] - y_ticks[0] if len(y_ticks) > 1 else 1.0
        for t in t_ticks:
            x = frame.x(t)
            painter.setPen(grid)
            painter.drawLine(QPointF(x, area.top()), QPointF(x, area.bottom()))
            painter.setPen(axis)
            painter.drawLine(QPointF(x, area.bottom()), QPointF(x, area.bottom() + 4))
            label = tick_label(t, t_step)
            width = metrics.horizontalAdvance(label)
            painter.drawText(QPointF(x - 0.5 * width, area.bottom() + 6 + metrics.ascent()), label)
        for v in y_ticks:
            y = frame.y(v)
            painter.setPen(grid)
            painter.drawLine(QPointF(area.left(), y), QPointF(area.right(), y))
            painter.setPen(axis)
            painter.drawLine(QPointF(area.left() - 4, y), QPointF(area.left(), y))
            label = tick_label(v, y_step)
            width = metrics.horizontalAdvance(label)
            painter.drawText(QPointF(area.left() - 6 - width, y + 0.35 * metrics.ascent()), label)
        painter.setPen(axis)
        painter.drawRect(area)
        name = "time (s)"
        width = metrics.horizontalAdvance(name)
        below = area.bottom() + 8 + metrics.ascent() + metrics.lineSpacing()
        painter.drawText(QPointF(area.center().x() - 0.5 * width, below), name)
        painter.save()
        painter.translate(metrics.ascent() + 1, area.center().y())
        painter.rotate(-90)
        unit = timeline_unit(self.summary) if self.summary is not None else "mm"
        painter.drawText(QPointF(-0.5 * metrics.horizontalAdvance(unit), 0), unit)
        painter.restore()

    @staticmethod
    def _paint_envelope(
        painter: QPainter, frame: Frame, summary: FileSummary, i: int, colour: QColor
    ) -> None:
        """One channel's min/max as the timeline draws it: a line through each bin's minimum
        and maximum in turn (a band where the tub vibrates), broken where a bin has no value."""
        xs = np.repeat(frame.x(summary.overview_times), 2)
        ys = np.empty(xs.size)
        ys[0::2] = frame.y(summary.overview_min[i])
        ys[1::2] = frame.y(summary.overview_max[i])
        finite = np.isfinite(ys)
        painter.setPen(QPen(colour, 0))
        # Each run of finite points one polyline: a bin without a value breaks the line.
        edges = np.flatnonzero(np.diff(np.concatenate(([0], finite.astype(np.int8), [0]))))
        for a, b in zip(edges[0::2], edges[1::2], strict=True):
            pairs = zip(xs[a:b].tolist(), ys[a:b].tolist(), strict=True)
            painter.drawPolyline(QPolygonF([QPointF(x, y) for x, y in pairs]))


def y_span(summary: FileSummary) -> tuple[float, float]:
    """The timeline's vertical range: the LVDTs' whole-file extremes, padded by 10 %."""
    values: list[float] = []
    if summary.overview_times.size:
        for i, name in enumerate(summary.channel_names):
            if name.startswith("lvdt"):
                values.append(float(np.nanmin(summary.overview_min[i])))
                values.append(float(np.nanmax(summary.overview_max[i])))
    finite = [v for v in values if math.isfinite(v)]
    low, high = (min(finite), max(finite)) if finite else (0.0, 1.0)
    pad = 0.1 * (high - low) or 1.0
    return low - pad, high + pad


class OpeningWindow(QMainWindow):
    """The window shown while the replay window loads: the file's overview as soon as it is
    read. ``ended`` (once) when the overview is painted, the file could not be read, the window
    was closed, or the overview was read but no paint came for ``PAINT_WAIT_MS`` (a window
    minimised or hidden is never painted: the replay window is loaded then all the same);
    ``opening()`` then hands the reader and what it has read to the replay window."""

    ended = Signal()

    def __init__(
        self, path: str, channel_map: dict[str, str] | None = None, salvage: bool = False
    ) -> None:
        super().__init__()
        self.setWindowTitle(f"hwm — replay — {Path(path).name}")
        self.resize(*WINDOW_SIZE)
        self.menuBar().addMenu("&File").setEnabled(False)  # the replay window's, to come
        self.picture = OverviewPicture()
        self.picture.painted.connect(self._painted)
        self.message = QLabel(f"opening {path} …")
        central = QWidget()
        layout = QVBoxLayout(central)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addWidget(self.picture)
        layout.addWidget(self.message)
        layout.addStretch(1)
        self.setCentralWidget(central)
        self.summary: FileSummary | None = None
        self.failure: str | None = None
        self.painted_at: float | None = None
        self.closed_early = False  # closed by the user before the overview was on screen
        self._ended = False
        # Not started until both requests are posted: the worker opens the file, then answers
        # the first window from the overview levels, then reads it whole.
        self.reader = FileReader(start=False)
        self.reader.opened.connect(self._opened)
        self.reader.failed.connect(self._failed)
        self.asked_at = time.perf_counter()
        self.reader.open(path, channel_map, salvage)
        self.asked = (0.0, DEFAULT_WINDOW_S, first_columns(self.width()))
        self.request = self.reader.read_window(*self.asked)
        self.reader.start()

    @Slot(object)
    def _opened(self, summary: object) -> None:
        assert isinstance(summary, FileSummary)
        self.summary = summary
        self.message.setText("loading the plots …")
        self.picture.show_summary(summary)
        QTimer.singleShot(PAINT_WAIT_MS, self._end)

    @Slot(str)
    def _failed(self, message: str) -> None:
        # Kept for the replay window (it says it), whether the file or its first window failed;
        # why the file could not be read is the one to say.
        if self.summary is None and self.failure is not None:
            return
        self.failure = message
        self.message.setText(f"cannot read: {message}")
        if self.summary is None:
            self._end()

    @Slot()
    def _painted(self) -> None:
        if self.painted_at is None and not self._ended:
            self.painted_at = time.perf_counter()
            self._end()

    @Slot()
    def _end(self) -> None:
        if not self._ended:
            self._ended = True
            self.ended.emit()

    def closeEvent(self, event: QCloseEvent) -> None:
        if not self._ended:
            self.closed_early = True
            self.reader.close()
            self._end()
        super().closeEvent(event)

    def opening(self) -> Opening:
        """The reader and what it has read, for the replay window; this window lets go of
        them (and of the reader's signals)."""
        self.reader.opened.disconnect(self._opened)
        self.reader.failed.disconnect(self._failed)
        return Opening(
            reader=self.reader,
            summary=self.summary,
            failure=self.failure,
            request=self.request,
            asked=self.asked,
            asked_at=self.asked_at,
            painted_at=self.painted_at,
        )
