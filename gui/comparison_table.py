"""The per-revolution comparison in the form of the paper's Table 2: measured, model, error %."""

from __future__ import annotations

import math

from PySide6.QtCore import Qt
from PySide6.QtWidgets import (
    QHeaderView,
    QLabel,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from rig.analysis.summary import Summary

ERROR_NOTE = (
    "error % = (model − measured) / measured: negative where the model is below the "
    "measurement. Averages of the last steady revolutions at the current speed."
)


def _cell(value: float, digits: int) -> str:
    """The value to ``digits`` decimals ("0.000", never "-0.000"); "–" for none."""
    return "–" if not math.isfinite(value) else f"{round(value, digits) + 0.0:.{digits}f}"


class ComparisonTable(QWidget):
    """Rows: amplitude x, y; mean position x, y; phase lag x, y; energy per revolution; each
    load cell's amplitude. Where the dampers hold the tub the heading says so, the phase lags
    give way to each load cell's mean force and no error % is shown."""

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.heading = QLabel("no steady revolutions yet")
        self.heading.setWordWrap(True)
        self.table = QTableWidget(0, 3)
        self.table.setHorizontalHeaderLabels(["measured", "model", "error %"])
        self.table.verticalHeader().setDefaultSectionSize(18)
        header = self.table.horizontalHeader()
        header.setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        self.table.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        self.table.setEditTriggers(QTableWidget.EditTrigger.NoEditTriggers)
        note = QLabel(ERROR_NOTE)
        note.setWordWrap(True)
        note.setStyleSheet("color: #555; font-size: 8pt")
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.heading)
        layout.addWidget(self.table, 1)
        layout.addWidget(note)

    def rows_of(self, s: Summary) -> list[tuple[str, str, str, str]]:
        """The table's rows (label, measured, model, error %): a tub the dampers hold has its
        position and each cell's mean force, no phase and no error % (``Summary``)."""
        rows = [
            (
                "amplitude x (mm)",
                _cell(s.amplitude_x_measured_mm, 3),
                _cell(s.amplitude_x_model_mm, 3),
                _cell(s.error_x_pct, 1),
            ),
            (
                "amplitude y (mm)",
                _cell(s.amplitude_y_measured_mm, 3),
                _cell(s.amplitude_y_model_mm, 3),
                _cell(s.error_y_pct, 1),
            ),
            (
                "mean position x (mm)",
                _cell(s.mean_x_measured_mm, 3),
                _cell(s.mean_x_model_mm, 3),
                "",
            ),
            (
                "mean position y (mm)",
                _cell(s.mean_y_measured_mm, 3),
                _cell(s.mean_y_model_mm, 3),
                "",
            ),
        ]
        if not s.dampers_holding:
            for axis in "xy":
                rows.append(
                    (
                        f"phase lag {axis} (°)",
                        _cell(getattr(s, f"phase_lag_{axis}_measured_deg"), 1),
                        _cell(getattr(s, f"phase_lag_{axis}_model_deg"), 1),
                        "",
                    )
                )
        rows.append(
            (
                "energy per rev (J)",
                _cell(s.energy_per_rev_measured_j, 3),
                _cell(s.energy_per_rev_model_j, 3),
                _cell(s.energy_error_pct, 1),
            )
        )
        for f in s.forces:
            if s.dampers_holding:  # what holds the tub: each cell's mean force
                rows.append(
                    (
                        f"{f.channel} mean (N)",
                        _cell(f.mean_measured_n, 2),
                        _cell(f.mean_model_n, 2),
                        "",
                    )
                )
            rows.append(
                (
                    f"{f.channel} ampl. (N)",
                    _cell(f.amplitude_measured_n, 2),
                    _cell(f.amplitude_model_n, 2),
                    _cell(f.error_pct, 1),
                )
            )
        return rows

    def show_summary(self, summary: Summary | None) -> None:
        if summary is None:
            self.heading.setText("no steady revolutions yet")
            self.table.setRowCount(0)
            return
        steady = "" if summary.steady else " (not yet steady)"
        holding = f"<br>{summary.holding_line()}" if summary.dampers_holding else ""
        self.heading.setText(
            f"<b>{summary.speed_rpm:.0f} rpm</b>, {summary.revolutions} revolutions "
            f"({summary.start_time_s:.1f}–{summary.end_time_s:.1f} s){steady}{holding}"
        )
        rows = self.rows_of(summary)
        self.table.setRowCount(len(rows))
        for r, (label, measured, model, error) in enumerate(rows):
            self.table.setVerticalHeaderItem(r, QTableWidgetItem(label))
            for c, text in enumerate((measured, model, error)):
                item = self.table.item(r, c)
                if item is None:
                    item = QTableWidgetItem()
                    item.setTextAlignment(
                        Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter
                    )
                    self.table.setItem(r, c, item)
                item.setText(text)
