"""Several load cells on one plot: each drawn a pixel wider than the one drawn over it, so that
two cells whose traces coincide (damper_l1 and damper_l2 of the paper's 1R2L rig) both show,
the lower one as a coloured edge around the upper one. One-trace plots keep one pixel."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import QRectF, Qt
from PySide6.QtGui import QColor, QImage, QPainter, QPen
from PySide6.QtWidgets import QGraphicsScene
from pytestqt.qtbot import QtBot

from gui.live_window import LiveWindow
from gui.pens import cell_pen, halo_width, pen
from gui.plots import Line, make_line
from gui.replay_window import ReplayWindow
from gui.scrolling_traces import ScrollingTraces

# the fixtures, re-exported to this module
from tests.gui.test_live_window_frames import clock as clock
from tests.gui.test_live_window_frames import window as window
from tests.gui.test_scrolling_traces import _plot, _strip, _view
from tests.rig.plot_support import make_recording

BLUE, ORANGE = (0x00, 0x72, 0xB2), (0xE6, 0x9F, 0x00)  # damper_l1's and damper_l2's, of three


def _drawn_width(qpen: QPen) -> float:
    """The width in pixels a cosmetic pen draws (Qt's width 0 is one pixel)."""
    assert qpen.isCosmetic()
    return max(1.0, qpen.widthF())


def _decreasing(widths: list[float]) -> bool:
    return all(a > b for a, b in pairwise(widths))


def _pixels_of(rgb: np.ndarray, colour: tuple[int, int, int]) -> int:
    return int(np.all(rgb == np.array(colour, dtype=np.uint8), axis=-1).sum())


def test_the_cells_pens_narrow_in_draw_order_and_a_lone_trace_stays_one_pixel() -> None:
    assert [halo_width(i, 3) for i in range(3)] == [3, 2, 1]
    assert halo_width(0, 1) == 1
    for role in ("measured", "model"):
        pens = [cell_pen("damper_force", i, 3, role) for i in range(3)]
        assert [_drawn_width(p) for p in pens] == [3.0, 2.0, 1.0]
        assert all(p.isCosmetic() for p in pens)
    model = cell_pen("damper_force", 0, 3, "model")
    assert model.style() == Qt.PenStyle.CustomDashLine  # dashes as long as a 1-pixel pen's
    assert [d * model.widthF() for d in model.dashPattern()] == pytest.approx([4.0, 2.0])
    assert _drawn_width(cell_pen("damper_force", 0, 1)) == 1.0
    assert _drawn_width(pen("displacement_x")) == 1.0


def _cell_widths(widths_in_order: list[float], cells: int) -> list[float]:
    """Each cell's width from its traces' (measured, model) in draw order, both the same."""
    assert len(widths_in_order) == 2 * cells
    measured, model = widths_in_order[0::2], widths_in_order[1::2]
    assert measured == model
    return measured


def test_the_live_windows_damper_cells_are_drawn_wider_first(window: LiveWindow) -> None:
    dampers = [c for c in window.config.channels if c.sensor == "damper_cell"]
    assert len(dampers) == 3  # the paper's 1R2L
    traces = window._scrolling["dampers"].traces  # painted in this order
    assert _decreasing(_cell_widths([_drawn_width(t.pen()) for t in traces], 3))
    for key in ("x", "y"):
        assert {_drawn_width(t.pen()) for t in window._scrolling[key].traces} == {1.0}
    view = window.revolution_view
    damper_plot = view.plots[-1]
    on_plot = [c.item for c in view.curves if c.plot is damper_plot]
    drawn_order = [i for i in damper_plot.vb.addedItems if isinstance(i, Line)]
    assert drawn_order == on_plot  # one z, so Qt paints them in the order added
    assert _decreasing(_cell_widths([_drawn_width(i.drawn_pen()) for i in on_plot], 3))
    for c in view.curves:
        if c.plot is not damper_plot:
            assert _drawn_width(c.item.drawn_pen()) == 1.0


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_recording(tmp_path_factory.mktemp("halo") / "run.h5", seconds=2.0)


@pytest.fixture
def open_window(qtbot: QtBot) -> Iterator[Callable[[Path], ReplayWindow]]:
    opened: list[ReplayWindow] = []

    def open_(path: Path) -> ReplayWindow:
        replay = ReplayWindow(str(path))
        opened.append(replay)
        qtbot.addWidget(replay)
        replay.show()
        qtbot.waitUntil(lambda: replay.drawn, timeout=30_000)
        return replay

    yield open_
    for replay in opened:
        replay.shutdown()


def test_the_replay_windows_damper_cells_are_drawn_wider_first(
    recording: Path, open_window: Callable[[Path], ReplayWindow]
) -> None:
    replay = open_window(recording)
    names = [n for n in replay.summary.channel_names if n.startswith("damper")]  # type: ignore[union-attr]
    assert len(names) == 3
    plot = next(p for p in replay.detail_plots if replay.detail_curves[names[0]] in p.vb.addedItems)
    drawn = [i for i in plot.vb.addedItems if isinstance(i, Line)]
    assert drawn == [replay.detail_curves[k] for n in names for k in (n, f"model_{n}")]
    assert _decreasing(_cell_widths([_drawn_width(i.drawn_pen()) for i in drawn], 3))
    lvdt = next(n for n in replay.summary.channel_names if n.startswith("lvdt"))  # type: ignore[union-attr]
    assert _drawn_width(replay.detail_curves[lvdt].drawn_pen()) == 1.0


def _lines_image(pens: list[QPen], width: int = 60, height: int = 20) -> np.ndarray:
    """Lines in ``pens`` drawn in that order on one another (scene unit = pixel), as RGB."""
    scene = QGraphicsScene()
    x = np.linspace(2.0, width - 2.0, 40)
    y = height / 2 + 4.0 * np.sin(x / 6.0)
    for qpen in pens:
        line = make_line(qpen)
        line.setData(x, y)
        scene.addItem(line)
    image = QImage(width, height, QImage.Format.Format_RGB32)
    image.fill(QColor("white"))
    painter = QPainter(image)
    scene.render(painter, QRectF(0, 0, width, height), QRectF(0, 0, width, height))
    painter.end()
    bits = np.frombuffer(image.constBits(), np.uint8).reshape(height, image.bytesPerLine())
    bgr = bits[:, : 4 * width].reshape(height, width, 4)[:, :, :3]
    return bgr[:, :, ::-1].copy()


def test_two_coinciding_lines_both_show(qtbot: QtBot) -> None:
    halo = [cell_pen("damper_force", i, 3) for i in (1, 2)]  # l1 under l2, the same trace
    rgb = _lines_image(halo)
    assert _pixels_of(rgb, ORANGE) > 40  # the upper line whole
    assert _pixels_of(rgb, BLUE) > 40  # the lower one its edge
    thin = [QPen(p) for p in halo]
    for p in thin:
        p.setWidth(0)
    assert _pixels_of(_lines_image(thin), BLUE) == 0  # one pixel each: the lower one hidden


def _traces_image(qtbot: QtBot, pens: list[QPen], envelope: int = 0) -> np.ndarray:
    """Traces in ``pens`` of one row of a strip (so they coincide exactly), drawn a frame at a
    time as the window draws them (``envelope``: as envelopes' outlines), grabbed, as RGB."""
    plot = _plot(qtbot)
    traces = ScrollingTraces(plot)
    for qpen in pens:
        traces.add(qpen, 0)
    traces.set_envelope(envelope)
    strip = _strip(plot, rows=1)
    t = np.arange(6_000) / 1_000.0
    data = (np.sin(2 * np.pi * (3.0 if envelope else 0.5) * t) * (1.0 + 0.1 * t))[None, :]
    for at in range(0, data.shape[1], 137):
        strip.push(at, data[:, at : at + 137])
        traces.show_strip(strip)
    return _view(plot)[:, :, ::-1].copy()


@pytest.mark.parametrize("envelope", [0, 20], ids=["waveforms", "envelopes"])
def test_two_coinciding_live_traces_both_show(qtbot: QtBot, envelope: int) -> None:
    halo = [cell_pen("damper_force", i, 3) for i in (1, 2)]
    rgb = _traces_image(qtbot, halo, envelope)
    assert _pixels_of(rgb, ORANGE) > 100
    assert _pixels_of(rgb, BLUE) > 100
    thin = [QPen(p) for p in halo]
    for p in thin:
        p.setWidth(0)
    assert _pixels_of(_traces_image(qtbot, thin, envelope), BLUE) < 5  # hidden: a seam at most
