"""The plots both windows draw, built once and fed with ``setData`` on every frame.

Curves are created when a plot is built, never per frame; data arrives already decimated
(``gui.decimate.min_max``: two points per pixel column). Ranges are set by the window a few
times a second, not per frame, since re-ranging makes pyqtgraph rebuild its axes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pyqtgraph as pg

from gui.decimate import min_max
from gui.pens import pen
from rig.comparison import RevolutionFigures
from rig.plot_style import SIMULATED_COLOUR, SIMULATED_LABEL, Kind, Role, hue

FloatArray = npt.NDArray[np.floating]


LINE_KEY = "━ measured&nbsp;&nbsp;╍ model"


def title_html(text: str, simulated: bool, names: Sequence[tuple[str, str]] = ()) -> str:
    """A plot's title: what it shows, its curves' names in their colours (the legend, kept out
    of the data), and SIMULATED in red when the data is the simulated card's."""
    parts = [f"<span style='font-size:9pt'>{text}</span>"]
    for name, colour in names:
        parts.append(f"<span style='font-size:9pt; color:{colour}'><b>{name}</b></span>")
    if simulated:
        parts.append(
            f"<span style='font-size:9pt; color:{SIMULATED_COLOUR}; font-weight:bold'>"
            f"{SIMULATED_LABEL}</span>"
        )
    return "&nbsp;&nbsp;".join(parts)


@dataclass(slots=True)
class Curve:
    """A curve and the row of the data it draws (``row`` None: fed by hand)."""

    item: pg.PlotDataItem
    row: int | None
    label: str


def new_plot(
    layout: pg.GraphicsLayoutWidget,
    row: int,
    col: int,
    title: str,
    left: str,
    bottom: str,
    simulated: bool,
    *,
    rowspan: int = 1,
    colspan: int = 1,
    names: Sequence[tuple[str, str]] = (),
) -> pg.PlotItem:
    plot: pg.PlotItem = layout.addPlot(
        row=row,
        col=col,
        rowspan=rowspan,
        colspan=colspan,
        title=title_html(title, simulated, names),
        enableMenu=False,  # never shown (below); building it is a sixth of a plot's cost
    )
    # A fixed width for the value axis: otherwise a tick label that grows by a digit widens the
    # axis, which re-lays out (and repaints) every plot of the window; it also lines up the
    # stacked plots' time axes.
    plot.getAxis("left").setWidth(58)
    for side in ("left", "bottom"):
        # The labels carry their unit in their text, so pyqtgraph's SI prefix never shows;
        # left on, it sets the label's text again on every range change.
        plot.getAxis(side).enableAutoSIPrefix(False)
    plot.setLabel("left", left)
    plot.setLabel("bottom", bottom)
    plot.showGrid(x=True, y=True, alpha=0.25)
    plot.setMenuEnabled(False)
    plot.disableAutoRange()
    plot.hideButtons()
    return plot


def add_curve(
    plot: pg.PlotItem,
    kind: Kind,
    role: Role,
    label: str,
    row: int | None,
    shade: int = 0,
) -> Curve:
    item = pg.PlotDataItem(pen=pen(kind, role, shade), connect="finite")
    item.setClipToView(False)  # the data is already decimated to the view
    plot.addItem(item)
    return Curve(item, row, label)


def pixel_columns(plot: pg.PlotItem) -> int:
    """How many pixel columns the plot's view has (at least 100)."""
    return max(100, int(plot.vb.width()))


def feed(curves: Sequence[Curve], times: FloatArray, rows: FloatArray, columns: int) -> None:
    """Every curve its row, decimated to ``columns`` (min/max)."""
    for curve in curves:
        if curve.row is None:
            continue
        t, v = min_max(times, rows[curve.row], columns)
        curve.item.setData(t, v)


def data_range(rows: FloatArray, indices: Sequence[int]) -> tuple[float, float] | None:
    """(min, max) over the given rows, a little padded; None when there is nothing finite."""
    if not indices:
        return None
    values = rows[list(indices)]
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return None
    low, high = float(finite.min()), float(finite.max())
    # 10 %: the range follows a few times a second, a growing amplitude must stay in view.
    pad = max(0.1 * (high - low), 1e-3 * max(abs(low), abs(high)), 1e-6)
    return low - pad, high + pad


def binned_by_speed(
    revolutions: Sequence[RevolutionFigures], field: str, width_rpm: float
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Median of ``field`` per speed bin, bins in speed order (the run-up curve)."""
    if not revolutions:
        return np.empty(0), np.empty(0)
    speeds = np.array([r.speed_rpm for r in revolutions])
    values = np.array([getattr(r, field) for r in revolutions], dtype=np.float64)
    keep = np.isfinite(values) & (speeds > 0)
    speeds, values = speeds[keep], values[keep]
    if speeds.size == 0:
        return np.empty(0), np.empty(0)
    bins = np.floor(speeds / width_rpm).astype(np.int64)
    order = np.argsort(bins, kind="stable")
    bins, speeds, values = bins[order], speeds[order], values[order]
    edges = np.flatnonzero(np.diff(bins)) + 1
    centres = np.array([np.median(s) for s in np.split(speeds, edges)])
    medians = np.array([np.median(v) for v in np.split(values, edges)])
    return centres, medians


__all__ = [
    "Curve",
    "add_curve",
    "binned_by_speed",
    "data_range",
    "feed",
    "hue",
    "new_plot",
    "pixel_columns",
    "title_html",
]
