"""The display ring in shared memory: a reader attached by name gets exactly the samples written,
only the new ones, across the wrap, never a copy the writer tore, and the segment's name goes."""

from __future__ import annotations

import multiprocessing
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rig.live_process.shared_ring import SharedRing
from tests.platforms import posix_only

NAMES = ("index", "minus")


def _rows(first: int, n: int) -> np.ndarray:
    index = np.arange(first, first + n, dtype=np.float64)
    return np.vstack([index, -index])


def _pair(capacity: int) -> tuple[SharedRing, SharedRing]:
    writer = SharedRing.create(NAMES, capacity, 10.0)
    return writer, SharedRing.attach(writer.name, NAMES, capacity, 10.0)


def _segment(ring: SharedRing) -> Path:
    return Path("/dev/shm") / ring.name


def test_a_reader_gets_only_the_new_samples_across_the_wrap() -> None:
    writer, reader = _pair(100)
    try:
        at = 0
        for n in (30, 30, 30, 25):  # 115 written: the last 100 held, wrapped
            writer.write(at + n, _rows(at, n))
            at += n
        assert reader.end_index == 115
        first, data = reader.read_since(90)
        assert first == 90
        np.testing.assert_array_equal(data, _rows(90, 25))
        first, data = reader.read_since(115)
        assert first == 115 and data.shape == (2, 0)
        times, whole = reader.read()
        np.testing.assert_array_equal(whole, _rows(15, 100))
        np.testing.assert_array_equal(times, np.arange(15, 115) / 10.0)
    finally:
        reader.close()
        writer.unlink()
        writer.close()


def test_a_reader_more_than_the_ring_behind_gets_the_oldest_sample_held_on() -> None:
    writer, reader = _pair(50)
    try:
        writer.write(40, _rows(0, 40))
        writer.write(170, _rows(40, 130))  # one write longer than the ring
        first, data = reader.read_since(10)
        assert first == 120
        np.testing.assert_array_equal(data, _rows(120, 50))
    finally:
        reader.close()
        writer.unlink()
        writer.close()


@given(
    capacity=st.integers(1, 64),
    blocks=st.lists(st.integers(0, 150), min_size=1, max_size=12),
    lag=st.integers(0, 300),
)
def test_every_tail_read_is_the_written_samples_from_its_index(
    capacity: int, blocks: list[int], lag: int
) -> None:
    writer, reader = _pair(capacity)
    try:
        at = 0
        for n in blocks:
            writer.write(at + n, _rows(at, n))
            at += n
        asked = max(0, at - lag)
        first, data = reader.read_since(asked)
        oldest = max(0, at - capacity) if at else 0
        expected_first = max(asked, oldest)
        if expected_first < at:
            assert first == expected_first
            np.testing.assert_array_equal(data, _rows(expected_first, at - expected_first))
        else:
            assert data.shape == (2, 0)
    finally:
        reader.close()
        writer.unlink()
        writer.close()


def test_a_copy_the_writer_overwrote_meanwhile_is_read_again() -> None:
    writer, reader = _pair(10)
    try:
        writer.write(10, _rows(0, 10))
        copy = reader._copy
        calls = []

        def torn(first: int, n: int) -> np.ndarray:
            out = copy(first, n)
            if not calls:  # the writer laps the reader while it copies
                writer.write(25, _rows(10, 15))
            calls.append(first)
            return out

        reader._copy = torn  # type: ignore[method-assign]
        first, data = reader.read_since(0)
        assert len(calls) == 2  # the first copy was thrown away
        assert first == 15
        np.testing.assert_array_equal(data, _rows(15, 10))
    finally:
        reader.close()
        writer.unlink()
        writer.close()


def test_a_writer_that_died_mid_write_gives_nothing_rather_than_a_torn_copy() -> None:
    writer, reader = _pair(10)
    try:
        writer.write(5, _rows(0, 5))
        writer._header[0] += 1  # odd, and it stays so: the writer never finished
        first, data = reader.read_since(0)
        assert (first, data.shape) == (0, (2, 0))
    finally:
        reader.close()
        writer.unlink()
        writer.close()


@posix_only("a segment's name goes at unlink, in /dev/shm (Windows keeps it while it is open)")
def test_the_segments_name_goes_at_unlink_and_the_owner_reads_until_it_closes() -> None:
    writer, reader = _pair(10)
    writer.write(4, _rows(0, 4))
    reader.close()
    assert _segment(writer).exists()
    writer.unlink()
    assert not _segment(writer).exists()
    with pytest.raises(FileNotFoundError):
        SharedRing.attach(writer.name, NAMES, 10, 10.0)
    np.testing.assert_array_equal(writer.read_since(0)[1], _rows(0, 4))
    writer.unlink()  # twice: harmless
    writer.close()
    assert writer.read_since(0)[1].shape == (2, 0)
    writer.write(5, _rows(4, 1))  # after close: nothing, no crash


def test_a_segment_too_small_for_the_layout_is_refused() -> None:
    writer = SharedRing.create(NAMES, 10, 10.0)
    try:
        with pytest.raises(ValueError, match="needed"):
            SharedRing.attach(writer.name, NAMES, 1000, 10.0)
    finally:
        writer.unlink()
        writer.close()


def _write_until(name: str, capacity: int, stop: Any) -> None:
    ring = SharedRing.attach(name, NAMES, capacity, 10.0)
    at = k = 0
    while not stop.is_set() and k < 50_000_000:
        n = 1 + (k * 7) % 40
        ring.write(at + n, _rows(at, n))
        at += n
        k += 1
        if k % 4 == 0:
            time.sleep(0)  # a writer that also does other work: the reader gets its turns
    ring.close()


def test_reads_from_another_process_while_it_writes_are_never_torn() -> None:
    capacity, reads_wanted = 64, 2000
    reader = SharedRing.create(NAMES, capacity, 10.0)
    context = multiprocessing.get_context("spawn")
    stop = context.Event()
    writer = context.Process(target=_write_until, args=(reader.name, capacity, stop), daemon=True)
    writer.start()
    try:
        reads = 0
        at = 0
        deadline = time.monotonic() + 120
        while reads < reads_wanted and time.monotonic() < deadline and writer.is_alive():
            first, data = reader.read_since(at)
            if data.shape[1]:
                reads += 1
                # Each sample holds its index and its negative: a torn copy mixes writes.
                np.testing.assert_array_equal(data, _rows(first, data.shape[1]))
                at = first + data.shape[1]
        assert reads == reads_wanted
        stop.set()
        writer.join(60)
        assert writer.exitcode == 0
    finally:
        stop.set()
        if writer.is_alive():
            writer.kill()
            writer.join(10)
        reader.unlink()
        reader.close()
