"""The live window's frames over a run fed by hand: what a frame draws, and what it leaves alone
(a frame with no new sample draws nothing; the orbit, E_d and run-up are set only when a
revolution came in; ranges follow the data)."""

from __future__ import annotations

import dataclasses
from collections import Counter
from collections.abc import Iterator
from typing import Any

import numpy as np
import pyqtgraph as pg
import pytest
from pytestqt.qtbot import QtBot

from daq.clock import ManualClock
from gui.frame_pacing import FRAME_S, SLOW_S
from gui.live_window import LiveWindow
from gui.plots import Line
from gui.scrolling_traces import ScrollingTraces
from rig.analysis.revolution import RevolutionFigures
from rig.analysis.revolution_log import RevolutionLog
from rig.config import RigConfig
from rig.session import Snapshot
from rig.session.display import DisplayStage
from rig.session.live_run import LiveRequest
from tests.gui.conftest import deleted_at_the_end

RATE = 1_000.0
SLOW_EVERY = int(SLOW_S / FRAME_S) + 1  # timer ticks from one slow refresh to the next


class HandFedRun:
    """What the window reads of a run (snapshot, display ring, orbit, revolutions), written by
    the test: every frame's input is known."""

    def __init__(self, config: RigConfig) -> None:
        self.config = config
        self.rate = RATE
        self.display = DisplayStage(config, RATE).ring
        self.events: list[Any] = []
        self.profile = None
        self.recording = None
        self.simulated = True  # the simulated card's run
        self.figure_latencies_s: list[float] = []
        self.samples = 0
        self._stopped = False
        self._revolutions = RevolutionLog(())  # columns, as the run's process hands them
        self._orbit: tuple[np.ndarray, np.ndarray] | None = None
        self._snapshot = self._snap()

    def _snap(self) -> Snapshot:
        return Snapshot(
            state="running",
            samples_acquired=self.samples,
            samples_expected=None,
            time_s=self.samples / RATE,
            speed_rpm=600.0,
            speed_source="setpoint",
            setpoint_rpm=600.0,
            alarm_levels={},
            worst_alarm="normal",
            interlock_tripped=False,
            interlock_reason="",
            last_revolution=self._revolutions[-1] if self._revolutions else None,
            running_summary=None,
            revolutions=len(self._revolutions),
            events=0,
            samples_lost=0,
            recorder_flushed_samples=self.samples,
            error=None,
            block_arrival=0.0,
            published=0.0,
        )

    def feed(self, n: int, amplitude_mm: float = 5.0) -> None:
        """``n`` more samples of a 10 Hz orbit (every ring row a sine of its own size)."""
        t = (self.samples + np.arange(n)) / RATE
        rows = np.vstack(
            [
                amplitude_mm * (k + 1) * np.sin(2 * np.pi * 10 * t)
                for k in range(len(self.display.names))
            ]
        )
        self.samples += n
        self.display.write(self.samples, rows)
        self._snapshot = self._snap()

    def revolution(self) -> None:
        number = len(self._revolutions)
        angle = np.linspace(0.0, 2 * np.pi, 64, endpoint=False)
        circle = np.vstack([np.cos(angle), np.sin(angle)]) * (0.004 + 1e-4 * number)
        self._orbit = (circle, 0.9 * circle)
        figures = {f.name: 1.0 + number for f in dataclasses.fields(RevolutionFigures)}
        start = int(self._revolutions[-1].end_index) if number else 0
        figures.update(number=number, start_index=start, end_index=self.samples, forces=())
        figures.update(end_time_s=self.samples / RATE, speed_rpm=600.0)
        self._revolutions.append(RevolutionFigures(**figures))
        self._snapshot = self._snap()

    def snapshot(self) -> Snapshot:
        return self._snapshot

    def orbit(self) -> tuple[np.ndarray, np.ndarray] | None:
        return self._orbit

    @property
    def revolution_log(self) -> RevolutionLog:
        return self._revolutions

    def wait(self, timeout: float | None = None) -> bool:
        return self._stopped

    def stop(self, reason: str = "") -> None:
        self._stopped = True

    def close(self, timeout_s: float = 0.0) -> None:
        self._stopped = True


