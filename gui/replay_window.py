"""The replay window: a recording (HDF5 or TDMS) on a timeline, a window of it at full
resolution, and playback through the session's pipeline with the model re-run beside it.

Opening draws the whole file's min/max overview on the timeline first (the recorder's stored
levels: a 1-hour file opens at once), with events as lines and gaps as red bands; the chosen
window (drag or resize it on the timeline, or zoom the plots below) is read at full resolution
on the reader's thread and drawn a plot at a time, every plot's time axis on the window, with
one cursor whose readout gives every trace at its time. Play replays from the window's start at
×1 or ×N through ``open_replay`` (the same pipeline as `hwm replay`): the plots then follow the
session's display ring.

Its parts by role: playback ``gui/replay_playback.py`` (``PlayingWindow``), the exports
``gui/replay_export.py`` (``ExportingWindow``), which plots a file gets and what the cursor
reads out ``gui/replay_plots.py``; this module lays the window out, opens a file and draws
its windows.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QEvent, QObject, Qt, QTimer, Signal, Slot
from PySide6.QtGui import QAction, QCloseEvent, QPen
from PySide6.QtWidgets import (
    QComboBox,
    QFileDialog,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from gui.background import BackgroundCall
from gui.file_reader import FileReader, FileSummary, WindowData
from gui.pens import cell_colour, cell_pen, pen
from gui.plots import Line, make_line, new_plot, pixel_columns
from gui.replay_opening import (
    DEFAULT_WINDOW_S,
    TIMELINE_HEIGHT,
    WINDOW_SIZE,
    Opening,
    channel_kind,
    first_columns,
)
from gui.replay_playback import PlayingWindow
from gui.replay_plots import detail_rows, readout_text
from gui.replay_timeline import draw_timeline
from rig.figures.style import SIMULATED_LABEL, span_text
from rig.kinds import Kind

if TYPE_CHECKING:  # the replay pipeline is loaded when Play is first pressed, not to open a file
    from rig.replay.opening import ReplayPlan

FRAME_MS = 33
PAINT_WAIT_MS = 50  # the longest a new window's next plot waits for the last one's paint
PLAY_SPEEDS = (1.0, 2.0, 5.0, 10.0)
# A file on screen: its summary, the window drawn and the window last asked for.
_Shown = tuple[FileSummary, WindowData | None, tuple[float, float, int] | None]


class ReplayWindow(PlayingWindow):
    # The whole file's overview is on screen (the timeline painted), then the first window is
    # drawn on every plot: the two moments of opening a file (``opened_s``, ``first_window_s``).
    overview_shown = Signal()
    first_window_shown = Signal()

    def __init__(
        self,
        path: str | None = None,
        *,
        config_path: str | None = None,
        channel_map: dict[str, str] | None = None,
        salvage: bool = False,
        reader: FileReader | None = None,
        opening: Opening | None = None,
    ) -> None:
        """``path``: the file to open; or ``opening``: the file opened by the window shown
        first (gui.replay_opening), whose reader, summary and first window this one takes."""
        super().__init__()
        self.config_path = config_path
        self.channel_map = channel_map
        self.salvage = salvage  # a cut or damaged file opened (and played) at its intact samples
        self.summary: FileSummary | None = None
        self.window_data: WindowData | None = None  # the newest window: drawn, readout, export
        self.opened_s: float | None = None  # from open_file to the overview on screen
        self.first_window_s: float | None = None  # ... to the first window on every plot
        # When the overview was first on screen (time.perf_counter), here or in the window
        # shown first.
        self.overview_on_screen_at: float | None = None
        self.plan: ReplayPlan | None = None
        self._player: BackgroundCall | None = None
        self._stoppers: list[BackgroundCall] = []
        self._exports: list[BackgroundCall] = []
        self._awaiting = 0
        self._asked: tuple[float, float, int] | None = None  # the window last asked for
        # While another file is being opened: the file shown, its window and what was asked.
        self._before: _Shown | None = None
        self._drawn: list[tuple[int, bool] | None] = []  # per plot: the window it shows
        self._last_drawn = -1
        self._play_note: str | None = None  # how the last replay ended, said until the next window
        if opening is not None:
            reader = opening.reader
        self.reader = reader if reader is not None else FileReader()
        self.reader.setParent(self)
        self.reader.opened.connect(self._opened)
        self.reader.window_ready.connect(self._window_ready)
        self.reader.failed.connect(self._failed)
        self.resize(*WINDOW_SIZE)
        self._build()
        self._note.connect(self.message.setText)
        # The next plot is drawn once the last one is painted (the plots' view says when),
        # or after PAINT_WAIT_MS if no paint comes (a hidden window).
        self._stepper = QTimer(self)
        self._stepper.setSingleShot(True)
        self._stepper.timeout.connect(self._draw_step)
        self._awaiting_paint = False
        self.detail.viewport().installEventFilter(self)
        self._timer = QTimer(self)
        self._timer.setInterval(FRAME_MS)
        self._timer.timeout.connect(self._play_frame)
        self._timer.start()
        self.setWindowTitle("hwm — replay")
        if opening is not None:
            self._take_over(opening)
        elif path is not None:
            self.open_file(path)

    # -- layout ---------------------------------------------------------------------------------

    def _build(self) -> None:
        menu = self.menuBar().addMenu("&File")
        for text, slot in (
            ("&Open…", self._browse),
            ("Export view as &PNG…", self.export_png_dialog),
            ("Export view as &SVG…", self.export_svg_dialog),
            ("Export window as &CSV…", self.export_csv_dialog),
        ):
            action = QAction(text, self)
            action.triggered.connect(slot)
            menu.addAction(action)
        self.timeline_widget = pg.GraphicsLayoutWidget()
        self.timeline_widget.setBackground("w")
        self.timeline_widget.setMaximumHeight(TIMELINE_HEIGHT)
        self.timeline = new_plot(self.timeline_widget, 0, 0, "whole file", "mm", "time (s)", False)
        self.timeline.setMouseEnabled(x=False, y=False)
        self.region = pg.LinearRegionItem(values=(0.0, DEFAULT_WINDOW_S), movable=True)
        self.region.setZValue(10)
        self.region.sigRegionChanged.connect(self._region_moved)
        # Shown with a file: over an empty timeline it filled it, as if a file were there.
        self.region.setVisible(False)
        self.timeline.addItem(self.region)
        self.position = pg.InfiniteLine(angle=90, pen=pg.mkPen("#000000", width=2))
        self.position.setVisible(False)
        self.timeline.addItem(self.position)
        self._timeline_items: list[pg.GraphicsObject] = []

        self.detail = pg.GraphicsLayoutWidget()
        self.detail.setBackground("w")
        self.readout = QLabel("open a recording: File → Open")
        self.readout.setWordWrap(True)
        self.readout.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        # Room for the two lines every channel's readout takes from the start: a readout that
        # grows when the first window arrives would resize, and repaint, every plot above it.
        self.readout.setMinimumHeight(2 * self.readout.fontMetrics().lineSpacing())

        controls = QHBoxLayout()
        self.play_button = QPushButton("Play from the window's start")
        self.play_button.clicked.connect(self.play)
        self.speed = QComboBox()
        for s in PLAY_SPEEDS:
            self.speed.addItem(f"×{s:g}", s)
        self.stop_button = QPushButton("Stop")
        self.stop_button.clicked.connect(self.stop_playing)
        self.message = QLabel()
        for w in (self.play_button, self.speed, self.stop_button):
            controls.addWidget(w)
        controls.addWidget(self.message, 1)

        central = QWidget()
        layout = QVBoxLayout(central)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addWidget(self.timeline_widget)
        layout.addLayout(controls)
        layout.addWidget(self.detail, 1)
        layout.addWidget(self.readout)
        self.setCentralWidget(central)
        self.status = QLabel()
        self.statusBar().addWidget(self.status, 1)

    def _build_details(self, summary: FileSummary) -> None:
        d = self.detail
        d.clear()
        sim = summary.simulated
        rows = detail_rows(summary)
        self.detail_plots: list[pg.PlotItem] = []
        self.detail_curves: dict[str, Line] = {}
        self.cursors: list[pg.InfiniteLine] = []
        self._plot_traces: list[list[str]] = []
        for r, (title, channels, unit) in enumerate(rows):
            colours = (
                [(c, cell_colour(self._kind(c), i, len(channels))) for i, c in enumerate(channels)]
                if len(channels) > 1
                else []
            )
            last = r == len(rows) - 1
            plot = new_plot(d, r, 0, title, unit, "time (s)" if last else "", sim, names=colours)
            if not last:
                # One time scale under the stacked plots: the others keep their grid lines but
                # no tick labels, whose text is most of what re-ranging costs on every window.
                plot.getAxis("bottom").setStyle(showValues=False)
            plot.setMouseEnabled(x=True, y=False)
            # The time axes follow one another through the window (the region), not pyqtgraph's
            # links: a link moves every plot at once, which repaints them all in one go.
            plot.sigXRangeChanged.connect(self._zoomed)
            traces: list[str] = []
            for shade, c in enumerate(channels):
                kind = self._kind(c)
                count = len(channels)  # several: hues of their own (gui.pens.cell_pen)
                self._add(plot, c, cell_pen(kind, shade, count))
                self._add(plot, f"model_{c}", cell_pen(kind, shade, count, "model"))
                traces += [c, f"model_{c}"]
            if not channels:
                self._add(plot, "speed_rpm", pen("speed"))
                self._add(plot, "setpoint_rpm", pen("setpoint", "model"))
                traces += ["speed_rpm", "setpoint_rpm"]
            cursor = pg.InfiniteLine(angle=90, movable=True, pen=pg.mkPen("#444444", width=1))
            cursor.sigPositionChanged.connect(self._cursor_moved)
            plot.addItem(cursor, ignoreBounds=True)
            self.cursors.append(cursor)
            self.detail_plots.append(plot)
            self._plot_traces.append(traces)
        self._drawn = [None] * len(self.detail_plots)

    def _kind(self, channel: str) -> Kind:
        return channel_kind(channel)

    def _add(self, plot: pg.PlotItem, name: str, qpen: QPen) -> None:
        # A path painted by Qt alone, not a PlotDataItem or PlotCurveItem: the data is
        # decimated already, and those paint (and work out their bounds) in Python (a cell's
        # wider pen, several on one plot, is painted through Python: gui.plots.WideLine).
        item = make_line(qpen)
        plot.addItem(item)
        self.detail_curves[name] = item

    # -- opening ---------------------------------------------------------------------------------

    def open_file(self, path: str) -> None:
        self.stop_playing()
        self.message.setText(f"opening {path} …")
        self._opened_at = time.perf_counter()
        # What is on screen, kept until the new file is open: the reader keeps its file open
        # when the new one cannot be opened, and the window goes on showing it.
        self._before = (
            (self.summary, self.window_data, self._asked) if self.summary is not None else None
        )
        self.summary = None
        self.window_data = None
        self.opened_s = None
        self.first_window_s = None
        self._asked = (0.0, DEFAULT_WINDOW_S, first_columns(self.width()))
        self.reader.open(path, self.channel_map, self.salvage)
        # The first window is asked for at once: the reader answers it from the overview levels
        # right after the file's summary, then reads it whole while this thread lays out the
        # plots (their width is not known yet: the window's is near it).
        self._awaiting = self.reader.read_window(*self._asked)

    def _take_over(self, opening: Opening) -> None:
        """The file as the window shown first opened it: its overview was on screen there, the
        first window is asked for (and may be here already)."""
        self._opened_at = opening.asked_at
        self._asked = opening.asked
        self._awaiting = opening.request
        if opening.painted_at is not None:
            self.overview_on_screen_at = opening.painted_at
            self.opened_s = opening.painted_at - opening.asked_at
        if opening.summary is not None:
            self._opened(opening.summary)
            self._window_ready()  # an answer that came while this window was built
        if opening.failure is not None:
            self._failed(opening.failure)

    @Slot()
    def _browse(self) -> None:
        name, _ = QFileDialog.getOpenFileName(
            self, "Open a recording", "", "Recordings (*.h5 *.hdf5 *.tdms);;All files (*)"
        )
        if name:
            self.open_file(name)

    @Slot(object)
    def _opened(self, summary: object) -> None:
        assert isinstance(summary, FileSummary)
        self._before = None
        self.summary = summary
        self.message.setText("")
        name = Path(summary.path).name
        title = f"hwm — replay — {name}"
        if summary.simulated:
            title += f" — {SIMULATED_LABEL}"
        self.setWindowTitle(title)
        self._draw_timeline(summary)
        self.region.blockSignals(True)
        self.region.setBounds((0.0, summary.duration_s))
        self.region.setRegion((0.0, min(DEFAULT_WINDOW_S, summary.duration_s)))
        self.region.blockSignals(False)
        self.region.setVisible(True)
        # Nothing of the plots is painted until the first window is drawn on them all: a paint
        # of empty plots now would only delay it. They are built once the timeline is on
        # screen (a timer runs after the paint this asks for): the whole file shows first.
        self.detail.setUpdatesEnabled(False)
        self.detail.clear()
        self.detail_plots = []
        QTimer.singleShot(0, self._lay_out)
        self.status.setText(
            f"{name}: {summary.duration_s:.1f} s at {summary.sample_rate_hz:g} S/s, "
            f"{len(summary.channel_names)} channels, {len(summary.events)} events, "
            f"{len(summary.gaps)} gaps ({sum(g.count for g in summary.gaps)} samples lost)"
        )

    @Slot()
    def _lay_out(self) -> None:
        summary = self.summary
        if summary is None:
            return
        if self.opened_s is None:
            self.overview_on_screen_at = time.perf_counter()
            self.opened_s = self.overview_on_screen_at - self._opened_at
        self.overview_shown.emit()
        self._build_details(summary)
        self.detail.ci.layout.activate()
        waiting = self.window_data
        if waiting is not None:  # the first window came in while the plots were not built
            self.window_data = None
            self._show_window(waiting)

    def _draw_timeline(self, summary: FileSummary) -> None:
        for item in self._timeline_items:
            self.timeline.removeItem(item)
        self._timeline_items = draw_timeline(self.timeline, summary)

    # -- the window ------------------------------------------------------------------------------

    @Slot()
    def _region_moved(self) -> None:
        # The plots below move when the window's samples are there: moving them now would
        # repaint them once more, over samples they do not have.
        if not self.playing:
            self._play_note = None  # a window of the user's own: the replay's end is old news
            self._request_window()

    @Slot(object, object)
    def _zoomed(self, _view: object, span: object) -> None:
        """A plot zoomed or panned by the mouse: the window follows it, the others with it."""
        if self.playing or self.summary is None:
            return
        self._play_note = None
        start, end = (float(v) for v in span)  # type: ignore[attr-defined]
        self.region.blockSignals(True)
        self.region.setRegion((max(0.0, start), min(self.summary.duration_s, end)))
        self.region.blockSignals(False)
        self._request_window()

    @Slot()
    def _request_window(self) -> None:
        if self.summary is None:
            return
        start, end = self.region.getRegion()
        columns = pixel_columns(self.detail_plots[0]) if self.detail_plots else 1000
        asked = (float(start), float(end), columns)
        if asked == self._asked:
            # Asked already, and drawn or on its way (a wheel zoomed out past the file's ends
            # sets the same window again at every step): nothing to read, nothing to repaint.
            return
        self._asked = asked
        self._awaiting = self.reader.read_window(*asked)

    @Slot()
    def _window_ready(self) -> None:
        data = self.reader.take_window()
        if data is None or self.playing or self.summary is None:
            return  # taken already (signals queued while the GUI was busy), or not wanted now
        if not self.detail_plots:  # laid out in a moment: drawn then
            self.window_data = data
            return
        self._show_window(data)

    def _show_window(self, data: WindowData) -> None:
        self.window_data = data
        self._show_readout(0.5 * (data.start_s + data.end_s))
        if data.preview:
            kind = "min/max overview, reading the samples …"
        elif data.full:
            kind = "full resolution"
        else:
            kind = "min/max overview (zoom in for samples)"
        text = f"window {span_text(data.start_s, data.end_s, 2)} s, {kind}"
        # How the last replay ended stays said beside the window read again after it.
        self.message.setText(f"{self._play_note} · {text}" if self._play_note else text)
        if all(key is None for key in self._drawn):
            # The first window of a file: every plot at once, there is nothing to scrub yet.
            for k in range(len(self.detail_plots)):
                self._draw_plot(k, data)
            # Painted once the scene has taken in what changed (its own queued work, which
            # would ask for a second paint after a first one now).
            QTimer.singleShot(0, self._show_details)
        elif not self._stepper.isActive():
            self._draw_step()

    @Slot()
    def _draw_step(self) -> None:
        """Draw the newest window on one plot whose drawing is older, then let the event loop
        paint it before the next: a scrub step costs the GUI thread one plot's redraw at a
        time (a few ms), never all of them in one go. Round robin from the last plot drawn,
        so that windows arriving faster than a sweep still reach every plot."""
        data = self.window_data
        if data is None or self.playing:
            return
        n = len(self.detail_plots)
        for offset in range(1, n + 1):
            k = (self._last_drawn + offset) % n
            if self._drawn[k] != data.key:
                self._draw_plot(k, data)
                # Not at once: the scene hands a change to its view a turn or two of the event
                # loop later, so the next plot drawn now would be painted with this one, two
                # plots' paint in one turn. Paced by the paint, each turn paints one plot.
                self._awaiting_paint = True
                self._stepper.start(PAINT_WAIT_MS)
                return

    def _draw_plot(self, k: int, data: WindowData) -> None:
        plot = self.detail_plots[k]
        empty = (np.empty(0), np.empty(0))
        traces = self._plot_traces[k]
        for name in traces:
            self.detail_curves[name].setData(*data.traces.get(name, empty))
        # The region, not the window's own span: a drag has moved on while it was read, and a
        # plot being zoomed by the mouse must not be sent back.
        start, end = self.region.getRegion()
        plot.blockSignals(True)
        plot.setXRange(float(start), float(end), padding=0.0)
        plot.blockSignals(False)
        span = data.span_of(traces)
        if span is not None:
            _follow_range(plot, span)
        cursor = self.cursors[k]
        cursor.blockSignals(True)
        cursor.setValue(0.5 * (data.start_s + data.end_s))
        cursor.blockSignals(False)
        # pyqtgraph moves a plot's contents to a new range just before painting it, which
        # makes that paint ask for a second one: moved here, the plot is painted once.
        plot.vb.updateMatrix()
        self._drawn[k] = data.key
        self._last_drawn = k

    def eventFilter(self, watched: QObject, event: QEvent) -> bool:
        if (
            self._awaiting_paint
            and event.type() == QEvent.Type.Paint
            and watched is self.detail.viewport()
        ):
            self._awaiting_paint = False
            self._stepper.start(0)  # runs once this paint is done
        return False

    @property
    def drawn(self) -> bool:
        """Every plot shows ``window_data``, read from the file as asked (not the quick look
        from the overview levels that opening a file draws first)."""
        data = self.window_data
        return (
            data is not None
            and not data.preview
            and bool(self._drawn)
            and all(key == data.key for key in self._drawn)
        )

    @Slot()
    def _show_details(self) -> None:
        self.detail.setUpdatesEnabled(True)
        if self.first_window_s is None:
            self.first_window_s = time.perf_counter() - self._opened_at
            self.first_window_shown.emit()

    @Slot(str)
    def _failed(self, message: str) -> None:
        self.detail.setUpdatesEnabled(True)
        self._asked = None  # asking for the same window again tries again
        before, self._before = self._before, None
        if before is not None and self.summary is None:  # another file could not be opened
            self.summary, self.window_data, self._asked = before
            shown = Path(self.summary.path).name
            self.message.setText(f"cannot read: {message} (still showing {shown})")
            return
        self.message.setText(f"cannot read: {message}")

    @Slot(object)
    def _cursor_moved(self, line: object) -> None:
        assert isinstance(line, pg.InfiniteLine)
        at = float(line.value())
        for cursor in self.cursors:
            if cursor is not line:
                cursor.blockSignals(True)
                cursor.setValue(at)
                cursor.blockSignals(False)
        self._show_readout(at)

    def _show_readout(self, at: float) -> None:
        data = self.window_data
        summary = self.summary
        if data is None or summary is None:
            return
        self.readout.setText(readout_text(data, summary, at))

    # -- closing ---------------------------------------------------------------------------------

    def shutdown(self) -> None:
        """Stop playing, the reader thread and the file (idempotent)."""
        self._timer.stop()
        self.stop_playing()
        if self._player is not None:
            self._player.join(10.0)
            if self.plan is not None:
                self.stop_playing()
        for stopper in self._stoppers:
            stopper.join(15.0)
        for export in self._exports:  # a file half written is worse than a moment's wait
            export.join(120.0)
        self.reader.close()

    def closeEvent(self, event: QCloseEvent) -> None:
        self.shutdown()
        super().closeEvent(event)


def _follow_range(plot: pg.PlotItem, span: tuple[float, float]) -> None:
    """Set the y range only when the data leaves it or fills less than half of it: each new
    range rebuilds the axis, which scrubbing would otherwise do for every window."""
    low, high = plot.viewRange()[1]
    new_low, new_high = span
    inside = low <= new_low and new_high <= high
    if inside and (new_high - new_low) >= 0.5 * (high - low):
        return
    plot.setYRange(new_low, new_high, padding=0.0)
