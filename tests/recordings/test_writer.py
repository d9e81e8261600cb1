"""The writer: what it stores, its queue and flush policy, and how it fails."""

from __future__ import annotations

import errno
import shutil
import threading
from datetime import UTC, datetime
from pathlib import Path

import h5py
import numpy as np
import pytest

from daq.block import Block
from daq.clock import ManualClock
from recordings import Event, RecorderError, Recording, RecordingWriter
from recordings import format as fmt
from recordings.store import RecordingStore

from .support import NAMES, RATE, block, blocks, channels, expected, metadata, signal, write


def test_round_trip_keeps_every_sample_and_the_metadata(tmp_path: Path) -> None:
    path = tmp_path / "run.h5"
    bl = blocks([100, 250, 1, 649])
    write(path, bl)
    with Recording.open(path) as rec:
        assert rec.n_samples == 1000
        assert rec.duration_s == pytest.approx(1.0)
        np.testing.assert_array_equal(rec.read().data, expected(bl, 1000))
        assert rec.metadata == metadata()
        assert rec.channels == tuple(channels())
        assert rec.complete and not rec.live
        assert rec.gaps == () and rec.events == ()


def test_float32_storage_is_lossless_for_16_bit_codes(tmp_path: Path) -> None:
    # Every code of a ±10 V 16-bit ADC, through float32 and back, lands on the same code.
    codes = np.arange(-32768, 32768)
    volts = (codes * (20.0 / 65536)).astype(np.float64)
    path = tmp_path / "codes.h5"
    writer = RecordingWriter(path, channels(NAMES[:1]), RATE, metadata(), clock=ManualClock())
    with writer:
        writer.submit(Block(0, RATE, NAMES[:1], volts[None, :]))
    with Recording.open(path) as rec:
        back = rec.read_indices(0, codes.size)[0]
    np.testing.assert_array_equal(np.round(back / (20.0 / 65536)).astype(int), codes)
    assert np.max(np.abs(back - volts)) < (20.0 / 65536) / 100


def test_root_and_channel_attributes_are_plain_hdf5(tmp_path: Path) -> None:
    path = tmp_path / "attrs.h5"
    write(path, blocks([10]))
    with h5py.File(path, "r") as f:
        assert f.attrs["format"] == fmt.FORMAT_NAME
        assert f.attrs["format_version"] == fmt.FORMAT_VERSION
        assert f.attrs["start_time_utc"].endswith("Z")
        assert f.attrs["sample_rate_hz"] == RATE
        # Plain 0/1, not numpy's bool (an HDF5 enum MATLAB reads as a cell of 'TRUE').
        assert f.attrs["simulated"] == 1 and f.attrs.get_id("simulated").dtype == np.uint8
        assert f.attrs["test.unbalance_mass_kg"] == 0.5
        assert f.attrs["test.damper_configuration"] == "4 friction dampers"
        assert f["config"][()].decode() == metadata().config_text
        ds = f["channels/lvdt_y"]
        assert ds.dtype == np.float32 and ds.ndim == 1 and ds.maxshape == (None,)
        assert ds.attrs["calibration_scale"] == 10.0
        assert ds.attrs["sensor_serial"] == "SN0001"
        assert ds.attrs["physical_channel"] == "Dev1/ai1"
        assert f["events/kind"].dtype == np.dtype("S32")
        assert f["events/message"].dtype == np.dtype(f"S{fmt.MESSAGE_LENGTH}")
        # NUL-terminated, so h5dump prints the text, not a run of pad bytes.
        assert f["events/message"].id.get_type().get_strpad() == h5py.h5t.STR_NULLTERM


