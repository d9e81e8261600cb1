"""The window's comparison table: the mean position measured and model on every summary, and a
tub the dampers hold shown as a position (its heading says so; no error %, no phase)."""

from __future__ import annotations

from pytestqt.qtbot import QtBot

from gui.comparison_table import ComparisonTable
from rig.analysis.summary import HOLDING_NOTE, summarise
from tests.rig.analysis.test_summary import _rev


def _rows(table: ComparisonTable) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for r in range(table.table.rowCount()):
        header = table.table.verticalHeaderItem(r)
        assert header is not None
        out[header.text()] = [table.table.item(r, c).text() for c in range(3)]
    return out


def test_a_held_tub_is_a_position_in_the_window(qtbot: QtBot) -> None:
    table = ComparisonTable()
    qtbot.addWidget(table)
    summary = summarise([_rev(i, 0.04, 0.033, mean_x_model_mm=1.19) for i in range(3)], 2.0)
    table.show_summary(summary)
    assert HOLDING_NOTE in table.heading.text()
    rows = _rows(table)
    assert rows["amplitude x (mm)"] == ["0.040", "0.033", "–"]
    assert rows["mean position x (mm)"] == ["0.040", "1.190", ""]
    assert rows["damper_r1 mean (N)"] == ["40.00", "38.00", ""]
    assert rows["damper_r1 ampl. (N)"][2] == "–"
    assert not any(label.startswith("phase lag") for label in rows)


def test_an_orbit_keeps_its_errors_and_phases_beside_its_position(qtbot: QtBot) -> None:
    table = ComparisonTable()
    qtbot.addWidget(table)
    table.show_summary(summarise([_rev(i, 4.6, 5.0, mean_x_model_mm=1.19) for i in range(3)], 2.0))
    assert HOLDING_NOTE not in table.heading.text()
    rows = _rows(table)
    assert rows["amplitude x (mm)"] == ["4.600", "5.000", "8.7"]
    assert rows["mean position x (mm)"] == ["0.040", "1.190", ""]
    assert rows["phase lag x (°)"] == ["100.0", "102.0", ""]
