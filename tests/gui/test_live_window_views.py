"""What the live window's traces show at speed: envelopes over a window of many revolutions,
the waveforms over a few (the switch), the traces moved at every frame between blocks (the
display clock), and the last revolutions phase-aligned."""

from __future__ import annotations

import numpy as np
import pytest
from pytestqt.qtbot import QtBot

from daq.clock import ManualClock
from gui.frame_pacing import FRAME_S
from gui.live_window import VIEWS, LiveWindow
from gui.revolution_view import phase_of
from gui.scrolling_traces import envelope_columns
from rig.session.live_run import LiveRequest
from tests.gui.conftest import deleted_at_the_end
from tests.gui.test_live_window_frames import SLOW_EVERY, HandFedRun, _attach, _frames

# the fixtures, re-exported to this module
from tests.gui.test_live_window_frames import clock as clock
from tests.gui.test_live_window_frames import window as window

RATE = 1_000.0


def test_envelopes_over_many_revolutions_waveforms_over_a_few() -> None:
    # 10 s at 600 rpm is 100 revolutions: an envelope over a revolution's columns (0.1 s)
    assert envelope_columns(10.0, 600.0, 0.01, 0) == 10
    assert envelope_columns(0.5, 600.0, 0.001, 10) == 0  # 5 revolutions: the waveforms
    assert envelope_columns(1.0, 600.0, 0.001, 0) == 0  # 10: between, as it was
    assert envelope_columns(1.0, 600.0, 0.001, 100) == 100
    assert envelope_columns(10.0, 660.0, 0.01, 10) == 10  # a small change of speed: kept
    assert envelope_columns(10.0, 1200.0, 0.01, 10) == 5  # a large one: a revolution again
    assert envelope_columns(10.0, 0.0, 0.01, 10) == 0  # the drum at rest


def test_the_traces_switch_from_the_envelope_to_the_waveform_when_zoomed_in(
    window: LiveWindow, clock: ManualClock
) -> None:
    run = HandFedRun(window.config)  # a 10 Hz sine on every row: 600 rpm, as its snapshots say
    _attach(window, run)
    for _ in range(100):
        run.feed(100)
        _frames(window, clock, 1)
    _frames(window, clock, SLOW_EVERY)
    x = window.curves[0]
    assert x.row is not None
    amplitude = 5.0 * (x.row + 1)
    traces = window._scrolling["x"]
    assert traces.envelope > 0
    _, values = x.item.getData()
    # past the first revolution's columns (whose window reaches before the strip's start)
    lows, highs = values[0::2][traces.envelope :], values[1::2][traces.envelope :]
    # a band from -A to +A over the whole window, not a hundred cycles drawn across it
    assert lows.size > 400
    assert np.nanmin(highs) > 0.99 * amplitude
    assert np.nanmax(lows) < -0.99 * amplitude
    window.show_time_window(0.5)  # 5 revolutions
    for _ in range(SLOW_EVERY):
        run.feed(17)
        _frames(window, clock, 1)
    assert traces.envelope == 0
    t, values = x.item.getData()
    assert t[0] >= -0.5 - 0.01 and t[-1] <= 0.0
    # the waveform: the sine itself, every value of the cycle (not only its extremes)
    assert np.nanmin(np.abs(values)) < 0.1 * amplitude
    assert np.nanmax(values) == pytest.approx(amplitude, rel=2e-3)


