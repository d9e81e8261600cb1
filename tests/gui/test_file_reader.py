"""The replay window's reader: one thread, latest-wins both ways."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from pytestqt.qtbot import QtBot

from gui.file_reader import FULL_RESOLUTION_SAMPLES, FileReader
from recordings import Recording
from tests.rig.plot_support import make_recording


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_recording(tmp_path_factory.mktemp("reader") / "run.h5")


@pytest.fixture
def paused() -> Iterator[FileReader]:
    """A reader whose thread is not started yet: requests wait for it."""
    reader = FileReader(start=False)
    yield reader
    reader.close()


def test_of_several_window_requests_only_the_latest_is_read(
    qtbot: QtBot, recording: Path, paused: FileReader
) -> None:
    with qtbot.waitSignal(paused.opened, timeout=30_000):
        paused.open(str(recording))
        for start in (1.0, 2.0, 3.0):
            paused.read_window(start, start + 0.5, 400)
        with qtbot.waitSignal(paused.window_ready, timeout=30_000):
            paused.start()
    answer = paused.take_window()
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
    with qtbot.waitSignal(paused.window_ready, timeout=30_000):
        paused.read_window(1.25, 2.0, 300)
    data = paused.take_window()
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
        with qtbot.waitSignal(paused.window_ready, timeout=30_000):
            paused.read_window(0.0, duration, 200)
    data = paused.take_window()
    assert data is not None and not data.full and data.raw_times is None
    _, v = data.traces["lvdt_x"]
    assert v.size <= 2 * 200
    assert np.nanmax(v) == pytest.approx(truth.max(), abs=1e-6)
    assert np.nanmin(v) == pytest.approx(truth.min(), abs=1e-6)