def test_lost_samples_read_as_nan_and_are_in_the_gaps_table(tmp_path: Path) -> None:
    path = tmp_path / "gap.h5"
    bl = blocks([100, 100, 100], skip={1: 30, 2: 5})
    writer = RecordingWriter(path, channels(), RATE, metadata(), clock=ManualClock())
    with writer:
        for b in bl:
            writer.submit(b)
        writer.add_gap(100, 30)  # the session reports the same loss: no duplicate row
        writer.add_gap(330, 25)  # lost at the end (no later block), overlapping the last block
    with Recording.open(path) as rec:
        assert rec.n_samples == 335
        assert [(g.first_index, g.count) for g in rec.gaps] == [(100, 30), (230, 5), (330, 25)]
        assert rec.lost_samples == 60
        np.testing.assert_array_equal(rec.read().data, expected(bl, 335))
        assert np.isnan(rec.read_indices(100, 130)).all()


def test_events_keep_utf8_and_are_cut_to_their_fixed_length(tmp_path: Path) -> None:
    path = tmp_path / "events.h5"
    writer = RecordingWriter(
        path, channels(), RATE, metadata(), clock=ManualClock(), first_index=50
    )
    long_message = "é" * 600  # 1200 bytes: cut at a character boundary, marked as cut
    with writer:
        writer.submit(block(50, 100))
        writer.add_event(60, "interlock", "spring cell over 900 N — drive disabled")
        writer.add_event(149, "mark", long_message)
        with pytest.raises(ValueError, match="before the recording's first sample"):
            writer.add_event(10, "mark", "too early")
    with Recording.open(path) as rec:
        events = rec.events
        assert rec.first_sample_index == 50
    assert events[0].sample_index == 10 and events[0].kind == "interlock"
    assert events[0].message == "spring cell over 900 N — drive disabled"
    assert events[1].message == "é" * 510 + "…"  # 1020 + 3 bytes, with the NUL: <= 1024
    assert len(events[1].message.encode()) < fmt.MESSAGE_LENGTH


def test_sim_traces_share_the_sample_time_base(tmp_path: Path) -> None:
    path = tmp_path / "sim.h5"
    writer = RecordingWriter(
        path, channels(), RATE, metadata(), clock=ManualClock(), sim_trace_names=("x_m", "y_m")
    )
    with writer:
        writer.submit(block(0, 200))
        writer.submit_sim(0, {"x_m": np.linspace(0, 1, 100), "y_m": np.ones(100)})
        writer.submit_sim(150, {"x_m": np.full(50, 2.0)})
        with pytest.raises(ValueError, match="not declared"):
            writer.submit_sim(200, {"z": np.ones(3)})
        with pytest.raises(ValueError, match="overlaps"):
            writer.submit_sim(180, {"x_m": np.ones(3)})
    with Recording.open(path) as rec:
        sim = rec.read_sim(0.0, 0.2)
        assert rec.sim_trace_names == ("x_m", "y_m")
    np.testing.assert_allclose(sim["x_m"][:100], np.linspace(0, 1, 100), rtol=1e-7)
    assert np.isnan(sim["x_m"][100:150]).all()
    np.testing.assert_array_equal(sim["x_m"][150:], 2.0)
    assert np.isnan(sim["y_m"][100:]).all()


def test_submit_checks_the_block_against_the_recording(tmp_path: Path) -> None:
    writer = RecordingWriter(tmp_path / "c.h5", channels(), RATE, metadata(), clock=ManualClock())
    with pytest.raises(RecorderError, match="not started"):
        writer.submit(block(0, 10))
    with writer:
        writer.submit(block(0, 10))
        with pytest.raises(ValueError, match="overlaps"):
            writer.submit(block(5, 10))
        with pytest.raises(ValueError, match="channels"):
            writer.submit(Block(10, RATE, ("a",), np.zeros((1, 3))))
        with pytest.raises(ValueError, match="rate"):
            writer.submit(Block(10, 2 * RATE, NAMES, np.zeros((3, 3))))
    with pytest.raises(RecorderError, match="closed"):
        writer.submit(block(10, 10))
    writer.close()  # idempotent


