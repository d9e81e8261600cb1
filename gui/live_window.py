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

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt, QTimer, Slot
from PySide6.QtGui import QCloseEvent, QFont, QPaintEvent
from PySide6.QtWidgets import (
    QButtonGroup,
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QLineEdit,
    QListWidget,
    QListWidgetItem,
    QMainWindow,
    QPlainTextEdit,
    QPushButton,
    QRadioButton,
    QScrollArea,
    QVBoxLayout,
    QWidget,
)

from gui.background import BackgroundCall
from gui.comparison_table import ComparisonTable
from gui.decimate import ColumnStrip, min_max
from gui.frame_pacing import FRAME_S, FramePacer
from gui.pens import pen
from gui.plots import (
    LINE_KEY,
    Line,
    Ranges,
    RevolutionArrays,
    add_curve,
    data_range,
    new_plot,
    pixel_columns,
    title_html,
)
from gui.scrolling_traces import ScrollingTraces, StripTrace
from rig.analysis.revolution import RevolutionFigures
from rig.analysis.run_up import binned_run_up
from rig.config import RigConfig
from rig.figures.style import (
    NORMAL_COLOUR,
    SIMULATED_COLOUR,
    SIMULATED_LABEL,
    TRIPPED_COLOUR,
    WARNING_COLOUR,
    Role,
    hue,
)
from rig.kinds import Kind, kind_of_channel
from rig.live_process import LiveProcess, SharedRing
from rig.session import ControlRefused, SessionEvent, Snapshot
from rig.session.live_run import LiveRequest, load_rig, tare_cells

ALARM_KINDS = ("alarm", "interlock", "fault")


@dataclass(slots=True)
class RingCurve:
    """A trace of the display ring (``row`` None: not in the ring) on a time plot."""

    item: StripTrace
    row: int | None
    label: str
    plot: pg.PlotItem


class TimedGraphics(pg.GraphicsLayoutWidget):
    """The plots' view, telling how long each of its paints took: the paint is a frame's
    dearest part, and the frame's time on the status line includes it."""

    def __init__(self, painted: Callable[[float], None], clock: Callable[[], float]) -> None:
        super().__init__()
        self._painted, self._clock = painted, clock

    def paintEvent(self, ev: QPaintEvent) -> None:
        began = self._clock()
        super().paintEvent(ev)
        self._painted(self._clock() - began)


def decimals_for(value: float | None, least: int, most: int = 6) -> int:
    """The decimals a spin box needs to hold ``value`` as given: a length or speed from the
    command line is started from the controls, and a box of fewer decimals rounded it
    (``--seconds 0.04`` ran until stopped, ``--rpm 450.6`` at 451 rpm)."""
    if value is None or not math.isfinite(value):
        return least
    return next((d for d in range(least, most) if round(value, d) == value), most)


