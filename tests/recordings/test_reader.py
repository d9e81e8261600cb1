"""The reader: windows, units, overview levels, and a clear error for every kind of bad file."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from daq.clock import ManualClock
from recordings import (
    NotARecordingError,
    NotHdf5Error,
    Recording,
    RecordingFormatError,
    RecordingWriter,
    TruncatedRecordingError,
    UnsupportedVersionError,
)
from recordings import format as fmt
from recordings.damaged import READ_CHUNK_CACHE_BYTES, intact_samples, superblock_eof
from recordings.overview import reduce_bins

from .support import NAMES, RATE, block, blocks, channels, expected, metadata, write


@pytest.fixture
def recording(tmp_path: Path) -> Path:
    path = tmp_path / "r.h5"
    write(path, blocks([500, 500, 1000]))
    return path


def test_open_loads_nothing_and_reads_a_time_window(recording: Path) -> None:
    with Recording.open(recording) as rec:
        w = rec.read(0.25, 0.5)
        assert (w.first_index, w.n_samples) == (250, 250)
        np.testing.assert_allclose(w.times_s(), np.arange(250, 500) / RATE)
        np.testing.assert_array_equal(
            w.channel("lvdt_y"), expected(blocks([2000]), 2000)[1, 250:500]
        )
        assert w.units == ("V", "V", "V")
        assert rec.read(1.9, 5.0).n_samples == 100  # clipped to the end
        assert rec.read(3.0).n_samples == 0
        with pytest.raises(ValueError, match="before its start"):
            rec.read(0.5, 0.25)
        with pytest.raises(KeyError, match="channels are"):
            w.channel("nope")


def test_engineering_units_apply_the_stored_calibration(recording: Path) -> None:
    with Recording.open(recording) as rec:
        volts = rec.read(0.0, 0.1).data
        eng = rec.read(0.0, 0.1, units="engineering")
        for row, info in enumerate(channels()):
            cal = info.calibration
            np.testing.assert_allclose(eng.data[row], (volts[row] - cal.offset) * cal.scale)
        assert eng.units == ("mm", "mm", "N")
        with pytest.raises(ValueError, match="units must be"):
            rec.read(0.0, 0.1, units="furlongs")  # type: ignore[arg-type]


@settings(
    max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    sizes=st.lists(st.integers(1, 3000), min_size=1, max_size=8),
    losses=st.dictionaries(st.integers(1, 7), st.integers(1, 700), max_size=3),
)
def test_stored_overview_equals_min_max_of_the_samples_at_every_level(
    tmp_path_factory: pytest.TempPathFactory, sizes: list[int], losses: dict[int, int]
) -> None:
    path = tmp_path_factory.mktemp("ov") / "ov.h5"
    write(path, blocks(sizes, skip=losses))
    with Recording.open(path) as rec:
        raw = rec.read().data
        for level in range(3):
            ov = rec.overview(level=level)
            lo, hi = reduce_bins(raw, raw, fmt.samples_per_bin(level))
            np.testing.assert_array_equal(ov.min, lo)
            np.testing.assert_array_equal(ov.max, hi)
            assert ov.n_bins == math.ceil(rec.n_samples / ov.samples_per_bin)
            np.testing.assert_array_equal(ov.first_index, np.arange(ov.n_bins) * ov.samples_per_bin)


def test_overview_chooses_a_level_and_converts_units(recording: Path) -> None:
    with Recording.open(recording) as rec:
        ov = rec.overview(max_points=40)  # 2000 samples: 32 bins of 64 at level 0
        assert (ov.level, ov.n_bins) == (0, 32)
        assert rec.overview(max_points=31).level == 1
        assert rec.overview(max_points=1).level == 2
        eng = rec.overview(level=0, units="engineering")
        cal = channels()[2].calibration  # negative scale: a bin's min reading is its max value
        np.testing.assert_allclose(eng.max[2], (ov.min[2] - cal.offset) * cal.scale)
        assert eng.units[2] == "N"
        np.testing.assert_allclose(ov.times_s(), np.arange(32) * 64 / RATE)
        with pytest.raises(ValueError, match="overview level"):
            rec.overview(level=fmt.OVERVIEW_LEVELS)
        with pytest.raises(ValueError, match="max_points"):
            rec.overview(max_points=0)


def test_a_file_written_by_another_tool_without_overview_still_draws(tmp_path: Path) -> None:
    path = tmp_path / "r.h5"
    write(path, blocks([700]))
    with h5py.File(path, "a") as f:
        del f["overview"]
    with Recording.open(path) as rec:
        raw = rec.read().data
        ov = rec.overview(level=0)
        np.testing.assert_array_equal(ov.min, reduce_bins(raw, raw, 64)[0])


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(RecordingFormatError, match="no such file"):
        Recording.open(tmp_path / "nothing.h5")
    with pytest.raises(RecordingFormatError, match="not a file"):
        Recording.open(tmp_path)


def test_empty_and_not_hdf5_files(tmp_path: Path) -> None:
    empty = tmp_path / "empty.h5"
    empty.write_bytes(b"")
    with pytest.raises(NotHdf5Error, match="empty"):
        Recording.open(empty)
    text = tmp_path / "notes.h5"
    text.write_text("time,x\n0,1\n")
    with pytest.raises(NotHdf5Error, match="not an HDF5 file"):
        Recording.open(text)
    tdms = tmp_path / "run.tdms"
    tdms.write_bytes(b"TDSm" + bytes(100))
    with pytest.raises(NotHdf5Error, match="TDMS file"):
        Recording.open(tdms)


def test_a_truncated_copy_says_how_much_is_intact(tmp_path: Path) -> None:
    path = tmp_path / "full.h5"
    bl = blocks([20_000])
    write(path, bl)
    cut = tmp_path / "cut.h5"
    data = path.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(TruncatedRecordingError, match=r"truncated.*intact.*salvage") as info:
        Recording.open(cut)
    assert "bytes" in str(info.value)
    with Recording.open(cut, salvage=True) as rec:
        assert rec.truncated
        assert 0 < rec.n_samples < 20_000
        # said wherever the salvaged file is read (hwm replay, plot, info print notices)
        assert rec.notices[0] == (
            f"truncated: it has {len(data) // 2} bytes, fewer than its HDF5 header says; read "
            f"at its first {rec.n_samples} samples ({rec.n_samples / rec.sample_rate_hz:.3f} s), "
            "which are intact"
        )
        np.testing.assert_array_equal(rec.read().data, expected(bl, 20_000)[:, : rec.n_samples])
        assert rec.overview(level=0).n_bins == math.ceil(rec.n_samples / 64)
    tiny = tmp_path / "tiny.h5"
    tiny.write_bytes(data[:600])
    with pytest.raises(RecordingFormatError):
        Recording.open(tiny, salvage=True)


@pytest.mark.parametrize("size", [8, 40, 48, 1000, 5000, 20_000])
def test_a_badly_cut_file_is_called_truncated_not_another_hdf5_file(
    tmp_path: Path, size: int
) -> None:
    """Cut inside the superblock, or before the root attributes: still "truncated"."""
    path = tmp_path / "full.h5"
    write(path, blocks([20_000]))
    cut = tmp_path / "cut.h5"
    cut.write_bytes(path.read_bytes()[:size])
    for salvage in (False, True):
        with pytest.raises(TruncatedRecordingError, match=rf"cut.h5 is truncated.* {size} bytes"):
            Recording.open(cut, salvage=salvage)


def test_superblock_end_of_file_address(tmp_path: Path) -> None:
    path = tmp_path / "full.h5"
    write(path, blocks([100]))
    data = path.read_bytes()
    assert superblock_eof(data[:64]) == (48, len(data))  # version 3, 8-byte addresses
    assert superblock_eof(data[:30]) == (48, None)
    assert superblock_eof(b"not hdf5 at all") == (14, None)


@pytest.mark.parametrize("name", fmt.REQUIRED_ROOT_ATTRIBUTES[1:])
def test_a_missing_root_attribute_is_named_with_the_file(recording: Path, name: str) -> None:
    with h5py.File(recording, "a") as f:
        del f.attrs[name]
    with pytest.raises(NotARecordingError) as info:
        Recording.open(recording)
    text = str(info.value)
    assert text.startswith(str(recording)) and f"lacks the root attribute {name}" in text, text
    assert "synchronously" not in text


def test_hdf5_that_is_not_a_recording(tmp_path: Path) -> None:
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as f:
        f["x"] = np.arange(3)
    with pytest.raises(NotARecordingError, match=r"not an hwm-rig recording.*\['x'\]"):
        Recording.open(path)


def test_a_newer_format_version_is_refused(recording: Path) -> None:
    with h5py.File(recording, "a") as f:
        f.attrs["format_version"] = "2.0"
    with pytest.raises(UnsupportedVersionError, match=r"format 2\.0.*newer hwm-rig"):
        Recording.open(recording)


def test_a_newer_minor_version_still_opens(recording: Path) -> None:
    with h5py.File(recording, "a") as f:
        f.attrs["format_version"] = "1.7"
    with Recording.open(recording) as rec:
        assert rec.format_version == "1.7"


def test_a_damaged_recording_names_what_is_missing(recording: Path) -> None:
    with h5py.File(recording, "a") as f:
        del f["channels/lvdt_y"]
    with pytest.raises(NotARecordingError, match=r"damaged.*lvdt_y"):
        Recording.open(recording)


def test_an_unreadable_version_is_refused(recording: Path) -> None:
    with h5py.File(recording, "a") as f:
        f.attrs["format_version"] = "one"
    with pytest.raises(NotARecordingError, match="format_version"):
        Recording.open(recording)


def test_a_recording_can_start_mid_acquisition(tmp_path: Path) -> None:
    path = tmp_path / "mid.h5"
    writer = RecordingWriter(
        path, channels(), RATE, metadata(), clock=ManualClock(), first_index=10_000
    )
    with writer:
        for b in blocks([100, 100], start=10_000):
            writer.submit(b)
    with Recording.open(path) as rec:
        assert rec.first_sample_index == 10_000
        assert rec.n_samples == 200
        np.testing.assert_array_equal(
            rec.read().data, blocks([200], start=10_000)[0].volts.astype(np.float32)
        )
    assert rec.channel_names == NAMES


def test_a_lost_stretch_longer_than_a_chunk_is_not_taken_for_a_cut(tmp_path: Path) -> None:
    path = tmp_path / "gap.h5"
    bl = blocks([100, 100], skip={1: 10 * fmt.chunk_samples(RATE)})
    write(path, bl)
    with h5py.File(path, "r") as f:
        ds = f["channels/lvdt_x"]
        assert intact_samples(ds, path.stat().st_size) == ds.shape[0]
        assert intact_samples(ds, 0) == 0


@pytest.mark.parametrize(("start_s", "end_s"), [(0.1, 0.3), (0.0, 0.05), (1.9, None), (0.5, 0.5)])
def test_a_zoomed_overview_reads_only_the_bins_of_its_window(
    recording: Path, start_s: float, end_s: float | None
) -> None:
    with Recording.open(recording) as rec:
        raw = rec.read().data
        ov = rec.overview(max_points=10, start_s=start_s, end_s=end_s)
        spb = ov.samples_per_bin
        start, stop = rec.index_range(start_s, end_s)
        if stop == start:
            assert ov.n_bins == 0
            return
        assert ov.first_index[0] <= start < ov.first_index[0] + spb
        assert ov.first_index[-1] < stop <= ov.first_index[-1] + spb
        assert ov.n_bins <= 10 or ov.level == fmt.OVERVIEW_LEVELS - 1
        lo, hi = reduce_bins(raw, raw, spb)
        first_bin = ov.first_index[0] // spb
        np.testing.assert_array_equal(ov.min, lo[:, first_bin : first_bin + ov.n_bins])
        np.testing.assert_array_equal(ov.max, hi[:, first_bin : first_bin + ov.n_bins])
        computed = super(Recording, rec).overview(ov.level, start_s=start_s, end_s=end_s)
        np.testing.assert_array_equal(computed.min, ov.min)
        np.testing.assert_array_equal(computed.first_index, ov.first_index)


def test_reading_a_recording_does_not_import_daq_or_numba(recording: Path) -> None:
    # Any daq module runs daq/__init__ (the simulated card and numba: most of a second in a fresh
    # process), which `hwm info` and analysis scripts should not pay for.
    code = (
        "import sys, recordings\n"
        f"with recordings.open_recording({str(recording)!r}) as rec:\n"
        "    rec.read(0.0, 0.5); rec.overview(max_points=10); rec.events; rec.gaps\n"
        "print(sorted(m for m in ('daq', 'numba', 'sim') if m in sys.modules))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True
    )
    assert done.stdout.strip() == "[]", done.stdout + done.stderr


def test_open_and_a_whole_file_overview_read_no_samples(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # What makes an hour open in milliseconds: opening reads attributes only, and drawing the
    # whole file reads the stored bins of one level, never the samples.
    path = tmp_path / "long.h5"
    write(path, blocks([50_000, 50_000, 37_000]), queue_blocks=4)
    reads: list[tuple[str, int]] = []
    original = h5py.Dataset.__getitem__

    def counting(self: h5py.Dataset, key: object) -> object:
        value = original(self, key)
        reads.append((str(self.name), int(np.size(value))))
        return value

    monkeypatch.setattr(h5py.Dataset, "__getitem__", counting)
    with Recording.open(path) as rec:
        assert not [name for name, _ in reads if name.startswith("/channels/")]
        ov = rec.overview(max_points=300)
        assert (ov.level, ov.n_bins) == (1, math.ceil(137_000 / 512))
        assert not [name for name, _ in reads if name.startswith("/channels/")]
        from_overview = sum(n for name, n in reads if name.startswith("/overview/"))
        assert from_overview == len(NAMES) * ov.n_bins * 2
        rec.read(100.0, 100.5)  # a window reads that window only
    assert sum(n for name, n in reads if name.startswith("/channels/")) == len(NAMES) * 500


def test_a_reader_caches_little_of_each_dataset(recording: Path) -> None:
    """HDF5 2.0 caches up to 8 MB of every dataset read by default: a reader wandering over a
    long file (a replay window scrubbed across an hour) would keep that much of each."""
    assert READ_CHUNK_CACHE_BYTES <= 1 << 20
    with Recording.open(recording) as rec:
        rec.read_indices(0, rec.n_samples)
        datasets = list(rec.hdf5_file[fmt.CHANNELS_GROUP].values())
        assert datasets
        for ds in datasets:
            assert ds.id.get_access_plist().get_chunk_cache()[1] == READ_CHUNK_CACHE_BYTES


def test_a_file_still_being_written_keeps_no_run_up_curve_yet(tmp_path: Path) -> None:
    path = tmp_path / "live.h5"
    writer = RecordingWriter(path, channels(), RATE, metadata(), clock=ManualClock(), run_up=True)
    with writer:
        writer.submit(block(0, 100))
        writer.set_run_up({name: np.ones(3, dtype) for name, _, dtype in fmt.RUN_UP_COLUMNS})
        writer.flush()
        with Recording.open(path) as live:
            assert not live.complete and live.run_up is None
    with Recording.open(path) as done:
        curve = done.run_up
        assert curve is not None and curve["speed_rpm"].shape == (3,)
