"""When the live window draws, and what a frame cost, both by the clock rather than by frames.

A frame is the data handed to the plots (the window's update) and the paint that shows it; its
cost is the sum of the two, the paint included, since on a raster display the paint is most of
it. A display slower than the timer skips frames: with frames costing ``c`` seconds the next is
drawn no sooner than ``c / share`` seconds after the last began (``c`` in the thread's CPU
time, averaged over the last few frames), so that drawing keeps at most ``share`` of the
window's thread and the rest is left for the operator's clicks and the link to the run. One
dear frame among cheap ones (the slow refresh's, 3 a second) costs no slot: paced by each
frame's own cost, every one of them held the next back, and 60 frames a second became 57.
Frames keep to a grid of ``interval_s`` (the display's 60 Hz), not to "an interval after the
last one": the timer ticks every ``TICK_S`` (twice a frame), and a frame is drawn at the tick
nearest its slot (up to half a tick early). Timed from the last frame instead, a frame due
16.7 ms after it missed the tick at 16 ms and waited for the one at 24 ms: 41 frames a second
however idle the machine. The slow refresh (ranges, the
table, the revolution plots, the status line) comes every ``slow_s`` seconds, however many
frames were drawn or skipped meanwhile.

What a frame shows goes by the display clock too (``DisplayClock``): the traces' right edge is a
time that advances with the wall clock at every frame, a little behind the newest sample, not
one that jumps a block at a time when a block comes in (10 to 20 blocks a second): the traces
scroll smoothly at the frame rate while the data comes in blocks.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable

FRAME_S = 1.0 / 60.0  # the display clock: up to 60 redraws a second, as the machine allows
# the window's timer: twice a frame (in its whole milliseconds), so that a frame held back by a
# slow one or a wait for a core comes within half a frame of being due
TICK_S = 0.008
SLOW_S = 1.0 / 3.0  # ranges, table, revolutions and status ~3 times a second
SHARE = 0.5  # at most half of the window's thread spent drawing
COST_WEIGHT = 0.2  # a frame's weight in the frames' mean cost (about the last 5 frames)


class DisplayClock:
    """The time the traces show at their right edge, for a frame drawn at wall time ``wall``.

    The newest sample's time jumps by a block when a block comes in. Shown as it is, the
    traces would move only then, however often the window drew. Here the time shown runs with
    the wall clock, as far behind it as the newest sample was at worst over the last
    ``window_s`` (a block's period and the way to the window: the lag that keeps what is shown
    within what has come). It never goes back, never passes the newest sample, and follows
    a change of the lag smoothly: it runs at between ``slowest`` and ``fastest`` times the wall
    clock's pace, and jumps only when it is more than ``most_behind_s`` behind the newest
    sample (the first frame, a stall of the run)."""

    def __init__(
        self,
        *,
        window_s: float = 2.0,
        slowest: float = 0.5,
        fastest: float = 1.5,
        most_behind_s: float = 0.45,
    ) -> None:
        if window_s <= 0 or not 0 <= slowest <= 1 <= fastest or most_behind_s <= 0:
            raise ValueError(
                "window_s and most_behind_s must be > 0 and slowest <= 1 <= fastest, got "
                f"{window_s}, {most_behind_s}, {slowest}, {fastest}"
            )
        self.window_s, self.slowest, self.fastest = window_s, slowest, fastest
        self.most_behind_s = most_behind_s
        self._gaps: deque[tuple[float, float]] = deque()  # (wall, wall - newest)
        self._shown: float | None = None
        self._wall = 0.0

    def reset(self) -> None:
        self._gaps.clear()
        self._shown = None

    def shown(self, wall: float, newest: float) -> float:
        """The time to show at ``wall``, the newest sample being at ``newest`` (both s)."""
        # the largest gap of the window's: the gaps kept in decreasing order (one smaller than
        # a newer one can never be the largest again), the oldest kept first
        gaps, gap = self._gaps, wall - newest
        while gaps and gaps[-1][1] <= gap:
            gaps.pop()
        gaps.append((wall, gap))
        while gaps[0][0] < wall - self.window_s:
            gaps.popleft()
        target = wall - gaps[0][1]
        last = self._shown
        if last is None or newest - last > self.most_behind_s:
            shown = max(target, newest - self.most_behind_s)
        else:
            step = wall - self._wall
            shown = last + min(max(target - last, self.slowest * step), self.fastest * step)
        shown = min(shown, newest)
        if last is not None:
            shown = max(shown, last)
        self._shown, self._wall = shown, wall
        return shown


class FramePacer:
    def __init__(
        self,
        clock: Callable[[], float] = time.perf_counter,
        *,
        interval_s: float = FRAME_S,
        slow_s: float = SLOW_S,
        share: float = SHARE,
        tick_s: float = TICK_S,
        kept: int = 300,
        cpu_clock: Callable[[], float] | None = None,
    ) -> None:
        if interval_s <= 0 or slow_s <= 0 or not 0 < share <= 1 or not 0 <= tick_s < interval_s:
            raise ValueError(
                f"interval_s and slow_s must be > 0, share in (0, 1] and tick_s in "
                f"[0, interval_s), got {interval_s}, {slow_s}, {share}, {tick_s}"
            )
        self.clock = clock
        # What a frame costs the window's thread, for the pacing: its CPU from the update's
        # start to the paint's end (``time.thread_time``), not its wall time, which on a busy
        # machine counts the waits for a core as drawing and would skip frames for them. None:
        # ``clock`` (a test's clock).
        self.cpu_clock = cpu_clock if cpu_clock is not None else clock
        self._began_cpu = 0.0
        self._mean_cpu: float | None = None  # the frames' CPU cost, a moving mean
        self.interval_s, self.slow_s, self.share = interval_s, slow_s, share
        self.early_s = tick_s / 2  # a frame is drawn at the tick nearest its slot
        self.frame_seconds: deque[float] = deque(maxlen=kept)  # every frame's update + paint
        self.frame_parts: deque[tuple[float, float]] = deque(maxlen=kept)  # (update, paint)
        self.skipped = 0
        # the next frame's slot on the grid (due half a tick before it, at the nearest tick),
        # and when the share of the thread lets it come (not before, early or not)
        self._interval_due = -float("inf")
        self._share_due = -float("inf")
        self._slot = 0.0  # the frame under way's place on the grid
        self._next_slow = -float("inf")
        self._began: float | None = None  # the frame under way: when its update began
        self._update_s = 0.0
        self._update_cpu = 0.0  # the frame under way's update, in the thread's CPU

    def frame_due(self) -> bool:
        """Whether a frame is drawn now (counted as skipped when not, if the interval alone
        would have let it: the timer ticks faster than the frames, so that a frame held back
        by a slow one comes soon after it is due, not a whole tick later)."""
        now = self.clock()
        on_grid = now + self.early_s >= self._interval_due
        if on_grid and now >= self._share_due:
            return True
        if on_grid:
            self.skipped += 1
        return False

    def slow_due(self) -> bool:
        """Whether the slow refresh is due now; when it is, the next is ``slow_s`` from now."""
        now = self.clock()
        if now < self._next_slow:
            return False
        self._next_slow = now + self.slow_s
        return True

    def update_began(self) -> float:
        """A frame's update begins; a frame whose paint never came ends here, as its update."""
        if self._began is not None:
            self._finish(0.0, painted=False)
        now = self.clock()
        self._began = now
        self._began_cpu = self.cpu_clock()
        # on the grid while the frames keep to it; a frame half an interval late or more (a
        # slow one before it, a stall) starts the grid again from now
        due = max(self._interval_due, self._share_due)
        self._slot = due if now - due < self.interval_s / 2 else now
        return now

    def update_ended(self, began: float, changed: bool) -> None:
        """The update that began at ``began`` is done; ``changed``: it gave the plots new data,
        so a paint follows and the frame ends with it. Otherwise nothing was drawn."""
        if changed:
            self._update_s = self.clock() - began
            self._update_cpu = self.cpu_clock() - self._began_cpu
        else:
            self._began = None

    def painted(self, paint_s: float) -> None:
        """The view painted for ``paint_s`` seconds: the frame under way (if any) ends."""
        if self._began is not None:
            self._finish(paint_s, painted=True)

    def reset(self) -> None:
        """A frame and the slow refresh both due now."""
        self._interval_due = self._share_due = self._next_slow = -float("inf")

    def median_ms(self) -> float | None:
        if not self.frame_seconds:
            return None
        ordered = sorted(self.frame_seconds)
        n = len(ordered)
        middle = 0.5 * (ordered[(n - 1) // 2] + ordered[n // 2])
        return middle * 1e3

    def _finish(self, paint_s: float, *, painted: bool) -> None:
        assert self._began is not None
        cost = self._update_s + paint_s
        self.frame_seconds.append(cost)
        self.frame_parts.append((self._update_s, paint_s))
        # its CPU to the paint's end; a frame never painted, its update's (what came between it
        # and this frame's update was not drawing)
        cpu = self.cpu_clock() - self._began_cpu if painted else self._update_cpu
        self._interval_due = self._slot + self.interval_s
        mean = cpu if self._mean_cpu is None else self._mean_cpu
        self._mean_cpu = mean = mean + COST_WEIGHT * (cpu - mean)
        self._share_due = self._began + mean / self.share
        self._began = None
        self._update_s = self._update_cpu = 0.0
