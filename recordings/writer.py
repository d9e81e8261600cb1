"""The recorder: a thread that writes blocks to an HDF5 recording, fed by a bounded queue.

The session calls ``submit`` from its fan-out thread; it never waits on the disk. Everything that
touches h5py runs on the writer thread. The file is flushed at least every ``flush_interval_s``
of the injected clock, so a crash (SIGKILL, power loss of the process) loses at most that much.

The writer gathers what it is given between two flushes in memory (as float32, what the file
keeps) and writes it just before the flush, one write a dataset: an h5py call costs about as
much as writing a few thousand samples, and a block of 500 samples went to 7 channels, 11 model
traces and the overview's levels in ~80 calls (0.07 of a core at 7 × 10 kS/s; ~0.01 now).
Nothing is less safe for it: what is written but not flushed is no more in the file after a
kill than what is held.

A flush writes whole chunks: once every channel and trace has reached a chunk boundary past the
last flush (and a quarter of ``flush_interval_s`` has passed since it), what is held up to that
boundary is written and flushed and the rest stays held. HDF5 writes a chunk whole, checksum
and all, so a flush in the middle of a chunk wrote that chunk again at the next flush (at the
card's full rate, chunks of ~0.46 s against flushes every 0.5 s: every chunk went to the disk
about twice). A flush that ends inside a chunk comes only after ``flush_interval_s`` without a
boundary (a slow rate, a pause), at a flush asked for and at the close.

What the queue holds is float32 too, in buffers taken from a pool (``_Slots``) and given back
once the writer has copied them: the queue never keeps the caller's float64 arrays alive, and
nothing is allocated per block. The pool is made for a full queue when the first block comes,
so a queue that fills later (the machine busy, the disk slow) takes no memory more;
``queue_high_water`` says how deep it got, ``held_bytes`` what the writer keeps.
"""

from __future__ import annotations

import contextlib
import errno
import math
import os
import queue
import re
import shutil
import threading
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, TypeAlias

import numpy as np
import numpy.typing as npt

from recordings import format as fmt
from recordings.errors import RecorderError
from recordings.metadata import ChannelInfo, Event, RecordingMetadata
from recordings.store import RecordingStore

if TYPE_CHECKING:
    # Types only: importing any daq module runs daq/__init__, which loads the simulated card and
    # numba (about a second in a fresh process); reading a recording needs none of it.
    from daq.block import Block
    from daq.clock import Clock

# How long the idle writer waits for work before checking the flush deadline again (real time).
_IDLE_POLL_S = 0.05
# The most samples a channel (or model trace) held in memory between writes: two chunks (a whole
# chunk and what came after its boundary), at least 4 Ki; a block longer than that is written as
# it comes.
_MIN_HELD_SAMPLES = 1 << 12
_MAX_HELD_SAMPLES = 1 << 20
# The shortest time between two flushes of whole chunks, a part of the flush interval: where a
# chunk (at most 64 Ki samples) lasts a few tens of ms, or the writer is fed faster than real
# time (an import), several chunks go per flush, not a flush per chunk.
_CHUNK_FLUSH_SPACING = 0.25