def test_an_existing_file_is_never_overwritten(tmp_path: Path) -> None:
    path = tmp_path / "exists.h5"
    path.write_bytes(b"precious")
    writer = RecordingWriter(path, channels(), RATE, metadata(), clock=ManualClock())
    with pytest.raises(RecorderError, match="never overwritten"):
        writer.start()
    assert path.read_bytes() == b"precious"
    assert writer.error is not None
    writer.close()


def test_constructor_rejects_bad_arguments(tmp_path: Path) -> None:
    p = tmp_path / "x.h5"
    with pytest.raises(ValueError, match="at least one channel"):
        RecordingWriter(p, [], RATE, metadata())
    with pytest.raises(ValueError, match="unique"):
        RecordingWriter(p, channels(("a", "a")), RATE, metadata())
    with pytest.raises(ValueError, match="sample_rate_hz"):
        RecordingWriter(p, channels(), 0.0, metadata())
    with pytest.raises(ValueError, match="flush_interval_s"):
        RecordingWriter(p, channels(), RATE, metadata(), flush_interval_s=2.0)
    with pytest.raises(ValueError, match="queue_blocks"):
        RecordingWriter(p, channels(), RATE, metadata(), queue_blocks=0)


def test_a_full_queue_raises_and_the_refused_block_becomes_a_gap(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    release = threading.Event()
    writing = threading.Event()
    original = RecordingStore.append_samples

    def stalled(self: RecordingStore, position: int, samples: np.ndarray) -> None:
        writing.set()
        release.wait(10.0)  # the disk "stalls" until the test lets it go
        original(self, position, samples)

    monkeypatch.setattr(RecordingStore, "append_samples", stalled)
    path = tmp_path / "full.h5"
    clock = ManualClock()
    writer = RecordingWriter(path, channels(), RATE, metadata(), clock=clock, queue_blocks=3)
    with writer:
        writer.submit(block(0, 10))
        clock.advance(1.0)  # the flush is due: the writer writes what it holds, and stalls
        assert writing.wait(10.0)
        accepted = 1
        with pytest.raises(RecorderError, match="queue full") as refused:
            for k in range(1, 10):
                writer.submit(block(10 * k, 10))
                accepted += 1
        assert accepted == 4  # one being written + three queued
        assert "samples 40..49 were not recorded" in str(refused.value)
        release.set()
        writer.submit(block(50, 10), timeout_s=10.0)  # room again once the disk is back
    with Recording.open(path) as rec:
        assert rec.n_samples == 60
        assert [(g.first_index, g.count) for g in rec.gaps] == [(40, 10)]


def test_flushes_follow_the_injected_clock(tmp_path: Path) -> None:
    clock = ManualClock()
    flushed: list[int] = []
    flush_seen = threading.Event()

    def on_flush(n: int) -> None:
        flushed.append(n)
        flush_seen.set()

    writer = RecordingWriter(
        tmp_path / "f.h5",
        channels(),
        RATE,
        metadata(),
        clock=clock,
        flush_interval_s=0.5,
        on_flush=on_flush,
    )
    with writer:
        writer.submit(block(0, 100))
        assert writer.flushed_samples == 0 and flushed == []
        clock.advance(0.5)  # the deadline passes: the (idle) writer flushes on its own
        assert flush_seen.wait(10.0)
        assert flushed[0] == 100 and writer.flushed_samples == 100
        assert writer.flush() == 100
    assert flushed[-1] == 100


def _fail_writes_after(monkeypatch: pytest.MonkeyPatch, error: OSError) -> threading.Event:
    armed = threading.Event()
    original = h5py.Dataset.__setitem__

    def setitem(self: h5py.Dataset, key: object, value: object) -> None:
        if armed.is_set():
            raise error
        original(self, key, value)

    monkeypatch.setattr(h5py.Dataset, "__setitem__", setitem)
    return armed


def test_a_full_disk_stops_cleanly_and_keeps_what_was_flushed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    armed = _fail_writes_after(monkeypatch, OSError(errno.ENOSPC, "No space left on device"))
    reported: list[RecorderError] = []
    failed = threading.Event()

    def on_error(error: RecorderError) -> None:
        reported.append(error)
        failed.set()

    path = tmp_path / "disk.h5"
    bl = blocks([100, 100, 100])
    writer = RecordingWriter(
        path, channels(), RATE, metadata(), clock=ManualClock(), on_error=on_error
    )
    writer.start()
    writer.submit(bl[0])
    writer.submit(bl[1])
    assert writer.flush() == 200
    armed.set()
    writer.submit(bl[2])
    with pytest.raises(RecorderError, match="disk is full"):
        writer.flush()  # the held block is written before the flush, and fails
    assert failed.wait(10.0)
    message = str(reported[0])
    assert "the disk is full" in message and "first 200 samples" in message
    assert writer.error is reported[0]
    with pytest.raises(RecorderError, match="disk is full"):
        writer.submit(block(300, 10))
    with pytest.raises(RecorderError, match="disk is full"):
        writer.add_event(300, "mark", "after the failure")
    writer.close()
    writer.close()
    monkeypatch.undo()
    with Recording.open(path) as rec:
        assert rec.n_samples >= 200
        np.testing.assert_array_equal(rec.read_indices(0, 200), expected(bl, 300)[:, :200])


def test_a_failure_while_creating_the_file_is_raised_by_start(tmp_path: Path) -> None:
    writer = RecordingWriter(tmp_path / "no" / "dir" / "x.h5", channels(), RATE, metadata())
    with pytest.raises(RecorderError, match="cannot create recording"):
        writer.start()
    writer.close()


def _count_writes(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, int, int]]:
    """(what, position, samples) of every write the store is asked for."""
    writes: list[tuple[str, int, int]] = []
    samples, sim = RecordingStore.append_samples, RecordingStore.append_sim

    def append_samples(self: RecordingStore, position: int, data: np.ndarray) -> None:
        writes.append(("samples", position, data.shape[1]))
        samples(self, position, data)

    def append_sim(self: RecordingStore, position: int, traces: dict[str, np.ndarray]) -> None:
        writes.extend((name, position, v.shape[0]) for name, v in traces.items())
        sim(self, position, traces)

    monkeypatch.setattr(RecordingStore, "append_samples", append_samples)
    monkeypatch.setattr(RecordingStore, "append_sim", append_sim)
    return writes


