"""The plots' pieces: a line drawn as given (broken over NaN, a flat one drawn too), the run-up
the window draws (the session's), ranges set only when they moved, the revolutions as growing
arrays."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pyqtgraph as pg
import pytest
from PySide6.QtCore import QRectF, Qt
from PySide6.QtGui import QColor, QImage, QPainter, QPen
from PySide6.QtWidgets import QGraphicsScene
from pytestqt.qtbot import QtBot

from gui.plots import GridAxis, Line, Ranges, RevolutionArrays
from rig.analysis.revolution import RevolutionFigures
from rig.analysis.run_up import RUN_UP_FIELDS, binned_run_up, run_up


def _render(line: Line, width: int = 40, height: int = 10) -> np.ndarray:
    """The scene holding ``line`` rendered 1:1 (scene unit = pixel); True where it is dark."""
    scene = QGraphicsScene()
    scene.addItem(line)
    image = QImage(width, height, QImage.Format.Format_RGB32)
    image.fill(QColor("white"))
    painter = QPainter(image)
    scene.render(painter, QRectF(0, 0, width, height), QRectF(0, 0, width, height))
    painter.end()
    bits = np.frombuffer(image.constBits(), np.uint8).reshape(height, image.bytesPerLine())
    pixels = bits[:, : 4 * width].reshape(height, width, 4)[:, :, :3].copy()  # image's own
    return np.asarray(pixels.sum(axis=2) < 3 * 128)


def _pen() -> QPen:
    pen = QPen(QColor("black"))
    pen.setCosmetic(True)
    return pen


def test_a_line_is_drawn_through_its_points_and_broken_over_nan(qtbot: QtBot) -> None:
    line = Line(_pen())
    x = np.array([2.0, 12.0, np.nan, 24.0, 34.0])
    y = np.full(5, 5.0)  # also flat: a held speed has no height and is drawn all the same
    line.setData(x, y)
    dark = _render(line)
    row = dark[5]
    assert row[3:12].all() and row[25:34].all()
    assert not row[14:23].any()  # the lost samples' stretch is left empty
    assert not dark[:4].any() and not dark[7:].any()
    got_x, got_y = line.getData()
    np.testing.assert_array_equal(got_x, x)
    np.testing.assert_array_equal(got_y, y)


def test_a_line_keeps_the_pens_colour_and_dash_at_one_pixel(qtbot: QtBot) -> None:
    pen = pg.mkPen(color="#0072B2", width=1)
    pen.setStyle(Qt.PenStyle.DashLine)
    line = Line(pen)
    assert line.pen().color() == pen.color()
    assert line.pen().style() == Qt.PenStyle.DashLine
    line.setData(np.array([0.0, 39.0]), np.array([5.0, 5.0]))
    row = _render(line)[5]
    assert 0.3 < row.mean() < 0.9  # dashes: neither a solid line nor nothing


def test_a_line_refuses_mismatched_data(qtbot: QtBot) -> None:
    with pytest.raises(ValueError, match="one length"):
        Line(_pen()).setData(np.arange(3.0), np.arange(4.0))


def test_an_empty_line_draws_nothing(qtbot: QtBot) -> None:
    line = Line(_pen())
    line.setData(np.empty(0), np.empty(0))
    assert not _render(line).any()


def test_a_range_is_set_again_only_when_it_moved(qtbot: QtBot) -> None:
    widget = pg.GraphicsLayoutWidget()
    qtbot.addWidget(widget)
    plot = widget.addPlot()
    plot.disableAutoRange()
    ranges = Ranges(tolerance=0.02)
    assert ranges.set(plot, 1, -5.0, 5.0)
    assert plot.viewRange()[1] == pytest.approx([-5.0, 5.0])
    assert not ranges.set(plot, 1, -5.1, 5.1)  # 1 % of the span: left as it is
    assert plot.viewRange()[1] == pytest.approx([-5.0, 5.0])
    assert ranges.set(plot, 1, -6.0, 6.0)  # grown: set
    assert plot.viewRange()[1] == pytest.approx([-6.0, 6.0])
    assert ranges.set(plot, 0, 0.0, 3.0)  # the other axis is its own
    assert plot.viewRange()[0] == pytest.approx([0.0, 3.0])
    assert plot.viewRange()[1] == pytest.approx([-6.0, 6.0])


def _revolution(number: int) -> RevolutionFigures:
    f = float(number)
    return RevolutionFigures(
        number=number,
        start_index=100 * number,
        end_index=100 * (number + 1),
        end_time_s=0.1 * (number + 1),
        duration_s=0.1,
        speed_rpm=600.0 + f,
        amplitude_x_measured_mm=1.0 + f,
        amplitude_x_model_mm=2.0 + f,
        error_x_pct=0.0,
        amplitude_y_measured_mm=3.0 + f,
        amplitude_y_model_mm=4.0 + f,
        error_y_pct=0.0,
        phase_lag_x_measured_deg=0.0,
        phase_lag_x_model_deg=0.0,
        phase_lag_y_measured_deg=0.0,
        phase_lag_y_model_deg=0.0,
        orbit_phase_deg=0.0,
        orbit_error_pct=0.0,
        energy_per_rev_measured_j=5.0 + f,
        energy_per_rev_model_j=6.0 + f,
        energy_error_pct=0.0,
    )


def test_revolutions_grow_by_the_new_ones_and_keep_every_figure() -> None:
    revolutions = RevolutionArrays()
    all_of_them = [_revolution(n) for n in range(1_000)]
    for start, stop in ((0, 1), (1, 300), (300, 300), (300, 1_000)):
        revolutions.extend(all_of_them[start:stop])
    assert revolutions.count == 1_000
    for field in RevolutionArrays.FIELDS:
        np.testing.assert_array_equal(revolutions[field], [getattr(r, field) for r in all_of_them])


def _grid_plot(qtbot: QtBot, axes: dict[str, pg.AxisItem] | None) -> np.ndarray:
    widget = pg.GraphicsLayoutWidget()
    qtbot.addWidget(widget)
    widget.setBackground("w")
    widget.resize(420, 300)
    plot = widget.addPlot(axisItems=axes)
    plot.showGrid(x=True, y=True, alpha=0.25)
    plot.disableAutoRange()
    plot.setXRange(-10.0, 0.0, padding=0.0)
    plot.setYRange(-5.0, 5.0, padding=0.0)
    plot.plot(np.linspace(-10.0, 0.0, 200), 4.0 * np.sin(np.linspace(0.0, 30.0, 200)))
    widget.show()
    qtbot.waitExposed(widget)
    widget.grab()  # the first paint lays the axes out and makes the grid
    image = widget.grab().toImage().convertToFormat(QImage.Format.Format_RGB32)
    bits = np.frombuffer(image.constBits(), np.uint8).reshape(image.height(), -1)
    return bits[:, : 4 * image.width()].reshape(image.height(), image.width(), 4).copy()


def test_a_grid_axis_draws_the_grid_pyqtgraph_draws(qtbot: QtBot) -> None:
    stock = _grid_plot(qtbot, None)
    ours = _grid_plot(qtbot, {"left": GridAxis("left"), "bottom": GridAxis("bottom")})
    assert stock.shape == ours.shape
    differ = np.abs(stock.astype(int) - ours.astype(int)).sum(axis=2) > 0
    assert differ.mean() < 0.002  # the same picture, to a few pixels
    lines = np.abs(stock.astype(int) - 255).sum(axis=2) > 0
    assert lines.mean() > 0.05  # and not two empty ones


def test_a_grid_axis_keeps_to_its_strip_beside_the_plot(qtbot: QtBot) -> None:
    widget = pg.GraphicsLayoutWidget()
    qtbot.addWidget(widget)
    left = GridAxis("left")
    plot = widget.addPlot(axisItems={"left": left, "bottom": GridAxis("bottom")})
    plot.showGrid(x=True, y=True, alpha=0.25)
    widget.resize(400, 300)
    widget.show()
    qtbot.waitExposed(widget)
    widget.grab()
    axis = left.mapRectToScene(left.boundingRect())
    view = plot.vb.mapRectToScene(plot.vb.boundingRect())
    assert axis.right() <= view.left() + 1.0  # a redrawn trace does not repaint the axis
    assert axis.height() > 0.5 * view.height()


def test_the_window_draws_the_run_up_the_session_keeps() -> None:
    """The window's columns binned as the window bins them give the session's run-up curve
    (``rig.analysis.run_up.run_up``, which the results and the recording keep): the same bins,
    the same means, the rising revolutions only."""
    rng = np.random.default_rng(11)
    up = np.linspace(0.0, 800.0, 400)
    speeds = np.concatenate((up, 800.0 + rng.normal(0.0, 2.0, 200), up[::-1]))  # up, held, down
    revolutions = [
        dataclasses.replace(
            _revolution(n),
            speed_rpm=float(s),
            amplitude_x_measured_mm=float(rng.normal(3.0, 1.0)),
            amplitude_y_model_mm=math.nan if n % 97 == 0 else float(rng.normal(2.0, 0.5)),
        )
        for n, s in enumerate(speeds)
    ]
    arrays = RevolutionArrays()
    arrays.extend(revolutions)
    centres, counts, curves = binned_run_up(arrays["speed_rpm"], arrays.__getitem__)
    kept = run_up(revolutions)
    np.testing.assert_array_equal(centres, [p.speed_rpm for p in kept])
    np.testing.assert_array_equal(counts, [p.revolutions for p in kept])
    for field in RUN_UP_FIELDS:
        np.testing.assert_array_equal(curves[field], [getattr(p, field) for p in kept])
    assert counts.sum() == int(np.argmax(speeds)) + 1  # the ramp down is not the run-up
