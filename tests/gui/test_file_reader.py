"""The replay window's reader: one thread, latest-wins both ways, a look from the overview
levels before a window's samples."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PySide6.QtCore import Qt
from pytestqt.qtbot import QtBot

from gui.file_reader import FULL_RESOLUTION_SAMPLES, FileReader, WindowData
from recordings import Recording
from tests.rig.plot_support import make_recording


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_recording(tmp_path_factory.mktemp("reader") / "run.h5")


class Clock:
    """The reader's clock, moved by hand: whether windows come as fast as a drag is the
    test's to say, not the machine's."""

    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock() -> Clock:
    return Clock()


@pytest.fixture
def paused(clock: Clock) -> Iterator[FileReader]:
    """A reader whose thread is not started yet: requests wait for it."""
    reader = FileReader(start=False, clock=clock)
    yield reader
    reader.close()


def read(qtbot: QtBot, reader: FileReader, reads: int) -> WindowData | None:
    """The answer once the reader has read ``reads`` windows from the file since it started
    (looks from the overview levels not counted)."""
    qtbot.waitUntil(lambda: reader.windows_read >= reads, timeout=30_000)
    return reader.take_window()


def answers(reader: FileReader) -> list[WindowData]:
    """Every answer as the reader hands it over, taken on its own thread (none is missed)."""
    seen: list[WindowData] = []

    def take() -> None:
        data = reader.take_window()
        if data is not None:
            seen.append(data)

    reader.window_ready.connect(take, Qt.ConnectionType.DirectConnection)
    return seen


def test_of_several_window_requests_only_the_latest_is_read(
    qtbot: QtBot, recording: Path, paused: FileReader
) -> None:
    with qtbot.waitSignal(paused.opened, timeout=30_000):
        paused.open(str(recording))
        for start in (1.0, 2.0, 3.0):
            paused.read_window(start, start + 0.5, 400)
        paused.start()
    answer = read(qtbot, paused, 1)
    assert answer is not None
    assert (answer.request, answer.start_s, answer.end_s) == (3, 3.0, 3.5)
    assert paused.windows_read == 1
    assert paused.take_window() is None  # taken once


def test_a_window_read_whole_keeps_every_sample_and_draws_two_points_a_column(
    qtbot: QtBot, recording: Path, paused: FileReader
) -> None:
    paused.start()
    with qtbot.waitSignal(paused.opened, timeout=30_000):
        paused.open(str(recording))
    paused.read_window(1.25, 2.0, 300)
    data = read(qtbot, paused, 1)
    assert data is not None and data.full
    with Recording.open(recording) as rec:
        first, stop = rec.index_range(1.25, 2.0)
        truth = rec.to_engineering(rec.read_indices(first, stop))
        sim = rec.read_sim(1.25, 2.0)
        rate = rec.sample_rate_hz
    times = data.raw_times
    assert times is not None
    np.testing.assert_allclose(times, (first + np.arange(stop - first)) / rate)
    np.testing.assert_allclose(data.raw["lvdt_y"], truth[1], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(data.raw["speed_rpm"], sim["speed_rpm"], rtol=1e-6, atol=1e-6)
    assert "model_energy_j" not in data.raw  # only what the window draws
    t, _ = data.traces["lvdt_y"]
    assert t.size <= 2 * 300 + 2
    at = first / rate + 123 / rate
    assert data.value_at("lvdt_y", at) == pytest.approx(truth[1][123], abs=1e-6)
    assert math.isnan(data.value_at("lvdt_y", 2.5))  # outside the window


def test_a_window_longer_than_a_full_read_comes_from_the_overview(
    qtbot: QtBot, recording: Path, paused: FileReader
) -> None:
    paused.start()
    with qtbot.waitSignal(paused.opened, timeout=30_000):
        paused.open(str(recording))
    with Recording.open(recording) as rec:
        duration = rec.duration_s
        truth = rec.read(units="engineering").channel("lvdt_x")
    assert duration * 10_000 < FULL_RESOLUTION_SAMPLES  # the file is short: ask for less
    import gui.file_reader as file_reader

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(file_reader, "FULL_RESOLUTION_SAMPLES", 1000)
        paused.read_window(0.0, duration, 200)
        data = read(qtbot, paused, 1)
    assert data is not None and not data.full and data.raw_times is None
    _, v = data.traces["lvdt_x"]
    assert v.size <= 2 * 200
    assert np.nanmax(v) == pytest.approx(truth.max(), abs=1e-6)
    assert np.nanmin(v) == pytest.approx(truth.min(), abs=1e-6)


def test_a_window_is_looked_at_from_the_overview_levels_before_its_samples_are_read(
    qtbot: QtBot, recording: Path, paused: FileReader
) -> None:
    seen = answers(paused)
    paused.start()
    with qtbot.waitSignal(paused.opened, timeout=30_000):
        paused.open(str(recording))
    request = paused.read_window(2.0, 4.0, 300)
    qtbot.waitUntil(lambda: len(seen) == 2, timeout=30_000)
    look, whole = seen
    assert (look.request, look.preview, look.full) == (request, True, False)
    assert (whole.request, whole.preview, whole.full) == (request, False, True)
    assert look.key != whole.key  # a plot showing the look is drawn again with the samples
    assert "model_lvdt_x" not in look.traces and "model_lvdt_x" in whole.traces
    with Recording.open(recording) as rec:
        first, stop = rec.index_range(2.0, 4.0)
        truth = rec.to_engineering(rec.read_indices(first, stop))[0]
    t, v = look.traces["lvdt_x"]
    assert v.size <= 2 * 300 + 2
    # The finest level's 64-sample bins, aligned on the file: the look's band holds the
    # window's samples and reaches at most a bin past either end.
    assert t[0] >= 2.0 - 64 / 10_000 and t[-1] <= 4.0 + 64 / 10_000
    assert np.nanmax(v) >= truth.max() - 1e-6 and np.nanmin(v) <= truth.min() + 1e-6
    assert look.extremes["lvdt_x"] == (pytest.approx(np.nanmin(v)), pytest.approx(np.nanmax(v)))


def test_a_window_read_is_abandoned_for_a_newer_one_and_the_newer_is_read(
    qtbot: QtBot, recording: Path, paused: FileReader, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen = answers(paused)
    paused.start()
    with qtbot.waitSignal(paused.opened, timeout=30_000):
        paused.open(str(recording))
    recording_object: Any = paused._recording
    read_indices = recording_object.read_indices
    asked: list[int] = []

    def first_piece_then_a_newer_window(a: int, b: int) -> Any:
        if not asked:  # the window moves on while its first piece is read (a drag)
            asked.append(paused.read_window(4.0, 4.5, 300))
        return read_indices(a, b)

    monkeypatch.setattr(recording_object, "read_indices", first_piece_then_a_newer_window)
    first = paused.read_window(0.5, 3.5, 300)  # 30 000 samples: two pieces
    qtbot.waitUntil(lambda: any(d.full for d in seen), timeout=30_000)
    assert [(d.request, d.full) for d in seen] == [
        (first, False),
        (asked[0], False),
        (asked[0], True),
    ]
    assert paused.windows_read == 1  # the first window's samples were never all read


def test_a_tdms_window_is_read_whole_without_a_look(
    qtbot: QtBot, recording: Path, tmp_path: Path, paused: FileReader
) -> None:
    from tests.rig.plot_support import make_tdms

    tdms = make_tdms(recording, tmp_path / "lab.tdms")
    seen = answers(paused)
    paused.start()
    with qtbot.waitSignal(paused.opened, timeout=30_000):
        paused.open(str(tdms))
    paused.read_window(1.0, 2.0, 300)
    qtbot.waitUntil(lambda: bool(seen), timeout=30_000)
    assert [(d.preview, d.full) for d in seen] == [(False, True)]


def test_a_window_asked_for_after_a_pause_is_read_without_a_look_and_a_drag_is_looked_at(
    qtbot: QtBot, recording: Path, paused: FileReader, clock: Clock
) -> None:
    seen = answers(paused)
    paused.start()
    with qtbot.waitSignal(paused.opened, timeout=30_000):
        paused.open(str(recording))
    opening = paused.read_window(0.0, 1.0, 300)  # the file's first window: looked at
    qtbot.waitUntil(lambda: paused.windows_read == 1, timeout=30_000)
    clock.now += 10.0  # a pause: the next window is read straight away
    paused_at = paused.read_window(1.0, 2.0, 300)
    qtbot.waitUntil(lambda: paused.windows_read == 2, timeout=30_000)
    clock.now += 0.016  # a mouse's next move: looked at first
    dragged = paused.read_window(1.1, 2.1, 300)
    qtbot.waitUntil(lambda: paused.windows_read == 3, timeout=30_000)
    assert [(d.request, d.preview) for d in seen] == [
        (opening, True),
        (opening, False),
        (paused_at, False),
        (dragged, True),
        (dragged, False),
    ]


def _failures(reader: FileReader) -> list[str]:
    """Every failure as the reader says it, taken on its own thread (none is missed)."""
    said: list[str] = []
    reader.failed.connect(said.append, Qt.ConnectionType.DirectConnection)
    return said


def _settled(qtbot: QtBot, reader: FileReader) -> None:
    """Every request taken by the worker, then the worker stopped: all it had to say is said."""
    qtbot.waitUntil(lambda: not reader._pending, timeout=30_000)
    reader.close()


def test_a_file_that_cannot_be_opened_is_said_once_in_the_openers_words(
    qtbot: QtBot, tmp_path: Path, paused: FileReader
) -> None:
    """The window asked with the file was read for want of a file and its failure ("no
    recording is open") replaced the reason."""
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"hello, not a recording")
    said = _failures(paused)
    paused.open(str(junk))
    paused.read_window(0.0, 10.0, 400)
    paused.start()
    qtbot.waitUntil(lambda: bool(said), timeout=30_000)
    _settled(qtbot, paused)
    assert said == [f"{junk} is not an HDF5 file (it starts with b'hello, n')"]


def test_the_file_open_before_stays_readable_when_another_cannot_be_opened(
    qtbot: QtBot, recording: Path, tmp_path: Path, paused: FileReader
) -> None:
    paused.start()
    with qtbot.waitSignal(paused.opened, timeout=30_000):
        paused.open(str(recording))
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"")
    with qtbot.waitSignal(paused.failed, timeout=30_000):
        paused.open(str(junk))
    paused.read_window(1.0, 1.5, 300)
    data = read(qtbot, paused, 1)
    assert data is not None and data.full and (data.start_s, data.end_s) == (1.0, 1.5)