def test_frames_move_the_traces_between_blocks(window: LiveWindow, clock: ManualClock) -> None:
    # blocks of 0.1 s ten times a second, the display clock's ticks 60 times a second: every
    # tick moves the traces (a frame drawn and painted), never back, never past the newest
    run = HandFedRun(window.config)
    _attach(window, run)
    traces = window._scrolling["x"]
    ticks_per_block = round(0.1 / FRAME_S)
    shown, positions, frames = [], [], []
    for _ in range(40):
        run.feed(100)
        for _ in range(ticks_per_block):
            drawn = len(window.frame_seconds)
            _frames(window, clock, 1)
            window.graphics.viewport().repaint()  # the paint the frame asked for
            assert window._shown_s is not None
            shown.append(window._shown_s)
            # where the plot's left edge is in the picture's absolute pixels (the picture's
            # own scrolls, a jump of its position by whole pixels, taken out)
            positions.append(traces._base - traces.pos().x())
            frames.append(len(window.frame_seconds) - drawn)
            assert window._shown_s <= run.samples / RATE
    # from the second block on (the first shows its newest sample and waits: the lag is not
    # known yet) the time shown runs with the clock, and a frame is drawn whenever that moves
    # the picture by a pixel (at every tick, but where a tick's move is under a pixel) or new
    # columns were drawn into it
    settled = 2 * ticks_per_block
    moved = [int(d != 0) for d in np.diff(positions[settled - 1 :])]
    assert all(f >= m for f, m in zip(frames[settled:], moved, strict=True))
    assert sum(moved) >= 0.8 * len(moved)
    pixels = positions[-1] - positions[settled - 1]
    assert pixels == pytest.approx((shown[-1] - shown[settled - 1]) * traces._pps, abs=1.0)
    steps = np.diff(shown[settled:])
    assert np.all(steps > 0)
    assert np.median(steps) == pytest.approx(FRAME_S, rel=0.1)
    assert np.all(np.diff(positions[settled:]) >= 0)  # on, never back


def test_phase_of_places_each_sample_in_its_revolution() -> None:
    starts = np.array([100.0, 200.0, 300.0])
    ends = np.array([200.0, 300.0, 400.0])
    got = phase_of(np.array([99, 100, 150, 299, 300, 399, 400]), starts, ends)
    np.testing.assert_allclose(got[1:6], [-3.0, -2.5, -1.01, -1.0, -0.01])
    assert np.isnan(got[0]) and np.isnan(got[6])


def test_the_last_revolutions_view_shows_each_cycle_at_its_drum_angle(
    window: LiveWindow, clock: ManualClock
) -> None:
    run = HandFedRun(window.config)
    _attach(window, run)
    for _ in range(8):  # revolutions of 100 samples, the sine's cycle: one per revolution
        run.feed(100)
        run.revolution()
    window.views.setCurrentIndex(1)
    view = window.revolution_view
    assert view.visible() and not window.graphics.isVisible()
    _frames(window, clock, 1)
    assert view.draws == 1
    x_row = window.curves[0].row
    assert x_row is not None
    measured = next(c for c in view.curves if c.row == x_row)
    phase, values = measured.item.getData()
    assert phase.min() >= -view.count and phase.max() < 0.0
    # every sample at its revolution's number plus its fraction of it: the sine at that angle
    amplitude = 5.0 * (x_row + 1)
    np.testing.assert_allclose(values, amplitude * np.sin(2 * np.pi * phase), atol=1e-9)
    _frames(window, clock, 3)
    assert view.draws == 1  # no new revolution: nothing drawn again
    window.revolution_count.setValue(3)
    assert view.draws == 2
    phase, _ = measured.item.getData()
    assert phase.min() >= -3.0


def test_the_window_opened_on_the_last_revolutions_is_whole_once_it_shows_them_all(
    qtbot: QtBot, clock: ManualClock
) -> None:
    # hwm gui --view revolutions --screenshot FILE: the picture is taken at the first full
    # frame, which for this view is its revolutions drawn, not the traces' (never drawn here)
    window = deleted_at_the_end(
        LiveWindow(LiveRequest(rpm=800.0), clock=clock.now, view="revolutions")
    )
    window.show()
    window._timer.stop()
    assert window.view == "revolutions"
    assert window.views.currentIndex() == VIEWS.index("revolutions")
    assert window.revolution_view.visible() and not window.graphics.isVisible()
    run = HandFedRun(window.config)
    _attach(window, run)
    for _ in range(window.revolution_view.count - 1):
        run.feed(100)
        run.revolution()
    with qtbot.assertNotEmitted(window.full_frame_drawn):
        _frames(window, clock, SLOW_EVERY)
    assert window.full_frame_s is None  # one revolution short of the view's
    run.feed(100)
    run.revolution()
    with qtbot.waitSignal(window.full_frame_drawn, timeout=1_000):
        _frames(window, clock, SLOW_EVERY)
    assert window._orbit is None  # the traces' plots were never drawn


def test_the_window_refuses_a_view_it_does_not_have() -> None:
    with pytest.raises(ValueError, match="traces, revolutions"):
        LiveWindow(LiveRequest(), view="orbit")
