"""A strip chart drawn a frame at a time: the points drawn are the ring's min/max per column, the
picture the same as one drawn whole, lost samples break the line, a new range redraws it."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pyqtgraph as pg
import pytest
from PySide6.QtCore import Qt
from PySide6.QtGui import QColor, QImage, QPen
from pytestqt.qtbot import QtBot

from gui.decimate import ColumnStrip
from gui.plots import pixel_columns
from gui.scrolling_traces import ScrollingTraces

RATE = 1_000.0
SPAN_S = 10.0


_SHOWN: list[pg.GraphicsLayoutWidget] = []


@pytest.fixture(autouse=True)
def _widgets() -> Iterator[None]:
    yield
    _SHOWN.clear()


def _plot(qtbot: QtBot, low: float = -2.0, high: float = 2.0) -> pg.PlotItem:
    widget = pg.GraphicsLayoutWidget()
    _SHOWN.append(widget)  # kept alive for the test: the plot is the widget's
    qtbot.addWidget(widget)
    widget.setBackground("w")
    widget.resize(420, 260)
    plot = widget.addPlot()
    plot.disableAutoRange()
    plot.setXRange(-SPAN_S, 0.0, padding=0.0)
    plot.setYRange(low, high, padding=0.0)
    widget.show()
    qtbot.waitExposed(widget)
    return plot


def _strip(plot: pg.PlotItem, rows: int = 2) -> ColumnStrip:
    columns = pixel_columns(plot)
    per = -(-round(SPAN_S * RATE) // columns)
    return ColumnStrip(rows, per, columns, RATE)


def _pen(colour: str) -> QPen:
    qpen = QPen(QColor(colour))
    qpen.setCosmetic(True)
    return qpen


def _signal(n: int, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    return np.vstack(
        [
            1.5 * np.sin(2 * np.pi * 3.0 * t) + 0.1 * rng.standard_normal(n),
            np.cos(2 * np.pi * 0.7 * t) + 0.05 * rng.standard_normal(n),
        ]
    )


def _feed(
    traces: ScrollingTraces, strip: ColumnStrip, data: np.ndarray, seed: int = 5, start: int = 0
) -> None:
    """The data in blocks of irregular length (as the ring's tail reads give them), each frame
    drawn."""
    rng = np.random.default_rng(seed)
    at = start
    while at < start + data.shape[1]:
        n = int(rng.integers(1, 400))
        strip.push(at, data[:, at - start : at - start + n])
        traces.show_strip(strip)
        at += n


def _view(plot: pg.PlotItem) -> np.ndarray:
    """The plot's view as the widget shows it (a paint of the whole widget), as RGB, without
    its outermost pixels (where the axes' lines and ticks are)."""
    widget = plot.scene().views()[0]
    image = widget.grab().toImage().convertToFormat(QImage.Format.Format_RGB32)
    bits = np.frombuffer(image.constBits(), np.uint8).reshape(image.height(), -1)
    pixels = bits[:, : 4 * image.width()].reshape(image.height(), image.width(), 4)[:, :, :3]
    rect = plot.vb.mapRectToScene(plot.vb.boundingRect()).toAlignedRect()
    top, left = rect.top() + 7, rect.left() + 7
    return pixels[top : rect.bottom() - 6, left : rect.right() - 6].copy()


def test_the_drawn_points_are_the_rings_min_and_max_of_every_column(qtbot: QtBot) -> None:
    plot = _plot(qtbot)
    traces = ScrollingTraces(plot)
    x, y = traces.add(_pen("#0072B2"), 0), traces.add(_pen("#D55E00"), 1)
    strip = _strip(plot)
    n = 27_345  # 2.7 windows: the picture scrolls many times
    data = _signal(n)
    _feed(traces, strip, data)
    assert traces.redraws == 1  # one whole drawing at the start, then a frame at a time
    per = strip.per
    for trace, row in ((x, 0), (y, 1)):
        t, v = trace.points()
        # the reference: every whole column of ``per`` samples (aligned on sample 0) in view,
        # its min then its max at its middle, then the samples of the column being filled
        last = n // per
        oldest = round(t[0] * RATE / per - 0.5)  # the oldest column still kept
        columns = np.arange(oldest, last)
        body = data[row, : last * per].reshape(last, per)[columns]
        want_t = np.repeat((columns + 0.5) * per / RATE, 2)
        want_v = np.column_stack((body.min(axis=1), body.max(axis=1))).ravel()
        tail = data[row, last * per :]
        want_t = np.append(want_t, [(last * per + 0.5 * tail.size) / RATE] * 2)
        want_v = np.append(want_v, [tail.min(), tail.max()])
        np.testing.assert_allclose(t, want_t)
        np.testing.assert_array_equal(v, want_v)
        assert t[0] <= n / RATE - SPAN_S  # everything in view is there


def test_a_picture_drawn_a_frame_at_a_time_is_the_one_drawn_whole(qtbot: QtBot) -> None:
    plot = _plot(qtbot)
    traces = ScrollingTraces(plot)
    traces.add(_pen("#0072B2"), 0)
    traces.add(_pen("#D55E00"), 1)
    strip = _strip(plot)
    _feed(traces, strip, _signal(31_111))
    assert traces.columns_drawn > strip.columns  # drawn a frame at a time, scrolled past
    by_frames = _view(plot)
    redraws = traces.redraws
    plot.setYRange(-3.0, 3.0, padding=0.0)  # and back: the same view, the picture drawn whole
    plot.setYRange(-2.0, 2.0, padding=0.0)
    assert traces.redraws == redraws + 2
    whole = _view(plot)
    assert (np.abs(by_frames.astype(int) - 255).sum(axis=2) > 0).mean() > 0.05  # not empty
    differ = np.abs(by_frames.astype(int) - whole.astype(int)).sum(axis=2) > 0
    assert differ.mean() < 0.002, differ.mean()


def test_lost_samples_break_the_line(qtbot: QtBot) -> None:
    plot = _plot(qtbot)
    traces = ScrollingTraces(plot)
    trace = traces.add(_pen("#000000"), 0)
    strip = _strip(plot, rows=1)
    flat = np.ones((1, 4_000))
    _feed(traces, strip, flat)
    strip.push(7_000, flat[:, :3_000])  # 3 s of samples never came
    traces.show_strip(strip)
    t, v = trace.points()
    gap = (t > 4.0 + strip.per / RATE) & (t < 7.0 - strip.per / RATE)
    assert gap.any() and np.isnan(v[gap]).all()
    assert (v[~gap & np.isfinite(v)] == 1.0).all()
    picture = _view(plot)
    dark = np.abs(picture.astype(int) - 255).sum(axis=2) > 0
    width = picture.shape[1] + 13  # the view's, with the pixels _view leaves out
    # time 10 s is the right edge: 3..6 s before it is empty, the rest drawn
    column = lambda s: round((s - (10.0 - SPAN_S)) / SPAN_S * width) - 7  # noqa: E731
    assert not dark[:, column(4.3) : column(6.7)].any()
    assert dark[:, column(1.0) : column(3.7)].any(axis=0).all()
    assert dark[:, column(7.3) : column(9.7)].any(axis=0).all()


def test_a_new_range_draws_the_picture_again_for_it(qtbot: QtBot) -> None:
    plot = _plot(qtbot, 0.0, 2.0)
    traces = ScrollingTraces(plot)
    traces.add(_pen("#000000"), 0)
    strip = _strip(plot, rows=1)
    _feed(traces, strip, np.ones((1, 12_000)))

    def line_row() -> float:
        dark = np.abs(_view(plot).astype(int) - 255).sum(axis=2) > 0
        rows = np.flatnonzero(dark.sum(axis=1) > 0.5 * dark.shape[1])
        assert rows.size
        return float(rows.mean()) / dark.shape[0]

    assert line_row() == pytest.approx(0.5, abs=0.02)  # 1 in 0..2: half way up
    redraws = traces.redraws
    plot.setYRange(0.0, 4.0, padding=0.0)
    assert traces.redraws == redraws + 1
    assert line_row() == pytest.approx(0.75, abs=0.02)  # 1 in 0..4: a quarter up


def test_a_trace_without_a_row_draws_nothing(qtbot: QtBot) -> None:
    plot = _plot(qtbot)
    traces = ScrollingTraces(plot)
    trace = traces.add(_pen("#000000"), None)
    strip = _strip(plot, rows=1)
    _feed(traces, strip, np.ones((1, 3_000)))
    t, _ = trace.points()
    assert t.size == 0
    assert not (np.abs(_view(plot).astype(int) - 255).sum(axis=2) > 0).any()
    traces.set_row(trace, 0)
    strip.push(3_000, np.ones((1, 10)))
    traces.show_strip(strip)
    assert trace.points()[0].size > 0  # given a row, the trace is drawn whole


def test_envelopes_drawn_a_frame_at_a_time_are_the_ones_drawn_whole(qtbot: QtBot) -> None:
    # a band (the measurement), a dashed outline (the model) and a solid one, over samples
    # with a gap: the columns drawn as they come give the picture drawn whole
    plot = _plot(qtbot, -3.0, 3.0)
    traces = ScrollingTraces(plot)
    traces.add(_pen("#0072B2"), 0, band=True)
    dashed = _pen("#0072B2")
    dashed.setStyle(Qt.PenStyle.DashLine)
    traces.add(dashed, 1)
    traces.add(_pen("#D55E00"), 2)
    strip = _strip(plot, rows=3)
    traces.set_envelope(6)
    data = np.vstack([_signal(31_111), 0.5 * _signal(31_111, seed=4)[:1]])
    data[:, 25_000:26_500] = np.nan  # lost samples: every envelope breaks there
    _feed(traces, strip, data)
    assert traces.columns_drawn > strip.columns  # drawn a frame at a time, scrolled past
    by_frames = _view(plot)
    plot.setYRange(-4.0, 4.0, padding=0.0)  # and back: the same view, the picture drawn whole
    plot.setYRange(-3.0, 3.0, padding=0.0)
    whole = _view(plot)
    drawn = np.abs(by_frames.astype(int) - 255).sum(axis=2) > 0
    assert drawn.mean() > 0.15  # bands are wide
    blank = ~drawn.any(axis=0)
    assert blank.sum() >= 10  # the gap: columns with nothing drawn
    differ = np.abs(by_frames.astype(int) - whole.astype(int)).sum(axis=2) > 0
    assert differ.mean() < 0.002, differ.mean()
