"""The replay's first frame: the whole file's overview painted by Qt alone, then handed, with
its open reader, to the replay window."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtGui import QColor, QImage
from PySide6.QtWidgets import QApplication
from pytestqt.qtbot import QtBot

import gui.file_reader as file_reader
from gui.file_reader import FileSummary
from gui.replay_opening import (
    OpeningWindow,
    OverviewPicture,
    nice_ticks,
    tick_label,
    timeline_unit,
)
from gui.replay_window import ReplayWindow
from recordings import Recording
from rig.figures.style import SIMULATED_COLOUR, hue
from tests.gui.conftest import deleted_at_the_end
from tests.recordings import support
from tests.rig.plot_support import make_recording


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_recording(tmp_path_factory.mktemp("opening") / "run.h5")


@pytest.fixture
def openings() -> Iterator[list[OpeningWindow]]:
    made: list[OpeningWindow] = []
    yield made
    for window in made:
        window.reader.close()


@pytest.fixture
def replays() -> Iterator[list[ReplayWindow]]:
    made: list[ReplayWindow] = []
    yield made
    for window in made:
        window.shutdown()


def opened(qtbot: QtBot, path: Path, openings: list[OpeningWindow]) -> OpeningWindow:
    window = deleted_at_the_end(OpeningWindow(str(path)))
    openings.append(window)
    with qtbot.waitSignal(window.ended, timeout=30_000):
        window.show()
    return window


def near(image: QImage, x: int, y: int, colour: str, tolerance: int = 40) -> bool:
    pixel, wanted = image.pixelColor(x, y), QColor(colour)
    return all(
        abs(a - b) <= tolerance
        for a, b in zip(pixel.getRgb()[:3], wanted.getRgb()[:3], strict=True)
    )


def pixels_of(image: QImage, colour: str, rows: range) -> int:
    return sum(near(image, x, y, colour) for y in rows for x in range(0, image.width(), 2))


@pytest.mark.parametrize(
    ("low", "high", "most"),
    [(0.0, 3600.0, 12), (-0.4, 7.3, 6), (-2.35, -2.3, 5), (1e-4, 9e-4, 4), (0.0, 1.0, 1)],
)
def test_ticks_are_round_steps_inside_the_range(low: float, high: float, most: int) -> None:
    ticks = nice_ticks(low, high, most)
    assert 1 <= len(ticks) <= most + 1
    assert all(low - 1e-12 <= t <= high + 1e-12 for t in ticks)
    steps = np.diff(ticks)
    if steps.size:
        step = float(steps[0])
        assert np.allclose(steps, step)
        mantissa = step / 10 ** math.floor(math.log10(step))
        assert min(abs(mantissa - m) for m in (1.0, 2.0, 5.0, 10.0)) < 1e-9
        # no tick is left out: the next one either side is outside the range
        assert ticks[0] - step < low and ticks[-1] + step > high
        labels = [tick_label(t, step) for t in ticks]
        assert len(set(labels)) == len(labels), "each tick reads differently"


def test_no_ticks_for_an_empty_or_broken_range() -> None:
    assert nice_ticks(1.0, 1.0, 5) == []
    assert nice_ticks(0.0, math.nan, 5) == []
    assert nice_ticks(2.0, 1.0, 5) == []


def test_the_overview_is_painted_with_the_timelines_look(
    qtbot: QtBot, recording: Path, openings: list[OpeningWindow]
) -> None:
    window = opened(qtbot, recording, openings)
    assert window.failure is None and window.summary is not None
    assert window.painted_at is not None and window.painted_at >= window.asked_at
    assert recording.name in window.windowTitle()
    image = window.picture.grab().toImage()
    frame = window.picture.frame()
    assert frame is not None
    area = frame.area
    inside = range(int(area.top()) + 2, int(area.bottom()) - 2)
    # both LVDTs in their colours, the title's SIMULATED in red above the plot
    assert pixels_of(image, hue("displacement_x"), inside) > 50
    assert pixels_of(image, hue("displacement_y"), inside) > 50
    assert pixels_of(image, SIMULATED_COLOUR, range(0, int(area.top()))) > 10
    # the time axis spans the file: its end maps to the plot's right, less the padding
    assert frame.x(0.0) == pytest.approx(area.left() + area.width() / 102, rel=1e-6)
    assert frame.x(window.summary.duration_s) == pytest.approx(
        area.right() - area.width() / 102, rel=1e-6
    )
    y0, y1 = frame.y_span
    extremes = (
        float(np.nanmin(window.summary.overview_min[:2])),
        float(np.nanmax(window.summary.overview_max[:2])),
    )
    assert y0 < extremes[0] < extremes[1] < y1


def test_gaps_are_red_bands_on_the_first_frame(
    qtbot: QtBot, tmp_path: Path, openings: list[OpeningWindow]
) -> None:
    path = tmp_path / "gappy.h5"
    support.write(path, support.blocks([500] * 6, skip={3: 250}))
    with Recording.open(path) as rec:
        (gap,) = rec.gaps
    window = opened(qtbot, path, openings)
    frame = window.picture.frame()
    assert frame is not None
    image = window.picture.grab().toImage()
    middle = 0.5 * (gap.first_index + gap.end_index) / support.RATE
    x, y = round(frame.x(middle)), round(frame.area.top() + 5)
    assert near(image, x, y, "#E3A5B0", tolerance=25), image.pixelColor(x, y).name()
    clear = round(frame.x(0.1 * gap.first_index / support.RATE))
    assert not near(image, clear, y, "#E3A5B0", tolerance=25)


def test_the_replay_window_takes_over_the_open_file_and_its_first_window(
    qtbot: QtBot,
    recording: Path,
    openings: list[OpeningWindow],
    replays: list[ReplayWindow],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    opens: list[Path] = []
    real_open = file_reader.open_recording

    def counted(path: Path, *args: object, **kwargs: object) -> object:
        opens.append(path)
        return real_open(path, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(file_reader, "open_recording", counted)
    first = opened(qtbot, recording, openings)
    painted_at = first.painted_at
    summary = first.summary
    window = deleted_at_the_end(ReplayWindow(opening=first.opening()))
    replays.append(window)
    window.show()
    # drawn, then painted (first_window_s is taken once the plots' paint is let through)
    qtbot.waitUntil(lambda: window.drawn and window.first_window_s is not None, timeout=30_000)
    assert opens == [recording], "the file is opened once, by the window shown first"
    assert window.summary is summary
    assert window.overview_on_screen_at == painted_at
    assert window.opened_s is not None and window.first_window_s is not None
    assert 0 < window.opened_s <= window.first_window_s
    data = window.window_data
    assert data is not None and data.full and data.start_s == 0.0
    assert "SIMULATED" in window.windowTitle()
    # the opening window let go of the reader: a file opened now is the replay window's alone
    assert first.reader is window.reader and window.reader.parent() is window


def test_a_file_that_cannot_be_read_is_said_in_both_windows(
    qtbot: QtBot, tmp_path: Path, openings: list[OpeningWindow], replays: list[ReplayWindow]
) -> None:
    path = tmp_path / "broken.h5"
    path.write_bytes(b"not a recording")
    first = opened(qtbot, path, openings)
    first.reader.close()
    QApplication.processEvents()  # the reader's last signals, if any, delivered
    assert first.summary is None
    assert first.failure.startswith(f"{path} is not an HDF5 file")
    assert first.message.text() == f"cannot read: {first.failure}"
    window = deleted_at_the_end(ReplayWindow(opening=first.opening()))
    replays.append(window)
    assert window.summary is None
    assert window.message.text() == f"cannot read: {first.failure}"


def test_closing_the_first_window_before_its_overview_ends_the_wait(
    qtbot: QtBot, recording: Path, openings: list[OpeningWindow]
) -> None:
    window = deleted_at_the_end(OpeningWindow(str(recording)))
    openings.append(window)
    window.show()
    with qtbot.waitSignal(window.ended, timeout=5_000):
        window.close()
    assert window.closed_early


def summary_with(names: tuple[str, ...], units: tuple[str, ...]) -> FileSummary:
    empty = np.empty((len(names), 0))
    return FileSummary(
        path="run.h5",
        description="",
        simulated=False,
        sample_rate_hz=1000.0,
        n_samples=0,
        channel_names=names,
        units=units,
        sim_names=(),
        overview_times=np.empty(0),
        overview_min=empty,
        overview_max=empty,
        events=(),
        gaps=(),
    )


@pytest.mark.parametrize(
    ("names", "units", "shown"),
    [
        (("lvdt_x", "lvdt_y", "spring_left"), ("mm", "mm", "N"), "mm"),
        (("lvdt_x", "lvdt_y", "spring_left"), ("V", "V", "V"), "V"),
        (("lvdt_x", "lvdt_y"), ("mm", "V"), "V, mm"),
        (("spring_left",), ("N",), "mm"),
    ],
)
def test_the_timelines_unit_is_the_lvdts_own(
    names: tuple[str, ...], units: tuple[str, ...], shown: str
) -> None:
    assert timeline_unit(summary_with(names, units)) == shown


def test_an_empty_file_paints_an_empty_timeline(qtbot: QtBot) -> None:
    picture = OverviewPicture()
    qtbot.addWidget(picture)
    picture.resize(800, 190)
    picture.show_summary(summary_with(("lvdt_x", "lvdt_y"), ("mm", "mm")))
    with qtbot.waitSignal(picture.painted, timeout=5_000):
        picture.show()
    frame = picture.frame()
    assert frame is not None and frame.y_span == pytest.approx((-0.1, 1.1))


def test_a_window_that_is_never_painted_hands_over_once_its_overview_is_read(
    qtbot: QtBot, recording: Path, openings: list[OpeningWindow]
) -> None:
    """Minimised or hidden, the window gets no paint: the wait for it ends all the same."""
    window = deleted_at_the_end(OpeningWindow(str(recording)))
    openings.append(window)
    with qtbot.waitSignal(window.ended, timeout=30_000):
        pass  # never shown
    assert window.summary is not None and window.painted_at is None
    assert not window.closed_early
