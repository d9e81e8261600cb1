"""The writer flushes whole chunks: every flush leaves each channel and trace made of complete
chunks, each chunk written once, what comes after the boundary held for the next flush."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from daq.block import Block
from daq.clock import ManualClock
from recordings import Recording, RecordingWriter
from recordings import format as fmt
from recordings.store import RecordingStore

from .support import NAMES, SteppingClock, channels, metadata, signal

TRACES = ("x_m", "y_m")


@pytest.mark.parametrize(
    ("rate", "chunk"),
    [(1000.0, 1024), (2048.0, 1024), (4096.0, 2048), (10_000.0, 4096), (142_857.0, 65536)],
)
def test_a_chunk_is_the_largest_power_of_two_within_half_a_second(rate: float, chunk: int) -> None:
    assert fmt.chunk_samples(rate) == chunk


def _watch(monkeypatch: pytest.MonkeyPatch) -> tuple[list[tuple[str, int, int]], list[dict]]:
    """Every write the store makes (what, first index, samples), and at every flush each
    dataset's length and the chunks it has in the file (read through h5py)."""
    writes: list[tuple[str, int, int]] = []
    flushes: list[dict[str, tuple[int, int]]] = []
    samples, sim, flush = (
        RecordingStore.append_samples,
        RecordingStore.append_sim,
        RecordingStore.flush,
    )

    def append_samples(self: RecordingStore, position: int, data: np.ndarray) -> None:
        writes.append(("samples", position, data.shape[1]))
        samples(self, position, data)

    def append_sim(self: RecordingStore, position: int, traces: dict[str, np.ndarray]) -> None:
        writes.extend((name, position, v.shape[0]) for name, v in traces.items())
        sim(self, position, traces)

    def flushed(self: RecordingStore) -> None:
        flush(self)
        layout = {}
        for group in (fmt.CHANNELS_GROUP, fmt.SIM_GROUP):
            for name, ds in self._file[group].items():
                layout[f"{group}/{name}"] = (ds.shape[0], ds.id.get_num_chunks())
        flushes.append(layout)

    monkeypatch.setattr(RecordingStore, "append_samples", append_samples)
    monkeypatch.setattr(RecordingStore, "append_sim", append_sim)
    monkeypatch.setattr(RecordingStore, "flush", flushed)
    return writes, flushes


def test_every_flush_writes_whole_chunks_once_and_holds_the_rest(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    writes, flushes = _watch(monkeypatch)
    rate = 4096.0
    chunk = fmt.chunk_samples(rate)  # 2048: half a second
    path = tmp_path / "chunks.h5"
    # The clock follows the data as a card's would: a block's time passes as it is submitted.
    # The queue of 2 keeps the writer within a block of the clock, so a chunk completes 0.5 s
    # after the last, past the quarter of the 1 s flush interval a chunk's flush waits for and
    # short of the interval itself.
    clock = ManualClock()
    writer = RecordingWriter(
        path, channels(), rate, metadata(), clock=clock, sim_trace_names=TRACES, queue_blocks=2
    )
    n, count = 300, 50  # blocks that never end on a chunk boundary: 15 000 samples
    with writer:
        for k in range(count):
            b = Block(k * n, rate, NAMES, signal(k * n, n))
            clock.advance(n / rate)
            writer.submit(b, timeout_s=10.0)
            writer.submit_sim(k * n, {"x_m": b.volts[0], "y_m": -b.volts[1]}, timeout_s=10.0)
    total = n * count
    whole = total // chunk
    assert len(flushes) == whole  # one flush a chunk
    for k, layout in enumerate(flushes, start=1):
        # Every dataset k chunks long, all of them in the file, none part-filled.
        assert set(layout.values()) == {(k * chunk, k)}, (k, layout)
    # Each chunk written once, the close writing the rest.
    for what in ("samples", *TRACES):
        spans = [(first, n) for w, first, n in writes if w == what]
        assert spans == [(i * chunk, chunk) for i in range(whole)] + [
            (whole * chunk, total - whole * chunk)
        ], what
    with Recording.open(path) as rec:
        ref = signal(0, total).astype(np.float32)
        np.testing.assert_array_equal(rec.read().data, ref)
        sim = rec.read_sim(0.0, total / rate)
    np.testing.assert_array_equal(sim["y_m"], -ref[1])
    with h5py.File(path, "r") as f:
        assert f[f"{fmt.CHANNELS_GROUP}/{NAMES[0]}"].chunks == (chunk,)


def test_a_writer_fed_faster_than_real_time_does_not_flush_every_chunk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    writes, flushes = _watch(monkeypatch)
    rate = 4096.0
    chunk = fmt.chunk_samples(rate)
    # An import: three chunks' worth comes while no time passes; a chunk's flush waits for a
    # quarter of the flush interval, so there is none, and the close writes it all at once.
    path = tmp_path / "import.h5"
    writer = RecordingWriter(path, channels(), rate, metadata(), clock=ManualClock())
    with writer:
        for k in range(21):
            writer.submit(Block(k * 300, rate, NAMES, signal(k * 300, 300)), timeout_s=10.0)
    assert 3 * chunk < 21 * 300
    assert flushes == []  # the close's own flush is not the store's ``flush``
    # Written when the writer's buffer (two chunks) was full, and at the close.
    assert writes == [("samples", 0, 13 * 300), ("samples", 13 * 300, 8 * 300)]


def test_a_flush_due_by_time_stops_where_the_traces_do(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _, flushes = _watch(monkeypatch)
    rate = 1000.0
    path = tmp_path / "timed.h5"
    writer = RecordingWriter(
        path, channels(), rate, metadata(), clock=SteppingClock(), sim_trace_names=TRACES
    )
    with writer:
        for k in range(3):
            b = Block(100 * k, rate, NAMES, signal(100 * k, 100))
            writer.submit(b)  # a flush is due now, before this block's traces come
            if k < 2:
                writer.submit_sim(100 * k, {"x_m": b.volts[0], "y_m": b.volts[1]})
    lengths = [{length for length, _ in layout.values()} for layout in flushes]
    assert all(len(each) == 1 for each in lengths), lengths  # channels as long as traces
    assert max(max(each) for each in lengths) == 200  # the last block waits for its traces
    with Recording.open(path) as rec:
        assert rec.n_samples == 300  # the close writes it anyway
