"""A recording played back through the same block interface as a live card.

Blocks carry recording indices (the first sample is index 0, as for a fresh acquisition) and
hold exactly the stored samples. A recorded gap is replayed as a gap: the blocks stop at its start
and the next block's ``first_index`` jumps over it, so downstream code sees the same loss the rig
saw; ``gaps`` lists them. With ``on_gap="raise"`` the jump is announced by one
``DaqOverflowError`` (``first_lost_index`` = the gap's start) before the block after it, which is
what a live card does when samples are lost.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Mapping
from typing import Literal

from daq.block import Block
from daq.clock import Clock, SystemClock
from daq.errors import DaqConfigurationError, DaqOverflowError, DaqTimeoutError
from daq.source import default_block_size
from recordings.base import RecordingBase
from recordings.metadata import Gap
from recordings.opening import open_recording


class ReplaySource:
    """Replays a recording (HDF5 or TDMS) at real speed, a multiple of it, or as fast as possible.

    ``speed`` 1.0 is real time, 2.0 twice as fast, None as fast as the consumer reads. Pacing is
    that of a card: a block is delivered when its last sample "would have been acquired".
    """

    def __init__(
        self,
        source: str | os.PathLike[str] | RecordingBase,
        *,
        speed: float | None = 1.0,
        clock: Clock | None = None,
        block_size: int | None = None,
        channel_map: Mapping[str, str] | None = None,
        on_gap: Literal["skip", "raise"] = "skip",
    ) -> None:
        if speed is not None and not (math.isfinite(speed) and speed > 0):
            raise DaqConfigurationError(f"replay speed must be > 0 or None, got {speed}")
        if block_size is not None and block_size < 1:
            raise DaqConfigurationError(f"replay block_size must be >= 1, got {block_size}")
        if on_gap not in ("skip", "raise"):
            raise DaqConfigurationError(f"on_gap must be 'skip' or 'raise', got {on_gap!r}")
        if isinstance(source, RecordingBase):
            self._recording = source
            self._owned = False
        else:
            self._recording = open_recording(source, channel_map)
            self._owned = True
        self._speed = speed
        self._clock: Clock = clock or SystemClock()
        self._block_size = block_size or default_block_size(self._recording.sample_rate_hz)
        self._on_gap = on_gap
        self._gaps = tuple(sorted(self._recording.gaps, key=lambda g: g.first_index))
        self._lock = threading.Lock()
        self._position = 0
        self._origin = 0.0  # clock time at which recording index 0 "was acquired"
        self._announced: set[int] = set()
        self._started = False
        self._stopped = False

    # ---- BlockSource ---------------------------------------------------------------------------

    @property
    def channel_names(self) -> tuple[str, ...]:
        return self._recording.channel_names

    @property
    def sample_rate_hz(self) -> float:
        return self._recording.sample_rate_hz

    @property
    def description(self) -> str:
        return f"replay of {self._recording.description}"

    @property
    def simulated(self) -> bool:
        """Whether the replayed samples came from a model (the recording's own flag)."""
        return self._recording.metadata.simulated

    @property
    def realtime(self) -> bool:
        """A replay waits for its reader: nothing is lost by waiting."""
        return False

    def output_time_s(self) -> float | None:
        """A replay drives nothing."""
        return None

    def start(self) -> None:
        with self._lock:
            if self._started:
                raise RuntimeError("replay source already started")
            self._started = True
            self._origin = self._clock.now() - self._time_of(self._position)

    def read_block(self, timeout_s: float = 1.0) -> Block | None:
        if not self._started or self._stopped:
            raise RuntimeError("replay source is not running (start it first, not after stop)")
        while True:
            with self._lock:
                plan = self._plan()
                if plan is None:
                    return None
                start, stop = plan
                due = self._origin + self._time_of(stop)
                generation = (self._origin, self._position)
            now = self._clock.now()
            if self._speed is not None and due > now:
                if due - now > timeout_s:
                    self._clock.sleep_until(now + timeout_s)
                    raise DaqTimeoutError(
                        f"replay: next block is due in {due - now:.3f} s, beyond the "
                        f"{timeout_s} s timeout"
                    )
                self._clock.sleep_until(due)
            with self._lock:
                if (self._origin, self._position) != generation:
                    continue  # a seek moved the position while we waited
                self._position = stop
                data = self._recording.read_indices(start, stop)
            return Block(start, self.sample_rate_hz, self.channel_names, data)

    def drain(self) -> list[Block]:
        """A file buffers nothing between reads: there is nothing to drain."""
        return []

    def stop(self) -> None:
        with self._lock:
            if self._stopped:
                return
            self._stopped = True
        if self._owned:
            self._recording.close()

    # ---- replay controls -----------------------------------------------------------------------

    @property
    def gaps(self) -> tuple[Gap, ...]:
        """The recorded gaps (recording indices), replayed as jumps in ``first_index``."""
        return self._gaps

    @property
    def duration_s(self) -> float:
        return self._recording.duration_s

    @property
    def position_s(self) -> float:
        """Time of the next sample to be delivered."""
        with self._lock:
            return self._position / self.sample_rate_hz

    @property
    def recording(self) -> RecordingBase:
        return self._recording

    def seek(self, time_s: float) -> None:
        """Continue from the sample at ``time_s`` (clamped to the recording); pacing restarts."""
        if not math.isfinite(time_s):
            raise ValueError(f"seek time must be finite, got {time_s}")
        with self._lock:
            n = self._recording.n_samples
            self._position = min(n, max(0, math.ceil(time_s * self.sample_rate_hz - 1e-6)))
            self._origin = self._clock.now() - self._time_of(self._position)
            self._announced.clear()

    # ---- internals -----------------------------------------------------------------------------

    def _time_of(self, index: int) -> float:
        if self._speed is None:
            return 0.0
        return index / (self.sample_rate_hz * self._speed)

    def _plan(self) -> tuple[int, int] | None:
        """The next block's [start, stop), skipping (or announcing) a gap at the position."""
        n = self._recording.n_samples
        for gap in self._gaps:
            if gap.first_index <= self._position < gap.end_index:
                if self._on_gap == "raise" and gap.first_index not in self._announced:
                    self._announced.add(gap.first_index)
                    raise DaqOverflowError(
                        f"replay: {gap.count} samples were lost in the recording from index "
                        f"{gap.first_index}",
                        first_lost_index=gap.first_index,
                    )
                self._position = min(n, gap.end_index)
        if self._position >= n:
            return None
        stop = min(n, self._position + self._block_size)
        for gap in self._gaps:
            if self._position < gap.first_index < stop:
                stop = gap.first_index
        return self._position, stop
