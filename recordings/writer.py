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

What the queue holds is float32 too, in buffers taken from a pool (``BufferPool``,
recordings/held.py, with what is held between flushes) and given back
once the writer has copied them: the queue never keeps the caller's float64 arrays alive, and
nothing is allocated per block. The pool is made for a full queue when the first block comes,
so a queue that fills later (the machine busy, the disk slow) takes no memory more;
``queue_high_water`` says how deep it got, ``held_bytes`` what the writer keeps.
"""

from __future__ import annotations

import contextlib
import math
import os
import queue
import threading
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from recordings import format as fmt
from recordings.disk_space import LowDiskSpace, check_space, reserve_bytes
from recordings.errors import RecorderError, describe_write_error
from recordings.held import (
    BufferPool,
    FlushItem,
    HeldData,
    Item,
    SampleItem,
    SimItem,
    StopItem,
    give_back,
)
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


def _system_clock() -> Clock:
    from daq.clock import SystemClock  # deferred: see the TYPE_CHECKING import above

    return SystemClock()


# The longest flush interval there is (the promise of the format: a kill loses at most this).
MAX_FLUSH_INTERVAL_S = 1.0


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
        drift_figures: Sequence[str] | None = None,
    ) -> None:
        """``run_up``: the file gets a run-up table, written at the close from ``set_run_up``
        (docs/recording-format.md, ``/result/run_up``); ``drift_figures``: a drift table with
        these figures, written at the close from ``set_drift`` (``/result/drift``)."""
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

        self._queue: queue.Queue[Item] = queue.Queue(maxsize=queue_blocks)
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
        self._sample_slots = BufferPool(len(names), per_kind)
        self._sim_slots = BufferPool(len(self.sim_trace_names), per_kind if traced else 0)
        self._queue_high_water = 0
        # Writer thread only: what is held until the next flush (see the module's doc).
        self._chunk = fmt.chunk_samples(self.sample_rate_hz)
        held = min(_MAX_HELD_SAMPLES, max(_MIN_HELD_SAMPLES, 2 * self._chunk))
        self._held = HeldData(len(names), self.sim_trace_names, held)
        self._flushed_end = 0  # recording index up to which every dataset was last flushed
        self.keeps_run_up = run_up
        self._run_up: dict[str, npt.NDArray[np.generic]] | None = None
        self.drift_figures = tuple(drift_figures) if drift_figures is not None else None
        self._drift: dict[str, npt.NDArray[np.generic]] | None = None
        self._holds: dict[str, npt.NDArray[np.generic]] | None = None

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
        pools = self._sample_slots.allocated_bytes + self._sim_slots.allocated_bytes
        return pools + self._held.allocated_bytes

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
                self._queue.put(StopItem(), timeout=_IDLE_POLL_S)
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
                    SampleItem(block.first_index - self.first_index, values, buffer),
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

    def _sim_item(self, position: int, arrays: Mapping[str, npt.NDArray[Any]]) -> SimItem:
        return SimItem.packed(position, arrays, self._sim_slots)

    def _give_back(self, item: Item) -> None:
        give_back(item, self._sample_slots, self._sim_slots)

    def _put(self, item: Item, timeout_s: float, when_full: str) -> None:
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
        if not self.keeps_run_up:
            raise ValueError(f"recording {self.path} was created without a run-up table")
        arrays = fmt.table_arrays(columns, fmt.RUN_UP_COLUMNS, "run-up")
        with self._lock:
            self._check_open()
            self._run_up = arrays

    def set_drift(self, columns: Mapping[str, npt.ArrayLike]) -> None:
        """The drift table to keep in the file, written as it is closed: one 1-D column per
        name of ``format.drift_columns(drift_figures)``, one row a hold."""
        if self.drift_figures is None:
            raise ValueError(f"recording {self.path} was created without a drift table")
        arrays = fmt.table_arrays(columns, fmt.drift_columns(self.drift_figures), "drift")
        with self._lock:
            self._check_open()
            self._drift = arrays

    def set_holds(self, columns: Mapping[str, npt.ArrayLike]) -> None:
        """The run's steady holds to keep in the file, written as it is closed: one 1-D column
        per name of ``format.HOLD_COLUMNS``, one row a hold (a later call replaces them)."""
        if not self.keeps_run_up:
            raise ValueError(f"recording {self.path} was created without a holds table")
        arrays = fmt.table_arrays(columns, fmt.HOLD_COLUMNS, "holds")
        with self._lock:
            self._check_open()
            self._holds = arrays

    def flush(self, timeout_s: float = 10.0) -> int:
        """Write and flush everything submitted so far; returns ``flushed_samples``."""
        done = threading.Event()
        with self._lock:
            self._check_open()
        try:
            self._queue.put(FlushItem(done), timeout=timeout_s)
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
                drift_figures=self.drift_figures,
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
        except LowDiskSpace as low:
            self._stop_for_space(store, low)
        except BaseException as error:  # the file stays good up to the last flush
            self._write_failed(store, error)
        finally:
            self._release_buffers()

    def _release_buffers(self) -> None:
        self._sample_slots.release()
        self._sim_slots.release()
        self._held.release()

    def _stop_for_space(self, store: RecordingStore, low: LowDiskSpace) -> None:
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

    def _loop(self, store: RecordingStore, next_flush: float) -> None:
        last_flush = next_flush - self._flush_interval_s
        while True:
            try:
                item: Item | None = self._queue.get(timeout=_IDLE_POLL_S)
            except queue.Empty:
                item = None
            if isinstance(item, SampleItem):
                self._held.hold_samples(store, item.position, item.values)
            elif isinstance(item, SimItem):
                self._held.hold_traces(store, item.position, item.traces)
            if item is not None:
                self._give_back(item)
            self._write_notes(store)
            if isinstance(item, StopItem):
                self._held.write_all(store)
                with self._lock:
                    run_up, holds, drift = self._run_up, self._holds, self._drift
                if holds is not None:
                    store.write_holds(holds)
                if run_up is not None:
                    store.write_run_up(run_up)
                if drift is not None:
                    store.write_drift(drift)
                store.finish()
                self._flushed_samples = store.n_samples
                self._notify_flush()
                return
            now = self._clock.now()
            due = now >= next_flush
            boundary = self._held.chunk_boundary(self._chunk)
            whole_chunks = boundary > self._flushed_end and (
                due or now - last_flush >= _CHUNK_FLUSH_SPACING * self._flush_interval_s
            )
            if isinstance(item, FlushItem):
                self._held.write_all(store)
                self._flush(store, self._held.consistent_end())
            elif whole_chunks:
                self._held.write_until(store, boundary)
                self._flush(store, boundary)
            elif due:
                # Up to where every channel and trace is given: a block's traces come as the
                # next item, and a kill then leaves channels and traces of one length.
                end = self._held.consistent_end()
                self._held.write_until(store, end)
                self._flush(store, end)
            else:
                continue
            last_flush = self._clock.now()
            next_flush = last_flush + self._flush_interval_s
            if isinstance(item, FlushItem):
                item.done.set()

    def _flush(self, store: RecordingStore, end: int) -> None:
        check_space(self.path.parent, self._min_free_bytes)
        store.flush()
        self._flushed_samples = store.n_samples
        self._flushed_end = end
        self._notify_flush()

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
