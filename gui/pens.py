"""rig.figures.style in pyqtgraph's terms: pens for measured (solid) and model (dashed) lines."""

from __future__ import annotations

import pyqtgraph as pg
from PySide6.QtCore import Qt

from rig.figures.style import Role, style
from rig.kinds import Kind


def pen(kind: Kind, role: Role = "measured", shade: int = 0) -> pg.QtGui.QPen:
    line = style(kind, role, shade)
    # One pixel: the raster engine's fast path (a 1.2-pixel pen costs about twice the paint
    # time); the dash tells the model from the measurement on screen.
    qpen = pg.mkPen(color=line.colour, width=1)
    if line.dashed:
        qpen.setStyle(Qt.PenStyle.DashLine)
    # Cosmetic pens keep their width whatever the zoom; no antialiasing keeps redraws cheap.
    qpen.setCosmetic(True)
    return qpen
