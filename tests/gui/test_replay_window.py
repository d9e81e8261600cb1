"""The replay window: the timeline first, a window at full resolution, one cursor for every
trace, export, and playback through the session's pipeline."""

from __future__ import annotations

import csv
import gc
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pyqtgraph as pg
import pytest
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QApplication
from pytestqt.qtbot import QtBot

import gui.replay_export as replay_export
from gui.replay_window import ReplayWindow
from recordings import Recording
from tests.recordings import support
from tests.rig.plot_support import make_recording, make_tdms


def shows(window: ReplayWindow, start_s: float) -> bool:
    """Every plot of the window shows the window starting at ``start_s``."""
    data = window.window_data
    return window.drawn and data is not None and data.start_s == start_s


def _reads_wait_for(
    event: threading.Event, window: ReplayWindow, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The window's reader reads a window's samples only once ``event`` is set (its quick look
    from the overview levels is not held)."""
    read_window = window.reader._window

    def held(*args: Any) -> Any:
        assert event.wait(30.0)
        return read_window(*args)

    monkeypatch.setattr(window.reader, "_window", held)


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_recording(tmp_path_factory.mktemp("replay") / "run.h5")


@pytest.fixture
def windows() -> Iterator[list[ReplayWindow]]:
    """Every window a test opens, shut down at its end (reader thread, replay)."""
    opened: list[ReplayWindow] = []
    yield opened
    for window in opened:
        window.shutdown()


@pytest.fixture
def open_window(qtbot: QtBot, windows: list[ReplayWindow]) -> Callable[[Path], ReplayWindow]:
    def open_(path: Path) -> ReplayWindow:
        window = ReplayWindow(str(path))
        windows.append(window)
        qtbot.addWidget(window)
        window.show()
        qtbot.waitUntil(lambda: window.drawn, timeout=30_000)
        return window

    return open_


def test_the_whole_file_is_on_the_timeline_and_a_window_at_full_resolution(
    qtbot: QtBot, recording: Path, open_window: Callable[[Path], ReplayWindow]
) -> None:
    window = open_window(recording)
    summary = window.summary
    assert summary is not None
    assert window.region.isVisible()
    assert "SIMULATED" in window.windowTitle()
    assert "SIMULATED" in window.timeline.titleLabel.text
    assert all("SIMULATED" in p.titleLabel.text for p in window.detail_plots)
    assert not any("model when played" in p.titleLabel.text for p in window.detail_plots)
    assert summary.overview_min.shape[1] <= 2000
    data = window.window_data
    assert data is not None and data.full
    assert (data.start_s, data.end_s) == (0.0, pytest.approx(5.5))
    x, y = window.detail_curves["lvdt_x"].getData()
    assert x is not None and x.size <= 2 * window.detail.width() + 4
    model_x, _ = window.detail_curves["model_lvdt_x"].getData()
    assert model_x is not None and model_x.size > 0
    with Recording.open(recording) as rec:
        raw = rec.read(units="engineering").channel("lvdt_x")
    assert np.nanmax(y) == pytest.approx(raw.max(), abs=1e-6)  # min/max keeps the peaks
    assert np.nanmin(y) == pytest.approx(raw.min(), abs=1e-6)
    # shown a turn of the event loop after the drawing that made it ``drawn``
    qtbot.waitUntil(lambda: window.first_window_s is not None, timeout=30_000)
    assert window.opened_s is not None and window.opened_s <= window.first_window_s


def test_opening_shows_the_overview_then_the_window_from_the_levels_then_its_samples(
    qtbot: QtBot, recording: Path, windows: list[ReplayWindow], monkeypatch: pytest.MonkeyPatch
) -> None:
    window = ReplayWindow()
    windows.append(window)
    qtbot.addWidget(window)
    order: list[str] = []
    window.overview_shown.connect(lambda: order.append("overview"))
    window.first_window_shown.connect(lambda: order.append("window"))
    looks: list[tuple[bool, bool]] = []
    draw_plot = window._draw_plot

    def spy(k: int, data: Any) -> None:
        looks.append((data.preview, "model_lvdt_x" in data.traces))
        draw_plot(k, data)

    window._draw_plot = spy  # type: ignore[method-assign]
    # The samples are read once the look is on screen: however busy the machine, the look is
    # drawn before the samples replace it (latest-wins would otherwise skip it).
    looked = threading.Event()
    window.first_window_shown.connect(looked.set)
    _reads_wait_for(looked, window, monkeypatch)
    window.show()
    window.open_file(str(recording))
    qtbot.waitUntil(lambda: window.drawn, timeout=30_000)
    assert order == ["overview", "window"]
    n = len(window.detail_plots)
    # every plot first from the overview levels (measured only), then from the samples with
    # the model beside them, each plot once each
    assert looks == [(True, False)] * n + [(False, True)] * n
    data = window.window_data
    assert data is not None and data.full and not data.preview


def test_zooming_reads_the_new_window_and_the_cursor_reads_every_trace(
    qtbot: QtBot, recording: Path, open_window: Callable[[Path], ReplayWindow]
) -> None:
    window = open_window(recording)
    window.region.setRegion((3.0, 3.5))
    qtbot.waitUntil(lambda: shows(window, 3.0), timeout=30_000)
    for plot in window.detail_plots:  # one time axis through every plot
        assert plot.viewRange()[0] == pytest.approx([3.0, 3.5], abs=0.01)
    window.cursors[1].setValue(3.2345)  # any plot's cursor moves them all
    assert all(c.value() == pytest.approx(3.2345) for c in window.cursors)
    text = window.readout.text().replace("\u00a0", " ")  # the values kept whole on a line
    assert "t = 3.2345 s" in text
    with Recording.open(recording) as rec:
        index = round(3.2345 * rec.sample_rate_hz)
        expected = rec.to_engineering(rec.read_indices(index, index + 1))[:, 0]
        model = rec.read_sim(index / rec.sample_rate_hz, (index + 1) / rec.sample_rate_hz)
    for name, value in zip(rec.channel_names, expected, strict=True):
        assert f"{name} {value:.3f}" in text
    assert f"(model {model['model_lvdt_x'][0]:.3f})" in text


def test_export_writes_the_window_as_csv_and_the_view_as_png_and_svg(
    qtbot: QtBot,
    recording: Path,
    tmp_path: Path,
    open_window: Callable[[Path], ReplayWindow],
) -> None:
    window = open_window(recording)
    window.region.setRegion((1.0, 1.1))
    qtbot.waitUntil(lambda: shows(window, 1.0), timeout=30_000)
    rows = window.export_csv(str(tmp_path / "w.csv"))
    with Recording.open(recording) as rec:
        first, stop = rec.index_range(1.0, 1.1)
        truth = rec.to_engineering(rec.read_indices(first, stop))
        sim = rec.read_sim(1.0, 1.1)
    assert rows == stop - first
    with open(tmp_path / "w.csv", encoding="utf-8") as stream:
        table = list(csv.reader(stream))
    header = table[0]
    assert header[0] == "time_s"
    assert "lvdt_x (mm)" in header and "model_lvdt_x (mm)" in header
    assert "damper_r1 (N)" in header
    values = np.array(table[1:], dtype=np.float64)
    x = values[:, header.index("lvdt_x (mm)")]
    np.testing.assert_allclose(x, truth[0], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(
        values[:, header.index("model_lvdt_x (mm)")], sim["model_lvdt_x"], rtol=1e-6, atol=1e-6
    )
    window.export_png(str(tmp_path / "v.png"))
    window.export_svg(str(tmp_path / "v.svg"))
    assert (tmp_path / "v.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "<svg" in (tmp_path / "v.svg").read_text(encoding="utf-8")[:2000]


def test_events_and_gaps_are_marked_on_the_timeline(
    tmp_path: Path, open_window: Callable[[Path], ReplayWindow]
) -> None:
    path = tmp_path / "gappy.h5"
    writer_blocks = support.blocks([500] * 6, skip={3: 250})
    support.write(path, writer_blocks)
    with Recording.open(path) as rec:
        gaps = rec.gaps
    assert gaps, "the writer records the jump as a gap"
    window = open_window(path)
    bands = [i for i in window.timeline.items if isinstance(i, pg.LinearRegionItem)]
    gap_bands = [b for b in bands if b is not window.region]
    rate = support.RATE
    assert [tuple(b.getRegion()) for b in gap_bands] == [
        (pytest.approx(g.first_index / rate), pytest.approx(g.end_index / rate)) for g in gaps
    ]
    assert "1 gaps (250 samples lost)" in window.status.text()


def test_a_tdms_file_opens_with_its_overview(
    recording: Path, tmp_path: Path, open_window: Callable[[Path], ReplayWindow]
) -> None:
    tdms = make_tdms(recording, tmp_path / "lab.tdms")
    window = open_window(tdms)
    assert window.summary is not None and window.summary.n_samples == 55_000
    x, _ = window.detail_curves["lvdt_x"].getData()
    assert x is not None and x.size > 0
    assert "SIMULATED" not in window.windowTitle()  # a TDMS file does not say where it came from
    # raw volts, no calibration: every plot in V (the cells' said N)
    for plot in window.detail_plots:
        assert "(V)" in plot.titleLabel.text and "(N)" not in plot.titleLabel.text
        assert plot.getAxis("left").labelText == "V"
    # no model traces in the file: the model is drawn only while it is played, and its key says so
    assert all("model when played" in p.titleLabel.text for p in window.detail_plots)


def test_a_file_that_is_no_recording_is_said_in_the_window(
    qtbot: QtBot, tmp_path: Path, windows: list[ReplayWindow]
) -> None:
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5 at all")
    window = ReplayWindow(str(junk))
    windows.append(window)
    qtbot.addWidget(window)
    qtbot.waitUntil(lambda: "cannot read" in window.message.text(), timeout=30_000)
    assert window.summary is None
    # the first window, asked for with the file, is not read (nor said) once the file is not
    window.reader.close()
    QApplication.processEvents()  # the reader's last signals, if any, delivered
    assert window.message.text().startswith(f"cannot read: {junk} is not an HDF5 file")
    assert not window.region.isVisible()  # no window over an empty timeline


def test_play_runs_the_pipeline_with_the_model_beside_it(
    qtbot: QtBot, recording: Path, open_window: Callable[[Path], ReplayWindow]
) -> None:
    window = open_window(recording)
    window.speed.setCurrentIndex(window.speed.findData(10.0))
    window.play()
    qtbot.waitUntil(lambda: window.plan is not None, timeout=30_000)
    session = window.session
    assert session is not None
    qtbot.waitUntil(lambda: session.wait(0), timeout=30_000)
    window._play_frame()  # the last frame, then the replay is closed
    result = session.result
    assert result is not None and result.ok
    assert result.revolutions > 10
    assert window.message.text() == f"replay ended: {result.revolutions} revolutions"
    assert window.plan is None
    # the window read again after the replay: its line keeps how the replay ended
    qtbot.waitUntil(lambda: window.drawn and "full resolution" in window.message.text())
    assert window.message.text().startswith(f"replay ended: {result.revolutions} revolutions · ")
    window.region.setRegion((1.0, 3.0))  # the user's next window: the end is old news
    qtbot.waitUntil(lambda: shows(window, 1.0), timeout=30_000)
    assert window.message.text().startswith("window 1.00–3.00 s")


def test_a_new_window_is_drawn_on_every_plot_with_its_samples(
    qtbot: QtBot, recording: Path, open_window: Callable[[Path], ReplayWindow]
) -> None:
    window = open_window(recording)
    window.region.setRegion((2.0, 4.0))
    qtbot.waitUntil(lambda: shows(window, 2.0), timeout=30_000)
    with Recording.open(recording) as rec:
        first, stop = rec.index_range(2.0, 4.0)
        truth = rec.to_engineering(rec.read_indices(first, stop))
        model = rec.read_sim(2.0, 4.0)
    for row, name in enumerate(rec.channel_names):
        for trace, values in ((name, truth[row]), (f"model_{name}", model[f"model_{name}"])):
            t, v = window.detail_curves[trace].getData()
            assert t is not None and v is not None
            assert t[0] >= 2.0 and t[-1] < 4.0
            # min/max per pixel column: the band the samples cover, nothing else
            assert np.nanmax(v) == pytest.approx(values.max(), rel=1e-6, abs=1e-6)
            assert np.nanmin(v) == pytest.approx(values.min(), rel=1e-6, abs=1e-6)
    speed_t, _ = window.detail_curves["speed_rpm"].getData()
    assert speed_t is not None and speed_t.size > 0


def test_answers_that_pile_up_while_the_window_is_busy_draw_only_the_newest(
    qtbot: QtBot, recording: Path, open_window: Callable[[Path], ReplayWindow]
) -> None:
    window = open_window(recording)
    answered = threading.Semaphore(0)
    reader = window.reader
    counted = [reader.windows_read]

    def read_whole() -> None:  # on the reader's thread: a window read from the file, not a look
        if reader.windows_read != counted[0]:
            counted[0] = reader.windows_read
            answered.release()

    # Counted on the reader's thread: the GUI thread handles no event until all three are in.
    reader.window_ready.connect(read_whole, Qt.ConnectionType.DirectConnection)
    drawn: list[float] = []
    draw_plot = window._draw_plot

    def spy(k: int, data: Any) -> None:
        drawn.append(data.start_s)
        draw_plot(k, data)

    window._draw_plot = spy  # type: ignore[method-assign]
    read_before = window.reader.windows_read
    for start in (1.0, 2.0, 3.0):
        window.region.setRegion((start, start + 0.5))
        assert answered.acquire(timeout=30.0)
    assert window.reader.windows_read == read_before + 3  # each was read in turn
    qtbot.waitUntil(lambda: shows(window, 3.0), timeout=30_000)
    assert set(drawn) == {3.0}  # the older answers (and every look) were never drawn
    assert len(drawn) == len(window.detail_plots)  # each plot once


def test_the_window_never_calls_h5py_on_its_own_thread(
    request: pytest.FixtureRequest,
    qtbot: QtBot,
    recording: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    open_window: Callable[[Path], ReplayWindow],
) -> None:
    calls: list[tuple[str, bool]] = []

    def watch(cls: type, name: str) -> None:
        original = getattr(cls, name)

        def watched(*args: Any, **kwargs: Any) -> Any:
            calls.append((f"{cls.__name__}.{name}", threading.current_thread() is main))
            return original(*args, **kwargs)

        monkeypatch.setattr(cls, name, watched)

    main = threading.main_thread()
    # The watch runs Python inside h5py's global lock on the reader's thread (Group.__getitem__
    # holds it while it makes the File): a cyclic garbage collection that the GUI thread starts
    # meanwhile and that frees an h5py object waits for that lock while holding the GIL, and
    # the two threads deadlock (h5py's documented threading caveat). No collection here.
    gc.disable()
    request.addfinalizer(gc.enable)
    for cls, name in (
        (h5py.File, "__init__"),
        (h5py.File, "close"),
        (h5py.Group, "__getitem__"),
        (h5py.Dataset, "__getitem__"),
    ):
        watch(cls, name)
    window = open_window(recording)
    window.region.setRegion((1.0, 3.0))  # full resolution
    qtbot.waitUntil(lambda: shows(window, 1.0), timeout=30_000)
    window.region.setRegion((0.0, 5.5))  # longer than a full read: the overview levels
    qtbot.waitUntil(lambda: shows(window, 0.0), timeout=30_000)
    window.cursors[0].setValue(2.5)
    window.export_csv(str(tmp_path / "w.csv"))
    window.export_png(str(tmp_path / "v.png"))
    window.speed.setCurrentIndex(window.speed.findData(10.0))
    window.play()
    qtbot.waitUntil(lambda: window.session is not None, timeout=30_000)
    window.stop_playing()
    qtbot.waitUntil(lambda: shows(window, 0.0), timeout=30_000)
    window.shutdown()
    assert calls, "the watch sees h5py's calls"
    on_gui_thread = sorted({name for name, on_main in calls if on_main})
    assert on_gui_thread == []


def test_the_csv_export_from_the_menu_runs_beside_the_window(
    qtbot: QtBot,
    recording: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    open_window: Callable[[Path], ReplayWindow],
) -> None:
    window = open_window(recording)
    window.region.setRegion((1.0, 1.5))
    qtbot.waitUntil(lambda: shows(window, 1.0), timeout=30_000)
    target = tmp_path / "menu.csv"
    monkeypatch.setattr(
        replay_export.QFileDialog, "getSaveFileName", lambda *a, **k: (str(target), "")
    )
    writers: list[bool] = []
    write = replay_export.write_window_csv

    def spy(*args: Any) -> int:
        writers.append(threading.current_thread() is threading.main_thread())
        return write(*args)

    monkeypatch.setattr(replay_export, "write_window_csv", spy)
    window.export_csv_dialog()
    qtbot.waitUntil(lambda: "wrote" in window.message.text(), timeout=30_000)
    assert writers == [False]  # written off the GUI thread
    with Recording.open(recording) as rec:
        first, stop = rec.index_range(1.0, 1.5)
        truth = rec.to_engineering(rec.read_indices(first, stop))
    assert window.message.text() == f"wrote {stop - first} rows to {target}"
    with open(target, encoding="utf-8") as stream:
        table = list(csv.reader(stream))
    values = np.array(table[1:], dtype=np.float64)
    np.testing.assert_allclose(values[:, table[0].index("lvdt_y (mm)")], truth[1], atol=1e-6)


def test_a_csv_export_asked_for_while_the_samples_are_read_says_so_and_writes_nothing(
    qtbot: QtBot,
    recording: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    windows: list[ReplayWindow],
) -> None:
    window = ReplayWindow()
    windows.append(window)
    qtbot.addWidget(window)
    read_whole = threading.Event()  # the samples are read only once the test has asked
    _reads_wait_for(read_whole, window, monkeypatch)
    window.show()
    window.open_file(str(recording))
    qtbot.waitUntil(lambda: window.first_window_s is not None, timeout=30_000)
    data = window.window_data
    assert data is not None and data.preview  # the look from the overview levels
    target = tmp_path / "early.csv"
    monkeypatch.setattr(
        replay_export.QFileDialog, "getSaveFileName", lambda *a, **k: (str(target), "")
    )
    window.export_csv_dialog()
    assert window.message.text() == "the window's samples are being read: export in a moment"
    assert not target.exists()
    read_whole.set()
    qtbot.waitUntil(lambda: window.drawn, timeout=30_000)


def test_asking_again_for_the_window_on_screen_reads_and_repaints_nothing(
    qtbot: QtBot, recording: Path, open_window: Callable[[Path], ReplayWindow]
) -> None:
    window = open_window(recording)
    window.region.setRegion((1.0, 2.0))
    qtbot.waitUntil(lambda: shows(window, 1.0), timeout=30_000)
    asked, shown = window.reader.requests, window.window_data
    # a wheel zooming out past the file's ends reports the window it has already
    window._zoomed(None, (1.0, 2.0))
    window._zoomed(None, (1.0, 2.0))
    assert window.reader.requests == asked
    window._zoomed(None, (1.5, 2.5))  # a window moved is read
    assert window.reader.requests == asked + 1
    qtbot.waitUntil(lambda: shows(window, 1.5), timeout=30_000)
    assert window.window_data is not shown


def test_a_file_that_is_no_recording_is_said_in_the_openers_words(
    qtbot: QtBot, tmp_path: Path, windows: list[ReplayWindow]
) -> None:
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5 at all")
    window = ReplayWindow(str(junk))
    windows.append(window)
    qtbot.addWidget(window)
    qtbot.waitUntil(lambda: "cannot read" in window.message.text(), timeout=30_000)
    window.reader.close()  # all the reader had to say is said (its thread joined) ...
    QApplication.processEvents()  # ... and delivered
    assert (
        window.message.text()
        == f"cannot read: {junk} is not an HDF5 file (it starts with b'not hdf5')"
    )


def test_a_broken_file_opened_after_a_good_one_leaves_the_good_one_on_screen(
    qtbot: QtBot,
    recording: Path,
    tmp_path: Path,
    open_window: Callable[[Path], ReplayWindow],
) -> None:
    """The reader closed the file shown before opening the next: a file that could not be
    opened left the window showing a file it could no longer read (no Play, no export, the
    region's windows refused with "no recording is open")."""
    window = open_window(recording)
    title = window.windowTitle()
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"")
    window.open_file(str(junk))
    qtbot.waitUntil(lambda: "cannot read" in window.message.text(), timeout=30_000)
    assert window.message.text() == (
        f"cannot read: {junk} is empty (0 bytes), not a recording (still showing run.h5)"
    )
    assert window.summary is not None and window.summary.path == str(recording)
    assert window.windowTitle() == title
    window.region.setRegion((2.0, 2.25))
    qtbot.waitUntil(lambda: shows(window, 2.0), timeout=30_000)
    assert window.export_csv(str(tmp_path / "w.csv")) == 2500


def test_the_views_export_is_a_png_or_svg_whatever_its_name(
    qtbot: QtBot, recording: Path, tmp_path: Path, open_window: Callable[[Path], ReplayWindow]
) -> None:
    """A name without a suffix (the save dialog adds none) wrote nothing and said nothing."""
    window = open_window(recording)
    window.export_png(str(tmp_path / "view"))
    assert (tmp_path / "view").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    window.export_svg(str(tmp_path / "drawing"))
    assert "<svg" in (tmp_path / "drawing").read_text(encoding="utf-8")[:2000]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drawing", "view"]  # no part left


def test_an_export_that_cannot_be_written_is_said_and_never_lands_on_a_recording(
    qtbot: QtBot,
    recording: Path,
    tmp_path: Path,
    open_window: Callable[[Path], ReplayWindow],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The view's exports failed without a word (and a Qt warning for SVG); the CSV export
    wrote over whatever file was named, a recording too."""
    window = open_window(recording)
    window.region.setRegion((1.0, 1.1))
    qtbot.waitUntil(lambda: shows(window, 1.0), timeout=30_000)
    other = tmp_path / "other.h5"
    other.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(100))
    before = other.read_bytes()
    missing = tmp_path / "missing" / "view.png"
    for dialog in (window.export_png_dialog, window.export_svg_dialog):
        monkeypatch.setattr(window, "_save_dialog", lambda *_: str(missing))
        dialog()
        assert window.message.text().startswith(f"cannot export: {missing}: no such folder")
    monkeypatch.setattr(window, "_save_dialog", lambda *_: str(other))
    window.export_png_dialog()
    assert "is a recording; a recording is never overwritten" in window.message.text()
    window.export_csv_dialog()
    qtbot.waitUntil(lambda: "cannot export" in window.message.text(), timeout=30_000)
    assert "is a recording; a recording is never overwritten" in window.message.text()
    assert other.read_bytes() == before


def test_a_cut_recording_opens_with_salvage_as_its_error_says(
    qtbot: QtBot, recording: Path, tmp_path: Path, windows: list[ReplayWindow]
) -> None:
    """The window said "can be read with salvage (--salvage)", an option `hwm gui` lacked."""
    cut = tmp_path / "cut.h5"
    data = recording.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    refused = ReplayWindow(str(cut))
    windows.append(refused)
    qtbot.addWidget(refused)
    qtbot.waitUntil(lambda: "cannot read" in refused.message.text(), timeout=30_000)
    assert "can be read with salvage (--salvage)" in refused.message.text()
    window = ReplayWindow(str(cut), salvage=True)
    windows.append(window)
    qtbot.addWidget(window)
    window.show()
    qtbot.waitUntil(lambda: window.drawn, timeout=30_000)
    assert window.summary is not None and 0 < window.summary.n_samples < 55_000


def test_a_short_window_is_named_with_the_decimals_its_length_needs(
    qtbot: QtBot, recording: Path, open_window: Callable[[Path], ReplayWindow]
) -> None:
    """At two decimals 2.003–2.008 s read "window 2.00–2.01 s"."""
    window = open_window(recording)
    assert window.message.text() == "window 0.00–5.50 s, full resolution"
    window.region.setRegion((2.003, 2.008))
    qtbot.waitUntil(lambda: shows(window, 2.003), timeout=30_000)
    assert window.message.text() == "window 2.0030–2.0080 s, full resolution"


def test_event_labels_close_in_time_go_on_rows_of_their_own() -> None:
    from gui.replay_plots import LABEL_ROWS, event_label_levels

    # over 100 s a label is 6 s wide: three events within 2 s, one far, one 7 s after the first
    levels = event_label_levels(np.array([10.0, 10.5, 12.0, 17.0, 50.0]), 100.0)
    assert levels[:3] == [0, 1, 2]  # none covers another
    assert levels[3:] == [0, 0]  # far enough from row 0's last: back on top
    many = event_label_levels(np.full(2 * LABEL_ROWS, 3.0), 100.0)
    assert sorted(set(many)) == list(range(LABEL_ROWS))  # never more rows than there is room


def test_the_cursor_readout_breaks_lines_between_values_never_inside_one() -> None:
    from gui.replay_plots import readout_line

    text = readout_line(["<b>t = 1.0000 s</b>", "lvdt_x 0.453 (model 0.626) mm", "speed 200.0 rpm"])
    values = text.split(" · ")
    assert len(values) == 3
    assert all(" " not in value for value in values)  # no space a line may break at
    assert values[1] == "lvdt_x\u00a00.453\u00a0(model\u00a00.626)\u00a0mm"