def test_what_comes_between_two_flushes_is_written_once_a_dataset(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    writes = _count_writes(monkeypatch)
    path = tmp_path / "small.h5"
    bl = blocks([7] * 300)
    writer = RecordingWriter(
        path,
        channels(),
        RATE,
        metadata(),
        clock=ManualClock(),
        sim_trace_names=("x_m", "y_m"),
        queue_blocks=700,
    )
    with writer:
        for b in bl[:150]:
            writer.submit(b)
            writer.submit_sim(b.first_index, {"x_m": b.volts[0], "y_m": b.volts[1]})
        assert writes == []  # held until the flush
        assert writer.flush() == 1050
        assert sorted(writes) == [("samples", 0, 1050), ("x_m", 0, 1050), ("y_m", 0, 1050)]
        for b in bl[150:]:
            writer.submit(b)
            writer.submit_sim(b.first_index, {"x_m": b.volts[0], "y_m": b.volts[1]})
    assert sorted(writes[3:]) == [("samples", 1050, 1050), ("x_m", 1050, 1050), ("y_m", 1050, 1050)]
    with Recording.open(path) as rec:
        np.testing.assert_array_equal(rec.read().data, expected(bl, 2100))
        sim = rec.read_sim(0.0, 2.1)
    np.testing.assert_array_equal(sim["x_m"], expected(bl, 2100)[0])
    np.testing.assert_array_equal(sim["y_m"], expected(bl, 2100)[1])


def test_held_samples_are_written_when_they_stop_following_on_or_fill_the_buffer(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    writes = _count_writes(monkeypatch)
    path = tmp_path / "held.h5"
    # RATE is 1 kS/s, so 4096 samples are held at most; a block longer than that is written
    # as it comes, one after a gap only once what was held before the gap is written.
    bl = blocks([3000, 3000, 5000, 100, 100], skip={3: 40})
    write(path, bl)
    assert [w for w in writes if w[0] == "samples"] == [
        ("samples", 0, 3000),  # the second block does not fit beside the first
        ("samples", 3000, 3000),  # the third is longer than what is held: written at once
        ("samples", 6000, 5000),
        ("samples", 11_040, 200),  # after the gap, held until the close
    ]
    with Recording.open(path) as rec:
        np.testing.assert_array_equal(rec.read().data, expected(bl, 11_240))
        assert [(g.first_index, g.count) for g in rec.gaps] == [(11_000, 40)]
    assert signal(0, 3).shape == (3, 3)


def test_a_nearly_full_disk_stops_the_recording_with_a_complete_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    free = {"bytes": 10**12}

    def disk_usage(path: object) -> shutil._ntuple_diskusage:
        return shutil._ntuple_diskusage(2 * 10**12, 10**12, free["bytes"])

    monkeypatch.setattr("recordings.disk_space.shutil.disk_usage", disk_usage)
    failed = threading.Event()
    path = tmp_path / "space.h5"
    writer = RecordingWriter(
        path,
        channels(),
        RATE,
        metadata(),
        clock=ManualClock(),
        min_free_bytes=50_000_000,
        on_error=lambda error: failed.set(),
    )
    writer.start()
    writer.submit(block(0, 100))
    assert writer.flush() == 100
    free["bytes"] = 20_000_000
    writer.submit(block(100, 100))
    with pytest.raises(RecorderError, match="disk is nearly full"):
        writer.flush()
    assert failed.is_set()
    message = str(writer.error)
    assert "20 MB free" in message and "50 MB in reserve" in message
    assert "closed and complete with 200 samples" in message
    writer.close()
    with Recording.open(path) as rec:
        assert rec.complete and rec.n_samples == 200
        np.testing.assert_array_equal(rec.read().data, expected(blocks([200]), 200))


def test_every_dataset_caches_at_most_two_chunks_while_written(tmp_path: Path) -> None:
    # HDF5's default chunk cache (1 MB a dataset) is filled for hours by the slow datasets of a
    # long recording; the writer only ever appends, so two chunks a dataset are all it needs.
    store = RecordingStore(
        tmp_path / "cache.h5", channels(), RATE, metadata(), ["x"], 0, datetime.now(UTC)
    )
    try:
        caches: list[tuple[str, int, int]] = []

        def visit(name: str, obj: object) -> None:
            if isinstance(obj, h5py.Dataset) and obj.chunks is not None:
                nbytes = obj.id.get_access_plist().get_chunk_cache()[1]
                chunk_bytes = int(np.prod(obj.chunks)) * obj.dtype.itemsize
                caches.append((name, nbytes, chunk_bytes))

        # The open writer's own file: a dataset opened again shares the writer's chunk cache.
        store._file.visititems(visit)
        assert len(caches) > 3 * len(NAMES)  # channels, overview levels, sim, events, gaps
        assert all(nbytes <= 2 * chunk for _, nbytes, chunk in caches), caches
        store.append_samples(0, signal(0, 5000).astype(np.float32))
        store.append_sim(0, {"x": np.arange(5000.0)})
    finally:
        store.finish()
        store.close()
    with Recording.open(tmp_path / "cache.h5") as rec:
        assert rec.n_samples == 5000


def _curve(n: int) -> dict[str, np.ndarray]:
    rows = np.arange(n, dtype=np.float64)
    return {
        name: (rows + 1).astype(np.int64) if dtype.kind == "i" else rows * 20.0 + k
        for k, (name, _, dtype) in enumerate(fmt.RUN_UP_COLUMNS)
    }


def test_the_run_up_curve_is_kept_as_the_file_closes_with_its_units(tmp_path: Path) -> None:
    path = tmp_path / "curve.h5"
    writer = RecordingWriter(path, channels(), RATE, metadata(), clock=ManualClock(), run_up=True)
    with writer:
        writer.submit(block(0, 100))
        writer.set_run_up(_curve(2))  # replaced by the next call
        writer.set_run_up(_curve(5))
    with Recording.open(path) as rec:
        curve = rec.run_up
    assert curve is not None
    for name, values in _curve(5).items():
        np.testing.assert_array_equal(curve[name], values)
        assert curve[name].dtype == values.dtype
    with h5py.File(path, "r") as f:
        units = {name: f[f"result/run_up/{name}"].attrs["units"] for name in curve}
    assert units["speed_rpm"] == "rpm" and units["revolutions"] == "1"
    assert units["amplitude_x_model_mm"] == "mm" and units["energy_per_rev_measured_j"] == "J"


def test_a_recording_without_a_curve_says_so(tmp_path: Path) -> None:
    given_none = tmp_path / "none.h5"
    with RecordingWriter(given_none, channels(), RATE, metadata(), run_up=True) as writer:
        writer.submit(block(0, 10))
    without_table = write(tmp_path / "plain.h5", [block(0, 10)])
    with pytest.raises(ValueError, match="without a run-up table"):
        without_table.set_run_up(_curve(1))
    for path in (given_none, tmp_path / "plain.h5"):
        with Recording.open(path) as rec:
            assert rec.complete and rec.run_up is None


def test_the_run_up_columns_are_checked_when_given(tmp_path: Path) -> None:
    with RecordingWriter(tmp_path / "c.h5", channels(), RATE, metadata(), run_up=True) as writer:
        missing = _curve(3)
        del missing["revolutions"]
        with pytest.raises(ValueError, match="run-up columns must be"):
            writer.set_run_up(missing)
        uneven = _curve(3)
        uneven["speed_rpm"] = np.arange(4.0)
        with pytest.raises(ValueError, match="1-D of one length"):
            writer.set_run_up(uneven)


def test_a_table_row_whose_write_fails_is_not_left_reserved(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A full disk fails the write of an event's message after its columns were grown: the row
    # must not stay in the file as an event of kind "" at 0 s.
    path = tmp_path / "full.h5"
    store = RecordingStore(path, channels(), RATE, metadata(), ["x"], 0, datetime.now(UTC))
    store.append_events([Event(0, "start", "run started")])
    written = h5py.Dataset.__setitem__

    def full_disk(self: h5py.Dataset, key: object, value: object) -> None:
        if self.name in ("/events/message", "/gaps/count"):
            raise OSError(28, "No space left on device")
        written(self, key, value)

    monkeypatch.setattr(h5py.Dataset, "__setitem__", full_disk)
    with pytest.raises(OSError, match="No space left"):
        store.append_events([Event(10, "end", "disk nearly full")])
    with pytest.raises(OSError, match="No space left"):
        store.record_gap(5, 3)
    monkeypatch.undo()
    store.finish()
    store.close()
    with Recording.open(path) as rec:
        assert [(e.kind, e.message) for e in rec.events] == [("start", "run started")]
        assert rec.gaps == ()


def test_an_event_after_the_last_sample_stored_is_kept_at_the_end_of_a_closed_file(
    tmp_path: Path,
) -> None:
    # A run that stopped before the block its last event happened in was written: the reader
    # refuses a closed file whose events point past its samples, so the store keeps it at the end.
    path = tmp_path / "ahead.h5"
    store = RecordingStore(path, channels(), RATE, metadata(), [], 0, datetime.now(UTC))
    store.append_samples(0, np.zeros((len(channels()), 100), dtype=np.float32))
    store.append_events([Event(40, "start", "run started"), Event(164, "fault", "stopped")])
    store.finish()
    store.close()
    with Recording.open(path) as rec:
        assert [(e.sample_index, e.kind) for e in rec.events] == [(40, "start"), (100, "fault")]
