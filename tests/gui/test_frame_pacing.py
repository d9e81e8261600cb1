"""When the live window draws: frames skipped by the time a slow display takes, the slow refresh
by the clock, a frame's cost its update and its paint."""

from __future__ import annotations

import itertools

import pytest

from daq.clock import ManualClock
from gui.frame_pacing import FramePacer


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
