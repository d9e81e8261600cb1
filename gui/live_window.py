"""The live window: the rig run from the operator's seat.

The window owns no state of the rig. It starts the run in a process of its own
(``rig.live_process``: the session and its recorder, built by ``rig.session.live_run``) from a
background thread, then reads it: one ``QTimer`` on the GUI thread pulls the run's latest
snapshot and the display ring's new samples (shared memory) about 30 times a second and hands
each existing curve its data, decimated to two points per pixel column; ranges, the table, the
revolution plots and the status line are refreshed a few times a second. Operator actions go to
the session's control API in that process, which carries them out between blocks. A frozen
window (a modal dialog, a slow redraw, a loop holding this interpreter's lock) only skips
frames: the card, the session and the recorder never wait for it.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from typing import Any

from PySide6.QtCore import Qt, QTimer, Signal, Slot
from PySide6.QtGui import QCloseEvent, QFont
from PySide6.QtWidgets import (
    QComboBox,
    QHBoxLayout,
    QLabel,
    QMainWindow,
    QScrollArea,
    QSpinBox,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from gui.background import BackgroundCall
from gui.comparison_table import ComparisonTable
from gui.decimate import ColumnStrip
from gui.frame_pacing import SLOW_S, TICK_S, DisplayClock, FramePacer
from gui.live_controls import LiveControls, decimals_for
from gui.live_drawing import ALARM_KINDS, SLOW_PARTS, LiveDrawing
from gui.live_plots import LivePlots, RingCurve, TimedGraphics
from gui.plots import (
    Ranges,
)
from gui.revolution_view import RevolutionView
from rig.config import RigConfig
from rig.figures.style import (
    SIMULATED_COLOUR,
    SIMULATED_LABEL,
    TRIPPED_COLOUR,
)
from rig.live_process import LiveProcess, SharedRing
from rig.session.live_run import LiveRequest, load_rig

TIME_WINDOWS_S = (10.0, 5.0, 2.0, 1.0, 0.5)
# the window's views, its tabs in order, by the names ``hwm gui --view`` takes
VIEWS = ("traces", "revolutions")


def _widget_of(layout: QHBoxLayout) -> QWidget:
    widget = QWidget()
    widget.setLayout(layout)
    return widget


class LiveWindow(LiveControls, LivePlots, LiveDrawing, QMainWindow):
    # the first full frame: every plot drawn over the whole time window and a revolution
    # compared, or the run ended or could not start (``hwm gui --screenshot FILE`` alone)
    full_frame_drawn = Signal()

    def __init__(
        self,
        request: LiveRequest,
        *,
        start: bool = False,
        clock: Callable[[], float] = time.perf_counter,
        view: str = VIEWS[0],
    ) -> None:
        super().__init__()
        if view not in VIEWS:
            raise ValueError(f"view {view!r}: one of {', '.join(VIEWS)}")
        # paced by the thread's CPU, timed (the status line) by the wall clock; a test's clock
        # does both
        self.pacer = FramePacer(
            clock,
            cpu_clock=time.thread_time if clock is time.perf_counter else None,
            slow_s=SLOW_S / len(SLOW_PARTS),  # each part every SLOW_S, one a frame in turn
        )
        self._slow_turn = 0
        self.display_clock = DisplayClock()
        self._clock = clock
        self.request = request
        self.session: LiveProcess | None = None
        self._starting: LiveProcess | None = None  # set by the start's thread, closed on exit
        self._closed = False
        self._builder: BackgroundCall | None = None
        self._tare: BackgroundCall | None = None
        self.config: RigConfig = load_rig(request.config_path)
        self.frames_drawn = 0
        self._events_seen = 0
        self.full_frame_s: float | None = None  # when the first full frame was drawn
        self._revolutions_drawn = 0
        self._shown_s: float | None = None  # the time the traces show at their right edge
        # the time the setpoint and drift marks are placed at (the traces', to their pixel)
        self._placed_s: float | None = None
        self._drift_marks = []
        self._setpoints: deque[tuple[float, float]] = deque(maxlen=4000)
        self._setpoint_seen = self._setpoint_until = -float("inf")
        self._unacknowledged = 0
        self._tail: SharedRing | None = None
        self._strip: ColumnStrip | None = None
        self._orbit: tuple[Any, Any] | None = None
        self._orbit_revolutions = -1
        self._range_keeper = Ranges()
        self._window_s = self.config.session.display_seconds  # the traces' time window
        self.resize(1600, 1000)
        self._build()
        self.views.setCurrentIndex(VIEWS.index(view))
        # the display clock: a frame (when one is due) at every tick, whatever the blocks do
        self._timer = QTimer(self)
        self._timer.setTimerType(Qt.TimerType.PreciseTimer)
        # ticking at twice the frame rate: a frame held back (a slow one before it, a wait for
        # a core) is drawn within half a frame of being due, not a whole tick later; the pacer
        # keeps the frames themselves to at most 60 a second
        self._timer.setInterval(round(TICK_S * 1e3))
        self._timer.timeout.connect(self.redraw)
        self._timer.start()
        self._show_idle()
        if start:
            QTimer.singleShot(0, self.start_run)
        else:  # no run asked for: the idle window is whole once it is shown
            QTimer.singleShot(0, self._full_frame)

    # -- layout -------------------------------------------------------------------------------

    @property
    def simulated(self) -> bool:
        """The simulated card is named; or the run on the screen came from a card whose data
        are simulated (a device NI MAX simulates: generated waveforms, whatever its name)."""
        if self.session is not None and self.session.simulated:
            return True
        return self.device.currentText().strip().lower() == "sim"

    def _build(self) -> None:
        self.banner = QLabel()
        self.banner.setAlignment(Qt.AlignmentFlag.AlignCenter)
        font = QFont()
        font.setPointSize(13)
        font.setBold(True)
        self.banner.setFont(font)
        self.banner.setMinimumHeight(34)

        controls = QWidget()
        side = QVBoxLayout(controls)
        side.setContentsMargins(4, 4, 4, 4)
        side.addWidget(self._run_box())
        side.addWidget(self._speed_box())
        side.addWidget(self._record_box())
        side.addWidget(self._alarm_box(), 1)
        self.message = QLabel()
        self.message.setWordWrap(True)
        self.message.setStyleSheet(f"color: {TRIPPED_COLOUR}")
        side.addWidget(self.message)
        scroll = QScrollArea()
        scroll.setWidget(controls)
        scroll.setWidgetResizable(True)
        scroll.setFixedWidth(310)

        self.graphics = TimedGraphics(self.pacer.painted, clock=self._clock)
        self.graphics.setBackground("w")
        self.revolution_graphics = TimedGraphics(self.pacer.painted, clock=self._clock)
        self.revolution_graphics.setBackground("w")
        self.revolution_view = RevolutionView(self.revolution_graphics)
        self._build_plots()
        self.views = QTabWidget()
        self.views.addTab(self.graphics, "traces")
        self.views.addTab(self.revolution_graphics, "last revolutions")
        self.views.currentChanged.connect(self._view_chosen)
        self.time_window = QComboBox()
        self.time_window.addItems([f"{s:g} s" for s in TIME_WINDOWS_S])
        self.time_window.setCurrentIndex(0)
        self.time_window.currentIndexChanged.connect(self._time_window_chosen)
        self.revolution_count = QSpinBox()
        self.revolution_count.setRange(1, 20)
        self.revolution_count.setValue(self.revolution_view.count)
        self.revolution_count.valueChanged.connect(self._revolution_count_chosen)
        bar = QHBoxLayout()
        bar.setContentsMargins(4, 0, 4, 0)
        bar.addWidget(QLabel("time window"))
        bar.addWidget(self.time_window)
        bar.addSpacing(16)
        bar.addWidget(QLabel("last revolutions shown"))
        bar.addWidget(self.revolution_count)
        bar.addStretch(1)
        self.views.setCornerWidget(_widget_of(bar), Qt.Corner.TopRightCorner)
        self.table = ComparisonTable()
        self.table.setFixedWidth(340)
        body = QWidget()
        row = QHBoxLayout(body)
        row.setContentsMargins(0, 0, 0, 0)
        row.addWidget(scroll)
        row.addWidget(self.views, 1)
        row.addWidget(self.table)
        central = QWidget()
        layout = QVBoxLayout(central)
        layout.setContentsMargins(2, 2, 2, 2)
        layout.addWidget(self.banner)
        layout.addWidget(body, 1)
        self.setCentralWidget(central)
        self.status = QLabel()
        self.status.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        self.statusBar().addWidget(self.status, 1)

    # -- titles and the interlock banner --------------------------------------------------------

    def _title(self, state: str) -> None:
        name = self.device.currentText()
        card = name if not self.simulated else "simulated USB-6251"
        if self.simulated and name.strip().lower() != "sim":
            card = f"{name} (simulated by NI MAX)"
        label = f"hwm — live — {card} — {state}"
        if self.simulated:
            label += f" — {SIMULATED_LABEL}"
        self.setWindowTitle(label)

    def _show_idle(self) -> None:
        self._title("idle")
        self._banner("interlock: no run", "#666666")
        self._buttons(running=False)
        self.status.setText("no run")

    def _banner(self, text: str, colour: str) -> None:
        sim = (
            f"&nbsp;&nbsp;<span style='background:{SIMULATED_COLOUR}; color:white'>"
            f"&nbsp;{SIMULATED_LABEL}&nbsp;</span>"
            if self.simulated
            else ""
        )
        if self.banner.text() != f"{text}{sim}":
            self.banner.setText(f"{text}{sim}")
        style = f"background: {colour}; color: white; padding: 4px"
        if self.banner.styleSheet() != style:  # a new style sheet re-polishes the widget
            self.banner.setStyleSheet(style)

    @Slot()
    def start_run(self) -> None:
        if self._builder is not None and self._builder.running:
            return
        if self.session is not None and not self.session.wait(0):
            return
        try:
            request = self.request_from_controls()
            self.config = load_rig(request.config_path)
        except ValueError as error:
            self._say(str(error))
            return
        self._say("")
        self.start_button.setEnabled(False)
        self._title("starting")
        if self.session is not None:
            self.session.close()  # the last run's: ended, its ring still mapped here

        def start() -> LiveProcess:
            self._starting = LiveProcess.start(request)
            return self._starting

        self._builder = BackgroundCall("start", start, self)
        self._builder.done.connect(self._started)
        self._builder.failed.connect(self._start_failed)
        self._builder.start()

    @Slot(object)
    def _started(self, session: object) -> None:
        assert isinstance(session, LiveProcess)
        if self._closed:  # the window closed while the run was starting
            session.close()
            return
        self.session = session
        self._build_plots()
        self._setpoints.clear()
        self._setpoint_seen = self._setpoint_until = -float("inf")
        self._events_seen = 0
        self._drift_marks = []
        self.alarm_list.clear()
        self._unacknowledged = 0
        self._tail = session.display  # the run's ring in shared memory, read by its tail
        self._strip = None
        self._model_rows(session.display.names)
        self._buttons(running=True)
        self.drive_enable.setChecked(session.profile is not None)

    @Slot(int)
    def _view_chosen(self, _index: int) -> None:
        self.draw_now()

    @Slot(int)
    def _time_window_chosen(self, index: int) -> None:
        """The traces over the last ``TIME_WINDOWS_S[index]`` seconds: envelopes over many
        revolutions, the waveforms over a few (``gui.scrolling_traces.envelope_columns``)."""
        self.show_time_window(TIME_WINDOWS_S[index])

    def show_time_window(self, seconds: float) -> None:
        seconds = min(seconds, self.config.session.display_seconds)
        self._window_s = seconds
        self.time_plots[0].setXRange(-seconds, 0.0, padding=0.0)
        self.draw_now()

    @Slot(int)
    def _revolution_count_chosen(self, count: int) -> None:
        self.revolution_view.set_count(count)
        self.draw_now()

    @Slot(str)
    def _start_failed(self, message: str) -> None:
        self._say(f"cannot start: {message}")
        self._show_idle()
        self._full_frame()

    @property
    def view(self) -> str:
        """The view shown (``VIEWS``)."""
        return VIEWS[self.views.currentIndex()]

    def _full_frame(self) -> None:
        if self.full_frame_s is None:
            self.full_frame_s = self._clock()
            self.full_frame_drawn.emit()

    # -- closing ---------------------------------------------------------------------------------

    def shutdown(self, timeout_s: float = 30.0) -> None:
        """End the run (drained, recorded, safe state; its process gone, its ring unlinked) and
        every background thread."""
        self._timer.stop()
        self._closed = True
        for call in (self._builder, self._tare):
            if call is not None:
                call.join(timeout_s)
        for run in {id(r): r for r in (self.session, self._starting) if r is not None}.values():
            run.close(timeout_s)

    def closeEvent(self, event: QCloseEvent) -> None:
        self.shutdown()
        super().closeEvent(event)


__all__ = [
    "ALARM_KINDS",
    "TIME_WINDOWS_S",
    "VIEWS",
    "LiveWindow",
    "RingCurve",
    "TimedGraphics",
    "decimals_for",
]