class _Slots:
    """Float32 buffers of ``rows`` × (at least) n samples for the items on the queue: taken by
    the producer, given back by the writer once it has copied them, and reused.

    ``reserve`` of them (as many as a full queue needs) are made, and filled, when the first
    block comes: the process has their memory from the start, and a queue that fills later (the
    machine busy, the disk slow) takes none more. One more is made only when none is free."""

    def __init__(self, rows: int, reserve: int) -> None:
        self.rows = rows
        self.reserve = reserve
        self._free: deque[npt.NDArray[np.float32]] = deque()  # append/pop: thread-safe
        self._samples = 0  # each buffer's length: the longest asked for so far
        self._allocated = 0  # buffers of the current length in existence

    def take(self, n: int) -> npt.NDArray[np.float32]:
        """A buffer of ``rows`` × (>= n); ``[:, :n]`` of it is the caller's to fill."""
        if n > self._samples:  # a longer block than before: buffers of the new length from now
            self._samples = n
            self._free.clear()
            self._free.extend(
                np.full((self.rows, n), np.nan, dtype=fmt.SAMPLE_DTYPE) for _ in range(self.reserve)
            )
            self._allocated = self.reserve
        while True:
            try:
                buffer = self._free.pop()
            except IndexError:
                self._allocated += 1
                return np.empty((self.rows, self._samples), dtype=fmt.SAMPLE_DTYPE)
            if buffer.shape[1] >= n:
                return buffer

    def give(self, buffer: npt.NDArray[np.float32]) -> None:
        if buffer.shape[1] == self._samples:  # an older, shorter buffer is dropped
            self._free.append(buffer)

    def release(self) -> None:
        """The writer has ended: its buffers go (a window that keeps the finished session
        keeps no recorder memory), and none are made ahead again."""
        self.reserve = 0
        self._free.clear()
        self._allocated = 0

    @property
    def allocated_bytes(self) -> int:
        return self._allocated * self.rows * self._samples * fmt.SAMPLE_DTYPE.itemsize


class _Held:
    """Consecutive samples of some rows (the channels, or one model trace) not written yet, in a
    float32 buffer allocated once: ``start`` is the recording index of the first, ``count`` how
    many are held."""

    def __init__(self, rows: int, capacity: int) -> None:
        self.rows = rows
        self.capacity = capacity
        self._buffer: npt.NDArray[np.float32] | None = None  # allocated on first use
        self.start = 0
        self.count = 0

    @property
    def end(self) -> int:
        return self.start + self.count

    def fits(self, position: int, n: int) -> bool:
        """Whether ``n`` samples at ``position`` can be added (they follow what is held, or
        nothing is held, and there is room)."""
        return (self.count == 0 or position == self.end) and self.count + n <= self.capacity

    @property
    def allocated_bytes(self) -> int:
        return 0 if self._buffer is None else self._buffer.nbytes

    def add(self, position: int, values: npt.NDArray[np.floating]) -> None:
        """Add (rows × n) values (1-D for one row) at ``position``; ``fits`` said yes."""
        if self._buffer is None:
            # Filled at once: its pages are the process's from the first block, not one flush
            # interval deeper at a time as a late catch-up first reaches them.
            self._buffer = np.full((self.rows, self.capacity), np.nan, dtype=fmt.SAMPLE_DTYPE)
        if self.count == 0:
            self.start = position
        n = values.shape[-1]
        self._buffer[:, self.count : self.count + n] = values  # converted to float32 here
        self.count += n

    def take(self) -> npt.NDArray[np.float32]:
        """What is held (a view, valid until the next ``add``), emptied."""
        assert self._buffer is not None
        held = self._buffer[:, : self.count]
        self.count = 0
        return held

    def release(self) -> None:
        self._buffer = None
        self.count = 0

    def head(self, end: int) -> npt.NDArray[np.float32]:
        """What is held before recording index ``end`` (a view; ``drop_head`` when written)."""
        assert self._buffer is not None
        return self._buffer[:, : end - self.start]

    def drop_head(self, end: int) -> None:
        """Forget what is held before ``end``: the rest moves to the buffer's front."""
        assert self._buffer is not None
        n = end - self.start
        rest = self.count - n
        if rest > 0:
            self._buffer[:, :rest] = self._buffer[:, n : self.count]
        self.start, self.count = end, rest


@dataclass(frozen=True, slots=True)
class _SampleItem:
    """A block's samples on the queue: float32 in a buffer of the pool (``values`` a view)."""

    position: int
    values: npt.NDArray[np.float32]
    buffer: npt.NDArray[np.float32]


@dataclass(frozen=True, slots=True)
class _SimItem:
    """A block's model traces, each a float32 row of one buffer of the pool."""

    position: int
    traces: dict[str, npt.NDArray[np.float32]]
    buffers: tuple[npt.NDArray[np.float32], ...]


@dataclass(frozen=True, slots=True)
class _FlushItem:
    done: threading.Event


class _StopItem:
    pass


