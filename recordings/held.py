"""What the recorder keeps in memory: the items on its queue (``SampleItem``, ``SimItem``),
the pool of buffers they travel in (``BufferPool``), and what its thread holds between two
flushes and writes in whole chunks (``HeldData``: every channel's samples and each model
trace, ``HeldRows`` each). The writer's module doc (recordings/writer.py) says why."""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

from recordings import format as fmt
from recordings.store import RecordingStore


class BufferPool:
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


class HeldRows:
    """Consecutive samples of some rows (the channels, or one model trace) not written yet, in a
    float32 buffer allocated once: ``start`` is the recording index of the first, ``count`` how
    many are held."""

    def __init__(self, rows: int, capacity: int, dtype: np.dtype = fmt.SAMPLE_DTYPE) -> None:
        self.rows = rows
        self.capacity = capacity
        self.dtype = dtype  # as stored: float32, or float64 for a trace kept so
        self._buffer: npt.NDArray[np.floating] | None = None  # allocated on first use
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
            self._buffer = np.full((self.rows, self.capacity), np.nan, dtype=self.dtype)
        if self.count == 0:
            self.start = position
        n = values.shape[-1]
        self._buffer[:, self.count : self.count + n] = values  # converted to its type here
        self.count += n

    def take(self) -> npt.NDArray[np.floating]:
        """What is held (a view, valid until the next ``add``), emptied."""
        assert self._buffer is not None
        held = self._buffer[:, : self.count]
        self.count = 0
        return held

    def release(self) -> None:
        self._buffer = None
        self.count = 0

    def head(self, end: int) -> npt.NDArray[np.floating]:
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
class SampleItem:
    """A block's samples on the queue: float32 in a buffer of the pool (``values`` a view)."""

    position: int
    values: npt.NDArray[np.float32]
    buffer: npt.NDArray[np.float32]


@dataclass(frozen=True, slots=True)
class SimItem:
    """A block's model traces, each a float32 row of one buffer of the pool (a trace stored in
    float64, ``format.SIM_FLOAT64_TRACES``, an array of its own)."""

    position: int
    traces: dict[str, npt.NDArray[np.floating]]
    buffers: tuple[npt.NDArray[np.float32], ...]

    @classmethod
    def packed(
        cls, position: int, arrays: Mapping[str, npt.NDArray[Any]], pool: BufferPool
    ) -> SimItem:
        """The traces as float32 rows of pooled buffers: one buffer for traces of one length
        (a session's block), a buffer each otherwise; a float64 trace copied as it is."""
        traces: dict[str, npt.NDArray[np.floating]] = {
            name: values.astype(np.float64)
            for name, values in arrays.items()
            if name in fmt.SIM_FLOAT64_TRACES
        }
        narrow = {name: v for name, v in arrays.items() if name not in fmt.SIM_FLOAT64_TRACES}
        lengths = {values.shape[0] for values in narrow.values()}
        buffers: list[npt.NDArray[np.float32]] = []
        if len(lengths) == 1:
            n = lengths.pop()
            buffer = pool.take(n)
            buffers.append(buffer)
            for row, (name, values) in zip(buffer, narrow.items(), strict=False):
                traces[name] = row[:n]
                np.copyto(traces[name], values, casting="unsafe")
        else:
            for name, values in narrow.items():
                traces[name] = values.astype(fmt.SAMPLE_DTYPE)
        return cls(position, traces, tuple(buffers))


@dataclass(frozen=True, slots=True)
class FlushItem:
    done: threading.Event


class StopItem:
    pass


Item: TypeAlias = "SampleItem | SimItem | FlushItem | StopItem"


def give_back(item: Item, samples: BufferPool, traces: BufferPool) -> None:
    """The item's buffers back to their pool, once its values are copied (writer thread) or
    it was refused (producer)."""
    if isinstance(item, SampleItem):
        samples.give(item.buffer)
    elif isinstance(item, SimItem):
        for buffer in item.buffers:
            traces.give(buffer)


class HeldData:
    """The writer thread's held samples (rows: the channels) and model traces (one row each),
    each ``HeldRows`` of ``capacity``, and how far each has been written to the store."""

    def __init__(self, channels: int, trace_names: Sequence[str], capacity: int) -> None:
        self.samples = HeldRows(channels, capacity)
        self.traces = {name: HeldRows(1, capacity, fmt.sim_dtype(name)) for name in trace_names}
        self.written_samples = 0  # recording positions written to the store
        self.written_traces = dict.fromkeys(trace_names, 0)

    @property
    def allocated_bytes(self) -> int:
        return self.samples.allocated_bytes + sum(h.allocated_bytes for h in self.traces.values())

    def release(self) -> None:
        self.samples.release()
        for held in self.traces.values():
            held.release()

    def consistent_end(self) -> int:
        """One past the last recording index every channel and trace has been given."""
        ends = [self._trace_end(name) for name in self.traces]
        return min([self._samples_end(), *ends])

    def chunk_boundary(self, chunk: int) -> int:
        """The last boundary of chunks of ``chunk`` samples every channel and trace reached."""
        return self.consistent_end() // chunk * chunk

    def _samples_end(self) -> int:
        """One past the last sample the writer has taken (held or written), recording index."""
        held = self.samples
        return held.end if held.count else self.written_samples

    def _trace_end(self, name: str) -> int:
        held = self.traces[name]
        return held.end if held.count else self.written_traces[name]

    def hold_samples(
        self, store: RecordingStore, position: int, values: npt.NDArray[np.float32]
    ) -> None:
        """Keep a block's samples until the next flush (written first if it does not follow
        what is held, or there is no room); a block longer than what is held is written now."""
        n = values.shape[1]
        held = self.samples
        if not held.fits(position, n):
            self._write_samples(store)
        if n > held.capacity:
            store.append_samples(position, values)
            self.written_samples = store.n_samples
        else:
            held.add(position, values)

    def hold_traces(
        self, store: RecordingStore, position: int, traces: dict[str, npt.NDArray[np.floating]]
    ) -> None:
        for name, values in traces.items():
            held = self.traces[name]
            if not held.fits(position, values.shape[0]):
                self._write_trace(store, name)
            if values.shape[0] > held.capacity:
                store.append_sim(position, {name: values})
                self.written_traces[name] = position + values.shape[0]
            else:
                held.add(position, values)

    def write_all(self, store: RecordingStore) -> None:
        self._write_samples(store)
        for name in self.traces:
            self._write_trace(store, name)

    def write_until(self, store: RecordingStore, end: int) -> None:
        """Write what is held before recording index ``end`` (a chunk boundary every dataset
        has reached), keep the rest."""
        held = self.samples
        if held.count and held.start < end:
            store.append_samples(held.start, held.head(end))
            held.drop_head(end)
            self.written_samples = end
        for name, trace in self.traces.items():
            if trace.count and trace.start < end:
                store.append_sim(trace.start, {name: trace.head(end)[0]})
                trace.drop_head(end)
                self.written_traces[name] = end

    def _write_samples(self, store: RecordingStore) -> None:
        held = self.samples
        if held.count:
            start = held.start
            store.append_samples(start, held.take())
            self.written_samples = store.n_samples

    def _write_trace(self, store: RecordingStore, name: str) -> None:
        held = self.traces[name]
        if held.count:
            start, end = held.start, held.end
            store.append_sim(start, {name: held.take()[0]})
            self.written_traces[name] = end