@pytest.fixture
def clock() -> ManualClock:
    return ManualClock()


@pytest.fixture
def window(qtbot: QtBot, clock: ManualClock) -> Iterator[LiveWindow]:
    window = deleted_at_the_end(LiveWindow(LiveRequest(rpm=600.0), clock=clock.now))
    window.show()
    window._timer.stop()  # the test draws the frames itself
    yield window


def _attach(window: LiveWindow, run: HandFedRun) -> None:
    window.session = run  # type: ignore[assignment]
    window._tail = run.display  # type: ignore[assignment]
    window._strip = None
    window._model_rows(run.display.names)


@pytest.fixture
def sets(monkeypatch: pytest.MonkeyPatch) -> Counter[int]:
    """How many times each curve item was given data, and each time plot's traces the strip's
    columns (by id)."""
    counts: Counter[int] = Counter()
    for cls, method in (
        (Line, "setData"),
        (pg.PlotDataItem, "setData"),
        (ScrollingTraces, "show_strip"),
    ):
        original = getattr(cls, method)

        def counting(self: Any, *args: Any, _original: Any = original, **kwargs: Any) -> None:
            counts[id(self)] += 1
            _original(self, *args, **kwargs)

        monkeypatch.setattr(cls, method, counting)
    return counts


def _frames(window: LiveWindow, clock: ManualClock, n: int) -> None:
    """``n`` ticks of the window's timer, a frame's interval apart on the window's clock."""
    for _ in range(n):
        clock.advance(FRAME_S)
        window.redraw()


def test_a_frame_with_no_new_sample_draws_nothing(
    window: LiveWindow, clock: ManualClock, sets: Counter[int]
) -> None:
    run = HandFedRun(window.config)
    _attach(window, run)
    run.feed(2_000)
    run.revolution()
    _frames(window, clock, SLOW_EVERY)
    assert sets[id(window.curves[0].item.owner)] == 1
    drawn = len(window.frame_seconds)
    sets.clear()
    _frames(window, clock, 3 * SLOW_EVERY)  # slow refreshes among them
    assert sum(sets.values()) == 0
    assert len(window.frame_seconds) == drawn
    run.feed(50)
    _frames(window, clock, 1)
    assert sets[id(window.curves[0].item.owner)] == 1  # a new block: drawn at the next frame


def test_the_traces_show_every_new_samples_extremes(window: LiveWindow, clock: ManualClock) -> None:
    run = HandFedRun(window.config)
    _attach(window, run)
    for _ in range(40):
        run.feed(37)
        _frames(window, clock, 1)
    run.feed(1_000, amplitude_mm=9.0)  # the last second grows: the trace and its range follow
    _frames(window, clock, SLOW_EVERY)
    x_row = window.curves[0].row
    assert x_row is not None
    t, x = window.curves[0].item.getData()
    assert t[-1] <= 0.0 and t[0] >= -window.config.session.display_seconds
    want = 9.0 * (x_row + 1)
    assert np.nanmax(x) == pytest.approx(want, rel=1e-3)
    assert np.nanmin(x) == pytest.approx(-want, rel=1e-3)
    low, high = window.time_plots[0].viewRange()[1]
    assert low < -want and high > want


def test_the_orbit_and_revolution_plots_are_set_only_for_a_new_revolution(
    window: LiveWindow, clock: ManualClock, sets: Counter[int]
) -> None:
    run = HandFedRun(window.config)
    _attach(window, run)
    orbit, energy, runup = (
        window.orbit_measured.item,
        window.energy_measured.item,
        window.runup[0].item,
    )
    run.feed(500)
    run.revolution()
    _frames(window, clock, SLOW_EVERY)
    assert (sets[id(orbit)], sets[id(energy)], sets[id(runup)]) == (1, 1, 1)
    for _ in range(3 * SLOW_EVERY):  # new samples every frame, no new revolution
        run.feed(20)
        _frames(window, clock, 1)
    assert sets[id(window.curves[0].item.owner)] == 1 + 3 * SLOW_EVERY
    assert (sets[id(orbit)], sets[id(energy)], sets[id(runup)]) == (1, 1, 1)
    run.revolution()
    run.feed(20)
    _frames(window, clock, SLOW_EVERY)
    assert (sets[id(orbit)], sets[id(energy)], sets[id(runup)]) == (2, 2, 2)
    measured, _ = run.orbit() or (None, None)
    assert measured is not None
    np.testing.assert_allclose(orbit.getData()[0], measured[0] * 1e3)