class _LowDiskSpace(Exception):
    def __init__(self, free_bytes: int) -> None:
        super().__init__(free_bytes)
        self.free_bytes = free_bytes


_Item: TypeAlias = "_SampleItem | _SimItem | _FlushItem | _StopItem"


def _system_clock() -> Clock:
    from daq.clock import SystemClock  # deferred: see the TYPE_CHECKING import above

    return SystemClock()


def describe_write_error(error: BaseException) -> str:
    """Say in plain words what a write failure means for the operator.

    HDF5 reports a failed system call inside a long multi-line message; the errno and the
    system's text are picked out of it.
    """
    text = " ".join(str(error).split()) or type(error).__name__
    code = getattr(error, "errno", None)
    found = re.search(r"errno = (\d+), error message = '([^']*)'", text)
    if found:
        code = int(found.group(1))
        text = f"{found.group(2)} (errno {code}) in HDF5: {text.split(' (')[0]}"
    if code == errno.ENOSPC:
        return f"the disk is full: {text}"
    if code == errno.EFBIG:
        return f"the file reached the file system's size limit: {text}"
    if code == errno.EDQUOT:
        return f"the disk quota is exhausted: {text}"
    return f"write error: {text}"


# The longest flush interval there is (the promise of the format: a kill loses at most this).
MAX_FLUSH_INTERVAL_S = 1.0


def reserve_bytes(sample_rate_hz: float, n_channels: int) -> int:
    """The free space a writer keeps on its disk by default: it stops cleanly (the file closed
    and complete) once less is left, because HDF5 cannot close a file on a full disk. 64 MiB
    plus ten seconds of data."""
    return (64 << 20) + int(10 * sample_rate_hz * n_channels * fmt.SAMPLE_DTYPE.itemsize)


