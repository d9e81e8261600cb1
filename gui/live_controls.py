"""The live window's controls and the operator's actions on them: the card, the rig file, the
run's length, the speed, recording, the alarms panel; a run's request read from them, and the
actions that go to the session's control API (speed, drive enable, profile, acknowledge, reset,
tare)."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from PySide6.QtCore import Qt, Slot
from PySide6.QtWidgets import (
    QButtonGroup,
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLineEdit,
    QListWidget,
    QPlainTextEdit,
    QPushButton,
    QRadioButton,
    QVBoxLayout,
    QWidget,
)

from gui.background import BackgroundCall
from gui.live_base import LiveBase
from rig.figures.style import (
    NORMAL_COLOUR,
    TRIPPED_COLOUR,
)
from rig.session import ControlRefused
from rig.session.live_run import LiveRequest, tare_cells

if TYPE_CHECKING:
    pass


def decimals_for(value: float | None, least: int, most: int = 6) -> int:
    """The decimals a spin box needs to hold ``value`` as given: a length or speed from the
    command line is started from the controls, and a box of fewer decimals rounded it
    (``--seconds 0.04`` ran until stopped, ``--rpm 450.6`` at 451 rpm)."""
    if value is None or not math.isfinite(value):
        return least
    return next((d for d in range(least, most) if round(value, d) == value), most)


class LiveControls(LiveBase):
    """The controls' part of ``gui.live_window.LiveWindow`` (a mixin of it)."""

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
