"""The writer's memory: what its queue keeps (float32 copies in reused buffers, never the
caller's arrays), made for a full queue at the first block, so that neither a queue that fills
later nor the run's length adds any."""

from __future__ import annotations

import gc
import threading
import weakref
from pathlib import Path

import numpy as np
import pytest

from daq.block import Block
from daq.clock import ManualClock
from recordings import Recording, RecordingWriter
from recordings.store import RecordingStore

from .support import NAMES, RATE, channels, metadata, signal

TRACES = ("x_m", "y_m")
# The writer's own buffer between flushes at 1 kS/s: 4 Ki samples (two 1 Ki chunks, at least
# 4 Ki) of every channel and of every trace, float32.
HELD_BYTES = 4096 * (len(NAMES) + len(TRACES)) * 4


def _stall_writes(monkeypatch: pytest.MonkeyPatch) -> tuple[threading.Event, threading.Event]:
    """The store's writes wait for ``release`` (a disk that stalls); ``writing`` is set when the
    first one starts."""
    release, writing = threading.Event(), threading.Event()
    original = RecordingStore.append_samples

    def stalled(self: RecordingStore, position: int, samples: np.ndarray) -> None:
        writing.set()
        release.wait(10.0)
        original(self, position, samples)

    monkeypatch.setattr(RecordingStore, "append_samples", stalled)
    return release, writing


def _submit(writer: RecordingWriter, first: int, n: int, timeout_s: float = 0.0) -> Block:
    b = Block(first, RATE, NAMES, signal(first, n))
    writer.submit(b, timeout_s=timeout_s)
    writer.submit_sim(first, {"x_m": b.volts[0], "y_m": b.volts[1]}, timeout_s=timeout_s)
    return b


# A first block longer than the writer holds is written as it comes: the stalled disk then holds
# the writer on the first item, with no clock to advance.
FIRST = 5000


def test_the_queue_keeps_float32_copies_not_the_callers_arrays(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    release, writing = _stall_writes(monkeypatch)
    path = tmp_path / "copies.h5"
    writer = RecordingWriter(
        path,
        channels(),
        RATE,
        metadata(),
        clock=ManualClock(),
        sim_trace_names=TRACES,
        queue_blocks=4,
    )
    with writer:
        _submit(writer, 0, FIRST)
        assert writing.wait(10.0)  # the writer is stalled on the first block
        volts = signal(FIRST, 100)
        gone = weakref.ref(volts)
        b = Block(FIRST, RATE, NAMES, volts)
        writer.submit(b)
        writer.submit_sim(FIRST, {"x_m": volts[0], "y_m": volts[1]})
        del b, volts
        gc.collect()
        # Queued (the writer is stalled), yet the caller's float64 array is free already.
        assert gone() is None
        # A full queue of 4 holds 2 blocks' samples and 2 blocks' traces, and the writer copies
        # one of each: 3 buffers each, as long as the first block, 4 bytes a value (float32).
        assert writer.held_bytes == 3 * FIRST * len(NAMES) * 4 + 3 * FIRST * len(TRACES) * 4
        release.set()
    total = FIRST + 100
    ref = signal(0, total)
    with Recording.open(path) as rec:
        assert rec.n_samples == total
        np.testing.assert_array_equal(rec.read().data, ref.astype(np.float32))
        sim = rec.read_sim(0.0, total / RATE)
    np.testing.assert_array_equal(sim["y_m"], ref[1].astype(np.float32))


def test_a_queue_that_fills_and_a_long_run_add_no_memory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    release, writing = _stall_writes(monkeypatch)
    path = tmp_path / "bounded.h5"
    depth = 7
    writer = RecordingWriter(
        path,
        channels(),
        RATE,
        metadata(),
        clock=ManualClock(),
        sim_trace_names=TRACES,
        queue_blocks=depth,
    )
    n = 50
    with writer:
        _submit(writer, 0, FIRST)
        assert writing.wait(10.0)  # stalled on the first block's samples; its traces queued
        # Made at the first block: 5 buffers of the first block's length for the channels and
        # 5 for the traces (a full queue of 7 holds 4 of one kind and 3 of the other, and the
        # writer copies one more).
        reserved = 5 * FIRST * (len(NAMES) + len(TRACES)) * 4
        assert writer.held_bytes == reserved
        for k in range(3):
            _submit(writer, FIRST + k * n, n)
        assert writer.queue_high_water == depth  # full
        assert writer.held_bytes == reserved
        release.set()
        writer.flush()
        # And the writer's own buffer between flushes, made at the first block it holds.
        deepest = reserved + HELD_BYTES
        assert writer.held_bytes == deepest
        # A hundred blocks more, each flushed: nothing more is allocated.
        first = FIRST + 3 * n
        for k in range(100):
            _submit(writer, first + k * n, n)
            writer.flush()
        assert writer.held_bytes == deepest
        assert writer.queue_high_water == depth
    assert writer.held_bytes == 0  # closed: its memory is given back
    total = first + 100 * n
    with Recording.open(path) as rec:
        assert rec.n_samples == total
        ref = signal(0, total).astype(np.float32)
        np.testing.assert_array_equal(rec.read().data, ref)