class RecordingWriter:
    """Writes one recording; a context manager (``start`` on enter, ``close`` on exit).

    Sample indices passed in (block ``first_index``, events, gaps) are the session's acquisition
    indices; ``first_index`` is the acquisition index of the recording's first sample, which the
    file stores as index 0. A block that starts after the previous one ended is a loss: the
    skipped samples read back as NaN and appear in the gaps table.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        channels: Sequence[ChannelInfo],
        sample_rate_hz: float,
        metadata: RecordingMetadata,
        *,
        queue_blocks: int = 64,
        sim_trace_names: Sequence[str] = (),
        first_index: int = 0,
        clock: Clock | None = None,
        flush_interval_s: float = MAX_FLUSH_INTERVAL_S,
        start_time_utc: datetime | None = None,
        on_flush: Callable[[int], None] | None = None,
        on_error: Callable[[RecorderError], None] | None = None,
        min_free_bytes: int | None = None,
        run_up: bool = False,
    ) -> None:
        """``run_up``: the file gets a run-up table, written at the close from ``set_run_up``
        (docs/recording-format.md, ``/result/run_up``)."""
        names = [c.name for c in channels]
        if not names:
            raise ValueError("a recording needs at least one channel")
        if len(set(names)) != len(names):
            raise ValueError(f"channel names must be unique, got {names}")
        if len(set(sim_trace_names)) != len(sim_trace_names):
            raise ValueError(f"sim trace names must be unique, got {list(sim_trace_names)}")
        for name in sim_trace_names:
            ChannelInfo(name)  # same naming rule as channels
        if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0):
            raise ValueError(f"sample_rate_hz must be finite and > 0, got {sample_rate_hz}")
        if queue_blocks < 1:
            raise ValueError(f"queue_blocks must be >= 1, got {queue_blocks}")
        if not 0 < flush_interval_s <= 1.0:
            raise ValueError(f"flush_interval_s must be in (0, 1] s, got {flush_interval_s}")
        if first_index < 0:
            raise ValueError(f"first_index must be >= 0, got {first_index}")
        self.path = Path(path)
        self.channels = tuple(channels)
        self.channel_names = tuple(names)
        self.sample_rate_hz = float(sample_rate_hz)
        self.metadata = metadata
        self.sim_trace_names = tuple(sim_trace_names)
        self.first_index = first_index
        self._clock: Clock = clock or _system_clock()
        self._flush_interval_s = flush_interval_s
        self._start_time = start_time_utc or datetime.now(UTC)
        self._on_flush = on_flush
        self._on_error = on_error
        self._min_free_bytes = (
            min_free_bytes
            if min_free_bytes is not None
            else reserve_bytes(self.sample_rate_hz, len(names))
        )

        self._queue: queue.Queue[_Item] = queue.Queue(maxsize=queue_blocks)
        self._notes: deque[Event | tuple[int, int]] = deque()  # events and gaps: never dropped
        self._lock = threading.Lock()  # guards the submit-side bookkeeping below
        self._next_index = first_index
        self._sim_next: dict[str, int] = dict.fromkeys(self.sim_trace_names, first_index)
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._closed = False
        self._error: RecorderError | None = None
        self._flushed_samples = 0
        # The queue's buffers (taken by ``submit``, given back by the writer thread).
        # A block's traces follow its samples on the queue: a full queue holds half of each (and
        # the writer one of each being copied); without traces, all of it samples.
        traced = bool(self.sim_trace_names)
        per_kind = math.ceil(queue_blocks / 2) + 1 if traced else queue_blocks + 1
        self._sample_slots = _Slots(len(names), per_kind)
        self._sim_slots = _Slots(len(self.sim_trace_names), per_kind if traced else 0)
        self._queue_high_water = 0
        # Writer thread only: what is held until the next flush (see the module's doc).
        self._chunk = fmt.chunk_samples(self.sample_rate_hz)
        held = min(_MAX_HELD_SAMPLES, max(_MIN_HELD_SAMPLES, 2 * self._chunk))
        self._held_samples = _Held(len(names), held)
        self._held_sim = {name: _Held(1, held) for name in self.sim_trace_names}
        self._flushed_end = 0  # recording index up to which every dataset was last flushed
        self._written_samples = 0  # recording positions written to the store
        self.keeps_run_up = run_up
        self._run_up: dict[str, npt.NDArray[np.generic]] | None = None
        self._holds: dict[str, npt.NDArray[np.generic]] | None = None
        self._written_sim = dict.fromkeys(self.sim_trace_names, 0)

    # ---- state the session reads -------------------------------------------------------------

    @property
    def error(self) -> RecorderError | None:
        """Why the recording stopped, if it failed; None while healthy or after a clean close."""
        return self._error

    @property
    def flushed_samples(self) -> int:
        """Samples per channel that are on disk for certain (as of the last flush)."""
        return self._flushed_samples

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    @property
    def queue_high_water(self) -> int:
        """The most items (a block's samples, its traces) the queue has held at once."""
        return self._queue_high_water

    @property
    def held_bytes(self) -> int:
        """The memory the writer keeps for data: the queue's buffers (made for a full queue when
        the first block comes) and what it holds between flushes; 0 once it has ended."""
        held = self._held_samples.allocated_bytes + sum(
            h.allocated_bytes for h in self._held_sim.values()
        )
        return self._sample_slots.allocated_bytes + self._sim_slots.allocated_bytes + held

    # ---- life cycle ----------------------------------------------------------------------------

    def start(self) -> None:
        """Create the file and start the writer thread; raises RecorderError if it cannot."""
        if self._thread is not None:
            raise RecorderError(f"recording {self.path} was already started")
        self._thread = threading.Thread(
            target=self._run, name=f"recorder:{self.path.name}", daemon=True
        )
        self._thread.start()
        self._ready.wait()
        if self._error is not None:
            self._thread.join()
            raise self._error

    def close(self) -> None:
        """Write everything queued, finish the overview, flush and close. Idempotent.

        Never raises for a write failure: that is in ``error`` (and was reported to
        ``on_error``). Safe to call after an error, or without ``start``.
        """
        with self._lock:
            if self._closed:
                return
            self._closed = True
        thread = self._thread
        if thread is None:
            return
        while thread.is_alive():
            try:
                self._queue.put(_StopItem(), timeout=_IDLE_POLL_S)
                break
            except queue.Full:
                continue  # the writer is draining; it died if is_alive turns false
        thread.join()

    def __enter__(self) -> RecordingWriter:
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # ---- producer side (session thread) --------------------------------------------------------

    def _check_open(self) -> None:
        if self._error is not None:
            raise RecorderError(str(self._error)) from self._error
        if self._closed:
            raise RecorderError(f"recording {self.path} is closed")
        if self._thread is None:
            raise RecorderError(f"recording {self.path} was not started")

    def submit(self, block: Block, *, timeout_s: float = 0.0) -> None:
        """Queue a block for writing; by default never waits.

        Raises RecorderError when the queue is full (the block is not recorded: its samples
        will show as a gap when the next block is accepted) or the writer has failed or closed.
        ``timeout_s`` > 0 waits that long for room (for offline conversion, never live).
        """
        if block.channel_names != self.channel_names:
            raise ValueError(
                f"block channels {block.channel_names} differ from the recording's "
                f"{self.channel_names}"
            )
        if block.sample_rate_hz != self.sample_rate_hz:
            raise ValueError(
                f"block rate {block.sample_rate_hz} Hz differs from the recording's "
                f"{self.sample_rate_hz} Hz"
            )
        with self._lock:
            self._check_open()
            if block.first_index < self._next_index:
                raise ValueError(
                    f"block at index {block.first_index} overlaps samples already submitted "
                    f"(next expected index {self._next_index})"
                )
            n = block.n_samples
            buffer = self._sample_slots.take(n)
            values = buffer[:, :n]
            np.copyto(values, block.volts, casting="unsafe")  # to float32, what is kept
            try:
                self._put(
                    _SampleItem(block.first_index - self.first_index, values, buffer),
                    timeout_s,
                    f"recorder queue full ({self._queue.maxsize} blocks): the disk is not "
                    f"keeping up; samples {block.first_index}..{block.end_index - 1} were not "
                    "recorded",
                )
            except RecorderError:
                self._sample_slots.give(buffer)
                raise
            self._next_index = block.end_index

    def submit_sim(
        self,
        first_index: int,
        traces: Mapping[str, npt.ArrayLike],
        *,
        timeout_s: float = 0.0,
    ) -> None:
        """Queue model traces on the samples' time base, from acquisition index ``first_index``."""
        arrays = {name: np.asarray(values) for name, values in traces.items()}
        unknown = sorted(set(arrays) - set(self.sim_trace_names))
        if unknown:
            raise ValueError(
                f"sim traces {unknown} were not declared; declared: {list(self.sim_trace_names)}"
            )
        for name, values in arrays.items():
            if values.ndim != 1:
                raise ValueError(f"sim trace {name!r} must be 1-D, got shape {values.shape}")
        with self._lock:
            self._check_open()
            for name in arrays:
                if first_index < self._sim_next[name]:
                    raise ValueError(
                        f"sim trace {name!r} at index {first_index} overlaps what was already "
                        f"submitted (next index {self._sim_next[name]})"
                    )
            item = self._sim_item(first_index - self.first_index, arrays)
            try:
                self._put(
                    item,
                    timeout_s,
                    f"recorder queue full ({self._queue.maxsize} items): model traces from index "
                    f"{first_index} were not recorded",
                )
            except RecorderError:
                self._give_back(item)
                raise
            for name, values in arrays.items():
                self._sim_next[name] = first_index + values.shape[0]

    def _sim_item(self, position: int, arrays: Mapping[str, npt.NDArray[Any]]) -> _SimItem:
        """The traces as float32 rows of pooled buffers: one buffer for traces of one length
        (a session's block), a buffer each otherwise."""
        lengths = {values.shape[0] for values in arrays.values()}
        traces: dict[str, npt.NDArray[np.float32]] = {}
        buffers: list[npt.NDArray[np.float32]] = []
        if len(lengths) == 1:
            n = lengths.pop()
            buffer = self._sim_slots.take(n)
            buffers.append(buffer)
            for row, (name, values) in zip(buffer, arrays.items(), strict=False):
                traces[name] = row[:n]
                np.copyto(traces[name], values, casting="unsafe")
        else:
            for name, values in arrays.items():
                traces[name] = values.astype(fmt.SAMPLE_DTYPE)
        return _SimItem(position, traces, tuple(buffers))

    def _give_back(self, item: _Item) -> None:
        """The item's buffers back to the pool, once its values are copied (writer thread) or
        it was refused (producer)."""
        if isinstance(item, _SampleItem):
            self._sample_slots.give(item.buffer)
        elif isinstance(item, _SimItem):
            for buffer in item.buffers:
                self._sim_slots.give(buffer)

    def _put(self, item: _Item, timeout_s: float, when_full: str) -> None:
        """Queue ``item``, waiting up to ``timeout_s`` (0: not at all) for room."""
        try:
            if timeout_s > 0:
                self._queue.put(item, timeout=timeout_s)
            else:
                self._queue.put_nowait(item)
        except queue.Full:
            raise RecorderError(when_full) from None
        self._queue_high_water = max(self._queue_high_water, self._queue.qsize())

    def add_event(self, sample_index: int, kind: str, message: str) -> None:
        """Record an alarm, interlock trip, operator mark or speed change at a sample."""
        position = self._position(sample_index, "event")
        with self._lock:
            self._check_open()
            self._notes.append(Event(position, kind, message))

    def add_gap(self, first_index: int, count: int) -> None:
        """Record ``count`` samples lost from ``first_index``; a repeat of a known gap is merged."""
        if count <= 0:
            raise ValueError(f"gap count must be > 0, got {count}")
        position = self._position(first_index, "gap")
        with self._lock:
            self._check_open()
            self._notes.append((position, count))

    def set_run_up(self, columns: Mapping[str, npt.ArrayLike]) -> None:
        """The run-up curve to keep in the file, written as it is closed: one 1-D column per
        name of ``format.RUN_UP_COLUMNS``, one row a speed bin (a later call replaces it)."""
        arrays = self._result_table(columns, fmt.RUN_UP_COLUMNS, "run-up")
        with self._lock:
            self._check_open()
            self._run_up = arrays

    def set_holds(self, columns: Mapping[str, npt.ArrayLike]) -> None:
        """The run's steady holds to keep in the file, written as it is closed: one 1-D column
        per name of ``format.HOLD_COLUMNS``, one row a hold (a later call replaces them)."""
        arrays = self._result_table(columns, fmt.HOLD_COLUMNS, "holds")
        with self._lock:
            self._check_open()
            self._holds = arrays

    def _result_table(
        self,
        columns: Mapping[str, npt.ArrayLike],
        layout: tuple[tuple[str, str, np.dtype], ...],
        what: str,
    ) -> dict[str, npt.NDArray[np.generic]]:
        if not self.keeps_run_up:
            raise ValueError(f"recording {self.path} was created without a {what} table")
        wanted = [name for name, _, _ in layout]
        if sorted(columns) != sorted(wanted):
            raise ValueError(f"{what} columns must be {wanted}, got {sorted(columns)}")
        arrays = {name: np.asarray(columns[name], dtype=dtype) for name, _, dtype in layout}
        lengths = {a.shape for a in arrays.values()}
        if len(lengths) != 1 or len(next(iter(lengths))) != 1:
            raise ValueError(f"{what} columns must be 1-D of one length, got {sorted(lengths)}")
        return arrays

    def flush(self, timeout_s: float = 10.0) -> int:
        """Write and flush everything submitted so far; returns ``flushed_samples``."""
        done = threading.Event()
        with self._lock:
            self._check_open()
        try:
            self._queue.put(_FlushItem(done), timeout=timeout_s)
        except queue.Full:
            raise RecorderError(f"recorder queue stayed full for {timeout_s} s") from None
        while not done.wait(_IDLE_POLL_S):
            if not self.running:
                break
        if self._error is not None:
            raise RecorderError(str(self._error)) from self._error
        return self._flushed_samples

    def _position(self, index: int, what: str) -> int:
        if index < self.first_index:
            raise ValueError(
                f"{what} at index {index} is before the recording's first sample "
                f"({self.first_index})"
            )
        return index - self.first_index

    # ---- writer thread -------------------------------------------------------------------------

    def _run(self) -> None:
        try:
            store = RecordingStore(
                self.path,
                self.channels,
                self.sample_rate_hz,
                self.metadata,
                self.sim_trace_names,
                self.first_index,
                self._start_time,
                run_up=self.keeps_run_up,
            )
        except FileExistsError:
            self._fail_message(f"{self.path} already exists; a recording is never overwritten")
            self._ready.set()
            return
        except BaseException as error:  # reported to the session, never lost
            self._fail_message(
                f"cannot create recording {self.path}: {describe_write_error(error)}", error
            )
            self._ready.set()
            return
        # The first flush is due a flush interval after ``start`` returns (not after this thread
        # reaches its loop), on the writer's clock.
        first_flush = self._clock.now() + self._flush_interval_s
        self._ready.set()
        try:
            self._loop(store, first_flush)
            store.close()
        except _LowDiskSpace as low:
            self._stop_for_space(store, low)
        except BaseException as error:  # the file stays good up to the last flush
            self._write_failed(store, error)
        finally:
            self._release_buffers()

    def _release_buffers(self) -> None:
        self._sample_slots.release()
        self._sim_slots.release()
        self._held_samples.release()
        for held in self._held_sim.values():
            held.release()

    def _stop_for_space(self, store: RecordingStore, low: _LowDiskSpace) -> None:
        """Stop before the disk is full: the file is closed normally and is complete, its last
        event saying why it stopped."""
        message = (
            f"recording {self.path} stopped: the disk is nearly full "
            f"({low.free_bytes / 1e6:.0f} MB free, the recorder keeps "
            f"{self._min_free_bytes / 1e6:.0f} MB in reserve); the file "
            f"is closed and complete with {store.n_samples} samples "
            f"({store.n_samples / self.sample_rate_hz:.1f} s)"
        )
        try:
            store.append_events([Event(max(0, store.n_samples - 1), "fault", message)])
            store.finish()
            store.close()
        except BaseException as error:
            self._write_failed(store, error)
            return
        self._flushed_samples = store.n_samples
        self._notify_flush()
        self._fail_message(message)

    def _write_failed(self, store: RecordingStore, error: BaseException) -> None:
        self._fail_message(
            f"recording {self.path} stopped: {describe_write_error(error)}; the first "
            f"{self._flushed_samples} samples of every channel were flushed and stay in the file",
            error,
        )
        store.abandon()

    def _check_space(self) -> None:
        try:
            free = shutil.disk_usage(self.path.parent).free
        except OSError:
            return  # the next write will say what is wrong, if anything is
        if free < self._min_free_bytes:
            raise _LowDiskSpace(free)

    def _loop(self, store: RecordingStore, next_flush: float) -> None:
        last_flush = next_flush - self._flush_interval_s
        while True:
            try:
                item: _Item | None = self._queue.get(timeout=_IDLE_POLL_S)
            except queue.Empty:
                item = None
            if isinstance(item, _SampleItem):
                self._hold_samples(store, item)
            elif isinstance(item, _SimItem):
                self._hold_sim(store, item)
            if item is not None:
                self._give_back(item)
            self._write_notes(store)
            if isinstance(item, _StopItem):
                self._write_held(store)
                with self._lock:
                    run_up, holds = self._run_up, self._holds
                if holds is not None:
                    store.write_holds(holds)
                if run_up is not None:
                    store.write_run_up(run_up)
                store.finish()
                self._flushed_samples = store.n_samples
                self._notify_flush()
                return
            now = self._clock.now()
            due = now >= next_flush
            boundary = self._chunk_boundary()
            whole_chunks = boundary > self._flushed_end and (
                due or now - last_flush >= _CHUNK_FLUSH_SPACING * self._flush_interval_s
            )
            if isinstance(item, _FlushItem):
                self._write_held(store)
                self._flush(store, self._consistent_end())
            elif whole_chunks:
                self._write_held_until(store, boundary)
                self._flush(store, boundary)
            elif due:
                # Up to where every channel and trace is given: a block's traces come as the
                # next item, and a kill then leaves channels and traces of one length.
                end = self._consistent_end()
                self._write_held_until(store, end)
                self._flush(store, end)
            else:
                continue
            last_flush = self._clock.now()
            next_flush = last_flush + self._flush_interval_s
            if isinstance(item, _FlushItem):
                item.done.set()

    def _flush(self, store: RecordingStore, end: int) -> None:
        self._check_space()
        store.flush()
        self._flushed_samples = store.n_samples
        self._flushed_end = end
        self._notify_flush()

    def _consistent_end(self) -> int:
        """One past the last recording index every channel and trace has been given."""
        ends = [self._sim_end(name) for name in self._held_sim]
        return min([self._samples_end(), *ends])

    def _chunk_boundary(self) -> int:
        """The last chunk boundary every channel and trace has reached."""
        return self._consistent_end() // self._chunk * self._chunk

    def _samples_end(self) -> int:
        """One past the last sample the writer has taken (held or written), recording index."""
        held = self._held_samples
        return held.end if held.count else self._written_samples

    def _sim_end(self, name: str) -> int:
        held = self._held_sim[name]
        return held.end if held.count else self._written_sim[name]

    def _hold_samples(self, store: RecordingStore, item: _SampleItem) -> None:
        """Keep the block's samples until the next flush (written first if it does not follow
        what is held, or there is no room); a block longer than what is held is written now."""
        position, values = item.position, item.values
        n = values.shape[1]
        held = self._held_samples
        if not held.fits(position, n):
            self._write_held_samples(store)
        if n > held.capacity:
            store.append_samples(position, values)
            self._written_samples = store.n_samples
        else:
            held.add(position, values)

    def _hold_sim(self, store: RecordingStore, item: _SimItem) -> None:
        for name, values in item.traces.items():
            held = self._held_sim[name]
            if not held.fits(item.position, values.shape[0]):
                self._write_held_trace(store, name)
            if values.shape[0] > held.capacity:
                store.append_sim(item.position, {name: values})
                self._written_sim[name] = item.position + values.shape[0]
            else:
                held.add(item.position, values)

    def _write_held(self, store: RecordingStore) -> None:
        self._write_held_samples(store)
        for name in self._held_sim:
            self._write_held_trace(store, name)

    def _write_held_until(self, store: RecordingStore, end: int) -> None:
        """Write what is held before recording index ``end`` (a chunk boundary every dataset
        has reached), keep the rest."""
        held = self._held_samples
        if held.count and held.start < end:
            store.append_samples(held.start, held.head(end))
            held.drop_head(end)
            self._written_samples = end
        for name, trace in self._held_sim.items():
            if trace.count and trace.start < end:
                store.append_sim(trace.start, {name: trace.head(end)[0]})
                trace.drop_head(end)
                self._written_sim[name] = end

    def _write_held_samples(self, store: RecordingStore) -> None:
        held = self._held_samples
        if held.count:
            start = held.start
            store.append_samples(start, held.take())
            self._written_samples = store.n_samples

    def _write_held_trace(self, store: RecordingStore, name: str) -> None:
        held = self._held_sim[name]
        if held.count:
            start, end = held.start, held.end
            store.append_sim(start, {name: held.take()[0]})
            self._written_sim[name] = end

    def _write_notes(self, store: RecordingStore) -> None:
        events: list[Event] = []
        while self._notes:
            note = self._notes.popleft()
            if isinstance(note, Event):
                events.append(note)
            else:
                store.record_gap(*note)
        store.append_events(events)

    def _notify_flush(self) -> None:
        if self._on_flush is not None:
            # A progress callback must not stop the recording.
            with contextlib.suppress(Exception):
                self._on_flush(self._flushed_samples)

    def _fail_message(self, message: str, cause: BaseException | None = None) -> None:
        error = RecorderError(message)
        error.__cause__ = cause
        self._error = error
        if self._on_error is not None:
            # The callback must not hide the original failure.
            with contextlib.suppress(Exception):
                self._on_error(error)
