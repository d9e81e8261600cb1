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
    return "–" if not math.isfinite(value) else f"{value:.{digits}f}"


class ComparisonTable(QWidget):
    """Rows: amplitude x, y; phase lag x, y; energy per revolution; each load cell's amplitude."""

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
                "phase lag x (°)",
                _cell(s.phase_lag_x_measured_deg, 1),
                _cell(s.phase_lag_x_model_deg, 1),
                "",
            ),
            (
                "phase lag y (°)",
                _cell(s.phase_lag_y_measured_deg, 1),
                _cell(s.phase_lag_y_model_deg, 1),
                "",
            ),
            (
                "energy per rev (J)",
                _cell(s.energy_per_rev_measured_j, 3),
                _cell(s.energy_per_rev_model_j, 3),
                _cell(s.energy_error_pct, 1),
            ),
        ]
        for f in s.forces:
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
        self.heading.setText(
            f"<b>{summary.speed_rpm:.0f} rpm</b>, {summary.revolutions} revolutions "
            f"({summary.start_time_s:.1f}–{summary.end_time_s:.1f} s){steady}"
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
