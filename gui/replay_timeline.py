"""The replay window's timeline: the whole file's displacement channels as their overview's
min/max (the widest swing drawn first, each a little transparent, so that x and y are both
seen), its gaps as bands and its events as dotted lines whose labels close in time go on rows
of their own."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QGraphicsItem

from gui.file_reader import FileSummary
from gui.pens import pen
from gui.plots import title_html
from gui.replay_opening import (
    EVENT_COLOURS,
    GAP_COLOUR,
    ROUTINE_EVENTS,
    channel_kind,
    timeline_unit,
    y_span,
)
from gui.replay_plots import LABEL_ROW, TIMELINE_ALPHA, event_label_levels, timeline_order
from rig.figures.style import hue


def draw_timeline(plot: pg.PlotItem, summary: FileSummary) -> list[pg.GraphicsObject]:
    """Draw the file's timeline into ``plot``; the items added (to remove them later)."""
    items: list[pg.GraphicsObject] = []
    t = summary.overview_times
    lvdts = False
    shown = timeline_order(summary)
    names = summary.channel_names
    plot.setTitle(
        title_html(
            f"{Path(summary.path).name}: whole file (min/max)",
            summary.simulated,
            [(names[i], hue(channel_kind(names[i]))) for i in sorted(shown)],
        )
    )
    plot.setLabel("left", timeline_unit(summary))
    for i in shown:
        kind = channel_kind(names[i])
        line_t = np.repeat(t, 2)
        values = np.empty(2 * t.size)
        values[0::2] = summary.overview_min[i]
        values[1::2] = summary.overview_max[i]
        # the larger first, each a little transparent: x and y both seen where they overlap
        qpen = pen(kind)
        colour = qpen.color()
        colour.setAlpha(TIMELINE_ALPHA)
        qpen.setColor(colour)
        item = pg.PlotCurveItem(line_t, values, pen=qpen, connect="finite")
        # Kept as a picture: the overview never changes, and the window's region is dragged
        # over it on every scrub step (redrawing the curves costs more than the region).
        item.setCacheMode(QGraphicsItem.CacheMode.DeviceCoordinateCache)
        plot.addItem(item)
        items.append(item)
        lvdts = True
    rate = summary.sample_rate_hz
    for gap in summary.gaps:
        band = pg.LinearRegionItem(
            values=(gap.first_index / rate, gap.end_index / rate),
            movable=False,
            brush=pg.mkBrush(GAP_COLOUR),
        )
        plot.addItem(band)
        items.append(band)
    events = [e for e in summary.events if e.kind not in ROUTINE_EVENTS]
    times = np.array([e.sample_index / rate for e in events])
    levels = event_label_levels(times, max(summary.duration_s, 1e-3))
    for event, level in zip(events, levels, strict=True):
        colour = EVENT_COLOURS.get(event.kind, "#555555")
        line = pg.InfiniteLine(
            pos=event.sample_index / rate,
            angle=90,
            pen=pg.mkPen(colour, width=1, style=Qt.PenStyle.DotLine),
            label=event.kind,
            # labels close in time on rows of their own, on white: each one readable
            labelOpts={
                "position": 0.9 - LABEL_ROW * level,
                "color": colour,
                "fill": pg.mkBrush(255, 255, 255, 220),
                "anchors": [(0, 0.5), (0, 0.5)],
            },
        )
        line.setToolTip(event.message)
        plot.addItem(line)
        items.append(line)
    plot.setXRange(0.0, max(summary.duration_s, 1e-3), padding=0.01)
    if lvdts:  # the range the window shown first drew the overview in
        plot.setYRange(*y_span(summary), padding=0.0)
    return items
