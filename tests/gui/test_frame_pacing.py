"""When the live window draws: frames skipped by the time a slow display takes, the slow refresh
by the clock, a frame's cost its update and its paint."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from daq.clock import ManualClock
from gui.frame_pacing import FRAME_S, TICK_S, DisplayClock, FramePacer


def _tick(pacer: FramePacer, clock: ManualClock, update_s: float, paint_s: float) -> bool:
    """One timer tick: a frame drawn (its update and paint taking the times given) if due."""
    if not pacer.frame_due():
        return False
    began = pacer.update_began()
    clock.advance(update_s)
    pacer.update_ended(began, changed=True)
    clock.advance(paint_s)
    pacer.painted(paint_s)
    return True


def test_a_frame_costs_its_update_and_its_paint() -> None:
    clock = ManualClock()
    pacer = FramePacer(clock.now)
    _tick(pacer, clock, 0.002, 0.005)
    assert list(pacer.frame_seconds) == pytest.approx([0.007])
    assert pacer.median_ms() == pytest.approx(7.0)


def test_a_fast_display_draws_at_every_tick() -> None:
    clock = ManualClock()
    pacer = FramePacer(clock.now, interval_s=0.033, share=0.5)
    drawn = 0
    for _ in range(100):
        drawn += _tick(pacer, clock, 0.002, 0.004)
        clock.advance(0.033 - 0.006)  # the timer's next tick
    assert drawn == 100 and pacer.skipped == 0


def test_cheap_frames_keep_to_the_displays_60_hz_on_a_timer_ticking_twice_a_frame() -> None:
    # the window's timer ticks every 8 ms; frames costing 3 ms are drawn 60 times a second, at
    # the ticks nearest their slots (timed from the last frame instead, each waited for the
    # tick after 16.7 ms, at 24 ms: 41.7 a second)
    clock = ManualClock()
    pacer = FramePacer(clock.now, interval_s=FRAME_S, tick_s=TICK_S)
    starts: list[float] = []
    for tick in range(1_250):  # 10 s of ticks
        clock.advance(tick * TICK_S - clock.now())
        now = clock.now()
        if _tick(pacer, clock, 0.001, 0.002):
            starts.append(now)
    gaps = np.diff(starts)
    assert len(starts) / 10.0 == pytest.approx(60.0, abs=0.5)
    assert gaps.min() >= FRAME_S - TICK_S / 2 - 1e-9  # never more than half a tick early
    assert gaps.max() <= FRAME_S + TICK_S  # nor later than the tick after its slot
    assert pacer.skipped == 0


def test_a_dear_frame_among_cheap_ones_costs_no_slot() -> None:
    # the slow refresh's frame (12 ms, 3 a second) among 3 ms ones: still 60 frames a second
    clock = ManualClock()
    pacer = FramePacer(clock.now, interval_s=FRAME_S, tick_s=TICK_S)
    drawn = 0
    for tick in range(1_250):  # 10 s of ticks
        clock.advance(tick * TICK_S - clock.now())
        dear = drawn % 20 == 0
        drawn += _tick(pacer, clock, 0.002, 0.010 if dear else 0.001)
    assert drawn / 10.0 == pytest.approx(60.0, abs=0.5)


def test_a_slow_display_skips_frames_to_keep_its_share_of_the_thread() -> None:
    clock = ManualClock()
    pacer = FramePacer(clock.now, interval_s=0.033, share=0.5)
    starts: list[float] = []
    for _ in range(300):  # 10 s of ticks, each frame costing 100 ms
        now = clock.now()
        if _tick(pacer, clock, 0.010, 0.090):
            starts.append(now)
        clock.advance(0.033)
    gaps = [b - a for a, b in itertools.pairwise(starts)]
    assert min(gaps) >= 0.2 - 1e-9  # a 100 ms frame, then at least 100 ms left to the rest
    busy = 0.1 * len(starts) / (clock.now() - starts[0])
    assert 0.3 < busy <= 0.5
    assert pacer.skipped > 0


def test_a_frame_whose_paint_never_came_ends_at_the_next_update() -> None:
    clock = ManualClock()
    pacer = FramePacer(clock.now)
    began = pacer.update_began()
    clock.advance(0.004)
    pacer.update_ended(began, changed=True)
    clock.advance(1.0)  # no paint (nothing on screen changed)
    pacer.update_began()
    assert list(pacer.frame_seconds) == pytest.approx([0.004])


def test_frames_never_painted_are_paced_by_their_update_not_by_the_wait_for_the_next() -> None:
    # a frame whose paint never came (nothing on screen changed) ends at the next update: its
    # cost is its update's 2 ms, not the 16 ms until then, so 60 frames a second go on
    clock = ManualClock()
    pacer = FramePacer(clock.now, interval_s=FRAME_S, tick_s=TICK_S)
    drawn = 0
    for tick in range(1_250):  # 10 s of ticks
        clock.advance(tick * TICK_S - clock.now())
        if pacer.frame_due():
            began = pacer.update_began()
            clock.advance(0.002)
            pacer.update_ended(began, changed=True)
            drawn += 1
    assert drawn / 10.0 == pytest.approx(60.0, abs=0.5)


def test_an_update_that_changed_nothing_is_no_frame() -> None:
    clock = ManualClock()
    pacer = FramePacer(clock.now)
    began = pacer.update_began()
    clock.advance(0.001)
    pacer.update_ended(began, changed=False)
    pacer.painted(0.003)  # a paint for some other reason (a hover, a resize)
    assert not pacer.frame_seconds and pacer.median_ms() is None


def test_the_slow_refresh_follows_the_clock_not_the_frames() -> None:
    clock = ManualClock()
    pacer = FramePacer(clock.now, slow_s=0.25)
    fast = [pacer.slow_due() for _ in range(1_000)]  # many frames in no time: one refresh
    assert fast.count(True) == 1
    due_at = []
    for step in range(1, 101):  # 1 s in 10 ms steps
        clock.advance(0.01)
        if pacer.slow_due():
            due_at.append(round(step * 0.01, 2))
    assert due_at == [0.25, 0.5, 0.75, 1.0]


def test_pacing_refuses_nonsense() -> None:
    with pytest.raises(ValueError, match="share"):
        FramePacer(share=0.0)
    with pytest.raises(ValueError, match="interval_s"):
        FramePacer(interval_s=0.0)
    with pytest.raises(ValueError, match="tick_s"):
        FramePacer(interval_s=0.01, tick_s=0.01)


def test_the_display_clock_runs_smoothly_over_blocks_and_never_passes_the_newest_sample() -> None:
    # blocks of 0.1 s arriving 10 times a second (0.03 s after their last sample), frames at
    # 60 Hz: the time shown advances at every frame by about a frame, not a block at a time
    display = DisplayClock()
    frame, block = 1.0 / 60.0, 0.1
    shown, newest_at = [], []
    for tick in range(600):  # 10 s
        wall = tick * frame
        newest = math.floor((wall - 0.03) / block) * block
        if newest < 0:
            continue
        shown.append(display.shown(wall, newest))
        newest_at.append(newest)
    steps = np.diff(shown[120:])  # after its first 2 s (the lag's window)
    assert np.all(np.asarray(shown) <= np.asarray(newest_at))
    assert np.all(steps > 0)  # every frame moves
    assert np.median(steps) == pytest.approx(frame, rel=0.05)
    assert steps.max() < 2 * frame  # no block-sized jump
    lag = np.asarray(newest_at[120:]) - np.asarray(shown[120:])
    assert lag.max() <= block + frame  # a block behind at most


def test_the_display_clock_jumps_only_after_a_stall_and_never_goes_back() -> None:
    display = DisplayClock(most_behind_s=0.45)
    assert display.shown(100.0, 5.0) == 5.0  # the first frame shows the newest sample
    assert display.shown(100.1, 5.0) == 5.0  # nothing newer: it waits there
    # the run stalled for 2 s, then 2 s of samples at once: it jumps (not 1.5 times the wall
    # clock's pace for seconds) to the lag seen over the last 2 s, 0.1 s behind them
    assert display.shown(102.1, 7.1) == pytest.approx(7.0)
    before = display.shown(102.2, 7.2)
    assert display.shown(102.3, 7.2) >= before  # never back, whatever the lag does
