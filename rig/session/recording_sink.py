"""Where the session's blocks go on disk: everything into one recording, or only windows around
events.

``ContinuousSink`` writes every block into one file. ``EventWindowSink`` keeps the last
``pre_trigger_s`` of blocks in memory and writes nothing until an event (an alarm, a trip, a
fault, an operator mark); then it opens a recording that starts with those buffered blocks and
stays open until ``post_trigger_s`` after the last event. Each window is its own file
(``<stem>-001.h5``, ``<stem>-002.h5``, …) whose first sample is the window's first acquisition
index: the stretches between windows were deliberately not recorded, which is not the same as
samples lost, so they must not appear as gaps inside one file.

Both raise ``RecorderError`` (from the writer) when the recording cannot keep up or fails; the
session treats that as a fault. ``wait_s`` > 0 lets a submit wait that long for room in the
writer's queue instead: only for a source no clock paces (the simulated card as fast as
possible), which acquires nothing while it waits.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Protocol

import numpy as np
import numpy.typing as npt

from daq.block import Block
from recordings import RecorderError, RecordingWriter

FloatArray = npt.NDArray[np.float64]
WriterFactory = Callable[[Path, int], RecordingWriter]


class Sink(Protocol):
    @property
    def paths(self) -> tuple[Path, ...]: ...

    @property
    def flushed_samples(self) -> int: ...

    @property
    def queue_high_water(self) -> int:
        """The most items the writer's queue held at once (``RecordingWriter``)."""
        ...

    @property
    def held_bytes(self) -> int:
        """The memory the open writer keeps for data (``RecordingWriter.held_bytes``)."""
        ...

    @property
    def refused(self) -> tuple[int, int] | None:
        """(first index, count) of the samples the last refused ``submit`` did not record."""
        ...

    def submit(self, block: Block, sim: Mapping[str, FloatArray]) -> None: ...

    def event(self, sample_index: int, kind: str, message: str) -> None: ...

    def gap(self, first_index: int, count: int) -> None: ...

    def store_run_up(self, columns: Mapping[str, npt.NDArray[np.generic]]) -> None:
        """The run's run-up curve, for the file to keep as it is closed (where it keeps one)."""
        ...

    def close(self) -> RecorderError | None:
        """Close every open file; never raises; returns the writer's error, if any."""
        ...


def _write(
    writer: RecordingWriter, block: Block, sim: Mapping[str, FloatArray], wait_s: float
) -> None:
    writer.submit(block, timeout_s=wait_s)
    if sim:
        writer.submit_sim(block.first_index, sim, timeout_s=wait_s)


class ContinuousSink:
    """Every block into one recording, handed to the writer as it comes (the writer holds what
    it is given until its next flush and writes it then, one write a dataset)."""

    def __init__(self, path: Path, factory: WriterFactory, wait_s: float = 0.0) -> None:
        self._wait_s = wait_s
        self._writer = factory(path, 0)
        self._writer.start()
        self._paths = (path,)
        self.refused: tuple[int, int] | None = None  # (first index, count) of the last refusal

    @property
    def paths(self) -> tuple[Path, ...]:
        return self._paths

    @property
    def flushed_samples(self) -> int:
        return self._writer.flushed_samples

    @property
    def queue_high_water(self) -> int:
        return self._writer.queue_high_water

    @property
    def held_bytes(self) -> int:
        return self._writer.held_bytes

    def submit(self, block: Block, sim: Mapping[str, FloatArray]) -> None:
        """Raises RecorderError; ``refused`` then says which samples were not recorded."""
        try:
            _write(self._writer, block, sim, self._wait_s)
        except RecorderError:
            self.refused = (block.first_index, block.n_samples)
            raise

    def event(self, sample_index: int, kind: str, message: str) -> None:
        self._writer.add_event(sample_index, kind, message)

    def gap(self, first_index: int, count: int) -> None:
        self._writer.add_gap(first_index, count)

    def store_run_up(self, columns: Mapping[str, npt.NDArray[np.generic]]) -> None:
        if self._writer.keeps_run_up:
            self._writer.set_run_up(columns)

    def close(self) -> RecorderError | None:
        self._writer.close()
        return self._writer.error


