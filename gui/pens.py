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


# Several load cells of one kind on one plot: shades of one hue (rig.figures.style's) are hard to
# tell apart on a screen, and harder with a colour-vision deficiency. On the window's plots the
# cells of a kind get Okabe–Ito hues of their own instead, led by the kind's (the plot's title
# names the kind; the names in it are in the cells' colours), chosen to differ in lightness as
# well as in hue so that each pair stays apart under deuteranopia, protanopia and tritanopia.
CELL_HUES: dict[str, tuple[str, ...]] = {
    "damper_force": ("#CC79A7", "#0072B2", "#E69F00", "#000000", "#009E73"),
    "spring_force": ("#009E73", "#56B4E9", "#000000", "#E69F00", "#CC79A7"),
}


def cell_colour(kind: Kind, index: int, count: int) -> str:
    """The colour of the ``index``-th of ``count`` cells of ``kind`` on one plot."""
    hues = CELL_HUES.get(kind)
    if count <= 1 or hues is None:
        return style(kind, "measured", index).colour
    return hues[index % len(hues)]


def halo_width(index: int, count: int) -> int:
    """The pen's width in pixels of the ``index``-th of ``count`` cells on one plot, drawn in
    that order: each one a pixel wider than the one drawn over it (the last 1 px), so that
    where two cells' lines coincide (damper_l1 and damper_l2 of the paper's 1R2L rig carry the
    same force) the lower one shows as a coloured edge around the upper one."""
    if count <= 1:
        return 1
    return max(1, count - index)


def cell_pen(kind: Kind, index: int, count: int, role: Role = "measured") -> pg.QtGui.QPen:
    """``pen`` for the ``index``-th of ``count`` cells of ``kind`` on one plot (``cell_colour``),
    ``halo_width`` pixels wide (cosmetic, without antialiasing: whole pixels)."""
    qpen = pen(kind, role, index)
    qpen.setColor(pg.mkColor(cell_colour(kind, index, count)))
    width = halo_width(index, count)
    if width > 1:
        qpen.setWidth(width)
        # Flat ends: a trace drawn piece by piece (gui.scrolling_traces) would otherwise have
        # each wide piece's square end paint over the end of the narrower line drawn over it.
        qpen.setCapStyle(Qt.PenCapStyle.FlatCap)
        if qpen.style() == Qt.PenStyle.DashLine:
            # Qt's dashes are in pen widths: the same dashes in pixels as a one-pixel pen's
            qpen.setDashPattern([4.0 / width, 2.0 / width])
    return qpen