def test_the_status_lines_frame_time_includes_the_paint(
    window: LiveWindow, clock: ManualClock, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = HandFedRun(window.config)
    _attach(window, run)
    update, paint = window._draw_traces, pg.GraphicsView.paintEvent

    def slow_update(*args: Any) -> bool:
        moved: bool = update(*args)
        clock.advance(0.003)
        return moved

    def slow_paint(self: Any, event: Any) -> None:
        paint(self, event)
        clock.advance(0.020)

    monkeypatch.setattr(window, "_draw_traces", slow_update)
    monkeypatch.setattr(pg.GraphicsView, "paintEvent", slow_paint)
    for _ in range(5):
        run.feed(100)
        clock.advance(1.0)
        window.redraw()
        window.graphics.viewport().repaint()  # the paint the new data asks for
    assert list(window.frame_seconds) == pytest.approx([0.023] * 5)
    clock.advance(1.0)
    window.redraw()  # the slow refresh: the status line
    assert "frame 23 ms" in window.status.text()


def test_a_slow_display_draws_less_often_by_the_time_its_frames_take(
    window: LiveWindow, clock: ManualClock, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = HandFedRun(window.config)
    _attach(window, run)
    paint = pg.GraphicsView.paintEvent

    def slow_paint(self: Any, event: Any) -> None:
        paint(self, event)
        clock.advance(0.150)  # a display that takes 150 ms to paint a frame

    monkeypatch.setattr(pg.GraphicsView, "paintEvent", slow_paint)
    drawn_at: list[float] = []
    for _ in range(150):  # the timer's ticks over about 5 s; a block at every tick
        run.feed(33)
        clock.advance(FRAME_S)
        before = window.frames_drawn
        now = clock.now()
        window.redraw()
        if window.frames_drawn > before:
            drawn_at.append(now)
            window.graphics.viewport().repaint()
    gaps = np.diff(drawn_at)
    assert gaps.min() >= 2 * 0.150 - 1e-9  # half the thread left to everything else
    assert gaps.max() <= 2 * 0.150 + FRAME_S + 1e-9  # and drawing again as soon as due
    assert window.pacer.skipped > 0
    clock.advance(1.0)
    window.redraw()  # the samples of the skipped ticks are drawn by the next frame
    assert window._strip is not None and window._strip.end_index == run.samples


def test_the_slow_refresh_comes_a_part_a_frame_each_part_every_third_of_a_second(
    window: LiveWindow, clock: ManualClock, monkeypatch: pytest.MonkeyPatch
) -> None:
    # the ranges, the revolutions and the state (together a frame's slot and more) in turn, one
    # a frame: no frame does two of them, each comes every SLOW_S
    run = HandFedRun(window.config)
    _attach(window, run)
    done: list[tuple[int, str]] = []
    for name, method in (
        ("ranges", "_ranges"),
        ("revolutions", "_draw_revolutions"),
        ("state", "_draw_state"),
    ):
        original = getattr(window, method)

        def note(*args: Any, _name: str = name, _original: Any = original) -> Any:
            done.append((window.frames_drawn, _name))
            return _original(*args)

        monkeypatch.setattr(window, method, note)
    for _ in range(3 * SLOW_EVERY):  # a little over a second
        run.feed(20)
        _frames(window, clock, 1)
    frames = [frame for frame, _ in done]
    assert len(frames) == len(set(frames))  # a part a frame
    parts = Counter(name for _, name in done)
    assert set(parts) == {"ranges", "revolutions", "state"}
    assert all(3 <= n <= 4 for n in parts.values())  # each about 3 times a second
    before = len(done)
    window.draw_now()  # drawn at once (a view or a time window chosen): every part
    assert len({frame for frame, _ in done[before:]}) == 1
    assert sorted(name for _, name in done[before:]) == ["ranges", "revolutions", "state"]