class EventWindowSink:
    def __init__(
        self,
        path: Path,
        factory: WriterFactory,
        sample_rate_hz: float,
        pre_trigger_s: float,
        post_trigger_s: float,
        wait_s: float = 0.0,
    ) -> None:
        self._wait_s = wait_s
        self._base = path
        self._factory = factory
        self._pre = round(pre_trigger_s * sample_rate_hz)
        self._post = round(post_trigger_s * sample_rate_hz)
        self._buffer: deque[tuple[Block, Mapping[str, FloatArray]]] = deque()
        self._buffered = 0
        self._writer: RecordingWriter | None = None
        self._close_at = 0
        self._paths: list[Path] = []
        self._flushed_before = 0
        self._high_water_before = 0
        self._error: RecorderError | None = None
        self.refused: tuple[int, int] | None = None

    @property
    def paths(self) -> tuple[Path, ...]:
        return tuple(self._paths)

    @property
    def flushed_samples(self) -> int:
        current = self._writer.flushed_samples if self._writer is not None else 0
        return self._flushed_before + current

    @property
    def queue_high_water(self) -> int:
        current = self._writer.queue_high_water if self._writer is not None else 0
        return max(self._high_water_before, current)

    @property
    def held_bytes(self) -> int:
        return self._writer.held_bytes if self._writer is not None else 0

    def _window_path(self) -> Path:
        number = len(self._paths) + 1
        return self._base.with_name(f"{self._base.stem}-{number:03d}{self._base.suffix or '.h5'}")

    def _close_writer(self) -> None:
        writer = self._writer
        if writer is None:
            return
        self._writer = None
        writer.close()
        self._flushed_before += writer.flushed_samples
        self._high_water_before = max(self._high_water_before, writer.queue_high_water)
        if writer.error is not None and self._error is None:
            self._error = writer.error

    def submit(self, block: Block, sim: Mapping[str, FloatArray]) -> None:
        if self._writer is not None and block.first_index >= self._close_at:
            self._close_writer()
        if self._writer is not None:
            try:
                _write(self._writer, block, sim, self._wait_s)
            except RecorderError:
                self.refused = (block.first_index, block.n_samples)
                raise
            return
        self._buffer.append((block, sim))
        self._buffered += block.n_samples
        # Keep whole blocks covering at least the pre-trigger window (and the current block).
        while len(self._buffer) > 1 and self._buffered - self._buffer[0][0].n_samples >= max(
            self._pre, block.n_samples
        ):
            old, _ = self._buffer.popleft()
            self._buffered -= old.n_samples

    def event(self, sample_index: int, kind: str, message: str) -> None:
        if self._writer is None:
            first = self._buffer[0][0].first_index if self._buffer else sample_index
            path = self._window_path()
            self._paths.append(path)
            writer = self._factory(path, first)
            writer.start()
            self._writer = writer
            # Blocks submitted in order; a buffered block older than a gap stays a gap.
            while self._buffer:
                block, sim = self._buffer.popleft()
                _write(writer, block, sim, self._wait_s)
            self._buffered = 0
        self._writer.add_event(max(sample_index, self._writer.first_index), kind, message)
        self._close_at = max(self._close_at, sample_index + self._post)

    def gap(self, first_index: int, count: int) -> None:
        if self._writer is not None and first_index >= self._writer.first_index:
            self._writer.add_gap(first_index, count)

    def store_run_up(self, columns: Mapping[str, npt.NDArray[np.generic]]) -> None:
        """Nothing: a window is a part of the run, and the curve is the whole run's (a replay
        of a window computes the window's own)."""

    def close(self) -> RecorderError | None:
        self._close_writer()
        return self._error