class LiveWindow(QMainWindow):
    def __init__(
        self,
        request: LiveRequest,
        *,
        start: bool = False,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        super().__init__()
        self.pacer = FramePacer(clock)
        self._clock = clock
        self.request = request
        self.session: LiveProcess | None = None
        self._starting: LiveProcess | None = None  # set by the start's thread, closed on exit
        self._closed = False
        self._builder: BackgroundCall | None = None
        self._tare: BackgroundCall | None = None
        self.config: RigConfig = load_rig(request.config_path)
        self.frames_drawn = 0
        self._last_drawn_samples = -1
        self._events_seen = 0
        self._revolutions: list[RevolutionFigures] = []
        self._setpoints: deque[tuple[float, float]] = deque(maxlen=4000)
        self._setpoint_seen = self._setpoint_until = -float("inf")
        self._unacknowledged = 0
        self._tail: SharedRing | None = None
        self._strip: ColumnStrip | None = None
        self._orbit: tuple[Any, Any] | None = None
        self._orbit_revolutions = -1
        self._revolution_arrays = RevolutionArrays()
        self._range_keeper = Ranges()
        self.resize(1600, 1000)
        self._build()
        self._timer = QTimer(self)
        self._timer.setInterval(round(FRAME_S * 1e3))
        self._timer.timeout.connect(self.redraw)
        self._timer.start()
        self._show_idle()
        if start:
            QTimer.singleShot(0, self.start_run)

    # -- layout -------------------------------------------------------------------------------

    @property
    def simulated(self) -> bool:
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
        self._build_plots()
        self.table = ComparisonTable()
        self.table.setFixedWidth(340)
        body = QWidget()
        row = QHBoxLayout(body)
        row.setContentsMargins(0, 0, 0, 0)
        row.addWidget(scroll)
        row.addWidget(self.graphics, 1)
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

    def _run_box(self) -> QGroupBox:
        box = QGroupBox("Run")
        form = QFormLayout(box)
        self.device = QComboBox()
        self.device.setEditable(True)
        self.device.addItems(["sim", "Dev1"])
        self.device.setCurrentText(self.request.device)
        self.device.currentTextChanged.connect(self._device_changed)
        form.addRow("card", self.device)
        self.rig_file = QLineEdit(self.request.config_path or "")
        self.rig_file.setPlaceholderText("bundled paper rig")
        browse = QPushButton("…")
        browse.setMaximumWidth(28)
        browse.clicked.connect(self._browse_rig)
        row = QHBoxLayout()
        row.addWidget(self.rig_file)
        row.addWidget(browse)
        form.addRow("rig file", row)
        self.length = QDoubleSpinBox()
        # A length given on the command line is held whatever it is (a box clamps silently).
        self.length.setRange(0.0, max(1e6, self.request.seconds or 0.0))
        self.length.setDecimals(decimals_for(self.request.seconds, least=1))
        self.length.setSuffix(" s")
        self.length.setSpecialValueText("until stopped")
        self.length.setValue(self.request.seconds or 0.0)
        form.addRow("length", self.length)
        buttons = QHBoxLayout()
        self.start_button = QPushButton("Start")
        self.start_button.clicked.connect(self.start_run)
        self.stop_button = QPushButton("Stop")
        self.stop_button.clicked.connect(self.stop_run)
        buttons.addWidget(self.start_button)
        buttons.addWidget(self.stop_button)
        form.addRow(buttons)
        self.tare_button = QPushButton("Tare load cells (drum at rest)")
        self.tare_button.clicked.connect(self.tare)
        form.addRow(self.tare_button)
        return box

    def _speed_box(self) -> QGroupBox:
        box = QGroupBox("Speed")
        form = QFormLayout(box)
        self.constant = QRadioButton("constant")
        self.profiled = QRadioButton("profile")
        group = QButtonGroup(box)
        group.addButton(self.constant)
        group.addButton(self.profiled)
        self.rpm = QDoubleSpinBox()
        self.rpm.setRange(0.0, 5000.0)
        self.rpm.setDecimals(decimals_for(self.request.rpm, least=0))
        self.rpm.setSuffix(" rpm")
        self.rpm.setValue(self.request.rpm if self.request.rpm is not None else 600.0)
        self.profile_file = QLineEdit(self.request.profile_path or "")
        self.profile_file.setPlaceholderText("rig file's profile")
        (self.constant if self.request.rpm is not None else self.profiled).setChecked(True)
        form.addRow(self.constant, self.rpm)
        form.addRow(self.profiled, self.profile_file)
        self.set_speed_button = QPushButton("Set speed now")
        self.set_speed_button.clicked.connect(self.set_speed)
        self.resume_button = QPushButton("Resume profile")
        self.resume_button.clicked.connect(self.resume_profile)
        row = QHBoxLayout()
        row.addWidget(self.set_speed_button)
        row.addWidget(self.resume_button)
        form.addRow(row)
        self.drive_enable = QCheckBox("drive enabled")
        self.drive_enable.clicked.connect(self.enable_drive)
        form.addRow(self.drive_enable)
        return box

    def _record_box(self) -> QGroupBox:
        box = QGroupBox("Record")
        form = QFormLayout(box)
        self.record = QCheckBox("record the run")
        self.record.setChecked(self.request.record is not None)
        form.addRow(self.record)
        self.record_file = QLineEdit(str(self.request.record or ""))
        self.record_file.setPlaceholderText("hwm-run-<time>.h5")
        form.addRow("file", self.record_file)
        self.operator = QLineEdit(self.request.operator)
        form.addRow("operator", self.operator)
        self.notes = QPlainTextEdit(self.request.notes)
        self.notes.setMaximumHeight(48)
        form.addRow("notes", self.notes)
        self.properties = QPlainTextEdit(
            "\n".join(f"{k} = {v}" for k, v in self.request.test_properties.items())
        )
        self.properties.setPlaceholderText("test properties, one per line: key = value")
        self.properties.setMaximumHeight(48)
        form.addRow("test", self.properties)
        return box

    def _alarm_box(self) -> QGroupBox:
        box = QGroupBox("Alarms and interlock")
        layout = QVBoxLayout(box)
        self.alarm_list = QListWidget()
        self.alarm_list.setWordWrap(True)
        layout.addWidget(self.alarm_list, 1)
        row = QHBoxLayout()
        self.ack_button = QPushButton("Acknowledge")
        self.ack_button.clicked.connect(self.acknowledge)
        self.reset_button = QPushButton("Reset interlock")
        self.reset_button.clicked.connect(self.reset_interlock)
        row.addWidget(self.ack_button)
        row.addWidget(self.reset_button)
        layout.addLayout(row)
        return box

    def _build_plots(self) -> None:
        g = self.graphics
        g.clear()
        # new plots: nothing of the last run's is drawn on them yet
        self._orbit, self._orbit_revolutions = None, -1
        self._revolution_arrays = RevolutionArrays()
        self._range_keeper = Ranges()
        sim = self.simulated
        cfg = self.config
        seconds = cfg.session.display_seconds
        bottom = "time before now (s)"
        self.time_plots: list[pg.PlotItem] = []
        self.curves: list[RingCurve] = []
        self._axis_rows: dict[str, list[int]] = {}
        lx, ly = cfg.lvdt("x"), cfg.lvdt("y")
        names = [c.name for c in cfg.channels]
        self._names = names
        plots: dict[str, pg.PlotItem] = {}
        springs = [c for c in cfg.channels if c.sensor == "spring_cell"]
        dampers = [c for c in cfg.channels if c.sensor == "damper_cell"]
        cell_names = {
            "springs": [(c.name, hue("spring_force", i)) for i, c in enumerate(springs)],
            "dampers": [(c.name, hue("damper_force", i)) for i, c in enumerate(dampers)],
            "speed": [("speed in use", hue("speed")), ("╍ setpoint", hue("setpoint"))],
        }
        layout_rows = [
            ("x", "x (mm)", f"x (mm) {LINE_KEY}"),
            ("y", "y (mm)", "y (mm)"),
            ("springs", "spring cells (N)", "spring cells (N):"),
            ("dampers", "damper cells (N)", "damper cells (N):"),
            ("speed", "speed (rpm)", "drum speed (rpm):"),
        ]
        self._scrolling: dict[str, ScrollingTraces] = {}
        for r, (key, label, title) in enumerate(layout_rows):
            plot = new_plot(g, r, 0, title, label, bottom, sim, names=cell_names.get(key, ()))
            plot.setXRange(-seconds, 0.0, padding=0.0)
            plots[key] = plot
            self.time_plots.append(plot)
            if r:
                plot.setXLink(self.time_plots[0])
            self._scrolling[key] = ScrollingTraces(plot)
        self.plots = plots

        def trace(
            key: str, kind: Kind, role: Role, label: str, row: int | None, shade: int = 0
        ) -> RingCurve:
            # a trace of the display ring: drawn column by column into its plot's picture
            item = self._scrolling[key].add(pen(kind, role, shade), row)
            return RingCurve(item, row, label, plots[key])

        for channel, key in ((lx, "x"), (ly, "y")):
            if channel is None:
                continue
            kind: Kind = kind_of_channel("lvdt", channel.axis)
            self.curves.append(trace(key, kind, "measured", "measured", names.index(channel.name)))
            self.curves.append(trace(key, kind, "model", "model", None))
            self._axis_rows[key] = [names.index(channel.name)]
        for key, cells in (("springs", springs), ("dampers", dampers)):
            self._axis_rows[key] = []
            for shade, c in enumerate(cells):
                kind = kind_of_channel(c.sensor)
                row = names.index(c.name)
                self.curves.append(trace(key, kind, "measured", c.name, row, shade))
                self.curves.append(trace(key, kind, "model", f"{c.name} model", None, shade))
                self._axis_rows[key].append(row)
        self.speed_curve = trace("speed", "speed", "measured", "speed in use", None)
        self.setpoint_curve = add_curve(
            plots["speed"], "setpoint", "model", "setpoint", None, dense=True
        )
        self.orbit_plot = new_plot(
            g, 0, 1, "orbit, last revolution", "y (mm)", "x (mm)", sim, rowspan=2
        )
        self.orbit_plot.setAspectLocked(True)
        self.orbit_measured = add_curve(
            self.orbit_plot, "displacement_x", "measured", "measured", None, dense=True
        )
        self.orbit_model = add_curve(
            self.orbit_plot, "displacement_x", "model", "model", None, dense=True
        )
        # On the traces' time base (seconds before now), the whole run to its left: a change of
        # the energy per revolution lines up with the traces' at the same time.
        self.energy_plot = new_plot(
            g, 2, 1, "energy per revolution", "energy per rev (J)", bottom, sim
        )
        self.energy_measured = add_curve(self.energy_plot, "energy", "measured", "measured", None)
        self.energy_model = add_curve(self.energy_plot, "energy", "model", "model", None)
        self.runup_plot = new_plot(
            g,
            3,
            1,
            "run-up",
            "amplitude (mm)",
            "speed (rpm)",
            sim,
            rowspan=2,
            names=[
                ("x", hue("displacement_x")),
                ("y", hue("displacement_y")),
            ],
        )
        self.runup = [
            add_curve(self.runup_plot, "displacement_x", "measured", "x measured", None),
            add_curve(self.runup_plot, "displacement_x", "model", "x model", None),
            add_curve(self.runup_plot, "displacement_y", "measured", "y measured", None),
            add_curve(self.runup_plot, "displacement_y", "model", "y model", None),
        ]
        g.ci.layout.setColumnStretchFactor(0, 3)
        g.ci.layout.setColumnStretchFactor(1, 2)

    def _model_rows(self, ring_names: tuple[str, ...]) -> None:
        """Point the model curves at the ring's model rows (``model_x_mm``, ``model_<cell>``)."""
        lx, ly = self.config.lvdt("x"), self.config.lvdt("y")
        for curve in self.curves:
            if curve.label == "model" or curve.label.endswith(" model"):
                curve.row = None
        index = {name: i for i, name in enumerate(ring_names)}
        model_curves = [c for c in self.curves if c.label == "model" or c.label.endswith(" model")]
        for curve in model_curves:
            plot_of = next(k for k, p in self.plots.items() if curve.plot is p)
            if plot_of == "x" and lx is not None:
                curve.row = index.get("model_x_mm", index.get(f"model_{lx.name}"))
            elif plot_of == "y" and ly is not None:
                curve.row = index.get("model_y_mm", index.get(f"model_{ly.name}"))
            else:
                cell = curve.label.removesuffix(" model")
                curve.row = index.get(f"model_{cell}")
        self._speed_row = index.get("speed_rpm")
        self.speed_curve.row = self._speed_row
        for curve in (*self.curves, self.speed_curve):
            curve.item.owner.set_row(curve.item, curve.row)
        # The load cells' model forces are drawn once the display ring carries them
        # (model_<cell>); until then their plots say that they show the measurement only.
        for key in ("springs", "dampers"):
            plot = self.plots[key]
            cells = [c for c in self.curves if c.plot is plot]
            if cells and all(c.row is None for c in cells if c.label.endswith(" model")):
                kind: Kind = "spring_force" if key == "springs" else "damper_force"
                names = [
                    (c.label, hue(kind, i))
                    for i, c in enumerate(c for c in cells if not c.label.endswith(" model"))
                ]
                label = (
                    "spring cells (N), measured:"
                    if key == "springs"
                    else ("damper cells (N), measured:")
                )
                plot.setTitle(title_html(label, self.simulated, names))

    # -- titles and the interlock banner --------------------------------------------------------

    def _title(self, state: str) -> None:
        card = "simulated USB-6251" if self.simulated else self.device.currentText()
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

    def _buttons(self, running: bool) -> None:
        during: tuple[QWidget, ...] = (
            self.set_speed_button,
            self.resume_button,
            self.drive_enable,
            self.stop_button,
            self.reset_button,
        )
        before: tuple[QWidget, ...] = (
            self.start_button,
            self.tare_button,
            self.device,
            self.rig_file,
            self.length,
            self.record,
            self.record_file,
            self.operator,
            self.notes,
            self.properties,
        )
        for widget in during:
            widget.setEnabled(running)
        for widget in before:
            widget.setEnabled(not running)

    # -- operator actions ------------------------------------------------------------------------

    def _say(self, text: str, colour: str = TRIPPED_COLOUR) -> None:
        """A line under the controls: a refusal or a failure in the alarm red, unless said
        otherwise (a tare's new zeros), each line in its own colour."""
        self.message.setText(text)
        style = f"color: {colour}"
        if self.message.styleSheet() != style:  # a new style sheet re-polishes the widget
            self.message.setStyleSheet(style)

    def request_from_controls(self) -> LiveRequest:
        properties: dict[str, Any] = dict(self.request.test_properties)
        for line in self.properties.toPlainText().splitlines():
            key, sep, value = line.partition("=")
            if not line.strip():
                continue
            if not sep or not key.strip():
                raise ValueError(f"test property {line!r}: expected key = value")
            text = value.strip()
            try:
                properties[key.strip()] = float(text)
            except ValueError:
                properties[key.strip()] = text
        record = None
        if self.record.isChecked():
            name = self.record_file.text().strip() or f"hwm-run-{time.strftime('%Y%m%d-%H%M%S')}.h5"
            record = Path(name)
        constant = self.constant.isChecked()
        profile = self.profile_file.text().strip() or None
        return LiveRequest(
            device=self.device.currentText().strip(),
            config_path=self.rig_file.text().strip() or None,
            rpm=self.rpm.value() if constant else None,
            profile_path=None if constant else profile,
            seconds=self.length.value() or None,
            record=record,
            operator=self.operator.text(),
            notes=self.notes.toPlainText(),
            test_properties=properties,
            seed=self.request.seed,
            calibration_dir=self.request.calibration_dir,
            fast=self.request.fast,
            rate=self.request.rate,
        )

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
        self._revolutions = []
        self._setpoints.clear()
        self._setpoint_seen = self._setpoint_until = -float("inf")
        self._events_seen = 0
        self.alarm_list.clear()
        self._unacknowledged = 0
        self._tail = session.display  # the run's ring in shared memory, read by its tail
        self._strip = None
        self._model_rows(session.display.names)
        self._buttons(running=True)
        self.drive_enable.setChecked(session.profile is not None)

    @Slot(str)
    def _start_failed(self, message: str) -> None:
        self._say(f"cannot start: {message}")
        self._show_idle()

    @Slot()
    def stop_run(self) -> None:
        if self.session is not None:
            self.session.stop("stopped by the operator (window)")

    def stop_for(self, reason: str) -> None:
        """Stop the run, and one being started, with ``reason`` in its events (a termination
        signal or console event reached the window's process)."""
        for run in {id(r): r for r in (self.session, self._starting) if r is not None}.values():
            run.stop(reason)

    def _control(self, action: str, call: Any) -> None:
        if self.session is None:
            return
        try:
            call()
            self._say("")
        except ControlRefused as error:
            self._say(f"{action} refused: {error}")

    @Slot()
    def set_speed(self) -> None:
        session = self.session
        if session is not None:
            self._control("speed", lambda: session.command_speed(self.rpm.value()))

    @Slot()
    def resume_profile(self) -> None:
        session = self.session
        if session is not None:
            self._control("resume", session.resume_profile)

    @Slot(bool)
    def enable_drive(self, enabled: bool) -> None:
        session = self.session
        if session is not None:
            self._control("drive enable", lambda: session.set_drive_enabled(enabled))

    @Slot()
    def acknowledge(self) -> None:
        """Every alarm shown so far is acknowledged (and the acknowledgement recorded)."""
        count = 0
        for i in range(self.alarm_list.count()):
            item = self.alarm_list.item(i)
            if item.data(Qt.ItemDataRole.UserRole) == "new":
                item.setData(Qt.ItemDataRole.UserRole, "acknowledged")
                font = item.font()
                font.setBold(False)
                item.setFont(font)
                count += 1
        self._unacknowledged = 0
        if count and self.session is not None and not self.session.wait(0):
            self.session.mark(f"operator acknowledged {count} alarm(s)")

    @Slot()
    def reset_interlock(self) -> None:
        session = self.session
        if session is None or not session.snapshot().interlock_tripped:
            return
        try:
            session.reset_interlock()
        except ControlRefused as error:
            self._say(f"interlock reset refused: {error}")
            return
        session.mark("operator reset the interlock")
        self._say("interlock reset: the drive stays disabled at 0 rpm until commanded")

    @Slot()
    def tare(self) -> None:
        if self.session is not None and not self.session.wait(0):
            self._say("tare refused: a run is going (stop it, with the drum at rest)")
            return
        device = self.device.currentText().strip()
        config = self.rig_file.text().strip() or None
        request = self.request
        self.tare_button.setEnabled(False)
        self._say("taring the load cells …")
        self._tare = BackgroundCall(
            "tare",
            lambda: tare_cells(
                device, config, calibration_dir=request.calibration_dir, fast=request.fast
            ),
            self,
        )
        self._tare.done.connect(self._tared)
        self._tare.failed.connect(self._tare_failed)
        self._tare.start()

    @Slot(object)
    def _tared(self, entries: object) -> None:
        assert isinstance(entries, list)
        self.tare_button.setEnabled(True)
        zeros = ", ".join(f"{e.channel} {e.offset_v:+.4f} V" for e in entries)
        self._say(
            f"tared {len(entries)} load cells (used from the next run): {zeros}", NORMAL_COLOUR
        )

    @Slot(str)
    def _tare_failed(self, message: str) -> None:
        self.tare_button.setEnabled(True)
        self._say(f"tare failed: {message}")

    @Slot()
    def _browse_rig(self) -> None:
        name, _ = QFileDialog.getOpenFileName(self, "Rig file", "", "Rig files (*.toml)")
        if name:
            self.rig_file.setText(name)

    @Slot(str)
    def _device_changed(self, _text: str) -> None:
        if self.session is None or self.session.wait(0):
            self._build_plots()
            self._title("idle")

    # -- drawing ---------------------------------------------------------------------------------

    @property
    def frame_seconds(self) -> deque[float]:
        """The latest frames' times, each its update and the paint that showed it."""
        return self.pacer.frame_seconds

    @Slot()
    def redraw(self) -> None:
        """One frame, when one is due (``gui.frame_pacing``): the newest ring contents into
        the curves (nothing when nothing is new), and the slow refresh when that is due."""
        session = self.session
        if session is None or not self.pacer.frame_due():
            return
        began = self.pacer.update_began()
        snap = session.snapshot()
        slow = self.pacer.slow_due()
        # Plots nobody can see (a minimised window) are left as they are: the next frame shown
        # reads the ring from where this one left off.
        drew = snap.samples_acquired != self._last_drawn_samples and self._plots_visible()
        if drew:
            self._last_drawn_samples = snap.samples_acquired
            self._draw_traces(session, snap, slow)
        if slow:
            self._draw_revolutions(session, snap.time_s)
            self._draw_state(session, snap)
        self.frames_drawn += 1
        self.pacer.update_ended(began, changed=drew)

    def draw_now(self) -> None:
        """Everything drawn now, whatever the pacing: the traces, the revolutions, the state."""
        self.pacer.reset()
        self.redraw()

    def _plots_visible(self) -> bool:
        return self.graphics.isVisible() and not self.isMinimized()

    def _ring_strip(self, session: LiveProcess) -> ColumnStrip | None:
        """The display ring's min/max columns (two points per pixel column), fed with the
        samples that came since the last frame only (the ring's tail)."""
        ring = session.display
        columns = pixel_columns(self.time_plots[0])
        strip = self._strip
        if strip is None or strip.columns != columns:
            per = max(1, -(-ring.capacity // columns))
            strip = self._strip = ColumnStrip(len(ring.names), per, columns, ring.rate)
        tail = self._tail if self._tail is not None else ring
        first, data = tail.read_since(strip.end_index or 0)
        strip.push(first, data)
        if strip.end_index is None:
            return None
        return strip

    def _draw_traces(self, session: LiveProcess, snap: Snapshot, slow: bool) -> None:
        strip = self._ring_strip(session)
        if strip is None:
            return
        for traces in self._scrolling.values():
            traces.show_strip(strip)
        self._draw_setpoint(snap)
        # The orbit is the last revolution's: drawn again only when a revolution came in.
        if snap.revolutions != self._orbit_revolutions:
            orbit = session.orbit()
            if orbit is not None:
                self._orbit_revolutions = snap.revolutions
                self._orbit = orbit
                measured, model = orbit
                self.orbit_measured.item.setData(measured[0] * 1e3, measured[1] * 1e3)
                self.orbit_model.item.setData(model[0] * 1e3, model[1] * 1e3)
        if slow:
            self._ranges(strip.lines()[1])

    def _draw_setpoint(self, snap: Snapshot) -> None:
        """The setpoints the snapshots gave, as a line in seconds since the start moved under
        the time axis: its path is made again only when the setpoint changed (or once a
        window's length into a hold), not at every frame."""
        setpoints, now, value = self._setpoints, snap.time_s, snap.setpoint_rpm
        seconds = self.config.session.display_seconds
        changed = False
        if not setpoints:
            setpoints.append((now, value))
            changed = True
        elif now > self._setpoint_seen and value != setpoints[-1][1]:
            if setpoints[-1][0] < self._setpoint_seen:  # held until the frame before this one
                setpoints.append((self._setpoint_seen, setpoints[-1][1]))
            setpoints.append((now, value))
            changed = True
        self._setpoint_seen = max(self._setpoint_seen, now)
        # the window's seconds and the one point before them, so that the line reaches the edge
        while len(setpoints) > 1 and setpoints[1][0] <= now - seconds:
            setpoints.popleft()
            changed = True
        line = self.setpoint_curve.item
        assert isinstance(line, Line)
        if changed or now >= self._setpoint_until:
            # the newest setpoint held on for a window's length: past now, out of view
            self._setpoint_until = now + seconds
            points = np.array([*setpoints, (self._setpoint_until, setpoints[-1][1])])
            line.setData(points[:, 0], points[:, 1])
        line.setPos(-now, 0.0)

    def _place_energy(self, now: float) -> None:
        """The energy per revolution drawn in seconds since the start and moved under the
        traces' time axis (seconds before ``now``), as the setpoint is: its path is made again
        only when revolutions come. The axis reaches back to the run's start and grows by a
        quarter when the run outgrows it, not at every frame: a new range rebuilds the axis
        and repaints the plot."""
        for curve in (self.energy_measured, self.energy_model):
            curve.item.setPos(-now, 0.0)
        reach = max(now, 1.0)
        view_start = self.energy_plot.vb.viewRange()[0][0]
        if -reach < view_start or view_start < -2.0 * reach:
            self._range_keeper.set(self.energy_plot, 0, -1.25 * reach, 0.0, padding=0.02)

    def _ranges(self, rows: Any) -> None:
        ranges = self._range_keeper
        for key, plot in self.plots.items():
            indices = list(self._axis_rows.get(key, []))
            for curve in self.curves:
                if curve.row is not None and curve.plot is plot:
                    indices.append(curve.row)
            if key == "speed":
                indices = [self._speed_row] if self._speed_row is not None else []
                span = data_range(rows, indices)
                profile = self.session.profile if self.session is not None else None
                peak = profile.max_rpm if profile is not None else 0.0
                top = max(peak, max((s for _, s in self._setpoints), default=0.0), 10.0)
                if span is not None:
                    top = max(top, span[1])
                ranges.set(plot, 1, min(span[0], 0.0) if span else 0.0, top * 1.1)
                continue
            span = data_range(rows, sorted(set(indices)))
            if span is not None:
                ranges.set(plot, 1, *span)
        if self._orbit is not None:
            measured, model = self._orbit
            both = np.concatenate([measured, model], axis=1) * 1e3
            reach = float(np.nanmax(np.abs(both))) * 1.1 if np.isfinite(both).any() else 1.0
            ranges.set(self.orbit_plot, 0, -reach, reach)
            ranges.set(self.orbit_plot, 1, -reach, reach)

    def _draw_revolutions(self, session: LiveProcess, now: float) -> None:
        self._place_energy(now)
        new = session.revolutions(len(self._revolutions))
        if not new:
            return
        self._revolutions.extend(new)
        revs = self._revolution_arrays
        revs.extend(new)
        ranges = self._range_keeper
        t = revs["end_time_s"]
        columns = pixel_columns(self.energy_plot)
        measured = revs["energy_per_rev_measured_j"]
        model = revs["energy_per_rev_model_j"]
        self.energy_measured.item.setData(*min_max(t, measured, columns))
        self.energy_model.item.setData(*min_max(t, model, columns))
        energy = np.concatenate((measured, model))
        finite = energy[np.isfinite(energy)]
        if finite.size:
            ranges.set(
                self.energy_plot, 1, min(0.0, float(finite.min())), float(finite.max()) * 1.1 + 1e-6
            )
        speeds = revs["speed_rpm"]
        top = float(np.max(speeds))
        amplitude = 0.0
        fields = (
            "amplitude_x_measured_mm",
            "amplitude_x_model_mm",
            "amplitude_y_measured_mm",
            "amplitude_y_model_mm",
        )
        # The run-up the session's results and the recording keep (rig.analysis.run_up): the
        # rising revolutions in the same speed bins, the same means.
        centres, _, curves = binned_run_up(speeds, revs.__getitem__)
        for curve, field in zip(self.runup, fields, strict=True):
            values = curves[field]
            drawn = np.isfinite(values)
            curve.item.setData(centres[drawn], values[drawn])
            if drawn.any():
                amplitude = max(amplitude, float(np.max(values[drawn])))
        ranges.set(self.runup_plot, 0, 0.0, max(top * 1.05, 10.0))
        ranges.set(self.runup_plot, 1, 0.0, max(amplitude * 1.1, 0.1))

    def _draw_state(self, session: LiveProcess, snap: Snapshot) -> None:
        self.table.show_summary(snap.running_summary)
        for event in session.events[self._events_seen :]:
            self._events_seen += 1
            if event.kind in ALARM_KINDS:
                self._add_alarm(event, session.rate)
        if snap.state in ("finished", "failed"):
            state = "run failed" if snap.state == "failed" else "run ended"
        else:
            state = "running"
        self._title(state)
        if snap.interlock_tripped:
            self._banner(f"INTERLOCK TRIPPED: {snap.interlock_reason}", TRIPPED_COLOUR)
        elif snap.error:
            self._banner(f"RUN FAILED: {snap.error}", TRIPPED_COLOUR)
        elif snap.worst_alarm != "normal":
            self._banner(f"interlock ok — alarm: {snap.worst_alarm}", WARNING_COLOUR)
        else:
            self._banner("interlock ok", NORMAL_COLOUR)
        running = not session.wait(0)
        self._buttons(running=running)
        if running:
            self.reset_button.setEnabled(snap.interlock_tripped)
            self.drive_enable.setChecked(snap.drive_enabled)
        self.status.setText(self.status_line(session, snap))

    def _add_alarm(self, event: SessionEvent, rate: float) -> None:
        item = QListWidgetItem(f"{event.sample_index / rate:8.2f} s  {event.kind}: {event.message}")
        item.setData(Qt.ItemDataRole.UserRole, "new")
        font = item.font()
        font.setBold(True)
        item.setFont(font)
        colour = TRIPPED_COLOUR if event.kind in ("interlock", "fault") else WARNING_COLOUR
        item.setForeground(pg.mkColor(colour))
        self.alarm_list.addItem(item)
        self.alarm_list.scrollToBottom()
        self._unacknowledged += 1

    def status_line(self, session: LiveProcess, snap: Snapshot) -> str:
        parts = [f"samples {snap.samples_acquired:,} per channel, lost {snap.samples_lost:,}"]
        plan = session.recording
        if plan is not None:
            try:
                size = plan.path.stat().st_size / 1e6
                parts.append(f"file {plan.path.name} {size:.1f} MB")
            except OSError:
                parts.append(f"file {plan.path.name}")
            behind = max(0, snap.samples_acquired - snap.recorder_flushed_samples) / session.rate
            parts.append(f"recorder {behind:.2f} s behind")
        else:
            parts.append("not recording")
        ring = session.display
        held = min(1.0, snap.time_s / max(session.config.session.display_seconds, 1e-9))
        parts.append(f"display buffer {held * 100:.0f} % of {ring.capacity / ring.rate:.0f} s")
        if session.figure_latencies_s:
            parts.append(f"figure latency {session.figure_latencies_s[-1] * 1e3:.0f} ms")
        parts.append(f"speed from {snap.speed_source or '-'}")
        frame_ms = self.pacer.median_ms()
        if frame_ms is not None:
            parts.append(f"frame {frame_ms:.0f} ms")
        return "  ·  ".join(parts)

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
